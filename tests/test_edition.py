"""The student and teacher editions (``python -m nutrunner_helpers release``).

The fast tests run in the default ``pytest``.  The one that executes every
student notebook under nbval is marked ``edition`` (it runs the whole series
once more): ``pytest -n 0 -m edition tests/test_edition.py``, a step of .ci/run.
"""
from __future__ import annotations

import ast
import inspect
import re
import subprocess
import sys

import nbformat
import pytest

from nutrunner_helpers import exercises as X
from nutrunner_helpers.__main__ import main
from nutrunner_helpers.tools.edition import (
    MANIFEST,
    NOTEBOOK_DIR,
    ReleaseError,
    notebook_paths,
    release,
    strip_solutions,
)

NOTEBOOKS = notebook_paths()


# -- the convention, on made-up notebooks ------------------------------------------
def _nb(*cells):
    nb = nbformat.v4.new_notebook()
    for kind, text, *tags in cells:
        new = nbformat.v4.new_markdown_cell if kind == "md" else nbformat.v4.new_code_cell
        cell = new(text)
        if tags:
            cell.metadata["tags"] = list(tags)
        nb.cells.append(cell)
    return nb


def test_details_block_is_cut_and_the_rest_of_the_cell_kept():
    nb = _nb(("md", "## Exercise\nFind x."),
             ("code", "my_x = None\nchecks.exercise_01_dc_gain(params, my_x)"),
             ("md", "<details><summary>Solution</summary>\n\n`my_x = 41.3`\n</details>\n\n"
                    "← [previous](00_a.ipynb) · [index](00_index.ipynb) →"))
    out, removed = strip_solutions(nb)
    assert removed == 1
    assert [c.source for c in out.cells[:2]] == [c.source for c in nb.cells[:2]]
    assert out.cells[2].source == "← [previous](00_a.ipynb) · [index](00_index.ipynb) →"
    assert "41.3" in nb.cells[2].source, "strip_solutions changed its input"


def test_nested_details_tagged_cells_and_emptied_cells_go():
    nb = _nb(("md", "Intro.\n<details>\n  <summary>Solution (two ways)</summary>\nA\n<details><summary>more"
                    "</summary>B</details>\nC\n</details>\nAfter."),
             ("code", "my_x = 41.3", "solution"),
             ("md", "<details><summary>solution</summary>only this</details>"),
             ("md", "<details><summary>Hint</summary>look at eq. 11</details>"))
    out, removed = strip_solutions(nb)
    assert removed == 3
    assert [c.source for c in out.cells] == ["Intro.\n\nAfter.",
                                             "<details><summary>Hint</summary>look at eq. 11</details>"]


@pytest.mark.parametrize("text, words", [
    ("<details><summary>Solution</summary>\nno end", ["no closing </details>"]),
    ("<details><summary><b>Solution</b></summary>x</details>", ["does not follow the convention"]),
    ("<details><summary>Worked solution</summary>x</details>", ["does not follow the convention"]),
])
def test_a_solution_in_another_spelling_is_refused(text, words):
    with pytest.raises(ReleaseError) as err:
        strip_solutions(_nb(("md", "x"), ("md", text)), "99_made_up.ipynb")
    msg = str(err.value)
    assert "99_made_up.ipynb: cell 1" in msg and all(w in msg for w in words) and "\n" not in msg


# -- the workbook's notebooks ------------------------------------------------------
def _solution_lines(nb) -> list[str]:
    """Every line of text inside the source's solutions, found line by line (not by edition's regex)."""
    lines = []
    for cell in nb.cells:
        if "solution" in (cell.metadata.get("tags") or []):
            lines += cell.source.splitlines()
            continue
        if cell.cell_type != "markdown":
            continue
        inside = False
        for line in cell.source.splitlines():
            if "<summary>Solution" in line:
                inside = True
                line = line.split("</summary>", 1)[-1]
            if inside:
                lines.append(line.split("</details>", 1)[0])
            if "</details>" in line:
                inside = False
    return [s.strip() for s in lines if len(s.strip()) >= 12 and s.strip() != "```python"]


@pytest.fixture(scope="module")
def editions(tmp_path_factory):
    base = tmp_path_factory.mktemp("editions")
    counts = {ed: release(base / ed, ed) for ed in ("student", "teacher")}
    return base, counts


def test_every_notebook_is_released(editions):
    base, counts = editions
    for ed in ("student", "teacher"):
        assert sorted(p.name for p in (base / ed).iterdir()) == sorted([MANIFEST, *(p.name for p in NOTEBOOKS)])
    assert all(v == 0 for v in counts["teacher"].values())


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_no_solution_is_left_for_students(editions, path):
    base, counts = editions
    source = nbformat.read(path, 4)
    student = nbformat.read(base / "student" / path.name, 4)
    text = "\n".join(c.source for c in student.cells)
    secret = _solution_lines(source)
    if "checks.exercise_" in "\n".join(c.source for c in source.cells):
        assert secret, f"{path.name} has an exercise but no solution in the convention"
        assert counts["student"][path.name] >= 1
    assert not re.search(r"<summary\b[^>]*>[^\n]*solution", text, re.I)
    assert not any("solution" in (c.metadata.get("tags") or []) for c in student.cells)
    left = [s for s in secret if s in text]
    assert not left, f"{path.name}: solution text left in the student edition: {left[:3]}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_student_keeps_everything_else_and_teacher_keeps_all(editions, path):
    base, _ = editions
    source = nbformat.read(path, 4)
    student = nbformat.read(base / "student" / path.name, 4)
    teacher = nbformat.read(base / "teacher" / path.name, 4)
    assert [c.source for c in teacher.cells] == [c.source for c in source.cells]
    kept = {c.id: c.source for c in student.cells}
    for cell in source.cells:
        if cell.cell_type == "code" or "<details>" not in cell.source:
            assert kept.get(cell.id) == cell.source, f"{path.name}: cell {cell.id} changed"
    assert student.metadata["nutrunner"]["edition"] == "student"
    for cell in student.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None


