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
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import cumulative_trapezoid

__all__ = ["electrical_energy", "energy_split", "nuts_per_charge"]


def electrical_energy(res) -> np.ndarray:
    """Cumulative electrical energy ``int V i dt`` [J] over ``res.t``."""
    return cumulative_trapezoid(res["voltage"] * res["current"], res.t, initial=0.0)


def energy_split(res) -> dict:
    """Energy terms [J] of a drivetrain simulation, and the balance residual.

    Returns a dict: ``electrical``, ``copper``, ``motor_friction``,
    ``transmission_damping``, ``joint_damping``, ``thread_friction``,
    ``kinetic``, ``spring_transmission``, ``spring_screw``, ``kE_kM_mismatch``,
    ``residual`` (electrical minus all the others) and ``residual_relative``.
    Use a fine output grid (``n_samples`` of several thousand): the terms are
    trapezoid integrals.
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
    """Eq. (55): battery energy U C over ``phases`` times the clamping energy [J]."""
    return battery.voltage * battery.capacity / (phases * energy_clamping)
