"""A tightening: the current-controlled drive, the joint, the program and the operator (notebooks 13-14).

The model
---------
Absolute angles: rotor ``phi1``, spindle ``phi2``, tool body ``phi_b`` (it
turns about the spindle in the horizontal plane, held by the operator's hand).
The motor and the gears sit in the body, so they act on the *relative* angles
``theta1 = phi1 - phi_b`` and ``theta2 = phi2 - phi_b``::

    T_t   = k_t (theta1/n - theta2) + d_t (theta1'/n - theta2')        transmission torque
    J1 phi1''  = k_M i - C_v theta1' - T_t/n
    J2 phi2''  = T_t - T_j(phi2, phi2')           (T_j includes the joint's own damping, data/joints.yaml)
    J_b phi_b'' = -k_M i + C_v theta1' - T_t (1 - 1/n) - k_h phi_b - c_h phi_b'
    L i'  = u_a - R i - k_E theta1'                                     (the armature, with L)
    T_sigma u_a' = u_sat - u_a                                          (the small delays as one lag)

The sum of the three torque equations is ``-T_j - k_h phi_b - c_h phi_b'``:
the reaction of the joint goes through the body into the hand.

The cascade (:mod:`cascade`): a prefilter ``T_pf r_f' = omega_step - r_f``; the speed PI
on ``n r_f - theta1'`` gives the current reference, limited to ``+-I_max``; the current
PI with back-EMF feed-forward gives the voltage, limited to ``+-(U - R_b i)`` (the
pack's terminal voltage at full duty; ``R_b = 0`` is an ideal source); both with
back-calculation anti-windup.  The torque transducer measures ``T_t`` (optionally
through a first-order filter ``tf``), the angle encoder ``theta1/n``.

The joint (:class:`program.Joint`) turns against a Coulomb prevailing torque up to head
contact, then against a rising spring-plus-friction torque; the nut *sticks* when it
stops (Karnopp: it stays at rest while the transmission torque lies between the
backward and forward friction capacities) and can yield (bilinear).

State order ``x = [phi1, phi2, phi_b, phi1', phi2', phi_b', i, u_a, x_i, x_w, r_f, tf]``,
augmented ``z = [x, t, 1]``.  Every mode is linear and solved exactly by
:mod:`hybrid`; events: both saturations, contact, stick/slip, yield, the program's
detections (sampled: the action comes at the next sample of the transducer, the
shut-off a processing delay later), the steps, the monitoring limits and the brake.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import NamedTuple

import numpy as np

from ..loading.parameters import Parameters
from ..solver import hybrid
from .cascade import CascadeTuning, tuning as cascade_tuning
from .program import (
    Joint,
    Program,
    angle_window,
    joint_problems,
    load_joint,
    load_program,
    report_joint,
    shown,
    torque_window,
)

__all__ = ["STATE_NAMES", "ToolBody", "tool_body", "Mode", "TighteningModel", "TighteningResult",
           "tighten", "energy_overshoot", "reflected_inertia", "clamping_cascade", "largest_final_speed"]

STATE_NAMES = ("phi1", "phi2", "phi_b", "omega1", "omega2", "omega_b", "i", "u_a", "x_i", "x_w",
               "r_f", "tf")
_I = {name: k for k, name in enumerate(STATE_NAMES)}
NX = len(STATE_NAMES)
IT, I1 = NX, NX + 1
N = NX + 2
_HYST = 1e-9            # of a limit's span: leave a saturation only this far inside


@dataclass(frozen=True)
class ToolBody:
    """The tool body about the spindle and the hand that holds it.

    ``J`` [kg m^2] (battery, rest of the tool and the hand-arm's mass at the
    grip, as point masses), ``k`` [N m/rad] and ``c`` [N m s/rad] the hand's
    rotational stiffness and damping about the spindle (``k_lin r_g^2``).
    ``fixed``: the body is held rigidly (a fixture, or a reaction arm): the
    reaction goes into the fixture and the body does not turn.
    """

    J: float
    k: float
    c: float
    J_battery: float
    J_rest: float
    J_hand: float
    fixed: bool = False


def tool_body(params: Parameters, rigid: bool = False) -> ToolBody:
    """The body's inertia and the hand's spring and damper (``data/operator.yaml``, loaded in ``params``).

    Parameters
    ----------
    params : Parameters
        The loaded parameters: ``params.operator`` (the battery's and the
        hand's masses and radii, the hand's stiffness and damping) and the
        tool's mass; :func:`load_parameters` has checked that the battery is
        lighter than the tool.
    rigid : bool
        The same body held rigidly (``ToolBody.fixed``), the hand's
        compliance taken out: the tool a fixture holds, or the limit of a very
        stiff grip.

    Returns
    -------
    ToolBody
        Inertias [kg m^2], the hand's stiffness [N m/rad] and damping [N m s/rad] at the grip.
    """
    o = params.operator.section("values")
    m_rest = params.tool.mass - o["battery_mass"]
    if m_rest <= 0:                  # load_parameters refuses it; a tool changed after loading may not
        raise ValueError(f"tool_body: the battery ({o['battery_mass']:g} kg, operator.yaml) must be lighter"
                         f" than the tool ({params.tool.mass:g} kg, tool.yaml)")
    jb = o["battery_mass"] * o["battery_radius"] ** 2
    jr = m_rest * o["rest_radius"] ** 2
    jh = o["hand_mass"] * o["grip_radius"] ** 2
    r2 = o["grip_radius"] ** 2
    return ToolBody(J=jb + jr + jh, k=o["hand_stiffness"] * r2, c=o["hand_damping"] * r2,
                    J_battery=jb, J_rest=jr, J_hand=jh, fixed=bool(rigid))


def reflected_inertia(params: Parameters, n: float) -> float:
    """Inertia of the rotor and gears seen at the output, ``J1 n^2 + J2`` [kg m^2].

    Parameters
    ----------
    params : Parameters
        The workbook's parameters; uses ``drivetrain.J1``, ``drivetrain.J2`` [kg m^2].
    n : float
        Gear ratio [-].
    """
    return params.drivetrain.J1 * n ** 2 + params.drivetrain.J2


class Phase(str, Enum):
    """Where a tightening is: running a program step, or braking (a ``str``, so JSON-safe)."""

    RUN = "run"
    BRAKE = "brake"


class Mode(NamedTuple):
    """One mode of the tightening: which linear dynamics hold.

    ``step`` the program step's index; ``phase`` a :class:`Phase`;
    ``current_limit`` the current reference's saturation and ``voltage_limit``
    the voltage's, each -1 (lower limit), 0 (free) or +1 (upper limit);
    ``contact`` 1 once the nut's head touches the joint; ``slip`` the nut's
    motion (+1 forward, 0 stuck, -1 back); ``yielded`` 1 past the bolt's yield
    point.
    """

    step: int
    phase: Phase
    current_limit: int
    voltage_limit: int
    contact: int
    slip: int
    yielded: int


#: The events that only switch one flag of the mode: event -> (field, new value).
_SWITCHES = {
    "ihi": ("current_limit", 1), "ilo": ("current_limit", -1), "iin": ("current_limit", 0),
    "uhi": ("voltage_limit", 1), "ulo": ("voltage_limit", -1), "uin": ("voltage_limit", 0),
    "contact": ("contact", 1), "release": ("contact", 0),
    "yield": ("yielded", 1), "unyield": ("yielded", 0),
    "slip_fwd": ("slip", 1), "slip_back": ("slip", -1),
}


def _e(name: str) -> np.ndarray:
    r = np.zeros(N)
    r[_I[name] if name in _I else {"t": IT, "one": I1}[name]] = 1.0
    return r


_ONE = _e("one")
_T = _e("t")


@dataclass
class _Ctx:
    """The program's memory during a run (times [s], angles [rad] as the tool measures them)."""

    t_step: float = 0.0
    angle_step: float = 0.0
    angle_snug: float | None = None
    t_snug: float | None = None
    armed: bool = False
    g0: float | None = None
    pending: list = field(default_factory=list)      # (t, action, text)
    detected: set = field(default_factory=set)
    last: str = ""
    nok: list = field(default_factory=list)
    t_shutoff: float | None = None
    t_brake: float | None = None
    step_log: list = field(default_factory=list)
    reached: int = 0                                  # the last step index the run entered


