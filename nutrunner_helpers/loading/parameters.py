"""Load the YAML files of ``data/`` into immutable parameter objects in SI.

Every physical number of the workbook lives in ``data/``, written with its
unit as printed in its source.  This module reads those files with
``yaml.safe_load`` only, converts each value once with pint (see
:mod:`nutrunner_helpers.loading.units`), checks its dimension and sign, and returns
frozen dataclasses of plain floats.

Any problem raises :class:`ParameterError`, whose message names the file, the
key and what is wrong, e.g.::

    ParameterError: data/motors/4490H.yaml: rows.terminal_resistance: expected
    an electrical resistance (like 'ohm'), got 'mNm'
"""
from __future__ import annotations

import math
import os
import re
import string
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping

from . import schema
from .precision import printed_half_unit
from .schema import (
    MOTOR_FILE,
    MOTOR_REQUIRED_ROWS,
    QUANTITIES,
    VALUE_FILES,
    ParameterError,
    Quantity,
    display_name,
    read_yaml_printed,
    short,
    shown,
)
from .units import UnitError, absolute_temperature_to_kelvin, conversion_factor, parse_unit, to_si

__all__ = [
    "ParameterError", "MotorParams", "DrivetrainParams", "ScrewParams",
    "BatteryParams", "MaterialParams", "ToolSpec", "ReportResult", "Parameters",
    "DATA_DIR", "DATA_ENV", "TREE_DATA_DIR", "load_parameters", "load_motor", "load_report_results",
    "motor_variants", "datasheet_table", "printed_half_unit", "EXPLANATION_FIELDS",
    "ThreadParams", "BoltGrade", "BoltResilience", "BoltParams", "load_bolt",
    "MOTOR_ENV", "resolve_motor", "motor_name", "motor_series", "available_motors",
    "plain_number", "option_value", "PLAIN_NUMBER", "KM_KE_TOLERANCE", "OCV_END_TOLERANCE",
]

#: The environment variable that names the data folder (first choice), e.g. for an installed package.
DATA_ENV = "NUTRUNNER_DATA"
#: The data folder of the working tree, when the package is imported from the clone (second choice).
TREE_DATA_DIR = Path(__file__).resolve().parents[2] / "data"
#: The workbook's data folder: ``$NUTRUNNER_DATA`` when it is set, else the working tree's ``data/``.
DATA_DIR = Path(os.environ[DATA_ENV]) if os.environ.get(DATA_ENV) else TREE_DATA_DIR


#: The names a note template of ``report_results.yaml`` (``explanation``) may
#: use, as plain fields with a standard format spec (``{name}``, ``{name:.2f}``):
#: the row's own values ``workbook`` and ``report``, and the derived numbers
#: that the row's group in :mod:`nutrunner_helpers.studies.report` provides (a test
#: checks that every template's fields are in its own group's numbers).
EXPLANATION_FIELDS = frozenset({
    "workbook", "report",
    "I0_formula", "I0_model", "I0_sheet", "Kv", "R", "T_final", "T_for_report_sigma",
    "T_over_kt", "U_max", "accel_report_pct", "aim_excess_pct", "aim_fric", "alpha_formula",
    "angle_kj_report", "copper_mWh", "dsigma_dT_MPa", "energy_ratio", "i_end", "i_start", "kj",
    "kj_rounding_pct", "kpf_excess_pct", "kpf_from_report", "kpf_model", "kpf_printed", "kt", "n",
    "n0_deficit_pct", "n0_sheet_rpm", "pf_speed_error", "phi24", "phi24_turns", "pi_kp",
    "pi_kp_for_report", "pi_ref", "pi_speed", "ramp_time", "ramp_time_for_report",
    "report_angle_turns", "report_twist_ratio", "report_twist_torque", "residual_rel",
    "sigma_final_MPa", "stall_out", "twist_out", "w0_model",
})

#: Datasheet rows a winding may leave out (its value is then None): the thermal
#: rows, which only the heat model (notebook 17) needs.
OPTIONAL_MOTOR_ROWS = frozenset({"thermal_resistance_winding_housing", "thermal_resistance_housing_ambient",
                                 "thermal_time_constant_winding", "thermal_time_constant_motor",
                                 "winding_temperature_max", "ambient_temperature",
                                 "thermal_resistance_reduction_rated"})

def _thaw(value: Any) -> Any:
    """A read-only mapping (and those inside it) as plain dicts, for pickling."""
    if isinstance(value, MappingProxyType):
        return {k: _thaw(v) for k, v in value.items()}
    return value


def _freeze(value: Any) -> Any:
    """The inverse of :func:`_thaw`: plain dicts as read-only mappings again."""
    if isinstance(value, dict):
        return MappingProxyType({k: _freeze(v) for k, v in value.items()})
    return value


def _rebuild(cls: type, values: dict) -> Any:
    return cls(**{k: _freeze(v) for k, v in values.items()})


class _Pickles:
    """A frozen dataclass whose read-only mappings (``MappingProxyType``, which does not pickle) travel
    as dicts and are read-only again when unpickled: so that parameter objects reach a process pool or
    a cluster's workers (:mod:`nutrunner_helpers.studies.sweep`)."""

    def __reduce__(self):
        from dataclasses import fields

        return _rebuild, (type(self), {f.name: _thaw(getattr(self, f.name)) for f in fields(self)})


# Attribute and SI unit of each datasheet row (from the one table in schema.py).
_MOTOR_ROWS = {key: (q.attr, q.si_unit) for key, q in QUANTITIES[MOTOR_FILE]["rows"].items()}


@dataclass(frozen=True)
class MotorParams(_Pickles):
    """One winding of a motor datasheet (``data/motors/SERIES.yaml``), in SI.

    Attributes (all floats): ``U_N`` [V], ``R`` [ohm], ``eta_max`` [-],
    ``n0`` [rad/s], ``I0`` [A], ``M_H`` [N m], ``C0`` [N m], ``Cv``
    [N m s/rad], ``k_n`` [rad/s/V], ``kE`` [V s/rad], ``kM`` [N m/A],
    ``k_I`` [A/(N m)], ``slope_nM`` [rad/s/(N m)], ``L`` [H], ``tau_m`` [s],
    ``J`` [kg m^2], ``alpha_max`` [rad/s^2], ``M_N`` [N m], ``I_N`` [A],
    ``n_N`` [rad/s].  A row the sheet does not print and the workbook does
    not need (:data:`schema.MOTOR_REQUIRED_ROWS` lists those it needs) is
    ``None``.  ``variant`` is the winding name, e.g. ``"024B"``; ``series``
    the datasheet's, e.g. ``"4490H"``; ``name`` is both, ``"4490H-024B"``.
    Thermal rows: ``R_th1`` (winding-housing), ``R_th2`` (housing-ambient,
    as printed, without the sheet's 25 % reduction) [K/W], ``tau_w1``,
    ``tau_w2`` [s], ``T_w_max``, ``T_amb`` [K, absolute]; ``None`` for a
    winding whose sheet gives no thermal data (only the heat model needs them).
    """

    variant: str
    U_N: float
    R: float
    n0: float
    I0: float
    M_H: float
    C0: float
    Cv: float
    k_n: float
    kE: float
    kM: float
    L: float
    tau_m: float
    J: float
    alpha_max: float
    I_N: float
    eta_max: float | None = None
    k_I: float | None = None
    slope_nM: float | None = None
    M_N: float | None = None
    n_N: float | None = None
    R_th1: float | None = None
    R_th2: float | None = None
    tau_w1: float | None = None
    tau_w2: float | None = None
    T_w_max: float | None = None
    T_amb: float | None = None
    R_th2_rated_reduction: float | None = None
    series: str = "4490H"
    half_units: Mapping[str, float] = field(default_factory=dict, compare=False, repr=False)
    """Half a unit of the last digit each row prints, in SI, by attribute (``{"R": 0.005, ...}``
    for 0.22 Ω): the tolerance a check against the sheet may take from its own digits.  Read from
    the file's text, so a printed trailing zero counts (``1.10`` mNm) and every digit of a whole
    number does (``9650`` min⁻¹ is good to 0.5 min⁻¹).  Rows the sheet does not print are absent."""

    @property
    def name(self) -> str:
        """``SERIES-WINDING``, e.g. ``"4490H-024B"``."""
        return f"{self.series}-{self.variant}"


