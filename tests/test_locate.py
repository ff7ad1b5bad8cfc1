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
def test_a_rising_crossing_far_from_the_switch_is_the_references(level):
    """A crossing in a step after the first two, rising at both of its ends: the scan's bracket and
    Newton from its cubic Hermite start give the reference's instant."""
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
    k, tau = pw.locate(M, times, Z, row, +1, False)
    assert k == k_ref
    assert abs(times[k - 1] + tau - t_ref) <= 1e-12 * h, (times[k - 1] + tau, t_ref)


def _chain(poly):
    """An integrator chain whose first state is ``poly(t)``, augmented with ``t, 1``: ``(M, z0)``."""
    n = poly.order + 1
    M = np.zeros((n + 2, n + 2))
    for i in range(n - 1):
        M[i, i + 1] = 1.0
    M[n, n + 1] = 1.0
    z0 = np.zeros(n + 2)
    d = poly
    for i in range(n):
        z0[i], d = d(0.0), d.deriv()
    z0[n + 1] = 1.0
    return M, z0


@pytest.mark.parametrize("roots, centre, step", [((3.3, 3.32, 3.95), 3.5, 3),
                                                 ((1.083125, 1.087125, 1.113125), 1.103125, 1)])
def test_of_three_crossings_in_one_step_the_first_is_found(roots, centre, step):
    """A step rising at both ends can still cross three times (a polynomial of degree 5, no
    oscillation for the fine step to see): the event is the first crossing, not the one Newton from
    a start on the whole step, or on a sixteenth of it, would reach (a review found both)."""
    r1 = roots[0]
    poly = np.poly1d(list(roots), r=True) * np.poly1d([1.0, -2 * centre, centre**2 + 1.0])
    M, z0 = _chain(poly)
    times = np.arange(0.0, 6.0)
    Z = np.column_stack([scipy.linalg.expm(M * t) @ z0 for t in times])
    Z[-2] = times
    row = np.zeros(M.shape[0])
    row[0] = 1.0
    G, D = row @ Z, row @ M @ Z
    assert G[step] < 0 < G[step + 1] and D[step] > 0 and D[step + 1] > 0, "not a step rising at both ends"
    k, tau = pw.locate(M, times, Z, row, +1, False)
    assert k == step + 1 and abs(times[k - 1] + tau - r1) <= 1e-9, (k, times[k - 1] + tau, r1)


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
