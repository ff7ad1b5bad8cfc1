"""The exercise checks of notebooks 13 (the cascade) and 14 (the tightening program).

They follow :mod:`nutrunner_helpers.course.exercises`: each returns an
:class:`~nutrunner_helpers.course.core.Answer` (truthy when it passes) with a
one-line message, never raises, and names the common mistakes when an answer
matches one.  The tolerance is the precision of an answer written to three
significant digits, shrunk to a quarter of the gap to a mistake that lies
closer (:func:`~nutrunner_helpers.course.core.tolerance`).
"""
from __future__ import annotations

import math

from .core import Answer, Mistake, exercise, first_missing, numeric

__all__ = ["exercise_13_cascade_gains", "exercise_14_final_speed"]


def _grouped(expected: float, items) -> list:
    """Mistakes from ``(factor, name, message)``; equal factors share one entry and both messages."""
    out: dict[float, list] = {}
    for factor, name, message in items:
        key = round(float(factor), 12)
        out.setdefault(key, []).append((name, message))
    return [Mistake(expected * f, " or ".join(n for n, _ in v), "; or ".join(msg for _, msg in v))
            for f, v in out.items()]


# -- 13 --------------------------------------------------------------------------
@exercise("13_current_cascade")
def exercise_13_cascade_gains(params, f_switch, kp_current, kp_speed) -> Answer:
    """13: both proportional gains of the cascade for a PWM frequency ``f_switch`` [Hz].

    ``kp_current`` [V/A] by the modulus optimum, ``L/(2 T_sigma)`` with
    ``T_sigma = periods/f_S`` (``data/drive.yaml``); ``kp_speed`` [A s/rad per
    rad/s of motor speed error] by the symmetrical optimum,
    ``J_eq/(a T_sub k_M)`` with ``T_sub = 2 T_sigma`` and ``J_eq = J_1 + J_2/n^2``.

    Named mistakes: the factor 2 forgotten (``L/T_sigma``), ``T_sub`` in place
    of ``T_sigma``, ``T_sigma = 1/f_S``, the data's own ``f_S``; for the speed
    loop ``J_1 + J_2`` (``n^2`` forgotten), the rotor alone, a torque gain
    (``k_M`` forgotten), ``a`` forgotten or squared, ``T_sub = T_sigma``, a gain
    per rad/s of *output* speed (times ``n``).

    Parameters
    ----------
    params : Parameters
        The loaded parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); the check
        computes its own answer from them.
    f_switch : float
        The PWM (switching) frequency [Hz].
    kp_current : float
        The current PI's proportional gain [V/A]; ``None`` while not answered yet.
    kp_speed : float
        The speed PI's proportional gain [A s/rad]; ``None`` while not answered yet.

    Returns
    -------
    Answer
        Truthy when the answer passes, with a one-line message; "NOT ANSWERED YET" for ``None``.
    """
    from ..loading.parameters import load_values
    from ..models import cascade
    from ..models.drivetrain import gear_ratio

    miss = first_missing(f_switch, kp_current, kp_speed, names=("f_S", "k_p (current)", "k_p (speed)"))
    if miss is not None:
        return miss
    f_s = float(f_switch)
    if not 1e3 <= f_s <= 1e6:
        return Answer(False, f"f_S = {f_s:g} Hz is not a PWM frequency of a motor bridge: use the "
                             "exercise's value in Hz (1 kHz to 1 MHz), e.g. 40e3.")
    drive = load_values("drive.yaml", params.data_dir).section("values")
    periods, f_data = drive["small_delay_periods"], drive["f_switch"]
    tun = cascade.tuning(params, t_sigma=periods / f_s)
    m, d = params.motor, params.drivetrain
    n = gear_ratio(params)
    a = tun.a
    data_ratio = f_data / f_s           # a gain computed with the data's f_S instead
    current_mistakes = _grouped(tun.kp_i, [
        (2.0, "L/T_σ", "you forgot the 2 of the modulus optimum: k_p = L/(2 T_σ), not L/T_σ"),
        (0.5, "T_sub", "that is L/(2 T_sub): the current loop uses T_σ itself, T_sub = 2 T_σ is for the speed loop"),
        (periods, "T_σ = 1/f_S", f"T_σ is {periods:g}/f_S (dead time plus measurement filter), not one period 1/f_S"),
        (data_ratio, "the data's f_S", f"that is the gain at the data's f_S = {f_data / 1e3:g} kHz: "
                                       f"use the exercise's {f_s / 1e3:g} kHz"),
    ])
    current_mistakes.append(Mistake(m.R / (2 * tun.t_sigma), "R/(2T_σ)",
                                     "that is R/(2 T_σ): the rule is R·T_a/(2 T_σ) = L/(2 T_σ)", tight=False))
    jj = d.J1 + d.J2
    speed_mistakes = _grouped(tun.kp_w, [
        (jj / tun.j_eq, "J_1 + J_2", "you added J_2 as it is: seen from the motor it is J_2/n², J_eq = J_1 + J_2/n²"),
        (m.J / tun.j_eq, "the rotor alone", "that uses the rotor's J alone: J_1 also holds the first gear stage, "
                                            "and J_eq = J_1 + J_2/n²"),
        (m.kM, "a torque gain", "that is a torque gain [N·m·s/rad]: divide by k_M for the current reference"),
        (a, "a forgotten", "that is J_eq/(T_sub k_M): the symmetrical optimum divides by a T_sub"),
        (2.0, "T_sub = T_σ", "that uses T_σ for T_sub: the closed current loop is about 1/(1 + 2 s T_σ)"),
        (1.0 / a, "a²", "that divides by a² T_sub, the integral time, instead of a T_sub"),
        (n, "output speed", "that is per rad/s of output speed: the sensor is on the motor, so no factor n"),
        (data_ratio, "the data's f_S", f"that is the gain at the data's f_S = {f_data / 1e3:g} kHz: "
                                       f"use the exercise's {f_s / 1e3:g} kHz"),
    ])
    speed_mistakes.append(Mistake(d.J1 / n ** 2 / (a * tun.t_sub * m.kM), "J_1/n²",
                                   "you reflected the motor side instead: J_eq = J_1 + J_2/n² at the motor",
                                   tight=False))
    speed_mistakes.append(Mistake((d.J1 * n ** 2 + d.J2) / (a * tun.t_sub * m.kM), "J at the output",
                                   "that uses the inertia at the output, J_1 n² + J_2: the speed loop runs "
                                   "on the motor speed", tight=False))
    ci = numeric(kp_current, tun.kp_i, "k_p (current)", "V/A",
                  "the modulus optimum cancels T_a and sets the damping to 1/√2.", current_mistakes,
                  positive="a negative gain drives the current away")
    cw = numeric(kp_speed, tun.kp_w, "k_p (speed)", "A·s/rad",
                  "the symmetrical optimum puts the crossover at 1/(a T_sub) on k_M/(s J_eq).", speed_mistakes,
                  positive="a negative gain drives the speed away")
    return Answer(bool(ci) and bool(cw), f"{ci.message} | {cw.message}", answered=ci.answered or cw.answered,
                  mistake=ci.mistake or cw.mistake)


