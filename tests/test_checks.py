"""Exercise checks pass the worked solutions and explain wrong answers."""
import math

import numpy as np
import pytest

from nutrunner_helpers import checks as C
from nutrunner_helpers import tasks as T
from nutrunner_helpers.motor import steady_state_speed


def test_exercise_01(params):
    m = params.motor
    right = m.kM / (m.kM * m.kE + m.R * m.Cv)
    assert C.exercise_01_dc_gain(params, right)
    wrong = C.exercise_01_dc_gain(params, right * 60 / (2 * math.pi))
    assert not wrong and "60/2π" in wrong.message
    assert not C.exercise_01_dc_gain(params, None) and "no answer" in C.exercise_01_dc_gain(params, None).message
    assert not C.exercise_01_dc_gain(params, "fast")


def test_exercise_02(params):
    m = params.motor
    assert C.exercise_02_no_load_current(params, (m.C0 + m.Cv * steady_state_speed(m, m.U_N)) / m.kM)
    assert not C.exercise_02_no_load_current(params, m.I0 * 0.5)


def test_exercise_03(params):
    assert C.exercise_03_gains(params, 0.1, 20.0)
    assert not C.exercise_03_gains(params, 0.22, 6.46)       # the report's gains settle in 55 ms


def test_exercise_04(params):
    t, full, red = T.reduced_motor_step(params)
    assert C.exercise_04_reduction_error(params, 100 * np.max(np.abs(full - red)) / full[-1])
    assert not C.exercise_04_reduction_error(params, 0.1)


def test_exercise_05(params):
    assert C.exercise_05_gear_set(params, 12, 42, 12, 48)
    bad = C.exercise_05_gear_set(params, 12, 40, 12, 40)
    assert not bad and "divisible" in bad.message


def test_exercise_06_to_08(params):
    from nutrunner_helpers.drivetrain import drivetrain_model, gear_ratio

    ev = np.linalg.eigvals(drivetrain_model(params.motor, params.drivetrain, gear_ratio(params)).A)
    ev = ev[np.abs(ev) > 1e-6]
    assert C.exercise_06_time_constant(params, -1 / ev.real.max())
    assert not C.exercise_06_time_constant(params, 4.9e-3)
    assert C.exercise_07_gains(params, 3.0, 300.0)
    assert not C.exercise_07_gains(params, 1.2, 51.0)
    assert C.exercise_08_angle(params, 12.0, T.clamping_steady_state(params, 12.0)["phi2"])
    assert not C.exercise_08_angle(params, 12.0, 13.75)


def test_exercise_09_to_11(params):
    from nutrunner_helpers.screw import joint_stiffness

    kpf = 1 + joint_stiffness(params.screw) / params.drivetrain.k_t
    kp = T.clamping_controller(params, "P").kp / kpf
    assert C.exercise_09_gains(params, kp, 1200, kpf)
    assert not C.exercise_09_gains(params, 0.381, 1200, 1.0067)
    ctrl = T.clamping_controller(params, "PI+prefilter")
    assert C.exercise_10_aim_torque(params, 0.15, T.aim_torque_for_stress(params, ctrl, sigma=630e6, mu=0.15))
    assert not C.exercise_10_aim_torque(params, 0.15, 23.8)
    nuts = T.clamping_energy(params, n_samples=4000)["nuts"]
    assert C.exercise_11_nuts(params, 2 * nuts)
    assert not C.exercise_11_nuts(params, nuts)


def test_assert_close_speaks():
    C.assert_close("x", 1.0, 1.0 + 1e-9, rel=1e-6)
    with pytest.raises(AssertionError, match="x: 2 .* differs from the expected 1"):
        C.assert_close("x", 2.0, 1.0, rel=1e-3)


def test_report_check_flags_a_difference(params, capsys):
    row = C.report_check(params, "no_load_current", 0.30)
    assert row["status"] == "differs" and "why:" in capsys.readouterr().out
    assert C.report_check(params, "gear_ratio", 55 / 2.635)["status"] == "reproduced"
