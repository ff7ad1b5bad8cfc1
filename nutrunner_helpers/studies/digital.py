"""Notebook 19's studies of the digital drive: margins, the shut-off's overshoot, the quantisers' cycles.

Each is a function of the parameters and the sampling (:class:`~nutrunner_helpers.models.digital.DigitalSettings`),
used alike by the notebook, its live panel and the benchmark.
"""
from __future__ import annotations

import math

from ..loading.parameters import Parameters
from ..models import digital as D
from ..models.cascade import CascadeTuning
from ..models.digital import DigitalSettings
from ..models.program import load_joint
from ..models.tightening import energy_overshoot

__all__ = ["margins", "gain_margin", "phase_margin", "shutoff", "limit_cycle", "adc_ripple", "START_SHARE"]

#: The shut-off runs start at this share of the target torque, turning steadily (the torque still rises).
START_SHARE = 0.95


def margins(params: Parameters, tun: CascadeTuning, s: DigitalSettings, continuous: dict | None = None) -> dict:
    """Exact margins of the sampled current and speed loops (python-control), and the rule beside them.

    Parameters
    ----------
    params : Parameters
        The loaded parameters.
    tun : CascadeTuning
        The gains.
    s : DigitalSettings
        The sampling.
    continuous : dict, optional
        ``{"current": (pm, w_gc), "speed": (pm, w_gc)}`` of the continuous loops [rad, rad/s], if the
        caller keeps them (they do not depend on ``s``); default :func:`digital.continuous_margins`.

    Returns
    -------
    dict
        Per loop (``"current"``, ``"speed"``): ``pm`` [rad], ``gm`` [-], ``w_gc`` [rad/s], ``delay_margin``
        ``pm/w_gc`` [s], the continuous loop's ``pm_continuous`` [rad] and ``w_continuous`` [rad/s], and
        ``pm_rule`` [rad], the continuous margin less the rule's phase lost (every hold and delay of the loop).
    """
    out = {}
    for loop, L, lags in (
            ("current", D.current_open_loop(params, tun, s.t_current, s.delay), (0.5 + s.delay) * s.t_current),
            ("speed", D.speed_open_loop(params, tun, s),
             (0.5 + s.delay) * s.t_current + (1.0 + s.delay) * s.t_speed)):
        response = _response(L)                     # one frequency response for both margins
        pm, w_gc = _phase_margin(response)
        gm = _gain_margin(response)
        pm_c, w_c = continuous[loop] if continuous else D.continuous_margins(params, tun, loop)
        out[loop] = {"pm": pm, "gm": float(gm), "w_gc": float(w_gc),
                     "delay_margin": pm / w_gc if w_gc > 0 else math.nan,
                     "pm_continuous": pm_c, "w_continuous": w_c, "pm_rule": pm_c - w_c * lags}
    return out


def gain_margin(L) -> float:
    """The gain margin of a discrete open loop from its crossings of the negative real axis on ``(0, pi/T]``.

    python-control 0.10.2's ``stability_margins`` reports a phase crossover at ``w = 0`` with a
    gain margin of about 1e-14 for a sampled PI on a first-order plant (the loop's pole at
    ``z = 1``), so the crossings are found here: ``Im L(e^{j w T}) = 0`` with ``Re L < 0`` on a grid of
    4001 points, each refined by Brent's method, and Nyquist's ``z = -1`` itself.

    Parameters
    ----------
    L : control.TransferFunction or control.StateSpace
        A discrete SISO open loop (``L.dt > 0``).

    Returns
    -------
    float
        ``1/|L|`` at the crossing of the largest ``|L|`` (``inf`` when there is none).
    """
    return _gain_margin(_response(L))


