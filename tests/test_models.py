"""Closed-form checks of the numeric models, and one source of truth with sympy."""
import numpy as np
import pytest
import sympy as sp

from nutrunner_helpers import motor as M, screw as S, symbolic as Y, tasks as T
from nutrunner_helpers.models.drivetrain import drivetrain_model, gear_ratio, planetary_candidates


def test_motor_poles(params):
    p1, p2 = M.motor_poles(params.motor)
    assert p1 == pytest.approx(-221.2, abs=0.05)
    assert p2 == pytest.approx(-2793.1, abs=0.05)


def test_poles_equal_eigenvalues_of_the_state_space(params):
    A, *_ = M.motor_matrices(params.motor)
    assert np.sort(np.linalg.eigvals(A).real) == pytest.approx(np.sort(M.motor_poles(params.motor)), rel=1e-12)


def test_mechanical_time_constant(params):
    assert M.mechanical_time_constant(params.motor) == pytest.approx(4.89e-3, rel=2e-3)


def test_gear_ratio(params):
    assert gear_ratio(params) == pytest.approx(55 / 2.635, rel=1e-12)
    assert gear_ratio(params) == pytest.approx(20.87, abs=0.005)


def test_screw_stiffness(params):
    assert S.joint_stiffness(params.screw) == pytest.approx(3.98, abs=0.005)


def test_rundown_step_settles_at_closed_form_speeds(params):
    res, fig = T.rundown_step(params)
    assert fig["speed_motor"] == pytest.approx(18.0, abs=0.05)
    assert fig["speed_out"] == pytest.approx(0.863, abs=0.001)
    assert fig["speed_motor"] == pytest.approx(T.rundown_dc_gain(params) * 1.0, rel=1e-6)


def test_state_space_and_transfer_function_step_responses_agree(params):
    import control

    t = np.linspace(0, 0.05, 2001)
    for inductance in (True, False):
        ss = M.motor_ss(params.motor, inductance)[0, 0]
        tf = M.motor_tf(params.motor, inductance)
        y_ss = control.step_response(ss, t).outputs
        y_tf = control.step_response(tf, t).outputs
        scale = np.max(np.abs(y_ss))
        assert np.max(np.abs(y_ss - y_tf)) / scale <= 1e-9, f"inductance={inductance}"


def test_symbolic_motor_matrices_equal_numeric_builder(params):
    sym = Y.motor_symbols()
    A, B, C, D = Y.motor_state_space(sym)
    subs = Y.motor_substitutions(sym, params.motor)
    f = sp.lambdify(list(subs), [A, B], "numpy")
    A_num, B_num = (np.asarray(x, float) for x in f(*subs.values()))
    A_ref, B_ref, _, _ = M.motor_matrices(params.motor)
    np.testing.assert_allclose(A_num, A_ref, rtol=1e-14)
    np.testing.assert_allclose(B_num, B_ref, rtol=1e-14)


def test_symbolic_transfer_function_denominator_equals_numeric(params):
    sym = Y.motor_symbols()
    G = Y.motor_transfer_function(sym)
    num, den = sp.fraction(sp.together(G))
    subs = Y.motor_substitutions(sym, params.motor)
    den_c = [float(c) for c in sp.Poly(den.subs(subs), Y.s).all_coeffs()]
    tf = M.motor_tf(params.motor)
    np.testing.assert_allclose(np.array(den_c) / den_c[0], tf.den[0][0] / tf.den[0][0][0], rtol=1e-12)


def test_lagrangian_route_gives_the_same_odes():
    sym = Y.motor_symbols()
    di, dw = Y.motor_lagrange_odes(sym)
    kvl, newton = Y.motor_odes(sym)
    t = Y.t
    assert sp.simplify(di - sp.solve(kvl, sym.i(t).diff(t))[0]) == 0
    assert sp.simplify(dw - sp.solve(newton, sym.omega(t).diff(t))[0]) == 0


