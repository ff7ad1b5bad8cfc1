"""Student and teacher editions of the notebooks: ``python -m nutrunner_helpers release``.

The solution convention
-----------------------
A worked solution is marked in exactly one of two ways:

* in a **markdown** cell, a block that opens with ``<details><summary>Solution``
  (spaces and line breaks between the tags are allowed) and ends with its
  matching ``</details>``; the rest of the cell (the navigation line, say) is
  kept;
* a whole cell (code or markdown) with the cell tag ``solution``
  (``"metadata": {"tags": ["solution"]}``), for a solution that is code to run.

The student edition removes every such block and cell; a markdown cell that
is left empty is dropped.  It keeps everything else: the exercise's text, its
``my_x = None`` cell and the check function's call, which then returns
"NOT ANSWERED YET" (see :class:`nutrunner_helpers.exercises.Answer`).
The teacher edition keeps the solutions.  Both are written without outputs
and execution counts, sorted and indented as ``nbformat`` writes them, so that
the same notebooks give the same bytes.

A ``<summary>`` that names a solution in any other form (``<summary>Solution``
after other text, ``<summary><b>Solution</b>``, an unclosed block) is refused
with a :class:`ReleaseError` that names the notebook and the cell: a solution
must never reach students because it was spelled differently.
"""
from __future__ import annotations

import copy
import re
from pathlib import Path

__all__ = ["EDITIONS", "NOTEBOOK_DIR", "ReleaseError", "SOLUTION_TAG", "notebook_paths",
           "release", "strip_solutions"]

#: The workbook's own notebooks.
NOTEBOOK_DIR = Path(__file__).resolve().parent.parent / "notebooks"
EDITIONS = ("student", "teacher")
#: The cell tag of a cell that is a solution as a whole.
SOLUTION_TAG = "solution"
_NAME = re.compile(r"^\d\d_[A-Za-z0-9_]+\.ipynb$")
_OPEN = re.compile(r"<details>\s*<summary>\s*Solution\b", re.I)
_TAG = re.compile(r"</?details\b[^>]*>", re.I)
_SUMMARY_SOLUTION = re.compile(r"<summary\b[^>]*>[^\n]*?solution", re.I)


class ReleaseError(ValueError):
    """A notebook or a directory the release cannot use; the message is one line."""


def notebook_paths(source: Path | str = NOTEBOOK_DIR) -> list[Path]:
    """The series' notebooks ``NN_name.ipynb`` in ``source``, in order."""
    source = Path(source)
    if not source.is_dir():
        raise ReleaseError(f"{source}: not a directory of notebooks")
    paths = sorted(p for p in source.iterdir() if _NAME.match(p.name))
    if not paths:
        raise ReleaseError(f"{source}: no notebook named NN_name.ipynb")
    return paths


def _cut_solutions(text: str, where: str) -> tuple[str, int]:
    """``text`` without its ``<details><summary>Solution`` blocks, and how many were cut."""
    out, pos, cut = [], 0, 0
    while True:
        m = _OPEN.search(text, pos)
        if m is None:
            break
        depth, end = 0, None
        for tag in _TAG.finditer(text, m.start()):
            depth += -1 if tag.group().startswith("</") else 1
            if depth == 0:
                end = tag.end()
                break
        if end is None:
            raise ReleaseError(f"{where}: a <details><summary>Solution block has no closing </details>")
        out.append(text[pos:m.start()])
        pos, cut = end, cut + 1
    rest = text[pos:]
    out.append(rest)
    kept = "".join(out)
    if _SUMMARY_SOLUTION.search(kept):
        raise ReleaseError(f"{where}: a <summary> names a solution but does not follow the convention "
                           "'<details><summary>Solution ... </details>' (or tag the cell 'solution')")
    # the blank lines the block leaves between the text before and after it
    kept = re.sub(r"\n{3,}", "\n\n", kept).strip("\n") if cut else kept
    return kept, cut


def _is_solution_cell(cell) -> bool:
    return SOLUTION_TAG in (cell.get("metadata", {}).get("tags") or [])


def strip_solutions(nb, name: str = "notebook"):
    """A copy of ``nb`` (a ``nbformat`` notebook) without its worked solutions.

    Returns
    -------
    nb : NotebookNode
        The student edition's notebook.
    removed : int
        How many solutions (blocks and tagged cells) were removed.

    Raises
    ------
    ReleaseError
        If a solution does not follow the convention (see the module's docstring).
    """
    nb = copy.deepcopy(nb)
    cells, removed = [], 0
    for k, cell in enumerate(nb.cells):
        where = f"{name}: cell {k}"
        if _is_solution_cell(cell):
            removed += 1
            continue
        if cell.cell_type == "markdown":
            text, cut = _cut_solutions(cell.source, where)
            removed += cut
            if cut and not text.strip():
                continue
            cell.source = text
        cells.append(cell)
    nb.cells = cells
    return nb, removed


def _clean(nb, edition: str):
    """Outputs and execution counts cleared; the edition named in the metadata."""
    for cell in nb.cells:
        if cell.cell_type == "code":
            cell.outputs, cell.execution_count = [], None
        cell.get("metadata", {}).pop("execution", None)
    nb.metadata.pop("widgets", None)
    nb.metadata["nutrunner"] = {"edition": edition}
    return nb


def release(out_dir: Path | str, edition: str = "student", source: Path | str = NOTEBOOK_DIR) -> dict:
    """Write the ``edition`` of every notebook of ``source`` into ``out_dir``.

    ``out_dir`` is created if needed; notebooks ``NN_name.ipynb`` in it that
    are not in ``source`` are removed, so the directory holds exactly the
    series.  Other files in it are left alone.

    Returns
    -------
    dict
        ``{notebook name: number of solutions removed}`` (0 for the teacher edition).
    """
    import nbformat

    if edition not in EDITIONS:
        raise ReleaseError(f"edition {edition!r}: use one of {', '.join(EDITIONS)}")
    paths = notebook_paths(source)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ReleaseError(f"{out}: exists and is not a directory")
    if out.exists() and out.resolve() == Path(source).resolve():
        raise ReleaseError(f"{out}: is the source notebooks' own folder; write the edition elsewhere")
    written, counts = {}, {}
    for p in paths:
        try:
            nb = nbformat.read(p, as_version=4)
        except Exception as exc:  # noqa: BLE001 - one line for the user
            raise ReleaseError(f"{p.name}: not a readable notebook ({type(exc).__name__}: {exc})") from None
        removed = 0
        if edition == "student":
            nb, removed = strip_solutions(nb, p.name)
        written[p.name] = nbformat.writes(_clean(nb, edition)) + "\n"
        counts[p.name] = removed
    out.mkdir(parents=True, exist_ok=True)
    for stale in out.iterdir():
        if _NAME.match(stale.name) and stale.name not in written:
            stale.unlink()
    for fname, text in written.items():
        (out / fname).write_text(text, encoding="utf-8")
    return counts
