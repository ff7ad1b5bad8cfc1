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