class TighteningModel:
    """The hybrid system of one tightening (the module docstring); see :func:`tighten`."""

    kind = "tightening"

    def __init__(self, params: Parameters, program: Program, joint: Joint, tun: CascadeTuning,
                 body: ToolBody, transducer_gain: float = 1.0, delay: float | None = None,
                 battery_resistance: float = 0.0, supply: float | None = None):
        self.params, self.program, self.joint, self.tun, self.body = params, program, joint, tun, body
        self.gain = float(transducer_gain)
        self.delay = program.measurement.delay if delay is None else float(delay)
        self.r_b = float(battery_resistance)
        self.supply = tun.u_max if supply is None else float(supply)
        self.state_names = STATE_NAMES
        self.nx = NX
        self.x0 = None
        self._M = {}
        d, n = params.drivetrain, tun.n
        th1 = _e("phi1") - _e("phi_b")
        th2 = _e("phi2") - _e("phi_b")
        self.w1r = _e("omega1") - _e("omega_b")
        w2r = _e("omega2") - _e("omega_b")
        self.row_tt = d.k_t * (th1 / n - th2) + d.d_t * (self.w1r / n - w2r)
        tf = program.measurement.filter_time
        self.row_meas = _e("tf") if tf > 0 else self.gain * self.row_tt
        self.row_angle = th1 / n                       # the encoder, at the output
        self.e_w = n * _e("r_f") - self.w1r
        self.iref_u = tun.kp_w * self.e_w + _e("x_w")
        self.row_a = _e("phi2") - joint.snug_angle * _ONE
        self.u_top = self.supply * _ONE - self.r_b * _e("i")
        self.u_bot = -self.supply * _ONE - self.r_b * _e("i")

    # -- rows of one mode ------------------------------------------------------------
    def _i_sat(self, mode: Mode) -> np.ndarray:
        if mode.current_limit == 0:
            return self.iref_u
        return mode.current_limit * self.tun.i_max * _ONE

    def _u_rows(self, mode: Mode):
        """Rows of the current PI's output and of the applied command."""
        tun, m = self.tun, self.params.motor
        e_i = self._i_sat(mode) - _e("i")
        u_c = tun.kp_i * e_i + _e("x_i") + m.kE * self.w1r
        if self.short_circuit(mode):
            u_s = np.zeros(N)
        elif mode.voltage_limit == 0:
            u_s = u_c
        else:
            u_s = self.u_top if mode.voltage_limit > 0 else self.u_bot
        return e_i, u_c, u_s

    def short_circuit(self, mode: Mode) -> bool:
        """Whether the bridge shorts the motor in this mode: braking with a ``short_circuit`` brake.

        Parameters
        ----------
        mode : Mode
            The mode (:class:`Mode`): step, phase, current and voltage limits, contact, slip, yielded.

        Returns
        -------
        bool
            True in the brake phase of a short-circuit brake.
        """
        return mode.phase == Phase.BRAKE and self.program.brake.mode == "short_circuit"

    def _elastic(self, mode: Mode) -> np.ndarray:
        j = self.joint
        if mode.yielded and j.yield_angle is not None:
            return j.yield_angle * _ONE + j.plastic_ratio * (self.row_a - j.yield_angle * _ONE)
        return self.row_a

    def _joint_row(self, mode: Mode, s: int) -> np.ndarray:
        """Joint torque while slipping in direction ``s`` (no damping)."""
        j = self.joint
        row = s * j.prevailing_torque * _ONE
        if mode.contact:
            row = row + (j.spring_rate + s * j.friction_rate) * self._elastic(mode)
        return row

    def step_speed(self, mode: Mode) -> float:
        """The output-speed set point of the mode's step [rad/s]; 0 while braking.

        Parameters
        ----------
        mode : Mode
            The mode (:class:`Mode`): step, phase, current and voltage limits, contact, slip, yielded.
        """
        if mode.phase == Phase.BRAKE:
            return 0.0
        return self.program.steps[mode.step].speed

    def matrix(self, mode: Mode) -> np.ndarray:
        """The matrix ``M`` of ``z' = M z`` in one mode, ``z = [x, t, 1]`` (cached, read-only).

        Parameters
        ----------
        mode : Mode
            The mode (:class:`Mode`): step, phase, current and voltage limits, contact, slip, yielded.

        Returns
        -------
        ndarray, shape (N, N)
            ``M``; the state's rows in SI, as :data:`STATE_NAMES`.
        """
        M = self._M.get(mode)
        if M is not None:
            return M
        p, tun, b = self.params, self.tun, self.body
        m, d, n = p.motor, p.drivetrain, tun.n
        e_i, u_c, u_s = self._u_rows(mode)
        i_s = self._i_sat(mode)
        M = np.zeros((N, N))
        M[_I["phi1"]] = _e("omega1")
        M[_I["phi2"]] = _e("omega2")
        M[_I["phi_b"]] = _e("omega_b")
        M[_I["omega1"]] = (m.kM * _e("i") - m.Cv * self.w1r - self.row_tt / n) / d.J1
        if mode.slip != 0:
            tj = self._joint_row(mode, mode.slip) + self.joint.damping * _e("omega2")
            M[_I["omega2"]] = (self.row_tt - tj) / d.J2
        reaction = self._reaction_row()
        if b.fixed:                     # the fixture takes the reaction: the body stays at rest
            M[_I["omega_b"]] = (-b.k * _e("phi_b") - b.c * _e("omega_b")) / b.J
        else:
            M[_I["omega_b"]] = (reaction - b.k * _e("phi_b") - b.c * _e("omega_b")) / b.J
        M[_I["i"]] = (_e("u_a") - m.R * _e("i") - m.kE * self.w1r) / m.L
        M[_I["u_a"]] = (u_s - _e("u_a")) / tun.t_sigma
        if not self.short_circuit(mode):
            M[_I["x_i"]] = (tun.kp_i / tun.ti_i) * e_i + (u_s - u_c) / tun.ti_i
            M[_I["x_w"]] = (tun.kp_w / tun.ti_w) * self.e_w + (i_s - self.iref_u) / tun.ti_w
        M[_I["r_f"]] = (self.step_speed(mode) * _ONE - _e("r_f")) / tun.t_prefilter
        tf = self.program.measurement.filter_time
        if tf > 0:
            M[_I["tf"]] = (self.gain * self.row_tt - _e("tf")) / tf
        M[IT] = _ONE
        M.setflags(write=False)
        self._M[mode] = M
        return M

    def _reaction_row(self) -> np.ndarray:
        """The drive's reaction torque on the body (motor and gears), as a row over ``z``."""
        m, n = self.params.motor, self.tun.n
        return -m.kM * _e("i") + m.Cv * self.w1r - self.row_tt * (1 - 1 / n)

    # -- named signals as rows -----------------------------------------------------------
    def signal_rows(self, mode: Mode) -> dict:
        """Every named signal as a row over ``z`` in one mode (SI units), once per mode.

        Parameters
        ----------
        mode : Mode
            The mode (:class:`Mode`): step, phase, current and voltage limits, contact, slip, yielded.
        """
        return self.rows_of(mode)

    def _signal_rows(self, mode: Mode) -> dict:
        p, b = self.params, self.body
        e_i, u_c, u_s = self._u_rows(mode)
        if mode.slip != 0:
            tj = self._joint_row(mode, mode.slip) + self.joint.damping * _e("omega2")
        else:
            tj = self.row_tt.copy()                     # stuck: the joint holds the transmission torque
        return {
            "time": _T, "angle_motor": _e("phi1"), "angle_out": _e("phi2"),
            "joint_angle": self.row_a, "angle_measured": self.row_angle,
            "speed_motor": self.w1r, "speed_out": _e("omega2"),
            "current": _e("i"),
            "current_reference": np.zeros(N) if self.short_circuit(mode) else self._i_sat(mode),
            "current_reference_unlimited": np.zeros(N) if self.short_circuit(mode) else self.iref_u,
            "voltage": _e("u_a"), "voltage_command": u_s, "controller_output": u_c,
            "torque_motor": p.motor.kM * _e("i"), "torque_transmission": self.row_tt,
            "torque_measured": self.row_meas, "torque_joint": tj,
            "handle_angle": -_e("phi_b"), "handle_speed": -_e("omega_b"),
            "handle_torque": (-self._reaction_row() if b.fixed
                              else -(b.k * _e("phi_b") + b.c * _e("omega_b"))),
            "reference_out": _e("r_f"),
            "battery_current": np.zeros(N) if self.r_b == 0 else _e("i"),
        }

    def rows_of(self, mode: Mode) -> dict:
        """:meth:`signal_rows`, computed once per mode.

        Parameters
        ----------
        mode : Mode
            The mode (:class:`Mode`): step, phase, current and voltage limits, contact, slip, yielded.
        """
        cache = self.__dict__.setdefault("_rows", {})
        if mode not in cache:
            cache[mode] = self._signal_rows(mode)
        return cache[mode]

    def signal_names(self) -> tuple:
        return tuple(self.signal_rows(Mode(0, Phase.RUN, 0, 0, 0, 1, 0)))

    def reference_matrix(self) -> np.ndarray:
        """A representative matrix (for the exact read-outs' sub-step)."""
        return self.matrix(Mode(len(self.program.steps) - 1, Phase.RUN, 0, 0, 1, 1, 0))

    def describe(self) -> str:
        return (f"tightening ({self.program.name}, joint {self.joint.name}, final "
                f"{self.program.final.speed:.4g} rad/s, I_max {self.tun.i_max:.4g} A)")

    # -- events ----------------------------------------------------------------------------
    def next_sample(self, t: float) -> float:
        """The first sampling instant of the torque transducer at or after ``t`` [s].

        Parameters
        ----------
        t : float
            Time [s].
        """
        ts = self.program.measurement.period
        return math.ceil(t / ts - 1e-9) * ts

    def events(self, mode: Mode) -> list:
        """The events that can end a piece in this mode (:class:`hybrid.Event`).

        Parameters
        ----------
        mode : Mode
            The mode (:class:`Mode`): step, phase, current and voltage limits, contact, slip, yielded.

        Returns
        -------
        list of hybrid.Event
            The saturations', the joint's (contact, yield, stick and slip), the program's and the brake's,
            and the next pending action of the program.
        """
        ctx, tun, j = self.ctx, self.tun, self.joint
        E = hybrid.Event
        ev = []
        if not self.short_circuit(mode):
            ei = _HYST * 2 * tun.i_max
            if mode.current_limit == 0:
                ev += [E("ihi", self.iref_u - tun.i_max * _ONE, +1),
                       E("ilo", self.iref_u + tun.i_max * _ONE, -1)]
            elif mode.current_limit > 0:
                ev.append(E("iin", self.iref_u - (tun.i_max - ei) * _ONE, -1))
            else:
                ev.append(E("iin", self.iref_u + (tun.i_max - ei) * _ONE, +1))
            _, u_c, _ = self._u_rows(mode)
            eu = _HYST * 2 * self.supply * _ONE
            if mode.voltage_limit == 0:
                ev += [E("uhi", u_c - self.u_top, +1), E("ulo", u_c - self.u_bot, -1)]
            elif mode.voltage_limit > 0:
                ev.append(E("uin", u_c - self.u_top + eu, -1))
            else:
                ev.append(E("uin", u_c - self.u_bot - eu, +1))
        # the joint
        if mode.contact == 0:
            ev.append(E("contact", self.row_a, +1))
        else:
            ev.append(E("release", self.row_a, -1))
            if j.yield_angle is not None:
                ya = self.row_a - j.yield_angle * _ONE
                ev.append(E("yield", ya, +1) if not mode.yielded else E("unyield", ya, -1))
        w2 = _e("omega2")
        if mode.slip > 0:
            ev.append(E("stick", w2, -1))
        elif mode.slip < 0:
            ev.append(E("stick", w2, +1))
        else:
            ev.append(E("slip_fwd", self.row_tt - self._joint_row(mode, +1), +1))
            ev.append(E("slip_back", self.row_tt - self._joint_row(mode, -1), -1))
        # the program
        if mode.phase == Phase.RUN:
            step = self.program.steps[mode.step]
            ev += self._program_events(mode, step)
        else:
            ev.append(E("brake_end", _T - (ctx.t_brake + self.program.brake.duration) * _ONE, +1, clock=True))
        if ctx.pending:
            t_p = min(p[0] for p in ctx.pending)
            ev.append(E("do", _T - t_p * _ONE, +1, clock=True))
        return ev

    @staticmethod
    def current_limited(mode: Mode) -> bool:
        """The drive holds its current limit: the current reference is saturated and the
        current loop follows it (the voltage is not saturated).  The controller knows both;
        the motor's torque is then fixed, so a falling gradient tells nothing of the joint."""
        return mode.current_limit != 0 and mode.voltage_limit == 0

    def _gradient_row(self, mode: Mode, ratio_g: float) -> np.ndarray:
        """``d(measured torque)/dt - g * d(measured angle)/dt`` as a row (mode's dynamics)."""
        return self.row_meas @ self.matrix(mode) - ratio_g * (self.w1r / self.tun.n)

    def _program_events(self, mode: Mode, step) -> list:
        ctx, ev, E = self.ctx, [], hybrid.Event
        det = ctx.detected
        angle_from_step = self.row_angle - ctx.angle_step * _ONE
        if step.until == "snug" and "snug" not in det:
            if step.snug_torque is not None:
                ev.append(E("det_snug", self.row_meas - step.snug_torque * _ONE, +1))
            if step.snug_gradient is not None:
                if ctx.armed:
                    ev.append(E("det_snug", self._gradient_row(mode, step.snug_gradient), +1))
                else:
                    ev.append(E("arm", angle_from_step - step.gradient_arm_angle * _ONE, +1))
        if step.torque_limit is not None and "limit" not in det:
            ev.append(E("det_limit", self.row_meas - step.torque_limit * _ONE, +1))
        if "shutoff" not in det:
            if step.until == "target_torque":
                ev.append(E("det_shutoff", self.row_meas - step.target_torque * _ONE, +1))
            elif step.until == "angle" and ctx.angle_snug is not None:
                ev.append(E("det_shutoff", self.row_angle - (ctx.angle_snug + step.angle) * _ONE, +1))
            elif step.until == "yield":
                if ctx.armed and not self.current_limited(mode):
                    ev.append(E("det_shutoff", self._gradient_row(mode, step.yield_ratio * ctx.g0), -1))
                else:
                    ev.append(E("arm", angle_from_step - step.gradient_arm_angle * _ONE, +1))
        if step.angle_max is not None and ctx.angle_snug is not None and "angle_max" not in det:
            ev.append(E("det_angle_max", self.row_angle - (ctx.angle_snug + step.angle_max) * _ONE, +1))
        ev.append(E("timeout", _T - (ctx.t_step + step.max_time) * _ONE, +1, clock=True))
        return ev

    # -- what an event does --------------------------------------------------------------------
    def apply(self, name: str, t: float, z: np.ndarray, mode: Mode):
        """The mode after the event ``name`` at ``t``, and whether the run ends there; updates the program's memory.

        Parameters
        ----------
        name : str
            The event that fired (one of :meth:`events`' names).
        t : float
            Its instant [s].
        z : ndarray, shape (N,)
            The state ``[x, t, 1]`` at the event, in SI.
        mode : Mode
            The mode (:class:`Mode`): step, phase, current and voltage limits, contact, slip, yielded.

        Returns
        -------
        tuple
            ``(mode, stop)``: the new :class:`Mode` and True when the brake has ended the run.
        """
        ctx = self.ctx
        ctx.last = name
        step = self.program.steps[mode.step]
        switch = _SWITCHES.get(name)
        if switch is not None:
            return mode._replace(**{switch[0]: switch[1]}), False
        if name == "stick":
            z[_I["omega2"]] = 0.0          # stuck: at rest exactly (the event lies within round-off of 0)
            return mode._replace(slip=0), False
        if name == "arm":
            ctx.armed = True
            if step.until == "yield":
                rate = float(self.row_meas @ self.matrix(mode) @ z)
                speed = float(self.w1r @ z) / self.tun.n
                ctx.g0 = rate / speed if speed > 0 else 0.0
            return mode, False
        ts_next = self.next_sample(t)
        if name == "det_snug":
            ctx.detected.add("snug")
            ctx.pending.append((ts_next, "snug", ""))
            return mode, False
        if name == "det_limit":
            ctx.detected.add("limit")
            ctx.pending.append((ts_next, "abort",
                                f"{shown(step.name)}: torque above the rundown limit {step.torque_limit:.4g} N m "
                                "(cross-thread check)"))
            return mode, False
        if name == "det_shutoff":
            ctx.detected.add("shutoff")
            if mode.step + 1 < len(self.program.steps):
                ctx.pending.append((ts_next, "next", ""))          # an intermediate step: on to the next
            else:
                ctx.pending.append((ts_next + self.delay, "shutoff", ""))
            return mode, False
        if name == "det_angle_max":
            ctx.detected.add("angle_max")
            ctx.pending.append((ts_next, "abort", f"{shown(step.name)}: angle above the window's "
                                f"{math.degrees(step.angle_max):.4g} degrees from snug"))
            return mode, False
        if name == "timeout":
            ctx.nok.append(self._timeout_reason(step, mode))
            return self._to_brake(t, z, mode, "timeout"), False
        if name == "brake_end":
            self._log_step("brake", ctx.t_brake, t, "brake time", z)
            return mode, True
        if name == "do":
            k = int(np.argmin([p[0] for p in ctx.pending]))
            _, action, text = ctx.pending.pop(k)
            if action == "snug":
                ctx.angle_snug = float(self.row_angle @ z)
                ctx.t_snug = t
                return self._next_step(t, z, mode, "snug")
            if action == "next":
                return self._next_step(t, z, mode, _ENDED_BY[step.until])
            if action == "shutoff":
                ctx.t_shutoff = t
                return self._to_brake(t, z, mode, "shut-off"), False
            ctx.nok.append(text)
            return self._to_brake(t, z, mode, "abort"), False
        raise ValueError(f"tightening: unknown event {name!r}")

    def _next_step(self, t: float, z: np.ndarray, mode: Mode, why: str):
        """End the current step (its angle window checked) and start the next one."""
        ctx, step = self.ctx, self.program.steps[mode.step]
        self._log_step(step.name, ctx.t_step, t, why, z)
        self._check_step_angle(step, z)
        if mode.step + 1 >= len(self.program.steps):
            return self._to_brake(t, z, mode, why, logged=True), False
        ctx.t_step, ctx.angle_step = t, float(self.row_angle @ z)
        ctx.armed, ctx.g0 = False, None
        ctx.detected = set()
        ctx.pending = [p for p in ctx.pending if p[1] != "abort"]
        ctx.reached = mode.step + 1
        return mode._replace(step=mode.step + 1), False

    def _timeout_reason(self, step, mode: Mode) -> str:
        text = f"{shown(step.name)}: not done within its {step.max_time:.4g} s"
        if step.until == "yield" and mode.current_limit != 0:
            text += (f" (the drive was at its limit, the current reference at {self.tun.i_max:.4g} A: "
                     "a stall, which is not read as yield)")
        return text

    def _check_step_angle(self, step, z) -> None:
        if self.ctx.angle_snug is None:
            return
        turned = float(self.row_angle @ z) - self.ctx.angle_snug
        if step.angle_min is not None and turned < step.angle_min:
            self.ctx.nok.append(f"{shown(step.name)}: angle {math.degrees(turned):.4g} degrees from snug, below "
                                f"the window's {math.degrees(step.angle_min):.4g} degrees")
        if step.angle_max is not None and turned > step.angle_max and "angle_max" not in self.ctx.detected:
            self.ctx.nok.append(f"{shown(step.name)}: angle {math.degrees(turned):.4g} degrees from snug, above "
                                f"the window's {math.degrees(step.angle_max):.4g} degrees")

    def _log_step(self, name, t0, t1, ended_by, z) -> None:
        """One line of the step log: its times [s], what ended it, and the measured torque
        [N m] and angle from snug [deg] (None before snug) at its end."""
        snug = self.ctx.angle_snug
        self.ctx.step_log.append({
            "name": name, "t_start": float(t0), "t_end": float(t1), "ended_by": ended_by,
            "torque_end_Nm": float(self.row_meas @ z),
            "angle_end_deg": None if snug is None else math.degrees(float(self.row_angle @ z) - snug)})

    def _to_brake(self, t: float, z: np.ndarray, mode: Mode, why: str, logged: bool = False) -> Mode:
        ctx = self.ctx
        if mode.phase != Phase.BRAKE:
            if not logged:
                self._log_step(self.program.steps[mode.step].name, ctx.t_step, t, why, z)
            ctx.t_brake = t
            ctx.pending = []
        if self.program.brake.mode == "short_circuit":
            return mode._replace(phase=Phase.BRAKE, current_limit=0, voltage_limit=0)
        return mode._replace(phase=Phase.BRAKE)

    # -- a start at head contact, running steadily ------------------------------------------
    def steady_start(self, mode: Mode) -> np.ndarray:
        """The state at head contact with the drive running steadily at the step's speed.

        Parameters
        ----------
        mode : Mode
            The mode (:class:`Mode`): step, phase, current and voltage limits, contact, slip, yielded.

        Returns
        -------
        ndarray, shape (N,)
            ``z = [x, t, 1]`` at ``t = 0``, in SI.

        Raises
        ------
        ValueError
            The steady state found does not run at the step's speed.
        """
        M = self.matrix(mode)
        speed = self.step_speed(mode)
        rows, rhs = [], []
        for name in STATE_NAMES:
            if name in ("phi1", "phi2"):
                continue
            if name == "tf" and self.program.measurement.filter_time == 0:
                rows.append(_e("tf")[:NX])
                rhs.append(0.0)
                continue
            rows.append(M[_I[name], :NX])
            rhs.append(-M[_I[name], I1])          # steady: the time column does not enter
        rows.append((_e("omega1") - self.tun.n * _e("omega2"))[:NX])
        rhs.append(0.0)
        rows.append(_e("phi2")[:NX])
        rhs.append(self.joint.snug_angle)
        x = np.linalg.solve(np.array(rows), np.array(rhs))
        z = np.zeros(N)
        z[:NX], z[I1] = x, 1.0
        if not np.isclose(z[_I["omega2"]], speed, rtol=1e-6):
            raise ValueError("tightening: no steady state at the final speed (check the gains)")
        return z


