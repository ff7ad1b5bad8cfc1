"""Same inputs, same results on a starved CPU.

Run on its own (it is left out of the default ``pytest`` by the ``load``
marker, and ``.ci/run`` runs it as a step of its own)::

    pytest -n 0 -m load tests/test_load.py

The report's JSON (and the chattering guards' statuses) are computed once on a
quiet machine, then again under ``nice -n 10`` while 2 x nproc busy loops keep
every core busy, so the run gets only a small share of the CPU.  The two must
agree to 1e-12 relative.  The test starts the load itself, bounds it in time,
and kills it at the end, even when it fails.
"""
from __future__ import annotations

import contextlib
import json
import math
import os
import signal
import subprocess
import sys

import pytest
from test_guards import CASES

pytestmark = pytest.mark.load

LOAD_SECONDS = 600          # the busy loops end by themselves after this, whatever happens


@contextlib.contextmanager
def busy_cpu():
    """2 x nproc busy loops in their own process group, killed on exit."""
    n = 2 * (os.cpu_count() or 2)
    script = f"import time\nend = time.monotonic() + {LOAD_SECONDS}\nwhile time.monotonic() < end: pass\n"
    procs = [subprocess.Popen([sys.executable, "-c", script], start_new_session=True) for _ in range(n)]
    try:
        yield n
    finally:
        for p in procs:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGKILL)
        for p in procs:
            p.wait(timeout=30)


def _report(prefix=()):
    out = subprocess.run([*prefix, sys.executable, "-m", "nutrunner_helpers", "report", "--format", "json"],
                         capture_output=True, text=True, timeout=900)
    return out.returncode, out.stdout, out.stderr


def _values(doc):
    return {r["key"]: r["workbook"] for r in doc["results"]}


def _assert_equal(quiet: dict, loaded: dict):
    assert quiet.keys() == loaded.keys()
    for k in quiet:
        a, b = quiet[k], loaded[k]
        assert a is not None and b is not None, f"{k}: not computed ({a!r}, {b!r})"
        assert math.isfinite(a) and math.isfinite(b), k
        assert abs(a - b) <= 1e-12 * max(abs(a), abs(b), 1e-300), f"{k}: {a!r} quietly, {b!r} under load"


def test_report_is_the_same_under_load():
    rc, quiet_out, err = _report()
    assert rc == 0, err
    quiet = json.loads(quiet_out)
    with busy_cpu():
        rc, loaded_out, err = _report(("nice", "-n", "10"))
    assert rc == 0, f"the report under load exited {rc}: {err}"
    loaded = json.loads(loaded_out)
    _assert_equal(_values(quiet), _values(loaded))
    assert [r["status"] for r in quiet["results"]] == [r["status"] for r in loaded["results"]]
    assert "NaN" not in loaded_out


def test_guards_are_the_same_under_load():
    def run(prefix=()):
        out = subprocess.run([*prefix, sys.executable, "-c", CASES], capture_output=True, text=True, timeout=900)
        assert out.returncode == 0, out.stderr
        return json.loads(out.stdout)

    quiet = run()
    with busy_cpu():
        loaded = run(("nice", "-n", "10"))
    assert quiet == loaded
