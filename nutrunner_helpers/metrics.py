"""Numbers read off a simulated response: peaks, overshoot, settling, errors.

All inputs and outputs are SI.  Each function states what it measures, so
that a check cell can compare it with the report's definition.
"""
from __future__ import annotations

import numpy as np

__all__ = ["time_to_fraction", "overshoot", "settling_time", "loop_metrics", "ramp_and_flat_errors"]


def time_to_fraction(t, y, fraction: float = 1 - np.exp(-1), final: float | None = None) -> float:
    """First time at which ``y`` reaches ``fraction`` of its final value (linear interpolation).

    With the default fraction 1 - 1/e (63.2 %) this is the time constant of a
    first-order step response.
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


def overshoot(y, final: float) -> float:
    """Overshoot in percent of ``final``: 100 (max(y) - final)/final, at least 0."""
    y = np.asarray(y, float)
    if final == 0:
        return 0.0
    return float(max(0.0, (np.max(y) - final) / abs(final) * 100.0))


def settling_time(t, y, final: float, band: float = 0.02, scale: float | None = None) -> float:
    """Time after which ``y`` stays within ``final`` +/- band*scale (nan if it never settles).

    ``scale`` defaults to ``|final|``.  The instant is interpolated between the
    samples, so it does not jump by whole grid steps as a gain moves.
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


def loop_metrics(res, current_limit: float | None = None) -> dict:
    """Key figures of a closed-loop response, with violated limits flagged.

    The speed is the *output* speed for the drivetrain (against the output
    reference) and the rotor speed for the bare motor.  Returns a dict with
    ``peak_current`` [A], ``peak_voltage`` [V], ``overshoot`` [%] (above the
    largest reference), ``settling_time`` [s] (into a 2 % band of the largest
    reference around the final one), ``steady_state_error`` [%] (at the end,
    of the largest reference), ``stop_time`` [s], ``final_angle`` [rad]
    (output side, drivetrain only), ``saturated_fraction`` (share of time at a
    voltage limit) and ``flags`` (list of str).
    """
    t = res.t
    if "speed_out" in res:
        y, r = res["speed_out"], res["reference_out"]
    else:
        y, r = res["speed_motor"], res["reference"]
    r_peak = float(np.max(np.abs(r)))
    r_end = float(r[-1])
    u = res["voltage"]
    t_settle = settling_time(t, y, r_end, 0.02, scale=r_peak)
    out = {
        "peak_current": float(np.max(np.abs(res["current"]))),
        "peak_voltage": float(np.max(u)),
        "overshoot": overshoot(y, r_peak) if r_peak else 0.0,
        "settling_time": t_settle,
        "steady_state_error": 100.0 * (r_end - float(y[-1])) / r_peak if r_peak else float("nan"),
        "stop_time": res.stop_time,
        "final_angle": float(res["angle_out"][-1]) if "angle_out" in res else None,
        "status": res.status,
    }
    ctrl_u = res["controller_output"]
    lo, hi = res.loop.controller.u_min, res.loop.controller.u_max
    at_limit = (ctrl_u > hi + 1e-9) | (ctrl_u < lo - 1e-9)
    out["saturated_fraction"] = float(np.mean(at_limit)) if len(t) else 0.0
    flags = list(res.flags)
    if out["saturated_fraction"] > 0:
        flags.append("saturated")
    if current_limit is not None and out["peak_current"] > current_limit:
        flags.append(f"current above the limit ({out['peak_current']:.1f} A > {current_limit:.1f} A)")
    out["flags"] = flags
    return out


def ramp_and_flat_errors(res, profile_times) -> dict:
    """Tracking errors of the output speed against a ramp-flat-ramp profile.

    For each piece of the profile the *relative* error at its end,
    100 (r - y)/r_max, where ``r_max`` is the flat reference, is returned
    (ramps: the lag of a type-1 loop behind a ramp; flat: what is left at
    its end).
    """
    t, y, r = res.t, res["speed_out"], res["reference_out"]
    r_max = float(np.max(r))
    pieces = []
    for ta, tb in zip(profile_times[:-1], profile_times[1:]):
        k = int(np.searchsorted(t, tb, side="right") - 1)
        ra, rb = np.interp([ta, tb], t, r)
        kind = "flat" if abs(rb - ra) < 1e-12 else ("ramp up" if rb > ra else "ramp down")
        pieces.append({"t_start": ta, "t_end": tb, "kind": kind,
                       "error_percent": 100.0 * float(r[k] - y[k]) / r_max})
    return {"pieces": pieces, "r_max": r_max}
