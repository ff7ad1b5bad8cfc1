"""Grading the assignment: the otter tests' verdicts and ``python -m nutrunner_helpers grade``.

The tests of :mod:`.assignment`'s questions call three functions here, in the
student's kernel, after otter has run the notebook:

* :func:`public_form`: each answer is one finite number (the unit is named);
* :func:`reject_mistake`: the answer is not the named wrong answer;
* :func:`right_value`: the registered check passes for the student's motor.

They take the check from the registry (the decorated function as the package
defined it), never from the notebook's names, so that a student who redefines
or deletes ``checks.exercise_*`` is still graded by it; and they compute the
expected answer from the package for the motor the grader names in
``NUTRUNNER_GRADED_MOTOR`` and ``NUTRUNNER_GRADED_DATA`` (the roster's motor, not
the one the notebook loaded).  A wrong answer that passes for another motor of
the class (``NUTRUNNER_CLASS_MOTORS``) fails with "right for another motor".
Each failure message carries ``[mistake: NAME]`` for the gradebook.

:func:`grade_folder` grades ``SUBMISSIONS/<student>/NN_name.ipynb`` with otter's
own API (:func:`otter.api.grade_submission`), each notebook in a fresh process
and a fresh kernel, in a network namespace without a network (``unshare -rn``,
where the system allows it), under a time limit per notebook; every cell also
has its own limit (:class:`CellTimeLimit`, an otter plugin), so that a cell that
loops forever costs only the questions that need it.
"""
from __future__ import annotations

import csv
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

__all__ = ["public_form", "reject_mistake", "right_value", "verdict", "CellTimeLimit", "grade_folder", "score_figure",
           "GRADEBOOK_FIELDS", "MOTOR_ENV", "DATA_ENV", "CLASS_ENV"]

MOTOR_ENV, DATA_ENV, CLASS_ENV = "NUTRUNNER_GRADED_MOTOR", "NUTRUNNER_GRADED_DATA", "NUTRUNNER_CLASS_MOTORS"
GRADEBOOK_FIELDS = ("student", "question", "notebook", "points", "possible", "mistake", "motor")
_CACHE: dict = {}


def _spec(spec):
    return json.loads(spec) if isinstance(spec, str) else spec


def _arguments(spec: dict, env: dict) -> list:
    """The check's arguments after its first (the context): literals as written, other names from ``env``."""
    import ast

    args = []
    for k, text in enumerate(spec["call"]):
        star = text.startswith("*")
        name = text.lstrip("*")
        if k == 0:
            continue
        try:
            value = ast.literal_eval(name)
        except (ValueError, SyntaxError):
            value = env.get(name)
        if star:
            value = list(value) if isinstance(value, (list, tuple)) else [value]
            args.extend(value)
        else:
            args.append(value)
    return args


def _context(motor: str | None, data: str | None):
    from ..loading.parameters import load_bolt, load_parameters

    params = load_parameters(motor, data)
    return params, load_bolt(params.data_dir)


def _frozen(values) -> str:
    try:
        return json.dumps(values, default=lambda o: o.tolist() if hasattr(o, "tolist") else repr(o))
    except (TypeError, ValueError):
        return repr(values)


def verdict(spec, env: dict):
    """The registered check's :class:`~nutrunner_helpers.course.core.Answer` for the graded motor, and the other motor.

    Parameters
    ----------
    spec : dict or str
        The question (:class:`.assignment.Question`'s ``exercise``, ``call``, ``answers``, ``units``), or its JSON.
    env : dict
        The notebook's global names after it ran.

    Returns
    -------
    answer : Answer
        The check's verdict for the motor named by ``NUTRUNNER_GRADED_MOTOR`` (else the notebook's motor).
    other : str or None
        When the answer is wrong for this motor but right for another motor of the class, that motor's name.
    """
    from ..course.core import registry

    spec = _spec(spec)
    ex = registry()[spec["exercise"]]
    motor, data = os.environ.get(MOTOR_ENV) or None, os.environ.get(DATA_ENV) or None
    answers = [env.get(a) for a in spec["answers"]]
    key = (spec["exercise"], motor, data, _frozen(answers))
    if key in _CACHE:
        return _CACHE[key]
    params, bolt = _context(motor, data)
    answer = ex.check(bolt if ex.context == "bolt" else params, *_arguments(spec, env))
    other = None
    if answer.answered and not answer:
        for name in [m for m in os.environ.get(CLASS_ENV, "").split(",") if m and m != params.motor.name]:
            p2, b2 = _context(name, data)
            if ex.check(b2 if ex.context == "bolt" else p2, *_arguments(spec, env)):
                other = name
                break
    _CACHE[key] = (answer, other)
    return answer, other


