"""Rounding can change no verdict: the same results under every OpenBLAS kernel family,
and under a perturbation of every input of a tightening by 1e-12 relative.

OpenBLAS picks its kernels for the CPU it runs on; ``OPENBLAS_CORETYPE`` forces
those of another CPU, which changes the last bits of ``scipy.linalg.expm`` and of
the matrix products of the exact solver.  No verdict, status or exit code may
depend on those bits, and no number may move by more than round-off.

The subprocess part is left out of the default ``pytest`` by the ``kernels``
marker; ``.ci/run`` runs it as a step of its own::

    pytest -n 0 -m kernels tests/test_kernels.py

It runs every command of :data:`COMMANDS` once with ``OPENBLAS_CORETYPE`` unset and
once under each family of :data:`FAMILIES`, and compares each family's outputs
with the unset run's (:func:`json_mismatches`).  The comparison function itself is
tested on synthetic pairs in the default suite, so the check cannot pass by
comparing nothing; and each forced family is checked to be in force (OpenBLAS
reports its architecture), so it cannot pass by running the same kernels twice.

In the default suite, a hypothesis test moves every float that a tightening reads
(the motor, drivetrain, screw, tool and supply limits of ``Parameters``, the
program and the joint) by at most 1e-12 relative, far below any datasheet's
precision, and asks for the same verdict and the same NOK reasons.
"""
from __future__ import annotations

import functools
import json
import math
import os
import shlex
import subprocess
import sys
from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, fields, is_dataclass, replace
from pathlib import Path
from types import MappingProxyType

import pytest
from hypothesis import HealthCheck, Phase, given, note, settings, strategies as st
from test_golden import check_golden, golden_name

ROOT = Path(__file__).resolve().parents[1]       # the worktree: ``python -m`` imports its package

#: Relative tolerance of every number: a hundred times below the 1e-4 .. 1e-3 that the
#: report and the notebooks print, and ten thousand times above double round-off.
REL = 1e-6
#: Absolute floor [each field's own unit: N m, s, %, A, ...] for numbers that are zero in
#: exact arithmetic and round-off in floating point.  The one such number today is the
#: report's flat-section tracking error of the rundown PI on the 4490H-024B, 1.28e-8 %
#: (the report prints 0.0): the residual of a decayed transient, 1e-10 of the speed it is
#: a difference of; it reads 1.75e-8 % under the Prescott, Nehalem and Sandybridge kernels,
#: 4.7e-9 apart.  The floor is twice that.  Every other number is either exactly 0 or
#: above 2e-3 in its unit (the smallest, a state of charge that a bisection finds to
#: 1e-3, is 0.003, where the floor allows 3e-6 relative); so the floor relaxes no number
#: that carries information by more than a factor of a few.
ABS_FLOOR = 1e-8
#: Fields that are an excess over a target in % of the target, ``100 (peak/target - 1)``:
#: compared through the peak, to ``REL`` of it (1e-4 percentage points).  The soft joint's
#: 0.149 % overshoot is the difference of two nearly equal torques; the peak agrees to
#: 2.5e-8 across the kernels (its final step runs 0.92 s in one mode, and the torque is the
#: difference of two absolute angles of some hundred radians), the overshoot so to 1.7e-5.
EXCESS_FIELDS = ("overshoot_percent",)

#: The forced families, each with the architectures OpenBLAS may report for it
#: (threadpoolctl's ``architecture``; the scipy-openblas wheels build Prescott from
#: their Katmai kernels).
FAMILIES = {"Prescott": ("Prescott", "Katmai"), "Nehalem": ("Nehalem",), "Sandybridge": ("Sandybridge",)}
MOTORS = ("4490H-024B", "3564K-036B")
JOINTS = ("hard", "soft", "m8")
CAPABILITY_JOINTS = ("hard", "soft")
CAPABILITY_ARGS = ("--n", "40", "--seed", "1", "--workers", "1", "--progress", "never")

