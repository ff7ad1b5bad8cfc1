"""Mistaken and hostile data files: refused in one line naming the file and the key.

Table-driven: each case edits a copy of ``data/`` as a careless or hostile
user would, then either expects a one-line ParameterError whose message
matches (file and key), or expects the directory to load with a check on
the loaded value.  The categories are those of issue 12: exit 0 with wrong
numbers, tracebacks instead of a ParameterError, correct input refused,
hangs and runaway memory.  Only ``load_parameters``, ``ParameterError`` and
``DATA_DIR`` are imported, so the same table runs against an older loader.
"""
import math
import os
import re
import resource
import subprocess
import sys
import time
from pathlib import Path

import pytest

from nutrunner_helpers import parameters as P
from nutrunner_helpers.loading.parameters import ParameterError, load_parameters

FAST = 1.0          # s: a failing load must answer well under a second


# -- edits ----------------------------------------------------------------------
def sub(fname, pattern, repl, count=1):
    """Regex-replace in one file of the copy; the edit must apply."""
    def edit(d: Path):
        path = d / fname
        text, n = re.subn(pattern, repl, path.read_text(encoding="utf-8"), count=count, flags=re.M)
        assert n, f"test edit did not apply: {pattern!r} in {fname}"
        path.write_text(text, encoding="utf-8")
    return edit


def append(fname, text):
    def edit(d: Path):
        with open(d / fname, "a", encoding="utf-8") as fh:
            fh.write(text)
    return edit


def write_bytes(fname, fn):
    def edit(d: Path):
        path = d / fname
        path.write_bytes(fn(path.read_text(encoding="utf-8")))
    return edit


def replace_path(fname, how):
    def edit(d: Path):
        path = d / fname
        path.unlink()
        if how == "loop":
            path.symlink_to(path.name)
        elif how == "dir":
            path.mkdir()
    return edit


def row(key, unit=None, value=None):
    """Edit a datasheet row: its ``unit`` or its 024B ``value``."""
    if unit is not None:
        return sub("motors/4490H.yaml", rf'^(  {key}:.*unit: )"[^"]*"', rf'\g<1>"{unit}"')
    return sub("motors/4490H.yaml", rf'^(  {key}:.*values: {{"024B": )[^,]*', rf"\g<1>{value}")


def entry(fname, key, value=None, unit=None):
    """Edit ``key: {value: ..., unit: "..."}`` of a values file or of tasks.yaml."""
    def edit(d):
        if value is not None:
            sub(fname, rf"^(\s*{key}:\s*{{)[^}}]*?unit:", rf"\g<1>value: {value}, unit:")(d)
        if unit is not None:
            sub(fname, rf'^(\s*{key}:\s*{{.*?unit: )"[^"]*"', rf'\g<1>"{unit}"')(d)
    return edit


def task(key, text):
    """Replace a whole task line ``  key: {...}`` (its first occurrence)."""
    return sub("tasks.yaml", rf"^(\s*){key}:\s*{{.*}}\s*$", rf"\g<1>{key}: {text}")


def result(key, field, text):
    """Set ``field`` of one result of report_results.yaml (replacing or adding it)."""
    def edit(d):
        path = d / "report_results.yaml"
        lines = path.read_text(encoding="utf-8").splitlines()
        i = lines.index(f"  {key}:")
        j = i + 1
        while j < len(lines) and lines[j].startswith("    "):
            j += 1
        body = [ln for ln in lines[i + 1:j] if not ln.startswith(f"    {field}:")]
        if field == "explanation":                    # drop its folded continuation lines
            body, keep = [], True
            for ln in lines[i + 1:j]:
                if ln.startswith("    explanation:"):
                    keep = False
                    continue
                if not keep and ln.startswith("      "):
                    continue
                keep = True
                body.append(ln)
        lines[i + 1:j] = body + [f"    {field}: {text}"]
        path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return edit


ALIAS_BOMB = ("bomb:\n  a: &a [x, x, x, x, x, x, x, x, x, x]\n"
              + "".join(f"  {c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\n"
                        for p, c in zip("abcdefgh", "bcdefghi")))
