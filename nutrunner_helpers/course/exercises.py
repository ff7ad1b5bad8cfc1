"""The exercises' check functions of notebooks 01-11: each speaks to a student.

Every ``exercise_NN_*`` function returns an :class:`~.core.Answer` (truthy when the
answer passes) with a one-line message, and never raises, whatever it is
given: ``None``, text such as ``"41.3"``, a bool, a list, NaN, inf or a
negative number each get a message that says what is wrong.

Each check validates the physics of the answer (signs, whole teeth, the
supply's limits) and names the common mistakes (a unit slip, friction left
out, the report's value typed in ...) when an answer matches one of them.
The answers, the mistakes, the tolerances and the registry are the exercise
core's (:mod:`.core`); the physics is the models'.
"""
from __future__ import annotations

import math
import numbers

import numpy as np

from ..models.drivetrain import max_ratio_at_speed, undercut_min_teeth
from ..models.motor import reduction_deviation
from ..models.screw import aim_torque_estimate
from ..solver.hybrid import Status, status_kind
from ..studies.metrics import saturated_fraction
from .core import Answer, Mistake, exercise, first_missing, match, missing, numeric

__all__ = [
    "Answer", "GAIN_MAX",
    "exercise_01_dc_gain", "exercise_02_no_load_current", "exercise_03_gains",
    "exercise_04_reduction_error", "exercise_05_gear_set", "exercise_06_time_constant",
    "exercise_07_gains", "exercise_08_angle", "exercise_09_gains", "exercise_10_aim_torque",
    "exercise_11_nuts",
]

#: Largest controller gain a check simulates [V s/rad or V/rad]: far above any
#: gain a 24 V, 0.22 ohm drive can use, it only keeps the solver from absurd runs.
GAIN_MAX = 1e6


def _gain_problem(name: str, value: float) -> str | None:
    """Why a controller gain cannot be simulated, or None."""
    if value < 0:
        return (f"gains must not be negative ({name} = {value:g}): a negative gain pushes the "
                "speed away from the reference")
    if value > GAIN_MAX:
        return (f"{name} = {value:g} is absurdly large (above {GAIN_MAX:g}): no drive has such a "
                "gain, and the voltage would only switch between its limits")
    return None


def _current_problem(params, met) -> list:
    from ..studies.tasks import current_limit

    limit = current_limit(params)
    if met["peak_current"] > limit:
        return [f"peak current {met['peak_current']:.1f} A > the {limit:.1f} A limit (500 % of rated)"]
    return []


def _verdict(problems, hint, success) -> Answer:
    """NOT YET with every problem and a hint, or PASS with the success text."""
    if problems:
        return Answer(False, "; ".join(problems) + ". Hint: " + hint)
    return Answer(True, success)


def _gains(names, values) -> tuple[list | None, Answer | None]:
    """Validated float gains, or the message for the first unusable one."""
    miss = first_missing(*values, names=names)
    if miss is not None:
        return None, miss
    out = [float(v) for v in values]
    for name, v in zip(names, out):
        problem = _gain_problem(name, v)
        if problem is not None:
            return None, Answer(False, problem + ".")
    return out, None


def _switched_too_often(res) -> bool:
    """True when the exact solver stopped on a chattering guard (see ``simulation.GUARDS``)."""
    return status_kind(res.status) is Status.CHATTERING


def _gave_up(res) -> str | None:
    """Why the exact solver stopped early, or None.

    Only a chattering guard stops a run early; it is judged from the
    trajectory alone, so the same gains give the same verdict on any machine.
    """
    if not _switched_too_often(res):
        return None
    stop = float(res.t[-1])
    return (f"the simulation stopped at t = {stop:.3f} s ({res.status}): the voltage switches between "
            "its limits (on-off control); lower the gains")


def _run_pi_gains(kp, ki, task, what, hint, simulate_gains):
    """Validate a student's PI gains, refuse 'no control', simulate, and name the report's gains.

    Returns an :class:`Answer` to give back at once, or ``((kp, ki), res, met, problems)``.
    """
    gains, miss = _gains(("K_p", "K_i"), (kp, ki))
    if miss is not None:
        return miss
    kp, ki = gains
    if kp == 0 and ki == 0:
        return Answer(False, f"K_p = K_i = 0 is no control at all: the voltage stays 0 V and the {what} "
                             f"at rest. Hint: {hint}.")
    res, met = simulate_gains(kp, ki)
    problems = []
    if _same(kp, task["kp"]) and _same(ki, task["ki"]):
        problems.append(f"these are the report's gains (P = {task['kp']:g}, I = {task['ki']:g})")
    return (kp, ki), res, met, problems


def _same(a: float, b: float, rel: float = 1e-3) -> bool:
    return abs(a - b) <= rel * max(abs(b), 1e-12)