#: Notebook 17's tightenings per charge (its cell ``count = {k: workshift.per_charge(...)}``),
#: for both controllers, as JSON (the per-point arrays as lists; the ideal run, an object,
#: left out: its numbers are in ``energy_ideal``, ``ideal`` and ``eq55``).
PER_CHARGE = """
import json
import numpy as np
from nutrunner_helpers import load_parameters, battery, workshift
params = load_parameters()
pk = battery.pack(params)
out = {}
for k in ("report", "cascade"):
    c = workshift.per_charge(params, pk, params.tasks["heat"]["soc_points"], k)
    out[k] = {key: (v.tolist() if isinstance(v, np.ndarray) else v) for key, v in c.items()
              if key != "ideal_tightening"}
print(json.dumps(out))
"""

#: The OpenBLAS libraries numpy and scipy load, with the architecture each runs.
PROBE = """
import json
import numpy, scipy.linalg
from threadpoolctl import threadpool_info
print(json.dumps(sorted([i["filepath"], i.get("architecture")] for i in threadpool_info()
                        if i.get("internal_api") == "openblas")))
"""


# -- the comparison -------------------------------------------------------------------------
def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def numbers_agree(a: float, b: float, rel: float = REL, abs_floor: float = ABS_FLOOR) -> bool:
    """True when ``|a - b| <= max(rel max(|a|, |b|), abs_floor)``.

    Two NaN agree (a quantity that is not defined for either run); an infinity
    agrees only with the same infinity.
    """
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    if math.isinf(a) or math.isinf(b):
        return a == b
    return abs(a - b) <= max(rel * max(abs(a), abs(b)), abs_floor)


def json_mismatches(ref, other, path: str = "$", rel: float = REL, abs_floor: float = ABS_FLOOR) -> list:
    """Every field where two JSON documents differ.

    Parameters
    ----------
    ref, other : JSON values
        Parsed documents (dict, list, str, int, float, bool, None).
    path : str
        The JSON path of ``ref`` and ``other`` in their documents.
    rel, abs_floor : float
        Tolerance of two floats (:func:`numbers_agree`).

    Returns
    -------
    list of (str, object, object)
        ``(path, ref's value, other's value)`` for each difference: a key that
        only one has (its value ``"<missing>"`` in the other), lists of different
        lengths (both whole), different types, any string, bool, None or integer that is not
        equal, and floats outside the tolerance.  Empty when they agree.
    """
    if isinstance(ref, dict) and isinstance(other, dict):
        out = []
        for k in list(ref) + [k for k in other if k not in ref]:
            if k not in other or k not in ref:
                out.append((f"{path}.{k}", ref.get(k, "<missing>"), other.get(k, "<missing>")))
            else:
                out += json_mismatches(ref[k], other[k], f"{path}.{k}", rel, abs_floor)
        return out
    if isinstance(ref, list) and isinstance(other, list):
        if len(ref) != len(other):                    # both lists whole: e.g. the nok reasons
            return [(path, ref, other)]
        out = []
        for i, (a, b) in enumerate(zip(ref, other)):
            out += json_mismatches(a, b, f"{path}[{i}]", rel, abs_floor)
        return out
    if _is_number(ref) and _is_number(other):
        if isinstance(ref, int) and isinstance(other, int):       # counts: n, nok, seed
            return [] if ref == other else [(path, ref, other)]
        if path.rsplit(".", 1)[-1] in EXCESS_FIELDS:
            return [] if numbers_agree(float(ref), float(other), 0.0, 100 * rel) else [(path, ref, other)]
        return [] if numbers_agree(float(ref), float(other), rel, abs_floor) else [(path, ref, other)]
    if type(ref) is not type(other) or ref != other:
        return [(path, ref, other)]
    return []


def describe(command: str, family: str, mismatches: list) -> str:
    """One line: the command, the family and every differing field with both values."""
    fields = "; ".join(f"{p}: {a!r} (unset) vs {b!r} ({family})" for p, a, b in mismatches)
    return (f"{command} under OPENBLAS_CORETYPE={family} differs from the unset run in "
            f"{len(mismatches)} field(s): {fields}")


