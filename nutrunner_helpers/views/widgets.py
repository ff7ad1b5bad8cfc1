"""One slider panel for every interactive notebook (03, 07, 09, 10).

The figure is drawn once; a slider change re-simulates (the exact solver
takes a few ms), updates the lines with ``set_data`` and, while the axes'
limits hold, redraws only the lines (blitting).  With ``%matplotlib widget``
(ipympl) the canvas sits beside the sliders; with the inline backend the
panel falls back to redrawing into an Output widget.  :meth:`SliderPanel.show`
also emits a static figure at the default values for HTML and PDF exports.

Example
-------
>>> panel = SliderPanel(run, sliders=[Slider("kp", "P", "V·s/rad", 0, 1, 0.01, 0.22)],
...                     panels=[Panel([Trace("current")], "Current", "A")])  # doctest: +SKIP
>>> panel.show()                                                          # doctest: +SKIP
"""
from __future__ import annotations

import html
import math
import time
from dataclasses import dataclass

import numpy as np

from .plots import Panel, Trace, response_figure, settle_limits, update_figure

__all__ = ["Slider", "SliderPanel", "metrics_html", "Panel", "Trace"]


@dataclass(frozen=True)
class Slider:
    """A bounded slider: ``name`` is the keyword passed to the run function."""

    name: str
    label: str
    unit: str
    min: float
    max: float
    step: float
    value: float
    fmt: str = ".3g"


_METRIC_LABELS = [
    ("peak_current", "peak current", "A", 1.0),
    ("peak_voltage", "peak voltage", "V", 1.0),
    ("overshoot", "overshoot", "%", 1.0),
    ("settling_time", "settling time (2 %)", "ms", 1e3),
    ("steady_state_error", "steady-state error", "%", 1.0),
    ("speed_error", "output speed error at the end", "%", 1.0),
    ("stop_time", "stop time", "ms", 1e3),
    ("angle", "output angle at the end", "rad", 1.0),
    ("stress_MPa", "screw stress at the end", "MPa", 1.0),
]


def _is_ok(status: str, flags) -> bool:
    """Green only when the run ended normally and nothing is flagged."""
    return status in ("ok", "target reached") and not flags


def metrics_html(metrics: dict, status: str, violations) -> str:
    """A compact HTML readout: the status line, the flags in red, then the key metrics.

    Parameters
    ----------
    metrics : dict
        Metrics of a run, SI (``_limits`` optionally names the dashed lines).
    status : str
        The run's status.
    violations : list of str
        Limits the traces crossed.

    Returns
    -------
    str
        HTML, about 12 lines high, so that it fits beside the figure.
    """
    rows = []
    for key, text, unit, scale in _METRIC_LABELS:
        v = metrics.get(key)
        if v is None:
            continue
        shown = "n/a" if (isinstance(v, float) and math.isnan(v)) else f"{v * scale:.4g}"
        rows.append(f"<tr><td>{text}</td><td style='text-align:right;padding-left:6px'>"
                    f"<b>{shown}</b>&nbsp;{unit}</td></tr>")
    flags = list(dict.fromkeys(list(metrics.get("flags", [])) + list(violations)))
    limits = metrics.get("_limits")
    ok = _is_ok(status, flags)
    color = "#1a7f37" if ok else "#b42318"
    head = f"<div class='nutrunner-status' style='color:{color}'><b>status: {html.escape(status)}</b>"
    if flags:
        head += "<br>" + "<br>".join(html.escape(f) for f in flags)
    head += "</div>"
    foot = (f"<div style='color:#555'>red dashed lines: {html.escape(limits)}</div>"
            if limits else "")
    return ("<div style='font-size:12px;line-height:1.25'>" + head
            + "<table class='nutrunner-metrics' style='border-collapse:collapse'>" + "".join(rows)
            + "</table>" + foot + "</div>")


def _in_kernel() -> bool:
    try:
        from IPython import get_ipython
    except ImportError:
        return False
    ip = get_ipython()
    return ip is not None and getattr(ip, "kernel", None) is not None


#: Hides the export-only static image wherever the live panel is rendered (JupyterLab with
#: a kernel); an exported HTML page, a PDF or a notebook reopened without a kernel shows it.
_STATIC_CSS = ("<style>.nutrunner-static{display:none}"
               ".jp-OutputArea-child:has(.nutrunner-static){display:none}</style>")

