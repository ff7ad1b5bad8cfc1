"""What a student sees on a laptop: every notebook run in JupyterLab at 1400x1000, file browser open.

For each notebook of the series, after Run All:

* no output is wider than the notebook area (an output that scrolls sideways, or
  whose right edge passes the notebook's, is named with its cell and width);
* no output is a stderr stream;
* every slider panel (``.nutrunner-panel``: controls, readout and figure) fits one
  screen: its height is at most the height of the notebook's visible area, the part
  of the 1000 px window that shows cells (menu, tab bar, toolbar and status bar take
  the rest);
* every panel's figure is drawn: at least ``MIN_INK`` of its canvas is dark (axes,
  labels, lines), not only its moving lines on white;
* after Run All the notebook's ``panel`` holds its defaults, in the kernel (what the
  browser's sliders sent back included), as its text and its static copy say.

Screenshots go to tests/browser/artifacts/ (not committed; .ci/run says where):
``layout_<notebook>_panel<k>.png`` (each panel scrolled to the top of the area),
``layout_<notebook>_wide<k>.png`` (each output that is too wide) and
``layout_<notebook>_stderr<k>.png``.  A failure lists every problem of the notebook
at once, with its size in px.  A last test runs the same checks on a notebook made to
break each rule (artifacts/layout_selfcheck.ipynb), so that the checks are seen to fail.
"""
from __future__ import annotations

import json

import pytest

from conftest import ARTIFACTS, KERNEL, ROOT, open_and_run
from nutrunner_helpers.tools.edition import notebook_paths

NOTEBOOKS = [p.stem for p in notebook_paths()]

#: The sizes the test reads, in CSS px: the notebook area, each output, each panel.
MEASURE = """
() => {
  const nb = window.jupyterapp.shell.currentWidget;
  const scroller = nb.content.node;                 // the notebook's scrolling area
  const area = scroller.getBoundingClientRect();
  const cells = Array.from(nb.content.node.querySelectorAll('.jp-Cell'));
  const outputs = [];
  cells.forEach((cell, k) => {
    cell.querySelectorAll('.jp-OutputArea-output').forEach((o, j) => {
      const r = o.getBoundingClientRect();
      if (r.width === 0 && r.height === 0) return;  // hidden (the static export copy of a panel)
      let right = r.right;
      o.querySelectorAll('*').forEach(e => {        // content that overflows without a scroll bar
        const b = e.getBoundingClientRect();
        if (b.width > 0 && b.height > 0 && getComputedStyle(e).position !== 'fixed') right = Math.max(right, b.right);
      });
      outputs.push({cell: k, index: j, mime: o.getAttribute('data-mime-type') || o.className,
                    scrollWidth: o.scrollWidth, clientWidth: o.clientWidth,
                    right: Math.round(right), width: Math.round(r.width), height: Math.round(r.height),
                    stderr: o.getAttribute('data-mime-type') === 'application/vnd.jupyter.stderr',
                    text: (o.innerText || '').slice(0, 80)});
    });
  });
  const panels = Array.from(scroller.querySelectorAll('.nutrunner-panel')).map(p => {
    const r = p.getBoundingClientRect();
    const cell = cells.findIndex(c => c.contains(p));
    return {cell, width: Math.round(r.width), height: Math.round(r.height), right: Math.round(r.right),
            figures: p.querySelectorAll('.jupyter-matplotlib-figure canvas, img').length,
            sliders: p.querySelectorAll('.noUi-handle, .widget-slider').length};
  });
  return {area: {left: Math.round(area.left), right: Math.round(area.right), width: Math.round(area.width),
                 height: Math.round(scroller.clientHeight)},
          viewport: {width: window.innerWidth, height: window.innerHeight},
          filebrowser: !!document.querySelector('#filebrowser') &&
                       document.querySelector('#filebrowser').getBoundingClientRect().width > 0,
          outputs, panels};
}
"""

IDLE = "() => window.jupyterapp.shell.currentWidget.sessionContext.session.kernel.status === 'idle'"

#: The share of a panel's figure canvas that is drawn dark (text, axes, lines): a figure shows its
#: axes and tick labels at some 2 % (notebook 18: 2.3 %); a canvas that got a frame drawn as the
#: wrong kind (a difference drawn whole) shows its moving lines alone on white (18: 0.0045 %).
INK = """
([cell, k]) => {
  const cells = window.jupyterapp.shell.currentWidget.content.node.querySelectorAll('.jp-Cell');
  const panel = cells[cell].querySelectorAll('.nutrunner-panel')[k];
  let ink = null;
  panel.querySelectorAll('.jupyter-matplotlib-figure canvas').forEach(c => {
    if (!c.width || !c.height) return;
    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    let dark = 0;
    for (let i = 0; i < d.length; i += 4) if (d[i + 3] > 128 && d[i] + d[i + 1] + d[i + 2] < 300) dark++;
    ink = Math.max(ink === null ? 0 : ink, dark / (c.width * c.height));
  });
  return ink;
}
"""
#: Below this share of dark pixels a panel's figure counts as blank.
MIN_INK = 0.002

#: The controls of the notebook's ``panel`` that are not at their defaults after Run All, as the
#: kernel holds them (what the browser sent back included): ``name value default`` a line.
OFF_DEFAULTS = """
import math as _m
for _k, _d in panel.defaults.items():
    _v = panel.values[_k]
    if not (_v == _d or (isinstance(_v, float) and isinstance(_d, float) and _m.isclose(_v, _d, rel_tol=1e-9))):
        print(_k, _v, _d)
"""

