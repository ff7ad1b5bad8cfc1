"""The executed workbook as a static site: ``python -m nutrunner_helpers site DIR``.

Every notebook ``NN_name.ipynb`` is executed from a fresh kernel (nbclient, in
the notebooks' folder, as a student runs it) and written as ``NN_name.html``
with its figures embedded as PNG; ``index.html`` is the index notebook's page
(the series map).  Links between notebooks point at the pages; JupyterLab's
style sheets, the same on every page, are shared files ``style-<hash>.css``.

What a page holds
-----------------
* Inline figures, as executed.
* ipympl figures (``%matplotlib widget``): the canvas widget also carries a PNG
  of the figure as drawn at the end of its cell; the page shows that PNG.
* Slider panels: the live panel is a widget, which a static page cannot run;
  the page shows the static figure and readout that :meth:`panel.LivePanel.show`
  emits beside it, at the sliders' default values, and says that the sliders
  need a running kernel.
* Nothing from another host: no widget state, no require.js, no mermaid loader,
  and MathJax (2.7, the version nbconvert's template configures) served from the
  site's own ``mathjax/`` folder, copied from the ``jupyter-server-mathjax``
  package (pinned in environment.txt).  A page typesets its formulas offline.

The build is quiet: each kernel talks to the build over local IPC sockets (so
ipykernel has no reason to warn of unencrypted TCP) and is shut down as soon as its
notebook has run (not left to notice that its parent exited).

The notebooks' committed text is not changed: the build only post-processes
the executed outputs.
"""
from __future__ import annotations

import os
import re
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from .edition import NOTEBOOK_DIR, ReleaseError, notebook_paths, prepare_output, write_output  # noqa: F401

__all__ = ["MATHJAX_DIR", "SiteError", "build_site", "execute_notebook", "mathjax_files", "render_page",
           "static_outputs"]

WIDGET_MIME = "application/vnd.jupyter.widget-view+json"
#: The site's folder of MathJax's files; a page loads ``MATHJAX_DIR/MathJax.js`` from it.
MATHJAX_DIR = "mathjax"
#: The combined configuration that jupyter-server-mathjax ships (TeX and MathML in, HTML-CSS out) and Safe mode.
_MATHJAX_CONFIG = "TeX-AMS-MML_HTMLorMML-full,Safe"
#: The page template: nbconvert's ``lab`` one, with everything that would load from another host
#: replaced; MathJax's HTML-CSS output uses the STIX-Web fonts, the web fonts the package ships.
#: The hidden MathML that MathJax adds for screen readers (AssistiveMML) keeps the page's font: its
#: ``mathvariant`` rules would ask for TeX fonts (MathJax_Script for \\mathcal) that are not shipped.
_TEMPLATE = """{%- extends 'lab/index.html.j2' -%}
{%- block html_head_js_requirejs -%}{%- endblock html_head_js_requirejs -%}
{%- block html_head_js_mermaidjs -%}{%- endblock html_head_js_mermaidjs -%}
{%- block html_head_js_mathjax -%}
<style>.MJX_Assistive_MathML [mathvariant] {font-family: inherit !important;}</style>
<script type="text/x-mathjax-config">
MathJax.Hub.Config({"HTML-CSS": {availableFonts: [], preferredFont: null, webFont: "STIX-Web", imageFont: null}});
</script>
{{ super() }}
{%- endblock html_head_js_mathjax -%}
"""
_LINK = re.compile(r'href="(?![a-z][a-z0-9+.-]*:|//|#)([^"#?]+)\.ipynb(#[^"]*)?"', re.I)
_STYLE = re.compile(r'<style type="text/css">(.*?)</style>', re.S)
_SHARED_CSS = 10_000      # characters: a style block this large goes into a shared file
_TIMEOUT_S = 600          # per cell; a cell that hangs fails the build instead


class SiteError(RuntimeError):
    """A notebook that could not be executed or written; the message is one line."""


def static_outputs(nb):
    """Turn the executed ``nb``'s widget outputs into what a static page can show (in place).

    An output that is only a widget view (a slider panel) is dropped: the static
    figure emitted after it stays.  An ipympl canvas keeps only its PNG.  The
    notebook's widget state is removed, so the page loads no widget manager.

    Parameters
    ----------
    nb : nbformat.NotebookNode
        An executed notebook; changed in place.

    Returns
    -------
    nbformat.NotebookNode
        ``nb`` itself.
    """
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        kept = []
        for out in cell.get("outputs", []):
            data = out.get("data", {})
            if WIDGET_MIME in data:
                if "image/png" not in data:
                    continue
                out["data"] = {k: v for k, v in data.items() if k in ("image/png", "text/plain")}
            kept.append(out)
        cell.outputs = kept
    nb.metadata.pop("widgets", None)
    return nb