#: Width [px] of the sliders-and-readout column beside the figure.
COLUMN_PX = 320


class SliderPanel:
    """Sliders and a compact readout in a column beside a figure drawn once.

    Parameters
    ----------
    run : callable
        ``run(**values) -> (SimResult, metrics dict)``; values are the slider
        values in the units shown (SI unless a slider says otherwise).
    sliders : list of Slider
    panels : list of Panel
        What to plot; ``upper``/``lower`` limits are drawn and flagged.
    time_unit : str
        Unit of the time axis.
    title : str, optional

    Notes
    -----
    A slider step re-simulates and moves the lines.  While the data stay inside
    the axes' limits (:func:`~nutrunner_helpers.views.plots.settle_limits` keeps them
    with some hysteresis) only the lines are redrawn onto a cached background
    (blitting) and sent at once; a change of limits redraws the whole figure.
    With ipympl the frame is pushed from the callback, without waiting for the
    browser to ask for it.
    """

    def __init__(self, run, sliders, panels, time_unit: str = "ms", title: str | None = None):
        import ipywidgets as W
        import matplotlib.pyplot as plt

        self.run = run
        self.specs = list(sliders)
        self.panels = list(panels)
        self.time_unit = time_unit
        self.title = title
        self.sliders = {}
        for s in self.specs:
            self.sliders[s.name] = W.FloatSlider(
                value=s.value, min=s.min, max=s.max, step=s.step, description=s.label,
                readout_format=s.fmt, continuous_update=True,
                style={"description_width": "64px"}, layout=W.Layout(width=f"{COLUMN_PX - 62}px"))
            self.sliders[s.name].observe(self._on_change, names="value")
        self.units = [W.HTML(f"<span style='padding-left:2px;font-size:12px'>{html.escape(s.unit)}</span>",
                             layout=W.Layout(width="58px"))
                      for s in self.specs]
        self.readout = W.HTML(layout=W.Layout(width=f"{COLUMN_PX}px"))
        with plt.ioff():
            # The title goes into the panel's HTML header, not the figure, and so do the
            # legends: text is most of the cost of a redraw.
            self.fig, self.axes, self.lines = response_figure(self.panels, time_unit, dpi=96, legends=False)
        self._ipympl = hasattr(self.fig.canvas, "layout") and hasattr(self.fig.canvas, "comm")
        self._background = None
        self._status_text = self.axes[0].text(0.99, 0.04, "", transform=self.axes[0].transAxes,
                                              ha="right", va="bottom", fontsize=9)
        self._animated = [*self.lines.values(), self._status_text]
        if self._ipympl:
            self.fig.canvas.header_visible = False      # the panel has its own title
            self.fig.canvas.footer_visible = False
            self.fig.canvas.toolbar_visible = False
            self.fig.canvas.resizable = False
            for artist in self._animated:
                artist.set_animated(True)
            self.fig.canvas.mpl_connect("draw_event", self._on_draw)
        self.header = W.HTML(_STATIC_CSS + (f"<b>{html.escape(title)}</b><br>" if title else "")
                             + self._key_html(), layout=W.Layout(width=f"{COLUMN_PX}px"))
        self.output = None if self._ipympl else W.Output()
        self.timings = []          # (simulation s, update+draw s) per change
        self.updates = 0
        self.blits = 0
        self.last_result, self.last_metrics, self.last_violations = None, None, []
        self.update(full_draw=True)
        rows = [W.HBox([self.sliders[s.name], u]) for s, u in zip(self.specs, self.units)]
        canvas = self.fig.canvas if self._ipympl else self.output
        column = W.VBox([self.header, W.VBox(rows), self.readout],
                        layout=W.Layout(width=f"{COLUMN_PX + 8}px", margin="0 8px 0 0"))
        self.widget = W.HBox([column, canvas], layout=W.Layout(flex_flow="row wrap",
                                                               align_items="flex-start"))
        self.widget.add_class("nutrunner-panel")       # a handle for the browser tests
        self.readout.add_class("nutrunner-readout")

    # -- public ------------------------------------------------------------
    @property
    def values(self) -> dict:
        return {name: float(w.value) for name, w in self.sliders.items()}

    @property
    def defaults(self) -> dict:
        """The sliders' starting values (the task's settings)."""
        return {s.name: float(s.value) for s in self.specs}

    def set(self, **values):
        """Set slider values from code (this fires the same callback a drag does)."""
        for name, value in values.items():
            if name not in self.sliders:
                raise KeyError(f"no slider named {name!r}; sliders: {', '.join(self.sliders)}")
            self.sliders[name].value = value

    def show(self):
        """Display the live panel, then the static figure at the default values.

        The static figure is an HTML ``<img>`` (with a PNG beside it for PDF
        export) that the live panel's style sheet hides, so JupyterLab shows one
        figure, while nbconvert's HTML and PDF, which cannot run the widget, show
        the static one.
        """
        from IPython.display import display

        display(self.widget)
        display(self.static_bundle(), raw=True)
        return None

    def line_data(self, panel: int = 0, trace: int = 0):
        """``(x, y)`` arrays currently drawn by one line (for tests)."""
        line = self.lines[(panel, trace)]
        return np.asarray(line.get_xdata()), np.asarray(line.get_ydata())

    def static_figure(self, values: dict | None = None):
        """A bare (non-pyplot) figure of the panel at ``values`` (default: the defaults).

        Returns
        -------
        fig, lines
            The figure, with legends and a title that names the values, and its lines.
        """
        values = self.defaults if values is None else dict(values)
        res, met = self.run(**values)
        shown = ", ".join(f"{s.label} = {values[s.name]:{s.fmt}} {s.unit}".rstrip(" -") for s in self.specs)
        import textwrap

        title = "\n".join(([self.title] if self.title else [])
                          + textwrap.wrap(f"static figure at {shown}", 70))
        fig, axes, lines = response_figure(self.panels, self.time_unit, dpi=96, legends=True,
                                           pyplot=False, title=title)
        violations = update_figure(res, self.panels, axes, lines, self.time_unit)
        flags = list(met.get("flags", [])) + list(violations)
        ok = _is_ok(res.status, flags)
        axes[0].text(0.99, 0.04, f"status: {res.status}" + ("" if not flags else f" | {len(flags)} flag(s)"),
                     transform=axes[0].transAxes, ha="right", va="bottom", fontsize=9,
                     color="#1a7f37" if ok else "#b42318")
        fig.tight_layout(pad=0.4)
        return fig, lines

    def static_png(self, values: dict | None = None) -> bytes:
        """PNG bytes of :meth:`static_figure`."""
        import io

        fig, _ = self.static_figure(values)
        with io.BytesIO() as buf:
            fig.savefig(buf, format="png")
            return buf.getvalue()

    def static_bundle(self) -> dict:
        """The display bundle of the static figure: ``text/html`` (an ``<img>``), ``image/png``, text."""
        import base64

        b64 = base64.b64encode(self.static_png()).decode("ascii")
        alt = html.escape(f"{self.title or 'slider figure'} at the default slider values")
        return {"text/html": f"<div class='nutrunner-static'><img src='data:image/png;base64,{b64}' "
                             f"alt='{alt}' style='max-width:100%'></div>",
                "image/png": b64,
                "text/plain": f"<static figure: {alt}>"}

    # -- internals -----------------------------------------------------------
    def _key_html(self) -> str:
        """The figure's legend as HTML: a coloured dash per trace."""
        dash = {"-": "&#9472;&#9472;", "--": "&#9472; &#9472;", ":": "&middot;&middot;&middot;&middot;",
                "-.": "&#9472;&middot;&#9472;"}
        from matplotlib.colors import to_hex

        groups = []
        for i, panel in enumerate(self.panels):
            if sum(bool(t.legend) for t in panel.traces) < 2:
                continue
            items = []
            for j, tr in enumerate(panel.traces):
                line = self.lines[(i, j)]
                mark = dash.get(line.get_linestyle(), "&#9472;&#9472;")
                items.append(f"<span style='color:{to_hex(line.get_color())};font-weight:bold'>{mark}</span>"
                             f"&nbsp;{html.escape(tr.legend)}")
            groups.append(f"<i>{html.escape(panel.quantity)}:</i> " + " &nbsp; ".join(items))
        return "<div style='font-size:12px'>" + "<br>".join(groups) + "</div>" if groups else ""

    def _on_change(self, change):
        self.update()

    def _on_draw(self, event):
        """After a full draw: keep the background without the lines, then draw the lines."""
        canvas = self.fig.canvas
        self._background = canvas.copy_from_bbox(self.fig.bbox)
        for artist in self._animated:
            self.fig.draw_artist(artist)

    def _redraw(self, limits_moved: bool, full_draw: bool):
        """Send the new frame: blit the lines when the limits held, else draw everything."""
        canvas = self.fig.canvas
        if getattr(canvas, "syncing_data_url", False):
            # No browser has shown the canvas yet (the panel is being built, or nbval /
            # nbconvert runs it): ask for a draw instead of pushing a frame.  A pushed frame
            # would be stored in the widget state as a data URL without its "data:" prefix
            # (ipympl 0.10), which the browser cannot load.
            canvas.draw_idle()
            return
        if full_draw or limits_moved or self._background is None:
            canvas.draw()                      # pushes the frame; _on_draw caches the background
            return
        canvas.restore_region(self._background)
        for artist in self._animated:
            self.fig.draw_artist(artist)
        canvas.blit(self.fig.bbox)
        self.blits += 1

    def update(self, full_draw: bool = False):
        """Re-simulate with the current values and refresh the figure and readout."""
        t0 = time.perf_counter()
        try:
            res, met = self.run(**self.values)
        except Exception as exc:  # a slider must never show a traceback
            self.readout.value = (f"<div style='color:#b42318'><b>status: could not simulate</b>"
                                  f" &mdash; {html.escape(type(exc).__name__)}: {html.escape(str(exc))}</div>")
            self.last_result, self.last_metrics = None, {"status": "error", "flags": [str(exc)]}
            return
        t1 = time.perf_counter()
        violations = update_figure(res, self.panels, self.axes, self.lines, self.time_unit, autoscale=False)
        limits_moved = settle_limits(self.axes)
        status = res.status
        met = dict(met)
        met["_limits"] = "; ".join(t for p in self.panels for _, t in p.upper + p.lower)
        self.last_result, self.last_metrics, self.last_violations = res, met, violations
        self._title_status(status, met, violations)
        if self._ipympl:
            self._redraw(limits_moved, full_draw)
        elif self.output is not None and _in_kernel():
            from IPython.display import display

            self.fig.canvas.draw()
            with self.output:
                self.output.clear_output(wait=True)
                display(self.fig)
        else:
            self.fig.canvas.draw()
        self.readout.value = metrics_html(met, status, violations)
        self.updates += 1
        self.timings.append((t1 - t0, time.perf_counter() - t0))

    def _title_status(self, status, met, violations):
        flags = list(met.get("flags", [])) + list(violations)
        ok = _is_ok(status, flags)
        text = f"status: {status}" + ("" if not flags else f" | {len(flags)} flag(s)")
        self._status_text.set_text(text)
        self._status_text.set_color("#1a7f37" if ok else "#b42318")


