"""Views of notebooks 13 (the cascade) and 14 (the tightening program).

Two slider panels built on :class:`~nutrunner_helpers.views.widgets.SliderPanel` (a\n:class:`~nutrunner_helpers.views.panel.LivePanel`):

* :func:`cascade_view` (notebook 13): the report's clamping task (hold the
  output speed until the target torque) run by the current-controlled
  cascade; sliders ``I_max``, the symmetrical optimum's ``a`` and ``T_sigma``;
* :func:`program_view` (notebook 14): a whole tightening program on a joint;
  sliders final speed, snug torque and target torque, and a choice of joint.
  The program's steps are shaded on every panel.

and the static figures both notebooks draw: the torque-angle and
torque-time signatures (:func:`signature_figure`), the overshoot against
the final speed with the energy closed form (:func:`overshoot_figure`), the
report's voltage-mode PI beside the cascade (:func:`voltage_vs_cascade_figure`)
and what the operator feels (:func:`operator_figure`).

Signals are SI; axes are labelled ``Quantity [unit]`` and converted for
display only.
"""
from __future__ import annotations

import math

import numpy as np

from .panel import Choice, Slider
from .plots import NOK_COLOUR, Panel, Trace, display, fit_pane, label
from .widgets import SliderPanel

__all__ = ["STEP_COLORS", "cascade_run", "cascade_view", "current_slider", "target_slider_max", "program_run", "program_view",
           "TighteningPanel", "shade_steps", "signature_figure", "overshoot_figure",
           "voltage_vs_cascade_figure", "operator_figure", "RPM"]

#: Shading of the program's steps (rundown, final, brake, ...), cycled.
STEP_COLORS = ("#dbe9f6", "#fde2c8", "#e4e4e4", "#dff0d8", "#efe0f5")
#: Display unit of the speeds a program is written in.
RPM = "rpm"


def _key(names) -> str:
    """Which colour shades which step, for a panel's title."""
    colours = ("blue", "orange", "grey", "green", "violet")
    return "shaded: " + ", ".join(f"{n} ({colours[k % len(colours)]})" for k, n in enumerate(names))


def _status(res) -> str:
    """The panel's status line: the verdict, with the simulation's own status when it is not plain."""
    sim = res.sim.status
    plain = sim in ("ok", "target reached", "done", "stopped", "brake done")
    return ("ok" if res.ok else "NOK") + ("" if plain else f" ({sim})")


class _Shown:
    """A SimResult seen by the slider panel: its signals, with the verdict as its status."""

    def __init__(self, sim, status: str, extra: dict, steps=()):
        self._sim, self.status, self._extra, self.steps = sim, status, extra, list(steps)
        self.t = sim.t

    def __getitem__(self, name):
        if name in self._extra:
            return self._extra[name]
        return self._sim[name]

    def __getattr__(self, name):
        return getattr(self._sim, name)


def _reference_while_driving(res) -> np.ndarray:
    """The current reference up to the brake, NaN after it (the brake does not follow it)."""
    sim = res.sim
    t_brake = next((st["t_start"] for st in res.steps if st["name"] == "brake"), None)
    ref = np.array(sim["current_reference"], dtype=float)
    if t_brake is not None:
        ref[sim.t > t_brake] = np.nan
    return ref


def _metrics(res, extra: dict | None = None, exact_current: bool = True) -> dict:
    """The readout's metrics; the peak current exact (notebook 13's subject) or from the samples."""
    sim = res.sim
    peak_i = float(sim.peak("current")) if exact_current else float(np.max(np.abs(sim["current"])))
    met = {"status": _status(res), "verdict": res.verdict,
           "peak_current": peak_i,
           "peak_voltage": float(np.max(np.abs(sim["voltage"]))),
           "flags": list(res.nok)}
    met.update(extra or {})
    return met


