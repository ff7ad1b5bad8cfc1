"""Searches over runs: a failed run is an error, never a result (issue 20, item 4).

Fake runners with chosen statuses show what each search does with them; the
report's motor checks the normal case against a brute-force scan.
"""
import math
from types import SimpleNamespace as NS

import numpy as np
import pytest

from nutrunner_helpers import battery as bat, capability as cap, tasks, thermal as th, workshift as ws
from nutrunner_helpers.studies.tasks import NOT_REACHED, SearchError

ZENO = "chattering (Zeno): 12 switching events within 1e-09 s"


@pytest.fixture(scope="module")
def pk(params):
    return bat.pack(params)


def run(status, flags=()):
    return NS(status=status, flags=list(flags))


def fake_tightening(outcome, calls):
    """A runner whose run at state of charge s is ``outcome(s)``: True, False or a failed status."""
    def runner(params, pk=None, soc=1.0, n_samples=0):
        calls.append(soc)
        o = outcome(soc)
        if isinstance(o, str):
            return NS(reached=False, runs=(run("ok"), run(o, [o])))
        if o:
            return NS(reached=True, runs=(run("ok"), run("target reached")))
        return NS(reached=False, runs=(run("ok"), run(NOT_REACHED, [NOT_REACHED])))
    return runner


def test_run_failure_tells_results_from_failures():
    assert tasks.run_failure(run("target reached")) == ""
    assert tasks.run_failure(run(NOT_REACHED, [NOT_REACHED])) == ""
    assert tasks.run_failure(run(ZENO, [ZENO])) == ZENO
    assert tasks.run_failure(run("unstable", ["unstable", NOT_REACHED])) == "unstable"
    assert tasks.run_failure(run("target reached", ["unstable"])) == "unstable"     # reached, but flagged


@pytest.mark.parametrize("controller", ["report", "cascade"])
def test_a_failed_run_on_the_grid_raises_with_its_charge(monkeypatch, params, pk, controller):
    calls = []
    runner = fake_tightening(lambda s: ZENO if abs(s - pk.soc[8]) < 1e-9 else s > 0.03, calls)
    monkeypatch.setattr(ws, "tightening" if controller == "report" else "cascade_tightening", runner)
    with pytest.raises(SearchError, match=rf"{100 * pk.soc[8]:.4g} % charge ended 'chattering \(Zeno\)"):
        ws.soc_target_lost(params, pk, controller=controller)


def test_a_failed_run_inside_the_bracket_raises(monkeypatch, params, pk):
    lo, hi = pk.soc[2], pk.soc[3]                  # reached from hi up, missed at lo; fails in between
    calls = []
    monkeypatch.setattr(ws, "tightening", fake_tightening(
        lambda s: "unstable" if lo < s < hi else s >= hi, calls))
    with pytest.raises(SearchError, match=rf"{100 * 0.5 * (lo + hi):.4g} % charge ended 'unstable'"):
        ws.soc_target_lost(params, pk)


def test_non_monotone_pass_fail_is_reported(monkeypatch, params, pk):
    island = (pk.soc[7], pk.soc[8])                # missed on two table points, reached around them
    monkeypatch.setattr(ws, "tightening", fake_tightening(lambda s: not (island[0] <= s <= island[1] or s < 0.02), []))
    with pytest.raises(SearchError, match=rf"not monotone.*{100 * island[0]:.4g} % missed, {100 * island[1]:.4g} % missed"):
        ws.soc_target_lost(params, pk)
    monkeypatch.setattr(ws, "tightening", fake_tightening(lambda s: s < 0.5, []))   # lost when full: not monotone
    with pytest.raises(SearchError, match="not monotone"):
        ws.soc_target_lost(params, pk)


def test_the_bracket_joins_a_reached_and_a_missed_run(monkeypatch, params, pk):
    s_true = 0.5 * (pk.soc[4] + pk.soc[5]) + 0.00123
    calls = []
    monkeypatch.setattr(ws, "tightening", fake_tightening(lambda s: s >= s_true, calls))
    got = ws.soc_target_lost(params, pk)
    assert s_true <= got < s_true + 1e-3
    bisected = calls[len(pk.soc):]                 # after the table points (1.0 is one of them)
    assert bisected and all(pk.soc[4] < s < pk.soc[5] for s in bisected)
    # never lost / lost even when full
    monkeypatch.setattr(ws, "tightening", fake_tightening(lambda s: True, []))
    assert ws.soc_target_lost(params, pk) == 0.0
    monkeypatch.setattr(ws, "tightening", fake_tightening(lambda s: False, []))
    assert ws.soc_target_lost(params, pk) == 1.0


def test_the_report_motor_against_a_brute_force_scan(params, pk):
    """The report's tightening from the pack: the search against a scan at 2e-3 steps."""
    def reached(s):
        t = ws.tightening(params, pk, s, n_samples=300)
        assert ws.failure(t) == "", f"{s}: {ws.failure(t)}"
        return t.reached

    got = ws.soc_target_lost(params, pk, n_samples=300)      # the output grid: reaching is an event
    table = [reached(s) for s in pk.soc]
    k = table.index(True)                          # the first table point that reaches
    assert k > 0 and all(table[k:]), "the scan expects the report's tightening to be lost only near empty"
    fine = np.arange(pk.soc[k - 1], pk.soc[k] + 2e-3, 2e-3)
    first = fine[[reached(s) for s in fine].index(True)]
    assert abs(got - first) < 3e-3
    assert reached(got) and not reached(got - 1.5e-3)


