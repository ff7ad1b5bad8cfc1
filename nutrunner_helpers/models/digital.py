"""The digital drive: the cascade of notebook 13 sampled, held, delayed and quantised (notebook 19).

The controller
--------------
* **current PI** every ``T_c = 1/(f_S m)`` (``m`` samples per PWM period, ``data/drive.yaml``),
  on the current the ADC reads, with the back-EMF fed forward from the measured speed;
* **speed PI** every ``T_w = N T_c`` (``N``: the speed divider), on the speed the encoder gives:
  the difference of two counts over ``T_w`` (the mean speed over the period);
* **discretisation**: each PI ``K_p + K_i/s`` by python-control's
  ``sample_system(..., method="zoh")``, which for a PI is the forward-rectangle integral
  ``x_{k+1} = x_k + K_i T e_k``, ``u_k = K_p e_k + x_k`` (:func:`pi_discrete` builds it, a test holds
  the implementation to it); back-calculation anti-windup in the same form,
  ``x_{k+1} += T (u_sat - u)/T_t`` with ``T_t`` the PI's integral time;
* **zero-order hold**: each output is held over its period (the voltage: the PWM's mean over the period);
* **computation delay** ``d`` periods (0 or 1): an output computed from the samples at ``t_k``
  acts from ``t_{k+d}``;
* **quantisers**: the encoder counts ``floor(phi N_enc/2 pi)``; the ADC rounds to its LSB
  ``2 I_FS/2^b`` and clips to its codes.

The plant between samples
-------------------------
The rigid drivetrain seen from the motor (notebook 13's ``J_eq = J_1 + J_2/n^2``) and, for a
tightening, a joint of rate ``k`` at the output from ``phi = 0`` on::

    phi'  = omega
    J_eq omega' = k_M i - C_v omega - k phi/n^2
    L i'  = u_h - R i - k_E omega

Between two samples the input ``u_h`` is held, so the loop is linear: :class:`SampledDrive` is a
system of the one exact engine (:mod:`~nutrunner_helpers.solver.hybrid`) whose sample instants
are clock events; the controller, the quantisers and the shut-off act in its ``apply`` at
those instants.  Every controller state sits in the augmented state ``z`` as a constant between
samples, so the engine's ``method="Radau"`` path integrates the same held input.

The other routes
----------------
:func:`lifted_loop` assembles the same controller, unquantised and unsaturated, as matrices
on python-control's zoh-discretised plant, lifted to the speed loop's period (a linear
discrete system for ``control.forced_response``); :func:`current_open_loop` and
:func:`speed_open_loop` give the sampled loops' open-loop transfer functions for
``control.stability_margins``; :func:`phase_lost_rule` is the rule of thumb.
"""
from __future__ import annotations

import math
from array import array
from collections.abc import Sequence
from dataclasses import dataclass, replace
from itertools import repeat
from typing import NamedTuple

import numpy as np

from ..loading.parameters import Parameters
from ..solver import hybrid
from .cascade import CascadeTuning, tuning as cascade_tuning

__all__ = ["DigitalSettings", "settings", "speed_tuning", "SampledDrive", "Mode", "simulate_drive",
           "encoder_angle", "adc_current", "pi_discrete", "lifted_loop", "current_open_loop",
           "speed_open_loop", "continuous_margins", "phase_lost_rule", "pi_phase_lag", "speed_lag_sum", "STATES"]

#: Order of the state ``x``: the plant, then the controller's memory (constant between samples).
STATES = ("phi", "omega", "i", "u_h", "u_next", "x_i", "x_w", "iref_h", "iref_next", "phi_prev", "w_meas")
_I = {name: k for k, name in enumerate(STATES)}
NX = len(STATES)
IT, I1 = NX, NX + 1
N = NX + 2
(_PHI, _OMEGA, _CUR, _U_H, _U_NEXT, _X_I, _X_W, _IREF_H, _IREF_NEXT, _PHI_PREV, _W_MEAS) = range(NX)


class _Consts(NamedTuple):
    """What :meth:`SampledDrive.apply` needs at every sample, computed once, each as its property computes it."""

    count: float | None         # one encoder count [rad] (None: ideal)
    lsb: float | None           # one ADC step [A] (None: ideal)
    half: int                   # half the ADC's codes
    t_speed: float              # T_w [s]
    k_over_n: float             # the joint's torque per motor angle [N m/rad]
    ki_w: float                 # k_p,w / T_i,w [A/(rad/s)/s]
    ki_i: float                 # k_p,i / T_i,i [V/A/s]
    kE: float                   # the back-EMF constant [V s/rad]


