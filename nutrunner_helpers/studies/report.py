"""The reproduction report: every result of the report, recomputed.

Each entry of ``data/report_results.yaml`` belongs to one *group*: the
smallest computation that yields it (a motor step, the speed PI, an aim
torque search, ...).  A group computes only what its rows need, once per set
of parameters (cached by their values, not by object identity), and returns
the rows' values with the numbers their explanations quote.  So a check cell
of notebook 03 computes the speed PI and nothing else, and a group that
cannot be computed for the given data (a search with no root, a target never
reached) marks its rows "not computed" with the reason, while every other row
still prints.

:func:`report_rows` puts the report's value beside each workbook value with a
status; ``python -m nutrunner_helpers report`` prints it and exits 1 when a
row could not be computed.
"""
from __future__ import annotations

import json
import math
from collections import OrderedDict

import numpy as np

from ..loading.parameters import Parameters
from ..loading.text import md_escape, pretty_unit
from ..loading.units import convert, to_si
from ..models import motor as _motor
from ..models.simulation import SimulationError
from . import tasks as T

__all__ = ["workbook_values", "report_rows", "format_rows", "reason", "summary", "in_display_unit", "explain", "compare", "tolerance_text",
           "row_result", "applies", "GROUP_OF", "TASK_OF_SECTION", "MOTOR_INDEPENDENT",
           "NOT_APPLICABLE", "STATUSES"]

#: The status of a row whose report value was computed for another motor.
NOT_APPLICABLE = "not applicable to this motor"
#: Every status a row can have.
STATUSES = ("reproduced", "differs", NOT_APPLICABLE, "not computed")

#: Report results that no motor row enters (the screw alone): they apply to any motor.
MOTOR_INDEPENDENT = frozenset({"screw_joint_stiffness"})


def applies(params, key: str) -> bool:
    """True when the report's value of ``key`` applies to the loaded motor.

    The report's results were computed for one motor (``course.yaml``
    ``report_motor``); for another, only the rows of :data:`MOTOR_INDEPENDENT`
    can be compared with it.

    Parameters
    ----------
    params : Parameters
        The loaded parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`). Uses ``report_applies``.
    key : str
        A result's key in ``report_results.yaml``.
    """
    return params.report_applies or key in MOTOR_INDEPENDENT

TASK_OF_SECTION = {
    "2": "02 motor verification", "3": "03 speed PI", "4": "04 model reduction",
    "5": "05 gear ratio", "6": "06 rundown model", "7": "07 rundown speed control",
    "8": "08 clamping model", "9": "09 clamping control", "10": "10 stress and friction",
    "11": "11 energy",
}


# -- comparing one value with one report result ---------------------------------
def compare(rr, value_si: float):
    """Compare a workbook value with one report result.

    The comparison is made in the unit the report prints (``rr.unit``), with
    the absolute tolerance ``rr.tolerance`` (by default half a unit of the
    report's last printed digit); an ``upper_bound`` result is reproduced
    when the workbook's value does not exceed it.  Returns ``(workbook,
    report, rel_diff, reproduced)`` with the two values in the result's
    display unit.

    Parameters
    ----------
    rr : ReportResult
        One result of ``report_results.yaml`` (``params.report[key]``).
    value_si : float
        The workbook's value in the result's SI unit ``rr.si_unit`` [SI].
    """
    per_printed = to_si(1.0, rr.unit or "dimensionless", rr.si_unit or "dimensionless")
    wb_printed = float(value_si) / per_printed
    if not math.isfinite(wb_printed):
        ok = False
    elif rr.comparison == "upper_bound":
        ok = wb_printed <= rr.printed
    else:
        ok = abs(wb_printed - rr.printed) <= rr.tolerance
    unit = rr.display_unit or "dimensionless"
    wb = float(convert(value_si, rr.si_unit or "dimensionless", unit))
    rep = float(convert(rr.value, rr.si_unit or "dimensionless", unit))
    rel = None if rep == 0 else (wb - rep) / abs(rep)
    return wb, rep, rel, ok