@dataclass(frozen=True)
class DrivetrainParams:
    """Two-inertia drivetrain: ``k_t`` [N m/rad], ``d_t``, ``d_j`` [N m s/rad],
    ``J1``, ``J2`` [kg m^2] (motor side and output side), and the gears'
    ``pressure_angle`` [rad] (their tooth profile).

    ``J1`` depends on the motor: its rotor inertia plus the gears' share
    ``J_gears = J1_report - J_rotor_report`` (the report's J_1 and the 4490 H
    rotor inertia it contains, both from ``drivetrain.yaml``).
    """

    k_t: float
    d_t: float
    d_j: float
    J1: float
    J2: float
    pressure_angle: float
    J1_report: float
    J_rotor_report: float

    @property
    def J_gears(self) -> float:
        """The gears' and input shaft's share of ``J1`` [kg m^2], seen at the motor."""
        return self.J1_report - self.J_rotor_report


@dataclass(frozen=True)
class ScrewParams:
    """M8 8.8 screw: ``E`` [Pa], ``d``, ``p``, ``L0``, ``r_s`` [m],
    ``sigma_yield``, ``sigma_fract`` [Pa], ``mu`` [-]."""

    E: float
    d: float
    p: float
    L0: float
    sigma_yield: float
    sigma_fract: float
    r_s: float
    mu: float


@dataclass(frozen=True)
class BatteryParams:
    """Battery: ``voltage`` [V] and ``capacity`` [A s] (the report's), and the pack
    model's cells: ``cells_in_series`` [-], the OCV table ``ocv_soc`` [-] against
    ``ocv_cell_voltage`` [V per cell], ``cell_resistance``, ``pack_resistance``
    [ohm] and ``cell_cutoff_voltage`` [V per cell]."""

    voltage: float
    capacity: float
    cells_in_series: float = 6.0
    ocv_soc: tuple = ()
    ocv_cell_voltage: tuple = ()
    cell_resistance: float = 0.0
    pack_resistance: float = 0.0
    cell_cutoff_voltage: float = 0.0


@dataclass(frozen=True)
class MaterialParams:
    """Material constants: copper's temperature coefficient ``alpha_cu`` [1/K]
    at ``T_ref_cu`` [K, absolute]."""

    alpha_cu: float
    T_ref_cu: float


@dataclass(frozen=True)
class ToolSpec:
    """Table 1: ``max_torque``, ``min_torque`` [N m], ``max_speed`` [rad/s],
    ``mass`` [kg], ``motor_power`` [W]."""

    max_torque: float
    min_torque: float
    max_speed: float
    mass: float
    motor_power: float


@dataclass(frozen=True)
class ReportResult:
    """One numeric result the report states.

    ``value`` is in SI (``si_unit``); ``printed`` and ``unit`` are the number
    and unit the report prints; ``display_unit`` is what tables show.
    ``comparison`` is ``"value"`` (reproduced when the workbook's value, in
    the printed unit, lies within ``tolerance`` of ``printed``) or
    ``"upper_bound"`` (the report claims "less than": reproduced when the
    workbook's value is below it).

    ``tolerance`` is absolute, in the printed ``unit``.  By default it is the
    precision the report prints: half a unit of the last significant printed
    digit (:func:`printed_half_unit`).  A row of ``report_results.yaml`` may
    state a wider one, and must then say why in ``tolerance_note``.
    """

    key: str
    section: str
    figure: str
    quantity: str
    printed: float
    unit: str
    display_unit: str
    si_unit: str
    value: float
    tolerance: float
    description: str
    explanation: str
    comparison: str = "value"
    tolerance_note: str = ""


@dataclass(frozen=True)
class Parameters(_Pickles):
    """Everything ``data/`` holds, for one motor variant, in SI floats."""

    motor: MotorParams
    drivetrain: DrivetrainParams
    screw: ScrewParams
    battery: BatteryParams
    tool: ToolSpec
    tasks: Mapping[str, Mapping[str, Any]]
    report: Mapping[str, ReportResult]
    data_dir: Path = field(compare=False)
    sources: Mapping[str, str] = field(compare=False, default_factory=dict)
    report_motor: str = field(compare=False, default="4490H-024B")
    """The motor (``SERIES-WINDING``) the report's stated results were computed for (``course.yaml``)."""
    derived: Mapping[str, str] = field(compare=False, default_factory=dict)
    """Task values taken from another file, e.g. ``{"limits.voltage_max": "motor.nominal_voltage"}``."""
    materials: MaterialParams | None = None
    drive: ValuesFile | None = None
    """``drive.yaml``: the inverter's switching frequency and the cascade's tuning ratios (notebook 13)."""
    operator: ValuesFile | None = None
    """``operator.yaml``: the tool body's masses and radii and the hand's spring and damper (notebook 14)."""
    joints: ValuesFile | None = None
    """``joints.yaml``: the M8 joint and the ISO 5393 hard and soft joints (notebook 14)."""
    program: Any = field(compare=False, default=None)
    """The default tightening program (``programs/two_step.yaml``, a :class:`.programs.Program`), for no
    motor yet: ``models.program.load_program(params=params)`` sets its speeds for this motor."""

    @property
    def report_applies(self) -> bool:
        """True when the loaded motor is the one the report's results were computed for."""
        return self.motor.name == self.report_motor


# -- reading one file -----------------------------------------------------------
def _data_dir(data_dir: Path | str | None) -> Path:
    """The parameter directory; ``None`` is the workbook's ``data/``, ``""`` an error."""
    if data_dir is None:
        if not DATA_DIR.is_dir():
            where = f"{DATA_ENV}={display_name(DATA_DIR)}" if os.environ.get(DATA_ENV) else f"{DATA_ENV} is unset"
            raise ParameterError(f"no data folder: {where} and the working tree's {display_name(TREE_DATA_DIR)}"
                                 f" does not exist (set {DATA_ENV}=DIR, or give --data DIR)")
        return DATA_DIR
    if isinstance(data_dir, str) and not data_dir.strip():
        raise ParameterError("--data: empty path (leave the option out for the workbook's data/)")
    try:
        path = Path(data_dir)
        is_dir = path.is_dir()
    except (OSError, TypeError, ValueError) as exc:
        raise ParameterError(f"--data: cannot use {short(data_dir)}: {exc}") from None
    if not is_dir:
        what = "does not exist" if not path.exists() else "is not a directory"
        raise ParameterError(f"{display_name(path)}: {what} (expected the parameter directory)")
    return path


@dataclass(frozen=True)
class _File:
    """One data file, read and checked against its schema: raw data and model."""

    name: str
    raw: dict
    model: Any
    printed: dict = field(default_factory=dict)
    """The document with every scalar as its printed text (:func:`schema.read_yaml_printed`)."""


def _read(data_dir: Path, fname: str, schema_key: str | None = None) -> _File:
    """Read ``data_dir / fname`` once, and check it against the schema of ``schema_key`` (default ``fname``)."""
    path = data_dir / fname
    name = display_name(path)
    raw, printed = read_yaml_printed(path)
    return _File(name=name, raw=raw, model=schema.validate(schema_key or fname, raw, name), printed=printed)


