"""Figures with every axis labelled ``Quantity [unit]``.

Signals are SI; they are converted for display only, through the same pint
registry the loader uses (:func:`nutrunner_helpers.units.convert`).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .units import convert

__all__ = ["label", "display", "Trace", "Panel", "response_figure", "SIGNALS"]

# signal name -> (quantity, SI unit, default display unit)
SIGNALS = {
    "voltage": ("Voltage", "V", "V"),
    "current": ("Current", "A", "A"),
    "speed_motor": ("Motor speed", "rad/s", "rad/s"),
    "speed_out": ("Output speed", "rad/s", "rad/s"),
    "angle_motor": ("Motor angle", "rad", "rad"),
    "angle_out": ("Output angle", "rad", "rad"),
    "torque_transmission": ("Output torque", "N*m", "N*m"),
    "torque_screw": ("Screw torque", "N*m", "N*m"),
    "torque_joint": ("Joint torque", "N*m", "N*m"),
    "reference": ("Reference", "rad/s", "rad/s"),
    "reference_out": ("Output speed reference", "rad/s", "rad/s"),
    "acceleration": ("Angular acceleration", "rad/s^2", "rad/s^2"),
}

_PRETTY = {"N*m": "N·m", "mN*m": "mN·m", "rad/s^2": "rad/s²", "kg*m^2": "kg·m²",
           "N*m/rad": "N·m/rad", "N*m*s/rad": "N·m·s/rad", "V*s/rad": "V·s/rad", "": "-"}


def label(quantity: str, unit: str) -> str:
    """Axis label ``'Quantity [unit]'`` with a readable unit."""
    return f"{quantity} [{_PRETTY.get(unit, unit)}]"


def display(values, si_unit: str, unit: str):
    """SI values in the display unit (e.g. rad/s to rpm)."""
    if si_unit == unit:
        return np.asarray(values, dtype=float)
    return np.asarray(convert(np.asarray(values, dtype=float), si_unit, unit), dtype=float)


@dataclass
class Trace:
    """One line: a signal of a :class:`SimResult`, or a callable of it."""

    signal: str
    legend: str = ""
    style: dict = field(default_factory=dict)


@dataclass
class Panel:
    """One axes: traces sharing a quantity and unit, with optional limit lines.

    ``limits`` are ``(value_si, text)``; a trace above an upper limit (or
    below a lower one) is flagged on the figure.
    """

    traces: list
    quantity: str
    si_unit: str
    unit: str | None = None
    upper: list = field(default_factory=list)
    lower: list = field(default_factory=list)

    @property
    def shown_unit(self) -> str:
        return self.unit or self.si_unit


def response_figure(panels, time_unit: str = "ms", figsize=None, title: str | None = None,
                    dpi: float | None = None, legends: bool = True):
    """Draw empty axes for ``panels`` (stacked, shared time axis).

    Returns ``(fig, axes, lines)`` where ``lines[(i, j)]`` is trace ``j`` of
    panel ``i``; fill them with :func:`update_figure`.  The figure is kept
    lean in text (few ticks, small legends), because glyph rendering is most
    of the cost of a redraw.
    """
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    fig, axes = plt.subplots(len(panels), 1, sharex=True, squeeze=False, dpi=dpi,
                             figsize=figsize or (7.5, 2.1 * len(panels) + 0.5))
    axes = axes[:, 0]
    for ax in axes:
        ax.yaxis.set_major_locator(MaxNLocator(3))
        ax.xaxis.set_major_locator(MaxNLocator(5))
        ax.tick_params(labelsize=8)
    lines = {}
    for i, (ax, panel) in enumerate(zip(axes, panels)):
        for j, tr in enumerate(panel.traces):
            (lines[(i, j)],) = ax.plot([], [], label=tr.legend or None, **tr.style)
        for value, text in panel.upper + panel.lower:
            # limits: dashed red lines, named in the readout (not in a legend: text is
            # most of the cost of a redraw)
            ax.axhline(display(value, panel.si_unit, panel.shown_unit), color="#b42318",
                       ls="--", lw=0.9, alpha=0.7)
        ax.set_ylabel(label(panel.quantity, panel.shown_unit), fontsize=9)
        ax.grid(alpha=0.3, axis="y")
        if legends and sum(bool(tr.legend) for tr in panel.traces) > 1:
            ax.legend(loc="upper right", fontsize=7, framealpha=0.6)
    axes[-1].set_xlabel(label("Time", time_unit), fontsize=9)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig, axes, lines


def update_figure(res, panels, axes, lines, time_unit: str = "ms") -> list[str]:
    """Put the signals of ``res`` into the lines; return the limit violations."""
    t = display(res.t, "s", time_unit)
    violations = []
    for i, (ax, panel) in enumerate(zip(axes, panels)):
        for j, tr in enumerate(panel.traces):
            y = res[tr.signal] if isinstance(tr.signal, str) else tr.signal(res)
            lines[(i, j)].set_data(t, display(y, panel.si_unit, panel.shown_unit))
            for value, text in panel.upper:
                if np.max(y) > value * (1 + 1e-9):
                    violations.append(f"{SIGNALS.get(tr.signal, (tr.signal,))[0]} above {text}")
            for value, text in panel.lower:
                if np.min(y) < value - 1e-9 * max(1.0, abs(value)):
                    violations.append(f"{SIGNALS.get(tr.signal, (tr.signal,))[0]} below {text}")
        ax.relim()
        ax.autoscale_view()
    return violations