def tolerance_text(rr) -> str:
    """The tolerance of a report result, as a student reads it.

    Parameters
    ----------
    rr : ReportResult
        One result of ``report_results.yaml`` (``params.report[key]``).
    """
    if rr.comparison == "upper_bound":
        return "an upper bound: reproduced when below it"
    unit = pretty_unit(rr.unit or "")
    unit = f" {unit}" if unit else ""
    why = rr.tolerance_note or "half a unit of the report's last printed digit"
    return f"±{rr.tolerance:g}{unit}, {why}"


# -- the groups: one computation each, and the rows it yields ------------------
def _g_motor_verification(p):
    m = p.motor
    ver = T.motor_verification(p)
    v = {"no_load_current": ver["no_load_current"], "peak_angular_acceleration": ver["peak_acceleration"],
         "no_load_speed": ver["no_load_speed"], "mechanical_time_constant": ver["time_constant"]}
    ctx = dict(I0_model=ver["no_load_current"], I0_sheet=m.I0, I0_formula=ver["datasheet_no_load_current_formula"],
               alpha_formula=ver["datasheet_alpha_max_formula"], w0_model=ver["no_load_speed"],
               accel_report_pct=100 * (1 - p.report["peak_angular_acceleration"].value / ver["peak_acceleration"]),
               n0_model_rpm=float(convert(ver["no_load_speed"], "rad/s", "rpm")),
               n0_sheet_rpm=float(convert(m.n0, "rad/s", "rpm")),
               n0_deficit_pct=100 * (1 - ver["no_load_speed"] / m.n0))
    return v, ctx


def _g_speed_pi(p):
    _, met = T.speed_pi(p)
    task = p.tasks["speed_pi"]
    v = {"speed_pi_peak_current": met["peak_current"], "speed_pi_peak_voltage": met["peak_voltage"],
         "speed_pi_overshoot": met["overshoot"] / 100.0}
    ctx = dict(pi_kp=task["kp"], pi_ref=task["reference"], pi_u_peak=met["peak_voltage"],
               pi_kp_for_report=p.report["speed_pi_peak_voltage"].value / task["reference"])
    return v, ctx


def _g_poles(p):
    poles = _motor.motor_poles(p.motor)
    if np.iscomplexobj(poles) and np.any(np.abs(np.imag(poles)) > 0):
        raise ValueError(f"the motor's poles are complex ({poles[0]:.4g}, {poles[1]:.4g} 1/s):"
                         " there is no slow and fast real pole to compare")
    return {"pole_1": float(np.real(poles[0])), "pole_2": float(np.real(poles[1]))}, {}


def _g_gear(p):
    g = T.gear_ratios(p)
    return {"gear_ratio": g["n"], "stage_ratio": g["n_stage"]}, {}


def _g_rundown_step(p):
    res, rd = T.rundown_step(p)
    cr = res.crossings(lambda r: r["angle_motor"] - r["speed_motor"], 0.0)
    up = [tc for tc, d in cr if d > 0]
    if not up:
        raise ValueError("phi1 [rad] never meets phi1' [rad/s] within the step")
    v = {"rundown_time_constant": rd["time_constant"], "rundown_output_speed": rd["speed_out"],
         "rundown_output_speed_fig19": rd["speed_out"], "rundown_motor_speed": rd["speed_motor"],
         "bare_motor_time_constant": rd["bare_motor_tau"], "bare_motor_output_speed": rd["bare_motor_speed_out"],
         "rundown_settling_time": rd["settling_time_2pct"], "rundown_angle_speed_crossing": float(up[0])}
    return v, {}


def _g_rundown_pi(p):
    _, met = T.rundown_pi(p)
    pieces = met["pieces"]
    ramps = [abs(x["error_percent"]) for x in pieces if x["kind"] != "flat"]
    flats = [abs(x["error_percent"]) for x in pieces if x["kind"] == "flat"]
    if not ramps or not flats:
        raise ValueError("the rundown profile in tasks.yaml needs a ramp and a flat section")
    v = {"rundown_pi_ramp_error": max(ramps) / 100, "rundown_pi_flat_error": flats[0] / 100}
    prof = T.rundown_profile(p)
    Kv = met["velocity_constant"]
    lag_per_slope = (1.0 / Kv if Kv > 0 else math.inf) + p.drivetrain.d_j / p.drivetrain.k_t
    ramp_time = float(prof.times[1] - prof.times[0])
    ctx = dict(Kv=Kv, ramp_time=ramp_time,
               ramp_time_for_report=lag_per_slope / p.report["rundown_pi_ramp_error"].value)
    return v, ctx


