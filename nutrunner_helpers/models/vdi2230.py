"""The bolted joint by VDI 2230 Part 1: torque, preload and assembly stress (notebook 15).

All inputs and outputs are SI (m, N, N m, Pa, rad); the thread, the head and the
strength class come from ``data/thread_M8.yaml`` through
:func:`nutrunner_helpers.loading.parameters.load_bolt`.  Every function accepts numpy
arrays for the friction coefficients, forces and torques.

Two routes to the tightening torque are kept side by side:

* VDI 2230's engineering formula, with its printed coefficients (eq. of the
  tightening torque)::

      M_A = F_M (0.16 P + 0.58 d_2 mu_G + mu_K D_Km / 2)

  split into the pitch (the work that stretches the bolt), the thread friction
  and the head friction;
* the lead-angle route it approximates (a wedge on the pitch diameter, the
  flank angle turning mu_G into mu' = mu_G / cos(beta/2))::

      M_A = F (d_2/2) tan(phi + rho') + F mu_K D_Km / 2,
      tan phi = P / (pi d_2),  tan rho' = mu'.

0.16 stands for 1/(2 pi) = 0.159 and 0.58 for 1/(2 cos 30 deg) = 0.577; both
are printed to two decimals (:func:`coefficient_bound` is what that rounding
can change).

The assembly stress is the von Mises stress of tension on the stress area and
thread torsion on the stress diameter d_0 = (d_2 + d_3)/2::

    sigma_red = sqrt((F/A_s)^2 + 3 (k_tau M_G / W_p)^2),   W_p = pi d_0^3 / 16,

elastic with ``k_tau = 1``.  VDI 2230 (editions 2003 and 2015) bases the
permissible assembly preload F_Mzul on three quarters of that torsion (its
factor 3/2 where the elastic stress has 2); the 1986 edition's tables use the
full elastic torsion.
"""
from __future__ import annotations

import math

import numpy as np

from ..loading.parameters import BoltGrade, BoltResilience, ThreadParams

__all__ = [
    "VDI_PITCH", "VDI_THREAD", "VDI_TORSION",
    "basic_pitch_diameter", "basic_minor_diameter", "stress_diameter", "stress_area_formula",
    "minor_area_formula", "head_friction_diameter", "lead_angle", "friction_angle",
    "torque_factor", "torque_split", "thread_torque", "torque_lead_angle", "coefficient_bound",
    "polar_modulus", "stress_components", "assembly_stress", "preload_at_yield",
    "preload_elastic_limit", "tightening_torque", "preload_at_torque", "utilisation",
    "tightening", "bolt_resilience", "bolt_stiffness", "torque_rate", "bolt_force",
    "hardening_ratio", "torque_angle",
]

#: VDI 2230's printed coefficient of the pitch term, for 1/(2 pi).
VDI_PITCH = 0.16
#: VDI 2230's printed coefficient of the thread friction, for 1/(2 cos 30 deg).
VDI_THREAD = 0.58
#: Share of the elastic thread torsion in VDI 2230's (2003, 2015) F_Mzul: its 3/2 against 2.
VDI_TORSION = 0.75
_PRINTED_HALF_UNIT = 0.005       # both coefficients are printed to two decimals


# -- input checks: one line that names the argument -------------------------------
def _mu(mu, name: str = "mu_G"):
    a = np.asarray(mu, dtype=float)
    if not np.all(np.isfinite(a)) or np.any(a < 0) or np.any(a >= 1):
        raise ValueError(f"{name}: a friction coefficient must lie in [0, 1) (0.08-0.16 for oiled"
                         f" steel bolts), got {mu!r:.60}")
    return a if a.ndim else float(a)


def _nonneg(x, name: str, unit: str):
    a = np.asarray(x, dtype=float)
    if not np.all(np.isfinite(a)) or np.any(a < 0):
        raise ValueError(f"{name}: must be a finite, non-negative value in {unit}, got {x!r:.60}")
    return a if a.ndim else float(a)


def _nu(nu) -> float:
    nu = float(nu)
    if not (math.isfinite(nu) and 0 < nu <= 1):
        raise ValueError(f"nu: the utilisation of R_p0.2 must lie in (0, 1], got {nu!r}")
    return nu


