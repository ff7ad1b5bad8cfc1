"""PI tuning maps: metrics over the P-I plane, beyond the report.

Each grid point is one exact simulation (a few ms), so a 24 x 24 map takes
a second or two.  Violations (current above 500 % of rated, a voltage
pinned at a limit, an unstable loop, a target not reached) are marked.
"""
from __future__ import annotations

import time

import numpy as np

from . import tasks as T

__all__ = ["speed_pi_map", "clamping_map", "plot_tuning_map"]


def _grid(run, kp_values, ki_values, keys):
    out = {k: np.full((len(ki_values), len(kp_values)), np.nan) for k in keys}
    out["violation"] = np.zeros((len(ki_values), len(kp_values)), dtype=bool)
    t0 = time.perf_counter()
    for a, ki in enumerate(ki_values):
        for b, kp in enumerate(kp_values):
            met, bad = run(float(kp), float(ki))
            for k in keys:
                v = met.get(k)
                out[k][a, b] = np.nan if v is None else v
            out["violation"][a, b] = bad
    out["kp"], out["ki"] = np.asarray(kp_values, float), np.asarray(ki_values, float)
    out["seconds"] = time.perf_counter() - t0
    return out


def speed_pi_map(params, kp_values, ki_values, n_samples: int = 400) -> dict:
    """Section 3 over a grid: overshoot [%], peak current [A], settling time [s]."""
    i_max = T.current_limit(params)

    def run(kp, ki):
        res, met = T.speed_pi(params, kp=kp, ki=ki, n_samples=n_samples)
        bad = met["peak_current"] > i_max or "unstable" in met["flags"]
        return met, bad

    return _grid(run, kp_values, ki_values, ["overshoot", "peak_current", "settling_time"])


def clamping_map(params, kp_values, ki_values, prefilter: float | None = None, mu: float = 0.0,
                 n_samples: int = 300) -> dict:
    """Section 9 over a grid: speed error [%], peak output speed [rad/s], stop time [s]."""
    task = params.tasks["clamping_control"]
    kpf = task["prefilter_gain"] if prefilter is None else prefilter

    def run(kp, ki):
        ctrl = T.clamping_controller(params, "PI+prefilter", kp=kp, ki=ki, prefilter=kpf)
        res, met = T.clamping_run(params, ctrl, mu=mu, n_samples=n_samples)
        met["overshoot_out"] = max(0.0, 100 * (met["peak_speed_out"] / task["reference"] - 1))
        bad = res.stop_time is None or "unstable" in met["flags"] or res.status == "chattering"
        return met, bad

    return _grid(run, kp_values, ki_values, ["speed_error", "overshoot_out", "stop_time", "peak_current"])


def plot_tuning_map(m: dict, key: str, title: str, unit: str, marks=(), ax=None, log=False):
    """Heatmap of ``m[key]`` over (P, I); violations hatched; ``marks`` = [(kp, ki, text)]."""
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    from .plots import label

    if ax is None:
        _, ax = plt.subplots(figsize=(5.2, 4))
    Z = np.ma.masked_invalid(m[key])
    norm = LogNorm(vmin=max(np.nanmin(m[key][m[key] > 0]), 1e-6) if np.any(m[key] > 0) else 1e-6,
                   vmax=np.nanmax(m[key])) if log else None
    pc = ax.pcolormesh(m["kp"], m["ki"], Z, shading="nearest", norm=norm, cmap="viridis")
    plt.colorbar(pc, ax=ax, label=label(title, unit))
    if m["violation"].any():
        ax.contourf(m["kp"], m["ki"], m["violation"].astype(float), levels=[0.5, 1.5],
                    hatches=["xx"], colors="none")
        ax.contour(m["kp"], m["ki"], m["violation"].astype(float), levels=[0.5], colors="r", linewidths=1)
    for kp, ki, text in marks:
        ax.plot(kp, ki, "o", mfc="w", mec="k")
        ax.annotate(text, (kp, ki), textcoords="offset points", xytext=(5, 5), fontsize=8,
                    color="w", bbox=dict(fc="k", alpha=0.5, lw=0))
    ax.set_xlabel(label("P", "V·s/rad"))
    ax.set_ylabel(label("I", "V/rad"))
    ax.set_title(f"{title} (hatched: limit violated)", fontsize=9)
    return ax
