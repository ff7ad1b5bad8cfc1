"""One way to read data, once (issue 22, part 4).

* the one printed-precision function, against digits read by hand, and the
  datasheet's half units against a second reading of the file's text
  (PyYAML's ``BaseLoader``, every scalar as text, digits counted apart);
* the guarded reader's printed view: the data's shape, the text as printed,
  the same refusals;
* the files a model needs arrive in ``Parameters``, checked together with
  the others (the battery against the tool's mass) when they are loaded;
* no module of models/ or studies/ reads a file (the AST of every module).
"""
import ast
import math
from pathlib import Path

import pytest
import yaml

import nutrunner_helpers
from nutrunner_helpers.loading.parameters import (
    DATA_DIR,
    ParameterError,
    load_parameters,
    load_values,
    motor_series,
    printed_half_unit as reexported,
)
from nutrunner_helpers.loading.precision import printed_half_unit
from nutrunner_helpers.loading.schema import MOTOR_FILE, QUANTITIES, read_yaml, read_yaml_printed
from nutrunner_helpers.loading.units import to_si
from nutrunner_helpers.models import cascade, tightening


# -- the printed precision ------------------------------------------------------------
@pytest.mark.parametrize("printed, zeros, half", [
    ("0.456", False, 0.0005), ("4.9", False, 0.05), ("7", False, 0.5), ("0", False, 0.5),
    ("1.10", False, 0.005), ("170.0", False, 0.05), ("7.72e-4", False, 0.005e-4), ("2.4E-4", False, 0.05e-4),
    ("680", False, 5.0), ("2000", False, 500.0), ("-680", False, 5.0),
    ("680", True, 0.5), ("9650", True, 0.5), ("1175", True, 0.5), ("2e3", True, 500.0), ("1.10", True, 0.005),
    (0.456, False, 0.0005), (170.0, False, 0.05), (680, False, 5.0), (2000, False, 500.0), (0, False, 0.5),
    (7.72e-4, False, 0.005e-4), (680, True, 0.5),
])
def test_printed_half_unit_against_digits_read_by_hand(printed, zeros, half):
    assert printed_half_unit(printed, whole_zeros_significant=zeros) == pytest.approx(half, rel=1e-12)


def test_printed_half_unit_of_a_number_loses_the_zero_its_text_keeps():
    """YAML reads 1.10 as 1.1: only the text keeps the printed zero (why the datasheet is read as text)."""
    assert printed_half_unit("1.10") == pytest.approx(0.1 * printed_half_unit(1.10), rel=1e-12)


@pytest.mark.parametrize("bad", [True, None, "abc", "", "1.2.3", "nan", "inf", float("nan"), float("inf"), [1]])
def test_printed_half_unit_refuses_what_is_no_printed_number(bad):
    with pytest.raises(TypeError, match="printed_half_unit"):
        printed_half_unit(bad)


def test_parameters_reexports_the_one_function():
    assert reexported is printed_half_unit


# -- the guarded reader's printed view ------------------------------------------------
def _shape(doc):
    if isinstance(doc, dict):
        return {k: _shape(v) for k, v in doc.items()}
    if isinstance(doc, list):
        return [_shape(v) for v in doc]
    return None


@pytest.mark.parametrize("fname", ["tasks.yaml", "report_results.yaml", "motors/3564K.yaml", "programs/two_step.yaml"])
def test_printed_view_has_the_data_shape_and_the_printed_text(fname):
    data, printed = read_yaml_printed(DATA_DIR / fname)
    assert data == read_yaml(DATA_DIR / fname)
    assert _shape(printed) == _shape(data)
    # a second parser's text of the same file: PyYAML's BaseLoader reads every scalar as text
    base = yaml.load((DATA_DIR / fname).read_text(encoding="utf-8"), Loader=yaml.BaseLoader)
    assert printed == base


def test_printed_view_keeps_a_trailing_zero(tmp_path):
    f = tmp_path / "x.yaml"
    f.write_text("a: {value: 1.10, unit: mNm}\nb: [9650, 7.72e-4]\n", encoding="utf-8")
    data, printed = read_yaml_printed(f)
    assert data == {"a": {"value": 1.1, "unit": "mNm"}, "b": [9650, 7.72e-4]}
    assert printed == {"a": {"value": "1.10", "unit": "mNm"}, "b": ["9650", "7.72e-4"]}


