"""Exercise checks: each passes its worked solution, rejects the common mistakes by name, never raises.

The worked solutions are computed the way each notebook's <details> solution
does.  Each wrong answer is a common mistake, and the test asserts on a word
of the message that names it.
"""
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from nutrunner_helpers import checks, exercises as X, tasks
from nutrunner_helpers.loading.units import convert
from nutrunner_helpers.models.drivetrain import drivetrain_model, gear_ratio
from nutrunner_helpers.models.motor import steady_state_speed
from nutrunner_helpers.models.screw import joint_stiffness


def rejected(answer, *words):
    """The answer is NOT YET and its message contains every word (case-insensitive)."""
    assert isinstance(answer, X.Answer), answer
    assert not answer, f"accepted: {answer!r}"
    low = answer.message.lower()
    missing = [w for w in words if w.lower() not in low]
    assert not missing, f"{missing} not in {answer.message!r}"
    return answer


def passed(answer):
    assert isinstance(answer, X.Answer) and answer, repr(answer)
    return answer


def test_checks_reexports_every_exercise():
    for name in [n for n in X.__all__ if n.startswith("exercise_")]:
        assert getattr(checks, name) is getattr(X, name)


# -- 01 ---------------------------------------------------------------------------
def dc_gain(m):
    return m.kM / (m.kM * m.kE + m.R * m.Cv)


def test_01_worked_solution(params):
    m = params.motor
    passed(X.exercise_01_dc_gain(params, dc_gain(m)))
    passed(X.exercise_01_dc_gain(params, round(dc_gain(m), 1)))          # "about 41.3"


def test_01_tolerance_is_tighter_than_the_friction_term(params):
    m = params.motor
    share = m.R * m.Cv / (m.kM * m.kE + m.R * m.Cv)
    ok = X.exercise_01_dc_gain(params, dc_gain(m))
    assert "friction" in ok.message
    # an answer off by half the friction share fails: the tolerance is a quarter of it
    rejected(X.exercise_01_dc_gain(params, dc_gain(m) * (1 + share / 2)))


@pytest.mark.parametrize("wrong, words", [
    (lambda m: 1 / m.kE, ["left out the friction", "C_v"]),
    (lambda m: 1 / m.kM, ["left out the friction"]),
    (lambda m: dc_gain(m) * 60 / (2 * math.pi), ["rpm"]),
    (lambda m: dc_gain(m) * 2 * math.pi, ["2π"]),
    (lambda m: float(convert(m.k_n, "rad/s/V", "rpm/V")), ["speed constant"]),
    (lambda m: 1 / dc_gain(m), ["inverse"]),
    (lambda m: "41.3", ["not text"]),
    (lambda m: -dc_gain(m), ["positive"]),
    (lambda m: None, ["no answer"]),
])
def test_01_mistakes(params, wrong, words):
    rejected(X.exercise_01_dc_gain(params, wrong(params.motor)), *words)


# -- 02 ---------------------------------------------------------------------------
def test_02_worked_solution(params):
    m = params.motor
    w = steady_state_speed(m, m.U_N)
    passed(X.exercise_02_no_load_current(params, (m.C0 + m.Cv * w) / m.kM))


@pytest.mark.parametrize("wrong, words", [
    (lambda m, w: m.I0, ["datasheet's I_0"]),
    (lambda m, w: m.Cv * w / m.kM, ["forgot C_0"]),
    (lambda m, w: (m.C0 + m.Cv * w * 60 / (2 * math.pi)) / m.kM, ["rpm"]),
    (lambda m, w: (m.C0 + m.Cv * m.n0) / m.kM, ["datasheet's no-load speed"]),
    (lambda m, w: -0.5, ["positive"]),
])
def test_02_mistakes(params, wrong, words):
    m = params.motor
    rejected(X.exercise_02_no_load_current(params, wrong(m, steady_state_speed(m, m.U_N))), *words)


# -- 03 ---------------------------------------------------------------------------
def test_03_worked_solution(params):
    passed(X.exercise_03_gains(params, 0.1, 20))


@pytest.mark.parametrize("kp, ki, words", [
    ("report", "report", ["report's gains", "settling"]),
    (0.1, -1.0, ["must not be negative"]),
    (0.1, 0.0, ["P only"]),
    (1.0, 20.0, ["overshoot"]),
    (1e7, 20.0, ["absurdly large"]),
    (0.0, 0.0, ["no control"]),
    (math.nan, 20.0, ["not a finite number"]),
])
def test_03_mistakes(params, kp, ki, words):
    if kp == "report":
        kp, ki = params.tasks["speed_pi"]["kp"], params.tasks["speed_pi"]["ki"]
    rejected(X.exercise_03_gains(params, kp, ki), *words)


