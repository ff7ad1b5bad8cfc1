"""Notebook 17's live view: tightening rate, ambient temperature, internal resistance.

One figure drawn once; a slider moves the lines (``set_data``) and the
readout, it never makes a new figure.  Left: the winding temperature over the
hour of ``tasks.yaml`` (heat section) at the chosen rate and ambient, for the
report's controller and for the cascade.  Right: the pack's terminal voltage
during one tightening at half charge, with the chosen internal resistance.
"""
from __future__ import annotations

import html
import time

import numpy as np

from ..loading.units import convert, kelvin_to
from ..models import battery as _bat
from ..studies import thermal as _th, workshift as _ws
from .plots import label

__all__ = ["HeatPanel"]

_SOC_SHOWN = 0.5          # the right panel's state of charge [-]
_SHOWN_MAX_C = 400.0      # the left panel is cut here [°C]: far beyond any insulation class


class HeatPanel:
    """Sliders beside the heat and battery figure (see the module docstring).

    Parameters
    ----------
    params : Parameters
    report, cascade : Tightening, optional
        The ideal-supply tightenings whose losses are repeated (computed if
        not given).
    """

    def __init__(self, params, report=None, cascade=None):
        import ipywidgets as W
        import matplotlib.pyplot as plt

        self.params = params
        self.pack = _bat.pack(params)
        report = _ws.tightening(params) if report is None else report
        cascade = _ws.cascade_tightening(params) if cascade is None else cascade
        self.pulses = {"report": _ws.report_pulse(params, report), "cascade": _ws.report_pulse(params, cascade)}
        self.net = _ws.heat_network(params, "tool")
        self.horizon = params.tasks["heat"]["horizon"]
        r_mohm = float(convert(self.pack.resistance, "ohm", "mohm"))
        T_amb_c = float(kelvin_to(self.net.T_amb, "°C"))
        specs = [("rate", "rate", 3.0, 0.5, 40.0, 0.5, "1/min"),
                 ("ambient", "ambient", T_amb_c, 0.0, 45.0, 1.0, "°C"),
                 ("resistance", "R_i", r_mohm, 0.0, 400.0, 5.0, "mΩ")]
        self.sliders = {}
        rows = []
        for name, text, value, lo, hi, step, unit in specs:
            s = W.FloatSlider(value=value, min=lo, max=hi, step=step, description=text,
                              continuous_update=True, style={"description_width": "70px"},
                              layout=W.Layout(width="300px"))
            s.observe(self._on_change, names="value")
            self.sliders[name] = s
            rows.append(W.HBox([s, W.HTML(html.escape(unit))]))
        self.readout = W.HTML()
        self.readout.add_class("nutrunner-readout")      # handles for the browser tests
        self.timings = []                                  # (simulation, whole update) [s] per update
        with plt.ioff():
            self.fig, (self.ax_t, self.ax_u) = plt.subplots(1, 2, figsize=(8.6, 3.4), dpi=96)
        self.lines = {k: self.ax_t.plot([], [], lw=1.2, label=k)[0] for k in self.pulses}
        self.ax_t.axhline(kelvin_to(self.net.T_max, "°C"), ls="--", c="#b42318", lw=1, label="maximum")
        self.ax_t.set_xlabel(label("Time", "min"))
        self.ax_t.set_ylabel(label("Winding temperature", "°C"))
        self.ax_t.set_xlim(0, float(convert(self.horizon, "s", "min")))
        self.ax_t.legend(fontsize=8, loc="upper left")
        self.ax_t.grid(alpha=0.3)
        self.ulines = {k: self.ax_u.plot([], [], lw=1.2, label=k)[0] for k in self.pulses}
        self.ax_u.axhline(self.pack.cutoff, ls="--", c="#b42318", lw=1, label="cut-off")
        self.ax_u.set_xlabel(label("Time", "s"))
        self.ax_u.set_ylabel(label("Terminal voltage", "V"))
        self.ax_u.set_ylim(0.0, 1.05 * float(self.pack.ocv[-1]))
        self.ax_u.legend(fontsize=8, loc="lower right")
        self.ax_u.grid(alpha=0.3)
        self.fig.tight_layout()
        self.controls = W.VBox(rows + [self.readout])
        self.update()

    # -- one update: heat lines, voltage lines, readout ----------------------------
    def heat(self, rate_per_min: float, ambient_c: float) -> dict:
        """Winding temperature histories [K] and the highest rates [1/min] at this ambient."""
        net = self.net.with_ambient(float(ambient_c) + 273.15)
        out = {}
        for k, pulse in self.pulses.items():
            period = max(60.0 / rate_per_min, pulse.duration)
            t, T = _th.history(net, pulse, period, self.horizon, n_off=1)
            out[k] = (t, T[0], 60.0 * _th.max_rate(net, pulse), period)
        return out

    def supply(self, resistance_mohm: float) -> dict:
        """Tightenings from the pack at half charge with this internal resistance."""
        pk = self.pack.with_resistance(float(resistance_mohm) * 1e-3)
        return {"report": _ws.tightening(self.params, pk, _SOC_SHOWN, n_samples=1500),
                "cascade": _ws.cascade_tightening(self.params, pk, _SOC_SHOWN)}, pk

    def update(self, **values):
        """Set some sliders (by name) and redraw once; returns the heat and supply runs."""
        t_start = time.perf_counter()      # for the benchmark's timings only; no result reads it
        self._quiet = True
        try:
            for k, v in values.items():
                self.sliders[k].value = v
        finally:
            self._quiet = False
        rate = self.sliders["rate"].value
        heat = self.heat(rate, self.sliders["ambient"].value)
        text = []
        for k, (t, Tw, rmax, period) in heat.items():
            Tc = kelvin_to(Tw, "°C")
            self.lines[k].set_data(t / 60.0, np.minimum(Tc, _SHOWN_MAX_C))
            back = " (back to back)" if period > 60.0 / rate else ""
            end = (f"{Tc[-1]:.0f} °C" if Tc[-1] < _SHOWN_MAX_C else
                   f"above {_SHOWN_MAX_C:.0f} °C (the winding is destroyed long before)")
            limit = f"highest rate {rmax:.3g} /min" if np.isfinite(rmax) else "no rate limit (even back to back)"
            text.append(f"{k}: {end} after the hour{back}; {limit}")
        top = min(max(float(np.max(kelvin_to(h[1], "°C"))) for h in heat.values()), _SHOWN_MAX_C)
        self.ax_t.set_ylim(0.0, max(1.1 * top, 140.0))
        runs, pk = self.supply(self.sliders["resistance"].value)
        t_sim = time.perf_counter() - t_start
        for k, tg in runs.items():
            t_all, u_all, t0 = [], [], 0.0
            for res in tg.runs:
                i_b = _ws.battery_current_of(pk, tg.ocv, res)
                t_all.append(t0 + res.t)
                u_all.append(_bat.terminal_voltage(pk, tg.ocv, i_b))
                t0 += float(res.t[-1])
            self.ulines[k].set_data(np.concatenate(t_all), np.concatenate(u_all))
            why = _ws.failure(tg)                          # a failed run gives no torque, reached or not
            if why:
                text.append(f"{k} at {100 * _SOC_SHOWN:.0f} % charge: the run failed ({why}); no result")
                continue
            text.append(f"{k} at {100 * _SOC_SHOWN:.0f} % charge: {tg.final_torque:.3g} N·m"
                        f" ({'reached' if tg.reached else 'NOT reached'}), {tg.chemical:.4g} J from the cells,"
                        f" {tg.loss:.3g} J lost in the pack, lowest {tg.u_min_terminal:.3g} V")
        self.ax_u.set_xlim(0.0, max(float(r.time) for r in runs.values()))
        self.readout.value = "<br>".join(html.escape(s) for s in text)
        self.fig.canvas.draw_idle()
        self.timings.append((t_sim, time.perf_counter() - t_start))
        return heat, runs

    def _on_change(self, change):
        if not getattr(self, "_quiet", False):
            self.update()

    def show(self):
        """Display the controls beside the figure."""
        import ipywidgets as W
        from IPython.display import display

        canvas = self.fig.canvas if hasattr(self.fig.canvas, "layout") else None
        if canvas is not None:
            box = W.HBox([self.controls, canvas])
            box.add_class("nutrunner-panel")
            display(box)
        else:
            display(self.controls)
            display(self.fig)
