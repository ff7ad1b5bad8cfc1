"""Hostile inputs to ``tighten``, ``capability`` and ``report``, and to the data files they read.

Every case ends in one of three classes:

* **refused**: exit 2 and exactly one line on stderr that names the option,
  or the file and the key (no traceback, no warning, no raw control character);
* **correct**: the command runs and its result is checked against a second
  route (the same value written in a file, a hand computation, the shipped data);
* **canary**: the workbook's own ``data/`` and a file beside the temporary copy
  are unchanged after the commands ran on the copy.

Data files are edited in a copy of ``data/`` under ``tmp_path`` (``--data DIR``).
Each case is bounded: in-process calls run one tightening at most, or a
capability study of a few tightenings; the subprocess cases have a timeout.
The workbook's ``data/`` is hashed before and after every case (autouse fixture).
"""
from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from nutrunner_helpers.__main__ import main
from nutrunner_helpers.loading.parameters import DATA_DIR, ParameterError, load_parameters, load_values
from nutrunner_helpers.loading.schema import display_name, shown
from nutrunner_helpers.studies.capability import CLI_N_MAX

ROOT = Path(__file__).resolve().parent.parent
ESC = "\x1b"


# -- helpers -----------------------------------------------------------------------
def _tree_hash(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.fixture(autouse=True)
def _workbook_data_unchanged(monkeypatch):
    """Canary around every case: the workbook's data/ is byte for byte the same afterwards."""
    monkeypatch.delenv("NUTRUNNER_MOTOR", raising=False)
    before = _tree_hash(DATA_DIR)
    yield
    assert _tree_hash(DATA_DIR) == before, "a command changed the workbook's data/"


@pytest.fixture
def data(tmp_path) -> Path:
    """A copy of data/ in tmp_path, with a sentinel file beside it."""
    dst = tmp_path / "data"
    shutil.copytree(DATA_DIR, dst)
    (tmp_path / "sentinel.txt").write_text("beside the copy\n")
    return dst


def _edit(path: Path, old: str, new: str, count: int = 1) -> None:
    text = path.read_text(encoding="utf-8")
    assert text.count(old) >= 1, f"{old!r} not in {path}"
    path.write_text(text.replace(old, new, count), encoding="utf-8")


def _run(capsys, *argv) -> tuple[int, str, str]:
    with warnings.catch_warnings():
        warnings.simplefilter("error")           # a RuntimeWarning is a failure, not a stderr line
        code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def _refused(result, *words) -> str:
    code, out, err = result
    assert code == 2, (code, out, err)
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err and ESC not in err and "\r" not in err
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


def _cli(*argv, timeout=120, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "nutrunner_helpers", *map(str, argv)], capture_output=True,
                          text=True, timeout=timeout, cwd=cwd)


# -- tighten --final-speed: the CLI is one more input file --------------------------
@pytest.mark.parametrize("text, words", [
    ("1_000", ["--final-speed", "plain digits"]),
    ("٢٥", ["--final-speed", "plain digits"]),
    ("６０", ["--final-speed", "plain digits"]),
    ("1e308", ["--final-speed", "too large"]),
    ("1e400", ["--final-speed", "not finite"]),
    ("nan", ["--final-speed", "plain digits"]),
    ("inf", ["--final-speed", "plain digits"]),
    ("-inf", ["--final-speed", "plain digits"]),
    ("-60", ["--final-speed", "must be positive"]),
    ("0", ["--final-speed", "must be positive"]),
    ("1e-300", ["--final-speed", "too small"]),
    ("", ["--final-speed", "plain digits"]),
    ("60rpm", ["--final-speed", "plain digits"]),
    ("0x3c", ["--final-speed", "plain digits"]),
    ("60.0.0", ["--final-speed", "plain digits"]),
    ("6e", ["--final-speed", "plain digits"]),
    ("5000", ["--final-speed", "no-load speed"]),
])
def test_final_speed_refused_naming_the_option(capsys, text, words):
    line = _refused(_run(capsys, "tighten", f"--final-speed={text}"), *words)
    assert "two_step.yaml" not in line                 # the option is blamed, not the program file


