"""Exact solution of piecewise-linear systems ``z' = M z``, and what can be read off it exactly.

Between the switching events of a saturated PI loop (see :mod:`simulation`)
the closed loop is linear: with the augmented state ``z = [x, x_i, t, 1]``
each piece is ``z' = M z`` with the solution ``z(t) = expm(M (t - t_k)) z_k``.
This module holds the machinery that works on one such piece:

- :func:`piece` samples a piece exactly on a uniform grid (repeated squaring
  of ``expm(M h)``);
- :func:`locate` finds where a linear event function ``row @ z`` first gets
  beyond zero, also when it dips beyond and back within one grid step;
- :func:`extrema` and :func:`crossings` find the extrema of a linear signal
  ``row @ z`` and the instants where it crosses a level *from the closed
  form*, not from the samples: the roots of its derivative ``row @ M @ z``,
  found by a safeguarded Newton iteration on ``expm``.

Nothing here reads the clock: every result is a function of its inputs.
"""
from __future__ import annotations

import math

import numpy as np

from .flow import Flow, expm

__all__ = ["powers", "piece", "first_beyond", "rtsafe", "locate", "refine", "refine_one_steps", "extrema", "crossings",
           "fine_step", "eigenvalues"]

_FAST_STEPS = 2        # grid steps after a switch that are always looked into
_SUB = 16              # sub-steps per looked-into step
_POLISH = 3            # extremum candidates of each kind solved exactly, best estimates first
_LOG_LEVELS = 30       # log-spaced points after a switch: down to 2**-30 of the first step
_ANCHOR = 10           # log-spaced levels between two propagators from expm (2**10 round-offs at most)
_NOISE = 1e-9          # of the largest |derivative| on a piece: below it, a sign change is round-off
_ROUNDOFF = 1e-14      # of a piece's largest |value|: a root finder stops there
_ULPS = 64             # round-offs of the magnitudes a linear function is summed from: below, it is noise
_EPS = float(np.finfo(float).eps)


_PROPAGATORS: dict = {}
_PROPAGATORS_MAX = 256
# the refinements' stacked propagators (log-spaced points, sub-steps, one-step pieces), kept apart so
# that the many first steps after switches cannot push the grid steps' propagators out
_REFINEMENTS: dict = {}
_REFINEMENTS_MAX = 512


def propagator(M, tau: float):
    """``expm(M tau)``, remembered for the matrices and steps that recur (a grid
    step and its fixed sub-steps, per mode).  The entry keeps ``M`` itself, so
    a new matrix that happens to reuse an old one's ``id`` is never confused.

    Parameters
    ----------
    M : (N, N) ndarray
        The piece's matrix, ``z' = M z`` [1/s].
    tau : float
        The step [s].
    """
    key = (id(M), float(tau))
    hit = _PROPAGATORS.get(key)
    if hit is not None and hit[0] is M:
        return hit[1]
    P = expm(M * tau)
    _remember(key, M, P)
    return P


def powers(Phi, z0, K):
    """Columns ``Phi^k z0`` for k = 0..K, by repeated squaring.

    Parameters
    ----------
    Phi : (N, N) ndarray
        The one-step propagator (:func:`propagator`).
    z0 : (N,) ndarray
        The first column.
    K : int
        The highest power.
    """
    squares = _squares(Phi)
    W = 1                       # the columns doubled into one buffer, not concatenated anew each time
    while W < K + 1:
        W *= 2
    Z = np.empty((z0.shape[0], W))
    Z[:, 0] = z0
    n, j = 1, 0
    with np.errstate(over="ignore", invalid="ignore"):
        while n < K + 1:
            if j == len(squares):
                squares.append(squares[-1] @ squares[-1])
            np.matmul(squares[j], Z[:, :n], out=Z[:, n:2 * n])
            n *= 2
            j += 1
    return Z[:, : K + 1]


_SQUARES: dict = {}


def _squares(Phi) -> list:
    """``[Phi, Phi^2, Phi^4, ...]`` as far as :func:`powers` has needed them, kept per propagator
    (each square the same product it was when computed first: the powers do not change)."""
    hit = _SQUARES.get(id(Phi))
    if hit is not None and hit[0] is Phi:
        return hit[1]
    if len(_SQUARES) >= 512:
        _SQUARES.clear()
    out = [Phi]
    _SQUARES[id(Phi)] = (Phi, out)
    return out


def first_beyond(times, Z, events, floors=None):
    """Where each event function first lies beyond its surface on the samples.

    ``events`` are tuples whose 2nd and 3rd items are ``row`` and
    ``direction``.  Returns ``(first, t_first)``: for each event the index of
    its first sample beyond (``Z.shape[1]`` if none), and the earliest such
    instant (``inf`` if none).  No event can come after ``t_first``, so the
    events are searched in the order of ``first``.

    Parameters
    ----------
    times : (K,) ndarray
        The sample instants [s].
    Z : (N, K) ndarray
        The samples, one column an instant.
    events : sequence of tuple
        The events (``(name, row, direction, ...)``, as :class:`hybrid.Event`).
    floors : sequence of float or of (K,) ndarray, optional
        Each event function's round-off level [its unit], as :func:`locate` takes it (one value, or
        one per sample): a sample up to it is not beyond (default: 0 for all).  Without it, a sample of a function that starts
        on its surface would end the search of the others at its round-off.
    """
    first = []
    for i, ev in enumerate(events):
        beyond = (ev[2] * (ev[1] @ Z))[1:] > (0.0 if floors is None else np.asarray(floors[i])[..., 1:] if
                                               np.ndim(floors[i]) else floors[i])
        first.append(int(np.argmax(beyond)) + 1 if beyond.any() else Z.shape[1])
    k_first = min(first, default=Z.shape[1])
    return first, (times[k_first] if k_first < Z.shape[1] else np.inf)