@dataclass(frozen=True)
class DigitalSettings:
    """The sampled controller's timing and resolution, in SI.

    Attributes
    ----------
    t_current : float
        Current PI period ``T_c`` [s].
    divider : int
        The speed PI runs every ``divider`` current periods: ``T_w = divider T_c``.
    delay : int
        Computation delay in periods of each loop (0 or 1).
    counts : int or None
        Encoder counts per motor revolution (None: an ideal angle sensor).
    adc_bits : int or None
        Current ADC resolution (None: an ideal current sensor).
    adc_full_scale : float
        The ADC reads ``-I_FS .. +I_FS`` [A].
    """

    t_current: float
    divider: int
    delay: int
    counts: int | None
    adc_bits: int | None
    adc_full_scale: float

    @property
    def t_speed(self) -> float:
        """Speed PI period ``T_w = N T_c`` [s]."""
        return self.divider * self.t_current

    @property
    def lsb(self) -> float:
        """One ADC step [A] (``inf`` for an ideal sensor: no step)."""
        return math.inf if self.adc_bits is None else 2.0 * self.adc_full_scale / 2 ** self.adc_bits

    @property
    def count_angle(self) -> float:
        """One encoder count [rad] (``0`` for an ideal sensor)."""
        return 0.0 if self.counts is None else 2.0 * math.pi / self.counts


def settings(params: Parameters, f_current: float | None = None, divider: int | None = None,
             delay: int | None = None, counts: int | None = None, adc_bits: int | None = None,
             ideal: bool = False) -> DigitalSettings:
    """The drive's sampling and resolution from ``data/drive.yaml``, any of them overridden.

    Parameters
    ----------
    params : Parameters
        The loaded parameters (``params.drive``: sections ``values`` and ``digital``).
    f_current : float, optional
        Current PI rate [Hz] (default: the PWM frequency times its samples per period).
    divider : int, optional
        Current periods per speed period.
    delay : int, optional
        Computation delay in periods, 0 or 1.
    counts : int, optional
        Encoder counts per revolution.
    adc_bits : int, optional
        Current ADC bits.
    ideal : bool
        Ideal sensors (no quantisation); ``counts`` and ``adc_bits`` are then ignored.

    Returns
    -------
    DigitalSettings
    """
    v, g = params.drive.section("values"), params.drive.section("digital")
    f_c = v["f_switch"] * g["current_samples_per_period"] if f_current is None else float(f_current)
    if not (f_c > 0 and math.isfinite(f_c)):
        raise ValueError(f"digital drive: the current loop's rate must be a positive frequency, got {f_current!r} Hz")
    div = int(g["speed_divider"]) if divider is None else divider
    d = int(g["computation_delay_periods"]) if delay is None else delay
    cnt = int(g["encoder_counts"]) if counts is None else counts
    bits = int(g["current_adc_bits"]) if adc_bits is None else adc_bits
    for name, value, lo in (("speed divider", div, 1), ("encoder counts", cnt, 4), ("ADC bits", bits, 2)):
        if isinstance(value, bool) or float(value) != int(value) or int(value) < lo:
            raise ValueError(f"digital drive: the {name} must be a whole number of at least {lo}, got {value!r}")
    if d not in (0, 1):
        raise ValueError(f"digital drive: the computation delay is 0 or 1 period, got {delay!r}")
    i_max = v["peak_current_ratio"] * params.motor.I_N
    return DigitalSettings(t_current=1.0 / f_c, divider=int(div), delay=int(d),
                           counts=None if ideal else int(cnt), adc_bits=None if ideal else int(bits),
                           adc_full_scale=g["current_adc_full_scale"] * i_max)


def speed_lag_sum(tun: CascadeTuning, params: Parameters, s: DigitalSettings) -> float:
    """The speed loop's small lags, summed [s]: the closed current loop and every sampling delay.

    ``L/k_p,i`` (the closed continuous current loop, ``1/(1 + s L/k_p,i)``), plus the current
    loop's hold and delay ``(1/2 + d) T_c``, plus the speed loop's hold, delay and the encoder's
    mean over a period ``(1/2 + d + 1/2) T_w``.

    Parameters
    ----------
    tun : CascadeTuning
        Notebook 13's tuning (its current PI is kept).
    params : Parameters
        The loaded parameters (the motor's ``L``).
    s : DigitalSettings
        The sampling.
    """
    return params.motor.L / tun.kp_i + (0.5 + s.delay) * s.t_current + (1.0 + s.delay) * s.t_speed


