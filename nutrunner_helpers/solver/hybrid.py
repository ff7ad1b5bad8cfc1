"""The one exact engine of the workbook: any piecewise-linear hybrid system, event by event.

Every simulated system of the package (the PI loops of :mod:`simulation`, the
tightening of :mod:`tightening`) is *piecewise linear*: in each of its modes
the augmented state ``z = [x, t, 1]`` obeys ``z' = M z``, solved exactly by
:mod:`piecewise`; a mode ends at the first event ``row @ z`` beyond zero.

A *system* implements a small protocol:

``matrix(mode) -> M``
    the mode's matrix (the system caches it);
``events(mode) -> [Event, ...]``
    the event functions that can end the mode (:class:`Event`); a *clock*
    event ``row = t - t_p`` (a reference's breakpoint, a program's timer)
    needs no root finding;
``apply(name, t, z, mode) -> (mode, stop)``
    the mode after the event, and whether the run ends there; it may set a
    state in ``z`` in place (a nut that sticks is at rest);
``signal_rows(mode) -> {name: row}``
    every named signal as a row over ``z`` in that mode;
``reference_matrix() -> M``
    a representative matrix, for the sub-step of the exact read-outs;
``clock_periods(Phi, z, mode, h, t_end)`` (optional)
    a sampled controller's many periods at once: each the flow ``Phi = expm(M h)`` over one
    period, then the clock event's ``apply``, in the system's own arithmetic; it returns
    ``(t, pre, post, modes, name, stop)`` (the samples' instants, the states before and after
    each, the mode after each, the event's name, whether the last stops the run) or None, and
    leaves to the engine any period that is not exactly ``h`` long; the periods of one call
    share one ``signal_rows`` (a test holds it to the engine's own period loop).

**The mode after an event is chosen by the dynamics, never by round-off.**
At an event, and at the start, every event function ``g = d row @ z`` of
the candidate mode is classified by the sign of its first term that does not
vanish against the round-off of its own terms: ``g`` itself, then the
derivatives ``d row M^k z``, k = 1, 2, ... (exact, since ``z' = M z``).  A
function that leaves (beyond, or on its surface and moving beyond) fires at
once; one that is on its surface and moving inward is searched for only
after it has really left the surface.  So a nut that reaches its breakaway
torque with zero acceleration slips only if the jerk says so, and a
controller on a limit stays on it.

A *sliding mode* (Filippov): when two modes send the state back and forth
across one surface at one instant (each side's dynamics points into the
other), and the two matrices differ by a rank-one term ``b c``, the state
slides on the surface with the linear dynamics ``(I - b r / (r b)) M_A``
(the equivalent control); it leaves when one side stops attracting.  It is
its own mode (:class:`Sliding`), not a chatter.

The chattering guards (*Zeno*, *rate*, *cap*, :data:`GUARDS`) stay as a
safety net, judged from the simulated switching events alone (a clock
event is scheduled, not a switch: a sampled drive's 20 kHz clock is not
counted); no physical case of the workbook trips them.  The only clock is ``WALL_LIMIT``: it raises
:class:`SimulationError` and never changes a result.

``method="Radau"`` (or another implicit ``solve_ivp`` method) replaces the
exact piece and the event location by the ODE solver's own integration and
event root finding, with the same mode logic: the tight-tolerance reference
the tests compare the exact engine with.
"""
from __future__ import annotations

import math
import time as _time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, NamedTuple

import numpy as np

from . import piecewise as _pw
from .flow import _norm, _taylor, expm

__all__ = ["Event", "Piece", "Periods", "Sliding", "SimResult", "SimulationError", "Status", "status_kind", "GUARDS",
           "run", "rows_of",
           "WINDOW"]

_MAX_EVENTS = 5000      # cap: switching events in one run (a loop that swings between its limits for
                        # its whole final step, a = 1.2 in test_tightening, has 1195; a clean run fewer than 100)
_ZENO_COUNT = 12        # Zeno: this many events ...
_ZENO_SPAN = 1e-9       # ... within this fraction of the horizon
_RATE_WINDOW = 60       # rate: this many events ...
_MAX_RATE = 2e4         # ... at more than this many events per simulated second
WALL_LIMIT = 60.0       # s of wall time: a safety net that raises, never a result
_SIDE_TOL = 1e-9        # a term below this share of its own terms' magnitude is round-off
_REST_TOL = 1e-10       # a state at rest to this share of its rates' terms holds until a clock event
_SIDE_ORDERS = 4        # derivatives looked at before a function counts as staying on its surface

#: Grid steps solved per chunk: a mode that lasts long is solved in chunks, so
#: that an early event does not cost the solution of the whole horizon.  After
#: an event the first chunk is ``FIRST_WINDOW`` steps (events come in bursts),
#: and each chunk that finds nothing doubles it, up to ``WINDOW``.
WINDOW = 1024
FIRST_WINDOW = 32


def _guard_texts() -> dict:
    """The status text of each chattering guard, from the current limits."""
    return {
        "zeno": f"chattering (Zeno): {_ZENO_COUNT} switching events within {_ZENO_SPAN:g} of the horizon",
        "rate": f"chattering: more than {_MAX_RATE:g} switching events per simulated second",
        "cap": f"chattering: more than {_MAX_EVENTS} switching events in one run",
    }


GUARDS = _guard_texts()


class Status(str, Enum):
    """The kind of a run's status (a ``str``, so JSON-safe); the status itself is a sentence.

    :func:`status_kind` sorts a status sentence into its kind, so that callers
    compare kinds, not the sentences' first words.
    """

    OK = "ok"
    TARGET_REACHED = "target reached"
    NOT_REACHED = "not reached"
    STOPPED = "stopped"
    HORIZON = "horizon"
    UNSTABLE = "unstable"
    CHATTERING = "chattering"
    IDLE = "controller idle"
    SOLVER_FAILED = "solver failed"
    ENDED_EARLY = "ended early"


def status_kind(status: str) -> Status:
    """The :class:`Status` of a run's status sentence.

    Parameters
    ----------
    status : str
        ``SimResult.status``: ``"ok"``, a guard's sentence, ``"controller idle: ..."``, ...

    Returns
    -------
    Status
        Its kind; :attr:`Status.ENDED_EARLY` for a sentence of none of the others.
    """
    text = str(status)
    if text.startswith("did not reach"):
        return Status.NOT_REACHED
    for kind in Status:
        if text == kind.value or text.startswith(kind.value + ":") or text.startswith(kind.value + " ("):
            return kind
    return Status.ENDED_EARLY


class SimulationError(RuntimeError):
    """The solver could not finish a run; the message names the run and the limit."""


class Event(NamedTuple):
    """An event function of a mode: the mode ends where ``direction * row @ z`` gets beyond 0.

    ``clock``: a rising clock event ``row = t - t_p``, whose instant needs no
    root finding.  ``smooth``: the function is smooth across the first steps
    after a switch, so the search may prune them by their tangents.
    """

    name: str
    row: np.ndarray
    direction: int
    clock: bool = False
    smooth: bool = False


@dataclass(eq=False, slots=True)
class Piece:
    """One linear piece of an exact run: ``z' = M z`` sampled at ``t``, in ``mode``.

    Read-only by convention (slots, not frozen: a sampled run makes ten thousand of them, and a
    frozen dataclass costs twice the time to build).
    """

    M: np.ndarray
    t: np.ndarray
    Z: np.ndarray
    mode: Any
    rest: bool = False          # the state is at rest (``M z = 0`` but for the clock): held exactly


class Periods:
    """A stretch of a system's ``clock_periods``: ``m`` one-period pieces of one matrix, kept as a
    few arrays until a read-out asks for the pieces (:meth:`pieces`), so that a sampled run's ten
    thousand periods cost no Python object each to run and to assemble.

    ``t``: the instants, the stretch's start and then each sample (m + 1,) [s]; ``Z``: the state
    there as :func:`assemble` joins the pieces (the start, then each period's end before its
    sample) (N, m + 1); ``starts``: each period's start after its sample (N, m); ``mode``: the
    first period's mode, ``after``: the mode after each sample (a sequence of m), ``name``: the
    samples' event.
    """

    __slots__ = ("M", "t", "Z", "starts", "mode", "after", "name", "_pieces")

    def __init__(self, M, t, Z, starts, mode, after, name):
        self.M, self.t, self.Z, self.starts, self.mode, self.after, self.name = M, t, Z, starts, mode, after, name
        self._pieces = None

    def pieces(self) -> list:
        """The stretch's one-period :class:`Piece` s (built once)."""
        if self._pieces is None:
            after = list(self.after)
            m = len(after)
            T = np.column_stack([self.t[:-1], self.t[1:]])
            Z = np.empty((m, self.Z.shape[0], 2))
            Z[:, :, 0] = self.starts.T
            Z[:, :, 1] = self.Z[:, 1:].T
            Z[:, -2, :] = T
            self._pieces = list(map(Piece, [self.M] * m, T, Z, [self.mode] + after[:-1]))
        return self._pieces

    def events(self) -> list:
        """The stretch's events ``(t, name, mode_after)``."""
        return list(zip(self.t[1:].tolist(), [self.name] * len(self.after), self.after))