def _named(answer, spec: dict) -> str:
    """The mistake an answer is named by: its check's ``mistake``, else a named wrong answer its message names."""
    from .assignment import NAMED_MISTAKES

    if answer.mistake:
        return answer.mistake
    for name in NAMED_MISTAKES.get(spec["exercise"], ()):
        if name.lower() in answer.message.lower():
            return name
    return ""


def public_form(spec, env: dict) -> None:
    """Assert that every answer of the question is one finite real number (the public test).

    Parameters
    ----------
    spec : dict or str
        The question (``exercise``, ``call``, ``answers``, ``units``), or its JSON.
    env : dict
        The notebook's global names after it ran.
    """
    from ..course.core import missing

    spec = _spec(spec)
    unit = f" (in {spec['units']})" if spec.get("units") else ""
    for name in spec["answers"]:
        value = env.get(name)
        if isinstance(value, (list, tuple)):
            problems = [missing(v, f"{name}[{i}]") for i, v in enumerate(value)]
            problem = next((p for p in problems if p is not None), None)
        else:
            problem = missing(value, name)
        if problem is not None:
            tag = "not answered" if not problem.answered else "not a number"
            raise AssertionError(f"[mistake: {tag}] {problem.message}{unit}")


def reject_mistake(spec, mistake: str, env: dict) -> None:
    """Assert that the answer is not the named wrong answer ``mistake`` (a hidden test).

    Parameters
    ----------
    spec : dict or str
        The question (``exercise``, ``call``, ``answers``, ``units``), or its JSON.
    env : dict
        The notebook's global names after it ran.
    mistake : str
        The wrong answer's name (:data:`.assignment.NAMED_MISTAKES`).
    """
    spec = _spec(spec)
    answer, _ = verdict(spec, env)
    if answer.answered and not answer and _named(answer, spec) == mistake:
        raise AssertionError(f"[mistake: {mistake}] {answer.message}")


def right_value(spec, env: dict) -> None:
    """Assert that the registered check accepts the answer for the student's own motor (a hidden test).

    Parameters
    ----------
    spec : dict or str
        The question (``exercise``, ``call``, ``answers``, ``units``), or its JSON.
    env : dict
        The notebook's global names after it ran.
    """
    spec = _spec(spec)
    answer, other = verdict(spec, env)
    if answer:
        return
    if not answer.answered:
        raise AssertionError(f"[mistake: not answered] {answer.message}")
    if other is not None:
        raise AssertionError(f"[mistake: right for another motor] right for another motor ({other}), not for"
                             f" yours: {answer.message}")
    raise AssertionError(f"[mistake: {_named(answer, spec) or 'wrong value'}] {answer.message}")


# -- the time limit of a cell: an otter plugin --------------------------------------------------------
_WATCHDOG = '''\
import signal as _nr_signal
def _nr_limit(seconds={seconds!r}):
    def _expired(signum, frame):
        raise TimeoutError(f"this cell ran longer than {{seconds:g}} s, the grader's limit for one cell")
    def _start(info):
        if "GradingResults" in (info.raw_cell or ""):       # otter's own cell that runs the tests
            return
        _nr_signal.signal(_nr_signal.SIGALRM, _expired)
        _nr_signal.setitimer(_nr_signal.ITIMER_REAL, seconds)
    def _stop(result):
        _nr_signal.setitimer(_nr_signal.ITIMER_REAL, 0)
    ip = get_ipython()
    ip.events.register("pre_run_cell", _start)
    ip.events.register("post_run_cell", _stop)
_nr_limit()
del _nr_limit
'''


def _plugin_base():
    from otter.plugins import AbstractOtterPlugin

    return AbstractOtterPlugin


class CellTimeLimit(_plugin_base()):
    """An otter plugin: before the submission runs, a first cell gives every later cell a time limit.

    Its configuration (``plugins`` of the autograder's ``otter_config.json``) is
    ``{"seconds": S}``: a cell that runs longer raises ``TimeoutError`` there
    (``SIGALRM``), and the notebook goes on with the next cell, as otter goes on
    after any error.
    """

    def before_execution(self, submission):
        """Put the watchdog cell first.

        Parameters
        ----------
        submission : NotebookNode
            The notebook otter is about to run.
        """
        import nbformat

        seconds = float((self.plugin_config or {}).get("seconds", 300))
        submission.cells.insert(0, nbformat.v4.new_code_cell(_WATCHDOG.format(seconds=seconds)))
        return submission