# -- the four views the notebooks use -----------------------------------------
def speed_pi_view(params, n_samples: int = 600) -> SliderPanel:
    """Notebook 03: PI speed control of the motor; sliders P, I, reference."""
    from ..studies import tasks as T

    task = params.tasks["speed_pi"]
    lo, hi = T.limits(params)

    def run(kp, ki, reference):
        return T.speed_pi(params, kp=kp, ki=ki, reference=reference, n_samples=n_samples)

    panels = [
        Panel([Trace("current")], "Current", "A", upper=[(T.current_limit(params), "500 % rated current")]),
        Panel([Trace("voltage")], "Voltage", "V", upper=[(hi, f"{hi:g} V supply")], lower=[(lo, f"{lo:g} V")]),
        Panel([Trace("speed_motor", "rotor speed"), Trace("reference", "reference", {"ls": ":"})],
              "Rotor speed", "rad/s"),
    ]
    sliders = [
        Slider("kp", "P", "V·s/rad", 0.0, 2.0, 0.01, task["kp"]),
        Slider("ki", "I", "V/rad", 0.0, 500.0, 0.5, task["ki"]),
        Slider("reference", "reference", "rad/s", 1.0, 100.0, 1.0, task["reference"]),
    ]
    return SliderPanel(run, sliders, panels, "ms", "Speed PI on the rotor (section 3)")


