"""The motor's heat: a two-node winding/housing network (notebook 17).

The datasheet gives two thermal resistances and two time constants.  The
usual reading (also Modelica's and ROS's motor heating models) is a ladder of
two capacities::

    P_w -> [C_w] --R_th1-- [C_h] --R_th2-- ambient
                             ^ P_h

with ``C_w = tau_w1 / R_th1`` (winding) and ``C_h = tau_w2 / R_th2``
(housing and stator).  State ``theta = [T_w - T_amb, T_h - T_amb]`` [K]::

    C_w theta_w' = P_w - (theta_w - theta_h) / R_th1
    C_h theta_h' = P_h + (theta_w - theta_h) / R_th1 - theta_h / R_th2

The copper loss is ``P_w = i^2 R(T_w)`` with
``R(T) = R_22 (1 + alpha_22 (T - T_22))``: the datasheet's resistance is at
22 degC, and copper's coefficient is converted to that reference,
``alpha_22 = alpha_20 / (1 + alpha_20 (22 - 20) K)`` (as Modelica's
``convertResistance``).  ``P_h`` is the motor's friction loss, which heats
the bearings and the stator, not the winding.

Because ``P_w`` is *linear* in ``theta_w``, the network stays linear for a
given current: with a piecewise-constant ``i^2`` every piece is
``theta' = A(i^2) theta + b(i^2, P_h)`` and is solved exactly with a matrix
exponential; the periodic steady state of a repeated profile is the fixed
point of an affine map, solved in one linear solve.  No iteration anywhere.

The datasheet's note "R_th2 reduced by 25 %" (the 4490 H's; 55 % for the
3564 K's recommended values) belongs to its rated values: the rated current is
the thermal limit with the housing partly heat-sunk, i.e. with ``0.75 R_th2``
for the 4490 H.  :func:`network` takes the reduction as an argument
(0 for a tool housing hanging in still air).  The housing's capacity is a
property of the body, not of its mounting: ``C_h`` uses the printed ``R_th2``.

All temperatures here are in kelvin; differences ``theta`` in K.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.linalg import expm
from scipy.optimize import brentq

__all__ = ["ThermalNetwork", "Pulse", "network", "matrices", "time_constants", "step_response",
           "propagate", "steady_state", "rated_friction_loss", "rated_point_premise", "printed_half_units", "rated_point", "pulse_from_runs", "periodic_steady_state",
           "history", "max_rate", "time_to_limit"]


@dataclass(frozen=True)
class ThermalNetwork:
    """Two-node network of one motor, in SI.

    Attributes
    ----------
    R1, R2 : float
        Winding-housing and housing-ambient thermal resistance [K/W]
        (``R2`` already reduced, if a reduction was asked for).
    C1, C2 : float
        Winding and housing thermal capacity [J/K].
    R0 : float
        Winding resistance at ``T0`` [ohm].
    T0 : float
        Reference temperature of ``R0`` [K] (the datasheet's 22 degC).
    alpha : float
        Copper's temperature coefficient at ``T0`` [1/K].
    T_amb, T_max : float
        Ambient and maximum permissible winding temperature [K].
    """

    R1: float
    R2: float
    C1: float
    C2: float
    R0: float
    T0: float
    alpha: float
    T_amb: float
    T_max: float

    def resistance(self, T_w):
        """Winding resistance [ohm] at the winding temperature ``T_w`` [K].

        Parameters
        ----------
        T_w : float or array_like
            Winding temperature [K].
        """
        return self.R0 * (1.0 + self.alpha * (np.asarray(T_w) - self.T0))

    def with_ambient(self, T_amb: float) -> "ThermalNetwork":
        """The same motor at another ambient temperature [K].

        Parameters
        ----------
        T_amb : float
            Ambient temperature [K].
        """
        return replace(self, T_amb=float(T_amb))


@dataclass(frozen=True)
class Pulse:
    """The loss of one tightening, lumped: ``duration`` [s], mean ``i_sq`` [A^2]
    over it, and mean housing loss ``p_housing`` [W]."""

    duration: float
    i_sq: float
    p_housing: float = 0.0

    @property
    def charge_sq(self) -> float:
        """``int i^2 dt`` over the pulse [A^2 s]."""
        return self.i_sq * self.duration


def network(params, r_th2_reduction: float = 0.0, T_amb: float | None = None) -> ThermalNetwork:
    """The two-node network of the loaded motor.

    Parameters
    ----------
    params : Parameters
        Uses ``params.motor`` (thermal rows, ``R``) and ``params.materials``.
    r_th2_reduction : float
        Fraction by which ``R_th2`` is reduced [-] (the datasheet's rated values:
        0.25).  0 leaves it as printed.
    T_amb : float, optional
        Ambient temperature [K] (default: the datasheet's).
    """
    m, mat = params.motor, params.materials
    if None in (m.R_th1, m.R_th2, m.tau_w1, m.tau_w2, m.T_w_max, m.T_amb):
        raise ValueError(f"network: the datasheet of winding {m.variant} gives no thermal rows"
                         " (thermal_resistance_..., thermal_time_constant_..., winding_temperature_max,"
                         " ambient_temperature): the heat model needs them")
    if not 0.0 <= r_th2_reduction < 1.0:
        raise ValueError(f"network: r_th2_reduction must lie in [0, 1), got {r_th2_reduction!r}")
    alpha = mat.alpha_cu / (1.0 + mat.alpha_cu * (m.T_amb - mat.T_ref_cu))
    return ThermalNetwork(R1=m.R_th1, R2=m.R_th2 * (1.0 - r_th2_reduction), C1=m.tau_w1 / m.R_th1,
                          C2=m.tau_w2 / m.R_th2, R0=m.R, T0=m.T_amb, alpha=alpha,
                          T_amb=m.T_amb if T_amb is None else float(T_amb), T_max=m.T_w_max)


def matrices(net: ThermalNetwork, i_sq: float = 0.0, p_housing: float = 0.0):
    """``A, b`` of ``theta' = A theta + b`` at a constant ``i^2`` [A^2] and housing loss [W].

    State order ``[theta_w, theta_h]`` [K] above ambient.

    Parameters
    ----------
    net : ThermalNetwork
        The motor's network (:func:`network`).
    i_sq : float, optional
        Square of the winding current [A^2] (default 0).
    p_housing : float, optional
        Housing (friction) loss [W], constant (default 0).
    """
    g1, g2 = 1.0 / net.R1, 1.0 / net.R2
    k = i_sq * net.R0 * net.alpha                 # dP_w/dtheta_w [W/K]
    p0 = i_sq * net.R0 * (1.0 + net.alpha * (net.T_amb - net.T0))   # P_w at theta_w = 0
    A = np.array([[(k - g1) / net.C1, g1 / net.C1],
                  [g1 / net.C2, -(g1 + g2) / net.C2]])
    b = np.array([p0 / net.C1, p_housing / net.C2])
    return A, b


def time_constants(net: ThermalNetwork) -> tuple[float, float]:
    """The network's two modal time constants [s], fast then slow (no current).

    Parameters
    ----------
    net : ThermalNetwork
        The motor's network (:func:`network`).
    """
    lam = np.linalg.eigvals(matrices(net)[0]).real
    return tuple(sorted(-1.0 / lam))


def step_response(net: ThermalNetwork, t, p_winding: float, p_housing: float = 0.0) -> np.ndarray:
    """Closed form of the temperature rise after a loss step at ``t = 0`` from ambient.

    Constant losses (``R`` held fixed: ``alpha`` is not applied), so the rise
    is a sum of two exponentials with the modal time constants::

        theta(t) = theta_ss - sum_k c_k v_k exp(-t / tau_k)

    Returns an array ``(2, len(t))``: winding and housing rise [K].

    Parameters
    ----------
    net : ThermalNetwork
        The motor's network (:func:`network`).
    t : float or array_like
        Times after the step [s].
    p_winding : float
        Winding (copper) loss [W], constant.
    p_housing : float, optional
        Housing (friction) loss [W], constant (default 0).
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    g1, g2 = 1.0 / net.R1, 1.0 / net.R2
    A = np.array([[-g1 / net.C1, g1 / net.C1], [g1 / net.C2, -(g1 + g2) / net.C2]])
    # steady state: all loss crosses R2; the winding is P_w R1 above the housing
    th_ss = np.array([(p_winding + p_housing) * net.R2 + p_winding * net.R1,
                      (p_winding + p_housing) * net.R2])
    # 2x2 eigen-decomposition in closed form
    tr, det = A[0, 0] + A[1, 1], A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
    disc = np.sqrt(tr * tr / 4.0 - det)
    lam = np.array([tr / 2.0 - disc, tr / 2.0 + disc])
    V = np.array([[A[0, 1], A[0, 1]], [lam[0] - A[0, 0], lam[1] - A[0, 0]]])
    c = np.linalg.solve(V, -th_ss)                # theta(0) = 0
    return th_ss[:, None] + V @ (c[:, None] * np.exp(np.outer(lam, t)))


def _affine(net: ThermalNetwork, duration: float, i_sq: float, p_housing: float):
    """``(Phi, g)`` with ``theta(duration) = Phi theta(0) + g``, exact."""
    A, b = matrices(net, i_sq, p_housing)
    M = np.zeros((3, 3))
    M[:2, :2], M[:2, 2] = A, b
    E = expm(M * duration)
    return E[:2, :2], E[:2, 2]


def propagate(net: ThermalNetwork, theta0, duration: float, i_sq: float = 0.0,
              p_housing: float = 0.0) -> np.ndarray:
    """The rise ``theta`` [K] after ``duration`` [s] at constant ``i^2`` and housing loss, exact.

    Parameters
    ----------
    net : ThermalNetwork
        The motor's network (:func:`network`).
    theta0 : array_like, shape (2,)
        Rise ``[theta_w, theta_h]`` above ambient at the start [K].
    duration : float
        Duration [s].
    i_sq : float, optional
        Square of the winding current [A^2] (default 0).
    p_housing : float, optional
        Housing (friction) loss [W], constant (default 0).

    Returns
    -------
    ndarray, shape (2,)
        ``[theta_w, theta_h]`` [K] above ambient.
    """
    Phi, g = _affine(net, duration, i_sq, p_housing)
    return Phi @ np.asarray(theta0, dtype=float) + g


def steady_state(net: ThermalNetwork, i_sq: float, p_housing: float = 0.0) -> np.ndarray:
    """Steady rise ``[theta_w, theta_h]`` [K] at a constant ``i^2`` and housing loss.

    With ``R(T)`` the balance is still linear:
    ``theta_w = (i^2 R_amb (R1 + R2) + P_h R2) / (1 - alpha i^2 R0 (R1 + R2))``.
    Returns ``inf`` when the denominator is not positive (thermal runaway:
    the copper loss grows faster with temperature than the network sheds it).

    Parameters
    ----------
    net : ThermalNetwork
        The motor's network (:func:`network`).
    i_sq : float
        Square of the winding current [A^2], constant.
    p_housing : float, optional
        Housing (friction) loss [W], constant (default 0).
    """
    A, b = matrices(net, i_sq, p_housing)
    if np.linalg.det(A) <= 0.0:                  # an eigenvalue at or right of zero
        return np.array([np.inf, np.inf])
    return np.linalg.solve(A, -b)


def rated_friction_loss(motor) -> float | None:
    """The motor's friction loss at its rated speed [W], ``(C_0 + C_v n_N) n_N``.

    ``None`` when the sheet prints no rated speed ``n_N`` (the loss is then
    unknown, not zero).

    Parameters
    ----------
    motor : MotorParams
        The motor in SI; uses ``C0`` [N m], ``Cv`` [N m s/rad] and ``n_N`` [rad/s].
    """
    if motor.n_N is None:
        return None
    return (motor.C0 + motor.Cv * motor.n_N) * motor.n_N


def rated_point_premise(params) -> str | None:
    """Why the rated-current check does not apply to this motor, or ``None`` when it does.

    The check needs the sheet's rated speed (the friction loss at the rated
    point heats the housing) besides the rated current and the thermal rows.

    Parameters
    ----------
    params : Parameters
        The workbook's parameters; uses ``motor.n_N``.
    """
    if params.motor.n_N is None:
        return ("not applicable to this motor: the sheet prints no rated speed, so the friction loss "
                "at its rated point is unknown (its continuous current is a recommended value)")
    return None


RATED_POINT_INPUTS = ("R", "R_th1", "R_th2", "I_N", "C0", "Cv", "n_N")


def printed_half_units(motor, attrs=RATED_POINT_INPUTS) -> dict:
    """Half a unit of the last printed digit of each datasheet row ``attrs`` [SI], by attribute.

    The loader reads the precision from the motor's file as text
    (``MotorParams.half_units``: ``0.22`` Ω gives 0.005 Ω, ``1175`` s gives
    0.5 s, ``2.4e-4`` gives 0.05e-4), so a trailing zero the sheet prints
    counts.  This is the tolerance a check against the sheet may take from
    its own digits.

    Parameters
    ----------
    motor : MotorParams
        The loaded winding (``params.motor``).
    attrs : sequence of str
        Attributes of ``MotorParams`` (default: the inputs of :func:`rated_point`).

    Returns
    -------
    dict
        ``{attr: half unit [SI unit of attr]}``.

    Raises
    ------
    KeyError
        A row the sheet does not print (or a motor not built by the loader), named.
    """
    missing = [a for a in attrs if a not in motor.half_units]
    if missing:
        raise KeyError(f"printed_half_units: {motor.name} has no printed precision for {', '.join(missing)}"
                       " (a row its sheet does not print, or a MotorParams not built by load_parameters)")
    return {attr: motor.half_units[attr] for attr in attrs}


def rated_point(params, net: ThermalNetwork | None = None, r_th2_reduction: float | None = None,
                with_friction: bool = True) -> dict:
    """The datasheet's rated operating point in steady state.

    Rated current ``I_N`` at rated speed ``n_N`` with the ambient of the
    sheet.  The copper loss heats the winding; the motor's no-load loss at the
    rated speed, ``(C_0 + C_v n_N) n_N`` (bearing friction and iron loss, the
    sheet's friction rows), heats the housing when ``with_friction``.
    ``r_th2_reduction`` [-] defaults to the sheet's own note on its rated
    values (``tasks.yaml`` heat ``rated_r_th2_reduction``).

    Returns ``T_w``, ``T_h`` [K], ``p_copper`` [W] (hot) and ``p_friction`` [W].
    Raises ``ValueError`` when the friction loss is asked for and the sheet
    prints no rated speed (:func:`rated_point_premise`).

    Parameters
    ----------
    params : Parameters
        The workbook's parameters; uses ``motor``, ``materials`` and ``tasks['heat']``.
    net : ThermalNetwork, optional
        The network (default ``None``: :func:`network` with ``r_th2_reduction``).
    r_th2_reduction : float, optional
        Fraction by which ``R_th2`` is reduced [-], in [0, 1) (default ``None``: the
        task's ``rated_r_th2_reduction``); not used when ``net`` is given.
    with_friction : bool, optional
        True (default): the friction loss at the rated speed heats the housing.
    """
    m = params.motor
    if r_th2_reduction is None:
        r_th2_reduction = params.tasks["heat"]["rated_r_th2_reduction"]
    net = network(params, r_th2_reduction) if net is None else net
    p_f = rated_friction_loss(m) if with_friction else 0.0
    if p_f is None:
        raise ValueError(f"rated_point: {rated_point_premise(params)}")
    th = steady_state(net, m.I_N ** 2, p_f)
    return {"T_w": net.T_amb + th[0], "T_h": net.T_amb + th[1],
            "p_copper": m.I_N ** 2 * float(net.resistance(net.T_amb + th[0])), "p_friction": p_f}


def pulse_from_runs(params, runs) -> Pulse:
    """Lump the losses of one tightening (its phases as simulation results).

    ``int i^2 dt`` and the motor's friction loss ``int (C_0 + C_v |w1|) |w1| dt`` are
    trapezoid integrals over each run's samples (use a fine grid); the pulse
    lasts the runs' total duration.  Replacing ``i^2(t)`` by its mean over
    the pulse changes the winding's rise within the pulse by a fraction of
    order ``duration / tau_w1`` of that rise; the tests bound it.  The housing
    loss is the one :func:`rated_point` puts at the rated speed, ``(C_0 + C_v n) n``
    with both friction rows (the sheet's no-load loss), so that the rated-point
    check and the duty cycle heat the housing alike.

    Every run must have ended normally (:func:`tasks.run_failure`; a
    tightening that missed its target still heats the motor): a failed run's
    losses are no pulse, and :class:`tasks.SearchError` names its status.

    Parameters
    ----------
    params : Parameters
        The workbook's parameters; uses ``motor.C0`` [N m] and ``motor.Cv`` [N m s/rad].
    runs : iterable of SimResult
        The phases of one tightening, each with ``current`` [A] and ``speed_motor`` [rad/s]
        over ``t`` [s].
    """
    from scipy.integrate import trapezoid

    from .tasks import SearchError, run_failure

    m = params.motor
    dur = q2 = e_f = 0.0
    for k, res in enumerate(runs):
        why = run_failure(res)
        if why:
            raise SearchError(f"pulse_from_runs: run {k + 1} of the tightening ended '{why}'; its heat is no result")
        dur += float(res.t[-1] - res.t[0])
        q2 += float(trapezoid(res["current"] ** 2, res.t))
        w = np.abs(res["speed_motor"])
        e_f += float(trapezoid((m.C0 + m.Cv * w) * w, res.t))
    if dur <= 0.0:
        raise ValueError("pulse_from_runs: the runs have no duration")
    return Pulse(duration=dur, i_sq=q2 / dur, p_housing=e_f / dur)


def _cycle_maps(net: ThermalNetwork, pulse: Pulse, period: float, p_idle: float = 0.0):
    if not period >= pulse.duration:
        raise ValueError(f"the cycle ({period:.4g} s) is shorter than one tightening ({pulse.duration:.4g} s)")
    on = _affine(net, pulse.duration, pulse.i_sq, pulse.p_housing)
    off = _affine(net, period - pulse.duration, 0.0, p_idle) if period > pulse.duration else (np.eye(2), np.zeros(2))
    return on, off


def periodic_steady_state(net: ThermalNetwork, pulse: Pulse, period: float) -> dict:
    """The periodic steady state of one tightening every ``period`` [s], exact.

    The cycle is the affine map ``theta -> Phi_off (Phi_on theta + g_on) + g_off``;
    its fixed point is ``(I - Phi_off Phi_on)^-1 (Phi_off g_on + g_off)``.
    The winding is hottest at the end of the pulse (it heats during the
    pulse and cools towards the housing after it).

    Returns ``T_start`` (2,), ``T_peak`` (2,) [K] and ``T_w_peak`` [K]; all
    ``inf`` if the cycle runs away.

    Parameters
    ----------
    net : ThermalNetwork
        The motor's network (:func:`network`).
    pulse : Pulse
        The lumped loss of one tightening (:func:`pulse_from_runs`).
    period : float
        Time from the start of one tightening to the next [s], at least ``pulse.duration``.
    """
    (P_on, g_on), (P_off, g_off) = _cycle_maps(net, pulse, period)
    F = P_off @ P_on
    if np.max(np.abs(np.linalg.eigvals(F))) >= 1.0:
        inf = np.array([np.inf, np.inf])
        return {"T_start": inf, "T_peak": inf, "T_w_peak": np.inf}
    th0 = np.linalg.solve(np.eye(2) - F, P_off @ g_on + g_off)
    th1 = P_on @ th0 + g_on
    return {"T_start": net.T_amb + th0, "T_peak": net.T_amb + th1, "T_w_peak": float(net.T_amb + th1[0])}


def history(net: ThermalNetwork, pulse: Pulse, period: float, t_end: float, theta0=(0.0, 0.0),
            n_off: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Temperatures over ``t_end`` [s] of a tightening every ``period`` [s], from ``theta0``.

    Exact at every returned instant: the start and end of each pulse and
    ``n_off`` instants inside each pause.  Returns ``(t, T)`` with ``T`` of
    shape ``(2, len(t))`` [K].

    Parameters
    ----------
    net : ThermalNetwork
        The motor's network (:func:`network`).
    pulse : Pulse
        The lumped loss of one tightening (:func:`pulse_from_runs`).
    period : float
        Time from the start of one tightening to the next [s], at least ``pulse.duration``.
    t_end : float
        End of the history [s]; only whole periods are taken.
    theta0 : array_like, shape (2,), optional
        Initial rise above ambient [K] (default: at ambient).
    n_off : int, optional
        Instants returned inside each pause (default 3).
    """
    (P_on, g_on), _ = _cycle_maps(net, pulse, period)
    pause = period - pulse.duration
    steps = [_affine(net, pause / (n_off + 1), 0.0, 0.0)] if pause > 0 else []
    th = np.asarray(theta0, dtype=float)
    ts, ths = [0.0], [th]
    t = 0.0
    while t + period <= t_end * (1 + 1e-12):
        th = P_on @ th + g_on
        ts.append(t + pulse.duration)
        ths.append(th)
        for k in range(n_off + 1) if pause > 0 else ():
            th = steps[0][0] @ th + steps[0][1]
            ts.append(t + pulse.duration + (k + 1) * pause / (n_off + 1))
            ths.append(th)
        t += period
    return np.array(ts), net.T_amb + np.array(ths).T


def max_rate(net: ThermalNetwork, pulse: Pulse, T_limit: float | None = None) -> float:
    """Highest tightening rate [1/s] whose periodic peak keeps the winding at ``T_limit`` [K].

    ``inf`` marks no thermal limit: even back-to-back tightenings (the period
    equal to one tightening) stay below it; 0 means a single tightening from
    ambient already exceeds it.  The peak falls as the period grows, so the
    period is found by bracketing root-finding on ``log(period)``.  The
    pulse must be finite, with a positive duration
    (:func:`pulse_from_runs` gives none from a failed run).

    Parameters
    ----------
    net : ThermalNetwork
        The motor's network (:func:`network`).
    pulse : Pulse
        The lumped loss of one tightening (:func:`pulse_from_runs`).
    T_limit : float, optional
        Winding temperature limit [K] (default ``None``: ``net.T_max``).

    Raises
    ------
    ValueError
        The pulse is not finite, or its duration is not positive.
    """
    T_limit = net.T_max if T_limit is None else T_limit
    if not (pulse.duration > 0 and all(math.isfinite(v) and v >= 0 for v in
                                       (pulse.duration, pulse.i_sq, pulse.p_housing))):
        raise ValueError(f"max_rate: the pulse must be finite with a positive duration, got {pulse}")

    def excess(log_period):
        period = max(float(np.exp(log_period)), pulse.duration)     # exp(log(x)) may round below x
        return periodic_steady_state(net, pulse, period)["T_w_peak"] - T_limit

    lo = np.log(pulse.duration)
    if excess(lo) <= 0.0:
        return np.inf
    single = net.T_amb + propagate(net, (0.0, 0.0), pulse.duration, pulse.i_sq, pulse.p_housing)[0]
    if single >= T_limit:
        return 0.0
    hi = lo + 1.0
    while excess(hi) > 0.0:
        hi += 1.0
    period = max(float(np.exp(brentq(excess, lo, hi, xtol=1e-12, rtol=1e-12))), pulse.duration)
    return 1.0 / period


def time_to_limit(net: ThermalNetwork, i_sq: float, p_housing: float = 0.0,
                  T_limit: float | None = None, theta0=(0.0, 0.0)) -> float:
    """Time [s] a constant current takes to bring the winding to ``T_limit`` [K] (inf: never).

    Parameters
    ----------
    net : ThermalNetwork
        The motor's network (:func:`network`).
    i_sq : float
        Square of the winding current [A^2], constant.
    p_housing : float, optional
        Housing (friction) loss [W], constant (default 0).
    T_limit : float, optional
        Winding temperature limit [K] (default ``None``: ``net.T_max``).
    theta0 : array_like, shape (2,), optional
        Initial rise ``[theta_w, theta_h]`` above ambient [K] (default: at ambient).
    """
    T_limit = net.T_max if T_limit is None else T_limit
    th0 = np.asarray(theta0, dtype=float)

    def f(t):
        return net.T_amb + propagate(net, th0, t, i_sq, p_housing)[0] - T_limit

    if f(0.0) >= 0.0:               # already at the limit, even if the steady state lies below it
        return 0.0
    if net.T_amb + steady_state(net, i_sq, p_housing)[0] <= T_limit:
        return np.inf
    hi = 1.0
    while f(hi) < 0.0:
        hi *= 2.0
    return float(brentq(f, 0.0, hi, xtol=1e-12, rtol=1e-12))
