"""The engine's event search stops at the first output sample where an event function is beyond
its surface (``hybrid._beyond_sample``).  It must find the events the search of the whole chunk
finds, and fall back to that search when the shortened one finds nothing."""
import numpy as np
import pytest

from nutrunner_helpers.loading.parameters import load_parameters
from nutrunner_helpers.models.tightening import tighten
from nutrunner_helpers.solver import hybrid
from nutrunner_helpers.studies import tasks as T


@pytest.fixture(scope="module")
def params():
    return load_parameters()


def _clamping(params):
    ctrl = T.clamping_controller(params, "PI+prefilter")
    target = params.tasks["stress_friction"]["target_torque_final"]
    res, _ = T.clamping_run(params, ctrl, target, mu=params.screw.mu)
    return res


def _runs(params):
    return {"clamping": _clamping(params).events, "soft": tighten(params, joint="soft").sim.events}


def _same_events(a, b, tol):
    assert [(name, mode) for _, name, mode in a] == [(name, mode) for _, name, mode in b]
    np.testing.assert_allclose([t for t, _, _ in a], [t for t, _, _ in b], rtol=tol, atol=0.0)


def test_the_shortened_search_finds_the_whole_chunks_events(params, monkeypatch):
    """With the search of every chunk over its whole length (no sample beyond ever reported), the
    events and their instants are the same; the clamping run's stop chunk is one that gets shorter."""
    calls = []
    real = hybrid._beyond_sample

    def spy(*a):
        kb = real(*a)
        calls.append((kb, a[3].shape[1]))
        return kb

    monkeypatch.setattr(hybrid, "_beyond_sample", spy)
    short = _runs(params)
    assert any(kb is not None and kb < n - 1 for kb, n in calls), "no chunk was shortened"
    monkeypatch.setattr(hybrid, "_beyond_sample", lambda *a: None)
    whole = _runs(params)
    for key in short:
        _same_events(short[key], whole[key], 1e-12)


def test_a_sample_wrongly_judged_beyond_falls_back_to_the_whole_chunk(params, monkeypatch):
    """A shortened search that finds nothing (here: every chunk cut after its first step, where
    mostly nothing happens) must not end the run's search: the whole chunk is searched, and the
    events are those of the whole search."""
    monkeypatch.setattr(hybrid, "_beyond_sample", lambda *a: None)
    whole = _runs(params)
    monkeypatch.setattr(hybrid, "_beyond_sample", lambda *a: 1)
    cut = _runs(params)
    for key in whole:
        _same_events(cut[key], whole[key], 1e-12)
