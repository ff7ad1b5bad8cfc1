"""Any motor datasheet: data/motors/, the motor's name, the course's default, the second sheet.

The loader reads one datasheet per series from ``data/motors/``; a motor is
``SERIES-WINDING``; ``course.yaml`` names the default and ``NUTRUNNER_MOTOR``
overrides it.  The report's stated results apply to the report's motor only.
"""
import math
from decimal import Decimal

import pytest
import yaml

from nutrunner_helpers import checks
from nutrunner_helpers.loading.parameters import (
    DATA_DIR,
    MOTOR_ENV,
    ParameterError,
    available_motors,
    datasheet_table,
    load_motor,
    load_parameters,
    resolve_motor,
)
from nutrunner_helpers.loading.schema import MOTOR_FILE, MOTOR_REQUIRED_ROWS, QUANTITIES
from nutrunner_helpers.loading.units import absolute_temperature_to_kelvin, parse_unit
from nutrunner_helpers.studies.report import MOTOR_INDEPENDENT, NOT_APPLICABLE, report_rows, summary

SECOND = "3564K-036B"


@pytest.fixture(autouse=True)
def _no_env(monkeypatch):
    monkeypatch.delenv(MOTOR_ENV, raising=False)


# -- the template ---------------------------------------------------------------------
def test_template_lists_every_row_with_a_unit_of_the_right_kind():
    doc = yaml.safe_load((DATA_DIR / "motors" / "TEMPLATE.yaml").read_text(encoding="utf-8"))
    rows = doc["rows"]
    declared = QUANTITIES[MOTOR_FILE]["rows"]
    assert set(declared) <= set(rows), f"TEMPLATE.yaml lacks {sorted(set(declared) - set(rows))}"
    for key, q in declared.items():
        if q.absolute:                   # an absolute temperature (degC or K): pint's offset units are read apart
            absolute_temperature_to_kelvin(0.0, rows[key]["unit"])
            continue
        got, want = parse_unit(rows[key]["unit"]), parse_unit(q.si_unit or "dimensionless")
        assert (got.dimensionality, got.angle) == (want.dimensionality, want.angle), key
    text = (DATA_DIR / "motors" / "TEMPLATE.yaml").read_text(encoding="utf-8")
    required_part = text.split("# -- optional")[0]
    for key in MOTOR_REQUIRED_ROWS:
        assert f"  {key}:" in required_part, f"{key} is required but not under '-- required' in TEMPLATE.yaml"


def test_template_is_not_a_motor():
    assert not any(name.startswith("TEMPLATE") for name in available_motors())
    with pytest.raises(ParameterError, match="unknown motor series 'TEMPLATE'"):
        load_parameters("TEMPLATE-W1")


# -- names, the default, the override ------------------------------------------------------
@pytest.mark.parametrize("name,expected", [
    ("4490H-024B", ("4490H", "024B")), ("024B", ("4490H", "024B")), ("036 b", ("4490H", "036B")),
    ("4490 h-048 b", ("4490H", "048B")), ("3564k-036b", ("3564K", "036B")), ("3564K", ("3564K", "036B")),
    ("3564K-012B", ("3564K", "012B")), (None, ("4490H", "024B")),
])
def test_name_forms(name, expected):
    assert resolve_motor(name) == expected
    m = load_motor(name)
    assert (m.series, m.variant) == expected and m.name == "-".join(expected)


@pytest.mark.parametrize("name,message", [
    ("XX-024B", r"motor name: unknown motor series 'XX' in 'XX-024B'; choose one of 3564K, 4490H"),
    ("4490H-099B", r"motors/4490H\.yaml: unknown motor variant '099B'; choose one of 024B, 036B, 048B"),
    ("3564K-024", r"motors/3564K\.yaml: unknown motor variant '024'; choose one of 012B, 024B, 036B, 048B"),
    ("  ", r"motor name: empty"),
])
def test_bad_names_say_what_exists(name, message):
    with pytest.raises(ParameterError, match=message):
        load_parameters(name)


def test_environment_overrides_the_course_default(monkeypatch):
    assert load_parameters().motor.name == "4490H-024B"
    monkeypatch.setenv(MOTOR_ENV, SECOND)
    p = load_parameters()
    assert p.motor.name == SECOND and not p.report_applies
    assert load_parameters("4490H-024B").motor.name == "4490H-024B", "an explicit name beats the environment"
    assert load_parameters("024B").motor.name == "4490H-024B", "a bare winding is of the course's default series"
    monkeypatch.setenv(MOTOR_ENV, "   ")
    assert load_parameters().motor.name == "4490H-024B", "an empty variable is no choice"
    monkeypatch.setenv(MOTOR_ENV, "NOPE-1")
    with pytest.raises(ParameterError, match=rf"^{MOTOR_ENV}: unknown motor series 'NOPE'"):
        load_parameters()