def _g_clamping_steady(p):
    ss = T.clamping_steady_state(p)
    v = {"screw_joint_stiffness": ss["k_j"], "clamping_torque_24V": ss["torque"],
         "clamping_angle": ss["phi2"], "clamping_angle_revolutions": ss["phi2"]}
    ctx = dict(kj=ss["k_j"], kj_rounding_pct=100 * (p.report["screw_joint_stiffness"].value / ss["k_j"] - 1),
               stall_out=ss["torque"], phi24=ss["phi2"], phi24_turns=ss["revolutions"],
               report_angle_turns=p.report["clamping_angle"].value / (2 * np.pi),
               U=p.tasks["clamping_open_loop"]["voltage"])
    return v, ctx


def _reached(res, what):
    if res.stop_time is None:
        raise ValueError(f"{what}: the run did not reach its target ({res.status})")


def _g_clamp_p(p):
    res, mp = T.clamping_run(p, T.clamping_controller(p, "P"))
    _reached(res, "P control")
    return {"clamp_p_peak_speed": mp["peak_speed_out"]}, {}


def _g_clamp_pi(p):
    res, mpi = T.clamping_run(p, T.clamping_controller(p, "PI"))
    _reached(res, "PI control")
    ref = p.tasks["clamping_control"]["reference"]
    kpf = ref / mpi["speed_out_end"]
    v = {"clamp_pi_error": mpi["speed_error"] / 100, "clamp_pi_speed": mpi["speed_out_end"],
         "prefilter_gain": kpf, "prefilter_kp": T.clamping_controller(p, "P").kp / kpf}
    kpf_printed = p.tasks["clamping_control"]["prefilter_gain"]
    ctx = dict(pi_speed=mpi["speed_out_end"], kpf_model=kpf, kpf_printed=kpf_printed,
               kpf_from_report=ref / p.report["clamp_pi_speed"].value)
    return v, ctx


def _g_clamp_prefilter(p):
    res, mpf = T.clamping_run(p, T.clamping_controller(p, "PI+prefilter"))
    _reached(res, "PI with prefilter")
    pi_values, _, pi_error = _group(p, "clamping PI")
    if pi_error is not None:
        raise ValueError(f"needs the PI's held speed: {pi_error}")
    kpf_model = pi_values["prefilter_gain"]
    kpf_printed = p.tasks["clamping_control"]["prefilter_gain"]
    ctx = dict(kpf_printed=kpf_printed, kpf_model=kpf_model, kpf_excess_pct=100 * (kpf_printed / kpf_model - 1),
               pf_speed_error=-mpf["speed_error"])
    return {"clamp_prefilter_error": abs(mpf["speed_error"]) / 100}, ctx


def _pf(p):
    return T.clamping_controller(p, "PI+prefilter")


def _g_stress_first(p):
    first = p.tasks["stress_friction"]["target_torque_first"]
    res, m0 = T.clamping_run(p, _pf(p), first, mu=0.0)
    _reached(res, f"the {first:g} N m stop without friction")
    ctx = dict(kj=T.clamping_steady_state(p)["k_j"],
               angle_kj_report=(first - p.drivetrain.d_j * m0["speed_out_end"]) / p.report["screw_joint_stiffness"].value)
    return {"stress_25Nm": m0["stress"], "angle_25Nm": m0["angle"]}, ctx


def _g_aim_yield(p):
    return {"aim_torque_yield": T.aim_torque_for_stress(p, _pf(p), mu=0.0)}, {}


def _g_stress_friction(p):
    first = p.tasks["stress_friction"]["target_torque_first"]
    res, m1 = T.clamping_run(p, _pf(p), first, mu=p.screw.mu)
    _reached(res, f"the {first:g} N m stop with friction")
    return {"stress_25Nm_friction": m1["stress"], "angle_25Nm_friction": m1["angle"]}, {}


