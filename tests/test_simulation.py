"""The exact piecewise-linear solver against tight-tolerance references."""
import numpy as np
import pytest

from nutrunner_helpers import tasks as T
from nutrunner_helpers.models.pi import PIController
from nutrunner_helpers.models.simulation import control_nlsys, drivetrain_loop, simulate


def _clamp(params, **kw):
    ctrl = T.clamping_controller(params, "PI+prefilter")
    return T.clamping_run(params, ctrl, 23.8, mu=0.1, **kw)


def test_exact_solver_matches_radau_reference_on_the_clamping_run(params):
    ex, m_ex = _clamp(params)
    ref, m_ref = _clamp(params, method="Radau", rtol=1e-10, atol=1e-12)
    assert ex.status == ref.status == "target reached"
    rel_angle = abs(m_ex["angle"] - m_ref["angle"]) / abs(m_ref["angle"])
    rel_peak = abs(m_ex["peak_current"] - m_ref["peak_current"]) / m_ref["peak_current"]
    assert rel_angle <= 1e-6, f"final angle off by {rel_angle:.2e}"
    assert rel_peak <= 1e-6, f"peak current off by {rel_peak:.2e}"
    assert ex.stop_time == pytest.approx(ref.stop_time, rel=1e-6)


def test_exact_solver_matches_lsoda_reference_on_the_rundown_profile(params):
    # Radau at rtol 1e-10 crawls on this case (minutes); LSODA at 1e-10 takes 0.1 s.
    res_ex, _ = T.rundown_pi(params)
    loop = res_ex.loop
    ref = simulate(loop, res_ex.t[-1], method="LSODA", rtol=1e-10, atol=1e-12, n_samples=3200)
    w_ex = np.interp(ref.t, res_ex.t, res_ex["speed_out"])
    assert np.max(np.abs(w_ex - ref["speed_out"])) <= 1e-6 * np.max(np.abs(ref["speed_out"]))
    assert res_ex["angle_out"][-1] == pytest.approx(ref["angle_out"][-1], rel=1e-7)
    assert res_ex.status == ref.status == "ok"


def test_stop_event_lands_on_the_target_torque(params):
    res, met = _clamp(params)
    assert res.stop_time is not None and res.t[-1] == pytest.approx(res.stop_time)
    assert res["torque_transmission"][-1] == pytest.approx(23.8, abs=1e-9)
    assert np.all(res["torque_transmission"][:-1] < 23.8 + 1e-9)


def test_target_not_reached_is_flagged(params):
    ctrl = T.clamping_controller(params, "PI")
    res, met = T.clamping_run(params, ctrl, 25.0, t_max=0.5)
    assert res.status == "did not reach the target torque within t_max"
    assert res.stop_time is None


def test_voltage_stays_within_limits(params):
    res, met = _clamp(params)
    assert res["voltage"].min() >= -1e-9 and res["voltage"].max() <= 24.0 + 1e-9   # event instants: round-off
    assert met["peak_voltage"] == pytest.approx(24.0)


def test_python_control_nlsys_uses_the_same_right_hand_side(params):
    import control

    loop = drivetrain_loop(params, PIController(kp=0.381, ki=1200, prefilter=1.0067), 3.0, k_j=None, mu=0.1)
    sys = control_nlsys(loop)
    t = np.linspace(0, 0.01, 101)
    r = 3.0 * loop.model.n * np.ones_like(t)
    io = control.input_output_response(sys, t, r, np.zeros(5),
                                       solve_ivp_method="Radau", solve_ivp_kwargs={"rtol": 1e-10, "atol": 1e-12})
    ex = simulate(loop, 0.01, n_samples=100)
    w_ex = np.interp(t, ex.t, ex.x[2])   # the exact grid also holds the event instants
    np.testing.assert_allclose(io.states[2], w_ex, rtol=1e-6, atol=1e-6 * np.max(np.abs(w_ex)))


def test_open_loop_step_has_the_bare_motor_time_constant(params):
    res = T.motor_step(params)
    from nutrunner_helpers.models.motor import motor_poles, steady_state_speed
    from nutrunner_helpers.studies.metrics import time_to_fraction

    p1, p2 = motor_poles(params.motor)
    w_end = steady_state_speed(params.motor, 24.0)
    # second-order step response: omega(t) = w_end (1 + (p2 e^{p1 t} - p1 e^{p2 t})/(p1 - p2))
    t = res.t
    w_cf = w_end * (1 + (p2 * np.exp(p1 * t) - p1 * np.exp(p2 * t)) / (p1 - p2))
    assert np.max(np.abs(res["speed_motor"] - w_cf)) <= 1e-9 * w_end
    assert time_to_fraction(t, res["speed_motor"]) == pytest.approx(4.89e-3, rel=0.01)


@pytest.mark.parametrize("case, mu", [("PI", 0.0), ("PI+prefilter", 0.0), ("PI+prefilter", 0.1)])
def test_held_speed_closed_form_against_the_exact_solver(params, case, mu):
    from nutrunner_helpers.models.screw import friction_gain, joint_stiffness

    ctrl = T.clamping_controller(params, case)
    res, met = T.clamping_run(params, ctrl, mu=mu)
    k_load = joint_stiffness(params.screw) + (friction_gain(params.screw, mu) if mu else 0.0)
    # at the stop the start transient has decayed for hundreds of time constants
    assert met["speed_out_end"] == pytest.approx(T.clamping_held_speed(params, ctrl, k_load), rel=1e-6)


def test_held_speed_refuses_a_p_controller(params):
    with pytest.raises(ValueError, match="holds no speed"):
        T.clamping_held_speed(params, T.clamping_controller(params, "P"))


def test_a_target_reached_at_the_start_stops_there(params):
    """A stop event beyond its surface at t = 0 (an aim torque of 1e-300 N m) ends the run at once,
    with the initial state as its one sample: no empty result (hypothesis found this)."""
    from nutrunner_helpers import tasks as T

    res, met = T.clamping_run(params, T.clamping_controller(params, "PI+prefilter"), 5.27e-301, mu=0.5)
    assert res.status == "target reached" and res.stop_time == 0.0
    assert len(res.t) == 1 and res["angle_out"][0] == 0.0


def test_an_extremum_of_a_function_is_not_another_functions():
    """Two throwaway lambdas (which may share an id once the first is gone) give their own extrema."""
    res, _ = T.speed_pi(load_parameters_for_test(), kp=0.22, ki=6.46)
    a = res.extremum(lambda r: r["current"], "max")[1]
    b = res.extremum(lambda r: -r["current"], "max")[1]
    assert a == pytest.approx(res.extremum("current", "max")[1]) and b == pytest.approx(-res.extremum("current", "min")[1])
    with pytest.raises(ValueError, match="no part of the run"):
        res.extremum("current", "max", t_from=1e6, t_to=2e6)


def load_parameters_for_test():
    from nutrunner_helpers.loading.parameters import load_parameters
    return load_parameters()