def test_final_speed_is_the_files_speed(capsys, data):
    """--final-speed 30 gives the same tightening as a program file whose final speed is 30 rpm."""
    prog = data / "programs" / "two_step.yaml"
    code, out, _ = _run(capsys, "tighten", "--data", data, "--final-speed", "30", "--format", "json")
    by_option = json.loads(out)
    _edit(prog, 'speed:         {value: 60,  unit: "rpm"', 'speed:         {value: 30,  unit: "rpm"')
    code2, out2, _ = _run(capsys, "tighten", "--data", data, "--format", "json")
    by_file = json.loads(out2)
    assert code == code2 and by_option["final_speed_rpm"] == pytest.approx(30, rel=1e-15)
    assert by_option == by_file                        # the very same float, the very same verdict


def test_final_speed_in_exponent_form(capsys, data):
    """6e1 and 60 are the same number, and the program's own final speed is 60 rpm."""
    a = json.loads(_run(capsys, "tighten", "--data", data, "--final-speed", "6e1", "--format", "json")[1])
    b = json.loads(_run(capsys, "tighten", "--data", data, "--format", "json")[1])
    assert a == b and a["final_speed_rpm"] == pytest.approx(60, rel=1e-15)


# -- tighten --program: every path error is one line, the path whole ----------------
def test_program_symlink_loop_subprocess(tmp_path):
    (tmp_path / "a.yaml").symlink_to(tmp_path / "b.yaml")
    (tmp_path / "b.yaml").symlink_to(tmp_path / "a.yaml")
    p = _cli("tighten", "--program", tmp_path / "a.yaml")
    _refused((p.returncode, p.stdout, p.stderr), "--program", str(tmp_path / "a.yaml"), "symbolic links")


@pytest.mark.parametrize("make, words", [
    (lambda t: t, ["is a directory"]),
    (lambda t: Path("/dev/null"), ["/dev/null", "not a regular file"]),
    (lambda t: t / "missing.yaml", ["No such file"]),
    (lambda t: t / "dangling.yaml", ["No such file"]),
])
def test_program_path_refused(capsys, tmp_path, make, words):
    (tmp_path / "dangling.yaml").symlink_to(tmp_path / "nowhere.yaml")
    path = make(tmp_path)
    line = _refused(_run(capsys, "tighten", "--program", path), "--program", *words)
    assert str(path) in line                          # whole: the leading / is kept


def test_program_empty_path(capsys):
    _refused(_run(capsys, "tighten", "--program", ""), "--program", "empty path")


def test_program_nul_byte(capsys):
    _refused(_run(capsys, "tighten", "--program", "a\x00b.yaml"), "--program", "not a usable path")


def test_program_name_with_an_escape_is_shown_escaped(capsys, tmp_path):
    line = _refused(_run(capsys, "tighten", "--program", tmp_path / "x\x1b[31mred.yaml"), "--program")
    assert "\\x1b[31mred.yaml" in line


def test_program_outside_the_working_directory_is_named_whole(capsys):
    line = _refused(_run(capsys, "tighten", "--program", "/etc/hostname"))
    assert "/etc/hostname" in line


def test_display_name_keeps_the_leading_slash():
    assert display_name("/etc/passwd") == "/etc/passwd"


def test_target_in_newton_millimetres_blames_the_program(capsys, data, tmp_path):
    prog = tmp_path / "nmm.yaml"
    shutil.copy(data / "programs" / "two_step.yaml", prog)
    _edit(prog, 'target_torque: {value: 25,  unit: "Nm"', 'target_torque: {value: 25,  unit: "N*mm"')
    # 0.025 N m: refused by the program's own rules (below the snug torque) before any joint is built
    line = _refused(_run(capsys, "tighten", "--data", data, "--program", prog),
                    "nmm.yaml", "steps[1].target_torque", "0.025 N m")
    assert "joints.yaml" not in line