def speed_tuning(params: Parameters, s: DigitalSettings, tun: CascadeTuning | None = None) -> CascadeTuning:
    """Notebook 13's cascade with the speed PI tuned again for the sampled loop.

    The current PI stays (modulus optimum on ``T_sigma`` of ``data/drive.yaml``); the speed PI is
    the symmetrical optimum on the sum of the speed loop's small lags (:func:`speed_lag_sum`)
    instead of ``T_sub``: ``k_p,w = J_eq/(a T_sum k_M)``, ``T_i,w = a^2 T_sum``.

    Parameters
    ----------
    params : Parameters
        The loaded parameters.
    s : DigitalSettings
        The sampling.
    tun : CascadeTuning, optional
        The continuous tuning to start from (default: :func:`cascade.tuning`).
    """
    tun = cascade_tuning(params) if tun is None else tun
    t_sum = speed_lag_sum(tun, params, s)
    return replace(tun, kp_w=tun.j_eq / (tun.a * t_sum * params.motor.kM), ti_w=tun.a ** 2 * t_sum,
                   t_prefilter=tun.a ** 2 * t_sum)


def encoder_angle(phi: float, s: DigitalSettings) -> float:
    """The angle an incremental encoder reports for the true angle: whole counts.

    Parameters
    ----------
    phi : float
        True angle [rad].
    s : DigitalSettings
        Its counts (None: the angle itself).
    """
    return _encoder(float(phi), None if s.counts is None else s.count_angle)


def _encoder(phi: float, count: float | None) -> float:
    """:func:`encoder_angle` with one count [rad] given (None: ideal), as the drive's every sample calls it."""
    return phi if count is None else math.floor(phi / count + 1e-12) * count


def adc_current(i: float, s: DigitalSettings) -> float:
    """The current the ADC reports for the true current: rounded to its LSB, clipped to its codes.

    Parameters
    ----------
    i : float
        True current [A].
    s : DigitalSettings
        Its bits and range (None bits: the current itself).
    """
    if s.adc_bits is None:
        return float(i)
    return _adc(float(i), s.lsb, 2 ** (s.adc_bits - 1))


def _adc(i: float, lsb: float | None, half: int) -> float:
    """:func:`adc_current` with its step [A] (None: ideal) and half its codes given, as every sample calls it."""
    if lsb is None:
        return i
    code = round(i / lsb)                               # the nearest code, clipped to the ADC's codes
    return (code if -half <= code < half else (-half if code < 0 else half - 1)) * lsb


class Mode(NamedTuple):
    """``k``: the index of the next sample (at ``k T_c``); ``phase``: ``"run"`` or ``"off"`` (shut off)."""

    k: int
    phase: str


class _Modes(Sequence):
    """The modes after ``m`` samples from the index ``k0`` on, in the phase ``base``, the last in
    ``last``; ``stopped``: the last sample stopped the run and left its mode as it was.  A sequence
    that makes each :class:`Mode` when read, so that a run's ten thousand cost nothing until a
    read-out asks."""

    def __init__(self, k0: int, m: int, base: str, last: str, stopped: bool = False):
        self.k0, self.m, self.base, self.last, self.stopped = k0, m, base, last, stopped

    def __len__(self):
        return self.m

    def __getitem__(self, j):
        if j < 0:
            j += self.m
        if not 0 <= j < self.m:
            raise IndexError(j)
        if j < self.m - 1:
            return Mode(self.k0 + j, self.base)
        return Mode(self.k0 + j - self.stopped, self.last)

    def __iter__(self):
        yield from map(Mode, range(self.k0, self.k0 + self.m - 1), repeat(self.base))
        yield self[self.m - 1]


def _e(name: str) -> np.ndarray:
    r = np.zeros(N)
    r[_I[name] if name in _I else {"t": IT, "one": I1}[name]] = 1.0
    return r


