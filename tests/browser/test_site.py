"""The static site (``python -m nutrunner_helpers site DIR``) in Chromium.

The site is built once per session, into a temporary folder, and served from
localhost as a static host (GitHub Pages, say) would serve it.  Every request
to another host is refused and recorded: the pages may only ask for MathJax.
"""
from __future__ import annotations

import functools
import http.server
import subprocess
import sys
import threading
from pathlib import Path
from urllib.parse import urljoin, urlparse

import pytest

from nutrunner_helpers.tools.edition import notebook_paths
from nutrunner_helpers.tools.website import MATHJAX_HOST

NOTEBOOKS = [p.stem for p in notebook_paths()]
EXERCISES = {p.stem for p in notebook_paths() if "checks.exercise_" in p.read_text()}
INDEX = NOTEBOOKS[0]                 # 00_index: the series map, and the site's index.html
PAGES = ["index", *NOTEBOOKS]
WIDGET_TEXT = ("HBox(children", "Canvas(toolbar", "VBox(children")


@pytest.fixture(scope="session")
def site(tmp_path_factory):
    out = tmp_path_factory.mktemp("site") / "site"
    run = subprocess.run([sys.executable, "-m", "nutrunner_helpers", "site", str(out)],
                         capture_output=True, text=True, timeout=1200)
    assert run.returncode == 0, run.stderr[-3000:]
    return out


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
    assert set(page.outside) <= {MATHJAX_HOST}, f"{name}: asked other hosts: {sorted(set(page.outside))}"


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