# -- notebook 13 -------------------------------------------------------------------
def cascade_run(params, i_max: float, a: float, t_sigma: float, base=None, dt: float = 4e-3):
    """The report's clamping task run by the cascade: ``(TighteningResult, metrics)``.

    ``i_max`` [A], ``a`` [-], ``t_sigma`` [s]; ``base`` is a run of
    :func:`tightening.clamping_cascade`, whose program and joint (the report's,
    without thread friction) are used again; ``dt`` [s] is the output grid
    (peaks and events do not depend on it).

    Parameters
    ----------
    params : Parameters
        The workbook's parameters.
    i_max : float
        Current limit of the cascade [A].
    a : float
        The symmetrical optimum's ratio ``a`` [-].
    t_sigma : float
        Sum of the small delays T_σ [s] (SI; the view's slider is in µs).
    base : TighteningResult, optional
        A run of :func:`tightening.clamping_cascade` (default: computed here, with ``dt``).
    dt : float
        Output grid [s].

    Returns
    -------
    res : TighteningResult
    metrics : dict
        SI; besides the peak current and voltage: ``stop_time`` [s], ``final_torque`` and
        ``peak_torque`` [N m], ``peak_speed_out`` [rad/s] and ``crossover`` = 1/(a T_sub) [rad/s].
    """
    from ..models import tightening

    base = tightening.clamping_cascade(params, dt=dt) if base is None else base
    res = tightening.tighten(params, base.program, joint=base.joint, i_max=i_max, a=a, t_sigma=t_sigma, dt=dt)
    tun = res.tuning
    met = _metrics(res, {"stop_time": res.shutoff_time if res.shutoff_time is not None else float("nan"),
                         "final_torque": res.final_torque, "peak_torque": res.peak_torque,
                         "peak_speed_out": float(np.max(res.sim["speed_out"])),
                         "crossover": 1.0 / (tun.a * tun.t_sub)})
    return res, met


_ROWS_13 = [("final_torque", "torque held at the end", "N·m"), ("peak_torque", "peak torque after shut-off", "N·m"),
            ("peak_speed_out", "peak output speed", "rad/s"), ("crossover", "speed-loop crossover 1/(a T_sub)", "rad/s")]
_ROWS_14 = [("final_torque", "torque held at the end", "N·m"), ("peak_torque", "peak torque after shut-off", "N·m"),
            ("overshoot_pct", "overshoot over the target", "%"), ("final_angle_deg", "angle from snug", "°"),
            ("handle_peak", "peak reaction torque at the handle", "N·m")]


class TighteningPanel(SliderPanel):
    """A :class:`SliderPanel` with the program's steps shaded, extra readout rows and a choice.

    Parameters
    ----------
    run, sliders, panels, time_unit, title
        As for :class:`SliderPanel`; ``run`` returns a result whose ``steps``
        (dicts with ``t_start``, ``t_end``, ``name``) are shaded on every panel.
    rows : list of (key, text, unit)
        Extra readout rows, taken from the metrics (already in the unit shown).
    choice : (name, label, options, value), optional
        A toggle passed to ``run`` as the keyword ``name``.
    n_spans : int
        How many steps to shade (the program's steps and the brake).

    Notes
    -----
    The shaded spans move with every run; they are moving artists drawn under
    the lines, so a slider step still only blits.
    """

    def __init__(self, run, sliders, panels, time_unit="s", title=None, rows=(), choice=None, n_spans=3):
        self._rows = list(rows)
        self._n_spans = n_spans
        controls = ([Choice(*choice)] if choice is not None else []) + list(sliders)
        super().__init__(run, controls, panels, time_unit, title)

    @property
    def _spans(self):
        """The live figure's shaded spans: one list per axes, one patch per step."""
        return self.art["spans"]

    def _build(self, static: bool):
        fig, art, moving = super()._build(static)
        blank = [{"t_start": 0.0, "t_end": 0.0, "name": ""}] * self._n_spans
        art["spans"] = [shade_steps(ax, blank, self.time_unit) for ax in art["axes"]]
        return fig, art, [p for spans in art["spans"] for p in spans] + moving

    def _show(self, result, art: dict, static: bool):
        res, met = result
        steps = list(getattr(res, "steps", ()))
        for spans in art["spans"]:
            for k, p in enumerate(spans):
                st = steps[k] if k < len(steps) else None
                x0 = float(display(st["t_start"], "s", self.time_unit)) if st else 0.0
                x1 = float(display(st["t_end"], "s", self.time_unit)) if st else 0.0
                p.set_x(x0)
                p.set_width(x1 - x0)
        readout = super()._show(result, art, static)
        if static:
            ax = art["axes"][-1]
            for st in steps:
                x0, x1 = (float(display(st[k], "s", self.time_unit)) for k in ("t_start", "t_end"))
                ax.text(0.5 * (x0 + x1), 0.97, st["name"], transform=ax.get_xaxis_transform(), fontsize=8,
                        ha="center", va="top", color="0.3")
        readout.rows += [(text, met[key], unit) for key, text, unit in self._rows if met.get(key) is not None]
        return readout


