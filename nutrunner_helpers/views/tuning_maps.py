"""PI tuning maps: metrics over the P-I plane, beyond the report.

Each grid point is one exact simulation (a few ms), so a 24 x 24 map takes
a second or two.  The map dict holds one boolean mask per kind of violation,
so that the figure can hatch each with its own pattern and say what it marks:

``unstable``
    the unsaturated closed loop has a pole in the right half-plane;
``chattering``
    the solver gave up at a switching surface;
``over_current``
    the peak current is above 500 % of the rated current;
``not_reached``
    the target torque was not reached within t_max (clamping only);
``saturated``
    the controller output was clipped at a supply limit for more than a
    tenth of the run (speed PI only; a note, not a violation: the
    anti-windup is built for it).

``violation`` is any of the violations (every mask but ``saturated``).
"""
from __future__ import annotations

import time

import numpy as np

from ..solver.hybrid import Status, status_kind
from ..studies import tasks as T
from .plots import NOK_COLOUR

__all__ = ["speed_pi_map", "clamping_map", "plot_tuning_map", "tuning_figure", "MASKS",
           "VIOLATIONS", "robust_limits"]

#: mask -> (hatch, colour, legend text, short legend text); drawn in this order.
MASKS = {
    "unstable": ("xx", NOK_COLOUR, "unstable (a closed-loop pole in the right half-plane)", "unstable"),
    "chattering": ("++", "#6b21a8", "solver chattering at a switching surface", "chattering"),
    "not_reached": ("\\\\\\", "#1d4ed8", "target torque not reached within t_max", "target not reached"),
    "over_current": ("///", "#111111", "peak current above 500 % of rated", "current > 500 % rated"),
    "saturated": ("oo", "#ffffff", "voltage at a supply limit > 10 % of the run (note)", "voltage at a limit"),
}
#: masks that count as a violation of the specification
VIOLATIONS = ("unstable", "chattering", "not_reached", "over_current")

_SATURATED_SHARE = 0.10     # share of the run [-] at a voltage limit that earns the note
_EVERYWHERE = 0.9           # a mask on more than this share of the cells is named, not hatched
_MARKERS = ["o", "s", "^", "D", "v", "P"]


def _unstable(res, met) -> bool:
    return "unstable" in met.get("flags", []) or res.status == "unstable"


def _chattering(res, met) -> bool:
    return "chattering" in met.get("flags", []) or status_kind(res.status) is Status.CHATTERING


def _grid(run, kp_values, ki_values, keys, masks):
    shape = (len(ki_values), len(kp_values))
    out = {k: np.full(shape, np.nan) for k in keys}
    for name in masks:
        out[name] = np.zeros(shape, dtype=bool)
    t0 = time.perf_counter()
    for a, ki in enumerate(ki_values):
        for b, kp in enumerate(kp_values):
            met, marks = run(float(kp), float(ki))
            for k in keys:
                v = met.get(k)
                out[k][a, b] = np.nan if v is None else v
            for name in masks:
                out[name][a, b] = bool(marks[name])
    out["masks"] = tuple(masks)
    out["violation"] = np.zeros(shape, dtype=bool)
    for name in masks:
        if name in VIOLATIONS:
            out["violation"] |= out[name]
    out["kp"], out["ki"] = np.asarray(kp_values, float), np.asarray(ki_values, float)
    out["seconds"] = time.perf_counter() - t0
    return out


def speed_pi_map(params, kp_values, ki_values, n_samples: int = 400) -> dict:
    """Section 3 over a grid: overshoot [%], peak current [A], settling time [s].

    Parameters
    ----------
    params : Parameters
    kp_values, ki_values : array_like
        Grid of P [V·s/rad] and I [V/rad].
    n_samples : int
        Samples per simulation.

    Returns
    -------
    dict
        Metric arrays (rows: I, columns: P), the masks ``unstable``, ``chattering``,
        ``over_current``, ``saturated``, their union ``violation``, ``kp``, ``ki`` and
        ``seconds`` (wall time of the sweep).
    """
    i_max = T.current_limit(params)

    def run(kp, ki):
        res, met = T.speed_pi(params, kp=kp, ki=ki, n_samples=n_samples)
        marks = {"unstable": _unstable(res, met), "chattering": _chattering(res, met),
                 "over_current": met["peak_current"] > i_max,
                 "saturated": met.get("saturated_fraction", 0.0) > _SATURATED_SHARE}
        return met, marks

    return _grid(run, kp_values, ki_values, ["overshoot", "peak_current", "settling_time"],
                 ["unstable", "chattering", "over_current", "saturated"])


