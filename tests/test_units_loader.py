"""The loader: pint's traps are guarded, good data loads in SI, bad data speaks."""
import dataclasses
import math

import pint
import pytest
import yaml

from nutrunner_helpers.loading.parameters import ParameterError, load_motor, load_parameters
from nutrunner_helpers.loading.units import normalise_unit, parse_quantity, ureg


# -- pint's known traps -------------------------------------------------------
def test_raw_pint_reads_Nm_as_a_yarn_count_and_we_do_not():
    raw = ureg.Quantity(1, "Nm")
    assert raw.dimensionality != ureg.Quantity(1, "N*m").dimensionality, \
        "pint changed: 'Nm' no longer parses as a yarn count; the guard may be obsolete"
    assert parse_quantity(1, "Nm").to("N*m").magnitude == pytest.approx(1.0)
    assert parse_quantity(2635, "mNm").to("N*m").magnitude == pytest.approx(2.635)


def test_raw_pint_drops_two_pi_on_per_minute_and_we_keep_it():
    assert ureg.Quantity(9700, "1/min").to("rad/s").magnitude == pytest.approx(161.67, rel=1e-4)
    for spelling in ("min⁻¹", "min^-1", "1/min", "min-1"):
        q = parse_quantity(9700, spelling)
        assert q.to("rad/s").magnitude == pytest.approx(9700 * 2 * math.pi / 60), spelling


def test_per_minute_inside_a_compound_unit_keeps_two_pi():
    kE = parse_quantity(2.53, "mV/min⁻¹").to("V*s/rad").magnitude
    assert kE == pytest.approx(2.53e-3 * 60 / (2 * math.pi))
    slope = parse_quantity(3.6, "min⁻¹/mNm").to("rad/s/(N*m)").magnitude
    assert slope == pytest.approx(3.6 * 2 * math.pi / 60 * 1e3)


def test_capital_Ohm_and_gcm2_are_normalised():
    with pytest.raises(pint.errors.UndefinedUnitError):
        ureg.Quantity(1, "Ohm")
    assert parse_quantity(0.22, "Ohm").to("ohm").magnitude == pytest.approx(0.22)
    assert parse_quantity(0.22, "Ω").to("ohm").magnitude == pytest.approx(0.22)
    assert parse_quantity(130, "gcm²").to("kg*m^2").magnitude == pytest.approx(1.3e-5)
    assert normalise_unit("μH") == "uH"


# -- good data ----------------------------------------------------------------
def test_torque_constant_equals_back_emf_constant_in_si(params):
    m = params.motor
    assert m.kM == pytest.approx(0.0242)
    assert m.kE == pytest.approx(0.02416, rel=2e-4)
    assert m.kM == pytest.approx(m.kE, rel=2e-3), "in SI, N m/A and V s/rad are the same unit"


def test_no_load_speed_loads_with_two_pi(params):
    assert params.motor.n0 == pytest.approx(1015.8, rel=1e-4)


def test_values_are_plain_floats_and_frozen(params):
    assert type(params.motor.R) is float and params.motor.R == pytest.approx(0.22)
    assert params.motor.L == pytest.approx(73e-6)
    assert params.motor.J == pytest.approx(1.3e-5)
    assert params.motor.Cv == pytest.approx(7.72e-7 * 60 / (2 * math.pi))
    with pytest.raises(dataclasses.FrozenInstanceError):
        params.motor.R = 1.0


@pytest.mark.parametrize("variant,stall", [("024B", 2.635), ("036B", 2.760), ("048B", 2.978)])
def test_all_three_variants_load(variant, stall):
    m = load_motor(variant)
    assert m.variant == variant and m.M_H == pytest.approx(stall)


def test_variant_name_is_forgiving_about_spaces_and_case():
    assert load_motor("024 b").variant == "024B"


def test_every_file_names_its_source(params):
    assert set(params.sources) >= {"motors/4490H.yaml", "drivetrain.yaml", "screw.yaml",
                                   "battery.yaml", "tool.yaml"}
    assert all(len(s) > 10 for s in params.sources.values())


