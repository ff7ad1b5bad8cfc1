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
  the page shows the static figure that :meth:`panel.LivePanel.show`
  emits beside it, at the sliders' default values.
* No widget state and no JavaScript from a CDN, except MathJax, which renders
  the LaTeX (without a network the formulas show as their TeX source).

The notebooks' committed text is not changed: the build only post-processes
the executed outputs.
"""
from __future__ import annotations

import os
import re
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from .edition import NOTEBOOK_DIR, ReleaseError, notebook_paths, prepare_output, write_output  # noqa: F401

__all__ = ["MATHJAX_HOST", "SiteError", "build_site", "execute_notebook", "static_outputs"]

WIDGET_MIME = "application/vnd.jupyter.widget-view+json"
#: The one host a page loads from (MathJax, for the formulas).
MATHJAX_HOST = "cdnjs.cloudflare.com"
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

    return AsyncKernelManager(kernel_name="python3", kernel_spec_manager=ThisPython())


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
    client = NotebookClient(nb, km=_kernel_manager(), timeout=timeout, allow_errors=False,
                            resources={"metadata": {"path": str(path.parent)}})
    try:
        client.execute(env=_kernel_env())
    except (CellExecutionError, CellTimeoutError, DeadKernelError) as exc:
        cell = next((k for k, c in enumerate(nb.cells) if c.cell_type == "code"
                     and any(o.get("output_type") == "error" for o in c.get("outputs", []))), "?")
        last = str(exc).strip().splitlines()[-1] if str(exc).strip() else type(exc).__name__
        raise SiteError(f"{path.name}: cell {cell}: {last}") from None
    return nb


def _page(path: Path) -> tuple[str, str]:
    """Execute ``path`` and render its HTML page; ``(page name, html)``."""
    from nbconvert import HTMLExporter

    nb = static_outputs(execute_notebook(path))
    exporter = HTMLExporter(template_name="lab")
    body, _ = exporter.from_notebook_node(nb, resources={"metadata": {"name": _title(nb, path)}})
    return path.stem + ".html", _offline(body, exporter)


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
        The pages written, ``index.html`` first.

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
    pages = _execute_all(paths, jobs, log)
    styles = _share_styles(pages)
    index = pages[paths[0].stem + ".html"]
    files = {**styles, **pages, "index.html": index,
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
