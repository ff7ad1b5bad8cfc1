"""Symbolic derivations with sympy: each equation derived once.

The notebooks display these results; the tests lambdify them and compare
them with the numeric builders of :mod:`motor` and :mod:`drivetrain`, so the
numbers the workbook simulates are the equations it shows.

Symbols (``R``, ``Km``, ...) live in :class:`MotorSymbols` and
:class:`DrivetrainSymbols`; numbers live in parameter objects.  They never
share a name.
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

__all__ = ["MotorSymbols", "motor_symbols", "motor_odes", "motor_state_space",
           "motor_transfer_function", "motor_lagrange_odes", "DrivetrainSymbols",
           "drivetrain_symbols", "drivetrain_odes", "drivetrain_state_space",
           "motor_substitutions", "drivetrain_substitutions", "screw_stiffness_energy"]

t = sp.symbols("t", real=True)
s = sp.symbols("s")


@dataclass(frozen=True)
class MotorSymbols:
    R: sp.Symbol
    L: sp.Symbol
    Ke: sp.Symbol
    Km: sp.Symbol
    J: sp.Symbol
    frT: sp.Symbol
    V: sp.Function
    i: sp.Function
    omega: sp.Function


def motor_symbols() -> MotorSymbols:
    R, L, Ke, Km, J, frT = sp.symbols("R L K_e K_m J frT", positive=True)
    V, i, omega = (sp.Function(n, real=True) for n in ("V", "i", "omega"))
    return MotorSymbols(R, L, Ke, Km, J, frT, V, i, omega)


def motor_odes(sym: MotorSymbols | None = None):
    """Eq. (1) and (2) as sympy equations: KVL and Newton's second law."""
    m = sym or motor_symbols()
    kvl = sp.Eq(m.V(t), m.R * m.i(t) + m.L * m.i(t).diff(t) + m.Ke * m.omega(t))
    newton = sp.Eq(m.J * m.omega(t).diff(t), m.Km * m.i(t) - m.frT * m.omega(t))
    return kvl, newton


def motor_state_space(sym: MotorSymbols | None = None):
    """A, B, C, D of eq. (6) as the Jacobian of the right-hand side.

    State ``x = [omega, i]``, input ``V``, output ``omega``.
    """
    m = sym or motor_symbols()
    kvl, newton = motor_odes(m)
    w, i, V = sp.symbols("omega i V")
    rhs = sp.Matrix([
        sp.solve(newton, m.omega(t).diff(t))[0],
        sp.solve(kvl, m.i(t).diff(t))[0],
    ]).subs({m.omega(t): w, m.i(t): i, m.V(t): V})
    x = sp.Matrix([w, i])
    A = rhs.jacobian(x)
    B = rhs.jacobian(sp.Matrix([V]))
    C = sp.Matrix([[1, 0]])
    D = sp.Matrix([[0]])
    return A, B, C, D


def motor_transfer_function(sym: MotorSymbols | None = None):
    """Omega(s)/V(s) by the Laplace transform of eq. (1)-(2), zero initial state."""
    m = sym or motor_symbols()
    I, W, Vs = sp.symbols("I Omega V_s")
    eqs = [sp.Eq(m.L * s * I, -m.R * I + Vs - m.Ke * W),    # eq. (7)
           sp.Eq(m.J * s * W, m.Km * I - m.frT * W)]         # eq. (9)
    sol = sp.solve(eqs, [I, W], dict=True)[0]
    return sp.simplify(sol[W] / Vs)