# -- 01 --------------------------------------------------------------------------
@exercise("01_motor_model")
def exercise_01_dc_gain(params, answer) -> Answer:
    """01: the steady rotor speed per volt, Omega/V at s = 0 [rad/s per V].

    Right: ``k_M / (k_M k_E + R C_v)`` (eq. 11 at s = 0).  Named mistakes:
    ``1/k_E`` or ``1/k_M`` (friction left out), rpm per volt and the
    datasheet's speed constant, rev/s, the inverse, and the datasheet's
    ``n_0/U_N``.

    Parameters
    ----------
    params : Parameters
        The loaded parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); the check
        computes its own answer from them.
    answer : float
        The steady rotor speed per volt [rad/s/V]; ``None`` while not answered yet.

    Returns
    -------
    Answer
        Truthy when the answer passes, with a one-line message; "NOT ANSWERED YET" for ``None``.
    """
    from ..loading.units import convert

    miss = missing(answer)
    if miss is not None:
        return miss
    m = params.motor
    expected = m.kM / (m.kM * m.kE + m.R * m.Cv)
    friction = "you left out the friction C_v (1/k_{} is the speed per volt of a friction-free motor)"
    mistakes = [
        Mistake(1 / m.kE, "leaving out the friction C_v", friction.format("E")),
        Mistake(1 / m.kM, "leaving out the friction C_v", friction.format("M"), tight=False),
        Mistake(expected * 60 / (2 * math.pi), "rpm per volt",
                 "that is rpm per volt: the answer is in (rad/s)/V", tight=False),
        Mistake(float(convert(m.k_n, "rad/s/V", "rpm/V")), "the datasheet's speed constant",
                 "that is the datasheet's speed constant k_n in min⁻¹/V: compute the model's value "
                 "in (rad/s)/V", tight=False, window=0.002),
        Mistake(expected / (2 * math.pi), "rev/s per volt",
                 "that is rev/s per volt: multiply by 2π for rad/s", tight=False),
        Mistake(1 / expected, "the inverse", "that is volts per rad/s, the inverse of Ω/V",
                 tight=False),
        Mistake(m.n0 / m.U_N, "the datasheet's n_0/U_N",
                 "that is the datasheet's no-load speed over U_N: it includes the static friction "
                 "C_0 that the model has not; set s = 0 in the model's transfer function", tight=False),
    ]
    return numeric(answer, expected, "Ω/V at s = 0", "(rad/s)/V",
                    "set s = 0 in eq. (11): k_M / (k_M k_E + R C_v).", mistakes,
                    positive="a positive voltage turns the motor forward")


# -- 02 --------------------------------------------------------------------------
@exercise("02_motor_verification")
def exercise_02_no_load_current(params, answer) -> Answer:
    """02: no-load current at the model's no-load speed when static friction C0 is added [A].

    Right: ``(C_0 + C_v omega_inf) / k_M`` with the model's ``omega_inf`` in
    rad/s.  Named mistakes: the datasheet's ``I_0`` typed in, ``C_0``
    forgotten, the viscous part forgotten, omega in rpm, the datasheet's
    ``n_0`` in place of the model's speed.

    Parameters
    ----------
    params : Parameters
        The loaded parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); the check
        computes its own answer from them.
    answer : float
        The no-load current [A]; ``None`` while not answered yet.

    Returns
    -------
    Answer
        Truthy when the answer passes, with a one-line message; "NOT ANSWERED YET" for ``None``.
    """
    from ..models.motor import steady_state_speed

    miss = missing(answer)
    if miss is not None:
        return miss
    m = params.motor
    w = steady_state_speed(m, m.U_N)
    expected = (m.C0 + m.Cv * w) / m.kM
    mistakes = [
        Mistake(m.I0, "the datasheet's I_0",
                 "that is the datasheet's I_0 typed in: compute the model's current at its own ω∞"),
        Mistake(m.Cv * w / m.kM, "forgetting C_0",
                 "you forgot C_0: that is the model's viscous-only no-load current"),
        Mistake(m.C0 / m.kM, "forgetting C_v", "you forgot the viscous friction C_v ω∞"),
        Mistake((m.C0 + m.Cv * w * 60 / (2 * math.pi)) / m.kM, "ω in rpm",
                 "you put ω in rpm: C_v is per rad/s, so use ω in rad/s"),
        Mistake((m.C0 + m.Cv * m.n0) / m.kM, "the datasheet's n_0",
                 "you used the datasheet's no-load speed n_0 (Faulhaber's formula): the exercise "
                 "asks for the model's no-load speed ω∞"),
    ]
    return numeric(answer, expected, "I_0 with C_0", "A",
                    "the motor must supply C_0 + C_v ω∞ at the model's ω∞; divide by k_M "
                    "(ω in rad/s).", mistakes, positive="the current that overcomes friction")


