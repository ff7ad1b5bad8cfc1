"""The declared shape of every file of ``data/``, and a guarded YAML reader.

This is the one validation layer of the loader (:mod:`.parameters`):

* :func:`read_yaml` reads a file with resource limits checked *before and
  while* parsing (file size, UTF-8, YAML nesting depth and alias expansion,
  duplicate keys refused, numbers in exponent notation read as numbers);
* :data:`QUANTITIES` is the one table of physical quantities: for every file,
  section and key, the attribute it fills, its SI unit and its physical range;
* :func:`validate` checks a document against the pydantic model of its file,
  built from that table (mappings with exactly the expected keys, a scalar
  where a scalar belongs, a list where a list belongs, text where text
  belongs, bounded lengths).

Every problem is a :class:`ParameterError` of one line,
``file: key.path: what is wrong``.
"""
from __future__ import annotations

import math
import os
import re
import stat
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal, Optional, Union

import yaml
from pydantic import BaseModel, ConfigDict, Discriminator, Field, StringConstraints, Tag, ValidationError, create_model

from .units import MAX_UNIT_LENGTH

__all__ = ["ParameterError", "Quantity", "QUANTITIES", "VALUE_FILES", "PROGRAM_QUANTITIES", "KINDS", "MAX_FILE_BYTES", "MAX_NODES",
           "MAX_DEPTH", "MAX_TEXT", "display_name", "read_yaml", "read_yaml_printed", "validate", "validate_model", "short",
           "MOTOR_FILE", "MOTOR_REQUIRED_ROWS", "MOTOR_NAME_PATTERN", "shown"]

#: Largest data file read, in bytes.
MAX_FILE_BYTES = 256 * 1024
#: Most YAML nodes one file may expand to (aliases counted at every use).
MAX_NODES = 20_000
#: Deepest nesting of YAML mappings and lists.
MAX_DEPTH = 20
#: Longest text value (notes, explanations), in characters.
MAX_TEXT = 4000


class ParameterError(ValueError):
    """A data file is missing, malformed, or holds a value that makes no sense."""


def short(value: Any, limit: int = 40) -> str:
    """``repr`` of a value cut to ``limit`` characters, on one line.

    Parameters
    ----------
    value : object
        Any value; its ``repr`` is shown.
    limit : int, optional
        Most characters of the result (default 40); a longer ``repr`` ends in ``...``.
    """
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def display_name(path: Path | str) -> str:
    """The file as messages name it: relative to the working directory, else its whole absolute path.

    The path is shown whole (``/etc/passwd``, not ``etc/passwd``), so that a
    message never names another file than the one read; control characters
    in it are escaped (:func:`shown`).

    Parameters
    ----------
    path : path or str
        The file, relative to the working directory or absolute.

    Returns
    -------
    str
        The path as messages print it, control characters escaped.
    """
    path = Path(os.path.abspath(path))
    try:
        return shown(path.relative_to(Path(os.path.abspath(os.getcwd()))))
    except ValueError:
        return shown(path)


def shown(name: Any) -> str:
    """``name`` as text that cannot forge a line: control characters and escapes written as ``\\x1b``, ``\\n``.

    Names from data (program, step, motor and file names) go through it
    before they reach a terminal: a name holding an ANSI escape or a newline
    is printed escaped, as ``repr`` escapes it, never raw.

    Parameters
    ----------
    name : object
        A name from data; anything, shown as its ``str``.

    Examples
    --------
    >>> shown("final")
    'final'
    >>> shown("x\\nresult           OK")
    'x\\\\nresult           OK'
    """
    text = str(name)
    if text.isprintable():
        return text
    return "".join(ch if ch.isprintable() else repr(ch)[1:-1] for ch in text)


# -- the guarded YAML reader ---------------------------------------------------
class _LimitError(yaml.YAMLError):
    """A resource limit of the reader was exceeded (message is the whole story)."""


# YAML 1.1 reads '1e-6' and '1.5e3' (no dot, or no exponent sign) as text.
_EXP_FLOAT = re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$")


class _Loader(yaml.SafeLoader):
    """SafeLoader that bounds nesting and alias expansion and refuses duplicate keys."""

    def __init__(self, stream):
        super().__init__(stream)
        self._nodes = 0
        self._depth = 0
        self._sizes: dict[int, int] = {}

    def _count(self, n: int) -> None:
        self._nodes += n
        if self._nodes > MAX_NODES:
            raise _LimitError(f"too many YAML nodes (more than {MAX_NODES}, aliases counted"
                              " at every use): refused as an alias bomb or a runaway file")

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            anchor = self.peek_event().anchor
            if anchor in self.anchors:
                self._count(self._sizes.get(id(self.anchors[anchor]), 1))
            return super().compose_node(parent, index)
        self._depth += 1
        if self._depth > MAX_DEPTH:
            raise _LimitError(f"nested deeper than {MAX_DEPTH} levels")
        start = self._nodes
        self._count(1)
        node = super().compose_node(parent, index)
        self._depth -= 1
        self._sizes[id(node)] = self._nodes - start
        return node

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen: dict = {}
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    first = seen.get(key)
                except TypeError:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"a key must be plain text, got {short(key)}",
                        key_node.start_mark) from None
                if first is not None:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"duplicate key {short(key)} (first at line {first})",
                        key_node.start_mark)
                seen[key] = key_node.start_mark.line + 1
        return super().construct_mapping(node, deep)


