"""The brushless DC motor as its DC equivalent (report sections 1, 2 and 4).

Kirchhoff's voltage law and Newton's second law, eq. (1)-(2)::

    V = R i + L di/dt + kE omega
    J domega/dt = kM i - Cv omega

States are ordered as in the report's eq. (3): ``x = [omega, i]`` with
``omega`` [rad/s] and ``i`` [A]; the input is the terminal voltage ``V`` [V].
The reduced model (section 4) drops ``L`` and keeps the state ``omega`` only.
"""
from __future__ import annotations

import numpy as np

from ..loading.parameters import MotorParams

__all__ = [
    "motor_matrices", "motor_ss", "motor_tf", "motor_poles", "mechanical_time_constant",
    "model_time_constant", "steady_state_speed", "steady_state_current",
    "datasheet_no_load_current", "datasheet_no_load_speed", "datasheet_stall_torque",
    "datasheet_alpha_max", "model_stall_torque", "torque_speed_line", "step_speeds", "reduction_deviation",
]


def motor_matrices(m: MotorParams, inductance: bool = True):
    """State-space matrices ``(A, B, C, D)`` of eq. (6), or of the reduced model.

    Parameters
    ----------
    m : MotorParams
        Datasheet values in SI.
    inductance : bool
        True: states ``[omega, i]``, outputs ``[omega, i]`` (eq. 6 with
        ``C = I``).  False (section 4): state ``[omega]``, outputs
        ``[omega, i]`` with ``i = (V - kE omega)/R`` as an output.

    Returns
    -------
    A, B, C, D : ndarray
        In SI: rad/s, A and V.
    """
    if inductance:
        A = np.array([[-m.Cv / m.J, m.kM / m.J], [-m.kE / m.L, -m.R / m.L]])
        B = np.array([[0.0], [1.0 / m.L]])
        C = np.eye(2)
        D = np.zeros((2, 1))
    else:
        A = np.array([[-(m.Cv + m.kM * m.kE / m.R) / m.J]])
        B = np.array([[m.kM / (m.R * m.J)]])
        C = np.array([[1.0], [-m.kE / m.R]])
        D = np.array([[0.0], [1.0 / m.R]])
    return A, B, C, D


def motor_ss(m: MotorParams, inductance: bool = True):
    """python-control state space of the motor, input ``V``, outputs ``omega``, ``i``.

    Parameters
    ----------
    m : MotorParams
        Datasheet values of one winding in SI (:func:`~nutrunner_helpers.loading.parameters.load_motor`).
    inductance : bool, optional
        True (default): the full model with ``L``, states ``[omega, i]``; False: the reduced
        model of section 4, state ``[omega]``.

    Returns
    -------
    control.StateSpace
        Input ``V`` [V], outputs ``omega`` [rad/s] and ``i`` [A].
    """
    import control

    A, B, C, D = motor_matrices(m, inductance)
    states = ["omega", "i"] if inductance else ["omega"]
    return control.ss(A, B, C, D, inputs=["V"], outputs=["omega", "i"], states=states,
                      name="motor" if inductance else "motor_reduced")


def motor_tf(m: MotorParams, inductance: bool = True):
    """Transfer function Omega/V of eq. (11), or eq. (19) without ``L``, in (rad/s)/V.

    Parameters
    ----------
    m : MotorParams
        Datasheet values of one winding in SI (:func:`~nutrunner_helpers.loading.parameters.load_motor`).
    inductance : bool, optional
        True (default): the full model with ``L``, states ``[omega, i]``; False: the reduced
        model of section 4, state ``[omega]``.

    Returns
    -------
    control.TransferFunction
        Input ``V``, output ``omega``.
    """
    import control

    if inductance:
        den = [m.J * m.L, m.J * m.R + m.Cv * m.L, m.kM * m.kE + m.R * m.Cv]
    else:
        den = [m.J * m.R, m.kM * m.kE + m.R * m.Cv]
    return control.tf([m.kM], den, inputs="V", outputs="omega")


def motor_poles(m: MotorParams) -> np.ndarray:
    """Roots of the characteristic equation (13), sorted slow to fast [1/s].

    Parameters
    ----------
    m : MotorParams
        Datasheet values of one winding in SI (:func:`~nutrunner_helpers.loading.parameters.load_motor`).

    Returns
    -------
    ndarray
        The two poles; real ones sorted from the slowest (closest to zero) to the fastest,
        a complex pair as ``numpy.roots`` gives it.
    """
    poles = np.roots([m.J * m.L, m.J * m.R + m.Cv * m.L, m.kM * m.kE + m.R * m.Cv])
    return np.sort(poles.real)[::-1] if np.all(np.isreal(poles)) else poles


def mechanical_time_constant(m: MotorParams) -> float:
    """Faulhaber's definition tau_m = R J / kM^2 [s].

    Parameters
    ----------
    m : MotorParams
        Datasheet values of one winding in SI (:func:`~nutrunner_helpers.loading.parameters.load_motor`).
    """
    return m.R * m.J / m.kM ** 2


def model_time_constant(m: MotorParams) -> float:
    """Time constant of the reduced model, J R / (kM kE + R Cv) [s] (eq. 16).

    Parameters
    ----------
    m : MotorParams
        Datasheet values of one winding in SI (:func:`~nutrunner_helpers.loading.parameters.load_motor`).
    """
    return m.J * m.R / (m.kM * m.kE + m.R * m.Cv)


def steady_state_speed(m: MotorParams, voltage: float) -> float:
    """No-load speed of the viscous-friction model at ``voltage`` [rad/s].

    Parameters
    ----------
    m : MotorParams
        Datasheet values of one winding in SI (:func:`~nutrunner_helpers.loading.parameters.load_motor`).
    voltage : float
        Terminal voltage [V].
    """
    return m.kM * voltage / (m.kM * m.kE + m.R * m.Cv)


def steady_state_current(m: MotorParams, voltage: float) -> float:
    """No-load current of the viscous-friction model, Cv omega / kM [A].

    Parameters
    ----------
    m : MotorParams
        Datasheet values of one winding in SI (:func:`~nutrunner_helpers.loading.parameters.load_motor`).
    voltage : float
        Terminal voltage [V].
    """
    return m.Cv * steady_state_speed(m, voltage) / m.kM


def datasheet_no_load_current(m: MotorParams, omega0: float | None = None) -> float:
    """Faulhaber's I0 = (C0 + Cv n0)/kM [A], with static friction ``C0``.

    Parameters
    ----------
    m : MotorParams
        Datasheet values of one winding in SI (:func:`~nutrunner_helpers.loading.parameters.load_motor`).
    omega0 : float, optional
        No-load speed [rad/s] (default ``None``: the datasheet's ``m.n0``).
    """
    omega0 = m.n0 if omega0 is None else omega0
    return (m.C0 + m.Cv * omega0) / m.kM


def datasheet_no_load_speed(m: MotorParams) -> float:
    """Faulhaber's n0 = (U_N - I0 R)/kE [rad/s].

    Parameters
    ----------
    m : MotorParams
        Datasheet values of one winding in SI (:func:`~nutrunner_helpers.loading.parameters.load_motor`).
    """
    return (m.U_N - m.I0 * m.R) / m.kE


def datasheet_stall_torque(m: MotorParams) -> float:
    """Faulhaber's M_H = kM U_N / R - C0 [N m].

    Parameters
    ----------
    m : MotorParams
        Datasheet values of one winding in SI (:func:`~nutrunner_helpers.loading.parameters.load_motor`).
    """
    return m.kM * m.U_N / m.R - m.C0


def model_stall_torque(m: MotorParams, voltage: float | None = None) -> float:
    """Stall torque of the model, which has no static friction: kM V / R [N m].

    Parameters
    ----------
    m : MotorParams
        Datasheet values of one winding in SI (:func:`~nutrunner_helpers.loading.parameters.load_motor`).
    voltage : float, optional
        Terminal voltage [V] (default ``None``: the nominal voltage ``m.U_N``).
    """
    return m.kM * (m.U_N if voltage is None else voltage) / m.R


def datasheet_alpha_max(m: MotorParams) -> float:
    """Faulhaber's alpha_max = M_H / J [rad/s^2].

    Parameters
    ----------
    m : MotorParams
        Datasheet values of one winding in SI (:func:`~nutrunner_helpers.loading.parameters.load_motor`).
    """
    return m.M_H / m.J


def torque_speed_line(m: MotorParams, voltage: float, omega):
    """Shaft torque of the model at speed ``omega`` [rad/s] and ``voltage`` [V], in N m.

    Parameters
    ----------
    m : MotorParams
        Datasheet values of one winding in SI (:func:`~nutrunner_helpers.loading.parameters.load_motor`).
    voltage : float
        Terminal voltage [V].
    omega : float or array_like
        Shaft speed [rad/s].

    Returns
    -------
    float or ndarray
        Shaft torque [N m], shaped as ``omega``.
    """
    omega = np.asarray(omega, dtype=float)
    return m.kM * (voltage - m.kE * omega) / m.R - m.Cv * omega