# -- the comparison function, on synthetic pairs (default suite) -------------------------------
_DOC = {"verdict": "OK", "nok": [], "final_torque_Nm": 25.3, "overshoot_percent": 0.0, "n": 40,
        "steps": [{"name": "rundown", "t_end": 0.4132, "ended_by": "snug torque"}],
        "results": [{"key": "eq55", "workbook": float("nan"), "status": "reproduced"}]}


def _changed(doc, **top):
    return json.loads(json.dumps(doc)) | top


def test_comparison_passes_round_off():
    near = _changed(_DOC, final_torque_Nm=25.3 * (1 + 3e-7), overshoot_percent=4e-10)
    near["steps"][0]["t_end"] = 0.4132 * (1 - 5e-7)
    assert json_mismatches(_DOC, near) == []
    assert json_mismatches(_DOC, _DOC) == []


def test_comparison_fails_a_flipped_verdict():
    flipped = _changed(_DOC, verdict="NOK", nok=["run ended early: chattering (Zeno)"])
    assert json_mismatches(_DOC, flipped) == [("$.verdict", "OK", "NOK"),
                                                ("$.nok", [], ["run ended early: chattering (Zeno)"])]


def test_comparison_fails_1e5_relative():
    moved = _changed(_DOC)
    moved["steps"][0]["t_end"] = 0.4132 * (1 + 1e-5)
    assert json_mismatches(_DOC, moved) == [("$.steps[0].t_end", 0.4132, 0.4132 * (1 + 1e-5))]


def test_comparison_fails_a_changed_status_type_count_or_key():
    other = _changed(_DOC, n=41, overshoot_percent=None, extra=1)
    other["results"][0]["status"] = "not computed"
    other["results"][0]["workbook"] = 1.0               # NaN against a number
    assert [p for p, _, _ in json_mismatches(_DOC, other)] == [
        "$.overshoot_percent", "$.n", "$.results[0].workbook", "$.results[0].status", "$.extra"]
    assert json_mismatches(_DOC | {"error": 0.0}, _DOC | {"error": 2e-8}) != []   # above the floor
    # an overshoot is compared through its peak: 1e-4 percentage points (1e-6 of the peak)
    base = _DOC["overshoot_percent"] or 0.0
    assert json_mismatches(_DOC, _changed(_DOC, overshoot_percent=base + 5e-5)) == []
    assert json_mismatches(_DOC, _changed(_DOC, overshoot_percent=base + 2e-4)) != []


def test_the_message_names_command_family_path_and_both_values():
    msg = describe("tighten --joint hard", "Prescott", [("$.verdict", "NOK", "OK"), ("exit code", 1, 0)])
    assert "\n" not in msg
    assert msg == ("tighten --joint hard under OPENBLAS_CORETYPE=Prescott differs from the unset run in 2 field(s):"
                   " $.verdict: 'NOK' (unset) vs 'OK' (Prescott); exit code: 1 (unset) vs 0 (Prescott)")


# -- the commands ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Command:
    """One subprocess: ``python ARGV`` in the worktree with ``ENV`` added to a clean environment.

    ``name`` is the test id; ``script`` the name of the module constant that a
    ``python -c`` command runs (for :attr:`shell`).
    """

    name: str
    argv: tuple
    env: tuple = ()
    script: str = ""

    @property
    def shell(self) -> str:
        """The command as it can be pasted into a shell in the worktree."""
        env = "".join(f"{k}={v} " for k, v in self.env)
        if self.script:
            return f'{env}python -c "${self.script}" (${self.script}: tests/test_kernels.py\'s {self.script})'
        return env + "python " + " ".join(shlex.quote(a) for a in self.argv)


