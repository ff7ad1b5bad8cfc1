"""The slider panel: callbacks driven from code, extremes flagged, never a traceback."""
import itertools
import time

import numpy as np
import pytest

from nutrunner_helpers import hybrid as H, widgets as W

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
        new = spec.min + round((new - spec.min) / spec.step) * spec.step       # on the slider's grid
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
        t0, n0 = time.process_time(), panel.updates
        panel.set(**dict(zip(names, values)))
        per_update = (time.process_time() - t0) / max(1, panel.updates - n0)
        # a hang guard, not a benchmark: CPU seconds of one update, which other programs on the
        # machine cannot inflate; the solver's guards bound the work itself.  set() moves every
        # slider to the corner in one update, so this is the corner's own cost: the slowest, the
        # cascade view at I_max = 82 A, a = 1.5, T_σ = 20 µs (the current loop tuned for a sixth
        # of its delays), swings between its current and voltage limits and does not settle: the
        # 5000-event cap stops it (NOK), after 29-34 s of CPU on a 2-core EPYC.  (Before the event
        # search stepped at the mode's fine step it missed a voltage limit at 16 ms on the view's
        # 4 ms grid and "settled" at 0.19 s, 1819 events; a 20 us grid gave the cap then too.)
        assert per_update < 90.0, f"{dict(zip(names, values))} took {per_update:.2f} s of CPU per update"
        res = panel.last_result
        assert res is None or len(res.events) <= H._MAX_EVENTS + 1, "a run outlived the event cap"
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


# -- the panel's layout and its static figure ------------------------------------
def test_panel_fits_the_pane_with_readable_text(panel):
    from nutrunner_helpers.views.plots import PANE_PX

    width_px = panel.fig.get_figwidth() * panel.fig.dpi
    assert width_px + W.COLUMN_PX <= PANE_PX + 20, f"figure {width_px:.0f} px + column {W.COLUMN_PX} px"
    px_per_pt = panel.fig.dpi / 72
    for ax in panel.axes:
        for t in ax.get_yticklabels():
            assert t.get_fontsize() * px_per_pt >= 12, "tick labels below 9 pt on screen"


def test_static_figure_shows_the_defaults_not_the_slider(panel):
    spec = panel.specs[0]
    moved = spec.value + 0.25 * (spec.max - spec.min)
    moved = moved if moved <= spec.max else spec.value - 0.25 * (spec.max - spec.min)
    panel.set(**{spec.name: moved})
    fig, lines = panel.static_figure()
    y_static = np.asarray(lines[(0, 0)].get_ydata())
    y_moved = panel.line_data(0, 0)[1].copy()
    panel.set(**{spec.name: spec.value})            # the live route, back at the defaults
    y_default = panel.line_data(0, 0)[1]
    assert y_static.shape == y_default.shape and np.allclose(y_static, y_default)
    assert not (y_static.shape == y_moved.shape and np.allclose(y_static, y_moved))
    assert fig.get_suptitle() and f"{spec.label} =" in fig.get_suptitle()


def test_show_emits_a_static_image_for_exports(panel, monkeypatch):
    import base64
    import struct

    import IPython.display

    from nutrunner_helpers.views.plots import PANE_PX

    shown = []
    monkeypatch.setattr(IPython.display, "display", lambda obj, **kw: shown.append((obj, kw)))
    panel.show()
    assert shown[0][0] is panel.widget
    bundle, kw = shown[1]
    assert kw.get("raw") and "<img src='data:image/png;base64," in bundle["text/html"]
    assert "nutrunner-static" in bundle["text/html"] and "nutrunner-static" in panel.header.value
    # the static copy carries the readout at the defaults (as the live panel showed it there) and says why it is static
    from nutrunner_helpers.views.panel import STATIC_NOTE, readout_html

    at_defaults = panel.static_readout()
    assert panel.values == panel.defaults and panel.readout.value == readout_html(at_defaults), \
        "the static readout differs from the live one at the defaults"
    assert readout_html(at_defaults) in bundle["text/html"]
    assert at_defaults.rows and "nutrunner-metrics" in bundle["text/html"], "the static copy has no readout table"
    assert STATIC_NOTE.replace("(", "").split(":")[0] in bundle["text/html"] and "running kernel" in STATIC_NOTE
    png = base64.b64decode(bundle["image/png"])
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = struct.unpack(">II", png[16:24])
    assert 200 < width <= PANE_PX and height > 200