class _Lazy(Sequence):
    """A run's pieces or events with each :class:`Periods` in it expanded when first read."""

    def __init__(self, raw, expand):
        self._raw, self._expand, self._list = raw, expand, None

    def _all(self):
        if self._list is None:
            out = []
            for p in self._raw:
                if isinstance(p, Periods):
                    out.extend(self._expand(p))
                else:
                    out.append(p)
            self._list = out
        return self._list

    def __getitem__(self, k):
        return self._all()[k]

    def __len__(self):
        return len(self._all())

    def __iter__(self):
        return iter(self._all())


def _lazy(raw: list, expand):
    """``raw`` itself, or a :class:`_Lazy` view of it when it holds a :class:`Periods`."""
    return _Lazy(raw, expand) if any(isinstance(p, Periods) for p in raw) else raw


class Sliding(NamedTuple):
    """The sliding mode on the surface ``row @ z = 0`` between the modes ``a`` and ``b``."""

    a: Any
    b: Any
    event_a: str
    event_b: str


def guard(events, t_end) -> str | None:
    """The chattering guard a run trips, judged from its events ``(t, ...)`` alone.

    Parameters
    ----------
    events : list of tuple
        The run's events so far, ``(t, name, mode_after)``, ``t`` [s] rising.
    t_end : float
        The run's horizon [s].

    Returns
    -------
    str or None
        The guard's status text (:data:`GUARDS`), or ``None``: no guard trips.
    """
    k = len(events)
    if k > _MAX_EVENTS:
        return _guard_texts()["cap"]
    if k >= _ZENO_COUNT and events[-1][0] - events[-_ZENO_COUNT][0] <= _ZENO_SPAN * t_end:
        return _guard_texts()["zeno"]
    if k >= _RATE_WINDOW:
        span = events[-1][0] - events[-_RATE_WINDOW][0]
        if span * _MAX_RATE < _RATE_WINDOW - 1:
            return _guard_texts()["rate"]
    return None


# -- which way the state goes off a surface ---------------------------------------------------
_SCALES: dict = {}


def _scales(M):
    """``(|M|, tau)`` of a mode matrix, kept for the matrices that recur."""
    hit = _SCALES.get(id(M))
    if hit is not None and hit[0] is M:
        return hit[1], hit[2]
    aM = np.abs(M)
    norm = float(np.max(aM.sum(axis=1)))
    tau = 1e-3 / norm if norm > 0 else 1.0
    if len(_SCALES) > 512:
        _SCALES.clear()
    _SCALES[id(M)] = (M, aM, tau)
    return aM, tau


_SIDE_ROWS: dict = {}


def _side_rows(M, R, orders: int):
    """``(rows, arows, w)`` of :func:`sides`: ``R M^k``, ``|R| |M|^k`` and ``tau^k / k!`` for
    k = 0 .. orders, kept per matrix and rows (a mode's events are judged at each of its
    switches with the same ones)."""
    key = (id(M), id(R), orders)
    hit = _SIDE_ROWS.get(key)
    if hit is not None and hit[0] is M and hit[1] is R:
        return hit[2]
    aM, tau = _scales(M)
    K, N = R.shape
    rows, arows = np.empty((orders + 1, K, N)), np.empty((orders + 1, K, N))
    rows[0], arows[0] = R, np.abs(R)
    ws = [1.0]
    for k in range(1, orders + 1):
        rows[k], arows[k] = rows[k - 1] @ M, arows[k - 1] @ aM
        ws.append(ws[-1] * (tau / k))
    w = np.array(ws)[:, None]
    for a in (rows, arows, w):
        a.setflags(write=False)
    if len(_SIDE_ROWS) > 512:
        _SIDE_ROWS.clear()
    _SIDE_ROWS[key] = (M, R, (rows, arows, w))
    return rows, arows, w


def sides(M, R, z, orders: int = _SIDE_ORDERS):
    """``(sign, on_surface, floor)`` of the event functions ``g = R @ z`` (one per row) under ``z' = M z``.

    ``sign`` is +1 where ``g`` is beyond 0 or leaves now, -1 where it is
    inside or moves inward, 0 where it stays on the surface to the order
    looked at.  The terms of each ``g``'s Taylor series over the time
    ``tau = 1e-3/||M||``, ``c_k = R M^k z tau^k/k!``, are compared with the
    magnitudes they are computed from, ``a_k = |R| |M|^k |z| tau^k/k!``: a term
    counts only where it exceeds ``_SIDE_TOL`` of the largest ``a_k`` (the
    round-off of the state and of the sums, on the mode's own time scale).
    ``floor`` is that round-off level: below it, a function that starts on its
    surface is still on it.

    Parameters
    ----------
    M : (N, N) ndarray
        The mode's matrix, ``z' = M z`` [1/s].
    R : (K, N) ndarray
        The event functions' rows, one per event.
    z : (N,) ndarray
        The state.
    orders : int, optional
        Highest order of the Taylor series looked at (default 4).
    """
    rows, arows, w = _side_rows(M, R, orders)
    terms = w * (rows @ z)                                # (orders + 1, K): the Taylor terms
    scale = (w * (arows @ np.abs(z))).max(axis=0)         # the magnitudes they are summed from
    floor = _SIDE_TOL * scale
    sig = np.abs(terms) > floor                       # the significant terms of each function
    first = np.argmax(sig, axis=0)
    any_sig = sig.any(axis=0)
    lead = terms[first, np.arange(R.shape[0])]
    sign = np.where(any_sig, np.sign(lead), 0).astype(int)
    on = ~any_sig | (first > 0)
    return sign, on, floor


def side(M, row, z, orders: int = _SIDE_ORDERS) -> tuple[int, bool, float]:
    """:func:`sides` of one event function ``row @ z``.

    Parameters
    ----------
    M : (N, N) ndarray
        The mode's matrix, ``z' = M z`` [1/s].
    row : (N,) ndarray
        The event function's row.
    z : (N,) ndarray
        The state.
    orders : int, optional
        Highest order of the Taylor series looked at (default 4).
    """
    sign, on, floor = sides(M, row[None, :], z, orders)
    return int(sign[0]), bool(on[0]), float(floor[0])


def _floor(row, aZ) -> np.ndarray:
    """``_SIDE_TOL`` of the magnitudes an event function is summed from, at each sample; ``aZ`` is
    ``|Z|`` of the samples (taken once for all the functions of a chunk).

    Per sample, not the chunk's largest: an unstable mode that blows the chunk's end up to 1e10
    must not raise the round-off level of its start (the speed PI at P = 0, I = 500 V/rad took
    its floor on 0 V as 12 V, and found the limit at 5.56 ms instead of Radau's 1.776 ms).
    """
    return _SIDE_TOL * (np.abs(row) @ aZ)


# -- sliding modes ------------------------------------------------------------------------------
class _View:
    """The system seen by the engine: its own modes, and the sliding modes the engine adds."""

    def __init__(self, system):
        self.system = system
        self._cache = {}
        self._events = (None, None)     # the last mode's events, until the next event is applied

    def _sliding(self, s: Sliding):
        hit = self._cache.get(s)
        if hit is None:
            hit = self._cache[s] = _build_sliding(self.system, s)
        return hit

    def matrix(self, mode):
        if isinstance(mode, Sliding):
            return self._sliding(mode)["M"]
        return self.system.matrix(mode)

    def events(self, mode):
        if isinstance(mode, Sliding):
            return _sliding_events(self.system, mode, self._sliding(mode))
        last, evs = self._events
        if evs is not None and last is mode:
            return evs
        evs = self.system.events(mode)
        self._events = (mode, evs)
        return evs

    def apply(self, name, t, z, mode):
        self._events = (None, None)     # an event may change what the system's events are
        if isinstance(mode, Sliding):
            if name == "slide_a":
                return mode.a, False
            if name == "slide_b":
                return mode.b, False
            return self.system.apply(name, t, z, mode.a)
        return self.system.apply(name, t, z, mode)


def _view(system) -> _View:
    """The engine's view of ``system``, kept on it (its sliding modes are built once)."""
    view = system.__dict__.get("_hybrid_view")
    if view is None:
        view = _View(system)
        system.__dict__["_hybrid_view"] = view
    return view


def _rank_one(D):
    """``(b, c)`` with ``D = outer(b, c)``, or None when ``D`` is not of rank one."""
    j = int(np.argmax(np.max(np.abs(D), axis=0)))
    b = D[:, j].copy()
    if not np.any(b):
        return None
    i = int(np.argmax(np.abs(b)))
    c = D[i] / b[i]
    if np.max(np.abs(D - np.outer(b, c))) > 1e-12 * np.max(np.abs(D)):
        return None
    return b, c


def _surface(system, mode, name):
    for ev in system.events(mode):
        if ev.name == name:
            return ev
    raise KeyError(name)