# -- the grader ---------------------------------------------------------------------------------------
_WORKER = """\
import json, sys
from otter.api import grade_submission
res = grade_submission(sys.argv[1], sys.argv[2], quiet=True)
out = {}
for name, tf in res.results.items():
    out[name] = {"score": tf.score, "possible": tf.possible,
                 "messages": [r.message for r in tf.test_case_results if not r.passed]}
json.dump(out, open(sys.argv[3], "w"))
"""


def _sandbox() -> list:
    """The prefix that runs a command without a network (a new network namespace with only loopback), or []."""
    if shutil.which("unshare") and shutil.which("ip"):
        probe = subprocess.run(["unshare", "-rn", "true"], capture_output=True)
        if probe.returncode == 0:
            return ["unshare", "-rn", "sh", "-c", 'ip link set lo up && exec "$0" "$@"']
    return []


def _grade_one(zip_path: Path, notebook: Path, env: dict, seconds: float, sandbox: list) -> tuple[dict | None, str]:
    with tempfile.TemporaryDirectory(prefix="nutrunner-grade-") as tmp:
        out = Path(tmp) / "results.json"
        sub = Path(tmp) / notebook.name
        shutil.copyfile(notebook, sub)
        cmd = sandbox + [sys.executable, "-c", _WORKER, str(sub), str(zip_path), str(out)]
        try:
            proc = subprocess.Popen(cmd, env=env, cwd=tmp, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                    text=True, start_new_session=True)
            _, err = proc.communicate(timeout=seconds)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
            return None, f"the notebook ran longer than {seconds:g} s, the grader's limit for one notebook"
        if proc.returncode != 0 or not out.exists():
            lines = [x for x in (err or "").strip().splitlines() if x.strip()]
            return None, f"otter could not grade it ({lines[-1] if lines else f'exit {proc.returncode}'})"
        return json.loads(out.read_text(encoding="utf-8")), ""


def _mistake(messages: list) -> str:
    for text in messages:
        m = re.search(r"\[mistake: ([^\]]*)\]", text)
        if m:
            return m.group(1)
    return messages[0].splitlines()[-1] if messages else ""


def _message(messages: list) -> str:
    for text in messages:
        m = re.search(r"\[mistake: [^\]]*\] (.*)", text, re.S)
        if m:
            return " ".join(m.group(1).split())
    return " ".join(" ".join(messages).split())