_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _EXP_FLOAT, list("-+0123456789."))


def _decode(data: bytes, name: str) -> str:
    for bom, codec in ((b"\xff\xfe\x00\x00", "UTF-32"), (b"\x00\x00\xfe\xff", "UTF-32"),
                       (b"\xff\xfe", "UTF-16"), (b"\xfe\xff", "UTF-16")):
        if data.startswith(bom):
            raise ParameterError(f"{name}: not UTF-8 text (it starts with a {codec} byte-order"
                                 " mark): save it as UTF-8")
    if b"\x00" in data:
        raise ParameterError(f"{name}: not UTF-8 text (it holds NUL bytes, as UTF-16 does):"
                             " save it as UTF-8")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise ParameterError(f"{name}: not UTF-8 text (byte 0x{data[exc.start]:02x} at line {line}):"
                             " save it as UTF-8") from None
    return text[1:] if text.startswith("\ufeff") else text


def _read_bytes(path: Path, name: str) -> bytes:
    try:
        st = path.stat()
    except FileNotFoundError:
        raise ParameterError(f"{name}: file not found") from None
    except OSError as exc:
        raise ParameterError(f"{name}: cannot read the file: {exc.strerror or type(exc).__name__}") from None
    if stat.S_ISDIR(st.st_mode):
        raise ParameterError(f"{name}: is a directory, expected a YAML file")
    if not stat.S_ISREG(st.st_mode):
        raise ParameterError(f"{name}: not a regular file")
    if st.st_size > MAX_FILE_BYTES:
        raise ParameterError(f"{name}: file too large ({st.st_size} bytes, at most {MAX_FILE_BYTES})")
    try:
        with open(path, "rb") as fh:
            data = fh.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise ParameterError(f"{name}: cannot read the file: {exc.strerror or type(exc).__name__}") from None
    if len(data) > MAX_FILE_BYTES:
        raise ParameterError(f"{name}: file too large (more than {MAX_FILE_BYTES} bytes)")
    return data


def read_yaml(path: Path | str) -> dict:
    """Read one data file into plain Python data, within the resource limits.

    Parameters
    ----------
    path : path
        The YAML file.

    Returns
    -------
    dict
        The document's top-level mapping.

    Raises
    ------
    ParameterError
        Missing, unreadable, a directory, too large, not UTF-8, malformed
        YAML, a Python tag, duplicate keys, too deep, too many nodes, or not
        a mapping at the top.  The message names the file.
    """
    return _read_document(Path(path), printed=False)[0]


def read_yaml_printed(path: Path | str) -> tuple[dict, dict]:
    """Read one data file as data and as printed text, from one read and one parse.

    The second document has the shape of the first, with every scalar
    replaced by its text as the file prints it (``1.10`` stays ``"1.10"``,
    ``9650`` stays ``"9650"``): what the printed precision of a value is
    read from (:func:`.precision.printed_half_unit`).  The keys are the
    data's.  The same limits and refusals as :func:`read_yaml`.

    Parameters
    ----------
    path : path
        The YAML file.

    Returns
    -------
    tuple of dict
        ``(data, printed)``.

    Raises
    ------
    ParameterError
        As :func:`read_yaml`.
    """
    return _read_document(Path(path), printed=True)


def _printed(loader: _Loader, node: yaml.Node):
    """The document of ``node`` (already constructed, so merge keys are flattened) with scalars as text."""
    if isinstance(node, yaml.MappingNode):
        return {loader.construct_object(k, deep=True): _printed(loader, v) for k, v in node.value}
    if isinstance(node, yaml.SequenceNode):
        return [_printed(loader, v) for v in node.value]
    return node.value