def _g_aim_friction(p):
    aim = T.aim_torque_for_stress(p, _pf(p), mu=p.screw.mu)
    T_final = p.tasks["stress_friction"]["target_torque_final"]
    return {"aim_torque_friction": aim}, dict(aim_fric=aim, T_final=T_final,
                                              aim_excess_pct=100 * (T_final / aim - 1))


def _g_final(p):
    res, mf = T.final_tightening(p)
    _reached(res, "the final tightening")
    T_final = p.tasks["stress_friction"]["target_torque_final"]
    step = 0.5
    res_lo, m_lo = T.clamping_run(p, _pf(p), T_final - step, mu=p.screw.mu)
    _reached(res_lo, f"the {T_final - step:g} N m stop")
    dsig = (mf["stress"] - m_lo["stress"]) / step
    kt, n = p.drivetrain.k_t, T.gear_ratios(p)["n"]
    v = {"stress_aim_friction": mf["stress"], "twist_load_side": mf["twist_out"], "twist_motor_side": mf["twist_motor"]}
    ctx = dict(T_final=T_final, sigma_final_MPa=mf["stress"] / 1e6, dsigma_dT_MPa=dsig / 1e6,
               T_for_report_sigma=T_final - (mf["stress"] - p.report["stress_aim_friction"].value) / dsig,
               kt=kt, n=n, twist_out=mf["twist_out"], twist_motor=mf["twist_motor"], T_over_kt=T_final / kt,
               report_twist_torque=p.report["twist_load_side"].value * kt,
               report_twist_ratio=p.report["twist_motor_side"].value / p.report["twist_load_side"].value)
    return v, ctx


def _g_energy(p):
    en = T.clamping_energy(p)
    _reached(en["result"], "the final tightening")
    split, m = en["split"], p.motor
    i_end = en["metrics"]["torque_end"] / (T.gear_ratios(p)["n"] * m.kM)
    ctx = dict(copper_mWh=float(convert(split["copper"], "J", "mWh")), i_end=i_end, R=m.R,
               i_start=p.tasks["limits"]["voltage_max"] / m.R, U_max=p.tasks["limits"]["voltage_max"],
               energy_mWh=float(convert(en["energy"], "J", "mWh")),
               energy_ratio=en["energy"] / p.report["clamping_energy"].value,
               residual_rel=abs(split["residual_relative"]))
    return {"clamping_energy": en["energy"], "nuts_per_charge": en["nuts"]}, ctx


_GROUPS = OrderedDict([
    ("motor verification", _g_motor_verification), ("speed PI", _g_speed_pi), ("motor poles", _g_poles),
    ("gear ratio", _g_gear), ("rundown step", _g_rundown_step), ("rundown PI", _g_rundown_pi),
    ("clamping steady state", _g_clamping_steady), ("clamping P", _g_clamp_p), ("clamping PI", _g_clamp_pi),
    ("clamping PI with prefilter", _g_clamp_prefilter), ("stop at the first target", _g_stress_first),
    ("aim torque for yield", _g_aim_yield), ("stop with friction", _g_stress_friction),
    ("aim torque with friction", _g_aim_friction), ("final tightening", _g_final), ("energy", _g_energy),
])

GROUP_OF = {
    "no_load_current": "motor verification", "peak_angular_acceleration": "motor verification",
    "no_load_speed": "motor verification", "mechanical_time_constant": "motor verification",
    "speed_pi_peak_current": "speed PI", "speed_pi_peak_voltage": "speed PI", "speed_pi_overshoot": "speed PI",
    "pole_1": "motor poles", "pole_2": "motor poles", "gear_ratio": "gear ratio", "stage_ratio": "gear ratio",
    "rundown_time_constant": "rundown step", "rundown_output_speed": "rundown step",
    "rundown_output_speed_fig19": "rundown step", "rundown_motor_speed": "rundown step",
    "bare_motor_time_constant": "rundown step", "bare_motor_output_speed": "rundown step",
    "rundown_settling_time": "rundown step", "rundown_angle_speed_crossing": "rundown step",
    "rundown_pi_ramp_error": "rundown PI", "rundown_pi_flat_error": "rundown PI",
    "screw_joint_stiffness": "clamping steady state", "clamping_torque_24V": "clamping steady state",
    "clamping_angle": "clamping steady state", "clamping_angle_revolutions": "clamping steady state",
    "clamp_p_peak_speed": "clamping P", "clamp_pi_error": "clamping PI", "clamp_pi_speed": "clamping PI",
    "prefilter_gain": "clamping PI", "prefilter_kp": "clamping PI",
    "clamp_prefilter_error": "clamping PI with prefilter",
    "stress_25Nm": "stop at the first target", "angle_25Nm": "stop at the first target",
    "aim_torque_yield": "aim torque for yield",
    "stress_25Nm_friction": "stop with friction", "angle_25Nm_friction": "stop with friction",
    "aim_torque_friction": "aim torque with friction",
    "stress_aim_friction": "final tightening", "twist_load_side": "final tightening",
    "twist_motor_side": "final tightening",
    "clamping_energy": "energy", "nuts_per_charge": "energy",
}