def log_levels(M, dt: float) -> int:
    """Log-spaced levels that reach from ``dt`` to 1/64 of the fastest time constant of ``M``.

    The fastest time constant is ``1 / max |lambda|`` over the eigenvalues of the state block
    ``M[:-2, :-2]`` (the clock coordinates ``t, 1`` add none): every signal of the piece is a sum
    of ``exp(lambda t)`` times polynomials.  (A norm of ``M`` overstates it by the spread of the
    states' units: ``||M||_inf`` is 6e8 1/s for a tightening's mode whose fastest eigenvalue is
    6e5 1/s, which cost ten levels of needless points.)

    Parameters
    ----------
    M : (N, N) ndarray
        The piece's matrix, ``z' = M z`` [1/s], augmented with ``t, 1``.
    dt : float
        The first step [s].
    """
    lam = eigenvalues(M[:-2, :-2]) if M.shape[0] > 2 else np.zeros(1)
    scale = float(np.abs(lam).max(initial=0.0)) * dt
    return int(min(_LOG_LEVELS, max(4, np.ceil(np.log2(max(scale, 1.0))) + 6)))


def log_points(M, z0, dt, levels: int = _LOG_LEVELS, anchor: int = _ANCHOR):
    """``(taus, Z)`` at ``dt * 2**-j`` for j = levels .. 0 after a switch.

    A switch excites modes on every time scale, from the stiff microseconds to
    the grid step; these points resolve a transient near the start of a piece
    whatever the output grid is.  Each squaring doubles the relative error of
    a propagator, so the points come from ``expm`` anew every ``_ANCHOR``
    levels and by squaring in between: the error stays below ``2**anchor``
    round-offs (30 squarings from the smallest step would reach 1e-7).  The
    event search's scan takes ``anchor=20`` (detection only: the state at an
    event is computed again from an exact sample).

    Parameters
    ----------
    M : (N, N) ndarray
        The piece's matrix, ``z' = M z`` [1/s].
    z0 : (N,) ndarray
        The state at the switch.
    dt : float
        The first grid step after it [s].
    levels : int, optional
        Number of halvings of ``dt`` (default 30).
    anchor : int, optional
        Levels between two propagators computed by ``expm`` (default 10).
    """
    taus, P = _log_propagators(M, float(dt), int(levels), int(anchor))
    with np.errstate(over="ignore", invalid="ignore"):
        return taus, (P @ z0).T


def _log_propagators(M, dt: float, levels: int, anchor: int):
    """``(taus, P)`` of :func:`log_points`: the propagators ``P[i] = expm(M taus[i])``, stacked,
    remembered per matrix and first step (a sampled run meets the same pair at every sample)."""
    key = ("log", id(M), dt, levels, anchor)
    hit = _REFINEMENTS.get(key)
    if hit is not None and hit[0] is M:
        return hit[1]
    taus = dt * 2.0 ** (np.arange(-levels, 1))
    P = np.empty((levels + 1,) + M.shape)
    with np.errstate(over="ignore", invalid="ignore"):
        for i in range(levels + 1):
            if i % anchor == 0:
                P[i] = expm(M * taus[i])
            else:
                np.matmul(P[i - 1], P[i - 1], out=P[i])
    _remember(key, M, (taus, P), _REFINEMENTS)
    return taus, P


def _remember(key, M, value, store=None) -> None:
    store, cap = (_PROPAGATORS, _PROPAGATORS_MAX) if store is None else (store, _REFINEMENTS_MAX)
    if len(store) >= cap:
        store.clear()
    store[key] = (M, value)


def piece(M, z0, t0, t1, h):
    """Exact solution of ``z' = M z`` from ``(t0, z0)`` to ``t1`` at the global grid
    ``k h`` (plus ``t0`` and ``t1`` themselves).  Returns ``(times, Z)``.

    Parameters
    ----------
    M : (N, N) ndarray
        The piece's matrix, ``z' = M z`` [1/s].
    z0 : (N,) ndarray
        The state at ``t0``.
    t0 : float
        Start of the piece [s].
    t1 : float
        End of the piece [s].
    h : float
        The global grid step [s].

    Returns
    -------
    tuple
        ``(times, Z)``: the instants [s] and the states, one column an instant.
    """
    k0 = math.floor(t0 / h * (1 + 1e-12)) + 1
    k1 = math.ceil(t1 / h * (1 - 1e-12)) - 1
    inner = h * np.arange(k0, k1 + 1) if k1 >= k0 else np.empty(0)
    times = np.concatenate([[t0], inner, [t1]])
    if inner.size == 0:
        return times, np.column_stack([z0, expm(M * (t1 - t0)) @ z0])
    z_first = expm(M * (inner[0] - t0)) @ z0
    Z_in = powers(propagator(M, h), z_first, inner.size - 1)
    z_last = expm(M * (t1 - inner[-1])) @ Z_in[:, -1]
    return times, np.column_stack([z0, Z_in, z_last])