def _build_sliding(system, s: Sliding) -> dict:
    """Matrix, events and signal rows of a sliding mode (see the module docstring)."""
    Ma, Mb = system.matrix(s.a), system.matrix(s.b)
    ea = _surface(system, s.a, s.event_a)
    r = ea.direction * ea.row                 # > 0 on b's side
    rk = _rank_one(Mb - Ma)
    if rk is None or abs(float(r @ rk[0])) <= 1e-12 * float(np.abs(r) @ np.abs(rk[0])):
        return {}
    b, c = rk
    rb = float(r @ b)
    gain = -(r @ Ma) / rb                     # v = gain @ z: the equivalent input, b v keeps r z' = 0
    M = Ma + np.outer(b, gain)
    M.setflags(write=False)
    eb = _surface(system, s.b, s.event_b)
    # v = lambda (c z): lambda = 0 is mode a, lambda = 1 mode b; a signal whose rows differ
    # by a multiple of c blends linearly, row_a + k v
    rows_a, rows_b = system.signal_rows(s.a), system.signal_rows(s.b)
    cc = float(c @ c)
    rows = {}
    for name, ra in rows_a.items():
        d = rows_b[name] - ra
        k = float(d @ c) / cc
        if np.max(np.abs(d - k * c), initial=0.0) > 1e-12 * max(1.0, np.max(np.abs(d))):
            rows[name] = np.full_like(ra, np.nan)        # not linear on the surface: no exact value
        else:
            rows[name] = ra + k * gain
    return {"M": M, "rows": rows,
            "exits": [Event("slide_a", -(r @ Ma), +1),                        # a's side stops pushing into b
                      Event("slide_b", -((eb.direction * eb.row) @ Mb), +1)]}  # b's side stops pushing into a


def _sliding_events(system, s: Sliding, built: dict) -> list:
    """The events of a sliding mode: mode a's others (asked afresh: they may hold a program's
    memory), and the two exits off the surface."""
    evs = system.events(s.a)
    return ([e for e in evs if e.name != s.event_a and not e.clock] + built["exits"]
            + [e for e in evs if e.clock])


def rows_of(system, mode) -> dict:
    """The signal rows of ``system`` in ``mode``, sliding modes included.

    Parameters
    ----------
    system : object
        The hybrid system (``signal_rows(mode)``).
    mode : hashable
        One of its modes, or a :class:`Sliding` mode.
    """
    if isinstance(mode, Sliding):
        return _view(system)._sliding(mode)["rows"]
    return system.signal_rows(mode)


# -- choosing the mode at an event ---------------------------------------------------------------
def _settle(view, mode, t, z, events, t_end, came_from=None, switches=None):
    """Fire every event that the dynamics of the entered mode fires at once.

    ``switches``: the run's switching events (every event but the clock's), which the
    chattering guards judge; the events fired here are appended to it and to ``events``.

    ``came_from``: ``(mode, event)`` the run was in before the event that
    entered ``mode``.  When the entered mode sends the state straight back
    across the same surface, and the mode it came from pushes into the
    surface or along it, the state slides on the surface (:class:`Sliding`).

    Returns ``(mode, floors, stop, status)``: the mode the state really
    moves in, the event functions that start on their surface moving inward
    (name -> their round-off floor), whether the run stops, and a guard's status.
    """
    trail, through = [mode], [None]
    if came_from is not None:
        trail, through = [came_from[0], mode], [None, came_from[1]]
    while True:
        fire, floors = None, {}
        evs = [ev for ev in view.events(mode) if not ev.clock]
        if not evs:                             # a clock-only mode (a sampled controller's period)
            return mode, floors, False, None
        M = view.matrix(mode)
        if evs:
            sign, on, floor = sides(M, _event_rows(M, evs)[0], z)
            leave = np.flatnonzero(sign > 0)
            if leave.size:
                fire = evs[int(leave[0])].name          # the first in the system's order
            else:
                floors = {ev.name: float(f) for ev, o, f in zip(evs, on, floor) if o}
        if fire is None:
            return mode, floors, False, None
        new, stop = view.apply(fire, t, z, mode)
        events.append((float(t), fire, new))
        if switches is not None:
            switches.append(events[-1])
        if stop:
            return new, {}, True, None
        if (len(trail) >= 2 and new != mode and new == trail[-2] and through[-1] is not None
                and not isinstance(mode, Sliding) and not isinstance(new, Sliding)):
            back = _surface(view.system, new, through[-1])
            if side(view.matrix(new), back.direction * back.row, z)[0] >= 0:
                s = Sliding(new, mode, through[-1], fire)
                if not view._sliding(s):
                    return new, {}, False, (f"chattering: the modes {new} and {mode} send the state back and "
                                            f"forth across one surface at t = {t:.9g} s, and cannot slide on it")
                events.append((float(t), "slide", s))
                if switches is not None:
                    switches.append(events[-1])
                new = s
        trail.append(new)
        through.append(fire)
        mode = new
        status = guard(events if switches is None else switches, t_end)
        if status is not None:
            return mode, {}, False, status


# -- the exact piece and its events ---------------------------------------------------------------
def _clock(Z, times):
    """Set the clock rows of the samples ``Z`` (N, K) at ``times`` (K,) [s] to their exact values:
    ``t`` itself, and the constant 1.  Powers of a propagator would let both drift (the last rows
    of ``expm(M h)`` are ``t' = 1`` and ``1' = 0`` only to 4e-13), and every constant term of an
    event function rides on the 1."""
    Z[-2] = times
    Z[-1] = 1.0
    return Z


def _piece(M, z0, t0, t1, h, phis: dict):
    """:func:`piecewise.piece` with ``expm(M h)`` computed once per mode matrix."""
    key = id(M)
    if key not in phis or phis[key][0] is not M:
        phis[key] = (M, expm(M * h))
    Phi = phis[key][1]

    def step(dt):
        return Phi if abs(dt - h) <= 1e-12 * h else expm(M * dt)

    k0 = math.floor(t0 / h * (1 + 1e-12)) + 1
    k1 = math.ceil(t1 / h * (1 - 1e-12)) - 1
    if k1 < k0:                 # one step (a sampled controller's period on its own grid)
        Z = np.empty((z0.shape[0], 2))
        Z[:, 0] = z0
        Z[:, 1] = step(t1 - t0) @ z0
        times = np.array([t0, t1])
        return times, _clock(Z, times)
    inner = h * np.arange(k0, k1 + 1)
    times = np.concatenate([[t0], inner, [t1]])
    z_first = step(inner[0] - t0) @ z0
    Z_in = _pw.powers(Phi, z_first, inner.size - 1)
    z_last = step(t1 - inner[-1]) @ Z_in[:, -1]
    return times, _clock(np.column_stack([z0, Z_in, z_last]), times)


def _one_step(t0: float, evs, h: float, t_end: float) -> bool:
    """The next clock event lies one output step ``h`` [s] after ``t0`` (to 1e-12 of ``h``), within
    one grid step, and before the horizon ``t_end`` [s]."""
    t_p = min(float(-e.row[-1] / e.row[-2]) for e in evs)
    k0 = math.floor(t0 / h * (1 + 1e-12)) + 1
    k1 = math.ceil(t_p / h * (1 - 1e-12)) - 1
    return t_p < t_end and k1 < k0 and abs((t_p - t0) - h) <= _PERIOD_SLACK * h


#: A sample period may differ from the output step ``h`` by this much of it (``k T - (k-1) T`` is not
#: ``T`` in floating point: at t = 0.5 s and T = 50 us they differ by 2e-12 of T); the rest of the
#: step is taken by a Taylor series (:func:`_clock_steps`), so the flow stays exact to round-off.
_PERIOD_SLACK = 1e-9


def _next_clock(evs) -> tuple[float, str]:
    """``(t, name)`` of the earliest of clock events ``evs`` (the first in their order at a tie)."""
    t_p, name = math.inf, None
    for e in evs:
        t = float(-e.row[-1] / e.row[-2])
        if t < t_p:
            t_p, name = t, e.name
    return t_p, name


