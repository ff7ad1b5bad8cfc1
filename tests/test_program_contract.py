"""A tightening's verdict is the program's whole contract (issue 21): hostile programs.

Three classes of case, each bounded in CPU time (:func:`_cpu_bound`):

* ``REFUSED``: the program file (or the program on its joint) is refused in one
  line that names the file or the program, the step and the key, with names
  from data escaped;
* ``OK``: the run is OK, checked against what the result itself reports (the
  step log's torques and angles, the final torque inside the window computed
  here from the target);
* ``NOK``: the run is NOK, with a reason naming the window or the limit, and
  the value behind it checked from the result's own numbers.

The rows of issue 21's table are the cases named ``issue_*``.
"""
from __future__ import annotations

import copy
import math
import time

import pytest
import yaml

from nutrunner_helpers import tightening
from nutrunner_helpers.loading.parameters import ParameterError, load_parameters
from nutrunner_helpers.models.drivetrain import gear_ratio
from nutrunner_helpers.models.program import DEFAULT_PROGRAM, Joint, load_joint, load_program

#: CPU seconds one case may take (a run is about 0.1 s; a refusal far less).
CPU_LIMIT = 20.0
#: The window the program module states as its default: the target +- 10 %.
TOL = 0.10


@pytest.fixture(autouse=True)
def _cpu_bound():
    t0 = time.process_time()
    yield
    used = time.process_time() - t0
    assert used < CPU_LIMIT, f"the case took {used:.1f} s of CPU"


@pytest.fixture(scope="module")
def params():
    return load_parameters()


def _base() -> dict:
    """The default program with short step times (every run stays short)."""
    d = yaml.safe_load(DEFAULT_PROGRAM.read_text())
    d["steps"][0]["max_time"] = {"value": 3, "unit": "s"}
    d["steps"][1]["max_time"] = {"value": 1.5, "unit": "s"}
    return d


def _step(name, until, **kw) -> dict:
    out = {"name": name, "until": until, "speed": {"value": 60, "unit": "rpm"},
           "max_time": {"value": 1.5, "unit": "s"}}
    for key, (value, unit) in kw.items():
        out[key] = {"value": value, "unit": unit}
    return out


def _write(tmp_path, doc) -> str:
    path = tmp_path / "prog.yaml"
    path.write_text(doc if isinstance(doc, str) else yaml.safe_dump(doc, allow_unicode=True))
    return path


def _changed(change) -> dict:
    d = _base()
    change(d)
    return d


def _set(where, key, value, unit=None):
    """A change: ``steps[where][key] = {value, unit}`` (``where`` "m" for measurement, "b" brake)."""
    def change(d):
        sect = d["measurement"] if where == "m" else d["brake"] if where == "b" else d["steps"][where]
        sect[key] = value if unit is None else {"value": value, "unit": unit}
    return change


def _drop(where, key):
    def change(d):
        del d["steps"][where][key]
    return change


def _insert(i, step):
    def change(d):
        d["steps"].insert(i, step)
    return change


def _do(*changes):
    def change(d):
        for c in changes:
            c(d)
    return change


def _steps_n(n):
    """A rundown, n - 2 rising intermediate target steps and the final step."""
    def change(d):
        mids = [_step(f"pre{k}", "target_torque", target_torque=(4 + 2 * k, "Nm")) for k in range(n - 2)]
        d["steps"][1:1] = mids
    return change