# -- one value: unit, dimension, angle, finiteness, range ------------------------
def quantity_to_si(value: float, unit: str, q: Quantity, name: str, where: str) -> float:
    """Convert ``value`` in ``unit`` to the SI unit of ``q`` and check its dimension, angle and range.

    The one conversion of a ``{value, unit}`` entry of any data file (and
    of a command-line option, :func:`option_value`).

    Parameters
    ----------
    value : float
        The number as written [in ``unit``].
    unit : str
        Its unit as written (``"mNm"``, ``"min⁻¹"``, ``"%"``).
    q : Quantity
        What it must be: its SI unit and physical range (:data:`schema.QUANTITIES`).
    name : str
        How messages name the file (or the option).
    where : str
        The key path in the file (``"values.pitch"``); empty for an option.

    Returns
    -------
    float
        The value in ``q.si_unit`` [SI].

    Raises
    ------
    ParameterError
        One line ``name: where: ...`` (``name: ...`` when ``where`` is empty):
        an unknown unit, another dimension, a missing or extra angle, not
        finite, or outside the physical range.
    """
    at = f"{name}: {where}" if where else name
    if q.absolute:
        return _absolute_to_si(value, unit, q, name, where)
    try:
        src = parse_unit(unit)
    except UnitError as exc:
        raise ParameterError(f"{at}: unknown unit {short(unit)}: {exc}") from None
    dst = parse_unit(q.si_unit or "dimensionless")
    like = q.si_unit or "a plain number"
    if src.dimensionality != dst.dimensionality:
        raise ParameterError(f"{at}: expected {q.kind} (like {like!r}), got {unit!r}")
    if src.angle != dst.angle:
        raise ParameterError(f"{at}: {_angle_hint(unit, src.angle, dst.angle, q)}")
    si = value * conversion_factor(src, dst)
    if not math.isfinite(si):
        raise ParameterError(f"{at}: {value:g} {unit} is not finite in SI ({q.si_unit})")
    if not q.contains(si):
        raise ParameterError(f"{at}: {_range_problem(q, si)}, got {value:g} {unit}"
                             f" = {si:.4g} {q.si_unit or '(pure number)'}; the physical range of"
                             f" {q.kind} is {q.range_text()}")
    return si


#: A number as the command line accepts it: plain ASCII decimal digits, a dot, an exponent.
#: No ``1_000``, no other scripts' digits (``٢٥``), no ``nan`` or ``inf``.
PLAIN_NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")


def plain_number(text: Any, option: str, what: str = "a number") -> float:
    """``text`` as a finite float if it is a plain ASCII decimal number, else ParameterError naming ``option``.

    Parameters
    ----------
    text : str
        As typed (surrounding blanks are ignored).
    option : str
        How the message names the value, e.g. ``"--final-speed"``.
    what : str
        What was expected, e.g. ``"a number of rpm"``.

    Raises
    ------
    ParameterError
        One line: ``--final-speed: expected a number of rpm (plain digits, like 250 or 2.5e2), got '1_000'``.
    """
    raw = str(text).strip()
    if len(raw) > 40 or not PLAIN_NUMBER.fullmatch(raw):
        raise ParameterError(f"{option}: expected {what} (plain digits 0-9, like 250 or 2.5e2), got {short(text)}")
    value = float(raw)
    if not math.isfinite(value):
        raise ParameterError(f"{option}: {short(text)} is too large to be a number (not finite)")
    return value


def option_value(text: Any, option: str, unit: str, q: Quantity) -> float:
    """A command-line value in ``unit``, in SI, through the same range check as a file's value.

    The command line is one more input file: the number must be plain
    (:func:`plain_number`), it is converted with the same unit conversion as
    a file's ``{value, unit}`` (so ``--final-speed 30`` is the very float of
    ``speed: {value: 30, unit: rpm}``), and its range is ``q``'s.

    Parameters
    ----------
    text : str or object
        The option's value as typed on the command line; read by :func:`plain_number`.
    option : str
        The option's name as messages print it (``"--final-speed"``).
    unit : str
        The unit the option is given in (``"rpm"``, ``"N m"``), read by :func:`units.parse_unit`.
    q : Quantity
        The quantity of the file entry the option stands for: its SI unit and physical range.

    Returns
    -------
    float
        The value in ``q.si_unit`` (SI).

    Raises
    ------
    ParameterError
        One line naming ``option``.
    """
    value = plain_number(text, option, f"a number of {unit}")
    return quantity_to_si(value, unit, q, option, "")


def _absolute_to_si(value: float, unit: str, q: Quantity, name: str, where: str) -> float:
    """An absolute temperature (degC or K, offset applied) in K, range checked."""
    name = f"{name}: {where}" if where else name
    try:
        si = float(absolute_temperature_to_kelvin(value, unit))
    except (UnitError, TypeError) as exc:
        raise ParameterError(f"{name}: expected {q.kind} (like '°C' or 'K'): {exc}") from None
    if not (math.isfinite(si) and q.contains(si)):
        raise ParameterError(f"{name}: {value:g} {unit} = {si:.5g} K is outside the physical"
                             f" range of this temperature, {q.range_text()}")
    return si


def _range_problem(q: Quantity, si: float) -> str:
    if si <= 0 and q.lo == 0 and not q.lo_closed:
        return "must be positive"
    if si < 0 and q.lo == 0:
        return "must not be negative"
    if si < q.lower:
        return "too small"
    return "too large" if si >= q.upper else "out of range"


def _angle_hint(unit: str, got: int, want: int, q: Quantity) -> str:
    if got == 0 and want == 1 and q.si_unit in ("rad/s", "rad/s^2"):
        return (f"a bare frequency {unit!r} has no angle; write rpm, min⁻¹ or rad/s"
                if q.si_unit == "rad/s" else
                f"{unit!r} has no angle; write rad/s² (or ·10³rad/s²)")
    if got == 0:
        return (f"{unit!r} has no angle, but {q.kind} is per radian (like {q.si_unit!r}); pint"
                " counts no revolution in Hz, 1/s or 1/minute: write min⁻¹, rpm or rad")
    return (f"{unit!r} has the angle power {got}, {q.kind} needs {want} (like"
            f" {q.si_unit or 'a plain number'!r})")


def _values(f: _File, section: str, spec: dict[str, Quantity]) -> dict[str, float]:
    """SI values of one ``{key: {value, unit}}`` section of a checked file."""
    block = getattr(f.model, section)
    out = {}
    for key, q in spec.items():
        entry, where = getattr(block, key), f"{section}.{key}"
        if q.series:
            out[q.attr] = tuple(quantity_to_si(v, entry.unit, q, f.name, f"{where}[{i}]")
                                for i, v in enumerate(entry.value))
        else:
            out[q.attr] = quantity_to_si(entry.value, entry.unit, q, f.name, where)
    return out


def _require(ok: bool, message: str) -> None:
    if not ok:
        raise ParameterError(message)


# -- the motor ----------------------------------------------------------------------
#: The environment variable that overrides ``course.yaml``'s ``default_motor``.
MOTOR_ENV = "NUTRUNNER_MOTOR"
_TEMPLATE = "TEMPLATE"


def _normalise_variant(variant: str) -> str:
    return str(variant).replace(" ", "").upper()


def _motor_variants(f: _File) -> list[str]:
    variants = list(f.model.variants)
    for i, v in enumerate(variants):
        _require(variants.index(v) == i, f"{f.name}: variants[{i}]: {short(v)} is listed twice")
        _require("-" not in v, f"{f.name}: variants[{i}]: {short(v)} holds a dash; a motor is named"
                               " SERIES-WINDING and splits at its last dash, so a winding's name may not")
    if f.model.default_variant is not None:
        _require(f.model.default_variant in variants,
                 f"{f.name}: default_variant: {f.model.default_variant!r} is not one of variants"
                 f" ({', '.join(variants)})")
    for key in _MOTOR_ROWS:
        row = getattr(f.model.rows, key)
        for v in (row.values if row is not None else ()):
            _require(v in variants, f"{f.name}: rows.{key}.values.{v}: not a winding of variants"
                                    f" ({', '.join(variants)})")
    return variants