# -- thread geometry ------------------------------------------------------------------
def basic_pitch_diameter(d: float, P: float) -> float:
    """Pitch diameter of the ISO basic profile, d_2 = d - (3/4) H, H = (sqrt(3)/2) P [m].

    Parameters
    ----------
    d : float
        Nominal (major) diameter of the thread [m].
    P : float
        Pitch [m].
    """
    return d - 0.75 * (math.sqrt(3.0) / 2.0) * P


def basic_minor_diameter(d: float, P: float) -> float:
    """Bolt minor diameter, d_3 = d - (17/12) H with H = (sqrt(3)/2) P [m] (root radius H/6).

    Parameters
    ----------
    d : float
        Nominal (major) diameter of the thread [m].
    P : float
        Pitch [m].
    """
    return d - (17.0 / 12.0) * (math.sqrt(3.0) / 2.0) * P


def stress_diameter(t: ThreadParams) -> float:
    """d_0 = d_S = (d_2 + d_3)/2 [m], the diameter of the stress area.

    Parameters
    ----------
    t : ThreadParams
        The thread and the bearing face in SI, lengths [m], flank angle [rad] (``load_bolt().thread``).
    """
    return 0.5 * (t.d2 + t.d3)


def stress_area_formula(d2: float, d3: float) -> float:
    """A_s = (pi/4) ((d_2 + d_3)/2)^2 [m^2] (ISO 898-1's definition).

    Parameters
    ----------
    d2 : float
        Pitch diameter d_2 [m].
    d3 : float
        Bolt minor diameter d_3 [m].
    """
    return math.pi / 4.0 * (0.5 * (d2 + d3)) ** 2


def minor_area_formula(d3: float) -> float:
    """A_d3 = (pi/4) d_3^2 [m^2].

    Parameters
    ----------
    d3 : float
        Bolt minor diameter d_3 [m].
    """
    return math.pi / 4.0 * d3 ** 2


def head_friction_diameter(t: ThreadParams) -> float:
    """D_Km = (d_W + d_h)/2 [m], the mean diameter of the head's (or nut's) bearing face.

    Parameters
    ----------
    t : ThreadParams
        The thread and the bearing face in SI, lengths [m], flank angle [rad] (``load_bolt().thread``).
    """
    return 0.5 * (t.d_W + t.d_h)


def lead_angle(t: ThreadParams) -> float:
    """phi = atan(P / (pi d_2)) [rad].

    Parameters
    ----------
    t : ThreadParams
        The thread and the bearing face in SI, lengths [m], flank angle [rad] (``load_bolt().thread``).
    """
    return math.atan(t.P / (math.pi * t.d2))


def friction_angle(t: ThreadParams, mu_G):
    """rho' = atan(mu_G / cos(beta/2)) [rad], the flank angle beta raising the friction.

    Parameters
    ----------
    t : ThreadParams
        The thread and the bearing face in SI, lengths [m], flank angle [rad] (``load_bolt().thread``).
    mu_G : float or array
        Friction coefficient in the thread [-], in [0, 1).
    """
    return np.arctan(_mu(mu_G) / math.cos(0.5 * t.flank_angle))


# -- torque and preload -------------------------------------------------------------
def torque_factor(t: ThreadParams, mu_G, mu_K):
    """M_A / F_M [m] by VDI 2230: 0.16 P + 0.58 d_2 mu_G + mu_K D_Km/2.

    Parameters
    ----------
    t : ThreadParams
    mu_G, mu_K : float or array
        Friction in the thread and under the head (or nut) [-].
    """
    mu_G, mu_K = _mu(mu_G), _mu(mu_K, "mu_K")
    return VDI_PITCH * t.P + VDI_THREAD * t.d2 * mu_G + mu_K * head_friction_diameter(t) / 2.0