@dataclass
class TighteningResult:
    """The outcome of :func:`tighten`.

    Torques [N m], angles [rad], times [s].  ``final_torque`` is what the tool
    reports: the peak of its measured torque; ``peak_torque`` the largest
    *joint* torque after shut-off (what the bolt got); ``final_angle`` the
    angle the tool measured from snug to the end of the run.
    """

    verdict: str
    nok: list
    final_torque: float
    peak_torque: float
    shutoff_torque: float | None
    final_angle: float | None
    shutoff_time: float | None
    snug_time: float | None
    steps: list
    sim: hybrid.SimResult
    program: Program
    joint: Joint
    tuning: CascadeTuning
    target_torque: float | None = None

    @property
    def ok(self) -> bool:
        return self.verdict == "OK"

    @property
    def overshoot(self) -> float | None:
        """Peak torque after shut-off above the target, as a fraction of it."""
        if self.target_torque is None:
            return None
        return self.peak_torque / self.target_torque - 1.0

    def to_dict(self) -> dict:
        """A JSON-able summary (SI units, with degrees for angles)."""
        deg = (lambda a: None if a is None else math.degrees(a))
        return {
            "program": shown(self.program.name), "joint": shown(self.joint.name), "verdict": self.verdict,
            "nok": list(self.nok),
            "final_speed_rpm": self.program.final.speed * 30 / math.pi,
            "target_torque_Nm": self.target_torque,
            "final_torque_Nm": self.final_torque, "peak_torque_Nm": self.peak_torque,
            "shutoff_torque_Nm": self.shutoff_torque,
            "overshoot_percent": None if self.overshoot is None else 100 * self.overshoot,
            "final_angle_deg": deg(self.final_angle), "shutoff_time_s": self.shutoff_time,
            "torque_window_Nm": list(torque_window(self.program.final)),
            "angle_window_deg": [deg(a) for a in angle_window(self.program.final)],
            "peak_current_A": self.sim.peak("current"), "current_limit_A": self.tuning.i_max,
            "steps": [{**s, "name": shown(s["name"])} for s in self.steps],
            "status": self.sim.status,
        }


