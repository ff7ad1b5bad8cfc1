"""The exact solver's event loop for any piecewise-linear hybrid system.

:mod:`simulation` solves one saturated PI loop.  A tightening (the cascade of
:mod:`cascade`, the joint and the program of :mod:`program`) has many more
modes: two saturations, head contact, stick and slip of the nut, the yield of
the bolt, the program's steps, a sampled shut-off, a brake.  This module runs
any such system with the same machinery (:mod:`piecewise`): in each mode the
system is ``z' = M z`` over the augmented state ``z = [x, t, 1]``, solved
exactly; the mode ends at the first event ``row @ z`` beyond zero, located by
:func:`piecewise.locate` (with the log-spaced scan after every switch).

A *system* supplies three methods:

``matrix(mode) -> M``
    the mode's matrix (the system caches it);
``events(mode) -> [(name, row, direction, on_surface[, clock]), ...]``
    the event functions that can end the mode; ``on_surface`` marks the
    surface the mode has just been entered through (only the slope decides);
    ``clock`` (optional, True) marks a rising clock event ``row = t - t_p``,
    whose instant needs no root finding;
``apply(name, t, z, mode) -> (mode, stop)``
    the mode after the event (and whether the run ends there); it may set a
    state in ``z`` in place (a reset, e.g. a nut that sticks is at rest).

``method="Radau"`` (or another implicit ``solve_ivp`` method) replaces the
exact piece and the event location by the ODE solver's own integration and
event root finding, with the same mode logic: the tight-tolerance reference
the tests compare the exact solver with.

The chattering guards of :mod:`simulation` apply (Zeno, rate, cap); nothing
here reads the clock to decide a result.
"""
from __future__ import annotations

import math
import time as _time

import numpy as np
from scipy.linalg import expm

from . import piecewise as _pw
from .simulation import Piece, SimulationError, _guard, _WALL_LIMIT

__all__ = ["run", "WINDOW"]

#: Grid steps solved per chunk: a mode that lasts long is solved in chunks, so
#: that an early event does not cost the solution of the whole horizon.  After
#: an event the first chunk is ``FIRST_WINDOW`` steps (events come in bursts),
#: and each chunk that finds nothing doubles it, up to ``WINDOW``.
WINDOW = 1024
FIRST_WINDOW = 16


def _candidates(M, Z, evs, early) -> np.ndarray:
    """Which events :func:`piecewise.locate` could find in this chunk, all rows at once.

    The same screening ``locate`` does for one row (a sample beyond, a turn
    toward the surface that may reach it, an excursion right after the switch,
    a start on or beyond the surface), vectorised: the others are skipped.
    """
    R = np.array([d * r for _, r, d, _ in evs])
    on = np.array([o for *_, o in evs])
    G = R @ Z
    D = (R @ M) @ Z
    need = np.where(on, D[:, 0] > 0, G[:, 0] > 0) | (G[:, 1:] > 0).any(axis=1)
    if Z.shape[1] > 2:
        dts = np.diff(Z[-2])
        toward = D > 0
        turn = toward[:, :-1] & ~toward[:, 1:]
        reach = np.minimum(G[:, :-1] + D[:, :-1] * dts, G[:, 1:] - D[:, 1:] * dts)
        first_two = np.arange(turn.shape[1]) < 2
        need |= (turn & (first_two | (reach > 0))).any(axis=1)
    else:
        need |= True
    if early is not None and early[0].size:
        need |= (~on) & ((R @ early[1]) > 0).any(axis=1)
    return need


def _piece(M, z0, t0, t1, h, phis: dict):
    """:func:`piecewise.piece` with ``expm(M h)`` computed once per mode matrix."""
    import math

    key = id(M)
    if key not in phis:
        phis[key] = (M, expm(M * h))
    Phi = phis[key][1]

    def step(dt):
        return Phi if abs(dt - h) <= 1e-12 * h else expm(M * dt)

    k0 = math.floor(t0 / h * (1 + 1e-12)) + 1
    k1 = math.ceil(t1 / h * (1 - 1e-12)) - 1
    inner = h * np.arange(k0, k1 + 1) if k1 >= k0 else np.empty(0)
    times = np.concatenate([[t0], inner, [t1]])
    if inner.size == 0:
        return times, np.column_stack([z0, step(t1 - t0) @ z0])
    z_first = step(inner[0] - t0) @ z0
    Z_in = _pw.powers(Phi, z_first, inner.size - 1)
    z_last = step(t1 - inner[-1]) @ Z_in[:, -1]
    Z = np.column_stack([z0, Z_in, z_last])
    Z[-2] = times            # t' = 1: the time coordinate is known exactly (powers would drift)
    return times, Z