class SampledDrive:
    """The sampled cascade on the rigid drivetrain, a system of the exact engine (module docstring).

    Parameters
    ----------
    params : Parameters
        The loaded parameters.
    tun : CascadeTuning
        The gains and limits (:func:`speed_tuning`).
    s : DigitalSettings
        The sampling and the quantisers.
    speed : float
        Motor-speed reference [rad/s], a step at ``t = 0``.
    joint_rate : float
        The joint's rate at the output [N m/rad] from ``phi = 0`` on (0: no joint).
    target : float, optional
        Shut off when a torque sample (taken with the speed PI) reaches it [N m]; then the
        current reference is 0, and the run stops at the first sample at which the rotor stands
        or turns back (the torque's peak, where the rotor stops, lies before it: the run's exact
        read-outs find it between the samples).
    saturate : bool
        Limit the current reference to ``+-I_max`` and the voltage to ``+-U`` (False: the linear loop).
    """

    kind = "sampled drive"

    def __init__(self, params: Parameters, tun: CascadeTuning, s: DigitalSettings, speed: float,
                 joint_rate: float = 0.0, target: float | None = None, saturate: bool = True):
        self.params, self.tun, self.s = params, tun, s
        self.speed, self.k, self.target, self.saturate = float(speed), float(joint_rate), target, saturate
        self.state_names, self.nx, self.x0 = STATES, NX, None
        m, n = params.motor, tun.n
        M = np.zeros((N, N))
        M[_I["phi"]] = _e("omega")
        M[_I["omega"]] = (m.kM * _e("i") - m.Cv * _e("omega") - self.k / n ** 2 * _e("phi")) / tun.j_eq
        M[_I["i"]] = (_e("u_h") - m.R * _e("i") - m.kE * _e("omega")) / m.L
        M[IT] = _e("one")
        M.setflags(write=False)
        self.M = M
        self.t_release = None
        self.t_detect = None
        self._q = _Consts(count=None if s.counts is None else s.count_angle,
                          lsb=None if s.adc_bits is None else s.lsb,
                          half=0 if s.adc_bits is None else 2 ** (s.adc_bits - 1),
                          t_speed=s.t_speed, k_over_n=self.k / tun.n, ki_w=tun.kp_w / tun.ti_w,
                          ki_i=tun.kp_i / tun.ti_i, kE=m.kE)
        self._clock = _e("t")
        self._rows = {
            "time": _e("t"), "angle_motor": _e("phi"), "speed_motor": _e("omega"), "current": _e("i"),
            "voltage": _e("u_h"), "current_reference": _e("iref_h"), "speed_measured": _e("w_meas"),
            "integral_current": _e("x_i"), "integral_speed": _e("x_w"),
            "torque_joint": self.k / n * _e("phi"), "speed_out": _e("omega") / n,
            "speed_error": self.speed * _e("one") - _e("omega"),
            "angle_error": self.speed * _e("t") - _e("phi"),
        }

    # -- the engine's protocol ---------------------------------------------------------------
    def matrix(self, mode: Mode) -> np.ndarray:
        """The one matrix of every mode: the plant with the held voltage (the controller acts in :meth:`apply`).

        Parameters
        ----------
        mode : Mode
            The mode (it does not change the matrix).
        """
        return self.M

    def events(self, mode: Mode) -> list:
        """The next sample, a clock event (after the shut-off too: the run stops at a sample).

        Parameters
        ----------
        mode : Mode
            The mode: the next sample's index and the phase.
        """
        row = self._clock.copy()
        row[I1] = -mode.k * self.s.t_current
        return [hybrid.Event("sample", row, +1, clock=True)]

    def signal_rows(self, mode: Mode) -> dict:
        """Every named signal as a row over ``z`` (the same in every mode).

        Parameters
        ----------
        mode : Mode
            The mode.
        """
        return self._rows

    def reference_matrix(self) -> np.ndarray:
        return self.M

    def describe(self) -> str:
        s = self.s
        return (f"sampled drive (T_c = {1e6 * s.t_current:.4g} us, T_w = {1e6 * s.t_speed:.4g} us, delay {s.delay}, "
                f"{s.counts or 'ideal'} counts, {s.adc_bits or 'ideal'} bits)")

    def apply(self, name: str, t: float, z: np.ndarray, mode: Mode):
        """At a sample: measure, update the PIs (speed first when it is due), hold the outputs.

        Parameters
        ----------
        name : str
            ``"sample"``.
        t : float
            The sample's instant [s].
        z : ndarray
            The augmented state, changed in place (the controller's memory).
        mode : Mode
            The mode before the sample.

        Returns
        -------
        (Mode, bool)
            The mode after it, and whether the run stops.
        """
        posts, k, phase, stop = self._samples(z[:NX].tolist(), mode, t)
        z[:NX] = posts
        return Mode(k, phase), stop

    def clock_periods(self, Phi: np.ndarray, z: np.ndarray, mode: Mode, h: float, t_end: float):
        """Many sample periods at once, for the engine (its optional protocol method): each the
        plant's exact flow ``Phi = expm(M h)`` over one period, then :meth:`apply`'s sample.

        The same arithmetic as the engine's own period loop with :meth:`apply` (a test holds them
        together), in Python's floats: only ``phi, omega, i`` move between samples, so their three
        rows of ``Phi`` are the whole flow.  It stops before a period that is not exactly ``h`` long
        (the engine takes that one), before the horizon, before a state beyond 1e12 (the engine
        flags the run unstable), after the shut-off's sample (a stretch has one phase), and at the
        sample that stops the run.

        Parameters
        ----------
        Phi : (N, N) ndarray
            ``expm(M h)`` [-].
        z : (N,) ndarray
            The augmented state after the last sample.
        mode : Mode
            The mode after it.
        h : float
            The period [s] (the current PI's ``T_c``).
        t_end : float
            The horizon [s]: no sample at or after it.

        Returns
        -------
        (t, pre, post, modes, name, stop) or None
            The samples' instants (m,) [s], the augmented states before and after each sample
            (N, m), the mode after each (a sequence), the clock event's name, and whether the last
            sample stops the run; None when no exact period fits, or the plant moves with more
            than its three states.
        """
        plant = (_PHI, _OMEGA, _CUR)
        cols = (_PHI, _OMEGA, _CUR, _U_H)
        rows = Phi[list(plant)]
        if np.any(np.delete(rows, cols, axis=1)[:, :NX]):
            return None                                   # the plant moves with more than its three states
        flow = [float(rows[r, c]) for r in range(3) for c in cols]
        x0 = z[:NX].tolist()
        posts, k, phase, stop = self._samples(x0, mode, float(z[IT]), flow=flow, h=h, t_end=t_end)
        m = len(posts) // NX
        if not m:
            return None
        post = np.empty((N, m))
        post[:NX] = np.frombuffer(posts, dtype=float).reshape(m, NX).T
        t = self.s.t_current * np.arange(mode.k, mode.k + m, dtype=float)
        post[IT], post[I1] = t, 1.0
        pre = post.copy()
        pre[_U_H:NX, 0] = x0[_U_H:]                       # before a sample: the memory of the one before
        pre[_U_H:NX, 1:] = post[_U_H:NX, :-1]
        return t, pre, post, _Modes(mode.k + 1, m, mode.phase, phase, stopped=stop), "sample", stop

    def _samples(self, x: list, mode: Mode, t0: float, flow: list | None = None, h: float = 0.0,
                 t_end: float = math.inf):
        """The controller's samples in Python floats: one at ``t0`` on ``x`` (``flow`` None, for
        :meth:`apply`), or period after period, the plant first flowed by ``flow`` (the rows of
        ``phi, omega, i`` over ``phi, omega, i, u_h``), for :meth:`clock_periods`.

        Returns ``(posts, k, phase, stop)``: the NX states after each sample, one after the other
        in an ``array("d")``, the mode after the last, and whether the run stops there (after the
        shut-off, the first sample at which the rotor stands or turns back: the controller leaves
        that sample as it is).
        """
        s, tun, q = self.s, self.tun, self._q
        d, div, Tc, Ts = s.delay, s.divider, s.t_current, q.t_speed
        count, lsb, half = q.count, q.lsb, q.half
        kp_w, ki_w, ti_w, i_max = tun.kp_w, q.ki_w, tun.ti_w, tun.i_max
        kp_i, ki_i, ti_i, u_max, kE = tun.kp_i, q.ki_i, tun.ti_i, tun.u_max, q.kE
        speed, target, k_over_n, saturate = self.speed, self.target, q.k_over_n, self.saturate
        phi, om, cur, u_h, u_next, x_i, x_w, iref_h, iref_next, phi_prev, w_meas = x
        k, phase = mode
        phase0 = phase
        posts = array("d")
        keep = posts.extend
        stop = False
        if flow is None:
            n, t = 1, t0
        else:
            a0, a1, a2, b0, c0, c1, c2, b1, e0, e1, e2, b2 = flow
            n, t = int(max(0.0, min((t_end - t0) / h + 2.0, 1e9))), t0
        ulp, encoder, adc = math.ulp, _encoder, _adc
        for _ in range(n):
            if flow is not None:
                t_p = k * Tc
                if not (t_p < t_end and abs((t_p - t) - h) <= 2.0 * ulp(t_p)):
                    break                                 # not one exact period, or the horizon: the engine's
                p1 = a0 * phi + a1 * om + a2 * cur + b0 * u_h
                o1 = c0 * phi + c1 * om + c2 * cur + b1 * u_h
                i1 = e0 * phi + e1 * om + e2 * cur + b2 * u_h
                if not (-1e12 < p1 < 1e12 and -1e12 < o1 < 1e12 and -1e12 < i1 < 1e12):
                    break                                 # blown up (or NaN): the engine flags it
                phi, om, cur, t = p1, o1, i1, t_p
            if phase == "off" and om <= 0.0:              # the rotor has stopped: the run ends here
                keep((phi, om, cur, u_h, u_next, x_i, x_w, iref_h, iref_next, phi_prev, w_meas))
                stop = True
                break
            if k % div == 0:                              # the speed loop's sample
                phi_m = encoder(phi, count)
                w_meas = (phi_m - phi_prev) / Ts
                phi_prev = phi_m
                if phase == "run" and target is not None and self.t_detect is None and k_over_n * phi >= target:
                    self.t_detect = t                     # the torque sample reaches the target
                    phase = "off"
                if phase == "off":
                    iref = x_w = 0.0
                else:
                    e = speed - w_meas
                    u = kp_w * e + x_w
                    iref = (i_max if u > i_max else -i_max if u < -i_max else u) if saturate else u
                    x_w = x_w + Ts * (ki_w * e + (iref - u) / ti_w)
                if d:
                    iref_h, iref_next = iref_next, iref
                else:
                    iref_h = iref
                if phase == "off" and self.t_release is None and (not d or iref_h == 0.0):
                    self.t_release = t
            e = iref_h - adc(cur, lsb, half)
            u = kp_i * e + x_i + kE * w_meas
            u_sat = (u_max if u > u_max else -u_max if u < -u_max else u) if saturate else u
            x_i = x_i + Tc * (ki_i * e + (u_sat - u) / ti_i)
            if d:
                u_h, u_next = u_next, u_sat
            else:
                u_h = u_sat
            k += 1
            keep((phi, om, cur, u_h, u_next, x_i, x_w, iref_h, iref_next, phi_prev, w_meas))
            if phase != phase0:
                break                                     # shut off: a stretch has one phase (its modes, _Modes)
        return posts, k, phase, stop

    # -- a start ---------------------------------------------------------------------------
    def initial(self, phi0: float = 0.0, omega0: float = 0.0) -> tuple[np.ndarray, Mode]:
        """``(z0, mode)`` at ``t = 0`` after the first sample, the controller's memory consistent with the start.

        Parameters
        ----------
        phi0 : float
            Motor angle [rad] (the joint's torque follows from it).
        omega0 : float
            Motor speed [rad/s], steady.
        """
        m, tun, c = self.params.motor, self.tun, _I
        z = np.zeros(N)
        z[I1] = 1.0
        torque = self.k / tun.n * phi0
        i0 = (torque / tun.n + m.Cv * omega0) / m.kM
        phi_m = encoder_angle(phi0, self.s)
        z[c["phi"]], z[c["omega"]], z[c["i"]] = phi0, omega0, i0
        z[c["phi_prev"]] = encoder_angle(phi0 - omega0 * self.s.t_speed, self.s)
        z[c["w_meas"]] = (phi_m - z[c["phi_prev"]]) / self.s.t_speed
        z[c["x_w"]] = i0
        z[c["iref_h"]] = z[c["iref_next"]] = i0
        u0 = m.R * i0 + m.kE * omega0
        z[c["u_h"]] = z[c["u_next"]] = u0
        z[c["x_i"]] = u0 - m.kE * z[c["w_meas"]]
        mode, _ = self.apply("sample", 0.0, z, Mode(0, "run"))
        return z, mode


