"""Closed-loop simulation of the motor and drivetrain, with events.

Two solvers share one model definition (the plant matrices ``A, B, E`` and the
controller of :mod:`nutrunner_helpers.control`):

``method="exact"`` (default, used by the sliders)
    Between events the closed loop is linear: the saturation is either off or
    pinned at a limit, and the thread friction has a fixed sign.  With the
    augmented state ``z = [x, x_i, t, 1]`` each such piece is ``z' = M z``,
    solved *exactly* on a uniform grid (:mod:`nutrunner_helpers.piecewise`).
    Events (a saturation limit, a sign change of the output speed, the torque
    target) are found between grid points by root-finding on
    ``expm(M tau) z_k``.  Stiffness costs nothing here: the eigenvalue near
    -1.2e6 1/s only makes ``expm`` decay faster.  Every piece is kept in the
    result, so peaks, overshoots and crossing instants are computed from the
    closed form (:meth:`SimResult.extremum`, :meth:`SimResult.crossings`), not
    read off the samples: a coarser output grid does not change them.

``method="Radau" | "BDF" | "LSODA" | "RK45" | ...``
    ``scipy.integrate.solve_ivp`` on the nonlinear right-hand side
    :meth:`ClosedLoop.update` (written as ``update(t, x, u, params)`` like
    python-control), with a terminal event for the torque target.  Used as
    the tight-tolerance reference in the tests and the benchmark.

A result is a function of its inputs alone: nothing here reads the clock to
decide anything.  Chattering is judged from the simulated trajectory, by
three guards that each name themselves in the status:

- *Zeno*: ``_ZENO_COUNT`` switching events within ``_ZENO_SPAN * t_end`` of
  simulated time;
- *rate*: ``_RATE_WINDOW`` events at more than ``_MAX_RATE`` events per
  simulated second;
- *cap*: more than ``_MAX_EVENTS`` events in one run.

A controller that comes to rest on a voltage limit is not chattering: the
saturation switches with a hysteresis of ``_HYSTERESIS`` of the limit span
(1e-9 of 24 V is 24 nV, far below any effect on the result), so the loop
stays in the saturated mode until it really leaves it.  The only clock is a
safety net (``_WALL_LIMIT`` s): it raises :class:`SimulationError` and never
changes a result.
"""
from __future__ import annotations

import time as _time
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm

from . import piecewise as _pw
from . import screw as _screw
from .control import PIController, Reference
from .drivetrain import DrivetrainModel, drivetrain_model, gear_ratio
from .motor import motor_matrices

__all__ = ["ClosedLoop", "SimResult", "SimulationError", "simulate", "motor_speed_loop",
           "drivetrain_loop", "control_nlsys", "GUARDS"]

_MAX_EVENTS = 500       # cap: switching events in one run (a clean run has fewer than 10)
_ZENO_COUNT = 12        # Zeno: this many events ...
_ZENO_SPAN = 1e-9       # ... within this fraction of the horizon
_RATE_WINDOW = 60       # rate: this many events ...
_MAX_RATE = 2e4         # ... at more than this many events per simulated second
_HYSTERESIS = 1e-9      # of the voltage span: leave a limit only this far inside it
_WALL_LIMIT = 60.0      # s of wall time: a safety net that raises, never a result

def _guard_texts() -> dict:
    """The status text of each chattering guard, from the current limits."""
    return {
        "zeno": f"chattering (Zeno): {_ZENO_COUNT} switching events within {_ZENO_SPAN:g} of the horizon",
        "rate": f"chattering: more than {_MAX_RATE:g} switching events per simulated second",
        "cap": f"chattering: more than {_MAX_EVENTS} switching events in one run",
    }


GUARDS = _guard_texts()


class SimulationError(RuntimeError):
    """The solver could not finish a run; the message names the run and the limit."""