def _gain_margin(response) -> float:
    import numpy as np
    from scipy.optimize import brentq

    f, w, v = response
    gains = []
    # the grid brackets; the exact route decides.  The last interval ends on Nyquist's z = -1, where
    # Im L = 0 for every real loop (its sign there is round-off): that point is checked on its own below
    im = v.imag[:-1]
    for k in np.flatnonzero(np.sign(im[:-1]) * np.sign(im[1:]) < 0):
        if f(w[k]).imag * f(w[k + 1]).imag >= 0:
            continue
        wc = brentq(lambda x: f(x).imag, w[k], w[k + 1], xtol=1e-12 * w[k + 1])
        if f(wc).real < 0:
            gains.append(abs(f(wc)))
    end = f(w[-1])                          # z = -1, from the exact route
    if end.real < 0 and abs(end.imag) <= 1e-9 * abs(end):
        gains.append(abs(end))
    return 1.0 / max(gains) if gains else math.inf


def phase_margin(L) -> tuple[float, float]:
    """``(phase margin [rad], crossover [rad/s])`` of a discrete open loop, at its first ``|L| = 1`` on ``(0, pi/T]``.

    The crossing is bracketed on the grid of :func:`gain_margin` and refined by Brent's method; the
    phase is ``arg L + pi`` wrapped to ``(-pi, pi]``; it is the same grid as :func:`gain_margin`'s, so
    both margins come from one frequency response.

    Parameters
    ----------
    L : control.TransferFunction or control.StateSpace
        A discrete SISO open loop (``L.dt > 0``).
    """
    return _phase_margin(_response(L))


def _phase_margin(response) -> tuple[float, float]:
    import numpy as np
    from scipy.optimize import brentq

    f, w, v = response
    g = np.abs(v) - 1.0
    ks = [int(k) for k in np.flatnonzero(np.sign(g[:-1]) * np.sign(g[1:]) < 0)
          if (abs(f(w[k])) - 1.0) * (abs(f(w[k + 1])) - 1.0) < 0]        # the grid brackets, the exact route decides
    if not ks:
        return math.inf, math.nan
    k = ks[0]
    wc = brentq(lambda x: abs(f(x)) - 1.0, w[k], w[k + 1], xtol=1e-12 * w[k + 1])
    pm = math.remainder(float(np.angle(f(wc))) + math.pi, 2 * math.pi)
    return pm, wc


def _response(L):
    """``(f, w, v)``: ``f(w)`` the frequency response of a discrete loop, and its values ``v`` on a grid ``w`` of (0, pi/T].

    For a state space the grid's values only bracket the crossings, so they come from one complex
    Schur form ``A = U T U^H`` and a back substitution in ``T`` for all points at once (about ten
    times faster than a solve per point; 1e-10 of the LU solve here); ``f``, from which every margin
    is read, is the LU solve of ``(zI - A) x = B`` at its frequency.
    """
    import numpy as np

    T = float(L.dt)
    w = np.linspace(0.0, math.pi / T, 4001)[1:]
    zs = np.exp(1j * w * T)
    if hasattr(L, "A"):             # a state space: C (zI - A)^-1 B + D
        A, B, C, Dm = (np.asarray(x, dtype=float) for x in (L.A, L.B, L.C, L.D))

        def resp(z):
            x = np.linalg.solve(z * np.eye(A.shape[0]) - A, B[:, 0].astype(complex))
            return complex(C[0] @ x + Dm[0, 0])

        f = (lambda w: resp(np.exp(1j * w * T)))
        try:
            v = _schur_response(A, B[:, 0], C[0], Dm[0, 0], zs)
        except np.linalg.LinAlgError:           # no Schur form: a solve at every point
            v = np.full(zs.size, np.nan, dtype=complex)
        if not np.all(np.isfinite(v)):
            v = np.array([resp(z) for z in zs])
        return f, w, v

    def resp_tf(zs):
        return np.asarray(L(np.atleast_1d(zs))).reshape(-1)
    f = (lambda w: complex(resp_tf(np.exp(1j * w * T))[0]))
    return f, w, resp_tf(zs)