def test_tasks_and_limits_load_in_si(params):
    lim = params.tasks["limits"]
    assert (lim["voltage_min"], lim["voltage_max"]) == (0.0, 24.0)
    assert lim["current_max_ratio"] == pytest.approx(5.0)
    assert params.battery.capacity == pytest.approx(2.5 * 3600)
    assert params.tool.max_speed == pytest.approx(587 * 2 * math.pi / 60)


# -- bad data: each case with its own message --------------------------------
def _edit(path, fn):
    doc = yaml.safe_load(path.read_text())
    fn(doc)
    path.write_text(yaml.safe_dump(doc, allow_unicode=True))


def test_malformed_yaml(data_copy):
    (data_copy / "drivetrain.yaml").write_text("values: {transmission_stiffness: [1, 2\n")
    with pytest.raises(ParameterError, match=r"drivetrain.yaml: malformed YAML at line \d+"):
        load_parameters(data_dir=data_copy)


def test_missing_key(data_copy):
    _edit(data_copy / "drivetrain.yaml", lambda d: d["values"].pop("joint_damping"))
    with pytest.raises(ParameterError, match=r"drivetrain.yaml: values.joint_damping: missing key"):
        load_parameters(data_dir=data_copy)


@pytest.mark.parametrize("bad", ["abc", ".nan", "true"])
def test_non_numeric_or_nan_value(data_copy, bad):
    path = data_copy / "screw.yaml"
    text = path.read_text().replace("{value: 1.25,", f"{{value: {bad},")
    path.write_text(text)
    with pytest.raises(ParameterError, match=r"screw.yaml: values.pitch: expected a (finite )?number"):
        load_parameters(data_dir=data_copy)


def test_unit_of_the_wrong_dimension(data_copy):
    path = data_copy / "motors/4490H.yaml"
    text = path.read_text()
    line = next(l for l in text.splitlines() if l.strip().startswith("terminal_resistance:"))
    path.write_text(text.replace(line, line.replace('unit: "Ω"', 'unit: "mNm"')))
    with pytest.raises(ParameterError) as exc:
        load_parameters(data_dir=data_copy)
    msg = str(exc.value)
    assert "motors/4490H.yaml: rows.terminal_resistance" in msg
    assert "expected an electrical resistance" in msg and "got 'mNm'" in msg


def test_unknown_unit(data_copy):
    _edit(data_copy / "battery.yaml", lambda d: d["values"]["voltage"].update(unit="Volts per banana"))
    with pytest.raises(ParameterError, match=r"battery.yaml: values.voltage: unknown unit"):
        load_parameters(data_dir=data_copy)


@pytest.mark.parametrize("value", [0, -0.22])
def test_non_positive_value(data_copy, value):
    _edit(data_copy / "motors/4490H.yaml",
          lambda d: d["rows"]["terminal_resistance"]["values"].update({"024B": value}))
    with pytest.raises(ParameterError, match=r"terminal_resistance.values.024B: must be positive"):
        load_parameters(data_dir=data_copy)


def test_unknown_variant():
    with pytest.raises(ParameterError, match=r"unknown motor variant '099B'; choose one of 024B, 036B, 048B"):
        load_parameters("099B")


def test_yaml_tag_that_would_construct_python_objects(data_copy):
    path = data_copy / "tool.yaml"
    path.write_text(path.read_text() + "\nevil: !!python/object/apply:os.system ['echo pwned']\n")
    with pytest.raises(ParameterError, match=r"tool.yaml: refused YAML tag"):
        load_parameters(data_dir=data_copy)


def test_missing_file(data_copy):
    (data_copy / "screw.yaml").unlink()
    with pytest.raises(ParameterError, match=r"screw.yaml: file not found"):
        load_parameters(data_dir=data_copy)


def test_parameter_error_is_a_value_error():
    assert issubclass(ParameterError, ValueError)


def test_rounded_shows_floats_to_their_digits_and_keeps_the_rest():
    from nutrunner_helpers.loading.text import rounded

    doc = {"final_speed_rpm": 59.99999999999999, "window": [22.5, 27.500000000000004], "verdict": "OK", "n": 3,
           "nok": [], "x": None}
    assert rounded(doc) == {"final_speed_rpm": 60.0, "window": [22.5, 27.5], "verdict": "OK", "n": 3, "nok": [],
                            "x": None}
    assert rounded(1.23456789012345) == 1.23456789 and rounded(1.23456789012345, 3) == 1.23