@dataclass(frozen=True)
class ClosedLoop:
    """A plant ``x' = A x + B u_sat + E g_f x[i_phi] sign(x[i_omega])`` under PI control.

    Build one with :func:`motor_speed_loop` or :func:`drivetrain_loop`.

    Attributes
    ----------
    A, B, E : ndarray
        Plant matrices (``E`` is zero without thread friction).
    c_meas : ndarray
        Row of the measured output ``y = c_meas @ x`` (motor speed); zero for
        an open-loop voltage (then ``u`` is the reference itself).
    controller : PIController
    reference : Reference
        Reference of the *measured* signal (already scaled by ``n``).
    kind : str
        ``"motor"`` (states ``[omega, i]``) or ``"drivetrain"`` (states
        ``[phi1, phi2, phi1', phi2']``): which named signals it has.
    stop_value : float or None
        Stop when the transmission torque reaches this value [N m].
    """

    A: np.ndarray
    B: np.ndarray
    E: np.ndarray
    c_meas: np.ndarray
    controller: PIController
    reference: Reference
    kind: str
    state_names: tuple
    friction_gain: float = 0.0
    i_phi: int = 1
    i_omega: int = 3
    stop_row: np.ndarray | None = None
    stop_value: float | None = None
    model: object = None
    x0: np.ndarray | None = None
    params: object = field(default=None, compare=False, repr=False)

    @property
    def nx(self) -> int:
        return self.A.shape[0]

    @property
    def closed(self) -> bool:
        """True for a feedback loop, False for an open-loop voltage."""
        return bool(np.any(self.c_meas))

    def describe(self) -> str:
        """A short description of the run for messages: kind, gains, limits."""
        c = self.controller
        what = "open-loop voltage" if not self.closed else f"PI P = {c.kp:.4g}, I = {c.ki:.4g}, K_pf = {c.prefilter:.5g}"
        stop = "" if self.stop_value is None else f", stop at {self.stop_value:.4g} N m"
        fr = f", thread friction {self.friction_gain:.4g} N m/rad" if self.friction_gain else ""
        return f"{self.kind} loop ({what}{stop}{fr})"

    # -- the nonlinear right-hand side (one source for solve_ivp and python-control)
    def update(self, t, w, u, params=None):
        """Right-hand side ``w' = f(t, w, r)`` with ``w = [x, x_i]`` and ``u = r``.

        Same signature as python-control's ``updfcn(t, x, u, params)``;
        ``u`` is the reference of the measured signal.
        """
        n, c = self.nx, self.controller
        x = w[:n]
        r = float(np.asarray(u).reshape(-1)[0])
        e = c.prefilter * r - float(self.c_meas @ x)
        u_ctrl = c.kp * e + w[n]
        u_sat = min(max(u_ctrl, c.u_min), c.u_max)
        dx = self.A @ x + self.B * u_sat
        if self.friction_gain:
            dx = dx + self.E * (self.friction_gain * x[self.i_phi] * np.sign(x[self.i_omega]))
        dxi = c.ki * e + (u_sat - u_ctrl) / c.t_track if c.integrating else 0.0
        return np.append(dx, dxi)

    def jacobian(self, w, r):
        """Jacobian of :meth:`update` with respect to ``w`` (piecewise constant)."""
        n, c = self.nx, self.controller
        x = w[:n]
        u_ctrl = c.kp * (c.prefilter * r - float(self.c_meas @ x)) + w[n]
        sat = 1 if u_ctrl > c.u_max else (-1 if u_ctrl < c.u_min else 0)
        fric = float(np.sign(x[self.i_omega])) if self.friction_gain else 0.0
        M, _, _ = _mode_matrix(self, sat, fric, 0.0, 0.0)
        return M[: n + 1, : n + 1]

    def signal_rows(self, sat: int, fric: float, a: float, b: float) -> dict:
        """Every named signal as a row over ``z = [x, x_i, t, 1]`` in one mode.

        In a piece with saturation state ``sat``, friction sign ``fric`` and
        reference ``r = a + b t``, each signal is ``row @ z``: that is what
        makes its peaks and crossings exact.
        """
        n = self.nx
        N = n + 3
        _, u_row, us_row = _mode_matrix(self, sat, fric, a, b)

        def unit(i):
            r = np.zeros(N)
            r[i] = 1.0
            return r

        ref = np.zeros(N)
        ref[n + 2], ref[n + 1] = a, b
        rows = {"time": unit(n + 1), "voltage": us_row, "controller_output": u_row,
                "integral": unit(n), "reference": ref}
        if self.kind == "motor":
            rows.update(speed_motor=unit(0), current=unit(1))
            if self.params is not None:
                m = self.params.motor
                rows["acceleration"] = (m.kM * unit(1) - m.Cv * unit(0)) / m.J
            return rows
        md: DrivetrainModel = self.model

        def pad(r4):
            r = np.zeros(N)
            r[:n] = r4
            return r

        current = pad(md.row_current) + md.d_current * us_row
        friction = (self.friction_gain * fric) * unit(1)
        spring = md.k_j * unit(1)
        d_j = self.params.drivetrain.d_j if self.params is not None else 0.0
        rows.update(
            angle_motor=unit(0), angle_out=unit(1), speed_motor=unit(2), speed_out=unit(3),
            current=current, torque_motor=md.kM * current,
            torque_transmission=pad(md.row_transmission), torque_spring=spring,
            torque_friction=friction, torque_screw=spring + friction,
            torque_joint=spring + friction + d_j * unit(3),
            twist_out=unit(0) / md.n - unit(1), twist_motor=unit(0) - md.n * unit(1),
            reference_out=ref / md.n,
        )
        if self.params is not None:
            rows["stress"] = float(_screw.stress(self.params.screw, 1.0)) * unit(1)
        return rows

    def signal_names(self) -> tuple:
        return tuple(self.signal_rows(0, 1.0, 0.0, 0.0))