# -- refused when the program loads: (id, change, what the one line must name) ----------------------
REFUSED = [
    ("issue_10_steps", _steps_n(10), "steps: 10 steps, at most 8"),
    ("9_steps", _steps_n(9), "at most 8"),
    ("issue_intermediate_30_above_final_25", _insert(1, _step("pre", "target_torque", target_torque=(30, "Nm"))),
     "steps[2].target_torque: 25 N m is not above 30 N m"),
    ("issue_target_2_below_snug_2.5", _do(_set(1, "target_torque", 2, "Nm"), _drop(1, "angle_min"),
                                          _drop(1, "angle_max")), "steps[1].target_torque: 2 N m is not above 2.5"),
    ("issue_snug_30_above_target_25", _set(0, "snug_torque", 30, "Nm"), "steps[1].target_torque"),
    ("issue_delay_100_ms", _set("m", "delay", 100, "ms"), "measurement.delay: 100 ms, at most 2 ms"),
    ("issue_one_step_angle_window_no_snug", lambda d: d["steps"].pop(0), "steps[0].angle_min: an angle is measured from snug"),
    ("issue_until_angle_no_snug", lambda d: d["steps"].__setitem__(slice(None), [
        _step("turn", "angle", angle=(90, "deg"))]), "steps[0].angle: an angle is measured from snug"),
    ("target_in_N_mm", _set(1, "target_torque", 25, "N*mm"), "steps[1].target_torque"),
    ("target_as_text", _set(1, "target_torque", "25", "Nm"), "steps[1].target_torque"),
    ("target_nan", _set(1, "target_torque", float("nan"), "Nm"), "steps[1].target_torque"),
    ("negative_speed", _set(1, "speed", -60, "rpm"), "steps[1].speed"),
    ("speed_ratio_150_percent", _set(0, "speed_ratio", 150, "%"), "steps[0].speed_ratio"),
    ("max_time_zero", _set(1, "max_time", 0, "s"), "steps[1].max_time"),
    ("max_time_1e5_s", _set(1, "max_time", 1e5, "s"), "steps[1].max_time: 1e+05 s, at most 60 s"),
    ("brake_1e5_s", _set("b", "duration", 1e5, "s"), "brake.duration"),
    ("sample_rate_1_Hz", _set("m", "sample_rate", 1, "Hz"), "measurement.sample_rate"),
    ("filter_1_s", _set("m", "filter_time", 1, "s"), "measurement.filter_time"),
    ("delay_2.5_ms_above_10_samples", _set("m", "delay", 2.5, "ms"), "measurement.delay"),
    ("angle_min_above_max", _set(1, "angle_min", 800, "deg"), "steps[1].angle_min: must lie below angle_max"),
    ("torque_limit_below_target", _set(1, "torque_limit", 20, "Nm"), "steps[1].torque_limit"),
    ("torque_limit_below_snug", _set(0, "torque_limit", 2, "Nm"), "steps[0].torque_limit"),
    ("torque_min_above_target", _set(1, "torque_min", 26, "Nm"), "steps[1].torque_min"),
    ("torque_max_below_target", _set(1, "torque_max", 24, "Nm"), "steps[1].torque_max"),
    ("torque_min_above_torque_max", _do(_set(1, "torque_min", 25, "Nm"), _set(1, "torque_max", 25, "Nm")),
     "steps[1].torque_min: must lie below torque_max"),
    ("torque_window_on_intermediate", _insert(1, _step("pre", "target_torque", target_torque=(15, "Nm"),
                                                       torque_max=(16, "Nm"))), "steps[1].torque_max: only the final"),
    ("snug_step_second", lambda d: d["steps"].reverse(), "steps[1].until"),
    ("last_step_snug", lambda d: d["steps"].pop(1), "steps[0].until: the last step must shut off"),
    ("two_snug_steps", _insert(1, _step("snug2", "snug", snug_torque=(3, "Nm"))), "only the first step may stop at snug"),
    ("angle_steps_falling", _do(_insert(1, _step("a1", "angle", angle=(20, "deg"))),
                                _insert(2, _step("a2", "angle", angle=(10, "deg")))),
     "steps[2].angle: 10 degrees from snug is not above 20"),
    ("angle_step_beyond_its_window", _insert(1, _step("a1", "angle", angle=(90, "deg"), angle_max=(45, "deg"))),
     "steps[1].angle"),
    ("missing_max_time", _drop(1, "max_time"), "steps[1].max_time: missing key"),
    ("missing_until", _drop(1, "until"), "steps[1].until: missing key"),
    ("unknown_until", _set(1, "until", "torque"), "steps[1].until"),
    ("typo_key", _set(1, "taget_torque", 25, "Nm"), "steps[1].taget_torque: unknown key"),
    ("target_step_without_target", _drop(1, "target_torque"), "steps[1].until: 'target_torque' needs"),
    ("no_steps", lambda d: d.__setitem__("steps", []), "steps"),
    ("same_step_name_twice", _set(1, "name", "rundown"), "steps[1].name"),
    ("yield_ratio_zero", _do(_set(1, "until", "yield"), _set(1, "yield_ratio", 0, "%"),
                             _set(1, "gradient_arm_angle", 5, "deg")), "steps[1].yield_ratio"),
    ("yield_without_arming_angle", _do(_set(1, "until", "yield"), _set(1, "yield_ratio", 50, "%")),
     "steps[1].gradient_arm_angle"),
    ("empty_name", lambda d: d.__setitem__("name", ""), "name"),
    ("ansi_program_name", lambda d: d.__setitem__("name", "ok\x1b[2K\rresult           OK"), r"\x1b"),
    ("newline_program_name", lambda d: d.__setitem__("name", "two-step\nresult           OK"), r"\n"),
    ("bidi_step_name", _set(1, "name", "final\u202eKO"), r"\u202e"),
    ("tab_step_name", _set(0, "name", "run\tdown"), r"\t"),
]


