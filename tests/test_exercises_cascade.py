"""Exercises 13 and 14: each passes its worked solution, rejects the common mistakes by name, never raises.

The worked solutions are computed the way the notebooks' <details> solutions
do, from the data and the textbook formulas, not from the check's own code.
"""
import math

import pytest

from nutrunner_helpers import checks, exercises_cascade as XC, program as P, tightening
from nutrunner_helpers.course.exercises import Answer
from nutrunner_helpers.loading.parameters import load_values
from nutrunner_helpers.models.drivetrain import gear_ratio

F_S = 40e3                       # the exercise's PWM frequency [Hz]


def rejected(answer, *words):
    assert isinstance(answer, Answer), answer
    assert not answer, f"accepted: {answer!r}"
    low = answer.message.lower()
    missing = [w for w in words if w.lower() not in low]
    assert not missing, f"{missing} not in {answer.message!r}"
    return answer


def passed(answer):
    assert isinstance(answer, Answer) and answer, repr(answer)
    return answer


def test_checks_reexports_the_cascade_exercises():
    for name in XC.__all__:
        assert getattr(checks, name) is getattr(XC, name)


# -- 13 ---------------------------------------------------------------------------
def worked_13(params, f_s=F_S):
    """The notebook's solution: T_sigma = periods/f_S, kp = L/(2 T_sigma); J_eq/(a T_sub kM)."""
    m, d = params.motor, params.drivetrain
    drive = load_values("drive.yaml", params.data_dir).section("values")
    t_sigma = drive["small_delay_periods"] / f_s
    n = gear_ratio(params)
    a = drive["a"]
    return m.L / (2 * t_sigma), (d.J1 + d.J2 / n ** 2) / (a * 2 * t_sigma) / m.kM, t_sigma, n, a


def test_13_worked_solution(params):
    kp_i, kp_w, *_ = worked_13(params)
    passed(XC.exercise_13_cascade_gains(params, F_S, kp_i, kp_w))
    passed(XC.exercise_13_cascade_gains(params, F_S, float(f"{kp_i:.3g}"), float(f"{kp_w:.3g}")))


@pytest.mark.parametrize("wrong, words", [
    (lambda m, d, ts, n, a, kw: (m.L / ts, kw), ["forgot the 2"]),
    (lambda m, d, ts, n, a, kw: (m.L / (4 * ts), kw), ["T_sub"]),
    (lambda m, d, ts, n, a, kw: (m.L * F_S / 2, kw), ["not one period"]),
    (lambda m, d, ts, n, a, kw: (m.R / (2 * ts), kw), ["R·T_a"]),
    (lambda m, d, ts, n, a, kw: (m.L / (2 * ts), (d.J1 + d.J2) / (a * 2 * ts) / m.kM), ["J_2/n²"]),
    (lambda m, d, ts, n, a, kw: (m.L / (2 * ts), m.J / (a * 2 * ts) / m.kM), ["rotor"]),
    (lambda m, d, ts, n, a, kw: (m.L / (2 * ts), kw * m.kM), ["torque gain"]),
    (lambda m, d, ts, n, a, kw: (m.L / (2 * ts), kw * n), ["output speed"]),
    (lambda m, d, ts, n, a, kw: (m.L / (2 * ts), kw * a), ["a t_sub"]),
    (lambda m, d, ts, n, a, kw: (m.L / (2 * ts), kw / a), ["a² t_sub"]),
    (lambda m, d, ts, n, a, kw: (m.L / (2 * ts), "1.2"), ["not text"]),
    (lambda m, d, ts, n, a, kw: (None, kw), ["no answer"]),
    (lambda m, d, ts, n, a, kw: (-m.L / (2 * ts), kw), ["positive"]),
])
def test_13_mistakes(params, wrong, words):
    kp_i, kp_w, ts, n, a = worked_13(params)
    ans = wrong(params.motor, params.drivetrain, ts, n, a, kp_w)
    rejected(XC.exercise_13_cascade_gains(params, F_S, *ans), *words)


def test_13_the_data_frequency_is_named(params):
    drive = load_values("drive.yaml", params.data_dir).section("values")
    kp_i, kp_w, *_ = worked_13(params, drive["f_switch"])
    rejected(XC.exercise_13_cascade_gains(params, F_S, kp_i, kp_w), "data's f_s")


@pytest.mark.parametrize("f_s", [None, 0.0, -40e3, 40.0, float("nan"), "40e3", [40e3]])
def test_13_bad_frequency_never_raises(params, f_s):
    kp_i, kp_w, *_ = worked_13(params)
    assert not XC.exercise_13_cascade_gains(params, f_s, kp_i, kp_w)


# -- 14 ---------------------------------------------------------------------------
def worked_14(params, delay=None, inertia=None):
    """The notebook's solution: the closed form's quadratic, solved with the program's delay."""
    prog = P.load_program()
    T, td = prog.final.target_torque, prog.measurement.delay if delay is None else delay
    k = P.load_joint(params, "hard", target_torque=T).rate
    n = gear_ratio(params)
    d = params.drivetrain
    J = d.J1 * n ** 2 + d.J2 if inertia is None else inertia
    tp = 1.05 * T
    qa, qb, qc = (k * td) ** 2 + k * J, 2 * T * k * td, T ** 2 - tp ** 2
    w = (-qb + math.sqrt(qb ** 2 - 4 * qa * qc)) / (2 * qa)
    return w * 30 / math.pi, n


def test_14_worked_solution_agrees_with_the_package_closed_form(params):
    rpm, _ = worked_14(params)
    prog = P.load_program()
    joint = P.load_joint(params, "hard")
    peak = tightening.energy_overshoot(params, joint, rpm * math.pi / 30, prog.final.target_torque,
                                       delay=prog.measurement.delay)
    assert abs(peak / prog.final.target_torque - 1.05) < 1e-9
    passed(XC.exercise_14_final_speed(params, rpm))
    passed(XC.exercise_14_final_speed(params, float(f"{rpm:.3g}")))


@pytest.mark.parametrize("wrong, words", [
    (lambda p: worked_14(p)[0] * worked_14(p)[1], ["at the motor"]),
    (lambda p: worked_14(p, delay=0.0)[0], ["delay"]),
    (lambda p: worked_14(p, inertia=p.drivetrain.J1 + p.drivetrain.J2)[0], ["J1 n²"]),
    (lambda p: worked_14(p)[0] * math.pi / 30, ["rad/s"]),
    (lambda p: -worked_14(p)[0], ["positive"]),
    (lambda p: None, ["no answer"]),
    (lambda p: float("inf"), ["not a finite"]),
])
def test_14_mistakes(params, wrong, words):
    rejected(XC.exercise_14_final_speed(params, wrong(params)), *words)


def test_14_energy_factor_mistakes(params):
    d = params.drivetrain
    n = gear_ratio(params)
    J = d.J1 * n ** 2 + d.J2
    rejected(XC.exercise_14_final_speed(params, worked_14(params, inertia=2 * J)[0]), "twice")
    rejected(XC.exercise_14_final_speed(params, worked_14(params, inertia=0.5 * J)[0]), "half")