def grade_folder(assignment: Path | str, submissions: Path | str, out: Path | str, notebook_seconds: float = 900.0,
                 jobs: int = 1) -> list[dict]:
    """Grade every ``SUBMISSIONS/<student>/NN_name.ipynb``; write the gradebook CSV and one feedback file per student.

    Parameters
    ----------
    assignment : path
        A folder :func:`.assignment.build_assignment` wrote (with a roster: its ``class.json``).
    submissions : path
        One folder per student, named by the student's id, holding the submitted notebooks.
    out : path
        A new or empty folder: ``gradebook.csv`` and ``feedback/<student>.md``.
    notebook_seconds : float
        The time limit of one notebook [s]; past it, every question of that notebook scores 0.
    jobs : int
        Notebooks graded at once.

    Returns
    -------
    list of dict
        The gradebook's rows (:data:`GRADEBOOK_FIELDS`), sorted by student and question.
    """
    from concurrent.futures import ThreadPoolExecutor

    assignment, submissions, out = Path(assignment), Path(submissions), Path(out)
    if out.exists() and any(out.iterdir()):
        raise ValueError(f"{out}: not empty; grade into a new or empty folder")
    questions = json.loads((assignment / "questions.json").read_text(encoding="utf-8"))
    klass = json.loads((assignment / "class.json").read_text(encoding="utf-8"))
    by_notebook = {q["notebook"]: name for name, q in questions.items()}
    sandbox = _sandbox()
    jobs_list = []
    for folder in sorted(p for p in submissions.iterdir() if p.is_dir()):
        student = folder.name
        if student not in klass["motors"]:
            raise ValueError(f"{folder}: {student!r} is not on the roster")
        for nb in sorted(folder.glob("*.ipynb")):
            if nb.stem in by_notebook:
                jobs_list.append((student, nb))
    env0 = {k: v for k, v in os.environ.items() if k not in ("NUTRUNNER_MOTOR", "NUTRUNNER_DATA")}

    def run(job):
        student, nb = job
        env = env0 | {MOTOR_ENV: klass["motors"][student], DATA_ENV: str((assignment / klass["data"]).resolve()),
                      CLASS_ENV: ",".join(sorted(set(klass["motors"].values()))),
                      "NUTRUNNER_DATA": str((assignment / klass["data"]).resolve())}
        zip_path = next((assignment / "otter" / nb.stem / "dist" / "autograder").glob("*.zip"))
        return job, _grade_one(zip_path, nb, env, notebook_seconds, sandbox)

    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        results = list(pool.map(run, jobs_list))
    rows, seen = [], set()
    for (student, nb), (res, error) in results:
        qname = by_notebook[nb.stem]
        seen.add((student, qname))
        q = questions[qname]
        if res is None or qname not in res:
            rows.append({"student": student, "question": qname, "notebook": nb.stem, "points": 0,
                         "possible": q["points"], "mistake": "not graded", "motor": klass["motors"][student],
                         "message": error or "otter gave no result for this question"})
            continue
        r = res[qname]
        score = r["score"]
        rows.append({"student": student, "question": qname, "notebook": nb.stem,
                     "points": int(score) if float(score).is_integer() else score, "possible": q["points"],
                     "mistake": "" if math.isclose(score, r["possible"]) else _mistake(r["messages"]),
                     "motor": klass["motors"][student], "message": _message(r["messages"])})
    for student in sorted({s for s, _ in jobs_list} | {p.name for p in submissions.iterdir() if p.is_dir()}):
        for qname, q in questions.items():
            if (student, qname) not in seen:
                rows.append({"student": student, "question": qname, "notebook": q["notebook"], "points": 0,
                             "possible": q["points"], "mistake": "not submitted", "motor": klass["motors"][student],
                             "message": f"no {q['notebook']}.ipynb in the submission"})
    rows.sort(key=lambda r: (r["student"], r["question"]))
    out.mkdir(parents=True, exist_ok=True)
    with (out / "gradebook.csv").open("w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=GRADEBOOK_FIELDS, extrasaction="ignore", lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    (out / "feedback").mkdir()
    for student in sorted({r["student"] for r in rows}):
        mine = [r for r in rows if r["student"] == student]
        total, possible = sum(r["points"] for r in mine), sum(r["possible"] for r in mine)
        lines = [f"# Feedback for {student}", "", f"Motor: {mine[0]['motor']}. Score: {total:g} of {possible:g}.", ""]
        for r in mine:
            verdict_text = "right" if r["points"] == r["possible"] else (r["mistake"] or "wrong")
            lines.append(f"- **{r['question']}** ({r['notebook']}): {r['points']:g}/{r['possible']:g}, {verdict_text}."
                         + (f" {r['message']}" if r["points"] != r["possible"] and r["message"] else ""))
        (out / "feedback" / f"{student}.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    return rows


def score_figure(gradebook: Path | str, path: Path | str | None = None):
    """The class's score distribution per question, drawn from a gradebook CSV (:func:`grade_folder`).

    One bar per question: the share of students [%] with full marks, with part of the points and with none,
    stacked; the most common mistake of the question is written above its bar.

    Parameters
    ----------
    gradebook : path
        The ``gradebook.csv``.
    path : path, optional
        Where to save the figure (PNG); default: not saved.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from collections import Counter

    import matplotlib

    if path is not None:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    with Path(gradebook).open(newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise ValueError(f"{gradebook}: an empty gradebook")
    names = sorted({r["question"] for r in rows})
    full, part, none, common = [], [], [], []
    for q in names:
        mine = [r for r in rows if r["question"] == q]
        pts = [(float(r["points"]), float(r["possible"])) for r in mine]
        n = len(pts)
        full.append(100 * sum(p == m for p, m in pts) / n)
        part.append(100 * sum(0 < p < m for p, m in pts) / n)
        none.append(100 * sum(p == 0 < m for p, m in pts) / n)
        mistakes = Counter(r["mistake"] for r in mine if r["mistake"])
        common.append(mistakes.most_common(1)[0][0] if mistakes else "")
    fig, ax = plt.subplots(figsize=(max(6.0, 0.55 * len(names) + 2), 4.2))
    x = range(len(names))
    ax.bar(x, full, color="C2", label="full marks")
    ax.bar(x, part, bottom=full, color="C1", label="part")
    ax.bar(x, none, bottom=[a + b for a, b in zip(full, part)], color="C3", label="none")
    for k, text in enumerate(common):
        if text:
            ax.text(k, 101, text[:28], rotation=90, ha="center", va="bottom", fontsize=8)
    ax.set_xticks(list(x), names, rotation=0)
    ax.set_ylim(0, 175)
    ax.set_yticks(range(0, 101, 25))
    ax.set_ylabel(f"students [%] (of {len({r['student'] for r in rows})})")
    ax.set_title("Scores per question; above each bar its most common mistake")
    ax.legend(loc="upper right", fontsize=8, ncol=3)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig
