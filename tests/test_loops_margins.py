"""Notebook 18: the loops as python-control objects, their margins, the frequency panel and the margins command.

Each loop's closed-loop poles must equal the eigenvalues of the exact engine's unsaturated mode
matrix (two matrices built by separate code); the margins must meet the closed forms of the
modulus and symmetrical optima; a dead time just below the delay margin settles and just above
it grows; the panel's poles are the engine's eigenvalues and its markers move.
"""
import json
import math

import control as ct
import numpy as np
import pytest

from nutrunner_helpers import load_parameters
from nutrunner_helpers.__main__ import main
from nutrunner_helpers.models import cascade, loops
from nutrunner_helpers.studies import margins as mg


@pytest.fixture(scope="module", params=["4490H-024B", "3564K-036B"])
def every(request):
    p = load_parameters(request.param)
    return p, loops.all_loops(p)


def test_closed_loop_poles_are_the_engine_s_eigenvalues(every):
    _, lps = every
    ran = 0
    for name, lp in lps.items():
        if lp.engine is None:
            continue
        p_ct, p_en = lp.closed_loop_poles(), loops.engine_poles(lp)
        assert len(p_ct) == len(p_en), name
        scale = np.abs(p_en).max()
        assert max(np.min(np.abs(p_en - p)) for p in p_ct) < 1e-8 * scale, name
        ran += 1
    assert ran == 4


def test_a_wrong_plant_is_caught_by_the_pole_check(every):
    """The check can fail: the rundown loop's poles are not those of the clamping loop's engine."""
    _, lps = every
    a, b = lps["rundown"].closed_loop_poles(), loops.engine_poles(lps["clamping"])
    assert max(np.min(np.abs(b - p)) for p in a) > 1e-3 * np.abs(b).max()


def test_design_forms_meet_their_closed_forms(every):
    p, lps = every
    tun = cascade.tuning(p)
    so, mo = mg.margins(lps["cascade_speed"]), mg.margins(lps["current"])
    assert so.pm == pytest.approx(cascade.phase_margin_so(tun.a), rel=1e-6)
    assert so.wgc == pytest.approx(1 / (tun.a * tun.t_sub), rel=1e-6)
    x = math.sqrt((math.sqrt(2) - 1) / 2)
    assert mo.wgc * tun.t_sigma == pytest.approx(x, rel=1e-6)
    assert mo.pm == pytest.approx(math.pi / 2 - math.atan(x), rel=1e-6)
    assert math.isinf(so.gm) and math.isinf(mo.gm)


def test_peak_sensitivity_is_the_inverse_distance_to_minus_one(every):
    _, lps = every
    for name, lp in lps.items():
        m = mg.margins(lp)
        sm = ct.stability_margins(lp.open_loop_tf)[2]
        if math.isfinite(m.w_ms):
            assert m.ms == pytest.approx(1 / sm, rel=1e-6), name
        else:
            assert m.ms == 1.0, name


def test_delay_margin_separates_settling_from_growing(every):
    _, lps = every
    for name in ("speed_pi", "cascade_full"):
        lp = lps[name]
        m = mg.margins(lp)
        assert mg.closed_loop_growth(mg.with_delay(lp.open_loop_tf, 0.95 * m.delay_margin)) < 0, name
        assert mg.closed_loop_growth(mg.with_delay(lp.open_loop_tf, 1.05 * m.delay_margin)) > 0, name


def test_clean_tf_drops_round_off_and_cancels_the_free_angle(params):
    G = loops.rundown_loop(params).plant_tf
    den = G.den[0][0]
    assert den[-1] != 0 and len(den) == 4, "the free angle's s is cancelled"
    raw = ct.tf(loops.rundown_loop(params).plant)
    assert len(raw.den[0][0]) == 5
    w = np.logspace(1, 6, 50)
    assert np.allclose(G(1j * w), raw(1j * w), rtol=1e-6)


def test_unstable_gains_are_said_so(params):
    m = mg.margins(loops.speed_pi_loop(params, 0.02, 300.0))
    assert not m.stable and m.delay_margin == 0.0 and m.pm < 0


def test_margins_command_json(capsys):
    assert main(["margins", "--format", "json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [r["loop"] for r in doc["loops"]] == list(loops.LOOP_NAMES)
    so = next(r for r in doc["loops"] if r["loop"] == "cascade_speed")
    assert so["gain_margin"] is None and so["phase_margin_deg"] == pytest.approx(math.degrees(math.atan(0.75)), rel=1e-6)
    assert all(r["stable"] and r["delay_margin_s"] > 0 for r in doc["loops"])
    assert main(["margins", "--motor", "nope"]) == 2
    assert "error:" in capsys.readouterr().err


def test_frequency_panel_moves_and_marks_the_engine_s_poles(params):
    import matplotlib.pyplot as plt

    from nutrunner_helpers.views.frequency_view import frequency_view
    from nutrunner_helpers.views.plots import PANE_PX

    panel = frequency_view(params, "rundown")
    try:
        art_ids = {k: id(v) for k, v in panel.art.items() if k != "axes"}
        x0 = panel.line_data("gc_mag")[0].copy()
        panel.set(kp=3.0, ki=300.0)
        assert {k: id(v) for k, v in panel.art.items() if k != "axes"} == art_ids, "an update made new artists"
        assert not np.array_equal(x0, panel.line_data("gc_mag")[0])
        eng = loops.engine_poles(loops.rundown_loop(params, 3.0, 300.0))
        eng = eng[np.abs(eng) > 1e-9 * np.abs(eng).max()]             # the free angle: no pole of L/(1 + L)
        assert np.allclose(np.sort_complex(panel.last["poles"]), np.sort_complex(eng), rtol=1e-8)
        assert panel.last_readout.ok
        fig, _ = panel.static_figure()
        w, h = fig.get_size_inches() * fig.dpi
        assert w <= PANE_PX and h <= 600
    finally:
        plt.close(panel.fig)