# -- 14 --------------------------------------------------------------------------
#: Exercise 14's overshoot limit [-] (the notebook's design result uses 2 %).
OVERSHOOT_14 = 0.05


def _largest_speed(params, joint, target: float, limit: float, delay: float, inertia_scale: float = 1.0,
                   inertia: float | None = None) -> float:
    """:func:`~nutrunner_helpers.models.tightening.largest_final_speed` [rad/s at the output] on ``joint``;
    ``J`` is the reflected inertia ``J1 n^2 + J2`` (times ``inertia_scale``) or ``inertia`` (a mistake's)."""
    from ..models.drivetrain import gear_ratio
    from ..models.tightening import largest_final_speed, reflected_inertia

    J = (reflected_inertia(params, gear_ratio(params)) if inertia is None else inertia) * inertia_scale
    return largest_final_speed(joint.rate, J, target, limit, delay)


@exercise("14_tightening_program")
def exercise_14_final_speed(params, answer) -> Answer:
    """14: the largest final speed [rpm at the output] for a 5 % overshoot on the hard joint.

    By the energy closed form with the default program's shut-off delay:
    ``sqrt((T_s + k w t_d)^2 + 2 k E) = 1.05 T_s`` with ``E = (J1 n^2 + J2) w^2/2``
    and ``T_s`` the program's target.  Checked against
    :func:`tightening.energy_overshoot` at the answer.

    Named mistakes: the speed at the motor (times ``n``), the delay left out,
    ``J1 + J2`` (``n^2`` forgotten), ``E = J w^2`` or ``E = J w^2/4`` (the
    factor 1/2 twice or not at all).

    Parameters
    ----------
    params : Parameters
        The loaded parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); the check
        computes its own answer from them.
    answer : float
        The largest final speed at the output [rpm]; ``None`` while not answered yet.

    Returns
    -------
    Answer
        Truthy when the answer passes, with a one-line message; "NOT ANSWERED YET" for ``None``.
    """
    from ..models import program as P
    from ..models.drivetrain import gear_ratio
    from ..models.tightening import energy_overshoot

    miss = first_missing(answer, names=("your answer",))
    if miss is not None:
        return miss
    prog = P.load_program()
    target, delay = prog.final.target_torque, prog.measurement.delay
    joint = P.load_joint(params, "hard", target_torque=target)
    n = gear_ratio(params)
    rpm = 30.0 / math.pi
    w = _largest_speed(params, joint, target, OVERSHOOT_14, delay)
    # the route the student takes, through the package's closed form, must give the limit
    peak = energy_overshoot(params, joint, w, target, delay=delay)
    if abs(peak / target - 1 - OVERSHOOT_14) > 1e-9:
        return Answer(False, "the check's own closed form is inconsistent; please report this.")
    d = params.drivetrain
    mistakes = [
        Mistake(rpm * w * n, "the motor speed", "that is the speed at the motor: the program's speeds are at the output "
                                                  f"(divide by n = {n:.4g})"),
        Mistake(rpm * _largest_speed(params, joint, target, OVERSHOOT_14, 0.0), "no delay",
                 f"you left out the shut-off delay t_d = {1e3 * delay:g} ms: the torque still rises by k ω t_d "
                 "before the drive lets go"),
        Mistake(rpm * _largest_speed(params, joint, target, OVERSHOOT_14, delay, inertia=d.J1 + d.J2),
                 "n² forgotten", "you used J1 + J2: at the output the rotor side weighs J1 n², E = (J1 n² + J2) ω²/2",
                 tight=False),
        Mistake(rpm * _largest_speed(params, joint, target, OVERSHOOT_14, delay, inertia_scale=2.0), "E = J ω²",
                 "your kinetic energy is twice too large: E = J ω²/2, and the closed form has 2 k E"),
        Mistake(rpm * _largest_speed(params, joint, target, OVERSHOOT_14, delay, inertia_scale=0.5), "E = J ω²/4",
                 "your kinetic energy is half of it: the closed form is T_s² + 2 k E with E = J ω²/2"),
    ]
    return numeric(answer, rpm * w, "largest final speed", "rpm",
                    "solve sqrt((T_s + k ω t_d)² + k J ω²) = 1.05 T_s for ω at the output, then convert to rpm.",
                    mistakes, positive="a tightening turns forward")