def test_settle_limits_holds_small_moves_and_follows_large_ones():
    import matplotlib.pyplot as plt

    from nutrunner_helpers.views.plots import settle_limits

    fig, ax = plt.subplots()
    (line,) = ax.plot([0, 1], [0, 10])
    ax.relim()
    ax.autoscale_view()
    before = ax.get_ylim()
    line.set_data([0, 1], [0, 9.5])
    assert settle_limits([ax]) is False and ax.get_ylim() == before
    line.set_data([0, 1], [0, 30])
    assert settle_limits([ax]) is True and ax.get_ylim()[1] >= 30
    line.set_data([0, 1], [0, 3])                   # fills a tenth of the span: shrink
    assert settle_limits([ax]) is True and ax.get_ylim()[1] < 10
    plt.close(fig)


def test_fit_pane_shrinks_only_wide_figures():
    import matplotlib.pyplot as plt

    from nutrunner_helpers.views.plots import PANE_PX, fit_pane

    wide = plt.figure(figsize=(14, 4), dpi=100)
    narrow = plt.figure(figsize=(5, 4), dpi=100)
    fit_pane(wide)
    fit_pane(narrow)
    assert wide.get_figwidth() * wide.dpi <= PANE_PX + 1e-9
    assert abs(wide.get_figheight() / wide.get_figwidth() - 4 / 14) < 1e-9
    assert tuple(narrow.get_size_inches()) == (5, 4)
    plt.close(wide)
    plt.close(narrow)


# -- tuning maps ---------------------------------------------------------------------
def test_speed_pi_map_masks_match_the_runs_they_come_from(params):
    from nutrunner_helpers import tasks as T, tuning_maps

    kp, ki = [0.0, 0.22], [6.46, 500.0]
    m = tuning_maps.speed_pi_map(params, kp, ki, n_samples=200)
    assert m["unstable"].shape == (2, 2) and m["unstable"][1, 0], "P = 0, I = 500 is unstable"
    for a, i in enumerate(ki):
        for b, p in enumerate(kp):
            res, met = T.speed_pi(params, kp=p, ki=i, n_samples=200)
            assert m["unstable"][a, b] == ("unstable" in met["flags"]), (p, i)
            assert m["over_current"][a, b] == (met["peak_current"] > T.current_limit(params)), (p, i)
    union = m["unstable"] | m["chattering"] | m["over_current"]
    assert np.array_equal(m["violation"], union), "violation is the union of the violations"
    assert "saturated" in m["masks"] and "saturated" not in tuning_maps.VIOLATIONS


def test_clamping_map_marks_a_target_not_reached(params):
    from nutrunner_helpers import tuning_maps

    m = tuning_maps.clamping_map(params, [0.0, 0.38], [0.0, 1200.0], n_samples=150)
    assert m["not_reached"][0, 0], "no gain at all cannot reach the target"
    assert not m["not_reached"][1, 1] and not m["unstable"][1, 1]
    assert m["violation"][0, 0] and not np.array_equal(m["not_reached"], m["over_current"])


def _synthetic_map():
    from nutrunner_helpers import tuning_maps

    kp, ki = np.linspace(0.1, 1.0, 6), np.linspace(0.0, 100.0, 5)
    P, I = np.meshgrid(kp, ki)
    m = {"kp": kp, "ki": ki, "err": 1.0 + P + I / 100.0, "masks": ("unstable", "over_current", "not_reached")}
    m["err"][0, :] = 1e3                               # one row that would swamp the scale
    m["unstable"] = np.zeros(P.shape, bool)
    m["unstable"][4, 0] = True
    m["over_current"] = np.zeros(P.shape, bool)
    m["over_current"][3, 3:] = True
    m["over_current"][4, 0] = True                      # unstable too: only 'unstable' is hatched there
    m["not_reached"] = np.zeros(P.shape, bool)
    m["not_reached"][0, :2] = True
    m["violation"] = m["unstable"] | m["over_current"] | m["not_reached"]
    assert set(m["masks"]) <= set(tuning_maps.MASKS)
    return m


