"""Figures with every axis labelled ``Quantity [unit]``.

Signals are SI; they are converted for display only, through the same pint
registry the loader uses (:func:`nutrunner_helpers.loading.units.convert`).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..loading.text import pretty_unit
from ..loading.units import convert

__all__ = ["label", "display", "Trace", "Panel", "response_figure", "update_figure", "settle_limits", "steady_limits",
           "fit_pane", "PANE_PX", "SIGNALS", "OK_COLOUR", "NOK_COLOUR", "status_colour", "hide_figure_header"]

#: Width [px] of a JupyterLab notebook pane that every figure must fit (ipympl draws a
#: canvas at its full pixel size, figsize × dpi, and cuts what is wider at the right edge).
PANE_PX = 880

#: The workbook's status colours, the one place they are written: green for a run that passes,
#: red for one that does not, for the limit lines it must not cross and for what opposes a motion.
OK_COLOUR = "#1a7f37"
NOK_COLOUR = "#b42318"


def hide_figure_header(fig) -> None:
    """No ipympl header ("Figure 1") over a figure: the workbook numbers its figures in the text.

    Registered as a matplotlib ``figure.hooks`` entry when this module is imported, so that
    every pyplot figure of a notebook, panel or not, gets it; a canvas without a header
    (inline, Agg) is left alone.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The new figure.
    """
    canvas = getattr(fig, "canvas", None)
    if canvas is not None and hasattr(canvas, "header_visible"):
        canvas.header_visible = False


def _register_figure_hook() -> None:
    import matplotlib as mpl

    hook = f"{__name__}:hide_figure_header"
    if hook not in mpl.rcParams["figure.hooks"]:
        mpl.rcParams["figure.hooks"] = [*mpl.rcParams["figure.hooks"], hook]


_register_figure_hook()


def status_colour(ok: bool) -> str:
    """:data:`OK_COLOUR` when ``ok``, else :data:`NOK_COLOUR`.

    Parameters
    ----------
    ok : bool
        Whether the status is ok.
    """
    return OK_COLOUR if ok else NOK_COLOUR

# signal name -> (quantity, SI unit, default display unit)
SIGNALS = {
    "voltage": ("Voltage", "V", "V"),
    "current": ("Current", "A", "A"),
    "speed_motor": ("Motor speed", "rad/s", "rad/s"),
    "speed_out": ("Output speed", "rad/s", "rad/s"),
    "angle_motor": ("Motor angle", "rad", "rad"),
    "angle_out": ("Output angle", "rad", "rad"),
    "torque_transmission": ("Output torque", "N*m", "N*m"),
    "torque_screw": ("Screw torque", "N*m", "N*m"),
    "torque_joint": ("Joint torque", "N*m", "N*m"),
    "reference": ("Reference", "rad/s", "rad/s"),
    "reference_out": ("Output speed reference", "rad/s", "rad/s"),
    "acceleration": ("Angular acceleration", "rad/s^2", "rad/s^2"),
}

def label(quantity: str, unit: str) -> str:
    """Axis label ``'Quantity [unit]'``, the unit in pint's pretty form (``N·m``, ``rad/s²``; ``-`` for none).

    Parameters
    ----------
    quantity : str
        What the axis shows (``"Output torque"``).
    unit : str
        Its unit as pint reads it (``"N*m"``, ``"rad/s^2"``); empty for a pure number.

    Returns
    -------
    str
    """
    return f"{quantity} [{pretty_unit(unit, '-')}]"


def display(values, si_unit: str, unit: str):
    """SI values in the display unit (e.g. rad/s to rpm).

    Parameters
    ----------
    values : array_like
        Values in ``si_unit``.
    si_unit : str
        Their unit, as pint reads it (``"rad/s"``).
    unit : str
        The unit to show them in (``"rpm"``); equal to ``si_unit`` for no conversion.

    Returns
    -------
    ndarray
        The values in ``unit``, as floats.
    """
    if si_unit == unit:
        return np.asarray(values, dtype=float)
    return np.asarray(convert(np.asarray(values, dtype=float), si_unit, unit), dtype=float)


@dataclass
class Trace:
    """One line: a signal of a :class:`SimResult`, or a callable of it."""

    signal: str
    legend: str = ""
    style: dict = field(default_factory=dict)


@dataclass
class Panel:
    """One axes: traces sharing a quantity and unit, with optional limit lines.

    ``limits`` are ``(value_si, text)``; a trace above an upper limit (or
    below a lower one) is flagged on the figure.
    """

    traces: list
    quantity: str
    si_unit: str
    unit: str | None = None
    upper: list = field(default_factory=list)
    lower: list = field(default_factory=list)

    @property
    def shown_unit(self) -> str:
        return self.unit or self.si_unit


def response_figure(panels, time_unit: str = "ms", figsize=None, title: str | None = None,
                    dpi: float | None = None, legends: bool = True, pyplot: bool = True,
                    fontsize: float = 9.0, zoom: float | None = None):
    """Draw empty axes for ``panels`` (stacked, shared time axis).

    Parameters
    ----------
    panels : list of Panel
    time_unit : str
        Unit of the time axis.
    figsize : (float, float), optional
        Size [in]; default 5.6 in wide (538 px at 96 dpi, beside the slider column).
    title : str, optional
    dpi : float, optional
        Resolution [dpi] (dots per inch); with 96 a point of text is a CSS pixel and a third.
        Default: matplotlib's for a pyplot figure, 96 for a bare one.
    legends : bool
        A legend in each panel with more than one named trace.
    pyplot : bool
        ``False`` builds a bare Agg figure that pyplot does not track (for static images).
    fontsize : float
        Tick and axis-label size [pt].
    zoom : float, optional
        End [``time_unit``] of a zoom on the start of the run: a second column of axes,
        beside the full run, shows the same traces from 0 to ``zoom`` (its time axis is
        fixed; its value axes follow the data).  For a transient much faster than the run.

    Returns
    -------
    fig, axes, lines
        ``lines[(i, j)]`` is trace ``j`` of panel ``i`` (in the zoom: ``lines[("zoom", i, j)]``;
        ``axes`` are the full run's); fill them with :func:`update_figure`.
        The figure is kept lean in text (few ticks), because glyph rendering is most of
        the cost of a redraw.
    """
    from matplotlib.ticker import MaxNLocator

    cols = 2 if zoom else 1
    figsize = figsize or (5.9 if zoom else 5.6, 1.45 * len(panels) + 0.55)
    if pyplot:
        import matplotlib.pyplot as plt

        fig, grid = plt.subplots(len(panels), cols, sharex="col", squeeze=False, dpi=dpi, figsize=figsize)
    else:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        fig = Figure(figsize=figsize, dpi=dpi or 96)
        FigureCanvasAgg(fig)
        grid = fig.subplots(len(panels), cols, sharex="col", squeeze=False)
    # the zoom stands left of the full run: the eye meets the transient first
    axes, zaxes = (grid[:, 1], grid[:, 0]) if zoom else (grid[:, 0], None)
    for ax in grid.ravel():
        ax.yaxis.set_major_locator(MaxNLocator(3))
        ax.xaxis.set_major_locator(MaxNLocator(5))
        ax.tick_params(labelsize=fontsize)
    lines = {}
    for i, (ax, panel) in enumerate(zip(axes, panels)):
        for j, tr in enumerate(panel.traces):
            (lines[(i, j)],) = ax.plot([], [], label=tr.legend or None, **tr.style)
        for value, _text in panel.upper + panel.lower:
            # limits: dashed red lines, named in the readout (not in a legend: text is
            # most of the cost of a redraw)
            ax.axhline(display(value, panel.si_unit, panel.shown_unit), color=NOK_COLOUR,
                       ls="--", lw=0.9, alpha=0.7)
        ax.set_ylabel(label(panel.quantity, panel.shown_unit), fontsize=fontsize)
        ax.grid(alpha=0.3, axis="y")
        if legends and sum(bool(tr.legend) for tr in panel.traces) > 1:
            ax.legend(loc="upper right", fontsize=max(8.0, fontsize - 1), framealpha=0.6)
        if zoom:
            zax = zaxes[i]
            for j, tr in enumerate(panel.traces):
                (lines[("zoom", i, j)],) = zax.plot([], [], **tr.style)
            for value, _text in panel.upper + panel.lower:
                zax.axhline(display(value, panel.si_unit, panel.shown_unit), color=NOK_COLOUR,
                            ls="--", lw=0.9, alpha=0.7)
            zax.set_ylabel(label(panel.quantity, panel.shown_unit), fontsize=fontsize)
            zax.grid(alpha=0.3, axis="y")
            zax.set_xlim(0.0, zoom)
            zax.set_autoscalex_on(False)              # the zoom's window is fixed
    axes[-1].set_xlabel(label("Time", time_unit), fontsize=fontsize)
    if zoom:
        zaxes[-1].set_xlabel(label("Time", time_unit), fontsize=fontsize)
        zaxes[0].set_title(f"zoom: the first {zoom:g} {time_unit}", fontsize=fontsize)
        axes[0].set_title("the whole run", fontsize=fontsize)
    if title:
        fig.suptitle(title, fontsize=fontsize + 1)
    fig.tight_layout(pad=0.4)
    return fig, axes, lines


def update_figure(res, panels, axes, lines, time_unit: str = "ms", autoscale: bool = True) -> list[str]:
    """Put the signals of ``res`` into the lines; return the limit violations.

    With ``autoscale=False`` the limits are left to the caller (see :func:`settle_limits`).

    Parameters
    ----------
    res : SimResult
        The run: ``res.t`` [s] and ``res[signal]`` in SI.
    panels : list of Panel
        The panels the figure was drawn for (the same list as for :func:`response_figure`).
    axes : sequence of matplotlib Axes
        The full run's axes, one per panel, as :func:`response_figure` returns them.
    lines : dict
        The lines of :func:`response_figure` (the zoom's included).
    time_unit : str
        Unit of the time axis (the figure's).
    autoscale : bool
        Rescale every axes to its data (the zoom's value axes too).

    Returns
    -------
    list of str
        One entry per trace and limit it crossed, e.g. ``"Current above 500 % rated current"``.
    """
    t = display(res.t, "s", time_unit)
    violations = []
    for i, (ax, panel) in enumerate(zip(axes, panels)):
        for j, tr in enumerate(panel.traces):
            y = res[tr.signal] if isinstance(tr.signal, str) else tr.signal(res)
            shown = display(y, panel.si_unit, panel.shown_unit)
            lines[(i, j)].set_data(t, shown)
            if ("zoom", i, j) in lines:
                lines[("zoom", i, j)].set_data(t, shown)
            for value, text in panel.upper:
                if np.max(y) > value * (1 + 1e-9):
                    violations.append(f"{SIGNALS.get(tr.signal, (tr.signal,))[0]} above {text}")
            for value, text in panel.lower:
                if np.min(y) < value - 1e-9 * max(1.0, abs(value)):
                    violations.append(f"{SIGNALS.get(tr.signal, (tr.signal,))[0]} below {text}")
        if autoscale:
            for a in {ax, *(lines[k].axes for k in lines if k[0] == "zoom" and k[1] == i)}:
                a.relim()
                a.autoscale_view()
    return violations


def _keep(old, data, fill: float) -> bool:
    """True when the data range sits inside the old limits and fills ``fill`` of them."""
    lo, hi = sorted(old)
    dlo, dhi = data
    if not (np.isfinite(dlo) and np.isfinite(dhi)):
        return True
    return lo <= dlo and dhi <= hi and (dhi - dlo) >= fill * (hi - lo)


def settle_limits(axes, fill: float = 0.6, headroom: float = 0.15) -> bool:
    """Autoscale ``axes`` with hysteresis; return True when any limit moved.

    A slider step usually moves the data a little: keeping the limits while the
    data stay inside them (and fill at least ``fill`` of the span) lets the
    panel redraw only its lines (blitting) instead of every tick label.

    Parameters
    ----------
    axes : sequence of matplotlib Axes
        Axes whose lines hold the new data (shared x axes are fine).
    fill : float
        Smallest fraction [-] of the current span the data must fill to keep it.
    headroom : float
        Extra room [-] of the new span added beyond the data on a side they crossed.

    Returns
    -------
    bool
        Whether a limit changed (the caller must redraw the whole figure).
    """
    moved = False
    for ax in axes:
        old_x, old_y = ax.get_xlim(), ax.get_ylim()
        ax.relim()
        dl = ax.dataLim
        keep_x = not ax.get_autoscalex_on() or _keep(old_x, (dl.x0, dl.x1), fill)   # a fixed window stays
        keep_y = _keep(old_y, (dl.y0, dl.y1), fill)
        if keep_x and keep_y:
            continue
        ax.autoscale_view(scalex=not keep_x, scaley=not keep_y)
        # headroom on a side the data just crossed, so that the next step in the same
        # direction stays inside (and is blitted)
        for keep, old, (dlo, dhi), get, put in (
                (keep_x, old_x, (dl.x0, dl.x1), ax.get_xlim, ax.set_xlim),
                (keep_y, old_y, (dl.y0, dl.y1), ax.get_ylim, ax.set_ylim)):
            if keep:
                continue
            lo, hi = get()
            span = hi - lo
            put(lo - headroom * span * (dlo < min(old)), hi + headroom * span * (dhi > max(old)), auto=True)
        moved = moved or ax.get_xlim() != old_x or ax.get_ylim() != old_y
    return moved


def steady_limits(ax, which: str, lo: float, hi: float, static: bool = False,
                  fill: float = 0.6, headroom: float = 0.15) -> None:
    """Set an axis to show ``[lo, hi]``, keeping its limits while the data stay inside and fill them.

    The explicit-limits counterpart of :func:`settle_limits`: a live panel whose limits hold is
    redrawn by blitting its lines, not its tick labels.  A static figure gets ``[lo, hi]`` exactly.

    Parameters
    ----------
    ax : matplotlib Axes
        The axes.
    which : {'x', 'y'}
        The axis.
    lo, hi : float
        The range to show [the axis's unit].
    static : bool
        Set ``[lo, hi]`` exactly (a static image).
    fill : float
        Smallest fraction [-] of the current span the range must fill to keep it.
    headroom : float
        Extra room [-] of the new span added on a side the range crossed.
    """
    get, put = (ax.get_xlim, ax.set_xlim) if which == "x" else (ax.get_ylim, ax.set_ylim)
    if static:
        put(lo, hi)
        return
    old = get()
    if _keep(old, (lo, hi), fill):
        return
    span = hi - lo
    put(lo - headroom * span * (lo < min(old)), hi + headroom * span * (hi > max(old)))


def fit_pane(fig, max_px: float = PANE_PX, keep_height: bool = False):
    """Shrink ``fig`` (keeping its aspect, or its height, and its dpi) to at most ``max_px`` wide.

    ipympl draws a canvas at figsize × dpi pixels and cuts what is wider than the
    notebook pane; the inline backend scales images down anyway.  Call it before
    ``tight_layout``.

    Parameters
    ----------
    fig : matplotlib Figure
    max_px : float
        Widest canvas [px] allowed.
    keep_height : bool
        Keep the height (for a row of panels that may get narrower) instead of the aspect.

    Returns
    -------
    fig
    """
    w, h = fig.get_size_inches()
    width_px = w * fig.dpi
    if width_px > max_px:
        scale = max_px / width_px
        fig.set_size_inches(w * scale, h if keep_height else h * scale, forward=True)
    return fig