def current_slider(rated_current: float, value: float) -> Slider:
    """The ``I_max`` slider [A] for a motor: 100 % to 1100 % of its rated current.

    The step is the power of two nearest ``I_N/30`` (0.25 A for the 4490 H's
    7.45 A), so every grid value is exact in binary and the browser, which
    snaps a value onto the grid, sends back the value it was given.  The
    range's ends and ``value`` are put on that grid.

    Parameters
    ----------
    rated_current : float
        The motor's rated current I_N [A]; positive and finite, else ``ValueError``.
    value : float
        Starting value [A]; put on the grid and clipped into the range.

    Returns
    -------
    Slider
        Named ``i_max``, in A.
    """
    if not (math.isfinite(rated_current) and rated_current > 0):
        raise ValueError(f"rated current must be a positive number of amperes, got {rated_current!r}")
    step = 2.0 ** round(math.log2(rated_current / 30.0))
    on_grid = lambda x: step * max(1, round(x / step))            # noqa: E731
    lo, hi = on_grid(rated_current), on_grid(11.0 * rated_current)
    return Slider("i_max", "I_max", "A", lo, hi, step, min(max(on_grid(value), lo), hi), ".2f")


def cascade_view(params, dt: float = 4e-3) -> TighteningPanel:
    """Notebook 13: the report's clamping task with the cascade; sliders I_max, a, T_sigma.

    ``I_max`` starts at the report's limit (500 % of the rated current, on the
    slider's grid: see :func:`current_slider`), ``a`` and ``T_sigma`` at
    ``data/drive.yaml``.

    Parameters
    ----------
    params : Parameters
        The workbook's parameters.
    dt : float
        Output grid of every run [s] (peaks and events do not depend on it).

    Returns
    -------
    TighteningPanel
        Sliders ``i_max`` [A], ``a`` [-] and ``t_sigma_us`` [µs] (shown in µs, passed on in s).
    """
    from ..models import cascade, tightening
    from ..studies import tasks as T

    tun = cascade.tuning(params)
    base = tightening.clamping_cascade(params, dt=dt)
    target = base.program.final.target_torque
    u_max = tun.u_max

    def run(i_max, a, t_sigma_us):
        res, met = cascade_run(params, i_max, a, 1e-6 * t_sigma_us, base, dt)
        ones = np.ones_like(res.sim.t)
        return _Shown(res.sim, _status(res), {"i_limit": i_max * ones,
                                              "current_reference": _reference_while_driving(res)}, res.steps), met

    panels = [
        Panel([Trace("torque_transmission", "output torque"),
               Trace("torque_measured", "measured", {"ls": ":"})], "Output torque", "N*m",
              upper=[(target, f"target {target:g} N·m")]),
        Panel([Trace("current", "current"), Trace("current_reference", "reference", {"ls": ":"}),
               Trace("i_limit", "I_max", {"ls": "--", "color": NOK_COLOUR, "lw": 0.9})], "Current", "A"),
        Panel([Trace("voltage")], "Voltage", "V", upper=[(u_max, f"{u_max:g} V supply")]),
        Panel([Trace("speed_out", "output speed")], "Output speed", "rad/s"),
    ]
    sliders = [current_slider(params.motor.I_N, T.current_limit(params)),
               Slider("a", "a", "-", 1.5, 4.0, 0.05, tun.a, ".2f"),
               Slider("t_sigma_us", "T_σ", "µs", 20.0, 1000.0, 5.0, 1e6 * tun.t_sigma, ".0f")]
    title = f"The report's clamping task with the cascade\n{_key([s['name'] for s in base.steps])}"
    return TighteningPanel(run, sliders, panels, "s", title,
                           rows=_ROWS_13, n_spans=len(base.steps))


# -- notebook 14 -------------------------------------------------------------------
def target_slider_max(params) -> float:
    """Upper end of the program view's target slider [N m]: beyond what the drive can give.

    50 N m, or 10 % above the output torque at the drive's current limit
    (``n k_M I_max``, :func:`cascade.torque_at_current`) rounded up to 5 N m
    when that is more, so that a student can always try a target the current
    limit cannot give.

    Parameters
    ----------
    params : Parameters
        The workbook's parameters (motor, drivetrain, drive).

    Returns
    -------
    float
        The slider's upper end [N m], a multiple of 5 N m.
    """
    from ..models import cascade

    t_max = cascade.torque_at_current(params, cascade.tuning(params).i_max)
    return max(50.0, 5.0 * math.ceil(1.1 * t_max / 5.0))