def _clock_steps(view, M, mode, evs, z, t0, t_end, h, phis, pieces, events):
    """A clock-only mode from sample to sample: each period one product with ``expm(M h)``.

    The same pieces and events as the engine's general loop gives a clock-only mode (a piece
    per period, the event applied at its instant; clock events trip no chattering guard), in
    fewer steps.  It returns when the horizon is reached, the run stops or blows up, or a
    sample leaves a mode that is not clock-only in ``M`` with one-step periods:
    ``(mode, z, t0, end, came_from)``, ``end`` the run's status if it ended, else None, and
    ``came_from`` the mode before the last event and its name (for :func:`_settle`).

    Each period costs one pass over the next mode's events (their instant), one to three
    products with 13-by-13 matrices, and the system's ``apply``.  A system that has the optional
    ``clock_periods`` (module docstring) runs whole stretches of exact periods itself, and this
    loop takes only the periods it leaves (one not exactly ``h`` long, or a blow-up).
    """
    key = id(M)
    if key not in phis or phis[key][0] is not M:
        phis[key] = (M, expm(M * h))
    Phi = phis[key][1]
    norm = _norm(M)
    t_p, name = _next_clock(evs)
    periods = getattr(view.system, "clock_periods", None)
    done = []                       # (t0, t1, z0, z1, mode) per period: built into pieces at the end
    try:
        with np.errstate(over="ignore", invalid="ignore"):
            while True:
                got = periods(Phi, z, mode, h, t_end) if periods is not None and not isinstance(mode, Sliding) \
                    else None
                if got is not None:
                    t, pre, post, after, name, stop = got
                    _period_pieces(M, done, pieces)
                    done = []
                    _block_pieces(M, z, t0, t, pre, post, mode, after, name, pieces, events)
                    before = after[-2] if len(after) > 1 else mode
                    mode, z, t0 = after[-1], post[:, -1].copy(), float(t[-1])
                else:
                    d = (t_p - t0) - h
                    if abs(d) <= 2.0 * math.ulp(t_p):
                        # the instants k h and (k-1) h are one period apart: d is their round-off, and
                        # the flow over the exact period is expm(M h) itself
                        z1 = Phi @ z
                    elif norm * abs(d) <= 1e-5:                 # two terms: the third is below round-off
                        Mz = M @ z
                        z1 = Phi @ (z + d * (Mz + (0.5 * d) * (M @ Mz)))
                    else:
                        z1 = Phi @ _taylor(M, z, d)
                    z1[-2] = t_p
                    done.append((t0, t_p, z, z1.copy(), mode))
                    inner = z1[:-2].tolist()
                    total = sum(inner)                          # NaN if any is (max and min may skip one)
                    if not (max(inner) < 1e12 and min(inner) > -1e12 and total == total):
                        return mode, z1, t_p, "unstable", None
                    before = mode
                    mode, stop = view.apply(name, t_p, z1, mode)  # in place: the period's end is kept in done
                    events.append((t_p, name, mode))
                    z, t0 = z1, t_p
                if stop:
                    return mode, z, t0, "stopped", None
                if view.matrix(mode) is not M:
                    return mode, z, t0, None, (before, name)
                evs = view.events(mode)
                if not evs or not all(e.clock for e in evs):
                    return mode, z, t0, None, (before, name)
                t_p, name = _next_clock(evs)
                # as _one_step: the next sample one output step on, no grid point between, before the horizon
                if not (t_p < t_end and abs((t_p - t0) - h) <= _PERIOD_SLACK * h
                        and math.ceil(t_p / h * (1 - 1e-12)) - 1 < math.floor(t0 / h * (1 + 1e-12)) + 1):
                    return mode, z, t0, None, (before, name)
    finally:
        _period_pieces(M, done, pieces)


def _period_pieces(M, done, pieces) -> None:
    """Append one two-sample :class:`Piece` per period of ``done``, ``(t0, t1, z0, z1, mode)``, all
    built at once (each piece's arrays are views into two arrays of every period)."""
    if not done:
        return
    m, n = len(done), done[0][2].shape[0]
    T = np.array([(a, b) for a, b, _, _, _ in done])
    Z = np.empty((m, n, 2))
    Z[:, :, 0] = [p[2] for p in done]
    Z[:, :, 1] = [p[3] for p in done]
    Z[:, -2, :] = T                 # t' = 1: the time coordinate is the instants themselves
    pieces.extend(map(Piece, [M] * m, T, Z, [p[4] for p in done]))


def _block_pieces(M, z0, t0, t, pre, post, mode, after, name, pieces, events) -> None:
    """Append a system's ``clock_periods`` as one :class:`Periods` to the pieces and to the events:
    the periods from ``(t0, z0)`` in ``mode`` to the samples ``name`` at ``t`` (m,), the states
    ``pre`` before and ``post`` after each (N, m), ``after`` the mode after each."""
    m = t.size
    times = np.empty(m + 1)
    times[0], times[1:] = t0, t
    Z = np.empty((z0.shape[0], m + 1))
    Z[:, 0], Z[:, 1:] = z0, pre
    starts = np.empty_like(pre)
    starts[:, 0], starts[:, 1:] = z0, post[:, :-1]
    Z[-2], starts[-2] = times, times[:-1]
    stretch = Periods(M, times, Z, starts, mode, after, name)
    pieces.append(stretch)
    events.append(stretch)


def _candidates(M, Z, evs, on, floors, early) -> np.ndarray:
    """Which events :func:`piecewise.locate` could find in this chunk, all rows at once.

    The same screening ``locate`` does for one row (a sample beyond, a turn
    toward the surface that may reach it, an excursion right after the switch,
    a start beyond the surface), vectorised: the others are skipped.
    """
    R, RM = _event_rows(M, evs)
    G = R @ Z
    D = RM @ Z
    need = (~on & (G[:, 0] > 0)) | (G[:, 1:] > floors[:, 1:]).any(axis=1)
    if Z.shape[1] > 1:          # a one-step chunk too (a sampled drive's period): its step is a first one
        toward = D > 0
        e, j = np.nonzero(toward[:, :-1] & ~toward[:, 1:])    # the turns toward the surface, few
        if e.size:
            dts = Z[-2, j + 1] - Z[-2, j]
            reach = np.minimum(G[e, j] + D[e, j] * dts, G[e, j + 1] - D[e, j + 1] * dts)
            hit = (j < 2) | (reach > np.maximum(floors[e, j], floors[e, j + 1]))
            need[e[hit]] = True
    else:
        need |= True
    if early is not None and early[0].size:
        need |= (~on) & ((R @ early[1]) > 0).any(axis=1)
    return need


_ROWS: dict = {}


def _event_rows(M, evs) -> tuple:
    """``(R, R M)``: the oriented rows ``direction * row`` of the events ``evs`` stacked, and their
    derivative rows under ``M``; kept per list of events and matrix (a mode's chunks share both)."""
    key = (id(M),) + tuple(id(e) for e in evs)
    hit = _ROWS.get(key)
    if hit is not None and hit[0] is M and all(a is b for a, b in zip(hit[1], evs)):
        return hit[2]
    R = np.array([e.direction * e.row for e in evs])
    out = (R, R @ M)
    if len(_ROWS) > 512:
        _ROWS.clear()
    _ROWS[key] = (M, list(evs), out)
    return out


def _sample_floors(evs, floors, Z, aZ=None):
    """``(events, samples)``: each sample's round-off level of each event function, the larger of
    the floor it started on its surface with and :func:`_floor` there (0 for one not on its
    surface).  ``aZ`` is ``|Z|``, if the caller has it."""
    fl = np.zeros((len(evs), Z.shape[1]))
    for i, e in enumerate(evs):
        if e.name in floors:
            aZ = np.abs(Z) if aZ is None else aZ
            fl[i] = np.maximum(floors[e.name], _floor(e.row, aZ))
    return fl


def _beyond_sample(M, evs, floors, Z, aZ):
    """The first output sample (index >= 1) of a chunk where an event function lies beyond its
    surface, as :func:`_first_event` judges a sample (above its round-off floor), or None.
    ``aZ`` is ``|Z|``."""
    evs = [e for e in evs if not e.clock]
    if not evs:
        return None
    beyond = ((_event_rows(M, evs)[0] @ Z)[:, 1:] > _sample_floors(evs, floors, Z, aZ)[:, 1:]).any(axis=0)
    return int(np.argmax(beyond)) + 1 if beyond.any() else None


def _first_event(M, tgrid, Z, evs, floors, entered, early, flows=None):
    """The earliest event of a chunk: ``(t, k, tau, name)`` or None.  ``flows``
    receives the steps' flows (:func:`piecewise.locate`), by event name."""
    clock = None
    for ev in evs:
        if ev.clock:
            t_p = -ev.row[-1] / ev.row[-2]
            if t_p <= tgrid[-1] and (clock is None or t_p < clock[0]):
                k = min(max(int(np.searchsorted(tgrid, t_p, side="left")), 1), len(tgrid) - 1)
                clock = (t_p, k, max(0.0, t_p - tgrid[k - 1]), ev.name)
    evs = [e for e in evs if not e.clock]
    if not evs:
        return clock
    on = np.array([entered and e.name in floors for e in evs])
    fl = _sample_floors(evs, floors, Z)                    # (events, samples): each sample's round-off
    need = _candidates(M, Z, evs, on, fl, early)
    keep = [i for i in range(len(evs)) if need[i]]
    if not keep:
        return clock
    evs = [evs[i] for i in keep]
    on, fl = on[keep], fl[keep]
    first, t_first = _pw.first_beyond(tgrid, Z, [(e.name, e.row, e.direction) for e in evs], fl)
    best = clock
    for idx in np.argsort(first, kind="stable"):
        ev = evs[idx]
        limit = t_first if best is None else min(best[0], t_first)
        mine = {} if flows is not None else None
        hit = _pw.locate(M, tgrid, Z, ev.row, ev.direction, bool(on[idx]), concave_filter=ev.smooth,
                         t_limit=limit, early=early, floor=fl[idx], flows=mine)
        if mine:
            flows[ev.name] = mine
        if hit is not None and (best is None or tgrid[hit[0] - 1] + hit[1] < best[0]):
            best = (tgrid[hit[0] - 1] + hit[1], hit[0], hit[1], ev.name)
    return best


