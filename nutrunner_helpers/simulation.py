"""Closed-loop simulation of the motor and drivetrain, with events.

Two solvers share one model definition (the plant matrices ``A, B, E`` and the
controller of :mod:`nutrunner_helpers.control`):

``method="exact"`` (default, used by the sliders)
    Between events the closed loop is linear: the saturation is either off or
    pinned at a limit, and the thread friction has a fixed sign.  With the
    augmented state ``z = [x, x_i, t, 1]`` each such piece is ``z' = M z``,
    solved *exactly* on a uniform grid by ``z_{k+1} = expm(M h) z_k`` (the
    powers are built by repeated squaring, so a whole piece costs a few
    matrix products).  Events (a saturation limit, a sign change of the
    output speed, the torque target) are found between grid points by
    root-finding on ``expm(M tau) z_k``.  Stiffness costs nothing here: the
    eigenvalue near -1.2e6 1/s only makes ``expm`` decay faster.

``method="Radau" | "BDF" | "LSODA" | "RK45" | ...``
    ``scipy.integrate.solve_ivp`` on the nonlinear right-hand side
    :meth:`ClosedLoop.update` (written as ``update(t, x, u, params)`` like
    python-control), with a terminal event for the torque target.  Used as
    the tight-tolerance reference in the tests and the benchmark.
"""
from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm

from .control import PIController, Reference
from .drivetrain import DrivetrainModel, drivetrain_model, gear_ratio
from .motor import motor_matrices
from . import screw as _screw

__all__ = ["ClosedLoop", "SimResult", "simulate", "motor_speed_loop", "drivetrain_loop",
           "control_nlsys"]

_MAX_EVENTS = 400   # switching events before a run is called "chattering"
_MAX_WALL = 0.5     # seconds of solver time before a run is called "chattering"