def simulate_drive(drive: SampledDrive, t_end: float, phi0: float = 0.0, omega0: float = 0.0,
                   method: str = "exact", rtol: float = 1e-10, atol: float = 1e-12) -> hybrid.SimResult:
    """Run a :class:`SampledDrive` from ``(phi0, omega0)`` for ``t_end`` on the one engine.

    Parameters
    ----------
    drive : SampledDrive
        The system (it keeps its shut-off instants: build a new one per run).
    t_end : float
        Horizon [s].
    phi0, omega0 : float
        Motor angle [rad] and speed [rad/s] at ``t = 0`` (a steady run there).
    method : str
        ``"exact"``, or ``"Radau"`` for the engine's reference path with the same held inputs.
    rtol, atol : float
        Tolerances of the reference path [-] (relative) and [the states' units] (absolute).

    Returns
    -------
    SimResult
        Signals ``angle_motor``, ``speed_motor``, ``current``, ``voltage``, ``current_reference``,
        ``speed_measured``, ``torque_joint``, ``speed_out``, ``speed_error``, ``angle_error`` ...; its
        status is ``"stopped"`` when the rotor stopped after a shut-off.
    """
    if not (t_end > 0 and math.isfinite(t_end)):
        raise ValueError(f"simulate_drive: the horizon must be a positive time, got {t_end!r} s")
    z0, mode = drive.initial(phi0, omega0)
    pieces, events, status = hybrid.run(drive, z0, mode, t_end, drive.s.t_current, method=method,
                                        rtol=rtol, atol=atol, describe=drive.describe())
    t, Z, sig = hybrid.assemble(drive, pieces)
    return hybrid.SimResult(t=t, x=Z[:NX], signals_=sig, status=status, flags=[], events=events,
                            method=method, stop_time=float(t[-1]), loop=drive, pieces=pieces)


