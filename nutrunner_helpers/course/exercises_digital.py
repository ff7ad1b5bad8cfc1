"""The exercise check of notebook 19 (the digital drive).

It follows :mod:`nutrunner_helpers.course.exercises`: it returns an
:class:`~nutrunner_helpers.course.core.Answer` (truthy when it passes) with a
one-line message, never raises, and names the common mistakes when an answer
matches one.
"""
from __future__ import annotations

import math

from .core import Answer, Mistake, exercise, first_missing, numeric

__all__ = ["exercise_19_phase_margin"]


@exercise("19_digital_drive")
def exercise_19_phase_margin(params, f_sample, answer) -> Answer:
    """19: the current loop's phase margin [degrees] by the rule, sampled at ``f_sample`` [Hz] with one period of delay.

    The continuous current loop (notebook 13's PI on ``1/(R + s L)``) is an integrator with
    the phase margin 90° at ``w_gc = k_p,i/L``; sampled with a zero-order hold and one period
    of computation delay it loses ``w_gc T/2 + w_gc T``: ``PM = 90° - 1.5 w_gc T`` in degrees.

    Named mistakes: ``T/2`` forgotten (the hold left out), the delay counted twice, the delay
    left out, the crossover in Hz (``w_gc/2 pi``) used as if in rad/s.

    Parameters
    ----------
    params : Parameters
        The loaded parameters (the motor's ``L``, notebook 13's current PI).
    f_sample : float
        The current loop's rate [Hz].
    answer : float
        The student's phase margin [deg].
    """
    from ..models import digital as D
    from ..models.cascade import tuning

    miss = first_missing(f_sample, answer, names=("f_sample", "your answer"))
    if miss is not None:
        return miss
    f = float(f_sample)
    if not 1e3 <= f <= 1e6:
        return Answer(False, f"f_sample = {f:g} Hz is not a current loop's rate: use the exercise's value in Hz "
                             "(1 kHz to 1 MHz), e.g. 10e3.")
    T = 1.0 / f
    tun = tuning(params)
    pm_c, w_gc = D.continuous_margins(params, tun, "current")
    deg = math.degrees

    def pm(lost):
        return deg(pm_c - lost)

    expected = pm(D.phase_lost_rule(w_gc, T, 1))
    mistakes = [
        Mistake(pm(w_gc * T), "T/2 forgotten", "you counted the delay alone: the zero-order hold costs w_gc T/2 more"),
        Mistake(pm(w_gc * T / 2 + 2 * w_gc * T), "the delay counted twice",
                 "you counted the delay twice: one period of computation delay costs w_gc T once"),
        Mistake(pm(w_gc * T / 2), "no delay", "you left out the computation delay: it costs w_gc T"),
        Mistake(pm(D.phase_lost_rule(w_gc / (2 * math.pi), T, 1)), "w_gc in Hz",
                 "you used the crossover in Hz: the phase w T needs w in rad/s", tight=False),
    ]
    return numeric(answer, expected, "phase margin by the rule", "°",
                   "PM = 90° - w_gc (T/2 + T), with w_gc = k_p,i/L, converted to degrees.", mistakes)
