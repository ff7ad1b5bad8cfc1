"""JupyterLab on localhost and Debian's Chromium through Playwright.

Everything started here is stopped at the end, also when a test fails:
the browser, Playwright's driver, and the JupyterLab server's process group.
"""
from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
ARTIFACTS = Path(__file__).resolve().parent / "artifacts"
# screenshots and the cut-down notebooks of test_latency live there: not tests
collect_ignore_glob = ["artifacts/*"]

NOTEBOOKS = ["03_speed_pi", "07_rundown_speed_control", "09_clamping_control", "10_stress_friction",
             "13_current_cascade", "14_tightening_program", "15_bolted_joint", "17_heat_battery",
             "18_frequency_domain", "19_digital_drive"]
CHROMIUM = os.environ.get("NUTRUNNER_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _write_settings(settings_dir: Path):
    files = {
        "@jupyterlab/notebook-extension/tracker.jupyterlab-settings": {"windowingMode": "none"},
        # the suite runs the notebooks: never save their outputs into the repository
        "@jupyterlab/docmanager-extension/plugin.jupyterlab-settings": {"autosave": False},
        "@jupyterlab/apputils-extension/notification.jupyterlab-settings": {"fetchNews": "false",
                                                                            "checkForUpdates": False},
    }
    for rel, content in files.items():
        path = settings_dir / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(content))


@pytest.fixture(scope="session")
def lab(tmp_path_factory):
    """A JupyterLab server on a free localhost port, no token, the app exposed to the page."""
    if not Path(CHROMIUM).exists():
        pytest.fail(f"Chromium not found at {CHROMIUM}: apt-get install chromium")
    tmp = tmp_path_factory.mktemp("lab")
    settings, workspaces, runtime = tmp / "settings", tmp / "workspaces", tmp / "runtime"
    _write_settings(settings)
    port = _free_port()
    env = dict(os.environ, JUPYTER_RUNTIME_DIR=str(runtime))
    env.pop("MPLBACKEND", None)          # the notebooks choose their own backend
    cmd = [sys.executable, "-m", "jupyterlab", "--no-browser", f"--port={port}", "--ip=127.0.0.1",
           "--ServerApp.token=", "--ServerApp.password=", "--ServerApp.disable_check_xsrf=True",
           f"--ServerApp.root_dir={ROOT}", "--LabApp.expose_app_in_browser=True",
           f"--LabApp.user_settings_dir={settings}", f"--LabApp.workspaces_dir={workspaces}",
           "--ServerApp.allow_remote_access=False", "--allow-root"]
    log = open(tmp / "jupyterlab.log", "w")
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.time() + 90
        while True:
            try:
                urllib.request.urlopen(base + "/api/status", timeout=2).read()
                break
            except OSError:
                if proc.poll() is not None or time.time() > deadline:
                    raise RuntimeError("JupyterLab did not start:\n"
                                       + (tmp / "jupyterlab.log").read_text()[-3000:]) from None
                time.sleep(0.5)
        yield base
    finally:
        try:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(timeout=15)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        log.close()


@pytest.fixture(scope="session")
def browser():
    from playwright.sync_api import sync_playwright

    pw = sync_playwright().start()
    try:
        b = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=[
            "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
            "--disable-background-networking", "--disable-component-update", "--disable-sync",
            "--disable-dev-shm-usage"])
        try:
            yield b
        finally:
            b.close()
    finally:
        pw.stop()


def delete_sessions(base: str):
    """Shut down every kernel session the server knows (kernels persist otherwise)."""
    with urllib.request.urlopen(base + "/api/sessions", timeout=10) as r:
        sessions = json.loads(r.read())
    for s in sessions:
        req = urllib.request.Request(f"{base}/api/sessions/{s['id']}", method="DELETE")
        urllib.request.urlopen(req, timeout=10).read()


@pytest.fixture()
def page(browser, lab):
    delete_sessions(lab)
    ctx = browser.new_context(viewport={"width": 1400, "height": 1000})
    pg = ctx.new_page()
    try:
        yield pg
    finally:
        ctx.close()
        delete_sessions(lab)


# -- helpers the tests share ---------------------------------------------------------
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


#: Run ``code`` in the open notebook's kernel; what it prints comes back (``page.evaluate(KERNEL, code)``).
KERNEL = """
async (code) => {
  const kernel = window.jupyterapp.shell.currentWidget.sessionContext.session.kernel;
  const future = kernel.requestExecute({code, silent: false, store_history: false});
  let out = '';
  future.onIOPub = (msg) => { if (msg.header.msg_type === 'stream') out += msg.content.text; };
  await future.done;
  return out;
}
"""


def open_and_run(page, lab, name, timeout_s=150):
    """Open a notebook (``name`` in notebooks/, or a path from the root ending in .ipynb) and run it."""
    path = name if name.endswith(".ipynb") else f"notebooks/{name}.ipynb"
    page.goto(f"{lab}/lab/tree/{path}?reset", wait_until="domcontentloaded")
    page.wait_for_function("() => window.jupyterapp && window.jupyterapp.shell.currentWidget "
                           "&& window.jupyterapp.shell.currentWidget.sessionContext", timeout=60_000)
    page.wait_for_selector(".jp-Notebook .jp-Cell", timeout=60_000)
    page.evaluate(RUN_ALL)
    page.wait_for_function(
        # done when every cell ran, or as soon as one shows an error (run-all stops there)
        f"() => {{ const s = ({STATE})(); return s && s.cells > 0 && s.running === 0 && s.busy === 'idle'"
        " && (s.done === s.cells || s.errors.length > 0); }", timeout=timeout_s * 1000, polling=500)
    return page.evaluate(STATE)
