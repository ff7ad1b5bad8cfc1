"""The reproduction report: complete, live (not copied), and polite on bad input."""
import json
import subprocess
import sys

import pytest
import yaml

from nutrunner_helpers.loading.parameters import load_parameters
from nutrunner_helpers.studies.report import report_rows


def _cli(*args, timeout=60):
    return subprocess.run([sys.executable, "-m", "nutrunner_helpers", "report", *args],
                          capture_output=True, text=True, timeout=timeout)


class _Out:
    def __init__(self, returncode, stdout, stderr):
        self.returncode, self.stdout, self.stderr = returncode, stdout, stderr


def _main(capsys, *args):
    """The same command in this process: the report's groups are cached by parameter values,
    so the formats and the windings do not recompute each other's runs."""
    from nutrunner_helpers.__main__ import main

    rc = main(["report", *args])
    out, err = capsys.readouterr()
    return _Out(rc, out, err)


@pytest.fixture(scope="module")
def json_024():
    out = _cli("--format", "json")
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def test_json_has_every_result_key(json_024, params):
    keys = [r["key"] for r in json_024["results"]]
    assert json_024["motor"] == "4490H-024B"
    assert sorted(keys) == sorted(params.report)
    for r in json_024["results"]:
        assert set(r) == {"key", "task", "quantity", "unit", "workbook", "report", "rel_diff", "status", "note"}
        assert isinstance(r["workbook"], float) and isinstance(r["report"], float)
        assert r["status"] in ("reproduced", "differs")
        assert (r["status"] == "differs") == bool(r["note"])


def test_table_and_markdown_formats_render(capsys):
    for fmt in ("table", "markdown"):
        out = _main(capsys, "--format", fmt)
        assert out.returncode == 0, out.stderr
        assert "gear_ratio" in out.stdout and "reproduced" in out.stdout


def test_other_winding_rederives_the_gear_ratio(capsys):
    out = _main(capsys, "--motor", "036B", "--format", "json")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    row = {r["key"]: r for r in doc["results"]}
    assert doc["motor"] == "4490H-036B"
    assert row["gear_ratio"]["workbook"] == pytest.approx(55 / 2.760, rel=1e-9)
    assert row["clamping_torque_24V"]["workbook"] == pytest.approx(
        55 / 2.760 * 33.8e-3 * 36 / 0.44, rel=1e-6), "036B runs at its own 36 V"


@pytest.mark.parametrize("args", [("--data", "/nonexistent/dir"), ("--motor", "999X")])
def test_bad_input_exits_2_with_one_line(args):
    out = _cli(*args)
    assert out.returncode == 2
    assert out.stdout == ""
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), out.stderr
    assert "Traceback" not in out.stderr


def test_bad_file_in_data_dir_names_file_and_key(data_copy, capsys):
    path = data_copy / "drivetrain.yaml"
    doc = yaml.safe_load(path.read_text())
    doc["values"]["transmission_stiffness"]["unit"] = "ohm"
    path.write_text(yaml.safe_dump(doc))
    out = _main(capsys, "--data", str(data_copy))
    assert out.returncode == 2
    assert "drivetrain.yaml" in out.stderr and "values.transmission_stiffness" in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_values_move_when_a_parameter_moves(data_copy, params):
    """No report number is copied: change k_t and the twist, the PI error and the prefilter move."""
    path = data_copy / "drivetrain.yaml"
    doc = yaml.safe_load(path.read_text())
    doc["values"]["transmission_stiffness"]["value"] = 1478     # twice as stiff
    path.write_text(yaml.safe_dump(doc))
    base = {r["key"]: r["workbook"] for r in report_rows(params)}
    stiff = {r["key"]: r["workbook"] for r in report_rows(load_parameters(data_dir=data_copy))}
    assert stiff["twist_load_side"] == pytest.approx(base["twist_load_side"] / 2, rel=0.02)
    assert stiff["clamp_pi_error"] == pytest.approx(base["clamp_pi_error"] / 2, rel=0.05)
    assert stiff["gear_ratio"] == base["gear_ratio"]                    # unaffected
    assert stiff["screw_joint_stiffness"] == base["screw_joint_stiffness"]
    moved = [k for k in base if stiff[k] != pytest.approx(base[k], rel=1e-12)]
    assert {"twist_load_side", "twist_motor_side", "clamp_pi_error", "prefilter_gain", "clamping_energy"} <= set(moved)


@pytest.mark.parametrize("variant", ["024B", "036B", "048B", "3564K-036B"])
def test_every_explanation_fills_in_for_every_winding(variant):
    """Compared with the report anyway (as_report_motor), every note of another motor fills in."""
    from nutrunner_helpers.studies.report import row_result

    p = load_parameters(variant)
    for key in p.report:
        r = row_result(p, key, as_report_motor=True)
        if r["status"] == "differs":
            assert r["note"] and "{" not in r["note"] and "}" not in r["note"], (r["key"], r["note"])