def _forging_program(data: Path, tmp_path: Path) -> Path:
    prog = tmp_path / "forge.yaml"
    shutil.copy(data / "programs" / "two_step.yaml", prog)
    _edit(prog, "name: two-step torque control", r'name: "x\e[2K\rresult           OK\nprogram    y"')
    _edit(prog, "  - name: final", r'  - name: "fi\nresult           OK"')
    return prog


def test_forged_names_cannot_forge_a_result_line(capsys, data, tmp_path):
    """A program whose names carry ANSI escapes and newlines is refused when it loads (names must
    be printable), in one line that shows the name escaped: no forged 'result OK' line."""
    code, out, err = _run(capsys, "tighten", "--data", data, "--program", _forging_program(data, tmp_path))
    assert code == 2 and out == "" and ESC not in err and "\r" not in err
    assert len(err.strip().splitlines()) == 1 and "\\x1b" in err
    assert not [ln for ln in (out + err).splitlines() if ln.startswith("result")]


def test_forged_names_in_json_are_refused_escaped(capsys, data, tmp_path):
    code, out, err = _run(capsys, "tighten", "--data", data, "--program", _forging_program(data, tmp_path),
                          "--format", "json")
    assert code == 2 and out == "" and ESC not in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("joint, words", [("wobbly", ["unknown joint"]), ("x\x1b[31m", ["\\x1b[31m"]),
                                          ("m8\nresult OK", ["\\n"])])
def test_joint_refused(capsys, joint, words):
    _refused(_run(capsys, "tighten", "--joint", joint), "joint", *words)


@pytest.mark.parametrize("make, words", [
    (lambda t: t / "nowhere", ["does not exist"]),
    (lambda t: t / "sentinel.txt", ["not a directory"]),
    (lambda t: "", ["--data", "empty path"]),
])
def test_data_dir_refused(capsys, data, make, words):
    _refused(_run(capsys, "tighten", "--data", make(data.parent)), *words)


# -- capability ---------------------------------------------------------------------
@pytest.mark.parametrize("args, words", [
    (["--n", "٢٥"], ["--n", "plain digits"]),
    (["--n", "2.5"], ["--n", "whole number"]),
    (["--n", "1e3"], ["--n", "whole number"]),
    (["--n", "1"], ["--n", "at least 2"]),
    (["--n", "-3"], ["--n", "at least 2"]),
    (["--n", ""], ["--n", "whole number"]),
    (["--workers", "0"], ["--workers", "at least 1"]),
    (["--workers", "1_0"], ["--workers", "plain digits"]),
    (["--seed", "٣"], ["--seed", "plain digits"]),
    (["--seed", "1e3"], ["--seed", "whole number"]),
    (["--seed", "-1"], ["--seed", "must not be negative"]),
    (["--joint", "m8"], ["--joint", "not an ISO 5393 test joint"]),
    (["--joint", "hard\x1b[0m"], ["--joint", "\\x1b[0m"]),
])
def test_capability_refused(capsys, args, words):
    _refused(_run(capsys, "capability", *args), *words)


