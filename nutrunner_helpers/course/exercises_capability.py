"""Exercise check of notebook 16: Cm and Cmk of a torque sample, by hand.

The check computes Cm and Cmk with :func:`capability.capability` (sample
standard deviation, ddof = 1) and names the common mistakes: the standard
deviation in place of 6 sigma (or 3 sigma in place of 6), the population
standard deviation (ddof = 0), Cm given for Cmk, the upper or the lower
side alone in place of the smaller one (the larger side is one of them), and
6 sigma in the Cmk denominator.  A mistake that happens to equal the right answer for this
sample (e.g. the upper side when it is the smaller) is not named.
"""
from __future__ import annotations

import numpy as np

from .core import Answer, Mistake, exercise, first_missing, numeric

__all__ = ["exercise_16_capability"]


def _sample_problem(torques) -> str | None:
    try:
        a = np.asarray(torques, dtype=float).ravel()
    except (TypeError, ValueError):
        return "the sample must be a list or array of torques"
    if a.size < 2:
        return f"the sample holds {a.size} value(s): Cm needs at least two"
    if not np.all(np.isfinite(a)):
        return "the sample holds values that are not finite"
    if not np.std(a) > 0:
        return "all values of the sample are equal: Cm and Cmk are not finite"
    return None


def _distinct(mistakes, expected: float, rel: float = 1e-6):
    """Mistakes whose value differs from the right answer (others are not mistakes here)."""
    return [m for m in mistakes if abs(m.value - expected) > rel * abs(expected)]


@exercise("16_capability")
def exercise_16_capability(params, torques, lsl, usl, cm, cmk) -> Answer:
    """16: Cm and Cmk [-] of the torque sample ``torques`` [N m] for the limits ``lsl``, ``usl`` [N m].

    Both answers must pass; the message names the first wrong one and the
    mistake it matches.  The required values come from ``capability.yaml``
    of ``params.data_dir``.

    Parameters
    ----------
    params : Parameters
        The loaded parameters; the required Cm and Cmk come from ``capability.yaml`` of ``params.data_dir``.
    torques : array_like
        The torque sample [N m], at least two values.
    lsl : float
        Lower specification limit [N m].
    usl : float
        Upper specification limit [N m].
    cm : float
        The student's Cm [-]; ``None`` while not answered yet.
    cmk : float
        The student's Cmk [-]; ``None`` while not answered yet.

    Returns
    -------
    Answer
        Truthy when both answers pass, with a one-line message.
    """
    from ..loading.parameters import load_capability
    from ..studies.capability import capability

    miss = first_missing(lsl, usl, cm, cmk, names=("LSL", "USL", "your Cm", "your Cmk"))
    if miss is not None:
        return miss
    problem = _sample_problem(torques)
    if problem is not None:
        return Answer(False, f"{problem}.")
    lsl, usl = float(lsl), float(usl)
    if not lsl < usl:
        return Answer(False, f"LSL = {lsl:g} must lie below USL = {usl:g} N·m.")
    a = np.asarray(torques, dtype=float).ravel()
    req = load_capability(params.data_dir).requirement
    c = capability(a, lsl, usl, req["cm_min"], req["cmk_min"])
    s0 = float(np.std(a))                                 # population sigma, ddof = 0
    up, low = (usl - c.mean) / (3 * c.std), (c.mean - lsl) / (3 * c.std)
    cm_mistakes = _distinct([
        Mistake((usl - lsl) / c.std, "sigma instead of 6 sigma",
                 "you divided by sigma: Cm divides the tolerance width by the 6 sigma scatter"),
        Mistake((usl - lsl) / (3 * c.std), "3 sigma instead of 6 sigma",
                 "you divided by 3 sigma: Cm compares the whole width USL - LSL with 6 sigma"),
        Mistake((usl - lsl) / (6 * s0), "the population sigma",
                 "that uses the population standard deviation (ddof = 0); a sample of N tightenings "
                 "estimates sigma with N - 1: np.std(x, ddof=1)"),
        Mistake(c.cmk, "Cmk", "that is Cmk, not Cm"),
    ], c.cm)
    ok = numeric(cm, c.cm, "Cm", "", "Cm = (USL - LSL)/(6 s), s the sample standard deviation.",
                  cm_mistakes, positive="a width over a scatter")
    if not ok:
        return ok
    cmk_mistakes = _distinct([
        Mistake(up, "the upper side alone",
                 "that is the upper side (USL - mean)/(3 s) alone: Cmk takes the smaller of the two sides"),
        Mistake(low, "the lower side alone",
                 "that is the lower side (mean - LSL)/(3 s) alone: Cmk takes the smaller of the two sides"),
        Mistake(c.cmk / 2, "6 sigma in Cmk", "you divided by 6 s: Cmk divides one side by 3 s"),
        Mistake(min(usl - c.mean, c.mean - lsl) / (3 * s0), "the population sigma",
                 "that uses the population standard deviation (ddof = 0): use ddof = 1"),
        Mistake(c.cm, "Cm", "that is Cm: Cmk also counts how far the mean sits off the middle"),
    ], c.cmk)
    ok_k = numeric(cmk, c.cmk, "Cmk", "", "Cmk = min(USL - mean, mean - LSL)/(3 s).", cmk_mistakes)
    if not ok_k:
        return ok_k
    return Answer(True, f"Cm = {c.cm:.4g} and Cmk = {c.cmk:.4g} are right: the tool "
                        f"{'passes' if c.passed else 'fails'} Cm >= {c.cm_min:g}, Cmk >= {c.cmk_min:g}.")