def torque_split(t: ThreadParams, F, mu_G, mu_K) -> dict:
    """The tightening torque [N m] split into its three VDI terms.

    Returns ``pitch`` (0.16 P F: what stretches the bolt), ``thread``
    (0.58 d_2 mu_G F), ``head`` (mu_K D_Km/2 F) and ``total`` (their sum).

    Parameters
    ----------
    t : ThreadParams
        The thread and the bearing face in SI, lengths [m], flank angle [rad] (``load_bolt().thread``).
    F : float or array
        Assembly preload [N], >= 0.
    mu_G : float or array
        Friction coefficient in the thread [-], in [0, 1).
    mu_K : float or array
        Friction coefficient under the head (or nut) [-], in [0, 1).

    Returns
    -------
    dict of str to float or array
        ``pitch``, ``thread``, ``head`` and ``total`` [N m], shaped as the broadcast inputs.
    """
    F = _nonneg(F, "F", "N")
    mu_G, mu_K = _mu(mu_G), _mu(mu_K, "mu_K")
    parts = {"pitch": VDI_PITCH * t.P * F, "thread": VDI_THREAD * t.d2 * mu_G * F,
             "head": mu_K * head_friction_diameter(t) / 2.0 * F}
    parts["total"] = parts["pitch"] + parts["thread"] + parts["head"]
    return parts


def thread_torque(t: ThreadParams, F, mu_G):
    """Torque in the thread [N m] by the lead-angle route, F (d_2/2) tan(phi + rho').

    This is the torque that twists the bolt (pitch and thread friction).

    Parameters
    ----------
    t : ThreadParams
        The thread and the bearing face in SI, lengths [m], flank angle [rad] (``load_bolt().thread``).
    F : float or array
        Assembly preload [N], >= 0.
    mu_G : float or array
        Friction coefficient in the thread [-], in [0, 1).
    """
    F = _nonneg(F, "F", "N")
    return F * 0.5 * t.d2 * np.tan(lead_angle(t) + friction_angle(t, mu_G))


def torque_lead_angle(t: ThreadParams, F, mu_G, mu_K):
    """Tightening torque [N m] by the lead-angle route: thread torque plus F mu_K D_Km/2.

    Parameters
    ----------
    t : ThreadParams
        The thread and the bearing face in SI, lengths [m], flank angle [rad] (``load_bolt().thread``).
    F : float or array
        Assembly preload [N], >= 0.
    mu_G : float or array
        Friction coefficient in the thread [-], in [0, 1).
    mu_K : float or array
        Friction coefficient under the head (or nut) [-], in [0, 1).
    """
    return thread_torque(t, F, mu_G) + _nonneg(F, "F", "N") * _mu(mu_K, "mu_K") * head_friction_diameter(t) / 2.0


def coefficient_bound(t: ThreadParams, mu_G):
    """How far VDI's torque factor may lie from the route it approximates [m].

    0.16 and 0.58 are printed to two decimals, so each may differ from the
    value it stands for by half a unit, 0.005: ``0.005 (P + d_2 mu_G)``.

    Parameters
    ----------
    t : ThreadParams
        The thread and the bearing face in SI, lengths [m], flank angle [rad] (``load_bolt().thread``).
    mu_G : float or array
        Friction coefficient in the thread [-], in [0, 1).
    """
    return _PRINTED_HALF_UNIT * (t.P + t.d2 * _mu(mu_G))


def preload_at_torque(t: ThreadParams, M, mu_G, mu_K):
    """Assembly preload F_M = M_A / (0.16 P + 0.58 d_2 mu_G + mu_K D_Km/2) [N].

    Parameters
    ----------
    t : ThreadParams
        The thread and the bearing face in SI, lengths [m], flank angle [rad] (``load_bolt().thread``).
    M : float or array
        Tightening torque [N m], >= 0.
    mu_G : float or array
        Friction coefficient in the thread [-], in [0, 1).
    mu_K : float or array
        Friction coefficient under the head (or nut) [-], in [0, 1).
    """
    return _nonneg(M, "M", "N m") / torque_factor(t, mu_G, mu_K)


# -- stress -----------------------------------------------------------------------
def polar_modulus(t: ThreadParams) -> float:
    """W_p = pi d_0^3 / 16 [m^3], the polar section modulus of the stress diameter.

    Parameters
    ----------
    t : ThreadParams
        The thread and the bearing face in SI, lengths [m], flank angle [rad] (``load_bolt().thread``).
    """
    return math.pi * stress_diameter(t) ** 3 / 16.0