TUTORIAL_MOTOR = {   # the classic DC-motor tutorial motor: J = 0.01 kg m^2, b = 0.1 N m s, K = 0.01, R = 1 ohm, L = 0.5 H,
    # written as datasheet rows of the 4490 H file (12 V; n0, I0, M_H ... derived from those five values)
    "nominal_voltage": 12, "terminal_resistance": 1, "efficiency_max": 50, "no_load_speed": 11.45,
    "no_load_current": 11.99, "stall_torque": 120, "friction_torque_static": 0, "friction_torque_dynamic": 10.47,
    "speed_constant": 955, "back_emf_constant": 1.047, "torque_constant": 10, "current_constant": 0.1,
    "slope_n_M_curve": 95.5, "terminal_inductance": 500000, "mechanical_time_constant": 100000,
    "rotor_inertia": 100000, "angular_acceleration_max": 0.012, "rated_torque": 50, "rated_current": 5,
    "rated_speed": 10}


def test_one_failed_row_does_not_sink_the_report(data_copy, capsys):
    """A motor far from the report's: the rows it cannot give say why, every other row still prints."""
    import re

    from nutrunner_helpers.__main__ import main

    path = data_copy / "motors/4490H.yaml"
    text = path.read_text().replace('variants: ["024B", "036B", "048B"]', 'variants: ["024B", "036B", "048B", "TUT1"]')
    for key, value in TUTORIAL_MOTOR.items():
        text, n = re.subn(rf'(  {key}:.*"048B": [^}}]*)}}', rf'\1, "TUT1": {value}}}', text)
        assert n == 1, key
    path.write_text(text)
    rc = main(["report", "--motor", "4490H-TUT1", "--data", str(data_copy), "--format", "json"])
    out, err = capsys.readouterr()
    assert rc == 1, "a row that cannot be computed must show in the exit status"
    rows = {r["key"]: r for r in json.loads(out)["results"]}
    assert rows["pole_1"]["status"] != "not computed" and rows["pole_1"]["workbook"] == pytest.approx(-2.0025, rel=1e-4)
    assert rows["gear_ratio"]["workbook"] == pytest.approx(55 / 0.120, rel=1e-9)
    not_computed = [k for k, r in rows.items() if r["status"] == "not computed"]
    assert "aim_torque_friction" in not_computed and rows["aim_torque_friction"]["note"]
    assert all(r["workbook"] is None for k, r in rows.items() if k in not_computed)
    assert "could not be computed" in err and len(err.strip().splitlines()) == 1


def test_every_template_uses_only_its_own_groups_numbers(params):
    """A note is filled from its row's group alone (no whole-report context), and the loader's
    list of allowed names covers every one of them."""
    import string

    from nutrunner_helpers import report as R
    from nutrunner_helpers.loading.parameters import EXPLANATION_FIELDS

    for key, rr in params.report.items():
        if not rr.explanation:
            continue
        fields = {f for _, f, _, _ in string.Formatter().parse(rr.explanation) if f}
        values, ctx, error = R._group(params, R.GROUP_OF[key])
        assert error is None, error
        assert fields <= set(ctx) | {"workbook", "report"}, (key, fields - set(ctx))
        assert fields <= EXPLANATION_FIELDS, (key, fields - EXPLANATION_FIELDS)


def test_markdown_and_html_tables_keep_their_asterisks_and_units(params):
    """Generated Markdown eats '*' and '_' (emphasis): the notes are escaped, units are pint's
    pretty form (N·m/rad, never N*m/rad), and the HTML table has a tolerance and a reason per row."""
    import re

    from nutrunner_helpers.studies.report import format_rows, reason
    from nutrunner_helpers.views.report_table import report_table_html

    rows = report_rows(params)
    md = format_rows(rows, "markdown", params.motor.name)
    body = re.sub(r"`[^`]*`", "", md)                      # code spans are shown as written
    assert not re.search(r"(?<!\\)[*_]", body), "an unescaped * or _ in the generated Markdown"
    assert "N*m" not in md and "N·m/rad" in md
    html = report_table_html(rows, params, params.motor.name)
    assert html.count("<tr><td") == len(rows) and "<th>tolerance</th>" in html and "reason</th>" in html
    assert "N*m" not in html
    for r in rows:                                         # every row says why it has its status
        assert reason(params, r), r["key"]
    odd = next(r for r in rows if r["status"] == "reproduced" and r["rel_diff"] is not None and abs(r["rel_diff"]) > 0.5)
    assert "upper bound" in reason(params, odd) or "last digit" in reason(params, odd)
    only = report_table_html(rows, params, notebook="03")
    assert only.count("<tr><td") == sum(r["task"].startswith("03") for r in rows) > 0


def test_a_data_file_shows_as_a_table_of_its_values():
    """Notebook 14's program as HTML: one row per ``{value, unit}`` entry of the file, in its order,
    with its note, escaped; the section's other scalars (``until``, ``mode``) named once."""
    import yaml

    from nutrunner_helpers.models import program
    from nutrunner_helpers.views.report_table import data_table_html

    text = program.DEFAULT_PROGRAM.read_text()
    html = data_table_html(text)
    doc = yaml.safe_load(text)
    n_values = sum(1 for sec in [doc["measurement"], *doc["steps"], doc["brake"]] for v in sec.values()
                   if isinstance(v, dict) and "value" in v)
    assert html.count("<tr>") == n_values + 1                # and the header
    assert "until: snug" in html and "mode: short_circuit" in html
    assert "&#x27;" in html and "workbook's" not in html     # notes are escaped
    rows = html.split("<tr>")[2:]
    assert "sample_rate" in rows[0] and "duration" in rows[-1]
