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

Every step runs in order: a step's stop condition ends that step, and only
the last step's shut-off ends the run (then the brake).  The last step carries
the verdict's windows: a torque window ``torque_min``/``torque_max`` on the
reported final torque (default: the target +-
:data:`DEFAULT_TORQUE_TOLERANCE`) and the angle window ``angle_min``/``angle_max``
from snug.  :func:`program_problems` lists what :func:`load_program` refuses.

A *joint* (``data/joints.yaml``) turns freely against a small prevailing
torque up to head contact at the snug angle; after it the torque rises with
the angle at ``spring_rate + friction_rate`` while the nut turns forward.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Optional

from ..loading.parameters import Parameters
from ..loading.programs import (
    DEFAULT_PROGRAM,
    DEFAULT_TORQUE_TOLERANCE,
    MAX_BRAKE_TIME,
    MAX_DELAY,
    MAX_DELAY_PERIODS,
    MAX_STEP_TIME,
    MAX_STEPS,
    SAMPLE_RATE_RANGE,
    UNTIL,
    Brake,
    Measurement,
    Program,
    Step,
    angle_window,
    program_problems,
    read_program,
    shown,
    torque_window,
)
from ..loading.schema import ParameterError

__all__ = ["Step", "Measurement", "Brake", "Program", "Joint", "JOINTS", "UNTIL", "load_program",
           "load_joint", "report_joint", "DEFAULT_PROGRAM", "DEFAULT_TORQUE_TOLERANCE", "MAX_STEPS",
           "MAX_DELAY_PERIODS", "MAX_DELAY", "MAX_STEP_TIME", "MAX_BRAKE_TIME", "SAMPLE_RATE_RANGE",
           "torque_window", "angle_window", "program_problems", "joint_problems", "shown"]

#: The joints of ``data/joints.yaml``.
JOINTS = ("m8", "hard", "soft")


def load_program(path: Path | str | None = None, params: Parameters | None = None) -> Program:
    """A tightening program for one motor: read and checked, its speeds set and checked against the supply.

    Parameters
    ----------
    path : path, optional
        The program's YAML file, read by :func:`.loading.programs.read_program`.
        Default: the default program, as ``params.program`` holds it (read
        with every other file by ``load_parameters``), so nothing is read.
    params : Parameters, optional
        The motor the program runs on.  A step that gives its speed as
        ``speed_ratio`` gets that share of the supply's no-load speed at the
        output, ``(U - R I0)/(kE n)``, and every step speed is checked below
        it.  Default: the course's parameters, loaded here, when a step needs
        them (a program without ``speed_ratio`` is returned unchecked).

    Returns
    -------
    Program
        The program in SI, every speed set.

    Raises
    ------
    ParameterError
        One line naming the file and the key: a missing stop condition, a
        negative speed, a unit of the wrong kind, two steps of one name, the
        first problem of :func:`program_problems` (the program as a whole),
        or a speed the supply cannot reach.
    """
    if path is None and params is not None and params.program is not None:
        prog = params.program
    else:
        prog = read_program(path)
    if params is None and any(s.speed_ratio is not None for s in prog.steps):
        from ..loading.parameters import load_parameters

        params = load_parameters()
    return _for_motor(prog, params)


def joint_problems(prog: Program, joint: "Joint") -> list:
    """Problems of a program on one joint: a yield step on a joint that does not yield.

    Parameters
    ----------
    prog : Program
        The program in SI (:func:`load_program`).
    joint : Joint
        The joint it runs on (:func:`load_joint`).

    Returns
    -------
    list of str
        One line ``"steps[i].until: why"`` a problem; empty: none.
    """
    return [f"steps[{i}].until: '{s.until}' on the joint {shown(joint.name)}, which has no yield "
            "(yield_angle is not set): the gradient would only fall when the drive stalls"
            for i, s in enumerate(prog.steps) if s.until == "yield" and joint.yield_angle is None]


def _for_motor(prog: Program, params: Parameters | None) -> Program:
    """The program for one motor: a ``speed_ratio`` step's speed is that share of the
    supply's no-load speed at the output; every speed is checked against the supply."""
    if params is None:
        return prog
    from .drivetrain import gear_ratio

    top = no_load_speed_out(params, gear_ratio(params))
    steps = tuple(replace(s, speed=s.speed_ratio * top) if s.speed_ratio is not None else s
                  for s in prog.steps)
    prog = replace(prog, steps=steps)
    check_speeds(prog, params)
    return prog


def no_load_speed_out(params: Parameters, n: float, voltage: float | None = None) -> float:
    """Output no-load speed at the supply [rad/s]: ``(U - R I0)/(kE n)``.

    Parameters
    ----------
    params : Parameters
        The workbook's parameters; uses ``motor`` and ``tasks['limits']['voltage_max']`` [V].
    n : float
        Gear ratio [-].
    voltage : float, optional
        Supply voltage [V] (default ``None``: ``tasks['limits']['voltage_max']``).
    """
    m = params.motor
    u = params.tasks["limits"]["voltage_max"] if voltage is None else voltage
    return (u - m.R * m.I0) / (m.kE * n)