def _schur_response(A, b, c, d: float, zs):
    """``c (zI - A)^-1 b + d`` at every ``z`` of ``zs``: one complex Schur form, then back substitution."""
    import numpy as np
    from scipy.linalg import schur

    Ts, U = schur(A, output="complex")
    bt, ct = U.conj().T @ b, c @ U
    n = A.shape[0]
    x = np.empty((n, zs.size), dtype=complex)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for i in range(n - 1, -1, -1):          # (z - T_ii) x_i - sum_j>i T_ij x_j = bt_i
            x[i] = (bt[i] + Ts[i, i + 1:] @ x[i + 1:]) / (zs - Ts[i, i])
    return ct @ x + d


def shutoff(params: Parameters, s: DigitalSettings, tun: CascadeTuning | None = None, joint: str = "hard",
            speed: float | None = None, target: float | None = None) -> dict:
    """One shut-off of the sampled drive on a joint, exact, and the energy closed form with the wait added.

    The run starts at :data:`START_SHARE` of the target, turning steadily at the final speed; the
    torque is sampled with the speed PI, and the shut-off (current reference 0) acts a computation
    delay after the sample that reached the target.

    Parameters
    ----------
    params : Parameters
        The loaded parameters (the default program's final step: speed and target).
    s : DigitalSettings
        The sampling.
    tun : CascadeTuning, optional
        The gains (default: :func:`digital.speed_tuning` for ``s``).
    joint : str
        A joint of ``data/joints.yaml``.
    speed : float, optional
        Final speed at the output [rad/s].
    target : float, optional
        Target torque [N m].

    Returns
    -------
    dict
        ``result`` (the run), ``peak`` [N m], ``overshoot`` [-], ``t_cross`` [s] (the true crossing),
        ``wait`` [s] (crossing to release), ``speed_at_cross``, ``speed_set`` and ``speed_max_after`` (the
        largest output speed after the crossing) [rad/s]; the energy closed form [N m] with the wait
        (``closed``), without it (``closed_energy``), and at the set speed with the wait and the closed current
        loop's time ``L/k_p,i`` added (``closed_upper``).
    """
    prog = params.program
    target = prog.final.target_torque if target is None else float(target)
    speed = prog.final.speed if speed is None else float(speed)
    j = load_joint(params, joint, target_torque=target)
    tun = D.speed_tuning(params, s) if tun is None else tun
    n = tun.n
    drive = D.SampledDrive(params, tun, s, speed=n * speed, joint_rate=j.rate, target=target)
    res = D.simulate_drive(drive, 1.0, phi0=START_SHARE * target / j.rate * n, omega0=n * speed)
    if res.status != "stopped" or drive.t_release is None:
        raise ValueError(f"digital shut-off: the run did not shut off and stop ({res.status})")
    # the sampled torque reached the target at t_detect, so the true torque crossed it before
    t_cross = res.crossings("torque_joint", target, t_to=drive.t_detect)[0][0]
    w_c = res.at("speed_out", t_cross)
    wait = drive.t_release - t_cross
    peak = res.extremum("torque_joint", "max")[1]
    lag = params.motor.L / tun.kp_i
    return {"result": res, "peak": peak, "overshoot": peak / target - 1.0, "t_cross": t_cross, "wait": wait,
            "speed_at_cross": w_c, "target": target, "joint": j, "speed_set": speed,
            "speed_max_after": res.extremum("speed_out", "max", t_from=t_cross)[1],
            "closed": energy_overshoot(params, j, w_c, target, delay=wait),
            "closed_energy": energy_overshoot(params, j, w_c, target),
            "closed_upper": energy_overshoot(params, j, max(speed, w_c), target, delay=wait + lag)}