DEEP = "deep: " + "[" * 200 + "]" * 200 + "\n"

# -- the table: (id, category, edit, expected message regex or a check) ----------
WRONG = "exit 0 with wrong numbers"
TRACE = "traceback instead of ParameterError"
REFUSED = "correct input refused"
HANG = "hang or runaway memory"

CASES = [
    # exit 0 with wrong numbers
    ("duplicate-row", WRONG,
     sub("motors/4490H.yaml", r"^(  stall_torque: .*)$",
         r'\1\n  stall_torque: {row: 6, symbol: M_H, unit: "mNm", values: {"024B": 1317, "036B": 2760, "048B": 2978}}'),
     r"motors/4490H\.yaml: .*duplicate key 'stall_torque'"),
    ("duplicate-value-key", WRONG,
     sub("battery.yaml", r"^(  voltage: .*)$", r'\1\n  voltage: {value: 12, unit: "V"}'),
     r"battery\.yaml: .*duplicate key 'voltage'"),
    ("speed-in-Hz", WRONG, entry("tool.yaml", "max_speed", unit="Hz"),
     r"tool\.yaml: values\.max_speed: a bare frequency 'Hz' has no angle; write rpm, min⁻¹ or rad/s"),
    ("speed-per-minute", WRONG, row("no_load_speed", "1/minute"),
     r"motors/4490H\.yaml: rows\.no_load_speed\.values\.024B: a bare frequency '1/minute'"),
    ("speed-minute^-1", WRONG, entry("tasks.yaml", "reference", unit="minute^-1"),
     r"tasks\.yaml: speed_pi\.reference: a bare frequency 'minute\^-1'"),
    ("back-emf-per-Hz", WRONG, row("back_emf_constant", "mV/Hz"),
     r"motors/4490H\.yaml: rows\.back_emf_constant\.values\.024B: 'mV/Hz' has no angle"),
    ("infinite-by-unit", WRONG, entry("battery.yaml", "voltage", unit="1e400*V"),
     r"battery\.yaml: values\.voltage: .*not finite"),
    ("infinite-after-conversion", WRONG, entry("screw.yaml", "youngs_modulus", value="1.0e+300"),
     r"screw\.yaml: values\.youngs_modulus: .*not finite"),
    ("mu-1.5", WRONG, entry("screw.yaml", "friction_coefficient", value=1.5),
     r"screw\.yaml: values\.friction_coefficient: .*range .*\[0, 1\)"),
    ("mu-50", WRONG, entry("screw.yaml", "friction_coefficient", value=50),
     r"screw\.yaml: values\.friction_coefficient: "),
    ("efficiency-870", WRONG, row("efficiency_max", value=870),
     r"motors/4490H\.yaml: rows\.efficiency_max\.values\.024B: too large.*, 1\] \(pure number\)"),
    ("target-80Nm", WRONG, entry("tasks.yaml", "target_torque", value=80),
     r"tasks\.yaml: clamping_control\.target_torque: 80 N·m is not below the stall torque at the"
     r" output, n·k_M·U_max/R = .*limits\.voltage_max"),
    ("voltage-max-12-stated", WRONG, task("voltage_max", '{value: 12, unit: "V"}'),
     r"tasks\.yaml: motor_step\.voltage: 24 V lies outside the supply limits limits\.voltage_min"
     r"\.\.limits\.voltage_max = 0\.\.12 V"),
    ("voltage-min-above-max", WRONG, task("voltage_min", '{value: 30, unit: "V"}'),
     r"tasks\.yaml: limits\.voltage_min: 30 V must be below limits\.voltage_max = 24 V"),
    ("negative-tolerance", WRONG, result("gear_ratio", "tolerance", "-0.001"),
     r"report_results\.yaml: results\.gear_ratio\.tolerance: must not be negative"),
    ("template-mro", WRONG, result("no_load_current", "explanation", '"{workbook.__class__.__mro__}"'),
     r"report_results\.yaml: results\.no_load_current\.explanation: the field .* is not allowed"),
    ("template-conversion", WRONG, result("no_load_current", "explanation", '"{workbook!r}"'),
     r"report_results\.yaml: results\.no_load_current\.explanation: the field .* is not allowed"),
    ("template-unknown-name", WRONG, result("no_load_current", "explanation", '"{params}"'),
     r"report_results\.yaml: results\.no_load_current\.explanation: the field '\{params\}'"),
    ("template-nested-spec", WRONG, result("no_load_current", "explanation", '"{workbook:{report}}"'),
     r"report_results\.yaml: results\.no_load_current\.explanation: the format spec"),
    ("min-torque-above-max", WRONG, entry("tool.yaml", "min_torque", value=60),
     r"tool\.yaml: values\.min_torque: 60 N·m must be below values\.max_torque"),
    # tracebacks instead of a ParameterError
    ("list-for-scalar", TRACE, entry("battery.yaml", "capacity", value="[2.5, 3]"),
     r"battery\.yaml: values\.capacity: expected a number, got \[2\.5, 3"),
    ("empty-list-for-scalar", TRACE, row("nominal_voltage", value="[]"),
     r"motors/4490H\.yaml: rows\.nominal_voltage\.values\.024B: expected a number, got \[\]"),
    ("variants-null", TRACE, sub("motors/4490H.yaml", r"^variants: .*$", "variants: null"),
     r"motors/4490H\.yaml: variants: expected a list, got None"),
    ("scalar-for-times", TRACE, entry("tasks.yaml", "profile_time", value=1.2),
     r"tasks\.yaml: rundown_pi\.profile_time: expected a list, got 1\.2"),
    ("section-null", TRACE, sub("tasks.yaml", r"^(energy:.*)\n.*$", r"energy:"),
     r"tasks\.yaml: energy: expected a mapping, got None"),
    ("deep-nesting", TRACE, append("drivetrain.yaml", DEEP),
     r"drivetrain\.yaml: nested deeper than"),
    ("display-unit-wrong-dimension", TRACE, result("no_load_speed", "display_unit", '"V"'),
     r"report_results\.yaml: results\.no_load_speed\.display_unit: 'V' cannot show"),
    ("display-unit-drops-2pi", TRACE, result("no_load_speed", "display_unit", '"Hz"'),
     r"report_results\.yaml: results\.no_load_speed\.display_unit: 'Hz' cannot show"),
    ("aim-above-stall", TRACE, entry("tasks.yaml", "target_torque_final", value=70),
     r"tasks\.yaml: stress_friction\.target_torque_final: 70 N·m is not below the stall torque"),
    ("symlink-loop", TRACE, replace_path("screw.yaml", "loop"), r"screw\.yaml: cannot read the file"),
    ("directory-for-file", TRACE, replace_path("tool.yaml", "dir"), r"tool\.yaml: is a directory"),
    ("utf16", TRACE, write_bytes("battery.yaml", lambda t: t.encode("utf-16")),
     r"battery\.yaml: not UTF-8 text"),
    ("utf16-no-bom", TRACE, write_bytes("battery.yaml", lambda t: t.encode("utf-16-le")),
     r"battery\.yaml: not UTF-8 text"),
    ("latin1", TRACE, write_bytes("screw.yaml", lambda t: (t + "# Elastizitätsmodul\n").encode("latin-1")),
     r"screw\.yaml: not UTF-8 text \(byte 0xe4 at line \d+\)"),
    ("huge-integer", TRACE, entry("battery.yaml", "capacity", value="1" * 5000),
     r"battery\.yaml: "),
    ("key-not-text", TRACE, append("tool.yaml", "? [a, b]\n: 1\n"), r"tool\.yaml: "),
    ("unknown-from", TRACE, task("voltage_max", "{from: motor.banana}"),
     r"tasks\.yaml: limits\.voltage_max\.from: 'motor\.banana' is not a datasheet row"),
    ("from-wrong-dimension", TRACE, task("voltage_max", "{from: motor.stall_torque}"),
     r"tasks\.yaml: limits\.voltage_max\.from: 'motor\.stall_torque' is a torque"),
    # correct input refused
    ("exponent-without-dot", REFUSED, entry("drivetrain.yaml", "output_inertia", value="2426e-9"),
     lambda p: p.drivetrain.J2 == pytest.approx(2.426e-6)),
    ("exponent-without-sign", REFUSED, entry("tool.yaml", "motor_power", value="1.5e3"),
     lambda p: p.tool.motor_power == pytest.approx(1500.0)),
    ("static-friction-zero", REFUSED, row("friction_torque_static", value=0), lambda p: p.motor.C0 == 0.0),
    ("dampings-zero", REFUSED, lambda d: (entry("drivetrain.yaml", "transmission_damping", value=0)(d),
                                          entry("drivetrain.yaml", "joint_damping", value=0)(d)),
     lambda p: p.drivetrain.d_t == 0.0 and p.drivetrain.d_j == 0.0),
    ("rundown-ki-zero", REFUSED, sub("tasks.yaml", r"^(  ki: \{value: )51,", r"\g<1>0,"),
     lambda p: p.tasks["rundown_pi"]["ki"] == 0.0),
    ("voltage-max-stated-is-used", REFUSED, task("voltage_max", '{value: 30, unit: "V"}'),
     lambda p: p.tasks["limits"]["voltage_max"] == 30.0),
    ("per-minute-spellings", REFUSED, lambda d: [row(k, u)(d) for k, u in
                                                 (("no_load_speed", "min^-1"), ("rated_speed", "1/min"))],
     lambda p: p.motor.n0 == pytest.approx(9700 * math.pi / 30) and p.motor.n_N == pytest.approx(9650 * math.pi / 30)),
    ("rpm-and-min-1", REFUSED, lambda d: [row("no_load_speed", "min-1")(d), entry("tool.yaml", "max_speed", unit="rpm")(d)],
     lambda p: p.motor.n0 == pytest.approx(9700 * math.pi / 30)),
    # hangs and runaway memory
    ("power-tower-unit", HANG, entry("battery.yaml", "voltage", unit="9**9**9*V"),
     r"battery\.yaml: values\.voltage: unknown unit .*power 9 is too large"),
    ("100kB-unit", HANG, entry("battery.yaml", "voltage", unit="V" * 100_000),
     r"battery\.yaml: values\.voltage\.unit: text too long \(100000 characters, at most 64\)"),
    ("alias-bomb", HANG, append("drivetrain.yaml", ALIAS_BOMB), r"drivetrain\.yaml: too many YAML nodes"),
    ("alias-bomb-in-values", HANG, sub("tool.yaml", r"^values:\n", "values:\n" + ALIAS_BOMB.replace("\n  ", "\n    ").replace("bomb:", "  bomb:")),
     r"tool\.yaml: too many YAML nodes"),
    ("file-too-large", HANG, append("screw.yaml", "#" + "x" * 300_000 + "\n"), r"screw\.yaml: file too large"),
]


