"""An otter-grader assignment from the workbook: ``python -m nutrunner_helpers release --otter DIR [--roster CSV]``.

Every exercise of the registry (:func:`~nutrunner_helpers.course.core.registry`)
becomes an otter question.  For each notebook that asks one, a *master
notebook* in otter's format is generated from the workbook's own notebook
(its worked solutions stripped by :func:`.edition.strip_solutions`):

* the exercise's answer cell becomes the question's solution cell: the
  student's ``my_x = None`` line stays, the worked solution (the code of the
  notebook's ``<details>`` block: its python code block, else its inline
  assignments) goes in a ``# BEGIN SOLUTION NO PROMPT`` block;
* a public test says whether each answer is one number, in the unit the
  exercise asks for (:func:`.grading.public_form`);
* one hidden test for each named wrong answer rejects it with its name
  (:func:`.grading.reject_mistake`), and one hidden test, which carries all the
  question's points, wants the right value for the student's own motor
  (:func:`.grading.right_value`).

``otter assign`` then builds, from each master, the student notebook and the
autograder (``DIR/otter/NN_name/student/`` and ``.../autograder/``).  With a
roster (a CSV with a column ``student``), each student gets a personal motor
(:mod:`.personal`) and a hand-out folder ``DIR/handout/<student>/``: the
student notebooks with a first cell that loads that motor, and the data
folder that holds it.  ``DIR/class.json`` records the class's motors for the
grader (:mod:`.grading`).
"""
from __future__ import annotations

import ast
import copy
import json
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import nbformat
import yaml

from ..course.core import registry
from .edition import NOTEBOOK_DIR, ReleaseError, strip_solutions

__all__ = ["NAMED_MISTAKES", "Question", "questions", "master_notebook", "otter_config", "build_assignment",
           "handout_notebook", "build_course", "CLASS_FILE"]

#: The named wrong answers of every exercise, as tests/test_exercise_registry.py gives them (the test keeps both
#: lists equal): each becomes a hidden test that rejects the answer with its name.
NAMED_MISTAKES = {
    "exercise_01_dc_gain": ("leaving out the friction C_v", "the inverse"),
    "exercise_02_no_load_current": ("the datasheet's I_0", "forgetting C_0"),
    "exercise_03_gains": ("report's gains", "P only"),
    "exercise_04_reduction_error": ("the deviation in rad/s", "a fraction"),
    "exercise_05_gear_set": ("undercut", "swap"),
    "exercise_06_time_constant": ("milliseconds", "the fastest eigenvalue"),
    "exercise_07_gains": ("P only", "report's gains"),
    "exercise_08_angle": ("degrees", "the motor angle"),
    "exercise_09_gains": ("no prefilter", "inverted"),
    "exercise_10_aim_torque": ("stress in MPa", "report's aim torque"),
    "exercise_11_nuts": ("the unchanged count", "the copper share off the count"),
    "exercise_13_cascade_gains": ("L/T_σ", "a torque gain"),
    "exercise_14_final_speed": ("the motor speed", "no delay"),
    "exercise_15_torque": ("nu = 1", "no head friction"),
    "exercise_16_capability": ("sigma instead of 6 sigma", "the population sigma"),
    "exercise_17_derated_current": ("the cold resistance", "R_th2 as printed"),
    "exercise_18_margins": ("degrees confused with radians", "the delay margin in rad", "the wrong crossover"),
    "exercise_19_phase_margin": ("T/2 forgotten", "the delay counted twice"),
}
#: The file of an assignment folder that lists the class's motors and data folder, for the grader.
CLASS_FILE = "class.json"
_OPEN = re.compile(r"<details>\s*<summary>\s*Solution.*?</details>", re.I | re.S)
_BLOCK = re.compile(r"```python\n(.*?)```", re.S)
_INLINE = re.compile(r"`([^`\n]+)`")