def check_speeds(prog: Program, params: Parameters, n: float | None = None) -> None:
    """Every step's speed must lie below the output no-load speed at the supply.

    Parameters
    ----------
    prog : Program
        The program in SI (:func:`load_program`).
    params : Parameters
        The workbook's parameters; uses ``motor`` and ``tasks['limits']['voltage_max']`` [V].
    n : float, optional
        Gear ratio [-] (default ``None``: :func:`~nutrunner_helpers.models.drivetrain.gear_ratio`).

    Raises
    ------
    ParameterError
        The first step whose speed is not below the no-load speed, naming the program's file.
    """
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
        """Joint torque [N m] at the angle ``phi`` while turning forward (or back).

        Parameters
        ----------
        phi : float
            Output angle [rad], absolute (contact at ``snug_angle``).
        forward : bool, optional
            True (default): turning forward, the friction opposes tightening; False: turning back.
        """
        a = max(0.0, float(phi) - self.snug_angle)
        s = 1.0 if forward else -1.0
        if self.yield_angle is not None and a > self.yield_angle:
            ay = self.yield_angle
            el = ay + self.plastic_ratio * (a - ay)
        else:
            el = a
        return s * self.prevailing_torque + (self.spring_rate + s * self.friction_rate) * el


def load_joint(params: Parameters, name: str, target_torque: float | None = None) -> Joint:
    """A joint of ``data/joints.yaml`` (loaded in ``params.joints``): ``"m8"``, ``"hard"`` or ``"soft"``.

    The ISO 5393 joints are defined by the angle from snug to the target, so
    their rate is ``(target - prevailing) / angle_to_target``.

    Parameters
    ----------
    params : Parameters
        The loaded parameters: ``params.joints``, and the screw for ``"m8"``.
    name : str
        ``"m8"`` (the report's M8 screw), ``"hard"`` or ``"soft"`` (ISO 5393);
        case and surrounding blanks do not matter.
    target_torque : float, optional
        The target [N m] that an ISO joint reaches at its ``angle_to_target``
        (default: the default program's final target).

    Returns
    -------
    Joint
        Its torque against the angle, in SI.

    Raises
    ------
    ParameterError
        An unknown joint, or a prevailing torque not below the target.
    """
    from . import screw as _screw

    key = str(name).strip().lower()
    if key not in JOINTS:
        raise ParameterError(f"joint: unknown joint {name!r}; choose one of {', '.join(JOINTS)}")
    f = params.joints
    v = f.section(key)
    if key == "m8":
        return Joint(name="m8", prevailing_torque=v["prevailing_torque"], snug_angle=v["snug_angle"],
                     spring_rate=_screw.joint_stiffness(params.screw),
                     friction_rate=_screw.friction_gain(params.screw), damping=v["damping"],
                     description="the report's M8 8.8 screw: k_j plus thread friction mu r_s k_s p/(2 pi)")
    if target_torque is None:
        target_torque = load_program(params=params).final.target_torque
    rate = (target_torque - v["prevailing_torque"]) / v["angle_to_target"]
    if rate <= 0:
        raise ParameterError(f"{f.name}: {key}.prevailing_torque: {v['prevailing_torque']:.4g} N m must lie "
                             f"below the program's target torque, {target_torque:.4g} N m (check the program's "
                             "target_torque and its unit)")
    share = v["friction_share"]
    deg = v["angle_to_target"] * 180 / math.pi
    return Joint(name=key, prevailing_torque=v["prevailing_torque"], snug_angle=v["snug_angle"],
                 spring_rate=(1 - share) * rate, friction_rate=share * rate, damping=v["damping"],
                 edition="ISO 5393:2017",
                 description=f"ISO 5393 {key} joint: {deg:.0f} degrees from snug to the target")


def report_joint(params: Parameters, mu: float | None = None) -> Joint:
    """The report's clamping joint: contact at angle 0, k_j, thread friction and d_j.

    Parameters
    ----------
    params : Parameters
        The workbook's parameters; uses ``screw`` and ``drivetrain.d_j``.
    mu : float, optional
        Thread friction coefficient [-] (default ``None``: ``params.screw.mu``; 0: no friction).
    """
    from . import screw as _screw

    return Joint(name="report", prevailing_torque=0.0, snug_angle=0.0,
                 spring_rate=_screw.joint_stiffness(params.screw),
                 friction_rate=_screw.friction_gain(params.screw, mu) if (mu is None or mu) else 0.0,
                 damping=params.drivetrain.d_j,
                 description="the report's clamping model: k_j, thread friction and d_j from contact on")