@pytest.mark.parametrize("change, what", [c[1:] for c in REFUSED], ids=[c[0] for c in REFUSED])
def test_refused_in_one_line(tmp_path, change, what):
    with pytest.raises(ParameterError) as exc:
        load_program(_write(tmp_path, _changed(change)))
    msg = str(exc.value)
    assert "prog.yaml: " in msg, msg
    assert what in msg, msg
    assert msg.isprintable(), repr(msg)                      # one line, no escape reaches the terminal


@pytest.mark.parametrize("text, what", [
    ("- just\n- a list\n", "prog.yaml"),
    ("name: [unclosed\n", "prog.yaml"),
], ids=["yaml_list", "yaml_broken"])
def test_malformed_yaml_refused_in_one_line(tmp_path, text, what):
    with pytest.raises(ParameterError) as exc:
        load_program(_write(tmp_path, text))
    assert what in str(exc.value) and "\n" not in str(exc.value)


def test_issue_until_yield_on_the_hard_joint_is_refused(params, tmp_path):
    prog = load_program(_write(tmp_path, _changed(_do(
        _set(1, "until", "yield"), _set(1, "yield_ratio", 50, "%"), _set(1, "gradient_arm_angle", 5, "deg"),
        _drop(1, "target_torque")))))
    with pytest.raises(ValueError) as exc:
        tightening.tighten(params, prog, joint="hard")
    msg = str(exc.value)
    assert "joint hard" in msg and "steps[1].until" in msg and "no yield" in msg and "\n" not in msg


def test_a_program_built_in_code_without_snug_is_refused_before_the_run(params):
    prog = load_program()
    single = type(prog)(name="one angle step", steps=(prog.final.__class__(
        name="turn", until="angle", speed=prog.final.speed, max_time=0.5, angle=math.radians(20)),),
        measurement=prog.measurement, brake=prog.brake)
    with pytest.raises(ValueError, match=r"steps\[0\]\.angle: an angle is measured from snug"):
        tightening.tighten(params, single, joint="hard")
    r = tightening.tighten(params, single, joint="hard", from_snug=True)     # snug known: the run goes
    assert r.ok and r.steps[0]["ended_by"] == "shut-off" and r.final_angle >= math.radians(20), r.nok


def test_cli_prints_an_escaped_name_on_one_line(tmp_path, capsys):
    from nutrunner_helpers.__main__ import main

    path = _write(tmp_path, _changed(lambda d: d.__setitem__("name", "x\x1b[32m\nresult           OK")))
    assert main(["tighten", "--program", str(path)]) == 2
    out = capsys.readouterr()
    assert out.out == "" and "\x1b" not in out.err and len(out.err.strip().splitlines()) == 1, out.err


# -- OK verdicts, checked against the result's own numbers ---------------------------------------------------
def _window_ok(r, target):
    """The final torque inside target +- TOL and the angle inside 5 .. 720 degrees, recomputed here."""
    assert target * (1 - TOL) <= r.final_torque <= target * (1 + TOL), r.final_torque
    assert math.radians(5) <= r.final_angle <= math.radians(720), math.degrees(r.final_angle)


