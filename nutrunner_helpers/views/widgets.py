"""The slider panel of the time responses, and the views of notebooks 03, 07, 09 and 10.

:class:`SliderPanel` is the :class:`~nutrunner_helpers.views.panel.LivePanel` of a
simulation: a slider change re-simulates (the exact solver takes a few ms), puts the
signals into stacked time axes with ``set_data`` and, while the axes' limits hold
(:func:`~nutrunner_helpers.views.plots.settle_limits` keeps them with some
hysteresis), the panel redraws only the lines.  The views of notebooks 13 and 14
(:mod:`.tightening_views`) are subclasses of it.

Example
-------
>>> panel = SliderPanel(run, sliders=[Slider("kp", "P", "V·s/rad", 0, 1, 0.01, 0.22)],
...                     panels=[Panel([Trace("current")], "Current", "A")])  # doctest: +SKIP
>>> panel.show()                                                          # doctest: +SKIP
"""
from __future__ import annotations

import html

import numpy as np

from .panel import COLUMN_PX, PASSING, Choice, LivePanel, Readout, Slider, readout_html
from .plots import Panel, Trace, response_figure, settle_limits, update_figure

__all__ = ["Slider", "Choice", "SliderPanel", "metrics_html", "metrics_readout", "Panel", "Trace", "COLUMN_PX"]

_METRIC_LABELS = [
    ("peak_current", "peak current", "A", 1.0),
    ("peak_voltage", "peak voltage", "V", 1.0),
    ("overshoot", "overshoot", "%", 1.0),
    ("settling_time", "settling time (2 %)", "ms", 1e3),
    ("steady_state_error", "steady-state error", "%", 1.0),
    ("ramp_error", "ramp error (largest, end of a ramp)", "%", 1.0),
    ("speed_error", "output speed error at the end", "%", 1.0),
    ("stop_time", "stop time", "ms", 1e3),
    ("angle", "output angle at the end", "rad", 1.0),
    ("stress_MPa", "screw stress at the end", "MPa", 1.0),
]



def metrics_readout(metrics: dict, status: str, violations) -> Readout:
    """The readout of a run: its status, the flags and limit violations, then the key metrics.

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
    Readout
        Green only when the run ended normally and nothing is flagged.
    """
    rows = [(text, v * scale, unit) for key, text, unit, scale in _METRIC_LABELS if (v := metrics.get(key)) is not None]
    # the limits a trace crossed first: they name the verdict (see Readout.verdict)
    flags = list(dict.fromkeys(list(violations) + list(metrics.get("flags", []))))
    limits = metrics.get("_limits")
    return Readout(status, status in PASSING and not flags, flags, rows,
                   f"red dashed lines: {limits}" if limits else "")


def metrics_html(metrics: dict, status: str, violations) -> str:
    """:func:`metrics_readout` as HTML (:func:`~nutrunner_helpers.views.panel.readout_html`).

    Parameters
    ----------
    metrics : dict
        Metrics of a run, SI.
    status : str
        The run's status.
    violations : list of str
        Limits the traces crossed.
    """
    return readout_html(metrics_readout(metrics, status, violations))


class SliderPanel(LivePanel):
    """Sliders and a readout beside the stacked time responses of a simulation.

    Parameters
    ----------
    run : callable
        ``run(**values) -> (SimResult, metrics dict)``; values are the controls'
        values in the units shown (SI unless a slider says otherwise).
    sliders : list of Slider or Choice
    panels : list of Panel
        What to plot; ``upper``/``lower`` limits are drawn and flagged.
    time_unit : str
        Unit of the time axis.
    title : str, optional
    zoom : float, optional
        End [``time_unit``] of a zoom on the start, beside the full run (see
        :func:`~nutrunner_helpers.views.plots.response_figure`).

    Notes
    -----
    The live figure has no legends (its key is HTML in the column: text is most of
    the cost of a redraw); the static figure has them.
    """

    def __init__(self, run, sliders, panels, time_unit: str = "ms", title: str | None = None,
                 zoom: float | None = None):
        self.run = run
        self.panels = list(panels)
        self.time_unit = time_unit
        self.zoom = zoom
        self.last_metrics, self.last_violations = None, []
        super().__init__(sliders, title)

    # -- the hooks ------------------------------------------------------------------------
    def _build(self, static: bool):
        fig, axes, lines = response_figure(self.panels, self.time_unit, dpi=96, legends=static, pyplot=not static,
                                           zoom=self.zoom)
        return fig, {"axes": axes, "lines": lines}, list(lines.values())

    def _compute(self, values: dict):
        return self.run(**values)

    def _show(self, result, art: dict, static: bool) -> Readout:
        res, met = result
        violations = update_figure(res, self.panels, art["axes"], art["lines"], self.time_unit, autoscale=static)
        if not static:
            settle_limits(art["axes"][0].figure.axes)      # the zoom's value axes too
        met = dict(met)
        met["_limits"] = "; ".join(t for p in self.panels for _, t in p.upper + p.lower)
        if not static:
            self.last_metrics, self.last_violations = met, violations
        return metrics_readout(met, res.status, violations)

    def _failed(self, exc: Exception) -> None:
        self.last_metrics, self.last_violations = {"status": "error", "flags": [str(exc)]}, []

    def _key_html(self) -> str:
        """The figure's legend as HTML: a coloured dash per trace."""
        from matplotlib.colors import to_hex

        dash = {"-": "&#9472;&#9472;", "--": "&#9472; &#9472;", ":": "&middot;&middot;&middot;&middot;",
                "-.": "&#9472;&middot;&#9472;"}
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

    # -- public ----------------------------------------------------------------------------
    @property
    def axes(self):
        """The live figure's axes, one per :class:`Panel`."""
        return self.art["axes"]

    @property
    def lines(self) -> dict:
        """The live figure's lines: ``lines[(i, j)]`` is trace ``j`` of panel ``i``."""
        return self.art["lines"]

    @property
    def last_result(self):
        """The SimResult of the last update (None after a failed one)."""
        return None if self.last is None else self.last[0]

    def line_data(self, panel: int = 0, trace: int = 0):
        """``(x, y)`` arrays currently drawn by one line (for tests).

        Parameters
        ----------
        panel : int
            Index of the panel (the axes), from the top.
        trace : int
            Index of the trace within that panel.

        Returns
        -------
        x, y : ndarray
            Time [``time_unit``] and the signal in the panel's display unit.
        """
        line = self.lines[(panel, trace)]
        return np.asarray(line.get_xdata()), np.asarray(line.get_ydata())

    def static_figure(self, values: dict | None = None):
        """A bare figure of the panel at ``values`` (default: the defaults), with legends.

        Parameters
        ----------
        values : dict, optional
            Control values in the units the controls show; those not given keep their defaults.

        Returns
        -------
        fig, lines
            The figure, titled with the values it shows, and its lines (as :attr:`lines`).
        """
        fig, art = super().static_figure(values)
        return fig, art["lines"]


