"""Prose-only code cells: the student sees their rendered text, not the f-string that builds it.

A discussion built from computed values is a code cell whose template would otherwise
be shown above its own rendered text.  Such a cell is *prose-only* when (read from its
source, see :func:`is_prose_only`):

* its last top-level statement is an expression that displays Markdown or HTML:
  ``Markdown(...)``, ``HTML(...)``, or ``display(Markdown(...))`` / ``display(HTML(...))``;
* it asserts nothing, prints nothing and draws nothing (no ``assert``, no ``print``,
  no call on ``plt``/``fig``/``ax``), and calls no check of :mod:`~nutrunner_helpers.course.checks`
  other than those that only word a result (``checks.said``, ``checks.report_note``, ``checks.applies``).

A prose-only cell is *hidden*: its input is collapsed in JupyterLab (cell metadata
``"jupyter": {"source_hidden": true}``) and removed on the static site (the tag
``hide-input``).  Check cells stay visible: a hidden cell that is not prose-only is an
error of :func:`problems`.

Command line (marks every prose-only cell, or with ``--check`` lists the unmarked)::

    python -m nutrunner_helpers.tools.prose_cells notebooks/13_current_cascade.ipynb
    python -m nutrunner_helpers.tools.prose_cells --check notebooks/*.ipynb
"""
from __future__ import annotations

import argparse
import ast
import json
import sys
from pathlib import Path

__all__ = ["is_prose_only", "is_hidden", "hide", "problems", "mark_notebook", "HIDE_TAG", "DISPLAYS", "WORDING_CHECKS"]

#: The tag the static site removes the input of.
HIDE_TAG = "hide-input"
#: Calls whose value, as a cell's last expression, renders as text.
DISPLAYS = frozenset({"Markdown", "HTML"})
#: Functions of ``checks`` that only word a result; any other check makes a cell a check cell.
WORDING_CHECKS = frozenset({"said", "report_note", "applies"})
_DRAWING = frozenset({"plt", "fig", "ax", "axs", "axes"})


def _name(func) -> str:
    if isinstance(func, ast.Name):
        return func.id
    if isinstance(func, ast.Attribute):
        return func.attr
    return ""


def _displays_text(node) -> bool:
    if not (isinstance(node, ast.Expr) and isinstance(node.value, ast.Call)):
        return False
    call = node.value
    if _name(call.func) in DISPLAYS:
        return True
    return (_name(call.func) == "display" and bool(call.args) and isinstance(call.args[0], ast.Call)
            and _name(call.args[0].func) in DISPLAYS)


def is_prose_only(source: str) -> bool:
    """True when a code cell's ``source`` only builds and displays text (see the module docstring).

    Parameters
    ----------
    source : str
        The cell's source.
    """
    lines = [ln for ln in source.splitlines() if not ln.lstrip().startswith(("%", "!"))]
    try:
        tree = ast.parse("\n".join(lines))
    except SyntaxError:
        return False
    if not tree.body or not _displays_text(tree.body[-1]):
        return False
    for node in ast.walk(tree):
        if isinstance(node, ast.Assert):
            return False
        if isinstance(node, ast.Call):
            f = node.func
            if _name(f) == "print":
                return False
            if isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name):
                if f.value.id in _DRAWING:
                    return False
                if f.value.id == "checks" and f.attr not in WORDING_CHECKS:
                    return False
    return True


def is_hidden(cell: dict) -> bool:
    """True when the cell's input is collapsed in JupyterLab and tagged for the site.

    Parameters
    ----------
    cell : dict
        A notebook cell (nbformat JSON).
    """
    meta = cell.get("metadata", {})
    return bool(meta.get("jupyter", {}).get("source_hidden")) and HIDE_TAG in meta.get("tags", [])


def hide(cell: dict) -> bool:
    """Collapse the input of ``cell`` and tag it; return True when that changed it.

    Parameters
    ----------
    cell : dict
        A notebook cell (nbformat JSON), changed in place.
    """
    if is_hidden(cell):
        return False
    meta = cell.setdefault("metadata", {})
    meta.setdefault("jupyter", {})["source_hidden"] = True
    tags = meta.setdefault("tags", [])
    if HIDE_TAG not in tags:
        tags.append(HIDE_TAG)
    return True


def _source(cell: dict) -> str:
    src = cell.get("source", "")
    return "".join(src) if isinstance(src, list) else src


def problems(nb: dict) -> list[str]:
    """Cells that break the rule: a prose-only cell shown, or a hidden cell that is not prose-only.

    Parameters
    ----------
    nb : dict
        A notebook (nbformat JSON).
    """
    out = []
    for i, cell in enumerate(nb.get("cells", [])):
        if cell.get("cell_type") != "code":
            continue
        prose, hidden = is_prose_only(_source(cell)), is_hidden(cell)
        meta = cell.get("metadata", {})
        partly = bool(meta.get("jupyter", {}).get("source_hidden")) or HIDE_TAG in meta.get("tags", [])
        if prose and not hidden:
            out.append(f"cell {i}: prose-only, but its input is shown (run tools.prose_cells on the notebook)")
        elif partly and not prose:
            out.append(f"cell {i}: its input is hidden, but it is no prose-only cell (a check or a figure stays visible)")
    return out


def mark_notebook(path) -> int:
    """Hide every prose-only cell of the notebook at ``path`` (in place); return how many changed.

    Parameters
    ----------
    path : str or Path
        The notebook file.
    """
    path = Path(path)
    nb = json.loads(path.read_text(encoding="utf-8"))
    n = sum(hide(c) for c in nb["cells"] if c.get("cell_type") == "code" and is_prose_only(_source(c)))
    if n:
        path.write_text(json.dumps(nb, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
    return n


def main(argv=None) -> int:
    """``python -m nutrunner_helpers.tools.prose_cells [--check] NOTEBOOK...``: hide, or list, prose cells.

    Parameters
    ----------
    argv : list of str, optional
        The command line's arguments; default ``sys.argv[1:]``.
    """
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("notebooks", nargs="+")
    ap.add_argument("--check", action="store_true", help="list the cells that break the rule; exit 1 if any")
    args = ap.parse_args(argv)
    bad = 0
    for p in args.notebooks:
        if args.check:
            for msg in problems(json.loads(Path(p).read_text(encoding="utf-8"))):
                print(f"{p}: {msg}")
                bad += 1
        else:
            print(f"{p}: {mark_notebook(p)} cell(s) hidden")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