def rtsafe(f, a, b, fa=None, fb=None, tol=1e-12, maxiter=60, x0=None, ftol=0.0):
    """Root of ``f`` in ``[a, b]`` (``f(a) <= 0 < f(b)`` after orientation).

    ``f(s)`` returns ``(value, slope)`` or ``(value, slope, noise)``.  Newton steps, kept inside
    the bracket, with bisection as the fallback: each ``f`` costs one ``expm``,
    and Newton needs far fewer of them than Brent's method.  ``noise`` is the
    round-off level of ``value`` at ``s`` (:func:`_noise`): where ``|value|`` is
    below it, the point is a root to the precision ``f`` has, and further steps
    would only follow the round-off (a settled signal's derivative, summed from
    terms 1e9 times larger than itself, took the iteration limit every time).

    Parameters
    ----------
    f : callable
        ``f(s) -> (value, slope)`` or ``(value, slope, noise)``.
    a : float
        One end of the bracket.
    b : float
        The other end.
    fa : float, optional
        ``f(a)``'s value, if known (default ``None``: evaluated).
    fb : float, optional
        ``f(b)``'s value, if known (default ``None``: evaluated).
    tol : float, optional
        Tolerance as a share of the bracket's width [-] (default 1e-12).
    maxiter : int, optional
        Most iterations (default 60).
    x0 : float, optional
        The first estimate (default ``None``: regula falsi).
    ftol : float, optional
        Stop when ``|f| <= ftol`` [the unit of ``f``] (default 0).

    Raises
    ------
    ValueError
        ``f(a)`` and ``f(b)`` have the same sign.
    """
    if fa is None:
        fa = f(a)[0]
    if fb is None:
        fb = f(b)[0]
    if fa == 0.0:
        return a
    if fb == 0.0:
        return b
    if fa * fb > 0:
        raise ValueError("no sign change")
    if fa > 0:                                   # orient so that f(lo) < 0 < f(hi)
        lo, hi = b, a
    else:
        lo, hi = a, b
    x = a - fa * (b - a) / (fb - fa) if x0 is None else x0    # regula falsi start, or the caller's
    if not (min(a, b) < x < max(a, b)):
        x = 0.5 * (a + b)
    tol = tol * abs(b - a) + 1e-18
    for _ in range(maxiter):
        out = f(x)
        fx, dfx = out[0], out[1]
        if abs(fx) <= (ftol if len(out) < 3 else max(ftol, out[2])):   # at f's round-off: more steps only jitter
            return x
        if fx < 0:
            lo = x
        else:
            hi = x
        step_ok = dfx != 0.0
        x_new = x - fx / dfx if step_ok else 0.5 * (lo + hi)
        if not (min(lo, hi) < x_new < max(lo, hi)):
            x_new = 0.5 * (lo + hi)
        if abs(x_new - x) <= tol or abs(hi - lo) <= tol:
            return x_new
        x = x_new
    return x


def _noise(row_abs, z) -> float:
    """Round-off level of ``row @ z`` [its unit]: ``_ULPS`` round-offs of the magnitudes it is summed
    from, ``|row| @ |z|`` (``row_abs`` is ``|row|``)."""
    return _ULPS * _EPS * float(row_abs @ np.abs(z))


def _crossing(M, row, sg, za, a, b, levels=2, n_sub=16, gb=None, floor=0.0, flow=None, zb=None):
    """Time in ``(a, b]`` where ``sg * row @ z`` first gets beyond 0, starting
    from ``z(a) = za`` (inside).  Two rounds of 16 exact sub-steps shrink the
    bracket 256 times for two ``expm``; safeguarded Newton finishes, on a
    :class:`~.flow.Flow` (``flow``, if the caller has one for this step, keeps
    the points for the caller).  ``zb``: the state at ``b``, if known."""
    Mr = row @ M
    ra = np.abs(row)
    for _ in range(levels):
        sub = (b - a) / n_sub
        Zs = powers(propagator(M, sub), za, n_sub)
        Gs = sg * (row @ Zs)
        hit = np.flatnonzero(Gs[1:] > floor)
        if not hit.size:               # only the end point is beyond (round-off)
            return b
        i = int(hit[0]) + 1
        a, b, za, zb, gb = a + (i - 1) * sub, a + i * sub, Zs[:, i - 1], Zs[:, i], Gs[i]
    # Newton inside the last bracket starts from the cubic Hermite root of its exact ends and slopes
    # (the rounds' resolution decides which crossing is the first; the start only saves steps)
    ga, da, db = sg * float(row @ za), sg * float(Mr @ za), sg * float(Mr @ zb)
    start = a + _hermite_root(ga, float(gb), da, db, b - a) if ga < 0.0 < gb else None
    fl = Flow(M, a, za) if flow is None else flow.add(a, za)
    if zb is not None:
        fl.add(b, zb)

    def g(s):
        z = fl(s)
        return sg * float(row @ z), sg * float(Mr @ z), _noise(ra, z)

    try:
        return rtsafe(g, a, b, ga, gb, x0=start)
    except ValueError:          # round-off at a grazing crossing: take the sample
        return b


