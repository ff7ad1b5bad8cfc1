"""Tightening programs and joints, as data (notebook 14).

A *program* is a list of steps, each with its own output speed, its stop
condition and its limits, plus how the torque is measured and how the tool
brakes.  It is written in ``data/programs/*.yaml``::

    name: two-step torque control
    measurement: {sample_rate: {value: 5, unit: kHz}, filter_time: ..., delay: ...}
    steps:
      - {name: rundown, until: snug, speed: {value: 300, unit: rpm}, snug_torque: ..., max_time: ...}
      - {name: final, until: target_torque, speed: ..., target_torque: ..., angle_min: ..., ...}
    brake: {mode: short_circuit, duration: {value: 50, unit: ms}}

``until`` is one of

``snug``
    the measured torque rises above ``snug_torque``, or the measured
    torque-angle gradient above ``snug_gradient`` (armed after
    ``gradient_arm_angle`` of the step);
``target_torque``
    the measured torque reaches ``target_torque`` (the shut-off);
``angle``
    the angle turned since snug reaches ``angle``;
``yield``
    the measured gradient falls below ``yield_ratio`` of its value at the start
    of the step.

A *joint* (``data/joints.yaml``) turns freely against a small prevailing
torque up to head contact at the snug angle; after it the torque rises with
the angle at ``spring_rate + friction_rate`` while the nut turns forward.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Annotated, Literal, Optional

from pydantic import BaseModel, ConfigDict, Field, StringConstraints, ValidationError, create_model

from . import schema
from .parameters import DATA_DIR, Parameters, _to_si, load_values
from .schema import PROGRAM_QUANTITIES, ParameterError, ValueEntry, display_name, read_yaml

__all__ = ["Step", "Measurement", "Brake", "Program", "Joint", "JOINTS", "UNTIL", "load_program",
           "load_joint", "report_joint", "DEFAULT_PROGRAM"]

#: The stop conditions a step may have.
UNTIL = ("snug", "target_torque", "angle", "yield")
#: The joints of ``data/joints.yaml``.
JOINTS = ("m8", "hard", "soft")
#: The program used when none is named.
DEFAULT_PROGRAM = DATA_DIR / "programs" / "two_step.yaml"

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
        """A copy with the step ``name`` changed."""
        names = [s.name for s in self.steps]
        if name not in names:
            raise ValueError(f"program {self.name!r} has no step {name!r} (steps: {', '.join(names)})")
        return replace(self, steps=tuple(replace(s, **changes) if s.name == name else s for s in self.steps))


# -- the file's declared shape ----------------------------------------------------
_STRICT = ConfigDict(extra="forbid", strict=True, frozen=True)
_Name = Annotated[str, StringConstraints(min_length=1, max_length=60)]


def _entries(section: str, required: tuple = ()) -> dict:
    return {k: ((ValueEntry, ...) if k in required else (Optional[ValueEntry], None))
            for k in PROGRAM_QUANTITIES[section]}


_StepModel = create_model("step", __config__=_STRICT, name=(_Name, ...),
                          until=(Literal[UNTIL], ...), **_entries("step", ("max_time",)))
_MeasModel = create_model("measurement", __config__=_STRICT,
                          **_entries("measurement", ("sample_rate", "filter_time", "delay")))
_BrakeModel = create_model("brake", __config__=_STRICT, mode=(Literal["short_circuit", "active"], ...),
                           **_entries("brake", ("duration",)))
_ProgramModel = create_model(
    "program", __config__=_STRICT, source=(schema.Source, ...), name=(_Name, ...),
    measurement=(_MeasModel, ...), brake=(_BrakeModel, ...),
    steps=(Annotated[list[_StepModel], Field(min_length=1, max_length=10)], ...))


def _si(entry, section: str, key: str, name: str, where: str):
    if entry is None:
        return None
    return _to_si(entry.value, entry.unit, PROGRAM_QUANTITIES[section][key], name, where)


_PROGRAMS: dict = {}


def load_program(path: Path | str | None = None, params: Parameters | None = None) -> Program:
    """Read and check a tightening program (default ``data/programs/two_step.yaml``).

    Parameters
    ----------
    path : path, optional
        The program's YAML file.
    params : Parameters, optional
        The motor the program runs on (default: the course's, when a step
        gives its speed as ``speed_ratio``).  Every step speed is checked
        against the supply: the output no-load speed ``(U - R I0)/(kE n)``.

    Raises
    ------
    ParameterError
        One line naming the file and the key: a missing stop condition, a
        negative speed, a unit of the wrong kind, two steps of one name ...
    """
    path = DEFAULT_PROGRAM if path is None else Path(path)
    name = display_name(path)
    try:
        key = (str(path.resolve()), path.stat().st_mtime_ns, name)
    except OSError:
        key = None
    if key is not None and key in _PROGRAMS:
        return _for_motor(_PROGRAMS[key], params)
    raw = read_yaml(path)
    try:
        doc = _ProgramModel.model_validate(raw)
    except ValidationError as exc:
        err = exc.errors(include_url=False)[0]
        where = schema._loc(err["loc"])
        raise ParameterError(f"{name}: {where + ': ' if where else ''}{schema._what(err)}") from None
    steps, seen = [], set()
    for i, s in enumerate(doc.steps):
        where = f"steps[{i}]"
        if s.name in seen:
            raise ParameterError(f"{name}: {where}.name: the step name {s.name!r} is used twice")
        seen.add(s.name)
        vals = {k: _si(getattr(s, k), "step", k, name, f"{where}.{k}") for k in PROGRAM_QUANTITIES["step"]}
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
        if vals["angle_min"] is not None and vals["angle_max"] is not None and vals["angle_min"] >= vals["angle_max"]:
            raise ParameterError(f"{name}: {where}.angle_min: must lie below angle_max")
        if vals["torque_limit"] is not None and vals["snug_torque"] is not None \
                and vals["torque_limit"] <= vals["snug_torque"]:
            raise ParameterError(f"{name}: {where}.torque_limit: must lie above snug_torque")
        steps.append(Step(name=s.name, until=s.until, **vals))
    if steps[-1].until == "snug":
        raise ParameterError(f"{name}: steps[{len(steps) - 1}].until: the last step must shut off "
                             "(target_torque, angle or yield), not stop at snug")
    if any(s.until == "snug" for s in steps[1:]):
        raise ParameterError(f"{name}: steps: only the first step may stop at snug")
    m = doc.measurement
    meas = Measurement(**{k: _si(getattr(m, k), "measurement", k, name, f"measurement.{k}")
                          for k in PROGRAM_QUANTITIES["measurement"]})
    brake = Brake(mode=doc.brake.mode, duration=_si(doc.brake.duration, "brake", "duration", name,
                                                     "brake.duration"))
    prog = Program(name=doc.name, steps=tuple(steps), measurement=meas, brake=brake,
                   source=" ".join(doc.source.split()), file=name)
    if key is not None:
        _PROGRAMS[key] = prog
    return _for_motor(prog, params)


def _for_motor(prog: Program, params: Parameters | None) -> Program:
    """The program for one motor: a ``speed_ratio`` step's speed is that share of the
    supply's no-load speed at the output; every speed is checked against the supply."""
    if params is None and not any(s.speed_ratio is not None for s in prog.steps):
        return prog
    if params is None:
        from .parameters import load_parameters

        params = load_parameters()
    from .drivetrain import gear_ratio

    top = no_load_speed_out(params, gear_ratio(params))
    steps = tuple(replace(s, speed=s.speed_ratio * top) if s.speed_ratio is not None else s
                  for s in prog.steps)
    prog = replace(prog, steps=steps)
    check_speeds(prog, params)
    return prog


