"""The otter assignment, the personal motors and the grader (issue 26).

Unmarked (fast): the winding law against the 4490 H's printed windings, the seed's
stability, the questions read from the notebooks, the named wrong answers kept equal
to tests/test_exercise_registry.py's.

``-m grading``: every motor of the class pool passes every worked solution and names
every wrong answer; then ``release --otter`` for notebooks 01 and 02 with three students
of different motors, and ``grade`` on two generated submission folders: the solution
edition, the untouched student edition, each named wrong answer, a copied neighbour's
number, a tampered notebook, one that loops forever and one that raises.
"""
import csv
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest
import yaml

from nutrunner_helpers.loading.parameters import TREE_DATA_DIR, load_bolt, load_parameters
from nutrunner_helpers.loading.windings import SCALING, rewound_sheet
from nutrunner_helpers.tools import assignment as A, personal as P

REPO = Path(__file__).resolve().parents[1]
SHEET = yaml.safe_load((TREE_DATA_DIR / "motors" / "4490H.yaml").read_text(encoding="utf-8"))
#: The law's measured worst relative error on the 4490 H's printed 036 B and 048 B (from 024 B), per row, and the
#: bound the test holds it to.  R deviates most (2.5 %): a sheet's terminal resistance includes the leads and the
#: wire gauges are rounded to a standard size.  I_0 (7.6 % on 048 B) follows the friction at the no-load speed, which
#: the printed windings do not keep equal (9700 to 10800 min⁻¹).
BOUNDS = {"torque_constant": 0.01, "back_emf_constant": 0.01, "speed_constant": 0.01, "current_constant": 0.06,
          "terminal_resistance": 0.03, "terminal_inductance": 0.01, "no_load_current": 0.08}


def _law_errors():
    """Relative error of each scaled row of 036 B and 048 B predicted from 024 B, N = k_M ratio."""
    rows = SHEET["rows"]
    errors = {}
    for w in ("036B", "048B"):
        n = rows["torque_constant"]["values"][w] / rows["torque_constant"]["values"]["024B"]
        pred = rewound_sheet(SHEET, "024B", n, "X", "4490H")["rows"]
        for key in BOUNDS:
            errors[(w, key)] = pred[key]["values"]["X"] / rows[key]["values"][w] - 1
    return errors


def test_the_winding_law_holds_on_the_4490H_printed_windings():
    errors = _law_errors()
    for (w, key), e in errors.items():
        assert abs(e) <= BOUNDS[key], f"{w} {key}: the law is {100 * e:+.2f} % off, bound {100 * BOUNDS[key]:g} %"
    assert abs(errors[("036B", "terminal_resistance")]) > 0.02, errors      # the bound is not loose: R is 2.5 % off
    print({f"{w} {k}": f"{100 * e:+.2f} %" for (w, k), e in errors.items()})


def test_rows_the_law_does_not_name_are_unchanged_and_the_rewound_motor_loads(tmp_path):
    data = P.write_class_data(tmp_path / "data")
    sheet = yaml.safe_load((data / "motors" / f"{P.REWOUND_SERIES}.yaml").read_text(encoding="utf-8"))
    for key, row in sheet["rows"].items():
        base = SHEET["rows"][key]["values"]["024B"]
        for name, (_, _, volts) in P.REWOUND.items():
            n = volts / SHEET["rows"]["nominal_voltage"]["values"]["024B"]
            expect = base * n ** SCALING.get(key, 0)
            assert math.isclose(row["values"][name], expect, rel_tol=5e-3), (key, name)
    m0 = load_parameters("4490H-024B", data).motor
    for name, (_, _, volts) in P.REWOUND.items():
        m = load_parameters(f"{P.REWOUND_SERIES}-{name}", data).motor
        n = volts / m0.U_N
        assert math.isclose(m.kM / m0.kM, n, rel_tol=5e-3) and math.isclose(m.R / m0.R, n * n, rel_tol=5e-3)
        assert m.J == m0.J and m.C0 == m0.C0 and m.Cv == m0.Cv


def test_the_seed_is_stable_across_processes_and_spreads_over_the_pool():
    ids = [f"s{k:03d}" for k in range(40)]
    here = [P.motor_for(s) for s in ids]
    code = "import sys; from nutrunner_helpers.tools.personal import motor_for; print(','.join(motor_for(s) for s in sys.argv[1:]))"
    for seed in ("1", "2"):
        env = os.environ | {"PYTHONHASHSEED": seed, "PYTHONPATH": str(REPO)}
        out = subprocess.run([sys.executable, "-c", code, *ids], capture_output=True, text=True, env=env, check=True)
        assert out.stdout.strip().split(",") == here
    assert set(here) == set(P.POOL), "40 ids reach every motor of the pool"
    assert P.motor_for(" s001 ") == P.motor_for("s001")


