"""Notebook 18's live view: a loop in the frequency domain under the P and I sliders of notebooks 03 and 07.

One figure drawn once, six axes: the Bode magnitude and phase of ``L(jω)`` with the
crossovers marked, the Nyquist curve near -1 with the ``M_s`` circle (centre -1, radius
``1/M_s``), ``|S|`` and ``|T|``, the closed-loop step, and the root locus over the loop
gain with the slider's poles (the closed-loop eigenvalues) marked.  A slider move
recomputes on the same fixed ω grid and moves the lines and markers with ``set_data``;
no artist is created, and the axis limits are fixed, so every update blits.
"""
from __future__ import annotations

import math

import numpy as np

from ..loading.units import convert
from ..models import loops as _loops
from ..studies import margins as _mg
from .panel import LivePanel, Readout, Slider
from .plots import NOK_COLOUR, OK_COLOUR, label

__all__ = ["FrequencyPanel", "frequency_view", "loops_figure", "LOCUS_GAINS"]

#: Loop gains [-] of the root locus: the slider's controller times each (1 is the slider's).
LOCUS_GAINS = np.logspace(-2, 2, 41)

#: The loops a panel can show, with the notebook whose P and I sliders it repeats.
#: (task, P max, P step, I max, I step, I format) as in 03 and 07: each default on its slider's grid
#: (03's I of 6.46 V/rad on a 0.5 grid showed 6.5, and the panel ran another loop than the checks)
_SLIDERS = {"speed_pi": ("speed_pi", 2.0, 0.01, 500.0, 0.01, ".2f"),
            "rundown": ("rundown_pi", 5.0, 0.05, 500.0, 1.0, ".3g")}


def _lean(axs, fs: float = 8):
    """Few ticks, no minor ones, 8 pt text: glyphs are most of a full draw's cost."""
    from matplotlib.ticker import LogLocator, MaxNLocator, NullLocator

    for ax in np.ravel(axs):
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize=fs)
        ax.xaxis.label.set_size(fs)
        ax.yaxis.label.set_size(fs)
        if ax.get_xscale() == "log":
            ax.xaxis.set_major_locator(LogLocator(numticks=5))
            ax.xaxis.set_minor_locator(NullLocator())
        else:
            ax.xaxis.set_major_locator(MaxNLocator(4))
        ax.yaxis.set_major_locator(MaxNLocator(4))