def program_run(params, final_speed_rpm: float, snug_torque: float, target_torque: float, joint="hard",
                prog=None, dt: float = 2e-3):
    """A tightening program with the final speed [rpm], snug and target torque [N m] set.

    Returns ``(TighteningResult, metrics)``; metrics add the final and peak
    torque [N m], the overshoot [%], the final angle [deg] and the peak
    reaction torque at the handle [N m].  ``joint`` is a name of
    ``data/joints.yaml`` (its rate follows the target) or a Joint.

    Parameters
    ----------
    params : Parameters
        The workbook's parameters.
    final_speed_rpm : float
        Speed of the final step at the output [rpm] (the slider's unit; converted to rad/s here).
    snug_torque : float
        Snug torque of the first step [N m].
    target_torque : float
        Target torque of the final step [N m].
    joint : str or Joint
        ``"hard"``, ``"soft"``, ``"m8"`` or a :class:`Joint`.
    prog : Program or path, optional
        The program (default: :func:`tightening.tighten`'s, ``data/programs/two_step.yaml``).
    dt : float
        Output grid [s] (events and peaks do not depend on it).

    Returns
    -------
    res : TighteningResult
    metrics : dict
        The peak current [A] (from the samples) and voltage [V], ``final_torque``,
        ``peak_torque`` and ``handle_peak`` [N m], ``overshoot_pct`` [%] and ``final_angle_deg`` [deg].
    """
    from ..models import tightening

    w = float(final_speed_rpm) * math.pi / 30.0
    res = tightening.tighten(params, prog, joint=joint, final_speed=w, target_torque=float(target_torque),
                             snug_torque=float(snug_torque), dt=dt)
    angle = res.final_angle
    met = _metrics(res, exact_current=False, extra={"final_torque": res.final_torque, "peak_torque": res.peak_torque,
                         "overshoot_pct": 100.0 * res.overshoot if res.overshoot is not None else float("nan"),
                         "final_angle_deg": math.degrees(angle) if angle is not None else float("nan"),
                         "handle_peak": float(np.max(np.abs(res.sim["handle_torque"])))})
    return res, met


def shade_steps(ax, steps, time_unit: str = "s", alpha: float = 1.0, labels: bool = False):
    """Shade each step's time span on ``ax``; return the patches (x in data, y over the axes).

    Parameters
    ----------
    ax : matplotlib Axes
        Axes with a time x-axis in ``time_unit``.
    steps : sequence of dict
        Each with ``t_start`` and ``t_end`` [s] and ``name``; coloured from :data:`STEP_COLORS` in turn.
    time_unit : str
        Unit of the axes' time axis.
    alpha : float
        Opacity of the shading [-].
    labels : bool
        Label each patch with its step's name (for a legend).

    Returns
    -------
    list of matplotlib.patches.Rectangle
    """
    from matplotlib.patches import Rectangle

    patches = []
    for k, st in enumerate(steps):
        x0, x1 = (float(display(v, "s", time_unit)) for v in (st["t_start"], st["t_end"]))
        p = Rectangle((x0, 0.0), x1 - x0, 1.0, transform=ax.get_xaxis_transform(), lw=0,
                      facecolor=STEP_COLORS[k % len(STEP_COLORS)], alpha=alpha, zorder=0,
                      label=st["name"] if labels else None)
        ax.add_patch(p)
        patches.append(p)
    return patches