_SLOWEST: dict = {}


def _slowest(M) -> float:
    """The slowest time constant [s] of a mode's dynamics, ``1/min |lambda|`` over its
    eigenvalues that do not vanish (kept per matrix)."""
    hit = _SLOWEST.get(id(M))
    if hit is not None and hit[0] is M:
        return hit[1]
    n = M.shape[0] - 2
    lam = np.abs(_pw.eigenvalues(M[:n, :n]))
    lam = lam[lam > 1e-9 * max(1.0, float(lam.max(initial=0.0)))]
    tau = 1.0 / float(lam.min()) if lam.size else math.inf
    if len(_SLOWEST) > 512:
        _SLOWEST.clear()
    _SLOWEST[id(M)] = (M, tau)
    return tau


_FINE: dict = {}


def _fine(M) -> float:
    """The mode's fine step [s] (:func:`piecewise.fine_step` of its dynamics, without the clock
    coordinates): an eighth of the period of its fastest non-stiff oscillation (kept per matrix)."""
    hit = _FINE.get(id(M))
    if hit is not None and hit[0] is M:
        return hit[1]
    n = M.shape[0] - 2
    hf = _pw.fine_step(M[:n, :n])
    if len(_FINE) > 512:
        _FINE.clear()
    _FINE[id(M)] = (M, hf)
    return hf


def _event_grid(M, tgrid, Z, h: float, hf: float):
    """The chunk's samples with sub-samples, so that no step of the event search is longer than
    the mode's fine step ``hf`` [s].

    The screening of :func:`piecewise.locate` (a sample beyond, a turn toward the surface) sees
    one extremum of a guard per step at most only on steps up to ``hf``; on the output grid ``h``
    alone, an excursion into a limit and back within one step would be missed, and the events of
    a run would depend on how many samples were asked for.  Exact: the sub-states are powers of
    ``expm(M h/m)`` (``m = ceil(h / hf)``), kept per matrix, applied to the step's start; a
    shorter step (the chunk's first and last) takes as many of them as fit inside it.
    """
    m = math.ceil(h / hf - 1e-9) if math.isfinite(hf) else 1
    if m <= 1:
        return tgrid, Z
    sub = h / m
    dts = np.diff(tgrid)
    count = np.minimum(np.ceil(dts / sub * (1 - 1e-9)).astype(int) - 1, m - 1)    # inner points per step
    if not (count > 0).any():
        return tgrid, Z
    P = _pw._sub_powers(M, sub, m)                                  # (m-1, N, N): j = 1 .. m-1
    N, K = Z.shape
    # every step's m-1 sub-states in one product, laid out sample, sub-states, sample, ...; the
    # shorter steps (the chunk's first and last) then keep as many as fit inside them
    Zs = (P.reshape((m - 1) * N, N) @ Z[:, :-1]).reshape(m - 1, N, K - 1)
    if K >= 3 and (count[1:-1] == m - 1).all() and count[0] >= 0 and count[-1] >= 0:
        # the usual chunk: only its first and last steps are short; the steps between are laid
        # out as one strided block (sample, its m-1 sub-states, next sample, ...)
        c0, cl, n_mid = int(count[0]), int(count[-1]), K - 3
        a = 1 + c0
        b = a + n_mid * m
        tf = np.empty(b + cl + 2)
        Zf = np.empty((N, tf.size))
        tf[0], Zf[:, 0] = tgrid[0], Z[:, 0]
        tf[1:a], Zf[:, 1:a] = tgrid[0] + sub * np.arange(1, c0 + 1), Zs[:c0, :, 0].T
        tf[a:b] = (tgrid[1:K - 2, None] + sub * np.arange(m)[None, :]).ravel()
        V = Zf[:, a:b].reshape(N, n_mid, m)
        V[:, :, 0] = Z[:, 1:K - 2]
        V[:, :, 1:] = Zs[:, :, 1:K - 2].transpose(1, 2, 0)
        tf[b], Zf[:, b] = tgrid[K - 2], Z[:, K - 2]
        tf[b + 1:b + 1 + cl], Zf[:, b + 1:b + 1 + cl] = tgrid[K - 2] + sub * np.arange(1, cl + 1), Zs[:cl, :, K - 2].T
        tf[-1], Zf[:, -1] = tgrid[-1], Z[:, -1]
        return tf, _clock(Zf, tf)
    blocks = np.empty((N, K - 1, m))
    blocks[:, :, 0] = Z[:, :-1]
    blocks[:, :, 1:] = Zs.transpose(1, 2, 0)
    tb = np.empty((K - 1, m))
    tb[:, 0] = tgrid[:-1]
    tb[:, 1:] = tgrid[:-1, None] + sub * np.arange(1, m)[None, :]
    keep = np.arange(m)[None, :] <= count[:, None]                 # the sample and its count sub-states
    tf = np.append(tb[keep], tgrid[-1])
    Zf = np.empty((N, tf.size))
    Zf[:, :-1] = blocks[:, keep]
    Zf[:, -1] = Z[:, -1]
    return tf, _clock(Zf, tf)


def _at_rest(M, z, zmax) -> bool:
    """The state is an equilibrium of its mode to round-off: over the mode's slowest time
    constant, each rate ``(M z)_i`` (but the clock's) moves its state by less than
    ``_REST_TOL`` of the largest magnitude ``zmax_i`` that state has had in the run.  Then
    nothing moves, no event function can reach its surface, and the state holds, to that
    level, until the next clock event (a stalled drive, a brake that has stopped the
    spindle)."""
    n = M.shape[0] - 2
    tau = _slowest(M)
    if not math.isfinite(tau):
        return False
    return bool(np.all(np.abs(M[:n] @ z) * tau <= _REST_TOL * zmax[:n]))


def _add(pieces: list, piece: Piece, entered: bool) -> None:
    """Append a chunk: one piece per stay in a mode (a chunk that continues the mode extends
    the piece before it), so that the read-outs refine the start of a mode only where it starts."""
    last = pieces[-1] if pieces else None
    if entered or last is None or isinstance(last, Periods) or last.M is not piece.M or last.t[-1] != piece.t[0]:
        pieces.append(piece)
        return
    pieces[-1] = Piece(piece.M, np.concatenate([last.t, piece.t[1:]]),
                       np.concatenate([last.Z, piece.Z[:, 1:]], axis=1), piece.mode)


def run(system, z0, mode, t_end: float, h: float, method: str = "exact",
        rtol: float = 1e-10, atol: float = 1e-12, describe: str = "hybrid run"):
    """Run ``system`` from ``(z0[-2], z0)`` in ``mode`` until it stops or ``t_end``.

    Parameters
    ----------
    system : object
        A piecewise-linear hybrid system (the protocol of the module docstring).
    z0 : (N,) ndarray
        Initial augmented state ``[x, t, 1]``.
    mode : hashable
        Initial mode; the engine settles it by the dynamics first.
    t_end : float
        Horizon [s].
    h : float
        Output grid step [s]; events, extrema and crossings do not depend on it.
    method : str
        ``"exact"`` or a ``solve_ivp`` method for the reference.
    rtol, atol : float
        Relative [-] and absolute [the states' SI units] tolerances of a ``solve_ivp`` method.
    describe : str
        The run's name in messages.

    Returns
    -------
    (pieces, events, status)
        The exact pieces (:class:`Piece`), the events ``(t, name,
        mode_after)``, and ``"stopped"``, ``"horizon"``, ``"unstable"`` or a
        chattering guard's text.
    """
    view = _view(system)
    z = np.asarray(z0, dtype=float).copy()
    t0 = float(z[-2])
    pieces, events = [], []
    switches = []           # the events the chattering guards judge: all but the clock's (a sampled
                            # drive's 20 kHz clock is no chattering)
    status = "horizon"
    wall0 = _time.perf_counter()
    phis = {}
    start = mode
    mode, floors, stop, status_g = _settle(view, mode, t0, z, events, t_end, switches=switches)
    if stop or status_g is not None:            # done at the start: one sample, the initial state
        m0 = mode if not stop else start
        return [Piece(view.matrix(m0), np.array([t0]), z[:, None].copy(), m0)], events, \
            ("stopped" if stop else status_g)
    entered = True
    window = FIRST_WINDOW
    zmax = np.abs(z)
    while t0 < t_end * (1 - 1e-12):
        if _time.perf_counter() - wall0 > WALL_LIMIT:      # every pass, events or none: a safety net
            raise SimulationError(
                f"{describe}: the exact solver ran for more than {WALL_LIMIT:g} s of wall time at "
                f"t = {t0:.6g} s without tripping a chattering guard; this is a bug, please report it")
        M = view.matrix(mode)
        evs = view.events(mode)
        if method == "exact" and not entered and _at_rest(M, z, zmax):
            # nothing moves, so no event function does: the state holds until the next clock event
            t1 = min([t_end] + [float(-e.row[-1] / e.row[-2]) for e in evs if e.clock
                                and -e.row[-1] / e.row[-2] > t0])
            z1 = z.copy()
            z1[-2] = t1
            pieces.append(Piece(M, np.array([t0, t1]), np.column_stack([z, z1]), mode, rest=True))
            z, t0 = z1, t1
            entered = True                      # the clock event at t1 (if any) is found at once
            continue
        if method == "exact" and entered and evs and all(e.clock for e in evs) and _one_step(t0, evs, h, t_end):
            # a sampled controller, sample to sample, while it stays clock-only in this matrix
            mode, z, t0, end, came = _clock_steps(view, M, mode, evs, z, t0, t_end, h, phis, pieces, events)
            if end is not None:
                status = end
                break
            window = FIRST_WINDOW
            mode, floors, stop, g = _settle(view, mode, t0, z, events, t_end, came_from=came, switches=switches)
            if stop or g is not None:
                status = "stopped" if stop else g
                break
            continue
        if method == "exact" and evs and all(e.clock for e in evs):
            # only clock events (a sampled controller's period): the mode runs to the next one, no search
            t_p = min(float(-e.row[-1] / e.row[-2]) for e in evs)
            t1 = min(t_p, t_end)
            with np.errstate(over="ignore", invalid="ignore"):
                tgrid, Z = _piece(M, z, t0, t1, h, phis)
            if not np.abs(Z[:-2]).max() < 1e12:            # NaN compares False too
                finite = np.all(np.isfinite(Z), axis=0) & (np.max(np.abs(Z[:-2]), axis=0) < 1e12)
                K = max(1, int(np.argmin(finite)) - 1)
                _add(pieces, Piece(M, tgrid[: K + 1], Z[:, : K + 1], mode), entered)
                status = "unstable"
                break
            _add(pieces, Piece(M, tgrid, Z, mode), entered)
            entered = False
            if t1 < t_p:
                z, t0 = Z[:, -1], t1
                continue
            te, name = t_p, next(e.name for e in evs if float(-e.row[-1] / e.row[-2]) == t_p)
            ze = Z[:, -1].copy()
            ze[-2] = te
        elif method == "exact":
            t1 = min(h * (math.floor(t0 / h * (1 + 1e-12)) + window), t_end)    # on the output grid
            clocks = [float(-e.row[-1] / e.row[-2]) for e in evs if e.clock]
            if clocks and t0 < min(clocks) < t1:
                # a clock event comes first (a sampled controller's next sample): solve up to the grid
                # point at or after it only, and at least one grid step (a clock a hair past the grid
                # point the chunk starts on must not make an empty chunk)
                t1 = max(h * math.ceil(min(clocks) / h * (1 - 1e-12)), h * (math.floor(t0 / h * (1 + 1e-12)) + 1))
            if not t1 > t0:
                raise SimulationError(f"{describe}: the exact solver made no progress at t = {t0!r} s "
                                      f"(a chunk up to {t1!r} s); this is a bug, please report it")
            window = min(2 * window, WINDOW)
            with np.errstate(over="ignore", invalid="ignore"):
                tgrid, Z = _piece(M, z, t0, t1, h, phis)
            A = np.abs(Z)
            finite = A[:-2].max(axis=0) < 1e12     # NaN and inf fail it too (t and 1 are finite)
            blown = not finite.all()
            if not blown:
                zmax = np.maximum(zmax, A.max(axis=1))
            if blown:            # an unstable mode: look for an event before it blows up
                K = max(1, int(np.argmin(finite)) - 1)
                tgrid, Z, t1 = tgrid[: K + 1], Z[:, : K + 1], float(tgrid[K])
            # The search looks no further than the first output sample where an event function is
            # beyond its surface: the event lies at or before it.  Should that search find nothing
            # (a sample judged beyond at its round-off), the whole chunk is searched.
            spans = [(tgrid, Z)]
            kb = _beyond_sample(M, evs, floors, Z, A) if evs and not blown and len(tgrid) > 2 else None
            if kb is not None and kb < len(tgrid) - 1:
                spans.insert(0, (tgrid[:kb + 1], Z[:, :kb + 1]))
            for tg_c, Z_c in spans:
                # the search's grid: the output grid, with sub-samples where its steps are longer
                # than the mode's fine step (events do not depend on the number of samples)
                tg_e, Z_e = _event_grid(M, tg_c, Z_c, h, _fine(M)) if evs and len(tg_c) > 1 else (tg_c, Z_c)
                if entered and len(tg_e) > 1 and tg_e[1] > tg_e[0]:
                    dt0 = float(tg_e[1] - tg_e[0])
                    early = _pw.log_points(M, Z_e[:, 0], dt0, levels=_pw.log_levels(M, dt0), anchor=20)
                else:                       # a chunk that continues a mode: no switch to resolve
                    early = (np.empty(0), np.empty((Z.shape[0], 0)))
                flows: dict = {}
                best = _first_event(M, tg_e, Z_e, evs, floors, entered, early, flows) if evs else None
                if best is not None:
                    break
            if best is None:
                _add(pieces, Piece(M, tgrid, Z, mode), entered)
                entered = False
                z, t0 = Z[:, -1], float(t1)
                if blown:
                    status = "unstable"
                    break
                continue
            te, k, tau, name = best
            fl = flows.get(name, {}).get(k)         # the located event's own Newton points
            if fl is None and te == tg_e[k]:        # on a grid instant (a clock's sample): the chunk has it
                ze = Z_e[:, k].copy()
            else:
                ze = (fl(tau) if fl is not None else expm(M * tau) @ Z_e[:, k - 1]).copy()
            ze[-2] = te
            if tg_e is not tg_c:                    # the piece keeps the output grid's samples before te
                k = max(1, int(np.searchsorted(tgrid, te, side="left")))
            _add(pieces, Piece(M, np.append(tgrid[:k], te), np.column_stack([Z[:, :k], ze]), mode), entered)
            entered = False
        else:
            te, ze, name, piece = _ivp_piece(M, z, t0, t_end, h, evs, floors, method, rtol, atol)
            pieces.append(Piece(M, piece[0], piece[1], mode))
            if name is None:
                z, t0 = ze, te
                continue
        before = mode
        clock = any(e.clock and e.name == name for e in evs)
        mode, stop = view.apply(name, float(te), ze, mode)
        events.append((float(te), name, mode))
        if not clock:
            switches.append(events[-1])
        z, t0 = ze, float(te)
        if stop:
            status = "stopped"
            break
        g = None if clock else guard(switches, t_end)      # a clock event leaves the switches as they were
        if g is not None:
            status = g
            break
        mode, floors, stop, g = _settle(view, mode, t0, z, events, t_end, came_from=(before, name),
                                        switches=switches)
        if stop:
            status = "stopped"
            break
        if g is not None:
            status = g
            break
        entered = True
        window = FIRST_WINDOW
    return _lazy(pieces, Periods.pieces), _lazy(events, Periods.events), status


def _ivp_piece(M, z, t0, t_end, h, evs, floors, method, rtol, atol):
    """One mode by ``solve_ivp``: ``(t_event, z_event, name, (times, Z))``.

    The mode is the one the engine settled (no event leaves at its start).
    An event function that starts on its surface moving inward is left out
    for the first nanosecond, so that the solver's own event finder does not
    find the surface it starts on.
    """
    from scipy.integrate import solve_ivp

    def solve(ta, tb, za, active):
        fns = []
        for ev in active:
            fn = (lambda t, y, row=ev.row: float(row @ y))
            fn.terminal = True
            fn.direction = float(ev.direction)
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
    off_surface = [e for e in evs if e.name not in floors]
    if len(off_surface) < len(evs):
        tb = min(t_end, t0 + 1e-9)
        sol, t_hit, hit, z_hit = solve(ta, tb, za, off_surface)
        segments.append((ta, t_hit, sol))
        ta, za = t_hit, z_hit
        if hit is not None:
            return _ivp_samples(t0, t_hit, z, z_hit, h, segments, hit.name)
    if ta < t_end:
        sol, t_hit, hit, z_hit = solve(ta, t_end, za, list(evs))
        segments.append((ta, t_hit, sol))
        return _ivp_samples(t0, t_hit, z, z_hit, h, segments, None if hit is None else hit.name)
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