def _ids(cases):
    return [c[0] for c in cases]


@pytest.mark.parametrize("case", CASES, ids=_ids(CASES))
def test_case(case, data_copy):
    _, category, edit, expect = case
    edit(data_copy)
    t0 = time.process_time()       # CPU seconds: a hang guard that other programs cannot trip
    if callable(expect):
        params = load_parameters(data_dir=data_copy)
        assert expect(params), category
        return
    with pytest.raises(ParameterError) as exc:
        load_parameters(data_dir=data_copy)
    elapsed = time.process_time() - t0
    msg = str(exc.value)
    assert "\n" not in msg and len(msg) < 400, f"{category}: not one short line: {msg[:500]!r}"
    assert re.search(expect, msg), f"{category}: {msg!r}"
    assert elapsed < FAST, f"{category}: took {elapsed:.2f} s"


def test_every_category_has_cases():
    assert {c[1] for c in CASES} == {WRONG, TRACE, REFUSED, HANG}


def test_empty_data_dir_is_an_error_not_the_default():
    with pytest.raises(ParameterError, match=r"^--data: empty path"):
        load_parameters(data_dir="")


def test_missing_data_dir(tmp_path):
    with pytest.raises(ParameterError, match=r"nowhere: does not exist"):
        load_parameters(data_dir=tmp_path / "nowhere")


