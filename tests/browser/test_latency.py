"""How live the sliders feel: key press to the next frame on the figure's canvas.

An init script wraps ``CanvasRenderingContext2D.prototype.drawImage`` and
records ``performance.now()`` for every draw onto a canvas inside the slider
panel; a capturing ``keydown`` listener records the press.  For each slider
notebook the first slider is pressed ``PRESSES`` times (ArrowRight, one step),
waiting for the frame and a quiet spell after each press.

The page is a copy of the notebook cut down to its set-up cell (the first code
cell: backend, imports, parameters) and the cell that shows the panel, written
to tests/browser/artifacts/ (not committed): the panel and its figure are the
notebook's own, and a slow or failing cell elsewhere in the notebook (the
whole-notebook run is test_sliders' job) cannot hold the measurement up.

This is a printed measurement, not a timing assertion: the machine is shared
and its load moves the numbers.  The test fails only when a press draws no
frame at all.  Every notebook that shows a slider panel is measured (a test
checks the list against the notebooks), and after the last one a table of
every median is printed.  Run with ``pytest -n 0 --browser -rP tests/browser/test_latency.py``.
"""
from __future__ import annotations

import json
import re
import statistics

import pytest

from conftest import ARTIFACTS, KERNEL, NOTEBOOKS, ROOT, open_and_run

PRESSES = 12

INIT = """
(() => {
  window.__nr = {draws: [], keys: []};
  const orig = CanvasRenderingContext2D.prototype.drawImage;
  CanvasRenderingContext2D.prototype.drawImage = function (...args) {
    const c = this.canvas;
    if (c && c.isConnected && c.closest && c.closest('.nutrunner-panel')) window.__nr.draws.push(performance.now());
    return orig.apply(this, args);
  };
  window.addEventListener('keydown', () => window.__nr.keys.push(performance.now()), true);
})();
"""

WAIT_FRAME = """
(t0) => window.__nr.draws.some(t => t > t0)
"""

FIRST_AFTER = """
(t0) => { const d = window.__nr.draws.filter(t => t > t0); return d.length ? d[0] : null; }
"""


RESULTS = {}


@pytest.fixture(scope="module", autouse=True)
def _summary():
    """After the module: one line per notebook measured (printed with -rP, under the last test)."""
    yield
    if RESULTS:
        print("\n[latency] key press to next canvas frame, median and worst of "
              f"{PRESSES} presses, per slider notebook:")
        for name in NOTEBOOKS:
            med, worst = RESULTS.get(name, (None, None))
            print(f"[latency]   {name:28s} " + ("not measured" if med is None else f"median {med:4.0f} ms, worst {worst:4.0f} ms"))


def test_every_slider_notebook_is_measured():
    """The notebooks measured are exactly those that show a slider panel."""
    shown = re.compile(r"^\s*panel\.show\(\)", re.M)
    with_panel = sorted(p.stem for p in (ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb")
                        if any(c["cell_type"] == "code" and shown.search("".join(c["source"]))
                               for c in json.loads(p.read_text(encoding="utf-8"))["cells"]))
    assert with_panel and sorted(NOTEBOOKS) == with_panel, f"measured {NOTEBOOKS}, slider notebooks {with_panel}"


def _panel_notebook(name: str) -> str:
    """Write the set-up cell and the panel cell of ``name`` to artifacts/; return the path from ROOT."""
    nb = json.loads((ROOT / "notebooks" / f"{name}.ipynb").read_text())
    code = [c for c in nb["cells"] if c["cell_type"] == "code"]
    shows = [k for k, c in enumerate(code) if "panel" in "".join(c["source"]) and ".show()" in "".join(c["source"])]
    assert shows, f"{name}: no cell shows a slider panel"
    k = shows[0]
    src = "".join(code[k]["source"])
    # a panel built from the parameters alone needs only the set-up cell; one built from
    # results of earlier cells (notebook 17's) needs every cell before it
    cells = [code[0], code[k]] if "_view(params" in src else code[: k + 1]
    for c in cells:
        c["outputs"], c["execution_count"] = [], None
    nb["cells"] = cells
    ARTIFACTS.mkdir(exist_ok=True)
    path = ARTIFACTS / f"latency_{name}.ipynb"
    path.write_text(json.dumps(nb))
    return str(path.relative_to(ROOT))


def _press_and_time(page, handle, key="ArrowRight"):
    handle.focus()
    n_keys = page.evaluate("() => window.__nr.keys.length")
    page.keyboard.press(key)
    page.wait_for_function(f"() => window.__nr.keys.length > {n_keys}", timeout=5_000)
    t_key = page.evaluate("() => window.__nr.keys[window.__nr.keys.length - 1]")
    page.wait_for_function(WAIT_FRAME, arg=t_key, timeout=15_000, polling="raf")
    t_draw = page.evaluate(FIRST_AFTER, t_key)
    # a quiet spell: no further frame for 250 ms, so that presses do not overlap
    quiet = """() => { const d = window.__nr.draws; return performance.now() - d[d.length - 1] > 250; }"""
    page.wait_for_function(quiet, timeout=15_000, polling=50)
    return t_draw - t_key


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_key_press_to_frame_latency(page, lab, name):
    page.add_init_script(INIT)
    ARTIFACTS.mkdir(exist_ok=True)
    state = open_and_run(page, lab, _panel_notebook(name))
    page.screenshot(path=str(ARTIFACTS / f"{name}_latency_run.png"))
    assert not state["errors"], f"{name}: cells with errors: {state['errors']}"
    panel = page.locator(".nutrunner-panel").first
    panel.scroll_into_view_if_needed()
    page.wait_for_timeout(500)
    page.screenshot(path=str(ARTIFACTS / f"{name}_panel.png"))
    page.wait_for_selector(".nutrunner-panel .jupyter-matplotlib-figure canvas", timeout=30_000)
    page.wait_for_timeout(1000)                # the first frame
    page.screenshot(path=str(ARTIFACTS / f"{name}_panel.png"))
    handle = panel.locator(".noUi-handle").first
    _press_and_time(page, handle)              # warm-up, not counted
    times = [_press_and_time(page, handle) for _ in range(PRESSES)]
    med, worst = statistics.median(times), max(times)
    RESULTS[name] = (med, worst)
    # the kernel's share: simulation + figure update + frame, per change, and of it the simulation
    # alone (SliderPanel.timings: (compute, total) per update)
    code = f"print(' '.join(f'{{c * 1e3:.1f}},{{t * 1e3:.1f}}' for c, t in panel.timings[-{PRESSES}:]))"
    pairs = [tuple(map(float, v.split(","))) for v in page.evaluate(KERNEL, code).split()]
    kmed = f"{statistics.median(t for _, t in pairs):.0f} ms" if pairs else "n/a"
    kworst = f"{max(t for _, t in pairs):.0f} ms" if pairs else "n/a"
    cmed = f"{statistics.median(c for c, _ in pairs):.0f} ms" if pairs else "n/a"
    print(f"\n[latency] {name}: key press to next canvas frame over {PRESSES} presses: "
          f"median {med:.0f} ms, worst {worst:.0f} ms; kernel update median {kmed} (worst {kworst}), of which "
          f"the simulation {cmed}  (all: {', '.join(f'{t:.0f}' for t in times)}; kernel: "
          f"{', '.join(f'{t:.0f}' for _, t in pairs)})")
    assert len(times) == PRESSES
