"""The engine's outputs against golden files: ``report`` and ``tighten`` of both motors.

The golden files in ``tests/golden/`` were written by the one exact engine
(issue 20) and checked against the two engines it replaced: the report of
both motors agreed with the old ``simulation`` engine to 1.3e-9 relative in
every value (speed errors of 0.5 % that are differences of nearly equal
speeds: 1e-11 of the speed), the 4490H-024B tightenings exactly; the
3564K-036B tightenings changed from NOK 'chattering (Zeno)' at 0.49 ms, a
rounding artefact, to OK.  A change of the engine that moves any verdict,
status or exit code, or any number by more than 1e-9 relative (an absolute
floor of 1e-9 in the printed unit for values near zero), fails here.

The commands run once, in the kernel-family test of CI
(``pytest -n 0 -m kernels tests/test_kernels.py``), whose run with
OpenBLAS's Prescott kernels (the same on every x86-64 CPU; the default kernels
differ between an AVX2 and an AVX-512 machine by up to 8e-9 relative, see
``GOLDEN_FAMILY`` there) is compared here (:func:`check_golden`); the default
suite tests the comparison itself.  To write the files anew after a deliberate
change: ``NUTRUNNER_WRITE_GOLDEN=1 pytest -n 0 -m kernels tests/test_kernels.py``,
and say why in the commit.
"""
import json
import os
from pathlib import Path

GOLDEN = Path(__file__).parent / "golden"
MOTORS = ("4490H-024B", "3564K-036B")
CASES = [(f"report_{m}", ["report", "--format", "json", "--motor", m], {}) for m in MOTORS] + [
    (f"tighten_{m}_{j}", ["tighten", "--joint", j, "--format", "json"], {"NUTRUNNER_MOTOR": m})
    for m in MOTORS for j in ("hard", "soft", "m8")]
RTOL, ATOL = 1e-9, 1e-9
#: Differences of nearly equal numbers, compared through the numbers they are made of:
#: ``overshoot_percent = 100 (peak/target - 1)`` to RTOL of the peak (1e-7 percentage
#: points), ``rel_diff = workbook/report - 1`` to RTOL of the workbook's value.
EXCESS = {"overshoot_percent": 100.0, "rel_diff": 1.0}
#: Report results that are such differences too: a speed error ``100 (ref - w) / ref`` [%]
#: at a stiff stop event (the drivetrain's ||M|| is 3e8 1/s there), compared to RTOL of
#: the speed itself, i.e. RTOL * 100 percentage points; its ``rel_diff`` to the same over
#: the report's value.  (A stop instant that moves by its root finder's last bits moves
#: such an error by 1e-8 of itself, 1e-11 of the speed.)
NEAR_EQUALS = {"clamp_pi_error": 100.0, "clamp_prefilter_error": 100.0}


def differences(a, b, path="", rtol=RTOL, atol=ATOL) -> list[str]:
    """Every field where two JSON documents differ: strings, booleans, None and lengths
    exactly, numbers beyond ``rtol`` relative (``atol`` absolute near zero)."""
    out = []
    if isinstance(a, dict) and isinstance(b, dict) and a.get("key") in NEAR_EQUALS \
            and a.get("key") == b.get("key"):
        scale = rtol * NEAR_EQUALS[a["key"]]
        report = a.get("report")
        tol = {"workbook": scale, "rel_diff": scale / abs(report) if report else 0.0}
        for k in tol:
            x, y = a.get(k), b.get(k)
            if isinstance(x, (int, float)) and isinstance(y, (int, float)):
                if not abs(x - y) <= tol[k]:
                    out.append(f"{path}/{k}: {x!r} vs {y!r}")
                a, b = {**a, k: 0.0}, {**b, k: 0.0}       # compared; the rest as usual below
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b), key=str):
            if k not in a or k not in b:
                out.append(f"{path}/{k}: only in one")
            else:
                out += differences(a[k], b[k], f"{path}/{k}", rtol, atol)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: {len(a)} vs {len(b)} items"]
        for i, (x, y) in enumerate(zip(a, b)):
            out += differences(x, y, f"{path}[{i}]", rtol, atol)
    elif isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool) \
            and not isinstance(b, bool):
        key = path.rsplit("/", 1)[-1]
        if key in EXCESS:
            if not abs(a - b) <= rtol * EXCESS[key] * (1 + abs(a) / EXCESS[key]):
                out.append(f"{path}: {a!r} vs {b!r}")
        elif not abs(a - b) <= rtol * max(abs(a), abs(b)) + atol:
            out.append(f"{path}: {a!r} vs {b!r}")
    elif a != b:
        out.append(f"{path}: {a!r} vs {b!r}")
    return out


def golden_name(command_name: str) -> str | None:
    """The golden file of a kernel-test command (``report M``, ``tighten J M``), or None."""
    parts = command_name.split()
    if parts[0] == "report":
        return f"report_{parts[1]}"
    if parts[0] == "tighten":
        return f"tighten_{parts[2]}_{parts[1]}"
    return None


def check_golden(name: str, exit_code: int, doc) -> list[str]:
    """Differences of one command's exit code and JSON from its golden file (written anew
    with ``NUTRUNNER_WRITE_GOLDEN=1``)."""
    got = {"exit_code": exit_code, "output": doc}
    path = GOLDEN / f"{name}.json"
    if os.environ.get("NUTRUNNER_WRITE_GOLDEN"):
        path.write_text(json.dumps(got, indent=1) + "\n")
    return differences(json.loads(path.read_text()), got)


def test_a_speed_error_is_compared_through_its_speed():
    base = {"key": "clamp_pi_error", "report": 0.53, "workbook": 0.5424, "rel_diff": 0.5424 / 0.53 - 1}
    close = base | {"workbook": 0.5424 * (1 + 1e-8), "rel_diff": 0.5424 * (1 + 1e-8) / 0.53 - 1}
    assert not differences(base, close)                  # 5e-9 percentage points: 5e-11 of the speed
    far = base | {"workbook": 0.5424 + 1e-6}
    assert differences(base, far)                        # 1e-8 of the speed
    assert differences(base, base | {"rel_diff": base["rel_diff"] + 1e-6})
    assert differences(base, base | {"note": "other"})   # the other fields as before


def test_the_comparison_can_fail():
    base = {"verdict": "OK", "x": [1.0, 2.0], "n": None}
    assert differences(base, json.loads(json.dumps(base))) == []
    assert differences(base, base | {"verdict": "NOK"})
    assert differences(base, base | {"x": [1.0, 2.0 * (1 + 1e-8)]})
    assert differences(base, base | {"x": [1.0]})
    assert differences(base, base | {"n": 0.0})
    assert differences({"overshoot_percent": 0.15}, {"overshoot_percent": 0.15 + 5e-8}) == []
    assert differences({"overshoot_percent": 0.15}, {"overshoot_percent": 0.15 + 5e-7})


def test_every_golden_file_has_its_command():
    assert sorted(p.stem for p in GOLDEN.glob("*.json")) == sorted(c[0] for c in CASES)
    assert [golden_name(f"tighten {j} {m}") for m in MOTORS for j in ("hard",)] == \
        [f"tighten_{m}_hard" for m in MOTORS]