def test_unreadable_file_names_it(data_copy, monkeypatch):
    """PermissionError (root reads every file, so the open is made to fail)."""
    from nutrunner_helpers import schema

    real_open = open

    def deny(path, *args, **kwargs):
        if str(path).endswith("screw.yaml"):
            raise PermissionError(13, "Permission denied", str(path))
        return real_open(path, *args, **kwargs)

    monkeypatch.setattr(schema, "open", deny, raising=False)
    with pytest.raises(ParameterError, match=r"screw\.yaml: cannot read the file: Permission denied"):
        load_parameters(data_dir=data_copy)


# -- what the loader now records and states -------------------------------------
def test_supply_is_derived_from_the_selected_winding():
    for variant, volts in (("024B", 24.0), ("036B", 36.0), ("048B", 48.0)):
        p = load_parameters(variant)
        assert p.tasks["limits"]["voltage_max"] == volts == p.motor.U_N
        assert p.tasks["motor_step"]["voltage"] == p.tasks["clamping_open_loop"]["voltage"] == volts
        assert dict(p.derived) == {"limits.voltage_max": "motor.nominal_voltage",
                                   "motor_step.voltage": "motor.nominal_voltage",
                                   "clamping_open_loop.voltage": "motor.nominal_voltage",
                                   "heat.rated_r_th2_reduction": "motor.thermal_resistance_reduction_rated"}