@pytest.mark.parametrize("joint", ["hard", "soft", "m8"])
def test_issue_rundown_pre_15_final_25_runs_every_step(params, tmp_path, joint):
    prog = load_program(_write(tmp_path, _changed(_insert(1, _step("pre", "target_torque",
                                                                    target_torque=(15, "Nm"))))))
    r = tightening.tighten(params, prog, joint=joint)
    assert r.ok, r.nok
    names = [s["name"] for s in r.steps]
    assert names == ["rundown", "pre", "final", "brake"], names
    pre = r.steps[1]
    assert pre["ended_by"] == "target torque" and 15.0 <= pre["torque_end_Nm"] < 25.0, pre
    assert r.steps[2]["ended_by"] == "shut-off" and r.steps[2]["t_start"] == pre["t_end"]
    assert r.shutoff_torque >= 25.0
    _window_ok(r, 25.0)


@pytest.mark.parametrize("joint", ["hard", "soft"])
def test_issue_an_angle_step_in_the_middle(params, tmp_path, joint):
    prog = load_program(_write(tmp_path, _changed(_insert(1, _step("turn", "angle", angle=(10, "deg"))))))
    r = tightening.tighten(params, prog, joint=joint)
    assert r.ok, r.nok
    turn = r.steps[1]
    assert turn["name"] == "turn" and turn["ended_by"] == "angle" and 10.0 <= turn["angle_end_deg"] < 12.0, turn
    assert r.shutoff_torque >= 25.0
    _window_ok(r, 25.0)


def test_eight_steps_are_allowed_and_each_reaches_its_target(params, tmp_path):
    prog = load_program(_write(tmp_path, _changed(_steps_n(8))))
    r = tightening.tighten(params, prog, joint="soft")
    assert r.ok, r.nok
    assert len(r.steps) == 9
    for k, s in enumerate(r.steps[1:7]):
        assert s["ended_by"] == "target torque" and s["torque_end_Nm"] >= 4 + 2 * k, s
    _window_ok(r, 25.0)


def test_delay_at_its_bound_is_accepted_and_ok(params, tmp_path):
    prog = load_program(_write(tmp_path, _changed(_set("m", "delay", 2, "ms"))))
    r = tightening.tighten(params, prog, joint="hard")
    assert r.ok, r.nok
    assert r.shutoff_time - r.steps[1]["t_start"] > 0
    _window_ok(r, 25.0)


def test_a_printable_unicode_name_is_kept_as_is(params, tmp_path):
    name = "Endanzug Ø8 – 25 N·m"
    prog = load_program(_write(tmp_path, _changed(lambda d: d.__setitem__("name", name))))
    r = tightening.tighten(params, prog, joint="hard")
    assert r.ok and r.to_dict()["program"] == name


def test_a_yielding_bolt_under_yield_control_is_ok(params):
    hard = load_joint(params, "hard")
    bolt = Joint(**{**hard.__dict__, "name": "bolt", "yield_angle": math.radians(20), "plastic_ratio": 0.05})
    prog = load_program().with_final(until="yield", yield_ratio=0.5, target_torque=None,
                                     gradient_arm_angle=math.radians(5), max_time=1.0)
    r = tightening.tighten(params, prog, joint=bolt)
    assert r.ok, r.nok
    assert r.sim.at("joint_angle", r.shutoff_time) > bolt.yield_angle
    assert r.to_dict()["torque_window_Nm"] == [None, None]          # no target: no default torque window


# -- NOK verdicts with their reasons -------------------------------------------------------------------------
def test_overshoot_above_the_torque_window_is_nok(params, tmp_path):
    prog = load_program(_write(tmp_path, _changed(_set(1, "torque_max", 25.05, "Nm"))))
    r = tightening.tighten(params, prog, joint="hard")
    assert r.final_torque > 25.05                          # the hard joint overshoots by more than 0.2 %
    assert not r.ok and len(r.nok) == 1, r.nok
    assert r.nok[0] == f"final: final torque {r.final_torque:.4g} N m above the torque window 22.5 .. 25.05 N m"


def test_default_window_catches_a_large_overshoot(params, tmp_path):
    """A hard joint made 20 times stiffer and a 2 ms delay: the torque climbs past target + 10 %."""
    hard = load_joint(params, "hard")
    stiff = Joint(**{**hard.__dict__, "spring_rate": 20 * hard.spring_rate, "friction_rate": 20 * hard.friction_rate})
    prog = load_program(_write(tmp_path, _changed(_do(_set("m", "delay", 2, "ms"), _set(1, "angle_min", 0, "deg")))))
    r = tightening.tighten(params, prog, joint=stiff)
    assert r.final_torque > 27.5, r.final_torque
    assert not r.ok and any("above the torque window 22.5 .. 27.5 N m" in x for x in r.nok), r.nok