# -- the one result type ----------------------------------------------------------------------
class _Signals(Mapping):
    """The named signals of an exact run, each computed from the pieces when first asked for."""

    def __init__(self, system, parts):
        self._system, self._parts, self._done = system, parts, {}
        self._names = tuple(rows_of(system, parts[0][0])) if parts else ()
        self._groups = None

    def _grouped(self):
        """``[(rows, Z), ...]``: runs of consecutive parts whose modes share one rows dict (a sampled
        drive's thousands of periods), their samples side by side, so that a signal is one product per run."""
        if self._groups is None:
            groups, run_rows, run = [], None, []
            for mode, Zk in self._parts:
                rows = rows_of(self._system, mode)
                if rows is not run_rows and run:
                    groups.append((run_rows, run[0] if len(run) == 1 else np.concatenate(run, axis=1)))
                    run = []
                run_rows = rows
                run.append(Zk)
            if run:
                groups.append((run_rows, run[0] if len(run) == 1 else np.concatenate(run, axis=1)))
            self._groups = groups
        return self._groups

    def __getitem__(self, name):
        if name not in self._done:
            if name not in self._names:
                raise KeyError(name)
            self._done[name] = np.concatenate([rows[name] @ Zg for rows, Zg in self._grouped()])
        return self._done[name]

    def __setitem__(self, name, values):
        """Add a derived signal (e.g. the stress of a stress view), sampled like the others."""
        self._done[name] = values
        if name not in self._names:
            self._names += (name,)

    def __iter__(self):
        return iter(self._names)

    def __contains__(self, name):
        return name in self._names or name in self._done       # without computing the signal

    def __len__(self):
        return len(self._names)


def assemble(system, pieces):
    """``(t, Z, signals)`` of the pieces (each piece's first sample repeats the one before and is dropped).

    Parameters
    ----------
    system : object
        The hybrid system the pieces come from.
    pieces : list of Piece
        The pieces of :func:`run`, in order.  A :class:`Periods` stretch joins in one step, as
        one piece would: its ``t`` and ``Z`` are its pieces' samples joined, and its periods
        share the signal rows of its first ``mode``.
    """
    pieces = pieces._raw if isinstance(pieces, _Lazy) else pieces
    t_all, parts = [], []
    last_t = -np.inf
    for p in pieces:
        t = p.t
        if t[0] > last_t:                               # a piece's times rise: keep those after last_t
            k = 0
        elif t.size > 1 and t[1] > last_t:              # the common case: the first repeats the last kept
            k = 1
        elif t[-1] > last_t:
            k = int(np.searchsorted(t, last_t, side="right"))
        else:
            continue
        t_all.append(t[k:] if k else t)
        parts.append((p.mode, p.Z[:, k:] if k else p.Z))
        last_t = max(last_t, float(t[-1]))
    Z = np.concatenate([Zk for _, Zk in parts], axis=1)
    return np.concatenate(t_all), Z, _Signals(system, parts)


def _state_at(p: Piece, t: float):
    """The state of the piece ``p`` at ``t`` [s] (inside it), from the sample at or before ``t`` by
    ``expm``; on a sample (an event's instant, the run's end) the sample itself, as ``expm`` of the
    zero matrix is the identity exactly."""
    k = max(0, int(np.searchsorted(p.t, t, side="right")) - 1)
    return p.Z[:, k] if t == p.t[k] else expm(p.M * (t - p.t[k])) @ p.Z[:, k]


