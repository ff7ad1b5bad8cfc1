"""The tool's battery pack: open-circuit voltage, internal resistance, energy (notebook 17).

A series string of ``N_s`` cells is modelled as a voltage source that
depends on the state of charge ``s`` (the open-circuit voltage OCV(s), linear
between the points of the cell table of ``data/battery.yaml``) behind one
resistance ``R_i = N_s R_cell + R_connections``::

    U = OCV(s) - R_i i_b,        s' = -i_b / Q

with the capacity ``Q`` [A s].  The energy the cells give up (chemical) is
what reaches the terminals plus the pack's own loss::

    Q int OCV ds  =  int U i_b dt  +  R_i int i_b^2 dt

Between the motor and the pack sits the PWM stage, taken as ideal (no loss):
at full duty the battery current is the motor current; below full duty it is
set by the power balance ``U i_b = u i`` (``u`` the motor voltage), i.e.
``i_b = (OCV - sqrt(OCV^2 - 4 R_i u i)) / (2 R_i)`` (:func:`battery_current`).

**The pack follows the motor.** ``data/battery.yaml`` describes the report's
24 V pack for its 24 V winding (``cells_in_series`` cells).  The supply is the
selected winding's nominal voltage (``tasks.yaml`` ``limits.voltage_max``), so
another winding gets the same cells, as many in series as keep the report's
cells per volt: ``N_s = round(N_s,24V * U_supply / 24 V)`` (:func:`cells_in_series`),
with the same capacity (:func:`supply_battery` gives eq. (55) that pack's
nominal voltage and charge).  For the report's motor nothing changes.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

__all__ = ["Pack", "cells_in_series", "supply_battery", "pack", "ocv", "ocv_energy", "state_of_charge_at", "battery_current",
           "terminal_voltage", "discharge"]


@dataclass(frozen=True)
class Pack:
    """A battery pack in SI.

    Attributes
    ----------
    soc : ndarray
        State of charge of the table points [-], rising.
    ocv : ndarray
        Open-circuit voltage of the pack at those points [V].
    resistance : float
        Internal resistance [ohm].
    capacity : float
        Charge from full to empty [A s].
    cutoff : float
        Discharge cut-off voltage of the pack [V].
    """

    soc: np.ndarray
    ocv: np.ndarray
    resistance: float
    capacity: float
    cutoff: float

    def with_resistance(self, resistance: float) -> "Pack":
        """The same pack with another internal resistance [ohm].

        Parameters
        ----------
        resistance : float
            Internal resistance of the pack [ohm], >= 0.
        """
        if not resistance >= 0.0:
            raise ValueError(f"Pack: the internal resistance must not be negative, got {resistance!r}")
        return replace(self, resistance=float(resistance))

    @property
    def soc_cutoff(self) -> float:
        """State of charge [-] at which the open-circuit voltage reaches the cut-off."""
        return state_of_charge_at(self, self.cutoff)


def cells_in_series(params) -> int:
    """Cells in series [-] of the pack for the selected motor's supply.

    ``data/battery.yaml``'s ``cells_in_series`` belongs to its nominal
    ``voltage``; the supply is ``tasks.yaml`` ``limits.voltage_max`` (the
    winding's nominal voltage), and the count scales with it, rounded to whole
    cells (at least one).

    Parameters
    ----------
    params : Parameters
        The workbook's parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); uses
        ``battery`` and ``tasks['limits']['voltage_max']`` [V].
    """
    b = params.battery
    u_supply = params.tasks["limits"]["voltage_max"]
    return max(1, int(round(b.cells_in_series * u_supply / b.voltage)))


def supply_battery(params):
    """``params.battery`` with the voltage of the supply that follows the motor [V].

    The report's eq. (55) counts ``U C`` of a pack of the motor's own voltage:
    ``U`` is ``tasks.yaml`` ``limits.voltage_max``, the capacity stays the
    pack's (the same cells, one string).

    Parameters
    ----------
    params : Parameters
        The workbook's parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); uses
        ``battery`` and ``tasks['limits']['voltage_max']`` [V].

    Returns
    -------
    BatteryParams
        A copy with ``voltage`` [V] the supply's; every other field as read.
    """
    return replace(params.battery, voltage=float(params.tasks["limits"]["voltage_max"]))


def pack(params, resistance: float | None = None) -> Pack:
    """The pack for the selected motor: the cells of ``data/battery.yaml``, their table and resistances.

    ``N_s`` = :func:`cells_in_series` (the pack follows the motor's supply).
    ``resistance`` [ohm] overrides the internal resistance (default:
    ``N_s R_cell + R_connections``).

    Parameters
    ----------
    params : Parameters
        The workbook's parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`); uses
        ``battery`` and ``tasks['limits']['voltage_max']`` [V].
    resistance : float, optional
        Internal resistance of the pack [ohm] (default ``None``: from the cells).
    """
    b = params.battery
    ns = cells_in_series(params)
    r = ns * b.cell_resistance + b.pack_resistance if resistance is None else float(resistance)
    return Pack(soc=np.asarray(b.ocv_soc, float), ocv=ns * np.asarray(b.ocv_cell_voltage, float),
                resistance=r, capacity=b.capacity, cutoff=ns * b.cell_cutoff_voltage)


def ocv(p: Pack, s):
    """Open-circuit voltage [V] at state of charge ``s`` [-] (linear between the table
    points, held flat beyond its ends).

    Parameters
    ----------
    p : Pack
        The pack (:func:`pack`).
    s : float or array_like
        State of charge [-] (0 empty, 1 full).
    """
    return np.interp(s, p.soc, p.ocv)


def _antiderivative(p: Pack, s) -> np.ndarray:
    """``F(s) = int_0^s OCV ds'`` [V], exact for the piecewise-linear table."""
    s = np.atleast_1d(np.asarray(s, float))
    x = np.concatenate([[0.0], p.soc, [max(1.0, float(p.soc[-1]))]])
    y = ocv(p, x)
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(x))])
    k = np.clip(np.searchsorted(x, s, side="right") - 1, 0, len(x) - 2)
    return cum[k] + 0.5 * (y[k] + ocv(p, s)) * (s - x[k])