def stress_components(t: ThreadParams, F, mu_G) -> tuple:
    """Tension F/A_s and elastic thread torsion M_G/W_p [Pa] for a preload ``F`` [N].

    Parameters
    ----------
    t : ThreadParams
        The thread and the bearing face in SI, lengths [m], flank angle [rad] (``load_bolt().thread``).
    F : float or array
        Assembly preload [N], >= 0.
    mu_G : float or array
        Friction coefficient in the thread [-], in [0, 1).

    Returns
    -------
    tuple of float or array
        ``(sigma, tau)`` [Pa]: the tension on A_s and the elastic thread torsion on W_p.
    """
    return _nonneg(F, "F", "N") / t.A_s, thread_torque(t, F, mu_G) / polar_modulus(t)


def assembly_stress(t: ThreadParams, F, mu_G, k_tau: float = 1.0):
    """Von Mises assembly stress sqrt(sigma^2 + 3 (k_tau tau)^2) [Pa].

    Parameters
    ----------
    t : ThreadParams
    F : float or array
        Preload [N].
    mu_G : float or array
        Thread friction [-].
    k_tau : float
        Share of the elastic torsion [-] (1: elastic; VDI_TORSION: VDI 2230's F_Mzul rule).
    """
    sigma, tau = stress_components(t, F, mu_G)
    return np.sqrt(sigma ** 2 + 3.0 * (k_tau * tau) ** 2)


def preload_at_yield(t: ThreadParams, grade: BoltGrade, mu_G, nu: float = 1.0):
    """Permissible assembly preload F_Mzul [N] by VDI 2230 (2003, 2015), eq. of F_Mzul::

        F_Mzul = A_s nu R_p0.2 / sqrt(1 + 3 [3/2 (d_2/d_0) (P/(pi d_2) + 1.155 mu_G)]^2)

    (1.155 = 1/cos 30 deg, taken from the flank angle).  ``nu = 1`` is the
    preload at which the bolt reaches R_p0.2 by that rule (F_M0.2).

    Parameters
    ----------
    t : ThreadParams
        The thread and the bearing face in SI, lengths [m], flank angle [rad] (``load_bolt().thread``).
    grade : BoltGrade
        The strength class; its ``R_p02`` is the 0.2 % proof stress [Pa].
    mu_G : float or array
        Friction coefficient in the thread [-], in [0, 1).
    nu : float, optional
        Utilisation of R_p0.2 the preload may reach [-], in (0, 1] (default 1: F_M0.2).
    """
    nu, mu_G = _nu(nu), _mu(mu_G)
    k = 1.5 * t.d2 / stress_diameter(t) * (t.P / (math.pi * t.d2) + mu_G / math.cos(0.5 * t.flank_angle))
    return t.A_s * nu * grade.R_p02 / np.sqrt(1.0 + 3.0 * k ** 2)


def preload_elastic_limit(t: ThreadParams, grade: BoltGrade, mu_G, nu: float = 1.0):
    """Preload [N] at which the elastic assembly stress (full torsion) is nu R_p0.2.

    The thread torque per newton, (d_2/2) tan(phi + rho'), does not depend on
    the preload, so sigma_red = nu R_p0.2 solves in closed form::

        F = A_s nu R_p0.2 / sqrt(1 + 3 (A_s (d_2/2) tan(phi + rho') / W_p)^2)

    This is the rule of VDI 2230's 1986 tables.

    Parameters
    ----------
    t : ThreadParams
        The thread and the bearing face in SI, lengths [m], flank angle [rad] (``load_bolt().thread``).
    grade : BoltGrade
        The strength class; its ``R_p02`` is the 0.2 % proof stress [Pa].
    mu_G : float or array
        Friction coefficient in the thread [-], in [0, 1).
    nu : float, optional
        Utilisation of R_p0.2 the preload may reach [-], in (0, 1] (default 1).
    """
    nu = _nu(nu)
    ratio = t.A_s * 0.5 * t.d2 * np.tan(lead_angle(t) + friction_angle(t, mu_G)) / polar_modulus(t)
    return t.A_s * nu * grade.R_p02 / np.sqrt(1.0 + 3.0 * ratio ** 2)


