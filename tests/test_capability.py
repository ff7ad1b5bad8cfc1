"""Monte-Carlo capability (notebook 16): statistics against hand-worked numbers, seeds, bad input."""
import json
import math
import subprocess
import sys

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings, strategies as st
from scipy import integrate, stats

from nutrunner_helpers import capability as C, checks, vdi2230 as V
from nutrunner_helpers.course.exercises import Answer
from nutrunner_helpers.course.exercises_capability import exercise_16_capability
from nutrunner_helpers.loading.parameters import ParameterError, load_capability


@pytest.fixture(scope="module")
def cap():
    return load_capability()


# -- Cm and Cmk against a sample worked by hand --------------------------------------
# x = 9.8, 10.0, 10.2, 10.1, 9.9 N m: the sum is 50.0, so the mean is 10.0.
# Deviations -0.2, 0, 0.2, 0.1, -0.1; squares 0.04, 0, 0.04, 0.01, 0.01, sum 0.10.
# Sample variance 0.10/(5 - 1) = 0.025, s = sqrt(0.025) = 0.158113883.
# LSL = 9.5, USL = 11 N m:
#   6 s = 0.948683298 -> Cm = 1.5/0.948683298 = 1.58113883
#   3 s = 0.474341649; USL - mean = 1.0, mean - LSL = 0.5 -> Cmk = 0.5/0.474341649 = 1.05409255
# Population sigma (ddof 0) would be sqrt(0.10/5) = 0.141421356, Cm 1.76776695 (the wrong one).
HAND = [9.8, 10.0, 10.2, 10.1, 9.9]


def test_cm_cmk_against_the_hand_worked_sample():
    c = C.capability(HAND, 9.5, 11.0)
    assert c.n == 5
    assert c.mean == pytest.approx(10.0, rel=1e-12)
    assert c.std == pytest.approx(0.158113883, rel=1e-8)
    assert c.six_sigma == pytest.approx(0.948683298, rel=1e-8)
    assert c.cm == pytest.approx(1.58113883, rel=1e-8)
    assert c.cmk == pytest.approx(1.05409255, rel=1e-8)
    assert not c.passed and c.verdict == "fail"                  # 1.58 < 1.67, 1.05 < 1.33
    assert c.cm != pytest.approx(1.76776695, rel=1e-3)           # not the population sigma


def test_verdict_needs_both_indices():
    # the same sample, limits 8 .. 12: Cm = 4/0.948683 = 4.216, Cmk = 2/0.474342 = 4.216 -> pass
    assert C.capability(HAND, 8.0, 12.0).passed
    # limits 9.95 .. 13: Cm = 3.05/0.948683 = 3.215 >= 1.67 but Cmk = 0.05/0.474342 = 0.105 -> fail
    c = C.capability(HAND, 9.95, 13.0)
    assert c.cm > 1.67 and c.cmk < 1.33 and not c.passed


def test_statistics_against_the_standard_library():
    x = np.random.default_rng(3).normal(25.0, 0.4, 37)
    import statistics
    c = C.capability(x, 22.5, 27.5)
    assert c.mean == pytest.approx(statistics.fmean(x), rel=1e-12)
    assert c.std == pytest.approx(statistics.stdev(x), rel=1e-10)


def test_tightening_factor_and_fractions():
    assert C.tightening_factor([10e3, 15e3, 20e3]) == pytest.approx(2.0)
    assert C.fraction_below([1, 2, 3, 4], 2.5) == pytest.approx(0.5)
    a, b = C.capability(HAND, 9, 11), C.capability([x + 0.3 for x in HAND], 9, 11)
    assert C.mean_shift(b, a) == pytest.approx(0.3)


@pytest.mark.parametrize("x, lsl, usl, words", [
    ([1.0], 0, 2, "at least two"),
    ([1.0, float("nan"), 2.0], 0, 3, "not finite"),
    ([1.0, 2.0], 3, 1, "below the upper"),
    ([2.0, 2.0, 2.0], 1, 3, "no scatter"),
    ([1.0, 2.0], float("inf"), 3, "below the upper"),
])
def test_capability_bad_input(x, lsl, usl, words):
    with pytest.raises(ValueError, match=words):
        C.capability(x, lsl, usl)


def test_tightening_factor_needs_positive_preloads():
    with pytest.raises(ValueError, match="not positive"):
        C.tightening_factor([1.0, 0.0, 2.0])