def test_each_mask_has_its_own_hatch_and_legend_entry():
    import matplotlib.pyplot as plt
    from matplotlib.collections import PatchCollection

    from nutrunner_helpers import tuning_maps

    m = _synthetic_map()
    fig, ax = plt.subplots()
    tuning_maps.plot_tuning_map(m, "err", "Error", "%", [(0.28, 50.0, "report"), (0.28, 50.0, "slider")], ax)
    hatched = {c.get_hatch(): len(c.get_paths()) for c in ax.collections if isinstance(c, PatchCollection)}
    expected = {tuning_maps.MASKS["unstable"][0]: 1, tuning_maps.MASKS["over_current"][0]: 3,
                tuning_maps.MASKS["not_reached"][0]: 2}
    assert hatched == expected
    assert len(set(hatched)) == 3, "three masks, three different hatches"
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    for name in m["masks"]:
        assert any(t.startswith(tuning_maps.MASKS[name][3] + " (") for t in legend), f"legend does not name {name}"
    assert any(t.startswith("unstable (1 ") for t in legend), "the unstable cell is not counted as such"
    marks = [ln for ln in ax.get_lines() if not ln.get_label().startswith("_")]
    assert len(marks) == 1, "coinciding marks are one mark (two would overprint)"
    assert "report = slider" in legend, "the one mark names both"
    plt.close(fig)


def test_colour_scale_is_not_swamped_by_one_row():
    import matplotlib.pyplot as plt
    from matplotlib.collections import QuadMesh

    from nutrunner_helpers import tuning_maps

    m = _synthetic_map()
    fig, ax = plt.subplots()
    tuning_maps.plot_tuning_map(m, "err", "Error", "%", (), ax)
    mesh = next(c for c in ax.collections if isinstance(c, QuadMesh))
    bulk = m["err"][1:, :]
    span = mesh.norm.vmax - mesh.norm.vmin
    assert mesh.norm.vmax < 2 * bulk.max(), "the 1000 % row sets the scale"
    assert bulk.max() - bulk.min() >= 0.5 * span, "the other rows get less than half the colours"
    assert "outliers above" in ax.get_title() and "colour scale" in ax.get_title()
    assert fig.axes[-1] is not ax and fig.axes[-1].collections, "a colour bar"
    plt.close(fig)
    lo, hi, clip_lo, clip_hi = tuning_maps.robust_limits(bulk)
    assert (lo, hi, clip_lo, clip_hi) == (bulk.min(), bulk.max(), False, False), "a smooth field is not clipped"


def test_a_mask_on_every_cell_is_named_not_hatched():
    import matplotlib.pyplot as plt
    from matplotlib.collections import PatchCollection

    from nutrunner_helpers import tuning_maps

    m = _synthetic_map()
    m["over_current"][:] = True
    fig, ax = plt.subplots()
    tuning_maps.plot_tuning_map(m, "err", "Error", "%", (), ax)
    hatches = [c.get_hatch() for c in ax.collections if isinstance(c, PatchCollection)]
    assert tuning_maps.MASKS["over_current"][0] not in hatches
    assert any("not hatched" in t.get_text() for t in ax.get_legend().get_texts())
    plt.close(fig)