@pytest.mark.parametrize("text, message", [
    ("a: 1\na: 2\n", "duplicate key"),
    ("a: !!python/object:os.system x\n", "refused YAML tag"),
    ("- 1\n- 2\n", "expected a mapping"),
    ("a: [" * 30 + "]" * 30 + "\n", "nested deeper"),
])
def test_printed_view_refuses_what_the_reader_refuses(tmp_path, text, message):
    f = tmp_path / "bad.yaml"
    f.write_text(text, encoding="utf-8")
    for read in (read_yaml, read_yaml_printed):
        with pytest.raises(ParameterError, match=message):
            read(f)


# -- the datasheet's half units -------------------------------------------------------
def _hand_half(text: str) -> float:
    """Half a unit of the last digit of a datasheet's text, counted apart: decimals and exponent."""
    mantissa, _, exponent = text.strip().lower().partition("e")
    decimals = len(mantissa.partition(".")[2])
    return 0.5 * 10.0 ** (int(exponent or 0) - decimals)


@pytest.mark.parametrize("series", motor_series())
def test_motor_half_units_against_a_second_reading_of_the_sheet(series):
    sheet = yaml.load((DATA_DIR / "motors" / f"{series}.yaml").read_text(encoding="utf-8"), Loader=yaml.BaseLoader)
    for winding in sheet["variants"]:
        m = load_parameters(f"{series}-{winding}").motor
        checked = 0
        for key, q in QUANTITIES[MOTOR_FILE]["rows"].items():
            row = sheet["rows"].get(key)
            if row is None or winding not in row["values"]:
                assert q.attr not in m.half_units
                continue
            half = _hand_half(row["values"][winding])
            if q.absolute:                       # a temperature difference: degC and K have one step
                expected = half
            else:
                expected = to_si(half, row["unit"], q.si_unit)
            assert m.half_units[q.attr] == pytest.approx(expected, rel=1e-9), (series, winding, key)
            checked += 1
        assert checked >= 16


def test_motor_half_units_reject_common_wrong_readings():
    """The 3564 K prints C_0 = 1.10 mNm: a reading of the YAML number (1.1) would be ten times wider."""
    m = load_parameters("3564K-036B").motor
    assert m.half_units["C0"] == pytest.approx(0.005e-3, rel=1e-12)
    assert m.half_units["C0"] != pytest.approx(printed_half_unit(1.1) * 1e-3, rel=1e-3)
    rpm = 2 * math.pi / 60
    n_n = load_parameters("4490H-024B").motor.half_units["n_N"]      # 9650 min⁻¹: every digit printed
    assert n_n == pytest.approx(0.5 * rpm, rel=1e-12)
    assert n_n != pytest.approx(printed_half_unit(9650) * rpm, rel=1e-3)   # the report's rule would give 5 min⁻¹


# -- what the models need arrives in Parameters, checked together ---------------------
def test_parameters_carry_the_files_the_models_used_to_read(params):
    for attr, fname in (("drive", "drive.yaml"), ("operator", "operator.yaml"), ("joints", "joints.yaml")):
        alone = load_values(fname)
        assert getattr(params, attr) == alone, fname


def test_models_build_from_parameters_without_the_data_folder(params, tmp_path, monkeypatch):
    """Once loaded, the tool body, the cascade's tuning and a joint need no file: the folder may go."""
    import dataclasses

    from nutrunner_helpers.models import program

    gone = dataclasses.replace(params, data_dir=tmp_path / "no such folder")
    monkeypatch.chdir(tmp_path)
    assert tightening.tool_body(gone) == tightening.tool_body(params)
    assert cascade.tuning(gone) == cascade.tuning(params)
    assert program.load_joint(gone, "m8") == program.load_joint(params, "m8")


def test_load_parameters_checks_the_battery_against_the_tool(data_copy):
    path = data_copy / "operator.yaml"
    text = path.read_text(encoding="utf-8")
    assert "battery_mass:" in text
    lines = [ln if not ln.strip().startswith("battery_mass:") else "  battery_mass: {value: 3, unit: kg}"
             for ln in text.splitlines()]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    with pytest.raises(ParameterError) as err:
        load_parameters(data_dir=data_copy)
    message = str(err.value)
    assert "\n" not in message
    assert "operator.yaml: values.battery_mass" in message and "tool.yaml: values.mass" in message