@dataclass(frozen=True)
class ClosedLoop:
    """A plant ``x' = A x + B u_sat + E g_f x[i_phi] sign(x[i_omega])`` under PI control.

    Build one with :func:`motor_speed_loop` or :func:`drivetrain_loop`.

    Attributes
    ----------
    A, B, E : ndarray
        Plant matrices (``E`` is zero without thread friction).
    c_meas : ndarray
        Row of the measured output ``y = c_meas @ x`` (motor speed).
    controller : PIController
    reference : Reference
        Reference of the *measured* signal (already scaled by ``n``).
    kind : str
        ``"motor"`` or ``"drivetrain"``: which named signals it has.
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

    def signals(self, t, x, xi, u_sat, fric, reference):
        """Named signals from a trajectory (arrays over time)."""
        out = {"time": t, "voltage": u_sat, "integral": xi, "reference": reference,
               "controller_output": None}
        if self.kind == "motor":
            out.update(speed_motor=x[0], current=x[1])
            return out
        m: DrivetrainModel = self.model
        T_t = m.row_transmission @ x
        T_f = self.friction_gain * x[1] * fric
        T_spring = m.k_j * x[1]
        out.update(
            angle_motor=x[0], angle_out=x[1], speed_motor=x[2], speed_out=x[3],
            current=m.row_current @ x + m.d_current * u_sat,
            torque_transmission=T_t, torque_spring=T_spring, torque_friction=T_f,
            torque_screw=T_spring + T_f,
            torque_joint=T_spring + T_f + self.params.drivetrain.d_j * x[3],
            torque_motor=m.kM * (m.row_current @ x + m.d_current * u_sat),
            twist_out=x[0] / m.n - x[1], twist_motor=x[0] - m.n * x[1],
            reference_out=reference / m.n,
        )
        return out


@dataclass
class SimResult:
    """A simulated time series with named signals.

    Index it by name: ``res["current"]``, ``res["speed_out"]``, ... All in SI.
    ``status`` is ``"ok"``, ``"target reached"``,
    ``"did not reach the target torque within t_max"``, ``"unstable"`` or
    ``"chattering"``; ``flags`` lists everything worth a warning.
    """

    t: np.ndarray
    x: np.ndarray
    signals_: dict
    status: str
    flags: list
    events: list
    method: str
    stop_time: float | None = None
    wall_time: float = 0.0
    loop: ClosedLoop | None = None

    def __getitem__(self, name):
        return self.signals_[name]

    def __contains__(self, name):
        return name in self.signals_

    @property
    def final(self) -> dict:
        """Value of each signal at the last instant."""
        return {k: float(v[-1]) for k, v in self.signals_.items() if v is not None}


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
        Apply this voltage (clipped to 0..24 V) instead of control.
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


def _powers(Phi, z0, K):
    """Columns ``Phi^k z0`` for k = 0..K, by repeated squaring."""
    Z = z0[:, None]
    P = Phi
    with np.errstate(over="ignore", invalid="ignore"):
        while Z.shape[1] < K + 1:
            Z = np.concatenate([Z, P @ Z], axis=1)
            P = P @ P
    return Z[:, : K + 1]


def _events(loop, sat, fric, u_row, us_row, N):
    """(surface, row, direction, action) for the events that can end this mode."""
    n, c = loop.nx, loop.controller
    one = np.zeros(N)
    one[n + 2] = 1.0
    ev = []
    # an infinite limit is never reached (and inf * 0 would poison the row)
    g_hi = u_row - c.u_max * one if np.isfinite(c.u_max) else None
    g_lo = u_row - c.u_min * one if np.isfinite(c.u_min) else None
    if sat == 0:
        if g_hi is not None:
            ev.append(("hi", g_hi, +1, ("sat", 1)))
        if g_lo is not None:
            ev.append(("lo", g_lo, -1, ("sat", -1)))
    elif sat > 0:
        ev.append(("hi", g_hi, -1, ("sat", 0)))
    else:
        ev.append(("lo", g_lo, +1, ("sat", 0)))
    if loop.friction_gain:
        w = np.zeros(N)
        w[loop.i_omega] = 1.0
        ev.append(("w", w, -1 if fric > 0 else +1, ("fric", -fric)))
    if loop.stop_value is not None and loop.stop_row is not None:
        g = np.zeros(N)
        g[:n] = loop.stop_row
        ev.append(("stop", g - loop.stop_value * one, +1, ("stop", None)))
    return ev


def _piece(M, z0, t0, t1, h):
    """Exact solution of ``z' = M z`` from ``(t0, z0)`` to ``t1`` at the global grid
    ``k h`` (plus ``t0`` and ``t1`` themselves).  Returns ``(times, Z)``."""
    k0 = math.floor(t0 / h * (1 + 1e-12)) + 1
    k1 = math.ceil(t1 / h * (1 - 1e-12)) - 1
    inner = h * np.arange(k0, k1 + 1) if k1 >= k0 else np.empty(0)
    times = np.concatenate([[t0], inner, [t1]])
    if inner.size == 0:
        return times, np.column_stack([z0, expm(M * (t1 - t0)) @ z0])
    z_first = expm(M * (inner[0] - t0)) @ z0
    Z_in = _powers(expm(M * h), z_first, inner.size - 1)
    z_last = expm(M * (t1 - inner[-1])) @ Z_in[:, -1]
    return times, np.column_stack([z0, Z_in, z_last])


def _rtsafe(f, a, b, fa=None, fb=None, tol=1e-12, maxiter=60):
    """Root of ``f`` in ``[a, b]`` (``f(a) <= 0 < f(b)`` after orientation).

    ``f(s)`` returns ``(value, slope)``.  Newton steps, kept inside the
    bracket, with bisection as the fallback: each ``f`` costs one ``expm``,
    and Newton needs far fewer of them than Brent's method.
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
    x = a - fa * (b - a) / (fb - fa)             # regula falsi start
    if not (min(a, b) < x < max(a, b)):
        x = 0.5 * (a + b)
    tol = tol * abs(b - a) + 1e-18
    for _ in range(maxiter):
        fx, dfx = f(x)
        if fx == 0.0:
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


def _crossing(M, row, sg, za, a, b, levels=2, n_sub=16, gb=None):
    """Time in ``(a, b]`` where ``sg * row @ z`` first gets beyond 0, starting
    from ``z(a) = za`` (inside).  Two rounds of 16 exact sub-steps shrink the
    bracket 256 times for two ``expm``; safeguarded Newton finishes."""
    Mr = row @ M
    for _ in range(levels):
        sub = (b - a) / n_sub
        Zs = _powers(expm(M * sub), za, n_sub)
        Gs = sg * (row @ Zs)
        hit = np.flatnonzero(Gs[1:] > 0)
        if not hit.size:               # only the end point is beyond (round-off)
            return b
        i = int(hit[0]) + 1
        a, b, za, gb = a + (i - 1) * sub, a + i * sub, Zs[:, i - 1], Gs[i]
    a0, z0 = a, za

    def g(s):
        z = expm(M * (s - a0)) @ z0
        return sg * float(row @ z), sg * float(Mr @ z)

    try:
        return _rtsafe(g, a, b, sg * float(row @ za), gb)
    except ValueError:          # round-off at a grazing crossing: take the sample
        return b


