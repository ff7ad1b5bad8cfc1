"""The flow of one mode (:mod:`nutrunner_helpers.solver.flow`) against SciPy's ``expm``.

``flow.expm`` calls SciPy's own Padé kernels without the public wrapper, so on
every mode matrix of the workbook it must give ``scipy.linalg.expm`` bit for
bit; ``Flow`` steps by a Taylor series near a known point, which must agree
with ``expm`` to round-off, and never propagates backward by ``expm`` (a stiff
mode would grow by e^(1.2e6 |d|)).
"""
import numpy as np
import pytest
import scipy.linalg

from nutrunner_helpers.loading.parameters import load_parameters
from nutrunner_helpers.models.tightening import tighten
from nutrunner_helpers.solver import flow
from nutrunner_helpers.studies import tasks as T


@pytest.fixture(scope="module")
def mode_matrices():
    """Every mode matrix of a clamping PI run and of a whole tightening (hard joint)."""
    params = load_parameters()
    ctrl = T.clamping_controller(params, "PI+prefilter")
    res, _ = T.clamping_run(params, ctrl, params.tasks["stress_friction"]["target_torque_final"],
                            mu=params.screw.mu)
    tight = tighten(params, joint="hard")
    out = {id(p.M): p for p in list(res.pieces) + list(tight.sim.pieces)}
    assert len(out) >= 4
    return list(out.values())


def test_expm_is_scipys_bit_for_bit(mode_matrices):
    for p in mode_matrices:
        scale = float(np.linalg.norm(p.M, np.inf))
        for x in (1e-9, 1e-3, 1.0, 1e2, 1e4):          # ||M tau|| from tiny to many squarings
            A = p.M * (x / scale)
            assert np.array_equal(flow.expm(A), scipy.linalg.expm(A)), (x, p.mode)


def test_expm_of_special_inputs_is_scipys():
    tri = np.triu(np.arange(1.0, 10.0).reshape(3, 3))    # SciPy's triangular branch
    diag = np.diag([1.0, -2.0])
    for A in (tri, diag, np.array([[0.5]]), np.zeros((2, 2))):
        assert np.allclose(flow.expm(A), scipy.linalg.expm(A), rtol=1e-15, atol=0)


def test_flow_matches_expm_from_its_base(mode_matrices):
    """Points reached by Taylor steps from other points, and by expm from the nearest
    earlier one, agree with one expm from the base point to round-off."""
    worst = 0.0
    for p in mode_matrices:
        z0 = p.Z[:, 0]
        norm = float(np.linalg.norm(p.M, np.inf))
        fl = flow.Flow(p.M, 0.0, z0)
        # a Newton-like sequence: far points, then ever closer ones (Taylor, both directions)
        s_far = 50.0 / norm
        for s in (s_far, 3 * s_far, s_far + 2e-3 / norm, s_far - 1e-3 / norm, s_far + 1e-5 / norm, 2 * s_far):
            z = fl(s)
            ref = scipy.linalg.expm(p.M * s) @ z0
            worst = max(worst, float(np.max(np.abs(z - ref)) / np.max(np.abs(ref))))
    assert worst < 1e-12, worst


def test_flow_never_steps_back_by_expm():
    """A stiff decay seen from a known *later* point would be multiplied by e^(lambda d)."""
    M = np.array([[-1.2e6, 0.0], [0.0, 0.0]])
    z0 = np.array([1.0, 1.0])
    # the later point is exact up to one round-off of the state (e^-1200 is 0)
    fl = flow.Flow(M, 0.0, z0).add(1e-3, np.array([1e-16, 1.0]))
    z = fl(0.9e-3)                       # nearer to the later point: back from it, 1e-16 e^120
    assert np.allclose(z, [np.exp(-1.2e6 * 0.9e-3), 1.0], rtol=0, atol=1e-300)


def test_flow_taylor_reaches_round_off():
    M = np.array([[-3.0, 1.0], [-2.0, -0.5]])
    z0 = np.array([0.3, -1.1])
    fl = flow.Flow(M, 0.0, z0)
    d = 0.5 * flow._TAYLOR_REACH / float(np.linalg.norm(M, np.inf))
    ref = scipy.linalg.expm(M * d) @ z0
    assert np.allclose(fl(d), ref, rtol=2e-16, atol=2e-16)


def test_a_time_before_the_first_point_is_a_clear_error():
    fl = flow.Flow(np.array([[-1.2e6, 0.0], [0.0, 0.0]]), 1e-3, np.array([1.0, 1.0]))
    with pytest.raises(ValueError, match="before the first known point"):
        fl(0.0)
