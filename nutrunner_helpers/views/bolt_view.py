"""Notebook 15's live panel: thread friction, head friction and torque against the bolt.

Three sliders (mu_G, mu_K, the tightening torque).  The figure is drawn once;
a slider step recomputes the closed forms of :mod:`nutrunner_helpers.models.vdi2230`
(microseconds), moves the lines with ``set_data``, resizes the bars and blits
them onto the cached background (the axes' limits never move), as
:class:`~nutrunner_helpers.views.widgets.SliderPanel` does.  With ``%matplotlib widget`` (ipympl) the canvas
sits below the sliders.
"""
from __future__ import annotations

import html
import time

import numpy as np

from ..models import vdi2230 as V
from .plots import label
from .widgets import _in_kernel

__all__ = ["BoltPanel", "bolt_view"]

_PARTS = (("pitch", "pitch (stretches the bolt)", "C0"), ("thread", "thread friction", "C1"),
          ("head", "head friction", "C2"))




class BoltPanel:
    """Sliders for mu_G, mu_K and M_A; utilisation against torque, and the torque split.

    Parameters
    ----------
    bolt : BoltParams
    torque : float
        Starting tightening torque [N m].
    mu : float
        Starting mu_G = mu_K [-].
    torque_max : float
        Largest torque on the slider and the axis [N m].
    """

    def __init__(self, bolt, torque: float, mu: float, torque_max: float = 40.0):
        import ipywidgets as W
        import matplotlib.pyplot as plt

        self.bolt, self.t, self.g = bolt, bolt.thread, bolt.grade
        self.torques = np.linspace(0.0, torque_max, 161)
        spec = [("mu_G", "μ_G", 0.04, 0.30, 0.005, mu, ".3f"), ("mu_K", "μ_K", 0.04, 0.30, 0.005, mu, ".3f"),
                ("M", "M_A [N·m]", 1.0, torque_max, 0.1, torque, ".1f")]
        self.sliders = {name: W.FloatSlider(value=v, min=lo, max=hi, step=st, description=text,
                                            readout_format=fmt, continuous_update=True,
                                            style={"description_width": "72px"}, layout=W.Layout(width="300px"))
                        for name, text, lo, hi, st, v, fmt in spec}
        self.readout = W.HTML(layout=W.Layout(width="520px"))
        self.readout.add_class("nutrunner-readout")
        with plt.ioff():
            self.fig, (self.ax_u, self.ax_s) = plt.subplots(1, 2, figsize=(8.6, 3.4), dpi=96,
                                                            gridspec_kw={"width_ratios": [1.25, 1]})
        self._ipympl = hasattr(self.fig.canvas, "layout") and hasattr(self.fig.canvas, "comm")
        self.output = None if self._ipympl else W.Output()      # the inline backend: redraw into it
        self._build_axes()
        self._animate()
        self.updates, self.blits, self.last = 0, 0, None
        self.timings = []          # (compute s, compute+draw s) per change, as SliderPanel.timings
        self.update()
        for w in self.sliders.values():
            w.observe(lambda change: self.update(), names="value")
        canvas = self.fig.canvas if self._ipympl else self.output
        self.widget = W.VBox([W.HBox([W.VBox(list(self.sliders.values())), self.readout]), canvas])
        self.widget.add_class("nutrunner-panel")

    def _build_axes(self):
        ax, nu = self.ax_u, self.bolt.nu
        ax.axhline(100.0, c="r", ls=":", lw=1.0, label="R_p0.2")
        ax.axhline(100.0 * nu, c="0.4", ls="-.", lw=0.9, label=f"ν = {nu:g}")
        (self.line_el,) = ax.plot([], [], c="C3", label="elastic, full torsion")
        (self.line_vdi,) = ax.plot([], [], c="C0", ls="--", label="VDI 2230 rule (¾ torsion)")
        (self.dot_el,) = ax.plot([], [], "o", c="C3", ms=6)
        (self.dot_vdi,) = ax.plot([], [], "o", c="C0", ms=6)
        self.vline = ax.axvline(0.0, c="0.6", lw=0.8)
        ax.set_xlim(0.0, self.torques[-1]); ax.set_ylim(0.0, 200.0)
        ax.set_xlabel(label("Tightening torque M_A", "N*m")); ax.set_ylabel(label("Utilisation σ_red/R_p0.2", "%"))
        ax.legend(fontsize=7, loc="upper left"); ax.grid(alpha=0.3)
        ax2 = self.ax_s
        self.bars = [ax2.barh([0], [0.0], color=c, label=text)[0] for _, text, c in _PARTS]
        ax2.set_xlim(0.0, self.torques[-1]); ax2.set_ylim(-0.6, 1.2); ax2.set_yticks([])
        ax2.set_xlabel(label("Torque at M_A", "N*m"))
        ax2.set_title("where the torque goes", fontsize=9)
        ax2.legend(fontsize=7, loc="upper right", ncol=1); ax2.grid(alpha=0.3, axis="x")
        self.bar_text = [ax2.text(0, -0.45, "", ha="center", fontsize=8) for _ in _PARTS]
        self.fig.tight_layout(pad=0.5)
        if hasattr(self.fig.canvas, "header_visible"):
            self.fig.canvas.header_visible = False
            self.fig.canvas.footer_visible = False
            self.fig.canvas.toolbar_visible = False

    def _animate(self):
        """Mark the moving artists; a full draw caches the background without them."""
        self._animated = [self.line_el, self.line_vdi, self.dot_el, self.dot_vdi, self.vline,
                          *self.bars, *self.bar_text]
        self._background = None
        if self._ipympl:
            for artist in self._animated:
                artist.set_animated(True)
            self.fig.canvas.mpl_connect("draw_event", self._on_draw)

    def _on_draw(self, event):
        canvas = self.fig.canvas
        self._background = canvas.copy_from_bbox(self.fig.bbox)
        for artist in self._animated:
            self.fig.draw_artist(artist)

    def _redraw(self):
        """Blit the moving artists onto the cached background (the axes' limits never move)."""
        canvas = self.fig.canvas
        if getattr(canvas, "syncing_data_url", False):
            canvas.draw_idle()       # no browser has shown the canvas yet (nbval, nbconvert)
            return
        if self._background is None:
            canvas.draw()            # pushes the frame; _on_draw caches the background
            return
        canvas.restore_region(self._background)
        for artist in self._animated:
            self.fig.draw_artist(artist)
        canvas.blit(self.fig.bbox)
        self.blits += 1

    @property
    def values(self) -> dict:
        return {k: float(w.value) for k, w in self.sliders.items()}

    def set(self, **values):
        """Set slider values from code (fires the same callback as a drag)."""
        for k, v in values.items():
            if k not in self.sliders:
                raise KeyError(f"no slider named {k!r}; sliders: {', '.join(self.sliders)}")
            self.sliders[k].value = v

    def line_data(self, which: str = "elastic"):
        """``(x, y)`` of the elastic or the VDI-rule utilisation line (for tests)."""
        line = self.line_el if which == "elastic" else self.line_vdi
        return np.asarray(line.get_xdata()), np.asarray(line.get_ydata())

    def update(self):
        """Recompute at the slider values and move the lines, the dots and the bars."""
        t0 = time.perf_counter()
        v = self.values
        t, g, M = self.t, self.g, v["M"]
        try:
            r = V.tightening(t, g, M, v["mu_G"], v["mu_K"], self.bolt.nu)
            u_el = 100.0 * V.utilisation(t, g, self.torques, v["mu_G"], v["mu_K"], "elastic")
            u_vdi = 100.0 * V.utilisation(t, g, self.torques, v["mu_G"], v["mu_K"], "vdi")
        except ValueError as exc:                 # a slider never shows a traceback
            self.readout.value = f"<b style='color:#b42318'>{html.escape(str(exc))}</b>"
            return
        t1 = time.perf_counter()
        self.line_el.set_data(self.torques, u_el)
        self.line_vdi.set_data(self.torques, u_vdi)
        self.dot_el.set_data([M], [100.0 * float(r["utilisation"])])
        self.dot_vdi.set_data([M], [100.0 * float(r["utilisation_vdi"])])
        self.vline.set_xdata([M, M])
        left = 0.0
        for bar, txt, (key, _, _) in zip(self.bars, self.bar_text, _PARTS):
            w = float(r["split"][key])
            bar.set_x(left); bar.set_width(w)
            txt.set_position((left + 0.5 * w, -0.45)); txt.set_text(f"{100 * w / M:.0f} %")
            left += w
        self.last = r
        self.readout.value = self._html(r, M)
        if self._ipympl:
            self._redraw()
        elif _in_kernel():
            from IPython.display import display

            with self.output:
                self.output.clear_output(wait=True)
                display(self.fig)
        self.updates += 1
        self.timings.append((t1 - t0, time.perf_counter() - t0))

    def _html(self, r, M) -> str:
        ok = float(r["utilisation"]) <= 1.0
        color = "#1a7f37" if ok else "#b42318"
        rows = [("preload F_M", f"{r['F'] / 1e3:.2f} kN"), ("tension σ = F/A_s", f"{r['sigma'] / 1e6:.0f} MPa"),
                ("thread torsion τ", f"{r['tau'] / 1e6:.0f} MPa"),
                ("von Mises σ_red", f"<b style='color:{color}'>{r['sigma_red'] / 1e6:.0f} MPa"
                                    f" = {100 * float(r['utilisation']):.0f} % of R_p0.2</b>"),
                ("VDI rule F_M/F_M0.2", f"{100 * float(r['utilisation_vdi']):.0f} %"),
                (f"F_Mzul (ν = {self.bolt.nu:g})", f"{float(r['F_Mzul']) / 1e3:.2f} kN at {float(r['M_Mzul']):.1f} N·m"),
                ("into friction", f"{100 * (r['split']['thread'] + r['split']['head']) / M:.0f} % of M_A")]
        body = "".join(f"<tr><td>{html.escape(a)}</td><td style='padding-left:8px'>{b}</td></tr>" for a, b in rows)
        return f"<table style='font-size:12px;line-height:1.2'>{body}</table>"

    def show(self):
        from IPython.display import display

        display(self.widget)


def bolt_view(bolt, torque: float, mu: float, torque_max: float = 40.0) -> BoltPanel:
    """The panel of notebook 15 at ``torque`` [N m] and mu_G = mu_K = ``mu``."""
    return BoltPanel(bolt, torque, mu, torque_max)
