"""The static site (``python -m nutrunner_helpers site DIR``) in Chromium.

The site is built once per session, into a temporary folder, and served from
localhost as a static host (GitHub Pages, say) would serve it.  The network is
blocked: every request to another host is refused and recorded, and a page that
makes one fails.  The formulas must be typeset all the same (MathJax is served
from the site), and every slider panel must show its static figure and readout.
Screenshots of the panels go to tests/browser/artifacts/site_<page>_panel<k>.png.
"""
from __future__ import annotations

import functools
import http.server
import json
import re
import subprocess
import sys
import threading
from pathlib import Path
from urllib.parse import urljoin, urlparse

import pytest

from conftest import ARTIFACTS
from nutrunner_helpers.tools.edition import notebook_paths
from nutrunner_helpers.views.panel import STATIC_NOTE

NOTEBOOKS = [p.stem for p in notebook_paths()]
EXERCISES = {p.stem for p in notebook_paths() if "checks.exercise_" in p.read_text()}
INDEX = NOTEBOOKS[0]                 # 00_index: the series map, and the site's index.html
PAGES = ["index", *NOTEBOOKS]
WIDGET_TEXT = ("HBox(children", "Canvas(toolbar", "VBox(children")
#: TeX left as text: $...$, \(, \[ or a control word such as \frac (after MathJax, none should be left)
RAW_TEX = re.compile(r"\$[^$\n]{1,300}\$|\\\(|\\\[|\\[A-Za-z]{2,}")
_SHOWN = re.compile(r"^\s*panel\.show\(\)", re.M)


def _sources(name):
    cells = json.loads((notebook_paths()[NOTEBOOKS.index(name)]).read_text(encoding="utf-8"))["cells"]
    return {kind: ["".join(c["source"]) for c in cells if c["cell_type"] == kind] for kind in ("markdown", "code")}


#: Per page: whether its markdown has formulas, and how many slider panels it shows.
MATH = {name: any("$" in s for s in _sources(name)["markdown"]) for name in NOTEBOOKS}
PANELS = {name: sum(len(_SHOWN.findall(s)) for s in _sources(name)["code"]) for name in NOTEBOOKS}


@pytest.fixture(scope="session")
def site_build(tmp_path_factory):
    """``(folder, completed process)`` of one ``python -m nutrunner_helpers site`` run."""
    out = tmp_path_factory.mktemp("site") / "site"
    run = subprocess.run([sys.executable, "-m", "nutrunner_helpers", "site", str(out)],
                         capture_output=True, text=True, timeout=1200)
    assert run.returncode == 0, run.stderr[-3000:]
    return out, run


@pytest.fixture(scope="session")
def site(site_build):
    return site_build[0]


def test_the_build_is_quiet(site_build):
    """No warning from the kernels or the exporter: stderr is empty, stdout one line per page and the summary."""
    _, run = site_build
    print(run.stdout)
    assert not run.stderr.strip(), f"the build wrote to stderr:\n{run.stderr[-3000:]}"
    lines = run.stdout.strip().splitlines()
    assert sorted(lines[:-1]) == sorted(f"executed {n}.html" for n in NOTEBOOKS) and lines[-1].startswith("site: "), lines


@pytest.fixture(scope="session")
def site_url(site):
    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(Quiet, directory=str(site)))
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/"
    finally:
        server.shutdown()
        server.server_close()


@pytest.fixture()
def site_page(browser, site_url):
    """A page that refuses (and records) every request to another host."""
    ctx = browser.new_context(viewport={"width": 1200, "height": 900})
    page = ctx.new_page()
    page.outside, page.errors, page.failed = [], [], []

    def route(r):
        host = urlparse(r.request.url).hostname
        if host == "127.0.0.1":
            r.continue_()
        else:
            page.outside.append(host)
            r.abort()

    page.route("**/*", route)
    page.on("pageerror", lambda exc: page.errors.append(str(exc)))
    page.on("response", lambda r: r.status >= 400 and page.failed.append(f"{r.url}: HTTP {r.status}"))
    try:
        yield page
    finally:
        ctx.close()


def _open(page, url):
    response = page.goto(url, wait_until="load", timeout=60_000)
    assert response is not None and response.status == 200, f"{url}: HTTP {response and response.status}"
    return response


def test_the_site_has_one_page_per_notebook(site):
    assert sorted(p.stem for p in site.glob("*.html")) == sorted(PAGES)
    assert (site / "index.html").read_bytes() == (site / f"{INDEX}.html").read_bytes()
    assert list(site.glob("style-*.css")), "no shared style sheet"


@pytest.mark.parametrize("name", PAGES)
def test_page_loads_without_errors(site_page, site_url, name):
    page = site_page
    _open(page, f"{site_url}{name}.html")
    assert page.title().strip(), f"{name}: no title"
    assert page.locator(".jp-Cell").count() > 0, f"{name}: no cells"
    errors = page.locator("[data-mime-type='application/vnd.jupyter.error']").count()
    stderr = page.locator("[data-mime-type='application/vnd.jupyter.stderr']").count()
    assert errors == 0 and stderr == 0, f"{name}: {errors} error and {stderr} stderr outputs"
    text = page.locator("body").inner_text()
    assert not [w for w in WIDGET_TEXT if w in text], f"{name}: a widget shows as its text"
    assert "Traceback" not in text, f"{name}: a traceback is shown"
    if name in EXERCISES:        # the committed notebooks, as students get them, leave the answers None
        assert "NOT ANSWERED YET" in text, f"{name}: the exercise's check does not say 'not answered yet'"
    assert not page.errors, f"{name}: JavaScript errors {page.errors}"
    assert not page.failed, f"{name}: {page.failed}"
    rules = page.evaluate("() => Array.from(document.styleSheets).filter(s => s.href)"
                          ".map(s => s.cssRules.length)")
    assert rules and all(rules) and sum(rules) > 100, f"{name}: the shared style sheets did not load: {rules}"
    assert not page.outside, f"{name}: asked other hosts: {sorted(set(page.outside))}"