# -- 03 --------------------------------------------------------------------------
@exercise("03_speed_pi")
def exercise_03_gains(params, kp, ki) -> Answer:
    """03: gains that settle the 12 rad/s step within 20 ms, overshoot <= 2 %, inside the limits.

    Gains must be finite, not negative and at most :data:`GAIN_MAX`; they are
    checked before anything is simulated.  Named: the report's gains, P only
    (I = 0), no control at all.

    Parameters
    ----------
    params : Parameters
        The loaded parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); the check
        computes its own answer from them.
    kp : float
        Proportional gain [V s/rad] (volts per rad/s of motor-speed error).
    ki : float
        Integral gain [V/rad].

    Returns
    -------
    Answer
        Truthy when the answer passes, with a one-line message; "NOT ANSWERED YET" for ``None``.
    """
    from ..studies import tasks as T
    from ..studies.tasks import current_limit

    task = params.tasks["speed_pi"]
    run = _run_pi_gains(kp, ki, task, "motor", "start from the map's valley",
                        lambda kp, ki: T.speed_pi(params, kp=kp, ki=ki, n_samples=600))
    if isinstance(run, Answer):
        return run
    (kp, ki), res, met, problems = run
    if res.status == "unstable":
        problems.append("the loop is unstable")
    elif _switched_too_often(res):
        problems.append("the voltage switches between its limits at every step (on-off control): "
                        "the gains are far too high")
    if ki == 0 and met["steady_state_error"] > 2.0:
        problems.append(f"P only (I = 0) leaves a steady-state error of "
                        f"{met['steady_state_error']:.1f} %: a PI needs I > 0")
    if met["overshoot"] > 2.0:
        problems.append(f"overshoot {met['overshoot']:.2f} % > 2 %")
    if not met["settling_time"] <= 0.020:
        st = met["settling_time"]
        problems.append("it never settles into the 2 % band" if not math.isfinite(st)
                        else f"settling time {1e3 * st:.1f} ms > 20 ms")
    problems += _current_problem(params, met)
    kp_current = current_limit(params) * params.motor.R / task["reference"]
    return _verdict(problems, "raise P for speed, keep I/P near the slow pole; a P above about "
                              f"{kp_current:.2f} V·s/rad asks the current limit at the start (K_p r / R).",
                    f"settles in {1e3 * met['settling_time']:.1f} ms with {met['overshoot']:.2f} % "
                    f"overshoot, peak current {met['peak_current']:.1f} A.")


# -- 04 --------------------------------------------------------------------------


def _reduction_deviation(params):
    """:func:`~nutrunner_helpers.models.motor.reduction_deviation` of the 24 V step of ``tasks.yaml``."""
    task = params.tasks["motor_step"]
    return reduction_deviation(params.motor, task["voltage"], task["t_end"])


@exercise("04_model_reduction")
def exercise_04_reduction_error(params, answer) -> Answer:
    """04: largest |omega_full - omega_reduced| over the 24 V step, as % of the final speed.

    The check's value comes from the closed-form step responses
    (:func:`_reduction_deviation`), not from the simulation the notebook
    uses.  Named mistakes: the deviation in rad/s, as a fraction, at the end of the
    step (about 0), and relative to the local speed instead of the final one.

    Parameters
    ----------
    params : Parameters
        The loaded parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); the check
        computes its own answer from them.
    answer : float
        The largest deviation as a percentage of the final speed [%]; ``None`` while not answered yet.

    Returns
    -------
    Answer
        Truthy when the answer passes, with a one-line message; "NOT ANSWERED YET" for ``None``.
    """
    miss = missing(answer)
    if miss is not None:
        return miss
    t_k, dev_k, w_k, w_end, dev_end = _reduction_deviation(params)
    expected = 100 * dev_k / w_end
    mistakes = [
        Mistake(dev_k, "the deviation in rad/s",
                 "that is the deviation in rad/s: divide by the final speed and multiply by 100",
                 tight=False),
        Mistake(expected / 100, "a fraction", "that is a fraction: multiply by 100 for %", tight=False),
        Mistake(100 * dev_end / w_end, "the deviation at the end",
                 "that is the deviation at the end of the step (about 0): take the largest, "
                 f"which comes at t = {1e3 * t_k:.2f} ms", tight=False, abs_window=0.01 * expected),
        Mistake(100 * dev_k / w_k, "relative to the local speed",
                 "you divided by the local speed at that instant: divide by the final speed",
                 tight=False),
    ]
    return numeric(answer, expected, "largest deviation", "% of the final speed",
                    "subtract the two step responses on one time grid, take the largest |difference|, "
                    "divide by the final speed.", mistakes, positive="it is the size of a difference")


# -- 05 --------------------------------------------------------------------------
def _planetary_ratio_max(params) -> float:
    """Largest total ratio at which 24 V still drives the output at the rundown's flat speed
    (:func:`~nutrunner_helpers.models.drivetrain.max_ratio_at_speed`)."""
    from ..studies.tasks import limits

    w2 = max(params.tasks["rundown_pi"]["profile_speed"])
    return max_ratio_at_speed(params.motor, params.drivetrain, w2, limits(params)[1])