def _motor(f: _File, variant: str, series: str = "") -> MotorParams:
    variants = _motor_variants(f)
    want = _normalise_variant(variant)
    if want not in variants:
        raise ParameterError(
            f"{f.name}: unknown motor variant {short(variant)}; choose one of {', '.join(variants)}")
    values, half = {}, {}
    for key, q in QUANTITIES[MOTOR_FILE]["rows"].items():
        row = getattr(f.model.rows, key)
        where = f"rows.{key}.values.{want}"
        if row is None or (want not in row.values and key in OPTIONAL_MOTOR_ROWS):   # an optional row the sheet (or this winding) does not print
            values[q.attr] = None
            continue
        if want not in row.values:
            use = MOTOR_REQUIRED_ROWS.get(key)
            raise ParameterError(f"{f.name}: {where}: missing key"
                                 + (f" (the workbook needs it: {use})" if use else
                                    " (an optional row: give it for every winding, or leave the row out)"))
        values[q.attr] = quantity_to_si(row.values[want], row.unit, q, f.name, where)
        half[q.attr] = _half_unit_si(f.printed["rows"][key]["values"][want], row.unit, q)
    _check_km_ke(f.name, want, values["kM"], values["kE"])
    return MotorParams(variant=want, series=series or _series_id(f), half_units=MappingProxyType(half), **values)


def _half_unit_si(printed: str, unit: str, q: Quantity) -> float:
    """Half a unit of a datasheet row's last printed digit, in SI (a datasheet prints every digit it means)."""
    half = printed_half_unit(printed, whole_zeros_significant=True)
    if q.absolute:                    # a temperature: the half unit is a difference, without the offset
        return float(absolute_temperature_to_kelvin(half, unit) - absolute_temperature_to_kelvin(0.0, unit))
    return half * conversion_factor(parse_unit(unit), parse_unit(q.si_unit or "dimensionless"))


#: Largest relative difference of a datasheet's torque constant k_M [N m/A] and back-EMF
#: constant k_E [V s/rad]: in SI they are one constant (the power balance k_M I = k_E omega I
#: of an ideal motor); sheets round them apart (the 4490 H 024 B prints 0.0242 and 0.02416,
#: 0.17 %), but a difference of 5 % is a wrong unit or a typo, not rounding.
KM_KE_TOLERANCE = 0.05


def _check_km_ke(name: str, winding: str, km: float, ke: float) -> None:
    """A winding's k_M and k_E must agree within :data:`KM_KE_TOLERANCE` (one line naming both rows)."""
    diff = abs(km - ke) / max(km, ke)
    _require(diff <= KM_KE_TOLERANCE,
             f"{name}: rows.torque_constant.values.{winding} = {km:.4g} N m/A and"
             f" rows.back_emf_constant.values.{winding} = {ke:.4g} V s/rad differ by {100 * diff:.3g} %"
             f" (at most {100 * KM_KE_TOLERANCE:g} %): in SI the torque constant equals the back-EMF"
             " constant; check the units and digits of both rows")


def _series_id(f: _File) -> str:
    """The series part of a motor's name: the file's stem (``4490H.yaml`` -> ``4490H``)."""
    return Path(f.name).stem


def _motors_dir(root: Path) -> Path:
    return root / "motors"


def motor_series(data_dir: Path | str | None = None) -> tuple[str, ...]:
    """The datasheets of ``data/motors/`` by series name (``('3564K', '4490H')``), sorted.

    ``TEMPLATE.yaml`` is not a datasheet and is left out.

    Parameters
    ----------
    data_dir : path, optional
        Directory with ``motors/`` (default: the workbook's ``data/``).

    Returns
    -------
    tuple of str
        The series names, the datasheets' file stems.

    Raises
    ------
    ParameterError
        ``motors/`` does not exist, or two datasheets' names differ only in case or spaces.
    """
    d = _motors_dir(_data_dir(data_dir))
    if not d.is_dir():
        raise ParameterError(f"{display_name(d)}: does not exist (expected one YAML datasheet per motor series)")
    stems = sorted(p.stem for p in d.glob("*.yaml") if p.stem != _TEMPLATE)
    seen: dict[str, str] = {}
    for stem in stems:
        other = seen.setdefault(_normalise_variant(stem), stem)
        _require(other == stem, f"{display_name(d / (other + '.yaml'))} and {display_name(d / (stem + '.yaml'))}:"
                                " two datasheets whose names differ only in case or spaces; a motor's series"
                                " must name one file: remove or rename one")
    return tuple(stems)


def _read_motor(root: Path, series: str) -> _File:
    return _read(root, f"motors/{series}.yaml", MOTOR_FILE)


def _course(root: Path):
    return _read(root, "course.yaml").model


def _series_lookup(root: Path, series: str, name: str, origin: str = "motor name") -> str:
    available = motor_series(root)                # refuses two files that differ only in case
    by_key = {_normalise_variant(s): s for s in available}
    key = _normalise_variant(series)
    if key not in by_key:
        raise ParameterError(f"{shown(origin)}: unknown motor series {short(series)} in {short(name)}; choose one of"
                             f" {', '.join(available)} in {display_name(_motors_dir(root))} (a motor is named"
                             f" SERIES-WINDING, e.g. {available[0] if available else '4490H'}-024B)")
    return by_key[key]


def resolve_motor(motor: str | None = None, data_dir: Path | str | None = None) -> tuple[str, str]:
    """``(series, winding)`` of a motor name, checked against ``data/motors/``.

    ``motor`` is ``SERIES-WINDING`` (``"4490H-024B"``; spaces and case do not
    matter), a bare winding of the default motor's series (``"024B"``), a bare
    series (``"3564K"``: its ``default_variant``), or ``None``: the
    environment variable ``NUTRUNNER_MOTOR`` if it is set, else
    ``course.yaml``'s ``default_motor``.  The winding itself is checked when
    the datasheet is read (:func:`load_motor`).

    A series may hold dashes (``data/motors/4490H-X.yaml``): a name that is a
    series as a whole is that bare series; any other name splits at its LAST
    dash (``4490H-X-024B`` is the winding ``024B`` of ``4490H-X``), which is
    why a winding's name may hold no dash.  Two datasheets whose names differ
    only in case (``4490h.yaml`` beside ``4490H.yaml``) are refused, naming both.

    Parameters
    ----------
    motor : str, optional
        The motor's name, in any of the forms above; ``None``: the course's motor.
    data_dir : path, optional
        Directory with ``motors/`` and ``course.yaml`` (default: the workbook's ``data/``).

    Returns
    -------
    tuple of str
        ``(series, winding)``: the series as its datasheet's file is named, the winding normalised
        (spaces removed, upper case).
    """
    root = _data_dir(data_dir)
    return _resolve(root, motor, _read(root, "course.yaml"))


def _resolve(root: Path, motor: str | None, course_file: _File) -> tuple[str, str]:
    course = course_file.model
    origin = "motor name"
    if motor is None:
        env = os.environ.get(MOTOR_ENV, "").strip()
        motor, origin = (env, MOTOR_ENV) if env else (course.default_motor, f"{course_file.name}: default_motor")
    text = str(motor).strip()
    if not text:
        raise ParameterError(f"{shown(origin)}: empty (name a motor like {course.default_motor})")
    default_series, _, _ = course.default_motor.rpartition("-")
    default_series = default_series or course.default_motor
    if _normalise_variant(text) in {_normalise_variant(s) for s in motor_series(root)}:
        series, winding = text, ""                # a bare series, dashes and all (4490H-X)
    elif "-" in text:
        series, _, winding = text.rpartition("-")     # SERIES-WINDING splits at the LAST dash
    else:
        series, winding = default_series, text
        origin = f"{origin} (a bare winding of {course_file.name}'s default series {default_series})"
    series = _series_lookup(root, series, text, origin)
    if not winding.strip():
        f = _read_motor(root, series)
        winding = f.model.default_variant or f.model.variants[0]
    return series, _normalise_variant(winding)


