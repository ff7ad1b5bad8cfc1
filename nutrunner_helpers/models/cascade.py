"""The current-controlled drive: a current (torque) loop inside a speed loop (notebook 13).

Structure and tuning follow Modelica's ControlledDCDrives (``DriveDataDCPM``)
and Haumer's tutorial "Control of Electric Drives" (2017):

* the small delays of the current loop (inverter dead time and current
  measurement filter) are lumped into one lag ``T_sigma = small_delay_periods / f_S``;
* **current loop, modulus (absolute) optimum**: a PI
  ``k_p,i (1 + 1/(s T_i,i))`` on the plant ``1/(R (1 + s T_a))`` with the lag
  ``1/(1 + s T_sigma)``; ``T_i,i = T_a = L/R`` cancels the electrical pole
  and ``k_p,i = R T_a/(2 T_sigma)`` gives the closed loop
  ``1/(1 + 2 s T_sigma + 2 s^2 T_sigma^2)`` (damping 1/sqrt(2), 4.3 % overshoot);
  the back-EMF ``k_E omega`` is fed forward;
* **speed loop, symmetrical optimum**: the closed current loop is about
  ``1/(1 + s T_sub)`` with ``T_sub = 2 T_sigma``; on the integrating plant
  ``k_M/(s J_eq)`` the PI ``k_p,w = J_eq/(a T_sub k_M)`` [A s/rad],
  ``T_i,w = a^2 T_sub`` puts the crossover at ``1/(a T_sub)`` with the phase
  margin ``arctan((a^2 - 1)/(2 a))`` (36.9 degrees for a = 2); a prefilter
  ``1/(1 + s T_i,w)`` on the reference cancels the PI's zero;
* the speed loop's output, the current reference, is limited to
  ``+-I_max``, the current loop's output to the supply ``+-U``; both PIs use
  back-calculation anti-windup (tracking time = their integral time).

``J_eq = J_1 + J_2/n^2`` is the inertia seen by the motor, the output side
reflected through the gear ratio ``n``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..loading.parameters import Parameters
from .drivetrain import gear_ratio

__all__ = ["CascadeTuning", "tuning", "current_loop_tf", "speed_loop_tfs", "phase_margin_so",
           "torque_at_current", "current_for_torque"]


@dataclass(frozen=True)
class CascadeTuning:
    """The cascade's settings, in SI.

    Attributes
    ----------
    t_sigma, t_a, t_sub : float
        Small-delay sum, armature time constant ``L/R`` and the closed current
        loop's substitute time constant ``2 t_sigma`` [s].
    kp_i : float
        Current PI gain [V/A]; ``ti_i`` its integral time [s].
    a : float
        Symmetrical-optimum ratio (crossover ``1/(a t_sub)``).
    j_eq : float
        Inertia at the motor, ``J1 + J2/n**2`` [kg m^2].
    kp_w : float
        Speed PI gain, motor-speed error to current [A s/rad]; ``ti_w`` [s].
    t_prefilter : float
        Reference prefilter time constant [s] (= ``ti_w``).
    i_max, u_max : float
        Current-reference limit [A] and supply [V].
    n : float
        Gear ratio.
    """

    t_sigma: float
    t_a: float
    kp_i: float
    ti_i: float
    t_sub: float
    a: float
    j_eq: float
    kp_w: float
    ti_w: float
    t_prefilter: float
    i_max: float
    u_max: float
    n: float


def tuning(params: Parameters, n: float | None = None, t_sigma: float | None = None,
           a: float | None = None, i_max: float | None = None, u_max: float | None = None) -> CascadeTuning:
    """The cascade tuned by the modulus and symmetrical optima (module docstring).

    Parameters
    ----------
    params : Parameters
        The workbook's parameters; uses ``drive``, ``motor``, ``drivetrain``, ``tasks`` and ``tool``.
    n : float, optional
        Gear ratio [-] (default: eq. 20).
    t_sigma : float, optional
        Small-delay sum [s] (default: ``data/drive.yaml``: periods / f_S).
    a : float, optional
        Symmetrical-optimum ratio [-], > 1 (default from ``data/drive.yaml``).
    i_max : float, optional
        Current limit [A] (default: ``peak_current_ratio`` of ``data/drive.yaml``
        times the rated current).
    u_max : float, optional
        Supply [V] (default: the tasks' voltage limit, the winding's U_N).
    """
    drive = params.drive.section("values")
    m, d = params.motor, params.drivetrain
    n = gear_ratio(params) if n is None else float(n)
    t_sigma = drive["small_delay_periods"] / drive["f_switch"] if t_sigma is None else float(t_sigma)
    a = drive["a"] if a is None else float(a)
    if not (t_sigma > 0 and math.isfinite(t_sigma)):
        raise ValueError(f"cascade.tuning: T_sigma must be a positive time, got {t_sigma!r}")
    if not (a > 1 and math.isfinite(a)):
        raise ValueError(f"cascade.tuning: the symmetrical optimum needs a > 1, got {a!r}")
    i_max = drive["peak_current_ratio"] * m.I_N if i_max is None else float(i_max)
    if not (i_max > 0 and math.isfinite(i_max)):
        raise ValueError(f"cascade.tuning: I_max must be a positive current, got {i_max!r}")
    u_max = params.tasks["limits"]["voltage_max"] if u_max is None else float(u_max)
    t_a = m.L / m.R
    t_sub = 2.0 * t_sigma
    j_eq = d.J1 + d.J2 / n ** 2
    ti_w = a ** 2 * t_sub
    return CascadeTuning(t_sigma=t_sigma, t_a=t_a, kp_i=m.R * t_a / (2.0 * t_sigma), ti_i=t_a,
                         t_sub=t_sub, a=a, j_eq=j_eq, kp_w=j_eq / (a * t_sub * m.kM), ti_w=ti_w,
                         t_prefilter=ti_w, i_max=i_max, u_max=u_max, n=n)


def current_loop_tf(params: Parameters, tun: CascadeTuning):
    """Closed current loop ``I/I_ref`` with the back-EMF compensated (python-control TF).

    Plant ``1/((1 + s T_sigma) R (1 + s T_a))``, PI ``k_p (1 + s T_i)/(s T_i)``.

    Parameters
    ----------
    params : Parameters
        The workbook's parameters; uses ``motor`` (and, for the default ``n``, ``tool``).
    tun : CascadeTuning
        The cascade's settings (:func:`tuning`).

    Returns
    -------
    control.TransferFunction
        ``I/I_ref`` [-].
    """
    import control

    m = params.motor
    s = control.tf("s")
    plant = 1 / ((1 + s * tun.t_sigma) * m.R * (1 + s * tun.t_a))
    pi = tun.kp_i * (1 + s * tun.ti_i) / (s * tun.ti_i)
    return control.feedback(pi * plant, 1)


def speed_loop_tfs(params: Parameters, tun: CascadeTuning):
    """The speed loop with the current loop replaced by ``1/(1 + s T_sub)``.

    Returns ``(open_loop, closed_loop, closed_with_prefilter)``: motor speed
    over its reference, python-control transfer functions.

    Parameters
    ----------
    params : Parameters
        The workbook's parameters; uses ``motor`` (and, for the default ``n``, ``tool``).
    tun : CascadeTuning
        The cascade's settings (:func:`tuning`).
    """
    import control

    m = params.motor
    s = control.tf("s")
    pi = tun.kp_w * (1 + s * tun.ti_w) / (s * tun.ti_w)
    plant = m.kM / (s * tun.j_eq) / (1 + s * tun.t_sub)
    open_loop = pi * plant
    closed = control.feedback(open_loop, 1)
    return open_loop, closed, closed / (1 + s * tun.t_prefilter)


def phase_margin_so(a: float) -> float:
    """Closed-form phase margin of the symmetrical optimum [rad]: ``arctan((a^2 - 1)/(2a))``.

    Parameters
    ----------
    a : float
        Symmetrical-optimum ratio [-], > 1.
    """
    return math.atan((a * a - 1.0) / (2.0 * a))


def torque_at_current(params: Parameters, current: float, n: float | None = None) -> float:
    """Output torque [N m] at stall for a motor current: ``n k_M i``.

    The drivetrain model (like the report's) has viscous motor friction
    only; the datasheet's static friction ``C_0`` would take ``n C_0`` more.

    Parameters
    ----------
    params : Parameters
        The workbook's parameters; uses ``motor`` (and, for the default ``n``, ``tool``).
    current : float
        Motor current [A].
    n : float, optional
        Gear ratio [-] (default ``None``: :func:`~nutrunner_helpers.models.drivetrain.gear_ratio`, eq. 20).
    """
    n = gear_ratio(params) if n is None else n
    return n * params.motor.kM * current


def current_for_torque(params: Parameters, torque: float, n: float | None = None) -> float:
    """Motor current [A] that holds an output torque at stall: ``T/(n k_M)``.

    Parameters
    ----------
    params : Parameters
        The workbook's parameters; uses ``motor`` (and, for the default ``n``, ``tool``).
    torque : float
        Output torque [N m].
    n : float, optional
        Gear ratio [-] (default ``None``: :func:`~nutrunner_helpers.models.drivetrain.gear_ratio`, eq. 20).
    """
    n = gear_ratio(params) if n is None else n
    return torque / (n * params.motor.kM)
