"""Stability margins of the workbook's loops (notebook 18; the ``margins`` command).

For an open loop ``L`` (:class:`~nutrunner_helpers.models.loops.Loop`):

* the gain margin ``GM`` [-] at the phase crossover ``omega_pc`` (``arg L = -180°``) and the
  phase margin ``PM`` [rad] at the gain crossover ``omega_gc`` (``|L| = 1``), from
  python-control's :func:`control.stability_margins` (``GM`` is infinite when the phase
  never crosses -180°);
* the peak sensitivity ``M_s = max |S(jω)| = 1/min |1 + L(jω)|``, the inverse of the
  distance from the Nyquist curve to -1, found on a dense grid and refined (not from
  python-control, which misses a peak at ω → ∞);
* the delay margin ``PM/omega_gc`` [s]: the dead time that turns the phase margin to zero,
  the smallest over every gain crossover.

Angles are SI (rad); ``pm_deg`` is for display.  A loop whose closed loop is unstable has
no margins: :class:`Margins` says so (``stable`` False) and gives its delay margin as 0.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

__all__ = ["Margins", "margins", "omega_grid", "frequency_response", "peak_sensitivity", "loop_rows",
           "second_order_pm", "overshoot_damping", "step_overshoot", "with_delay", "closed_loop_growth",
           "pm_overshoot_grid", "as_dict"]


@dataclass(frozen=True)
class Margins:
    """The margins of one open loop (SI: rad, rad/s, s).

    Attributes
    ----------
    gm : float
        Gain margin [-] (``inf`` without a phase crossover).
    pm : float
        Phase margin [rad] (the smallest over the gain crossovers).
    wpc, wgc : float
        Phase and gain crossover frequencies [rad/s] (NaN when there is none).
    ms : float
        Peak sensitivity ``M_s`` [-]; ``w_ms`` [rad/s] where it peaks (``inf``: as ω → ∞).
    delay_margin : float
        ``min_k PM_k/omega_gc,k`` [s] (``inf`` without a gain crossover, 0 when unstable).
    stable : bool
        Whether the closed loop ``L/(1 + L)`` is stable (its poles, not the margins).
    """

    gm: float
    pm: float
    wpc: float
    wgc: float
    ms: float
    w_ms: float
    delay_margin: float
    stable: bool

    @property
    def pm_deg(self) -> float:
        """The phase margin in degrees [°]."""
        return math.degrees(self.pm)

    @property
    def gm_db(self) -> float:
        """The gain margin in decibels [dB]."""
        return 20.0 * math.log10(self.gm) if self.gm > 0 else -math.inf


def omega_grid(lo: float, hi: float, n: int = 600) -> np.ndarray:
    """A logarithmic frequency grid [rad/s] from ``lo`` to ``hi`` with ``n`` points.

    Parameters
    ----------
    lo, hi : float
        End frequencies [rad/s], 0 < lo < hi.
    n : int
        Number of points.
    """
    if not (0 < lo < hi and math.isfinite(hi)):
        raise ValueError(f"omega_grid: need 0 < lo < hi, got {lo!r}, {hi!r}")
    return np.logspace(math.log10(lo), math.log10(hi), int(n))


def _tf_polys(L):
    """Numerator and denominator coefficients of a SISO system (highest power first)."""
    import control

    G = control.tf(L)
    return np.asarray(G.num[0][0], float), np.asarray(G.den[0][0], float)


def frequency_response(L, omega) -> dict:
    """``L(jω)``, ``S`` and ``T`` on the grid ``omega`` [rad/s].

    Parameters
    ----------
    L : control LTI system or (num, den)
        The open loop.
    omega : array_like
        Frequencies [rad/s].

    Returns
    -------
    dict
        ``L`` (complex), ``mag`` [-], ``phase`` [rad] (unwrapped, starting within ±180°),
        ``S`` and ``T`` (complex), ``omega``.
    """
    num, den = L if isinstance(L, tuple) else _tf_polys(L)
    w = np.asarray(omega, float)
    jw = 1j * w
    Lj = np.polyval(num, jw) / np.polyval(den, jw)
    S = 1.0 / (1.0 + Lj)
    phase = np.unwrap(np.angle(Lj))
    return {"omega": w, "L": Lj, "mag": np.abs(Lj), "phase": phase, "S": S, "T": Lj * S}


def peak_sensitivity(L, omega=None) -> tuple[float, float]:
    """``M_s = max_ω |S(jω)|`` [-] and where it peaks [rad/s].

    The largest of a dense grid is refined by a bounded search between its
    neighbours; for a strictly proper ``L`` the limit ω → ∞ (``|S| = 1``) counts too.

    Parameters
    ----------
    L : control LTI system or (num, den)
    omega : array_like, optional
        The grid [rad/s] (default: 2000 points over twelve decades about the poles and zeros).
    """
    from scipy.optimize import minimize_scalar

    num, den = L if isinstance(L, tuple) else _tf_polys(L)
    if omega is None:
        roots = np.abs(np.concatenate([np.roots(num), np.roots(den)]))
        roots = roots[roots > 0]
        mid = math.log10(np.median(roots)) if roots.size else 0.0
        omega = np.logspace(mid - 6, mid + 6, 2000)

    def mag_s(x):
        jw = 1j * 10.0 ** np.asarray(x, float)
        return np.abs(np.polyval(den, jw) / (np.polyval(den, jw) + np.polyval(num, jw)))

    x = np.log10(np.asarray(omega, float))
    s = mag_s(x)
    k = int(np.argmax(s))
    lo, hi = x[max(k - 1, 0)], x[min(k + 1, len(x) - 1)]
    best = minimize_scalar(lambda v: -float(mag_s(v)), bounds=(lo, hi), method="bounded", options={"xatol": 1e-10})
    ms, w = -float(best.fun), 10.0 ** float(best.x)
    proper = len(np.trim_zeros(num, "f")) < len(np.trim_zeros(den, "f"))
    if proper and ms < 1.0:
        return 1.0, math.inf
    return ms, w


def margins(L) -> Margins:
    """GM, PM, their crossovers, ``M_s`` and the delay margin of the open loop ``L``.

    Parameters
    ----------
    L : control LTI system or :class:`~nutrunner_helpers.models.loops.Loop`
        The open loop (a Loop's ``open_loop_tf``).

    Returns
    -------
    Margins
    """
    import control

    G = L.open_loop_tf if hasattr(L, "open_loop_tf") else control.tf(L)
    gm, pm, _, wpc, wgc, _ = control.stability_margins(G)
    gms, pms, _, _, wgcs, _ = control.stability_margins(G, returnall=True)
    num, den = _tf_polys(G)
    poles = np.roots(np.polyadd(den, num))
    stable = bool(np.max(poles.real) < -1e-9 * max(1.0, float(np.max(np.abs(poles)))))
    ms, w_ms = peak_sensitivity((num, den))
    if not np.size(wgcs):
        dm = math.inf
    elif not stable:
        dm = 0.0
    else:
        dm = float(min(math.radians(p) / w for p, w in zip(np.atleast_1d(pms), np.atleast_1d(wgcs)) if w > 0))
    gm = float(gm)
    return Margins(gm=gm if np.size(gms) else math.inf, pm=math.radians(float(pm)), wpc=float(wpc),
                   wgc=float(wgc), ms=ms, w_ms=w_ms, delay_margin=dm, stable=stable)


def second_order_pm(zeta: float) -> float:
    """Phase margin [rad] of the standard loop ``ω_n²/(s (s + 2 ζ ω_n))``, closed form.

    ``PM = arctan(2ζ / sqrt(sqrt(1 + 4ζ⁴) - 2ζ²))``; its closed loop is the
    second-order system of damping ``ζ``.

    Parameters
    ----------
    zeta : float
        Damping ratio [-], > 0.
    """
    return math.atan(2 * zeta / math.sqrt(math.sqrt(1 + 4 * zeta ** 4) - 2 * zeta ** 2))


def overshoot_damping(overshoot: float) -> float:
    """Damping ratio [-] of the second-order system with this step overshoot (a fraction, > 0).

    ``ζ = -ln(OS) / sqrt(π² + ln²(OS))``; NaN for no overshoot.

    Parameters
    ----------
    overshoot : float
        Fractional overshoot [-].
    """
    if not overshoot > 0:
        return math.nan
    lo = math.log(overshoot)
    return -lo / math.sqrt(math.pi ** 2 + lo ** 2)


def step_overshoot(T, t_end: float, n: int = 4000) -> float:
    """Fractional overshoot [-] of the unit step response of the stable closed loop ``T``.

    Sampled by python-control on ``n`` points over ``t_end`` [s] (the peak of a sampled curve
    reads low by at most ``|y''| h²/8``).

    Parameters
    ----------
    T : control LTI system
    t_end : float
        Horizon [s]; several times the slowest time constant.
    n : int
        Number of samples.
    """
    import control

    t = np.linspace(0.0, t_end, n)
    y = np.squeeze(control.step_response(T, t).outputs)
    final = float(np.real(control.dcgain(T)))
    return max(float(np.max(y)) / final - 1.0, 0.0)


def loop_rows(params) -> list:
    """Every loop's margins as report-style rows (the ``margins`` command's JSON).

    Parameters
    ----------
    params : Parameters

    Returns
    -------
    list of dict
        Per loop: ``loop``, ``title``, ``notebook``, ``measured``, ``actuated``,
        ``gain_margin`` (None when infinite), ``gain_margin_dB``, ``phase_crossover_rad_s``,
        ``phase_margin_deg``, ``gain_crossover_rad_s``, ``peak_sensitivity``,
        ``peak_sensitivity_rad_s``, ``delay_margin_s``, ``stable``.
    """
    from ..models import loops

    rows = []
    for name, lp in loops.all_loops(params).items():
        mg = margins(lp)
        fin = (lambda v: float(v) if math.isfinite(v) else None)
        rows.append({"loop": name, "title": lp.title, "notebook": lp.notebook, "measured": lp.measured,
                     "actuated": lp.actuated, "gain_margin": fin(mg.gm), "gain_margin_dB": fin(mg.gm_db),
                     "phase_crossover_rad_s": fin(mg.wpc), "phase_margin_deg": mg.pm_deg,
                     "gain_crossover_rad_s": fin(mg.wgc), "peak_sensitivity": mg.ms,
                     "peak_sensitivity_rad_s": fin(mg.w_ms), "delay_margin_s": fin(mg.delay_margin),
                     "stable": mg.stable})
    return rows


def as_dict(m: Margins) -> dict:
    """The fields of :class:`Margins` as a dict (SI).

    Parameters
    ----------
    m : Margins
    """
    return asdict(m)


def with_delay(L, delay: float, order: int = 6):
    """The open loop ``L e^{-s delay}``, the delay as python-control's Padé approximant.

    Parameters
    ----------
    L : control LTI system
        The open loop.
    delay : float
        Dead time [s].
    order : int
        Order of :func:`control.pade` (its phase is exact to ``(ω τ)^(2 order + 1)`` terms).

    Returns
    -------
    control.TransferFunction
    """
    import control

    num, den = control.pade(float(delay), int(order))
    return control.tf(L) * control.tf(num, den)


def closed_loop_growth(L) -> float:
    """Largest real part [1/s] of the poles of ``L/(1 + L)``: negative settles, positive grows.

    Parameters
    ----------
    L : control LTI system
    """
    num, den = _tf_polys(L)
    return float(np.max(np.roots(np.polyadd(den, num)).real))


def pm_overshoot_grid(plant, kp_values, ki_values, t_end: float, n: int = 1500) -> dict:
    """Phase margin and linear step overshoot of the PI ``(K_p s + K_i)/s`` on ``plant`` over a P-I grid.

    Parameters
    ----------
    plant : control LTI system
        The plant (a Loop's ``plant_tf``).
    kp_values, ki_values : array_like
        P [V s/rad] and I [V/rad].
    t_end : float
        Step horizon [s].
    n : int
        Step samples.

    Returns
    -------
    dict
        ``pm`` [°], ``overshoot`` [-] (NaN where the loop is unstable), ``zeta`` (the
        second-order damping with that overshoot, :func:`overshoot_damping`; NaN without
        overshoot), rows I, columns P, and ``kp``, ``ki``.
    """
    import control
    from scipy.signal import lti, step

    p_num, p_den = _tf_polys(plant)
    kp_values, ki_values = np.asarray(kp_values, float), np.asarray(ki_values, float)
    shape = (len(ki_values), len(kp_values))
    pm, os_ = np.full(shape, np.nan), np.full(shape, np.nan)
    t = np.linspace(0.0, t_end, n)
    for a, ki in enumerate(ki_values):
        for b, kp in enumerate(kp_values):
            num, den = np.polymul([kp, ki], p_num), np.polymul([1.0, 0.0], p_den)
            cl = np.polyadd(den, num)
            if np.max(np.roots(cl).real) >= 0:
                continue
            pm[a, b] = float(control.stability_margins(control.tf(num, den))[1])
            _, y = step(lti(num, cl), T=t)
            os_[a, b] = max(float(np.max(y)) / (num[-1] / cl[-1]) - 1.0, 0.0)
    zeta = np.vectorize(overshoot_damping)(np.nan_to_num(os_, nan=-1.0))
    return {"pm": pm, "overshoot": os_, "zeta": zeta, "kp": kp_values, "ki": ki_values}
