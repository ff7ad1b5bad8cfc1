"""The one live panel: every notebook's slider view is a LivePanel, with one interface and one redraw.

test_widgets and test_tightening_views exercise the time-response panels (notebooks 03-14);
this module checks what the base class promises to every subclass, on the two views that are
not time responses (notebook 15's bolt, notebook 17's heat), and the blitting itself.
"""
import ast
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from test_widgets import test_show_emits_a_static_image_for_exports  # noqa: F401  (run here on these views)

from nutrunner_helpers.loading.parameters import load_bolt
from nutrunner_helpers.views import (
    bolt_view,
    digital_view,
    frequency_view,
    heat_view,
    panel as LP,
    tightening_views,
    widgets,
)
from nutrunner_helpers.views.plots import NOK_COLOUR, OK_COLOUR

ROOT = Path(__file__).resolve().parents[1]

#: The constructor each notebook's ``panel = ...`` cell calls, and the module that holds it.
VIEWS = {"speed_pi_view": widgets, "rundown_pi_view": widgets, "clamping_view": widgets, "stress_view": widgets,
         "cascade_view": tightening_views, "program_view": tightening_views, "bolt_view": bolt_view,
         "HeatPanel": heat_view, "frequency_view": frequency_view, "DigitalPanel": digital_view}