def program_view(params, dt: float = 2e-3) -> TighteningPanel:
    """Notebook 14: the default program; sliders final speed, snug torque, target torque; a joint choice.

    Three panels, as notebook 09's (the current is notebook 13's subject): the torque with the
    target, the output speed and the reaction torque at the handle.

    Parameters
    ----------
    params : Parameters
        The workbook's parameters.
    dt : float
        Output grid of every run [s].

    Returns
    -------
    TighteningPanel
        Sliders ``final_speed`` [rpm, output], ``snug_torque`` and ``target_torque`` [N m];
        the choice ``joint``.
    """
    from ..models import program as P

    prog = P.load_program()
    final, first = prog.final, prog.steps[0]

    def run(final_speed, snug_torque, target_torque, joint="hard"):
        res, met = program_run(params, final_speed, snug_torque, target_torque, joint, prog, dt)
        ones = np.ones_like(res.sim.t)
        return _Shown(res.sim, _status(res), {"target_line": target_torque * ones}, res.steps), met

    panels = [
        Panel([Trace("torque_transmission", "output torque"), Trace("torque_measured", "measured", {"ls": ":"}),
               Trace("target_line", "target", {"ls": "--", "color": NOK_COLOUR, "lw": 0.9})], "Output torque", "N*m"),
        Panel([Trace("speed_out", "output speed")], "Output speed", "rad/s", RPM),
        Panel([Trace("handle_torque", "at the handle")], "Reaction torque", "N*m"),
    ]
    sliders = [Slider("final_speed", "final", RPM, 10.0, 250.0, 5.0, final.speed * 30 / math.pi, ".0f"),
               Slider("snug_torque", "snug", "N·m", 0.5, 10.0, 0.25, first.snug_torque, ".2f"),
               Slider("target_torque", "target", "N·m", 10.0, target_slider_max(params), 0.5, final.target_torque, ".1f")]
    title = f"Tightening program: {prog.name}\n{_key([s.name for s in prog.steps] + ['brake'])}"
    return TighteningPanel(run, sliders, panels, "s", title,
                           rows=_ROWS_14, choice=("joint", "joint", P.JOINTS[::-1], "hard"),
                           n_spans=len(prog.steps) + 1)


# -- static figures ----------------------------------------------------------------
def signature_figure(results, titles=None, angle_unit: str = "deg", time_unit: str = "s"):
    """Torque-angle (from snug) and torque-time signatures, the steps shaded.

    Parameters
    ----------
    results : list of TighteningResult
        One column each (hard, soft ...).
    titles : list of str, optional
    angle_unit : str
        Unit of the angle axis (the angle is in rad, converted for display).
    time_unit : str
        Unit of the time axis.

    Returns
    -------
    fig, axes
        ``axes[0, j]`` torque against time, ``axes[1, j]`` torque against the angle from snug.
    """
    import matplotlib.pyplot as plt

    k = len(results)
    fig, axes = plt.subplots(2, k, figsize=(8.0, 5.4), squeeze=False)
    fit_pane(fig)
    for j, res in enumerate(results):
        sim = res.sim
        snug = next((st["t_end"] for st in res.steps if st["ended_by"] == "snug"), None)
        phi0 = float(sim.at("angle_out", snug)) if snug is not None else 0.0
        ax_t, ax_a = axes[0, j], axes[1, j]
        shade_steps(ax_t, res.steps, time_unit, labels=True)
        t = display(sim.t, "s", time_unit)
        ax_t.plot(t, sim["torque_transmission"], label="output torque")
        ax_t.plot(t, sim["torque_measured"], ":", label="measured")
        ax_t.set_xlabel(label("Time", time_unit))
        ax_t.set_ylabel(label("Output torque", "N*m"))
        after = sim.t >= (snug if snug is not None else 0.0)
        ang = display(sim["angle_out"] - phi0, "rad", angle_unit)
        for kk, st in enumerate(res.steps):
            sel = (sim.t >= st["t_start"]) & (sim.t <= st["t_end"]) & after
            if np.any(sel):
                ax_a.plot(ang[sel], sim["torque_transmission"][sel], color=f"C{kk}", label=st["name"])
        ax_a.set_xlabel(label("Output angle from snug", angle_unit))
        ax_a.set_ylabel(label("Output torque", "N*m"))
        for ax in (ax_t, ax_a):
            ax.grid(alpha=0.3)
        ax_t.legend(fontsize=8, loc="upper left")
        ax_a.legend(fontsize=8, loc="upper left")
        if titles:
            ax_t.set_title(titles[j], fontsize=9)
    fig.tight_layout()
    return fig, axes