def locate(M, times, Z, row, direction, on_surface, concave_filter=False, t_limit=np.inf, early=None,
           floor=0.0, flows=None):
    """First time the event function ``g = row @ z`` gets beyond its surface.

    Beyond means ``g > 0`` for direction +1 and ``g < 0`` for -1.  Besides
    the samples, the slope ``g' = row @ M @ z`` is checked, so that a dip
    beyond the surface and back within one step is not missed.
    ``on_surface``: the piece starts on this very surface, and the caller
    has found from the dynamics that it moves inward (:func:`hybrid.side`);
    ``floor``: values up to it (one, or one per sample) are the round-off of a
    function that starts on its surface, not beyond.  Returns ``(k, tau)``: the event lies ``tau``
    after ``times[k-1]``; or None.  ``flows``: a dict that receives the
    :class:`~.flow.Flow` of each step looked into, by ``k`` (its points
    include the event's, so the caller gets the state there for free).

    Parameters
    ----------
    M : (N, N) ndarray
        The piece's matrix, ``z' = M z`` [1/s].
    times : ndarray
        The step's (or piece's) sample instants [s], rising.
    Z : ndarray
        The samples, ``Z[:, k] = z(times[k])``.
    row : (N,) ndarray
        The event function's row, ``g = row @ z``.
    direction : {+1, -1}
        Which side of the surface is beyond.
    on_surface : bool
        The piece starts on this surface, moving inward.
    concave_filter : bool, optional
        True: the tangent (concave-arc) filter applies to the first two steps too; False (default):
        a turn of ``g`` in those steps is always looked into.
    t_limit : float, optional
        An earlier event is known at this time [s]: stop looking after it (default inf).
    early : tuple, optional
        ``(taus, Zl)`` of :func:`log_points` at the start, if the caller has them.
    floor : float or (K,) ndarray, optional
        Round-off level of ``g`` [its unit], one or one per sample (default 0).
    flows : dict, optional
        Receives the :class:`~.flow.Flow` of each step looked into.
    """
    sg = float(direction)
    Mr = row @ M
    Mr2 = Mr @ M
    ra, Mra = np.abs(row), np.abs(Mr)
    G = sg * (row @ Z)          # > 0 means beyond
    F = np.asarray(floor, dtype=float)                               # each sample's round-off level
    if F.shape != G.shape:
        F = np.full(G.shape, float(F))
    if F.any():
        G = np.where(G <= F, np.minimum(G, 0.0), G)
    floor = float(F[: 2].max())                                      # the first step's, for its inside
    D = sg * (Mr @ Z)           # > 0 means moving toward beyond
    if not on_surface and G[0] > 0:
        return 1, 0.0
    if not on_surface and len(times) > 1 and times[1] > times[0]:
        # an excursion beyond the surface right after the switch, shorter than the first step
        dt0 = float(times[1] - times[0])
        taus, Zl = early if early is not None else log_points(M, Z[:, 0], dt0)
        Gl = sg * (row @ Zl)
        hit = np.flatnonzero(Gl > floor)
        if hit.size and hit[0] < len(taus) - 1:
            i = int(hit[0])
            a = float(taus[i - 1]) if i > 0 else 0.0
            za = Zl[:, i - 1] if i > 0 else Z[:, 0]
            fl = Flow(M, 0.0, Z[:, 0])
            if flows is not None:
                flows[1] = fl
            return 1, _crossing(M, row, sg, za, a, float(taus[i]), gb=float(Gl[i]), floor=floor, flow=fl)
    toward = D > 0
    dts = np.diff(times)
    turn = toward[:-1] & ~toward[1:]
    # An extremum inside a step can only cross the surface if the tangents at
    # both ends allow it (a concave arc lies below them).  Right after a
    # switch (the first two steps of a piece) the fast modes are excited and
    # the arc need not be concave, so those steps are always looked into.
    reach = np.minimum(G[:-1] + D[:-1] * dts, G[1:] - D[1:] * dts)
    smooth = np.arange(turn.size) >= (0 if concave_filter else 2)
    turn &= ~smooth | (reach > 0)
    beyond = G[1:] > 0
    for j in np.flatnonzero(beyond | turn):
        k = int(j) + 1
        if times[k - 1] > t_limit:        # an earlier event is already known
            return None
        floor = float(max(F[k - 1], F[k]))   # the round-off level inside this step
        zp, dt = Z[:, k - 1], times[k] - times[k - 1]
        fl = Flow(M, 0.0, zp).add(dt, Z[:, k])
        if flows is not None:
            flows[k] = fl

        def g(s):
            z = fl(s)
            return sg * float(row @ z), sg * float(Mr @ z), _noise(ra, z)

        def dg(s):
            z = fl(s)
            return sg * float(Mr @ z), sg * float(Mr2 @ z), _noise(Mra, z)

        if beyond[j]:
            a, ga = 0.0, G[k - 1]
            if k == 1 and on_surface:      # first inward, then out through the surface
                try:
                    d0, d1 = float(D[0]), float(D[k])
                    s0, s1 = sg * float(Mr2 @ Z[:, 0]), sg * float(Mr2 @ Z[:, k])
                    a = rtsafe(dg, 0.0, dt, d0, d1, x0=_hermite_root(d0, d1, s0, s1, dt) if d0 < 0 < d1 else None)
                    ga = g(a)[0]
                except ValueError:
                    a, ga = 0.0, G[0]
                if ga > floor:
                    return k, a
            return k, _crossing(M, row, sg, fl(a), a, dt, floor=floor, flow=fl, zb=Z[:, k])
        # A possible dip and return inside this step: look closer, at 8 sub-steps.
        sub = dt / 8.0
        Zs = powers(propagator(M, sub), zp, 8)
        Gs, Ds = sg * (row @ Zs), sg * (Mr @ Zs)
        if on_surface and k == 1:
            Gs[0] = min(Gs[0], 0.0)
        hit = np.flatnonzero(Gs[1:] > floor)
        if hit.size:
            i = int(hit[0]) + 1
            if Gs[i - 1] > floor:
                return k, 0.0
            base = (i - 1) * sub
            gi = lambda s, base=base: g(base + s)
            g0, g1, d0, d1 = float(Gs[i - 1]), float(Gs[i]), float(Ds[i - 1]), float(Ds[i])
            try:
                return k, base + rtsafe(gi, 0.0, sub, g0, g1, x0=_hermite_root(g0, g1, d0, d1, sub)
                                        if g0 < 0 < g1 else None)
            except ValueError:
                return k, base + sub
        reach = np.minimum(Gs[:-1] + Ds[:-1] * sub, Gs[1:] - Ds[1:] * sub)
        cand = np.flatnonzero((Ds[:-1] > 0) & (Ds[1:] <= 0) & (reach > 0))
        for i in cand:
            base = float(i) * sub
            dgi = lambda s, base=base: dg(base + s)
            try:
                s_ext = base + rtsafe(dgi, 0.0, sub, Ds[i], Ds[i + 1])
            except ValueError:
                continue
            g_ext = g(s_ext)[0]
            if g_ext <= floor:
                continue
            if k == 1 and on_surface and i == 0:
                return k, 0.0
            gi = lambda s, base=base: g(base + s)
            try:
                return k, base + rtsafe(gi, 0.0, s_ext - base, Gs[i], g_ext)
            except ValueError:
                return k, s_ext
    return None




# -- exact extrema and level crossings of a linear signal on one piece ---------
_EIGENVALUES: dict = {}