# -- the four views the notebooks use -----------------------------------------
def speed_pi_view(params, n_samples: int = 600) -> SliderPanel:
    """Notebook 03: PI speed control of the motor; sliders P, I, reference.

    Parameters
    ----------
    params : Parameters
        The workbook's parameters (uses ``tasks['speed_pi']`` for the sliders' defaults).
    n_samples : int
        Samples of each simulation's output.

    Returns
    -------
    SliderPanel
        Sliders ``kp`` [V·s/rad], ``ki`` [V/rad] and ``reference`` [rad/s], SI.
    """
    from ..studies import tasks as T

    task = params.tasks["speed_pi"]
    lo, hi = T.limits(params)

    def run(kp, ki, reference):
        return T.speed_pi(params, kp=kp, ki=ki, reference=reference, n_samples=n_samples)

    # The current and voltage transient is over long before the speed settles: a zoom on it,
    # as long as the current at the defaults takes to fall back to within 5 % of its peak
    # (rounded up to 1, 2 or 5 x 10^k ms), stands beside the whole run.
    res0, _ = run(task["kp"], task["ki"], task["reference"])
    i0 = np.abs(res0["current"] - res0["current"][-1])
    t_fall = float(res0.t[np.nonzero(i0 > 0.05 * i0.max())[0][-1]]) * 1e3
    zoom = min((m * 10.0 ** e for e in range(-2, 4) for m in (1, 2, 5) if m * 10.0 ** e >= t_fall),
               default=None)

    panels = [
        Panel([Trace("current")], "Current", "A", upper=[(T.current_limit(params), "500 % rated current")]),
        Panel([Trace("voltage")], "Voltage", "V", upper=[(hi, f"{hi:g} V supply")], lower=[(lo, f"{lo:g} V")]),
        Panel([Trace("speed_motor", "rotor speed"), Trace("reference", "reference", {"ls": ":"})],
              "Rotor speed", "rad/s"),
    ]
    sliders = [
        Slider("kp", "P", "V·s/rad", 0.0, 2.0, 0.01, task["kp"]),
        Slider("ki", "I", "V/rad", 0.0, 500.0, 0.01, task["ki"], ".2f"),     # on its grid: the report's 6.46
        Slider("reference", "reference", "rad/s", 1.0, 100.0, 1.0, task["reference"]),
    ]
    return SliderPanel(run, sliders, panels, "ms", "Speed PI on the rotor (section 3)", zoom=zoom)


def rundown_pi_view(params, n_samples: int = 800) -> SliderPanel:
    """Notebook 07: PI on the motor-side speed following the rundown profile.

    Parameters
    ----------
    params : Parameters
        The workbook's parameters (uses ``tasks['rundown_pi']`` for the sliders' defaults).
    n_samples : int
        Samples of each simulation's output.

    Returns
    -------
    SliderPanel
        Sliders ``kp`` [V·s/rad] and ``ki`` [V/rad], SI.
    """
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
    """Notebook 09: hold 3 rad/s until the output torque reaches the target.

    Parameters
    ----------
    params : Parameters
        The workbook's parameters (uses ``tasks['clamping_control']``: the reference, the target
        and the sliders' defaults).
    n_samples : int
        Samples of each simulation's output.
    mu : float
        Thread friction coefficient of the screw [-], fixed for the view.

    Returns
    -------
    SliderPanel
        Sliders ``kp`` [V·s/rad], ``ki`` [V/rad] and the prefilter gain ``kpf`` [-], SI.
    """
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
    sliders = [Slider("kp", "P", "V·s/rad", 0.0, 2.0, 0.001, task["kp_prefilter"], ".3f"),
               Slider("ki", "I", "V/rad", 0.0, 5000.0, 10.0, task["ki_prefilter"], ".0f"),
               Slider("kpf", "K_pf", "-", 0.9, 1.1, 0.0001, task["prefilter_gain"], ".4f")]
    return SliderPanel(run, sliders, panels, "s", "Clamping: speed PI until the torque target (section 9)")


def stress_view(params, n_samples: int = 600) -> SliderPanel:
    """Notebook 10: thread friction and aim torque against the screw's yield.

    Parameters
    ----------
    params : Parameters
        The workbook's parameters (the screw, and ``tasks['stress_friction']`` for the aim torque's default).
    n_samples : int
        Samples of each simulation's output.

    Returns
    -------
    SliderPanel
        Sliders ``mu`` [-] and ``target`` [N m], SI; the stress is shown in MPa.
    """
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