# -- draws -----------------------------------------------------------------------------
def test_seed_repeats_and_prefix(cap):
    a, b = C.draw(cap, 50, 7), C.draw(cap, 50, 7)
    for name in ("mu_G", "mu_K", "delay", "gain"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    c = C.draw(cap, 20, 7)
    assert np.array_equal(c.mu_G, a.mu_G[:20]) and np.array_equal(c.gain, a.gain[:20])
    assert not np.array_equal(C.draw(cap, 50, 8).mu_G, a.mu_G)


def test_draws_follow_their_distributions(cap):
    """Means against scipy's truncated normal and the uniform's midpoint, within 4 standard errors."""
    n = 4000
    d = C.draw(cap, n, 11)
    fr, tool = cap.friction, cap.tool
    for name, part in (("mu_G", "thread"), ("mu_K", "head")):
        x = getattr(d, name)
        lo, hi, m, s = fr[f"{part}_min"], fr[f"{part}_max"], fr[f"{part}_mean"], fr[f"{part}_std"]
        assert x.min() >= lo and x.max() <= hi
        ref = stats.truncnorm((lo - m) / s, (hi - m) / s, loc=m, scale=s)
        assert abs(x.mean() - ref.mean()) < 4 * ref.std() / math.sqrt(n)
        assert abs(x.std(ddof=1) / ref.std() - 1) < 0.05
    assert d.delay.min() >= tool["delay_min"] and d.delay.max() <= tool["delay_max"]
    mid, half = 0.5 * (tool["delay_min"] + tool["delay_max"]), 0.5 * (tool["delay_max"] - tool["delay_min"])
    assert abs(d.delay.mean() - mid) < 4 * (half / math.sqrt(3)) / math.sqrt(n)
    assert abs(d.gain.mean() - 1) < 4 * tool["transducer_std"] / math.sqrt(n)


@pytest.mark.parametrize("n, seed, words", [
    (1, 0, "at least 2"), (2.5, 0, "whole number"), ("10", 0, "whole number"), (True, 0, "whole number"),
    (10 ** 9, 0, "at most"), (10, -1, "not be negative"), (10, 1.5, "whole number"), (10, "x", "whole number"),
])
def test_draw_bad_arguments(cap, n, seed, words):
    with pytest.raises(ValueError, match=words):
        C.draw(cap, n, seed)


# -- the driver on a closed form ---------------------------------------------------------
def test_driver_mean_against_the_closed_form_expectation(cap):
    """MC mean of T = target/g + k w tau against its expectation by quadrature (another route).

    E[1/g] for g ~ N(1, s) is integrated numerically; E[tau] is the uniform's midpoint.
    """
    target, rate, speed = 25.0, 80.0, 6.0
    n = 3000
    d = C.draw(cap, n, 5)
    ticks = []
    out = C.run(C.closed_form_run_one(target, rate, speed), d, progress=ticks.append)
    assert len(ticks) == n and set(out) >= {"final_torque", "mu_G", "delay", "gain"}
    s = cap.tool["transducer_std"]
    inv_g, _ = integrate.quad(lambda g: stats.norm.pdf(g, 1, s) / g, 1 - 8 * s, 1 + 8 * s)
    tau = 0.5 * (cap.tool["delay_min"] + cap.tool["delay_max"])
    expected = target * inv_g + rate * speed * tau
    spread = np.std(out["final_torque"], ddof=1)
    assert abs(np.mean(out["final_torque"]) - expected) < 4 * spread / math.sqrt(n)


def test_run_refuses_changing_keys(cap):
    d = C.draw(cap, 3, 0)
    with pytest.raises(ValueError, match="keys"):
        C.run(lambda dr: {"a": 1.0} if dr.index == 0 else {"b": 1.0}, d)


# -- data file ----------------------------------------------------------------------------
def _edit(data_copy, section, key, value, unit=None):
    path = data_copy / "capability.yaml"
    doc = yaml.safe_load(path.read_text())
    doc[section][key]["value"] = value
    if unit is not None:
        doc[section][key]["unit"] = unit
    path.write_text(yaml.safe_dump(doc))


@pytest.mark.parametrize("section, key, value, unit, words", [
    ("tool", "delay_min", 5.0, None, "tool.delay_min: 5 ms must not exceed tool.delay_max"),
    ("friction", "thread_mean", 0.2, None, "friction.thread_mean: 0.2 lies outside"),
    ("friction", "head_min", 0.2, None, "friction.head_min: 0.2 must be below friction.head_max"),
    ("study", "tightenings_per_joint", 12.5, None, "not a whole number"),
    ("study", "tightenings_per_joint", 1, None, "study.tightenings_per_joint"),
    ("requirement", "min_preload", 11, "N m", "expected a force"),
    ("requirement", "torque_tolerance", 150, "%", "too large"),
])
def test_data_file_bad_values(data_copy, section, key, value, unit, words):
    _edit(data_copy, section, key, value, unit)
    with pytest.raises(ParameterError, match=words.replace(".", r"\.")):
        load_capability(data_copy)


def test_data_file_units_are_converted(cap):
    assert cap.requirement["min_preload"] == pytest.approx(11e3)
    assert cap.tool["delay_min"] == pytest.approx(0.3e-3)
    assert cap.requirement["torque_tolerance"] == pytest.approx(0.10)
    assert isinstance(cap.study["tightenings_per_joint"], int)


# -- the exercise ---------------------------------------------------------------------------
def rejected(answer, *words):
    assert isinstance(answer, Answer) and not answer, repr(answer)
    low = answer.message.lower()
    assert all(w.lower() in low for w in words), answer.message
    return answer


SAMPLE = list(np.random.default_rng(1).normal(24.6, 0.35, 25))      # off-centre in 22.5 .. 27.5
LIMITS = (22.5, 27.5)


def _right():
    c = C.capability(SAMPLE, *LIMITS)
    return c


def test_exercise_reexported():
    assert checks.exercise_16_capability is exercise_16_capability


def test_exercise_worked_solution(params):
    c = _right()
    assert c.mean - LIMITS[0] < LIMITS[1] - c.mean           # the lower side is the smaller: min matters
    assert exercise_16_capability(params, SAMPLE, *LIMITS, c.cm, c.cmk)
    assert exercise_16_capability(params, np.array(SAMPLE), *LIMITS, round(c.cm, 3), round(c.cmk, 3))


def _wrong(kind):
    c = _right()
    x = np.asarray(SAMPLE)
    s0 = np.std(x)
    lsl, usl = LIMITS
    up, low = (usl - c.mean) / (3 * c.std), (c.mean - lsl) / (3 * c.std)
    return {
        "cm_sigma": ((usl - lsl) / c.std, c.cmk, ["Cm", "6 sigma"]),
        "cm_3sigma": ((usl - lsl) / (3 * c.std), c.cmk, ["3 sigma"]),
        "cm_population": ((usl - lsl) / (6 * s0), c.cmk, ["population"]),
        "cm_is_cmk": (c.cmk, c.cmk, ["that is cmk"]),
        "cmk_upper": (c.cm, up, ["upper side", "smaller"]),
        "cmk_max": (c.cm, max(up, low), ["smaller of the two sides"]),
        "cmk_6s": (c.cm, c.cmk / 2, ["6 s"]),
        "cmk_population": (c.cm, min(usl - c.mean, c.mean - lsl) / (3 * s0), ["population"]),
        "cmk_is_cm": (c.cm, c.cm, ["that is cm"]),
    }[kind]


@pytest.mark.parametrize("kind", ["cm_sigma", "cm_3sigma", "cm_population", "cm_is_cmk", "cmk_upper",
                                  "cmk_max", "cmk_6s", "cmk_population", "cmk_is_cm"])
def test_exercise_rejects_common_mistakes(params, kind):
    cm, cmk, words = _wrong(kind)
    rejected(exercise_16_capability(params, SAMPLE, *LIMITS, cm, cmk), *words)


@pytest.mark.parametrize("torques, lsl, usl, cm, cmk, words", [
    (SAMPLE, 22.5, 27.5, None, 1.0, ["no answer"]),
    (SAMPLE, 22.5, 27.5, "2.1", 1.0, ["text"]),
    ([25.0], 22.5, 27.5, 2.0, 1.0, ["two"]),
    ([25.0, 25.0], 22.5, 27.5, 2.0, 1.0, ["equal"]),
    (SAMPLE, 27.5, 22.5, 2.0, 1.0, ["below"]),
    ("abc", 22.5, 27.5, 2.0, 1.0, ["list or array"]),
])
def test_exercise_bad_input(params, torques, lsl, usl, cm, cmk, words):
    rejected(exercise_16_capability(params, torques, lsl, usl, cm, cmk), *words)


anything = st.one_of(st.none(), st.booleans(), st.text(max_size=5), st.floats(allow_nan=True, allow_infinity=True),
                     st.integers(-10 ** 9, 10 ** 9), st.lists(st.floats(allow_nan=True), max_size=4))


def test_exercise_never_raises(params):
    @settings(max_examples=60, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
    @given(st.tuples(anything, anything, anything, anything, anything))
    def run(args):
        answer = exercise_16_capability(params, *args)
        assert isinstance(answer, Answer) and answer.message and "\n" not in answer.message
        assert "could not evaluate" not in answer.message

    run()


# -- the command line -------------------------------------------------------------------------
def _cli(*args):
    return subprocess.run([sys.executable, "-m", "nutrunner_helpers", "capability", *args],
                          capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("args, words", [
    (["--n", "1"], "--n must be at least 2"),
    (["--n", "2.5"], "--n: expected a whole number"),
    (["--seed", "abc"], "--seed: expected a whole number"),
    (["--seed", "-3"], "--seed must not be negative"),
    (["--joint", "wobbly"], "not an ISO 5393 test joint"),
    (["--joint", "m8"], "not an ISO 5393 test joint"),
    (["--workers", "0"], "--workers must be at least 1"),
])
def test_cli_bad_arguments_exit_2_with_one_line(capsys, args, words):
    from nutrunner_helpers.__main__ import main

    assert main(["capability", *args]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], err


def test_cli_json_is_never_mixed_with_progress():
    """With the progress bar forced on, stdout is one JSON document and the bar is on stderr."""
    p = _cli("--joint", "soft", "--n", "6", "--seed", "2", "--workers", "1", "--progress", "always",
             "--format", "json")
    assert p.returncode in (0, 1), p.stderr
    out = json.loads(p.stdout)                       # nothing but the JSON on stdout
    assert out["n"] == 6 and out["joint"] == "soft" and out["verdict"] in ("pass", "fail")
    assert "tightening" in p.stderr                  # tqdm's bar went to stderr
    assert all(math.isfinite(out[k]) for k in ("mean_Nm", "std_Nm", "cm", "cmk"))


def test_cli_same_seed_same_numbers_whatever_the_workers(capsys):
    from nutrunner_helpers.__main__ import main

    out = []
    for workers in ("1", "2"):
        assert main(["capability", "--n", "8", "--seed", "4", "--workers", workers, "--progress", "never",
                     "--format", "json"]) in (0, 1)
        out.append(json.loads(capsys.readouterr().out))
    assert out[0] == out[1] and out[0]["n"] == 8


# -- the exact solver route (one small study) -----------------------------------------------------
@pytest.fixture(scope="module")
def bolt():
    from nutrunner_helpers.loading.parameters import load_bolt
    return load_bolt()


def test_iso_mean_against_the_energy_balance(params, cap, bolt):
    """The MC mean peak torque on the hard joint against tightening.energy_overshoot at the nominal draw.

    energy_overshoot is an upper estimate (it neglects the motor's torque in the delay and the
    brake), so the MC mean must lie between the target/E[gain] and it, within 2 %.
    """
    from nutrunner_helpers import program, tightening

    res = C.iso_capability(params, cap, bolt, "hard", n=12, seed=3)
    target = res["target"]
    joint = program.load_joint(params, "hard", target_torque=target)
    prog = program.load_program()
    mid = 0.5 * (cap.tool["delay_min"] + cap.tool["delay_max"])
    upper = tightening.energy_overshoot(params, joint, prog.final.speed, target,
                                        delay=mid + prog.measurement.period)
    mean = res["capability"].mean
    assert target * 0.98 < mean < upper * 1.02, (mean, target, upper)
    assert res["nok"] == 0


def test_m8_joint_rates_match_the_vdi_torque_rate(params, bolt):
    """Spring plus friction rate is vdi2230.torque_rate; the preload law meets F_yield at the yield angle."""
    from nutrunner_helpers import vdi2230 as V

    bj = C.m8_joint(params, bolt, 0.10, 0.14)
    k = V.bolt_stiffness(bolt.thread, bolt.resilience, params.screw.E, params.screw.L0)
    assert bj.joint.rate == pytest.approx(float(V.torque_rate(bolt.thread, 0.10, 0.14, k)), rel=1e-12)
    assert float(bj.preload(bj.joint.yield_angle)) == pytest.approx(bj.F_yield, rel=1e-12)
    # the joint's own torque law, turned back to a preload by the torque factor (another route)
    a = 0.5 * bj.joint.yield_angle
    T = bj.joint.torque(bj.joint.snug_angle + a) - bj.joint.prevailing_torque
    assert T / float(V.torque_factor(bolt.thread, 0.10, 0.14)) == pytest.approx(float(bj.preload(a)), rel=1e-12)


def test_run_same_results_in_forked_workers(cap):
    d = C.draw(cap, 12, 9)
    f = C.closed_form_run_one(20.0, 50.0, 5.0)
    one, two = C.run(f, d), C.run(f, d, workers=2)
    for key in one:
        assert np.array_equal(one[key], two[key])


def test_output_grid_does_not_change_the_results(params, cap, bolt):
    """The MC runs' 5 ms output grid against the solver's default grid, on both ISO joints and a bolt."""
    from nutrunner_helpers import program

    prog = program.load_program()
    d = C.draw(cap, 3, 2)
    for joint_of in (C.iso_joint_of(params, cap, bolt, "hard", prog.final.target_torque),
                     C.iso_joint_of(params, cap, bolt, "soft", prog.final.target_torque),
                     lambda dr: C.m8_joint(params, bolt, dr.mu_G, dr.mu_K)):
        coarse = C.run(C.TighteningRun(params, prog, joint_of), d)
        fine = C.run(C.TighteningRun(params, prog, joint_of, dt=2e-4), d)
        for key in ("peak_torque", "final_torque", "final_angle"):
            assert np.allclose(coarse[key], fine[key], rtol=1e-6, atol=0), key


def test_yield_torque_is_vdi2230s_torque_at_the_yield_preload(params):
    from nutrunner_helpers.loading.parameters import load_bolt

    bolt = load_bolt()
    for mu_G, mu_K in ((0.08, 0.10), (0.14, 0.16)):
        bj = C.m8_joint(params, bolt, mu_G, mu_K)
        vdi = float(V.tightening_torque(bolt.thread, bolt.grade, mu_G, mu_K, 1.0))    # M_A at F_M0.2 (nu = 1)
        assert C.yield_torque(bj) == pytest.approx(bj.joint.prevailing_torque + vdi, rel=1e-9)


def test_drive_torque_limit_is_where_the_cascade_stalls(params):
    """Aimed above the limit, the cascade settles at n k_M min(I_max, U/R): the current or the voltage limit.

    The 3564 K is voltage-limited (U/R < I_max), and its back-EMF brake against the
    report's joint settles slowly: 30 s of one step (cheap for the exact solver).
    """
    from nutrunner_helpers import tightening
    from nutrunner_helpers.models.program import Brake, Measurement, Program, Step

    t_drive = C.drive_torque_limit(params)
    cc = params.tasks["clamping_control"]
    step = Step(name="clamping", until="target_torque", speed=cc["reference"], max_time=30.0,
                target_torque=1.2 * t_drive)
    prog = Program(name="stall", steps=(step,), measurement=Measurement(sample_rate=1e9, filter_time=0.0, delay=0.0),
                   brake=Brake(mode="short_circuit", duration=0.02))
    r = tightening.tighten(params, prog, tightening.report_joint(params, 0.0), dt=1e-2)
    assert not r.ok
    held = r.sim.at("torque_transmission", r.steps[0]["t_end"])
    assert held == pytest.approx(t_drive, rel=1e-4)


def test_a_systematic_gain_moves_the_mean_by_the_threshold_it_sets(params, cap):
    """One gain g for the whole test (a tool's calibration) shuts off at target/g: the mean moves by target (1/g - 1).

    Route 1: the exact solver on the same draws with g fixed; route 2: the threshold's closed form.  They part by
    at most one sample's torque rise on the hard joint at the final speed, k w/f_s (the moved threshold falls at
    another phase of the sampling), and the scatter stays the friction's and the delay's: far below a random gain's.
    """
    from nutrunner_helpers import program
    from nutrunner_helpers.loading.parameters import load_bolt

    bolt, prog = load_bolt(), program.load_program()
    target, sg = prog.final.target_torque, cap.tool["transducer_std"]
    res = {g: C.iso_capability(params, cap, bolt, "hard", n=8, seed=3, gain=g)["capability"] for g in (None, 1.0, 1 + 2 * sg)}
    joint = program.load_joint(params, "hard", target_torque=target)
    one_sample = joint.rate * prog.final.speed / prog.measurement.sample_rate
    shift = res[1 + 2 * sg].mean - res[1.0].mean
    assert shift == pytest.approx(target * (1 / (1 + 2 * sg) - 1), abs=one_sample)
    assert abs(shift) > 3 * one_sample                              # the check sees a shift of this size
    assert res[1.0].std < 0.5 * res[None].std and res[1 + 2 * sg].std < 0.5 * res[None].std
    with pytest.raises(ValueError, match="gain must be a positive number"):
        C.iso_capability(params, cap, bolt, "hard", n=2, gain=0.0)