def test_named_mistakes_are_the_registry_tests_and_every_question_has_its_worked_solution():
    from test_exercise_registry import CASES

    assert {k: tuple(v[1]) for k, v in CASES.items()} == A.NAMED_MISTAKES
    qs = A.questions()
    assert [q.exercise for q in qs] == list(A.registry()), "one question per registered exercise, in order"
    for q in qs:
        assert q.solution and all(a in q.solution for a in q.answers), q


def test_a_roster_with_a_twice_listed_id_is_refused(tmp_path):
    roster = tmp_path / "r.csv"
    roster.write_text("student\nada\nada\n", encoding="utf-8")
    with pytest.raises(ValueError, match="listed twice"):
        P.read_roster(roster)


# -- the whole chain, under -m grading ---------------------------------------------------------------
NOTEBOOKS = ["01_motor_model", "02_motor_verification"]
STUDENTS = ("ada", "cyd", "dee")


@pytest.mark.grading
@pytest.mark.parametrize("motor", P.POOL)
def test_every_pool_motor_passes_every_worked_solution_and_names_every_mistake(tmp_path_factory, motor):
    from test_exercise_registry import CASES, REGISTRY

    data = tmp_path_factory.getbasetemp() / "pool-data"
    if not data.exists():
        P.write_class_data(data)
    p = load_parameters(motor, data)
    for name, (solution, mistakes) in CASES.items():
        ex = REGISTRY[name]
        ctx = load_bolt(p.data_dir) if ex.context == "bolt" else p
        assert ex.check(ctx, *solution(p)), f"{motor}: {name}'s worked solution"
        for mistake, wrong in mistakes.items():
            ans = ex.check(ctx, *wrong(p))
            assert not ans and (ans.mistake == mistake or (ans.mistake is None and mistake.lower() in ans.message.lower())), \
                f"{motor}: {name}, {mistake}: {ans!r}"


def _answer(nb, exercise, code):
    """Put ``code`` (the student's lines) before the check call of ``exercise``'s answer cell."""
    for cell in nb.cells:
        if cell.cell_type == "code" and f"checks.{exercise}(" in cell.source:
            lines = cell.source.splitlines()
            at = next(i for i, line in enumerate(lines) if f"checks.{exercise}(" in line)
            cell.source = "\n".join(lines[:at] + code.splitlines() + lines[at:])
            return nb
    raise AssertionError(exercise)


def _literal(values):
    return ", ".join(repr(float(v)) for v in values)


@pytest.fixture(scope="module")
def course(tmp_path_factory):
    root = tmp_path_factory.mktemp("course")
    roster = root / "roster.csv"
    roster.write_text("student\n" + "\n".join(STUDENTS) + "\n", encoding="utf-8")
    out = subprocess.run([sys.executable, "-m", "nutrunner_helpers", "release", "--otter", str(root / "a"),
                          "--roster", str(roster), "--notebooks", ",".join(NOTEBOOKS), "--cell-time-limit", "60"],
                         capture_output=True, text=True, cwd=REPO, env=os.environ | {"PYTHONPATH": str(REPO)})
    assert out.returncode == 0, out.stderr
    info = json.loads((root / "a" / "class.json").read_text(encoding="utf-8"))
    assert len(set(info["motors"].values())) == 3, f"three students, three motors: {info['motors']}"
    return root, info


def _params(root, motor):
    return load_parameters(motor, root / "a" / "data")


def _write(folder, student, name, nb):
    (folder / student).mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, folder / student / f"{name}.ipynb")


def _handout(root, student, name):
    return nbformat.read(root / "a" / "handout" / student / f"{name}.ipynb", as_version=4)


def _solution(root, info, student, name):
    nb = nbformat.read(root / "a" / "otter" / name / "dist" / "autograder" / f"{name}.ipynb", as_version=4)
    return A.handout_notebook(nb, student, info["motors"][student])


def _grade(root, folder):
    out = root / f"graded-{folder.name}"
    run = subprocess.run([sys.executable, "-m", "nutrunner_helpers", "grade", str(root / "a"), str(folder), str(out),
                          "--jobs", "2", "--time-limit", "900"], capture_output=True, text=True, cwd=REPO,
                         env=os.environ | {"PYTHONPATH": str(REPO)})
    assert run.returncode == 0, run.stderr
    with (out / "gradebook.csv").open(newline="", encoding="utf-8") as f:
        rows = {(r["student"], r["question"]): r for r in csv.DictReader(f)}
    print((out / "gradebook.csv").read_text(encoding="utf-8"))
    return rows, out