def motor_block_diagram(m: MotorParams):
    """Eq. (1)-(2) as a python-control ``interconnect`` of named blocks.

    Summing junctions, gains and integrators, like the Simulink diagram of
    the report's Figure 1: ``V - R i - Ke omega -> 1/L -> integral -> i``,
    ``Km i - frT omega -> 1/J -> integral -> omega``.  Input ``V``; outputs
    ``omega`` and ``i``.

    Parameters
    ----------
    m : MotorParams
        Datasheet values of one winding in SI (:func:`~nutrunner_helpers.loading.parameters.load_motor`).

    Returns
    -------
    control.InterconnectedSystem
        Input ``V`` [V]; outputs ``omega`` [rad/s] and ``i`` [A].
    """
    import control

    def gain(k, u, y):
        return control.tf([k], [1], inputs=u, outputs=y, name=f"gain_{y}")

    def integrator(u, y):
        return control.tf([1], [1, 0], inputs=u, outputs=y, name=f"int_{y}")

    blocks = [
        control.summing_junction(inputs=["V", "-v_R", "-v_emf"], output="v_L", name="kvl"),
        gain(1.0 / m.L, "v_L", "di"), integrator("di", "i"),
        gain(m.R, "i", "v_R"), gain(m.kE, "omega", "v_emf"),
        gain(m.kM, "i", "T_m"),
        control.summing_junction(inputs=["T_m", "-T_f"], output="T_net", name="newton"),
        gain(1.0 / m.J, "T_net", "domega"), integrator("domega", "omega"),
        gain(m.Cv, "omega", "T_f"),
    ]
    return control.interconnect(blocks, inputs="V", outputs=["omega", "i"], name="motor_blocks")


def reduced_block_diagram(m: MotorParams):
    """The reduced motor (no L) as an ``interconnect``: ``i = (V - Ke omega)/R`` is algebraic.

    Parameters
    ----------
    m : MotorParams
        Datasheet values of one winding in SI (:func:`~nutrunner_helpers.loading.parameters.load_motor`).

    Returns
    -------
    control.InterconnectedSystem
        Input ``V`` [V]; outputs ``omega`` [rad/s] and ``i`` [A].
    """
    import control

    def gain(k, u, y):
        return control.tf([k], [1], inputs=u, outputs=y, name=f"gain_{y}")

    blocks = [
        control.summing_junction(inputs=["V", "-v_emf"], output="v_R", name="kvl"),
        gain(1.0 / m.R, "v_R", "i"), gain(m.kE, "omega", "v_emf"), gain(m.kM, "i", "T_m"),
        control.summing_junction(inputs=["T_m", "-T_f"], output="T_net", name="newton"),
        gain(1.0 / m.J, "T_net", "domega"),
        control.tf([1], [1, 0], inputs="domega", outputs="omega", name="int_omega"),
        gain(m.Cv, "omega", "T_f"),
    ]
    return control.interconnect(blocks, inputs="V", outputs=["omega", "i"], name="motor_reduced_blocks")


def step_speeds(m: MotorParams, voltage: float, t):
    """Closed-form step responses [rad/s] of the full and the reduced motor at times ``t`` [s].

    Full model, poles ``p1``, ``p2`` of eq. (13) and the steady speed ``w_inf``::

        omega(t) = w_inf (1 + (p2 exp(p1 t) - p1 exp(p2 t)) / (p1 - p2))

    reduced model ``w_inf (1 - exp(-t/tau))`` with ``tau`` of eq. (16).

    Parameters
    ----------
    m : MotorParams
    voltage : float
        Step height [V].
    t : array_like
        Times [s] after the step.

    Returns
    -------
    full, reduced : ndarray
    """
    p1, p2 = np.asarray(motor_poles(m), dtype=complex)[:2]
    w_inf = steady_state_speed(m, voltage)
    t = np.asarray(t, dtype=float)
    full = w_inf * (1 + (p2 * np.exp(p1 * t) - p1 * np.exp(p2 * t)) / (p1 - p2)).real
    red = w_inf * (1 - np.exp(-t / model_time_constant(m)))
    return full, red


def reduction_deviation(m: MotorParams, voltage: float, t_end: float):
    """Where and how large the largest ``|full - reduced|`` of a voltage step is (closed form).

    The maximum is located on a 20 001-point grid over ``[0, t_end]``, then refined by a
    bounded scalar search.

    Parameters
    ----------
    m : MotorParams
    voltage : float
        Step height [V].
    t_end : float
        End of the step [s].

    Returns
    -------
    tuple of float
        ``(t_k, dev_k, omega_full(t_k), omega_full(t_end), dev(t_end))`` in s and rad/s.
    """
    from scipy.optimize import minimize_scalar

    t = np.linspace(0.0, t_end, 20001)
    full, red = step_speeds(m, voltage, t)
    k = int(np.argmax(np.abs(full - red)))
    lo, hi = t[max(k - 1, 0)], t[min(k + 1, len(t) - 1)]

    def neg_dev(x):
        f, r = step_speeds(m, voltage, np.array([x]))
        return -abs(float(f[0] - r[0]))

    t_k = float(minimize_scalar(neg_dev, bounds=(lo, hi), method="bounded", options={"xatol": 1e-12}).x)
    f_k, _ = step_speeds(m, voltage, np.array([t_k]))
    return t_k, -neg_dev(t_k), float(f_k[0]), float(full[-1]), float(abs(full[-1] - red[-1]))
