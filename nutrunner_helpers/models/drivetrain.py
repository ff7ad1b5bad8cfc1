"""The two-inertia drivetrain of the nutrunner (report sections 5, 6, 8, 10).

Free body diagram (section 6.1): the motor side ``J1`` is driven by the
reduced motor (no inductance) and connected through the gear ratio ``n`` and
an elastic transmission (``k_t``, ``d_t``, seen from the output side) to the
output side ``J2``, which the joint loads with absolute damping ``d_j``, the
screw spring ``k_j`` (section 8) and Coulomb thread friction (section 10)::

    J1 phi1'' = kM/R (V - kE phi1') - Cv phi1' - T_t / n
    J2 phi2'' = T_t - d_j phi2' - k_j phi2 - T_f
    T_t = k_t (phi1/n - phi2) + d_t (phi1'/n - phi2')      transmission torque
    T_f = g_f phi2 sign(phi2'),   g_f = mu r_s k_s p/(2 pi)  thread friction

States ``x = [phi1, phi2, phi1', phi2']`` [rad, rad, rad/s, rad/s] (eq. 33),
input ``V`` [V].
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from ..loading.parameters import DrivetrainParams, MotorParams, Parameters

__all__ = ["STATE_NAMES", "DrivetrainModel", "gear_ratio", "stage_ratio", "drivetrain_model",
           "drivetrain_ss", "planetary_candidates", "reflected_torque_speed", "undercut_min_teeth",
           "max_ratio_at_speed"]

STATE_NAMES = ("phi1", "phi2", "omega1", "omega2")


@dataclass(frozen=True)
class DrivetrainModel:
    """Matrices of the drivetrain: ``x' = A x + B V + E T_f``.

    Attributes
    ----------
    A : (4, 4) ndarray
        Eq. (35), or eq. (45) when ``k_j > 0``.
    B : (4,) ndarray
        Eq. (36): ``kM/(R J1)`` in the ``phi1''`` row.
    E : (4,) ndarray
        How a thread-friction torque enters: ``-1/J2`` in the ``phi2''`` row.
    friction_gain : float
        ``g_f`` [N m/rad]; the friction torque is ``g_f phi2 sign(phi2')``.
    n, k_j : float
        Gear ratio [-] and screw stiffness [N m/rad].
    row_transmission : (4,) ndarray
        ``T_t = row_transmission @ x`` [N m].
    row_current, d_current : (4,) ndarray, float
        ``i = row_current @ x + d_current V`` [A].
    """

    A: np.ndarray
    B: np.ndarray
    E: np.ndarray
    friction_gain: float
    n: float
    k_j: float
    kE: float
    kM: float
    R: float
    row_transmission: np.ndarray
    row_current: np.ndarray
    d_current: float


def gear_ratio(params: Parameters, torque: float | None = None) -> float:
    """Smallest total gear ratio, eq. (20): required output torque / stall torque.

    Parameters
    ----------
    params : Parameters
        The workbook's parameters; uses ``tool.max_torque`` [N m] and ``motor.M_H`` [N m].
    torque : float, optional
        Required output torque [N m] (default ``None``: ``params.tool.max_torque``).

    Returns
    -------
    float
        The ratio [-].
    """
    torque = params.tool.max_torque if torque is None else torque
    return torque / params.motor.M_H


def stage_ratio(n: float, stages: int = 2) -> float:
    """Equal ratio per stage, eq. (21): ``n ** (1/stages)``.

    Parameters
    ----------
    n : float
        Total gear ratio [-].
    stages : int, optional
        Number of equal stages (default 2).

    Returns
    -------
    float
        The ratio of one stage [-].
    """
    return n ** (1.0 / stages)


def drivetrain_model(motor: MotorParams, dt: DrivetrainParams, n: float, k_j: float = 0.0,
                     friction_gain: float = 0.0) -> DrivetrainModel:
    """Build the drivetrain matrices of eq. (35)-(36), (45).

    Parameters
    ----------
    motor, dt : parameter objects
    n : float
        Total gear ratio [-].
    k_j : float
        Screw stiffness [N m/rad]; 0 for the rundown phase.
    friction_gain : float
        Coulomb thread friction per radian ``mu r_s k_s p/(2 pi)`` [N m/rad].
    """
    kt, dtr, dj, J1, J2 = dt.k_t, dt.d_t, dt.d_j, dt.J1, dt.J2
    c1 = dtr / n ** 2 + motor.Cv + motor.kM * motor.kE / motor.R
    A = np.array([
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
        [-kt / (J1 * n ** 2), kt / (n * J1), -c1 / J1, dtr / (J1 * n)],
        [kt / (J2 * n), -(kt + k_j) / J2, dtr / (n * J2), -(dj + dtr) / J2],
    ])
    B = np.array([0.0, 0.0, motor.kM / (motor.R * J1), 0.0])
    E = np.array([0.0, 0.0, 0.0, -1.0 / J2])
    return DrivetrainModel(
        A=A, B=B, E=E, friction_gain=float(friction_gain), n=float(n), k_j=float(k_j),
        kE=motor.kE, kM=motor.kM, R=motor.R,
        row_transmission=np.array([kt / n, -kt, dtr / n, -dtr]),
        row_current=np.array([0.0, 0.0, -motor.kE / motor.R, 0.0]),
        d_current=1.0 / motor.R,
    )


def drivetrain_ss(model: DrivetrainModel):
    """python-control state space with ``C = I``, ``D = 0`` (eq. 37-38).

    Parameters
    ----------
    model : DrivetrainModel
        The matrices (:func:`drivetrain_model`); its ``E`` (the friction input) is left out.

    Returns
    -------
    control.StateSpace
        Input ``V`` [V]; states and outputs :data:`STATE_NAMES` [rad, rad, rad/s, rad/s].
    """
    import control

    return control.ss(model.A, model.B.reshape(4, 1), np.eye(4), np.zeros((4, 1)),
                      inputs=["V"], outputs=list(STATE_NAMES), states=list(STATE_NAMES),
                      name="drivetrain")


def planetary_candidates(n_min: float, stages: int = 2, planets: int = 3,
                         sun_teeth=range(12, 41), ring_teeth=range(30, 101),
                         max_ratio_factor: float = 1.25, limit: int = 12,
                         stage_range=(3.0, 7.0)):
    """Feasible planetary gear sets whose total ratio is at least ``n_min``.

    A simple planetary stage with fixed ring has ratio ``1 + Z_ring/Z_sun``.
    The planet teeth are ``Z_p = (Z_ring - Z_sun)/2`` (integer, >= 10 here),
    and ``planets`` equally spaced planets assemble when ``(Z_ring + Z_sun)``
    is divisible by ``planets``.

    Stage ratios are kept within ``stage_range`` (the practical range of a
    simple planetary stage).

    Parameters
    ----------
    n_min : float
        Smallest total ratio wanted [-].
    stages : int, optional
        Number of stages, 1 to 4 (default 2).
    planets : int, optional
        Number of equally spaced planets per stage (default 3).
    sun_teeth : iterable of int, optional
        Sun tooth counts tried (default 12 to 40).
    ring_teeth : iterable of int, optional
        Ring tooth counts tried (default 30 to 100).
    max_ratio_factor : float, optional
        Largest total ratio as a multiple of ``n_min`` [-] (default 1.25).
    limit : int, optional
        Most candidates returned (default 12).
    stage_range : tuple of float, optional
        ``(low, high)`` ratio of one stage [-] (default ``(3.0, 7.0)``).

    Returns
    -------
    list of dict
        Ranked by margin above ``n_min`` in 0.5 % steps, then by how equal
        the stages are (``stages`` of them, 1 to 4; two by default); each has
        ``ratio``, ``stages`` (a list of ``(Z_sun, Z_planet, Z_ring, ratio)``),
        and ``excess`` = ratio / n_min - 1.
    """
    stage_sets = []
    for zs in sun_teeth:
        for zr in ring_teeth:
            if (zr - zs) % 2 or (zr + zs) % planets:
                continue
            zp = (zr - zs) // 2
            if zp < 10 or not stage_range[0] <= (zr + zs) / zs <= stage_range[1]:
                continue
            stage_sets.append((zs, zp, zr, Fraction(zr + zs, zs)))
    # One stage design per distinct ratio (the smallest gear set).
    best = {}
    for st in stage_sets:
        if st[3] not in best or st[2] < best[st[3]][2]:
            best[st[3]] = st
    singles = sorted(best.values(), key=lambda st: st[3])
    out = []
    if not 1 <= stages <= 4:
        raise ValueError(f"planetary_candidates: stages must be 1 to 4, got {stages!r}")
    seen = set()
    for combo in _stage_combinations(singles, stages, n_min, n_min * max_ratio_factor):
        total = math.prod(st[3] for st in combo)
        if total < n_min or total > n_min * max_ratio_factor or total in seen:
            continue
        seen.add(total)
        ratios = [float(st[3]) for st in combo]
        out.append({"ratio": float(total), "excess": float(total) / n_min - 1.0,
                    "stages": [(st[0], st[1], st[2], float(st[3])) for st in combo],
                    "imbalance": abs(math.log(ratios[0] / ratios[-1]))})
    out.sort(key=lambda c: (math.floor(c["excess"] * 200), c["imbalance"], c["ratio"]))
    return out[:limit]


def _stage_combinations(singles, stages: int, lo: float, hi: float, start: int = 0, prod: float = 1.0):
    """Ascending tuples of ``stages`` stage sets whose ratio product may lie in [lo, hi] (pruned, floats)."""
    if stages == 0:
        yield ()
        return
    top = float(singles[-1][3]) if singles else 0.0
    for i in range(start, len(singles)):
        r = float(singles[i][3])
        if prod * r ** stages > hi * (1 + 1e-12):
            break                                     # the later stages are at least r
        if prod * r * top ** (stages - 1) < lo * (1 - 1e-12):
            continue                                  # even the largest later stages fall short
        for rest in _stage_combinations(singles, stages - 1, lo, hi, i, prod * r):
            yield (singles[i],) + rest


def reflected_torque_speed(motor: MotorParams, n: float, voltage: float, omega_out):
    """Motor torque-speed line seen at the output of an ideal gear of ratio ``n``.

    Returns the output torque [N m] at output speeds ``omega_out`` [rad/s]:
    ``n * T_motor(n * omega_out)``, with the model's viscous friction.

    Parameters
    ----------
    motor : MotorParams
        Datasheet values of the motor in SI.
    n : float
        Gear ratio [-].
    voltage : float
        Terminal voltage [V].
    omega_out : float or array_like
        Output speed [rad/s].

    Returns
    -------
    float or ndarray
        Output torque [N m], shaped as ``omega_out``.
    """
    from .motor import torque_speed_line

    return n * torque_speed_line(motor, voltage, n * np.asarray(omega_out, dtype=float))


def undercut_min_teeth(dt: DrivetrainParams) -> int:
    """Fewest teeth [-] without undercut for the gears' pressure angle, no profile shift.

    ``2 / sin^2(alpha_n)``, rounded to a whole tooth (17.1 -> 17 at 20°).

    Parameters
    ----------
    dt : DrivetrainParams
        Uses ``pressure_angle`` [rad].
    """
    return int(round(2.0 / math.sin(dt.pressure_angle) ** 2))


def max_ratio_at_speed(motor: MotorParams, dt: DrivetrainParams, omega_out: float, voltage: float) -> float:
    """Largest total ratio [-] at which ``voltage`` still drives the output at ``omega_out`` in steady state.

    Steady state of the reduced motor against the joint damping ``d_j`` at output
    speed ``w2``::

        k_M U/R = n w2 (k_M k_E/R + C_v) + d_j w2 / n

    a quadratic in ``n``; the larger root is the limit (a larger ``n`` asks for more
    motor speed than ``U`` gives).  0 when no ratio reaches the speed.

    Parameters
    ----------
    motor : MotorParams
    dt : DrivetrainParams
        Uses ``d_j`` [N m s/rad].
    omega_out : float
        Output speed [rad/s].
    voltage : float
        Supply voltage [V].
    """
    m, w2 = motor, omega_out
    a = w2 * (m.kM * m.kE / m.R + m.Cv)
    b = m.kM * voltage / m.R
    c = dt.d_j * w2
    disc = b * b - 4 * a * c
    return (b + math.sqrt(disc)) / (2 * a) if disc >= 0 else 0.0
