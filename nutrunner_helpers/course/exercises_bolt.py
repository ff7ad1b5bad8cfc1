"""The exercise check of notebook 15 (the bolted joint by VDI 2230).

Same rules as :mod:`nutrunner_helpers.course.exercises`: the check returns an
:class:`~nutrunner_helpers.course.core.Answer`, never raises, and names the
common wrong answers when an answer matches one.
"""
from __future__ import annotations

import math

from ..models import vdi2230 as V
from .core import Answer, Mistake, exercise, first_missing, numeric

__all__ = ["exercise_15_torque"]


def _mistakes(bolt, mu_G: float, mu_K: float, nu: float) -> list:
    """The common wrong answers for the torque that keeps ``nu`` [N m]."""
    t, g = bolt.thread, bolt.grade
    K = V.torque_factor(t, mu_G, mu_K)
    F_zul = float(V.preload_at_yield(t, g, mu_G, nu))
    A_N = math.pi * t.d ** 2 / 4.0
    out = [
        Mistake(F_zul * V.torque_factor(t, mu_G, 0.0), "no head friction",
                 "you left out the friction under the head (or nut), mu_K D_Km/2: it takes about"
                 " half the torque"),
        Mistake(nu * g.R_p02 * t.A_s * K, "F/A without torsion",
                 "that preload fills nu R_p0.2 with tension alone (F = nu R_p0.2 A_s): the thread"
                 " torsion also loads the bolt, so F_Mzul is lower"),
        Mistake(nu * g.R_p02 * A_N * K, "nominal area",
                 "that uses the nominal area pi d^2/4 and no torsion: the bolt fails in the thread,"
                 " on the stress area A_s, under tension and torsion"),
        Mistake(float(V.preload_elastic_limit(t, g, mu_G, nu)) * K, "full elastic torsion",
                 "that takes the full elastic torsion (the 1986 tables' rule); VDI 2230 (2003, 2015)"
                 " takes three quarters of it, the F_Mzul formula"),
        Mistake(float(V.preload_at_yield(t, g, mu_G, 1.0)) * K, "nu = 1",
                 f"that is the torque at yield (nu = 1): keep nu = {nu:g}"),
    ]
    if mu_G != mu_K:
        out += [
            Mistake(float(V.preload_at_yield(t, g, mu_K, nu)) * V.torque_factor(t, mu_K, mu_G),
                     "mu_G and mu_K swapped", "you swapped the two frictions: mu_G is in the thread"
                     " (and in F_Mzul), mu_K under the head"),
            Mistake(F_zul * V.torque_factor(t, mu_G, mu_G), "mu_G for both",
                     "you used the thread friction under the head too"),
            Mistake(float(V.preload_at_yield(t, g, mu_K, nu)) * V.torque_factor(t, mu_K, mu_K),
                     "mu_K for both", "you used the head friction in the thread too"),
        ]
    return out


@exercise("15_bolted_joint", context="bolt")
def exercise_15_torque(bolt, mu_G, mu_K, answer) -> Answer:
    """15: the tightening torque [N m] that brings the preload to F_Mzul at the data's ``nu``.

    Parameters
    ----------
    bolt : BoltParams
        From :func:`nutrunner_helpers.loading.parameters.load_bolt`.
    mu_G, mu_K : float
        Friction in the thread and under the head [-], each in [0, 0.5].
    answer : float
        The student's torque [N m].

    Named mistakes: the head friction left out, F/A without torsion, the
    nominal area, the full elastic torsion of the 1986 tables, nu = 1, the
    two frictions swapped or one used for both, and the unit slips (N mm, ...).
    """
    miss = first_missing(mu_G, mu_K, names=("μ_G", "μ_K"))
    if miss is not None:
        return miss
    mu_G, mu_K = float(mu_G), float(mu_K)
    for name, mu in (("μ_G", mu_G), ("μ_K", mu_K)):
        if not 0 <= mu <= 0.5:
            return Answer(False, f"{name} = {mu:g} is no friction coefficient of a bolted joint: use"
                                 " 0 <= μ <= 0.5 (0.08-0.16 oiled, about 0.3 dry); a friction angle in"
                                 " degrees is not μ.")
    nu = bolt.nu
    expected = float(V.tightening_torque(bolt.thread, bolt.grade, mu_G, mu_K, nu))
    return numeric(answer, expected, f"M_A (ν = {nu:g}, μ_G = {mu_G:g}, μ_K = {mu_K:g})", "N·m",
                    "M_A = F_Mzul(μ_G) K with K = 0.16 P + 0.58 d_2 μ_G + μ_K D_Km/2, and F_Mzul"
                    " from vdi2230.preload_at_yield(thread, grade, μ_G, ν)",
                    mistakes=_mistakes(bolt, mu_G, mu_K, nu), positive="a tightening torque turns forward")
