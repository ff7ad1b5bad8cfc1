"""The report's tasks as functions: one place that turns parameters into results.

The notebooks call these, and so does the reproduction report
(:mod:`nutrunner_helpers.studies.report`), so every number the workbook states has one
implementation.  Inputs are a :class:`~nutrunner_helpers.loading.parameters.Parameters`
object and, where a student may vary them, gains or settings; outputs are SI.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from ..models import motor as _motor, screw as _screw
from ..models.drivetrain import drivetrain_model, gear_ratio, stage_ratio
from ..models.energy import electrical_energy, energy_split, nuts_per_charge
from ..models.pi import PIController, Reference
from ..models.simulation import ClosedLoop, drivetrain_loop, motor_speed_loop, simulate
from .metrics import first_crossing, loop_metrics, ramp_and_flat_errors, settling_instant

__all__ = [
    "limits", "current_limit", "motor_step", "motor_verification", "speed_pi",
    "reduced_motor_step", "gear_ratios", "rundown_step", "rundown_profile", "rundown_pi",
    "clamping_steady_state", "clamping_controller", "clamping_run", "aim_torque_for_stress",
    "final_tightening", "clamping_energy", "clamping_held_speed", "SearchError",
    "rundown_speed_caps", "NOT_REACHED", "run_failure",
]

_TAU_FRACTION = 1.0 - math.exp(-1.0)       # 63.2 %: the time-constant reading


class SearchError(ValueError):
    """A search over simulation runs (an aim torque, ...) found no valid answer.

    The message names the task, the bracket and why; no number built from
    failed runs is ever returned.
    """


NOT_REACHED = "did not reach the target torque within t_max"   # the status of :func:`simulation.simulate`


def run_failure(res) -> str:
    """Why a run ended abnormally, or ``""`` when it ended normally.

    A run ends normally when it ran its whole time (status ``"ok"``), reached
    its target (``"target reached"``), or ran its whole time without reaching
    it (:data:`NOT_REACHED`), and nothing else is flagged.  Anything else (a
    chattering guard, ``"unstable"``, a solver error, an idle controller) is a
    failure: a search must not read a result from it.

    Parameters
    ----------
    res : SimResult
        A run of :func:`~nutrunner_helpers.models.simulation.simulate`.

    Returns
    -------
    str
        The status, or the flags joined by ``"; "``; empty for a normal end.
    """
    normal = ("ok", "target reached", NOT_REACHED)
    if res.status not in normal:
        return res.status
    return "; ".join(f for f in res.flags if f != NOT_REACHED)


def limits(params) -> tuple[float, float]:
    """Supply limits (u_min, u_max) [V] from ``tasks.yaml``.

    Parameters
    ----------
    params : Parameters
        The workbook's parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); uses
        ``tasks['limits']``.
    """
    lim = params.tasks["limits"]
    return lim["voltage_min"], lim["voltage_max"]


def current_limit(params) -> float:
    """500 % of the rated current [A] (``tasks.yaml`` times the datasheet).

    Parameters
    ----------
    params : Parameters
        The workbook's parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); uses
        ``tasks['limits']['current_max_ratio']`` [-] and the rated current ``motor.I_N`` [A].
    """
    return params.tasks["limits"]["current_max_ratio"] * params.motor.I_N


# -- sections 1-2: the motor ------------------------------------------------
def motor_step(params, voltage: float | None = None, t_end: float | None = None,
               n_samples: int = 3000):
    """Open-loop voltage step on the motor with inductance (states omega, i).

    Returns a :class:`SimResult` with ``speed_motor``, ``current``,
    ``voltage`` and ``acceleration`` [rad/s^2] (``(kM i - Cv omega)/J``, a
    linear signal of the state, so its peak is exact).

    Parameters
    ----------
    params : Parameters
        The workbook's parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); uses
        ``motor`` and ``tasks['motor_step']``.
    voltage : float, optional
        Step height [V] (default ``None``: ``tasks['motor_step']['voltage']``).
    t_end : float, optional
        Duration [s] (default ``None``: ``tasks['motor_step']['t_end']``).
    n_samples : int, optional
        Output grid points over the run (default 3000); the exact solver's peaks and crossings do not
        depend on it.
    """
    task = params.tasks["motor_step"]
    voltage = task["voltage"] if voltage is None else voltage
    t_end = task["t_end"] if t_end is None else t_end
    A, B, _, _ = _motor.motor_matrices(params.motor, inductance=True)
    ctrl = PIController(kp=1.0, ki=0.0)          # u = the reference: an open-loop voltage
    loop = ClosedLoop(A=A, B=B[:, 0], E=np.zeros(2), c_meas=np.zeros(2), controller=ctrl,
                      reference=Reference.constant(voltage), kind="motor",
                      state_names=("omega", "i"), i_phi=0, i_omega=0, params=params)
    return simulate(loop, t_end, n_samples=n_samples)


def motor_verification(params, res=None) -> dict:
    """Section 2: what the model gives for the datasheet's rows.

    Returns SI values: ``no_load_current`` [A], ``peak_acceleration``
    [rad/s^2], ``no_load_speed`` [rad/s], ``time_constant`` [s] (63.2 % of
    the final speed), with the datasheet definitions beside them
    (``datasheet_*``) for the term-by-term explanation.

    Parameters
    ----------
    params : Parameters
        The workbook's parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); uses
        ``motor`` and ``tasks['motor_step']``.
    res : SimResult, optional
        A run of :func:`motor_step` at the nominal voltage (default ``None``: run here).
    """
    res = motor_step(params) if res is None else res
    m = params.motor
    w_end = float(res["speed_motor"][-1])
    return {
        "no_load_current": float(res["current"][-1]),
        "peak_acceleration": res.extremum("acceleration", "max")[1],
        "no_load_speed": w_end,
        "time_constant": first_crossing(res, "speed_motor", _TAU_FRACTION * w_end),
        "model_no_load_speed": _motor.steady_state_speed(m, m.U_N),
        "model_no_load_current": _motor.steady_state_current(m, m.U_N),
        "datasheet_no_load_current_formula": _motor.datasheet_no_load_current(m),
        "datasheet_no_load_speed_formula": _motor.datasheet_no_load_speed(m),
        "datasheet_alpha_max_formula": _motor.datasheet_alpha_max(m),
        "datasheet_tau_m_formula": _motor.mechanical_time_constant(m),
        "model_time_constant_reduced": _motor.model_time_constant(m),
    }


# -- section 3: speed PI on the motor ---------------------------------------
def speed_pi(params, kp: float | None = None, ki: float | None = None,
             reference: float | None = None, t_end: float | None = None, n_samples: int = 1500):
    """PI speed control of the motor for a speed step; returns (result, metrics).

    Parameters
    ----------
    params : Parameters
        The workbook's parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); uses
        ``motor``, ``tasks['speed_pi']`` and ``tasks['limits']``.
    kp : float, optional
        Proportional gain [V s/rad] (default ``None``: the task's).
    ki : float, optional
        Integral gain [V/rad] (default ``None``: the task's).
    reference : float, optional
        Motor-speed reference [rad/s] (default ``None``: the task's).
    t_end : float, optional
        Duration [s] (default ``None``: the task's).
    n_samples : int, optional
        Output grid points over the run (default 1500); the exact solver's peaks and crossings do not
        depend on it.

    Returns
    -------
    tuple
        ``(result, metrics)``: the :class:`SimResult` and :func:`loop_metrics` of it.
    """
    task = params.tasks["speed_pi"]
    kp = task["kp"] if kp is None else kp
    ki = task["ki"] if ki is None else ki
    reference = task["reference"] if reference is None else reference
    t_end = task["t_end"] if t_end is None else t_end
    u_min, u_max = limits(params)
    loop = motor_speed_loop(params, PIController(kp=kp, ki=ki, u_min=u_min, u_max=u_max), reference)
    res = simulate(loop, t_end, n_samples=n_samples)
    return res, loop_metrics(res, current_limit(params))


# -- section 4: model reduction ---------------------------------------------
def reduced_motor_step(params, voltage: float | None = None, t_end: float | None = None, n: int = 3000):
    """Step responses of the full and the reduced motor on one time grid.

    Returns ``(t, omega_full, omega_reduced)`` [s, rad/s, rad/s].

    Parameters
    ----------
    params : Parameters
        The workbook's parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); uses
        ``motor`` and ``tasks['motor_step']``.
    voltage : float, optional
        Step height [V] (default ``None``: the task's).
    t_end : float, optional
        Duration [s] (default ``None``: the task's).
    n : int, optional
        Points of the time grid (default 3000).
    """
    import control

    task = params.tasks["motor_step"]
    voltage = task["voltage"] if voltage is None else voltage
    t_end = task["t_end"] if t_end is None else t_end
    t = np.linspace(0.0, t_end, n)
    full = control.forced_response(_motor.motor_tf(params.motor, True), t, voltage * np.ones_like(t))
    red = control.forced_response(_motor.motor_tf(params.motor, False), t, voltage * np.ones_like(t))
    return t, np.asarray(full.outputs), np.asarray(red.outputs)


# -- section 5: gear ratio --------------------------------------------------
def gear_ratios(params) -> dict:
    """Eq. (20)-(21): total and per-stage ratio for the tool's max torque.

    Parameters
    ----------
    params : Parameters
        The workbook's parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); uses
        ``tool.max_torque`` [N m] and ``motor.M_H`` [N m].

    Returns
    -------
    dict
        ``n`` and ``n_stage`` [-] (two equal stages).
    """
    n = gear_ratio(params)
    return {"n": n, "n_stage": stage_ratio(n, 2)}


# -- section 6: rundown model -----------------------------------------------
def rundown_step(params, voltage: float | None = None, t_end: float | None = None,
                 n_samples: int = 6000):
    """Open-loop voltage step on the two-inertia model without the screw.

    Returns ``(result, figures)``; figures in SI: ``time_constant`` (63.2 %
    of the final output speed), ``speed_out``, ``speed_motor`` (final),
    ``bare_motor_speed_out`` (the bare motor's steady speed over ``n``, as in
    Figure 18) and ``bare_motor_tau`` (the bare motor's 63.2 % time).

    Parameters
    ----------
    params : Parameters
        The workbook's parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); uses
        ``motor``, ``drivetrain``, ``tasks['rundown_step']`` and ``tasks['limits']``.
    voltage : float, optional
        Step height [V] (default ``None``: the task's).
    t_end : float, optional
        Duration [s] (default ``None``: the task's).
    n_samples : int, optional
        Output grid points over the run (default 6000); the exact solver's peaks and crossings do not
        depend on it.
    """
    task = params.tasks["rundown_step"]
    voltage = task["voltage"] if voltage is None else voltage
    t_end = task["t_end"] if t_end is None else t_end
    loop = drivetrain_loop(params, None, None, k_j=0.0, open_loop_voltage=voltage)
    res = simulate(loop, t_end, n_samples=n_samples)
    n = loop.model.n
    w2 = float(res["speed_out"][-1])
    bare = motor_step(params, voltage=voltage)
    return res, {
        "time_constant": first_crossing(res, "speed_out", _TAU_FRACTION * w2),
        "speed_out": w2,
        "speed_motor": float(res["speed_motor"][-1]),
        "bare_motor_speed_out": _motor.steady_state_speed(params.motor, voltage) / n,
        "bare_motor_tau": first_crossing(bare, "speed_motor", _TAU_FRACTION * float(bare["speed_motor"][-1])),
        "settling_time_2pct": settling_instant(res, "speed_out", w2),
        "eigenvalues": np.linalg.eigvals(loop.model.A),
    }


# -- section 7: rundown speed control ---------------------------------------
def rundown_profile(params) -> Reference:
    """The output-speed profile of ``tasks.yaml`` (the report gives none).

    Parameters
    ----------
    params : Parameters
        The workbook's parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); uses
        ``tasks['rundown_pi']``: ``profile_time`` [s], ``profile_speed`` [rad/s].
    """
    task = params.tasks["rundown_pi"]
    return Reference(tuple(task["profile_time"]), tuple(task["profile_speed"]))


def rundown_speed_caps(params) -> dict:
    """Steady rundown speeds [rad/s] at the output that the current limit and the supply allow.

    At a constant output speed the motor supplies the joint damping
    ``d_j phi2'`` (no screw), so ``i = (Cv n + d_j/n) phi2'/kM`` and
    ``V = R i + kE n phi2'``.  Returns ``current_per_speed`` [A s/rad],
    ``voltage_per_speed`` [V s/rad], ``current_cap`` and ``voltage_cap``
    [rad/s] (the speeds at the current limit and at ``limits.voltage_max``).

    Parameters
    ----------
    params : Parameters
        The workbook's parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); uses
        ``motor``, ``drivetrain`` and ``tasks['limits']``.
    """
    m, d = params.motor, params.drivetrain
    n = gear_ratio(params)
    i_per = (m.Cv * n + d.d_j / n) / m.kM
    v_per = m.R * i_per + m.kE * n
    return {"current_per_speed": i_per, "voltage_per_speed": v_per,
            "current_cap": current_limit(params) / i_per, "voltage_cap": limits(params)[1] / v_per}


def _rundown_infeasible(params, prof: Reference) -> str:
    """Why the profile's top speed cannot be held by this motor (empty when it can)."""
    caps, top = rundown_speed_caps(params), max(prof.values)
    why = []
    if top > caps["voltage_cap"]:
        why.append(f"the {limits(params)[1]:g} V supply holds at most {caps['voltage_cap']:.3g} rad/s")
    if top > caps["current_cap"]:
        why.append(f"the current limit ({current_limit(params):.3g} A) at most {caps['current_cap']:.3g} rad/s")
    return (f"the profile's {top:g} rad/s at the output is out of reach: {' and '.join(why)}."
            if why else "")


def rundown_pi(params, kp: float | None = None, ki: float | None = None, n_samples: int = 3200,
               u_max: float | None = None, source_resistance: float = 0.0):
    """PI on the motor-side speed following the rundown profile.

    ``u_max`` [V] overrides the supply (a battery's open-circuit voltage) and
    ``source_resistance`` [ohm] is its internal resistance (default: the ideal
    supply of ``tasks.yaml``; see :class:`~nutrunner_helpers.models.simulation.ClosedLoop`).

    Returns ``(result, metrics)``; metrics add ``pieces`` (error at the end of
    each ramp and flat piece, % of the flat speed) and ``ramp_error_closed_form``
    (the type-1 loop's lag behind a ramp, slope / K_v, as % of the flat speed,
    with ``K_v = K_i G(0)``), and ``infeasible``: why this motor cannot hold the
    profile's top speed (:func:`rundown_speed_caps`), or ``""``.  The closed
    form holds only when it can.

    Parameters
    ----------
    params : Parameters
        The workbook's parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); uses
        ``motor``, ``drivetrain``, ``tasks['rundown_pi']`` and ``tasks['limits']``.
    kp : float, optional
        Proportional gain [V s/rad] (default ``None``: the task's).
    ki : float, optional
        Integral gain [V/rad] (default ``None``: the task's).
    n_samples : int, optional
        Output grid points over the run (default 3200); the exact solver's peaks and crossings do not
        depend on it.
    u_max : float, optional
        Top voltage limit [V] (default ``None``: ``limits.voltage_max``).
    source_resistance : float, optional
        Internal resistance of the supply [ohm] (default 0: ideal).
    """
    task = params.tasks["rundown_pi"]
    kp = task["kp"] if kp is None else kp
    ki = task["ki"] if ki is None else ki
    u_min, u_supply = limits(params)
    u_max = u_supply if u_max is None else u_max
    prof = rundown_profile(params)
    loop = drivetrain_loop(params, PIController(kp=kp, ki=ki, u_min=u_min, u_max=u_max), prof, k_j=0.0,
                           source_resistance=source_resistance)
    t_end = float(prof.times[-1])
    res = simulate(loop, t_end, n_samples=n_samples)
    met = loop_metrics(res, current_limit(params))
    met.update(ramp_and_flat_errors(res, prof.times))
    # Closed form of the lag behind a ramp of slope rdot (output side), after
    # the transient: the type-1 loop lags rdot/K_v on the motor side (over n),
    # and the transmission twist must grow with the joint torque d_j*omega2,
    # which takes away another d_j*rdot/k_t at the output.
    G0 = rundown_dc_gain(params, loop.model)
    slope = max(abs(b) for b in np.diff(prof.values) / np.diff(prof.times))
    Kv = ki * G0
    met["velocity_constant"] = Kv
    met["infeasible"] = _rundown_infeasible(params, prof)
    met["ramp_error_closed_form"] = (100.0 * slope * (1.0 / Kv + params.drivetrain.d_j / params.drivetrain.k_t)
                                     / max(prof.values)) if ki > 0 else float("inf")
    return res, met


def rundown_dc_gain(params, model=None) -> float:
    """Steady motor speed per volt of the rundown plant [rad/s/V] (no screw).

    At constant speed the twist is constant, so the transmission passes the
    joint damping ``d_j phi2'`` with ``phi2' = phi1'/n``::

        kM/R V = (kM kE / R + Cv + d_j / n^2) phi1'

    Parameters
    ----------
    params : Parameters
        The workbook's parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); uses
        ``motor``, ``drivetrain`` (and ``tool`` for the default ratio).
    model : DrivetrainModel, optional
        Its gear ratio ``n`` is used (default ``None``: :func:`gear_ratio`).
    """
    m, d = params.motor, params.drivetrain
    n = gear_ratio(params) if model is None else model.n
    return (m.kM / m.R) / (m.kM * m.kE / m.R + m.Cv + d.d_j / n ** 2)


# -- section 8: clamping model ----------------------------------------------
def clamping_steady_state(params, voltage: float | None = None) -> dict:
    """Closed-form steady state of the clamping model at a constant voltage.

    Solves ``A x + B V = 0`` (eq. 45).  Returns the angles [rad], the screw
    torque ``k_j phi2`` [N m] (which equals the transmission torque at rest),
    the angle in revolutions, and ``k_j``.

    Parameters
    ----------
    params : Parameters
        The workbook's parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); uses
        ``motor``, ``drivetrain``, ``screw`` and ``tasks['clamping_open_loop']``.
    voltage : float, optional
        The constant voltage [V] (default ``None``: the task's).
    """
    voltage = params.tasks["clamping_open_loop"]["voltage"] if voltage is None else voltage
    k_j = _screw.joint_stiffness(params.screw)
    model = drivetrain_model(params.motor, params.drivetrain, gear_ratio(params), k_j=k_j)
    x = np.linalg.solve(model.A, -model.B * voltage)
    return {"phi1": float(x[0]), "phi2": float(x[1]), "torque": float(k_j * x[1]),
            "torque_transmission": float(model.row_transmission @ x), "revolutions": float(x[1] / (2 * math.pi)),
            "k_j": k_j, "n": model.n}


# -- sections 9-10: clamping control ----------------------------------------
def clamping_controller(params, case: str, **override) -> PIController:
    """The report's clamping controllers: ``"P"``, ``"PI"`` or ``"PI+prefilter"``.

    ``"P"`` uses eq. (50), ``P = u_max/(r n)``: 24 V at standstill.

    Parameters
    ----------
    params : Parameters
        The workbook's parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); uses
        ``tasks['clamping_control']``, ``tasks['limits']`` and the gear ratio.
    case : {'P', 'PI', 'PI+prefilter'}
        Which of the report's controllers.
    **override : PIController's fields to change afterwards (``kp=...`` [V s/rad], ``ki=...`` [V/rad]).

    Raises
    ------
    ValueError
        An unknown ``case``.

    """
    task = params.tasks["clamping_control"]
    u_min, u_max = limits(params)
    n = gear_ratio(params)
    kp_p = u_max / (task["reference"] * n)
    if case == "P":
        ctrl = PIController(kp=kp_p, ki=0.0, u_min=u_min, u_max=u_max)
    elif case == "PI":
        ctrl = PIController(kp=kp_p, ki=task["ki_pi"], u_min=u_min, u_max=u_max)
    elif case == "PI+prefilter":
        ctrl = PIController(kp=task["kp_prefilter"], ki=task["ki_prefilter"], u_min=u_min,
                            u_max=u_max, prefilter=task["prefilter_gain"])
    else:
        raise ValueError(f"clamping_controller: unknown case {case!r}; use 'P', 'PI' or 'PI+prefilter'")
    return ctrl.with_gains(**override) if override else ctrl


def clamping_run(params, controller: PIController, target_torque: float | None = None,
                 mu: float = 0.0, t_max: float | None = None, n_samples: int = 1500,
                 method: str = "exact", source_resistance: float = 0.0, **kw):
    """Hold the output speed reference until the transmission torque reaches the target.

    The *output torque* is the transmission torque at the output shaft
    ``T_t = k_t (phi1/n - phi2) + d_t (phi1'/n - phi2')``, which a torque
    transducer behind the gears measures; the screw itself carries
    ``k_j phi2 + mu F r_s`` (signal ``torque_screw``), and the joint also
    ``d_j phi2'`` (signal ``torque_joint``).

    ``source_resistance`` [ohm]: the supply's internal resistance (0: ideal);
    the controller's ``u_max`` is then its open-circuit voltage.

    Returns ``(result, metrics)``; metrics add ``speed_error`` (% of the
    reference, at the stop or at t_max), ``peak_speed_out``, ``stress`` [Pa]
    and ``angle`` [rad] at the end.

    Parameters
    ----------
    params : Parameters
        The workbook's parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); uses
        ``motor``, ``drivetrain``, ``screw``, ``tasks['clamping_control']`` and ``tasks['limits']``.
    controller : PIController
        The motor-side speed PI: gains [V s/rad], [V/rad], voltage limits [V], prefilter [-].
    target_torque : float, optional
        Stop at this transmission torque [N m] (default ``None``: the task's).
    mu : float, optional
        Thread friction coefficient [-] (default 0: none).
    t_max : float, optional
        Longest run [s] (default ``None``: the task's).
    n_samples : int, optional
        Output grid points over the run (default 1500); the exact solver's peaks and crossings do not
        depend on it.
    method : str, optional
        ``"exact"`` (default) or a ``solve_ivp`` method.
    source_resistance : float, optional
        Internal resistance of the supply [ohm] (default 0: ideal).
    **kw : Passed to :func:`~nutrunner_helpers.models.simulation.simulate` (``rtol``, ``atol``, ...).

    """
    task = params.tasks["clamping_control"]
    target_torque = task["target_torque"] if target_torque is None else target_torque
    t_max = task["t_max"] if t_max is None else t_max
    loop = drivetrain_loop(params, controller, task["reference"], k_j=None, mu=mu,
                           stop_torque=target_torque, source_resistance=source_resistance)
    res = simulate(loop, t_max, n_samples=n_samples, method=method, **kw)
    met = loop_metrics(res, current_limit(params))
    ref = task["reference"]
    w2 = res["speed_out"]
    met["peak_speed_out"] = res.extremum("speed_out", "max")[1]
    met["speed_out_end"] = float(w2[-1])
    met["speed_error"] = 100.0 * (ref - float(w2[-1])) / ref
    met["angle"] = float(res["angle_out"][-1])
    met["stress"] = float(_screw.stress(params.screw, met["angle"]))
    met["torque_end"] = float(res["torque_transmission"][-1])
    met["torque_screw_end"] = float(res["torque_screw"][-1])
    met["twist_out"] = float(res["twist_out"][-1])
    met["twist_motor"] = float(res["twist_motor"][-1])
    return res, met


def clamping_held_speed(params, controller: PIController, k_load: float | None = None,
                        reference: float | None = None) -> float:
    """Output speed [rad/s] a motor-side PI holds while the load torque rises at ``k_load * omega2``.

    After the start, the output torque grows at ``k_load omega2`` (the screw
    spring, plus the thread friction ``g_f`` when it turns forward), so the
    gears twist at ``k_load omega2 / k_t`` and the integrator lags the rising
    current.  Solving the steady ramp for the output speed (notebook 09)::

        omega2 = a K_pf r / (1 + a b),   a = k_t / (k_t + k_load),   b = R k_load / (k_M K_i n^2)

    ``k_load`` defaults to the screw stiffness ``k_j`` [N m/rad]; ``reference``
    to the task's output speed.  ``K_p`` does not appear.

    Parameters
    ----------
    params : Parameters
        The workbook's parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); uses
        ``motor``, ``drivetrain``, ``screw`` and ``tasks['clamping_control']``.
    controller : PIController
        The motor-side speed PI: gains [V s/rad], [V/rad], voltage limits [V], prefilter [-].
    k_load : float, optional
        Rate of the load torque [N m/rad] (default ``None``: the screw stiffness ``k_j``).
    reference : float, optional
        Output-speed reference [rad/s] (default ``None``: the task's).

    Raises
    ------
    ValueError
        ``controller`` has no integral part.
    """
    if not controller.ki > 0:
        raise ValueError("clamping_held_speed: a P controller (I = 0) holds no speed against a rising load")
    m, d = params.motor, params.drivetrain
    n = gear_ratio(params)
    k_load = _screw.joint_stiffness(params.screw) if k_load is None else k_load
    r = params.tasks["clamping_control"]["reference"] if reference is None else reference
    a = d.k_t / (d.k_t + k_load)
    b = m.R * k_load / (m.kM * controller.ki * n ** 2)
    return a * controller.prefilter * r / (1 + a * b)


def aim_torque_for_stress(params, controller: PIController, sigma: float | None = None,
                          mu: float = 0.0, bracket=(5.0, 60.0), xtol: float = 1e-6) -> float:
    """Aim torque [N m] at which the screw stress at the stop equals ``sigma``.

    Root of ``stress(stop at T) - sigma`` over ``T``; each trial is a full
    clamping simulation, and only runs that reach their target count.  The
    stress at the stop grows with the aim torque, so the search is a
    bisection-safeguarded Brent iteration on a checked bracket.  If the upper
    end of the bracket is never reached within ``t_max`` (a target above what
    the motor can give), the bracket is shrunk toward its lower end, by
    halving, until a run reaches it.  Every run is checked
    (:func:`run_failure`): a run that did not reach its target within
    ``t_max`` is a result, one that ended for any other reason an error.

    Parameters
    ----------
    params : Parameters
        The workbook's parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); uses
        what :func:`clamping_run` uses, and ``screw.sigma_yield`` [Pa].
    controller : PIController
        The motor-side speed PI: gains [V s/rad], [V/rad], voltage limits [V], prefilter [-].
    sigma : float, optional
        Screw stress wanted at the stop [Pa] (default ``None``: ``screw.sigma_yield``).
    mu : float, optional
        Thread friction coefficient [-] (default 0: none).
    bracket : tuple of float, optional
        ``(low, high)`` aim torques searched [N m] (default ``(5.0, 60.0)``).
    xtol : float, optional
        Absolute tolerance of the aim torque [N m] (default 1e-6).

    Raises
    ------
    SearchError
        When a run fails (naming its aim torque and status), no run in the
        bracket reaches its target, or the stress stays below (or above)
        ``sigma`` over every reachable target.
    """
    sigma = params.screw.sigma_yield if sigma is None else sigma
    lo, hi = (float(b) for b in bracket)
    what = f"aim_torque_for_stress (sigma = {sigma / 1e6:.4g} MPa, mu = {mu:g})"
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
        raise SearchError(f"{what}: the bracket must be 0 < low < high N m, got [{lo:g}, {hi:g}]")

    def trial(T):
        res, met = clamping_run(params, controller, T, mu=mu)
        why = run_failure(res)
        if why:
            raise SearchError(f"{what}: the run aimed at {T:.6g} N m ended '{why}'; no aim torque is read from a failed run")
        return res, (met["stress"] - sigma if res.status == "target reached" else None)

    res_lo, f_lo = trial(lo)
    if f_lo is None:
        raise SearchError(f"{what}: even the low end {lo:g} N m of the bracket is not reached"
                          f" ({res_lo.status}); no aim torque can be found")
    if f_lo > 0:
        raise SearchError(f"{what}: the stress at a {lo:g} N m stop is already {(f_lo + sigma) / 1e6:.4g} MPa,"
                          f" above the target; lower the bracket")
    top = hi
    res_hi, f_hi = trial(top)
    for _ in range(40):
        if f_hi is not None:
            break
        top = lo + 0.5 * (top - lo)
        res_hi, f_hi = trial(top)
    if f_hi is None:
        raise SearchError(f"{what}: no target above {lo:g} N m in the bracket [{lo:g}, {hi:g}] N m is reached")
    if f_hi < 0:
        reason = "" if top == hi else f" (the highest reached target in the bracket is {top:.4g} N m)"
        raise SearchError(f"{what}: the stress stays below the target over the reachable bracket"
                          f" [{lo:g}, {top:.4g}] N m{reason}: {(f_hi + sigma) / 1e6:.4g} MPa at {top:.4g} N m")

    def f(T):
        res, val = trial(T)
        if val is None:
            raise SearchError(f"{what}: the run at {T:.6g} N m inside the checked bracket ended '{res.status}'"
                              f" although {top:.4g} N m is reached; reaching is not monotone in the aim torque")
        return val

    return float(brentq(f, lo, top, xtol=xtol))


def final_tightening(params, n_samples: int = 1500, u_max: float | None = None, **kw):
    """Section 10.3: PI with prefilter, mu from the screw data, the final aim torque.

    ``u_max`` [V] overrides the supply (a battery's open-circuit voltage; pass
    ``source_resistance`` too for its internal resistance).

    Parameters
    ----------
    params : Parameters
        The workbook's parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); uses
        what :func:`clamping_run` uses, ``screw.mu`` and ``tasks['stress_friction']``.
    n_samples : int, optional
        Output grid points over the run (default 1500); the exact solver's peaks and crossings do not
        depend on it.
    u_max : float, optional
        Top voltage limit [V] (default ``None``: the task's supply).
    **kw : Passed to :func:`clamping_run` (``source_resistance``, ``method`` ...).

    """
    ctrl = clamping_controller(params, "PI+prefilter")
    if u_max is not None:
        ctrl = ctrl.with_gains(u_max=u_max)
    return clamping_run(params, ctrl, params.tasks["stress_friction"]["target_torque_final"],
                        mu=params.screw.mu, n_samples=n_samples, **kw)


# -- section 11: energy -------------------------------------------------------
def clamping_energy(params, n_samples: int = 20000) -> dict:
    """Electrical energy of the final clamping (eq. 54), its split, and eq. (55).

    Returns ``energy`` [J], ``energy_cumulative`` (array) with ``time``,
    ``split`` (see :func:`energy_split`) and ``nuts`` (per battery charge).

    Parameters
    ----------
    params : Parameters
        The workbook's parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); uses
        what :func:`final_tightening` uses, ``battery`` and ``tasks['energy']``.
    n_samples : int, optional
        Output grid points (default 20000): the energy terms are trapezoid integrals.
    """
    res, met = final_tightening(params, n_samples=n_samples)
    e_cum = electrical_energy(res)
    split = energy_split(res)
    phases = params.tasks["energy"]["phases_per_clamping"]
    return {"energy": float(e_cum[-1]), "energy_cumulative": e_cum, "time": res.t,
            "split": split, "nuts": nuts_per_charge(params.battery, float(e_cum[-1]), phases),
            "result": res, "metrics": met}