def _read_document(path: Path, printed: bool) -> tuple[dict, dict | None]:
    name = display_name(path)
    text = _decode(_read_bytes(path, name), name)
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        doc = loader.construct_document(node) if node is not None else None
        text_doc = _printed(loader, node) if printed and isinstance(doc, dict) else None
    except _LimitError as exc:
        raise ParameterError(f"{name}: {exc}") from None
    except yaml.constructor.ConstructorError as exc:
        mark = exc.problem_mark or exc.context_mark
        at = f" at line {mark.line + 1}" if mark else ""
        problem = " ".join(str(exc.problem or "").split())
        if "could not determine a constructor for the tag" in problem:
            raise ParameterError(f"{name}: refused YAML tag {problem.split()[-1]}{at}: only plain"
                                 " data (numbers, strings, lists, maps) is allowed") from None
        raise ParameterError(f"{name}: malformed YAML{at}: {problem}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ParameterError(f"{name}: malformed YAML{where}: {' '.join(str(problem).split())}") from None
    except (ValueError, OverflowError, RecursionError) as exc:   # e.g. an int of 5000 digits
        raise ParameterError(f"{name}: malformed YAML: {short(str(exc), 120)}") from None
    finally:
        loader.dispose()
    if not isinstance(doc, dict):
        raise ParameterError(f"{name}: expected a mapping at the top level, got {type(doc).__name__}")
    return doc, text_doc


# -- the one table of quantities ----------------------------------------------
#: SI unit -> (what it is, smallest and largest plausible magnitude in that unit).
#: A quantity that must be positive must lie in [smallest, largest]: a
#: stiffness of 1e-320 N m/rad is positive but no drivetrain.
KINDS = {
    "V": ("an electrical potential", 1e-3, 1e4),
    "ohm": ("an electrical resistance", 1e-5, 1e6),
    "A": ("an electrical current", 1e-6, 1e4),
    "H": ("an inductance", 1e-9, 10.0),
    "N*m": ("a torque", 1e-6, 1e5),
    "rad/s": ("an angular speed", 1e-3, 1e5),
    "rad/s^2": ("an angular acceleration", 1e-3, 1e9),
    "N*m*s/rad": ("a rotational damping", 1e-12, 1e5),
    "N*m/rad": ("a rotational stiffness", 1e-3, 1e9),
    "V*s/rad": ("a back-EMF constant or a proportional gain in V s/rad", 1e-6, 1e4),
    "N*m/A": ("a torque constant", 1e-6, 1e3),
    "A/(N*m)": ("a current constant", 1e-3, 1e6),
    "rad/s/V": ("a speed constant", 1e-3, 1e6),
    "rad/s/(N*m)": ("a speed-torque slope", 1e-3, 1e9),
    "s": ("a time", 1e-6, 1e5),
    "kg*m^2": ("a moment of inertia", 1e-12, 1e3),
    "kg": ("a mass", 1e-6, 1e4),
    "W": ("a power", 1e-3, 1e7),
    "Pa": ("a pressure or stress", 1e3, 1e13),
    "m": ("a length", 1e-6, 1e3),
    "rad": ("an angle", 1e-6, 1e4),
    "A*s": ("an electric charge", 1e-3, 1e9),
    "V/rad": ("an integral gain in V/rad", 1e-6, 1e8),
    "1/s": ("a frequency (per second)", 1e-3, 1e9),
    "N/m": ("a linear stiffness", 1e-3, 1e12),
    "N*s/m": ("a linear damping", 1e-6, 1e9),
    "A*s/rad": ("a speed-loop gain in A s/rad", 1e-9, 1e6),
    "V/A": ("a current-loop gain in V/A", 1e-6, 1e6),
    "N": ("a force", 1e-3, 1e8),
    "m^2": ("an area", 1e-12, 1e2),
    "": ("a pure number", 1e-6, 1e6),
    "K": ("a temperature", 1e-3, 1e4),
    "K/W": ("a thermal resistance", 1e-4, 1e4),
    "1/K": ("a temperature coefficient", 1e-7, 1.0),
}


@dataclass(frozen=True)
class Quantity:
    """One value of a data file: the attribute it fills, its SI unit, its range.

    The range is ``lower <= x <= upper`` (``x < upper`` when ``hi_open``).
    ``lo_closed`` marks a quantity where zero is physical (lower bound
    ``lo``); otherwise it must be positive, at least the smallest plausible
    magnitude of :data:`KINDS`.  ``hi`` defaults to the largest one.  ``series`` marks a list of values (a profile).
    """

    attr: str
    si_unit: str
    lo: float = 0.0
    lo_closed: bool = False
    hi: Optional[float] = None
    hi_open: bool = False
    series: bool = False
    absolute: bool = False  # an absolute temperature: printed in degC or K, offset applied when loading

    @property
    def kind(self) -> str:
        return KINDS[self.si_unit][0]

    @property
    def lower(self) -> float:
        """Lower bound: ``lo`` (closed) where zero is physical, else the kind's smallest."""
        return self.lo if self.lo_closed or self.lo != 0 else KINDS[self.si_unit][1]

    @property
    def upper(self) -> float:
        return KINDS[self.si_unit][2] if self.hi is None else self.hi

    def range_text(self) -> str:
        hi = ")" if self.hi_open else "]"
        open_lo = not self.lo_closed and self.lo != 0
        return f"{'(' if open_lo else '['}{self.lower:g}, {self.upper:g}{hi} {self.si_unit or '(pure number)'}"

    def contains(self, x: float) -> bool:
        """Whether ``x`` lies in the range of :meth:`range_text` (open or closed at each end as declared).

        Parameters
        ----------
        x : float
            The value in SI, in ``si_unit`` [the quantity's SI unit].

        Returns
        -------
        bool
            ``lower <= x <= upper``, with the strict comparison at an open end.
        """
        open_lo = not self.lo_closed and self.lo != 0
        above = x > self.lower if open_lo else x >= self.lower
        below = x < self.upper if self.hi_open else x <= self.upper
        return above and below


def _pos(attr, si, **kw):
    return Quantity(attr, si, **kw)


def _zero_ok(attr, si, **kw):
    return Quantity(attr, si, lo_closed=True, **kw)


def _iso_joint() -> dict:
    """An ISO 5393 test joint of ``joints.yaml``: defined by its angle from snug to the target."""
    return {"prevailing_torque": _zero_ok("prevailing_torque", "N*m"),
            "snug_angle": _zero_ok("snug_angle", "rad"),
            "angle_to_target": _pos("angle_to_target", "rad"),
            "friction_share": _zero_ok("friction_share", "", hi=1.0, hi_open=True),
            "damping": _zero_ok("damping", "N*m*s/rad")}


#: The key of QUANTITIES and MODELS that every datasheet of ``data/motors/`` uses.
MOTOR_FILE = "motors/*.yaml"

#: The datasheet rows a motor file must print, and what uses each (the
#: message of a missing row names it).  Every other row of
#: ``QUANTITIES[MOTOR_FILE]["rows"]`` is optional: shown when present, ``None``
#: when the sheet does not print it.
MOTOR_REQUIRED_ROWS = {
    "nominal_voltage": "the supply of every task (tasks.yaml: limits.voltage_max and the steps)",
    "terminal_resistance": "the motor model (notebook 01 onwards)",
    "no_load_speed": "the datasheet check (notebook 02)",
    "no_load_current": "the datasheet check (notebook 02)",
    "stall_torque": "the gear ratio n = tool max torque / M_H (notebook 05)",
    "friction_torque_static": "the datasheet check (notebook 02) and the stall torque (notebook 05)",
    "friction_torque_dynamic": "the motor model's viscous friction (notebook 01 onwards)",
    "speed_constant": "the exercise of notebook 02",
    "back_emf_constant": "the motor model (notebook 01 onwards)",
    "torque_constant": "the motor model (notebook 01 onwards)",
    "terminal_inductance": "the motor model (notebook 01 onwards)",
    "mechanical_time_constant": "the datasheet check (notebooks 02 and 04)",
    "rotor_inertia": "the motor model and J_1 = rotor + gears (notebook 06)",
    "angular_acceleration_max": "the datasheet check (notebook 02)",
    "rated_current": "the current limit, tasks.yaml limits.current_max_ratio × I_N (notebook 03 onwards)",
}

#: A motor's name: ``SERIES-WINDING`` (``4490H-024B``) or a bare winding (``024B``).  A series may
#: hold dashes (``4490H-X``: ``4490H-X-024B``); the name splits at its LAST dash, so a winding may not.
MOTOR_NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9 ._-]{0,60}(-[A-Za-z0-9 ._]{1,30})?$"