_FAILURES = (T.SearchError, SimulationError, ValueError, ArithmeticError, np.linalg.LinAlgError)
_CACHE: "OrderedDict[tuple, tuple]" = OrderedDict()
_CACHE_SIZE = 96


def _fingerprint(params: Parameters) -> str:
    """The parameters' values as one string: equal values, equal key (not object identity)."""
    tasks = sorted((k, sorted(dict(v).items())) for k, v in params.tasks.items())
    report = sorted((k, r.value) for k, r in params.report.items())
    return repr((params.motor, params.drivetrain, params.screw, params.battery, params.tool, tasks, report))


def _group(params: Parameters, name: str):
    """``(values, ctx, error)`` of one group, computed once per set of parameter values."""
    key = (_fingerprint(params), name)
    if key in _CACHE:
        _CACHE.move_to_end(key)
        return _CACHE[key]
    try:
        values, ctx = _GROUPS[name](params)
        bad = [k for k, x in values.items() if not math.isfinite(x)]
        out = (values, ctx, None) if not bad else (
            values, ctx, f"{name}: the computation gave a non-finite value for {', '.join(bad)}")
    except _FAILURES as exc:
        out = ({}, {}, f"{name}: {' '.join(str(exc).split())}")
    _CACHE[key] = out
    while len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return out


def explain(rr, workbook: float, report: float, ctx: dict) -> str:
    """The explanation of a difference, with its numbers filled in from this run.

    Explanations in ``report_results.yaml`` quote derived numbers as format
    fields (``{I0_model:.2f}``), taken from the row's own group; ``{workbook}``
    and ``{report}`` are the row's values.

    Parameters
    ----------
    rr : ReportResult
        One result of ``report_results.yaml`` (``params.report[key]``).
    workbook : float
        The workbook's value in the result's display unit [``rr.display_unit``].
    report : float
        The report's value in the same unit [``rr.display_unit``].
    ctx : dict
        The derived numbers of the row's group, by format field.
    """
    if not rr.explanation:
        return "differs beyond the report's printed precision"
    try:
        return rr.explanation.format(workbook=workbook, report=report, **ctx)
    except (KeyError, ValueError, IndexError, AttributeError) as exc:
        raise ValueError(f"report_results.yaml: results.{rr.key}.explanation: cannot fill in {exc}") from None


