"""The slider panel: callbacks driven from code, extremes flagged, never a traceback."""
import itertools
import time

import numpy as np
import pytest

from nutrunner_helpers import widgets as W

VIEWS = [W.speed_pi_view, W.rundown_pi_view, W.clamping_view, W.stress_view]


@pytest.fixture(scope="module", params=VIEWS, ids=lambda f: f.__name__)
def panel(request, params):
    import matplotlib.pyplot as plt

    p = request.param(params)
    yield p
    plt.close(p.fig)


def test_moving_each_slider_changes_lines_and_readout(panel):
    for spec in panel.specs:
        before_y = [panel.line_data(i, 0)[1].copy() for i in range(len(panel.panels))]
        before_html = panel.readout.value
        n_updates = panel.updates
        new = spec.value + 0.25 * (spec.max - spec.min)
        new = new if new <= spec.max else spec.value - 0.25 * (spec.max - spec.min)
        panel.set(**{spec.name: new})
        assert panel.updates == n_updates + 1, f"{spec.name}: the callback did not run"
        after_y = [panel.line_data(i, 0)[1] for i in range(len(panel.panels))]
        assert any(not np.array_equal(a, b) for a, b in zip(before_y, after_y)), f"{spec.name}: no line changed"
        assert panel.readout.value != before_html, f"{spec.name}: the readout did not change"
        panel.set(**{spec.name: spec.value})


def test_readout_shows_the_key_metrics(panel):
    html = panel.readout.value
    assert "status:" in html and "peak current" in html and "peak voltage" in html


def test_extremes_return_quickly_with_a_status(panel):
    names = [s.name for s in panel.specs]
    for values in itertools.product(*[(s.min, s.max) for s in panel.specs]):
        t0 = time.perf_counter()
        panel.set(**dict(zip(names, values)))
        elapsed = time.perf_counter() - t0
        assert elapsed < 1.0, f"{dict(zip(names, values))} took {elapsed:.2f} s"   # a hang guard, not a benchmark
        met = panel.last_metrics
        assert met is not None and met.get("status") not in (None, "error"), f"{values}: {met}"
        assert "Traceback" not in panel.readout.value
    for s in panel.specs:
        panel.set(**{s.name: s.value})


def test_unstable_gains_are_flagged(params):
    import matplotlib.pyplot as plt

    p = W.speed_pi_view(params)
    p.set(kp=0.0, ki=500.0, reference=1.0)
    assert "unstable" in p.last_metrics["flags"]
    assert "unstable" in p.readout.value
    plt.close(p.fig)


def test_target_not_reached_is_flagged(params):
    import matplotlib.pyplot as plt

    p = W.clamping_view(params)
    p.set(kp=0.0, ki=0.0)
    assert p.last_result.status == "did not reach the target torque within t_max"
    assert "did not reach the target torque" in p.readout.value
    plt.close(p.fig)


def test_violations_are_flagged_in_the_readout(params):
    import matplotlib.pyplot as plt

    p = W.stress_view(params)
    p.set(mu=0.0, target=25.0)
    assert any("yield" in v for v in p.last_violations)
    assert "yield" in p.readout.value
    plt.close(p.fig)


def test_a_failing_run_is_shown_not_raised(params):
    import matplotlib.pyplot as plt

    def broken(kp):
        raise ValueError("the model cannot take this")

    p = W.SliderPanel(broken, [W.Slider("kp", "P", "-", 0, 1, 0.1, 0.5)], [W.Panel([W.Trace("current")], "Current", "A")])
    assert "could not simulate" in p.readout.value and "cannot take this" in p.readout.value
    plt.close(p.fig)
