"""The screw as a spring in the clamping phase (report sections 8 and 10).

An axial bar spring ``k_s = E A / L0`` turned by a thread of pitch ``p``:
the nut advances ``dx = p/(2 pi) dphi``, so by equal stored energy (eq. 40)
the rotational stiffness is ``k_j = k_s (p/(2 pi))^2`` [N m/rad].
"""
from __future__ import annotations

import math

import numpy as np

from ..loading.parameters import ScrewParams

__all__ = ["area", "axial_stiffness", "lead", "joint_stiffness", "axial_force", "stress",
           "friction_gain", "screw_torque", "angle_for_stress", "aim_torque_estimate"]


def area(s: ScrewParams) -> float:
    """Cross-section from the nominal diameter, pi d^2 / 4 [m^2].

    Parameters
    ----------
    s : ScrewParams
        The screw in SI: ``E`` [Pa], ``d``, ``p``, ``L0``, ``r_s`` [m], ``mu`` [-].
    """
    return math.pi * s.d ** 2 / 4.0


def axial_stiffness(s: ScrewParams) -> float:
    """k_s = E A / L0 [N/m].

    Parameters
    ----------
    s : ScrewParams
        The screw in SI: ``E`` [Pa], ``d``, ``p``, ``L0``, ``r_s`` [m], ``mu`` [-].
    """
    return s.E * area(s) / s.L0


def lead(s: ScrewParams) -> float:
    """Axial travel per radian, p / (2 pi) [m/rad].

    Parameters
    ----------
    s : ScrewParams
        The screw in SI: ``E`` [Pa], ``d``, ``p``, ``L0``, ``r_s`` [m], ``mu`` [-].
    """
    return s.p / (2.0 * math.pi)


def joint_stiffness(s: ScrewParams) -> float:
    """k_j = k_s (p / 2 pi)^2 [N m/rad] (eq. 41; the report prints N m/rad^2).

    Parameters
    ----------
    s : ScrewParams
        The screw in SI: ``E`` [Pa], ``d``, ``p``, ``L0``, ``r_s`` [m], ``mu`` [-].
    """
    return axial_stiffness(s) * lead(s) ** 2


def axial_force(s: ScrewParams, phi2):
    """Clamp force F = k_s p/(2 pi) phi2 [N] for a turning angle ``phi2`` [rad].

    Parameters
    ----------
    s : ScrewParams
        The screw in SI: ``E`` [Pa], ``d``, ``p``, ``L0``, ``r_s`` [m], ``mu`` [-].
    phi2 : float or array_like
        Turning angle of the output since the head's contact [rad].
    """
    return axial_stiffness(s) * lead(s) * np.asarray(phi2, dtype=float)


def stress(s: ScrewParams, phi2):
    """Normal stress F / A [Pa] in the screw.

    Parameters
    ----------
    s : ScrewParams
        The screw in SI: ``E`` [Pa], ``d``, ``p``, ``L0``, ``r_s`` [m], ``mu`` [-].
    phi2 : float or array_like
        Turning angle of the output since the head's contact [rad].
    """
    return axial_force(s, phi2) / area(s)


def angle_for_stress(s: ScrewParams, sigma: float) -> float:
    """Turning angle [rad] at which the stress reaches ``sigma`` [Pa].

    Parameters
    ----------
    s : ScrewParams
        The screw in SI: ``E`` [Pa], ``d``, ``p``, ``L0``, ``r_s`` [m], ``mu`` [-].
    sigma : float
        Normal stress in the screw [Pa].
    """
    return sigma * area(s) / (axial_stiffness(s) * lead(s))


def friction_gain(s: ScrewParams, mu: float | None = None) -> float:
    """Coulomb thread friction per radian of turn, mu r_s k_s p/(2 pi) [N m/rad].

    The friction torque of eq. (51) is ``mu F r_s = friction_gain * phi2``
    while the nut turns forward.

    Parameters
    ----------
    s : ScrewParams
        The screw in SI: ``E`` [Pa], ``d``, ``p``, ``L0``, ``r_s`` [m], ``mu`` [-].
    mu : float, optional
        Thread friction coefficient [-] (default ``None``: ``s.mu``).
    """
    mu = s.mu if mu is None else mu
    return mu * s.r_s * axial_stiffness(s) * lead(s)


def screw_torque(s: ScrewParams, phi2, omega2=None, mu: float = 0.0):
    """Torque the screw takes [N m]: spring ``k_j phi2`` plus thread friction.

    The friction ``mu F r_s`` opposes the turning direction ``sign(omega2)``
    (forward if ``omega2`` is None).

    Parameters
    ----------
    s : ScrewParams
        The screw in SI: ``E`` [Pa], ``d``, ``p``, ``L0``, ``r_s`` [m], ``mu`` [-].
    phi2 : float or array_like
        Turning angle of the output since the head's contact [rad].
    omega2 : float or array_like, optional
        Output speed [rad/s]; only its sign is used (default ``None``: forward).
    mu : float, optional
        Thread friction coefficient [-] (default 0: no friction; ``s.mu`` is not used).

    Returns
    -------
    float or ndarray
        The torque [N m], shaped as ``phi2`` (and ``omega2``).
    """
    phi2 = np.asarray(phi2, dtype=float)
    direction = 1.0 if omega2 is None else np.sign(omega2)
    return joint_stiffness(s) * phi2 + friction_gain(s, mu) * phi2 * direction


def aim_torque_estimate(s: ScrewParams, mu: float, sigma: float, d_j: float, omega: float) -> float:
    """Closed-form aim torque [N m] for the stress ``sigma`` at the stop: ``(k_j + g_f(mu)) phi(sigma) + d_j omega``.

    The transmission torque at the stop, with the output turning at ``omega`` and its
    inertia's torque neglected.

    Parameters
    ----------
    s : ScrewParams
    mu : float
        Thread friction [-].
    sigma : float
        Screw stress at the stop [Pa].
    d_j : float
        Joint damping [N m s/rad].
    omega : float
        Output speed at the stop [rad/s].
    """
    return (joint_stiffness(s) + friction_gain(s, mu)) * angle_for_stress(s, sigma) + d_j * omega