def tightening_torque(t: ThreadParams, grade: BoltGrade, mu_G, mu_K, nu: float = 0.9):
    """Tightening torque [N m] that reaches F_Mzul at ``nu``: F_Mzul(mu_G) (0.16 P + 0.58 d_2 mu_G + mu_K D_Km/2).

    Parameters
    ----------
    t : ThreadParams
        The thread and the bearing face in SI, lengths [m], flank angle [rad] (``load_bolt().thread``).
    grade : BoltGrade
        The strength class; its ``R_p02`` is the 0.2 % proof stress [Pa].
    mu_G : float or array
        Friction coefficient in the thread [-], in [0, 1).
    mu_K : float or array
        Friction coefficient under the head (or nut) [-], in [0, 1).
    nu : float, optional
        Utilisation of R_p0.2 the preload may reach [-], in (0, 1] (default 0.9, VDI 2230's usual 90 %).
    """
    return preload_at_yield(t, grade, mu_G, nu) * torque_factor(t, mu_G, mu_K)


def utilisation(t: ThreadParams, grade: BoltGrade, M, mu_G, mu_K, rule: str = "elastic"):
    """Utilisation of R_p0.2 [-] at the tightening torque ``M`` [N m].

    ``rule="elastic"``: sigma_red / R_p0.2 with the full elastic torsion;
    ``rule="vdi"``: F_M / F_M0.2, VDI 2230's rule (three quarters of the torsion),
    which is sigma_red(k_tau = 0.75) / R_p0.2.

    Parameters
    ----------
    t : ThreadParams
        The thread and the bearing face in SI, lengths [m], flank angle [rad] (``load_bolt().thread``).
    grade : BoltGrade
        The strength class; its ``R_p02`` is the 0.2 % proof stress [Pa].
    M : float or array
        Tightening torque [N m], >= 0.
    mu_G : float or array
        Friction coefficient in the thread [-], in [0, 1).
    mu_K : float or array
        Friction coefficient under the head (or nut) [-], in [0, 1).
    rule : {'elastic', 'vdi'}, optional
        The rule, as above (default ``'elastic'``).

    Raises
    ------
    ValueError
        ``rule`` is neither rule.
    """
    F = preload_at_torque(t, M, mu_G, mu_K)
    if rule == "elastic":
        return assembly_stress(t, F, mu_G) / grade.R_p02
    if rule == "vdi":
        return F / preload_at_yield(t, grade, mu_G, 1.0)
    raise ValueError(f"rule: {rule!r} is not a rule; use 'elastic' or 'vdi'")


def tightening(t: ThreadParams, grade: BoltGrade, M, mu_G, mu_K, nu: float = 0.9) -> dict:
    """Everything about one tightening to ``M`` [N m], SI.

    Returns ``F`` [N], ``sigma``, ``tau``, ``sigma_red`` [Pa],
    ``utilisation`` (elastic) and ``utilisation_vdi`` [-], the torque ``split``
    (:func:`torque_split`), ``F_Mzul`` [N] and ``M_Mzul`` [N m] (the torque
    that reaches it) at ``nu``.

    Parameters
    ----------
    t : ThreadParams
        The thread and the bearing face in SI, lengths [m], flank angle [rad] (``load_bolt().thread``).
    grade : BoltGrade
        The strength class; its ``R_p02`` is the 0.2 % proof stress [Pa].
    M : float or array
        Tightening torque [N m], >= 0.
    mu_G : float or array
        Friction coefficient in the thread [-], in [0, 1).
    mu_K : float or array
        Friction coefficient under the head (or nut) [-], in [0, 1).
    nu : float, optional
        Utilisation of R_p0.2 [-], in (0, 1], at which ``F_Mzul`` and ``M_Mzul`` are given (default 0.9).
    """
    F = preload_at_torque(t, M, mu_G, mu_K)
    sigma, tau = stress_components(t, F, mu_G)
    F_zul = preload_at_yield(t, grade, mu_G, nu)
    return {"F": F, "sigma": sigma, "tau": tau, "sigma_red": np.sqrt(sigma ** 2 + 3.0 * tau ** 2),
            "utilisation": np.sqrt(sigma ** 2 + 3.0 * tau ** 2) / grade.R_p02,
            "utilisation_vdi": F / preload_at_yield(t, grade, mu_G, 1.0),
            "split": torque_split(t, F, mu_G, mu_K), "F_Mzul": F_zul,
            "M_Mzul": F_zul * torque_factor(t, mu_G, mu_K)}