@dataclass(frozen=True)
class Piece:
    """One linear piece of an exact run: ``z' = M z`` sampled at ``t``."""

    M: np.ndarray
    t: np.ndarray
    Z: np.ndarray
    sat: int
    fric: float
    a: float
    b: float


@dataclass
class SimResult:
    """A simulated time series with named signals.

    Index it by name: ``res["current"]``, ``res["speed_out"]``, ... All in SI.
    ``status`` is ``"ok"``, ``"target reached"``,
    ``"did not reach the target torque within t_max"``, ``"unstable"``, one
    of the chattering guards of :data:`GUARDS`, or ``"controller idle ..."``;
    ``flags`` lists everything worth a warning (empty for a clean run).

    For the exact solver, :meth:`extremum`, :meth:`crossings` and :meth:`at`
    work on the closed form of every piece.  For a ``solve_ivp`` reference
    they fall back to the samples (use a fine output grid there).
    """

    t: np.ndarray
    x: np.ndarray
    signals_: dict
    status: str
    flags: list
    events: list
    method: str
    stop_time: float | None = None
    loop: ClosedLoop | None = None
    pieces: list = field(default_factory=list, repr=False)

    def __getitem__(self, name):
        return self.signals_[name]

    def __contains__(self, name):
        return name in self.signals_

    @property
    def ok(self) -> bool:
        """The run ended normally and nothing is flagged."""
        return self.status in ("ok", "target reached") and not self.flags

    @property
    def final(self) -> dict:
        """Value of each signal at the last instant."""
        return {k: float(v[-1]) for k, v in self.signals_.items() if v is not None}

    # -- exact read-outs ----------------------------------------------------
    def _row(self, signal, piece: Piece):
        rows = self.loop.signal_rows(piece.sat, piece.fric, piece.a, piece.b)
        return signal(rows) if callable(signal) else rows[signal]

    def _h_max(self) -> float:
        if not hasattr(self, "_hmax"):
            ref = getattr(self.loop, "reference_matrix", None)    # another hybrid system
            M = ref() if ref is not None else _mode_matrix(self.loop, 0, 1.0, 0.0, 0.0)[0]
            n = self.loop.nx + 1
            self._hmax = _pw.fine_step(M[:n, :n])
        return self._hmax

    def _pieces_in(self, t_from, t_to):
        for p in self.pieces:
            if p.t[-1] < t_from or p.t[0] > t_to:
                continue
            yield p

    def _refined(self, piece: Piece):
        """The piece's samples refined for exact read-outs, computed once per piece."""
        cache = self.__dict__.setdefault("_refined_cache", {})
        key = id(piece)
        if key not in cache:
            cache[key] = _pw.refine(piece.M, piece.t, piece.Z, self._h_max())
        return cache[key]

    def extremum(self, signal, kind: str = "max", t_from: float = -np.inf, t_to: float = np.inf):
        """Exact extremum of a signal: ``(t, value)``.

        ``signal`` is a signal name or a function of the rows dict (a linear
        combination, e.g. ``lambda r: r["angle_motor"] - r["speed_motor"]``).
        ``kind`` is ``"max"`` or ``"min"``.  The search is restricted to the
        pieces that overlap ``[t_from, t_to]``.
        """
        if kind not in ("max", "min"):
            raise ValueError(f"extremum: kind must be 'max' or 'min', got {kind!r}")
        if not self.pieces:
            y = signal(self.signals_) if callable(signal) else self.signals_[signal]
            mask = (self.t >= t_from) & (self.t <= t_to)
            k = int(np.argmax(y[mask]) if kind == "max" else np.argmin(y[mask]))
            return float(self.t[mask][k]), float(y[mask][k])
        best = None
        cache = self.__dict__.setdefault("_extrema_cache", {})
        for p in self._pieces_in(t_from, t_to):
            key = (signal if isinstance(signal, str) else id(signal), id(p))
            if key not in cache:
                cache[key] = _pw.extrema(p.M, p.t, p.Z, self._row(signal, p), refined=self._refined(p))
            tx, yx, tn, yn = cache[key]
            t_c, y_c = (tx, yx) if kind == "max" else (tn, yn)
            if best is None or (y_c > best[1] if kind == "max" else y_c < best[1]):
                best = (t_c, y_c)
        return best

    def peak(self, signal) -> float:
        """Largest absolute value of a signal, exact."""
        return max(abs(self.extremum(signal, "max")[1]), abs(self.extremum(signal, "min")[1]))

    def crossings(self, signal, level: float) -> list:
        """Exact instants ``(t, direction)`` where a signal crosses ``level``."""
        if not self.pieces:
            y = (signal(self.signals_) if callable(signal) else self.signals_[signal]) - level
            out = []
            for k in np.flatnonzero(y[:-1] * y[1:] < 0):
                tc = float(np.interp(0.0, [y[k], y[k + 1]] if y[k] < y[k + 1] else [y[k + 1], y[k]],
                                     [self.t[k], self.t[k + 1]] if y[k] < y[k + 1] else [self.t[k + 1], self.t[k]]))
                out.append((tc, 1 if y[k + 1] > y[k] else -1))
            return out
        out = []
        for p in self.pieces:
            for tc, d in _pw.crossings(p.M, p.t, p.Z, self._row(signal, p), level, refined=self._refined(p)):
                if not out or tc > out[-1][0] + 1e-15 * max(1.0, abs(tc)):
                    out.append((tc, d))
        return out

    def at(self, signal, t: float) -> float:
        """Exact value of a signal at time ``t`` (inside the run)."""
        if not self.pieces:
            y = signal(self.signals_) if callable(signal) else self.signals_[signal]
            return float(np.interp(t, self.t, y))
        for p in self.pieces:
            if p.t[0] <= t <= p.t[-1]:
                k = max(0, int(np.searchsorted(p.t, t, side="right")) - 1)
                z = expm(p.M * (t - p.t[k])) @ p.Z[:, k]
                return float(self._row(signal, p) @ z)
        raise ValueError(f"at: t = {t} s lies outside the run [{self.t[0]}, {self.t[-1]}] s")