def _whole(v):
    """``int(v)`` if ``v`` is a whole number (not a bool), else None."""
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Real):
        return None
    f = float(v)
    return int(f) if math.isfinite(f) and f == int(f) else None


def _stage_problems(zs: int, zr: int, planets: int, stage, z_min: int, alpha_deg: float) -> list:
    """What is wrong with one stage (sun ``zs``, ring ``zr``), each a phrase."""
    problems = []
    if zs <= 0 or zr <= 0:
        return [f"stage {stage}: tooth counts must be positive (sun {zs}, ring {zr})"]
    if zr <= zs:
        return [f"stage {stage}: the ring ({zr}) must be larger than the sun ({zs}); did you swap them?"]
    if (zr - zs) % 2:
        return [f"stage {stage}: Z_r - Z_s = {zr - zs} must be even (the planets have (Z_r - Z_s)/2 teeth)"]
    zp = (zr - zs) // 2
    small = [f"{name} {z}" for name, z in (("sun", zs), ("planets", zp)) if z < z_min]
    if small:
        problems.append(f"stage {stage}: teeth ({', '.join(small)}) below the undercut limit of "
                        f"{z_min} ({alpha_deg:g}° involute, no profile shift: 2/sin²α)")
    clearance = (zs + zp) * math.sin(math.pi / planets) - (zp + 2)
    if clearance <= 0:
        problems.append(f"stage {stage}: {planets} planets of {zp} teeth collide: their tip circles "
                        f"(Z_p + 2 = {zp + 2} modules) do not fit at (Z_s + Z_p) sin(π/{planets}) = "
                        f"{clearance + zp + 2:.2f} modules apart")
    if (zr + zs) % planets:
        problems.append(f"stage {stage}: Z_r + Z_s = {zr + zs} must be divisible by {planets} planets "
                        "to assemble them equally spaced")
    return problems


@exercise("05_gear_ratio")
def exercise_05_gear_set(params, z_sun1, z_ring1, z_sun2, z_ring2, planets: int = 3) -> Answer:
    """05: a two-stage planetary set with n <= ratio <= n_max that assembles with 3 planets.

    Each stage: whole, positive teeth; ring larger than the sun; sun and
    planets (``Z_p = (Z_r - Z_s)/2``) at or above the undercut limit
    :func:`undercut_min_teeth` (from the pressure angle in data/drivetrain.yaml); the planets' tip circles clear of each other (neighbour condition
    ``(Z_s + Z_p) sin(pi/N) > Z_p + 2``); ``Z_r + Z_s`` divisible by ``N``.
    The total ratio ``(1 + Z_r1/Z_s1)(1 + Z_r2/Z_s2)`` must reach ``n`` (the
    tool's torque) and stay below :func:`_planetary_ratio_max` (the rundown's
    speed at 24 V).

    Parameters
    ----------
    params : Parameters
        The loaded parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); the check
        computes its own answer from them.
    z_sun1 : int
        Teeth of the first stage's sun.
    z_ring1 : int
        Teeth of the first stage's ring.
    z_sun2 : int
        Teeth of the second stage's sun.
    z_ring2 : int
        Teeth of the second stage's ring.
    planets : int, optional
        Planets per stage, equally spaced (default 3).

    Returns
    -------
    Answer
        Truthy when the answer passes, with a one-line message; "NOT ANSWERED YET" for ``None``.
    """
    from ..models.drivetrain import gear_ratio
    from ..studies.tasks import limits

    teeth = (z_sun1, z_ring1, z_sun2, z_ring2)
    names = ("Z_sun1", "Z_ring1", "Z_sun2", "Z_ring2")
    if any(v is None for v in teeth):
        return Answer(False, "no answer in the tooth counts yet: replace None with four whole numbers "
                             "(Z_sun1, Z_ring1, Z_sun2, Z_ring2).", answered=False)
    whole = [_whole(v) for v in teeth]
    bad = [f"{name} = {v!r}" for name, v, w in zip(names, teeth, whole) if w is None]
    if bad:
        return Answer(False, "tooth counts must be whole numbers: " + ", ".join(bad) + ".")
    n_planets = _whole(planets)
    if n_planets is None or n_planets < 2:
        return Answer(False, f"planets = {planets!r}: give a whole number of planets, at least 2.")
    zs1, zr1, zs2, zr2 = whole
    gear = (undercut_min_teeth(params.drivetrain), math.degrees(params.drivetrain.pressure_angle))
    if (zs1, zr1) == (zs2, zr2):
        problems = _stage_problems(zs1, zr1, n_planets, "1 and 2", *gear)
    else:
        problems = (_stage_problems(zs1, zr1, n_planets, 1, *gear)
                    + _stage_problems(zs2, zr2, n_planets, 2, *gear))
    if any("positive" in p or "larger than the sun" in p for p in problems):
        return Answer(False, "; ".join(problems) + ".")
    n = gear_ratio(params)
    n_max = _planetary_ratio_max(params)
    ratio = (1 + zr1 / zs1) * (1 + zr2 / zs2)
    w2 = max(params.tasks["rundown_pi"]["profile_speed"])
    if ratio < n:
        problems.append(f"total ratio {ratio:.3f} < n = {n:.3f}: {params.tool.max_torque:g} N·m would "
                        "not be reached at stall")
    elif n_max < n:
        problems.append(f"no two-stage set can pass with this motor: the torque needs n >= {n:.4g}, but the"
                        f" rundown's {w2:g} rad/s at {limits(params)[1]:g} V needs n <= {n_max:.4g}"
                        " (the task is infeasible for it: see notebook 07)")
    elif ratio > n_max:
        problems.append(f"total ratio {ratio:.4g} > n_max = {n_max:.1f}: at {limits(params)[1]:g} V the output could not "
                        f"reach the rundown's {w2:g} rad/s against d_j (the largest ratio that still "
                        "gives that speed)")
    if problems:
        return Answer(False, "; ".join(problems) + ".")
    return Answer(True, f"ratio {ratio:.3f} is within n = {n:.3f} ({100 * (ratio / n - 1):.1f} % margin) "
                        f"and n_max = {n_max:.1f}; the planets have {(zr1 - zs1) // 2} and "
                        f"{(zr2 - zs2) // 2} teeth, clear each other and assemble.")


