"""PI control with output saturation, anti-windup and a reference prefilter.

The controller acts on the measured speed ``y`` (the motor speed: the sensor
sits on the motor side, sections 3, 7 and 9)::

    e      = K_pf r - y
    u      = K_p e + x_i
    u_sat  = min(max(u, u_min), u_max)
    x_i'   = K_i e + (u_sat - u) / T_t        (back-calculation anti-windup)

``x_i`` is the integral part in volts.  Back-calculation is continuous in the
state, so a stiff solver does not chatter at the saturation limit (unlike
conditional integration, which can chatter at the limit).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

__all__ = ["PIController", "Reference"]


@dataclass(frozen=True)
class PIController:
    """PI gains and limits.

    Parameters
    ----------
    kp : float
        Proportional gain [V s/rad].
    ki : float
        Integral gain [V/rad]; 0 makes a P controller.
    u_min, u_max : float
        Output limits [V]; the tasks take them from ``data/tasks.yaml``
        (default: no saturation).
    prefilter : float
        Reference gain ``K_pf`` [-].
    tracking_time : float, optional
        Back-calculation time constant ``T_t`` [s]; default ``kp/ki``
        (the integral time), or 10 ms when ``kp`` is 0.
    """

    kp: float
    ki: float = 0.0
    u_min: float = -math.inf
    u_max: float = math.inf
    prefilter: float = 1.0
    tracking_time: float | None = None

    def __post_init__(self):
        for name in ("kp", "ki", "u_min", "u_max", "prefilter"):
            value = getattr(self, name)
            if name not in ("u_min", "u_max") and not np.isfinite(value):
                raise ValueError(f"PIController: {name} must be finite, got {value!r}")
        if self.kp < 0 or self.ki < 0:
            raise ValueError(f"PIController: gains must not be negative (kp={self.kp}, ki={self.ki})")
        if not self.u_max > self.u_min:
            raise ValueError(f"PIController: u_max ({self.u_max} V) must exceed u_min ({self.u_min} V)")

    @property
    def integrating(self) -> bool:
        return self.ki > 0.0

    @property
    def t_track(self) -> float:
        """Back-calculation time constant [s]."""
        if self.tracking_time is not None:
            return float(self.tracking_time)
        if self.ki > 0 and self.kp > 0:
            return self.kp / self.ki
        return 1e-2

    def with_gains(self, **changes) -> "PIController":
        """A copy with some fields changed (e.g. ``kp=0.3``)."""
        return replace(self, **changes)


@dataclass(frozen=True)
class Reference:
    """A piecewise-linear reference ``r(t)`` through ``(times[k], values[k])``.

    Before the first point it holds the first value, after the last point
    the last value.  A constant reference is ``Reference.constant(value)``.
    """

    times: tuple
    values: tuple

    def __post_init__(self):
        t = np.asarray(self.times, dtype=float)
        if t.ndim != 1 or len(t) != len(self.values) or len(t) < 1:
            raise ValueError("Reference: times and values need the same length, at least 1")
        if np.any(np.diff(t) <= 0):
            raise ValueError("Reference: times must increase strictly")

    @classmethod
    def constant(cls, value: float) -> "Reference":
        return cls((0.0,), (float(value),))

    def scaled(self, factor: float) -> "Reference":
        """The same profile times ``factor`` (e.g. output speed to motor speed).

        Parameters
        ----------
        factor : float
            The factor on every value [the unit of the new values over the old, e.g. [-]
            for a gear ratio].
        """
        return Reference(tuple(self.times), tuple(factor * v for v in self.values))

    def __call__(self, t):
        return np.interp(t, self.times, self.values)

    def breakpoints(self) -> np.ndarray:
        return np.asarray(self.times, dtype=float)

    def affine_at(self, t: float) -> tuple[float, float]:
        """``(a, b)`` with ``r = a + b t`` on the piece that starts at or after ``t``.

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        tuple of float
            ``(a, b)``: offset [the reference's unit] and slope [its unit per second]; ``b = 0`` before the
            first point and from the last point on.
        """
        times = np.asarray(self.times, dtype=float)
        vals = np.asarray(self.values, dtype=float)
        k = np.searchsorted(times, t, side="right") - 1
        if k < 0 or k >= len(times) - 1:
            return float(vals[0] if k < 0 else vals[-1]), 0.0
        b = (vals[k + 1] - vals[k]) / (times[k + 1] - times[k])
        return float(vals[k] - b * times[k]), float(b)