@dataclass(frozen=True)
class Question:
    """One exercise as an otter question.

    Attributes
    ----------
    name : str
        The otter question's name, ``qNN`` (NN the notebook's number).
    exercise : str
        The check's name in the registry.
    notebook : str
        The notebook's stem.
    cell : int
        The index of the answer cell in the notebook.
    call : tuple of str
        The check call's arguments as source text (the first is the context, ``params`` or ``bolt``).
    answers : tuple of str
        The answer variables (assigned ``None`` in the answer cell).
    units : str
        The unit the exercise asks for, from the answer cell's comments ("" where none is written).
    solution : str
        The worked solution's code, in the notebook's names.
    points : int
        The question's points: one per answer value.
    """

    name: str
    exercise: str
    notebook: str
    cell: int
    call: tuple
    answers: tuple
    units: str
    solution: str
    points: int


def _answer_cell(nb, exercise: str) -> int:
    hits = [k for k, c in enumerate(nb.cells) if c.cell_type == "code" and f"checks.{exercise}(" in c.source]
    if len(hits) != 1:
        raise ReleaseError(f"{exercise}: expected one answer cell calling checks.{exercise}(, found {len(hits)}")
    return hits[0]


def _call_and_answers(source: str, exercise: str) -> tuple[tuple, tuple]:
    tree = ast.parse(source)
    nones = set()
    for node in tree.body:
        if isinstance(node, ast.Assign) and len(node.targets) == 1:
            target, value = node.targets[0], node.value
            names = target.elts if isinstance(target, ast.Tuple) else [target]
            values = value.elts if isinstance(value, ast.Tuple) else [value]
            if isinstance(value, ast.Tuple) and not isinstance(target, ast.Tuple):   # my_stages = (None, ...)
                if all(isinstance(v, ast.Constant) and v.value is None for v in values):
                    nones.add(target.id)
                continue
            for t, v in zip(names, values):
                if isinstance(t, ast.Name) and isinstance(v, ast.Constant) and v.value is None:
                    nones.add(t.id)
    calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call) and ast.unparse(n.func) == f"checks.{exercise}"]
    call = tuple(ast.unparse(a) for a in calls[0].args)
    answers = tuple(a.lstrip("*") for a in call if a.lstrip("*") in nones)
    if not answers:
        raise ReleaseError(f"{exercise}: the answer cell assigns None to none of the check's arguments {call}")
    return call, answers


def _worked_solution(nb, cell: int, answers: tuple, exercise: str) -> str:
    """The code of the ``<details>`` solution after the answer cell: its python blocks, else its inline assignments."""
    for c in nb.cells[cell + 1:cell + 3]:
        if c.cell_type != "markdown":
            continue
        block = _OPEN.search(c.source)
        if not block:
            continue
        code = [b.strip() for b in _BLOCK.findall(block.group(0))]
        if not code:
            for span in _INLINE.findall(block.group(0)):
                try:
                    node = ast.parse(span)
                except SyntaxError:
                    continue
                if len(node.body) == 1 and isinstance(node.body[0], ast.Assign):
                    code.append(span.strip())
        text = "\n".join(code)
        assigned = {t.id for n in ast.walk(ast.parse(text)) if isinstance(n, ast.Assign)
                    for tt in n.targets for t in (tt.elts if isinstance(tt, ast.Tuple) else [tt])
                    if isinstance(t, ast.Name)}
        missing = [a for a in answers if a not in assigned]
        if missing:
            raise ReleaseError(f"{exercise}: the worked solution assigns no {', '.join(missing)}")
        return text
    raise ReleaseError(f"{exercise}: no <details><summary>Solution block follows the answer cell")


def _units(source: str) -> str:
    comments = [m.strip() for m in re.findall(r"#(.*)$", source, re.M)]
    text = "; ".join(c for c in comments if c and c != "-")
    return re.sub(r"^your value in\s*", "", text)


def questions(source: Path | str = NOTEBOOK_DIR) -> list[Question]:
    """Every exercise of the registry as a :class:`Question`, read from its notebook.

    Parameters
    ----------
    source : path
        The folder of the workbook's notebooks.
    """
    out = []
    for name, ex in registry().items():
        nb = nbformat.read(Path(source) / f"{ex.notebook}.ipynb", as_version=4)
        k = _answer_cell(nb, name)
        call, answers = _call_and_answers(nb.cells[k].source, name)
        n_values = len(ex.answers)
        out.append(Question(f"q{ex.notebook[:2]}", name, ex.notebook, k, call, answers, _units(nb.cells[k].source),
                            _worked_solution(nb, k, answers, name), n_values))
    return out