def _locate(M, times, Z, row, direction, on_surface, concave_filter=False, t_limit=np.inf):
    """First time the event function ``g = row @ z`` gets beyond its surface.

    Beyond means ``g > 0`` for direction +1 and ``g < 0`` for -1.  Besides
    the samples, the slope ``g' = row @ M @ z`` is checked, so that a dip
    beyond the surface and back within one step is not missed.
    ``on_surface``: the piece starts on this very surface (it has just
    switched), so only the slope at the start decides.  Returns ``(k, tau)``:
    the event lies ``tau`` after ``times[k-1]``; or None.
    """
    sg = float(direction)
    Mr = row @ M
    Mr2 = Mr @ M
    G = sg * (row @ Z)          # > 0 means beyond
    D = sg * (Mr @ Z)           # > 0 means moving toward beyond
    if (D[0] > 0) if on_surface else (G[0] > 0):
        return 1, 0.0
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
        zp, dt = Z[:, k - 1], times[k] - times[k - 1]

        def g(s):
            z = expm(M * s) @ zp
            return sg * float(row @ z), sg * float(Mr @ z)

        def dg(s):
            z = expm(M * s) @ zp
            return sg * float(Mr @ z), sg * float(Mr2 @ z)

        if beyond[j]:
            a, ga = 0.0, G[k - 1]
            if k == 1 and on_surface:      # first inward, then out through the surface
                try:
                    a = _rtsafe(dg, 0.0, dt, D[0], D[k])
                    ga = g(a)[0]
                except ValueError:
                    a, ga = 0.0, G[0]
                if ga > 0:
                    return k, a
            return k, _crossing(M, row, sg, expm(M * a) @ zp if a else zp, a, dt)
        # A possible dip and return inside this step: look closer, at 8 sub-steps.
        sub = dt / 8.0
        Zs = _powers(expm(M * sub), zp, 8)
        Gs, Ds = sg * (row @ Zs), sg * (Mr @ Zs)
        if on_surface and k == 1:
            Gs[0] = min(Gs[0], 0.0)
        hit = np.flatnonzero(Gs[1:] > 0)
        if hit.size:
            i = int(hit[0]) + 1
            if Gs[i - 1] > 0:
                return k, 0.0
            base = (i - 1) * sub
            gi = lambda s, base=base: g(base + s)
            try:
                return k, base + _rtsafe(gi, 0.0, sub, Gs[i - 1], Gs[i])
            except ValueError:
                return k, base + sub
        reach = np.minimum(Gs[:-1] + Ds[:-1] * sub, Gs[1:] - Ds[1:] * sub)
        cand = np.flatnonzero((Ds[:-1] > 0) & (Ds[1:] <= 0) & (reach > 0))
        for i in cand:
            base = float(i) * sub
            dgi = lambda s, base=base: dg(base + s)
            try:
                s_ext = base + _rtsafe(dgi, 0.0, sub, Ds[i], Ds[i + 1])
            except ValueError:
                continue
            g_ext = g(s_ext)[0]
            if g_ext <= 0:
                continue
            if k == 1 and on_surface and i == 0:
                return k, 0.0
            gi = lambda s, base=base: g(base + s)
            try:
                return k, base + _rtsafe(gi, 0.0, s_ext - base, Gs[i], g_ext)
            except ValueError:
                return k, s_ext
    return None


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
    u0 = float(_mode_matrix(loop, 0, 0, a, b)[1] @ z)
    sat = 1 if u0 > c.u_max else (-1 if u0 < c.u_min else 0)
    fric = 1.0
    if loop.friction_gain and x0[loop.i_omega] < 0:
        fric = -1.0
    pieces, events = [], []
    status, stop_time = "ok", None
    last_surface = None
    wall0 = _time.perf_counter()
    while t0 < t_end * (1 - 1e-12):
        t_seg_end = min([tb for tb in breaks if tb > t0 * (1 + 1e-12) + 1e-15] + [t_end])
        a, b = loop.reference.affine_at(t0)
        M, u_row, us_row = _mode_matrix(loop, sat, fric, a, b)
        with np.errstate(over="ignore", invalid="ignore"):
            tgrid, Z = _piece(M, z, t0, t_seg_end, h)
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
        first = []
        for _, r, d, _ in evs:
            beyond = (d * (r @ Z))[1:] > 0
            first.append(int(np.argmax(beyond)) + 1 if beyond.any() else Z.shape[1])
        k_first = min(first, default=Z.shape[1])
        t_first = tgrid[k_first] if k_first < Z.shape[1] else np.inf
        for idx in np.argsort(first, kind="stable"):
            surface, row, direction, action = evs[idx]
            hit = _locate(M, tgrid, Z, row, direction, surface == last_surface,
                          concave_filter=surface == "stop",
                          t_limit=t_first if best is None else min(best[0], t_first))
            if hit is not None and (best is None or (tgrid[hit[0] - 1] + hit[1]) < best[0]):
                best = (tgrid[hit[0] - 1] + hit[1], hit[0], hit[1], action, surface)
        if best is None:
            pieces.append((tgrid, Z, sat, fric))
            z, t0 = Z[:, -1], t_seg_end
            last_surface = None
            if status == "unstable":
                break
            continue
        te, k, tau, action, last_surface = best
        ze = expm(M * tau) @ Z[:, k - 1]
        pieces.append((np.append(tgrid[:k], te), np.column_stack([Z[:, :k], ze]), sat, fric))
        events.append((float(te), action[0], action[1]))
        z, t0 = ze, te
        if action[0] == "stop":
            status, stop_time = "target reached", float(te)
            break
        if action[0] == "sat":
            sat = action[1]
        else:
            fric = action[1]
        if len(events) > _MAX_EVENTS or _time.perf_counter() - wall0 > _MAX_WALL:
            status = "chattering"
            break
    # Assemble, dropping the duplicated sample at the start of each piece.
    t_all, Z_all, sat_all, fric_all = [], [], [], []
    last_t = -np.inf
    for tt, ZZ, ss, ff in pieces:
        keep = tt > last_t
        t_all.append(tt[keep])
        Z_all.append(ZZ[:, keep])
        sat_all.append(np.full(int(keep.sum()), ss))
        fric_all.append(np.full(int(keep.sum()), ff))
        last_t = max(last_t, tt[-1])
    t = np.concatenate(t_all)
    Z = np.concatenate(Z_all, axis=1)
    fric_arr = np.concatenate(fric_all)
    x, xi = Z[:n], Z[n]
    r = loop.reference(t)
    u_ctrl = c.kp * (c.prefilter * r - loop.c_meas @ x) + xi
    u_sat = np.clip(u_ctrl, c.u_min, c.u_max)
    fric_dir = fric_arr if loop.friction_gain else np.zeros_like(t)
    return t, x, xi, u_ctrl, u_sat, fric_dir, r, status, events, stop_time