def eigenvalues(A) -> np.ndarray:
    """``np.linalg.eigvals(A)``, remembered by the matrix's contents: a run asks for the spectrum of
    one mode's dynamics several times (its fine step, its slowest time constant, the loop's
    stability), from matrices that are built anew but equal.  Keyed by the bytes themselves, so
    the answer is that of the matrix asked about, whatever came before.

    Parameters
    ----------
    A : (n, n) ndarray
        The matrix.

    Returns
    -------
    ndarray
        Its eigenvalues (read-only: the array is shared).
    """
    A = np.ascontiguousarray(A, dtype=float)
    key = (A.shape, A.tobytes())
    hit = _EIGENVALUES.get(key)
    if hit is None:
        if len(_EIGENVALUES) >= 512:
            _EIGENVALUES.clear()
        hit = np.linalg.eigvals(A)
        hit.setflags(write=False)
        _EIGENVALUES[key] = hit
    return hit


def fine_step(M, stiff: float = 1e5) -> float:
    """Largest sub-step [s] at which a signal of ``z' = M z`` has at most one
    extremum per step: an eighth of the period of the fastest non-stiff
    oscillation (``|lambda| < stiff``).  A sum of *real* exponentials has
    fewer extrema than terms, and its fast terms decay within the first
    sub-steps after a switch, which are always refined.

    Parameters
    ----------
    M : (N, N) ndarray
        The piece's matrix, ``z' = M z`` [1/s].
    stiff : float, optional
        Eigenvalues of at least this magnitude [1/s] count as stiff and are left out (default 1e5).
    """
    ev = eigenvalues(M)
    ev = ev[(np.abs(ev) < stiff) & (np.abs(ev.imag) > 1e-9 * np.maximum(1.0, np.abs(ev)))]
    return (math.pi / 4.0) / float(np.abs(ev.imag).max()) if ev.size else math.inf


def refine(M, times, Z, h_max, switch: bool = True):
    """The piece's samples plus sub-samples: the first steps after the piece's
    start at ``_SUB`` sub-steps each (fast modes are excited by the switch), the
    others at no more than ``h_max``.  Exact, by powers of ``expm``; the steps
    of equal length share one set of powers, applied to all of them at once.
    ``switch=False``: the samples start inside a piece, far from its switch (its fast modes
    have died out), and every step takes ``h_max``.

    Parameters
    ----------
    M : (N, N) ndarray
        The piece's matrix, ``z' = M z`` [1/s].
    times : ndarray
        The piece's samples, ``times`` [s] rising and ``Z[:, k] = z(times[k])``, exact.
    Z : ndarray
        The samples, one column per instant.
    h_max : float
        Largest sub-step [s] (:func:`fine_step`).
    switch : bool, optional
        The first sample is the piece's start, right after a switch (default True).

    Returns
    -------
    tuple
        ``(tf, Zf)``: the instants [s], sorted, and the states.
    """
    times = np.asarray(times, float)
    dts = np.diff(times)
    K = dts.size
    if K == 0:
        return times, Z
    if K == 1 and dts[0] > 0 and switch:      # one step (a sampled controller's period): one product
        offsets, order, Q = _one_step_refinement(M, float(dts[0]))
        inner = np.matmul(Q, Z[:, 0]).T
        t_all = np.concatenate([times, times[0] + offsets])
        with np.errstate(over="ignore", invalid="ignore"):
            Z_all = np.concatenate([Z, inner], axis=1)
        return t_all[order], Z_all[:, order]
    with np.errstate(divide="ignore", invalid="ignore"):
        m = np.where(np.arange(K) < (_FAST_STEPS if switch else 0), _SUB,
                     np.maximum(1, np.ceil(dts / h_max - 1e-9) if math.isfinite(h_max) else 1)).astype(int)
    N = Z.shape[0]
    taus = np.empty(0)
    if dts[0] > 0 and switch:
        taus, Zl = log_points(M, Z[:, 0], float(dts[0]), levels=log_levels(M, float(dts[0])))
        taus, Zl = taus[:-1], Zl[:, :-1]
    # The output in time order, laid out directly: each sample, then its step's sub-samples; the
    # first step holds the log-spaced points too (before its sub-samples, which some coincide with).
    inner = m - 1
    L = taus.size
    start = np.empty(K + 1, dtype=int)
    start[0] = 0
    np.cumsum(inner + 1, out=start[1:])
    start[1:] += L
    off = start[:-1] + 1
    off[0] += L
    tf = np.empty(int(start[-1]) + 1)
    Zf = np.empty((N, tf.size))
    tf[start], Zf[:, start] = times, Z
    if L:
        tf[1:L + 1], Zf[:, 1:L + 1] = times[0] + taus, Zl
    keys = np.round(dts / max(float(np.max(dts)), 1e-300), 9)
    todo = np.flatnonzero(m > 1)
    kt, mt = keys[todo], m[todo]
    o = np.lexsort((mt, kt))                              # the (step, sub-steps) classes, sorted
    kt, mt = kt[o], mt[o]
    first = np.ones(kt.size, bool)
    first[1:] = (kt[1:] != kt[:-1]) | (mt[1:] != mt[:-1])
    for key, mm in zip(kt[first].tolist(), mt[first].tolist()):
        idx = todo[(keys[todo] == key) & (m[todo] == mm)]
        sub = float(dts[idx[0]]) / mm
        P = _sub_powers(M, sub, mm)                        # (mm-1, N, N)
        Zs = (P.reshape(-1, N) @ Z[:, idx]).reshape(-1, N, idx.size)    # (mm-1, N, len(idx)): one product
        j = np.arange(1, mm)
        ts = times[idx][:, None] + sub * j[None, :]        # (len(idx), mm-1)
        a, n = int(off[idx[0]]), idx.size
        if int(idx[-1]) - int(idx[0]) == n - 1:            # consecutive steps: a strided block
            tf[a:a + n * mm].reshape(n, mm)[:, :mm - 1] = ts
            Zf[:, a:a + n * mm].reshape(N, n, mm)[:, :, :mm - 1] = Zs.transpose(1, 2, 0)
        else:
            pos = (off[idx][:, None] + (j[None, :] - 1)).ravel()
            tf[pos] = ts.ravel()
            Zf[:, pos] = Zs.transpose(1, 2, 0).reshape(N, -1)
    if L:                                                 # the first step's points in time order
        n0 = int(start[1])
        o0 = np.argsort(tf[:n0], kind="stable")
        tf[:n0], Zf[:, :n0] = tf[:n0][o0], Zf[:, :n0][:, o0]
    if tf.size > 1 and not (tf[1:] >= tf[:-1]).all():
        # steps of very different lengths in one class (all far shorter than the longest step round
        # to one key), whose sub-samples then run past their step's end: sort them all, as before
        o = np.argsort(tf, kind="stable")
        tf, Zf = tf[o], Zf[:, o]
    return tf, Zf