# -- 06 --------------------------------------------------------------------------
@exercise("06_rundown_model")
def exercise_06_time_constant(params, answer) -> Answer:
    """06: time constant from the slowest non-zero eigenvalue pair of eq. (35), -1/Re(lambda) [s].

    Named mistakes: the bare motor's 4.9 ms (datasheet or model), 1/|lambda|,
    the imaginary part, the fastest eigenvalue, milliseconds, the sign.

    Parameters
    ----------
    params : Parameters
        The loaded parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); the check
        computes its own answer from them.
    answer : float
        The time constant [s]; ``None`` while not answered yet.

    Returns
    -------
    Answer
        Truthy when the answer passes, with a one-line message; "NOT ANSWERED YET" for ``None``.
    """
    from ..models.drivetrain import drivetrain_model, gear_ratio
    from ..models.motor import mechanical_time_constant, model_time_constant

    miss = missing(answer)
    if miss is not None:
        return miss
    m = params.motor
    ev = np.linalg.eigvals(drivetrain_model(m, params.drivetrain, gear_ratio(params)).A)
    ev = ev[np.abs(ev) > 1e-6]
    slow = ev[np.argmax(ev.real)]
    fast = ev[np.argmin(ev.real)]
    expected = -1.0 / slow.real
    bare = "that is the bare motor's time constant: the gears' elasticity and damping change it"
    mistakes = [
        Mistake(m.tau_m, "the datasheet's τ_m", bare, tight=False, window=0.005),
        Mistake(mechanical_time_constant(m), "R J / k_M²", bare, tight=False, window=0.001),
        Mistake(model_time_constant(m), "the bare motor model", bare, tight=False, window=0.001),
        Mistake(1 / abs(slow), "1/|λ|", "you took 1/|λ|: use the real part only, -1/Re(λ)"),
        Mistake(1 / abs(slow.imag), "the imaginary part",
                 "you used the imaginary part (the oscillation): use -1/Re(λ)") if slow.imag else None,
        Mistake(-1 / fast.real, "the fastest eigenvalue",
                 "that is the fastest eigenvalue (J_2 against its dampers): take the one nearest the origin"),
        Mistake(1e3 * expected, "milliseconds", "that is in ms: the answer is in s", tight=False),
        Mistake(-expected, "the sign", "you lost the minus sign: -1/Re(λ) of a stable pole is positive",
                 tight=False),
    ]
    return numeric(answer, expected, "-1/Re(λ_slow)", "s",
                    "np.linalg.eigvals(A), drop the zero eigenvalue, take the one nearest the origin.",
                    [mk for mk in mistakes if mk is not None], positive="a stable mode decays")