def ocv_energy(p: Pack, s_from: float, s_to: float) -> float:
    """Chemical energy [J] given up from state of charge ``s_from`` down to ``s_to``:
    ``Q int_{s_to}^{s_from} OCV ds``, exact.

    Parameters
    ----------
    p : Pack
        The pack (:func:`pack`).
    s_from : float
        State of charge at the start [-].
    s_to : float
        State of charge at the end [-] (below ``s_from`` for a discharge).
    """
    F = _antiderivative(p, [s_from, s_to])
    return float(p.capacity * (F[0] - F[1]))


def state_of_charge_at(p: Pack, voltage: float) -> float:
    """State of charge [-] at which the open-circuit voltage equals ``voltage`` [V].

    Parameters
    ----------
    p : Pack
        The pack (:func:`pack`).
    voltage : float
        Open-circuit voltage of the pack [V].
    """
    if voltage <= p.ocv[0]:
        return float(p.soc[0]) if voltage == p.ocv[0] else 0.0
    if voltage >= p.ocv[-1]:
        return float(p.soc[-1])
    return float(np.interp(voltage, p.ocv, p.soc))


def battery_current(p: Pack, u_ocv: float, power) -> np.ndarray:
    """Battery current [A] that delivers ``power`` [W] at the terminals, ``U i_b = power``.

    The smaller root of ``R_i i_b^2 - OCV i_b + power = 0`` (the larger one
    lies beyond the pack's maximum power ``OCV^2 / (4 R_i)``, where it
    returns nan).  Negative power (braking) charges the pack.

    Parameters
    ----------
    p : Pack
        The pack (:func:`pack`).
    u_ocv : float
        Open-circuit voltage of the pack [V] (:func:`ocv`).
    power : float or array_like
        Power drawn at the terminals [W]; negative: charging.

    Returns
    -------
    ndarray
        The current [A], shaped as ``power``; nan above the pack's maximum power.
    """
    power = np.asarray(power, float)
    if p.resistance == 0.0:
        return power / u_ocv
    disc = u_ocv * u_ocv - 4.0 * p.resistance * power
    with np.errstate(invalid="ignore"):
        root = np.sqrt(np.where(disc >= 0.0, disc, np.nan))
    # (OCV - root) / (2 R) written without the cancellation at small power
    return 2.0 * power / (u_ocv + root)


def terminal_voltage(p: Pack, u_ocv, i_b):
    """Terminal voltage [V] ``OCV - R_i i_b``.

    Parameters
    ----------
    p : Pack
        The pack (:func:`pack`).
    u_ocv : float or array_like
        Open-circuit voltage of the pack [V] (:func:`ocv`).
    i_b : float or array_like
        Battery current [A], positive when discharging.
    """
    return u_ocv - p.resistance * np.asarray(i_b, float)


def discharge(p: Pack, soc0: float, t, i_b) -> dict:
    """Draw a piecewise-constant current from the pack and account for the energy.

    Parameters
    ----------
    p : Pack
    soc0 : float
        State of charge at ``t[0]`` [-].
    t : array (K+1,)
        Instants [s], rising.
    i_b : array (K,)
        Battery current on each interval ``[t_k, t_k+1)`` [A].

    Returns
    -------
    dict
        ``soc`` (K+1,), and the energies [J]: ``chemical`` (from the change of
        the state of charge, ``Q int OCV ds``), ``terminal`` (``int U i_b dt``,
        integrated in time: every interval is cut where the state of charge
        crosses a table point, and ``OCV`` is linear in time on each part,
        so the midpoint rule is exact), ``loss`` (``R_i int i_b^2 dt``) and
        ``residual`` = ``chemical - terminal - loss``.
    """
    t = np.asarray(t, float)
    i_b = np.asarray(i_b, float)
    if t.ndim != 1 or i_b.shape != (len(t) - 1,) or np.any(np.diff(t) <= 0):
        raise ValueError("discharge: t must rise and give one interval per current value")
    dt = np.diff(t)
    soc = soc0 - np.concatenate([[0.0], np.cumsum(i_b * dt)]) / p.capacity
    terminal = 0.0
    for k in range(len(dt)):
        a, b = soc[k], soc[k + 1]
        lo, hi = min(a, b), max(a, b)
        cuts = p.soc[(p.soc > lo) & (p.soc < hi)]
        pts = np.concatenate([[a], cuts if b > a else cuts[::-1], [b]]) if a != b else np.array([a, b])
        if a == b:
            terminal += float(ocv(p, a)) * i_b[k] * dt[k]
        else:
            frac = np.diff(pts) / (b - a)            # share of the interval in each part
            mid = 0.5 * (pts[1:] + pts[:-1])
            terminal += float(np.sum(ocv(p, mid) * frac)) * i_b[k] * dt[k]
        terminal -= p.resistance * i_b[k] ** 2 * dt[k]
    loss = float(p.resistance * np.sum(i_b ** 2 * dt))
    chemical = ocv_energy(p, soc0, float(soc[-1]))
    return {"soc": soc, "chemical": chemical, "terminal": float(terminal), "loss": loss,
            "residual": chemical - float(terminal) - loss}