def motor_name(series: str, winding: str) -> str:
    """``'4490H-024B'``.

    Parameters
    ----------
    series : str
        The motor series (``"4490H"``), as :func:`motor_series` names it.
    winding : str
        The winding variant (``"024B"``).

    Returns
    -------
    str
        ``"SERIES-WINDING"``.
    """
    return f"{series}-{winding}"


def motor_variants(data_dir: Path | str | None = None, series: str | None = None) -> tuple[str, ...]:
    """Winding variants of one series (default: the default motor's), e.g. ``('024B', ...)``.

    Parameters
    ----------
    data_dir : path, optional
        Directory with ``motors/`` and ``course.yaml`` (default: the workbook's ``data/``).
    series : str, optional
        The series (spaces and case do not matter); ``None``: the series of the course's motor
        (:func:`resolve_motor` of ``None``).
    """
    root = _data_dir(data_dir)
    series = resolve_motor(None, root)[0] if series is None else _series_lookup(root, series, series)
    return tuple(_motor_variants(_read_motor(root, series)))


def available_motors(data_dir: Path | str | None = None) -> tuple[str, ...]:
    """Every motor of ``data/motors/`` by name, ``('3564K-012B', ..., '4490H-048B')``.

    Parameters
    ----------
    data_dir : path, optional
        Directory with ``motors/`` (default: the workbook's ``data/``).
    """
    root = _data_dir(data_dir)
    return tuple(motor_name(s, v) for s in motor_series(root)
                 for v in _motor_variants(_read_motor(root, s)))


def load_motor(variant: str | None = None, data_dir: Path | str | None = None) -> MotorParams:
    """Load one motor's datasheet column in SI.

    Parameters
    ----------
    variant : str, optional
        ``"SERIES-WINDING"`` (``"4490H-024B"``, ``"3564K-036B"``), a bare
        winding of the default series (``"024B"``), or ``None``: the course's
        motor (``NUTRUNNER_MOTOR``, else ``course.yaml``); spaces are ignored.
    data_dir : path, optional
        Directory with ``motors/`` and ``course.yaml`` (default: the workbook's ``data/``).
    """
    root = _data_dir(data_dir)
    series, winding = resolve_motor(variant, root)
    return _motor(_read_motor(root, series), winding, series)


def datasheet_table(variant: str | None = None, data_dir: Path | str | None = None) -> list[dict]:
    """Rows of the datasheet for display: key, symbol, printed value and unit, SI value.

    A row the sheet does not print has ``printed`` and ``si`` ``None`` and
    ``unit`` ``"not printed"``.

    Parameters
    ----------
    variant : str, optional
        The motor, as :func:`load_motor` takes it (``"4490H-024B"``, ``"024B"``, ``None``: the course's motor).
    data_dir : path, optional
        Directory with ``motors/`` and ``course.yaml`` (default: the workbook's ``data/``).

    Returns
    -------
    list of dict
        One dict a row of :data:`_MOTOR_ROWS`, with the keys ``key``, ``row`` (the datasheet's row number),
        ``symbol``, ``printed`` (the value as printed), ``unit`` (the printed unit), ``si`` (the value in SI)
        and ``si_unit``.  An optional row the winding leaves out is skipped.
    """
    root = _data_dir(data_dir)
    series, winding = resolve_motor(variant, root)
    f = _read_motor(root, series)
    motor = _motor(f, winding, series)
    out = []
    for key, (attr, si_unit) in _MOTOR_ROWS.items():
        row = f.raw["rows"].get(key)
        if row is None:
            out.append({"key": key, "row": None, "symbol": attr, "printed": None, "unit": "not printed",
                        "si": None, "si_unit": si_unit or "-"})
            continue
        if motor.variant not in row["values"]:
            continue                                 # an optional row this winding leaves out
        out.append({"key": key, "row": row.get("row"), "symbol": row.get("symbol", attr),
                    "printed": row["values"][motor.variant], "unit": row["unit"],
                    "si": getattr(motor, attr), "si_unit": si_unit or "-"})
    return out


# -- tasks: values, values derived from the motor, cross-field rules ---------------
_MOTOR_BY_KEY = QUANTITIES[MOTOR_FILE]["rows"]


def _task_value(f: _File, section: str, key: str, q: Quantity, motor: MotorParams,
                derived: dict) -> float | tuple:
    entry = getattr(getattr(f.model, section), key)
    where = f"{section}.{key}"
    if q.series:
        return tuple(quantity_to_si(v, entry.unit, q, f.name, f"{where}[{i}]")
                     for i, v in enumerate(entry.value))
    if not hasattr(entry, "from_"):
        return quantity_to_si(entry.value, entry.unit, q, f.name, where)
    ref = entry.from_
    source = _MOTOR_BY_KEY.get(ref.split(".", 1)[1])
    if source is None:
        raise ParameterError(f"{f.name}: {where}.from: {ref!r} is not a datasheet row"
                             f" (like 'motor.nominal_voltage')")
    if source.si_unit != q.si_unit:
        raise ParameterError(f"{f.name}: {where}.from: {ref!r} is {source.kind}, but {where} is"
                             f" {q.kind}")
    si = getattr(motor, source.attr)
    if si is None:
        row = ref.split(".", 1)[1]
        if row in OPTIONAL_MOTOR_ROWS:       # the sheet does not print it: so neither is this setting
            derived[where] = ref
            return None
        raise ParameterError(f"{f.name}: {where}.from: the datasheet of {motor.name} does not print"
                             f" {row}, which {where} takes")
    if not q.contains(si):
        raise ParameterError(f"{f.name}: {where}.from: {ref} = {si:.4g} {q.si_unit} is outside the"
                             f" range of {where}, {q.range_text()}")
    derived[where] = ref
    return si


def _check_tasks(name: str, tasks: dict, motor: MotorParams, tool: ToolSpec) -> None:
    """Cross-field rules of ``tasks.yaml``; each message names both fields."""
    lim = tasks["limits"]
    u_min, u_max = lim["voltage_min"], lim["voltage_max"]
    _require(u_min < u_max, f"{name}: limits.voltage_min: {u_min:g} V must be below"
                            f" limits.voltage_max = {u_max:g} V")
    for where in ("motor_step.voltage", "rundown_step.voltage", "clamping_open_loop.voltage"):
        section, key = where.split(".")
        u = tasks[section][key]
        _require(u_min <= u <= u_max, f"{name}: {where}: {u:g} V lies outside the supply limits"
                                      f" limits.voltage_min..limits.voltage_max = {u_min:g}..{u_max:g} V")
    n = tool.max_torque / motor.M_H
    stall = n * motor.kM * u_max / motor.R
    for where in ("clamping_control.target_torque", "stress_friction.target_torque_first",
                  "stress_friction.target_torque_final"):
        section, key = where.split(".")
        target = tasks[section][key]
        _require(math.isfinite(stall) and target < stall,
                 f"{name}: {where}: {target:g} N·m is not below the stall torque at the output,"
                 f" n·k_M·U_max/R = {stall:.4g} N·m (n = tool.max_torque/M_H = {n:.4g},"
                 f" U_max = limits.voltage_max = {u_max:g} V): the target can never be reached")
    rp = tasks["rundown_pi"]
    prof_t, prof_w = rp["profile_time"], rp["profile_speed"]
    _require(len(prof_t) == len(prof_w) and len(prof_t) >= 2,
             f"{name}: rundown_pi.profile_time: needs as many points as rundown_pi.profile_speed"
             f" ({len(prof_t)} against {len(prof_w)}), at least two")
    _require(all(b > a for a, b in zip(prof_t, prof_t[1:])),
             f"{name}: rundown_pi.profile_time: must increase strictly")


