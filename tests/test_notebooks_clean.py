"""Notebooks are committed without outputs, and every one is in the series."""
import json
import re
from pathlib import Path

import pytest

NB_DIR = Path(__file__).resolve().parent.parent / "notebooks"
NOTEBOOKS = sorted(NB_DIR.glob("*.ipynb"))


def test_series_is_numbered_and_complete():
    names = [p.stem for p in NOTEBOOKS]
    assert names[0] == "00_index" and "12_reproduction_report" in names
    assert [int(n[:2]) for n in names] == list(range(len(names)))
    index = (NB_DIR / "00_index.ipynb").read_text()
    for n in names[1:]:
        assert f"{n}.ipynb" in index, f"00_index does not link {n}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_has_no_outputs(path):
    nb = json.loads(path.read_text())
    for i, cell in enumerate(nb["cells"]):
        if cell["cell_type"] == "code":
            assert cell.get("outputs") == [], f"{path.name} cell {i} has outputs: run nbstripout"
            assert cell.get("execution_count") is None, f"{path.name} cell {i} has an execution count"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_story(path):
    """Title, 'After this notebook you will be able to', prerequisites, a check cell, an exercise
    with a solution, and links to the previous notebook, the index and the next notebook."""
    nb = json.loads(path.read_text())
    md = "\n".join("".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "markdown")
    code = "\n".join("".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "code")
    assert md.lstrip().startswith("# "), "no title"
    assert "you will be able to" in md
    assert re.search(r"^(#+ *Prerequisites|\*\*Prerequisites:?\*\*)", md, re.M), "no Prerequisites (a heading or a bold line)"
    assert "assert" in code, "no check cell"
    k = NOTEBOOKS.index(path)
    last_md = next(c for c in reversed(nb["cells"]) if c["cell_type"] == "markdown")
    nav = "".join(last_md["source"])              # the navigation line ends the notebook
    if k > 0:
        assert f"({NOTEBOOKS[k - 1].name})" in nav and "(00_index.ipynb)" in nav, \
            "the last markdown cell does not link the previous notebook and the index"
    if k + 1 < len(NOTEBOOKS):
        assert f"({NOTEBOOKS[k + 1].name})" in nav, "the last markdown cell does not link the next notebook"
    if path.stem not in ("00_index", "12_reproduction_report"):
        assert "## Exercise" in md and "<details>" in md and "checks.exercise_" in code
        assert "## Check" in md and "## Discussion" in md


#: Cell metadata a committed notebook may carry: the hidden input of a prose-only cell
#: (``jupyter.source_hidden``) and tags (``hide-input`` for the site; nbval's own tags).
ALLOWED_CELL_METADATA = {"tags", "jupyter"}
ALLOWED_JUPYTER_METADATA = {"source_hidden"}
ALLOWED_TAGS = {"hide-input", "nbval-ignore-output", "nbval-skip", "raises-exception"}

#: Notebooks being edited elsewhere that have not had their prose cells hidden yet; the
#: one-line change is to drop a name here after running
#: ``python -m nutrunner_helpers.tools.prose_cells notebooks/NN_name.ipynb``.
PROSE_PENDING: set = set()


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_cell_metadata_is_allowed(path):
    nb = json.loads(path.read_text())
    for i, cell in enumerate(nb["cells"]):
        meta = cell.get("metadata", {})
        assert set(meta) <= ALLOWED_CELL_METADATA, f"{path.name} cell {i}: metadata {sorted(set(meta) - ALLOWED_CELL_METADATA)}"
        assert set(meta.get("jupyter", {})) <= ALLOWED_JUPYTER_METADATA, f"{path.name} cell {i}: {meta['jupyter']}"
        assert set(meta.get("tags", [])) <= ALLOWED_TAGS, f"{path.name} cell {i}: tags {meta['tags']}"


@pytest.mark.parametrize("path", [p for p in NOTEBOOKS if p.stem not in PROSE_PENDING], ids=lambda p: p.name)
def test_prose_only_cells_are_hidden_and_tagged(path):
    """A cell that only builds and displays text (tools.prose_cells.is_prose_only) shows its
    rendered form alone: input collapsed in JupyterLab and tagged hide-input for the site; and
    no check or figure cell is hidden."""
    from nutrunner_helpers.tools.prose_cells import problems

    assert problems(json.loads(path.read_text())) == []
