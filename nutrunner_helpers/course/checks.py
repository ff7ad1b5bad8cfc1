"""Check cells and exercise checks that speak to a student.

``assert_close`` compares a computed value with an *independent* expectation
(a closed form, or another model form) and fails with a message that says
what was compared.  ``report_check`` puts the report's value beside the
workbook's, within the report's printed precision, and says whether it is
reproduced; only the row's own computation runs for its explanation.  The ``exercise_*`` functions check a student's answer and
explain what is wrong; they return True or False and never raise for a
wrong answer.  Every check is imported here by name, so that ``checks.exercise_NN_*``
is the one call a notebook makes; :func:`~.core.registry` lists the same checks with
their notebooks.
"""
from __future__ import annotations

import math

from ..loading.text import pretty_unit
from ..studies.report import NOT_APPLICABLE, applies, compare, row_result, tolerance_text  # noqa: F401  (re-exported)
from .core import Answer
from .exercises import (
    exercise_01_dc_gain,
    exercise_02_no_load_current,
    exercise_03_gains,
    exercise_04_reduction_error,
    exercise_05_gear_set,
    exercise_06_time_constant,
    exercise_07_gains,
    exercise_08_angle,
    exercise_09_gains,
    exercise_10_aim_torque,
    exercise_11_nuts,
)
from .exercises_bolt import exercise_15_torque
from .exercises_capability import exercise_16_capability
from .exercises_cascade import exercise_13_cascade_gains, exercise_14_final_speed
from .exercises_digital import exercise_19_phase_margin
from .exercises_frequency import exercise_18_margins
from .exercises_heat import exercise_17_derated_current

__all__ = ["assert_close", "compare", "tolerance_text", "report_check", "applies", "NOT_APPLICABLE", "said",
           "report_note", "Answer",
           "exercise_01_dc_gain", "exercise_02_no_load_current", "exercise_03_gains", "exercise_04_reduction_error",
           "exercise_05_gear_set", "exercise_06_time_constant", "exercise_07_gains", "exercise_08_angle",
           "exercise_09_gains", "exercise_10_aim_torque", "exercise_11_nuts", "exercise_13_cascade_gains",
           "exercise_14_final_speed", "exercise_15_torque", "exercise_16_capability", "exercise_17_derated_current",
           "exercise_18_margins",
           "exercise_19_phase_margin"]


def assert_close(what: str, value: float, expected: float, rel: float | None = None,
                 abs_tol: float | None = None, unit: str = "") -> None:
    """Assert ``value`` ~ ``expected`` within ``rel`` (relative) or ``abs_tol``.

    Parameters
    ----------
    what : str
        What is compared, for the message.
    value : float
        The computed value [``unit``].
    expected : float
        The independent expectation [``unit``].
    rel : float, optional
        Relative tolerance [-] (default ``None``: not used).
    abs_tol : float, optional
        Absolute tolerance [``unit``] (default ``None``: not used); give ``rel`` or ``abs_tol``.
    unit : str, optional
        The unit of both values, for the message (default ``""``).
    """
    value, expected = float(value), float(expected)
    unit = pretty_unit(unit)
    if not math.isfinite(value):
        raise AssertionError(f"{what}: got {value}, a number that is not finite")
    diff = abs(value - expected)
    ok_rel = rel is not None and diff <= rel * abs(expected)
    ok_abs = abs_tol is not None and diff <= abs_tol
    if not (ok_rel or ok_abs):
        tol = f"rel {rel:g}" if rel is not None else f"abs {abs_tol:g} {unit}"
        raise AssertionError(
            f"{what}: {value:.6g} {unit} differs from the expected {expected:.6g} {unit} "
            f"by {diff:.3g} {unit} (relative {diff / abs(expected) if expected else float('inf'):.2e}), "
            f"allowed {tol}")
    print(f"ok  {what}: {value:.6g} {unit} (expected {expected:.6g}, "
          f"rel. diff {diff / abs(expected) if expected else diff:.1e})")


def said(row: dict) -> str:
    """What a discussion says of a :func:`report_check` row: reproduced, not reproduced, or not applicable.

    Parameters
    ----------
    row : dict
        A row of :func:`report_check` (its ``status``).
    """
    if row["status"] == NOT_APPLICABLE:
        return NOT_APPLICABLE
    return "reproduced" if row["status"] == "reproduced" else "not reproduced"


def report_note(params) -> str:
    """A line for a discussion when the loaded motor is not the report's (else ``""``).

    Parameters
    ----------
    params : Parameters
        The loaded parameters; uses ``report_applies``, ``report_motor`` and ``motor.name``.
    """
    if params.report_applies:
        return ""
    return (f"*The report's values quoted below were computed for the {params.report_motor}; this notebook"
            f" runs the {params.motor.name}, so they are {NOT_APPLICABLE} and are quoted only for"
            f" orientation.*\n\n")


def report_check(params, key: str, value_si: float) -> dict:
    """Print the workbook's value beside the report's, in the report's display unit.

    Returns a dict with ``workbook``, ``report``, ``rel_diff`` and ``status``
    (``reproduced`` within the report's printed precision, or the wider
    tolerance ``report_results.yaml`` states with its reason; else
    ``differs``, with the physical explanation printed; or ``not applicable
    to this motor`` when the loaded motor is not the report's, the workbook's
    value printed alone).  Only the row's own computation is run for the
    explanation (see :func:`report.row_result`).

    Parameters
    ----------
    params : Parameters
        The loaded parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`).
    key : str
        The result's key in ``report_results.yaml``.
    value_si : float
        The workbook's value in the result's SI unit [SI].
    """
    row = row_result(params, key, value_si)
    rr = params.report[key]
    shown = pretty_unit(rr.display_unit or "")
    if row["status"] == NOT_APPLICABLE:
        print(f"{key}: workbook {row['workbook']:.5g} {shown} | report: {NOT_APPLICABLE}"
              f" ({row['note']})")
        return {k: row[k] for k in ("key", "workbook", "report", "rel_diff", "status")}
    reltxt = "" if row["rel_diff"] is None else f", rel. diff {100 * row['rel_diff']:+.2f} %"
    print(f"{key}: workbook {row['workbook']:.5g} {shown} | report {row['report']:.5g} {shown}"
          f" ({rr.figure or rr.section}){reltxt} -> {row['status']} (tolerance {tolerance_text(rr)})")
    if row["status"] != "reproduced" and row["note"]:
        print("    why: " + row["note"])
    return {k: row[k] for k in ("key", "workbook", "report", "rel_diff", "status")}