# -- loop builders ----------------------------------------------------------
def motor_speed_loop(params, controller: PIController, reference, inductance: bool = True):
    """PI speed control of the bare motor (section 3); ``reference`` in rad/s."""
    A, B, _, _ = motor_matrices(params.motor, inductance)
    if not inductance:
        raise ValueError("motor_speed_loop: the loop needs the current state; keep inductance=True")
    ref = reference if isinstance(reference, Reference) else Reference.constant(reference)
    return ClosedLoop(A=A, B=B[:, 0], E=np.zeros(2), c_meas=np.array([1.0, 0.0]),
                      controller=controller, reference=ref, kind="motor",
                      state_names=("omega", "i"), i_phi=0, i_omega=0, params=params)


def drivetrain_loop(params, controller: PIController | None, reference_out, n: float | None = None,
                    k_j: float | None = 0.0, mu: float = 0.0, stop_torque: float | None = None,
                    open_loop_voltage: float | None = None):
    """The drivetrain under motor-side PI speed control, or in open loop.

    Parameters
    ----------
    params : Parameters
    controller : PIController or None
        None with ``open_loop_voltage`` gives a voltage step.
    reference_out : float or Reference
        Output-shaft speed reference [rad/s]; it is scaled by ``n`` because
        the sensor measures the motor speed.
    n : float, optional
        Gear ratio (default: eq. 20 from the parameters).
    k_j : float or None
        Screw stiffness [N m/rad]; None takes it from the screw parameters.
    mu : float
        Thread friction coefficient (0: no Coulomb friction).
    stop_torque : float, optional
        Stop when the transmission torque reaches it [N m].
    open_loop_voltage : float, optional
        Apply this voltage (clipped to the supply limits) instead of control.
    """
    n = gear_ratio(params) if n is None else n
    if k_j is None:
        k_j = _screw.joint_stiffness(params.screw)
    fg = _screw.friction_gain(params.screw, mu) if mu else 0.0
    model = drivetrain_model(params.motor, params.drivetrain, n, k_j=k_j, friction_gain=fg)
    lim = params.tasks["limits"]
    if controller is None:
        if open_loop_voltage is None:
            raise ValueError("drivetrain_loop: give a controller or an open_loop_voltage")
        controller = PIController(kp=1.0, ki=0.0, u_min=lim["voltage_min"], u_max=lim["voltage_max"])
        ref = Reference.constant(open_loop_voltage)
        c_meas = np.zeros(4)
    else:
        ref_out = reference_out if isinstance(reference_out, Reference) else Reference.constant(reference_out)
        ref = ref_out.scaled(n)
        c_meas = np.array([0.0, 0.0, 1.0, 0.0])
    return ClosedLoop(A=model.A, B=model.B, E=model.E, c_meas=c_meas, controller=controller,
                      reference=ref, kind="drivetrain", state_names=("phi1", "phi2", "omega1", "omega2"),
                      friction_gain=fg, i_phi=1, i_omega=3, stop_row=model.row_transmission,
                      stop_value=stop_torque, model=model, params=params)