def tighten(params: Parameters, program: Program | str | None = None, joint: Joint | str = "hard",
            final_speed: float | None = None, target_torque: float | None = None,
            snug_torque: float | None = None, i_max: float | None = None, a: float | None = None,
            t_sigma: float | None = None, transducer_gain: float = 1.0, delay: float | None = None,
            battery_resistance: float = 0.0, supply: float | None = None, from_snug: bool = False,
            rigid_body: bool = False, dt: float = 2e-4, method: str = "exact", rtol: float = 1e-10, atol: float = 1e-12) -> TighteningResult:
    """Run one tightening with the current-controlled drive.

    Parameters
    ----------
    params : Parameters
        The workbook's parameters (motor, drivetrain, drive, operator, joints, tasks, the default program).
    program : Program or path, optional
        Default ``data/programs/two_step.yaml``.
    joint : Joint or str
        ``"hard"``, ``"soft"``, ``"m8"`` (``data/joints.yaml``) or a :class:`Joint`.
    final_speed, target_torque, snug_torque : float, optional
        Override the final step's speed [rad/s, output] and target [N m], and
        the first step's snug torque [N m].
    i_max, a, t_sigma : float, optional
        Current limit [A], symmetrical-optimum ratio, small-delay sum [s]
        (defaults: :func:`cascade.tuning`).
    transducer_gain : float
        Measured torque / true transmission torque [-] (1: no error).
    delay : float, optional
        Shut-off delay after the deciding sample [s] (default: the program's).
    battery_resistance, supply : float
        Pack resistance [ohm] and its open-circuit voltage [V] (defaults: 0
        and the supply of the tuning).
    from_snug : bool
        Start at head contact in the final step, running steadily at its
        speed (skips the rundown; for Monte-Carlo runs).
    rigid_body : bool
        Hold the tool body rigidly (:func:`tool_body` with ``rigid=True``)
        instead of in the operator's hand.
    dt : float
        Output grid [s]; events and peaks do not depend on it.
    method : str
        ``"exact"`` or a ``solve_ivp`` method (``"Radau"``) for the reference.
    rtol, atol : float
        Relative [-] and absolute [the states' SI units] tolerances of a ``solve_ivp`` method
        (not used by ``"exact"``).

    Returns
    -------
    TighteningResult
        The verdict, the reported and the peak torques, the angle and the simulation.
    """
    if isinstance(program, Program):
        prog = program
    elif program is None:
        prog = load_program(params=params)                 # params.program: nothing is read
    else:
        prog = load_program(program, params=params)        # a program file the caller names
    changes = {}
    if final_speed is not None:
        changes["speed"] = float(final_speed)
    if target_torque is not None:
        if prog.final.until != "target_torque":
            raise ValueError(f"tighten: the program {shown(prog.name)} does not shut off on a target torque")
        changes["target_torque"] = float(target_torque)
    if changes:
        prog = prog.with_final(**changes)
    if snug_torque is not None:
        prog = prog.with_step(prog.steps[0].name, snug_torque=float(snug_torque))
    for s in prog.steps:
        if not (s.speed > 0 and math.isfinite(s.speed)):
            raise ValueError(f"tighten: step {shown(s.name)}: the speed must be positive, got {s.speed!r}")
        if (s.until == "yield" or s.snug_gradient is not None) and not s.gradient_arm_angle > 0:
            raise ValueError(f"tighten: step {shown(s.name)}: a gradient is measured from an arming angle on "
                             "(the drive settles after a step change); set gradient_arm_angle > 0")
    target = prog.final.target_torque
    jt = joint if isinstance(joint, Joint) else load_joint(params, joint, target_torque=target)
    _refuse(prog, jt, from_snug)
    tun = cascade_tuning(params, t_sigma=t_sigma, a=a, i_max=i_max)
    model = TighteningModel(params, prog, jt, tun, tool_body(params, rigid=rigid_body), transducer_gain=transducer_gain,
                            delay=delay, battery_resistance=battery_resistance, supply=supply)
    model.ctx = _Ctx()
    last = len(prog.steps) - 1
    if from_snug:
        mode = Mode(last, Phase.RUN, 0, 0, 1, 1, 0)
        z0 = model.steady_start(mode)
        model.ctx.angle_snug = model.ctx.angle_step = float(model.row_angle @ z0)
        model.ctx.t_snug = 0.0
    else:
        mode = Mode(0, Phase.RUN, 0, 0, 0, 0, 0)
        z0 = np.zeros(N)
        z0[I1] = 1.0
    t_end = sum(s.max_time for s in prog.steps) + prog.brake.duration + 10 * dt
    pieces, events, status = hybrid.run(model, z0, mode, t_end, dt, method=method, rtol=rtol, atol=atol,
                                        describe=model.describe())
    t, Z, sig = hybrid.assemble(model, pieces)
    ok_status = status == "stopped"
    sim = hybrid.SimResult(t=t, x=Z[:NX], signals_=sig, status="ok" if ok_status else status,
                    flags=[] if ok_status else [status], events=events, method=method,
                    stop_time=float(t[-1]), loop=model, pieces=pieces)
    ctx = model.ctx
    nok = list(ctx.nok)
    if not ok_status:
        nok.append(_early_end(status, events, model))
    if ctx.t_shutoff is None and not nok:
        nok.append("no shut-off")
    t_off = ctx.t_shutoff
    # after a shut-off the joint's torque overshoots, and its peak comes after it; a run that never
    # shut off (a step that timed out, a stalled drive) may have given the bolt its most before the
    # brake: then the whole run
    t_from = t_off if t_off is not None else 0.0
    # the joint's torque peaks before the nut sticks for good: while it sticks, the transmission
    # torque it holds stays inside the friction capacity, the joint torque where it stopped
    t_to = np.inf
    slips = [e[0] for e in events if e[0] >= t_from and e[1] in ("slip_fwd", "slip_back")]
    sticks = [e[0] for e in events if e[0] >= t_from and e[1] == "stick"]
    if sticks and not [t for t in slips if t > sticks[0]]:
        t_to = sticks[0]
    peak = sim.extremum("torque_joint", "max", t_from=t_from, t_to=t_to)[1]
    # the measured torque peaks after the sample that decided the shut-off
    t_meas = t_from - model.delay - prog.measurement.period if t_off is not None else 0.0
    reported = sim.extremum("torque_measured", "max", t_from=t_meas)[1]
    shut_torque = sim.at("torque_measured", t_off) if t_off is not None else None
    angle = (float(sim.at("angle_measured", float(t[-1]))) - ctx.angle_snug
             if ctx.angle_snug is not None else None)
    if ctx.reached == last or from_snug:
        nok += window_reasons(prog.final, float(reported), angle, shut_off=t_off is not None,
                              angle_max_seen="angle_max" in ctx.detected)
    return TighteningResult(verdict="OK" if not nok else "NOK", nok=nok, final_torque=float(reported),
                            peak_torque=float(peak), shutoff_torque=shut_torque, final_angle=angle,
                            shutoff_time=t_off, snug_time=ctx.t_snug, steps=list(ctx.step_log), sim=sim,
                            program=prog, joint=jt, tuning=tun, target_torque=target)