def rundown_pi_view(params, n_samples: int = 800) -> SliderPanel:
    """Notebook 07: PI on the motor-side speed following the rundown profile."""
    from ..studies import tasks as T

    task = params.tasks["rundown_pi"]
    lo, hi = T.limits(params)

    def run(kp, ki):
        return T.rundown_pi(params, kp=kp, ki=ki, n_samples=n_samples)

    panels = [
        Panel([Trace("speed_out", "output speed"), Trace("reference_out", "reference", {"ls": ":"})],
              "Output speed", "rad/s"),
        Panel([Trace("voltage")], "Voltage", "V", upper=[(hi, f"{hi:g} V supply")], lower=[(lo, f"{lo:g} V")]),
        Panel([Trace("current")], "Current", "A", upper=[(T.current_limit(params), "500 % rated current")]),
    ]
    sliders = [Slider("kp", "P", "V·s/rad", 0.0, 5.0, 0.05, task["kp"]),
               Slider("ki", "I", "V/rad", 0.0, 500.0, 1.0, task["ki"])]
    return SliderPanel(run, sliders, panels, "s", "Rundown speed control (section 7)")


def clamping_view(params, n_samples: int = 600, mu: float = 0.0) -> SliderPanel:
    """Notebook 09: hold 3 rad/s until the output torque reaches the target."""
    from ..studies import tasks as T

    task = params.tasks["clamping_control"]
    lo, hi = T.limits(params)

    def run(kp, ki, kpf):
        ctrl = T.clamping_controller(params, "PI+prefilter", kp=kp, ki=ki, prefilter=kpf)
        return T.clamping_run(params, ctrl, mu=mu, n_samples=n_samples)

    panels = [
        Panel([Trace("speed_out", "output speed"),
               Trace(lambda r: r["reference_out"] * r.loop.controller.prefilter, "K_pf × reference", {"ls": ":"})],
              "Output speed", "rad/s"),
        Panel([Trace("voltage")], "Voltage", "V", upper=[(hi, f"{hi:g} V supply")], lower=[(lo, f"{lo:g} V")]),
        Panel([Trace("torque_transmission", "output (transmission) torque"),
               Trace("torque_screw", "screw torque", {"ls": "--"})], "Torque", "N*m",
              upper=[(task["target_torque"], "target")]),
    ]
    sliders = [Slider("kp", "P", "V·s/rad", 0.0, 2.0, 0.005, task["kp_prefilter"], ".3f"),
               Slider("ki", "I", "V/rad", 0.0, 5000.0, 10.0, task["ki_prefilter"], ".0f"),
               Slider("kpf", "K_pf", "-", 0.9, 1.1, 0.0001, task["prefilter_gain"], ".4f")]
    return SliderPanel(run, sliders, panels, "s", "Clamping: speed PI until the torque target (section 9)")