def _commands() -> list:
    cli = ("-m", "nutrunner_helpers")
    cmds = [Command(f"report {m}", (*cli, "report", "--format", "json", "--motor", m)) for m in MOTORS]
    for m in MOTORS:
        env = (("NUTRUNNER_MOTOR", m),)
        cmds += [Command(f"tighten {j} {m}", (*cli, "tighten", "--joint", j, "--format", "json"), env)
                 for j in JOINTS]
        cmds += [Command(f"capability {j} {m}", (*cli, "capability", "--joint", j, *CAPABILITY_ARGS,
                                                 "--format", "json"), env) for j in CAPABILITY_JOINTS]
        cmds.append(Command(f"per_charge {m}", ("-c", PER_CHARGE), env, script="PER_CHARGE"))
    return cmds


COMMANDS = _commands()
PROBE_COMMAND = Command("probe", ("-c", PROBE), script="PROBE")


@dataclass(frozen=True)
class Outcome:
    """A command's exit code, its stdout parsed as JSON (None if it is not), and its stderr."""

    returncode: int
    doc: object
    stderr: str


def run(cmd: Command, family: str | None) -> Outcome:
    """Run ``cmd`` with ``OPENBLAS_CORETYPE=family`` (unset for None)."""
    env = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_CORETYPE", "NUTRUNNER_MOTOR")}
    env.update(cmd.env)
    if family is not None:
        env["OPENBLAS_CORETYPE"] = family
    out = subprocess.run([sys.executable, *cmd.argv], cwd=ROOT, env=env, capture_output=True, text=True,
                         timeout=600)
    try:
        doc = json.loads(out.stdout)
    except json.JSONDecodeError:
        doc = None
    return Outcome(out.returncode, doc, out.stderr)


def _family_name(family: str | None) -> str:
    return "unset" if family is None else family


@pytest.fixture(scope="module")
def outcomes() -> dict:
    """``{family: {command: Outcome}}`` for the unset run and every forced family.

    The families run one after the other; a family's commands run in parallel, one
    per core.
    """
    workers = max(1, min(len(COMMANDS), os.cpu_count() or 1))
    out = {}
    with ThreadPoolExecutor(max_workers=workers) as pool:
        for family in (None, *FAMILIES):
            cmds = [PROBE_COMMAND, *COMMANDS]
            out[_family_name(family)] = dict(zip(cmds, pool.map(lambda c: run(c, family), cmds)))
    return out


#: The family whose run is held to ``tests/golden/``: Prescott's kernels are the same on every
#: x86-64 CPU, the default ones are not.  The default kernels of an AVX2 EPYC (Haswell) and of an
#: AVX-512 one (SkylakeX) put the hard joint's shut-off torque 7.8e-9 apart (25.1141366 N m
#: against 25.1141365: the torque is the difference of two absolute angles of some ten radians,
#: 200 times the twist), which the 1e-6 of :data:`REL` allows and the golden files' 1e-9 does not.
GOLDEN_FAMILY = "Prescott"


@pytest.mark.kernels
@pytest.mark.parametrize("cmd", [c for c in COMMANDS if golden_name(c.name)], ids=lambda c: c.name)
def test_prescott_kernels_match_the_golden_files(outcomes, cmd):
    """The run with the :data:`GOLDEN_FAMILY` kernels against ``tests/golden/`` (see tests/test_golden.py)."""
    got = outcomes[GOLDEN_FAMILY][cmd]
    diff = check_golden(golden_name(cmd.name), got.returncode, got.doc)
    assert not diff, f"{cmd.shell}: " + "; ".join(diff[:10])


@pytest.mark.kernels
@pytest.mark.parametrize("family", [None, *FAMILIES], ids=_family_name)
def test_every_command_gives_its_json(outcomes, family):
    """Each run printed one JSON document and exited 0 (done, OK) or 1 (a NOK verdict or a row
    not computed), never 2 (bad input) or a crash."""
    bad = [f"{c.shell}: exit {o.returncode}, {'no JSON on stdout' if o.doc is None else 'JSON'}; "
           f"stderr: {' '.join(o.stderr.split())[-300:]}"
           for c, o in outcomes[_family_name(family)].items() if o.doc is None or o.returncode not in (0, 1)]
    assert not bad, f"OPENBLAS_CORETYPE={_family_name(family)}: " + " | ".join(bad)