def no_load_speed_out(params: Parameters, n: float, voltage: float | None = None) -> float:
    """Output no-load speed at the supply [rad/s]: ``(U - R I0)/(kE n)``."""
    m = params.motor
    u = params.tasks["limits"]["voltage_max"] if voltage is None else voltage
    return (u - m.R * m.I0) / (m.kE * n)


def check_speeds(prog: Program, params: Parameters, n: float | None = None) -> None:
    """Every step's speed must lie below the output no-load speed at the supply."""
    from .drivetrain import gear_ratio

    n = gear_ratio(params) if n is None else n
    top = no_load_speed_out(params, n)
    for i, s in enumerate(prog.steps):
        if s.speed >= top:
            raise ParameterError(
                f"{prog.file}: steps[{i}].speed: {s.speed * 30 / math.pi:.4g} rpm is not below the "
                f"supply's no-load speed at the output, {top * 30 / math.pi:.4g} rpm")


# -- joints -----------------------------------------------------------------------------
@dataclass(frozen=True)
class Joint:
    """A joint's torque against the output angle ``phi`` [rad] (absolute).

    Before head contact (``phi < snug_angle``) only ``prevailing_torque``
    [N m] acts (Coulomb: it opposes the motion, and holds the nut at rest).
    After contact, with ``a = phi - snug_angle``::

        T = prevailing + spring_rate * a + friction_rate * a * sign(omega)

    (the friction part holds the nut when it stops).  Beyond ``yield_angle``
    (after contact) both rates are multiplied by ``plastic_ratio``: the
    bilinear elastic-plastic bolt.  ``damping`` [N m s/rad] acts on the
    output speed throughout.
    """

    name: str
    prevailing_torque: float
    snug_angle: float
    spring_rate: float
    friction_rate: float
    damping: float = 0.0
    yield_angle: Optional[float] = None
    plastic_ratio: Optional[float] = None
    edition: str = ""
    description: str = ""

    @property
    def rate(self) -> float:
        """Torque rate while turning forward after contact [N m/rad]."""
        return self.spring_rate + self.friction_rate

    def torque(self, phi, forward: bool = True) -> float:
        """Joint torque [N m] at the angle ``phi`` while turning forward (or back)."""
        a = max(0.0, float(phi) - self.snug_angle)
        s = 1.0 if forward else -1.0
        if self.yield_angle is not None and a > self.yield_angle:
            ay = self.yield_angle
            el = ay + self.plastic_ratio * (a - ay)
        else:
            el = a
        return s * self.prevailing_torque + (self.spring_rate + s * self.friction_rate) * el