# -- the other routes: python-control ---------------------------------------------------------
def pi_discrete(kp: float, ti: float, T: float):
    """A PI ``k_p (1 + 1/(s T_i))`` discretised by python-control's ``sample_system`` (zoh).

    Parameters
    ----------
    kp : float
        Proportional gain [the loop's unit, e.g. V/A].
    ti : float
        Integral time [s].
    T : float
        Sampling period [s].
    """
    import control

    return control.sample_system(control.tf([kp * ti, kp], [ti, 0.0]), T, method="zoh")


def _plant_ss(params: Parameters, tun: CascadeTuning, joint_rate: float = 0.0):
    import control

    m, n = params.motor, tun.n
    A = np.array([[0.0, 1.0, 0.0],
                  [-joint_rate / n ** 2 / tun.j_eq, -m.Cv / tun.j_eq, m.kM / tun.j_eq],
                  [0.0, -m.kE / m.L, -m.R / m.L]])
    B = np.array([[0.0], [0.0], [1.0 / m.L]])
    return control.ss(A, B, np.eye(3), np.zeros((3, 1)))


def lifted_loop(params: Parameters, tun: CascadeTuning, s: DigitalSettings, joint_rate: float = 0.0,
                open_at: str | None = None):
    """The sampled cascade without quantisers or limits, as a linear discrete system at ``T_w``.

    The plant is python-control's ``sample_system(..., "zoh")`` at ``T_c``; the controller's
    difference equations (the module docstring) are matrices over the state ``x = STATES``;
    one speed period is the speed update followed by ``N`` current updates and plant steps
    (lifting).  The state is the one just before a speed sample.

    Parameters
    ----------
    params : Parameters
        The loaded parameters.
    tun : CascadeTuning
        Gains (the limits are not applied).
    s : DigitalSettings
        The sampling (its quantisers are ignored).
    joint_rate : float
        Joint rate at the output [N m/rad].
    open_at : str, optional
        ``"speed"``: break the loop at the speed PI's output (input: the current reference the
        speed PI would give, output: the one it gives), for the margins; default the closed loop
        with input the speed reference [rad/s] and the plant's states as outputs.

    Returns
    -------
    control.StateSpace
        Discrete, ``dt = T_w``.
    """
    import control

    Pd = control.sample_system(_plant_ss(params, tun, joint_rate), s.t_current, method="zoh")
    m, d = params.motor, s.delay
    nz = NX + 2                                      # x, the reference r and the broken loop's input v
    ir, iv = NX, NX + 1

    def e(name):
        r = np.zeros(nz)
        r[_I[name] if name in _I else {"r": ir, "v": iv}[name]] = 1.0
        return r

    def update(rows):
        U = np.eye(nz)
        for name, row in rows.items():
            U[_I[name]] = row
        return U

    # the speed sample (the angle is measured; mean speed over the period)
    w_m = (e("phi") - e("phi_prev")) / s.t_speed
    err = e("r") - w_m
    u_w = tun.kp_w * err + e("x_w")
    iref = e("v") if open_at == "speed" else u_w
    S = update({"phi_prev": e("phi"), "w_meas": w_m, "x_w": e("x_w") + s.t_speed * tun.kp_w / tun.ti_w * err,
                **({"iref_h": e("iref_next"), "iref_next": iref} if d else {"iref_h": iref})})
    # one current sample, then the plant over T_c with the held voltage
    e_i = e("iref_h") - e("i")
    u = tun.kp_i * e_i + e("x_i") + m.kE * e("w_meas")
    C = update({"x_i": e("x_i") + s.t_current * tun.kp_i / tun.ti_i * e_i,
                **({"u_h": e("u_next"), "u_next": u} if d else {"u_h": u})})
    P = np.eye(nz)
    ip = [_I["phi"], _I["omega"], _I["i"]]
    P[np.ix_(ip, ip)] = Pd.A
    P[ip, _I["u_h"]] = Pd.B[:, 0]
    F = np.linalg.matrix_power(P @ C, s.divider) @ S
    A = F[:NX, :NX]
    if open_at == "speed":
        B = F[:NX, [iv]]
        Cy = u_w[None, :NX]
        return control.ss(A, B, -Cy, np.zeros((1, 1)), s.t_speed)
    B = F[:NX, [ir]]
    return control.ss(A, B, np.eye(NX)[ip], np.zeros((3, 1)), s.t_speed)