def clamping_map(params, kp_values, ki_values, prefilter: float | None = None, mu: float = 0.0,
                 n_samples: int = 300) -> dict:
    """Section 9 over a grid: speed error [%], peak output speed [rad/s], stop time [s].

    Parameters
    ----------
    params : Parameters
    kp_values, ki_values : array_like
        Grid of P [V·s/rad] and I [V/rad].
    prefilter : float, optional
        Prefilter gain K_pf [-] (default: the task's).
    mu : float
        Thread friction coefficient [-].
    n_samples : int
        Samples per simulation.

    Returns
    -------
    dict
        Metric arrays ``speed_error``, ``overshoot_out``, ``stop_time``, ``peak_current``,
        the masks ``unstable``, ``chattering``, ``not_reached``, ``over_current``,
        their union ``violation``, ``kp``, ``ki`` and ``seconds``.
    """
    task = params.tasks["clamping_control"]
    kpf = task["prefilter_gain"] if prefilter is None else prefilter
    i_max = T.current_limit(params)

    def run(kp, ki):
        ctrl = T.clamping_controller(params, "PI+prefilter", kp=kp, ki=ki, prefilter=kpf)
        res, met = T.clamping_run(params, ctrl, mu=mu, n_samples=n_samples)
        met["overshoot_out"] = max(0.0, 100 * (met["peak_speed_out"] / task["reference"] - 1))
        unstable, chattering = _unstable(res, met), _chattering(res, met)
        marks = {"unstable": unstable, "chattering": chattering,
                 "not_reached": res.stop_time is None and not (unstable or chattering),
                 "over_current": met["peak_current"] > i_max}
        return met, marks

    return _grid(run, kp_values, ki_values, ["speed_error", "overshoot_out", "stop_time", "peak_current"],
                 ["unstable", "chattering", "not_reached", "over_current"])


def robust_limits(values, log: bool = False, k: float | None = None):
    """Colour limits that one outlying row cannot swamp: Tukey's fences.

    The limits are the data's extremes, pulled in to ``Q1 - k IQR`` and
    ``Q3 + k IQR`` where the data reach beyond; for a log scale the quartiles
    are those of log10 of the values and ``k`` defaults to 3 (the far fences:
    a log scale already tames a wide range), else to 1.5.

    Parameters
    ----------
    values : array_like
        Finite values shown in colour (NaN ignored; for ``log`` only positive ones).
    log : bool
    k : float, optional
        Fence distance in interquartile ranges [-].

    Returns
    -------
    (vmin, vmax, clipped_low, clipped_high)
        Limits in the values' unit and whether each end was clipped.
    """
    v = np.asarray(values, float)
    v = v[np.isfinite(v) & (v > 0)] if log else v[np.isfinite(v)]
    if v.size == 0:
        return (1e-6, 1.0, False, False) if log else (0.0, 1.0, False, False)
    k = (3.0 if log else 1.5) if k is None else k
    w = np.log10(v) if log else v
    q1, q3 = np.percentile(w, [25, 75])
    iqr = q3 - q1
    lo, hi = max(w.min(), q1 - k * iqr), min(w.max(), q3 + k * iqr)
    if hi - lo <= 1e-3 * max(abs(lo), abs(hi)):
        # a flat bulk (most runs at one value, e.g. never settled): fences that tight would
        # colour only the outliers, so the full range is shown instead
        lo, hi = w.min(), w.max()
    if hi <= lo:
        hi = lo + (0.1 if log else max(abs(lo) * 1e-3, 1e-12))
    clipped_low, clipped_high = bool(w.min() < lo), bool(w.max() > hi)
    if log:
        lo, hi = 10.0 ** lo, 10.0 ** hi
    return float(lo), float(hi), clipped_low, clipped_high


def _cell_edges(centres):
    c = np.asarray(centres, float)
    if c.size == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5])
    mid = (c[1:] + c[:-1]) / 2
    return np.concatenate([[c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]])


def _everywhere(m, name) -> bool:
    """True when mask ``name`` covers nearly every cell (then it is named, not hatched)."""
    return m[name].mean() > _EVERYWHERE