def _simulate_ivp(loop: ClosedLoop, t_end, n_samples, x0, method, rtol, atol):
    from scipy.integrate import solve_ivp

    c = loop.controller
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
        kw = dict(method=method, rtol=rtol, atol=atol, dense_output=True,
                  events=events_fn)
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
    x, xi = W[:n], W[n]
    r = loop.reference(t)
    u_ctrl = c.kp * (c.prefilter * r - loop.c_meas @ x) + xi
    u_sat = np.clip(u_ctrl, c.u_min, c.u_max)
    fric = np.sign(x[loop.i_omega]) if loop.friction_gain else np.zeros_like(t)
    return t, x, xi, u_ctrl, u_sat, fric, r, status, events, stop_time


def simulate(loop: ClosedLoop, t_end: float, method: str = "exact", n_samples: int = 1500,
             x0=None, rtol: float = 1e-8, atol: float = 1e-10) -> SimResult:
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
        Output grid points over ``t_end`` (events are added exactly).
    rtol, atol : float
        Tolerances for ``solve_ivp`` methods.

    Returns
    -------
    SimResult
        Named signals: ``voltage``, ``current``, ``speed_motor`` and, for the
        drivetrain, ``angle_motor``, ``angle_out``, ``speed_out``,
        ``torque_transmission``, ``torque_screw``, ``torque_joint``, ...
    """
    if not (np.isfinite(t_end) and t_end > 0):
        raise ValueError(f"simulate: t_end must be a positive time, got {t_end!r}")
    x0 = np.zeros(loop.nx) if x0 is None else np.asarray(x0, dtype=float)
    start = _time.perf_counter()
    if method == "exact":
        out = _simulate_exact(loop, float(t_end), int(n_samples), x0)
    else:
        out = _simulate_ivp(loop, float(t_end), int(n_samples), x0, method, rtol, atol)
    t, x, xi, u_ctrl, u_sat, fric, r, status, events, stop_time = out
    wall = _time.perf_counter() - start
    sig = loop.signals(t, x, xi, u_sat, fric, r)
    sig["controller_output"] = u_ctrl
    flags = []
    if _linear_unstable(loop):
        flags.append("unstable")
        if status in ("ok", "target reached"):
            status = "unstable" if status == "ok" else status
    if status == "chattering":
        flags.append("chattering")
    if loop.stop_value is not None and stop_time is None and status != "unstable":
        status = "did not reach the target torque within t_max"
        flags.append(status)
    return SimResult(t=t, x=x, signals_=sig, status=status, flags=flags, events=events,
                     method=method, stop_time=stop_time, wall_time=wall, loop=loop)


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