def current_open_loop(params: Parameters, tun: CascadeTuning, T: float, delay: int):
    """The sampled current loop's open loop ``C(z) z^-d P(z)`` at the period ``T`` [s].

    ``P`` is ``1/(R + s L)`` (the back-EMF fed forward) discretised with zoh, ``C`` the PI
    (:func:`pi_discrete`), ``d`` the computation delay in periods.

    Parameters
    ----------
    params : Parameters
        The loaded parameters.
    tun : CascadeTuning
        The current PI's gains.
    T : float
        Sampling period [s].
    delay : int
        Computation delay in periods.
    """
    import control

    m = params.motor
    P = control.sample_system(control.tf([1.0], [m.L, m.R]), T, method="zoh")
    z = control.tf([1.0, 0.0], [1.0], T)
    return pi_discrete(tun.kp_i, tun.ti_i, T) * P / z ** delay


def speed_open_loop(params: Parameters, tun: CascadeTuning, s: DigitalSettings):
    """The sampled speed loop broken at the speed PI's output, exact (lifted: :func:`lifted_loop`).

    Parameters
    ----------
    params : Parameters
        The loaded parameters.
    tun : CascadeTuning
        The gains.
    s : DigitalSettings
        The sampling.
    """
    return lifted_loop(params, tun, s, open_at="speed")