def _levels(M, dt: float) -> int:
    """Log-spaced levels that reach below the fastest time scale of ``M`` (``1/||M||``)."""
    scale = float(np.linalg.norm(M, np.inf)) * dt
    return int(min(30, max(4, np.ceil(np.log2(max(scale, 1.0))) + 6)))


def _is_clock(ev) -> bool:
    """A pure clock event ``t - t_p`` (marked by the system with a fifth field True):
    its instant is known, nothing to locate."""
    return len(ev) > 4 and ev[4]


def _first_event(M, tgrid, Z, evs, early):
    """The earliest event of a chunk: ``(t, k, tau, name)`` or None."""
    clock = None
    for ev in evs:
        if _is_clock(ev):
            row = ev[1]
            name = ev[0]
            t_p = -row[-1] / row[-2]
            if t_p <= tgrid[-1] and (clock is None or t_p < clock[0]):
                k = min(max(int(np.searchsorted(tgrid, t_p, side="left")), 1), len(tgrid) - 1)
                clock = (t_p, k, max(0.0, t_p - tgrid[k - 1]), name)
    evs = [e[:4] for e in evs if not _is_clock(e)]
    need = _candidates(M, Z, evs, early) if evs else np.zeros(0, bool)
    evs = [e for e, keep in zip(evs, need) if keep]
    if not evs:
        return clock
    first, t_first = _pw.first_beyond(tgrid, Z, evs)
    best = clock
    for idx in np.argsort(first, kind="stable"):
        name, row, direction, on_surface = evs[idx]
        limit = t_first if best is None else min(best[0], t_first)
        hit = _pw.locate(M, tgrid, Z, row, direction, on_surface, t_limit=limit, early=early)
        if hit is not None and (best is None or tgrid[hit[0] - 1] + hit[1] < best[0]):
            best = (tgrid[hit[0] - 1] + hit[1], hit[0], hit[1], name)
    return best


def run(system, z0, mode, t_end: float, h: float, method: str = "exact",
        rtol: float = 1e-10, atol: float = 1e-12, describe: str = "hybrid run"):
    """Run ``system`` from ``(0, z0)`` in ``mode`` until it stops or ``t_end``.

    Returns ``(pieces, events, status)``: the exact pieces (a list of
    :class:`simulation.Piece` whose ``sat`` field holds the mode), the events
    ``(t, name, mode_after)``, and ``"stopped"``, ``"horizon"``,
    ``"unstable"`` or a chattering guard's text.
    """
    z = np.asarray(z0, dtype=float)
    t0 = float(z[-2])
    pieces, events = [], []
    status = "horizon"
    wall0 = _time.perf_counter()
    entered = True
    phis = {}
    window = FIRST_WINDOW
    while t0 < t_end * (1 - 1e-12):
        M = system.matrix(mode)
        evs = system.events(mode)
        if method == "exact":
            t1 = min(t0 + window * h, t_end)
            window = min(2 * window, WINDOW)
            with np.errstate(over="ignore", invalid="ignore"):
                tgrid, Z = _piece(M, z, t0, t1, h, phis)
            finite = np.all(np.isfinite(Z), axis=0) & (np.max(np.abs(Z[:-2]), axis=0) < 1e12)
            blown = not finite.all()
            if blown:            # an unstable mode: look for an event before it blows up
                K = max(1, int(np.argmin(finite)) - 1)
                tgrid, Z, t1 = tgrid[: K + 1], Z[:, : K + 1], float(tgrid[K])
            if entered and len(tgrid) > 1 and tgrid[1] > tgrid[0]:
                dt0 = float(tgrid[1] - tgrid[0])
                early = _pw.log_points(M, Z[:, 0], dt0, levels=_levels(M, dt0))
            else:                       # a chunk that continues a mode: no switch to resolve
                early = (np.empty(0), np.empty((Z.shape[0], 0)))
            best = _first_event(M, tgrid, Z, evs, early) if evs else None
            entered = False
            if best is None:
                pieces.append(Piece(M, tgrid, Z, mode, 0.0, 0.0, 0.0))
                z, t0 = Z[:, -1], float(t1)
                if blown:
                    status = "unstable"
                    break
                continue
            te, k, tau, name = best
            ze = expm(M * tau) @ Z[:, k - 1]
            ze[-2] = te
            pieces.append(Piece(M, np.append(tgrid[:k], te), np.column_stack([Z[:, :k], ze]),
                                mode, 0.0, 0.0, 0.0))
        else:
            te, ze, name, piece = _ivp_piece(M, z, t0, t_end, h, evs, method, rtol, atol)
            pieces.append(Piece(M, piece[0], piece[1], mode, 0.0, 0.0, 0.0))
            if name is None:
                z, t0 = ze, te
                continue
        mode, stop = system.apply(name, float(te), ze, mode)
        events.append((float(te), name, mode))
        z, t0 = ze, float(te)
        entered = True
        window = FIRST_WINDOW
        if stop:
            status = "stopped"
            break
        guard = _guard([(e[0],) for e in events], t_end)
        if guard is not None:
            status = guard
            break
        if _time.perf_counter() - wall0 > _WALL_LIMIT:
            raise SimulationError(
                f"{describe}: the exact solver ran for more than {_WALL_LIMIT:g} s of wall time at "
                f"t = {t0:.6g} s without tripping a chattering guard; this is a bug, please report it")
    return pieces, events, status