def _panel_constructors():
    """(notebook, name) of every call assigned to ``panel`` in a notebook's code cells."""
    for path in sorted((ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb")):
        for cell in json.loads(path.read_text(encoding="utf-8"))["cells"]:
            if cell["cell_type"] != "code":
                continue
            src = "".join(cell["source"])
            if "panel" not in src:
                continue
            tree = ast.parse("\n".join(ln for ln in src.splitlines() if not ln.lstrip().startswith("%")))
            for node in ast.walk(tree):
                if (isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "panel" for t in node.targets)
                        and isinstance(node.value, ast.Call)):
                    f = node.value.func
                    yield path.name, f.attr if isinstance(f, ast.Attribute) else f.id


def test_every_notebook_panel_is_a_live_panel():
    found = list(_panel_constructors())
    names = {n for _, n in found}
    assert {nb[:2] for nb, _ in found} == {"03", "07", "09", "10", "13", "14", "15", "17", "18", "19"}, found
    assert names <= set(VIEWS), f"a notebook builds a panel this test does not know: {names - set(VIEWS)}"
    classes = {widgets.SliderPanel, tightening_views.TighteningPanel, bolt_view.BoltPanel, heat_view.HeatPanel,
               frequency_view.FrequencyPanel, digital_view.DigitalPanel}
    assert all(issubclass(c, LP.LivePanel) for c in classes)
    for name in names:
        ret = getattr(VIEWS[name], name)
        ret = ret if isinstance(ret, type) else ret.__annotations__["return"]
        ret = getattr(VIEWS[name], ret) if isinstance(ret, str) else ret
        assert issubclass(ret, LP.LivePanel), name


def test_status_colours_are_written_in_one_place():
    """The two hex codes appear in views/plots.py and in no other module of the package."""
    where = {}
    for path in (ROOT / "nutrunner_helpers").rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        for code in (OK_COLOUR, NOK_COLOUR):
            if code.lower() in text.lower():
                where.setdefault(code, []).append(path.relative_to(ROOT).as_posix())
    assert where == {OK_COLOUR: ["nutrunner_helpers/views/plots.py"], NOK_COLOUR: ["nutrunner_helpers/views/plots.py"]}


def test_readout_colours_and_formats():
    ok = LP.readout_html(LP.Readout("ok", True, rows=[("peak", 1.23456, "A"), ("n", float("nan"), "-")]))
    bad = LP.readout_html(LP.Readout("NOK", False, ["a <flag>", "a <flag>"], [("text", "no limit", "")]))
    assert f"color:{OK_COLOUR}" in ok and NOK_COLOUR not in ok
    assert "<b>1.235</b>" in ok and "<b>n/a</b>" in ok
    assert f"color:{NOK_COLOUR}" in bad and bad.count("a &lt;flag&gt;") == 1, "flags are escaped, once each"
    assert LP.Readout("NOK", False, ["x", "y"]).line == "status: NOK | 2 flag(s)"


# -- the views of notebooks 15 and 17 through the base class -----------------------------------
@pytest.fixture(scope="module", params=["bolt", "heat"])
def panel(request, params):
    import matplotlib.pyplot as plt

    p = bolt_view.bolt_view(load_bolt(), 25.0, 0.10) if request.param == "bolt" else heat_view.HeatPanel(params)
    yield p
    plt.close(p.fig)


def test_set_updates_once_and_names_the_controls(panel):
    n = panel.updates
    moved = {s.name: s.value + 0.25 * (s.max - s.min) for s in panel.specs[:2]}
    moved = {k: v if v <= panel.sliders[k].max else panel.sliders[k].min for k, v in moved.items()}
    moved = {s.name: s.snap(moved[s.name]) for s in panel.specs[:2]}      # grid points, as a slider gives
    before = panel.readout.value
    panel.set(**moved)
    assert panel.updates == n + 1, "two values, one update"
    assert {k: panel.values[k] for k in moved} == pytest.approx(moved)
    assert panel.readout.value != before and "status:" in panel.readout.value
    with pytest.raises(KeyError, match="no control named 'nope'"):
        panel.set(nope=1.0)
    panel.set(**panel.defaults)


def test_the_status_line_on_the_figure_follows_the_readout(panel):
    r = panel.last_readout
    assert panel._status_text.get_text() == r.line
    assert panel._status_text.get_color() == (OK_COLOUR if r.ok else NOK_COLOUR)


def test_heat_static_figure_shows_the_defaults(params):
    import matplotlib.pyplot as plt

    p = heat_view.HeatPanel(params)
    try:
        p.set(rate=p.sliders["rate"].max)
        moved = p.lines["report"].get_ydata().copy()
        fig, art = p.static_figure()
        static = np.asarray(art["lines"]["report"].get_ydata())
        p.set(**p.defaults)                           # the live route, back at the defaults
        live = p.lines["report"].get_ydata()
        assert np.array_equal(static, live) and not np.array_equal(static, moved)
        assert "static figure at rate = " in fig.get_suptitle()
    finally:
        plt.close(p.fig)


# -- the one copy of the blitting, under ipympl -------------------------------------------------
BLIT = """
import numpy as np
from nutrunner_helpers import load_parameters
from nutrunner_helpers.loading.parameters import load_bolt
from nutrunner_helpers.views.bolt_view import bolt_view
from nutrunner_helpers.views.widgets import speed_pi_view

for p, step in ((bolt_view(load_bolt(), 25.0, 0.10), {"mu_G": 0.105}),
                (speed_pi_view(load_parameters()), {"ki": 7.0})):
    assert p._ipympl, type(p.fig.canvas)
    c = p.fig.canvas
    c.syncing_data_url = False                 # as once a browser has shown the canvas
    modes = []
    c.send_binary = lambda data, c=c: modes.append(c._current_image_mode)   # every frame pushed
    p.update(full_draw=True)
    n = p.blits
    p.set(**step)
    blitted = np.asarray(c.buffer_rgba()).copy()
    c.draw()
    full = np.asarray(c.buffer_rgba())
    print(type(p).__name__, p.blits - n, int((blitted != full).any(axis=-1).sum()), ",".join(modes))
"""


def test_a_small_step_blits_the_same_pixels_as_a_full_draw(tmp_path):
    env = {"MPLBACKEND": "module://ipympl.backend_nbagg", "PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin",
           "HOME": str(tmp_path)}
    run = subprocess.run([sys.executable, "-c", BLIT], capture_output=True, text=True, env=env, cwd=tmp_path,
                         timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    rows = [ln.split() for ln in run.stdout.split("\n") if ln.strip()]
    assert [r[0] for r in rows] == ["BoltPanel", "SliderPanel"]
    for name, blits, differing, modes in rows:
        assert int(blits) == 1, f"{name}: a small step did not blit"
        assert int(differing) == 0, f"{name}: the blitted frame differs from a full draw in {differing} pixels"
        # a frame sent as a difference can be drawn by the browser as a whole one (panel.LivePanel._redraw)
        # (the panel's full draw and its blit; the third frame is this script's own canvas.draw())
        assert modes.split(",")[:2] == ["full", "full"], f"{name}: frames sent as {modes}"


def test_every_pyplot_figure_hides_the_ipympl_header():
    """The hook is registered by importing the views, and turns an ipympl-like header off."""
    import matplotlib as mpl

    from nutrunner_helpers.views import plots

    assert "nutrunner_helpers.views.plots:hide_figure_header" in mpl.rcParams["figure.hooks"]

    class Canvas:
        header_visible = True

    class Fig:
        canvas = Canvas()

    plots.hide_figure_header(Fig)
    assert Fig.canvas.header_visible is False
    plots.hide_figure_header(type("NoCanvas", (), {})())          # an Agg figure: nothing to hide


def test_one_status_vocabulary_and_the_grid_holds_the_defaults():
    """'ok' is green; a normally ended run that is flagged is named by its violation in red,
    never 'status: ok' in red; a slider knows whether a value is on its grid."""
    from nutrunner_helpers.views.panel import Readout, Slider, readout_html

    assert Readout("ok", True).line == "status: ok"
    r = Readout("ok", False, ["voltage at a supply limit", "stress above yield"])
    assert r.verdict == "voltage at a supply limit (+1 more)" and "ok" not in r.line
    html = readout_html(r)
    assert "status: ok" not in html and "stress above yield" in html
    assert not Slider("ki", "I", "V/rad", 0.0, 500.0, 0.5, 6.46).on_grid(6.46)      # it would snap to 6.5
    assert Slider("ki", "I", "V/rad", 0.0, 500.0, 0.01, 6.46).on_grid(6.46)


def test_a_slider_reads_the_browsers_value_as_the_grid_point_it_shows():
    """JavaScript computes a slider's grid points as min + k*step in binary (4096 arrives as
    4095.9999999999995, 0.01 as 0.010000000000000002); the panel runs the grid point shown."""
    from nutrunner_helpers.views.panel import Slider

    counts = Slider("counts", "counts", "1/rev", 256.0, 8192.0, 256.0, 4096.0)
    assert counts.snap(4095.9999999999995) == 4096.0            # the default, exactly
    assert counts.snap(1023.9999999999999) == 1024.0            # truncation would give 1023
    assert counts.snap(1e9) == 8192.0 and counts.snap(-5.0) == 256.0
    kp = Slider("kp", "P", "V·s/rad", 0.001, 1.0, 0.001, 0.381)
    assert kp.snap(0.001 + 380 * 0.001 + 1e-16) == 0.381        # the default, exactly
    assert kp.snap(0.001 + 9 * 0.001) == 0.01 != 0.001 + 9 * 0.001   # 0.010000000000000002 in binary
    assert kp.snap(0.2004) == 0.2 and kp.snap(0.2006) == 0.201  # the nearest point, not the one below


def test_the_panel_computes_at_the_snapped_value(panel):
    s = panel.specs[0]
    k = max(1, round((s.value - s.min) / s.step) - 3)
    browser = s.min + k * s.step + 3e-13 * max(1.0, abs(s.value))    # off the grid by JavaScript's round-off
    panel.controls[s.name].value = browser
    try:
        assert panel.values[s.name] == float(f"{s.min + k * s.step:.12g}") != browser
    finally:
        panel.set(**panel.defaults)


def _notebook_panels(params):
    """Every notebook's panel, built as its ``panel = ...`` cell builds it (at the task's values)."""
    return {
        "03": lambda: widgets.speed_pi_view(params), "07": lambda: widgets.rundown_pi_view(params),
        "09": lambda: widgets.clamping_view(params), "10": lambda: widgets.stress_view(params),
        "13": lambda: tightening_views.cascade_view(params), "14": lambda: tightening_views.program_view(params),
        "15": lambda: bolt_view.bolt_view(load_bolt(), params.tasks["clamping_control"]["target_torque"],
                                          params.screw.mu),
        "17": lambda: heat_view.HeatPanel(params), "18": lambda: frequency_view.frequency_view(params),
        "19": lambda: digital_view.DigitalPanel(params)}


def test_every_notebook_panel_holds_its_defaults_on_its_sliders_grids(params):
    """A default off its slider's grid is moved by the browser to the grid point it shows (17's
    R_i of 131.6 mΩ on a 5 mΩ grid to 130, 18's I of 6.46 V/rad on a 0.5 grid to 6.5): after Run All
    the live panel then ran another case than its static copy and the notebook's checks."""
    import matplotlib.pyplot as plt

    panels = _notebook_panels(params)
    assert set(panels) == {nb[:2] for nb, _ in _panel_constructors()}, "a notebook's panel is missing here"
    off = []
    for nb, build in panels.items():
        p = build()
        try:
            off += [f"{nb}: {s.label} = {s.value!r} {s.unit} is not on {s.min:g} + k·{s.step:g} (the browser "
                    f"shows {s.min + round((s.value - s.min) / s.step) * s.step:g})"
                    for s in p.specs if not s.on_grid(s.value)]
        finally:
            plt.close(p.fig)
    assert not off, "; ".join(off)


def test_a_panel_freezes_the_kernels_heap_once_and_never_outside_a_kernel(monkeypatch):
    """LivePanel.show freezes the objects held so far out of later full collections: once per
    kernel, only in a kernel; what comes after is collected as before."""
    import gc

    from nutrunner_helpers.views import panel as P

    monkeypatch.setattr(P, "_HEAP_FROZEN", False)
    assert P.freeze_kernel_heap() is False and gc.get_freeze_count() == 0      # pytest: no kernel
    monkeypatch.setattr(P, "in_kernel", lambda: True)
    held = [[k] for k in range(1000)]                    # the kernel's objects so far
    try:
        assert P.freeze_kernel_heap() is True and gc.get_freeze_count() >= len(held)
        assert P.freeze_kernel_heap() is False            # once per kernel
        later = [[k] for k in range(10)]
        walked = {id(o) for o in gc.get_objects()}       # what a full collection walks
        assert id(held[0]) not in walked and id(later[0]) in walked
        cycle = []
        cycle.append(cycle)                               # garbage that only a collection frees
        del cycle
        assert gc.collect() >= 1                          # made later: still collected
    finally:
        gc.unfreeze()
    assert gc.get_freeze_count() == 0