def motor_lagrange_odes(sym: MotorSymbols | None = None):
    """The motor's equations from energy: Euler-Lagrange with Rayleigh dissipation.

    Generalised coordinates: the charge ``q`` (``q' = i``) and the rotor angle
    ``theta`` (``theta' = omega``).  Magnetic co-energy ``L q'^2/2`` and kinetic
    energy ``J theta'^2/2`` form the Lagrangian; ``R q'^2/2 + frT theta'^2/2``
    is the Rayleigh dissipation; the source ``V``, the back-EMF ``-Ke theta'``
    and the motor torque ``Km q'`` are the generalised forces (the gyrator
    coupling of the machine).  This is the route Simscape takes: a network
    of energy-storing and dissipating elements.

    Returns the two equations solved for ``i'`` and ``omega'``.
    """
    m = sym or motor_symbols()
    q, th = sp.Function("q")(t), sp.Function("theta")(t)
    Lag = sp.Rational(1, 2) * m.L * q.diff(t) ** 2 + sp.Rational(1, 2) * m.J * th.diff(t) ** 2
    Ray = sp.Rational(1, 2) * m.R * q.diff(t) ** 2 + sp.Rational(1, 2) * m.frT * th.diff(t) ** 2
    Q = {q: m.V(t) - m.Ke * th.diff(t), th: m.Km * q.diff(t)}
    eqs = []
    for coord in (q, th):
        qd = coord.diff(t)
        el = Lag.diff(qd).diff(t) - Lag.diff(coord) + Ray.diff(qd) - Q[coord]
        eqs.append(sp.Eq(el, 0))
    sub = {q.diff(t, 2): m.i(t).diff(t), q.diff(t): m.i(t),
           th.diff(t, 2): m.omega(t).diff(t), th.diff(t): m.omega(t)}
    eqs = [e.subs(sub) for e in eqs]
    sol = sp.solve(eqs, [m.i(t).diff(t), m.omega(t).diff(t)], dict=True)[0]
    return sol[m.i(t).diff(t)], sol[m.omega(t).diff(t)]


def motor_substitutions(sym: MotorSymbols, motor) -> dict:
    """Map the motor symbols to the numbers of a :class:`MotorParams`."""
    return {sym.R: motor.R, sym.L: motor.L, sym.Ke: motor.kE, sym.Km: motor.kM,
            sym.J: motor.J, sym.frT: motor.Cv}


@dataclass(frozen=True)
class DrivetrainSymbols:
    Km: sp.Symbol
    Ke: sp.Symbol
    R: sp.Symbol
    frT: sp.Symbol
    J1: sp.Symbol
    J2: sp.Symbol
    n: sp.Symbol
    Kt: sp.Symbol
    dt: sp.Symbol
    dj: sp.Symbol
    Kj: sp.Symbol
    V: sp.Symbol
    phi1: sp.Function
    phi2: sp.Function


def drivetrain_symbols() -> DrivetrainSymbols:
    Km, Ke, R, frT, J1, J2, n, Kt, dt, dj, Kj = sp.symbols(
        "K_m K_e R frT J_1 J_2 n K_t d_t d_j K_j", positive=True)
    V = sp.symbols("V", real=True)
    phi1, phi2 = sp.Function("varphi_1", real=True), sp.Function("varphi_2", real=True)
    return DrivetrainSymbols(Km, Ke, R, frT, J1, J2, n, Kt, dt, dj, Kj, V, phi1, phi2)


def drivetrain_odes(sym: DrivetrainSymbols | None = None, with_screw: bool = False):
    """Eq. (24)-(31) from the free-body diagram; eq. (45) with the screw spring.

    Returns ``(phi1'', phi2'', torques)`` where ``torques`` maps the names of
    eq. (24)-(27) to their expressions.
    """
    d = sym or drivetrain_symbols()
    p1, p2 = d.phi1(t), d.phi2(t)
    Tm = d.Km / d.R * (d.V - d.Ke * p1.diff(t)) - d.frT * p1.diff(t)        # (24)
    Tdj = d.dj * p2.diff(t)                                                # (25)
    Tdt = d.dt * (p1.diff(t) / d.n - p2.diff(t))                           # (26)
    TKt = d.Kt * (p1 / d.n - p2)                                           # (27)
    TKj = d.Kj * p2 if with_screw else sp.Integer(0)                      # (45)
    phi1_dd = sp.expand((Tm - TKt / d.n - Tdt / d.n) / d.J1)               # (28)-(29)
    phi2_dd = sp.expand((TKt + Tdt - Tdj - TKj) / d.J2)                    # (30)-(31)
    return phi1_dd, phi2_dd, {"T_m": Tm, "T_dj": Tdj, "T_dt": Tdt, "T_Kt": TKt, "T_Kj": TKj}