# -- the exact piecewise-linear solver --------------------------------------
def _mode_matrix(loop: ClosedLoop, sat: int, fric: float, a: float, b: float):
    """Matrix M of ``z' = M z`` for one mode; also the rows of u and u_sat."""
    n, c = loop.nx, loop.controller
    N = n + 3
    ix, it, i1 = n, n + 1, n + 2
    e_row = np.zeros(N)
    e_row[:n] = -loop.c_meas
    e_row[it] = c.prefilter * b
    e_row[i1] = c.prefilter * a
    u_row = c.kp * e_row
    u_row[ix] += 1.0
    if sat == 0:
        us_row = u_row
    else:
        us_row = np.zeros(N)
        us_row[i1] = c.u_max if sat > 0 else c.u_min
    M = np.zeros((N, N))
    M[:n, :n] = loop.A
    M[:n, :] += np.outer(loop.B, us_row)
    if fric and loop.friction_gain:
        M[:n, loop.i_phi] += fric * loop.friction_gain * loop.E
    if c.integrating:
        M[ix, :] = c.ki * e_row + ((us_row - u_row) / c.t_track if sat else 0.0)
    M[it, i1] = 1.0
    return M, u_row, us_row


def _hysteresis(c: PIController) -> float:
    span = c.u_max - c.u_min
    return _HYSTERESIS * (span if np.isfinite(span) else max(1.0, abs(c.u_max), abs(c.u_min)))


def _events(loop, sat, fric, u_row, us_row, N):
    """(surface, row, direction, action) for the events that can end this mode.

    The saturation enters when ``u`` gets beyond a limit and leaves only when
    ``u`` is back inside by the hysteresis ``eps``: a loop that rests on a
    limit stays saturated instead of switching at every round-off.
    """
    n, c = loop.nx, loop.controller
    one = np.zeros(N)
    one[n + 2] = 1.0
    eps = _hysteresis(c)
    ev = []
    hi, lo = np.isfinite(c.u_max), np.isfinite(c.u_min)
    if sat == 0:
        if hi:
            ev.append(("hi", u_row - c.u_max * one, +1, ("sat", 1)))
        if lo:
            ev.append(("lo", u_row - c.u_min * one, -1, ("sat", -1)))
    elif sat > 0:
        ev.append(("hi", u_row - (c.u_max - eps) * one, -1, ("sat", 0)))
    else:
        ev.append(("lo", u_row - (c.u_min + eps) * one, +1, ("sat", 0)))
    if loop.friction_gain:
        w = np.zeros(N)
        w[loop.i_omega] = 1.0
        ev.append(("w", w, -1 if fric > 0 else +1, ("fric", -fric)))
    if loop.stop_value is not None and loop.stop_row is not None:
        g = np.zeros(N)
        g[:n] = loop.stop_row
        ev.append(("stop", g - loop.stop_value * one, +1, ("stop", None)))
    return ev


