"""Symbolic derivations with sympy: each equation derived once.

The notebooks display these results; the tests lambdify them and compare
them with the numeric builders of :mod:`motor` and :mod:`drivetrain`, so the
numbers the workbook simulates are the equations it shows.

Symbols live in :class:`MotorSymbols` and :class:`DrivetrainSymbols`;
numbers live in parameter objects.  The symbols follow the workbook's
nomenclature (:data:`NOMENCLATURE`, shown in notebook 00): ``k_E``, ``k_M``,
``C_v`` where the report writes ``K_e``, ``K_m``, ``frT``, and ``k_t``,
``d_t``, ``d_j``, ``k_j`` where it writes ``K_t`` and ``K_j``.  The attribute
names match the parameter objects' (``sym.kE`` is printed ``k_E`` and
loaded as ``params.motor.kE``).

Time is :data:`t`, the time symbol of :mod:`sympy.physics.vector`, so that
``vlatex`` / ``init_vprinting`` print time derivatives with dots
(a dot over omega).  :func:`collect_tf` and :func:`collect_by_state` put
results in a readable form.
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp
from sympy.physics.vector import dynamicsymbols

__all__ = ["MotorSymbols", "motor_symbols", "motor_odes", "motor_state_space",
           "motor_transfer_function", "motor_lagrange_odes", "DrivetrainSymbols",
           "drivetrain_symbols", "drivetrain_odes", "drivetrain_state_space",
           "motor_substitutions", "drivetrain_substitutions", "screw_stiffness_energy",
           "collect_tf", "collect_by_state", "tf_latex", "poly_latex", "NOMENCLATURE"]

t = dynamicsymbols._t          # the time symbol vlatex prints derivatives of with dots
s = sp.symbols("s")

#: One symbol per quantity: (LaTeX symbol, quantity, SI unit, parameter attribute,
#: data file, key in that file, the report's name when it differs).  ``motors/*.yaml`` is the
#: loaded motor's datasheet (``data/motors/SERIES.yaml``).  Notebook 00
#: shows it with the loaded values; the sympy symbols below use these names.
NOMENCLATURE = (
    ("U_N", "nominal (supply) voltage", "V", "motor.U_N", "motors/*.yaml", "rows.nominal_voltage", ""),
    ("R", "terminal resistance", "ohm", "motor.R", "motors/*.yaml", "rows.terminal_resistance", ""),
    ("L", "terminal inductance", "H", "motor.L", "motors/*.yaml", "rows.terminal_inductance", ""),
    ("k_E", "back-EMF constant", "V*s/rad", "motor.kE", "motors/*.yaml", "rows.back_emf_constant", "K_e"),
    ("k_M", "torque constant", "N*m/A", "motor.kM", "motors/*.yaml", "rows.torque_constant", "K_m"),
    ("J", "rotor inertia", "kg*m^2", "motor.J", "motors/*.yaml", "rows.rotor_inertia", ""),
    ("C_v", "dynamic (viscous) friction", "N*m*s/rad", "motor.Cv", "motors/*.yaml",
     "rows.friction_torque_dynamic", "frT"),
    ("C_0", "static friction torque", "N*m", "motor.C0", "motors/*.yaml", "rows.friction_torque_static", ""),
    ("I_0", "no-load current", "A", "motor.I0", "motors/*.yaml", "rows.no_load_current", ""),
    ("n_0", "no-load speed", "rad/s", "motor.n0", "motors/*.yaml", "rows.no_load_speed", ""),
    ("I_N", "rated current", "A", "motor.I_N", "motors/*.yaml", "rows.rated_current", ""),
    ("M_H", "stall torque", "N*m", "motor.M_H", "motors/*.yaml", "rows.stall_torque", ""),
    ("\\tau_m", "mechanical time constant", "s", "motor.tau_m", "motors/*.yaml",
     "rows.mechanical_time_constant", ""),
    ("J_1", "inertia, motor side: the rotor's J + the gears' share", "kg*m^2", "drivetrain.J1", "derived,",
     "from the motor's rotor_inertia and drivetrain.yaml (input_inertia - rotor_inertia_in_input_inertia)", ""),
    ("J_2", "inertia, output side", "kg*m^2", "drivetrain.J2", "drivetrain.yaml", "values.output_inertia", ""),
    ("k_t", "transmission stiffness (output side)", "N*m/rad", "drivetrain.k_t", "drivetrain.yaml",
     "values.transmission_stiffness", "K_t"),
    ("d_t", "transmission damping (output side)", "N*m*s/rad", "drivetrain.d_t", "drivetrain.yaml",
     "values.transmission_damping", ""),
    ("d_j", "joint damping", "N*m*s/rad", "drivetrain.d_j", "drivetrain.yaml", "values.joint_damping", ""),
    ("p", "screw pitch", "m", "screw.p", "screw.yaml", "values.pitch", ""),
    ("L_0", "screw free length", "m", "screw.L0", "screw.yaml", "values.free_length", ""),
    ("E", "Young's modulus", "Pa", "screw.E", "screw.yaml", "values.youngs_modulus", ""),
    ("r_s", "thread radius", "m", "screw.r_s", "screw.yaml", "values.thread_radius", ""),
    ("\\mu", "thread friction coefficient", "", "screw.mu", "screw.yaml", "values.friction_coefficient", ""),
    ("\\sigma_y", "yield strength", "Pa", "screw.sigma_yield", "screw.yaml", "values.yield_strength", ""),
    ("M_{max}", "tool's maximum torque", "N*m", "tool.max_torque", "tool.yaml", "values.max_torque", ""),
    ("\\omega_{max}", "tool's maximum output speed", "rad/s", "tool.max_speed", "tool.yaml",
     "values.max_speed", ""),
    ("Q", "battery capacity", "A*s", "battery.capacity", "battery.yaml", "values.capacity", ""),
    ("K_p", "proportional gain (speed PI, section 3)", "V*s/rad", "tasks.speed_pi.kp", "tasks.yaml",
     "speed_pi.kp", "P"),
    ("K_i", "integral gain (speed PI, section 3)", "V/rad", "tasks.speed_pi.ki", "tasks.yaml", "speed_pi.ki", "I"),
    ("K_{pf}", "prefilter gain", "", "tasks.clamping_control.prefilter_gain", "tasks.yaml",
     "clamping_control.prefilter_gain", ""),
    ("n", "gear ratio (motor speed / output speed)", "", "", "derived", "report eq. (20)", ""),
    ("k_j", "screw rotational stiffness", "N*m/rad", "", "derived", "report eq. (41)", "K_j"),
    ("T_t", "tracking time of the anti-windup, K_p/K_i", "s", "", "derived", "control.py", ""),
    ("V", "terminal voltage (the controller's output u_sat)", "V", "", "signal", "", ""),
    ("i", "motor current", "A", "", "signal", "", ""),
    ("\\omega", "rotor speed", "rad/s", "", "signal", "", ""),
    ("\\varphi_1, \\varphi_2", "motor-side and output-side angles", "rad", "", "signal", "", ""),
)


def collect_tf(G, var=s):
    """A rational function with numerator and denominator collected in ``var``.

    ``J L s^2 + s (J R + C_v L) + R C_v + k_E k_M`` instead of the expanded
    sum of products; the value is unchanged.

    Parameters
    ----------
    G : sympy.Expr
        A rational function (a transfer function).
    var : sympy.Symbol, optional
        The variable to collect in (default: the Laplace variable ``s``).
    """
    num, den = sp.fraction(sp.together(G))
    return sp.collect(sp.expand(num), var) / sp.collect(sp.expand(den), var)


def poly_latex(expr, var, printer) -> str:
    """LaTeX of a polynomial in ``var``, highest power first, each coefficient grouped.

    Parameters
    ----------
    expr : sympy.Expr
        A polynomial in ``var``.
    var : sympy.Symbol
        Its variable.
    printer : callable
        Sympy expression to LaTeX text (e.g. ``sympy.latex``).
    """
    poly = sp.Poly(sp.expand(expr), var)
    terms = []
    for (k,), c in sorted(poly.terms(), reverse=True):
        c = sp.factor_terms(c)
        ctex = printer(c)
        if isinstance(c, sp.Add) and k > 0:
            ctex = rf"\left({ctex}\right)"
        power = "" if k == 0 else printer(var ** k)
        terms.append(ctex if k == 0 else (power if c == 1 else f"{ctex} {power}"))
    return " + ".join(terms).replace("+ -", "- ")


def tf_latex(G, var=s, printer=None) -> str:
    """LaTeX of a transfer function, numerator and denominator in descending powers of ``var``.

    The terms are ordered by power, which sympy's own printer does not do:
    ``J L s^2 + (C_v L + J R) s + C_v R + k_E k_M``.

    Parameters
    ----------
    G : sympy.Expr
        A rational function in ``var``.
    var : sympy.Symbol, optional
        Its variable (default: the Laplace variable ``s``).
    printer : callable, optional
        Sympy expression to LaTeX text (default ``None``: ``sympy.latex``).
    """
    printer = printer or sp.latex
    num, den = sp.fraction(sp.together(G))
    return rf"\frac{{{poly_latex(num, var, printer)}}}{{{poly_latex(den, var, printer)}}}"


def collect_by_state(expr, states):
    """``expr`` expanded and collected by ``states`` (e.g. the time derivatives first).

    Each state then appears once, with its coefficient grouped: the form a
    state-space row reads off.

    Parameters
    ----------
    expr : sympy.Expr
        The expression.
    states : iterable of sympy.Expr
        The terms to collect by, in order (symbols or ``f(t).diff(t)``).
    """
    return sp.collect(sp.expand(expr), list(states))


@dataclass(frozen=True)
class MotorSymbols:
    R: sp.Symbol
    L: sp.Symbol
    kE: sp.Symbol
    kM: sp.Symbol
    J: sp.Symbol
    Cv: sp.Symbol
    V: sp.Function
    i: sp.Function
    omega: sp.Function


def motor_symbols() -> MotorSymbols:
    """The motor's symbols: ``R L k_E k_M J C_v`` and the functions ``V i omega`` of time."""
    R, L, kE, kM, J, Cv = sp.symbols("R L k_E k_M J C_v", positive=True)
    V, i, omega = (sp.Function(n, real=True) for n in ("V", "i", "omega"))
    return MotorSymbols(R, L, kE, kM, J, Cv, V, i, omega)


