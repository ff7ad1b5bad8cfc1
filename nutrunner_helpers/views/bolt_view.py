"""Notebook 15's live panel: thread friction, head friction and torque against the bolt.

Three sliders (mu_G, mu_K, the tightening torque).  A :class:`~nutrunner_helpers.views.panel.LivePanel`:
a slider step recomputes the closed forms of :mod:`nutrunner_helpers.models.vdi2230`
(microseconds), moves the lines with ``set_data``, resizes the bars and blits
them onto the cached background (the axes' limits never move).
"""
from __future__ import annotations

import numpy as np

from ..loading.units import convert
from ..models import vdi2230 as V
from .panel import LivePanel, Readout, Slider
from .plots import NOK_COLOUR, label

__all__ = ["BoltPanel", "bolt_view"]

_PARTS = (("pitch", "pitch (stretches the bolt)", "C0"), ("thread", "thread friction", "C1"),
          ("head", "head friction", "C2"))


class BoltPanel(LivePanel):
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
        self.bolt, self.t, self.g = bolt, bolt.thread, bolt.grade
        self.torques = np.linspace(0.0, torque_max, 161)
        # display factors, from pint once (an update only multiplies)
        self._kN, self._MPa = float(convert(1.0, "N", "kN")), float(convert(1.0, "Pa", "MPa"))
        sliders = [Slider("mu_G", "μ_G", "-", 0.04, 0.30, 0.005, mu, ".3f"),
                   Slider("mu_K", "μ_K", "-", 0.04, 0.30, 0.005, mu, ".3f"),
                   Slider("M", "M_A", "N·m", 1.0, torque_max, 0.1, torque, ".1f")]
        super().__init__(sliders, "Bolt utilisation and the torque split (VDI 2230)")

    # -- the hooks ------------------------------------------------------------------------
    def _build(self, static: bool):
        fig = self._new_figure(static, (8.6, 3.4))
        ax, ax2 = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.25, 1]})
        nu = self.bolt.nu
        ax.axhline(100.0, c=NOK_COLOUR, ls=":", lw=1.0, label="R_p0.2")
        ax.axhline(100.0 * nu, c="0.4", ls="-.", lw=0.9, label=f"ν = {nu:g}")
        art = {"ax_u": ax, "ax_s": ax2}
        (art["line_el"],) = ax.plot([], [], c="C3", label="elastic, full torsion")
        (art["line_vdi"],) = ax.plot([], [], c="C0", ls="--", label="VDI 2230 rule (¾ torsion)")
        (art["dot_el"],) = ax.plot([], [], "o", c="C3", ms=6)
        (art["dot_vdi"],) = ax.plot([], [], "o", c="C0", ms=6)
        art["vline"] = ax.axvline(0.0, c="0.6", lw=0.8)
        ax.set_xlim(0.0, self.torques[-1])
        ax.set_ylim(0.0, 200.0)
        ax.set_xlabel(label("Tightening torque M_A", "N*m"))
        ax.set_ylabel(label("Utilisation σ_red/R_p0.2", "%"))
        ax.legend(fontsize=8, loc="upper left")
        ax.grid(alpha=0.3)
        art["bars"] = [ax2.barh([0], [0.0], color=c, label=text)[0] for _, text, c in _PARTS]
        ax2.set_xlim(0.0, self.torques[-1])
        ax2.set_ylim(-0.6, 1.2)
        ax2.set_yticks([])
        ax2.set_xlabel(label("Torque at M_A", "N*m"))
        ax2.set_title("where the torque goes", fontsize=9)
        ax2.legend(fontsize=8, loc="upper right", ncol=1)
        ax2.grid(alpha=0.3, axis="x")
        art["bar_text"] = [ax2.text(0, -0.45, "", ha="center", fontsize=8) for _ in _PARTS]
        fig.tight_layout(pad=0.5)
        moving = [art[k] for k in ("line_el", "line_vdi", "dot_el", "dot_vdi", "vline")]
        return fig, art, moving + art["bars"] + art["bar_text"]

    def _compute(self, values: dict) -> dict:
        t, g, M, mu_G, mu_K = self.t, self.g, values["M"], values["mu_G"], values["mu_K"]
        r = dict(V.tightening(t, g, M, mu_G, mu_K, self.bolt.nu))
        r["M"] = M
        r["u_el"] = 100.0 * V.utilisation(t, g, self.torques, mu_G, mu_K, "elastic")
        r["u_vdi"] = 100.0 * V.utilisation(t, g, self.torques, mu_G, mu_K, "vdi")
        return r

    def _show(self, r, art: dict, static: bool) -> Readout:
        M = r["M"]
        art["line_el"].set_data(self.torques, r["u_el"])
        art["line_vdi"].set_data(self.torques, r["u_vdi"])
        art["dot_el"].set_data([M], [100.0 * float(r["utilisation"])])
        art["dot_vdi"].set_data([M], [100.0 * float(r["utilisation_vdi"])])
        art["vline"].set_xdata([M, M])
        left = 0.0
        for bar, txt, (key, _, _) in zip(art["bars"], art["bar_text"], _PARTS):
            w = float(r["split"][key])
            bar.set_x(left)
            bar.set_width(w)
            txt.set_position((left + 0.5 * w, -0.45))
            txt.set_text(f"{100 * w / M:.0f} %")
            left += w
        u = float(r["utilisation"])
        flags = [] if u <= 1.0 else ["σ_red above R_p0.2: the bolt yields in the thread"]
        rows = [("preload F_M", float(r["F"]) * self._kN, "kN"),
                ("tension σ = F/A_s", float(r["sigma"]) * self._MPa, "MPa"),
                ("thread torsion τ", float(r["tau"]) * self._MPa, "MPa"),
                ("von Mises σ_red", float(r["sigma_red"]) * self._MPa, "MPa"),
                ("σ_red / R_p0.2", 100 * u, "%"),
                ("VDI rule F_M/F_M0.2", 100 * float(r["utilisation_vdi"]), "%"),
                (f"F_Mzul (ν = {self.bolt.nu:g})", float(r["F_Mzul"]) * self._kN, "kN"),
                ("M_A at F_Mzul", float(r["M_Mzul"]), "N·m"),
                ("into friction", 100 * (r["split"]["thread"] + r["split"]["head"]) / M, "% of M_A")]
        return Readout(f"σ_red {100 * u:.0f} % of R_p0.2", u <= 1.0, flags, rows)

    # -- public ----------------------------------------------------------------------------
    @property
    def bars(self) -> list:
        """The live figure's bars of the torque split (pitch, thread, head)."""
        return self.art["bars"]

    def line_data(self, which: str = "elastic"):
        """``(x, y)`` of the elastic or the VDI-rule utilisation line (for tests).

        Parameters
        ----------
        which : str
            ``"elastic"`` for the elastic line (full torsion); any other value gives the
            VDI 2230 rule's line (three quarters of the torsion).

        Returns
        -------
        x, y : ndarray
            Tightening torque [N m] and utilisation σ_red/R_p0.2 [%] as drawn.
        """
        line = self.art["line_el" if which == "elastic" else "line_vdi"]
        return np.asarray(line.get_xdata()), np.asarray(line.get_ydata())


def bolt_view(bolt, torque: float, mu: float, torque_max: float = 40.0) -> BoltPanel:
    """The panel of notebook 15 at ``torque`` [N m] and mu_G = mu_K = ``mu``.

    Parameters
    ----------
    bolt : BoltParams
        The bolt: thread, grade and the utilisation ``nu`` (:func:`~nutrunner_helpers.loading.parameters.load_bolt`).
    torque : float
        Starting tightening torque M_A [N m].
    mu : float
        Starting thread and head friction coefficient, mu_G = mu_K [-].
    torque_max : float
        Largest torque on the slider and the axes [N m].

    Returns
    -------
    BoltPanel
    """
    return BoltPanel(bolt, torque, mu, torque_max)