def _exercise_calls(nb):
    """(cell source, call) for every ``checks.exercise_*(...)`` call in the code cells."""
    for cell in nb.cells:
        if cell.cell_type != "code" or "checks.exercise_" not in cell.source:
            continue
        tree = ast.parse(cell.source)
        for node in ast.walk(tree):
            if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                    and node.func.attr.startswith("exercise_")):
                yield tree, node


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_student_exercises_are_unanswered(editions, path):
    """Every answer (a ``my_*`` name) the check is given is None in its cell: the student fills it in."""
    base, _ = editions
    student = nbformat.read(base / "student" / path.name, 4)
    for tree, call in _exercise_calls(student):
        assigned = {}
        for node in ast.walk(tree):
            if isinstance(node, ast.Assign):
                for target in node.targets:
                    names = target.elts if isinstance(target, ast.Tuple) else [target]
                    values = node.value.elts if isinstance(node.value, ast.Tuple) else [node.value] * len(names)
                    for t, v in zip(names, values):
                        if isinstance(t, ast.Name):
                            assigned[t.id] = v
        answers = [a.value if isinstance(a, ast.Starred) else a for a in call.args]
        mine = [assigned[a.id] for a in answers if isinstance(a, ast.Name) and a.id.startswith("my_")]
        assert mine, f"{path.name}: {call.func.attr} is given no answer my_... assigned in its cell"
        for v in mine:
            elts = v.elts if isinstance(v, ast.Tuple) else [v]
            assert all(isinstance(e, ast.Constant) and e.value is None for e in elts), ast.unparse(v)


@pytest.mark.parametrize("name", [n for n in X.__all__ if n.startswith("exercise_")])
def test_every_check_says_not_answered_yet_for_none(params, name):
    check = getattr(X, name)
    required = [p for p in inspect.signature(check).parameters.values() if p.default is p.empty]
    n_args = len(required) - 1
    unanswered = check(params, *([None] * n_args))
    assert not unanswered and not unanswered.answered
    assert repr(unanswered).startswith("NOT ANSWERED YET: "), repr(unanswered)
    answered = check(params, *([-1.0] * n_args))          # a wrong answer is an answer
    assert not answered and answered.answered and repr(answered).startswith("NOT YET: ")


def test_release_twice_gives_identical_files(tmp_path, editions):
    """A re-run replaces its own folder: a notebook of an earlier series goes, the rest is the same bytes."""
    base, _ = editions
    older = tmp_path / "older_series"
    older.mkdir()
    for p in NOTEBOOKS:
        (older / p.name).write_bytes(p.read_bytes())
    (older / "99_gone.ipynb").write_bytes(NOTEBOOKS[1].read_bytes())      # a notebook no longer in the series
    for ed in ("student", "teacher"):
        release(tmp_path / ed, ed, source=older)
        assert (tmp_path / ed / "99_gone.ipynb").exists()
        release(tmp_path / ed, ed)
        again = {p.name: p.read_bytes() for p in (base / ed).iterdir()}
        now = {p.name: p.read_bytes() for p in (tmp_path / ed).iterdir()}
        assert now == again


def test_command(tmp_path, capsys):
    assert main(["release", "--student", str(tmp_path / "s")]) == 0
    out = capsys.readouterr().out
    assert f"{len(NOTEBOOKS)} notebooks" in out and "solution(s) removed" in out
    assert main(["release", "--teacher", str(NOTEBOOK_DIR)]) == 2
    assert "source notebooks' own folder" in capsys.readouterr().err
    (tmp_path / "file").write_text("")
    assert main(["release", "--student", str(tmp_path / "file")]) == 2
    with pytest.raises(SystemExit):
        main(["release", str(tmp_path / "t")])                  # --student or --teacher is required


# -- every student notebook runs (marked: it executes the whole series) --------------
@pytest.mark.edition
def test_student_notebooks_execute_under_nbval(tmp_path):
    out = tmp_path / "student"
    rel = subprocess.run([sys.executable, "-m", "nutrunner_helpers", "release", "--student", str(out)],
                         capture_output=True, text=True, timeout=120)
    assert rel.returncode == 0, rel.stderr
    run = subprocess.run([sys.executable, "-m", "pytest", "--nbval-lax", "--nbval-current-env",
                          "-p", "no:cacheprovider", "-n", "auto", "--dist", "loadfile", "-q", str(out)],
                         capture_output=True, text=True, cwd=tmp_path, timeout=900)
    tail = run.stdout.strip().splitlines()[-1] if run.stdout.strip() else run.stderr[-500:]
    assert run.returncode == 0, run.stdout[-3000:]
    cells = sum(c.cell_type == "code" for p in notebook_paths(out) for c in nbformat.read(p, 4).cells)
    assert f"{cells} passed" in tail, f"expected every code cell of {len(NOTEBOOKS)} notebooks: {tail}"