def load_joint(params: Parameters, name: str, target_torque: float | None = None,
               data_dir: Path | str | None = None) -> Joint:
    """A joint of ``data/joints.yaml``: ``"m8"`` (the report's screw), ``"hard"`` or ``"soft"``.

    The ISO 5393 joints are defined by the angle from snug to the target, so
    their rate is ``(target - prevailing) / angle_to_target``; ``target_torque``
    defaults to the default program's final target.
    """
    from . import screw as _screw

    key = str(name).strip().lower()
    if key not in JOINTS:
        raise ParameterError(f"joint: unknown joint {name!r}; choose one of {', '.join(JOINTS)}")
    f = load_values("joints.yaml", params.data_dir if data_dir is None else data_dir)
    v = f.section(key)
    if key == "m8":
        return Joint(name="m8", prevailing_torque=v["prevailing_torque"], snug_angle=v["snug_angle"],
                     spring_rate=_screw.joint_stiffness(params.screw),
                     friction_rate=_screw.friction_gain(params.screw), damping=v["damping"],
                     description="the report's M8 8.8 screw: k_j plus thread friction mu r_s k_s p/(2 pi)")
    if target_torque is None:
        target_torque = load_program(params=None).final.target_torque
    rate = (target_torque - v["prevailing_torque"]) / v["angle_to_target"]
    if rate <= 0:
        raise ParameterError(f"{f.name}: {key}.prevailing_torque: must lie below the target torque")
    share = v["friction_share"]
    deg = v["angle_to_target"] * 180 / math.pi
    return Joint(name=key, prevailing_torque=v["prevailing_torque"], snug_angle=v["snug_angle"],
                 spring_rate=(1 - share) * rate, friction_rate=share * rate, damping=v["damping"],
                 edition="ISO 5393:2017",
                 description=f"ISO 5393 {key} joint: {deg:.0f} degrees from snug to the target")


def report_joint(params: Parameters, mu: float | None = None) -> Joint:
    """The report's clamping joint: contact at angle 0, k_j, thread friction and d_j."""
    from . import screw as _screw

    return Joint(name="report", prevailing_torque=0.0, snug_angle=0.0,
                 spring_rate=_screw.joint_stiffness(params.screw),
                 friction_rate=_screw.friction_gain(params.screw, mu) if (mu is None or mu) else 0.0,
                 damping=params.drivetrain.d_j,
                 description="the report's clamping model: k_j, thread friction and d_j from contact on")
