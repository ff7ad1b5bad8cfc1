"""The exercise check of notebook 15 (the bolted joint by VDI 2230).

Same rules as :mod:`nutrunner_helpers.exercises`: the check returns an
:class:`~nutrunner_helpers.exercises.Answer`, never raises, and names the
common wrong answers when an answer matches one.
"""
from __future__ import annotations

import math

from . import vdi2230 as V
from .exercises import Answer, _guard, _missing, _Mistake, _numeric

__all__ = ["exercise_15_torque"]


def _mistakes(bolt, mu: float, nu: float) -> list:
    """The common wrong answers for the torque that keeps ``nu`` at ``mu`` [N m]."""
    t, g = bolt.thread, bolt.grade
    K = V.torque_factor(t, mu, mu)
    F_zul = float(V.preload_at_yield(t, g, mu, nu))
    no_head = V.VDI_PITCH * t.P + V.VDI_THREAD * t.d2 * mu
    A_N = math.pi * t.d ** 2 / 4.0
    torsion_free = nu * g.R_p02 * t.A_s
    return [
        _Mistake(F_zul * no_head, "no head friction",
                 "you left out the friction under the head (or nut), mu_K D_Km/2: it takes about"
                 " half the torque"),
        _Mistake(torsion_free * K, "F/A without torsion",
                 "that preload fills nu R_p0.2 with tension alone (F = nu R_p0.2 A_s): the thread"
                 " torsion also loads the bolt, so F_Mzul is lower"),
        _Mistake(nu * g.R_p02 * A_N * K, "nominal area",
                 "that uses the nominal area pi d^2/4 and no torsion: the bolt fails in the thread,"
                 " on the stress area A_s, under tension and torsion"),
        _Mistake(float(V.preload_elastic_limit(t, g, mu, nu)) * K, "full elastic torsion",
                 "that takes the full elastic torsion (the 1986 tables' rule); VDI 2230 (2003, 2015)"
                 " takes three quarters of it, the F_Mzul formula"),
        _Mistake(float(V.preload_at_yield(t, g, mu, 1.0)) * K, "nu = 1",
                 f"that is the torque at yield (nu = 1): keep nu = {nu:g}"),
    ]


@_guard
def exercise_15_torque(bolt, mu, answer) -> Answer:
    """15: the tightening torque [N m] that keeps ``nu`` (the data's 0.9) at mu_G = mu_K = ``mu``.

    Parameters
    ----------
    bolt : BoltParams
        From :func:`nutrunner_helpers.parameters.load_bolt`.
    mu : float
        Friction in the thread and under the head [-], in [0, 1).
    answer : float
        The student's torque [N m].

    Named mistakes: the head friction left out, F/A without torsion, the
    nominal area, the full elastic torsion of the 1986 tables, nu = 1, and
    the unit slips (N mm, ...).
    """
    miss = _missing(mu, "μ")
    if miss is not None:
        return miss
    mu = float(mu)
    if not 0 <= mu < 1:
        return Answer(False, f"μ = {mu:g} is not a friction coefficient: use 0 <= μ < 1 (0.08-0.16 for"
                             " oiled steel bolts); a friction angle in degrees is not μ.")
    if mu > 0.5:
        return Answer(False, f"μ = {mu:g} is no friction of a bolted joint (0.08-0.16 oiled, about 0.3"
                             " dry): did you type an angle in degrees?")
    nu = bolt.nu
    expected = float(V.tightening_torque(bolt.thread, bolt.grade, mu, mu, nu))
    return _numeric(answer, expected, f"M_A (ν = {nu:g}, μ = {mu:g})", "N·m",
                    "M_A = F_Mzul (0.16 P + 0.58 d_2 μ_G + μ_K D_Km/2), with F_Mzul from"
                    " vdi2230.preload_at_yield(thread, grade, μ_G, ν)",
                    mistakes=_mistakes(bolt, mu, nu), positive="a tightening torque turns forward")