class FrequencyPanel(LivePanel):
    """P and I sliders beside the Bode, Nyquist, sensitivity, step and root-locus axes.

    Parameters
    ----------
    params : Parameters
    which : str
        ``"speed_pi"`` (notebook 03's loop and sliders) or ``"rundown"`` (notebook 07's).
    n_omega : int
        Points of the fixed frequency grid.
    """

    def __init__(self, params, which: str = "speed_pi", n_omega: int = 300):
        if which not in _SLIDERS:
            raise ValueError(f"frequency_view: which must be one of {', '.join(_SLIDERS)}, got {which!r}")
        self.params, self.which = params, which
        task, p_max, p_step, i_max, i_step, i_fmt = _SLIDERS[which]
        kp0, ki0 = params.tasks[task]["kp"], params.tasks[task]["ki"]
        self.build = _loops.speed_pi_loop if which == "speed_pi" else _loops.rundown_loop
        base = self.build(params, kp0, ki0)
        self.loop0 = base
        mags = np.abs(np.concatenate([np.roots(base.plant_tf.den[0][0]), np.roots(base.plant_tf.num[0][0])]))
        mags = mags[mags > 0]
        self.omega = _mg.omega_grid(10 ** math.floor(math.log10(mags.min() / 30)),
                                    10 ** math.ceil(math.log10(mags.max() * 3)), n_omega)
        m0 = _mg.margins(base)
        self.w_ref = m0.wgc if math.isfinite(m0.wgc) else float(np.median(mags))
        self.t = np.linspace(0.0, 40.0 / self.w_ref, 400)
        sliders = [Slider("kp", "P", "V·s/rad", 0.0, p_max, p_step, kp0),
                   Slider("ki", "I", "V/rad", 0.0, i_max, i_step, ki0, i_fmt)]
        super().__init__(sliders, f"{base.title} (notebook {base.notebook}) in the frequency domain")

    # -- the hooks ------------------------------------------------------------------------
    def _build(self, static: bool):
        # 7.2 in x 96 dpi = 691 px: beside the 320 px column within JupyterLab's 1070 px notebook area
        # at 1400 px with the file browser open (tests/browser/test_layout.py), not wrapped below it
        fig = self._new_figure(static, (7.2, 5.0))
        axs = fig.subplots(2, 3)
        (a_mag, a_nyq, a_loc), (a_ph, a_step, a_st) = axs
        w, fs = self.omega, 8
        art = {"axes": axs}
        art["mag"], = a_mag.semilogx([], [], lw=1.2, label="|L|")
        a_mag.axhline(0.0, c="0.5", lw=0.8)
        art["gc_mag"], = a_mag.plot([], [], "o", c=OK_COLOUR, ms=5, label="ω_gc")
        art["pc_mag"], = a_mag.plot([], [], "s", c=NOK_COLOUR, ms=5, label="ω_pc, 1/GM")
        a_mag.set(xlim=(w[0], w[-1]), ylim=(-60, 60), ylabel=label("Magnitude |L|", "dB"))
        art["phase"], = a_ph.semilogx([], [], lw=1.2)
        a_ph.axhline(-180.0, c="0.5", lw=0.8)
        art["gc_ph"], = a_ph.plot([], [], "o", c=OK_COLOUR, ms=5)
        art["pc_ph"], = a_ph.plot([], [], "s", c=NOK_COLOUR, ms=5)
        art["pm_bar"], = a_ph.plot([], [], c=OK_COLOUR, lw=2, label="PM")
        a_ph.set(xlim=(w[0], w[-1]), ylim=(-270, 0), xlabel=label("Frequency ω", "rad/s"),
                 ylabel=label("Phase of L", "°"))
        circle = np.exp(1j * np.linspace(0, 2 * np.pi, 181))
        a_nyq.plot(circle.real, circle.imag, c="0.7", lw=0.8)
        a_nyq.plot([-1], [0], "+", c=NOK_COLOUR, ms=9, mew=1.5)
        art["nyq"], = a_nyq.plot([], [], lw=1.2, label="L(jω), ω > 0")
        art["nyq_neg"], = a_nyq.plot([], [], lw=0.8, ls=":", c=art["nyq"].get_color(), label="ω < 0")
        art["ms_circle"], = a_nyq.plot([], [], c=NOK_COLOUR, lw=0.9, ls="--", label="|1 + L| = 1/M_s")
        art["gc_nyq"], = a_nyq.plot([], [], "o", c=OK_COLOUR, ms=5)
        a_nyq.set(xlim=(-3, 1.5), ylim=(-2.5, 2.0), xlabel=label("Re L", "-"), ylabel=label("Im L", "-"))
        a_nyq.set_aspect("equal", adjustable="box")
        art["S"], = a_st.semilogx([], [], lw=1.2, label="|S|")
        art["T"], = a_st.semilogx([], [], lw=1.2, label="|T|")
        art["ms_pt"], = a_st.plot([], [], "v", c=NOK_COLOUR, ms=5, label="M_s")
        a_st.set(xlim=(w[0], w[-1]), ylim=(-40, 15), xlabel=label("Frequency ω", "rad/s"),
                 ylabel=label("|S|, |T|", "dB"))
        t_ms = convert(self.t, "s", "ms")
        art["step"], = a_step.plot([], [], lw=1.2, label="y/r")
        a_step.axhline(1.0, c="0.5", lw=0.8)
        a_step.set(xlim=(0, float(t_ms[-1])), ylim=(0, 2.0), xlabel=label("Time", "ms"),
                   ylabel=label("Closed-loop step y/r", "-"))
        art["locus"], = a_loc.plot([], [], ".", ms=2, c="0.45", label="poles, gain × 0.01 … 100")
        art["poles"], = a_loc.plot([], [], "x", c=NOK_COLOUR, ms=7, mew=1.5, label="the sliders' poles")
        a_loc.axvline(0.0, c="0.5", lw=0.8)
        r = 4.0 * self.w_ref
        a_loc.set(xlim=(-1.5 * r, 0.5 * r), ylim=(-r, r), xlabel=label("Re s", "1/s"), ylabel=label("Im s", "1/s"))
        _lean(axs)
        for ax in axs.flat:
            if static and ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=fs, loc="best")
        fig.tight_layout(pad=0.5)
        moving = [art[k] for k in ("mag", "gc_mag", "pc_mag", "phase", "gc_ph", "pc_ph", "pm_bar", "nyq", "nyq_neg",
                                   "ms_circle", "gc_nyq", "S", "T", "ms_pt", "step", "locus", "poles")]
        return fig, art, moving

    def _compute(self, values: dict) -> dict:
        import control

        loop = self.build(self.params, values["kp"], values["ki"])
        G = loop.open_loop_tf
        num, den = (np.asarray(c, float) for c in (G.num[0][0], G.den[0][0]))
        fr = _mg.frequency_response((num, den), self.omega)
        mg = _mg.margins(G)
        cl_den = np.polyadd(den, num)
        poles = np.roots(cl_den)
        locus = np.concatenate([np.roots(np.polyadd(den, k * num)) for k in LOCUS_GAINS])
        step = np.full_like(self.t, np.nan)
        if mg.stable:
            T = control.tf(loop.prefilter * num, cl_den)
            step = np.squeeze(control.step_response(T, self.t).outputs)
        return {"loop": loop, "fr": fr, "margins": mg, "poles": poles, "locus": locus, "step": step}

    def _show(self, result: dict, art: dict, static: bool) -> Readout:
        fr, mg = result["fr"], result["margins"]
        w = fr["omega"]
        db = (lambda x: 20.0 * np.log10(np.maximum(np.abs(x), 1e-300)))
        ph = np.degrees(fr["phase"])
        ph = ph - 360.0 * np.round(ph[0] / 360.0 + 0.25)         # start between -270° and +90°
        art["mag"].set_data(w, db(fr["L"]))
        art["phase"].set_data(w, ph)
        gc = math.isfinite(mg.wgc)
        pc = math.isfinite(mg.wpc) and math.isfinite(mg.gm)
        art["gc_mag"].set_data([mg.wgc] if gc else [], [0.0] if gc else [])
        art["gc_ph"].set_data([mg.wgc] if gc else [], [mg.pm_deg - 180.0] if gc else [])
        art["pm_bar"].set_data([mg.wgc, mg.wgc] if gc else [], [-180.0, mg.pm_deg - 180.0] if gc else [])
        art["pc_mag"].set_data([mg.wpc] if pc else [], [-mg.gm_db] if pc else [])
        art["pc_ph"].set_data([mg.wpc] if pc else [], [-180.0] if pc else [])
        L = fr["L"]
        art["nyq"].set_data(L.real, L.imag)
        art["nyq_neg"].set_data(L.real, -L.imag)
        Lgc = np.exp(1j * (mg.pm - math.pi)) if gc else None
        art["gc_nyq"].set_data([Lgc.real] if gc else [], [Lgc.imag] if gc else [])
        ring = -1.0 + np.exp(1j * np.linspace(0, 2 * np.pi, 121)) / mg.ms
        art["ms_circle"].set_data(ring.real, ring.imag)
        art["S"].set_data(w, db(fr["S"]))
        art["T"].set_data(w, db(fr["T"]))
        at = math.isfinite(mg.w_ms)
        art["ms_pt"].set_data([mg.w_ms] if at else [], [20 * math.log10(mg.ms)] if at else [])
        art["step"].set_data(convert(self.t, "s", "ms"), result["step"])
        art["locus"].set_data(result["locus"].real, result["locus"].imag)
        art["poles"].set_data(result["poles"].real, result["poles"].imag)
        rows = [("gain margin GM", mg.gm if math.isfinite(mg.gm) else "∞ (no phase crossover)", "-" if pc else ""),
                ("phase margin PM", mg.pm_deg, "°"),
                ("gain crossover ω_gc", mg.wgc, "rad/s"),
                ("phase crossover ω_pc", mg.wpc if pc else "none", "rad/s" if pc else ""),
                ("peak sensitivity M_s", mg.ms, "-"),
                ("delay margin PM/ω_gc", float(convert(mg.delay_margin, "s", "ms")) if mg.stable else "none (unstable)",
                 "ms" if mg.stable else "")]
        status = "stable" if mg.stable else "unstable: a closed-loop pole in the right half-plane"
        return Readout(status, mg.stable, [], rows, "grey dots: the root locus over the loop gain; "
                                                     "red crosses: the poles at the sliders' gains")

    def _key_html(self) -> str:
        """The live figure's key as HTML (the static figure has legends)."""
        return ("<div style='font-size:12px'>green dot: the gain crossover ω_gc and the phase margin; red square: "
                "the phase crossover ω_pc and 1/GM; dashed red circle: |1 + L| = 1/M_s about −1; red triangle: "
                "M_s on |S|</div>")

    # -- public ------------------------------------------------------------------------------
    def line_data(self, name: str):
        """``(x, y)`` arrays currently drawn by one artist of :attr:`art` (for tests).

        Parameters
        ----------
        name : str
            The artist's key in :attr:`art` (``"mag"``, ``"gc_mag"``, ``"poles"`` ...).
        """
        a = self.art[name]
        return np.asarray(a.get_xdata(), float), np.asarray(a.get_ydata(), float)