def row_result(params: Parameters, key: str, value_si: float | None = None,
               as_report_motor: bool = False) -> dict:
    """One report row: the workbook's value beside the report's, with status and note.

    ``value_si`` is the workbook's value if the caller computed it (a check
    cell); otherwise the row's group computes it.  The note (the explanation
    of a difference) is filled in from the row's own group only.  For a motor
    other than the report's, a row that depends on the motor has the status
    :data:`NOT_APPLICABLE` (the workbook's value is still computed), unless
    ``as_report_motor`` asks for the comparison anyway (to see how far
    another motor lands from the report).

    Parameters
    ----------
    params : Parameters
        The loaded parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`).
    key : str
        A result's key in ``report_results.yaml``.
    value_si : float, optional
        The workbook's value in SI [``rr.si_unit``] (default ``None``: the row's group computes it).
    as_report_motor : bool, optional
        Compare even when the loaded motor is not the report's (default False).

    Returns
    -------
    dict
        ``key``, ``task``, ``quantity``, ``unit``, ``section``, ``figure``, ``tolerance``, ``workbook`` and
        ``report`` (in the display unit), ``rel_diff`` [-], ``status`` and ``note``.

    Raises
    ------
    KeyError
        The workbook has no computation for ``key``.
    """
    rr = params.report[key]
    group = GROUP_OF.get(key)
    if group is None:
        raise KeyError(f"report_results.yaml: {key}: the workbook has no computation for it")
    base = {"key": key, "task": TASK_OF_SECTION.get(rr.section.split(".")[0], rr.section),
            "quantity": rr.quantity, "unit": _pretty_unit(rr.display_unit), "section": rr.section,
            "figure": rr.figure, "tolerance": rr.tolerance}
    need_group = value_si is None or (bool(rr.explanation) and (as_report_motor or applies(params, key)))
    values, ctx, error = _group(params, group) if need_group else ({}, {}, None)
    if value_si is None:
        if error is not None or key not in values:
            rep = float(convert(rr.value, rr.si_unit or "dimensionless", rr.display_unit or "dimensionless"))
            return dict(base, workbook=None, report=rep, rel_diff=None, status="not computed",
                        note=error or "not computed")
        value_si = values[key]
    if not (as_report_motor or applies(params, key)):
        wb, rep, _, _ = compare(rr, value_si)
        return dict(base, workbook=wb, report=rep, rel_diff=None, status=NOT_APPLICABLE,
                    note=f"the report's value is for the {params.report_motor}, this motor is the"
                         f" {params.motor.name}")
    wb, rep, rel, ok = compare(rr, value_si)
    note = ""
    if not ok:
        note = (explain(rr, wb, rep, ctx) if error is None else
                f"differs; the explanation needs '{group}', which could not be computed: {error}")
    return dict(base, workbook=wb, report=rep, rel_diff=rel, status="reproduced" if ok else "differs",
                note=" ".join(note.split()))


def report_rows(params: Parameters) -> list[dict]:
    """One row per report result: workbook value, report value, status, note.

    Parameters
    ----------
    params : Parameters
        The loaded parameters (:func:`load_parameters`).

    Values are in each result's display unit.  ``status`` is ``reproduced``
    (within the report's printed precision or the stated tolerance),
    ``differs`` (with the physical explanation in ``note``) or ``not
    computed`` (with the reason in ``note``).
    """
    return [row_result(params, key) for key in params.report]


def workbook_values(params: Parameters) -> dict:
    """Every result that could be computed, in SI floats, by key.

    Parameters
    ----------
    params : Parameters
        The loaded parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`).
    """
    out = {}
    for key in params.report:
        values, _, error = _group(params, GROUP_OF[key])
        if error is None and key in values:
            out[key] = values[key]
    return out


def _pretty_unit(unit: str) -> str:
    return pretty_unit(unit or "", "-")


def _fmt(x) -> str:
    if x is None:
        return "-"
    if x == 0:
        return "0"
    mag = abs(x)
    if mag >= 1e5 or mag < 1e-3:
        return f"{x:.4g}"
    return f"{x:.4g}" if mag < 1000 else f"{x:.0f}"


