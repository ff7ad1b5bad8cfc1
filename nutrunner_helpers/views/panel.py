"""The one live panel: controls and a readout in a column beside a figure drawn once.

Every slider view of the workbook (notebooks 03, 07, 09, 10, 13, 14, 15 and 17) is a
subclass of :class:`LivePanel`, which holds what they share:

* the controls (:class:`Slider`, :class:`Choice`), :attr:`~LivePanel.values`,
  :attr:`~LivePanel.defaults` and :meth:`~LivePanel.set` (one update, however many
  values are set at once);
* the redraw: the figure is drawn once; an update moves the artists the subclass
  marked as moving and, while no axis limit moved, redraws only them onto a cached
  background (blitting).  With ``%matplotlib widget`` (ipympl) the frame is pushed from
  the callback; with the inline backend the panel redraws into an Output widget.  This
  is the one copy of the ipympl workaround (see :meth:`LivePanel._redraw`);
* the readout (:class:`Readout`, :func:`readout_html`) and the status line on the
  figure, in the status colours of :mod:`~nutrunner_helpers.views.plots`;
* :meth:`~LivePanel.show`: the live panel, then a static copy at the default values
  (the figure, the readout and a line saying that the sliders need a running kernel)
  that an exported HTML page or PDF shows in its place.

A subclass implements three hooks, each of which knows nothing of widgets:

``_build(static) -> (fig, art, moving)``
    a new figure (from :meth:`LivePanel._new_figure`), its artists in a dict ``art``
    that the other hooks read, and the list of artists an update moves;
``_compute(values) -> result``
    the work of one update at the controls' ``values`` (a simulation, closed forms);
    it may raise: the panel then says why in its readout, never with a traceback;
``_show(result, art, static) -> Readout``
    puts ``result`` into the artists of ``art`` and returns the readout.  The live
    figure and the static one go through the same two hooks, so they cannot differ.

Example
-------
>>> panel = SliderPanel(run, sliders=[Slider("kp", "P", "V·s/rad", 0, 1, 0.01, 0.22)],
...                     panels=[Panel([Trace("current")], "Current", "A")])  # doctest: +SKIP
>>> panel.set(kp=0.5)                                                      # doctest: +SKIP
>>> panel.show()                                                           # doctest: +SKIP
"""
from __future__ import annotations

import html
import math
import time
from dataclasses import dataclass, field

from .plots import status_colour

__all__ = ["Slider", "Choice", "Readout", "readout_html", "LivePanel", "COLUMN_PX", "STATIC_NOTE", "in_kernel",
           "freeze_kernel_heap",
           "PASSING"]

#: Statuses of a run that ended normally: shown as ``ok`` when nothing is flagged, else the
#: readout names the violation instead (never "ok" in the fail colour).
PASSING = ("ok", "target reached")

#: Width [px] of the controls-and-readout column beside the figure.
COLUMN_PX = 320

#: The line above a static copy of a panel (an exported page has no kernel to move the sliders).
STATIC_NOTE = ("A static copy at the default values: the sliders need a running kernel "
               "(open this notebook in JupyterLab and run it to move them).")

#: Hides the export-only static image wherever the live panel is rendered (JupyterLab with
#: a kernel); an exported HTML page, a PDF or a notebook reopened without a kernel shows it.
_STATIC_CSS = ("<style>.nutrunner-static{display:none}"
               ".jp-OutputArea-child:has(.nutrunner-static){display:none}</style>")


@dataclass(frozen=True)
class Slider:
    """A bounded slider: ``name`` is the keyword passed on; ``min``, ``max``, ``step`` and ``value`` in ``unit``."""

    name: str
    label: str
    unit: str
    min: float
    max: float
    step: float
    value: float
    fmt: str = ".3g"

    def on_grid(self, value: float) -> bool:
        """True when ``value`` lies on the slider's grid ``min + k * step`` within its range.

        A value off the grid is snapped by the widget, so the panel would show another run
        than the one a check cell computes (tests/test_widgets.py holds the views to it).

        Parameters
        ----------
        value : float
            A value [in the slider's unit].
        """
        k = (float(value) - self.min) / self.step
        return self.min - 1e-12 <= value <= self.max + 1e-12 and abs(k - round(k)) <= 1e-6

    def snap(self, value: float) -> float:
        """The grid point ``min + k * step`` nearest to ``value``, within the range.

        A browser's slider sends its grid points as JavaScript computes them (4096 arrives
        as 4095.9999999999995, 0.01 as 0.010000000000000002), so a run would differ from
        the check cell's in its last bits, or a count be truncated to 4095.  The slider's
        starting value is returned as it is (the task's own float); any other point is
        rounded to 12 significant digits, which the grid's round-off never reaches.

        Parameters
        ----------
        value : float
            A value from the widget [in the slider's unit].
        """
        n = round((self.max - self.min) / self.step)
        k = min(max(round((float(value) - self.min) / self.step), 0), n)
        if abs(float(value) - self.value) <= 1e-6 * self.step:
            return float(self.value)
        return float(f"{self.min + k * self.step:.12g}")