def frequency_view(params, which: str = "speed_pi") -> FrequencyPanel:
    """Notebook 18's panel for notebook 03's loop (``"speed_pi"``) or notebook 07's (``"rundown"``).

    Parameters
    ----------
    params : Parameters
    which : str
        The loop.
    """
    return FrequencyPanel(params, which)


def loops_figure(loops: dict, margins: dict, n: int = 400):
    """Every loop's open loop on one figure: Bode over ω/ω_gc, the Nyquist curve near -1, and |S|.

    Parameters
    ----------
    loops : dict
        ``name -> Loop`` (:func:`~nutrunner_helpers.models.loops.all_loops`).
    margins : dict
        ``name -> Margins`` of the same loops.
    n : int
        Points per curve.

    Returns
    -------
    fig, axes
        A bare figure of 8.6 × 5.4 in (826 × 518 px at 96 dpi).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.6, 5.4), dpi=96)
    FigureCanvasAgg(fig)
    axs = fig.subplots(2, 2)
    (a_mag, a_nyq), (a_ph, a_s) = axs
    x = np.logspace(-2, 2, n)                                   # ω/ω_gc
    for name, lp in loops.items():
        mg = margins[name]
        fr = _mg.frequency_response(lp.open_loop_tf, x * mg.wgc)
        ph = np.degrees(fr["phase"])
        ph = ph - 360.0 * np.round(ph[0] / 360.0 + 0.25)
        lab = f"{name}: PM {mg.pm_deg:.1f}°"
        line, = a_mag.semilogx(x, 20 * np.log10(fr["mag"]), lw=1.1, label=lab)
        a_ph.semilogx(x, ph, lw=1.1, c=line.get_color())
        a_ph.plot([1.0], [mg.pm_deg - 180.0], "o", c=line.get_color(), ms=4)
        a_nyq.plot(fr["L"].real, fr["L"].imag, lw=1.1, c=line.get_color())
        a_s.semilogx(x, 20 * np.log10(np.abs(fr["S"])), lw=1.1, c=line.get_color(), label=f"{name}: M_s {mg.ms:.2f}")
    circle = np.exp(1j * np.linspace(0, 2 * np.pi, 181))
    a_nyq.plot(circle.real, circle.imag, c="0.7", lw=0.8)
    a_nyq.plot([-1], [0], "+", c=NOK_COLOUR, ms=9, mew=1.5)
    a_mag.axhline(0.0, c="0.5", lw=0.8)
    a_ph.axhline(-180.0, c="0.5", lw=0.8)
    a_mag.set(ylim=(-40, 40), ylabel=label("Magnitude |L|", "dB"))
    a_ph.set(ylim=(-270, 0), xlabel=label("Frequency over the gain crossover ω/ω_gc", "-"), ylabel=label("Phase of L", "°"))
    a_nyq.set(xlim=(-3, 1.5), ylim=(-2.5, 1.5), xlabel=label("Re L", "-"), ylabel=label("Im L", "-"))
    a_nyq.set_aspect("equal", adjustable="box")
    a_s.set(ylim=(-40, 10), xlabel=label("Frequency over the gain crossover ω/ω_gc", "-"),
            ylabel=label("Sensitivity |S|", "dB"))
    _lean(axs)
    a_mag.legend(fontsize=8, loc="lower left")
    a_s.legend(fontsize=8, loc="lower right")
    fig.tight_layout(pad=0.5)
    return fig, axs