#: How the step log names the end of an intermediate step, by its stop condition.
_ENDED_BY = {"snug": "snug", "target_torque": "target torque", "angle": "angle", "yield": "yield"}

def _refuse(prog: Program, joint: Joint, from_snug: bool) -> None:
    """Refuse, before the run, a program that cannot give a verdict on this joint (one line)."""
    problems = joint_problems(prog, joint)
    if not from_snug and prog.steps[0].until != "snug":
        problems += [f"steps[{i}].{key}: an angle is measured from snug, and the program has no snug step"
                     for i, s in enumerate(prog.steps) for key in ("angle", "angle_min", "angle_max")
                     if getattr(s, key) is not None]
    if problems:
        raise ValueError(f"tighten: program {shown(prog.name)}: {problems[0]}")


def window_reasons(step, torque: float, angle: float | None, shut_off: bool = True,
                   angle_max_seen: bool = False) -> list:
    """The final step's windows against the reported values, one NOK line per miss.

    Parameters
    ----------
    step : program.Step
        The final step (its :func:`program.torque_window` and angle window).
    torque : float
        The reported final torque [N m]: the peak of the measured torque.
    angle : float or None
        The reported angle from snug [rad] (None: no snug was found).
    shut_off : bool
        Whether the step shut off; a step that did not already has its reason,
        and its torque is checked only against the window's top.
    angle_max_seen : bool
        The run already stopped on the angle window's top (its reason is given).
    """
    name, out = shown(step.name), []
    lo, hi = torque_window(step)
    if lo is not None and torque < lo and shut_off:
        out.append(f"{name}: final torque {torque:.4g} N m below the torque window {lo:.4g} .. "
                   f"{_fmt(hi)} N m")
    if hi is not None and torque > hi:
        out.append(f"{name}: final torque {torque:.4g} N m above the torque window {_fmt(lo)} .. "
                   f"{hi:.4g} N m")
    a_lo, a_hi = angle_window(step)
    if (a_lo is not None or a_hi is not None) and angle is None:
        out.append(f"{name}: no angle from snug (snug was not found), so the angle window is not met")
        return out
    deg = (lambda a: "-" if a is None else f"{math.degrees(a):.4g}")
    if a_lo is not None and angle < a_lo and shut_off:
        out.append(f"{name}: angle {math.degrees(angle):.4g} degrees from snug, below the window "
                   f"{deg(a_lo)} .. {deg(a_hi)} degrees")
    if a_hi is not None and angle > a_hi and not angle_max_seen:
        out.append(f"{name}: angle {math.degrees(angle):.4g} degrees from snug, above the window "
                   f"{deg(a_lo)} .. {deg(a_hi)} degrees")
    return out