@dataclass
class SimResult:
    """A simulated time series with named signals, one type for every system.

    Index it by name: ``res["current"]``, ``res["speed_out"]``, ... All in SI.
    ``status`` is ``"ok"``, ``"target reached"``,
    ``"did not reach the target torque within t_max"``, ``"unstable"``, one
    of the chattering guards of :data:`GUARDS`, or ``"controller idle ..."``;
    ``flags`` lists everything worth a warning (empty for a clean run).
    ``events`` are ``(t, name, mode_after)``.

    For the exact engine, :meth:`extremum`, :meth:`crossings` and :meth:`at`
    work on the closed form of every piece.  For a ``solve_ivp`` reference
    they fall back to the samples (use a fine output grid there).
    """

    t: np.ndarray
    x: np.ndarray
    signals_: Mapping
    status: str
    flags: list
    events: list
    method: str
    stop_time: float | None = None
    loop: Any = None
    pieces: list = field(default_factory=list, repr=False)

    def __getitem__(self, name):
        return self.signals_[name]

    @property
    def kind(self) -> Status:
        """The kind of :attr:`status` (:func:`status_kind`)."""
        return status_kind(self.status)

    def __contains__(self, name):
        return name in self.signals_

    @property
    def ok(self) -> bool:
        """The run ended normally and nothing is flagged."""
        return self.status in ("ok", "target reached") and not self.flags

    @property
    def final(self) -> dict:
        """Value of each signal at the last instant."""
        return {k: float(self.signals_[k][-1]) for k in self.signals_}

    # -- exact read-outs ----------------------------------------------------
    def _row(self, signal, piece: Piece):
        rows = rows_of(self.loop, piece.mode)
        return signal(rows) if callable(signal) else rows[signal]

    def _h_max(self) -> float:
        if not hasattr(self, "_hmax"):
            M = self.loop.reference_matrix()
            n = M.shape[0] - 2
            self._hmax = _pw.fine_step(M[:n, :n])
        return self._hmax

    def _pieces_in(self, t_from, t_to, cut: bool = False):
        """The pieces that overlap ``[t_from, t_to]``; ``cut``: each cut to the span exactly
        (:meth:`_cut`)."""
        for p in self.pieces:
            if p.t[-1] < t_from or p.t[0] > t_to:
                continue
            yield self._cut(p, t_from, t_to) if cut else p

    def _cut(self, p: Piece, t_from: float, t_to: float) -> Piece:
        """The piece ``p`` cut to exactly ``[t_from, t_to]``: its samples inside, and at each end
        that falls inside the piece the state there from the closed form (one ``expm`` from the
        sample before).  A read-out over the last moments of a run then neither refines the whole
        long piece they end (a tightening's reported torque, inside a piece of 4623 steps) nor
        looks before the span, and it does not depend on the output grid.  A cut that starts
        within the first ``_FAST_STEPS + 1`` steps of the piece, where the switch's fast modes
        may still ring, is refined as if it started on a switch; the cut pieces are kept, so that
        their refinements are too."""
        t = p.t
        if t[0] >= t_from and t[-1] <= t_to:              # inside the span: nothing to cut
            return p
        a, b = max(float(t_from), float(t[0])), min(float(t_to), float(t[-1]))
        cuts = self.__dict__.setdefault("_cuts", {})
        key = (id(p), a, b)
        hit = cuts.get(key)
        if hit is not None and hit[0] is p:
            return hit[1]
        k0 = int(np.searchsorted(t, a, side="right")) - 1     # the last sample at or before a
        k1 = int(np.searchsorted(t, b, side="left"))          # the first sample at or after b
        if a == b:
            times, Z = np.array([a]), _state_at(p, a)[:, None].copy()
        else:
            times = np.concatenate([[a], t[k0 + 1:k1], [b]])
            Z = np.column_stack([_state_at(p, a), p.Z[:, k0 + 1:k1], _state_at(p, b)])
        _clock(Z, times)
        cut = Piece(p.M, times, Z, p.mode, p.rest)
        cuts[key] = (p, cut)
        if k0 > _pw._FAST_STEPS + 1:    # it starts inside the piece, far from the switch
            self.__dict__.setdefault("_inside", {})[id(cut)] = cut
        return cut

    def _refined(self, piece: Piece):
        """The piece's samples refined for exact read-outs, computed once per piece."""
        cache = self.__dict__.setdefault("_refined_cache", {})
        key = id(piece)
        if key not in cache:
            # the finer of the loop's fine step and the piece's own mode's (a limit's mode may
            # oscillate faster than the reference mode)
            h = min(self._h_max(), _fine(piece.M))
            inside = self.__dict__.get("_inside", {}).get(id(piece)) is piece
            cache[key] = (piece.t, piece.Z) if piece.rest else _pw.refine(piece.M, piece.t, piece.Z, h,
                                                                         switch=not inside)
        return cache[key]

    def _refine_together(self, pieces) -> None:
        """Refine the one-step pieces of one matrix and one step length in one product (a sampled
        run's periods), as :func:`piecewise.refine` does one at a time; keep them in the cache."""
        cache = self.__dict__.setdefault("_refined_cache", {})
        by_step: dict = {}
        for p in pieces:
            if id(p) not in cache and not p.rest and p.t.size == 2 and p.t[1] > p.t[0]:
                by_step.setdefault(_pw._step_key(float(p.t[1] - p.t[0])), []).append(p)
        for dt, group in by_step.items():
            if len(group) < 2:
                continue
            for p, tf_zf in zip(group, _pw.refine_one_steps(group[0].M, dt, [p.t for p in group],
                                                            [p.Z for p in group])):
                cache[id(p)] = tf_zf

    def _bounds(self, pieces, rows):
        """``(hi, lo)``: for each piece, bounds of ``row @ z`` over it (arrays, one entry a piece).

        From the piece's refined samples and the tangent reach of each step (the bound by which
        :func:`piecewise.extrema` prunes its steps), taken twice, plus 1e-9 of the signal's size:
        the exact extremum of a piece lies within.
        The pieces of one matrix and one row are bounded together, in a few array operations.
        The bounds are kept per pieces and rows: a signal's maximum, minimum and crossings of
        several levels share them.
        """
        keys = tuple(row.tobytes() for row in rows)
        known = self.__dict__.setdefault("_bounds_cache", {})
        hit = known.get((tuple(map(id, pieces)), keys))
        if hit is not None and all(a is b for a, b in zip(hit[0], pieces)):
            return hit[1], hit[2]
        hi, lo = np.empty(len(pieces)), np.empty(len(pieces))
        groups: dict = {}
        for i, (p, key) in enumerate(zip(pieces, keys)):
            groups.setdefault((id(p.M), key), []).append(i)
        stacked = self.__dict__.setdefault("_stacked_cache", {})
        for idx in groups.values():
            M, row = pieces[idx[0]].M, rows[idx[0]]
            key = tuple(id(pieces[i]) for i in idx)
            hit = stacked.get(key)
            if hit is None:             # the refined samples side by side: the same for every signal
                self._refine_together([pieces[i] for i in idx])
                parts = [self._refined(pieces[i]) for i in idx]
                sizes = np.array([tf.size for tf, _ in parts])
                starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
                tc = np.concatenate([tf for tf, _ in parts])
                Zc = np.concatenate([Zf for _, Zf in parts], axis=1)
                if len(stacked) > 64:
                    stacked.clear()
                hit = stacked[key] = (sizes, starts, tc, Zc)
            sizes, starts, tc, Zc = hit
            G = row @ Zc
            D = np.abs((row @ M) @ Zc)
            r = np.zeros(tc.size)
            r[:-1] = _pw._tangent_reach(D[:-1], D[1:], np.diff(tc))
            r[starts + sizes - 1] = 0.0                      # no step from one piece into the next
            g_hi, g_lo = np.maximum.reduceat(G, starts), np.minimum.reduceat(G, starts)
            pad = 2.0 * np.maximum.reduceat(r, starts) + 1e-9 * np.maximum(np.abs(g_hi), np.abs(g_lo)) + 1e-300
            hi[idx], lo[idx] = g_hi + pad, g_lo - pad
        if len(known) > 64:
            known.clear()
        hi.setflags(write=False)
        lo.setflags(write=False)
        known[(tuple(map(id, pieces)), keys)] = (list(pieces), hi, lo)
        return hi, lo

    def extremum(self, signal, kind: str = "max", t_from: float = -np.inf, t_to: float = np.inf):
        """Exact extremum of a signal: ``(t, value)``.

        ``signal`` is a signal name or a function of the rows dict (a linear
        combination, e.g. ``lambda r: r["angle_motor"] - r["speed_motor"]``).
        ``kind`` is ``"max"`` or ``"min"``.  The search is restricted to
        ``[t_from, t_to]`` exactly: a piece that overlaps an end of the span is cut there, from
        its closed form.

        Parameters
        ----------
        signal : str or callable
            A signal name, or a function of the rows dict giving a linear combination of rows
            (``lambda r: r["angle_motor"] - r["speed_motor"]``).
        kind : {'max', 'min'}, optional
            Which extremum (default ``'max'``).
        t_from : float, optional
            Start of the span searched [s] (default: the run's start).
        t_to : float, optional
            End of the span searched [s] (default: the run's end).

        Returns
        -------
        tuple of float
            ``(t, value)``: the instant [s] and the value [the signal's SI unit].
        """
        if kind not in ("max", "min"):
            raise ValueError(f"extremum: kind must be 'max' or 'min', got {kind!r}")
        if not t_from <= t_to:          # NaN fails it too
            raise ValueError(f"extremum: the span [{t_from}, {t_to}] s is empty (t_from must not exceed t_to)")
        if not self.pieces:
            y = signal(self.signals_) if callable(signal) else self.signals_[signal]
            mask = (self.t >= t_from) & (self.t <= t_to)
            k = int(np.argmax(y[mask]) if kind == "max" else np.argmin(y[mask]))
            return float(self.t[mask][k]), float(y[mask][k])
        best = None
        cache = self.__dict__.setdefault("_extrema_cache", {})
        sign = 1.0 if kind == "max" else -1.0
        pieces = list(self._pieces_in(t_from, t_to, cut=True))
        keys = []
        for p in pieces:
            row = self._row(signal, p)
            keys.append((row.tobytes(), id(p), row))       # by the row itself: a function's id may be reused
        # Branch and bound over the pieces: a piece's refined samples and the tangents at them
        # bound its exact extremum; pieces are solved best bound first until no bound can beat
        # the best exact value.  The pieces left out cannot hold the extremum, so the result is
        # that of solving every piece, in time order (the same strict comparison below).
        hi, lo = self._bounds(pieces, [k[2] for k in keys])
        bound = hi if kind == "max" else -lo
        bounds = [(math.inf if keys[i][:2] in cache else float(bound[i]), i) for i in range(len(pieces))]
        bounds.sort(key=lambda b: (-b[0], b[1]))
        solved, top = [], -math.inf
        for bound, i in bounds:
            if bound < top:
                break
            p, (rk, pk, row) = pieces[i], keys[i]
            if (rk, pk) not in cache:
                cache[(rk, pk)] = _pw.extrema(p.M, p.t, p.Z, row, refined=self._refined(p))
            tx, yx, tn, yn = cache[(rk, pk)]
            top = max(top, sign * (yx if kind == "max" else yn))
            solved.append(i)
        for i in sorted(solved):
            tx, yx, tn, yn = cache[keys[i][:2]]
            t_c, y_c = (tx, yx) if kind == "max" else (tn, yn)
            if best is None or (y_c > best[1] if kind == "max" else y_c < best[1]):
                best = (t_c, y_c)
        if best is None:
            raise ValueError(f"extremum: no part of the run [{self.t[0]}, {self.t[-1]}] s lies in "
                             f"[{t_from}, {t_to}] s")
        return best

    def peak(self, signal) -> float:
        """Largest absolute value of a signal, exact.

        Parameters
        ----------
        signal : str or callable
            A signal name, or a function of the rows dict giving a linear combination of rows
            (``lambda r: r["angle_motor"] - r["speed_motor"]``).
        """
        return max(abs(self.extremum(signal, "max")[1]), abs(self.extremum(signal, "min")[1]))

    def crossings(self, signal, level: float, t_from: float = -np.inf, t_to: float = np.inf) -> list:
        """Exact instants ``(t, direction)`` where a signal crosses ``level``.

        Parameters
        ----------
        signal : str or callable
            A signal name, or a function of the rows dict giving a linear combination of rows
            (``lambda r: r["angle_motor"] - r["speed_motor"]``).
        level : float
            The level [the signal's SI unit].
        t_from, t_to : float, optional
            The span searched [s] (default: the whole run); only the pieces that overlap it are
            looked into.

        Returns
        -------
        list of (float, int)
            ``(t, direction)``: instants [s] in ``[t_from, t_to]``, sorted; direction +1 upward, -1 downward.
        """
        if not self.pieces:
            y = (signal(self.signals_) if callable(signal) else self.signals_[signal]) - level
            out = []
            for k in np.flatnonzero(y[:-1] * y[1:] < 0):
                tc = float(np.interp(0.0, [y[k], y[k + 1]] if y[k] < y[k + 1] else [y[k + 1], y[k]],
                                     [self.t[k], self.t[k + 1]] if y[k] < y[k + 1] else [self.t[k + 1], self.t[k]]))
                if t_from <= tc <= t_to:
                    out.append((tc, 1 if y[k + 1] > y[k] else -1))
            return out
        out = []
        pieces = list(self._pieces_in(t_from, t_to))
        rows = [self._row(signal, p) for p in pieces]
        hi, lo = self._bounds(pieces, rows)
        for p, row, above, below in zip(pieces, rows, lo > level, hi < level):
            if above or below:                  # the signal stays on one side of the level
                continue
            for tc, d in _pw.crossings(p.M, p.t, p.Z, row, level, refined=self._refined(p)):
                if t_from <= tc <= t_to and (not out or tc > out[-1][0] + 1e-15 * max(1.0, abs(tc))):
                    out.append((tc, d))
        return out

    def at(self, signal, t: float) -> float:
        """Exact value of a signal at time ``t`` (inside the run).

        Parameters
        ----------
        signal : str or callable
            A signal name, or a function of the rows dict giving a linear combination of rows
            (``lambda r: r["angle_motor"] - r["speed_motor"]``).
        t : float
            The instant [s], inside the run.

        Raises
        ------
        ValueError
            ``t`` lies outside the run (exact engine).
        """
        if not self.pieces:
            y = signal(self.signals_) if callable(signal) else self.signals_[signal]
            return float(np.interp(t, self.t, y))
        for p in self.pieces:
            if p.t[0] <= t <= p.t[-1]:
                return float(self._row(signal, p) @ _state_at(p, t))
        raise ValueError(f"at: t = {t} s lies outside the run [{self.t[0]}, {self.t[-1]}] s")