def test_angle_below_the_window_is_nok_with_the_value(params, tmp_path):
    prog = load_program(_write(tmp_path, _changed(_set(1, "angle_min", 200, "deg"))))
    r = tightening.tighten(params, prog, joint="hard")
    assert r.final_angle < math.radians(200)
    assert not r.ok and r.nok == [f"final: angle {math.degrees(r.final_angle):.4g} degrees from snug, below "
                                  "the window 200 .. 720 degrees"], r.nok


def test_angle_above_the_window_is_nok(params, tmp_path):
    prog = load_program(_write(tmp_path, _changed(_set(1, "angle_max", 10, "deg"))))
    r = tightening.tighten(params, prog, joint="hard")
    assert not r.ok and len(r.nok) >= 1 and "angle above the window's 10 degrees" in r.nok[0], r.nok
    assert r.shutoff_time is None                          # aborted, not shut off


def test_an_intermediate_step_that_times_out_is_nok(params, tmp_path):
    prog = load_program(_write(tmp_path, _changed(_insert(1, _step(
        "pre", "target_torque", target_torque=(15, "Nm"), max_time=(0.01, "s"))))))
    r = tightening.tighten(params, prog, joint="soft")
    assert not r.ok and r.nok[0] == "pre: not done within its 0.01 s", r.nok
    assert [s["name"] for s in r.steps] == ["rundown", "pre", "brake"]


def test_a_final_step_that_times_out_is_nok(params, tmp_path):
    prog = load_program(_write(tmp_path, _changed(_set(1, "max_time", 0.05, "s"))))
    r = tightening.tighten(params, prog, joint="soft")
    assert not r.ok and r.nok == ["final: not done within its 0.05 s"], r.nok
    assert r.shutoff_time is None and r.final_torque < 25.0


def test_a_stall_at_the_current_limit_is_not_read_as_yield(params):
    """A bolt that yields far beyond what the drive can give: before issue 21 the stall was
    taken for yield and the run was OK at the stall torque."""
    hard = load_joint(params, "hard")
    bolt = Joint(**{**hard.__dict__, "name": "strong bolt", "yield_angle": math.radians(300), "plastic_ratio": 0.05})
    prog = load_program().with_final(until="yield", yield_ratio=0.5, target_torque=None,
                                     gradient_arm_angle=math.radians(5), max_time=1.5, angle_max=None)
    r = tightening.tighten(params, prog, joint=bolt)
    assert not r.ok and r.shutoff_time is None, r.nok
    assert any("not read as yield" in x for x in r.nok), r.nok
    stall = gear_ratio(params) * params.motor.kM * r.tuning.i_max
    assert 0.9 * stall <= r.final_torque <= 1.001 * stall       # near the drive's largest torque
    a_end = r.sim.at("joint_angle", r.sim.t[-1])
    assert a_end < bolt.yield_angle                              # and the joint never yielded


def test_the_window_keys_are_in_the_json(params):
    d = tightening.tighten(params, joint="hard").to_dict()
    assert d["torque_window_Nm"] == pytest.approx([22.5, 27.5])
    assert d["angle_window_deg"] == pytest.approx([5.0, 720.0])
    assert d["torque_window_Nm"][0] <= d["final_torque_Nm"] <= d["torque_window_Nm"][1]


def test_the_contract_counts():
    """The suite keeps at least 40 program cases (issue 21)."""
    assert len(REFUSED) >= 40


def _sanity_base_is_valid(tmp_path):
    return load_program(_write(tmp_path, _base()))


def test_the_base_program_is_valid_and_ok(params, tmp_path):
    r = tightening.tighten(params, _sanity_base_is_valid(tmp_path), joint="hard")
    assert r.ok, r.nok
    _window_ok(r, 25.0)


def test_deep_copies_do_not_leak_between_cases():
    a, b = _base(), _base()
    a["steps"][0]["name"] = "x"
    assert b["steps"][0]["name"] == "rundown" and copy.deepcopy(a) == a