def _fmt(x) -> str:
    return "-" if x is None else f"{x:.4g}"


_SATURATION_EVENTS = {"ihi", "ilo", "iin", "uhi", "ulo", "uin"}


def _early_end(status: str, events: list, model: "TighteningModel | None" = None) -> str:
    """Why a run ended before its brake did, in words a student can act on."""
    recent = [e[1] for e in events[-100:]]
    mode = events[-1][2] if events else None
    chattering = hybrid.status_kind(status) is hybrid.Status.CHATTERING
    if (model is not None and chattering and isinstance(mode, Mode)
            and mode.phase == Phase.RUN and model.current_limited(mode) and {"stick", "slip_fwd"} & set(recent)):
        step = model.program.steps[mode.step]
        tail = ", which is not read as yield" if step.until == "yield" else ""
        return (f"{shown(step.name)}: stalled at the current limit {model.tun.i_max:.4g} A (the nut stops "
                f"and starts at the drive's largest torque){tail}")
    if chattering and recent and \
            sum(name in _SATURATION_EVENTS for name in recent) >= 0.9 * len(recent):
        span = events[-1][0] - events[-len(recent)][0]
        return (f"limit cycle: the loops swing between their limits ({len(recent)} saturation events in "
                f"{1e3 * span:.3g} ms of the run) and the run stopped at the event cap, so whether they "
                "settle is not known; the speed loop has too little phase margin (raise a, or lower the speed)")
    return f"run ended early: {status}"


