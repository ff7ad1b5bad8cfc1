"""Energy per tightening and nuts per battery charge (report section 11).

The electrical energy drawn during clamping is eq. (54),
``E = int V i dt`` with ``i = (V - kE phi1')/R``.  The power balance of the
drivetrain model splits it, term by term::

    V i = R i^2                                  copper loss
        + Cv phi1'^2                             motor viscous friction
        + d_t (phi1'/n - phi2')^2                transmission damping
        + d_j phi2'^2                            joint damping
        + T_f phi2'                              thread (Coulomb) friction
        + d/dt(J1 phi1'^2/2 + J2 phi2'^2/2)      kinetic energy
        + d/dt(k_t twist^2/2 + k_j phi2^2/2)     spring energy
        + (kE - kM) i phi1'                      datasheet kE != kM

Eq. (55) counts a tightening as ``phases`` (2) times the clamping energy: it
assumes the rundown costs as much as the clamping.  :func:`cycle_energy`
puts that count beside the whole cycle, rundown plus clamping, each phase
integrated from its own simulation.
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import cumulative_trapezoid

__all__ = ["electrical_energy", "energy_split", "nuts_per_charge", "cycle_energy",
           "steady_power_coefficient", "quasi_static_energy"]


def electrical_energy(res) -> np.ndarray:
    """Cumulative electrical energy ``int V i dt`` [J] over ``res.t``.

    Parameters
    ----------
    res : SimResult
        A drivetrain simulation with the channels ``voltage`` [V] and ``current`` [A] over ``res.t`` [s].

    Returns
    -------
    ndarray
        The energy [J] at each instant of ``res.t``, 0 at the first.
    """
    return cumulative_trapezoid(res["voltage"] * res["current"], res.t, initial=0.0)


def energy_split(res) -> dict:
    """Energy terms [J] of a drivetrain simulation, and the balance residual.

    Returns a dict: ``electrical``, ``copper``, ``motor_friction``,
    ``transmission_damping``, ``joint_damping``, ``thread_friction``,
    ``kinetic``, ``spring_transmission``, ``spring_screw``, ``kE_kM_mismatch``,
    ``residual`` (electrical minus all the others) and ``residual_relative``.
    Use a fine output grid (``n_samples`` of several thousand): the terms are
    trapezoid integrals.

    Parameters
    ----------
    res : SimResult
        A drivetrain simulation (``res.loop`` holds its parameters and model) with the channels
        ``voltage``, ``current``, ``speed_motor``, ``speed_out``, ``twist_out``, ``angle_out`` and
        ``torque_friction`` over ``res.t`` [s], in SI.
    """
    loop = res.loop
    p = loop.params
    m, dt = p.motor, p.drivetrain
    n, kj = loop.model.n, loop.model.k_j
    t, i, V = res.t, res["current"], res["voltage"]
    w1, w2 = res["speed_motor"], res["speed_out"]
    integ = lambda power: float(np.trapezoid(power, t))
    twist = res["twist_out"]
    out = {
        "electrical": integ(V * i),
        "copper": integ(m.R * i ** 2),
        "motor_friction": integ(m.Cv * w1 ** 2),
        "transmission_damping": integ(dt.d_t * (w1 / n - w2) ** 2),
        "joint_damping": integ(dt.d_j * w2 ** 2),
        "thread_friction": integ(res["torque_friction"] * w2),
        "kinetic": 0.5 * dt.J1 * w1[-1] ** 2 + 0.5 * dt.J2 * w2[-1] ** 2,
        "spring_transmission": 0.5 * dt.k_t * twist[-1] ** 2,
        "spring_screw": 0.5 * kj * res["angle_out"][-1] ** 2,
        "kE_kM_mismatch": integ((m.kE - m.kM) * i * w1),
    }
    parts = sum(v for k, v in out.items() if k != "electrical")
    out["residual"] = out["electrical"] - parts
    out["residual_relative"] = out["residual"] / out["electrical"]
    return out


def nuts_per_charge(battery, energy_clamping: float, phases: float = 2.0) -> float:
    """Eq. (55): battery energy U C over ``phases`` times the clamping energy [J].

    Parameters
    ----------
    battery : BatteryParams
        ``voltage`` [V] and ``capacity`` [A s].
    energy_clamping : float
        Electrical energy of one clamping phase [J].
    phases : float, optional
        Clamping energies counted per tightening [-] (default 2, eq. 55).
    """
    return battery.voltage * battery.capacity / (phases * energy_clamping)


def cycle_energy(rundown, clamping, battery, phases: float = 2.0) -> dict:
    """Energy of one tightening and nuts per charge, by eq. (55) and by the whole cycle.

    Parameters
    ----------
    rundown, clamping : SimResult
        The two phases of one tightening, each with ``voltage`` [V] and
        ``current`` [A] over ``t`` [s].  Current fed back while braking
        (``V i < 0``) counts as energy returned to the battery.
    battery : BatteryParams
        ``voltage`` [V] and ``capacity`` [A s].
    phases : float
        Eq. (55)'s count [-] of clamping energies per tightening (2: the rundown
        assumed to cost as much as the clamping).

    Returns
    -------
    dict
        ``rundown``, ``clamping`` [J] (``int V i dt`` of each phase);
        ``cycle_eq55`` = ``phases * clamping`` and ``cycle`` = ``rundown +
        clamping`` [J]; ``nuts_eq55`` and ``nuts_cycle`` (battery energy
        ``U C`` over each); ``rundown_over_clamping`` (1 where eq. (55)'s
        assumption holds); ``battery`` = ``U C`` [J].
    """
    e_run = float(electrical_energy(rundown)[-1])
    e_clamp = float(electrical_energy(clamping)[-1])
    stored = battery.voltage * battery.capacity
    cycle = e_run + e_clamp
    return {
        "rundown": e_run,
        "clamping": e_clamp,
        "cycle_eq55": phases * e_clamp,
        "cycle": cycle,
        "nuts_eq55": nuts_per_charge(battery, e_clamp, phases),
        "nuts_cycle": stored / cycle,
        "rundown_over_clamping": e_run / e_clamp,
        "battery": stored,
    }


def steady_power_coefficient(motor, drivetrain, n: float) -> float:
    """Electrical power per squared output speed at constant speed, no screw [W s^2/rad^2].

    At a constant output speed ``w2`` (motor ``n w2``) the twist is constant,
    so the motor supplies its own friction and the joint damping:
    ``i = (Cv n + d_j/n) w2 / kM`` and ``V = R i + kE n w2``; hence
    ``V i = a w2^2`` with ``a = R c^2 + kE n c``, ``c = (Cv n + d_j/n)/kM``.

    Parameters
    ----------
    motor : MotorParams
        The motor in SI; uses ``R`` [ohm], ``kE`` [V s/rad], ``kM`` [N m/A], ``Cv`` [N m s/rad].
    drivetrain : DrivetrainParams
        The drivetrain in SI; uses ``d_j`` [N m s/rad].
    n : float
        Gear ratio [-].
    """
    c = (motor.Cv * n + drivetrain.d_j / n) / motor.kM
    return motor.R * c ** 2 + motor.kE * n * c


def quasi_static_energy(motor, drivetrain, n: float, t, speed_out) -> float:
    """Electrical energy [J] of following ``speed_out(t)`` [rad/s] as a chain of steady states.

    ``int a w2(t)^2 dt`` with :func:`steady_power_coefficient`: it neglects
    the tracking lag and the (small) power that accelerates the inertias, so
    it is a closed form to hold a simulated rundown against.

    Parameters
    ----------
    motor : MotorParams
        The motor in SI; uses ``R`` [ohm], ``kE`` [V s/rad], ``kM`` [N m/A], ``Cv`` [N m s/rad].
    drivetrain : DrivetrainParams
        The drivetrain in SI; uses ``d_j`` [N m s/rad].
    n : float
        Gear ratio [-].
    t : array_like
        Instants [s], rising.
    speed_out : array_like
        Output speed [rad/s] at those instants.
    """
    a = steady_power_coefficient(motor, drivetrain, n)
    return float(np.trapezoid(a * np.asarray(speed_out, float) ** 2, np.asarray(t, float)))