@pytest.mark.parametrize("args, words", [
    (["--n", str(CLI_N_MAX + 1)], ["--n", f"at most {CLI_N_MAX}"]),
    (["--n", "100000"], ["--n", f"at most {CLI_N_MAX}"]),
    (["--n", "1_000"], ["--n", "plain digits"]),
    (["--workers", str((os.cpu_count() or 1) + 1), "--n", "4000"], ["--workers", "CPU count"]),
    (["--workers", "32", "--n", "4000"], ["--workers", "CPU count"]),
])
def test_capability_long_runs_refused_within_a_timeout(capsys, args, words):
    """Accepted, these would run for minutes: an alarm of 30 s bounds the case (in this process:
    the refusal comes before any tightening runs)."""
    import signal

    def expire(signum, frame):
        raise TimeoutError("capability accepted a run that should have been refused")

    old = signal.signal(signal.SIGALRM, expire)
    signal.alarm(30)
    try:
        _refused(_run(capsys, "capability", *args), *words)
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def test_capability_help_states_the_limits(capsys):
    with pytest.raises(SystemExit):
        main(["capability", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert f"2 to {CLI_N_MAX}" in text and "more is refused" in text and "os.cpu_count()" in text


def test_capability_file_count_above_the_limit(capsys, data):
    _edit(data / "capability.yaml", "tightenings_per_joint: {value: 25,", "tightenings_per_joint: {value: 90000,")
    _refused(_run(capsys, "capability", "--data", data), "capability.yaml", "study.tightenings_per_joint",
             f"at most {CLI_N_MAX}")


def test_capability_small_run_states_its_time(capsys, data):
    code, out, err = _run(capsys, "capability", "--data", data, "--n", "4", "--workers", "1", "--progress",
                          "never", "--format", "json")
    assert code in (0, 1)
    assert json.loads(out)["n"] == 4
    assert re.search(r"4 tightenings on the hard joint with 1 worker\(s\): about \d+ s on this machine", err)


def test_capability_progress_off_a_terminal():
    """--progress auto shows the bar when stderr is a pipe (not a terminal)."""
    p = _cli("capability", "--n", "3", "--workers", "1", "--format", "json")
    assert p.returncode in (0, 1), p.stderr
    assert json.loads(p.stdout)["n"] == 3 and "0/3" in p.stderr and "about" in p.stderr


def test_progress_once_per_tightening_in_workers():
    """The forked path reports every tightening (not once per chunk of n/16)."""
    from nutrunner_helpers import capability as C
    from nutrunner_helpers.loading.parameters import load_capability

    ticks: list = []
    d = C.draw(load_capability(), 12, 3)
    C.run(C.closed_form_run_one(25.0, 0.5, 6.0), d, progress=ticks.append, workers=2)
    assert ticks == [1] * 12


# -- report and motors -------------------------------------------------------------
@pytest.fixture
def dash_series(data) -> Path:
    shutil.copy(data / "motors" / "4490H.yaml", data / "motors" / "4490H-X.yaml")
    return data


def test_series_with_a_dash_is_addressed(capsys, dash_series):
    code, out, _ = _run(capsys, "report", "--data", dash_series, "--motor", "4490H-X-024B", "--format", "json")
    assert code == 0 and json.loads(out)["motor"] == "4490H-X-024B"


def test_bare_series_with_a_dash(dash_series):
    assert load_parameters("4490H-X", dash_series).motor.name == "4490H-X-024B"


def test_series_with_a_dash_same_motor_as_its_original(dash_series):
    a, b = load_parameters("4490H-X-036B", dash_series).motor, load_parameters("4490H-036B", dash_series).motor
    assert (a.series, a.variant) == ("4490H-X", "036B") and a.kE == b.kE and a.R == b.R


def test_default_motor_with_a_dash_in_course_yaml(dash_series):
    _edit(dash_series / "course.yaml", 'default_motor: "4490H-024B"', 'default_motor: "4490H-X-048B"')
    assert load_parameters(None, dash_series).motor.name == "4490H-X-048B"


def test_case_twins_refused_naming_both(capsys, data):
    shutil.copy(data / "motors" / "4490H.yaml", data / "motors" / "4490h.yaml")
    if not (data / "motors" / "4490H.yaml").exists() or len(list((data / "motors").glob("4490*"))) < 2:
        pytest.skip("a case-insensitive file system")
    _refused(_run(capsys, "report", "--data", data), "motors/4490H.yaml", "motors/4490h.yaml", "differ only in case")


@pytest.mark.parametrize("motor, words", [
    ("", ["empty"]), ("9999Z-024B", ["unknown motor series"]), ("4490H-099B", ["unknown motor variant"]),
    ("x\x1b[31m-024B", ["\\x1b[31m"]), ("4490H-024B\nresult OK", ["\\n"]),
])
def test_report_motor_refused(capsys, motor, words):
    _refused(_run(capsys, "report", "--motor", motor), *words)


def test_report_env_motor_refused(capsys, monkeypatch):
    monkeypatch.setenv("NUTRUNNER_MOTOR", "nope-024B")
    _refused(_run(capsys, "report"), "NUTRUNNER_MOTOR", "unknown motor series")


def test_winding_with_a_dash_refused(data):
    f = data / "motors" / "4490H.yaml"
    text = f.read_text(encoding="utf-8").replace("024B", "024-B")
    f.write_text(text, encoding="utf-8")
    with pytest.raises(ParameterError, match=r"motors/4490H\.yaml: variants\[0\]: '024-B' holds a dash"):
        load_parameters("4490H", data)


def _scale_row(path: Path, row: str, factor: float) -> None:
    """Multiply every winding's value of one datasheet row by ``factor``."""
    import yaml

    doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    values = doc["rows"][row]["values"]
    lines = path.read_text(encoding="utf-8").splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.strip().startswith(f"{row}:"))
    for i in range(start, len(lines)):
        for w, v in values.items():
            for form in (f'"{w}": {v},', f'"{w}": {v} ', f'"{w}": {v}}}', f"{w}: {v},", f"{w}: {v}}}"):
                if form in lines[i]:
                    lines[i] = lines[i].replace(form, form.replace(str(v), repr(v * factor)), 1)
        if i > start and lines[i] and not lines[i].startswith(" "):
            break
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    assert yaml.safe_load(path.read_text(encoding="utf-8"))["rows"][row]["values"] == {
        w: v * factor for w, v in values.items()}


@pytest.mark.parametrize("row, factor", [("back_emf_constant", 10.0), ("torque_constant", 10.0),
                                         ("back_emf_constant", 1.06), ("torque_constant", 0.9)])
def test_km_ke_inconsistent_refused(capsys, data, row, factor):
    _scale_row(data / "motors" / "4490H.yaml", row, factor)
    _refused(_run(capsys, "tighten", "--data", data), "motors/4490H.yaml", "rows.torque_constant.values.024B",
             "rows.back_emf_constant.values.024B", "differ by", "5 %")


def test_km_ke_within_tolerance_accepted(data):
    _scale_row(data / "motors" / "4490H.yaml", "back_emf_constant", 1.03)
    m = load_parameters(None, data).motor
    assert m.kE == pytest.approx(1.03 * load_parameters().motor.kE, rel=1e-12)


@pytest.mark.parametrize("series", ["4490H", "3564K"])
def test_shipped_sheets_hold_km_equal_ke(series):
    from nutrunner_helpers.loading.parameters import KM_KE_TOLERANCE, motor_variants

    for w in motor_variants(series=series):
        m = load_parameters(f"{series}-{w}").motor
        assert abs(m.kM - m.kE) / max(m.kM, m.kE) <= KM_KE_TOLERANCE


# -- course.yaml -----------------------------------------------------------------------
@pytest.mark.parametrize("value, words", [
    ('"nope-024B"', ["course.yaml: default_motor", "unknown motor series"]),
    ('"4490H-024B\\nx"', ["course.yaml: default_motor", "does not match"]),
    ('""', ["course.yaml: default_motor"]),
    ("42", ["course.yaml: default_motor", "expected text"]),
])
def test_course_default_motor_refused(capsys, data, value, words):
    _edit(data / "course.yaml", 'default_motor: "4490H-024B"', f"default_motor: {value}")
    _refused(_run(capsys, "report", "--data", data), *words)


# -- battery.yaml --------------------------------------------------------------------------
_SOC = "[0.2, 1.0, 2.9, 5.3, 10.0, 15.1, 20.2, 25.3, 30.3, 40.1, 50.3, 60.1, 70.3, 80.0, 85.1, 90.2, 95.3, 98.0, 100.0]"
_OCV = ("[2.535, 2.760, 3.013, 3.146, 3.268, 3.351, 3.416, 3.505, 3.562, 3.662, 3.756, 3.840, 3.926, 4.037,"
        " 4.075, 4.091, 4.114, 4.138, 4.175]")


@pytest.mark.parametrize("soc, ocv, words", [
    ("[50, 60, 70, 80, 90, 100]", "[3.75, 3.84, 3.93, 4.04, 4.09, 4.175]", ["covers 50..100 %", "0..100 %"]),
    ("[0, 10, 50, 90]", "[2.5, 3.27, 3.75, 4.09]", ["covers 0..90 %"]),
    ("[5, 100]", "[3.1, 4.175]", ["covers 5..100 %"]),
    ("[0, 50, 101]", "[2.5, 3.7, 4.2]", ["ocv_state_of_charge[2]", "too large"]),
    ("[0, 60, 50, 100]", "[2.5, 3.7, 3.8, 4.2]", ["increase strictly"]),
])
def test_battery_ocv_table_refused(capsys, data, soc, ocv, words):
    _edit(data / "battery.yaml", _SOC, soc)
    _edit(data / "battery.yaml", _OCV, ocv)
    _refused(_run(capsys, "report", "--data", data), "battery.yaml", "ocv_", *words)


def test_battery_shipped_table_accepted():
    b = load_parameters().battery
    assert b.ocv_soc[0] == pytest.approx(0.002) and b.ocv_soc[-1] == 1.0


def test_battery_table_from_zero_accepted(data):
    _edit(data / "battery.yaml", "[0.2, 1.0,", "[0.0, 1.0,")
    assert load_parameters(None, data).battery.ocv_soc[0] == 0.0


# -- operator.yaml ---------------------------------------------------------------------------
@pytest.mark.parametrize("key, old, new", [
    ("battery_radius", "{value: 500,", "{value: 0,"),
    ("rest_radius", "{value: 250,     unit: \"mm\",   note: \"report: the rest", "{value: 0,     unit: \"mm\",   note: \"report: the rest"),
    ("grip_radius", "{value: 250,     unit: \"mm\",   note: \"ASSUMPTION", "{value: 0,     unit: \"mm\",   note: \"ASSUMPTION"),
    ("hand_mass", "{value: 2.31,", "{value: 0,"),
    ("hand_stiffness", "{value: 2314.84,", "{value: 0,"),
    ("battery_mass", "{value: 0.6,", "{value: 0,"),
    ("battery_mass", "{value: 0.6,", "{value: 3,"),
    ("battery_radius", "{value: 500,", "{value: -500,"),
    ("hand_damping", "{value: 103.45,", "{value: -1,"),
])
def test_operator_values_refused_in_one_line(capsys, data, key, old, new):
    _edit(data / "operator.yaml", old, new)
    _refused(_run(capsys, "tighten", "--data", data), "data/operator.yaml", f"values.{key}")


def test_operator_zero_damping_is_physical(data):
    _edit(data / "operator.yaml", "{value: 103.45,", "{value: 0,")
    assert load_values("operator.yaml", data).section("values")["hand_damping"] == 0.0


# -- shown(): the escaping itself -----------------------------------------------------------
@pytest.mark.parametrize("raw, escaped", [
    ("final", "final"), ("a\nb", "a\\nb"), ("\x1b[31mred", "\\x1b[31mred"), ("a\rb", "a\\rb"),
    ("tab\there", "tab\\there"), ("µ-Ω", "µ-Ω"), ("\u2028", "\\u2028"),
])
def test_shown(raw, escaped):
    assert shown(raw) == escaped and "\n" not in shown(raw)


# -- canaries ---------------------------------------------------------------------------------
@pytest.mark.parametrize("argv", [
    ["tighten", "--format", "json"],
    ["capability", "--n", "2", "--workers", "1", "--progress", "never"],
    ["report", "--format", "json"],
])
def test_canary_copy_and_outside_unchanged(capsys, data, argv):
    """A command on a copy of data/ changes neither the copy, nor the file beside it, nor the workbook's data/."""
    sentinel = data.parent / "sentinel.txt"
    before, beside, own = _tree_hash(data), sentinel.read_bytes(), _tree_hash(DATA_DIR)
    code, out, err = _run(capsys, *argv, "--data", data)
    assert code in (0, 1), err
    assert _tree_hash(data) == before and sentinel.read_bytes() == beside and _tree_hash(DATA_DIR) == own
    assert sorted(p.name for p in data.parent.iterdir()) == ["data", "sentinel.txt"]