#: file -> section -> key -> Quantity.  The single declaration of every value's
#: unit and physical range; zero is allowed only where it is physical.
QUANTITIES: dict[str, dict[str, dict[str, Quantity]]] = {
    MOTOR_FILE: {"rows": {
        "nominal_voltage": _pos("U_N", "V"),
        "terminal_resistance": _pos("R", "ohm"),
        "efficiency_max": _pos("eta_max", "", hi=1.0),
        "no_load_speed": _pos("n0", "rad/s"),
        "no_load_current": _pos("I0", "A"),
        "stall_torque": _pos("M_H", "N*m"),
        "friction_torque_static": _zero_ok("C0", "N*m"),
        "friction_torque_dynamic": _pos("Cv", "N*m*s/rad"),
        "speed_constant": _pos("k_n", "rad/s/V"),
        "back_emf_constant": _pos("kE", "V*s/rad"),
        "torque_constant": _pos("kM", "N*m/A"),
        "current_constant": _pos("k_I", "A/(N*m)"),
        "slope_n_M_curve": _pos("slope_nM", "rad/s/(N*m)"),
        "terminal_inductance": _pos("L", "H"),
        "mechanical_time_constant": _pos("tau_m", "s"),
        "rotor_inertia": _pos("J", "kg*m^2"),
        "angular_acceleration_max": _pos("alpha_max", "rad/s^2"),
        "rated_torque": _pos("M_N", "N*m"),
        "rated_current": _pos("I_N", "A"),
        "rated_speed": _pos("n_N", "rad/s"),
        "thermal_resistance_winding_housing": _pos("R_th1", "K/W"),
        "thermal_resistance_housing_ambient": _pos("R_th2", "K/W"),
        "thermal_time_constant_winding": _pos("tau_w1", "s"),
        "thermal_time_constant_motor": _pos("tau_w2", "s"),
        "winding_temperature_max": _pos("T_w_max", "K", lo=200.0, hi=700.0, absolute=True),
        "ambient_temperature": _pos("T_amb", "K", lo=200.0, hi=400.0, absolute=True),
        "thermal_resistance_reduction_rated": _zero_ok("R_th2_rated_reduction", "", hi=1.0, hi_open=True),
    }},
    "drivetrain.yaml": {"values": {
        "transmission_stiffness": _pos("k_t", "N*m/rad"),
        "transmission_damping": _zero_ok("d_t", "N*m*s/rad"),
        "joint_damping": _zero_ok("d_j", "N*m*s/rad"),
        "input_inertia": _pos("J1_report", "kg*m^2"),
        "rotor_inertia_in_input_inertia": _pos("J_rotor_report", "kg*m^2"),
        "output_inertia": _pos("J2", "kg*m^2"),
        "pressure_angle": _pos("pressure_angle", "rad", hi=1.5),
    }},
    "screw.yaml": {"values": {
        "youngs_modulus": _pos("E", "Pa"),
        "nominal_diameter": _pos("d", "m"),
        "pitch": _pos("p", "m"),
        "free_length": _pos("L0", "m"),
        "yield_strength": _pos("sigma_yield", "Pa"),
        "fracture_strength": _pos("sigma_fract", "Pa"),
        "thread_radius": _pos("r_s", "m"),
        "friction_coefficient": _zero_ok("mu", "", hi=1.0, hi_open=True),
    }},
    "battery.yaml": {"values": {
        "voltage": _pos("voltage", "V"),
        "capacity": _pos("capacity", "A*s"),
        "cells_in_series": _pos("cells_in_series", "", lo=1.0, hi=100.0),
        "ocv_state_of_charge": _zero_ok("ocv_soc", "", hi=1.0, series=True),
        "ocv_cell_voltage": _pos("ocv_cell_voltage", "V", hi=10.0, series=True),
        "cell_internal_resistance": _zero_ok("cell_resistance", "ohm", hi=10.0),
        "pack_connection_resistance": _zero_ok("pack_resistance", "ohm", hi=10.0),
        "cell_cutoff_voltage": _pos("cell_cutoff_voltage", "V", hi=10.0),
    }},
    "materials.yaml": {"values": {
        "copper_temperature_coefficient": _pos("alpha_cu", "1/K", hi=0.1),
        "copper_reference_temperature": _pos("T_ref_cu", "K", lo=200.0, hi=400.0, absolute=True),
    }},
    "tool.yaml": {"values": {
        "max_torque": _pos("max_torque", "N*m"),
        "min_torque": _pos("min_torque", "N*m"),
        "max_speed": _pos("max_speed", "rad/s"),
        "mass": _pos("mass", "kg"),
        "motor_power": _pos("motor_power", "W"),
    }},
    "tasks.yaml": {
        "limits": {"voltage_min": _zero_ok("voltage_min", "V"),
                   "voltage_max": _pos("voltage_max", "V"),
                   "current_max_ratio": _pos("current_max_ratio", "", hi=100.0)},
        "motor_step": {"voltage": _pos("voltage", "V"), "t_end": _pos("t_end", "s")},
        "speed_pi": {"reference": _pos("reference", "rad/s"), "kp": _zero_ok("kp", "V*s/rad"),
                     "ki": _zero_ok("ki", "V/rad"), "t_end": _pos("t_end", "s")},
        "rundown_step": {"voltage": _pos("voltage", "V"), "t_end": _pos("t_end", "s")},
        "rundown_pi": {"kp": _zero_ok("kp", "V*s/rad"), "ki": _zero_ok("ki", "V/rad"),
                       "profile_time": _zero_ok("profile_time", "s", series=True),
                       "profile_speed": _zero_ok("profile_speed", "rad/s", series=True)},
        "clamping_open_loop": {"voltage": _pos("voltage", "V")},
        "clamping_control": {"reference": _pos("reference", "rad/s"),
                             "target_torque": _pos("target_torque", "N*m"),
                             "ki_pi": _zero_ok("ki_pi", "V/rad"),
                             "kp_prefilter": _zero_ok("kp_prefilter", "V*s/rad"),
                             "ki_prefilter": _zero_ok("ki_prefilter", "V/rad"),
                             "prefilter_gain": _pos("prefilter_gain", "", hi=10.0),
                             "t_max": _pos("t_max", "s")},
        "stress_friction": {"target_torque_first": _pos("target_torque_first", "N*m"),
                            "target_torque_final": _pos("target_torque_final", "N*m")},
        "energy": {"phases_per_clamping": _pos("phases_per_clamping", "", hi=1000.0)},
        "heat": {"rated_r_th2_reduction": _zero_ok("rated_r_th2_reduction", "", hi=1.0, hi_open=True),
                 "tool_r_th2_reduction": _zero_ok("tool_r_th2_reduction", "", hi=1.0, hi_open=True),
                 "rates": _pos("rates", "1/s", series=True),
                 "horizon": _pos("horizon", "s"),
                 "shift_duration": _pos("shift_duration", "s"),
                 "soc_points": _pos("soc_points", "", hi=1.0, series=True),
                 "exercise_ambient_temperature": _pos("exercise_ambient_temperature", "K", lo=200.0,
                                                      hi=400.0, absolute=True)},
    },
    # -- beyond the report: files read by load_values() (one 'values' mapping per section)
    "drive.yaml": {"values": {
        "switching_frequency": _pos("f_switch", "1/s"),
        "small_delay_periods": _pos("small_delay_periods", "", hi=100.0),
        "symmetrical_optimum_a": _pos("a", "", lo=1.0, hi=10.0),
        "peak_current_ratio": _pos("peak_current_ratio", "", hi=100.0),
    }, "digital": {
        "current_samples_per_period": _pos("current_samples_per_period", "", lo=1.0, lo_closed=True, hi=16.0),
        "speed_divider": _pos("speed_divider", "", lo=1.0, lo_closed=True, hi=1000.0),
        "computation_delay_periods": _zero_ok("computation_delay_periods", "", hi=1.0),
        "encoder_counts": _pos("encoder_counts", "", lo=4.0, lo_closed=True, hi=1e6),
        "current_adc_bits": _pos("current_adc_bits", "", lo=4.0, lo_closed=True, hi=24.0),
        "current_adc_full_scale": _pos("current_adc_full_scale", "", lo=1.0, lo_closed=True, hi=100.0),
    }},
    "operator.yaml": {"values": {
        "battery_mass": _pos("battery_mass", "kg"),
        "battery_radius": _pos("battery_radius", "m", hi=10.0),
        "rest_radius": _pos("rest_radius", "m", hi=10.0),
        "grip_radius": _pos("grip_radius", "m", hi=10.0),
        "hand_mass": _pos("hand_mass", "kg", hi=100.0),
        "hand_stiffness": _pos("hand_stiffness", "N/m"),
        "hand_damping": _zero_ok("hand_damping", "N*s/m"),
    }},
    "joints.yaml": {
        "m8": {"prevailing_torque": _zero_ok("prevailing_torque", "N*m"),
               "snug_angle": _zero_ok("snug_angle", "rad"),
               "damping": _zero_ok("damping", "N*m*s/rad")},
        "hard": _iso_joint(),
        "soft": _iso_joint(),
    },
    "capability.yaml": {
        "friction": {"thread_mean": _pos("thread_mean", "", hi=1.0), "thread_std": _pos("thread_std", "", hi=1.0),
                     "thread_min": _pos("thread_min", "", hi=1.0), "thread_max": _pos("thread_max", "", hi=1.0),
                     "head_mean": _pos("head_mean", "", hi=1.0), "head_std": _pos("head_std", "", hi=1.0),
                     "head_min": _pos("head_min", "", hi=1.0), "head_max": _pos("head_max", "", hi=1.0)},
        "tool": {"delay_min": _zero_ok("delay_min", "s", hi=1.0), "delay_max": _pos("delay_max", "s", hi=1.0),
                 "transducer_std": _zero_ok("transducer_std", "", hi=0.5)},
        "requirement": {"torque_tolerance": _pos("torque_tolerance", "", hi=1.0, hi_open=True),
                        "min_preload": _pos("min_preload", "N"),
                        "cm_min": _pos("cm_min", "", hi=10.0), "cmk_min": _pos("cmk_min", "", hi=10.0)},
        "study": {"tightenings_per_joint": _pos("tightenings_per_joint", "", lo=2, lo_closed=True, hi=1e5),
                  "notebook_joints": _pos("notebook_joints", "", lo=2, lo_closed=True, hi=1e5)},
        "m8": {"snug_torque": _pos("snug_torque", "N*m"),
               "yield_ratio": _pos("yield_ratio", "", hi=1.0, hi_open=True)},
    },
    "thread_M8.yaml": {
        "thread": {"nominal_diameter": _pos("d", "m"), "pitch": _pos("P", "m"),
                   "pitch_diameter": _pos("d2", "m"), "minor_diameter": _pos("d3", "m"),
                   "stress_area": _pos("A_s", "m^2"), "minor_area": _pos("A_d3", "m^2"),
                   "flank_angle": _pos("flank_angle", "rad", hi=3.0)},
        "head": {"bearing_diameter": _pos("d_W", "m"), "hole_diameter": _pos("d_h", "m")},
        "grade": {"yield_strength": _pos("R_p02", "Pa"), "tensile_strength": _pos("R_m", "Pa"),
                  "hardening_modulus": _zero_ok("E_t", "Pa")},
        "resilience": {"head_length_ratio": _pos("head_ratio", "", hi=5.0),
                       "engaged_thread_ratio": _pos("engaged_ratio", "", hi=5.0),
                       "nut_ratio": _pos("nut_ratio", "", hi=5.0),
                       "free_thread_length": _zero_ok("free_thread_length", "m")},
        "assembly": {"utilisation": _pos("nu", "", hi=1.0)},
        "published": {"t1986_mu_low": _pos("t1986_mu_low", "", hi=1.0, hi_open=True),
                      "t1986_preload_low": _pos("t1986_preload_low", "N"),
                      "t1986_torque_low": _pos("t1986_torque_low", "N*m"),
                      "t1986_mu_high": _pos("t1986_mu_high", "", hi=1.0, hi_open=True),
                      "t1986_preload_high": _pos("t1986_preload_high", "N"),
                      "t1986_torque_high": _pos("t1986_torque_high", "N*m"),
                      "t1986_preload_step": _pos("t1986_preload_step", "N"),
                      "t1986_torque_step": _pos("t1986_torque_step", "N*m"),
                      "strobl_mu": _pos("strobl_mu", "", hi=1.0, hi_open=True),
                      "strobl_torque": _pos("strobl_torque", "N*m"),
                      "strobl_torque_step": _pos("strobl_torque_step", "N*m")},
    },
}

