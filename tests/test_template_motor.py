"""A motor entered from data/motors/TEMPLATE.yaml with only its required rows runs every notebook (issue 23).

The fast tests (default ``pytest``) check the made-up datasheet of :mod:`template_motor` itself.  The
one that executes all notebooks with it under nbval is marked ``template`` (the whole series once more):
``pytest -n 0 -m template tests/test_template_motor.py``, a step of .ci/run.
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest
import yaml
from template_motor import MOTOR, SERIES, VALUES, write_template_data

from nutrunner_helpers.loading.parameters import (
    OPTIONAL_MOTOR_ROWS,
    TREE_DATA_DIR,
    MotorParams,
    load_motor,
    load_parameters,
)
from nutrunner_helpers.loading.schema import MOTOR_REQUIRED_ROWS
from nutrunner_helpers.tools.edition import notebook_paths


@pytest.fixture(scope="module")
def template_data(tmp_path_factory) -> Path:
    data = tmp_path_factory.mktemp("template") / "data"
    assert write_template_data(data) == MOTOR
    return data


def test_the_motor_has_the_template_s_required_rows_only(template_data):
    sheet = yaml.safe_load((template_data / "motors" / f"{SERIES}.yaml").read_text(encoding="utf-8"))
    template = yaml.safe_load((TREE_DATA_DIR / "motors" / "TEMPLATE.yaml").read_text(encoding="utf-8"))
    assert set(sheet["rows"]) == set(MOTOR_REQUIRED_ROWS)
    for key, row in sheet["rows"].items():
        assert row["unit"] == template["rows"][key]["unit"], key        # the units as the template prints them
    m = load_motor(MOTOR, template_data)
    optional = [f.name for f in MotorParams.__dataclass_fields__.values() if f.default is None]
    assert optional and all(getattr(m, a) is None for a in optional), "an optional row was given"
    assert m.M_N is None and m.n_N is None and m.R_th1 is None
    assert OPTIONAL_MOTOR_ROWS <= set(template["rows"]) - set(sheet["rows"])


def test_the_motor_is_a_consistent_sheet_unlike_the_others(template_data):
    """Its rows agree as a real sheet's do (to about their printed digits), and it is no copy of a real sheet."""
    m, ref = load_motor(MOTOR, template_data), load_parameters().motor
    assert m.U_N == 36.0
    assert 0.45 < m.n0 / ref.n0 < 0.55 and 0.45 < m.J / ref.J < 0.55        # about half the 4490 H's
    assert m.kM == pytest.approx(m.kE, rel=1e-3) and m.k_n * m.kE == pytest.approx(1.0, rel=2e-3)
    assert m.n0 == pytest.approx(m.k_n * (m.U_N - m.R * m.I0), rel=2e-3)
    assert m.kM * m.I0 == pytest.approx(m.C0 + m.Cv * m.n0, rel=2e-3)
    assert m.M_H == pytest.approx(m.kM * (m.U_N / m.R - m.I0), rel=2e-3)
    assert m.tau_m == pytest.approx(m.R * m.J / (m.kE * m.kM), rel=5e-3)
    assert m.alpha_max == pytest.approx(m.M_H / m.J, rel=2e-3)
    used = set()
    for path in (TREE_DATA_DIR / "motors").glob("*.yaml"):
        if path.stem != "TEMPLATE":
            for row in yaml.safe_load(path.read_text(encoding="utf-8"))["rows"].values():
                used |= {float(v) for v in row["values"].values()}
    mine = {float(v) for k, v in VALUES.items() if k != "nominal_voltage"}     # 36 V: the brief's supply, as the 036 B windings'
    assert not mine & used, f"numbers of a real sheet reused: {sorted(mine & used)}"


@pytest.mark.template
def test_every_notebook_runs_with_the_template_motor(template_data, tmp_path):
    """All notebooks under nbval, with NUTRUNNER_DATA at the folder that holds the motor and NUTRUNNER_MOTOR naming it."""
    env = dict(os.environ, NUTRUNNER_DATA=str(template_data), NUTRUNNER_MOTOR=MOTOR)
    notebooks = notebook_paths()
    run = subprocess.run([sys.executable, "-m", "pytest", "--nbval-lax", "--nbval-current-env", "-p", "no:cacheprovider",
                          "-n", "auto", "--dist", "loadfile", "-q", "-o", "addopts=", *map(str, notebooks)],
                         capture_output=True, text=True, cwd=tmp_path, env=env, timeout=900)
    tail = run.stdout.strip().splitlines()[-1] if run.stdout.strip() else run.stderr[-500:]
    assert run.returncode == 0, run.stdout[-4000:]
    cells = sum(c.cell_type == "code" for p in notebooks for c in nbformat.read(p, 4).cells)
    assert f"{cells} passed" in tail, f"expected every code cell of {len(notebooks)} notebooks with {MOTOR}: {tail}"


def test_the_heat_model_names_the_rows_it_misses(template_data):
    from nutrunner_helpers import workshift

    assert workshift.missing_heat_rows(load_parameters()) == ()
    assert workshift.heat_not_applicable(load_parameters()) is None
    params = load_parameters(MOTOR, template_data)
    missing = workshift.missing_heat_rows(params)
    assert missing == ("thermal_resistance_winding_housing", "thermal_resistance_housing_ambient",
                       "thermal_time_constant_winding", "thermal_time_constant_motor",
                       "winding_temperature_max", "ambient_temperature")
    line = workshift.heat_not_applicable(params)
    assert line.startswith("not applicable to this motor") and all(k in line for k in missing) and "\n" not in line