def _guard(events, t_end) -> str | None:
    """The chattering guard a run trips, judged from its events alone."""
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


def _initial_sat(c: PIController, u0: float) -> int:
    return 1 if u0 > c.u_max else (-1 if u0 < c.u_min else 0)


def _simulate_exact(loop: ClosedLoop, t_end: float, n_samples: int, x0):
    c = loop.controller
    n = loop.nx
    N = n + 3
    h = t_end / n_samples
    breaks = [tb for tb in loop.reference.breakpoints() if 0.0 < tb < t_end]
    z = np.zeros(N)
    z[:n] = x0
    z[n + 2] = 1.0
    t0 = 0.0
    a, b = loop.reference.affine_at(0.0)
    sat = _initial_sat(c, float(_mode_matrix(loop, 0, 0, a, b)[1] @ z))
    fric = -1.0 if (loop.friction_gain and x0[loop.i_omega] < 0) else 1.0
    pieces, events = [], []
    status, stop_time = "ok", None
    last_surface = None
    wall0 = _time.perf_counter()
    while t0 < t_end * (1 - 1e-12):
        t_seg_end = min([tb for tb in breaks if tb > t0 * (1 + 1e-12) + 1e-15] + [t_end])
        a, b = loop.reference.affine_at(t0)
        M, u_row, us_row = _mode_matrix(loop, sat, fric, a, b)
        with np.errstate(over="ignore", invalid="ignore"):
            tgrid, Z = _pw.piece(M, z, t0, t_seg_end, h)
        finite = np.all(np.isfinite(Z), axis=0) & (np.max(np.abs(Z[:n]), axis=0) < 1e12)
        if not finite.all():
            K = max(1, int(np.argmin(finite)) - 1)
            tgrid, Z = tgrid[: K + 1], Z[:, : K + 1]
            t_seg_end = float(tgrid[-1])
            status = "unstable"
        best = None
        evs = _events(loop, sat, fric, u_row, us_row, N)
        # Look first at the event whose function is beyond earliest on the grid;
        # no event can come after the first sample found beyond.
        first, t_first = _pw.first_beyond(tgrid, Z, evs)
        early = (_pw.log_points(M, Z[:, 0], float(tgrid[1] - tgrid[0]))
                 if len(tgrid) > 1 and tgrid[1] > tgrid[0] else None)
        for idx in np.argsort(first, kind="stable"):
            surface, row, direction, action = evs[idx]
            on_surface = surface == last_surface and surface not in ("hi", "lo")
            hit = _pw.locate(M, tgrid, Z, row, direction, on_surface,
                             concave_filter=surface == "stop",
                             t_limit=t_first if best is None else min(best[0], t_first), early=early)
            if hit is not None and (best is None or (tgrid[hit[0] - 1] + hit[1]) < best[0]):
                best = (tgrid[hit[0] - 1] + hit[1], hit[0], hit[1], action, surface)
        if best is None:
            pieces.append(Piece(M, tgrid, Z, sat, fric, a, b))
            z, t0 = Z[:, -1], t_seg_end
            last_surface = None
            if status == "unstable":
                break
            continue
        te, k, tau, action, last_surface = best
        ze = expm(M * tau) @ Z[:, k - 1]
        pieces.append(Piece(M, np.append(tgrid[:k], te), np.column_stack([Z[:, :k], ze]), sat, fric, a, b))
        events.append((float(te), action[0], action[1]))
        z, t0 = ze, te
        if action[0] == "stop":
            status, stop_time = "target reached", float(te)
            break
        if action[0] == "sat":
            sat = action[1]
        else:
            fric = action[1]
        guard = _guard(events, t_end)
        if guard is not None:
            status = guard
            break
        if _time.perf_counter() - wall0 > _WALL_LIMIT:
            raise SimulationError(
                f"simulate: the exact solver ran for more than {_WALL_LIMIT:g} s of wall time on the "
                f"{loop.describe()} at t = {t0:.6g} s of {t_end:g} s, without tripping a chattering guard; "
                "this is a bug, please report it with the parameters")
    return pieces, events, status, stop_time


