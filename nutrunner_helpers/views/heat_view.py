"""Notebook 17's live view: tightening rate, ambient temperature, internal resistance.

One figure drawn once; a slider moves the lines (``set_data``) and the
readout, it never makes a new figure.  Left: the winding temperature over the
hour of ``tasks.yaml`` (heat section) at the chosen rate and ambient, for the
report's controller and for the cascade.  Right: the pack's terminal voltage
during one tightening at half charge, with the chosen internal resistance.
"""
from __future__ import annotations

import numpy as np

from ..loading.units import absolute_temperature_to_kelvin, convert, kelvin_to
from ..models import battery as _bat
from ..studies import thermal as _th, workshift as _ws
from .panel import LivePanel, Readout, Slider
from .plots import NOK_COLOUR, label, steady_limits

__all__ = ["HeatPanel"]

_SOC_SHOWN = 0.5          # the right panel's state of charge [-]
_SHOWN_MAX_C = 400.0      # the left panel is cut here [°C]: far beyond any insulation class


class HeatPanel(LivePanel):
    """Sliders beside the heat and battery figure (see the module docstring).

    Parameters
    ----------
    params : Parameters
    report, cascade : Tightening, optional
        The ideal-supply tightenings whose losses are repeated (computed if
        not given).
    """

    def __init__(self, params, report=None, cascade=None):
        self.params = params
        self.pack = _bat.pack(params)
        report = _ws.tightening(params) if report is None else report
        cascade = _ws.cascade_tightening(params) if cascade is None else cascade
        self.pulses = {"report": _ws.report_pulse(params, report), "cascade": _ws.report_pulse(params, cascade)}
        self.net = _ws.heat_network(params, "tool")
        self.horizon = params.tasks["heat"]["horizon"]
        self._T_max_c = float(kelvin_to(self.net.T_max, "°C"))
        sliders = [Slider("rate", "rate", "1/min", 0.5, 40.0, 0.5, 3.0, ".1f"),
                   Slider("ambient", "ambient", "°C", 0.0, 45.0, 1.0, float(kelvin_to(self.net.T_amb, "°C")), ".0f"),
                   # a 0.2 mΩ grid holds the pack's 6 x 18.6 + 20 = 131.6 mΩ (a 5 mΩ grid showed 130, and
                   # the panel after Run All ran another pack than its static copy and the checks)
                   Slider("resistance", "R_i", "mΩ", 0.0, 400.0, 0.2,
                          float(convert(self.pack.resistance, "ohm", "mohm")), ".1f")]
        self._supplied = (None, None)
        super().__init__(sliders, "Winding temperature and pack voltage (section 17)")

    # -- the hooks ------------------------------------------------------------------------
    def _build(self, static: bool):
        fig = self._new_figure(static, (8.6, 3.4))
        ax_t, ax_u = fig.subplots(1, 2)
        lines = {k: ax_t.plot([], [], lw=1.2, label=k)[0] for k in self.pulses}
        ax_t.axhline(self._T_max_c, ls="--", c=NOK_COLOUR, lw=1, label="maximum")
        ax_t.set_xlabel(label("Time", "min"))
        ax_t.set_ylabel(label("Winding temperature", "°C"))
        ax_t.set_xlim(0, float(convert(self.horizon, "s", "min")))
        ax_t.legend(fontsize=8, loc="upper left")
        ax_t.grid(alpha=0.3)
        # the right panel's lines are labelled by the left legend and a text, not a second legend:
        # a legend is laid out again at every full redraw (3 ms each here), a text is one
        ulines = {k: ax_u.plot([], [], lw=1.2)[0] for k in self.pulses}
        ax_u.axhline(self.pack.cutoff, ls="--", c=NOK_COLOUR, lw=1)
        ax_u.text(0.99, self.pack.cutoff, "cut-off", transform=ax_u.get_yaxis_transform(), ha="right", va="bottom",
                  fontsize=8, color=NOK_COLOUR)
        ax_u.text(0.01, 0.03, "colours as on the left", transform=ax_u.transAxes, ha="left", va="bottom",
                  fontsize=8, color="0.4")
        ax_u.set_xlabel(label("Time", "s"))
        ax_u.set_ylabel(label("Terminal voltage", "V"))
        ax_u.set_ylim(0.0, 1.05 * float(self.pack.ocv[-1]))
        ax_u.grid(alpha=0.3)
        fig.tight_layout()
        art = {"ax_t": ax_t, "ax_u": ax_u, "lines": lines, "ulines": ulines}
        return fig, art, [*lines.values(), *ulines.values()]

    def _compute(self, values: dict) -> dict:
        # the tightenings from the pack depend on R_i alone: the rate and ambient sliders reuse them
        if self._supplied[0] != values["resistance"]:
            self._supplied = (values["resistance"], self.supply(values["resistance"]))
        runs, pk = self._supplied[1]
        return {"rate": values["rate"], "heat": self.heat(values["rate"], values["ambient"]), "runs": runs, "pack": pk}

    def _show(self, result: dict, art: dict, static: bool) -> Readout:
        rate, heat, runs, pk = result["rate"], result["heat"], result["runs"], result["pack"]
        rows, flags = [], []
        for k, (t, Tw, rmax, period) in heat.items():
            Tc = kelvin_to(Tw, "°C")
            art["lines"][k].set_data(t / 60.0, np.minimum(Tc, _SHOWN_MAX_C))
            back = " (back to back)" if period > 60.0 / rate else ""
            end = float(Tc[-1]) if Tc[-1] < _SHOWN_MAX_C else f"above {_SHOWN_MAX_C:.0f}"
            rows.append((f"{k}: winding after the hour{back}", end, "°C"))
            rows.append((f"{k}: highest rate", rmax, "1/min") if np.isfinite(rmax) else
                        (f"{k}: highest rate", "no rate limit (even back to back)", ""))
            if float(np.max(Tc)) > self._T_max_c:
                flags.append(f"{k}: the winding passes its maximum {self._T_max_c:.0f} °C")
        top = min(max(float(np.max(kelvin_to(h[1], "°C"))) for h in heat.values()), _SHOWN_MAX_C)
        # the first frame as the static copy shows it (from the build's placeholder limits, the
        # headroom put the axis at -89 .. 237 °C); later frames keep room for a faster rate
        steady_limits(art["ax_t"], "y", 0.0, max(1.1 * top, 140.0), static or self.updates == 0,
                      fill=0.4, headroom=0.6)
        at = f"at {100 * _SOC_SHOWN:.0f} % charge"
        for k, tg in runs.items():
            t_all, u_all, t0 = [], [], 0.0
            for res in tg.runs:
                i_b = _ws.battery_current_of(pk, tg.ocv, res)
                t_all.append(t0 + res.t)
                u_all.append(_bat.terminal_voltage(pk, tg.ocv, i_b))
                t0 += float(res.t[-1])
            art["ulines"][k].set_data(np.concatenate(t_all), np.concatenate(u_all))
            why = _ws.failure(tg)                          # a failed run gives no torque, reached or not
            if why:
                flags.append(f"{k} {at}: the run failed ({why}); no result")
                continue
            if not tg.reached:
                flags.append(f"{k} {at}: the target torque is NOT reached")
            rows += [(f"{k} {at}: torque", tg.final_torque, "N·m"), (f"{k}: from the cells", tg.chemical, "J"),
                     (f"{k}: lost in the pack", tg.loss, "J"), (f"{k}: lowest voltage", tg.u_min_terminal, "V")]
        steady_limits(art["ax_u"], "x", 0.0, max(float(r.time) for r in runs.values()), static)
        return Readout("ok" if not flags else "NOK", not flags, flags, rows)

    # -- the physics of one update ------------------------------------------------------------
    def heat(self, rate_per_min: float, ambient_c: float) -> dict:
        """Winding temperature histories [K] and the highest rates [1/min] at this ambient.

        Parameters
        ----------
        rate_per_min : float
            Tightenings per minute [1/min].
        ambient_c : float
            Ambient temperature [°C].

        Returns
        -------
        dict
            ``name -> (t [s], T_winding [K], highest rate [1/min], period [s])`` per controller.
        """
        net = self.net.with_ambient(float(absolute_temperature_to_kelvin(float(ambient_c), "°C")))
        out = {}
        for k, pulse in self.pulses.items():
            period = max(60.0 / rate_per_min, pulse.duration)
            t, T = _th.history(net, pulse, period, self.horizon, n_off=1)
            out[k] = (t, T[0], 60.0 * _th.max_rate(net, pulse), period)
        return out

    def supply(self, resistance_mohm: float):
        """Tightenings from the pack at half charge with this internal resistance [mΩ]; and the pack.

        Parameters
        ----------
        resistance_mohm : float
            Internal resistance of the pack [mΩ] (the slider's unit; converted to ohm here).

        Returns
        -------
        runs : dict
            ``"report"`` and ``"cascade"`` -> the tightening from the pack at 50 % charge.
        pack
            The pack with that resistance.
        """
        pk = self.pack.with_resistance(float(convert(float(resistance_mohm), "mohm", "ohm")))
        return {"report": _ws.tightening(self.params, pk, _SOC_SHOWN, n_samples=1500),
                "cascade": _ws.cascade_tightening(self.params, pk, _SOC_SHOWN)}, pk

    # -- public ------------------------------------------------------------------------------
    @property
    def lines(self) -> dict:
        """The live figure's winding-temperature lines, by controller."""
        return self.art["lines"]

    @property
    def ulines(self) -> dict:
        """The live figure's terminal-voltage lines, by controller."""
        return self.art["ulines"]