# -- 04 ---------------------------------------------------------------------------
def reduction(params):
    t, full, red = tasks.reduced_motor_step(params)
    return t, full, red, np.abs(full - red)


def test_04_worked_solution(params):
    t, full, red, dev = reduction(params)
    passed(X.exercise_04_reduction_error(params, 100 * np.max(np.abs(full - red)) / full[-1]))


@pytest.mark.parametrize("wrong, words", [
    (lambda t, full, dev: 5.1, ["close", "%"]),                           # 1.7 % off
    (lambda t, full, dev: float(np.max(dev)), ["rad/s"]),
    (lambda t, full, dev: 100 * dev[-1] / full[-1], ["at the end"]),
    (lambda t, full, dev: 100 * dev[np.argmax(dev)] / full[np.argmax(dev)], ["local speed"]),
    (lambda t, full, dev: np.max(dev) / full[-1], ["fraction"]),
])
def test_04_mistakes(params, wrong, words):
    t, full, red, dev = reduction(params)
    answer = X.exercise_04_reduction_error(params, wrong(t, full, dev))
    if words[0] == "close":                   # 5.1 is 1.8 % off: more than ten tolerances
        rejected(answer, "not it")
    else:
        rejected(answer, *words)


# -- 05 ---------------------------------------------------------------------------
def test_05_worked_solution(params):
    passed(X.exercise_05_gear_set(params, 21, 75, 21, 75))     # the discussion's 21/27/75 stages
    passed(X.exercise_05_gear_set(params, 17, 61, 17, 61))     # the smallest sun at the undercut limit


@pytest.mark.parametrize("stages, words", [
    ((1, 41, 1, 41), ["undercut"]),
    ((-4, 40, -4, 40), ["positive"]),
    ((1, 99, 1, 99), ["n_max", "rundown"]),                   # ratio 10 000
    ((18, 222, 18, 54), ["collide"]),                         # planets of 102 teeth
    ((12, 120, 12, 48), ["undercut"]),
    ((12, 42, 12, 48), ["undercut"]),                         # the old solution: a 12-tooth sun
    ((17, 61, 17, 40), ["even"]),
    ((19, 67, 17, 61), ["divisible"]),
    ((61, 17, 17, 61), ["swap"]),
    ((17, 37, 17, 37), ["< n"]),                              # 3.18 per stage: 10.1 in total
    ((17.5, 61, 17, 61), ["whole"]),
    ((None, None, None, None), ["no answer"]),
])
def test_05_mistakes(params, stages, words):
    rejected(X.exercise_05_gear_set(params, *stages), *words)


def test_05_ratio_limits_come_from_the_data(params):
    from nutrunner_helpers.course.exercises import _planetary_ratio_max

    n_max = _planetary_ratio_max(params)
    m, d = params.motor, params.drivetrain
    w2 = max(params.tasks["rundown_pi"]["profile_speed"])
    # at n_max the steady motor current at the flat speed and 24 V balances d_j: a torque balance
    w1 = n_max * w2
    i = (tasks.limits(params)[1] - m.kE * w1) / m.R
    assert m.kM * i == pytest.approx(m.Cv * w1 + d.d_j * w2 / n_max, rel=1e-9)
    assert gear_ratio(params) < n_max


# -- 06 ---------------------------------------------------------------------------
def eigenvalues(params):
    ev = np.linalg.eigvals(drivetrain_model(params.motor, params.drivetrain, gear_ratio(params)).A)
    return ev[np.abs(ev) > 1e-6]


def test_06_worked_solution(params):
    ev = eigenvalues(params)
    passed(X.exercise_06_time_constant(params, -1 / ev.real.max()))


@pytest.mark.parametrize("wrong, words", [
    (lambda ev, m: m.tau_m, ["bare motor"]),
    (lambda ev, m: 1 / abs(ev[np.argmax(ev.real)]), ["1/|λ|"]),
    (lambda ev, m: 1 / abs(ev[np.argmax(ev.real)].imag), ["imaginary"]),
    (lambda ev, m: -1 / ev.real.min(), ["fastest"]),
    (lambda ev, m: -1e3 / ev.real.max(), ["ms"]),
    (lambda ev, m: 1 / ev.real.max(), ["minus sign"]),
])
def test_06_mistakes(params, wrong, words):
    rejected(X.exercise_06_time_constant(params, wrong(eigenvalues(params), params.motor)), *words)