def _assemble(loop: ClosedLoop, pieces):
    """Sample arrays and named signals from the pieces (the first sample of
    each piece repeats the last of the one before and is dropped)."""
    t_all, Z_all, sig = [], [], {}
    last_t = -np.inf
    for p in pieces:
        keep = p.t > last_t
        if not keep.any():
            continue
        Zk = p.Z[:, keep]
        t_all.append(p.t[keep])
        Z_all.append(Zk)
        for name, row in loop.signal_rows(p.sat, p.fric, p.a, p.b).items():
            sig.setdefault(name, []).append(row @ Zk)
        last_t = max(last_t, p.t[-1])
    t = np.concatenate(t_all)
    Z = np.concatenate(Z_all, axis=1)
    return t, Z, {k: np.concatenate(v) for k, v in sig.items()}


def _simulate_ivp(loop: ClosedLoop, t_end, n_samples, x0, method, rtol, atol, max_step):
    from scipy.integrate import solve_ivp

    n = loop.nx
    w0 = np.append(np.asarray(x0, float), 0.0)
    breaks = [0.0] + [tb for tb in loop.reference.breakpoints() if 0.0 < tb < t_end] + [t_end]
    events_fn = None
    if loop.stop_value is not None:
        def events_fn(t, w):
            return float(loop.stop_row @ w[:n]) - loop.stop_value
        events_fn.terminal = True
        events_fn.direction = 1
    grid = np.linspace(0.0, t_end, n_samples + 1)
    ts, ws = [], []
    status, stop_time, events = "ok", None, []
    for ta, tb in zip(breaks[:-1], breaks[1:]):
        fun = lambda t, w: loop.update(t, w, loop.reference(t))
        jac = (lambda t, w: loop.jacobian(w, float(loop.reference(t)))) if method in ("Radau", "BDF", "LSODA") else None
        kw = dict(method=method, rtol=rtol, atol=atol, dense_output=True, events=events_fn,
                  max_step=max_step)
        if jac is not None:
            kw["jac"] = jac
        sol = solve_ivp(fun, (ta, tb), w0, **kw)
        if not sol.success:
            status = "solver failed: " + sol.message
            break
        t_stop = sol.t[-1]
        tt = grid[(grid >= ta) & (grid < t_stop)]
        tt = np.append(tt, t_stop)
        ts.append(tt)
        ws.append(sol.sol(tt))
        w0 = sol.y[:, -1]
        if events_fn is not None and sol.t_events[0].size:
            stop_time = float(sol.t_events[0][0])
            ws[-1][:, -1] = sol.y_events[0][0]
            ts[-1][-1] = stop_time
            status = "target reached"
            events.append((stop_time, "stop", None))
            break
    t = np.concatenate(ts)
    W = np.concatenate(ws, axis=1)
    keep = np.concatenate([[True], np.diff(t) > 0])
    t, W = t[keep], W[:, keep]
    Z = np.vstack([W, t, np.ones_like(t)])
    # the mode of each sample, then the same signal rows as the exact solver
    c = loop.controller
    ab = np.array([loop.reference.affine_at(float(tk)) for tk in t])
    u_ctrl = c.kp * (c.prefilter * (ab[:, 0] + ab[:, 1] * t) - loop.c_meas @ W[:n]) + W[n]
    sat = np.where(u_ctrl > c.u_max, 1, np.where(u_ctrl < c.u_min, -1, 0))
    fric = np.where(W[loop.i_omega] < 0, -1.0, 1.0) if loop.friction_gain else np.ones_like(t)
    sig = {}
    keys = list(zip(sat, fric, ab[:, 0], ab[:, 1]))
    for key in dict.fromkeys(keys):
        idx = np.array([k for k, kk in enumerate(keys) if kk == key])
        for name, row in loop.signal_rows(int(key[0]), float(key[1]), float(key[2]), float(key[3])).items():
            sig.setdefault(name, np.zeros_like(t))[idx] = row @ Z[:, idx]
    return t, Z, sig, status, events, stop_time