# -- 07 --------------------------------------------------------------------------
@exercise("07_rundown_speed_control")
def exercise_07_gains(params, kp, ki) -> Answer:
    """07: gains with ramp error <= 1.25 % of the flat speed, inside 0-24 V and the current limit.

    Named: the report's gains, P only (a type-0 loop lags a ramp further and
    further), a run the solver stops before the ramps end.

    Parameters
    ----------
    params : Parameters
        The loaded parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); the check
        computes its own answer from them.
    kp : float
        Proportional gain [V s/rad] (volts per rad/s of motor-speed error).
    ki : float
        Integral gain [V/rad].

    Returns
    -------
    Answer
        Truthy when the answer passes, with a one-line message; "NOT ANSWERED YET" for ``None``.
    """
    from ..studies import tasks as T

    task = params.tasks["rundown_pi"]
    run = _run_pi_gains(kp, ki, task, "tool", "start from the report's gains and raise I",
                        lambda kp, ki: T.rundown_pi(params, kp=kp, ki=ki, n_samples=800))
    if isinstance(run, Answer):
        return run
    (kp, ki), res, met, problems = run
    t_ramps = float(task["profile_time"][-2])
    if res.status == "unstable":
        problems.append("the loop is unstable")
    elif _gave_up(res) is not None and float(res.t[-1]) < t_ramps:
        return Answer(False, _gave_up(res) + ".")
    ramp = met["ramp_error"]                       # the largest error at the end of a completed ramp
    if ki == 0:
        problems.append("P only (I = 0): a type-0 loop keeps a speed error even on the flat part")
    if not ramp <= 1.25:
        problems.append(f"ramp error {ramp:.2f} % > 1.25 %")
    problems += _current_problem(params, met)
    # At a limit while the profile runs: resting on 0 V after the tool has stopped is fine.
    sat = saturated_fraction(res, 0.0, t_ramps)
    if sat > 0.01:
        problems.append(f"the voltage sits at a limit {100 * sat:.1f} % of the time while the profile runs")
    return _verdict(problems, "the lag is ṙ (1/(K_i G_0) + d_j/k_t): raise I to raise K_v = K_i G_0.",
                    f"ramp error {ramp:.2f} %, peak current {met['peak_current']:.1f} A.")


# -- 08 --------------------------------------------------------------------------
@exercise("08_clamping_model")
def exercise_08_angle(params, voltage, answer) -> Answer:
    """08: clamping angle phi2 at rest for a given voltage [rad].

    The voltage must be finite, positive and at most the supply.  Right:
    ``n k_M V / (R k_j)`` (the torque balance at rest).  Named mistakes: the
    24 V angle, ``k_j`` rounded to 4 as in the report, degrees, turns, the
    motor-side angle, the datasheet's stall torque.

    Parameters
    ----------
    params : Parameters
        The loaded parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); the check
        computes its own answer from them.
    voltage : float
        The constant voltage [V], positive and at most the supply.
    answer : float
        The output angle ``phi2`` at rest [rad]; ``None`` while not answered yet.

    Returns
    -------
    Answer
        Truthy when the answer passes, with a one-line message; "NOT ANSWERED YET" for ``None``.
    """
    from ..models.drivetrain import gear_ratio
    from ..models.screw import joint_stiffness
    from ..studies.tasks import limits

    miss = missing(voltage, "the voltage")
    if miss is not None:
        return miss
    v = float(voltage)
    u_max = limits(params)[1]
    if v <= 0:
        return Answer(False, f"the voltage must be positive (got {v:g} V): at 0 V the tool does not turn.")
    if v > u_max:
        return Answer(False, f"{v:g} V is above the {u_max:g} V supply.")
    m, n, k_j = params.motor, gear_ratio(params), joint_stiffness(params.screw)
    expected = n * m.kM * v / m.R / k_j
    mistakes = [
        Mistake(n * m.kM * v / m.R / round(k_j), "k_j rounded",
                 f"you rounded k_j to {round(k_j)} N·m/rad, as the report does (its 13.75 rad at 24 V): "
                 f"use k_j = {k_j:.4g} N·m/rad"),
        Mistake(expected * 180 / math.pi, "degrees", "that is in degrees: the answer is in rad", tight=False),
        Mistake(expected / (2 * math.pi), "turns", "that is in turns: multiply by 2π for rad", tight=False),
        Mistake(n * expected * (1 + k_j / params.drivetrain.k_t), "the motor angle",
                 "that is the motor-side angle φ_1: the exercise asks for the output angle φ_2",
                 tight=False),
        Mistake(n * m.M_H * (v / m.U_N) / k_j, "the datasheet's M_H",
                 "you scaled the datasheet's stall torque M_H, which subtracts C_0: the model has no "
                 "C_0, its torque at rest is n k_M V / R", tight=False),
    ]
    if not _same(v, u_max, 1e-9):
        mistakes.append(Mistake(expected * u_max / v, f"the {u_max:g} V angle",
                                 f"that is the angle at {u_max:g} V: the steady state is linear in V",
                                 tight=False))
    return numeric(answer, expected, f"φ_2 at {v:g} V", "rad",
                    "at rest the output torque is n k_M V / R; divide by k_j.", mistakes,
                    positive="a positive voltage turns the nut forward")


