"""The winding law: the same motor rewound with another number of turns, as a datasheet.

A motor rewound with ``N`` times the turns (the same copper volume, so wire of
``1/N`` times the cross-section) keeps its magnetic circuit, its rotor and its
housing.  Its constants then scale as

* ``k_M``, ``k_E`` and ``U_N`` with ``N`` (the flux linked grows with the turns;
  the nominal voltage is chosen to keep the no-load speed);
* ``R`` and ``L`` with ``N**2`` (``N`` times the length of wire of ``1/N`` the
  section; the inductance with the square of the turns);
* ``k_n``, ``k_I``, ``I_0`` and the rated current with ``1/N``;
* everything else unchanged: the rotor inertia, the friction torques, the
  stall and rated torques, the speeds, the time constants, the efficiency and
  every thermal row.

:func:`rewound_sheet` applies the law to one winding of a datasheet (as
:mod:`.parameters` reads it, the values in the sheet's printed units) and
returns a one-winding datasheet that :func:`~.parameters.load_motor` reads as
any other.  The law is checked against the 4490 H's three printed windings in
``tests/test_windings.py``.
"""
from __future__ import annotations

import math

__all__ = ["SCALING", "rewound_sheet", "printed"]

#: The exponent of the turns ratio ``N`` for each row a rewinding changes; rows not listed keep their value.
SCALING = {
    "nominal_voltage": 1,
    "terminal_resistance": 2,
    "no_load_current": -1,
    "speed_constant": -1,
    "back_emf_constant": 1,
    "torque_constant": 1,
    "current_constant": -1,
    "terminal_inductance": 2,
    "rated_current": -1,
}


def printed(value: float, digits: int = 3) -> float:
    """``value`` rounded to ``digits`` significant digits, as a datasheet prints it.

    Parameters
    ----------
    value : float
        A datasheet value [its row's printed unit, e.g. Ω]; returned in the same unit.
    digits : int
        Significant digits kept.
    """
    if value == 0 or not math.isfinite(value):
        return value
    return float(f"{value:.{digits}g}")


def rewound_sheet(sheet: dict, winding: str, turns: float, name: str, series: str) -> dict:
    """A one-winding datasheet: ``winding`` of ``sheet`` rewound with ``turns`` times its turns.

    Parameters
    ----------
    sheet : dict
        A datasheet as ``data/motors/*.yaml`` holds it (``rows: {key: {unit, values: {winding: value}}}``).
    winding : str
        The winding of ``sheet`` to rewind, e.g. ``"024B"``.
    turns : float
        The turns ratio ``N`` [-], new turns over the winding's; positive.
    name : str
        The new winding's name (no dash), e.g. ``"030R"``.
    series : str
        The new sheet's series, e.g. ``"4490H rewound"``.

    Returns
    -------
    dict
        The datasheet, rows in the sheet's own units, each value printed to three significant digits
        (:func:`printed`) where the law changes it.
    """
    if not (isinstance(turns, (int, float)) and math.isfinite(turns) and turns > 0):
        raise ValueError(f"rewound_sheet: the turns ratio must be a positive number, got {turns!r}")
    if winding not in sheet.get("variants", ()):
        raise ValueError(f"rewound_sheet: {winding!r} is not a winding of the sheet ({sheet.get('variants')})")
    if "-" in name:
        raise ValueError(f"rewound_sheet: a winding's name holds no dash, got {name!r}")
    rows = {}
    for key, row in sheet["rows"].items():
        if winding not in row.get("values", {}):
            continue
        value = row["values"][winding]
        if key in SCALING:
            value = printed(value * turns ** SCALING[key])
        rows[key] = {k: v for k, v in row.items() if k != "values"} | {"values": {name: value}}
    return {"source": f"{sheet.get('series', '')} {winding} rewound with {turns:.4g} times its turns by the winding law"
                      " (nutrunner_helpers.loading.windings): not a printed sheet",
            "series": series, "variants": [name], "default_variant": name, "rows": rows}
