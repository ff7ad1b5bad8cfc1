"""A working shift: tightenings repeated, their heat and their battery (notebook 17).

Task layer: runs the report's tightening (the rundown PI of section 7, then
the final clamping of section 10.3) from an ideal supply or from the pack of
:mod:`nutrunner_helpers.models.battery`, and hands its losses to
:mod:`nutrunner_helpers.studies.thermal` and its energy to the battery.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import partial

import numpy as np
from scipy.optimize import brentq

from ..models import battery as _bat
from ..models.energy import cycle_energy
from . import thermal as _th
from .sweep import map_runs
from .tasks import SearchError, final_tightening, run_failure, rundown_pi

__all__ = ["Tightening", "tightening", "cascade_tightening", "battery_current_of", "report_pulse", "heat_network", "per_charge",
           "failure", "soc_target_lost", "soc_inrush_cutoff", "energy_balance", "HEAT_ROWS", "missing_heat_rows",
           "heat_not_applicable"]


@dataclass
class Tightening:
    """One tightening: its two runs and what the battery gave.

    ``rundown``, ``clamping`` are the simulation results; ``soc`` [-] and
    ``ocv`` [V] the pack's state (None for an ideal supply); ``reached``
    (the clamping stopped at the target); ``final_torque`` [N m];
    ``time`` [s] (rundown plus clamping); ``charge`` [A s], and the
    energies [J] ``motor`` (``int u i dt``, the motor's electrical input),
    ``chemical`` and ``loss`` (the pack's); ``u_min_terminal`` [V], the
    lowest terminal voltage.  ``runs`` holds every simulation result of the
    tightening in order (the report's: rundown, clamping; the cascade's: one).
    ``reached`` is a result only when every run ended normally
    (:func:`failure`).
    """

    rundown: object
    clamping: object
    soc: float | None
    ocv: float | None
    reached: bool
    final_torque: float
    time: float
    charge: float
    motor: float
    chemical: float
    loss: float
    u_min_terminal: float
    runs: tuple = ()

    def __post_init__(self):
        if not self.runs:
            self.runs = tuple(r for r in (self.rundown, self.clamping) if r is not None)


def battery_current_of(pk, u_ocv: float, res) -> np.ndarray:
    """The battery current [A] of one run drawn from pack ``pk`` at open-circuit voltage ``u_ocv``.

    From the power balance of an ideal converter, ``U i_b = u i``
    (:func:`battery.battery_current`).  The cascade's actuator voltage lags
    its limited command, so for an instant its ``u i`` can exceed what the
    pack can give at all (``OCV^2 / 4 R_i``, only at extreme resistances);
    there the cascade solver's own ``battery_current`` (the motor current,
    its full-duty reading) is taken.

    Parameters
    ----------
    pk : battery.Pack or None
        The pack; ``None``: an ideal source (``u i / u_ocv``).
    u_ocv : float
        The pack's open-circuit voltage [V] (the ideal supply's voltage for ``pk`` None).
    res : SimResult
        One run, with ``voltage`` [V] and ``current`` [A] over ``t`` [s].

    Returns
    -------
    ndarray
        The battery current [A] at each sample of ``res.t``.
    """
    p_el = res["voltage"] * res["current"]
    if pk is None:
        return p_el / u_ocv
    i_b = _bat.battery_current(pk, u_ocv, p_el)
    bad = ~np.isfinite(i_b)
    if bad.any():
        fallback = np.asarray(res["battery_current"] if "battery_current" in res else res["current"], float)
        i_b = np.where(bad, fallback, i_b)
    return i_b


def _battery_side(pk, u_ocv, runs):
    """Charge, chemical energy and pack loss of the runs [A s, J, J], and the lowest terminal voltage."""
    from scipy.integrate import trapezoid

    q = e_motor = loss = 0.0
    u_min = np.inf
    for res in runs:
        p_el = res["voltage"] * res["current"]
        i_b = battery_current_of(pk, u_ocv, res)
        q += float(trapezoid(i_b, res.t))
        e_motor += float(trapezoid(p_el, res.t))
        if pk is not None:
            loss += float(trapezoid(pk.resistance * i_b ** 2, res.t))
            u_min = min(u_min, float(np.min(_bat.terminal_voltage(pk, u_ocv, i_b))))
    return q, e_motor, loss, (u_min if pk is not None else u_ocv)


def tightening(params, pk: "_bat.Pack | None" = None, soc: float = 1.0, n_samples: int = 4000) -> Tightening:
    """The report's tightening from an ideal supply (``pk`` None) or from a pack at ``soc``.

    From a pack the controllers' top limit is its open-circuit voltage and the
    solver's source resistance its internal resistance (the terminal voltage
    at full duty, :class:`~nutrunner_helpers.models.simulation.ClosedLoop`).  The
    state of charge is held over one tightening: one tightening draws well
    under 0.1 % of a charge.

    Parameters
    ----------
    params : Parameters
        The loaded parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`).
    pk : battery.Pack or None, optional
        The pack (:func:`battery.pack`); ``None`` (default): the ideal supply of ``tasks.yaml``.
    soc : float, optional
        State of charge of the pack [-], 0 to 1 (default 1: full); held over the tightening.
    n_samples : int, optional
        Output grid points of each run (default 4000).
    """
    if pk is None:
        u_ocv, r_s, kw = params.tasks["limits"]["voltage_max"], 0.0, {}
    else:
        u_ocv, r_s = float(_bat.ocv(pk, soc)), pk.resistance
        kw = {"u_max": u_ocv, "source_resistance": r_s}
    r, _ = rundown_pi(params, n_samples=n_samples, **kw)
    c, met = final_tightening(params, n_samples=n_samples, **kw)
    q, e_motor, loss, u_min = _battery_side(pk, u_ocv, (r, c))
    return Tightening(rundown=r, clamping=c, soc=None if pk is None else soc, ocv=None if pk is None else u_ocv,
                      reached=c.status == "target reached", final_torque=met["torque_end"],
                      time=float(r.t[-1] + c.t[-1]), charge=q, motor=e_motor,
                      chemical=u_ocv * q, loss=loss, u_min_terminal=u_min)


def cascade_tightening(params, pk: "_bat.Pack | None" = None, soc: float = 1.0, joint: str = "hard") -> Tightening:
    """The current-limited cascade's two-step tightening (:func:`tightening.tighten`), ideal or from a pack.

    The cascade's solver takes the pack as ``supply`` (its open-circuit
    voltage) and ``battery_resistance``; the battery side is accounted here
    from its voltage and current as for the report's controller.

    Parameters
    ----------
    params : Parameters
        The loaded parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`).
    pk : battery.Pack or None, optional
        The pack (:func:`battery.pack`); ``None`` (default): the ideal supply of ``tasks.yaml``.
    soc : float, optional
        State of charge of the pack [-], 0 to 1 (default 1: full); held over the tightening.
    joint : str, optional
        The joint of ``data/joints.yaml`` (default ``"hard"``).
    """
    from ..models.tightening import tighten

    if pk is None:
        u_ocv, kw = params.tasks["limits"]["voltage_max"], {}
    else:
        u_ocv = float(_bat.ocv(pk, soc))
        kw = {"supply": u_ocv, "battery_resistance": pk.resistance}
    res = tighten(params, joint=joint, **kw)
    q, e_motor, loss, u_min = _battery_side(pk, u_ocv, (res.sim,))
    return Tightening(rundown=res.sim, clamping=None, soc=None if pk is None else soc,
                      ocv=None if pk is None else u_ocv, reached=res.ok, final_torque=res.final_torque,
                      time=float(res.sim.t[-1]), charge=q, motor=e_motor, chemical=u_ocv * q, loss=loss,
                      u_min_terminal=u_min, runs=(res.sim,))


def failure(t) -> str:
    """Why a run of tightening ``t`` ended abnormally, or ``""`` when all ended normally.

    Normally means: ran its whole time, or stopped at its target (the
    cascade: ran to the end of its brake, whatever its OK/NOK verdict); see
    :func:`tasks.run_failure`.  A tightening that ended normally either
    ``reached`` the target or did not, and both are results; a failure is not.

    Parameters
    ----------
    t : Tightening
        The tightening (:func:`tightening` or :func:`cascade_tightening`).
    """
    for res in t.runs:
        why = run_failure(res)
        if why:
            return why
    return ""


def report_pulse(params, t: Tightening | None = None) -> "_th.Pulse":
    """The heat pulse of one report tightening (ideal supply unless ``t`` is given).

    Parameters
    ----------
    params : Parameters
        The loaded parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`).
    t : Tightening, optional
        A tightening already run (default ``None``: :func:`tightening` from the ideal supply).
    """
    t = tightening(params) if t is None else t
    return _th.pulse_from_runs(params, t.runs)


#: The motor's attributes the heat network needs (optional rows of a datasheet: TEMPLATE.yaml).
HEAT_ROWS = ("R_th1", "R_th2", "tau_w1", "tau_w2", "T_w_max", "T_amb")


def missing_heat_rows(params) -> tuple[str, ...]:
    """The datasheet rows the heat model needs that the motor's sheet does not give.

    Returns the rows' keys as ``data/motors/SERIES.yaml`` names them (e.g.
    ``"thermal_resistance_winding_housing"``), in the template's order; ``()``
    when the heat model (notebook 17) applies.

    Parameters
    ----------
    params : Parameters
        The loaded parameters (their motor's datasheet rows).
    """
    from ..loading.schema import MOTOR_FILE, QUANTITIES

    key = {q.attr: k for k, q in QUANTITIES[MOTOR_FILE]["rows"].items()}
    return tuple(key[a] for a in HEAT_ROWS if getattr(params.motor, a) is None)


def heat_not_applicable(params) -> str | None:
    """One line for a student when the heat model cannot run for this motor (rows named), else ``None``.

    Parameters
    ----------
    params : Parameters
        The loaded parameters (their motor's datasheet rows).
    """
    missing = missing_heat_rows(params)
    if not missing:
        return None
    return (f"not applicable to this motor: the datasheet of {params.motor.name} gives no {', '.join(missing)}"
            " (optional rows of data/motors/TEMPLATE.yaml, which the heat model needs)")


def heat_network(params, case: str = "tool", T_amb: float | None = None) -> "_th.ThermalNetwork":
    """The thermal network for ``case`` ``"rated"`` (the sheet's R_th2 reduction, for the
    rated-current check) or ``"tool"`` (the mounting of ``tasks.yaml`` heat section).

    Parameters
    ----------
    params : Parameters
        The loaded parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`).
        Uses ``motor``, ``materials`` and ``tasks['heat']``.
    case : {'tool', 'rated'}, optional
        The mounting (default ``'tool'``).
    T_amb : float, optional
        Ambient temperature [K] (default ``None``: the datasheet's).

    Raises
    ------
    ValueError
        An unknown ``case``.
    """
    heat = params.tasks["heat"]
    red = heat["rated_r_th2_reduction"] if case == "rated" else heat["tool_r_th2_reduction"]
    if case not in ("rated", "tool"):
        raise ValueError(f"heat_network: case must be 'rated' or 'tool', got {case!r}")
    return _th.network(params, red, T_amb)


def _runner(controller: str):
    if controller == "report":
        return tightening
    if controller == "cascade":
        return cascade_tightening
    raise ValueError(f"controller must be 'report' or 'cascade', got {controller!r}")


def per_charge(params, pk: "_bat.Pack", socs, controller: str = "report", executor=None) -> dict:
    """Tightenings per charge three ways.

    ``eq55``: the report's eq. (55), ``U C / (2 E_clamping)`` (``U`` the motor's supply,
    :func:`battery.supply_battery`); ``ideal``: the
    whole cycle (rundown + clamping) from an ideal source, ``U C / E_cycle``;
    ``pack``: the sagging pack, counted as ``int Q ds / q(s)`` from full down
    to the state of charge where the tool stops (the cut-off of the open-circuit
    voltage, or the target no longer reached, whichever comes first), with the
    charge per tightening ``q(s)`` simulated at the states of charge ``socs``
    and interpolated linearly (as ``1/q``) between them.  ``controller``:
    ``"report"`` (the report's rundown and clamping) or ``"cascade"`` (the
    current-limited two-step tightening); eq. (55) and the ideal whole cycle
    are counted for the same controller.

    Returns the three counts, ``soc_stop``, ``stop_reason``, and the per-point
    arrays ``socs``, ``charge``, ``chemical``, ``loss``, ``motor``, ``reached``.

    Parameters
    ----------
    params : Parameters
        The loaded parameters.
    pk : battery.Pack
        The pack (:func:`battery.pack`).
    socs : sequence of float
        States of charge [-] (0..1) at which a tightening is simulated.
    controller : str
        ``"report"`` or ``"cascade"``.
    executor : concurrent.futures.Executor, optional
        Runs the tightenings at the states of charge (:func:`sweep.map_runs`;
        default ``None``: in this process).  The numbers do not depend on it.
    """
    run = _runner(controller)
    ideal = run(params)
    supply = _bat.supply_battery(params)           # the pack follows the motor's voltage
    stored = supply.voltage * supply.capacity
    if controller == "report":
        cyc = cycle_energy(ideal.rundown, ideal.clamping, supply,
                           params.tasks["energy"]["phases_per_clamping"])
        n55, n_ideal = cyc["nuts_eq55"], cyc["nuts_cycle"]
    else:                                         # one run: eq. (55) has no clamping phase of its own
        n55, n_ideal = np.nan, stored / ideal.motor
    socs = np.sort(np.asarray(socs, float))[::-1]
    runs = map_runs(partial(run, params, pk), socs, executor)
    for s, r in zip(socs, runs):
        if failure(r):
            raise SearchError(f"per_charge ({controller}): the run at {100 * s:.4g} % charge ended '{failure(r)}';"
                              " no count is built from a failed run")
    s_lost = soc_target_lost(params, pk, controller=controller)
    s_cut = pk.soc_cutoff
    soc_stop, reason = (s_lost, "target no longer reached") if s_lost > s_cut else (s_cut, "cut-off voltage")
    inv_q = np.array([1.0 / r.charge for r in runs])
    grid = np.linspace(soc_stop, 1.0, 401)
    n_pack = float(pk.capacity * np.trapezoid(np.interp(grid, socs[::-1], inv_q[::-1]), grid))
    return {"eq55": n55, "ideal": n_ideal, "pack": n_pack,
            "soc_stop": soc_stop, "stop_reason": reason, "soc_target_lost": s_lost, "soc_cutoff": s_cut,
            "socs": socs, "charge": np.array([r.charge for r in runs]),
            "chemical": np.array([r.chemical for r in runs]), "loss": np.array([r.loss for r in runs]),
            "motor": np.array([r.motor for r in runs]), "reached": np.array([r.reached for r in runs]),
            "ideal_tightening": ideal, "energy_ideal": ideal.motor}


def soc_target_lost(params, pk: "_bat.Pack", n_samples: int = 1500, controller: str = "report") -> float:
    """Edge of the state of charge [-] below which the tightening misses its target (0: it never misses).

    The pack's table points (``pk.soc``) are run first.  Along them the
    tightening must reach the target above one state of charge and miss it
    below; the crossing is then bisected to 1e-3 between a run that reached
    the target and one that ended normally without it.  Returns the upper
    end of that bracket (a state of charge that still reaches), 1.0 when not
    even a full pack reaches the target.

    Parameters
    ----------
    params : Parameters
        The loaded parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`).
    pk : battery.Pack
        The pack (:func:`battery.pack`).
    n_samples : int, optional
        Output grid points of each run of the report's controller (default 1500).
    controller : {'report', 'cascade'}, optional
        The tightening run (default ``'report'``).

    Raises
    ------
    SearchError
        When a run fails (a chattering guard, unstable, an early end: see
        :func:`failure`), naming its state of charge and status; or when
        reached and missed alternate along the table points (not monotone),
        naming them.
    """
    run = _runner(controller)
    what = f"soc_target_lost ({controller})"

    def reaches(s):
        t = run(params, pk, s, n_samples=n_samples) if controller == "report" else run(params, pk, s)
        why = failure(t)
        if why:
            raise SearchError(f"{what}: the run at {100 * s:.4g} % charge ended '{why}', so it gives no answer;"
                              " no state of charge is read from a failed run")
        return bool(t.reached)

    grid = np.unique(np.append(np.asarray(pk.soc, float), 1.0))
    hits = [reaches(s) for s in grid]
    turns = [k for k in range(len(grid) - 1) if hits[k] != hits[k + 1]]
    if len(turns) > 1 or (turns and hits[turns[0]]):
        seq = ", ".join(f"{100 * s:.4g} % {'reached' if h else 'missed'}" for s, h in zip(grid, hits))
        raise SearchError(f"{what}: reaching the target is not monotone in the state of charge ({seq});"
                          " no single state of charge marks where it is lost")
    if not turns:
        return 0.0 if hits[0] else 1.0
    lo, hi = grid[turns[0]], grid[turns[0] + 1]   # lo missed the target, hi reached it
    while hi - lo >= 1e-3:                           # 0.1 % of a charge: the notebook prints one decimal of %
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if reaches(mid) else (mid, hi)
    return float(hi)


def soc_inrush_cutoff(params, pk: "_bat.Pack") -> float:
    """State of charge [-] below which the inrush pulls the terminal below the cut-off.

    A battery guard that trips on the instantaneous terminal voltage would
    stop the tool there; the cell sheet's cut-off is defined at a small
    current (0.2 C), where the terminal voltage is the open-circuit voltage.

    Parameters
    ----------
    params : Parameters
        The loaded parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`).
    pk : battery.Pack
        The pack (:func:`battery.pack`).

    Returns
    -------
    float
        The state of charge [-]; 1.0 when even a full pack dips below the cut-off, 0.0 when the
        lowest table point still stays above it.
    """
    def margin(s):
        t = tightening(params, pk, s, n_samples=1500)
        if failure(t):
            raise SearchError(f"soc_inrush_cutoff: the run at {100 * s:.4g} % charge ended '{failure(t)}'")
        return t.u_min_terminal - pk.cutoff

    lo, hi = float(pk.soc[0]), 1.0
    if margin(hi) < 0:
        return 1.0
    if margin(lo) >= 0:
        return 0.0
    return float(brentq(margin, lo, hi, xtol=1e-6))


def energy_balance(pk: "_bat.Pack", t: Tightening) -> dict:
    """The pack's energy over one tightening from the pack at ``t.soc``, exactly accounted.

    The battery current is sampled on the runs' grid and held on each
    interval (its mean over the interval); :func:`battery.discharge` then
    integrates it: the chemical energy from the change of the state of charge,
    the terminal energy and the loss in time.

    Parameters
    ----------
    pk : battery.Pack
        The pack (:func:`battery.pack`).
    t : Tightening
        A tightening from that pack (its ``soc`` and ``ocv`` set).

    Returns
    -------
    dict
        :func:`battery.discharge`'s: ``soc``, and ``chemical``, ``terminal``, ``loss`` and ``residual`` [J].
    """
    parts_t, parts_i, t0 = [], [], 0.0
    for res in t.runs:
        i_b = battery_current_of(pk, t.ocv, res)
        parts_t.append(t0 + res.t[1:] if parts_t else t0 + res.t)
        parts_i.append(0.5 * (i_b[1:] + i_b[:-1]))
        t0 += float(res.t[-1])
    tt = np.concatenate(parts_t)
    ii = np.concatenate(parts_i)
    # the join of the two runs: one zero-length step is dropped by keeping t rising
    keep = np.concatenate([[True], np.diff(tt) > 0])
    tt = tt[keep]
    if len(ii) != len(tt) - 1:
        raise ValueError("energy_balance: the runs' grids do not join")
    return _bat.discharge(pk, t.soc, tt, ii)