#: Files of ``data/`` that hold plain ``{section: {key: {value, unit}}}`` mappings
#: and are read by :func:`parameters.load_values` (not part of ``Parameters``).
VALUE_FILES = ("drive.yaml", "operator.yaml", "joints.yaml", "thread_M8.yaml")

#: The quantities of a tightening program (``data/programs/*.yaml``): section -> key -> Quantity.
PROGRAM_QUANTITIES: dict[str, dict[str, Quantity]] = {
    "measurement": {"sample_rate": _pos("sample_rate", "1/s"),
                    "filter_time": _zero_ok("filter_time", "s"),
                    "delay": _zero_ok("delay", "s")},
    "brake": {"duration": _pos("duration", "s")},
    "step": {"speed": _pos("speed", "rad/s"),
             "speed_ratio": _pos("speed_ratio", "", hi=1.0, hi_open=True),
             "max_time": _pos("max_time", "s"),
             "snug_torque": _pos("snug_torque", "N*m"),
             "snug_gradient": _pos("snug_gradient", "N*m/rad"),
             "gradient_arm_angle": _zero_ok("gradient_arm_angle", "rad"),
             "target_torque": _pos("target_torque", "N*m"),
             "angle": _pos("angle", "rad"),
             "yield_ratio": _pos("yield_ratio", "", hi=1.0, hi_open=True),
             "torque_limit": _pos("torque_limit", "N*m"),
             "angle_min": _zero_ok("angle_min", "rad"),
             "angle_max": _pos("angle_max", "rad"),
             "torque_min": _pos("torque_min", "N*m"),      # the final step's torque window
             "torque_max": _pos("torque_max", "N*m")},
}