def refine_one_steps(M, dt: float, times, Zs):
    """:func:`refine` of many one-step pieces of one matrix and one step ``dt`` [s], in one product.

    Parameters
    ----------
    M : (N, N) ndarray
        Their matrix [1/s].
    dt : float
        Their step [s] (``times[k][1] - times[k][0]``).
    times : sequence of (2,) ndarray
        Each piece's two instants [s].
    Zs : sequence of (N, 2) ndarray
        Each piece's two states.

    Returns
    -------
    list of tuple
        ``(tf, Zf)`` per piece, as :func:`refine` returns them.
    """
    offsets, order, Q = _one_step_refinement(M, float(dt))
    T = np.stack(times)                                   # (P, 2)
    Z = np.stack(Zs)                                      # (P, N, 2)
    with np.errstate(over="ignore", invalid="ignore"):
        inner = np.matmul(Q[None], Z[:, None, :, 0:1])[..., 0]   # (P, L, N): Q[l] @ z0 per piece
    t_all = np.concatenate([T, T[:, :1] + offsets[None, :]], axis=1)[:, order]
    Z_all = np.concatenate([Z, inner.transpose(0, 2, 1)], axis=2)[:, :, order]
    return [(t_all[k], Z_all[k]) for k in range(T.shape[0])]


def _step_key(dt: float) -> float:
    """A step [s] rounded to 12 significant digits: the periods ``t_k+1 - t_k`` of a sampled run
    differ in their last bits, and one set of refinement points serves them all.  The points are
    computed for the rounded step itself, so they do not depend on which piece came first."""
    return float(f"{dt:.12e}")


def _one_step_refinement(M, dt: float):
    """What :func:`refine` adds to a one-step piece of length ``dt``, remembered per matrix and step
    (:func:`_step_key`): the offsets [s] of the log-spaced and the sub-step points, the order that
    sorts the samples ``[start, end, offsets...]``, and the propagators from the start to each
    offset, stacked."""
    dt = _step_key(dt)
    key = ("one", id(M), dt)
    hit = _REFINEMENTS.get(key)
    if hit is not None and hit[0] is M:
        return hit[1]
    taus, P_log = _log_propagators(M, dt, log_levels(M, dt), _ANCHOR)
    sub = dt / _SUB
    P_sub = _sub_powers(M, sub, _SUB)
    offsets = np.concatenate([taus[:-1], sub * np.arange(1, _SUB)])
    Q = np.concatenate([P_log[:-1], P_sub])
    order = np.argsort(np.concatenate([[0.0, dt], offsets]), kind="stable")
    value = (offsets, order, Q)
    _remember(key, M, value, _REFINEMENTS)
    return value


def _sub_powers(M, sub: float, mm: int):
    """``expm(M sub)**j`` for j = 1 .. mm-1, stacked; remembered per matrix and sub-step."""
    key = ("sub", id(M), sub, mm)
    hit = _REFINEMENTS.get(key)
    if hit is not None and hit[0] is M:
        return hit[1]
    Phi = propagator(M, sub)
    P = np.empty((max(mm - 1, 1),) + M.shape)      # (as before: Phi alone for mm < 2)
    P[0] = Phi
    n = 1                   # doubling: P[n:2n] = Phi^n P[0:n], one stacked product a round
    while n < mm - 1:
        k = min(n, mm - 1 - n)
        np.matmul(P[n - 1], P[:k], out=P[n:n + k])
        n += k
    _remember(key, M, P, _REFINEMENTS)
    return P


def _hermite_root(d0, d1, s0, s1, h):
    """Root in (0, h) of the cubic Hermite interpolant of a function with values
    ``d0, d1`` and slopes ``s0, s1`` at 0 and h (``d0 * d1 < 0``); a start for Newton.

    Safeguarded Newton on the cubic in plain floats (the first root from 0 on,
    where the interpolant first changes sign; a few microseconds, against some
    hundred for ``np.roots``)."""
    # p(u) = d0 h00 + h s0 h10 + d1 h01 + h s1 h11 = c3 u^3 + c2 u^2 + c1 u + d0, u in [0, 1]
    c3 = 2 * d0 + h * s0 - 2 * d1 + h * s1
    c2 = -3 * d0 - 2 * h * s0 + 3 * d1 - h * s1
    c1 = h * s0
    p = lambda u: ((c3 * u + c2) * u + c1) * u + d0
    # the first sign change on a scan fine enough for a cubic's three roots at most
    lo, plo = 0.0, d0
    hi = 1.0
    for k in range(1, 9):
        u = k / 8.0
        pu = p(u)
        if (pu > 0) != (plo > 0) or pu == 0.0:
            hi = u
            break
        lo, plo = u, pu
    phi = p(hi)
    u = lo - plo * (hi - lo) / (phi - plo) if phi != plo else 0.5 * (lo + hi)
    for _ in range(30):
        pu = p(u)
        if pu == 0.0:
            break
        if (pu > 0) == (plo > 0):
            lo, plo = u, pu
        else:
            hi = u
        dp = (3 * c3 * u + 2 * c2) * u + c1
        un = u - pu / dp if dp != 0.0 else 0.5 * (lo + hi)
        if not (lo < un < hi):
            un = 0.5 * (lo + hi)
        if abs(un - u) <= 1e-12:
            u = un
            break
        u = un
    return h * u