def continuous_margins(params: Parameters, tun: CascadeTuning, loop: str = "current") -> tuple[float, float]:
    """``(phase margin [rad], crossover [rad/s])`` of the continuous loop without any small delay.

    ``"current"``: the PI on ``1/(R + s L)``; ``"speed"``: the speed PI on the closed
    continuous current loop ``1/(1 + s L/k_p,i)`` and ``k_M/(s J_eq)``.

    Parameters
    ----------
    params : Parameters
        The loaded parameters.
    tun : CascadeTuning
        The gains.
    loop : str
        ``"current"`` or ``"speed"``.
    """
    import control

    m = params.motor
    s = control.tf("s")
    if loop == "current":
        L = tun.kp_i * (1 + s * tun.ti_i) / (s * tun.ti_i) / (m.R + s * m.L)
    elif loop == "speed":
        L = (tun.kp_w * (1 + s * tun.ti_w) / (s * tun.ti_w) / (1 + s * m.L / tun.kp_i)
             * m.kM / (s * tun.j_eq + m.Cv))
    else:
        raise ValueError(f"continuous_margins: loop is 'current' or 'speed', got {loop!r}")
    _, pm, _, _, wpc, _ = control.stability_margins(L)
    return math.radians(pm), float(wpc)


def phase_lost_rule(w_gc: float, T: float, delay_periods: float) -> float:
    """The rule of thumb for the phase a sampled loop loses at its crossover [rad].

    ``w_gc T/2`` for the zero-order hold plus ``w_gc T_d`` for the computation delay ``T_d = d T``.

    Parameters
    ----------
    w_gc : float
        Gain crossover [rad/s].
    T : float
        Sampling period [s].
    delay_periods : float
        Computation delay ``d`` in periods [-].
    """
    return w_gc * T / 2 + w_gc * delay_periods * T


def pi_phase_lag(kp: float, ti: float, T: float, w: float) -> float:
    """The phase [rad] the zoh-discretised PI (:func:`pi_discrete`) lags the continuous one at ``w``.

    The forward-rectangle integral ``K_i T/(z - 1)`` is ``K_i/(j w)`` times ``e^{-j w T/2}`` times a real
    gain, so the PI's integral part lags by ``w T/2``; the PI as a whole by less, by its share.

    Parameters
    ----------
    kp : float
        Proportional gain [the loop's unit, e.g. V/A].
    ti : float
        Integral time [s].
    T : float
        Sampling period [s].
    w : float
        Frequency [rad/s].
    """
    c = kp * (1 + 1 / (1j * w * ti))
    cd = complex(pi_discrete(kp, ti, T)(np.exp(1j * w * T)))
    return float(np.angle(c) - np.angle(cd))
