"""The refined samples of a piece (``piecewise.refine``) and a chunk's event grid
(``hybrid._event_grid``) are laid out in time order directly; on the odd steps a run does not make
they must still come out sorted, each state the closed form's at its instant."""
import numpy as np
import scipy.linalg

from nutrunner_helpers.solver import hybrid, piecewise as pw


def _oscillator(w):
    """``z = [x, v, t, 1]``: a damped oscillator of ``w`` [rad/s], augmented."""
    M = np.zeros((4, 4))
    M[0, 0], M[0, 1], M[1, 0] = -50.0, w, -w
    M[2, 3] = 1.0
    M.setflags(write=False)
    return M


def _samples(M, t, z0):
    Z = np.column_stack([scipy.linalg.expm(M * (tk - t[0])) @ z0 for tk in t])
    Z[2], Z[3] = t, 1.0
    return Z


def _closed_form_ok(M, t0, z0, tf, Zf):
    assert np.all(np.diff(tf) >= 0), "the instants are not in time order"
    for tk, zk in zip(tf, Zf.T):
        ref = scipy.linalg.expm(M * (tk - t0)) @ z0
        np.testing.assert_allclose(zk[:2], ref[:2], rtol=1e-9, atol=1e-12)


def test_refine_sorts_steps_far_shorter_than_the_longest():
    """Two first steps of 32 and 4 round-offs against steps of 1e-4 s: both fall into one class
    (key 0), whose sub-step is the first's, so the second's sub-samples run past its end."""
    M = _oscillator(300.0)
    u = np.spacing(1.0)
    t = 1.0 + np.array([0.0, 32 * u, 36 * u, 36 * u + 1e-4, 36 * u + 2e-4])
    z0 = np.array([1.0, 0.5, t[0], 1.0])
    tf, Zf = pw.refine(M, t, _samples(M, t, z0), np.inf)
    _closed_form_ok(M, t[0], z0, tf, Zf)


def test_event_grid_takes_a_zero_length_first_or_last_step():
    """A chunk whose first or last step has no length (``_piece`` makes none; the grid must not
    fail on one): the samples come out in time order and exact."""
    M = _oscillator(3000.0)
    h = 1e-3
    hf = hybrid._fine(M)
    assert h / hf > 2, "the grid would add no sub-samples"
    z0 = np.array([1.0, 0.0, 0.5, 1.0])
    for tg in (np.array([0.5, 0.5, 0.501, 0.502]), np.array([0.5, 0.501, 0.502, 0.502])):
        tf, Zf = hybrid._event_grid(M, tg, _samples(M, tg, z0), h, hf)
        assert tf.size > tg.size
        _closed_form_ok(M, tg[0], z0, tf, Zf)