# -- pydantic models, built from the table -------------------------------------
_STRICT = ConfigDict(extra="forbid", strict=True, frozen=True)
Text = Annotated[str, StringConstraints(max_length=MAX_TEXT)]
Name = Annotated[str, StringConstraints(min_length=1, max_length=60)]
Source = Annotated[str, StringConstraints(strip_whitespace=True, min_length=3, max_length=MAX_TEXT)]
UnitText = Annotated[str, StringConstraints(max_length=MAX_UNIT_LENGTH)]
Number = Annotated[float, Field(allow_inf_nan=False)]


class ValueEntry(BaseModel):
    """``{value: 24, unit: "V", note: ..., symbol: ...}``"""
    model_config = _STRICT
    value: Number
    unit: UnitText
    note: Optional[Text] = None
    symbol: Optional[Name] = None


class SeriesEntry(ValueEntry):
    """``{value: [0, 0.2, 1.2], unit: "s"}``: a profile of values."""
    value: Annotated[list[Number], Field(min_length=1, max_length=1000)]


class DerivedEntry(BaseModel):
    """``{from: motor.nominal_voltage, note: ...}``: a task value taken from the motor."""
    model_config = _STRICT
    from_: Annotated[str, StringConstraints(pattern=r"^motor\.[a-z_]{1,40}$"), Field(alias="from")]
    note: Optional[Text] = None