def overshoot_figure(speeds_rpm, curves, target: float, band: float = 0.02):
    """Peak torque after shut-off against the final speed, simulated and in closed form.

    Parameters
    ----------
    speeds_rpm : array
        Final speeds [rpm at the output].
    curves : dict
        ``joint name -> {"peak": [...], "closed": [...], "closed_no_delay": [...]}`` [N m].
    target : float
        The target torque [N m]; the band ``(1 + band) target`` is drawn.
    band : float
        Allowed overshoot over the target [-] (0.02: 2 %), drawn as the limit of the right panel.

    Returns
    -------
    fig, ax
    """
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(8.0, 3.4))
    fit_pane(fig)
    for k, (name, c) in enumerate(curves.items()):
        col = f"C{k}"
        ax[0].plot(speeds_rpm, c["peak"], "o", ms=3.5, color=col, label=f"{name}: exact solver")
        ax[0].plot(speeds_rpm, c["closed"], "-", color=col, lw=1.0, label=f"{name}: energy closed form")
        if "closed_no_delay" in c:
            ax[0].plot(speeds_rpm, c["closed_no_delay"], ":", color=col, lw=1.0, label=f"{name}: without the delay")
        ax[1].plot(speeds_rpm, 100 * (np.asarray(c["peak"]) / target - 1), "o-", ms=3.5, color=col, lw=0.8,
                   label=name)
    ax[0].axhline(target, color="0.4", ls="--", lw=0.8)
    ax[1].axhline(100 * band, color=NOK_COLOUR, ls="--", lw=0.9, label=f"{100 * band:g} % limit")
    ax[0].set_ylabel(label("Peak torque after shut-off", "N*m"))
    ax[1].set_ylabel(label("Overshoot over the target", "%"))
    for a in ax:
        a.set_xlabel(label("Final speed at the output", RPM))
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.tight_layout()
    return fig, ax


def voltage_vs_cascade_figure(res_voltage, cascades: dict, target: float, u_max: float):
    """The report's voltage-mode PI beside the cascade, on the same clamping task.

    Parameters
    ----------
    res_voltage : SimResult
        A run of :func:`tasks.clamping_run`.
    cascades : dict
        ``label -> TighteningResult`` of :func:`tightening.clamping_cascade`;
        each one's ``I_max`` is drawn as a dashed line of its colour.
    target, u_max : float
        Target torque [N m] and supply [V].
    """
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 2, figsize=(8.0, 5.2), sharex=True)
    fit_pane(fig)
    pairs = [("current", "Current", "A"), ("voltage", "Voltage", "V"),
             ("speed_out", "Output speed", "rad/s"), ("torque_transmission", "Output torque", "N*m")]
    for a, (sig, q, u) in zip(ax.flat, pairs):
        a.plot(res_voltage.t, res_voltage[sig], color="0.35", label="report: voltage-mode PI")
        for k, (name, res) in enumerate(cascades.items()):
            a.plot(res.sim.t, res.sim[sig], color=f"C{k}", label=name)
        a.set_ylabel(label(q, u))
        a.grid(alpha=0.3)
    for k, res in enumerate(cascades.values()):
        ax[0, 0].axhline(res.tuning.i_max, color=f"C{k}", ls="--", lw=0.9)
    ax[0, 1].axhline(u_max, color="0.4", ls="--", lw=0.8)
    ax[1, 1].axhline(target, color=NOK_COLOUR, ls=":", lw=0.9)
    ax[0, 0].legend(fontsize=8, loc="upper right")
    ax[0, 0].text(0.02, 0.03, "dashed: each cascade's I_max", transform=ax[0, 0].transAxes, fontsize=8)
    ax[1, 1].text(0.02, 0.9, "dotted: the target", transform=ax[1, 1].transAxes, fontsize=8)
    for a in ax[1]:
        a.set_xlabel(label("Time", "s"))
    fig.tight_layout()
    return fig, ax


def operator_figure(speeds_rpm, curves):
    """What the operator feels against the final speed.

    ``curves``: ``joint name -> {"torque": peak reaction torque at the handle [N m],
    "angle": peak handle rotation [rad]}``.

    Parameters
    ----------
    speeds_rpm : array
        Final speeds [rpm at the output].
    curves : dict
        ``joint name -> {"torque": [...] [N m], "angle": [...] [rad]}``, one value per speed
        (the angle is shown in degrees).

    Returns
    -------
    fig, ax
    """
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(8.0, 3.2))
    fit_pane(fig)
    for k, (name, c) in enumerate(curves.items()):
        ax[0].plot(speeds_rpm, c["torque"], "o-", ms=3.5, lw=0.8, color=f"C{k}", label=name)
        ax[1].plot(speeds_rpm, display(c["angle"], "rad", "deg"), "o-", ms=3.5, lw=0.8, color=f"C{k}", label=name)
    ax[0].set_ylabel(label("Peak handle torque", "N*m"))
    ax[1].set_ylabel(label("Peak handle rotation", "deg"))
    for a in ax:
        a.set_xlabel(label("Final speed at the output", RPM))
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.tight_layout()
    return fig, ax