OPEN_FILE_BROWSER = """
() => { const app = window.jupyterapp; app.shell.activateById('filebrowser'); return true; }
"""

SCROLL_TO = """
([cell, sel, k]) => {
  const nb = window.jupyterapp.shell.currentWidget;
  const cells = nb.content.node.querySelectorAll('.jp-Cell');
  const el = sel ? cells[cell].querySelectorAll(sel)[k] : cells[cell];
  el.scrollIntoView({block: 'start'});
  return true;
}
"""


def _layout(page) -> dict:
    page.evaluate(OPEN_FILE_BROWSER)
    page.wait_for_timeout(1000)                  # the figures' first frames and the reflow
    return page.evaluate(MEASURE)


def _problems(page, name) -> list:
    """Every layout problem of the notebook open in ``page`` (see the module docstring); screenshots saved."""
    m = _layout(page)
    assert m["filebrowser"], f"{name}: the file browser is not open"
    area = m["area"]
    problems = []
    wide = [o for o in m["outputs"] if o["scrollWidth"] > o["clientWidth"] + 1 or o["right"] > area["right"] + 1]
    for k, o in enumerate(wide):
        problems.append(f"cell {o['cell']}: output {o['index']} ({o['mime']}) is "
                        f"{max(o['scrollWidth'], o['right'] - area['left'])} px wide in a notebook area of "
                        f"{area['width']} px: {o['text']!r}")
        page.evaluate(SCROLL_TO, [o["cell"], ".jp-OutputArea-output", o["index"]])
        page.screenshot(path=str(ARTIFACTS / f"layout_{name}_wide{k}.png"))
    for k, o in enumerate(o for o in m["outputs"] if o["stderr"]):
        problems.append(f"cell {o['cell']}: a stderr output: {o['text']!r}")
        page.evaluate(SCROLL_TO, [o["cell"], ".jp-OutputArea-output", o["index"]])
        page.screenshot(path=str(ARTIFACTS / f"layout_{name}_stderr{k}.png"))
    for k, p in enumerate(m["panels"]):
        page.evaluate(SCROLL_TO, [p["cell"], ".nutrunner-panel", 0])
        page.wait_for_function(IDLE, timeout=60_000, polling=200)
        page.wait_for_timeout(1500)              # ipympl sends the frame when the canvas is in view
        page.screenshot(path=str(ARTIFACTS / f"layout_{name}_panel{k}.png"))
        p["ink"] = page.evaluate(INK, [p["cell"], k])
        if p["ink"] is not None and p["ink"] < MIN_INK:
            problems.append(f"cell {p['cell']}: panel {k}'s figure is blank but for {100 * p['ink']:.2g} % of its "
                            f"pixels (its axes and labels are missing)")
        if p["height"] > area["height"]:
            problems.append(f"cell {p['cell']}: panel {k} is {p['height']} px tall, the notebook shows "
                            f"{area['height']} px at once (window {m['viewport']['height']} px)")
    if m["panels"] and name != "selfcheck":
        # after Run All the panel shows the task's values, as its text and its static copy say
        for line in page.evaluate(KERNEL, OFF_DEFAULTS).split("\n"):
            if line.strip():
                ctl, got, want = line.split()
                problems.append(f"after Run All the panel's {ctl} is {got}, not its default {want}")
    print(f"\n[layout] {name}: notebook area {area['width']}x{area['height']} px, {len(m['outputs'])} outputs, "
          f"panels {[(p['width'], p['height'], p.get('ink')) for p in m['panels']]}; {len(problems)} problem(s)"
          + "".join(f"\n  - {p}" for p in problems))
    return problems


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_fits_a_laptop_screen(page, lab, name):
    ARTIFACTS.mkdir(exist_ok=True)
    state = open_and_run(page, lab, name, timeout_s=600)
    assert not state["errors"], f"{name}: cells with errors: {state['errors']}"
    problems = _problems(page, name)
    assert not problems, f"{name}: " + "; ".join(problems)


BROKEN = [
    "from IPython.display import HTML, display",
    "display(HTML(\"<div style='width:2400px;background:#eee'>an output 2400 px wide</div>\"))",
    "import sys\nsys.stderr.write('a warning on stderr\\n')",
    "display(HTML(\"<div class='nutrunner-panel' style='height:1600px;border:1px solid red'>a panel 1600 px tall</div>\"))",
]


def test_the_checks_see_each_broken_rule(page, lab):
    """The checks above on a notebook with a too wide output, a stderr output and a too tall panel."""
    import nbformat

    ARTIFACTS.mkdir(exist_ok=True)
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(src) for src in BROKEN]
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    path = ARTIFACTS / "layout_selfcheck.ipynb"
    path.write_text(json.dumps(nb))
    state = open_and_run(page, lab, str(path.relative_to(ROOT)))
    assert not state["errors"], state["errors"]
    problems = _problems(page, "selfcheck")
    assert any("cell 1:" in p and "px wide" in p for p in problems), problems
    assert any("cell 2:" in p and "stderr" in p for p in problems), problems
    assert any("cell 3:" in p and "px tall" in p for p in problems), problems
    assert len(problems) == 3, problems
