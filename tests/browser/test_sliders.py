"""The workbook as a student uses it: JupyterLab in Chromium, notebooks run, sliders moved.

For each notebook with sliders: run all cells, assert that no cell shows an
error, then move every slider with the keyboard and assert that the plot's
pixels and the metrics readout changed.  Screenshots go to
tests/browser/artifacts/ (not committed).
"""
from __future__ import annotations

import pytest

from conftest import ARTIFACTS

NOTEBOOKS = ["03_speed_pi", "07_rundown_speed_control", "09_clamping_control", "10_stress_friction"]

RUN_ALL = """
async () => {
  const app = window.jupyterapp;
  const nb = app.shell.currentWidget;
  await nb.context.ready;
  await nb.sessionContext.ready;
  await app.commands.execute('notebook:run-all-cells');
  return true;
}
"""

STATE = """
() => {
  const nb = window.jupyterapp.shell.currentWidget;
  if (!nb || !nb.content || !nb.content.model) return null;
  const out = {cells: 0, done: 0, running: 0, errors: []};
  const cells = nb.content.model.cells;
  for (let i = 0; i < cells.length; i++) {
    const c = cells.get(i);
    if (c.type !== 'code') continue;
    out.cells += 1;
    if (c.executionCount !== null) out.done += 1;
    for (const o of c.outputs.toJSON()) {
      if (o.output_type === 'error') out.errors.push(`cell ${i}: ${o.ename}: ${o.evalue}`);
    }
  }
  out.running = document.querySelectorAll('.jp-InputPrompt').length ?
    Array.from(document.querySelectorAll('.jp-InputPrompt')).filter(e => e.textContent.includes('*')).length : 0;
  out.busy = nb.sessionContext.session && nb.sessionContext.session.kernel ?
    nb.sessionContext.session.kernel.status : 'none';
  return out;
}
"""


def _open_and_run(page, lab, name, timeout_s=150):
    page.goto(f"{lab}/lab/tree/notebooks/{name}.ipynb?reset", wait_until="domcontentloaded")
    page.wait_for_function("() => window.jupyterapp && window.jupyterapp.shell.currentWidget "
                           "&& window.jupyterapp.shell.currentWidget.sessionContext", timeout=60_000)
    page.wait_for_selector(".jp-Notebook .jp-Cell", timeout=60_000)
    page.evaluate(RUN_ALL)
    page.wait_for_function(
        f"() => {{ const s = ({STATE})(); return s && s.cells > 0 && s.done === s.cells && s.running === 0"
        " && s.busy === 'idle'; }", timeout=timeout_s * 1000, polling=500)
    return page.evaluate(STATE)


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_runs_and_sliders_respond(page, lab, name):
    ARTIFACTS.mkdir(exist_ok=True)
    state = _open_and_run(page, lab, name)
    page.screenshot(path=str(ARTIFACTS / f"{name}_after_run.png"), full_page=False)
    assert not state["errors"], f"{name}: cells with errors: {state['errors']}"
    error_nodes = page.locator(".jp-OutputArea-output[data-mime-type='application/vnd.jupyter.error']")
    assert error_nodes.count() == 0, f"{name}: an error is shown"

    panel = page.locator(".nutrunner-panel").first
    panel.scroll_into_view_if_needed()
    page.wait_for_selector(".nutrunner-panel .jupyter-matplotlib-figure canvas", timeout=30_000)
    figure = panel.locator(".jupyter-matplotlib-figure").first
    readout = panel.locator(".nutrunner-readout").first
    handles = panel.locator(".noUi-handle")
    n = handles.count()
    assert n >= 2, f"{name}: expected the panel's sliders, found {n} handles"
    page.wait_for_timeout(800)                 # let the first frame arrive
    for k in range(n):
        before_png = figure.screenshot()
        before_text = readout.inner_text()
        handle = handles.nth(k)
        handle.focus()
        for _ in range(8):
            page.keyboard.press("PageUp")      # 5 steps each; ArrowRight is one step
        page.keyboard.press("ArrowRight")
        page.wait_for_function(
            "([sel, old]) => document.querySelector(sel) && document.querySelector(sel).innerText !== old",
            arg=[".nutrunner-panel .nutrunner-readout", before_text], timeout=15_000)
        # ipympl sends the new frame when the browser asks for it: poll for up to 15 s
        for _ in range(30):
            page.wait_for_timeout(500)
            after_png = figure.screenshot()
            if after_png != before_png:
                break
        figure.screenshot(path=str(ARTIFACTS / f"{name}_slider{k}_moved.png"))
        after_text = readout.inner_text()
        assert after_text != before_text, f"{name}: slider {k} did not change the readout"
        assert after_png != before_png, f"{name}: slider {k} did not change the plot's pixels"
    page.screenshot(path=str(ARTIFACTS / f"{name}_after_sliders.png"))
    state = page.evaluate(STATE)
    assert not state["errors"], f"{name}: a callback raised: {state['errors']}"
