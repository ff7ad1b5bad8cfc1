"""The slider panels of notebooks 13 and 14 and their static figures.

The generic panel tests of test_widgets (a slider changes the lines and the
readout, the extremes return quickly with a status, the figure fits the pane,
the static figure shows the defaults) run on both views through this module's
``panel`` fixture; the tests below check what these views add: the shaded
steps, the joint choice, the verdict and the NOK reasons in the readout.
"""
import math

import numpy as np
import pytest
from test_widgets import (  # noqa: F401  (run here on these views)
    test_extremes_return_quickly_with_a_status,
    test_moving_each_slider_changes_lines_and_readout,
    test_panel_fits_the_pane_with_readable_text,
    test_readout_shows_the_key_metrics,
    test_show_emits_a_static_image_for_exports,
    test_static_figure_shows_the_defaults_not_the_slider,
)

from nutrunner_helpers import program as P, tightening, tightening_views as V

VIEWS = [V.cascade_view, V.program_view]


@pytest.fixture(scope="module", params=VIEWS, ids=lambda f: f.__name__)
def panel(request, params):
    import matplotlib.pyplot as plt

    p = request.param(params)
    yield p
    plt.close(p.fig)


@pytest.fixture(scope="module")
def program_panel(params):
    import matplotlib.pyplot as plt

    p = V.program_view(params)
    yield p
    plt.close(p.fig)


def test_the_spans_sit_on_the_steps_of_the_last_run(program_panel):
    p = program_panel
    p.set(final_speed=120.0)
    res = p.last_result
    assert [s["name"] for s in res.steps] == ["rundown", "final", "brake"]
    for spans in p._spans:
        for span, st in zip(spans, res.steps):
            assert span.get_x() == pytest.approx(st["t_start"]) and \
                span.get_x() + span.get_width() == pytest.approx(st["t_end"])
    p.set(final_speed=p.defaults["final_speed"])


def test_the_joint_choice_reaches_the_run(program_panel, params):
    p = program_panel
    peaks = {}
    for joint in ("soft", "m8", "hard"):
        p.set(joint=joint)
        assert p.values["joint"] == joint
        peaks[joint] = p.last_metrics["peak_torque"]
        direct = tightening.tighten(params, joint=joint, dt=2e-3).peak_torque     # the view's output grid
        # the slider's speed goes through rpm and back, a last-bit change that moves the peak by ~1e-11
        assert peaks[joint] == pytest.approx(direct, rel=1e-9), joint
    assert len(set(round(v, 6) for v in peaks.values())) == 3, "each joint gives its own peak"


def test_the_readout_gives_the_results_and_names_a_nok(program_panel):
    p = program_panel
    assert "peak torque after shut-off" in p.readout.value and "angle from snug" in p.readout.value
    assert "status: ok" in p.readout.value
    top = p.sliders["target_torque"].max      # beyond the current limit (n k_M I_max): the final step times out
    p.set(target_torque=top)
    assert p.last_result.status.startswith("NOK") and p.last_metrics["flags"]
    assert "status: NOK" in p.readout.value and p.last_metrics["flags"][0] in p.readout.value
    p.set(target_torque=p.defaults["target_torque"])


def test_the_cascade_view_starts_at_the_reports_limit_and_stalls_below_i_T(params):
    import matplotlib.pyplot as plt

    from nutrunner_helpers import cascade, tasks as T

    p = V.cascade_view(params)
    try:
        step = p.sliders["i_max"].step
        assert p.values["i_max"] == pytest.approx(T.current_limit(params), abs=step / 2)
        i_needed = cascade.current_for_torque(params, params.tasks["clamping_control"]["target_torque"])
        reach = p.values["i_max"] >= i_needed                    # the closed form at the start value
        assert p.last_result.status.startswith("NOK") != reach, "the start value's verdict follows T_max = n k_M I_max"
        p.set(i_max=step * math.floor(0.9 * i_needed / step))
        assert p.last_result.status.startswith("NOK"), "below i_T the target is out of reach"
        p.set(i_max=step * math.ceil(1.02 * i_needed / step))
        assert p.last_result.status == "ok"
        i = p.line_data(panel=1, trace=0)[1]
        assert np.max(i) <= p.values["i_max"] * (1 + math.exp(-math.pi)), "the current exceeds I_max (1 + e^-pi)"
    finally:
        plt.close(p.fig)


@pytest.mark.parametrize("rated", [7.45, 1.71, 0.2, 40.0])
def test_the_current_slider_follows_the_motor_on_a_binary_grid(rated):
    s = V.current_slider(rated, 5 * rated)
    k = [x / s.step for x in (s.min, s.max, s.value)]
    assert all(x == round(x) for x in k), "range and start value on the slider's grid"
    assert math.log2(s.step) == round(math.log2(s.step)), "the step is a power of two (exact in binary)"
    assert s.min <= 1.5 * rated and s.max >= 10 * rated, "the range spans the rated current to ~11 times it"
    assert abs(s.value - 5 * rated) <= s.step / 2
    with pytest.raises(ValueError, match="rated current"):
        V.current_slider(0.0, 1.0)


def test_the_target_slider_reaches_beyond_the_current_limit(params):
    from nutrunner_helpers import cascade

    t_max = cascade.torque_at_current(params, cascade.tuning(params).i_max)
    assert V.target_slider_max(params) >= max(50.0, 1.1 * t_max)
    assert V.target_slider_max(params) % 5.0 == 0.0


def test_static_figures_fit_the_pane(params):
    import matplotlib.pyplot as plt

    from nutrunner_helpers.views.plots import PANE_PX

    prog = P.load_program()
    runs = [tightening.tighten(params, prog, joint=j) for j in ("hard", "soft")]
    speeds = np.array([40.0, 80.0])
    curves = {"hard": {"peak": [25.2, 25.6], "closed": [25.3, 25.8]}}
    feel = {"hard": {"torque": [20.0, 15.0], "angle": [0.1, 0.05]}}
    clamp = {"cascade": tightening.clamping_cascade(params)}
    from nutrunner_helpers import tasks as T

    res_v, _ = T.clamping_run(params, T.clamping_controller(params, "PI+prefilter"))
    figs = [V.signature_figure(runs, ["hard", "soft"])[0], V.overshoot_figure(speeds, curves, 25.0)[0],
            V.operator_figure(speeds, feel)[0], V.voltage_vs_cascade_figure(res_v, clamp, 25.0, 24.0)[0]]
    for fig in figs:
        assert fig.get_figwidth() * fig.dpi <= PANE_PX + 1e-6
        for ax in fig.axes:
            assert "[" in ax.get_ylabel() and "]" in ax.get_ylabel(), ax.get_ylabel()
        plt.close(fig)
