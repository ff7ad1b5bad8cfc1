"""Monte-Carlo capability of the tool, and three tightening strategies on the same random joints.

The random inputs of one tightening are a :class:`Draw`: the thread and head
friction ``mu_G``, ``mu_K`` [-] (normal, truncated to their class, from
``data/capability.yaml``), the shut-off delay ``delay`` [s] (uniform) and the
transducer's gain ``gain`` [-] (measured torque = gain x true torque, normal
about 1).  :func:`draw` makes ``n`` of them from one integer seed with
numpy's ``Generator``: each quantity has its own stream
(``SeedSequence(seed).spawn``), so the same seed gives the same draws, and
the first ``k`` draws of ``n`` are the ``k`` draws of a shorter run.

:func:`run` calls a ``run_one(draw) -> dict`` for each draw and stacks the
results into arrays.  ``run_one`` is any model of one tightening: the exact
solver (:func:`tightening_run_one`), or the rigid-drive closed form
(:func:`closed_form_run_one`) that the tests use as a second route.

The statistics are the sample's: mean, standard deviation with ``ddof = 1``
(the sample standard deviation, an estimate of the tool's sigma from N
tightenings), the 6 sigma scatter, ``Cm = (USL - LSL)/(6 s)`` and
``Cmk = min(USL - mean, mean - LSL)/(3 s)`` (:func:`capability`), and for the
preload the tightening factor ``alpha_A = F_max/F_min`` of the sample
(:func:`tightening_factor`).

Nothing here reads the clock; a ``progress`` callback, if given, is told
after each tightening and decides nothing.
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Callable, Mapping

import numpy as np
from scipy.special import ndtr, ndtri

__all__ = ["Draw", "Draws", "draw", "run", "Capability", "capability", "tightening_factor",
           "fraction_below", "mean_shift", "closed_form_run_one", "check_count", "check_seed"]

#: Most tightenings one study may run (a guard against a typo such as 10**9).
N_MAX = 100_000


# -- arguments -------------------------------------------------------------------
def check_count(n, what: str = "n", least: int = 2) -> int:
    """``n`` as an int, or ValueError (one line) if it is not a whole number in ``[least, N_MAX]``."""
    if isinstance(n, (bool, np.bool_)) or not isinstance(n, numbers.Integral):
        if isinstance(n, numbers.Real) and not isinstance(n, (bool, np.bool_)) and float(n).is_integer():
            n = int(n)
        else:
            raise ValueError(f"{what} must be a whole number of tightenings, got {n!r}")
    n = int(n)
    if not least <= n <= N_MAX:
        why = (f"at least {least} (a standard deviation needs two values)" if n < least
               else f"at most {N_MAX}")
        raise ValueError(f"{what} must be {why}, got {n}")
    return n


def check_seed(seed) -> int:
    """``seed`` as a non-negative int, or ValueError (one line)."""
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, numbers.Integral):
        raise ValueError(f"seed must be a whole number (e.g. 1), got {seed!r}")
    if seed < 0:
        raise ValueError(f"seed must not be negative, got {seed}")
    return int(seed)


# -- the random inputs -------------------------------------------------------------
@dataclass(frozen=True)
class Draw:
    """The random inputs of one tightening: ``index``, ``mu_G``, ``mu_K`` [-],
    ``delay`` [s] (shut-off delay), ``gain`` [-] (transducer: measured/true torque)."""

    index: int
    mu_G: float
    mu_K: float
    delay: float
    gain: float


@dataclass(frozen=True)
class Draws:
    """``n`` draws as arrays (``mu_G``, ``mu_K``, ``delay``, ``gain``) and the ``seed``."""

    seed: int
    mu_G: np.ndarray
    mu_K: np.ndarray
    delay: np.ndarray
    gain: np.ndarray

    def __len__(self) -> int:
        return len(self.mu_G)

    def __getitem__(self, k: int) -> Draw:
        return Draw(int(k), float(self.mu_G[k]), float(self.mu_K[k]), float(self.delay[k]),
                    float(self.gain[k]))

    def __iter__(self):
        return (self[k] for k in range(len(self)))

    def nominal(self, cap) -> Draw:
        """The draw at the nominal values: mean frictions, mid delay, gain 1."""
        fr, tool = cap.friction, cap.tool
        return Draw(-1, fr["thread_mean"], fr["head_mean"],
                    0.5 * (tool["delay_min"] + tool["delay_max"]), 1.0)


def _truncated_normal(gen: np.random.Generator, mean: float, std: float, lo: float, hi: float,
                      n: int) -> np.ndarray:
    """``n`` normal draws truncated to ``[lo, hi]``, by the inverse CDF (one uniform per draw)."""
    a, b = ndtr((lo - mean) / std), ndtr((hi - mean) / std)
    u = gen.uniform(a, b, n)
    return np.clip(mean + std * ndtri(u), lo, hi)


def draw(cap, n: int, seed: int) -> Draws:
    """``n`` random tightening inputs from the distributions of ``cap`` (a CapabilityParams).

    Parameters
    ----------
    cap : CapabilityParams
        ``data/capability.yaml``, loaded.
    n : int
        Number of draws, at least 2.
    seed : int
        Non-negative; the same seed gives the same draws.
    """
    n, seed = check_count(n), check_seed(seed)
    g_mu_G, g_mu_K, g_delay, g_gain = (np.random.default_rng(s)
                                       for s in np.random.SeedSequence(seed).spawn(4))
    fr, tool = cap.friction, cap.tool
    return Draws(
        seed=seed,
        mu_G=_truncated_normal(g_mu_G, fr["thread_mean"], fr["thread_std"], fr["thread_min"],
                               fr["thread_max"], n),
        mu_K=_truncated_normal(g_mu_K, fr["head_mean"], fr["head_std"], fr["head_min"],
                               fr["head_max"], n),
        delay=g_delay.uniform(tool["delay_min"], tool["delay_max"], n),
        gain=1.0 + tool["transducer_std"] * g_gain.standard_normal(n),
    )


def run(run_one: Callable[[Draw], Mapping], draws: Draws,
        progress: Callable[[int], None] | None = None) -> dict[str, np.ndarray]:
    """Run ``run_one`` on every draw; the results stacked, one array per key.

    ``run_one(draw)`` returns a mapping of numbers (or bools, or text); every
    call must return the same keys.  ``progress(1)`` is called after each
    tightening.  The draws' own arrays are added as ``mu_G``, ``mu_K``,
    ``delay``, ``gain``.
    """
    rows = []
    for d in draws:
        rows.append(dict(run_one(d)))
        if progress is not None:
            progress(1)
    if not rows:
        raise ValueError("no draws to run")
    keys = list(rows[0])
    for k, row in enumerate(rows):
        if list(row) != keys:
            raise ValueError(f"run_one returned the keys {sorted(row)} for draw {k}, but {sorted(keys)}"
                             " for draw 0")
    out = {key: np.array([row[key] for row in rows]) for key in keys}
    for name in ("mu_G", "mu_K", "delay", "gain"):
        out.setdefault(name, getattr(draws, name).copy())
    return out


# -- statistics ----------------------------------------------------------------------
@dataclass(frozen=True)
class Capability:
    """Sample statistics of one torque (or preload) sample against its tolerance.

    ``n``; ``mean``, ``std`` (sample, ddof = 1), ``six_sigma`` = 6 std, in the
    sample's unit; ``lsl``, ``usl`` the limits; ``cm``, ``cmk``; ``cm_min``,
    ``cmk_min`` the required values.  ``passed`` is ``cm >= cm_min and cmk >= cmk_min``.
    """

    n: int
    mean: float
    std: float
    six_sigma: float
    lsl: float
    usl: float
    cm: float
    cmk: float
    cm_min: float
    cmk_min: float

    @property
    def passed(self) -> bool:
        return self.cm >= self.cm_min and self.cmk >= self.cmk_min

    @property
    def verdict(self) -> str:
        return "pass" if self.passed else "fail"

    def to_dict(self) -> dict:
        out = {k: getattr(self, k) for k in ("n", "mean", "std", "six_sigma", "lsl", "usl", "cm", "cmk",
                                             "cm_min", "cmk_min")}
        out["passed"], out["verdict"] = self.passed, self.verdict
        return out


def _sample(x, what: str) -> np.ndarray:
    a = np.asarray(x, dtype=float).ravel()
    if a.size < 2:
        raise ValueError(f"{what}: needs at least two values for a standard deviation, got {a.size}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{what}: {int(np.sum(~np.isfinite(a)))} of {a.size} values are not finite")
    return a


def capability(x, lsl: float, usl: float, cm_min: float = 1.67, cmk_min: float = 1.33,
               what: str = "sample") -> Capability:
    """Cm = (USL - LSL)/(6 s) and Cmk = min(USL - mean, mean - LSL)/(3 s) of the sample ``x``.

    ``s`` is the sample standard deviation (ddof = 1).  A sample with no
    scatter (s = 0) has no finite Cm: ValueError, as for fewer than two or
    non-finite values, or ``lsl >= usl``.
    """
    a = _sample(x, what)
    lsl, usl = float(lsl), float(usl)
    if not (math.isfinite(lsl) and math.isfinite(usl) and lsl < usl):
        raise ValueError(f"{what}: the lower limit {lsl:g} must be below the upper limit {usl:g}")
    mean, std = float(np.mean(a)), float(np.std(a, ddof=1))
    if not std > 0:
        raise ValueError(f"{what}: all {a.size} values are equal (no scatter), so Cm and Cmk are not finite")
    return Capability(n=int(a.size), mean=mean, std=std, six_sigma=6.0 * std, lsl=lsl, usl=usl,
                      cm=(usl - lsl) / (6.0 * std), cmk=min(usl - mean, mean - lsl) / (3.0 * std),
                      cm_min=float(cm_min), cmk_min=float(cmk_min))


def tightening_factor(preload) -> float:
    """alpha_A = F_max/F_min of a preload sample [N] (every value must be positive)."""
    a = _sample(preload, "preload")
    if not np.all(a > 0):
        raise ValueError(f"preload: {int(np.sum(a <= 0))} values are not positive; alpha_A = F_max/F_min"
                         " needs a clamp load in every bolt")
    return float(np.max(a) / np.min(a))


def fraction_below(x, limit: float) -> float:
    """Share of the sample below ``limit`` (0..1)."""
    a = _sample(x, "sample")
    return float(np.mean(a < limit))


def mean_shift(a: Capability, b: Capability) -> float:
    """Mean of ``a`` minus mean of ``b`` (e.g. hard joint minus soft joint), in their unit."""
    return a.mean - b.mean


# -- a closed form of one tightening (a second route for the tests) --------------------
def closed_form_run_one(target: float, rate: float, speed: float) -> Callable[[Draw], dict]:
    """One torque-controlled tightening of a rigid drive on a linear joint, in closed form.

    The drive turns the joint at the constant output ``speed`` [rad/s]; the
    torque rises at ``rate`` [N m/rad].  The transducer reads ``gain`` x the
    true torque, so the tool sees the ``target`` [N m] when the true torque is
    ``target/gain``; the drive stops dead ``delay`` later, when the torque has
    risen by ``rate * speed * delay``::

        T_final = target/gain + rate * speed * delay

    (no kinetic energy is left to unload into the joint: this is the limit of
    a stiff drive with an ideal brake, not the exact solver's tool).
    """
    if not (target > 0 and rate > 0 and speed > 0):
        raise ValueError(f"closed form: target, rate and speed must be positive, got {target!r},"
                         f" {rate!r}, {speed!r}")

    def run_one(d: Draw) -> dict:
        shutoff = target / d.gain
        return {"shutoff_torque": shutoff, "final_torque": shutoff + rate * speed * d.delay,
                "final_angle": shutoff / rate + speed * d.delay}
    return run_one
