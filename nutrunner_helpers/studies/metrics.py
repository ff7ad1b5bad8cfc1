"""Numbers read off a simulated response: peaks, overshoot, settling, errors.

All inputs and outputs are SI.  Each function states what it measures, so
that a check cell can compare it with the report's definition.

For a run of the exact solver every number here comes from the closed form
of its pieces (:meth:`SimResult.extremum`, :meth:`SimResult.crossings`):
a peak between two samples is found as the root of the derivative, a
settling instant as the root of the band crossing.  A coarser output grid
does not change them.  The array functions (:func:`time_to_fraction` on
``t, y``) remain for sampled data such as python-control responses.
"""
from __future__ import annotations

import math

import numpy as np

from ..solver.hybrid import Status, status_kind

__all__ = ["time_to_fraction", "overshoot", "settling_time", "loop_metrics", "ramp_and_flat_errors",
           "first_crossing", "settling_instant", "saturated_fraction"]


def time_to_fraction(t, y, fraction: float = 1 - np.exp(-1), final: float | None = None) -> float:
    """First time at which sampled ``y`` reaches ``fraction`` of its final value (linear interpolation).

    With the default fraction 1 - 1/e (63.2 %) this is the time constant of a
    first-order step response.  For a :class:`SimResult` use
    :func:`first_crossing`, which is exact.

    Parameters
    ----------
    t : array_like
        Sample instants [s], rising.
    y : array_like
        Samples of the signal, one per instant [its SI unit].
    fraction : float, optional
        Share of the final value [-] (default 1 - 1/e, 0.632).
    final : float, optional
        The final value [the signal's unit] (default ``None``: the last sample).
    """
    t, y = np.asarray(t, float), np.asarray(y, float)
    final = y[-1] if final is None else final
    target = fraction * final
    idx = np.flatnonzero(y >= target) if final > 0 else np.flatnonzero(y <= target)
    if idx.size == 0:
        return float("nan")
    k = int(idx[0])
    if k == 0:
        return float(t[0])
    return float(np.interp(target, [y[k - 1], y[k]], [t[k - 1], t[k]]))


def first_crossing(res, signal, level: float) -> float:
    """First instant [s] at which a signal of a run reaches ``level`` (nan if never); exact.

    Parameters
    ----------
    res : SimResult
        A run (:func:`~nutrunner_helpers.models.simulation.simulate` or ``tighten(...).sim``).
    signal : str
        The name of one of its signals (``"speed_out"``, ``"current"`` ...).
    level : float
        The level [the signal's SI unit].
    """
    cr = res.crossings(signal, level)
    return float(cr[0][0]) if cr else float("nan")


def overshoot(y, final: float) -> float:
    """Overshoot in percent of ``final``: 100 (max(y) - final)/final, at least 0.

    ``y`` is either the largest value itself or an array of samples.

    Parameters
    ----------
    y : float or array_like
        The peak, or the samples [any unit, as ``final``].
    final : float
        The final (reference) value [the unit of ``y``]; 0 gives 0.
    """
    peak = float(np.max(np.asarray(y, float)))
    if final == 0:
        return 0.0
    return float(max(0.0, (peak - final) / abs(final) * 100.0))


def settling_time(t, y, final: float, band: float = 0.02, scale: float | None = None) -> float:
    """Time after which sampled ``y`` stays within ``final`` +/- band*scale (nan if it never settles).

    ``scale`` defaults to ``|final|``.  The instant is interpolated between the
    samples.  For a :class:`SimResult` use :func:`settling_instant`, which is exact.

    Parameters
    ----------
    t : array_like
        Sample instants [s], rising.
    y : array_like
        Samples of the signal, one per instant [its SI unit].
    final : float
        The final value [the signal's SI unit].
    band : float, optional
        Half-width of the band as a share of ``scale`` [-] (default 0.02: 2 %).
    scale : float, optional
        What ``band`` is a share of [the signal's SI unit] (default ``None``: ``|final|``).
    """
    t, y = np.asarray(t, float), np.asarray(y, float)
    tol = band * (abs(final) if scale is None else scale)
    dev = np.abs(y - final) - tol
    outside = dev > 0
    if not outside.any():
        return float(t[0])
    k = int(np.flatnonzero(outside)[-1])
    if k == len(t) - 1:
        return float("nan")
    return float(np.interp(0.0, [-dev[k], -dev[k + 1]], [t[k], t[k + 1]]))