def test_tuning_figure_fits_the_pane():
    from nutrunner_helpers import tuning_maps
    from nutrunner_helpers.views.plots import PANE_PX

    m = _synthetic_map()
    fig, axes = tuning_maps.tuning_figure(m, [("err", "Error", "%", False), ("err", "Error", "%", True),
                                         ("err", "Error", "%", False)])
    assert fig.get_figwidth() * fig.dpi <= PANE_PX
    assert axes.shape == (2, 2) and not axes[1, 1].axison
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_free_body_diagram_has_both_bodies_the_elements_and_ground():
    import matplotlib.pyplot as plt
    from matplotlib.patches import FancyArrowPatch, Rectangle

    from nutrunner_helpers import diagrams
    from nutrunner_helpers.views.plots import PANE_PX

    ax = diagrams.drivetrain_free_body()
    fig = ax.figure
    assert fig.get_figwidth() * fig.dpi <= PANE_PX
    texts = " ".join(t.get_text() for t in ax.texts)
    for sym in ("$J_1$", "$J_2$", "$k_t$", "$d_t$", "$d_j$", "$k_j$", r"\mu", "$k_M", "$T_t$"):
        assert sym in texts, f"{sym} missing"
    assert any(isinstance(p, Rectangle) and p.get_hatch() for p in ax.patches), "no hatched ground"
    curved = [p for p in ax.patches if isinstance(p, FancyArrowPatch)]
    assert len(curved) >= 5, "a rotation arrow per torque"
    plt.close(fig)


def test_a_flat_bulk_shows_the_full_range_and_one_spot_is_one_mark():
    """Most runs at one value (never settled): fences that tight would say 'clipped below 1.72
    and above 1.72 s'; the full range is shown instead.  Two marks on one spot are one mark."""
    import matplotlib.pyplot as plt

    from nutrunner_helpers import tuning_maps

    v = np.full(100, 1.72)
    v[:3], v[-3:] = 0.2, 0.3
    v[50:60] += np.linspace(0, 1e-4, 10)
    lo, hi, clip_lo, clip_hi = tuning_maps.robust_limits(v)
    assert (lo, hi, clip_lo, clip_hi) == (v.min(), v.max(), False, False)
    m = _synthetic_map()
    fig, ax = plt.subplots()
    kp, ki = float(m["kp"][2]), float(m["ki"][2])
    tuning_maps.plot_tuning_map(m, "err", "Error", "%", [(kp, ki, "report"), (kp, ki, "slider")], ax)
    marks = [ln for ln in ax.get_lines() if not ln.get_label().startswith("_")]
    assert [ln.get_label() for ln in marks] == ["report = slider"]
    plt.close(fig)


def test_speed_pi_panel_zooms_on_the_transient_and_its_grid_holds_the_checks_gains(params):
    """03: the current transient is over in a few ms of a run of hundreds: a zoom beside the
    whole run holds it; the I slider shows the report's 6.46 V/rad itself, not 6.5."""
    panel = W.speed_pi_view(params)
    task = params.tasks["speed_pi"]
    assert panel.values["ki"] == pytest.approx(task["ki"], abs=1e-12)
    zoom_lines = [v for k, v in panel.lines.items() if k[0] == "zoom"]
    assert zoom_lines, "no zoom"
    zax = zoom_lines[0].axes
    t_end_ms = 1e3 * float(panel.last_result.t[-1])
    assert zax.get_xlim() == (0.0, panel.zoom) and panel.zoom < 0.1 * t_end_ms
    t, i = panel.line_data(0, 0)
    assert t[np.argmax(i)] < panel.zoom, "the current peak is outside the zoom"
    panel.set(kp=0.5)
    assert zax.get_xlim() == (0.0, panel.zoom), "the zoom's window moved with a slider"
    panel.set(kp=task["kp"])


def test_rundown_panel_reads_out_the_ramp_error_the_exercise_judges(params):
    panel = W.rundown_pi_view(params)
    assert "ramp error" in panel.readout.value
    assert panel.last_metrics["ramp_error"] == pytest.approx(
        max(abs(p["error_percent"]) for p in panel.last_metrics["pieces"] if p["kind"] != "flat"))


def test_every_slider_of_the_views_holds_its_default_on_its_grid(panel):
    """A default off the grid is snapped by the widget (6.46 -> 6.50): the readout would then
    disagree with the check cell that runs the task's own value."""
    for spec in panel.specs:
        assert spec.on_grid(spec.value), f"{spec.label} = {spec.value:g} is not on {spec.min:g} + k·{spec.step:g}"
        assert panel.values[spec.name] == pytest.approx(spec.value, rel=1e-12, abs=1e-12)