def _hatch_cells(ax, m, name, exclude):
    """Hatch the cells of mask ``name`` (minus ``exclude``); return the number hatched."""
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Rectangle

    hatch, colour = MASKS[name][:2]
    xe, ye = _cell_edges(m["kp"]), _cell_edges(m["ki"])
    if _everywhere(m, name):
        return 0
    rows, cols = np.nonzero(m[name] & ~exclude)
    rects = [Rectangle((xe[b], ye[a]), xe[b + 1] - xe[b], ye[a + 1] - ye[a]) for a, b in zip(rows, cols)]
    if rects:
        ax.add_collection(PatchCollection(rects, facecolor="none", edgecolor=colour, hatch=hatch,
                                          linewidth=0.0, zorder=3))
    return len(rects)


def mask_handles(m, only_present: bool = True, short: bool = False):
    """Legend handles for map ``m``: a hatched patch per mask, with its cell count, and grey.

    A mask on nearly every cell is not hatched (it would hide the colours); its entry
    says so, without a hatch.

    Parameters
    ----------
    m : dict
        A map from :func:`speed_pi_map` or :func:`clamping_map`.
    only_present : bool
        Leave out the masks that mark no cell.
    short : bool
        The short legend texts (for a map in a caller's axes).

    Returns
    -------
    list of matplotlib.patches.Patch
        One per mask, then the grey of the cells without a value.
    """
    from matplotlib.patches import Patch

    out = []
    n = m["violation"].size
    for name in m.get("masks", ()):
        count = int(np.sum(m[name]))
        if only_present and not count:
            continue
        hatch, colour, text, brief = MASKS[name]
        text = brief if short else text
        if _everywhere(m, name):
            out.append(Patch(facecolor="white", edgecolor="#999999",
                             label=f"{text}: {count}/{n} (not hatched)" if short
                             else f"{text}: {count} of {n} cells (not hatched)"))
        else:
            out.append(Patch(facecolor="#bbbbbb" if colour == "#ffffff" else "white", edgecolor=colour,
                             hatch=hatch, label=f"{text} ({count} cells)"))
    out.append(Patch(facecolor="#d9d9d9", edgecolor="none",
                     label="no value" if short else "grey: no value (unstable, or never settles)"))
    return out


