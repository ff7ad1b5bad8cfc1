"""``piecewise.locate`` finds where an event function first gets beyond its surface: against a
tight reference (Brent's method on ``scipy.linalg.expm`` from the initial state)."""
import numpy as np
import pytest
import scipy.linalg
import scipy.optimize

from nutrunner_helpers.solver import piecewise as pw


def _oscillator(w=2000.0, zeta=0.3, force=4.0e6):
    """A damped oscillator driven by a step, augmented: ``z = [x, v, t, 1]`` [m, m/s, s, -]."""
    return np.array([[0.0, 1.0, 0.0, 0.0],
                     [-w * w, -2 * zeta * w, 0.0, force],
                     [0.0, 0.0, 0.0, 1.0],
                     [0.0, 0.0, 0.0, 0.0]])


def _reference(M, z0, row, t_hi):
    g = lambda t: float(row @ (scipy.linalg.expm(M * t) @ z0))
    return scipy.optimize.brentq(g, 0.0, t_hi, xtol=1e-16, rtol=4 * np.finfo(float).eps)


@pytest.mark.parametrize("level", [0.3, 0.6, 0.9])
def test_a_rising_crossing_far_from_the_switch_is_newtons_from_the_hermite_start(level, monkeypatch):
    """A crossing in a step after the first two, rising at both of its ends, is found by Newton
    from the cubic Hermite start (the sub-step scan is not called), at the reference's instant."""
    M = _oscillator()
    z0 = np.array([0.0, 0.0, 0.0, 1.0])
    x_end = 4.0e6 / 2000.0**2                       # the static deflection, 1 m
    row = np.array([1.0, 0.0, 0.0, -level * x_end])
    h = 2.0e-5
    times, Z = pw.piece(M, z0, 0.0, 60 * h, h)
    G = row @ Z
    k_ref = int(np.argmax(G > 0))
    assert k_ref > 3, f"the crossing lies in step {k_ref}: not far from the switch"
    assert (row @ M @ Z[:, k_ref - 1]) > 0 and (row @ M @ Z[:, k_ref]) > 0
    t_ref = _reference(M, z0, row, float(times[k_ref]))

    def no_scan(*a, **kw):
        raise AssertionError("the sub-step scan was called for a monotone step")

    monkeypatch.setattr(pw, "_crossing", no_scan)
    k, tau = pw.locate(M, times, Z, row, +1, False)
    assert k == k_ref
    assert abs(times[k - 1] + tau - t_ref) <= 1e-12 * h, (times[k - 1] + tau, t_ref)


def test_a_crossing_in_the_first_steps_is_the_sub_step_scans():
    """Right after the switch (the first two steps) the scan is kept: its instant is the reference's."""
    M = _oscillator(w=20000.0, zeta=0.05, force=4.0e8)      # fast enough to cross in the first step
    z0 = np.array([0.0, 0.0, 0.0, 1.0])
    row = np.array([1.0, 0.0, 0.0, -0.5])
    h = 2.0e-4
    times, Z = pw.piece(M, z0, 0.0, 10 * h, h)
    k, tau = pw.locate(M, times, Z, row, +1, False)
    assert k == 1
    t_ref = _reference(M, z0, row, float(tau) * 1.5)
    assert abs(tau - t_ref) <= 1e-12 * h, (tau, t_ref)