def _critical_points(M, tf, Zf, row, steps, D):
    """Roots of the derivative ``D = row @ M @ Zf`` inside the refined steps ``steps`` (indices,
    rising, where ``D`` changes sign).

    Each root starts from the cubic Hermite interpolant of the derivative
    (values and slopes at both ends are exact) and is polished by Newton steps
    on ``expm``: a few matrix exponentials per extremum.
    """
    rM = row @ M
    rMM = rM @ M
    rMa = np.abs(rM)
    DD = rMM @ Zf
    out = []
    # A sign change of a derivative that is round-off (a settled signal) is no extremum.
    d_scale = float(np.max(np.abs(D))) if D.size else 0.0
    if steps.size:
        steps = steps[np.maximum(np.abs(D[steps]), np.abs(D[steps + 1])) > _floors(rMa, Zf, d_scale, steps)]
    for j in steps:
        z0, dt = Zf[:, j], float(tf[j + 1] - tf[j])

        fl = Flow(M, 0.0, z0).add(dt, Zf[:, j + 1])

        def f(s, fl=fl):
            z = fl(s)
            return float(rM @ z), float(rMM @ z), _noise(rMa, z)

        guess = _hermite_root(float(D[j]), float(D[j + 1]), float(DD[j]), float(DD[j + 1]), dt)
        try:
            s = rtsafe(f, 0.0, dt, float(D[j]), float(D[j + 1]), tol=1e-9, x0=guess, maxiter=12,
                       ftol=_ROUNDOFF * d_scale)
        except ValueError:
            continue
        out.append((float(tf[j] + s), j, s))
    return out


def _floors(row_abs, Zf, d_scale: float, steps=None):
    """Per step of a refined piece, the level below which a derivative ``row @ z`` is round-off:
    ``_NOISE`` of its largest magnitude on the piece, or :func:`_noise` at either end of the step
    if that is higher (a derivative summed from terms far larger than itself).  ``steps``: the
    indices of the steps wanted (default: every step)."""
    if steps is None:
        A = _ULPS * _EPS * (row_abs @ np.abs(Zf))
        return np.maximum(_NOISE * d_scale, np.maximum(A[:-1], A[1:]))
    ends = _ULPS * _EPS * np.maximum(row_abs @ np.abs(Zf[:, steps]), row_abs @ np.abs(Zf[:, steps + 1]))
    return np.maximum(_NOISE * d_scale, ends)


def _tangent_reach(D0, D1, dt):
    """An upper bound of how far a signal can rise above the larger end value of
    each step (tangent lines from both ends), for pruning the extremum search: the slopes ``D0,
    D1`` at the steps' ends, the steps ``dt`` [s]."""
    return 0.5 * dt * np.maximum(np.abs(D0), np.abs(D1))


def _hermite_value(g0, g1, d0, d1, h, s):
    """The cubic Hermite interpolant of values ``g0, g1`` and slopes ``d0, d1`` on [0, h], at ``s``."""
    if not h > 0:
        return g0
    u = s / h
    h00, h10, h01, h11 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u, -2 * u**3 + 3 * u**2, u**3 - u**2
    return g0 * h00 + h * d0 * h10 + g1 * h01 + h * d1 * h11


