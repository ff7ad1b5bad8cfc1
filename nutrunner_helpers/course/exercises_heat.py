"""Exercise check of notebook 17 (heat and battery); re-exported by :mod:`.checks`.

Same rules as :mod:`.exercises`: the check returns an :class:`Answer`, never
raises, and names the common mistakes.
"""
from __future__ import annotations

from ..models.winding import continuous_current_at_limit
from .core import Answer, Mistake, exercise, numeric

__all__ = ["exercise_17_derated_current", "derated_current"]


def _celsius(T: float) -> float:
    from ..loading.units import kelvin_to

    return float(kelvin_to(T, "°C"))


def derated_current(params, T_amb: float, hot_resistance: bool = True, reduction: bool = True,
                    friction: bool = True) -> float:
    """Continuous current [A] that holds the winding at its maximum at ambient ``T_amb`` [K].

    The balance is :func:`~nutrunner_helpers.models.winding.continuous_current_at_limit`; this
    function only gathers its ingredients from the data: the network with the rated
    values' ``R_th2`` reduction, the friction loss ``P_f`` at the rated speed (0 when the
    sheet prints no rated speed: the loss is then unknown and left out, as the notebook
    says).  The flags switch off one ingredient each (the common mistakes).

    Parameters
    ----------
    params : Parameters
        The loaded parameters; uses ``motor``, ``materials`` and ``tasks['heat']``.
    T_amb : float
        Ambient temperature [K].
    hot_resistance : bool, optional
        True (default): the winding's resistance at its maximum temperature; False: at the
        datasheet's reference temperature (a mistake).
    reduction : bool, optional
        True (default): ``R_th2`` with the rated values' reduction; False: as printed (a mistake).
    friction : bool, optional
        True (default): the friction loss at the rated speed heats the housing; False: left out.
    """
    from ..studies import thermal as th

    heat = params.tasks["heat"]
    net = th.network(params, heat["rated_r_th2_reduction"] if reduction else 0.0, T_amb)
    p_f = (th.rated_friction_loss(params.motor) or 0.0) if friction else 0.0
    return continuous_current_at_limit(net, p_f, hot_resistance)


@exercise("17_heat_battery")
def exercise_17_derated_current(params, answer) -> Answer:
    """17: the continuous current [A] that keeps the winding at its maximum in a hot workshop.

    Named mistakes: the resistance at the sheet's 22 °C instead of the hot
    winding's, R_th2 as printed (without the sheet's reduction), the friction
    loss left out (only for a sheet that prints a rated speed), and the ambient
    left at the datasheet's 22 °C.

    Parameters
    ----------
    params : Parameters
        The loaded parameters; the check computes its own answer from them.
    answer : float
        The continuous current [A]; ``None`` while not answered yet.

    Returns
    -------
    Answer
        Truthy when the answer passes, with a one-line message; "NOT ANSWERED YET" for ``None``.
    """
    from ..studies import thermal as th

    m, heat = params.motor, params.tasks["heat"]
    T_hot = heat["exercise_ambient_temperature"]
    t_amb, t_max = _celsius(m.T_amb), _celsius(m.T_w_max)
    expected = derated_current(params, T_hot)
    mistakes = [
        Mistake(derated_current(params, T_hot, hot_resistance=False), "the cold resistance",
                 f"you used the winding's resistance at {t_amb:g} °C: at the limit the winding is at {t_max:g} °C, "
                 "and copper's resistance grows by alpha per kelvin"),
        Mistake(derated_current(params, T_hot, reduction=False), "R_th2 as printed",
                 f"you used R_th2 as printed: the rated values, and this exercise, reduce it by "
                 f"{100 * heat['rated_r_th2_reduction']:g} %"),
    ]
    if th.rated_friction_loss(m) is not None:
        mistakes.append(Mistake(derated_current(params, T_hot, friction=False), "no friction loss",
                                 "you left out the friction loss at the rated speed, which heats the housing"))
    mistakes.append(Mistake(derated_current(params, m.T_amb), f"the {t_amb:g} °C ambient",
                             f"that is the current at the datasheet's {t_amb:g} °C: the workshop is hotter"))
    return numeric(answer, expected, "continuous current", "A",
                    "set T_w = T_max in the steady state of the two resistances in series: "
                    "I² R(T_max) (R_th1 + R_th2) + P_f R_th2 = T_max − T_amb.", mistakes,
                    positive="a current that heats")
