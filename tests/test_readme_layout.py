"""The README's layout table names every module of the package and every notebook.

A module or notebook added without a row (or a row left for one that is gone) fails here, so the
table stays the map of the tree it claims to be.
"""
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "nutrunner_helpers"


def _layout_table() -> str:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    start = text.index("## Layout")
    end = text.index("\n## ", start + 1)
    return text[start:end]


def test_every_module_has_a_row():
    table = _layout_table()
    named = set(re.findall(r"`(?:[\w/]+/)?(\w+)\.py`", table)) | set(re.findall(r"`(\w+)\*\.py`", table))
    missing = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if path.name == "__init__.py" or path.parent == PACKAGE:
            continue                        # the subpackages' docstrings; the entry points
        if path.stem not in named and not any(path.stem.startswith(p) for p in named if p.endswith("exercises")):
            missing.append(str(path.relative_to(ROOT)))
    assert not missing, f"README's layout table names no row for: {missing}"


def test_every_subpackage_and_notebook_has_a_row():
    table = _layout_table()
    for sub in sorted(p.name for p in PACKAGE.iterdir() if (p / "__init__.py").exists()):
        assert f"nutrunner_helpers/{sub}/" in table or f"`{sub}/" in table, sub
    for nb in sorted((ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb")):
        assert f"`{nb.stem}`" in table, nb.name


def test_a_row_names_no_module_that_is_gone():
    table = _layout_table()
    stems = {p.stem for p in PACKAGE.rglob("*.py")} | {p.stem for p in (ROOT / "tests").glob("*.py")}
    gone = [m for m in re.findall(r"`(?:[\w/]+/)?(\w+)\.py`", table) if m not in stems]
    assert not gone, f"README's layout table names modules that do not exist: {gone}"