def motor_odes(sym: MotorSymbols | None = None):
    """Eq. (1) and (2) as sympy equations: KVL and Newton's second law.

    Parameters
    ----------
    sym : MotorSymbols, optional
        The motor's symbols (default ``None``: :func:`motor_symbols`).

    Returns
    -------
    tuple of sympy.Eq
        ``(kvl, newton)``: eq. (1) and eq. (2).
    """
    m = sym or motor_symbols()
    kvl = sp.Eq(m.V(t), m.R * m.i(t) + m.L * m.i(t).diff(t) + m.kE * m.omega(t))
    newton = sp.Eq(m.J * m.omega(t).diff(t), m.kM * m.i(t) - m.Cv * m.omega(t))
    return kvl, newton


def motor_state_space(sym: MotorSymbols | None = None):
    """A, B, C, D of eq. (6) as the Jacobian of the right-hand side.

    State ``x = [omega, i]``, input ``V``, output ``omega``.

    Parameters
    ----------
    sym : MotorSymbols, optional
        The motor's symbols (default ``None``: :func:`motor_symbols`).

    Returns
    -------
    tuple of sympy.Matrix
        ``(A, B, C, D)``, shapes (2, 2), (2, 1), (1, 2), (1, 1).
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
    """Omega(s)/V(s) by the Laplace transform of eq. (1)-(2), zero initial state.

    Parameters
    ----------
    sym : MotorSymbols, optional
        The motor's symbols (default ``None``: :func:`motor_symbols`).

    Returns
    -------
    sympy.Expr
        Omega/V in ``s``, numerator and denominator collected (:func:`collect_tf`).
    """
    m = sym or motor_symbols()
    I, W, Vs = sp.symbols("I Omega V_s")
    eqs = [sp.Eq(m.L * s * I, -m.R * I + Vs - m.kE * W),    # eq. (7)
           sp.Eq(m.J * s * W, m.kM * I - m.Cv * W)]         # eq. (9)
    sol = sp.solve(eqs, [I, W], dict=True)[0]
    return collect_tf(sp.simplify(sol[W] / Vs))


def motor_lagrange_odes(sym: MotorSymbols | None = None):
    """The motor's equations from energy: Euler-Lagrange with Rayleigh dissipation.

    Generalised coordinates: the charge ``q`` (``q' = i``) and the rotor angle
    ``theta`` (``theta' = omega``).  Magnetic co-energy ``L q'^2/2`` and kinetic
    energy ``J theta'^2/2`` form the Lagrangian; ``R q'^2/2 + C_v theta'^2/2``
    is the Rayleigh dissipation; the source ``V``, the back-EMF ``-k_E theta'``
    and the motor torque ``k_M q'`` are the generalised forces (the gyrator
    coupling of the machine).  This is the route Simscape takes: a network
    of energy-storing and dissipating elements.

    Returns the two equations solved for ``i'`` and ``omega'``.

    Parameters
    ----------
    sym : MotorSymbols, optional
        The motor's symbols (default ``None``: :func:`motor_symbols`).
    """
    m = sym or motor_symbols()
    q, th = sp.Function("q")(t), sp.Function("theta")(t)
    Lag = sp.Rational(1, 2) * m.L * q.diff(t) ** 2 + sp.Rational(1, 2) * m.J * th.diff(t) ** 2
    Ray = sp.Rational(1, 2) * m.R * q.diff(t) ** 2 + sp.Rational(1, 2) * m.Cv * th.diff(t) ** 2
    Q = {q: m.V(t) - m.kE * th.diff(t), th: m.kM * q.diff(t)}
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
    """Map the motor symbols to the numbers of a :class:`MotorParams`.

    Parameters
    ----------
    sym : MotorSymbols
        The motor's symbols (:func:`motor_symbols`).
    motor : MotorParams
        The motor in SI; uses ``R`` [ohm], ``L`` [H], ``kE`` [V s/rad], ``kM`` [N m/A],
        ``J`` [kg m^2], ``Cv`` [N m s/rad].
    """
    return {sym.R: motor.R, sym.L: motor.L, sym.kE: motor.kE, sym.kM: motor.kM,
            sym.J: motor.J, sym.Cv: motor.Cv}


@dataclass(frozen=True)
class DrivetrainSymbols:
    kM: sp.Symbol
    kE: sp.Symbol
    R: sp.Symbol
    Cv: sp.Symbol
    J1: sp.Symbol
    J2: sp.Symbol
    n: sp.Symbol
    k_t: sp.Symbol
    d_t: sp.Symbol
    d_j: sp.Symbol
    k_j: sp.Symbol
    V: sp.Symbol
    phi1: sp.Function
    phi2: sp.Function


def drivetrain_symbols() -> DrivetrainSymbols:
    """The drivetrain's symbols (nomenclature names) and the angles ``varphi_1, varphi_2`` of time."""
    kM, kE, R, Cv, J1, J2, n, k_t, d_t, d_j, k_j = sp.symbols(
        "k_M k_E R C_v J_1 J_2 n k_t d_t d_j k_j", positive=True)
    V = sp.symbols("V", real=True)
    phi1, phi2 = sp.Function("varphi_1", real=True), sp.Function("varphi_2", real=True)
    return DrivetrainSymbols(kM, kE, R, Cv, J1, J2, n, k_t, d_t, d_j, k_j, V, phi1, phi2)


def drivetrain_odes(sym: DrivetrainSymbols | None = None, with_screw: bool = False):
    """Eq. (24)-(31) from the free-body diagram; eq. (45) with the screw spring.

    Returns ``(phi1'', phi2'', torques)`` where ``torques`` maps the names of
    eq. (24)-(27) to their expressions.  The accelerations are collected by
    state (each of ``phi1', phi2', phi1, phi2, V`` once, with its grouped
    coefficient), not expanded into a sum of products.

    Parameters
    ----------
    sym : DrivetrainSymbols, optional
        The drivetrain's symbols (default ``None``: :func:`drivetrain_symbols`).
    with_screw : bool, optional
        True: with the screw spring ``k_j varphi_2`` (eq. 45); False (default): the rundown, eq. (35)-(36).
    """
    d = sym or drivetrain_symbols()
    p1, p2 = d.phi1(t), d.phi2(t)
    Tm = d.kM / d.R * (d.V - d.kE * p1.diff(t)) - d.Cv * p1.diff(t)        # (24)
    Tdj = d.d_j * p2.diff(t)                                               # (25)
    Tdt = d.d_t * (p1.diff(t) / d.n - p2.diff(t))                          # (26)
    Tkt = d.k_t * (p1 / d.n - p2)                                          # (27)
    Tkj = d.k_j * p2 if with_screw else sp.Integer(0)                     # (45)
    states = (p1.diff(t), p2.diff(t), p1, p2, d.V)
    phi1_dd = collect_by_state((Tm - Tkt / d.n - Tdt / d.n) / d.J1, states)     # (28)-(29)
    phi2_dd = collect_by_state((Tkt + Tdt - Tdj - Tkj) / d.J2, states)          # (30)-(31)
    return phi1_dd, phi2_dd, {"T_m": Tm, "T_dj": Tdj, "T_dt": Tdt, "T_kt": Tkt, "T_kj": Tkj}


def drivetrain_state_space(sym: DrivetrainSymbols | None = None, with_screw: bool = False):
    """A and B of eq. (35)-(36), or of eq. (45), as Jacobians; ``x = [phi1, phi2, phi1', phi2']``.

    Parameters
    ----------
    sym : DrivetrainSymbols, optional
        The drivetrain's symbols (default ``None``: :func:`drivetrain_symbols`).
    with_screw : bool, optional
        True: with the screw spring ``k_j varphi_2`` (eq. 45); False (default): the rundown, eq. (35)-(36).

    Returns
    -------
    tuple of sympy.Matrix
        ``(A, B)``, shapes (4, 4) and (4, 1).
    """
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
    """Map the drivetrain symbols to numbers.

    Parameters
    ----------
    sym : DrivetrainSymbols
        The drivetrain's symbols (:func:`drivetrain_symbols`).
    motor : MotorParams
        The motor in SI; uses ``kM``, ``kE``, ``R``, ``Cv``.
    drivetrain : DrivetrainParams
        The drivetrain in SI; uses ``J1``, ``J2`` [kg m^2], ``k_t`` [N m/rad], ``d_t``, ``d_j`` [N m s/rad].
    n : float
        Gear ratio [-].
    k_j : float, optional
        Screw stiffness [N m/rad] (default 0: the rundown).
    """
    return {sym.kM: motor.kM, sym.kE: motor.kE, sym.R: motor.R, sym.Cv: motor.Cv,
            sym.J1: drivetrain.J1, sym.J2: drivetrain.J2, sym.n: n, sym.k_t: drivetrain.k_t,
            sym.d_t: drivetrain.d_t, sym.d_j: drivetrain.d_j, sym.k_j: k_j}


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

    Parameters
    ----------
    motor : MotorParams
        The motor in SI (as :func:`motor_substitutions` takes it).

    Returns
    -------
    control.StateSpace
        Input ``V`` [V], states and outputs ``omega`` [rad/s] and ``i`` [A].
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