def simulate(loop: ClosedLoop, t_end: float, method: str = "exact", n_samples: int = 1500,
             x0=None, rtol: float = 1e-8, atol: float = 1e-10, max_step: float = np.inf) -> SimResult:
    """Simulate a closed loop from rest (or ``x0``) for ``t_end`` seconds.

    Parameters
    ----------
    loop : ClosedLoop
    t_end : float
        Horizon [s]; with a torque target it is ``t_max``.
    method : str
        ``"exact"`` (piecewise-linear exact solution) or a ``solve_ivp``
        method name (``"Radau"``, ``"BDF"``, ``"LSODA"``, ``"RK45"``).
    n_samples : int
        Output grid points over ``t_end`` (events are added exactly).  The
        exact solver's peaks and crossings do not depend on it.
    rtol, atol, max_step : float
        Tolerances and largest step for ``solve_ivp`` methods.

    Returns
    -------
    SimResult
        Named signals: ``voltage``, ``current``, ``speed_motor`` and, for the
        drivetrain, ``angle_motor``, ``angle_out``, ``speed_out``,
        ``torque_transmission``, ``torque_screw``, ``torque_joint``, ``stress`` ...

    Raises
    ------
    ValueError
        For a horizon that is not a positive finite time.
    SimulationError
        Only if the wall-clock safety net trips (a bug, not a result).
    """
    if not (np.isfinite(t_end) and t_end > 0):
        raise ValueError(f"simulate: t_end must be a positive time, got {t_end!r}")
    if int(n_samples) < 1:
        raise ValueError(f"simulate: n_samples must be at least 1, got {n_samples!r}")
    x0 = np.zeros(loop.nx) if x0 is None else np.asarray(x0, dtype=float)
    pieces = []
    if method == "exact":
        pieces, events, status, stop_time = _simulate_exact(loop, float(t_end), int(n_samples), x0)
        t, Z, sig = _assemble(loop, pieces)
    else:
        t, Z, sig, status, events, stop_time = _simulate_ivp(
            loop, float(t_end), int(n_samples), x0, method, rtol, atol, max_step)
    n = loop.nx
    flags = []
    if _linear_unstable(loop):
        flags.append("unstable")
        if status == "ok":
            status = "unstable"
    if status.startswith("chattering"):
        flags.append(status)
    if loop.stop_value is not None and stop_time is None and status in ("ok", "unstable"):
        reason = "did not reach the target torque within t_max"
        status = reason if status == "ok" else status
        flags.append(reason)
    c = loop.controller
    if loop.closed and c.kp == 0.0 and c.ki == 0.0:
        idle = "controller idle: P = I = 0 applies no voltage"
        flags.append(idle)
        if status == "ok":
            status = idle
    return SimResult(t=t, x=Z[:n], signals_=sig, status=status, flags=flags, events=events,
                     method=method, stop_time=stop_time, loop=loop, pieces=pieces)


def _linear_unstable(loop: ClosedLoop) -> bool:
    """True when the unsaturated loop has an eigenvalue in the right half-plane."""
    M, _, _ = _mode_matrix(loop, 0, 1.0, 0.0, 0.0)
    n = loop.nx + (1 if loop.controller.integrating else 0)
    ev = np.linalg.eigvals(M[:n, :n])
    return bool(np.max(ev.real) > 1e-9 * max(1.0, np.max(np.abs(ev))))


def control_nlsys(loop: ClosedLoop):
    """The same closed loop as a python-control ``NonlinearIOSystem``.

    Input ``r`` (reference of the measured speed), states ``[x, x_i]``,
    outputs the states.  No stop event: python-control's simulator has none.
    """
    import control

    names = list(loop.state_names) + ["x_i"]
    return control.nlsys(loop.update, lambda t, w, u, params: w, inputs=["r"],
                         states=names, outputs=names, name="closed_loop")