# -- 07 ---------------------------------------------------------------------------
def test_07_worked_solution(params):
    passed(X.exercise_07_gains(params, 3.0, 300.0))


@pytest.mark.parametrize("kp, ki, words", [
    ("report", "report", ["report's gains", "ramp error"]),
    (3.0, 0.0, ["P only"]),
    (-1.0, 300.0, ["must not be negative"]),
    (3.0, math.inf, ["not a finite number"]),
    ("3", 300.0, ["not text"]),
])
def test_07_mistakes(params, kp, ki, words):
    if kp == "report":
        kp, ki = params.tasks["rundown_pi"]["kp"], params.tasks["rundown_pi"]["ki"]
    rejected(X.exercise_07_gains(params, kp, ki), *words)


# -- 08 ---------------------------------------------------------------------------
def test_08_worked_solution(params):
    passed(X.exercise_08_angle(params, 12.0, tasks.clamping_steady_state(params, 12.0)["phi2"]))


@pytest.mark.parametrize("voltage, wrong, words", [
    (0.0, lambda ss, k_j: 0.0, ["voltage must be positive"]),
    (-12.0, lambda ss, k_j: 1.0, ["voltage must be positive"]),
    (30.0, lambda ss, k_j: 1.0, ["above the 24 V supply"]),
    (math.nan, lambda ss, k_j: 1.0, ["voltage", "finite"]),
    (12.0, lambda ss, k_j: 2 * ss["phi2"], ["24 V"]),
    (12.0, lambda ss, k_j: ss["phi2"] * k_j / 4, ["rounded k_j"]),        # the report's 13.75 / 2
    (12.0, lambda ss, k_j: math.degrees(ss["phi2"]), ["degrees"]),
    (12.0, lambda ss, k_j: ss["phi2"] / (2 * math.pi), ["turns"]),
    (12.0, lambda ss, k_j: ss["phi1"], ["motor-side"]),
])
def test_08_mistakes(params, voltage, wrong, words):
    ss = tasks.clamping_steady_state(params, 12.0)
    rejected(X.exercise_08_angle(params, voltage, wrong(ss, joint_stiffness(params.screw))), *words)


# -- 09 ---------------------------------------------------------------------------
def prefilter_solution(params):
    kpf = 1 + joint_stiffness(params.screw) / params.drivetrain.k_t
    return tasks.clamping_controller(params, "P").kp / kpf, 1200, kpf


def test_09_worked_solution(params):
    passed(X.exercise_09_gains(params, *prefilter_solution(params)))


@pytest.mark.parametrize("change, words", [
    (lambda kp, ki, kpf, task: (task["kp_prefilter"], task["ki_prefilter"], task["prefilter_gain"]),
     ["report's", "fast"]),
    (lambda kp, ki, kpf, task: (kp, ki, 1.0), ["no prefilter", "slow"]),
    (lambda kp, ki, kpf, task: (kp, ki, 1 / kpf), ["inverted"]),
    (lambda kp, ki, kpf, task: (kp, 0.0, kpf), ["P only"]),
    (lambda kp, ki, kpf, task: (kp, ki, 0.0), ["stand still"]),
    (lambda kp, ki, kpf, task: (kp, -ki, kpf), ["must not be negative"]),
])
def test_09_mistakes(params, change, words):
    args = change(*prefilter_solution(params), params.tasks["clamping_control"])
    rejected(X.exercise_09_gains(params, *args), *words)


# -- 10 ---------------------------------------------------------------------------
def test_10_worked_solution(params):
    ctrl = tasks.clamping_controller(params, "PI+prefilter")
    passed(X.exercise_10_aim_torque(params, 0.15, tasks.aim_torque_for_stress(params, ctrl, sigma=630e6, mu=0.15)))


def test_10_closed_form_estimate_is_near_the_simulation(params):
    """The mistakes are placed by a closed form; it must land within the pass band of the simulation."""
    ctrl = tasks.clamping_controller(params, "PI+prefilter")
    sim = tasks.aim_torque_for_stress(params, ctrl, sigma=630e6, mu=0.15)
    band = 0.5 * (1 - X._NEAR_YIELD) * params.screw.sigma_yield / 630e6
    assert X._aim_estimate(params, 0.15, 630e6) == pytest.approx(sim, rel=band)