def _kernel_env() -> dict:
    env = dict(os.environ)
    env.pop("MPLBACKEND", None)          # the notebooks choose their own backend
    return env


def _kernel_manager():
    """A kernel of this Python (as nbval's ``--nbval-current-env``), whatever kernels are installed."""
    import sys

    from jupyter_client.kernelspec import KernelSpec, KernelSpecManager
    from jupyter_client.manager import AsyncKernelManager

    class ThisPython(KernelSpecManager):
        def get_kernel_spec(self, kernel_name):
            return KernelSpec(argv=[sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
                              display_name="Python (this environment)", language="python")

    # IPC: the kernel's sockets are files beside its connection file, in the user's runtime folder (as
    # jupyter_client's MultiKernelManager names them), so that no TCP port is open and none goes in the clear
    import uuid

    from jupyter_core.paths import jupyter_runtime_dir

    runtime = Path(jupyter_runtime_dir())
    runtime.mkdir(mode=0o700, parents=True, exist_ok=True)
    return AsyncKernelManager(kernel_name="python3", kernel_spec_manager=ThisPython(), transport="ipc",
                              connection_file=str(runtime / f"kernel-{uuid.uuid4()}.json"))


def _shut_down(km, now: bool) -> None:
    """Shut the kernel of ``km`` down and remove its connection and socket files."""
    from jupyter_core.utils import run_sync

    if km.has_kernel:
        run_sync(km.shutdown_kernel)(now=now)    # also removes the connection and IPC files
    else:
        km.cleanup_resources()


def execute_notebook(path: Path | str, timeout: int = _TIMEOUT_S):
    """Execute one notebook in a fresh kernel, in its own folder; the executed notebook.

    Parameters
    ----------
    path : path
        The notebook file.
    timeout : int, optional
        Longest time one cell may run [s] (default 600).

    Returns
    -------
    nbformat.NotebookNode
        The executed notebook.

    Raises
    ------
    SiteError
        Naming the notebook, the cell and the error, if a cell raises.
    """
    import nbformat
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError, CellTimeoutError, DeadKernelError

    path = Path(path)
    nb = nbformat.read(path, as_version=4)
    km = _kernel_manager()
    client = NotebookClient(nb, km=km, timeout=timeout, allow_errors=False,
                            resources={"metadata": {"path": str(path.parent)}})
    try:
        client.execute(env=_kernel_env())
    except (CellExecutionError, CellTimeoutError, DeadKernelError) as exc:
        cell = next((k for k, c in enumerate(nb.cells) if c.cell_type == "code"
                     and any(o.get("output_type") == "error" for o in c.get("outputs", []))), "?")
        last = str(exc).strip().splitlines()[-1] if str(exc).strip() else type(exc).__name__
        raise SiteError(f"{path.name}: cell {cell}: {last}") from None
    finally:
        # nbclient ends only a kernel it started itself: this one is ours to end, now, not when the
        # build's process exits (each kernel would sit idle till then, and warn that its parent left).
        # At once, not by a shutdown request: its outputs are all in, and ipykernel 7 answers that
        # request by flushing stdout through a socket its shutdown may have closed already, which
        # printed 'ZMQError: Socket operation on non-socket' to the build's stderr (1 CI run in 4)
        _shut_down(km, now=True)
    return nb


def _page(path: Path) -> tuple[str, str]:
    """Execute ``path`` and render its HTML page; ``(page name, html)``."""
    nb = static_outputs(execute_notebook(path))
    return path.stem + ".html", render_page(nb, _title(nb, path))


def render_page(nb, title: str) -> str:
    """The HTML page of the executed (and :func:`static_outputs`) notebook ``nb``.

    Parameters
    ----------
    nb : NotebookNode
    title : str
        The page's title.

    Returns
    -------
    str
        nbconvert's ``lab`` page, with links between notebooks pointing at the
        pages and MathJax from :data:`MATHJAX_DIR`: nothing loads from another host.
    """
    from jinja2 import DictLoader
    from nbconvert import HTMLExporter

    exporter = HTMLExporter(template_name="lab", extra_loaders=[DictLoader({"nutrunner_site.html.j2": _TEMPLATE})],
                            template_file="nutrunner_site.html.j2",
                            mathjax_url=f"{MATHJAX_DIR}/MathJax.js?config={_MATHJAX_CONFIG}")
    body, _ = exporter.from_notebook_node(nb, resources={"metadata": {"name": title}})
    return _offline(body, exporter)


def mathjax_files() -> dict:
    """``{"mathjax/<path>": bytes}``: every file of the MathJax that jupyter-server-mathjax ships.

    Raises
    ------
    SiteError
        If the package is not installed (one line saying how to install it).
    """
    import importlib.util

    spec = importlib.util.find_spec("jupyter_server_mathjax")      # found, not imported (that loads jupyter_server)
    if spec is None or not spec.submodule_search_locations:
        raise SiteError("MathJax for the site comes from the package jupyter-server-mathjax, which is not installed:"
                        " pip install -r environment.txt")
    root = Path(next(iter(spec.submodule_search_locations))) / "static"
    files = {f"{MATHJAX_DIR}/{p.relative_to(root).as_posix()}": p.read_bytes()
             for p in sorted(root.rglob("*")) if p.is_file()}
    if f"{MATHJAX_DIR}/MathJax.js" not in files:
        raise SiteError(f"{root}: no MathJax.js among jupyter-server-mathjax's files; reinstall it")
    return files


def _title(nb, path: Path) -> str:
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            for line in cell.source.splitlines():
                if line.startswith("# "):
                    return line[2:].strip()
    return path.stem


def _offline(body: str, exporter) -> str:
    """Local links to the pages; require.js left out (no output of the workbook needs it)."""
    body = body.replace(f'<script src="{exporter.require_js_url}"></script>', "")
    return _LINK.sub(lambda m: f'href="{m.group(1)}.html{m.group(2) or ""}"', body)


def _share_styles(pages: dict) -> dict:
    """Move the large style sheets every page inlines (JupyterLab's) into shared files, in place.

    Each ``<style>`` block of at least ``_SHARED_CSS`` characters becomes a
    ``<link>`` to ``style-<hash>.css`` at the same place (the cascade keeps its
    order).  Returns ``{file name: css}``.
    """
    import hashlib

    shared = {}

    def link(m):
        css = m.group(1)
        if len(css) < _SHARED_CSS:
            return m.group(0)
        name = f"style-{hashlib.sha256(css.encode()).hexdigest()[:12]}.css"
        shared[name] = css
        return f'<link rel="stylesheet" href="{name}">'

    for name, html in pages.items():
        pages[name] = _STYLE.sub(link, html)
    return shared


def build_site(out_dir: Path | str, source: Path | str = NOTEBOOK_DIR, jobs: int | None = None,
               log=print) -> list[Path]:
    """Execute every notebook of ``source`` and write the site as the folder ``out_dir``.

    Parameters
    ----------
    out_dir : path
        A new folder, an empty one or an earlier site's (see
        :func:`.edition.prepare_output`), checked before any notebook runs;
        afterwards it holds exactly this site's files and the manifest.
    source : path
        The folder of ``NN_name.ipynb`` notebooks (default: the workbook's).
    jobs : int, optional
        Notebooks executed at once (default: the number of cores, at most 4).
    log : callable
        Called with one line per page executed.

    Returns
    -------
    list of Path
        The pages written, ``index.html`` first (not MathJax's files nor the style sheets).

    Raises
    ------
    ReleaseError
        For a ``source`` or ``out_dir`` that cannot be used (bad input), or an
        OS error while writing; the folder is then as it was.
    SiteError
        If a notebook fails to execute; then no page is written.
    """
    paths = notebook_paths(source)
    out = prepare_output(out_dir, "site", source)
    mathjax = mathjax_files()                    # before any notebook runs: a missing package fails at once
    pages = _execute_all(paths, jobs, log)
    styles = _share_styles(pages)
    index = pages[paths[0].stem + ".html"]
    files = {**styles, **pages, "index.html": index, **mathjax,
             ".nojekyll": ""}                    # GitHub Pages: serve the files as they are
    write_output(out, files)
    return [Path(out_dir) / "index.html", *(Path(out_dir) / name for name in pages)]


def _execute_all(paths: list[Path], jobs: int | None, log) -> dict:
    """``{page name: html}`` of every notebook of ``paths``, ``jobs`` at once."""
    jobs = max(1, min(jobs or os.cpu_count() or 1, 4, len(paths)))
    pages = {}
    if jobs == 1:
        results = map(_page, paths)
    else:
        pool = ProcessPoolExecutor(jobs)
        results = pool.map(_page, paths)
    try:
        for name, html in results:
            pages[name] = html
            log(f"executed {name}")
    finally:
        if jobs > 1:
            pool.shutdown(cancel_futures=True)
    return pages