def energy_overshoot(params: Parameters, joint: Joint, final_speed: float, shutoff_torque: float,
                     delay: float = 0.0, n: float | None = None) -> float:
    """Peak torque after shut-off by the energy balance [N m].

    The rotor and gears' kinetic energy at the output, ``E = (J1 n^2 + J2) w^2/2``,
    goes into the joint's spring of rate ``k`` after the torque ``T_s``::

        T_peak = sqrt(T_s^2 + 2 k E)

    plus what the joint gains while the tool still drives during the delay,
    ``T_s -> T_s + k w delay``.  (The motor's torque during the delay and the
    brake's are neglected: an upper estimate for a hard joint, see notebook 14.)

    Parameters
    ----------
    params : Parameters
        The workbook's parameters; uses ``drivetrain`` (and, for the default ``n``, ``motor`` and ``tool``).
    joint : Joint
        The joint; uses its ``rate`` [N m/rad].
    final_speed : float
        Output speed at shut-off [rad/s].
    shutoff_torque : float
        Joint torque at shut-off ``T_s`` [N m].
    delay : float, optional
        Shut-off delay [s] during which the tool still drives at ``final_speed`` (default 0).
    n : float, optional
        Gear ratio [-] (default ``None``: :func:`~nutrunner_helpers.models.drivetrain.gear_ratio`).
    """
    from .drivetrain import gear_ratio

    n = gear_ratio(params) if n is None else n
    e = 0.5 * reflected_inertia(params, n) * final_speed ** 2
    ts = shutoff_torque + joint.rate * final_speed * delay
    return math.sqrt(ts ** 2 + 2.0 * joint.rate * e)