@pytest.mark.parametrize("mu, wrong, words", [
    (0.15, lambda p: p.tasks["stress_friction"]["target_torque_final"], ["report's aim torque"]),
    (0.15, lambda p: X._aim_estimate(p, 0.0, 630e6), ["thread friction"]),
    (0.15, lambda p: X._aim_estimate(p, p.screw.mu, 630e6), ["μ = 0.1"]),
    (0.15, lambda p: X._aim_estimate(p, 0.15, 630e6) - p.drivetrain.d_j * 3.0, ["joint damping"]),
    (0.15, lambda p: 630.0, ["stress in MPa"]),
    (0.15, lambda p: 1e3 * X._aim_estimate(p, 0.15, 630e6), ["N·mm"]),
    (0.15, lambda p: -25.0, ["positive"]),
    (1.5, lambda p: 25.0, ["friction coefficient"]),
    (None, lambda p: 25.0, ["no answer", "μ"]),
    ("0.15", lambda p: 25.0, ["not text"]),
])
def test_10_mistakes(params, mu, wrong, words):
    rejected(X.exercise_10_aim_torque(params, mu, wrong(params)), *words)


# -- 11 ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def nuts(params):
    """Eq. (55)'s count, and the count without the copper loss (by the energy that is left)."""
    en = tasks.clamping_energy(params, n_samples=4000)
    left = en["energy"] - en["split"]["copper"]
    return en["nuts"], en["nuts"] * en["energy"] / left


def test_11_worked_solution(params, nuts):
    passed(X.exercise_11_nuts(params, nuts[1]))
    passed(X.exercise_11_nuts(params, float(f"{nuts[1]:.3g}")))          # to three digits


@pytest.mark.parametrize("wrong, words", [
    (lambda n, m: n, ["with the copper loss"]),                         # the unchanged count
    (lambda n, m: n * n / m, ["took the copper share off the count"]),  # n (1 - copper/E) = n * n/m
    (lambda n, m: 2 * n, ["halves the energy"]),
    (lambda n, m: -m, ["positive"]),
    (lambda n, m: m / 3.6e3, ["3600"]),                                  # Wh against J
])
def test_11_mistakes(params, nuts, wrong, words):
    rejected(X.exercise_11_nuts(params, wrong(*nuts)), *words)


# -- every check answers any input ---------------------------------------------------
anything = st.one_of(
    st.none(), st.booleans(), st.text(max_size=6), st.sampled_from(["41.3", "1e3", " 12 ", ""]),
    st.floats(allow_nan=True, allow_infinity=True), st.integers(-10 ** 9, 10 ** 9),
    st.lists(st.floats(allow_nan=True), max_size=3), st.just(np.float64(0.5)), st.just(np.array([1.0, 2.0])),
)
teeth = st.one_of(anything, st.integers(-30, 250))

ARGS = {
    "exercise_01_dc_gain": [anything],
    "exercise_02_no_load_current": [anything],
    "exercise_03_gains": [anything, anything],
    "exercise_04_reduction_error": [anything],
    "exercise_05_gear_set": [teeth, teeth, teeth, teeth],
    "exercise_06_time_constant": [anything],
    "exercise_07_gains": [anything, anything],
    "exercise_08_angle": [anything, anything],
    "exercise_09_gains": [anything, anything, anything],
    "exercise_10_aim_torque": [anything, anything],
    "exercise_11_nuts": [anything],
}


def test_every_exercise_has_a_property_test():
    assert set(ARGS) == {n for n in X.__all__ if n.startswith("exercise_")}


@pytest.mark.parametrize("name", sorted(ARGS))
def test_never_raises(params, name):
    check = getattr(X, name)

    @settings(max_examples=25, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
    @given(st.tuples(*ARGS[name]))
    def run(args):
        answer = check(params, *args)
        assert isinstance(answer, X.Answer)
        assert isinstance(answer.message, str) and answer.message
        assert "\n" not in answer.message
        assert "could not evaluate" not in answer.message       # the last-resort guard never fires

    run()


def test_05_undercut_limit_follows_the_pressure_angle(params):
    """The limit is 2/sin²(alpha_n) from data/, not a typed 17: at 25° a 12-tooth sun is fine."""
    import dataclasses

    from nutrunner_helpers.models.drivetrain import undercut_min_teeth

    assert undercut_min_teeth(params.drivetrain) == round(2 / math.sin(math.radians(20)) ** 2)
    p25 = dataclasses.replace(params, drivetrain=dataclasses.replace(params.drivetrain,
                                                                     pressure_angle=math.radians(25)))
    assert undercut_min_teeth(p25.drivetrain) == 11
    rejected(X.exercise_05_gear_set(params, 12, 48, 12, 48), "undercut")
    assert "undercut" not in X.exercise_05_gear_set(p25, 12, 48, 12, 48).message