def plot_tuning_map(m: dict, key: str, title: str, unit: str, marks=(), ax=None, log=False,
                    legend: bool | None = None):
    """Heatmap of ``m[key]`` over (P, I), each violation hatched with its own pattern.

    Parameters
    ----------
    m : dict
        A map from :func:`speed_pi_map` or :func:`clamping_map`.
    key : str
        The metric to colour.
    title, unit : str
        Quantity and display unit of the metric (``m[key]`` is in that unit).
    marks : sequence of (kp, ki, text)
        Points to mark; each gets its own marker, named in the legend (no text on the
        map, so that marks on the same spot cannot overprint).
    ax : matplotlib Axes, optional
        Where to draw; its figure is shrunk to the pane's width if it is wider.
    log : bool
        Logarithmic colour scale.
    legend : bool, optional
        A legend of the hatches and marks below the axes.  Default: on for a map in its
        own figure and for the first axes of a caller's figure, off for the others (one
        legend serves a row of maps of one sweep); :func:`tuning_figure` draws one
        figure legend instead.

    Returns
    -------
    matplotlib Axes

    Notes
    -----
    Unstable and chattering cells are left grey (their metrics mean nothing) and do
    not set the colour scale.  The colour limits are Tukey's fences of the other cells
    (:func:`robust_limits`); when they clip, the colour bar gets an arrow and the
    title says where it clips.
    """
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm, Normalize

    from .plots import fit_pane, label

    own = ax is None
    if own:
        _, ax = plt.subplots(figsize=(4.6, 3.9))
        legend = True if legend is None else legend
    else:
        fit_pane(ax.figure, keep_height=True)
        legend = (ax is ax.figure.axes[0]) if legend is None else legend
    meaningless = np.zeros_like(m["violation"])
    for name in ("unstable", "chattering"):
        if name in m:
            meaningless |= m[name]
    Z = np.ma.masked_invalid(np.where(meaningless, np.nan, m[key]))
    if log:
        Z = np.ma.masked_less_equal(Z, 0.0)
    vmin, vmax, lo_clip, hi_clip = robust_limits(Z.compressed(), log)
    norm = LogNorm(vmin=vmin, vmax=vmax) if log else Normalize(vmin=vmin, vmax=vmax)
    ax.set_facecolor("#d9d9d9")
    pc = ax.pcolormesh(m["kp"], m["ki"], Z, shading="nearest", norm=norm, cmap="viridis")
    extend = {(False, False): "neither", (True, False): "min", (False, True): "max", (True, True): "both"}
    cb = ax.figure.colorbar(pc, ax=ax, extend=extend[(lo_clip, hi_clip)], pad=0.02)
    cb.set_label(label(title, unit) + (" (log)" if log else ""), fontsize=9)
    cb.ax.tick_params(labelsize=9)
    hatched = np.zeros_like(m["violation"])
    for name in m.get("masks", ()):
        # an unstable cell is only 'unstable': its current and torque mean nothing
        _hatch_cells(ax, m, name, hatched if name in ("unstable", "chattering") else meaningless)
        if name in ("unstable", "chattering"):
            hatched = hatched | m[name]
    merged = []                      # marks on one spot (the slider still at the report's gains) are one mark
    for kp, ki, text in marks:
        same = next((mk for mk in merged if np.isclose(mk[0], kp, rtol=1e-9, atol=1e-12)
                     and np.isclose(mk[1], ki, rtol=1e-9, atol=1e-12)), None)
        if same is None:
            merged.append([kp, ki, text])
        else:
            same[2] += f" = {text}"
    for k, ((kp, ki, text), marker) in enumerate(zip(merged, _MARKERS * 4)):
        # each mark smaller than the one before, so that marks on one spot stay visible
        ax.plot(kp, ki, marker, mfc="w" if k % 2 == 0 else "k", mec="k", ms=max(12 - 4 * k, 4), mew=1.3,
                zorder=5 + k, label=text, ls="none")
    ax.set_xlabel(label("P", "V·s/rad"), fontsize=9)
    ax.set_ylabel(label("I", "V/rad"), fontsize=9)
    ax.tick_params(labelsize=9)
    from ..loading.text import pretty_unit

    ends = [f"below {vmin:.3g}" for _ in [0] if lo_clip] + [f"above {vmax:.3g}" for _ in [0] if hi_clip]
    # two short lines: on one, the note ran past the figure's left edge beside a colour bar
    note = (f"\ncolour scale {vmin:.3g} to {vmax:.3g} {pretty_unit(unit)};\noutliers {' and '.join(ends)}"
            " in the end colours" if ends else "")
    ax.set_title(title + note, fontsize=10)
    if legend:
        handles = mask_handles(m, short=own is False) + [h for h in ax.get_lines() if h.get_label() and not h.get_label().startswith("_")]
        if handles:
            ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.24), fontsize=8,
                      ncol=1, frameon=False)
    return ax


def tuning_figure(m: dict, maps, marks=(), ncols: int | None = None, width_in: float = 8.6):
    """Several tuning maps of one sweep side by side, one legend, fitting the pane.

    Parameters
    ----------
    m : dict
        A map from :func:`speed_pi_map` or :func:`clamping_map`.
    maps : sequence of (key, title, unit, log)
        One map each.
    marks : sequence of (kp, ki, text)
    ncols : int, optional
        Maps per row (default: 2, or 1 for a single map).
    width_in : float
        Figure width [in]; 8.6 in at 100 dpi is 860 px.

    Returns
    -------
    fig, axes
    """
    import matplotlib.pyplot as plt

    maps = list(maps)
    ncols = ncols or min(2, len(maps))
    nrows = -(-len(maps) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(width_in, 3.5 * nrows + 0.9), dpi=100,
                             squeeze=False, layout="constrained")
    for ax, (key, title, unit, log) in zip(axes.flat, maps):
        plot_tuning_map(m, key, title, unit, marks, ax, log=log, legend=False)
    for ax in list(axes.flat)[len(maps):]:
        ax.axis("off")
    first = axes.flat[0]
    handles = mask_handles(m) + [h for h in first.get_lines() if not h.get_label().startswith("_")]
    if handles:
        fig.legend(handles=handles, loc="outside lower center", ncol=2, fontsize=8, frameon=False)
    return fig, axes