# -- the aim torque ----------------------------------------------------------------
def fake_clamping(outcome, calls, slope=10e6):
    """``clamping_run`` whose run aimed at T ends ``outcome(T)`` with stress ``slope * T`` [Pa]."""
    def clamping_run(params, controller, T, mu=0.0):
        calls.append(T)
        o = outcome(T)
        status = o if isinstance(o, str) else "target reached" if o else NOT_REACHED
        return run(status, [] if status == "target reached" else [status]), {"stress": slope * T}
    return clamping_run


def test_aim_torque_normal_case_and_failures(monkeypatch, params):
    calls = []
    monkeypatch.setattr(tasks, "clamping_run", fake_clamping(lambda T: T < 40.0, calls))
    got = tasks.aim_torque_for_stress(params, None, sigma=300e6)
    assert got == pytest.approx(30.0, abs=1e-5)                    # 300 MPa / (10 MPa per N m)
    assert any(T >= 40.0 for T in calls)                           # the top was shrunk past misses
    # a failed run where the bracket is shrunk: named, not taken for a miss
    monkeypatch.setattr(tasks, "clamping_run", fake_clamping(lambda T: ZENO if T >= 40.0 else True, []))
    with pytest.raises(SearchError, match=r"aimed at 60 N m ended 'chattering \(Zeno\)"):
        tasks.aim_torque_for_stress(params, None, sigma=300e6)
    # a failed run inside the bracket, during the root search
    monkeypatch.setattr(tasks, "clamping_run", fake_clamping(lambda T: "unstable" if 25 < T < 35 else True, []))
    with pytest.raises(SearchError, match="ended 'unstable'"):
        tasks.aim_torque_for_stress(params, None, sigma=300e6)
    # a run that reached but is flagged is no result either
    monkeypatch.setattr(tasks, "clamping_run", lambda p, c, T, mu=0.0: (run("target reached", ["unstable"]),
                                                                      {"stress": 10e6 * T}))
    with pytest.raises(SearchError, match="aimed at 5 N m ended 'unstable'"):
        tasks.aim_torque_for_stress(params, None, sigma=300e6)


# -- the 2 % final speed -----------------------------------------------------------
def fake_tighten(overshoot, calls):
    """``tighten`` whose run at final speed w [rad/s] overshoots ``overshoot(w)``, or is NOK with that text."""
    def tighten(params, program, joint=None, final_speed=None, from_snug=False):
        calls.append(final_speed)
        o = overshoot(final_speed)
        if isinstance(o, str):
            return NS(ok=False, nok=[o], overshoot=0.0)
        return NS(ok=True, nok=[], overshoot=o)
    return tighten


def test_final_speed_search(monkeypatch, params):
    speeds = np.linspace(3.0, 25.0, 10)
    calls = []
    monkeypatch.setattr(cap, "tighten", fake_tighten(lambda w: 0.002 * w, calls))
    got = cap.final_speed_for_overshoot(params, None, None, speeds, limit=0.02, bisections=12)
    assert 10.0 - (speeds[1] - speeds[0]) / 2 ** 12 <= got <= 10.0
    mono = lambda w: 0.002 * w                                     # noqa: E731
    monkeypatch.setattr(cap, "tighten", fake_tighten(lambda w: "run ended early: " + ZENO if 11 < w < 13 else mono(w), []))
    with pytest.raises(SearchError, match=rf"at {speeds[4] * 30 / math.pi:.4g} rpm is NOK \(run ended early: chattering"):
        cap.final_speed_for_overshoot(params, None, None, speeds)
    monkeypatch.setattr(cap, "tighten", fake_tighten(lambda w: 0.03 if 5 < w < 6 else mono(w), []))
    with pytest.raises(SearchError, match="does not bracket the limit once"):
        cap.final_speed_for_overshoot(params, None, None, speeds)
    monkeypatch.setattr(cap, "tighten", fake_tighten(lambda w: 0.0, []))
    with pytest.raises(SearchError, match="does not bracket"):
        cap.final_speed_for_overshoot(params, None, None, speeds)


# -- the heat pulse and the highest rate -------------------------------------------
def test_a_failed_run_gives_no_pulse_and_no_rate(params):
    t = np.linspace(0.0, 0.1, 11)
    sig = {"current": np.full_like(t, 10.0), "speed_motor": np.full_like(t, 100.0)}
    good = type("R", (), {"status": NOT_REACHED, "flags": [NOT_REACHED], "t": t,
                          "__getitem__": lambda self, k: sig[k]})()
    pulse = th.pulse_from_runs(params, [good])                     # missed the target: still heat
    assert pulse.i_sq == pytest.approx(100.0)
    bad = type("R", (), {"status": ZENO, "flags": [ZENO], "t": t, "__getitem__": lambda self, k: sig[k]})()
    with pytest.raises(SearchError, match=r"run 2 of the tightening ended 'chattering \(Zeno\)"):
        th.pulse_from_runs(params, [good, bad])
    net = ws.heat_network(params)
    with pytest.raises(ValueError, match="max_rate: the pulse must be finite"):
        th.max_rate(net, th.Pulse(duration=1.0, i_sq=math.nan))