@dataclass(frozen=True)
class Choice:
    """A choice among ``options`` (toggle buttons): ``name`` is the keyword passed on."""

    name: str
    label: str
    options: tuple
    value: object


@dataclass
class Readout:
    """What a panel says of one update.

    Parameters
    ----------
    status : str
        The status line (``ok``, a verdict, or what went wrong).
    ok : bool
        Whether the status line is shown in the pass colour.
    flags : list of str
        Problems, each on a line of its own in the fail colour.
    rows : list of (str, float or str, str)
        ``(text, value, unit)``: a float is shown to four significant digits
        (NaN as ``n/a``), a str as it is.
    foot : str
        A grey line under the table.
    """

    status: str
    ok: bool
    flags: list = field(default_factory=list)
    rows: list = field(default_factory=list)
    foot: str = ""

    @property
    def verdict(self) -> str:
        """The status in the one vocabulary: ``ok`` (pass colour), or the named violation (fail colour).

        A run that ended normally but is flagged is not "ok": its verdict is its first flag.
        """
        flags = list(dict.fromkeys(self.flags))
        if self.ok:
            return "ok" if self.status in PASSING else self.status
        if self.status in PASSING and flags:
            return flags[0] + (f" (+{len(flags) - 1} more)" if len(flags) > 1 else "")
        return self.status

    @property
    def line(self) -> str:
        """The status line drawn on the figure."""
        flags = len(dict.fromkeys(self.flags))
        named = self.status in PASSING and not self.ok
        return f"status: {self.verdict}" + ("" if named or not flags else f" | {flags} flag(s)")


def _shown(value) -> str:
    if isinstance(value, str):
        return html.escape(value)
    v = float(value)
    return "n/a" if not math.isfinite(v) else f"{v:.4g}"


def readout_html(r: Readout) -> str:
    """The readout as compact HTML: the status line, the flags, the table, the foot.

    Parameters
    ----------
    r : Readout

    Returns
    -------
    str
        HTML about a dozen lines high, so that it fits beside the figure.
    """
    flags = list(dict.fromkeys(r.flags))
    head = (f"<div class='nutrunner-status' style='color:{status_colour(r.ok)}'>"
            f"<b>status: {html.escape(r.verdict)}</b>")
    rest = flags[1:] if (r.status in PASSING and not r.ok) else flags      # the first one is the verdict
    if rest:
        head += "<br>" + "<br>".join(html.escape(f) for f in rest)
    head += "</div>"
    rows = "".join(f"<tr><td style='text-align:left'>{html.escape(text)}</td><td style='text-align:right;padding-left:6px'>"
                   f"<b>{_shown(value)}</b>&nbsp;{html.escape(unit)}</td></tr>" for text, value, unit in r.rows)
    foot = f"<div style='color:#555'>{html.escape(r.foot)}</div>" if r.foot else ""
    return ("<div style='font-size:12px;line-height:1.25'>" + head
            + "<table class='nutrunner-metrics' style='border-collapse:collapse'>" + rows + "</table>"
            + foot + "</div>")


def freeze_kernel_heap() -> bool:
    """Keep the garbage collector off the objects the kernel holds so far, once per kernel.

    A notebook's kernel holds some 400 000 objects after its cells have run (notebook 19: the
    imports, sympy's and the widgets'); CPython's full collection walks all of them, 130 to 145 ms,
    and it comes, every hundred slider moves or so, in the middle of one: a press that waited
    173 ms in the browser suite's notebook 19 against 30 ms for the others.  ``gc.freeze``
    (after one collection, so that no garbage is kept) moves them out of every later
    collection (0.5 ms then); objects made later, a panel built again included, are collected
    as before.  Called by :meth:`LivePanel.show`; it does nothing outside a kernel.

    Returns
    -------
    bool
        Whether it froze the heap now (False: not in a kernel, or done before).
    """
    global _HEAP_FROZEN
    if _HEAP_FROZEN or not in_kernel():
        return False
    import gc

    gc.collect()
    gc.freeze()
    _HEAP_FROZEN = True
    return True


_HEAP_FROZEN = False