# -- stiffness and the torque-angle curve ---------------------------------------------
def bolt_resilience(t: ThreadParams, r: BoltResilience, E: float, clamp_length: float) -> float:
    """Axial resilience delta_S of the bolt [m/N] by VDI 2230's substitute lengths::

        E delta_S = l_SK/A_N + l_1/A_N + l_Gew/A_d3 + l_G/A_d3 + l_M/A_N

    with A_N = pi d^2/4, the head l_SK, the engaged thread l_G and the nut l_M
    as multiples of d, the free loaded thread l_Gew, and the shank
    l_1 = l_K - l_Gew.  The clamped parts are not included (taken as rigid).

    Parameters
    ----------
    t : ThreadParams
        The thread and the bearing face in SI, lengths [m], flank angle [rad] (``load_bolt().thread``).
    r : BoltResilience
        The bolt's substitute lengths: ``head_ratio``, ``engaged_ratio``, ``nut_ratio`` [-] (multiples
        of d) and ``free_thread_length`` [m].
    E : float
        Young's modulus of the bolt [Pa].
    clamp_length : float
        Clamp length l_K [m], at least ``r.free_thread_length``.

    Raises
    ------
    ValueError
        ``E`` is not positive, or ``clamp_length`` is shorter than the free thread length.
    """
    if not (math.isfinite(E) and E > 0):
        raise ValueError(f"E: Young's modulus must be positive, got {E!r}")
    if not (math.isfinite(clamp_length) and clamp_length >= r.free_thread_length):
        raise ValueError(f"clamp_length: {clamp_length!r} m must be at least the free thread length"
                         f" {r.free_thread_length:g} m")
    A_N = math.pi * t.d ** 2 / 4.0
    shank = clamp_length - r.free_thread_length
    return ((r.head_ratio * t.d + shank + r.nut_ratio * t.d) / A_N
            + (r.free_thread_length + r.engaged_ratio * t.d) / t.A_d3) / E


def bolt_stiffness(t: ThreadParams, r: BoltResilience, E: float, clamp_length: float) -> float:
    """Axial stiffness of the bolt 1/delta_S [N/m] (see :func:`bolt_resilience`).

    Parameters
    ----------
    t : ThreadParams
        The thread and the bearing face in SI, lengths [m], flank angle [rad] (``load_bolt().thread``).
    r : BoltResilience
        The bolt's substitute lengths: ``head_ratio``, ``engaged_ratio``, ``nut_ratio`` [-] (multiples
        of d) and ``free_thread_length`` [m].
    E : float
        Young's modulus of the bolt [Pa].
    clamp_length : float
        Clamp length l_K [m], at least ``r.free_thread_length``.
    """
    return 1.0 / bolt_resilience(t, r, E, clamp_length)


def torque_rate(t: ThreadParams, mu_G, mu_K, k_axial: float):
    """dM_A/dphi [N m/rad] of the elastic joint: (P/2 pi) k_axial (0.16 P + 0.58 d_2 mu_G + mu_K D_Km/2).

    A turn of dphi stretches the joint by (P/2 pi) dphi, which raises the
    preload by k_axial times that; the torque follows the preload through the
    torque factor.

    Parameters
    ----------
    t : ThreadParams
        The thread and the bearing face in SI, lengths [m], flank angle [rad] (``load_bolt().thread``).
    mu_G : float or array
        Friction coefficient in the thread [-], in [0, 1).
    mu_K : float or array
        Friction coefficient under the head (or nut) [-], in [0, 1).
    k_axial : float
        Axial stiffness of the joint [N/m] (e.g. :func:`bolt_stiffness`).
    """
    return t.P / (2.0 * math.pi) * k_axial * torque_factor(t, mu_G, mu_K)