def drivetrain_state_space(sym: DrivetrainSymbols | None = None, with_screw: bool = False):
    """A and B of eq. (35)-(36), or of eq. (45), as Jacobians; ``x = [phi1, phi2, phi1', phi2']``."""
    d = sym or drivetrain_symbols()
    phi1_dd, phi2_dd, _ = drivetrain_odes(d, with_screw)
    x1, x2, x3, x4 = sp.symbols("x1:5")
    p1, p2 = d.phi1(t), d.phi2(t)
    sub = {p1.diff(t): x3, p2.diff(t): x4}
    sub2 = {p1: x1, p2: x2}
    f = sp.Matrix([x3, x4, phi1_dd.subs(sub).subs(sub2), phi2_dd.subs(sub).subs(sub2)])
    X = sp.Matrix([x1, x2, x3, x4])
    return sp.simplify(f.jacobian(X)), sp.simplify(f.jacobian(sp.Matrix([d.V])))


def drivetrain_substitutions(sym: DrivetrainSymbols, motor, drivetrain, n: float, k_j: float = 0.0) -> dict:
    """Map the drivetrain symbols to numbers."""
    return {sym.Km: motor.kM, sym.Ke: motor.kE, sym.R: motor.R, sym.frT: motor.Cv,
            sym.J1: drivetrain.J1, sym.J2: drivetrain.J2, sym.n: n, sym.Kt: drivetrain.k_t,
            sym.dt: drivetrain.d_t, sym.dj: drivetrain.d_j, sym.Kj: k_j}


def screw_stiffness_energy():
    """Eq. (40)-(41): equal elastic energy, translational and rotational.

    Returns ``(k_j expression, symbols)`` with ``k_j = E A / L (p / 2 pi)^2``;
    ``k_j`` has the unit N m/rad: energy per radian squared, and since the
    radian is a pure number that is N m/rad (not N m/rad^2 as printed).
    """
    E, A, Lb, p, dphi = sp.symbols("E A L p Delta_varphi_2", positive=True)
    ks, kj = sp.symbols("k_s k_j", positive=True)
    dx = p / (2 * sp.pi) * dphi
    energy = sp.Eq(sp.Rational(1, 2) * ks * dx ** 2, sp.Rational(1, 2) * kj * dphi ** 2)
    kj_expr = sp.solve(energy, kj)[0].subs(ks, E * A / Lb)
    return sp.simplify(kj_expr), {"E": E, "A": A, "L": Lb, "p": p}


def motor_lagrange_ss(motor):
    """State space ``[omega, i]`` built from the Euler-Lagrange equations alone.

    An independent route to eq. (6): the Jacobian of
    :func:`motor_lagrange_odes`, with the numbers of ``motor`` substituted.
    """
    import control
    import numpy as np

    sym = motor_symbols()
    di, dw = motor_lagrange_odes(sym)
    w, i, V = sp.symbols("omega i V")
    sub = {sym.omega(t): w, sym.i(t): i, sym.V(t): V}
    f = sp.Matrix([dw, di]).subs(sub)
    num = motor_substitutions(sym, motor)
    A = np.array(f.jacobian(sp.Matrix([w, i])).subs(num), dtype=float)
    B = np.array(f.jacobian(sp.Matrix([V])).subs(num), dtype=float)
    return control.ss(A, B, np.eye(2), np.zeros((2, 1)), inputs=["V"], outputs=["omega", "i"],
                      states=["omega", "i"], name="motor_lagrange")