@pytest.mark.kernels
@pytest.mark.parametrize("family", FAMILIES)
def test_the_family_is_in_force(outcomes, family):
    """OpenBLAS runs the forced family's kernels: else its comparison would compare a run with itself."""
    libs = outcomes[family][PROBE_COMMAND].doc
    assert libs, f"OPENBLAS_CORETYPE={family}: threadpoolctl found no OpenBLAS in numpy or scipy"
    wrong = [f"{Path(path).name} runs {arch}" for path, arch in libs if arch not in FAMILIES[family]]
    assert not wrong, (f"OPENBLAS_CORETYPE={family} is not in force ({', '.join(wrong)}; "
                       f"expected {' or '.join(FAMILIES[family])}): the comparison would be vacuous")


@pytest.mark.kernels
@pytest.mark.parametrize("cmd", COMMANDS, ids=lambda c: c.name)
@pytest.mark.parametrize("family", FAMILIES)
def test_same_results_under_every_kernel_family(outcomes, family, cmd):
    """Exit code, every string and every number of the command's JSON as with the default kernels."""
    ref, got = outcomes["unset"][cmd], outcomes[family][cmd]
    assert ref.doc is not None and got.doc is not None, (
        f"{cmd.shell}: no JSON to compare (unset: exit {ref.returncode}, {family}: exit {got.returncode})")
    mismatches = [] if ref.returncode == got.returncode else [("exit code", ref.returncode, got.returncode)]
    mismatches += json_mismatches(ref.doc, got.doc)
    assert not mismatches, describe(cmd.shell, family, mismatches)


# -- a perturbation of 1e-12 relative changes no verdict (default suite) -------------------
#: Relative size of the perturbation: a few thousand ulps, below any printed digit of any input.
PERTURBATION = 1e-12
#: The sections of Parameters that a tightening reads (tightening, cascade, program,
#: screw: ``params.motor``, ``.drivetrain``, ``.screw``, ``.tool.mass``,
#: ``.tasks["limits"]``); the others (battery, report, materials, the other tasks)
#: it does not read.
READ_BY_TIGHTENING = {"motor", "drivetrain", "screw", "tool", "tasks"}
READ_TASKS = {"limits"}


def _rebuild(obj, path: str, factor):
    """``obj`` with every float ``x`` at a path ``p`` replaced by ``x (1 + factor(p))``.

    Walks frozen dataclasses, tuples and mappings; of :class:`Parameters` only the
    sections in :data:`READ_BY_TIGHTENING`, of its tasks only :data:`READ_TASKS`.
    """
    if isinstance(obj, bool) or obj is None:
        return obj
    if isinstance(obj, float):
        return obj * (1.0 + factor(path))
    if is_dataclass(obj) and not isinstance(obj, type):
        names = [f.name for f in fields(obj)]
        if type(obj).__name__ == "Parameters":
            names = [n for n in names if n in READ_BY_TIGHTENING]
        return replace(obj, **{n: _rebuild(getattr(obj, n), f"{path}.{n}", factor) for n in names})
    if isinstance(obj, tuple):
        return tuple(_rebuild(x, f"{path}[{i}]", factor) for i, x in enumerate(obj))
    if isinstance(obj, Mapping):
        keep = READ_TASKS if path.endswith(".tasks") else set(obj)
        return MappingProxyType({k: (_rebuild(v, f"{path}[{k!r}]", factor) if k in keep else v)
                                 for k, v in obj.items()})
    return obj


def float_paths(obj, path: str) -> list:
    """The paths of every float that :func:`_rebuild` perturbs, in its order."""
    seen = []
    _rebuild(obj, path, lambda p: seen.append(p) or 0.0)
    return seen


