"""The winding's steady heat balance: the continuous current it carries at its maximum temperature.

A two-resistance path (winding to housing ``R_th1``, housing to ambient ``R_th2``)
with the copper resistance growing with temperature, ``R(T) = R_0 (1 + alpha (T - T_0))``.
The network object is :class:`~nutrunner_helpers.studies.thermal.ThermalNetwork`
(read here by its fields only: this module imports nothing above models).
"""
from __future__ import annotations

import math

__all__ = ["continuous_current_at_limit"]


def continuous_current_at_limit(net, friction_loss: float = 0.0, hot_resistance: bool = True) -> float:
    """Continuous current [A] that holds the winding at ``net.T_max`` at ambient ``net.T_amb``.

    In steady state the whole loss crosses ``R_th2`` and the copper loss also ``R_th1``;
    with ``R(T)`` the balance at ``T_w = T_max`` reads::

        I^2 R(T_max) (R_th1 + R_th2) + P_f R_th2 = T_max - T_amb

    Parameters
    ----------
    net : ThermalNetwork
        Uses ``R1``, ``R2`` [K/W], ``R0`` [ohm], ``T_amb``, ``T_max`` [K] and ``resistance(T)`` [ohm].
    friction_loss : float
        Loss heating the housing ``P_f`` [W].
    hot_resistance : bool
        The winding's resistance at ``T_max`` (True) or at its reference temperature, ``R0``.

    Returns
    -------
    float
        The current [A]; 0 when the friction loss alone reaches the maximum.
    """
    r = float(net.resistance(net.T_max)) if hot_resistance else net.R0
    head = net.T_max - net.T_amb - friction_loss * net.R2
    return math.sqrt(head / (r * (net.R1 + net.R2))) if head > 0 else 0.0