def settling_instant(res, signal, final: float, band: float = 0.02, scale: float | None = None) -> float:
    """Exact time after which a signal of a run stays within ``final`` +/- band*scale.

    The last crossing of either band edge after which the signal is inside
    the band; the start if it never leaves; nan if it ends outside.

    Parameters
    ----------
    res : SimResult
        A run (:func:`~nutrunner_helpers.models.simulation.simulate` or ``tighten(...).sim``).
    signal : str
        The name of one of its signals (``"speed_out"``, ``"current"`` ...).
    final : float
        The final value [the signal's SI unit].
    band : float, optional
        Half-width of the band as a share of ``scale`` [-] (default 0.02: 2 %).
    scale : float, optional
        What ``band`` is a share of [the signal's SI unit] (default ``None``: ``|final|``).
    """
    tol = band * (abs(final) if scale is None else scale)
    y_end = res.at(signal, float(res.t[-1]))
    if abs(y_end - final) > tol:
        return float("nan")
    last = None
    for level in (final - tol, final + tol):
        cr = res.crossings(signal, level)
        if cr:
            tc = cr[-1][0]
            last = tc if last is None else max(last, tc)
    if last is None:
        y0 = res.at(signal, float(res.t[0]))
        return float(res.t[0]) if abs(y0 - final) <= tol else float("nan")
    return float(last)


def loop_metrics(res, current_limit: float | None = None) -> dict:
    """Key figures of a closed-loop response, with violated limits flagged.

    The speed is the *output* speed for the drivetrain (against the output
    reference) and the rotor speed for the bare motor.  Returns a dict with
    ``peak_current`` [A], ``peak_voltage`` [V], ``overshoot`` [%] (above the
    largest reference), ``settling_time`` [s] (into a 2 % band of the largest
    reference around the final one), ``steady_state_error`` [%] (at the end,
    of the largest reference), ``stop_time`` [s], ``final_angle`` [rad]
    (output side, drivetrain only), ``saturated_fraction`` (share of the
    simulated time at a voltage limit) and ``flags`` (list of str).  Peaks,
    overshoot and settling time are exact (closed form between events).

    Parameters
    ----------
    res : SimResult
        A closed-loop run of :func:`~nutrunner_helpers.models.simulation.simulate` (motor or drivetrain).
    current_limit : float, optional
        A current limit [A]: a peak above it is flagged (default ``None``: none).
    """
    if "speed_out" in res:
        speed, ref = "speed_out", "reference_out"
    else:
        speed, ref = "speed_motor", "reference"
    # the reference is piecewise linear: its extremes are its own breakpoints (or its ends)
    r = np.asarray(res[ref], float)
    r_peak = float(np.max(np.abs(r)))
    r_end = float(r[-1])
    y_end = float(res[speed][-1])
    broken = status_kind(res.status) in (Status.UNSTABLE, Status.CHATTERING)
    # Exact peaks for every run, a broken one too: an unstable loop that swings between its limits
    # (notebook 03's map at P = 0.02, I = 140) peaks at 6.760 A, which its samples read as 1.60 A
    # on 100 points and 6.70 A on 400; the figure must not depend on how many were asked for.
    y_max = res.extremum(speed, "max")[1]
    peak_current, peak_voltage = res.peak("current"), res.extremum("voltage", "max")[1]
    out = {
        "peak_current": peak_current,
        "peak_voltage": peak_voltage,
        "overshoot": overshoot(y_max, r_peak) if r_peak else 0.0,
        "settling_time": (settling_instant(res, speed, r_end, 0.02, scale=r_peak)
                          if r_peak and not broken else float("nan")),
        "steady_state_error": 100.0 * (r_end - y_end) / r_peak if r_peak else float("nan"),
        "stop_time": res.stop_time,
        "final_angle": float(res["angle_out"][-1]) if "angle_out" in res else None,
        "status": res.status,
    }
    out["saturated_fraction"] = saturated_fraction(res)
    flags = list(res.flags)
    if out["saturated_fraction"] > 0:
        flags.append("voltage at a supply limit")
    if current_limit is not None and out["peak_current"] > current_limit:
        flags.append(f"current above the limit ({out['peak_current']:.1f} A > {current_limit:.1f} A)")
    out["flags"] = flags
    return out