def in_kernel() -> bool:
    """True inside a running IPython kernel (a notebook), False in a plain interpreter or a test."""
    try:
        from IPython import get_ipython
    except ImportError:
        return False
    ip = get_ipython()
    return ip is not None and getattr(ip, "kernel", None) is not None


class LivePanel:
    """Controls and a readout in a column beside a figure drawn once (see the module docstring).

    Parameters
    ----------
    controls : list of Slider or Choice
        In the order shown; their values reach :meth:`_compute` by name.
    title : str, optional
        The panel's heading (in the column, not on the live figure).

    Attributes
    ----------
    fig : matplotlib Figure
        The live figure.
    art : dict
        Its artists, as :meth:`_build` returned them.
    last : object
        The result of the last successful update (None after a failed one).
    timings : list of (float, float)
        Per update: the computation's and the whole update's duration [s] (for the benchmark; no
        result reads them).
    updates, blits : int
        How many updates ran, and how many of them only blitted the moving artists.
    """

    #: Width [px] of the column beside the figure.
    column_px = COLUMN_PX

    def __init__(self, controls, title: str | None = None):
        import ipywidgets as W
        import matplotlib.pyplot as plt

        self.title = title
        controls = list(controls)
        self.specs = [c for c in controls if isinstance(c, Slider)]
        self.choices = [c for c in controls if isinstance(c, Choice)]
        self.controls, rows = {}, []
        # the label column is as wide as the longest label needs (12 px text: about 7 px a
        # character), so that no label is cut ("aim tor…")
        desc_px = min(120, max(64, 7 * max((len(c.label) for c in controls), default=0) + 8))
        for c in controls:
            if isinstance(c, Slider):
                w = W.FloatSlider(value=c.value, min=c.min, max=c.max, step=c.step, description=c.label,
                                  readout_format=c.fmt, continuous_update=True,
                                  style={"description_width": f"{desc_px}px"},
                                  layout=W.Layout(width=f"{self.column_px - 62}px"))
                unit = W.HTML(f"<span style='padding-left:2px;font-size:12px'>{html.escape(c.unit)}</span>",
                              layout=W.Layout(width="58px"))
                rows.append(W.HBox([w, unit]))
            else:
                w = W.ToggleButtons(options=list(c.options), value=c.value, description=c.label,
                                    style={"description_width": f"{desc_px}px", "button_width": "64px"})
                rows.append(w)
            w.observe(self._on_change, names="value")
            self.controls[c.name] = w
        self.sliders = {s.name: self.controls[s.name] for s in self.specs}
        self.readout = W.HTML(layout=W.Layout(width=f"{self.column_px}px"))
        self.readout.add_class("nutrunner-readout")       # a handle for the browser tests
        with plt.ioff():
            self.fig, self.art, moving = self._build(static=False)
        self._status_text = self._status_artist(self.fig)
        self._moving = [*moving, self._status_text]
        self._ipympl = hasattr(self.fig.canvas, "layout") and hasattr(self.fig.canvas, "comm")
        self._background = None
        if self._ipympl:
            canvas = self.fig.canvas
            canvas.header_visible = canvas.footer_visible = canvas.toolbar_visible = False
            canvas.resizable = False
            for artist in self._moving:
                artist.set_animated(True)
            canvas.mpl_connect("draw_event", self._on_draw)
        self.header = W.HTML(_STATIC_CSS + (f"<b>{html.escape(title)}</b><br>" if title else "")
                             + self._key_html(), layout=W.Layout(width=f"{self.column_px}px"))
        self.output = None if self._ipympl else W.Output()
        self.timings, self.updates, self.blits = [], 0, 0
        self.last, self.last_readout = None, None
        self._quiet, self._at_defaults = False, None
        self.update(full_draw=True)
        column = W.VBox([self.header, W.VBox(rows), self.readout],
                        layout=W.Layout(width=f"{self.column_px + 8}px", margin="0 8px 0 0"))
        canvas = self.fig.canvas if self._ipympl else self.output
        self.widget = W.HBox([column, canvas], layout=W.Layout(flex_flow="row wrap", align_items="flex-start"))
        self.widget.add_class("nutrunner-panel")

    # -- the hooks a subclass implements ---------------------------------------------
    def _build(self, static: bool):
        """A new figure, its artists (a dict) and the list of artists an update moves."""
        raise NotImplementedError

    def _compute(self, values: dict):
        """The work of one update at ``values`` (may raise)."""
        raise NotImplementedError

    def _show(self, result, art: dict, static: bool) -> Readout:
        """Put ``result`` into the artists ``art``; return the readout."""
        raise NotImplementedError

    def _failed(self, exc: Exception) -> None:
        """Called when :meth:`_compute` raised (after :attr:`last` is set to None)."""

    def _key_html(self) -> str:
        """HTML under the title (e.g. the legend of a figure drawn without one)."""
        return ""

    # -- public -----------------------------------------------------------------------
    @property
    def values(self) -> dict:
        """The controls' current values (a slider's as the grid point it shows, see :meth:`Slider.snap`)."""
        specs = {s.name: s for s in self.specs}
        return {name: specs[name].snap(w.value) if name in specs else w.value for name, w in self.controls.items()}

    @property
    def defaults(self) -> dict:
        """The controls' starting values (the task's settings)."""
        return {c.name: float(c.value) if isinstance(c, Slider) else c.value for c in self.specs + self.choices}

    def set(self, **values):
        """Set controls from code, then update once (as one drag of a slider does).

        Raises
        ------
        KeyError
            For a name that is no control of the panel.
        """
        unknown = [k for k in values if k not in self.controls]
        if unknown:
            raise KeyError(f"no control named {unknown[0]!r}; controls: {', '.join(self.controls)}")
        self._quiet = True
        try:
            for name, value in values.items():
                self.controls[name].value = value
        finally:
            self._quiet = False
        self.update()

    def update(self, full_draw: bool = False):
        """Recompute at the current values; move the artists, the readout and the status line.

        Parameters
        ----------
        full_draw : bool
            Redraw the whole figure even when no axis limit moved.
        """
        t0 = time.perf_counter()
        values = self.values
        try:
            result = self._compute(values)
        except Exception as exc:  # noqa: BLE001 - a slider must never show a traceback
            self.last = None
            self._failed(exc)
            self.readout.value = readout_html(Readout("could not simulate", False,
                                                      [f"{type(exc).__name__}: {exc}"]))
            return
        t1 = time.perf_counter()
        if self._at_defaults is None and values == self.defaults:
            self._at_defaults = result            # the static image's result: not computed twice
        axes = self.fig.axes
        before = [(ax.get_xlim(), ax.get_ylim()) for ax in axes]
        readout = self._show(result, self.art, False)
        self._put_status(self._status_text, readout)
        moved = before != [(ax.get_xlim(), ax.get_ylim()) for ax in axes]
        self.last, self.last_readout = result, readout
        self._redraw(moved, full_draw)
        self.readout.value = readout_html(readout)
        self.updates += 1
        self.timings.append((t1 - t0, time.perf_counter() - t0))

    def show(self):
        """Display the live panel, then its static copy at the default values.

        The static copy (:meth:`static_bundle`: the readout and the figure as HTML, with a
        PNG of the figure beside it for PDF export) is hidden by the live panel's style
        sheet, so JupyterLab shows one panel, while nbconvert's HTML and PDF, which cannot
        run the widget, show the static one.
        """
        from IPython.display import display

        freeze_kernel_heap()
        display(self.widget)
        display(self.static_bundle(), raw=True)

    def static_figure(self, values: dict | None = None):
        """A bare (non-pyplot) figure of the panel at ``values`` (default: the defaults).

        Parameters
        ----------
        values : dict, optional
            Control values; those not given keep their defaults.

        Returns
        -------
        fig, art
            The figure, titled with the values it shows, and its artists (as :meth:`_build` returns them).
        """
        fig, art, _ = self._static(values)
        return fig, art

    def static_readout(self, values: dict | None = None) -> Readout:
        """The readout of :meth:`static_figure` at ``values`` (default: the defaults).

        Parameters
        ----------
        values : dict, optional
            The controls' values (units as the sliders show them); the defaults if None.
        """
        return self._static(values)[2]

    def _static(self, values: dict | None):
        """``(fig, art, readout)`` of the static figure at ``values``."""
        values = {**self.defaults, **(values or {})}
        at_defaults = values == self.defaults and self._at_defaults is not None
        result = self._at_defaults if at_defaults else self._compute(values)
        fig, art, _ = self._build(static=True)
        readout = self._show(result, art, True)
        self._put_status(self._status_artist(fig), readout)
        import textwrap

        shown = [f"{s.label} = {values[s.name]:{s.fmt}} {s.unit}".rstrip(" -") for s in self.specs]
        shown += [f"{c.label} = {values[c.name]}" for c in self.choices]
        fig.suptitle("\n".join(([self.title] if self.title else [])
                               + textwrap.wrap(f"static figure at {', '.join(shown)}", 70)), fontsize=10)
        fig.tight_layout(pad=0.4)
        return fig, art, readout

    def static_png(self, values: dict | None = None) -> bytes:
        """PNG bytes of :meth:`static_figure`.

        Parameters
        ----------
        values : dict, optional
            The controls' values (units as the sliders show them); the defaults if None.
        """
        return self._png(self.static_figure(values)[0])

    @staticmethod
    def _png(fig) -> bytes:
        import io

        with io.BytesIO() as buf:
            fig.savefig(buf, format="png")
            return buf.getvalue()

    def static_bundle(self) -> dict:
        """The display bundle of the static copy at the default values.

        Returns
        -------
        dict
            ``text/html``: the panel as a static page shows it, laid out as the live one
            (a column with :data:`STATIC_NOTE`, the title and the readout, beside the
            figure as an ``<img>``); ``image/png``: the figure alone (PDF export);
            ``text/plain``: one line.
        """
        import base64

        fig, _, readout = self._static(None)
        b64 = base64.b64encode(self._png(fig)).decode("ascii")
        alt = html.escape(f"{self.title or 'slider figure'} at the default slider values")
        title = f"<b>{html.escape(self.title)}</b><br>" if self.title else ""
        column = (f"<div class='nutrunner-static-column' style='width:{self.column_px}px'>"
                  f"<p class='nutrunner-static-note' style='margin:0 0 6px 0;font-size:12px;color:#555'>"
                  f"<i>{html.escape(STATIC_NOTE)}</i></p>{title}{self._key_html()}"
                  f"<div class='nutrunner-static-readout'>{readout_html(readout)}</div></div>")
        return {"text/html": "<div class='nutrunner-static' style='display:flex;flex-wrap:wrap;gap:8px 16px;"
                             f"align-items:flex-start'>{column}<img src='data:image/png;base64,{b64}' "
                             f"alt='{alt}' style='max-width:100%'></div>",
                "image/png": b64,
                "text/plain": f"<static figure: {alt}>"}

    # -- internals ----------------------------------------------------------------------
    @staticmethod
    def _new_figure(static: bool, figsize, dpi: float = 96):
        """A pyplot figure for the live panel (ipympl gives it its canvas), a bare Agg one for a static image."""
        if static:
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            fig = Figure(figsize=figsize, dpi=dpi)
            FigureCanvasAgg(fig)
            return fig
        import matplotlib.pyplot as plt

        return plt.figure(figsize=figsize, dpi=dpi)

    @staticmethod
    def _status_artist(fig):
        ax = fig.axes[0]
        return ax.text(0.99, 0.04, "", transform=ax.transAxes, ha="right", va="bottom", fontsize=9)

    @staticmethod
    def _put_status(text, readout: Readout):
        text.set_text(readout.line)
        text.set_color(status_colour(readout.ok))

    def _on_change(self, change):
        if not self._quiet:
            self.update()

    def _on_draw(self, event):
        """After a full draw: keep the background without the moving artists, then draw them."""
        self._background = self.fig.canvas.copy_from_bbox(self.fig.bbox)
        for artist in self._moving:
            self.fig.draw_artist(artist)

    def _redraw(self, limits_moved: bool, full_draw: bool):
        """Send the new frame: blit the moving artists when the limits held, else draw everything."""
        canvas = self.fig.canvas
        if not self._ipympl:
            if self.output is not None and in_kernel():
                from IPython.display import display

                with self.output:
                    self.output.clear_output(wait=True)
                    display(self.fig)
            else:
                canvas.draw()
            return
        if getattr(canvas, "syncing_data_url", False):
            # No browser has shown the canvas yet (the panel is being built, or nbval /
            # nbconvert runs it): ask for a draw instead of pushing a frame.  A pushed frame
            # would be stored in the widget state as a data URL without its "data:" prefix
            # (ipympl 0.10), which the browser cannot load.
            canvas.draw_idle()
            return
        # Every frame goes whole.  matplotlib's web canvas sends a frame as the difference from the
        # last one where it can, and ipympl tells the browser which kind it is by a widget trait that
        # travels apart from the image: when the kind changes (a full draw, then a blit), the browser
        # may draw the difference as a whole frame, and the panel shows its moving lines alone on
        # white (notebook 18 after Run All: 5 runs in 15 of tests/browser/test_layout.py; none in 16
        # with whole frames, which cost 2 to 6 ms a frame in test_latency.py).
        canvas._force_full = True
        if full_draw or limits_moved or self._background is None:
            canvas.draw()                      # pushes the frame; _on_draw caches the background
            return
        canvas.restore_region(self._background)
        for artist in self._moving:
            self.fig.draw_artist(artist)
        canvas.blit(self.fig.bbox)
        self.blits += 1