def _leaving(M, row, d, z, tau: float = 1e-9) -> float:
    """Sign of the motion off a surface ``row @ z = 0`` the state starts on.

    The first derivative decides unless it is negligible against the next
    ones over ``tau`` (a breakaway starts with zero speed: then the
    acceleration decides)."""
    r, terms = row, []
    for k in range(1, 4):
        r = r @ M
        terms.append(d * float(r @ z) * tau ** k / math.factorial(k))
    scale = max(abs(x) for x in terms)
    for x in terms:
        if abs(x) > 1e-9 * scale:
            return x
    return 0.0


def _ivp_piece(M, z, t0, t_end, h, evs, method, rtol, atol):
    """One mode by ``solve_ivp``: ``(t_event, z_event, name, (times, Z))``.

    An event already beyond its surface at the start (or, on the surface the
    mode was entered through, moving beyond it) ends the mode at once.  The
    surface just crossed is left out for the first nanosecond, so that the
    solver's own event finder does not find the crossing it started on.
    """
    from scipy.integrate import solve_ivp

    evs = [e[:4] for e in evs]
    for name, row, d, on_surface in evs:
        if (_leaving(M, row, d, z) > 0) if on_surface else (d * float(row @ z) > 0):
            return t0, z.copy(), name, (np.array([t0, t0]), np.column_stack([z, z]))

    def solve(ta, tb, za, active):
        fns = []
        for i in active:
            _, row, d, _ = evs[i]
            fn = (lambda t, y, row=row: float(row @ y))
            fn.terminal = True
            fn.direction = float(d)
            fns.append(fn)
        sol = solve_ivp(lambda t, y: M @ y, (ta, tb), za, method=method, rtol=rtol, atol=atol,
                        jac=M, events=fns or None, dense_output=True)
        if not sol.success:
            raise SimulationError(f"reference solver failed: {sol.message}")
        hits = [(float(te[0]), k) for k, te in enumerate(sol.t_events or []) if len(te)]
        if hits:
            t_hit, k = min(hits)
            return sol, t_hit, active[k], sol.y_events[k][0]
        return sol, float(sol.t[-1]), None, sol.y[:, -1]

    segments = []
    ta, za = t0, z
    all_events = list(range(len(evs)))
    off_surface = [i for i in all_events if not evs[i][3]]
    if len(off_surface) < len(evs):
        tb = min(t_end, t0 + 1e-9)
        sol, t_hit, i_hit, z_hit = solve(ta, tb, za, off_surface)
        segments.append((ta, t_hit, sol))
        ta, za = t_hit, z_hit
        if i_hit is not None:
            return _ivp_samples(t0, t_hit, z, z_hit, h, segments, evs[i_hit][0])
    if ta < t_end:
        sol, t_hit, i_hit, z_hit = solve(ta, t_end, za, all_events)
        segments.append((ta, t_hit, sol))
        return _ivp_samples(t0, t_hit, z, z_hit, h, segments, None if i_hit is None else evs[i_hit][0])
    return _ivp_samples(t0, ta, z, za, h, segments, None)


def _ivp_samples(t0, t_stop, z0, z_stop, h, segments, name):
    k0 = int(np.floor(t0 / h)) + 1
    k1 = int(np.ceil(t_stop / h)) - 1
    inner = h * np.arange(k0, k1 + 1) if k1 >= k0 else np.empty(0)
    cols = []
    for tk in inner:
        for ta, tb, sol in segments:
            if ta <= tk <= tb:
                cols.append(sol.sol(tk))
                break
    times = np.concatenate([[t0], inner[:len(cols)], [t_stop]])
    Z = np.column_stack([z0] + cols + [z_stop])
    return t_stop, z_stop, name, (times, Z)
