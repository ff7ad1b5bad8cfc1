"""Every chattering guard trips on a constructed case, with the same named status on every run.

The guards judge the simulated trajectory alone (see hybrid.GUARDS), so the
status is a function of the inputs; the load test (test_load.py) runs the same
cases on a starved CPU.  Zeno is a bouncing ball (its bounces accumulate at a
finite time), not a physical case of the workbook: a self-locking thread that
holds the output at rest is a sliding mode, and runs to its horizon.
"""
import json
import subprocess
import sys

import numpy as np
import pytest

from nutrunner_helpers import simulation as S

CASES = """
import json, sys
import numpy as np
from nutrunner_helpers.loading.parameters import load_parameters
from nutrunner_helpers import hybrid as H, simulation as S, tasks as T
p = load_parameters()
out = {}

class Ball:
    # a ball dropped from 1 m, restitution 0.5: z = [height, velocity, t, 1]
    M = np.array([[0, 1, 0, 0], [0, 0, 0, -9.81], [0, 0, 0, 1], [0, 0, 0, 0]], float)
    def matrix(self, mode): return self.M
    def events(self, mode): return [H.Event("bounce", np.array([1.0, 0, 0, 0]), -1)]
    def apply(self, name, t, z, mode):
        z[0], z[1] = 0.0, -0.5 * z[1]
        return mode, False
    def signal_rows(self, mode): return {"height": np.array([1.0, 0, 0, 0])}
    def reference_matrix(self): return self.M

pieces, events, status = H.run(Ball(), np.array([1.0, 0, 0, 1]), 0, 3.0, 0.01)
out["zeno"] = [status, len(events), repr(events[-1][0])]
loop = S.drivetrain_loop(p, None, None, k_j=None, mu=0.6, open_loop_voltage=2.0)
r = S.simulate(loop, 2.0, n_samples=400)
out["self_locking"] = [r.status, repr(r.t[-1])]
# a limit cycle of about 120 switchings per second: 3600 in 30 s, judged with a cap of 500
# (the engine's cap is a work bound far above any case of the workbook)
H._MAX_EVENTS, cap = 500, H._MAX_EVENTS
r, _ = T.speed_pi(p, kp=0.0, ki=500.0, t_end=30.0)
out["cap"] = [r.status, len(r.events), repr(r.t[-1])]
out["cap_text"] = H._guard_texts()["cap"]
H._MAX_EVENTS = cap
H._MAX_RATE = 100.0      # the same limit cycle switches about 120 times per second
r, _ = T.speed_pi(p, kp=0.0, ki=500.0, t_end=30.0)
out["rate"] = [r.status, len(r.events), repr(r.t[-1])]
r, _ = T.speed_pi(p, kp=0.0, ki=0.0)
out["idle"] = [r.status, r.flags]
r, _ = T.rundown_pi(p, kp=1.2, ki=200.0)
out["rest_on_limit"] = [r.status, len([e for e in r.events if e[1] != "ref"])]
print(json.dumps(out))
"""


def run_cases(prefix=()):
    out = subprocess.run([*prefix, sys.executable, "-c", CASES], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


@pytest.fixture(scope="module")
def two_runs():
    return run_cases(), run_cases()


def test_each_guard_names_itself(two_runs):
    first, _ = two_runs
    assert first["zeno"][0] == S.GUARDS["zeno"]
    # the bounces of a ball dropped from 1 m with restitution 0.5 end at 3 sqrt(2 h/g) = 1.355 s
    assert float(first["zeno"][2].split("(")[-1].rstrip(")")) == pytest.approx(3 * (2 / 9.81) ** 0.5, rel=1e-6)
    assert first["self_locking"] == ["ok", repr(np.float64(2.0))], "a self-locking thread is no chatter"
    assert first["cap"][0] == first["cap_text"] and first["cap"][1] == 501
    assert first["rate"][0].startswith("chattering: more than 100 switching events per simulated second")
    assert first["idle"][0].startswith("controller idle")
    assert first["rest_on_limit"] == ["ok", 3], "a loop resting on 0 V is not chattering"


def test_two_runs_give_the_same_statuses_and_instants(two_runs):
    first, second = two_runs
    assert first == second


def test_every_status_sentence_has_its_kind():
    """Statuses are sentences; callers compare their kinds (hybrid.Status), never first words."""
    from nutrunner_helpers.solver.hybrid import GUARDS, Status, status_kind

    assert {status_kind(text) for text in GUARDS.values()} == {Status.CHATTERING}
    assert status_kind("ok") is Status.OK and status_kind("target reached") is Status.TARGET_REACHED
    assert status_kind("unstable") is Status.UNSTABLE
    assert status_kind("controller idle: P = I = 0 applies no voltage") is Status.IDLE
    assert status_kind("did not reach the target torque within t_max") is Status.NOT_REACHED
    assert status_kind("solver failed: step size too small") is Status.SOLVER_FAILED
    assert status_kind("okay") is Status.ENDED_EARLY          # a prefix is not a kind
    assert status_kind("chattering-ish") is Status.ENDED_EARLY
    import json
    assert json.loads(json.dumps({"kind": Status.CHATTERING})) == {"kind": "chattering"}


class _TwoClocks:
    """x' = -x, z = [x, t, 1]; at 0.5 s a clock enters a mode whose next clock comes 1e-13 of it later
    (a hair past the grid point the chunk starts on), beside an event that never fires."""

    M = np.array([[-1.0, 0, 0], [0, 0, 1.0], [0, 0, 0]])
    T_B = 0.5 * (1 + 1e-13)

    def matrix(self, mode):
        return self.M

    def events(self, mode):
        from nutrunner_helpers.solver import hybrid as H

        low = H.Event("x_low", np.array([1.0, 0, -1e-9]), -1)
        if mode == 0:
            return [H.Event("a", np.array([0, 1.0, -0.5]), +1, clock=True), low]
        if mode == 1:
            return [H.Event("b", np.array([0, 1.0, -self.T_B]), +1, clock=True), low]
        return [low]

    def apply(self, name, t, z, mode):
        return mode + 1, False

    def signal_rows(self, mode):
        return {"x": np.array([1.0, 0, 0])}

    def reference_matrix(self):
        return self.M


def test_a_clock_a_hair_past_a_grid_point_makes_no_empty_chunk():
    """A chunk ends at the mode's next clock event, and at least one grid step on: a clock 1e-13 past
    the grid point the chunk starts on once made an empty chunk, and the run spun until the wall limit."""
    from nutrunner_helpers.solver import hybrid as H

    pieces, events, status = H.run(_TwoClocks(), np.array([1.0, 0.0, 1.0]), 0, 0.6, 1e-4)
    assert status == "horizon" and [e[1] for e in events] == ["a", "b"]
    assert events[0][0] == 0.5 and events[1][0] == _TwoClocks.T_B
    assert pieces[-1].t[-1] == pytest.approx(0.6, rel=1e-12)
    assert pieces[-1].Z[0, -1] == pytest.approx(np.exp(-0.6), rel=1e-12)