def _load_tasks(f: _File, motor: MotorParams, tool: ToolSpec):
    derived: dict[str, str] = {}
    tasks = {section: {key: _task_value(f, section, key, q, motor, derived) for key, q in keys.items()}
             for section, keys in QUANTITIES["tasks.yaml"].items()}
    _check_tasks(f.name, tasks, motor, tool)
    frozen = MappingProxyType({s: MappingProxyType(v) for s, v in tasks.items()})
    return frozen, MappingProxyType(derived)


def _check_other_files(files: dict[str, _File], tool: ToolSpec, screw: ScrewParams) -> None:
    t, s = files["tool.yaml"].name, files["screw.yaml"].name
    _require(tool.min_torque < tool.max_torque,
             f"{t}: values.min_torque: {tool.min_torque:g} N·m must be below values.max_torque ="
             f" {tool.max_torque:g} N·m")
    _require(screw.sigma_yield <= screw.sigma_fract,
             f"{s}: values.yield_strength: {screw.sigma_yield / 1e6:g} MPa must not exceed"
             f" values.fracture_strength = {screw.sigma_fract / 1e6:g} MPa")


#: How far the OCV table's first and last state of charge may lie from 0 and 100 % [-]:
#: the pack model holds the voltage flat beyond the table, which is harmless over one
#: percent of the charge, but over 50 % (a table of 50..100 %) it overstates the charge.
OCV_END_TOLERANCE = 0.01


def _check_battery(name: str, b: BatteryParams) -> None:
    """The pack's OCV table: as many voltages as states of charge, rising, covering 0..100 %
    (within :data:`OCV_END_TOLERANCE`), cut-off below it."""
    soc, ocv = b.ocv_soc, b.ocv_cell_voltage
    _require(len(soc) == len(ocv) and len(soc) >= 2,
             f"{name}: values.ocv_state_of_charge: needs as many points as values.ocv_cell_voltage"
             f" ({len(soc)} against {len(ocv)}), at least two")
    _require(all(y > x for x, y in zip(soc, soc[1:])),
             f"{name}: values.ocv_state_of_charge: must increase strictly")
    _require(all(y >= x for x, y in zip(ocv, ocv[1:])),
             f"{name}: values.ocv_cell_voltage: must not fall as the state of charge rises")
    _require(soc[0] <= OCV_END_TOLERANCE and soc[-1] >= 1 - OCV_END_TOLERANCE,
             f"{name}: values.ocv_state_of_charge: the table covers {100 * soc[0]:g}..{100 * soc[-1]:g} %;"
             f" it must cover 0..100 % (its ends within {100 * OCV_END_TOLERANCE:g} % of them): outside"
             " the table the voltage would be held flat and the charge misstated")
    _require(b.cell_cutoff_voltage < ocv[-1],
             f"{name}: values.cell_cutoff_voltage: {b.cell_cutoff_voltage:g} V must be below the"
             f" full cell's open-circuit voltage, {ocv[-1]:g} V")
    _require(float(b.cells_in_series).is_integer(),
             f"{name}: values.cells_in_series: must be a whole number of cells, got {b.cells_in_series:g}")


# -- report_results.yaml ------------------------------------------------------------
_FORMAT_SPEC = r"(?:.?[<>=^])?[+\- ]?z?#?0?\d{0,3}[,_]?(?:\.\d{1,2})?[bcdeEfFgGnosxX%]?"


def _check_template(text: str, name: str, where: str) -> None:
    """A note template may use only plain names of EXPLANATION_FIELDS with a standard spec."""
    try:
        parts = list(string.Formatter().parse(text))
    except ValueError as exc:
        raise ParameterError(f"{name}: {where}: not a valid template: {exc}") from None
    for _, field_name, spec, conversion in parts:
        if field_name is None:
            continue
        if conversion is not None or not field_name.isidentifier() or field_name not in EXPLANATION_FIELDS:
            raise ParameterError(
                f"{name}: {where}: the field {short('{' + field_name + ('!' + conversion if conversion else '') + '}')}"
                " is not allowed: use a plain name of EXPLANATION_FIELDS such as {workbook:.3g}")
        if not re.fullmatch(_FORMAT_SPEC, spec or ""):
            raise ParameterError(f"{name}: {where}: the format spec {short(spec)} of {{{field_name}}}"
                                 " is not a standard one (like '.2f' or '.3g')")


def _convertible(unit: str, other: str, name: str, where: str) -> None:
    try:
        a, b = parse_unit(unit or "dimensionless"), parse_unit(other or "dimensionless")
    except UnitError as exc:
        raise ParameterError(f"{name}: {where}: unknown unit: {exc}") from None
    if a.dimensionality != b.dimensionality or a.angle != b.angle:
        raise ParameterError(f"{name}: {where}: {unit!r} cannot show a value in {other!r}"
                             " (another dimension, or an angle pint would drop)")


def _results(f: _File) -> Mapping[str, ReportResult]:
    out = {}
    for key, e in f.model.results.items():
        where = f"results.{key}"
        _convertible(e.si_unit, e.si_unit, f.name, f"{where}.si_unit")
        _convertible(e.unit, e.si_unit, f.name, f"{where}.unit")
        display = e.display_unit if e.display_unit is not None else e.unit
        _convertible(display, e.si_unit, f.name, f"{where}.display_unit")
        value = _report_value(e.value, e.unit, e.si_unit, f.name, f"{where}.value")
        if e.tolerance is not None:
            note = e.tolerance_note
            _require(isinstance(note, str) and bool(note.strip()),
                     f"{f.name}: {where}.tolerance_note: a stated {where}.tolerance needs a reason"
                     " (the default is the report's printed precision)")
            tol, tol_note = float(e.tolerance), " ".join(note.split())
        else:
            tol, tol_note = printed_half_unit(f.printed["results"][key]["value"]), ""
        _check_template(e.explanation, f.name, f"{where}.explanation")
        out[str(key)] = ReportResult(
            key=str(key), section=e.section, figure=e.figure, quantity=e.quantity,
            printed=float(e.value), unit=e.unit, display_unit=display, si_unit=e.si_unit,
            value=value, tolerance=tol, description=e.description,
            explanation=e.explanation.strip(), comparison=e.comparison, tolerance_note=tol_note)
    return MappingProxyType(out)


def _report_value(value: float, unit: str, si_unit: str, name: str, where: str) -> float:
    si = to_si(value, unit or "dimensionless", si_unit or "dimensionless")
    _require(math.isfinite(si), f"{name}: {where}: {value:g} {unit} is not finite in SI")
    return float(si)


def load_report_results(data_dir: Path | str | None = None) -> Mapping[str, ReportResult]:
    """Read ``report_results.yaml``: every numeric result the report states.

    Parameters
    ----------
    data_dir : path, optional
        Directory with ``report_results.yaml`` (default: the workbook's ``data/``).

    Returns
    -------
    Mapping of str to ReportResult
        The results by key, their values in SI.
    """
    return _results(_read(_data_dir(data_dir), "report_results.yaml"))


@dataclass(frozen=True)
class ValuesFile(_Pickles):
    """A plain data file (:data:`schema.VALUE_FILES`) in SI floats.

    ``values[section][attr]`` is the SI value; ``notes[section][attr]`` the
    note written beside it; ``source`` the file's source line; ``name`` how
    messages name the file.
    """

    name: str
    source: str
    values: Mapping[str, Mapping[str, float]]
    notes: Mapping[str, Mapping[str, str]]

    def section(self, name: str) -> Mapping[str, float]:
        """One section of the file, its values in SI.

        Parameters
        ----------
        name : str
            A section of the file (a top-level key, e.g. ``"values"``).

        Returns
        -------
        Mapping of str to float
            ``values[name]``: the section's values in SI, by attribute.
        """
        return self.values[name]