TYPESET = """() => new Promise((done, fail) => {
  if (!window.MathJax || !MathJax.Hub) { fail(new Error('MathJax did not load')); return; }
  MathJax.Hub.Queue(() => done(true));
})"""

MARKDOWN_TEXT = """() => Array.from(document.querySelectorAll('.jp-RenderedMarkdown, .jp-RenderedHTMLCommon'))
  .filter(e => !e.closest('.jp-RenderedMarkdown .jp-RenderedMarkdown'))
  .map(e => { const c = e.cloneNode(true);
              c.querySelectorAll('script, code, pre, .MJX_Assistive_MathML').forEach(x => x.remove());
              return c.textContent; }).join('\\n')"""


@pytest.mark.parametrize("name", PAGES)
def test_formulas_are_typeset_offline(site_page, site_url, name):
    page = site_page
    _open(page, f"{site_url}{name}.html")
    page.evaluate(TYPESET)                      # after MathJax's queue: every formula typeset, or failed
    page.wait_for_load_state("networkidle")     # and its fonts fetched
    nb = NOTEBOOKS[0] if name == "index" else name
    typeset = page.locator(".MathJax, .MathJax_Display").count()
    if MATH[nb]:
        assert typeset > 0, f"{name}: no formula typeset (no MathJax output element)"
    errors = page.locator(".MathJax_Error, .merror").count()
    assert errors == 0, f"{name}: {errors} formulas MathJax could not typeset"
    raw = sorted(set(RAW_TEX.findall(page.evaluate(MARKDOWN_TEXT))))
    assert not raw, f"{name}: TeX shown as text: {raw[:5]}"
    assert not page.outside, f"{name}: asked other hosts: {sorted(set(page.outside))}"
    assert not page.failed, f"{name}: {page.failed}"
    assert not page.errors, f"{name}: JavaScript errors {page.errors}"


PANEL_STATE = """() => Array.from(document.querySelectorAll('.nutrunner-static')).map(p => {
  const img = p.querySelector('img'), box = p.getBoundingClientRect();
  const text = (sel) => { const e = p.querySelector(sel); return e ? e.innerText : ''; };
  return {shown: box.width > 0 && box.height > 0, width: img ? img.naturalWidth : 0,
          shownWidth: img ? img.getBoundingClientRect().width : 0,
          readout: text('.nutrunner-static-readout'), note: text('.nutrunner-static-note')};
})"""


@pytest.mark.parametrize("name", [n for n in NOTEBOOKS if PANELS[n]])
def test_every_panel_shows_its_figure_and_readout(site_page, site_url, name):
    page = site_page
    _open(page, f"{site_url}{name}.html")
    page.evaluate(TYPESET)
    panels = page.evaluate(PANEL_STATE)
    ARTIFACTS.mkdir(exist_ok=True)
    for k in range(len(panels)):
        page.locator(".nutrunner-static").nth(k).screenshot(path=str(ARTIFACTS / f"site_{name}_panel{k}.png"))
    assert len(panels) == PANELS[name], f"{name}: {len(panels)} static panels on the page, the notebook shows {PANELS[name]}"
    for k, p in enumerate(panels):
        assert p["shown"], f"{name}: panel {k} is hidden"
        assert p["width"] > 100 and p["shownWidth"] > 100, f"{name}: panel {k} shows no figure ({p})"
        assert "status:" in p["readout"] and len(p["readout"].splitlines()) >= 3, \
            f"{name}: panel {k} shows no readout: {p['readout']!r}"
        assert p["note"] == STATIC_NOTE, f"{name}: panel {k} does not say that the sliders need a kernel: {p['note']!r}"
    assert not page.outside, f"{name}: asked other hosts: {sorted(set(page.outside))}"


@pytest.mark.parametrize("name", NOTEBOOKS[1:])          # the index is a map of the series, no figure
def test_page_shows_a_figure(site_page, site_url, name):
    page = site_page
    _open(page, f"{site_url}{name}.html")
    sizes = page.evaluate("""() => Array.from(document.querySelectorAll('.jp-OutputArea-output img'))
        .map(img => [img.naturalWidth, img.getBoundingClientRect().width])""")
    shown = [s for s in sizes if s[0] > 100 and s[1] > 100]
    assert shown, f"{name}: no figure shown (images: {sizes})"


def test_every_link_from_the_index_resolves(site_page, site_url, site):
    page = site_page
    _open(page, site_url)
    hrefs = page.evaluate("() => Array.from(document.querySelectorAll('a[href]')).map(a => a.href)")
    local = sorted({h.split("#")[0] for h in hrefs if urlparse(h).hostname == "127.0.0.1"} - {site_url})
    linked = {Path(urlparse(h).path).stem for h in local}
    assert set(NOTEBOOKS[1:]) <= linked, f"the index does not link {sorted(set(NOTEBOOKS[1:]) - linked)}"
    for href in local:
        response = page.request.get(href)
        assert response.status == 200, f"{href}: HTTP {response.status}"
    # and each page's navigation leads back to a page of the site
    for name in NOTEBOOKS[1:]:
        _open(page, f"{site_url}{name}.html")
        nav = page.evaluate("() => Array.from(document.querySelectorAll('a[href]')).map(a => a.getAttribute('href'))")
        for href in {h for h in nav if not urlparse(h).scheme and not h.startswith("#")}:
            target = urljoin(f"{site_url}{name}.html", href).split("#")[0]
            assert page.request.get(target).status == 200, f"{name}: link {href} does not resolve"