def _raw(text: str):
    return nbformat.v4.new_raw_cell(text)


def _test(body: str, hidden: bool):
    return nbformat.v4.new_code_cell(("# HIDDEN\n" if hidden else "") + body)


def master_notebook(nb, q: Question, config: dict):
    """The otter master notebook of a workbook notebook, with one question.

    Parameters
    ----------
    nb : NotebookNode
        The workbook's notebook (its solutions are stripped here).
    q : Question
        The notebook's exercise.
    config : dict
        The ``# ASSIGNMENT CONFIG`` (:func:`otter_config`).
    """
    nb, _ = strip_solutions(copy.deepcopy(nb), q.notebook)
    k = _answer_cell(nb, q.exercise)
    cell = nb.cells[k]
    lines = cell.source.splitlines()
    call_at = next(i for i, line in enumerate(lines) if f"checks.{q.exercise}(" in line)
    solution = ("# BEGIN SOLUTION NO PROMPT\n" + q.solution + "\n# END SOLUTION")
    answer = nbformat.v4.new_code_cell("\n".join(lines[:call_at] + [solution] + lines[call_at:]))
    spec = json.dumps({"exercise": q.exercise, "call": list(q.call), "answers": list(q.answers), "units": q.units},
                      ensure_ascii=False)
    tests = [_test(f"def test_{q.name}_form(env):\n    from nutrunner_helpers.tools.grading import public_form\n"
                   f"    public_form({spec!r}, env)", hidden=False)]
    for mistake in NAMED_MISTAKES[q.exercise]:
        tests.append(_test(f"def test_{q.name}_not_{_ident(mistake)}(env):\n"
                           "    from nutrunner_helpers.tools.grading import reject_mistake\n"
                           f"    reject_mistake({spec!r}, {mistake!r}, env)", hidden=True))
    tests.append(_test(f"def test_{q.name}_right_value(env):\n    from nutrunner_helpers.tools.grading import right_value\n"
                       f"    right_value({spec!r}, env)", hidden=True))
    points = [0] * (len(tests) - 1) + [q.points]
    head = yaml.safe_dump({"name": q.name, "points": points}, sort_keys=False)
    cells = [_raw("# BEGIN QUESTION\n" + head), _raw("# BEGIN SOLUTION"), answer, _raw("# END SOLUTION"),
             _raw("# BEGIN TESTS"), *tests, _raw("# END TESTS"),
             _raw("# END QUESTION")]
    nb.cells = ([_raw("# ASSIGNMENT CONFIG\n" + yaml.safe_dump(config, sort_keys=False))] + nb.cells[:k] + cells
                + nb.cells[k + 1:])
    return nb


def _ident(text: str) -> str:
    return re.sub(r"\W+", "_", text.encode("ascii", "replace").decode().replace("?", "x")).strip("_").lower()


def otter_config(notebook: str, cell_seconds: float) -> dict:
    """The ``# ASSIGNMENT CONFIG`` of one notebook's master: exception-based tests, the cell time limit plugin.

    Parameters
    ----------
    notebook : str
        The notebook's stem, the assignment's name.
    cell_seconds : float
        The time limit of one cell when grading [s].
    """
    return {"name": notebook, "init_cell": True, "check_all_cell": False, "export_cell": False,
            "run_tests": False, "tests": {"ok_format": False, "files": False},
            "generate": {"seed": None, "plugins": [{"nutrunner_helpers.tools.grading.CellTimeLimit":
                                                    {"seconds": cell_seconds}}]}}