# -- 09 --------------------------------------------------------------------------
@exercise("09_clamping_control")
def exercise_09_gains(params, kp, ki, kpf) -> Answer:
    """09: reach the 25 N m target with |speed error| <= 0.1 % at the stop.

    Gains are validated before simulating; ``K_pf`` must be positive.
    Named: the report's ``K_pf = 1.0067`` (runs fast), no prefilter (``K_pf =
    1``), the inverted prefilter, P only.

    Parameters
    ----------
    params : Parameters
        The loaded parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); the check
        computes its own answer from them.
    kp : float
        Proportional gain [V s/rad] (volts per rad/s of motor-speed error).
    ki : float
        Integral gain [V/rad].
    kpf : float
        Reference prefilter gain ``K_pf`` [-], positive.

    Returns
    -------
    Answer
        Truthy when the answer passes, with a one-line message; "NOT ANSWERED YET" for ``None``.
    """
    from ..models.screw import joint_stiffness
    from ..studies import tasks as T

    gains, miss = _gains(("K_p", "K_i", "K_pf"), (kp, ki, kpf))
    if miss is not None:
        return miss
    kp, ki, kpf = gains
    if kpf == 0:
        return Answer(False, "K_pf = 0 multiplies the reference by 0: the tool is asked to stand still.")
    if kp == 0 and ki == 0:
        return Answer(False, "K_p = K_i = 0 is no control at all: the voltage stays 0 V.")
    task = params.tasks["clamping_control"]
    ctrl = T.clamping_controller(params, "PI+prefilter", kp=kp, ki=ki, prefilter=kpf)
    res, met = T.clamping_run(params, ctrl, n_samples=600)
    twist = 1 + joint_stiffness(params.screw) / params.drivetrain.k_t
    named = []
    if _same(kpf, task["prefilter_gain"], 1e-4):
        named.append(f"K_pf = {kpf:g} is the report's value, which over-corrects")
    elif _same(kpf, 1.0, 1e-6):
        named.append("K_pf = 1 is no prefilter: the twist rate k_j/k_t is left uncorrected")
    elif _same(kpf, 1 / twist, 1e-4):
        named.append("you inverted K_pf: it is 1 + k_j/k_t, not 1/(1 + k_j/k_t)")
    if ki == 0:
        named.append("P only (I = 0) leaves a large speed error")
    if res.stop_time is None:
        why = _gave_up(res) or f"the target was not reached ({res.status})"
        return Answer(False, "; ".join(named + [why])
                      + ". Hint: keep the start at 24 V and I near the report's 1200.")
    err = met["speed_error"]
    if abs(err) <= 0.1:
        return Answer(True, f"stop after {res.stop_time:.3f} s with {err:+.3f} % speed error.")
    way = "fast: K_pf too large" if err < 0 else "slow: K_pf too small"
    return Answer(False, "; ".join(named + [f"speed error {err:+.3f} % at the stop (the output runs {way}); "
                                            "the limit is 0.1 %"])
                  + ". Hint: K_pf = the reference over the speed the PI holds.")


# -- 10 --------------------------------------------------------------------------
_NEAR_YIELD = 0.97      # exercise 10 passes from 97 % of the yield strength up to it


def _aim_estimate(params, mu: float, sigma: float) -> float:
    """Closed-form aim torque [N m] (:func:`~nutrunner_helpers.models.screw.aim_torque_estimate`) at the
    clamping task's reference speed."""
    w = params.tasks["clamping_control"]["reference"]
    return aim_torque_estimate(params.screw, mu, sigma, params.drivetrain.d_j, w)