def perturbed(obj, path: str, rel: dict):
    """``obj`` with the float at each path ``p`` of ``rel`` times ``1 + rel[p]``."""
    return _rebuild(obj, path, lambda p: rel.get(p, 0.0))


def _tighten(params, joint: str, rel: dict | None = None):
    """As ``python -m nutrunner_helpers tighten --joint J``, with every input perturbed by ``rel``."""
    from nutrunner_helpers.models.program import load_joint, load_program
    from nutrunner_helpers.models.tightening import tighten

    rel = rel or {}
    params = perturbed(params, "params", rel)
    prog = perturbed(load_program(None, params=params), "program", rel)
    j = perturbed(load_joint(params, joint, target_torque=prog.final.target_torque), "joint", rel)
    return tighten(params, prog, j)


@functools.lru_cache(maxsize=None)
def _motor_params(motor: str):
    from nutrunner_helpers.loading.parameters import load_parameters

    return load_parameters(motor)


@functools.lru_cache(maxsize=None)
def _unperturbed(motor: str, joint: str) -> tuple:
    r = _tighten(_motor_params(motor), joint)
    return r.verdict, tuple(r.nok)


def _all_paths(motor: str, joint: str) -> list:
    from nutrunner_helpers.models.program import load_joint, load_program

    p = _motor_params(motor)
    prog = load_program(None, params=p)
    return (float_paths(p, "params") + float_paths(prog, "program")
            + float_paths(load_joint(p, joint, target_torque=prog.final.target_torque), "joint"))


def test_the_perturbation_reaches_every_input_the_tightening_reads():
    """Not vacuous: the walk finds the motor's resistance, the gears' stiffness, the screw's
    friction, the supply, the program's speeds and the joint's rate, and moves them."""
    paths = _all_paths("4490H-024B", "hard")
    for p in ("params.motor.R", "params.drivetrain.k_t", "params.screw.mu", "params.tool.mass",
              "params.tasks['limits']['voltage_max']", "program.steps[1].speed",
              "program.measurement.sample_rate", "joint.spring_rate"):
        assert p in paths, f"{p} is not perturbed"
    assert not any(p.startswith(("params.battery", "params.report")) for p in paths)
    moved = perturbed(_motor_params("4490H-024B"), "params", {"params.motor.R": 1e-12})
    assert moved.motor.R == _motor_params("4490H-024B").motor.R * (1 + 1e-12) != _motor_params("4490H-024B").motor.R


@pytest.mark.parametrize("joint", JOINTS)
@pytest.mark.parametrize("motor", MOTORS)
@settings(max_examples=15, deadline=None, database=None, derandomize=True,
          phases=(Phase.explicit, Phase.generate), suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_a_perturbation_of_1e12_changes_no_verdict(motor, joint, data):
    """Every input moved by at most 1e-12 relative: the same verdict and the same NOK reasons.

    Fifteen derandomized examples per motor and joint, each one tightening (bounded by
    the program's step times).  No shrinking: a failure stops at the first example, so
    the default suite stays fast (shrinking takes a minute or more per failing case);
    the note lists every perturbed input, and ``phases`` with ``Phase.shrink`` finds a
    minimal one.
    """
    paths = _all_paths(motor, joint)
    u = data.draw(st.lists(st.floats(-1.0, 1.0), min_size=len(paths), max_size=len(paths)), label="u")
    rel = {p: PERTURBATION * x for p, x in zip(paths, u) if x}
    note(f"perturbed (relative): {rel}")
    ref = _unperturbed(motor, joint)
    r = _tighten(_motor_params(motor), joint, rel)
    got = (r.verdict, tuple(r.nok))
    assert got == ref, (f"tighten {motor} {joint}: {len(rel)} input(s) moved by at most {PERTURBATION:g} relative"
                        f" change the result from {ref[0]} {list(ref[1])} to {got[0]} {list(got[1])}")