@pytest.mark.parametrize("with_screw", [False, True])
def test_symbolic_drivetrain_matrices_equal_numeric_builder(params, with_screw):
    sym = Y.drivetrain_symbols()
    A, B = Y.drivetrain_state_space(sym, with_screw)
    n = gear_ratio(params)
    kj = S.joint_stiffness(params.screw) if with_screw else 0.0
    subs = Y.drivetrain_substitutions(sym, params.motor, params.drivetrain, n, kj)
    A_num = np.asarray(sp.lambdify(list(subs), A)(*subs.values()), float)
    B_num = np.asarray(sp.lambdify(list(subs), B)(*subs.values()), float).ravel()
    model = drivetrain_model(params.motor, params.drivetrain, n, k_j=kj)
    np.testing.assert_allclose(A_num, model.A, rtol=1e-13, atol=1e-9)
    np.testing.assert_allclose(B_num, model.B, rtol=1e-13)


def test_drivetrain_has_the_stiff_eigenvalue(params):
    model = drivetrain_model(params.motor, params.drivetrain, gear_ratio(params),
                             k_j=S.joint_stiffness(params.screw))
    ev = np.linalg.eigvals(model.A)
    d = params.drivetrain
    assert ev.real.min() == pytest.approx(-(d.d_j + d.d_t) / d.J2, rel=0.01)


def test_clamping_steady_state_matches_closed_form(params):
    ss = T.clamping_steady_state(params)
    m = params.motor
    n = gear_ratio(params)
    stall_out = n * m.kM * 24 / m.R
    assert ss["torque"] == pytest.approx(stall_out, rel=1e-9)
    assert ss["phi2"] == pytest.approx(stall_out / S.joint_stiffness(params.screw), rel=1e-9)


def test_screw_stress_and_friction_closed_forms(params):
    s = params.screw
    phi = 1.0
    F = S.axial_force(s, phi)
    assert F == pytest.approx(s.E * np.pi * s.d ** 2 / 4 / s.L0 * s.p / (2 * np.pi))
    assert S.stress(s, phi) == pytest.approx(F / (np.pi * s.d ** 2 / 4))
    assert S.friction_gain(s, 0.1) * phi == pytest.approx(0.1 * F * s.r_s)
    assert S.angle_for_stress(s, float(S.stress(s, 2.0))) == pytest.approx(2.0)


def test_planetary_candidates_are_feasible(params):
    n = gear_ratio(params)
    cands = planetary_candidates(n)
    assert cands, "no two-stage planetary set found"
    for c in cands:
        assert c["ratio"] >= n
        for zs, zp, zr, ratio in c["stages"]:
            assert zr == zs + 2 * zp and (zr + zs) % 3 == 0
            assert ratio == pytest.approx(1 + zr / zs)
            assert 3.0 <= ratio <= 7.0 and zr <= 100
    buckets = [int(c["excess"] * 200) for c in cands]
    assert buckets == sorted(buckets), "not ranked by margin"


def test_readable_forms_are_the_same_expressions():
    """collect_tf / collect_by_state only regroup: the value is unchanged, the grouping is real."""
    sym = Y.motor_symbols()
    G = Y.motor_transfer_function(sym)
    assert sp.simplify(Y.collect_tf(G) - G) == 0
    den = sp.fraction(G)[1]
    assert den.coeff(Y.s, 1) == sp.expand(sym.J * sym.R + sym.L * sym.Cv)   # the s-terms grouped once
    assert r"J L s^{2} + \left(C_{v} L + J R\right) s" in Y.tf_latex(G)
    d = Y.drivetrain_symbols()
    phi1_dd, _, tq = Y.drivetrain_odes(d)
    newton = (tq["T_m"] - (tq["T_kt"] + tq["T_dt"]) / d.n) / d.J1
    assert sp.simplify(phi1_dd - newton) == 0
    assert phi1_dd.count(d.phi1(Y.t).diff(Y.t)) == 1          # one phi1' term, not one per torque