def test_course_yaml_sets_the_default(data_copy):
    path = data_copy / "course.yaml"
    path.write_text(path.read_text().replace('default_motor: "4490H-024B"', f'default_motor: "{SECOND}"'))
    p = load_parameters(data_dir=data_copy)
    assert p.motor.name == SECOND and p.report_motor == "4490H-024B" and not p.report_applies
    assert load_parameters("012B", data_dir=data_copy).motor.name == "3564K-012B"
    path.write_text(path.read_text().replace(f'default_motor: "{SECOND}"', 'default_motor: "4490H-999B"'))
    with pytest.raises(ParameterError, match=r"unknown motor variant '999B'"):
        load_parameters(data_dir=data_copy)


def test_cli_accepts_series_winding_and_the_environment(monkeypatch, capsys):
    import json

    from nutrunner_helpers.__main__ import main

    # exit 1: the P-only clamping of this weaker motor does not reach 25 N m within t_max (said, not hidden)
    assert main(["report", "--motor", SECOND, "--format", "json"]) == 1
    out, err = capsys.readouterr()
    assert json.loads(out)["motor"] == SECOND and "clamp_p_peak_speed" in err
    monkeypatch.setenv(MOTOR_ENV, SECOND)
    assert main(["report", "--format", "json"]) == 1
    assert json.loads(capsys.readouterr().out)["motor"] == SECOND
    assert main(["report", "--motor", "XX-1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown motor series 'XX'" in err[0]


# -- rows: required and optional -------------------------------------------------------------
def _drop_row(path, key):
    lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
    kept = [line for line in lines if not line.startswith(f"  {key}:")]
    assert len(kept) == len(lines) - 1, key
    path.write_text("".join(kept), encoding="utf-8")


@pytest.mark.parametrize("key", sorted(MOTOR_REQUIRED_ROWS))
def test_a_missing_required_row_names_the_row_and_its_use(data_copy, key):
    _drop_row(data_copy / "motors" / "4490H.yaml", key)
    with pytest.raises(ParameterError) as exc:
        load_parameters(data_dir=data_copy)
    msg = str(exc.value)
    assert f"motors/4490H.yaml: rows.{key}: missing row" in msg and MOTOR_REQUIRED_ROWS[key] in msg
    assert "\n" not in msg


def test_a_missing_winding_value_names_the_row_and_its_use(data_copy):
    path = data_copy / "motors" / "4490H.yaml"
    path.write_text(path.read_text(encoding="utf-8").replace('"024B": 7.45,    ', ""), encoding="utf-8")
    with pytest.raises(ParameterError, match=r"rows\.rated_current\.values\.024B: missing key \(the workbook"
                                             r" needs it: the current limit"):
        load_parameters(data_dir=data_copy)


def test_an_optional_row_may_be_left_out(data_copy):
    _drop_row(data_copy / "motors" / "4490H.yaml", "rated_speed")
    p = load_parameters(data_dir=data_copy)
    assert p.motor.n_N is None and p.motor.M_N is not None
    table = {r["key"]: r for r in datasheet_table(data_dir=data_copy)}
    assert table["rated_speed"]["printed"] is None and table["rated_speed"]["unit"] == "not printed"


# -- the second datasheet, as printed --------------------------------------------------------
def _half(printed):
    """Relative rounding of a printed number: half a unit of its last digit."""
    return 0.5 * 10.0 ** Decimal(str(printed)).as_tuple().exponent / abs(printed)


@pytest.mark.parametrize("name", [n for n in available_motors() if n.startswith("3564K")])
def test_second_sheet_obeys_the_faulhaber_definitions(name):
    """Each column copied right: k_M = k_E, tau_m = R J/k_M^2, alpha_max = M_H/J and M_H = k_M U_N/R - C_0,
    each within the printed precision of the rows it uses (a value copied into the wrong column fails)."""
    m = load_motor(name)
    row = {r["key"]: r["printed"] for r in datasheet_table(name)}
    h = {k: _half(v) for k, v in row.items() if v}
    assert math.isclose(m.kM, m.kE, rel_tol=h["torque_constant"] + h["back_emf_constant"])
    assert math.isclose(m.tau_m, m.R * m.J / m.kM ** 2,
                        rel_tol=h["mechanical_time_constant"] + h["terminal_resistance"] + h["rotor_inertia"]
                        + 2 * h["torque_constant"])
    assert math.isclose(m.alpha_max, m.M_H / m.J,
                        rel_tol=h["angular_acceleration_max"] + h["stall_torque"] + h["rotor_inertia"])
    stall = m.kM * m.U_N / m.R - m.C0
    tol = (h["torque_constant"] + h["terminal_resistance"]) * (stall + m.C0) + h["stall_torque"] * m.M_H
    fits = abs(stall - m.M_H) <= tol + 0.005 * m.M_H                    # + 0.5 %: the sheet's own rounding
    # The 024 B column's printed R = 1,2 ohm does not fit its M_H; data/ says so in the row's note.
    assert fits == (name != "3564K-024B"), (name, stall, m.M_H)
    assert m.n_N is None, "the 3564 sheet prints no rated speed"


def test_the_definition_check_can_fail():
    m = load_motor(SECOND)
    assert not math.isclose(m.tau_m, m.R * m.J / m.kM ** 2 * 1.2, rel_tol=0.05)


# -- what follows the motor --------------------------------------------------------------------
def test_input_inertia_is_the_rotor_plus_the_gears_share():
    p, q = load_parameters(), load_parameters(SECOND)
    assert p.drivetrain.J1 == pytest.approx(13.567e-6, rel=1e-12), "the report's J1 for its motor"
    assert p.drivetrain.J_gears == q.drivetrain.J_gears == pytest.approx(13.567e-6 - 130e-7, rel=1e-9)
    assert q.drivetrain.J1 == pytest.approx(34e-7 + p.drivetrain.J_gears, rel=1e-12)
    assert q.drivetrain.J2 == p.drivetrain.J2


def test_supply_gear_ratio_and_current_limit_follow_the_motor():
    from nutrunner_helpers import tasks

    q = load_parameters(SECOND)
    assert tasks.limits(q) == (0.0, 36.0)
    assert tasks.gear_ratios(q)["n"] == pytest.approx(55 / 0.379, rel=1e-12)
    assert tasks.current_limit(q) == pytest.approx(5 * 1.71, rel=1e-12)


def test_rotor_larger_than_the_reports_j1_is_refused(data_copy):
    path = data_copy / "drivetrain.yaml"
    path.write_text(path.read_text().replace('{value: 130, unit: "gcm²"', '{value: 1000, unit: "gcm²"'))
    with pytest.raises(ParameterError, match=r"drivetrain\.yaml: values\.rotor_inertia_in_input_inertia: .* exceeds"):
        load_parameters(data_dir=data_copy)


# -- the report's values: for the report's motor only -------------------------------------------
def test_report_rows_of_another_motor_are_not_applicable():
    rows = report_rows(load_parameters(SECOND))
    status = {r["key"]: r["status"] for r in rows}
    assert {k for k, s in status.items() if s != NOT_APPLICABLE} <= MOTOR_INDEPENDENT | {
        k for k, s in status.items() if s == "not computed"}
    assert all(status[k] in ("reproduced", "differs") for k in MOTOR_INDEPENDENT)
    assert all(r["workbook"] is not None for r in rows if r["status"] == NOT_APPLICABLE)
    assert NOT_APPLICABLE in summary(rows)
    assert not any(s == NOT_APPLICABLE for s in (r["status"] for r in report_rows(load_parameters())))


def test_check_cell_says_not_applicable(capsys):
    q = load_parameters(SECOND)
    out = checks.report_check(q, "gear_ratio", 145.0)
    assert out["status"] == NOT_APPLICABLE and NOT_APPLICABLE in capsys.readouterr().out
    assert checks.report_check(load_parameters(), "gear_ratio", 145.0)["status"] == "differs"


def test_ci_reruns_the_notebooks_with_a_second_motor():
    """.ci/run's second-motor step names a motor that exists and is not the report's."""
    import re

    text = (DATA_DIR.parent / ".ci" / "run").read_text()
    second = re.search(r"^SECOND_MOTOR=(\S+)", text, flags=re.M).group(1)
    assert 'NUTRUNNER_MOTOR="$SECOND_MOTOR" pytest notebooks' in text and "unset NUTRUNNER_MOTOR" in text
    p = load_parameters(second)
    assert p.motor.name == second and not p.report_applies


def test_an_out_of_reach_rundown_is_flagged_and_its_cap_is_the_simulated_speed():
    """The supply's cap (closed form) equals the output speed of an open-loop run at the full supply."""
    from nutrunner_helpers import tasks

    for name, reachable in (("4490H-024B", True), (SECOND, False)):
        p = load_parameters(name)
        caps = tasks.rundown_speed_caps(p)
        u_max = tasks.limits(p)[1]
        _, rd = tasks.rundown_step(p, voltage=u_max, t_end=2.0)
        assert caps["voltage_cap"] == pytest.approx(rd["speed_out"], rel=1e-6), name
        _, met = tasks.rundown_pi(p)
        assert (met["infeasible"] == "") == reachable, (name, met["infeasible"])
    assert f"the {u_max:g} V supply holds at most" in met["infeasible"]