def _entry_kind(raw: Any) -> str:
    return "~from" if isinstance(raw, dict) and "from" in raw else "~value"


TaskValue = Annotated[Union[Annotated[ValueEntry, Tag("~value")], Annotated[DerivedEntry, Tag("~from")]],
                      Discriminator(_entry_kind)]


class MotorRow(BaseModel):
    """One datasheet row: its number, symbol, printed unit and a value per winding."""
    model_config = _STRICT
    row: Optional[int] = None
    symbol: Optional[Name] = None
    unit: UnitText
    values: Annotated[dict[Name, Number], Field(min_length=1, max_length=20)]
    note: Optional[Text] = None


class ResultEntry(BaseModel):
    """One result the report states (``report_results.yaml``)."""
    model_config = _STRICT
    section: Text
    figure: Text = ""
    quantity: Text
    value: Number
    unit: UnitText
    si_unit: UnitText
    display_unit: Optional[UnitText] = None
    description: Text
    explanation: Text = ""
    comparison: Literal["value", "upper_bound"] = "value"
    tolerance: Optional[Annotated[float, Field(ge=0, allow_inf_nan=False)]] = None
    tolerance_note: Optional[Text] = None


def _section_model(fname: str, section: str, keys: dict, entry) -> type:
    fields = {}
    for key, q in keys.items():
        typ = SeriesEntry if q.series else entry
        fields[key] = (typ, ...)
    return create_model(f"{fname}:{section}", __config__=_STRICT, **fields)


def _file_models() -> dict[str, type]:
    models = {}
    motor = QUANTITIES[MOTOR_FILE]["rows"]
    rows = {k: (MotorRow, ...) if k in MOTOR_REQUIRED_ROWS else (Optional[MotorRow], None) for k in motor}
    models[MOTOR_FILE] = create_model(
        MOTOR_FILE, __config__=_STRICT, source=(Source, ...), series=(Optional[Text], None),
        variants=(Annotated[list[Name], Field(min_length=1, max_length=20)], ...),
        default_variant=(Optional[Name], None),
        rows=(create_model("rows", __config__=_STRICT, **rows), ...))
    motor_name = Annotated[str, StringConstraints(pattern=MOTOR_NAME_PATTERN)]
    models["course.yaml"] = create_model(
        "course.yaml", __config__=_STRICT, source=(Source, ...), default_motor=(motor_name, ...),
        report_motor=(motor_name, ...))
    for fname in VALUE_FILES:
        sections = {sec: (_section_model(fname, sec, keys, ValueEntry), ...)
                    for sec, keys in QUANTITIES[fname].items()}
        models[fname] = create_model(fname, __config__=_STRICT, source=(Source, ...), **sections)
    for fname in ("drivetrain.yaml", "screw.yaml", "battery.yaml", "tool.yaml", "materials.yaml"):
        values = _section_model(fname, "values", QUANTITIES[fname]["values"], ValueEntry)
        models[fname] = create_model(fname, __config__=_STRICT, source=(Source, ...), values=(values, ...))
    sections = {s: (_section_model("tasks.yaml", s, keys, TaskValue), ...)
                for s, keys in QUANTITIES["tasks.yaml"].items()}
    models["tasks.yaml"] = create_model("tasks.yaml", __config__=_STRICT, source=(Source, ...), **sections)
    cap = {s: (_section_model("capability.yaml", s, keys, ValueEntry), ...)
           for s, keys in QUANTITIES["capability.yaml"].items()}
    models["capability.yaml"] = create_model("capability.yaml", __config__=_STRICT, source=(Source, ...), **cap)
    key = Annotated[str, StringConstraints(pattern=r"^[A-Za-z_][A-Za-z0-9_]{0,60}$")]
    models["report_results.yaml"] = create_model(
        "report_results.yaml", __config__=_STRICT, source=(Source, ...),
        results=(Annotated[dict[key, ResultEntry], Field(min_length=1, max_length=500)], ...))
    return models


