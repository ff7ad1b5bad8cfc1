"""The root finders stop where a linear function is at its round-off, and no read-out runs to its
iteration limit.

A signal's derivative ``row @ M @ z`` is summed from terms that can be a billion times larger
than itself (the clamping run's speed, settled, under a stiff drivetrain: terms of 1e9 for a
derivative of 1e-7).  Newton on it follows the round-off, and before ``piecewise._noise`` every
such step took the iteration limit: three of the clamping run's five extremum searches did 12
``expm`` each for nothing, and one event search 14.
"""
import math

import numpy as np

from nutrunner_helpers.solver import piecewise as pw
from nutrunner_helpers.studies import tasks as T

BIG = 1e9          # the size of the terms the function is summed from
SLOPE = 35.0       # its slope [1/s]
ROOT = 3.1536961168e-05
JITTER = 1e-7     # the round-off of its value, ~ BIG * eps


def _noisy(with_noise: bool, calls: list):
    """A linear function of slope ``SLOPE`` summed from terms of ``BIG``: its value carries a
    round-off of 1e-7 (``JITTER``), here a deterministic jitter, as the clamping run's settled
    derivative does."""
    def f(x):
        calls.append(x)
        value = SLOPE * (x - ROOT) + JITTER * math.sin(1e15 * x)
        terms = np.array([BIG, BIG])
        return (value, SLOPE, pw._noise(np.ones(2), terms)) if with_noise else (value, SLOPE)
    return f


def test_newton_stops_at_the_round_off_of_its_function():
    a, b = 3.125e-05, 3.2366e-05
    plain, aware = [], []
    pw.rtsafe(_noisy(False, plain), a, b)
    x = pw.rtsafe(_noisy(True, aware), a, b)
    assert len(plain) > 20              # without the noise level: Newton and bisection on the round-off
    assert len(aware) <= 4
    # the root to the precision the function has: its round-off level over its slope
    assert abs(x - ROOT) <= (pw._noise(np.ones(2), np.array([BIG, BIG])) + JITTER) / SLOPE


def test_no_read_out_of_the_clamping_run_runs_to_its_iteration_limit(params, monkeypatch):
    calls = []
    real = pw.rtsafe

    def counting(f, a, b, *args, maxiter=60, **kw):
        n = [0]

        def g(x):
            n[0] += 1
            return f(x)
        out = real(g, a, b, *args, maxiter=maxiter, **kw)
        calls.append((n[0], maxiter))
        return out

    monkeypatch.setattr(pw, "rtsafe", counting)
    ctrl = T.clamping_controller(params, "PI+prefilter")
    target = params.tasks["stress_friction"]["target_torque_final"]
    res, met = T.clamping_run(params, ctrl, target, mu=params.screw.mu)
    assert res.status == "target reached"
    assert calls, "the run and its read-outs found no root: nothing was checked"
    limited = [c for c in calls if c[0] >= c[1]]
    assert not limited, f"{len(limited)} of {len(calls)} root searches ran to their limit: {calls}"
    assert sum(n for n, _ in calls) <= 60, calls