def bolt_force(elongation, k_axial: float, F_yield: float, hardening: float):
    """Bilinear bolt law [N]: k x up to F_yield, then F_yield + hardening k (x - x_y).

    Parameters
    ----------
    elongation : float or array
        Stretch of the joint [m] (>= 0).
    k_axial : float or array
        Elastic stiffness [N/m].
    F_yield : float or array
        Preload at which the bolt yields [N] (e.g. :func:`preload_at_yield` with nu = 1).
    hardening : float or array
        Slope above yield over the elastic slope [-] (:func:`hardening_ratio`).

    All arguments broadcast (one bolt per element, e.g. for Monte-Carlo joints).
    """
    x = _nonneg(elongation, "elongation", "m")
    k_axial, F_yield, hardening = (np.asarray(v, dtype=float) for v in (k_axial, F_yield, hardening))
    if not (np.all(k_axial > 0) and np.all(F_yield > 0) and np.all((hardening >= 0) & (hardening <= 1))):
        raise ValueError(f"bolt_force: need k_axial > 0, F_yield > 0 and 0 <= hardening <= 1,"
                         f" got {k_axial!r:.40}, {F_yield!r:.40}, {hardening!r:.40}")
    x_y = F_yield / k_axial
    return np.where(x <= x_y, k_axial * x, F_yield + hardening * k_axial * (x - x_y))


def hardening_ratio(t: ThreadParams, r: BoltResilience, E: float, E_t: float, clamp_length: float) -> float:
    """Slope of the bolt above yield over its elastic slope [-], when only the thread yields.

    The thread (free loaded thread and engaged thread, on A_d3) carries the
    highest stress and yields first; the shank, the head and the nut stay
    elastic.  With the thread's resilience raised by E/E_t above yield::

        k_plastic / k = delta_S / (delta_S - delta_thread + delta_thread E / E_t)

    where delta_thread = (l_Gew + l_G) / (E A_d3).  This is the stated
    simplification of a bilinear law: no gradual yield, no necking.

    Parameters
    ----------
    t : ThreadParams
        The thread and the bearing face in SI, lengths [m], flank angle [rad] (``load_bolt().thread``).
    r : BoltResilience
        The bolt's substitute lengths: ``head_ratio``, ``engaged_ratio``, ``nut_ratio`` [-] (multiples
        of d) and ``free_thread_length`` [m].
    E : float
        Young's modulus of the bolt [Pa].
    E_t : float
        Hardening (tangent) modulus of the thread above yield [Pa], in [0, E].
    clamp_length : float
        Clamp length l_K [m], at least ``r.free_thread_length``.
    """
    if not (math.isfinite(E_t) and 0 <= E_t <= E):
        raise ValueError(f"E_t: the hardening modulus must lie in [0, E], got {E_t!r}")
    total = bolt_resilience(t, r, E, clamp_length)
    thread = (r.free_thread_length + r.engaged_ratio * t.d) / (t.A_d3 * E)
    if E_t == 0:
        return 0.0
    return total / (total - thread + thread * E / E_t)


def torque_angle(t: ThreadParams, grade: BoltGrade, angle, mu_G, mu_K, k_axial: float, hardening: float):
    """Tightening torque [N m] against the angle past snug [rad], elastic-plastic.

    The bolt stretches by (P/2 pi) angle; it yields at F_M0.2 (VDI's rule,
    :func:`preload_at_yield` with nu = 1) and above it the preload rises with
    ``hardening`` times the elastic slope (:func:`hardening_ratio`).  ``angle``,
    ``mu_G`` and ``mu_K`` broadcast against each other.

    Parameters
    ----------
    t : ThreadParams
        The thread and the bearing face in SI, lengths [m], flank angle [rad] (``load_bolt().thread``).
    grade : BoltGrade
        The strength class; its ``R_p02`` is the 0.2 % proof stress [Pa].
    angle : float or array
        Angle turned past snug [rad], >= 0.
    mu_G : float or array
        Friction coefficient in the thread [-], in [0, 1).
    mu_K : float or array
        Friction coefficient under the head (or nut) [-], in [0, 1).
    k_axial : float
        Axial stiffness of the joint [N/m] (e.g. :func:`bolt_stiffness`).
    hardening : float
        Slope above yield over the elastic slope [-], in [0, 1] (:func:`hardening_ratio`).
    """
    F = bolt_force(t.P / (2.0 * math.pi) * _nonneg(angle, "angle", "rad"), k_axial,
                   preload_at_yield(t, grade, mu_G, 1.0), hardening)
    return F * torque_factor(t, mu_G, mu_K)
