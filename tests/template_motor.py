"""A motor entered from ``data/motors/TEMPLATE.yaml`` with only its required rows, in a data folder of its own.

Issue 23 part 8: an unusual motor is a course's normal case, so every notebook must run with a motor
that prints only the template's REQUIRED rows (no thermal rows, no rated torque or speed, no efficiency).
:func:`write_template_data` copies the workbook's ``data/`` into a new folder and writes there one
datasheet, built from the template itself (its rows, symbols and units as the template prints them),
keeping only the rows of :data:`MOTOR_REQUIRED_ROWS`.

The motor is made up for this test, with numbers used nowhere else in the workbook: a 36 V winding with
about half the 4490 H's no-load speed (4850 of 9700 min⁻¹) and half its rotor inertia (64 of 130 g cm²).
Its rows agree with one another as a real sheet's do (k_n = 1/k_E, k_M = k_E in SI, n_0 = k_n (U_N - R I_0),
k_M I_0 = C_0 + C_v n_0, M_H = k_M (U_N/R - I_0), tau_m = R J / (k_E k_M), alpha_max = M_H / J, to the digits
printed), so that the datasheet checks of notebook 02 test the model, not a typo.

Run as a script, it writes the folder and prints the two environment variables that select it::

    python tests/template_motor.py /tmp/template-data
    NUTRUNNER_DATA=/tmp/template-data NUTRUNNER_MOTOR=TPL36-036T pytest notebooks
"""
from __future__ import annotations

import shutil
import sys
from pathlib import Path

import yaml

from nutrunner_helpers.loading.parameters import TREE_DATA_DIR
from nutrunner_helpers.loading.schema import MOTOR_REQUIRED_ROWS

#: The made-up datasheet's series (the file's stem) and its one winding.
SERIES = "TPL36"
WINDING = "036T"
MOTOR = f"{SERIES}-{WINDING}"

#: The required rows as a sheet would print them, in the template's units (TEMPLATE.yaml's ``unit``).
VALUES = {
    "nominal_voltage": 36,             # V
    "terminal_resistance": 0.61,       # Ω
    "no_load_speed": 4850,             # min⁻¹  (4490 H 024 B: 9700)
    "no_load_current": 0.12,           # A
    "stall_torque": 4165,              # mNm
    "friction_torque_static": 4.6,     # mNm
    "friction_torque_dynamic": 8.0e-4,  # mNm/min⁻¹
    "speed_constant": 135,             # min⁻¹/V
    "back_emf_constant": 7.4,          # mV/min⁻¹
    "torque_constant": 70.7,           # mNm/A
    "terminal_inductance": 330,        # μH
    "mechanical_time_constant": 0.78,  # ms
    "rotor_inertia": 64,               # gcm²  (4490 H: 130)
    "angular_acceleration_max": 651,   # ·10³rad/s²
    "rated_current": 3.3,              # A
}


def template_datasheet(template: Path | None = None) -> dict:
    """The datasheet as a mapping: the template's required rows, each with its one value."""
    template = template or TREE_DATA_DIR / "motors" / "TEMPLATE.yaml"
    sheet = yaml.safe_load(template.read_text(encoding="utf-8"))
    missing = set(MOTOR_REQUIRED_ROWS) - set(VALUES)
    if missing:
        raise KeyError(f"the template motor gives no value for the required rows {sorted(missing)}")
    rows = {}
    for key, row in sheet["rows"].items():
        if key in MOTOR_REQUIRED_ROWS:
            rows[key] = {k: v for k, v in row.items() if k != "values"} | {"values": {WINDING: VALUES[key]}}
    return {"source": "made up for tests/template_motor.py (issue 23): the template's required rows only,"
                      " numbers used nowhere else",
            "series": SERIES, "variants": [WINDING], "default_variant": WINDING, "rows": rows}


def write_template_data(dst: Path, source: Path | None = None) -> str:
    """Copy the data folder ``source`` (default: the working tree's ``data/``) to ``dst`` and add the motor.

    Returns the motor's name for ``NUTRUNNER_MOTOR``.  ``dst`` must not exist.
    """
    dst = Path(dst)
    shutil.copytree(source or TREE_DATA_DIR, dst)
    text = yaml.safe_dump(template_datasheet(), allow_unicode=True, sort_keys=False, width=200)
    (dst / "motors" / f"{SERIES}.yaml").write_text(text, encoding="utf-8")
    return MOTOR


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: python tests/template_motor.py DIR   (DIR must not exist)")
    name = write_template_data(Path(sys.argv[1]))
    print(f"NUTRUNNER_DATA={Path(sys.argv[1]).resolve()} NUTRUNNER_MOTOR={name}")