def load_values(fname: str, data_dir: Path | str | None = None) -> ValuesFile:
    """Read one plain data file of :data:`schema.VALUE_FILES` on its own.

    Checked against its schema, converted to SI with its physical range
    checked, and its cross-file rules applied (``operator.yaml``'s battery
    against ``tool.yaml``'s mass).  Read anew at every call: a model gets
    these values from :func:`load_parameters` (``Parameters.drive``,
    ``.operator``, ``.joints``), loaded once with every other file.

    Parameters
    ----------
    fname : str
        ``"drive.yaml"``, ``"operator.yaml"``, ``"joints.yaml"`` or ``"thread_M8.yaml"``.
    data_dir : path, optional
        Parameter directory (default, ``None``: the workbook's ``data/``).

    Returns
    -------
    ValuesFile
        The file's sections in SI floats.

    Raises
    ------
    ParameterError
        One line: the file, the key and what is wrong.
    """
    if fname not in VALUE_FILES:
        raise ParameterError(f"load_values: {fname!r} is not one of {', '.join(VALUE_FILES)}")
    root = _data_dir(data_dir)
    out = _values_file(_read(root, fname), fname)
    if fname == "operator.yaml":
        tool = _read(root, "tool.yaml")
        _check_operator(out, tool.name, _values(tool, "values", QUANTITIES["tool.yaml"]["values"])["mass"])
    return out


#: Values of ``drive.yaml``'s ``digital`` section that count something: whole numbers.
WHOLE_DRIVE_VALUES = ("current_samples_per_period", "speed_divider", "computation_delay_periods",
                      "encoder_counts", "current_adc_bits")


def _values_file(f: _File, fname: str) -> ValuesFile:
    """A checked plain data file ``fname`` (of :data:`schema.VALUE_FILES`) in SI, with its notes."""
    values = {sec: MappingProxyType(_values(f, sec, spec)) for sec, spec in QUANTITIES[fname].items()}
    if fname == "drive.yaml":
        for key in WHOLE_DRIVE_VALUES:
            v = values["digital"][key]
            _require(float(v).is_integer(), f"{f.name}: digital.{key}: {v:g} must be a whole number (it counts"
                                            " periods, counts or bits)")
    notes = {sec: MappingProxyType({q.attr: (getattr(getattr(f.model, sec), k).note or "")
                                    for k, q in spec.items()})
             for sec, spec in QUANTITIES[fname].items()}
    return ValuesFile(name=f.name, source=" ".join(f.model.source.split()),
                      values=MappingProxyType(values), notes=MappingProxyType(notes))


def _check_operator(operator: ValuesFile, tool_name: str, tool_mass: float) -> None:
    """``operator.yaml``'s battery is part of the tool: its mass lies below the tool's (``tool.yaml``)."""
    v = operator.section("values")
    _require(v["battery_mass"] < tool_mass,
             f"{operator.name}: values.battery_mass: {v['battery_mass']:g} kg must lie below the tool's mass,"
             f" {tool_name}: values.mass = {tool_mass:g} kg (the battery is part of the tool)")


_FILES = ("course.yaml", "drivetrain.yaml", "screw.yaml", "battery.yaml", "tool.yaml",
          "tasks.yaml", "report_results.yaml", "materials.yaml", "drive.yaml", "operator.yaml", "joints.yaml")


def load_parameters(variant: str | None = None, data_dir: Path | str | None = None) -> Parameters:
    """Load every file of ``data/`` for one motor.

    Every file is read once, checked against its schema (:mod:`.schema`),
    converted to SI with its physical range checked, and the cross-field
    rules are applied, all before anything is computed.  Task values written
    as ``{from: motor.nominal_voltage}`` take the selected winding's value and
    are listed in ``Parameters.derived``; a value written as a number is used
    as stated.

    Parameters
    ----------
    variant : str, optional
        The motor, ``"SERIES-WINDING"`` (``"4490H-024B"``, ``"3564K-036B"``) or a
        bare winding of the default series (``"036B"``).  ``None`` (default):
        the environment variable ``NUTRUNNER_MOTOR`` if set, else
        ``course.yaml``'s ``default_motor``.
    data_dir : path, optional
        Parameter directory (default, ``None``: the workbook's ``data/``;
        an empty string is an error).

    Returns
    -------
    Parameters
        Frozen parameter objects in SI floats.

    Raises
    ------
    ParameterError
        One line: the file, the key and what is wrong.
    """
    root = _data_dir(data_dir)
    files = {fname: _read(root, fname) for fname in _FILES}
    series, winding = _resolve(root, variant, files["course.yaml"])
    motor_file = _read_motor(root, series)
    motor = _motor(motor_file, winding, series)
    blocks = {fname: _values(files[fname], "values", QUANTITIES[fname]["values"])
              for fname in ("drivetrain.yaml", "screw.yaml", "battery.yaml", "tool.yaml", "materials.yaml")}
    drivetrain = _drivetrain(files["drivetrain.yaml"], blocks["drivetrain.yaml"], motor)
    tool = ToolSpec(**blocks["tool.yaml"])
    screw = ScrewParams(**blocks["screw.yaml"])
    _check_other_files(files, tool, screw)
    battery = BatteryParams(**blocks["battery.yaml"])
    _check_battery(files["battery.yaml"].name, battery)
    tasks, derived = _load_tasks(files["tasks.yaml"], motor, tool)
    drive, operator, joints = (_values_file(files[f], f) for f in ("drive.yaml", "operator.yaml", "joints.yaml"))
    _check_operator(operator, files["tool.yaml"].name, tool.mass)
    program = _default_program(root, joints)
    sources = {fname: " ".join(f.model.source.split()) for fname, f in files.items()
               if fname not in ("report_results.yaml", "course.yaml", "drive.yaml", "operator.yaml", "joints.yaml")}
    sources[f"motors/{series}.yaml"] = " ".join(motor_file.model.source.split())
    return Parameters(
        motor=motor,
        drivetrain=drivetrain,
        screw=screw,
        battery=battery,
        tool=tool,
        tasks=tasks,
        report=_results(files["report_results.yaml"]),
        data_dir=root,
        sources=MappingProxyType(sources),
        derived=derived,
        report_motor=_report_motor(files["course.yaml"], root, series, motor_file),
        materials=MaterialParams(**blocks["materials.yaml"]),
        drive=drive,
        operator=operator,
        joints=joints,
        program=program,
    )


def _default_program(root: Path, joints: ValuesFile):
    """The default program, read and checked; the ISO joints' prevailing torque lies below its target."""
    from .programs import DEFAULT_PROGRAM_FILE, read_program  # programs builds on this module

    prog = read_program(root / DEFAULT_PROGRAM_FILE)
    target = prog.final.target_torque
    for key in ("hard", "soft"):
        prevailing = joints.section(key)["prevailing_torque"]
        _require(target is not None and prevailing < target,
                 f"{joints.name}: {key}.prevailing_torque: {prevailing:.4g} N m must lie below the default"
                 f" program's target torque, {prog.file}: steps[{len(prog.steps) - 1}].target_torque ="
                 f" {target if target is None else format(target, '.4g')} N m (check both values and their units)")
    return prog


# -- thread_M8.yaml: the bolt of notebook 15 (VDI 2230) -------------------------------
@dataclass(frozen=True)
class ThreadParams:
    """Metric thread and head of one bolt, in SI: ``d``, ``P``, ``d2``, ``d3`` [m]
    (nominal, pitch, pitch and minor diameter, as tabulated), ``A_s``, ``A_d3``
    [m^2] (stress and minor-diameter area, as tabulated), ``flank_angle`` [rad],
    ``d_W`` (head bearing face) and ``d_h`` (clearance hole) [m]."""

    d: float
    P: float
    d2: float
    d3: float
    A_s: float
    A_d3: float
    flank_angle: float
    d_W: float
    d_h: float