def saturated_fraction(res, t_from: float = -math.inf, t_to: float = math.inf) -> float:
    """Share of the simulated time in ``[t_from, t_to]`` spent at a voltage limit (exact for the exact solver).

    Parameters
    ----------
    res : SimResult
        A run of a :class:`~nutrunner_helpers.models.simulation.ClosedLoop`.
    t_from : float, optional
        Start of the span [s] (default: the run's start).
    t_to : float, optional
        End of the span [s] (default: the run's end).

    Returns
    -------
    float
        The share [-], 0 to 1; 0 for an empty span.
    """
    a, b = max(float(res.t[0]), t_from), min(float(res.t[-1]), t_to)
    span = b - a
    if span <= 0:
        return 0.0
    if res.pieces:
        return sum(max(0.0, min(b, float(p.t[-1])) - max(a, float(p.t[0]))) for p in res.pieces
                   if getattr(p.mode, "a", p.mode).sat) / span
    c = res.loop.controller
    u = res["controller_output"]
    at_limit = ((u > c.u_max + 1e-9) | (u < c.u_min - 1e-9)) & (res.t >= a) & (res.t <= b)
    return float(np.trapezoid(at_limit.astype(float), res.t) / span)



def ramp_and_flat_errors(res, profile_times) -> dict:
    """Tracking errors of the output speed against a ramp-flat-ramp profile.

    For each piece of the profile the *relative* error at its end,
    100 (r - y)/r_max, where ``r_max`` is the flat reference, is returned
    (ramps: the lag of a type-1 loop behind a ramp; flat: what is left at
    its end).  Values at the profile's breakpoints are exact.  ``ramp_error`` is the
    largest |error| at the end of a ramp the run completed (``inf`` when it completed
    none), the number a slider readout and the exercise of notebook 07 judge by.

    Parameters
    ----------
    res : SimResult
        A drivetrain run of :func:`~nutrunner_helpers.models.simulation.simulate`, its reference a :class:`Reference`.
    profile_times : sequence of float
        The profile's breakpoints [s], rising.

    Returns
    -------
    dict
        ``pieces``: one dict a piece (``t_start``, ``t_end`` [s], ``kind``, ``error_percent`` [%]);
        ``r_max``: the flat output reference [rad/s]; ``ramp_error`` [%].
    """
    loop = res.loop
    ref_out = lambda t: float(loop.reference(t)) / loop.model.n      # the profile itself, exact
    r_max = max(abs(float(v)) for v in loop.reference.values) / loop.model.n
    pieces = []
    t_end = float(res.t[-1])
    for ta, tb in zip(profile_times[:-1], profile_times[1:]):
        tb_in = min(float(tb), t_end)
        ra, rb = ref_out(min(float(ta), t_end)), ref_out(tb_in)
        kind = "flat" if abs(rb - ra) <= 1e-12 * max(1.0, r_max) else ("ramp up" if rb > ra else "ramp down")
        err = rb - res.at("speed_out", tb_in)
        pieces.append({"t_start": ta, "t_end": tb, "kind": kind,
                       "error_percent": 100.0 * err / r_max if r_max else math.nan})
    done = [abs(p["error_percent"]) for p in pieces if p["kind"] != "flat" and p["t_end"] <= t_end + 1e-12]
    return {"pieces": pieces, "r_max": r_max, "ramp_error": max(done) if done else math.inf}