def limit_cycle(params: Parameters, s: DigitalSettings, tun: CascadeTuning | None = None,
                counts_per_period: float = 0.65, t_end: float = 0.02, ripples: bool = True) -> dict:
    """The cycle the encoder's counts make with the speed PI's integral, ADC ideal.

    The reference is a slow speed, ``counts_per_period`` counts per speed period (not a whole
    number, so the measured speed cannot equal it); the angle error ``r t - phi`` is read over the
    second half of the run.

    Parameters
    ----------
    params : Parameters
        The loaded parameters.
    s : DigitalSettings
        The sampling (its ADC is taken ideal).
    tun : CascadeTuning, optional
        The gains (default: :func:`digital.speed_tuning` for ``s``).
    counts_per_period : float
        The reference in counts per speed period [-].
    t_end : float
        Horizon [s].
    ripples : bool
        Also read the speed's and the current's peak-to-peak ripple (four more exact extrema; the
        live panel, which shows the angle only, leaves them out).

    Returns
    -------
    dict
        ``result``, ``speed`` [rad/s], ``count`` [rad], ``angle_pp`` [counts] and ``angle_max``,
        ``angle_min`` [counts] of the angle error, ``t_from`` [s]; with ``ripples``, ``speed_pp``
        [rad/s] and ``current_pp`` [A].
    """
    if s.counts is None:
        raise ValueError("limit_cycle: an ideal encoder makes no cycle; give the encoder's counts")
    s = D.DigitalSettings(**{**s.__dict__, "adc_bits": None})
    tun = D.speed_tuning(params, s) if tun is None else tun
    w = counts_per_period * s.count_angle / s.t_speed
    res = D.simulate_drive(D.SampledDrive(params, tun, s, speed=w), t_end, omega0=w)
    t0 = t_end / 2
    hi, lo = res.extremum("angle_error", "max", t_from=t0)[1], res.extremum("angle_error", "min", t_from=t0)[1]

    def pp(name):
        return res.extremum(name, "max", t_from=t0)[1] - res.extremum(name, "min", t_from=t0)[1]

    out = {"result": res, "speed": w, "count": s.count_angle, "angle_pp": (hi - lo) / s.count_angle,
           "angle_max": hi / s.count_angle, "angle_min": lo / s.count_angle, "t_from": t0}
    if ripples:
        out.update(speed_pp=pp("speed_motor"), current_pp=pp("current"))
    return out


def adc_ripple(params: Parameters, s: DigitalSettings, tun: CascadeTuning | None = None, speed: float | None = None,
               t_end: float = 0.016) -> dict:
    """The current's ripple from the ADC's steps alone (encoder ideal), running steadily.

    Parameters
    ----------
    params : Parameters
        The loaded parameters.
    s : DigitalSettings
        The sampling (its encoder is taken ideal).
    tun : CascadeTuning, optional
        The gains.
    speed : float, optional
        Motor speed [rad/s] (default: the program's final speed times the gear ratio).
    t_end : float
        Horizon [s]; the ripple is read over its second half.

    Returns
    -------
    dict
        ``result``, ``lsb`` [A], ``current_pp`` [A], ``pp_lsb`` [-], the ``codes`` the ADC reads at the
        samples of the second half, and the loop's step per code ``step_lsb`` ``k_p,i T_c/L`` [-].
    """
    if s.adc_bits is None:
        raise ValueError("adc_ripple: an ideal ADC makes no ripple; give its bits")
    s = D.DigitalSettings(**{**s.__dict__, "counts": None})
    tun = D.speed_tuning(params, s) if tun is None else tun
    w = tun.n * params.program.final.speed if speed is None else float(speed)
    res = D.simulate_drive(D.SampledDrive(params, tun, s, speed=w), t_end, omega0=w)
    t0 = t_end / 2
    pp = res.extremum("current", "max", t_from=t0)[1] - res.extremum("current", "min", t_from=t0)[1]
    at = [t for t in res.t if t >= t0 and abs(t / s.t_current - round(t / s.t_current)) < 1e-6]
    codes = sorted({round(D.adc_current(res.at("current", t), s) / s.lsb) for t in at})
    return {"result": res, "lsb": s.lsb, "current_pp": pp, "pp_lsb": pp / s.lsb, "codes": codes,
            "step_lsb": tun.kp_i * s.t_current / params.motor.L, "t_from": t0}
