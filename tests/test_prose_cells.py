"""The rule that tells a prose-only code cell from a check or figure cell, and the hiding."""
import pytest

from nutrunner_helpers.tools.prose_cells import hide, is_hidden, is_prose_only, problems

PROSE = [
    'x = 2\nMarkdown(f"the value is {x:.2f} V")',
    'said = {k: checks.said(v) for k, v in st.items()}\nMarkdown(f"{checks.report_note(params)}{said}")',
    'display(HTML("<b>table</b>"))',
    'rows = [1, 2]\nHTML(report_table_html(rows))',
]
NOT_PROSE = [
    'Markdown("a")\nx = 1',                              # the text is not the last expression
    'assert x > 0\nMarkdown("ok")',                      # a check
    'print(x)\nMarkdown("a")',                           # prints
    'fig, ax = plt.subplots()\nMarkdown("a")',           # draws
    'checks.assert_close("x", 1, 1, rel=0)\nMarkdown("a")',
    'panel.show()',
    'x = (',                                             # not Python
    '',
]


@pytest.mark.parametrize("src", PROSE)
def test_prose_only(src):
    assert is_prose_only(src)


@pytest.mark.parametrize("src", NOT_PROSE)
def test_not_prose_only(src):
    assert not is_prose_only(src)


def test_hide_marks_both_and_problems_see_either_side():
    prose = {"cell_type": "code", "metadata": {}, "source": PROSE[0]}
    check = {"cell_type": "code", "metadata": {}, "source": NOT_PROSE[1]}
    nb = {"cells": [prose, check]}
    assert problems(nb) == ["cell 0: prose-only, but its input is shown (run tools.prose_cells on the notebook)"]
    assert hide(prose) and not hide(prose)
    assert is_hidden(prose) and prose["metadata"] == {"jupyter": {"source_hidden": True}, "tags": ["hide-input"]}
    assert problems(nb) == []
    hide(check)
    assert problems(nb) and "cell 1" in problems(nb)[0]
    prose["metadata"]["tags"] = []                      # collapsed in the lab, but not removed on the site
    assert any("cell 0" in p for p in problems(nb))


def test_no_figure_text_below_8_pt():
    """Legends and notes at 8 pt at least (a 7 pt legend is hard to read at 1400x1000): no
    ``fontsize`` below 8 in a notebook's code or in the package's views."""
    import json
    import re
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    small = re.compile(r"(?:fontsize|labelsize)\s*=\s*([0-7](?:\.\d+)?)\b")
    found = []
    for path in sorted((root / "notebooks").glob("[0-9][0-9]_*.ipynb")):
        for k, cell in enumerate(json.loads(path.read_text(encoding="utf-8"))["cells"]):
            if cell["cell_type"] == "code":
                found += [f"{path.name} cell {k}: {m.group(0)}" for m in small.finditer("".join(cell["source"]))]
    for path in sorted((root / "nutrunner_helpers").rglob("*.py")):
        found += [f"{path.relative_to(root)}: {m.group(0)}" for m in small.finditer(path.read_text(encoding="utf-8"))]
    assert not found, "; ".join(found)