@exercise("10_stress_friction")
def exercise_10_aim_torque(params, mu, answer) -> Answer:
    """10: the aim torque [N m] that gives 97-100 % of the yield stress at the stop for ``mu``.

    ``mu`` must be in [0, 1); the answer positive and at most the tool's
    maximum torque.  Named mistakes (from the closed form
    :func:`_aim_estimate`): the report's 23.8 N m, the friction-free aim,
    the screw data's ``mu`` in place of ``mu``, the joint damping left out,
    a stress typed in place of a torque, N mm.

    Parameters
    ----------
    params : Parameters
        The loaded parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); the check
        computes its own answer from them.
    mu : float
        Thread friction coefficient [-], in [0, 1).
    answer : float
        The aim torque [N m]; ``None`` while not answered yet.

    Returns
    -------
    Answer
        Truthy when the answer passes, with a one-line message; "NOT ANSWERED YET" for ``None``.
    """
    from ..studies import tasks as T

    miss = first_missing(mu, answer, names=("μ", "your answer"))
    if miss is not None:
        return miss
    mu, a = float(mu), float(answer)
    if not 0 <= mu < 1:
        return Answer(False, f"μ = {mu:g} is not a thread friction coefficient: use 0 <= μ < 1 (0.1-0.2 in practice).")
    s, t_max = params.screw, params.tool.max_torque
    yield_, low = s.sigma_yield, _NEAR_YIELD * s.sigma_yield
    mid = 0.5 * (low + yield_)
    window = 0.5 * (yield_ - low) / mid          # the pass band, relative
    w = params.tasks["clamping_control"]["reference"]
    mistakes = [
        Mistake(params.tasks["stress_friction"]["target_torque_final"], "the report's aim torque",
                 f"that is the report's aim torque, for μ = {s.mu:g}", window=window),
        Mistake(_aim_estimate(params, 0.0, mid), "no friction",
                 "you left out the thread friction (that is about the aim for μ = 0)", window=window),
        Mistake(_aim_estimate(params, mu, mid) - params.drivetrain.d_j * w, "no damping",
                 f"you left out the joint damping d_j φ̇_2 (about {params.drivetrain.d_j * w:.1f} N·m "
                 "at the reference speed)", window=window),
        Mistake(yield_ / 1e6, "a stress", "that is a stress in MPa: the answer is a torque in N·m",
                 window=0.05),
        Mistake(mid / 1e6, "a stress", "that is a stress in MPa: the answer is a torque in N·m",
                 window=0.05),
        Mistake(1e3 * _aim_estimate(params, mu, mid), "N·mm", "that is in N·mm: the answer is in N·m",
                 window=0.05),
    ]
    if not _same(mu, s.mu, 1e-9):
        mistakes.append(Mistake(_aim_estimate(params, s.mu, mid), f"μ = {s.mu:g}",
                                 f"that is about the aim for μ = {s.mu:g} (the screw data's): use μ = {mu:g}",
                                 window=window))
    shown = f"{a:.4g} N·m"
    if a <= 0:
        return Answer(False, f"{shown}: an aim torque must be positive.")
    near = match(a, _aim_estimate(params, mu, mid), mistakes)
    if a > t_max:
        why = f": {near.message}" if near is not None else ""
        return Answer(False, f"{shown} is above the tool's {t_max:g} N·m{why}.")
    ctrl = T.clamping_controller(params, "PI+prefilter")
    res, met = T.clamping_run(params, ctrl, a, mu=mu, n_samples=400)
    if res.stop_time is None:
        why = f" ({near.message})" if near is not None else ""
        gave_up = _gave_up(res)
        if gave_up is not None:
            return Answer(False, f"{shown}: {gave_up}{why}.")
        return Answer(False, f"{shown} is never reached ({res.status}){why}.")
    sigma = met["stress"]
    if low <= sigma <= yield_:
        return Answer(True, f"{shown} gives {sigma / 1e6:.0f} MPa at the stop: close to yield, below it.")
    why = f" It looks like a mistake: {near.message}." if near is not None else ""
    return Answer(False, f"{shown} gives {sigma / 1e6:.0f} MPa; aim for {low / 1e6:.0f}-{yield_ / 1e6:.0f} "
                         f"MPa.{why} Hint: the stress is almost linear in the aim torque, and the "
                         "friction μ F r_s grows with the clamp force.")


# -- 11 --------------------------------------------------------------------------
@exercise("11_energy")
def exercise_11_nuts(params, answer) -> Answer:
    """11: nuts per charge by eq. (55) if the clamping lost nothing in the copper (R -> 0).

    The clamping energy less its copper loss (the rest of the split unchanged), in
    eq. (55), which is inversely proportional to the energy.  Named mistakes: the
    unchanged count, the count reduced by the copper share (removing energy raises
    it), the clamping costed by its copper loss alone, and the halved energy (2 x the count).

    Parameters
    ----------
    params : Parameters
        The loaded parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); the check
        computes its own answer from them.
    answer : float
        The number of nuts per charge [-]; ``None`` while not answered yet.

    Returns
    -------
    Answer
        Truthy when the answer passes, with a one-line message; "NOT ANSWERED YET" for ``None``.
    """
    from ..studies import tasks as T

    miss = missing(answer)
    if miss is not None:
        return miss
    en = T.clamping_energy(params, n_samples=4000)
    if en["result"].stop_time is None:
        return Answer(False, "the check's own clamping simulation did not reach the target "
                             f"({_gave_up(en['result']) or en['result'].status}), so it has no "
                             "energy to compare with: run the cell again.")
    nuts, E, copper = en["nuts"], en["energy"], en["split"]["copper"]
    if not 0 < copper < E:
        return Answer(False, f"the check's clamping has a copper loss of {copper:.3g} J of {E:.3g} J,"
                             " so removing it leaves no energy to count with.")
    expected = nuts * E / (E - copper)
    mistakes = [
        Mistake(nuts, "the unchanged count", "that is the count with the copper loss: take it out of the energy"),
        Mistake(nuts * (1 - copper / E), "the copper share off the count",
                "you took the copper share off the count: less energy per nut means more nuts (eq. 55 ~ 1/E)"),
        Mistake(nuts * E / copper, "the copper loss alone",
                "that counts the clamping at its copper loss alone: subtract the copper loss from the energy"),
        Mistake(2 * nuts, "the halved energy", "that halves the energy: remove the copper loss instead"),
    ]
    return numeric(answer, expected, "nuts per charge without the copper loss", "",
                    "eq. (55) with the clamping energy less its copper loss (en['split']['copper']).", mistakes,
                    positive="a charge tightens some nuts")