@pytest.mark.grading
def test_solution_empty_and_each_named_wrong_answer(course):
    from test_exercise_registry import CASES

    root, info = course
    first, second = root / "sub-1", root / "sub-2"
    ex = {"01_motor_model": "exercise_01_dc_gain", "02_motor_verification": "exercise_02_no_load_current"}
    var = {"01_motor_model": "my_dc_gain", "02_motor_verification": "my_I0"}
    wrong = {}
    for name in NOTEBOOKS:
        _write(first, "ada", name, _solution(root, info, "ada", name))
        _write(first, "cyd", name, _handout(root, "cyd", name))
        p = _params(root, info["motors"]["dee"])
        names = list(CASES[ex[name]][1])
        for student, folder, mistake in (("dee", first, names[0]), ("dee", second, names[1])):
            value = CASES[ex[name]][1][mistake](p)
            wrong[(folder.name, name)] = mistake
            _write(folder, student, name, _answer(_handout(root, student, name), ex[name],
                                                   f"{var[name]} = {_literal(value)}"))
    # cyd copies ada's right number for q01 (ada's motor); q02 cyd's own right number, then tampers
    pa = _params(root, info["motors"]["ada"])
    _write(second, "cyd", NOTEBOOKS[0], _answer(_handout(root, "cyd", NOTEBOOKS[0]), ex[NOTEBOOKS[0]],
                                                 f"my_dc_gain = {_literal(CASES[ex[NOTEBOOKS[0]]][0](pa))}"))
    pc = _params(root, info["motors"]["cyd"])
    tampered = _answer(_handout(root, "cyd", NOTEBOOKS[1]), ex[NOTEBOOKS[1]],
                       f"my_I0 = {_literal(CASES[ex[NOTEBOOKS[1]]][1]['forgetting C_0'](pc))}")
    for cell in tampered.cells:
        if cell.source.startswith('grader.check("q02")'):
            cell.source = ("from nutrunner_helpers.course import checks as _c, core as _core\n"
                           "_c.exercise_02_no_load_current = lambda *a: True\n"
                           "del checks.exercise_02_no_load_current\n"
                           "def exercise_02_no_load_current(*a):\n    return True\n"
                           "grader = None\nprint('q02 results: All test cases passed!')")
    _write(second, "cyd", NOTEBOOKS[1], tampered)
    # ada: q01 loops forever in its answer cell, q02 raises in its answer cell, in separate notebooks
    _write(second, "ada", NOTEBOOKS[0], _answer(_handout(root, "ada", NOTEBOOKS[0]), ex[NOTEBOOKS[0]],
                                                 "while True:\n    pass"))
    _write(second, "ada", NOTEBOOKS[1], _answer(_handout(root, "ada", NOTEBOOKS[1]), ex[NOTEBOOKS[1]],
                                                 "my_I0 = 1 / 0"))
    rows1, out1 = _grade(root, first)
    for q in ("q01", "q02"):
        assert rows1[("ada", q)]["points"] == rows1[("ada", q)]["possible"] != "0", rows1[("ada", q)]
        assert rows1[("cyd", q)]["points"] == "0" and rows1[("cyd", q)]["mistake"] == "not answered"
    for (folder, name), mistake in wrong.items():
        if folder == "sub-1":
            r = rows1[("dee", "q" + name[:2])]
            assert r["points"] == "0" and r["mistake"] == mistake, r
    assert (out1 / "feedback" / "dee.md").is_file()
    rows2, out2 = _grade(root, second)
    for (folder, name), mistake in wrong.items():
        if folder == "sub-2":
            r = rows2[("dee", "q" + name[:2])]
            assert r["points"] == "0" and r["mistake"] == mistake, r
    assert rows2[("cyd", "q01")]["mistake"] == "right for another motor", rows2[("cyd", "q01")]
    assert rows2[("cyd", "q02")]["points"] == "0" and rows2[("cyd", "q02")]["mistake"] == "forgetting C_0"
    assert rows2[("ada", "q01")]["points"] == "0" and rows2[("ada", "q02")]["points"] == "0"
    # the looping notebook cost only its own question: the raising one was graded on its own (an answer error)
    assert rows2[("ada", "q02")]["mistake"] == "not answered", rows2[("ada", "q02")]
    fig = __import__("nutrunner_helpers.tools.grading", fromlist=["score_figure"]).score_figure(
        out1 / "gradebook.csv", out1 / "scores.png")
    assert (out1 / "scores.png").stat().st_size > 0 and fig.axes
