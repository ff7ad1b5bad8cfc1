"""Tightening programs as data: the file's declared shape, its reading into SI, its checks (notebook 14).

The program file and its steps, as :mod:`nutrunner_helpers.models.program`
describes them.  :func:`read_program` reads one through the guarded reader
(:func:`.schema.read_yaml`) and the validation layer
(:func:`.schema.validate_model`, :func:`.parameters.quantity_to_si`), and
:func:`program_problems` lists what is wrong with a program as a whole.  A
step's ``speed_ratio`` is turned into a speed for one motor by
:func:`nutrunner_helpers.models.program.load_program`, which sits above
(it computes with the drivetrain).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Annotated, Literal, Optional

from pydantic import ConfigDict, Field, StringConstraints, create_model

from .parameters import DATA_DIR, quantity_to_si
from .schema import (
    PROGRAM_QUANTITIES as _QUANTITIES,
    ParameterError,
    Source,
    ValueEntry,
    display_name,
    read_yaml,
    validate_model,
)

__all__ = ["Step", "Measurement", "Brake", "Program", "UNTIL", "read_program", "DEFAULT_PROGRAM", "DEFAULT_PROGRAM_FILE",
           "DEFAULT_TORQUE_TOLERANCE", "MAX_STEPS", "MAX_DELAY_PERIODS", "MAX_DELAY", "MAX_STEP_TIME",
           "MAX_BRAKE_TIME", "SAMPLE_RATE_RANGE", "torque_window", "angle_window", "program_problems", "shown"]

#: The stop conditions a step may have.
UNTIL = ("snug", "target_torque", "angle", "yield")
#: The program used when none is named.
DEFAULT_PROGRAM_FILE = "programs/two_step.yaml"
#: The default program of the workbook's data folder (``Parameters.program`` is the one of its own folder).
DEFAULT_PROGRAM = DATA_DIR / DEFAULT_PROGRAM_FILE

#: Torque window of the final step when the file gives no ``torque_min``/``torque_max``:
#: the target +- 10 %.  ASSUMPTION: a common specification of a tightening of this class
#: (the same +-10 % as the capability study's ``torque_tolerance`` in data/capability.yaml;
#: tool controllers such as the Atlas Copco PF6000 set such a window per program; ISO 5393
#: only states the tool's scatter, not a window).
DEFAULT_TORQUE_TOLERANCE = 0.10
#: Most steps a program may have (ASSUMPTION: multi-step controllers offer a handful;
#: rundown, snug, a few intermediate and a final step fit in 8).
MAX_STEPS = 8
#: Largest shut-off delay, in sample periods of the transducer and in seconds [s]
#: (ASSUMPTION: a controller acts within a few samples; 10 of them, and at most 10 ms,
#: is already a slow one).
MAX_DELAY_PERIODS = 10
MAX_DELAY = 10e-3
#: Longest ``max_time`` of one step and longest brake [s] (ASSUMPTION: a hand-held
#: tightening takes seconds, not minutes; the bound also keeps every run short).
MAX_STEP_TIME = 60.0
MAX_BRAKE_TIME = 2.0
#: Sample rates a torque transducer may have [1/s] (ASSUMPTION: 100 Hz to 1 MHz).
SAMPLE_RATE_RANGE = (100.0, 1e6)

_NEEDS = {"snug": ("snug_torque", "snug_gradient"), "target_torque": ("target_torque",),
          "angle": ("angle",), "yield": ("yield_ratio",)}


@dataclass(frozen=True)
class Step:
    """One step of a program, in SI: speeds [rad/s] at the output, torques [N m],
    angles [rad] (from snug), times [s]; ``None`` where a limit is not set."""

    name: str
    until: str
    speed: float
    max_time: float
    speed_ratio: Optional[float] = None
    snug_torque: Optional[float] = None
    snug_gradient: Optional[float] = None
    gradient_arm_angle: float = 0.0
    target_torque: Optional[float] = None
    angle: Optional[float] = None
    yield_ratio: Optional[float] = None
    torque_limit: Optional[float] = None
    angle_min: Optional[float] = None
    angle_max: Optional[float] = None
    torque_min: Optional[float] = None
    torque_max: Optional[float] = None


def torque_window(step: Step) -> tuple:
    """The torque window ``(low, high)`` [N m] of a step's reported torque.

    ``torque_min``/``torque_max`` where the file gives them; where it does
    not, the target torque times ``1 -+`` :data:`DEFAULT_TORQUE_TOLERANCE`
    (``None`` on a side without either: a step without a target has no
    default window).

    Parameters
    ----------
    step : Step
        The step, its torques in SI [N m].

    Returns
    -------
    tuple
        ``(low, high)`` [N m], each a float or ``None`` (no bound on that side).
    """
    t = step.target_torque
    lo = step.torque_min if step.torque_min is not None else (
        None if t is None else t * (1 - DEFAULT_TORQUE_TOLERANCE))
    hi = step.torque_max if step.torque_max is not None else (
        None if t is None else t * (1 + DEFAULT_TORQUE_TOLERANCE))
    return lo, hi


def angle_window(step: Step) -> tuple:
    """The angle window ``(angle_min, angle_max)`` [rad] from snug (``None``: no bound).

    Parameters
    ----------
    step : Step
        The step, its angles in SI [rad] from snug.
    """
    return step.angle_min, step.angle_max


def shown(name) -> str:
    """A name from data as messages print it: as is when every character prints,
    else escaped the way ``repr`` escapes it (so no escape sequence reaches a terminal).

    Parameters
    ----------
    name : object
        A name from data (a program's or a step's); shown as its ``str``.
    """
    text = str(name)
    return text if text.isprintable() else repr(text)


@dataclass(frozen=True)
class Measurement:
    """The torque transducer: ``sample_rate`` [1/s], first-order ``filter_time``
    [s] (0: none), processing ``delay`` [s] from the deciding sample to the action."""

    sample_rate: float
    filter_time: float
    delay: float

    @property
    def period(self) -> float:
        return 1.0 / self.sample_rate


@dataclass(frozen=True)
class Brake:
    """``mode`` "short_circuit" (bridge shorts the motor: u = 0) or "active"
    (speed reference 0 through the cascade); ``duration`` [s]."""

    mode: str
    duration: float


@dataclass(frozen=True)
class Program:
    name: str
    steps: tuple
    measurement: Measurement
    brake: Brake
    source: str = ""
    file: str = ""

    @property
    def final(self) -> Step:
        """The last step (the one that shuts off)."""
        return self.steps[-1]

    def with_final(self, **changes) -> "Program":
        """A copy with the last step changed (``speed=...``, ``target_torque=...``)."""
        return replace(self, steps=self.steps[:-1] + (replace(self.final, **changes),))

    def with_step(self, name: str, **changes) -> "Program":
        """A copy with the step ``name`` changed.

        Parameters
        ----------
        name : str
            The name of the step to change.
        **changes
            New values of :class:`Step`'s fields, in SI (``target_torque=12.0`` [N m]).

        Returns
        -------
        Program
            A new program; this one is unchanged.

        Raises
        ------
        ValueError
            The program has no step ``name``.
        """
        names = [s.name for s in self.steps]
        if name not in names:
            raise ValueError(f"program {self.name!r} has no step {name!r} (steps: {', '.join(names)})")
        return replace(self, steps=tuple(replace(s, **changes) if s.name == name else s for s in self.steps))


# -- the file's declared shape ----------------------------------------------------
_STRICT = ConfigDict(extra="forbid", strict=True, frozen=True)
_Name = Annotated[str, StringConstraints(min_length=1, max_length=60)]


def _entries(section: str, required: tuple = ()) -> dict:
    return {k: ((ValueEntry, ...) if k in required else (Optional[ValueEntry], None))
            for k in _QUANTITIES[section]}


_StepModel = create_model("step", __config__=_STRICT, name=(_Name, ...),
                          until=(Literal[UNTIL], ...), **_entries("step", ("max_time",)))
_MeasModel = create_model("measurement", __config__=_STRICT,
                          **_entries("measurement", ("sample_rate", "filter_time", "delay")))
_BrakeModel = create_model("brake", __config__=_STRICT, mode=(Literal["short_circuit", "active"], ...),
                           **_entries("brake", ("duration",)))
_ProgramModel = create_model(
    "program", __config__=_STRICT, source=(Source, ...), name=(_Name, ...),
    measurement=(_MeasModel, ...), brake=(_BrakeModel, ...),
    steps=(Annotated[list[_StepModel], Field(min_length=1)], ...))


def _si(entry, section: str, key: str, name: str, where: str):
    if entry is None:
        return None
    return quantity_to_si(entry.value, entry.unit, _QUANTITIES[section][key], name, where)


def read_program(path: Path | str | None = None) -> Program:
    """Read and check a tightening program (default :data:`DEFAULT_PROGRAM`), for no motor yet.

    A step that gives its speed as ``speed_ratio`` has the speed ``nan``
    here: :func:`nutrunner_helpers.models.program.load_program` sets it for
    a motor and checks every speed against the supply.

    Parameters
    ----------
    path : path, optional
        The program's YAML file (default: ``data/programs/two_step.yaml``).

    Returns
    -------
    Program
        The program in SI.

    Raises
    ------
    ParameterError
        One line naming the file and the key: a missing stop condition, a
        negative speed, a unit of the wrong kind, two steps of one name, or
        the first problem of :func:`program_problems` (the program as a whole).
    """
    path = DEFAULT_PROGRAM if path is None else Path(path)
    name = display_name(path)
    raw = read_yaml(path)
    if isinstance(raw, dict) and isinstance(raw.get("steps"), list) and len(raw["steps"]) > MAX_STEPS:
        raise ParameterError(f"{name}: steps: {len(raw['steps'])} steps, at most {MAX_STEPS} "
                             "(a program is a rundown, a few intermediate steps and a final step)")
    doc = validate_model(_ProgramModel, raw, name)
    steps, seen = [], set()
    for i, s in enumerate(doc.steps):
        where = f"steps[{i}]"
        if s.name in seen:
            raise ParameterError(f"{name}: {where}.name: the step name {s.name!r} is used twice")
        seen.add(s.name)
        vals = {k: _si(getattr(s, k), "step", k, name, f"{where}.{k}") for k in _QUANTITIES["step"]}
        if (vals["speed"] is None) == (vals["speed_ratio"] is None):
            raise ParameterError(f"{name}: {where}.speed: give either speed (at the output) or speed_ratio "
                                 "(of the supply's no-load speed at the output), not both or neither")
        if vals["speed"] is None:
            vals["speed"] = math.nan             # set for the motor by _for_motor
        if not any(vals[k] is not None for k in _NEEDS[s.until]):
            raise ParameterError(f"{name}: {where}.until: '{s.until}' needs "
                                 f"{' or '.join(_NEEDS[s.until])}: the step has no stop condition")
        if vals["gradient_arm_angle"] is None:
            vals["gradient_arm_angle"] = 0.0
        if (s.until == "yield" or vals["snug_gradient"] is not None) and not vals["gradient_arm_angle"] > 0:
            raise ParameterError(f"{name}: {where}.gradient_arm_angle: a gradient step needs an arming "
                                 "angle above 0 (the drive settles after a step change)")
        steps.append(Step(name=s.name, until=s.until, **vals))
    m = doc.measurement
    meas = Measurement(**{k: _si(getattr(m, k), "measurement", k, name, f"measurement.{k}")
                          for k in _QUANTITIES["measurement"]})
    brake = Brake(mode=doc.brake.mode, duration=_si(doc.brake.duration, "brake", "duration", name,
                                                     "brake.duration"))
    prog = Program(name=doc.name, steps=tuple(steps), measurement=meas, brake=brake,
                   source=" ".join(doc.source.split()), file=name)
    problems = program_problems(prog)
    if problems:
        raise ParameterError(f"{name}: {problems[0]}")
    return prog



# -- the program as a whole ------------------------------------------------------------
def program_problems(prog: Program) -> list:
    """Every problem of a program as a whole, each one line ``"steps[i].key: why"``.

    Checked: printable names; at most :data:`MAX_STEPS` steps; a snug step
    only first and never last; the last step a shut-off; targets above the
    snug torque and rising from step to step (the final one highest); limits
    above the targets; windows with their low end below the high end and the
    target inside the torque window; a torque window only on the final step;
    angle windows and ``until: angle`` only after a snug step; step times
    up to :data:`MAX_STEP_TIME`; and a sensible transducer (see
    :func:`_measurement_problems`).  An empty list: the program is sound.

    Parameters
    ----------
    prog : Program
        The program, in SI, as :func:`load_program` builds it.

    Returns
    -------
    list of str
        The problems, in the order checked.
    """
    out = _name_problems(prog)
    if len(prog.steps) > MAX_STEPS:
        out.append(f"steps: {len(prog.steps)} steps, at most {MAX_STEPS}")
    out += _order_problems(prog.steps)
    out += _target_problems(prog.steps)
    for i, s in enumerate(prog.steps):
        out += [f"steps[{i}].{p}" for p in _step_problems(s, i == len(prog.steps) - 1)]
    out += _measurement_problems(prog.measurement)
    if not 0 < prog.brake.duration <= MAX_BRAKE_TIME:
        out.append(f"brake.duration: {prog.brake.duration:.4g} s, must lie in (0, {MAX_BRAKE_TIME:g}] s")
    return out


def _name_problems(prog: Program) -> list:
    out = []
    if not str(prog.name).isprintable():
        out.append(f"name: the program name {prog.name!r} holds characters that do not print "
                   "(escapes, line breaks); use plain text")
    for i, s in enumerate(prog.steps):
        if not str(s.name).isprintable():
            out.append(f"steps[{i}].name: the step name {s.name!r} holds characters that do not print "
                       "(escapes, line breaks); use plain text")
    return out


def _order_problems(steps) -> list:
    out, last = [], len(steps) - 1
    if steps[last].until == "snug":
        out.append(f"steps[{last}].until: the last step must shut off (target_torque, angle or yield), "
                   "not stop at snug")
    for i, s in enumerate(steps[1:], 1):
        if s.until == "snug":
            out.append(f"steps[{i}].until: only the first step may stop at snug")
    has_snug = steps[0].until == "snug"
    for i, s in enumerate(steps):
        if has_snug and i == 0:
            continue                      # the snug step's own window is measured from the step's start
        for key in ("angle_min", "angle_max", "angle"):
            if getattr(s, key) is not None and not has_snug:
                out.append(f"steps[{i}].{key}: an angle is measured from snug, and the program has no "
                           "snug step (add a first step with until: snug)")
    for i, s in enumerate(steps[:-1]):
        for key in ("torque_min", "torque_max"):
            if getattr(s, key) is not None:
                out.append(f"steps[{i}].{key}: only the final step carries the torque window")
    return out


def _target_problems(steps) -> list:
    """Targets above snug and rising; angle targets rising."""
    out = []
    snug = steps[0].snug_torque if steps[0].until == "snug" else None
    prev_t, prev_a = (snug, "the snug torque of steps[0]"), None
    for i, s in enumerate(steps):
        if s.target_torque is not None and prev_t[0] is not None and not s.target_torque > prev_t[0]:
            out.append(f"steps[{i}].target_torque: {s.target_torque:.4g} N m is not above "
                       f"{prev_t[0]:.4g} N m, {prev_t[1]}")
        if s.target_torque is not None and s.until == "target_torque":
            prev_t = (s.target_torque, f"the target of steps[{i}]")
        if s.until == "angle" and s.angle is not None:
            if prev_a is not None and not s.angle > prev_a[0]:
                out.append(f"steps[{i}].angle: {math.degrees(s.angle):.4g} degrees from snug is not above "
                           f"{math.degrees(prev_a[0]):.4g} degrees, the angle of steps[{prev_a[1]}]")
            prev_a = (s.angle, i)
    return out


def _step_problems(s: Step, final: bool) -> list:
    """One step's own limits, as ``"key: why"``."""
    out = []
    if not s.max_time <= MAX_STEP_TIME:
        out.append(f"max_time: {s.max_time:.4g} s, at most {MAX_STEP_TIME:g} s for one step")
    if s.angle_min is not None and s.angle_max is not None and not s.angle_min < s.angle_max:
        out.append("angle_min: must lie below angle_max")
    if s.torque_min is not None and s.torque_max is not None and not s.torque_min < s.torque_max:
        out.append("torque_min: must lie below torque_max")
    if s.until == "angle" and s.angle is not None:
        if s.angle_max is not None and not s.angle < s.angle_max:
            out.append("angle: the step's angle must lie below its angle_max")
        if s.angle_min is not None and not s.angle > s.angle_min:
            out.append("angle: the step's angle must lie above its angle_min")
    for ref in ("snug_torque", "target_torque"):
        v = getattr(s, ref)
        if s.torque_limit is not None and v is not None and not s.torque_limit > v:
            out.append(f"torque_limit: {s.torque_limit:.4g} N m must lie above {ref} {v:.4g} N m")
    if final and s.target_torque is not None:
        lo, hi = torque_window(s)
        if not lo <= s.target_torque:
            out.append(f"torque_min: {lo:.4g} N m lies above the target {s.target_torque:.4g} N m")
        if not s.target_torque <= hi:
            out.append(f"torque_max: {hi:.4g} N m lies below the target {s.target_torque:.4g} N m")
    return out


def _measurement_problems(m: Measurement) -> list:
    """A transducer a controller could have: rate in :data:`SAMPLE_RATE_RANGE`, a delay of at
    most :data:`MAX_DELAY_PERIODS` samples and :data:`MAX_DELAY`, a filter no slower."""
    out = []
    lo, hi = SAMPLE_RATE_RANGE
    if not lo <= m.sample_rate <= hi:
        out.append(f"measurement.sample_rate: {m.sample_rate:.4g} Hz, must lie in {lo:g} .. {hi:g} Hz")
        return out
    bound = min(MAX_DELAY_PERIODS * m.period, MAX_DELAY)
    if not m.delay <= bound:
        out.append(f"measurement.delay: {1e3 * m.delay:.4g} ms, at most {1e3 * bound:.4g} ms "
                   f"({MAX_DELAY_PERIODS} sample periods, and {1e3 * MAX_DELAY:g} ms)")
    if not m.filter_time <= bound:
        out.append(f"measurement.filter_time: {1e3 * m.filter_time:.4g} ms, at most {1e3 * bound:.4g} ms "
                   "(a slower filter lags the shut-off as a delay would)")
    return out