MODELS = _file_models()


def _loc(loc: tuple, entry_value: bool = True) -> str:
    """``('values', 'pitch', 'value')`` -> ``'values.pitch'`` (an entry is named by its key)."""
    out = ""
    for i, part in enumerate(loc):
        if isinstance(part, str) and part.startswith("~"):
            continue                                   # the tag of a tagged union
        if entry_value and part == "value" and i >= 2:
            continue
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out


_TYPE_WORDS = {"float_type": "a number", "float_parsing": "a number", "int_type": "a whole number",
               "string_type": "text", "list_type": "a list", "dict_type": "a mapping",
               "model_type": "a mapping", "model_attributes_type": "a mapping",
               "union_tag_invalid": "a mapping"}


def _what(err: dict) -> str:
    kind, raw, ctx = err["type"], err.get("input"), err.get("ctx") or {}
    if kind == "missing":
        return "missing key"
    if kind == "extra_forbidden":
        return "unknown key (a typo? this file declares its keys)"
    if kind in _TYPE_WORDS:
        return f"expected {_TYPE_WORDS[kind]}, got {short(raw)}"
    if kind == "finite_number":
        return f"expected a finite number, got {short(raw)}"
    if kind == "greater_than_equal":
        return f"must not be negative, got {short(raw)}"
    if kind == "string_too_long":
        return f"text too long ({len(raw)} characters, at most {ctx.get('max_length')})"
    if kind == "string_too_short":
        return "must not be empty" if not str(raw).strip() else f"too short: {short(raw)}"
    if kind == "string_pattern_mismatch":
        return f"{short(raw)} does not match the pattern {ctx.get('pattern')}"
    if kind in ("too_short", "too_long"):
        return f"{short(raw)}: {err['msg'].lower()}"
    if kind == "literal_error":
        return f"expected {ctx.get('expected')}, got {short(raw)}"
    return " ".join(f"{err['msg']}, got {short(raw)}".split())


def validate_model(model: type[BaseModel], doc: Any, name: str, entry_value: bool = True) -> BaseModel:
    """Check ``doc`` against a pydantic ``model``; the first problem as a one-line :class:`ParameterError`.

    The one translation of pydantic's errors into the workbook's messages
    (``file: key.path: what is wrong``), for the declared files of
    :data:`MODELS` (:func:`validate`) and for any other declared shape, such
    as a tightening program's.

    Parameters
    ----------
    model : type of pydantic.BaseModel
        The declared shape.
    doc : object
        The document read (:func:`read_yaml`).
    name : str
        How messages name the file.
    entry_value : bool
        Name a ``{value, unit}`` entry by its key (``values.pitch``, not
        ``values.pitch.value``); default ``True``.

    Returns
    -------
    pydantic.BaseModel
        The validated document.

    Raises
    ------
    ParameterError
        ``name: where: what``, for the first problem pydantic finds.
    """
    try:
        return model.model_validate(doc)
    except ValidationError as exc:
        err = exc.errors(include_url=False)[0]
        where = _loc(err["loc"], entry_value=entry_value)
        where = f"{where}: " if where else ""
        what = _what(err)
        loc = err["loc"]
        if model is MODELS.get(MOTOR_FILE) and err["type"] == "missing" and len(loc) == 2 and loc[0] == "rows":
            what = f"missing row (the workbook needs it: {MOTOR_REQUIRED_ROWS.get(loc[1], 'see TEMPLATE.yaml')})"
        raise ParameterError(f"{name}: {where}{what}") from None


def validate(fname: str, doc: dict, name: str) -> BaseModel:
    """Check ``doc`` (the contents of data file ``fname``) against its declared model.

    Parameters
    ----------
    fname : str
        The file's key in :data:`MODELS` (``"tool.yaml"``, :data:`MOTOR_FILE`).
    doc : dict
        Its contents (:func:`read_yaml`).
    name : str
        How messages name the file.

    Returns
    -------
    pydantic.BaseModel
        The validated document.

    Raises
    ------
    ParameterError
        One line, for the first problem.
    """
    return validate_model(MODELS[fname], doc, name, entry_value=fname != "report_results.yaml")


def is_finite(x: float) -> bool:
    """Whether ``x`` is a finite Python float (an int, a bool or a NaN is not).

    Parameters
    ----------
    x : float
        The value to test, of any type [any unit].
    """
    return isinstance(x, float) and math.isfinite(x)
