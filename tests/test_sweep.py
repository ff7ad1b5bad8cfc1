"""Sweeps through any ``concurrent.futures.Executor`` (issue 22, part 7).

The capability study's tightenings give the same arrays serially, in a
thread pool, in a process pool and on a dask cluster: each draw's result
depends on the draw alone, and the results come back in the order of the
draws.  The parameter objects pickle (they travel to other processes) and
are read-only again when they arrive.
"""
import pickle
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from nutrunner_helpers.loading.parameters import load_bolt, load_capability
from nutrunner_helpers.studies import capability as C
from nutrunner_helpers.studies.sweep import map_runs, process_pool


@pytest.fixture(scope="module")
def study(params):
    cap, bolt = load_capability(), load_bolt()
    prog = C.load_program(params=params)
    runner = C.TighteningRun(params, prog, C.iso_joint_of(params, cap, bolt, "hard", prog.final.target_torque))
    return cap, runner


def _same(a: dict, b: dict) -> None:
    assert list(a) == list(b)
    for key in a:
        x, y = np.asarray(a[key]), np.asarray(b[key])
        if x.dtype.kind == "f":
            np.testing.assert_array_equal(x, y, err_msg=key)       # bit for bit, NaN where NaN
        else:
            assert x.tolist() == y.tolist(), key


def test_parameters_pickle_and_stay_read_only(params):
    back = pickle.loads(pickle.dumps(params))
    assert back == params and back is not params
    assert back.motor.half_units == params.motor.half_units
    with pytest.raises(TypeError):
        back.tasks["limits"]["voltage_max"] = 0.0            # a read-only mapping again, not a dict
    with pytest.raises(TypeError):
        back.drive.values["values"]["a"] = 0.0


def test_map_runs_keeps_the_order_of_the_items_whatever_finishes_first():
    import time

    def slow_first(k):                                   # the first items finish last
        time.sleep(0.002 * (5 - k))
        return k * k

    ticks = []
    with ThreadPoolExecutor(3) as pool:
        assert map_runs(slow_first, range(5), pool, ticks.append) == [0, 1, 4, 9, 16]
    assert ticks == [1] * 5
    assert map_runs(slow_first, range(5)) == [0, 1, 4, 9, 16]


def test_map_runs_passes_on_a_run_s_error():
    def bad(k):
        if k == 2:
            raise ValueError("run 2 failed")
        return k

    with ThreadPoolExecutor(2) as pool, pytest.raises(ValueError, match="run 2 failed"):
        map_runs(bad, range(4), pool)


def test_tightenings_same_in_a_thread_pool_and_a_process_pool(study):
    cap, runner = study
    draws = C.draw(cap, 6, seed=3)
    serial = C.run(runner, draws)
    with ThreadPoolExecutor(2) as pool:
        _same(C.run(runner, draws, executor=pool), serial)
    with process_pool(2) as pool:
        _same(C.run(runner, draws, executor=pool), serial)
    # the check can fail: another seed gives other numbers
    other = C.run(runner, C.draw(cap, 6, seed=4))
    assert not np.array_equal(other["peak_torque"], serial["peak_torque"])


def test_iso_capability_takes_an_executor(params, study):
    cap, _ = study
    bolt = load_bolt()
    serial = C.iso_capability(params, cap, bolt, "hard", n=4, seed=2)
    with ThreadPoolExecutor(2) as pool:
        pooled = C.iso_capability(params, cap, bolt, "hard", n=4, seed=2, executor=pool)
    _same(pooled["runs"], serial["runs"])
    assert pooled["capability"] == serial["capability"]


@pytest.mark.cluster
def test_200_tightenings_on_a_dask_cluster_same_as_serially(study):
    """A department's cluster, as a dask.distributed LocalCluster of two worker processes."""
    distributed = pytest.importorskip("distributed")
    cap, runner = study
    draws = C.draw(cap, 200, seed=1)
    serial = C.run(runner, draws)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        ticks = []
        on_cluster = C.run(runner, draws, progress=ticks.append, executor=client.get_executor())
    assert len(ticks) == 200
    _same(on_cluster, serial)
    assert len(serial["peak_torque"]) == 200 and np.all(np.isfinite(serial["peak_torque"]))
