"""Exercise check of notebook 18 (the loops in the frequency domain); re-exported by :mod:`.checks`.

Same rules as :mod:`.exercises`: the check returns an :class:`Answer`, never raises, and
names the common mistakes.
"""
from __future__ import annotations

import math

from .core import Answer, Mistake, exercise, first_missing, numeric

__all__ = ["exercise_18_margins"]


@exercise("18_frequency_domain")
def exercise_18_margins(params, phase_margin, delay_margin) -> Answer:
    """18: the phase margin [°] and the delay margin [s] of the cascade's speed loop as the engine runs it.

    The loop is :func:`~nutrunner_helpers.models.loops.cascade_full_loop` (the current loop
    with ``L`` and ``T_sigma`` closed inside, the two-inertia gears), whose phase also
    crosses -180°: python-control's :func:`control.margin` returns ``(gm, pm, wcg, wcp)``,
    where ``wcg`` is the *phase* crossover (the gain margin's frequency) and ``wcp`` the
    gain crossover.

    Named mistakes: the phase margin in radians (degrees confused with radians); the delay
    margin as the phase margin in rad (not divided by the crossover), in degrees over rad/s,
    or divided by the phase crossover (the wrong crossover, python-control's ``wcg``).

    Parameters
    ----------
    params : Parameters
    phase_margin : float
        The student's phase margin [°].
    delay_margin : float
        The student's delay margin [s].
    """
    from ..models import loops
    from ..studies import margins as mg

    miss = first_missing(phase_margin, delay_margin, names=("the phase margin", "the delay margin"))
    if miss is not None:
        return miss
    m = mg.margins(loops.cascade_full_loop(params))
    pm_deg, pm = m.pm_deg, m.pm
    pm_mistakes = [Mistake(pm, "degrees confused with radians",
                           f"that is the phase margin in rad: the exercise asks for degrees ({pm:.3g} rad × 180/π)",
                           tight=False, window=0.02)]
    dm_mistakes = [
        Mistake(pm, "the delay margin in rad", "that is the phase margin in rad: a delay margin is a time, "
                                               "PM [rad] divided by the gain crossover ω_gc [rad/s]"),
        Mistake(math.degrees(pm) / m.wgc, "degrees over rad/s", "you divided the phase margin in degrees by "
                                                               "ω_gc in rad/s: convert PM to rad first"),
    ]
    if math.isfinite(m.wpc):
        dm_mistakes.append(Mistake(pm / m.wpc, "the wrong crossover",
                                   "you divided by the phase crossover ω_pc (python-control's margin() returns "
                                   "wcg, the gain margin's frequency, before wcp): the delay margin uses the "
                                   "gain crossover, where |L| = 1"))
    a = numeric(phase_margin, pm_deg, "phase margin", "°",
                "read 180° + arg L(jω_gc) where |L(jω_gc)| = 1 (control.stability_margins gives it in degrees).",
                pm_mistakes, positive="a stable loop has a positive phase margin")
    b = numeric(delay_margin, m.delay_margin, "delay margin", "s",
                "the dead time e^{-sτ} takes ω_gc τ off the phase at ω_gc: τ = PM [rad]/ω_gc.", dm_mistakes,
                positive="a delay is a positive time")
    return Answer(bool(a) and bool(b), f"{a.message} | {b.message}", answered=a.answered or b.answered,
                  mistake=a.mistake or b.mistake)