def test_a_stated_voltage_is_not_derived(data_copy):
    task("voltage_max", '{value: 30, unit: "V"}')(data_copy)
    p = load_parameters(data_dir=data_copy)
    assert "limits.voltage_max" not in p.derived and p.tasks["limits"]["voltage_max"] == 30.0


def test_explanation_fields_cover_the_shipped_templates(params):
    import string

    used = {f for rr in params.report.values() for _, f, _, _ in string.Formatter().parse(rr.explanation)
            if f is not None}
    assert used <= P.EXPLANATION_FIELDS and {"workbook", "report"} <= P.EXPLANATION_FIELDS
    assert isinstance(P.EXPLANATION_FIELDS, frozenset)


def test_shipped_data_loads_fast():
    load_parameters()                             # warm: pint and pydantic built once
    t0 = time.process_time()
    load_parameters("036B")
    assert time.process_time() - t0 < FAST


# -- the CLI: exit 2, one line on stderr, nothing on stdout, before computing -------
CLI_CASES = [
    ("empty-data", None, [""], r"^error: --data: empty path"),
    ("duplicate-row", CASES[0][2], None, r"^error: .*motors/4490H\.yaml: .*duplicate key"),
    ("speed-per-minute", CASES[3][2], None, r"^error: .*rows\.no_load_speed\.values\.024B: a bare frequency"),
    ("alias-bomb", CASES[-2][2], None, r"^error: .*tool\.yaml: too many YAML nodes"),
]


@pytest.mark.parametrize("case", CLI_CASES, ids=_ids(CLI_CASES))
def test_cli_exits_2_with_one_line(case, data_copy):
    _, edit, data_arg, expect = case
    if edit:
        edit(data_copy)
    data = data_arg[0] if data_arg else str(data_copy)
    env = {**os.environ, "MPLBACKEND": "Agg"}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = subprocess.run([sys.executable, "-m", "nutrunner_helpers", "report", "--data", data],
                         capture_output=True, text=True, timeout=300, env=env)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    elapsed = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)   # CPU seconds
    assert out.returncode == 2, out.stderr
    assert out.stdout == ""
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and re.search(expect, lines[0]), out.stderr
    # the report would take seconds of CPU; a refused load returns after the imports
    assert elapsed < 15, f"{elapsed:.1f} s of CPU"
