"""Every feedback loop of the workbook as python-control objects (notebook 18; notebook 19 builds on it).

Each loop is built from the package's own models and parameters, never retyped:

===================  ===========================================================  ==========
name                 loop                                                         notebook
===================  ===========================================================  ==========
``speed_pi``         speed PI on the motor with inductance (:mod:`.motor`)        03
``rundown``          rundown speed PI on the two-inertia drivetrain, no screw     07
``clamping``         clamping PI (with the prefilter) on the drivetrain and screw 09
``current``          the cascade's current loop, modulus optimum (design form)    13
``cascade_speed``    the cascade's speed loop, symmetrical optimum (design form)  13
``cascade_full``     the cascade's speed loop as the engine runs it               13, 14
===================  ===========================================================  ==========

A :class:`Loop` holds the plant ``P`` (a :class:`control.StateSpace` with named
states, inputs and outputs, SI), the controller ``C`` (a
:class:`control.TransferFunction`) and the open loop ``L = C P``, broken at the
measurement: the loop is closed by unit negative feedback, ``y = T r`` with
``T = L/(1 + L)`` and ``S = 1/(1 + L)``.  ``prefilter`` is the reference gain
``K_pf`` of the report's controller (``y/r = K_pf T``).

The PI of notebooks 03-09 (:mod:`.pi`) is ``C(s) = K_p + K_i/s = (K_p s + K_i)/s``
[V/(rad/s)]; the cascade's PIs (:mod:`.cascade`) are ``k_p (1 + s T_i)/(s T_i)``.
Saturation and anti-windup are not part of a linear loop: the loops here are the
engine's *unsaturated* mode, and :func:`engine_poles` returns the eigenvalues of
that mode's matrix in the exact engine (:mod:`..solver.hybrid`), which the loop's
closed-loop poles must equal.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..loading.parameters import Parameters
from . import cascade as _cascade, screw as _screw
from .drivetrain import STATE_NAMES as DRIVETRAIN_STATES, drivetrain_model, gear_ratio
from .motor import motor_ss
from .pi import PIController, Reference

__all__ = ["Loop", "LOOP_NAMES", "pi_tf", "motor_plant", "drivetrain_plant", "speed_pi_loop", "rundown_loop",
           "clamping_loop", "current_loop", "cascade_speed_loop", "cascade_full_loop", "cascade_plant",
           "all_loops", "engine_poles", "mechanics_ss", "clean_tf", "CASCADE_STATES"]

#: The loops of :func:`all_loops`, in the order of the notebooks.
LOOP_NAMES = ("speed_pi", "rundown", "clamping", "current", "cascade_speed", "cascade_full")

#: The states of the full cascade's plant (:func:`cascade_plant`), in order, with their units.
CASCADE_STATES = ("phi1", "phi2", "omega1", "omega2", "i", "u_a", "x_i")


@dataclass(frozen=True)
class Loop:
    """One feedback loop, broken at its measurement.

    Attributes
    ----------
    name, title, notebook : str
        Short name (:data:`LOOP_NAMES`), a title for figures and the notebook that tunes it.
    plant : control.StateSpace
        From the controller's output (``u``: V, or A for the cascade's speed loop) to the
        measurement (``y``: the motor speed [rad/s], or the current [A]); its state
        names and order are its ``state_labels``.
    controller : control.TransferFunction
        From the error ``r - y`` to ``u``.
    prefilter : float
        Reference gain ``K_pf`` [-] (1 without one).
    measured, actuated : str
        The measured and the actuating quantity with their SI units, e.g. ``"motor speed [rad/s]"``.
    engine : object
        The system the exact engine simulates for this loop (a
        :class:`~.simulation.ClosedLoop`, or the :class:`~.tightening.TighteningModel`
        of the full cascade); None for a design form the engine does not run.
    """

    name: str
    title: str
    notebook: str
    plant: object
    controller: object
    prefilter: float = 1.0
    measured: str = "motor speed [rad/s]"
    actuated: str = "voltage [V]"
    engine: object = None

    @property
    def open_loop(self):
        """``L = C P`` as a :class:`control.StateSpace` (the controller's state last)."""
        import control

        return control.series(control.ss(self.plant), control.ss(self.controller))

    @property
    def open_loop_tf(self):
        """``L`` as a :class:`control.TransferFunction` (numerator and denominator in powers of s).

        The plant's transfer function is :func:`clean_tf` of python-control's conversion.
        """
        import control

        return control.minreal(control.tf(self.controller) * clean_tf(self.plant), verbose=False)

    @property
    def plant_tf(self):
        """The plant as a :class:`control.TransferFunction` (:func:`clean_tf`)."""
        return clean_tf(self.plant)

    @property
    def closed(self):
        """``T = L/(1 + L)``, reference to measurement without the prefilter (StateSpace)."""
        import control

        return control.feedback(self.open_loop, 1)

    @property
    def sensitivity(self):
        """``S = 1/(1 + L)`` (StateSpace)."""
        import control

        return control.feedback(control.ss([], [], [], 1.0), self.open_loop)

    def closed_loop_poles(self) -> np.ndarray:
        """Poles of ``T`` [1/s], the eigenvalues of its state matrix, sorted by real part."""
        return _sorted(np.linalg.eigvals(self.closed.A))


def _named(sys, states, inputs, outputs, name):
    """``sys`` with its signals and states named (python-control's indexing drops the state names)."""
    import control

    return control.ss(sys.A, sys.B, sys.C, sys.D, inputs=inputs, outputs=outputs, states=states, name=name)


def clean_tf(sys, rel: float = 1e-10):
    """The transfer function of a SISO state space, without the conversion's round-off terms.

    python-control's conversion leaves coefficients of round-off size (a ``1e-13 s`` term
    above a constant numerator; ``0.46`` and ``-0.03`` as the constant terms of a plant
    whose free angle makes both zero).  A term is dropped when it stays below ``rel`` of
    its polynomial's largest term at both ends of the band of the system's eigenvalues,
    and a factor ``s`` common to both polynomials (the angle, which the speed does not
    see) is cancelled.

    Parameters
    ----------
    sys : control.StateSpace
        One input, one output.
    rel : float
        Relative size [-] below which a term is round-off.

    Returns
    -------
    control.TransferFunction
    """
    import control

    G = control.tf(sys)
    num, den = (np.asarray(c, float) for c in (G.num[0][0], G.den[0][0]))
    mags = np.abs(np.linalg.eigvals(sys.A)) if sys.nstates else np.ones(1)
    mags = mags[mags > 1e-9 * max(1.0, float(np.max(mags)))] if np.any(mags) else np.ones(1)
    band = (float(np.min(mags)), float(np.max(mags))) if mags.size else (1.0, 1.0)

    def clean(c):
        c = c.copy()
        powers = np.arange(len(c) - 1, -1, -1)
        small = np.ones(len(c), bool)
        for w in band:
            terms = np.abs(c) * w ** powers
            small &= terms < rel * terms.max()
        c[small] = 0.0
        return c

    num, den = clean(num), clean(den)
    while len(num) > 1 and len(den) > 1 and num[-1] == 0.0 and den[-1] == 0.0:
        num, den = num[:-1], den[:-1]
    num = np.trim_zeros(num, "f") if np.any(num) else np.zeros(1)
    return control.tf(num, den, inputs=sys.input_labels, outputs=sys.output_labels)


def _sorted(ev) -> np.ndarray:
    ev = np.asarray(ev, dtype=complex)
    return ev[np.lexsort((ev.imag, ev.real))]


def pi_tf(kp: float, ki: float):
    """The PI of notebooks 03-09, ``C(s) = (K_p s + K_i)/s`` (:mod:`.pi` without its limits).

    Parameters
    ----------
    kp : float
        Proportional gain [V s/rad].
    ki : float
        Integral gain [V/rad].

    Returns
    -------
    control.TransferFunction
        Input the speed error [rad/s], output the voltage [V].
    """
    import control

    return control.tf([float(kp), float(ki)], [1.0, 0.0], inputs="e", outputs="u", name="PI")


def motor_plant(params: Parameters):
    """The motor with inductance, voltage to speed: :func:`.motor.motor_ss` with its ``omega`` output.

    Parameters
    ----------
    params : Parameters

    Returns
    -------
    control.StateSpace
        States ``[omega, i]`` [rad/s, A], input ``V`` [V], output ``omega`` [rad/s].
    """
    return _named(motor_ss(params.motor, True)[0, 0], ["omega", "i"], "V", "omega", "motor")


def drivetrain_plant(params: Parameters, k_j: float = 0.0, mu: float = 0.0, n: float | None = None):
    """The two-inertia drivetrain (:func:`.drivetrain.drivetrain_model`), voltage to motor speed.

    Parameters
    ----------
    params : Parameters
    k_j : float
        Screw stiffness [N m/rad]; 0 for the rundown.
    mu : float
        Thread friction coefficient [-]; the friction ``g_f phi2 sign(phi2')`` of a nut
        turning forward is the linear stiffness ``g_f`` (the engine's forward mode).
    n : float, optional
        Gear ratio [-] (default: eq. 20).

    Returns
    -------
    control.StateSpace
        States ``[phi1, phi2, omega1, omega2]`` [rad, rad, rad/s, rad/s], input ``V``
        [V], output ``omega1`` [rad/s] (the sensor is on the motor).
    """
    import control

    n = gear_ratio(params) if n is None else n
    fg = _screw.friction_gain(params.screw, mu) if mu else 0.0
    md = drivetrain_model(params.motor, params.drivetrain, n, k_j=k_j, friction_gain=fg)
    A = md.A + (np.outer(md.E, np.eye(4)[1]) * fg if fg else 0.0)
    return control.ss(A, md.B.reshape(4, 1), np.eye(4)[[2]], 0.0, inputs="V", outputs="omega1",
                      states=list(DRIVETRAIN_STATES), name="drivetrain")


def _pi_loop(params, name, title, notebook, plant, ctrl: PIController, engine) -> Loop:
    return Loop(name, title, notebook, plant, pi_tf(ctrl.kp, ctrl.ki), float(ctrl.prefilter), engine=engine)


def speed_pi_loop(params: Parameters, kp: float | None = None, ki: float | None = None) -> Loop:
    """Notebook 03: the speed PI on the motor (gains default to ``tasks.yaml``'s).

    Parameters
    ----------
    params : Parameters
    kp : float, optional
        P [V s/rad].
    ki : float, optional
        I [V/rad].
    """
    from .simulation import motor_speed_loop

    task = params.tasks["speed_pi"]
    ctrl = PIController(kp=task["kp"] if kp is None else kp, ki=task["ki"] if ki is None else ki)
    engine = motor_speed_loop(params, ctrl, task["reference"])
    return _pi_loop(params, "speed_pi", "speed PI on the motor", "03", motor_plant(params), ctrl, engine)


def rundown_loop(params: Parameters, kp: float | None = None, ki: float | None = None) -> Loop:
    """Notebook 07: the rundown speed PI on the two-inertia drivetrain, no screw.

    Parameters
    ----------
    params : Parameters
    kp : float, optional
        P [V s/rad] (default ``tasks.yaml``).
    ki : float, optional
        I [V/rad].
    """
    from .simulation import drivetrain_loop

    task = params.tasks["rundown_pi"]
    ctrl = PIController(kp=task["kp"] if kp is None else kp, ki=task["ki"] if ki is None else ki)
    engine = drivetrain_loop(params, ctrl, Reference(tuple(task["profile_time"]), tuple(task["profile_speed"])),
                             k_j=0.0)
    return _pi_loop(params, "rundown", "rundown speed PI on the drivetrain", "07", drivetrain_plant(params),
                    ctrl, engine)


def clamping_loop(params: Parameters, controller: PIController | None = None, mu: float = 0.0) -> Loop:
    """Notebook 09: a clamping controller on the drivetrain with the screw.

    Parameters
    ----------
    params : Parameters
    controller : PIController, optional
        Default: the report's PI with the prefilter (``tasks.yaml``'s ``kp_prefilter``,
        ``ki_prefilter``, ``prefilter_gain``); any of
        :func:`..studies.tasks.clamping_controller`'s cases may be passed (limits are ignored).
    mu : float
        Thread friction coefficient [-] (0: the report's section 9).
    """
    from .simulation import drivetrain_loop

    task = params.tasks["clamping_control"]
    if controller is None:
        controller = PIController(kp=task["kp_prefilter"], ki=task["ki_prefilter"], prefilter=task["prefilter_gain"])
    k_j = _screw.joint_stiffness(params.screw)
    engine = drivetrain_loop(params, controller, task["reference"], k_j=None, mu=mu)
    return _pi_loop(params, "clamping", "clamping PI on the drivetrain and screw", "09",
                    drivetrain_plant(params, k_j=k_j, mu=mu), controller, engine)


def current_loop(params: Parameters, tun=None) -> Loop:
    """Notebook 13's current loop in its design form (modulus optimum).

    Plant ``1/((1 + s T_sigma) R (1 + s T_a))`` (the back-EMF fed forward exactly),
    PI ``k_p (1 + s T_i)/(s T_i)`` of :func:`.cascade.tuning`.

    Parameters
    ----------
    params : Parameters
    tun : CascadeTuning, optional
        Default :func:`.cascade.tuning` with ``data/drive.yaml``.

    Returns
    -------
    Loop
        Plant states ``[u_a, i]`` [V, A], input the voltage command ``u`` [V],
        output the current ``i`` [A]; no engine (the engine runs :func:`cascade_full_loop`).
    """
    import control

    tun = _cascade.tuning(params) if tun is None else tun
    m = params.motor
    lag = control.ss(-1.0 / tun.t_sigma, 1.0 / tun.t_sigma, 1.0, 0.0, inputs="u", outputs="u_a", states="u_a")
    arm = control.ss(-m.R / m.L, 1.0 / m.L, 1.0, 0.0, inputs="u_a", outputs="i", states="i")
    plant = control.series(lag, arm)
    plant = control.ss(plant.A, plant.B, plant.C, plant.D, inputs="u", outputs="i", states=["u_a", "i"],
                       name="current_plant")
    return Loop("current", "cascade: current loop (modulus optimum)", "13", plant, _cascade_pi(tun.kp_i, tun.ti_i),
                measured="current [A]", actuated="voltage [V]")


def _cascade_pi(kp: float, ti: float):
    import control

    return control.tf([kp * ti, kp], [ti, 0.0], inputs="e", outputs="u", name="PI")


def cascade_speed_loop(params: Parameters, tun=None) -> Loop:
    """Notebook 13's speed loop in its design form (symmetrical optimum).

    The closed current loop replaced by ``1/(1 + s T_sub)`` on the rigid inertia ``J_eq``:
    the open loop of :func:`.cascade.speed_loop_tfs`, split into its PI and plant.

    Parameters
    ----------
    params : Parameters
    tun : CascadeTuning, optional
        Default :func:`.cascade.tuning`.

    Returns
    -------
    Loop
        Plant states ``[i, omega1]`` [A, rad/s], input the current reference [A], output
        the motor speed [rad/s].
    """
    import control

    tun = _cascade.tuning(params) if tun is None else tun
    m = params.motor
    sub = control.ss(-1.0 / tun.t_sub, 1.0 / tun.t_sub, 1.0, 0.0, states="i")
    rigid = control.ss(0.0, m.kM / tun.j_eq, 1.0, 0.0, states="omega1")
    plant = control.series(sub, rigid)
    plant = control.ss(plant.A, plant.B, plant.C, plant.D, inputs="i_ref", outputs="omega1",
                       states=["i", "omega1"], name="speed_plant_so")
    return Loop("cascade_speed", "cascade: speed loop (symmetrical optimum)", "13", plant,
                _cascade_pi(tun.kp_w, tun.ti_w), actuated="current reference [A]")


def mechanics_ss(params: Parameters, n: float, damping: float, k_j: float = 0.0):
    """The two-inertia drivetrain driven by the motor torque (no back-EMF damping: the armature is a state).

    :func:`.drivetrain.drivetrain_model` with the reduced motor's ``k_M k_E/R`` taken out of
    ``phi1''`` and the torque ``T_m`` [N m] as input (``1/J1`` in that row); ``d_j`` is ``damping``.

    Parameters
    ----------
    params : Parameters
    n : float
        Gear ratio [-].
    damping : float
        The joint's viscous damping [N m s/rad] at the output.
    k_j : float
        The joint's stiffness [N m/rad].

    Returns
    -------
    control.StateSpace
        States ``[phi1, phi2, omega1, omega2]`` [rad, rad, rad/s, rad/s], input ``T_m``
        [N m], output ``omega1`` [rad/s].
    """
    import control

    m, d = params.motor, params.drivetrain
    md = drivetrain_model(m, replace(d, d_j=float(damping)), n, k_j=k_j)
    A = md.A.copy()
    A[2, 2] += m.kM * m.kE / (m.R * d.J1)
    B = np.zeros((4, 1))
    B[2, 0] = 1.0 / d.J1
    return control.ss(A, B, np.eye(4)[[2]], 0.0, inputs="T_m", outputs="omega1",
                      states=list(DRIVETRAIN_STATES), name="mechanics")


def cascade_plant(params: Parameters, tun=None, damping: float | None = None):
    """What the cascade's speed PI drives: the current loop closed around the armature and the gears.

    Blocks (notebook 13, and the tightening model of notebook 14 in its rundown, body held):
    the current PI ``k_p,i (1 + 1/(s T_i,i))`` on ``i_ref - i`` plus the back-EMF
    feed-forward ``k_E omega1``, the small delays' lag ``1/(1 + s T_sigma)``, the armature
    ``L i' = u_a - R i - k_E omega1``, the motor torque ``k_M i`` on :func:`mechanics_ss`.
    Joined by :func:`control.interconnect`, not by the engine's rows.

    Parameters
    ----------
    params : Parameters
    tun : CascadeTuning, optional
    damping : float, optional
        Joint damping [N m s/rad] (default: the ``hard`` joint of ``data/joints.yaml``, as notebook 14 runs).

    Returns
    -------
    control.StateSpace
        States :data:`CASCADE_STATES` ``[phi1, phi2, omega1, omega2, i, u_a, x_i]``
        [rad, rad, rad/s, rad/s, A, V, V], input ``i_ref`` [A], outputs ``omega1`` [rad/s] and ``i`` [A].
    """
    import control

    tun = _cascade.tuning(params) if tun is None else tun
    m = params.motor
    if damping is None:
        from .program import load_joint

        damping = load_joint(params, "hard").damping
    mech = mechanics_ss(params, tun.n, damping)
    arm = control.ss(-m.R / m.L, [[1.0 / m.L, -1.0 / m.L]], 1.0, 0.0, inputs=["u_a", "emf"], outputs="i",
                     states="i", name="armature")
    lag = control.ss(-1.0 / tun.t_sigma, 1.0 / tun.t_sigma, 1.0, 0.0, inputs="u_c", outputs="u_a", states="u_a",
                     name="lag")
    pi_i = control.ss(0.0, tun.kp_i / tun.ti_i, 1.0, tun.kp_i, inputs="e_i", outputs="v_pi", states="x_i",
                      name="current_pi")
    blocks = [mech, arm, lag, pi_i,
              control.tf(m.kM, 1, inputs="i", outputs="T_m", name="torque"),
              control.tf(m.kE, 1, inputs="omega1", outputs="emf", name="back_emf"),
              control.summing_junction(["v_pi", "emf"], "u_c", name="feed_forward"),
              control.summing_junction(["i_ref", "-i"], "e_i", name="current_error")]
    sys = control.interconnect(blocks, inputs="i_ref", outputs=["omega1", "i"], name="cascade_plant")
    order = [sys.state_labels.index(f"{b}_{s}" if f"{b}_{s}" in sys.state_labels else s)
             for b, s in zip(["mechanics"] * 4 + ["armature", "lag", "current_pi"], CASCADE_STATES)]
    T = np.eye(sys.nstates)[order]                     # the documented state order
    return control.ss(T @ sys.A @ T.T, T @ sys.B, sys.C @ T.T, sys.D, inputs="i_ref", outputs=["omega1", "i"],
                      states=list(CASCADE_STATES), name="cascade_plant")


def cascade_full_loop(params: Parameters, tun=None, damping: float | None = None) -> Loop:
    """The cascade's speed loop as the exact engine runs it (:func:`cascade_plant` under the speed PI).

    Its engine is notebook 14's :class:`~.tightening.TighteningModel` (default program, the
    ``hard`` joint, the body held rigidly); :func:`engine_poles` takes its rundown mode.

    Parameters
    ----------
    params : Parameters
    tun : CascadeTuning, optional
        Default :func:`.cascade.tuning`.
    damping : float, optional
        Joint damping [N m s/rad] (default: the ``hard`` joint's).
    """
    from .program import load_joint, load_program
    from .tightening import TighteningModel, tool_body

    tun = _cascade.tuning(params) if tun is None else tun
    prog = load_program(params=params)
    joint = load_joint(params, "hard", target_torque=prog.final.target_torque)
    damping = joint.damping if damping is None else damping
    plant = _named(cascade_plant(params, tun, damping)[0, 0], list(CASCADE_STATES), "i_ref", "omega1",
                   "cascade_plant")
    engine = TighteningModel(params, prog, joint, tun, tool_body(params, rigid=True))
    return Loop("cascade_full", "cascade: speed loop with L, T_σ and the gears", "13", plant,
                _cascade_pi(tun.kp_w, tun.ti_w), actuated="current reference [A]", engine=engine)


def all_loops(params: Parameters) -> dict:
    """Every loop of :data:`LOOP_NAMES` at the task's gains and the cascade's tuning, by name.

    Parameters
    ----------
    params : Parameters
    """
    tun = _cascade.tuning(params)
    return {"speed_pi": speed_pi_loop(params), "rundown": rundown_loop(params), "clamping": clamping_loop(params),
            "current": current_loop(params, tun), "cascade_speed": cascade_speed_loop(params, tun),
            "cascade_full": cascade_full_loop(params, tun)}


def engine_poles(loop: Loop) -> np.ndarray:
    """Eigenvalues [1/s] of the exact engine's unsaturated mode matrix for this loop, sorted.

    For a :class:`~.simulation.ClosedLoop` the mode without saturation (and, with thread
    friction, turning forward), over the states ``[x, x_i]``; for the tightening model
    its rundown mode (slipping forward, no contact, no saturation) over the loop's states
    ``phi1, phi2, omega1, omega2, i, u_a, x_i, x_w``; the held body, the prefilter and
    the transducer filter are driven by the loop but do not drive it, so their
    eigenvalues are not the loop's.

    Parameters
    ----------
    loop : Loop
        A loop with an ``engine``.

    Raises
    ------
    ValueError
        For a design form that the engine does not run.
    """
    eng = loop.engine
    if eng is None:
        raise ValueError(f"engine_poles: the {loop.title} is a design form; the engine runs 'cascade_full'")
    if getattr(eng, "kind", "") == "tightening":
        from .tightening import STATE_NAMES, Mode

        M = eng.matrix(Mode(0, "run", 0, 0, 0, 1, 0))
        idx = [STATE_NAMES.index(s) for s in (*CASCADE_STATES, "x_w")]
        return _sorted(np.linalg.eigvals(M[np.ix_(idx, idx)]))
    from .simulation import LoopMode

    M = eng.matrix(LoopMode(0, 1.0, 0))
    n = eng.nx + (1 if eng.controller.integrating else 0)
    return _sorted(np.linalg.eigvals(M[:n, :n]))