def build_assignment(out: Path | str, source: Path | str = NOTEBOOK_DIR, notebooks: list | None = None,
                     cell_seconds: float = 300.0) -> dict:
    """Run ``otter assign`` on every exercise notebook's master; return ``{question: Question}``.

    Parameters
    ----------
    out : path
        A new or empty folder; it receives ``otter/NN_name/{master.ipynb, student/, autograder/}``.
    source : path
        The workbook's notebooks.
    notebooks : list of str, optional
        Only these notebooks (stems); default every notebook with an exercise.
    cell_seconds : float
        The time limit of one cell when grading [s] (:class:`.grading.CellTimeLimit`).
    """
    out = Path(out)
    built = {}
    for q in questions(source):
        if notebooks is not None and q.notebook not in notebooks:
            continue
        nb = nbformat.read(Path(source) / f"{q.notebook}.ipynb", as_version=4)
        folder = out / "otter" / q.notebook
        folder.mkdir(parents=True, exist_ok=False)
        master = folder / f"{q.notebook}.ipynb"
        nbformat.write(master_notebook(nb, q, otter_config(q.notebook, cell_seconds)), master)
        run = subprocess.run([sys.executable, "-m", "otter", "assign", str(master), str(folder / "dist")],
                             capture_output=True, text=True, cwd=folder)
        if run.returncode != 0:
            tail = " | ".join((run.stderr or run.stdout).strip().splitlines()[-3:])
            raise ReleaseError(f"otter assign {q.notebook}: {tail}")
        built[q.name] = q
    (out / "questions.json").write_text(json.dumps({k: q.__dict__ for k, q in built.items()}, indent=1,
                                                   ensure_ascii=False), encoding="utf-8")
    return built





_MOTOR_CELL = '''\
# Your personal motor ({student}): every notebook of this assignment loads it.  Do not change this cell:
# the grader computes your answers for the motor of the roster, whatever this cell says.
import os
os.environ["NUTRUNNER_MOTOR"] = {motor!r}
os.environ.setdefault("NUTRUNNER_DATA", os.path.abspath("data"))   # the class's data folder, beside the notebooks'''


def handout_notebook(student_nb, student: str, motor: str):
    """A copy of otter's student notebook with a first cell that loads ``motor`` for ``student``.

    Parameters
    ----------
    student_nb : NotebookNode
        The student notebook ``otter assign`` wrote (or its solution notebook).
    student : str
        The student's id, named in the cell.
    motor : str
        The student's motor, ``SERIES-WINDING``.
    """
    nb = copy.deepcopy(student_nb)
    nb.cells.insert(0, nbformat.v4.new_code_cell(_MOTOR_CELL.format(student=student, motor=motor)))
    return nb


def build_course(out: Path | str, roster: Path | str | None = None, source: Path | str = NOTEBOOK_DIR,
                 notebooks: list | None = None, cell_seconds: float = 300.0) -> dict:
    """The whole assignment: :func:`build_assignment`, the class's data and, with a roster, one hand-out per student.

    Parameters
    ----------
    out : path
        A folder that does not exist yet.
    roster : path, optional
        A CSV with a column ``student``; without one, no hand-outs (and every student would be graded for the
        course's default motor).
    source : path
        The workbook's notebooks.
    notebooks : list of str, optional
        Only these notebooks (stems); default every notebook with an exercise.
    cell_seconds : float
        The time limit of one cell when grading [s].

    Returns
    -------
    dict
        ``{"motors": {student: motor}, "data": "data", "questions": [...]}``, also written to ``class.json``.
    """
    from .personal import motor_for, read_roster, write_class_data

    out = Path(out)
    if out.exists():
        raise ReleaseError(f"{out}: exists; release --otter writes a new folder")
    students = read_roster(roster) if roster is not None else []
    out.mkdir(parents=True)
    built = build_assignment(out, source, notebooks, cell_seconds)
    write_class_data(out / "data")
    motors = {s: motor_for(s) for s in students}
    for s, motor in motors.items():
        folder = out / "handout" / s
        folder.mkdir(parents=True)
        shutil.copytree(out / "data", folder / "data")
        for q in built.values():
            path = out / "otter" / q.notebook / "dist" / "student" / f"{q.notebook}.ipynb"
            nbformat.write(handout_notebook(nbformat.read(path, as_version=4), s, motor), folder / path.name)
    info = {"motors": motors, "data": "data", "questions": sorted(built)}
    (out / CLASS_FILE).write_text(json.dumps(info, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
    return info
