"""Notebook 19's live view: the sampling rate, the computation delay, the encoder and the ADC.

One figure drawn once; a control moves the lines (``set_data``) and the readout.  Left: the
joint torque around the shut-off on the hard joint (exact, :func:`studies.digital.shutoff`) with
the target.  Right: the angle error of the encoder's limit cycle in counts
(:func:`studies.digital.limit_cycle`).  The gains stay those tuned for ``data/drive.yaml``'s
rates, so a slower clock shows what it costs; the readout gives both loops' margins
(python-control on the sampled loops), the speed loop's delay margin, the overshoot and the
cycle's amplitude.
"""
from __future__ import annotations

import math

from ..loading.units import convert
from ..models import digital as D
from ..studies import digital as SD
from .panel import Choice, LivePanel, Readout, Slider
from .plots import NOK_COLOUR, label, steady_limits

__all__ = ["DigitalPanel"]


class DigitalPanel(LivePanel):
    """Sliders beside the shut-off and limit-cycle figure (see the module docstring).

    Parameters
    ----------
    params : Parameters
        The loaded parameters.
    """

    def __init__(self, params):
        self.params = params
        self.base = D.settings(params)
        self.tun = D.speed_tuning(params, self.base)
        self._continuous = {loop: D.continuous_margins(params, self.tun, loop) for loop in ("current", "speed")}
        f_kHz = float(convert(1 / self.base.t_current, "Hz", "kHz"))
        controls = [Slider("f_current", "f_c", "kHz", 4.0, 40.0, 1.0, round(f_kHz), ".0f"),
                    Choice("delay", "delay", ("on", "off"), "on" if self.base.delay else "off"),
                    Slider("counts", "encoder", "counts", 256.0, 16384.0, 256.0, float(self.base.counts), ".0f"),
                    Slider("bits", "ADC", "bits", 8.0, 16.0, 1.0, float(self.base.adc_bits), ".0f")]
        super().__init__(controls, "The digital drive: shut-off and encoder cycle (section 19)")

    def _settings(self, values: dict) -> D.DigitalSettings:
        # the browser's slider sends its grid points as JavaScript computes them (4096 counts arrive
        # as 4095.9999999999995): a whole number is rounded, never truncated
        return D.settings(self.params, f_current=float(convert(values["f_current"], "kHz", "Hz")),
                          delay=1 if values["delay"] == "on" else 0, counts=int(round(values["counts"])),
                          adc_bits=int(round(values["bits"])))

    # -- the hooks ------------------------------------------------------------------------
    def _build(self, static: bool):
        # the lines are labelled where they are, not in legends: a legend costs 3.5 ms of each
        # full redraw (its boxes are laid out again each time), a label one text
        fig = self._new_figure(static, (8.6, 3.4))
        ax_t, ax_c = fig.subplots(1, 2)
        target = self.params.program.final.target_torque
        art = {"torque": ax_t.plot([], [], lw=1.2)[0],
               "release": ax_t.axvline(0.0, ls=":", c="0.4", lw=1),
               "release_label": ax_t.text(0.0, 0.98, "", ha="left", va="top", transform=ax_t.get_xaxis_transform(),
                                          fontsize=8, color="0.3"),
               "cycle": ax_c.plot([], [], lw=1.0)[0],
               "ax_t": ax_t, "ax_c": ax_c}
        ax_t.axhline(target, ls="--", c=NOK_COLOUR, lw=1)
        ax_t.text(0.02, target, "target", transform=ax_t.get_yaxis_transform(), ha="left", va="bottom",
                  fontsize=8, color=NOK_COLOUR)
        ax_t.set_xlabel(label("Time after the crossing", "ms"))
        ax_t.set_ylabel(label("Joint torque (exact)", "N·m"))
        ax_c.axhline(1.0, ls="--", c="0.5", lw=0.8)
        ax_c.axhline(-1.0, ls="--", c="0.5", lw=0.8)
        ax_c.text(0.01, 1.0, "±1 count", transform=ax_c.get_yaxis_transform(), ha="left", va="bottom",
                  fontsize=8, color="0.4")
        ax_c.set_xlabel(label("Time", "ms"))
        ax_c.set_ylabel(label("Angle error", "counts"))
        ax_c.set_ylim(-1.5, 1.5)
        return fig, art, [art["torque"], art["release"], art["release_label"], art["cycle"]]

    def _compute(self, values: dict):
        s = self._settings(values)
        return {"margins": SD.margins(self.params, self.tun, s, self._continuous), "shutoff": SD.shutoff(self.params, s, self.tun),
                "cycle": SD.limit_cycle(self.params, s, self.tun, ripples=False), "settings": s}

    def _show(self, result, art: dict, static: bool) -> Readout:
        sh, cy, mg = result["shutoff"], result["cycle"], result["margins"]
        r = sh["result"]
        t0 = sh["t_cross"]
        art["torque"].set_data(1e3 * (r.t - t0), r["torque_joint"])
        x_rel = 1e3 * sh["wait"]
        art["release"].set_xdata([x_rel] * 2)
        ax = art["ax_t"]
        steady_limits(ax, "x", 1e3 * (r.t[0] - t0), 1e3 * (r.t[-1] - t0), static)
        lo, hi = float(r["torque_joint"].min()), sh["peak"]
        steady_limits(ax, "y", lo - 0.05 * (hi - lo), hi + 0.15 * (hi - lo), static)
        x0, x1 = ax.get_xlim()
        right = (x_rel - x0) > 0.6 * (x1 - x0)        # the label on the side of the line with room
        art["release_label"].set(x=x_rel, ha="right" if right else "left",
                                 text="drive lets go →" if right else "← drive lets go")
        rc = cy["result"]
        art["cycle"].set_data(1e3 * rc.t, rc["angle_error"] / cy["count"])
        steady_limits(art["ax_c"], "x", 0.0, 1e3 * rc.t[-1], static)
        cur, spd = mg["current"], mg["speed"]
        stable = cur["pm"] > 0 and spd["pm"] > 0
        rows = [("current loop: PM", math.degrees(cur["pm"]), "°"), ("current loop: GM", cur["gm"], ""),
                ("speed loop: PM", math.degrees(spd["pm"]), "°"), ("speed loop: GM", spd["gm"], ""),
                ("speed loop: delay margin", float(convert(spd["delay_margin"], "s", "µs")), "µs"),
                ("overshoot after shut-off", 100 * sh["overshoot"], "%"),
                ("wait, crossing to release", float(convert(sh["wait"], "s", "µs")), "µs"),
                ("limit cycle, angle error p-p", cy["angle_pp"], "counts")]
        flags = [] if stable else ["a sampled loop has lost its phase margin: it is unstable"]
        return Readout("ok" if stable else "unstable", stable, flags, rows,
                       foot="gains tuned for data/drive.yaml's rates; margins by python-control on the sampled loops")