def clamping_cascade(params: Parameters, target_torque: float | None = None, mu: float | None = 0.0,
                     speed: float | None = None, i_max: float | None = None, dt: float = 2e-4,
                     method: str = "exact") -> TighteningResult:
    """The report's clamping task with the cascade (notebook 13).

    The report's joint (contact at angle 0, ``k_j``, thread friction ``mu``
    and ``d_j``), one step at the report's 3 rad/s until the target torque
    (measured continuously: no sampling delay), then the brake.

    Parameters
    ----------
    params : Parameters
        The workbook's parameters; uses ``tasks['clamping_control']`` (``reference`` [rad/s],
        ``target_torque`` [N m], ``t_max`` [s]) and what :func:`tighten` uses.
    target_torque : float, optional
        Target torque [N m] (default ``None``: ``clamping_control.target_torque``).
    mu : float, optional
        Thread friction coefficient [-] (default 0: no thread friction; ``None``: the screw's ``mu``).
    speed : float, optional
        Output speed of the step [rad/s] (default ``None``: ``clamping_control.reference``).
    i_max : float, optional
        Current limit [A] (default ``None``: :func:`cascade.tuning`'s).
    dt : float, optional
        Output grid [s] (default 0.2 ms); events and peaks do not depend on it.
    method : str, optional
        ``"exact"`` (default) or a ``solve_ivp`` method for the reference.
    """
    from .program import Brake, Measurement, Step

    cc = params.tasks["clamping_control"]
    speed = cc["reference"] if speed is None else speed
    target = cc["target_torque"] if target_torque is None else target_torque
    step = Step(name="clamping", until="target_torque", speed=speed, max_time=cc["t_max"],
                target_torque=target)
    prog = Program(name="the report's clamping with the cascade", steps=(step,),
                   measurement=Measurement(sample_rate=1e9, filter_time=0.0, delay=0.0),
                   brake=Brake(mode="short_circuit", duration=0.02))
    return tighten(params, prog, report_joint(params, mu), i_max=i_max, dt=dt, method=method)


def largest_final_speed(rate: float, inertia: float, target: float, limit: float, delay: float) -> float:
    """Largest final speed [rad/s at the output] whose energy closed form overshoots ``target`` by at most ``limit``.

    Solves ``sqrt((T + k w t_d)^2 + k J w^2) = (1 + limit) T`` for ``w``, the positive
    root of ``(k^2 t_d^2 + k J) w^2 + 2 T k t_d w + T^2 - ((1 + limit) T)^2 = 0``.

    Parameters
    ----------
    rate : float
        The joint's torque rate ``k`` [N m/rad].
    inertia : float
        Inertia at the output ``J`` [kg m^2] (``J1 n^2 + J2``: :func:`reflected_inertia`).
    target : float
        Shut-off torque ``T`` [N m].
    limit : float
        Allowed overshoot [-] (0.05 for 5 %).
    delay : float
        Shut-off delay ``t_d`` [s].
    """
    k, J = rate, inertia
    tp = (1 + limit) * target
    qa, qb, qc = k * k * delay * delay + k * J, 2 * target * k * delay, target * target - tp * tp
    return (-qb + math.sqrt(qb * qb - 4 * qa * qc)) / (2 * qa)
