"""Closed-loop simulation of the motor and drivetrain, with events.

Two solvers share one model definition (the plant matrices ``A, B, E`` and the
controller of :mod:`nutrunner_helpers.models.pi`):

``method="exact"`` (default, used by the sliders)
    Between events the closed loop is linear: the saturation is either off or
    pinned at a limit, and the thread friction has a fixed sign.  With the
    augmented state ``z = [x, x_i, t, 1]`` each such piece is ``z' = M z``,
    solved *exactly* on a uniform grid (:mod:`nutrunner_helpers.solver.piecewise`).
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

A :class:`ClosedLoop` is a system of the one exact engine, :mod:`hybrid`:
its mode is :class:`LoopMode` (the saturation, the friction's sign and the
reference's segment), and the engine chooses the mode after every event by
the dynamics.  A result is a function of its inputs alone: nothing here reads
the clock to decide anything; the chattering guards are the engine's
(:data:`hybrid.GUARDS`).

A controller that comes to rest on a voltage limit is not chattering: the
saturation switches with a hysteresis of ``_HYSTERESIS`` of the limit span
(1e-9 of 24 V is 24 nV, far below any effect on the result), so the loop
stays in the saturated mode until it really leaves it.  A thread whose
friction holds the output at rest is a sliding mode of the engine.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ..solver import hybrid, piecewise
from . import screw as _screw
from .drivetrain import DrivetrainModel, drivetrain_model, gear_ratio
from .motor import motor_matrices
from .pi import PIController, Reference

__all__ = ["ClosedLoop", "LoopMode", "SimResult", "SimulationError", "simulate", "motor_speed_loop",
           "drivetrain_loop", "control_nlsys", "GUARDS"]

SimResult = hybrid.SimResult
SimulationError = hybrid.SimulationError
GUARDS = hybrid.GUARDS
_HYSTERESIS = 1e-9      # of the voltage span: leave a limit only this far inside it


class LoopMode(NamedTuple):
    """A mode of a :class:`ClosedLoop`: saturation ``sat`` in {-1, 0, 1} (bottom, off, top),
    the sign ``fric`` of the thread friction (+1 for a forward-turning output), and the
    index ``seg`` of the reference's piece (``Reference.affine_at``)."""

    sat: int
    fric: float
    seg: int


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
    source_resistance : float
        Internal resistance of the supply [ohm] (0: an ideal source).  The
        top limit is then the terminal voltage at full duty,
        ``u_top = u_max - R_s i`` with ``u_max`` the open-circuit voltage;
        for the drivetrain, whose current is algebraic
        (``i = row_current x + d_current u``), it is
        ``u_top = (u_max - R_s row_current x) / (1 + R_s d_current)``, linear
        in the state (:func:`top_row`).  At full duty the battery current is
        the motor current, so this limit is exact for an ideal converter;
        below full duty the controller sets ``u`` and the sag only moves the
        limit (the battery then carries ``u i / U_terminal``, see
        :mod:`nutrunner_helpers.models.battery`).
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
    source_resistance: float = 0.0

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

        Parameters
        ----------
        t : float
            Time [s] (unused: the loop is time-invariant given ``u``).
        w : ndarray, shape (nx + 1,)
            The plant state ``x`` (in SI, as ``state_names``) and the integral part ``x_i`` [V].
        u : float or array_like
            The reference of the measured signal [rad/s] (its first element).
        params : object, optional
            Unused; python-control's ``params`` argument.
        """
        n, c = self.nx, self.controller
        x = w[:n]
        r = float(np.asarray(u).reshape(-1)[0])
        e = c.prefilter * r - float(self.c_meas @ x)
        u_ctrl = c.kp * e + w[n]
        u_sat = min(max(u_ctrl, c.u_min), self.u_top(x))
        dx = self.A @ x + self.B * u_sat
        if self.friction_gain:
            dx = dx + self.E * (self.friction_gain * x[self.i_phi] * np.sign(x[self.i_omega]))
        dxi = c.ki * e + (u_sat - u_ctrl) / c.t_track if c.integrating else 0.0
        return np.append(dx, dxi)

    def jacobian(self, w, r):
        """Jacobian of :meth:`update` with respect to ``w`` (piecewise constant).

        Parameters
        ----------
        w : ndarray, shape (nx + 1,)
            The state ``[x, x_i]``, as :meth:`update` takes it.
        r : float
            The reference of the measured signal at that instant [rad/s].
        """
        n, c = self.nx, self.controller
        x = w[:n]
        u_ctrl = c.kp * (c.prefilter * r - float(self.c_meas @ x)) + w[n]
        sat = 1 if u_ctrl > self.u_top(x) else (-1 if u_ctrl < c.u_min else 0)
        fric = float(np.sign(x[self.i_omega])) if self.friction_gain else 0.0
        M, _, _ = _mode_matrix(self, sat, fric, 0.0, 0.0)
        return M[: n + 1, : n + 1]

    def u_top(self, x) -> float:
        """The top voltage limit in state ``x`` [V]: ``u_max``, less the source's drop.

        Parameters
        ----------
        x : ndarray, shape (nx,)
            The plant state, in SI.
        """
        if not self.source_resistance:
            return self.controller.u_max          # the ideal source: no row to build per call
        row = top_row(self, self.nx + 3)
        return float(row[: self.nx] @ x) + float(row[-1])

    def signal_rows(self, mode: LoopMode) -> dict:
        """Every named signal as a row over ``z = [x, x_i, t, 1]`` in one mode.

        In a piece with saturation state ``sat``, friction sign ``fric`` and
        reference ``r = a + b t``, each signal is ``row @ z``: that is what
        makes its peaks and crossings exact.

        Parameters
        ----------
        mode : LoopMode
            The mode: saturation ``sat``, friction sign ``fric``, reference piece ``seg``.

        Returns
        -------
        dict of str to ndarray
            One row of length ``nx + 3`` a signal name; the signal is ``row @ z`` in SI.
        """
        cache = self.__dict__.setdefault("_rows", {})
        if mode not in cache:
            cache[mode] = self._signal_rows(mode.sat, mode.fric, *self.segment(mode.seg), parts=self._parts(mode))
        return cache[mode]

    def _parts(self, mode: LoopMode) -> tuple:
        """``_mode_matrix`` of a mode, ``(M, u_row, us_row)``, built once: its matrix, events and
        signal rows all start from it."""
        cache = self.__dict__.setdefault("_mode_parts", {})
        hit = cache.get(mode)
        if hit is None:
            hit = cache[mode] = _mode_matrix(self, mode.sat, mode.fric, *self.segment(mode.seg))
            for a in hit:
                a.setflags(write=False)
        return hit

    def _signal_rows(self, sat: int, fric: float, a: float, b: float, parts=None) -> dict:
        n = self.nx
        N = n + 3
        _, u_row, us_row = _mode_matrix(self, sat, fric, a, b) if parts is None else parts
        C = self._constant_rows()
        ref = np.zeros(N)
        ref[n + 2], ref[n + 1] = a, b
        rows = {"time": C["time"], "voltage": us_row, "controller_output": u_row,
                "integral": C["integral"], "reference": ref}
        if self.kind == "motor":
            rows.update(speed_motor=C["speed_motor"], current=C["current"])
            if "acceleration" in C:
                rows["acceleration"] = C["acceleration"]
            return rows
        md: DrivetrainModel = self.model
        current = C["current_plant"] + md.d_current * us_row
        friction = (self.friction_gain * fric) * C["unit_phi"]
        spring = C["torque_spring"]
        rows.update(
            angle_motor=C["angle_motor"], angle_out=C["angle_out"], speed_motor=C["speed_motor"],
            speed_out=C["speed_out"], current=current, torque_motor=md.kM * current,
            torque_transmission=C["torque_transmission"], torque_spring=spring,
            torque_friction=friction, torque_screw=spring + friction,
            torque_joint=spring + friction + C["damping_out"],
            twist_out=C["twist_out"], twist_motor=C["twist_motor"],
            reference_out=ref / md.n,
        )
        if "stress" in C:
            rows["stress"] = C["stress"]
        return rows

    def _constant_rows(self) -> dict:
        """The signal rows that are the same in every mode, built once per loop (read-only)."""
        C = self.__dict__.get("_const_rows")
        if C is not None:
            return C
        n = self.nx
        N = n + 3

        def unit(i):
            r = np.zeros(N)
            r[i] = 1.0
            return r

        C = {"time": unit(n + 1), "integral": unit(n)}
        if self.kind == "motor":
            C.update(speed_motor=unit(0), current=unit(1))
            if self.params is not None:
                m = self.params.motor
                C["acceleration"] = (m.kM * unit(1) - m.Cv * unit(0)) / m.J
        else:
            md: DrivetrainModel = self.model

            def pad(r4):
                r = np.zeros(N)
                r[:n] = r4
                return r

            d_j = self.params.drivetrain.d_j if self.params is not None else 0.0
            C.update(angle_motor=unit(0), angle_out=unit(1), speed_motor=unit(2), speed_out=unit(3),
                     current_plant=pad(md.row_current), unit_phi=unit(1), torque_spring=md.k_j * unit(1),
                     damping_out=d_j * unit(3), torque_transmission=pad(md.row_transmission),
                     twist_out=unit(0) / md.n - unit(1), twist_motor=unit(0) - md.n * unit(1))
            if self.params is not None:
                C["stress"] = float(_screw.stress(self.params.screw, 1.0)) * unit(1)
        for r in C.values():
            r.setflags(write=False)
        self.__dict__["_const_rows"] = C
        return C

    def signal_names(self) -> tuple:
        return tuple(self._signal_rows(0, 1.0, 0.0, 0.0))

    # -- the hybrid system of the exact engine (:mod:`hybrid`) ------------------------------
    def segment(self, seg: int) -> tuple[float, float]:
        """``(a, b)`` of the reference ``r = a + b t`` on its piece ``seg``.

        Parameters
        ----------
        seg : int
            Index of the piece, from ``reference.times[seg]`` on; -1: before the first point.
        """
        times = self.reference.times
        return self.reference.affine_at(float(times[seg]) if seg >= 0 else float(times[0]) - 1.0)

    def initial_mode(self, x0) -> LoopMode:
        """The mode at t = 0 from the state ``x0``.

        Parameters
        ----------
        x0 : array_like, shape (nx,)
            The initial plant state, in SI.
        """
        n, N = self.nx, self.nx + 3
        seg = int(np.searchsorted(np.asarray(self.reference.times, float), 0.0, side="right")) - 1
        z = np.zeros(N)
        z[:n], z[n + 2] = x0, 1.0
        a, b = self.segment(seg)
        u0 = float(_mode_matrix(self, 0, 0, a, b)[1] @ z)
        sat = _initial_sat(self.controller, u0, float(top_row(self, N) @ z))
        fric = -1.0 if (self.friction_gain and x0[self.i_omega] < 0) else 1.0
        return LoopMode(sat, fric, seg)

    def matrix(self, mode: LoopMode) -> np.ndarray:
        """The matrix ``M`` of ``z' = M z`` in one mode, ``z = [x, x_i, t, 1]`` (cached, read-only).

        Parameters
        ----------
        mode : LoopMode
            The mode: saturation ``sat``, friction sign ``fric``, reference piece ``seg``.

        Returns
        -------
        ndarray, shape (nx + 3, nx + 3)
            ``M`` (``z' = M z`` in SI).
        """
        cache = self.__dict__.setdefault("_matrices", {})
        if mode not in cache:
            M = self._parts(mode)[0]
            cache[mode] = M
        return cache[mode]

    def events(self, mode: LoopMode) -> list:
        """The events that can end a piece in this mode (:class:`hybrid.Event`), cached.

        Parameters
        ----------
        mode : LoopMode
            The mode: saturation ``sat``, friction sign ``fric``, reference piece ``seg``.

        Returns
        -------
        list of hybrid.Event
            The saturation's, the friction sign's, the torque target's and the reference's next breakpoint.
        """
        cache = self.__dict__.setdefault("_events", {})
        if mode not in cache:
            N = self.nx + 3
            _, u_row, us_row = self._parts(mode)
            evs = _events(self, mode.sat, mode.fric, u_row, us_row, N)
            times = self.reference.times
            if mode.seg + 1 < len(times):            # the reference's next breakpoint: a clock event
                row = np.zeros(N)
                row[N - 2], row[N - 1] = 1.0, -float(times[mode.seg + 1])
                evs.append(hybrid.Event("ref", row, +1, clock=True))
            cache[mode] = evs
        return cache[mode]

    def apply(self, name: str, t: float, z, mode: LoopMode):
        """The mode after the event ``name``, and whether the run ends there.

        Parameters
        ----------
        name : str
            The event that fired: ``"stop"``, ``"ref"``, ``"w"``, ``"hi"``, ``"lo"`` or ``"in"``.
        t : float
            Its instant [s] (unused).
        z : ndarray
            The state ``[x, x_i, t, 1]`` at the event (unused).
        mode : LoopMode
            The mode: saturation ``sat``, friction sign ``fric``, reference piece ``seg``.

        Returns
        -------
        tuple
            ``(mode, stop)``: the new :class:`LoopMode` and True for the torque target.
        """
        if name == "stop":
            return mode, True
        if name == "ref":
            return mode._replace(seg=mode.seg + 1), False
        if name == "w":
            return mode._replace(fric=-mode.fric), False
        return mode._replace(sat={"hi": 1, "lo": -1, "in": 0}[name]), False

    def reference_matrix(self) -> np.ndarray:
        """A representative matrix (for the exact read-outs' sub-step)."""
        return _mode_matrix(self, 0, 1.0, 0.0, 0.0)[0]


# -- loop builders ----------------------------------------------------------
def motor_speed_loop(params, controller: PIController, reference, inductance: bool = True):
    """PI speed control of the bare motor (section 3); ``reference`` in rad/s.

    Parameters
    ----------
    params : Parameters
        The workbook's parameters; uses ``motor``.
    controller : PIController
        Gains [V s/rad], [V/rad] and voltage limits [V].
    reference : float or Reference
        Motor-speed reference [rad/s]; a float is a constant one.
    inductance : bool, optional
        Must be True (default): the loop needs the current state.

    Returns
    -------
    ClosedLoop
        States ``[omega, i]``.

    Raises
    ------
    ValueError
        ``inductance`` is False.
    """
    A, B, _, _ = motor_matrices(params.motor, inductance)
    if not inductance:
        raise ValueError("motor_speed_loop: the loop needs the current state; keep inductance=True")
    ref = reference if isinstance(reference, Reference) else Reference.constant(reference)
    return ClosedLoop(A=A, B=B[:, 0], E=np.zeros(2), c_meas=np.array([1.0, 0.0]),
                      controller=controller, reference=ref, kind="motor",
                      state_names=("omega", "i"), i_phi=0, i_omega=0, params=params)


def drivetrain_loop(params, controller: PIController | None, reference_out, n: float | None = None,
                    k_j: float | None = 0.0, mu: float = 0.0, stop_torque: float | None = None,
                    open_loop_voltage: float | None = None, source_resistance: float = 0.0):
    """The drivetrain under motor-side PI speed control, or in open loop.

    Parameters
    ----------
    params : Parameters
        The workbook's parameters; uses ``motor``, ``drivetrain``, ``screw``, ``tasks['limits']`` and,
        for the default ``n``, ``tool``.
    controller : PIController or None
        None with ``open_loop_voltage`` gives a voltage step.
    reference_out : float or Reference
        Output-shaft speed reference [rad/s]; it is scaled by ``n`` because
        the sensor measures the motor speed.
    n : float, optional
        Gear ratio [-] (default: eq. 20 from the parameters).
    k_j : float or None
        Screw stiffness [N m/rad]; None takes it from the screw parameters.
    mu : float
        Thread friction coefficient [-] (0: no Coulomb friction).
    stop_torque : float, optional
        Stop when the transmission torque reaches it [N m].
    open_loop_voltage : float, optional
        Apply this voltage [V] (clipped to the supply limits) instead of control.
    source_resistance : float
        Internal resistance of the supply [ohm]; the controller's ``u_max``
        is then its open-circuit voltage (see :class:`ClosedLoop`).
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
                      stop_value=stop_torque, model=model, params=params,
                      source_resistance=float(source_resistance))


# -- the exact piecewise-linear solver --------------------------------------
def top_row(loop: ClosedLoop, N: int) -> np.ndarray:
    """The top voltage limit as a row over ``z = [x, x_i, t, 1]``.

    ``u_max`` for an ideal source; with a source resistance ``R_s`` the
    terminal voltage at full duty (see :class:`ClosedLoop`).

    Parameters
    ----------
    loop : ClosedLoop
        The loop.
    N : int
        Length of ``z = [x, x_i, t, 1]``, ``nx + 3``.

    Returns
    -------
    ndarray, shape (N,)
        The limit is ``row @ z`` [V].
    """
    n, c = loop.nx, loop.controller
    row = np.zeros(N)
    row[n + 2] = c.u_max
    r_s = loop.source_resistance
    if not r_s:
        return row
    if loop.kind == "drivetrain":
        md = loop.model
        row[:n] -= r_s * md.row_current
        return row / (1.0 + r_s * md.d_current)
    row[1] -= r_s                       # the motor's current state
    return row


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
        if sat > 0:
            us_row = top_row(loop, N)
        else:
            us_row[i1] = c.u_min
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
    """The events that can end this mode (:class:`hybrid.Event`).

    The saturation enters when ``u`` gets beyond a limit and leaves only when
    ``u`` is back inside by the hysteresis ``eps``: a loop that rests on a
    limit stays saturated instead of switching at every round-off.
    """
    E = hybrid.Event
    n, c = loop.nx, loop.controller
    one = np.zeros(N)
    one[n + 2] = 1.0
    eps = _hysteresis(c)
    ev = []
    hi, lo = np.isfinite(c.u_max), np.isfinite(c.u_min)
    top = top_row(loop, N) if hi else None
    if sat == 0:
        if hi:
            ev.append(E("hi", u_row - top, +1))
        if lo:
            ev.append(E("lo", u_row - c.u_min * one, -1))
    elif sat > 0:
        ev.append(E("in", u_row - (top - eps * one), -1))
    else:
        ev.append(E("in", u_row - (c.u_min + eps) * one, +1))
    if loop.friction_gain:
        w = np.zeros(N)
        w[loop.i_omega] = 1.0
        ev.append(E("w", w, -1 if fric > 0 else +1))
    if loop.stop_value is not None and loop.stop_row is not None:
        g = np.zeros(N)
        g[:n] = loop.stop_row
        ev.append(E("stop", g - loop.stop_value * one, +1, smooth=True))
    return ev


def _initial_sat(c: PIController, u0: float, u_top: float | None = None) -> int:
    top = c.u_max if u_top is None else u_top
    return 1 if u0 > top else (-1 if u0 < c.u_min else 0)


def _simulate_exact(loop: ClosedLoop, t_end: float, n_samples: int, x0):
    """The loop on the one exact engine: ``(pieces, events, status, stop_time)``."""
    n = loop.nx
    z = np.zeros(n + 3)
    z[:n] = x0
    z[n + 2] = 1.0
    pieces, events, status = hybrid.run(loop, z, loop.initial_mode(x0), t_end, t_end / n_samples,
                                        describe=f"simulate: the {loop.describe()}")
    stop_time = None
    if status == "stopped":
        status, stop_time = "target reached", events[-1][0]
    elif status == "horizon":
        status = "ok"
    return pieces, events, status, stop_time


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
    sat = np.where(u_ctrl > top_row(loop, Z.shape[0]) @ Z, 1, np.where(u_ctrl < c.u_min, -1, 0))
    fric = np.where(W[loop.i_omega] < 0, -1.0, 1.0) if loop.friction_gain else np.ones_like(t)
    sig = {}
    seg = np.searchsorted(np.asarray(loop.reference.times, float), t, side="right") - 1
    keys = [LoopMode(int(a), float(b), int(c)) for a, b, c in zip(sat, fric, seg)]
    for key in dict.fromkeys(keys):
        idx = np.array([k for k, kk in enumerate(keys) if kk == key])
        for name, row in loop.signal_rows(key).items():
            sig.setdefault(name, np.zeros_like(t))[idx] = row @ Z[:, idx]
    return t, Z, sig, status, events, stop_time


def simulate(loop: ClosedLoop, t_end: float, method: str = "exact", n_samples: int = 1500,
             x0=None, rtol: float = 1e-8, atol: float = 1e-10, max_step: float = np.inf) -> SimResult:
    """Simulate a closed loop from rest (or ``x0``) for ``t_end`` seconds.

    Parameters
    ----------
    loop : ClosedLoop
        The loop (:func:`motor_speed_loop` or :func:`drivetrain_loop`).
    t_end : float
        Horizon [s]; with a torque target it is ``t_max``.
    method : str
        ``"exact"`` (piecewise-linear exact solution) or a ``solve_ivp``
        method name (``"Radau"``, ``"BDF"``, ``"LSODA"``, ``"RK45"``).
    n_samples : int
        Output grid points over ``t_end`` (events are added exactly).  The
        exact solver's peaks and crossings do not depend on it.
    x0 : array_like, shape (nx,), optional
        Initial plant state in SI, in the order of ``loop.state_names`` (default ``None``: at rest, zeros);
        the integral part starts at 0.
    rtol, atol : float
        Relative [-] and absolute [the states' SI units] tolerances for ``solve_ivp`` methods.
    max_step : float
        Largest step [s] for ``solve_ivp`` methods (default: unbounded).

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
        t, Z, sig = hybrid.assemble(loop, pieces)
    else:
        t, Z, sig, status, events, stop_time = _simulate_ivp(
            loop, float(t_end), int(n_samples), x0, method, rtol, atol, max_step)
    n = loop.nx
    flags = []
    if _linear_unstable(loop):
        flags.append("unstable")
        if status == "ok":
            status = "unstable"
    if hybrid.status_kind(status) is hybrid.Status.CHATTERING:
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
    ev = piecewise.eigenvalues(M[:n, :n])
    return bool(np.max(ev.real) > 1e-9 * max(1.0, np.max(np.abs(ev))))


def control_nlsys(loop: ClosedLoop):
    """The same closed loop as a python-control ``NonlinearIOSystem``.

    Input ``r`` (reference of the measured speed), states ``[x, x_i]``,
    outputs the states.  No stop event: python-control's simulator has none.

    Parameters
    ----------
    loop : ClosedLoop
        The loop (:func:`motor_speed_loop` or :func:`drivetrain_loop`).
    """
    import control

    names = list(loop.state_names) + ["x_i"]
    return control.nlsys(loop.update, lambda t, w, u, params: w, inputs=["r"],
                         states=names, outputs=names, name="closed_loop")