def test_load_values_reads_anew_after_a_change(data_copy):
    """No cache keyed on one file's time stamp: a change of tool.yaml alone is seen by the operator check."""
    assert load_values("operator.yaml", data_copy).section("values")["battery_mass"] > 0
    tool = data_copy / "tool.yaml"
    text = tool.read_text(encoding="utf-8")
    lines = [ln if not ln.strip().startswith("mass:") else "  mass: {value: 0.5, unit: kg}" for ln in text.splitlines()]
    assert lines != text.splitlines()
    tool.write_text("\n".join(lines) + "\n", encoding="utf-8")
    with pytest.raises(ParameterError, match="battery_mass"):
        load_values("operator.yaml", data_copy)


# -- no model or study reads a file ----------------------------------------------------
ROOT = Path(nutrunner_helpers.__file__).resolve().parent
#: What reads a file: the built-in, pathlib's readers, PyYAML, the loaders of ``loading``.
READERS = {"open", "read_text", "read_bytes", "read_yaml", "read_yaml_printed", "load_values", "load_bolt",
           "load_capability", "load_motor", "load_report_results", "safe_load", "datasheet_table",
           "load_parameters", "load_program"}
#: The loader left in models/: ``program.load_program(path)`` reads the tightening program file a notebook,
#: the command line or a test names (through ``loading.programs.read_program``) and sets its speeds for a
#: motor, which is physics; ``tightening.tighten`` hands it such a file name.  Without a path neither reads
#: anything (``params.program``), and a call ``load_program(params=...)`` is not counted as a read below.
LOADERS = {("models/program.py", "load_program"), ("models/tightening.py", "tighten")}


class _ReadFinder(ast.NodeVisitor):
    """Every call of a reader and every import of yaml, with the function it is in (loaders skipped)."""

    def __init__(self, rel: str):
        self.rel, self.stack, self.found = rel, [], []

    def visit_FunctionDef(self, node):
        if (self.rel, node.name) in LOADERS:
            return
        self.stack.append(node.name)
        self.generic_visit(node)
        self.stack.pop()

    visit_AsyncFunctionDef = visit_FunctionDef

    def _where(self, node) -> str:
        return f"{self.rel}:{node.lineno} in {self.stack[-1] if self.stack else '<module>'}"

    def visit_Call(self, node):
        f = node.func
        called = f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else ""
        reads_a_path = called != "load_program" or node.args or any(k.arg == "path" for k in node.keywords)
        if called in READERS and reads_a_path:
            self.found.append(f"{self._where(node)}: calls {called}")
        self.generic_visit(node)

    def visit_Import(self, node):
        names = [a.name for a in node.names] + [getattr(node, "module", None) or ""]
        if any(n == "yaml" or n.startswith("yaml.") for n in names):
            self.found.append(f"{self._where(node)}: imports yaml")

    visit_ImportFrom = visit_Import


def _reads(path: Path) -> list[str]:
    finder = _ReadFinder(path.relative_to(ROOT).as_posix())
    finder.visit(ast.parse(path.read_text(encoding="utf-8")))
    return finder.found


@pytest.mark.parametrize("layer", ["models", "studies"])
def test_no_model_or_study_reads_a_file(layer):
    found = [f for path in sorted((ROOT / layer).glob("*.py")) for f in _reads(path)]
    assert found == []


def test_the_read_finder_finds_reads(tmp_path):
    """The finder can fail: each way of reading a file is reported."""
    (tmp_path / "pkg").mkdir()
    cases = {"open": "def f(p):\n    return open(p).read()\n",
             "read_text": "def f(p):\n    return p.read_text()\n",
             "load_values": "from x import load_values\ndef f(p):\n    return load_values('drive.yaml', p.data_dir)\n",
             "yaml": "def f(p):\n    import yaml\n    return 1\n",
             "load_program": "def f(p, path):\n    return load_program(path, params=p)\n",
             "load_parameters": "def f(p=None):\n    return p or load_parameters()\n"}
    global ROOT
    saved = ROOT
    try:
        ROOT = tmp_path
        for what, src in cases.items():
            path = tmp_path / "pkg" / f"{what}.py"
            path.write_text(src, encoding="utf-8")
            assert _reads(path), what
        quiet = tmp_path / "pkg" / "quiet.py"
        quiet.write_text("def f(p):\n    return load_program(params=p)\n", encoding="utf-8")
        assert _reads(quiet) == []
    finally:
        ROOT = saved