@dataclass(frozen=True)
class BoltGrade:
    """Strength class: ``R_p02``, ``R_m`` [Pa] and the hardening modulus ``E_t`` [Pa]
    of a bilinear law above R_p0.2 (a stated assumption)."""

    R_p02: float
    R_m: float
    E_t: float


@dataclass(frozen=True)
class BoltResilience:
    """VDI 2230 substitute lengths over ``d`` of the head, the engaged thread and the
    nut [-], and the loaded free thread length ``free_thread_length`` [m]."""

    head_ratio: float
    engaged_ratio: float
    nut_ratio: float
    free_thread_length: float


@dataclass(frozen=True)
class BoltParams(_Pickles):
    """Everything ``thread_M8.yaml`` holds, in SI floats; ``nu`` is the assembly
    utilisation [-]; ``published`` maps each published value's key to SI."""

    thread: ThreadParams
    grade: BoltGrade
    resilience: BoltResilience
    nu: float
    published: Mapping[str, float]
    source: str = field(compare=False, default="")


def _check_bolt(name: str, t: ThreadParams, g: BoltGrade) -> None:
    """Cross-field rules of ``thread_M8.yaml``; each message names both fields."""
    _require(t.d3 < t.d2 < t.d, f"{name}: thread.pitch_diameter: d_3 < d_2 < d must hold, got"
                                f" {t.d3 * 1e3:g} mm, {t.d2 * 1e3:g} mm, {t.d * 1e3:g} mm")
    _require(t.P < t.d, f"{name}: thread.pitch: {t.P * 1e3:g} mm must be below thread.nominal_diameter ="
                        f" {t.d * 1e3:g} mm")
    _require(t.d < t.d_h < t.d_W, f"{name}: head.hole_diameter: d < d_h < d_W must hold, got"
                                  f" {t.d * 1e3:g} mm, {t.d_h * 1e3:g} mm, {t.d_W * 1e3:g} mm")
    _require(t.A_d3 < t.A_s < math.pi * t.d ** 2 / 4,
             f"{name}: thread.stress_area: A_d3 < A_s < pi d^2/4 must hold, got {t.A_d3 * 1e6:g} mm^2,"
             f" {t.A_s * 1e6:g} mm^2, {math.pi * t.d ** 2 / 4 * 1e6:.4g} mm^2")
    _require(g.R_p02 <= g.R_m, f"{name}: grade.yield_strength: {g.R_p02 / 1e6:g} MPa must not exceed"
                               f" grade.tensile_strength = {g.R_m / 1e6:g} MPa")


def load_bolt(data_dir: Path | str | None = None) -> BoltParams:
    """Load ``thread_M8.yaml`` (the bolt of notebook 15) in SI.

    Parameters
    ----------
    data_dir : path, optional
        Parameter directory (default, ``None``: the workbook's ``data/``).

    Raises
    ------
    ParameterError
        One line: the file, the key and what is wrong.
    """
    fname = "thread_M8.yaml"
    f = _read(_data_dir(data_dir), fname)
    spec = QUANTITIES[fname]
    v = {section: _values(f, section, keys) for section, keys in spec.items()}
    thread = ThreadParams(**v["thread"], **v["head"])
    grade = BoltGrade(**v["grade"])
    _check_bolt(f.name, thread, grade)
    return BoltParams(thread=thread, grade=grade, resilience=BoltResilience(**v["resilience"]),
                      nu=v["assembly"]["nu"], published=MappingProxyType(dict(v["published"])),
                      source=" ".join(f.model.source.split()))


# -- capability.yaml (notebook 16) -------------------------------------------------
__all__ += ["CapabilityParams", "load_capability"]


@dataclass(frozen=True)
class CapabilityParams(_Pickles):
    """The Monte-Carlo capability study, in SI.

    ``friction``: ``thread_mean``, ``thread_std``, ``thread_min``, ``thread_max``
    and the same for ``head`` [-] (truncated normal draws of mu_G and mu_K);
    ``tool``: ``delay_min``, ``delay_max`` [s] (uniform shut-off delay),
    ``transducer_std`` [-] (relative, normal); ``requirement``:
    ``torque_tolerance`` [-] (USL, LSL = target (1 +/- tol)), ``min_preload``
    [N], ``cm_min``, ``cmk_min`` [-]; ``study``: ``tightenings_per_joint``,
    ``notebook_joints`` (whole numbers); ``m8``: ``snug_torque`` [N m],
    ``yield_ratio`` [-].  Each a read-only mapping of floats (counts are ints).
    """

    friction: Mapping[str, float]
    tool: Mapping[str, float]
    requirement: Mapping[str, float]
    study: Mapping[str, int]
    m8: Mapping[str, float]
    source: str = field(compare=False, default="")


def _check_capability(name: str, v: dict) -> None:
    """Cross-field rules of ``capability.yaml``; each message names both fields."""
    fr = v["friction"]
    for part in ("thread", "head"):
        lo, mean, hi = fr[f"{part}_min"], fr[f"{part}_mean"], fr[f"{part}_max"]
        _require(lo < hi, f"{name}: friction.{part}_min: {lo:g} must be below friction.{part}_max = {hi:g}")
        _require(lo <= mean <= hi, f"{name}: friction.{part}_mean: {mean:g} lies outside"
                                   f" friction.{part}_min..friction.{part}_max = {lo:g}..{hi:g}")
    tool = v["tool"]
    _require(tool["delay_min"] <= tool["delay_max"],
             f"{name}: tool.delay_min: {1e3 * tool['delay_min']:g} ms must not exceed tool.delay_max ="
             f" {1e3 * tool['delay_max']:g} ms")
    for key, n in v["study"].items():
        _require(float(n).is_integer(), f"{name}: study.{key}: {n:g} is not a whole number of tightenings")


def load_capability(data_dir: Path | str | None = None) -> CapabilityParams:
    """Read ``capability.yaml``: the scatter of friction and tool, the tolerance, the study sizes.

    Parameters
    ----------
    data_dir : path, optional
        Directory with ``capability.yaml`` (default: the workbook's ``data/``).

    Returns
    -------
    CapabilityParams
        The file's sections in SI; the study sizes as ints.

    Raises
    ------
    ParameterError
        One line: the file, the key and what is wrong.
    """
    f = _read(_data_dir(data_dir), "capability.yaml")
    v = {section: _values(f, section, spec) for section, spec in QUANTITIES["capability.yaml"].items()}
    _check_capability(f.name, v)
    v["study"] = {k: int(n) for k, n in v["study"].items()}
    return CapabilityParams(**{k: MappingProxyType(d) for k, d in v.items()},
                            source=" ".join(f.model.source.split()))


def _report_motor(f: _File, root: Path, series: str, motor_file: _File) -> str:
    """``course.yaml``'s ``report_motor``, checked: its series and winding exist."""
    rep_series, winding = _resolve(root, f.model.report_motor, f)
    sheet = motor_file if rep_series == series else _read_motor(root, rep_series)
    variants = _motor_variants(sheet)
    _require(winding in variants, f"{f.name}: report_motor: {f.model.report_motor!r}: no winding {winding!r}"
                                  f" in {sheet.name} ({', '.join(variants)})")
    return motor_name(rep_series, winding)


def _drivetrain(f: _File, values: dict, motor: MotorParams) -> DrivetrainParams:
    """The drivetrain with ``J1`` = the motor's rotor + the gears' share."""
    share = values["J1_report"] - values["J_rotor_report"]
    _require(share >= 0, f"{f.name}: values.rotor_inertia_in_input_inertia:"
                         f" {values['J_rotor_report']:.4g} kg m^2 exceeds values.input_inertia ="
                         f" {values['J1_report']:.4g} kg m^2 (the rotor is part of J_1)")
    return DrivetrainParams(J1=motor.J + share, **values)