def format_rows(rows: list[dict], fmt: str = "table", motor: str = "4490H-024B") -> str:
    """Render rows as ``table`` (plain text), ``markdown`` or ``json``.

    Parameters
    ----------
    rows : list of dict
        Rows of :func:`report_rows` (or :func:`row_result`).
    fmt : {'table', 'markdown', 'json'}, optional
        The format (default ``'table'``).
    motor : str, optional
        The motor's name for the heading and the summary line (default ``'4490H-024B'``).

    Raises
    ------
    ValueError
        An unknown ``fmt``.
    """
    if fmt == "json":
        keep = ("key", "task", "quantity", "unit", "workbook", "report", "rel_diff", "status", "note")
        clean = []
        for r in rows:
            d = {k: r[k] for k in keep}
            for k in ("workbook", "report", "rel_diff"):
                if d[k] is not None and not math.isfinite(d[k]):
                    d[k] = None
            clean.append(d)
        return json.dumps({"motor": motor, "results": clean}, indent=1, ensure_ascii=False)
    head = ["key", "task", "quantity", "unit", "workbook", "report", "rel. diff", "status"]
    body = []
    for r in rows:
        rel = "-" if r["rel_diff"] is None else f"{100 * r['rel_diff']:+.3g} %"
        status = r["status"] if r["status"] in ("reproduced", NOT_APPLICABLE) else f"{r['status']}: {r['note']}"
        body.append([r["key"], r["task"], r["quantity"], r["unit"], _fmt(r["workbook"]),
                     _fmt(r["report"]), rel, status])
    if fmt == "markdown":
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        # the key is a code span (shown as written); every other cell is escaped, so that a
        # product such as P·r or a subscript d_j is not read as emphasis
        lines += ["| " + " | ".join([f"`{row[0]}`"] + [md_escape(c) for c in row[1:]]) + " |" for row in body]
        lines.append("")
        lines.append(f"Motor {motor}: {summary(rows)}.")
        return "\n".join(lines)
    if fmt != "table":
        raise ValueError(f"unknown format {fmt!r}; use table, json or markdown")
    short = [row[:7] + [row[7] if len(row[7]) < 60 else row[7][:57] + "..."] for row in body]
    widths = [max(len(h), *(len(r[i]) for r in short)) for i, h in enumerate(head)]
    widths[2] = min(widths[2], 44)
    out = ["  ".join(h.ljust(w) for h, w in zip(head, widths))]
    out.append("  ".join("-" * w for w in widths))
    for row in short:
        cells = [c if len(c) <= w else c[: w - 1] + "…" for c, w in zip(row, widths)]
        out.append("  ".join(c.ljust(w) for c, w in zip(cells, widths)).rstrip())
    out.append("")
    out.append(f"motor {motor}: {summary(rows)} (full notes: --format markdown or json)")
    return "\n".join(out)


def in_display_unit(rr, x_printed: float) -> float:
    """A number in the report's printed unit (a tolerance) in the row's display unit.

    Parameters
    ----------
    rr : ReportRow
        The row (its printed, SI and display units).
    x_printed : float
        The number [in the report's printed unit of the row].
    """
    si = rr.si_unit or "dimensionless"
    return float(convert(to_si(x_printed, rr.unit or "dimensionless", si), si, rr.display_unit or "dimensionless"))


def reason(params: Parameters, row: dict) -> str:
    """Why a row has its status, in a sentence a student reads beside it.

    A reproduced row says which tolerance covers it (so that a large relative difference
    within a coarse printed digit, or below an upper bound, does not look like an error);
    any other row gives its note (the physical explanation, or why it was not computed).

    Parameters
    ----------
    params : Parameters
        The loaded parameters (the motor the row was computed for).
    row : dict
        One row of :func:`report_rows`.
    """
    rr = params.report[row["key"]]
    unit = pretty_unit(rr.unit or "")
    printed = f"{rr.printed:g}" + (f" {unit}" if unit else "")
    if row["status"] != "reproduced":
        return row["note"]
    if rr.comparison == "upper_bound":
        return f"the report gives an upper bound, {printed}; the workbook's value lies below it"
    if rr.tolerance_note:
        return rr.tolerance_note
    return (f"the report prints {printed}: within half a unit of its last digit"
            f" (±{rr.tolerance:g}{' ' + unit if unit else ''})")


def summary(rows: list[dict]) -> str:
    """'27 of 42 results reproduced, 15 differ' (and how many do not apply or could not be computed).

    Parameters
    ----------
    rows : list of dict
        Rows of :func:`report_rows` (or :func:`row_result`).
    """
    n_ok = sum(r["status"] == "reproduced" for r in rows)
    n_diff = sum(r["status"] == "differs" for r in rows)
    n_na = sum(r["status"] == NOT_APPLICABLE for r in rows)
    n_nc = sum(r["status"] == "not computed" for r in rows)
    text = f"{n_ok} of {len(rows)} results reproduced, {n_diff} differ"
    text += f", {n_na} {NOT_APPLICABLE} (the report's values are for another motor)" if n_na else ""
    return text + (f", {n_nc} not computed" if n_nc else "")