def stress_view(params, n_samples: int = 600) -> SliderPanel:
    """Notebook 10: thread friction and aim torque against the screw's yield."""
    from ..models import screw as S
    from ..studies import tasks as T

    ctrl = T.clamping_controller(params, "PI+prefilter")
    target0 = params.tasks["stress_friction"]["target_torque_final"]

    def run(mu, target):
        res, met = T.clamping_run(params, ctrl, target, mu=mu, n_samples=n_samples)
        res.signals_["stress"] = S.stress(params.screw, res["angle_out"])
        met["stress_MPa"] = met["stress"] / 1e6
        return res, met

    panels = [
        Panel([Trace("stress", "screw stress")], "Stress", "Pa", "MPa",
              upper=[(params.screw.sigma_yield, f"yield {params.screw.sigma_yield / 1e6:g} MPa")]),
        Panel([Trace("torque_transmission", "output torque"), Trace("torque_screw", "screw torque", {"ls": "--"})],
              "Torque", "N*m"),
        Panel([Trace("angle_out")], "Output angle", "rad"),
    ]
    sliders = [Slider("mu", "μ", "-", 0.0, 0.3, 0.005, params.screw.mu, ".3f"),
               Slider("target", "aim torque", "N·m", 5.0, 50.0, 0.1, target0, ".1f")]
    return SliderPanel(run, sliders, panels, "s", "Screw stress with thread friction (section 10)")