def extrema(M, times, Z, row, h_max: float = math.inf, refined=None):
    """Largest and smallest value of ``row @ z`` on a piece, from its closed form.

    Parameters
    ----------
    M : (N, N) ndarray
        The piece's matrix, ``z' = M z``.
    times, Z : ndarray
        The piece's samples (``Z[:, k] = z(times[k])``, exact).
    row : (N,) ndarray
        The signal ``y = row @ z``.
    h_max : float
        Largest sub-step [s] (see :func:`fine_step`).
    refined : (tf, Zf), optional
        The output of :func:`refine` for this piece, if the caller keeps it.

    Returns
    -------
    (t_max, y_max, t_min, y_min) : tuple of float
        Candidates are the samples and the roots of ``y' = row @ M @ z``.
        Every step whose derivative changes sign gets a cheap estimate of its
        extremum (cubic Hermite on the exact values and slopes at its ends);
        the steps whose estimate comes within a margin of the best are then
        solved exactly (Newton on ``expm``).
    """
    tf, Zf = refined if refined is not None else refine(M, times, Z, h_max)
    G = row @ Zf
    rM = row @ M
    rMM = rM @ M
    rMa = np.abs(rM)
    D = rM @ Zf
    DD = rMM @ Zf
    d_scale = float(np.max(np.abs(D))) if D.size else 0.0
    k_hi, k_lo = int(np.argmax(G)), int(np.argmin(G))
    g_hi, g_lo = float(G[k_hi]), float(G[k_lo])
    # the steps where the slope changes sign (few), and of those the ones whose extremum could come
    # within the tangents' reach of the largest (smallest) sample: the rest cannot hold the extremum
    sc = np.flatnonzero(D[:-1] * D[1:] < 0)
    G0, G1, D0, D1 = G[sc], G[sc + 1], D[sc], D[sc + 1]
    reach = _tangent_reach(D0, D1, tf[sc + 1] - tf[sc])
    cand = sc[((np.maximum(G0, G1) + reach >= g_hi) & (D0 > 0)) | ((np.minimum(G0, G1) - reach <= g_lo) & (D0 < 0))]
    if cand.size:                                     # a slope's round-off is tested on those alone
        cand = cand[np.maximum(np.abs(D[cand]), np.abs(D[cand + 1])) > _floors(rMa, Zf, d_scale, cand)]
    dts = {int(j): float(tf[j + 1] - tf[j]) for j in cand}
    margin = 1e-3 * ((g_hi - g_lo) + 1e-300)
    best = {"max": (float(tf[k_hi]), g_hi), "min": (float(tf[k_lo]), g_lo)}
    est = {}
    for j in cand:
        s_h = _hermite_root(float(D[j]), float(D[j + 1]), float(DD[j]), float(DD[j + 1]), float(dts[j]))
        est[j] = (s_h, _hermite_value(float(G[j]), float(G[j + 1]), float(D[j]), float(D[j + 1]), float(dts[j]), s_h))
    if est:
        e_max = max(max(v for _, v in est.values()), best["max"][1])
        e_min = min(min(v for _, v in est.values()), best["min"][1])
        # the estimates rank the candidates; the best few of each kind are solved exactly
        ups = sorted((j for j in est if D[j] > 0 and est[j][1] >= e_max - margin), key=lambda j: -est[j][1])
        downs = sorted((j for j in est if D[j] < 0 and est[j][1] <= e_min + margin), key=lambda j: est[j][1])
        for j in ups[:_POLISH] + downs[:_POLISH]:
            s_h, v = est[j]
            kind = "max" if D[j] > 0 else "min"
            fl = Flow(M, 0.0, Zf[:, j]).add(float(dts[j]), Zf[:, j + 1])

            def f(s, fl=fl):
                z = fl(s)
                return float(rM @ z), float(rMM @ z), _noise(rMa, z)

            try:
                s = rtsafe(f, 0.0, float(dts[j]), float(D[j]), float(D[j + 1]), tol=1e-9, x0=s_h,
                           maxiter=12, ftol=_ROUNDOFF * d_scale)
            except ValueError:
                continue
            z_s = fl(s)                 # the last Newton point, usually: known already
            y = float(row @ z_s)
            t_c = float(tf[j] + s)
            if kind == "max" and y > best["max"][1]:
                best["max"] = (t_c, y)
            if kind == "min" and y < best["min"][1]:
                best["min"] = (t_c, y)
    return best["max"][0], best["max"][1], best["min"][0], best["min"][1]


def crossings(M, times, Z, row, level: float, h_max: float = math.inf, refined=None):
    """Every instant where ``row @ z`` crosses ``level`` on a piece, from the closed form.

    The refined grid and the roots of the derivative split the piece into
    monotone arcs; each arc whose ends bracket the level holds exactly one
    crossing, found by a safeguarded Newton iteration.

    Parameters
    ----------
    M : (N, N) ndarray
        The piece's matrix, ``z' = M z`` [1/s].
    times : ndarray
        The piece's samples, ``times`` [s] rising and ``Z[:, k] = z(times[k])``, exact.
    Z : ndarray
        The samples, one column per instant.
    row : (N,) ndarray
        The signal ``y = row @ z``.
    level : float
        The level [the signal's unit].
    h_max : float, optional
        Largest sub-step [s] (default inf; see :func:`fine_step`).
    refined : tuple, optional
        ``(tf, Zf)`` of :func:`refine` for this piece, if the caller keeps it.

    Returns
    -------
    list of (t, direction)
        ``direction`` +1 upward, -1 downward, 0 for a touch at the very end;
        sorted by time.
    """
    tf, Zf = refined if refined is not None else refine(M, times, Z, h_max)
    Gr = row @ Zf
    G = Gr - level
    D = (row @ M) @ Zf
    # the steps where the slope changes sign within the tangents' reach of the level (few)
    sc = np.flatnonzero(D[:-1] * D[1:] < 0)
    near = np.minimum(np.abs(G[sc]), np.abs(G[sc + 1])) <= _tangent_reach(D[sc], D[sc + 1], tf[sc + 1] - tf[sc])
    crit = {j: (t_c, s) for t_c, j, s in _critical_points(M, tf, Zf, row, sc[near], D)}
    g_scale = float(np.max(np.abs(Gr))) + abs(level)
    rM = row @ M
    ra = np.abs(row)
    cand = set(np.flatnonzero(G[:-1] * G[1:] < 0).tolist()) | set(crit) | set(np.flatnonzero(G[:-1] == 0).tolist())
    out = []
    for j in sorted(cand):
        za, ta = Zf[:, j], float(tf[j])
        arcs = []
        if j in crit:
            t_c, s_c = crit[j]
            zc = expm(M * s_c) @ za
            arcs = [(ta, za, t_c, zc), (t_c, zc, float(tf[j + 1]), Zf[:, j + 1])]
        else:
            arcs = [(ta, za, float(tf[j + 1]), Zf[:, j + 1])]
        for a, z_a, b, z_b in arcs:
            ga, gb = float(row @ z_a) - level, float(row @ z_b) - level
            if ga == 0.0:
                if not out or out[-1][0] != a:
                    out.append((a, 1 if gb > 0 else -1))
                continue
            if ga * gb >= 0 or b <= a:
                continue

            fl = Flow(M, 0.0, z_a).add(b - a, z_b)

            def f(s, fl=fl):
                z = fl(s)
                return float(row @ z) - level, float(rM @ z), _noise(ra, z) + _ULPS * _EPS * abs(level)

            try:
                s = rtsafe(f, 0.0, b - a, ga, gb, ftol=_ROUNDOFF * g_scale)
            except ValueError:
                s = b - a
            out.append((a + s, 1 if gb > 0 else -1))
    if G[-1] == 0.0 and (not out or out[-1][0] != float(tf[-1])):
        out.append((float(tf[-1]), 0))
    out.sort(key=lambda c: c[0])
    return out
