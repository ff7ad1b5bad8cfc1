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

The M8 joints of the strategies are built from VDI 2230 (:func:`m8_joint`,
:mod:`vdi2230`), the strategies are programs of :mod:`program`
(:func:`strategy_programs`), and :func:`iso_capability` and
:func:`strategy_study` run them.

Nothing here reads the clock; a ``progress`` callback, if given, is told
after each tightening and decides nothing.
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, replace
from typing import Callable, Mapping

import numpy as np
from scipy.special import ndtr, ndtri

from ..models import vdi2230 as V
from ..models.program import JOINTS, Joint, load_joint, load_program
from ..models.tightening import tighten
from .sweep import Executor, map_runs, process_pool
from .tasks import SearchError

__all__ = ["CLI_N_MAX", "N_MAX", "Draw", "Draws", "draw", "nominal_draw", "run", "Capability", "capability", "tightening_factor",
           "fraction_below", "mean_shift", "closed_form_run_one", "check_count", "check_seed",
           "BoltJoint", "m8_joint", "strategy_programs", "TighteningRun", "iso_joint_of",
           "iso_capability", "strategy_study", "yield_torque", "drive_torque_limit",
           "final_speed_for_overshoot", "LimitNotReached", "holding_speed"]

#: Most tightenings one study may run (a guard against a typo such as 10**9).
N_MAX = 100_000
#: Most tightenings per joint the ``capability`` command runs (``--n``): at about 20 ms a
#: tightening that is a couple of minutes; ISO 5393 asks for 25 per joint.
CLI_N_MAX = 5000


# -- arguments -------------------------------------------------------------------
def check_count(n, what: str = "n", least: int = 2, most: int = N_MAX, why_most: str = "") -> int:
    """``n`` as an int, or ValueError (one line) if it is not a whole number in ``[least, most]``.

    ``why_most`` is said after the upper bound when ``n`` exceeds it (e.g. ``"the CPU count"``).

    Parameters
    ----------
    n : int or float
        The count; a float must be a whole number.
    what : str, optional
        The argument's name in the message (default ``"n"``).
    least : int, optional
        Smallest count allowed (default 2: a standard deviation needs two).
    most : int, optional
        Largest count allowed (default :data:`N_MAX`).
    why_most : str, optional
        Why the upper bound, said in the message (default: nothing).
    """
    if isinstance(n, (bool, np.bool_)) or not isinstance(n, numbers.Integral):
        if isinstance(n, numbers.Real) and not isinstance(n, (bool, np.bool_)) and float(n).is_integer():
            n = int(n)
        else:
            raise ValueError(f"{what} must be a whole number of tightenings, got {n!r}")
    n = int(n)
    if not least <= n <= most:
        why = (f"at most {most}{' (' + why_most + ')' if why_most else ''}" if n > least else
               f"at least {least}" + (" (a standard deviation needs two values)" if least == 2 else ""))
        raise ValueError(f"{what} must be {why}, got {n}")
    return n


def check_seed(seed, what: str = "seed") -> int:
    """``seed`` as a non-negative int, or ValueError (one line).

    Parameters
    ----------
    seed : int
        The seed.
    what : str, optional
        The argument's name in the message (default ``"seed"``).
    """
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, numbers.Integral):
        raise ValueError(f"{what} must be a whole number (e.g. 1), got {seed!r}")
    if seed < 0:
        raise ValueError(f"{what} must not be negative, got {seed}")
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


def nominal_draw(cap) -> Draw:
    """The draw at the nominal values of ``cap``: mean frictions, the middle delay, gain 1 (index -1).

    Parameters
    ----------
    cap : CapabilityParams
        ``data/capability.yaml``, loaded (:func:`~nutrunner_helpers.loading.parameters.load_capability`).
    """
    fr, tool = cap.friction, cap.tool
    return Draw(-1, fr["thread_mean"], fr["head_mean"], 0.5 * (tool["delay_min"] + tool["delay_max"]), 1.0)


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


def run(run_one: Callable[[Draw], Mapping], draws: Draws, progress: Callable[[int], None] | None = None,
        workers: int = 1, executor: Executor | None = None) -> dict[str, np.ndarray]:
    """Run ``run_one`` on every draw; the results stacked, one array per key.

    Each draw's result depends on the draw alone, so the arrays are the same,
    in the same order, wherever the draws run: in this process, in a process
    pool, or on a cluster.

    Parameters
    ----------
    run_one : callable
        ``run_one(draw)`` returns a mapping of numbers (or bools, or text);
        every call must return the same keys.  To run in other processes it
        must pickle (as :class:`TighteningRun` and :func:`closed_form_run_one`'s do).
    draws : Draws
        The random inputs (:func:`draw`); their own arrays are added to the
        result as ``mu_G``, ``mu_K``, ``delay``, ``gain``.
    progress : callable, optional
        ``progress(k)`` after each ``k`` tightenings done: after every
        tightening (``k = 1``), wherever it ran.
    workers : int
        Without an ``executor``: ``workers > 1`` runs the draws in a pool of
        that many processes (:func:`sweep.process_pool`, forked where the
        platform forks), when there are at least two draws per worker; else in
        this process.  Ignored when an ``executor`` is given.
    executor : concurrent.futures.Executor, optional
        Runs one task per draw, e.g. a ``ProcessPoolExecutor``, a
        ``ThreadPoolExecutor`` or a ``dask.distributed`` client's
        ``client.get_executor()`` (a department's cluster).  The caller owns it
        (it is not shut down here).

    Returns
    -------
    dict of numpy.ndarray
        One array per key of ``run_one``'s mapping, in the order of the draws.
    """
    n = len(draws)
    workers = check_count(workers, "workers", least=1)
    items = list(draws)
    if executor is not None:
        rows = map_runs(run_one, items, executor, progress)
    elif workers > 1 and n >= 2 * workers:
        with process_pool(workers) as pool:
            rows = map_runs(run_one, items, pool, progress)
    else:
        rows = map_runs(run_one, items, None, progress)
    rows = [dict(row) for row in rows]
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

    Parameters
    ----------
    x : array_like
        The sample, at least two finite values [its unit, e.g. N m].
    lsl : float
        Lower specification limit [the sample's unit].
    usl : float
        Upper specification limit [the sample's unit], above ``lsl``.
    cm_min : float, optional
        Required Cm [-] (default 1.67).
    cmk_min : float, optional
        Required Cmk [-] (default 1.33).
    what : str, optional
        The sample's name in messages (default ``"sample"``).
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
    """alpha_A = F_max/F_min of a preload sample [N] (every value must be positive).

    Parameters
    ----------
    preload : array_like
        The preload sample [N], at least two values, all positive.
    """
    a = _sample(preload, "preload")
    if not np.all(a > 0):
        raise ValueError(f"preload: {int(np.sum(a <= 0))} values are not positive; alpha_A = F_max/F_min"
                         " needs a clamp load in every bolt")
    return float(np.max(a) / np.min(a))


def fraction_below(x, limit: float) -> float:
    """Share of the sample below ``limit`` (0..1).

    Parameters
    ----------
    x : array_like
        The sample, at least two finite values [its unit].
    limit : float
        The limit [the sample's unit].
    """
    a = _sample(x, "sample")
    return float(np.mean(a < limit))


def mean_shift(a: Capability, b: Capability) -> float:
    """Mean of ``a`` minus mean of ``b`` (e.g. hard joint minus soft joint), in their unit.

    Parameters
    ----------
    a : Capability
        The first sample's statistics.
    b : Capability
        The second's, in the same unit.
    """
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

    Parameters
    ----------
    target : float
        Shut-off torque the tool reads [N m], > 0.
    rate : float
        Torque rate of the joint [N m/rad], > 0.
    speed : float
        Output speed of the drive [rad/s], > 0.

    Returns
    -------
    callable
        ``run_one(draw)`` giving ``shutoff_torque``, ``final_torque`` [N m] and ``final_angle`` [rad]
        (from the angle where the torque starts to rise).
    """
    if not (target > 0 and rate > 0 and speed > 0):
        raise ValueError(f"closed form: target, rate and speed must be positive, got {target!r},"
                         f" {rate!r}, {speed!r}")
    return _ClosedForm(float(target), float(rate), float(speed))


@dataclass(frozen=True)
class _ClosedForm:
    """:func:`closed_form_run_one`'s tightening (a class, so that it pickles for a process pool or a cluster)."""

    target: float
    rate: float
    speed: float

    def __call__(self, d: Draw) -> dict:
        shutoff = self.target / d.gain
        return {"shutoff_torque": shutoff, "final_torque": shutoff + self.rate * self.speed * d.delay,
                "final_angle": shutoff / self.rate + self.speed * d.delay}


# -- the M8 joint from VDI 2230, and the three strategies ------------------------------
@dataclass(frozen=True)
class BoltJoint:
    """One random M8 joint: the tightening :class:`program.Joint` and its preload law.

    ``lead`` = P/(2 pi) [m/rad] turns the angle after head contact into the
    bolt's stretch; ``k_axial`` [N/m] the bolt's stiffness (VDI 2230 substitute
    lengths, clamped parts rigid); ``F_yield`` [N] the preload at R_p0.2
    (VDI 2230's rule, nu = 1, for this joint's mu_G); ``hardening`` [-] the
    slope above it over the elastic one (:func:`vdi2230.hardening_ratio`).
    """

    joint: Joint
    mu_G: float
    mu_K: float
    lead: float
    k_axial: float
    F_yield: float
    hardening: float

    def preload(self, angle) -> np.ndarray:
        """Preload [N] after the angle ``angle`` [rad] past head contact (the bilinear bolt law).

        Parameters
        ----------
        angle : float or array_like
            Angle past head contact [rad]; negative angles count as 0.
        """
        return V.bolt_force(self.lead * np.maximum(np.asarray(angle, dtype=float), 0.0), self.k_axial,
                            self.F_yield, self.hardening)


def m8_joint(params, bolt, mu_G: float, mu_K: float, base=None) -> BoltJoint:
    """The M8 joint for the frictions ``mu_G``, ``mu_K`` [-], by VDI 2230.

    After head contact a turn ``a`` stretches the bolt by ``(P/2 pi) a``; the
    preload rises at ``c = (P/2 pi) k_axial`` [N/rad], and the torque at
    ``c`` times the torque factor ``0.16 P + 0.58 d_2 mu_G + mu_K D_Km/2``:
    the pitch term is the joint's spring part (it gives the torque back when
    the nut turns back), the two friction terms its friction part.  Above
    ``F_yield`` both rise ``hardening`` times slower (:func:`vdi2230.hardening_ratio`:
    only the thread yields; :class:`program.Joint`'s ``yield_angle`` and
    ``plastic_ratio``).  The prevailing torque, the snug
    angle and the damping are those of ``data/joints.yaml``'s ``m8`` (``base``).

    Parameters
    ----------
    params : Parameters
        The loaded parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`).
        Uses ``screw.E`` [Pa] and ``screw.L0`` [m] (the clamp length).
    bolt : BoltParams
        The M8 bolt (:func:`~nutrunner_helpers.loading.parameters.load_bolt`): thread, grade, resilience, ``nu``.
    mu_G : float
        Thread friction coefficient [-].
    mu_K : float
        Head friction coefficient [-].
    base : Joint, optional
        The ``m8`` joint of ``data/joints.yaml`` (default ``None``: loaded here by
        :func:`~nutrunner_helpers.models.program.load_joint`).
    """
    t, g = bolt.thread, bolt.grade
    base = load_joint(params, "m8") if base is None else base
    lead = t.P / (2.0 * math.pi)
    k_axial = V.bolt_stiffness(t, bolt.resilience, params.screw.E, params.screw.L0)
    c = lead * k_axial
    factor = float(V.torque_factor(t, mu_G, mu_K))
    pitch = V.VDI_PITCH * t.P
    F_y = float(V.preload_at_yield(t, g, mu_G, 1.0))
    hardening = V.hardening_ratio(t, bolt.resilience, params.screw.E, g.E_t, params.screw.L0)
    joint = replace(base, name="m8 (VDI 2230)", spring_rate=c * pitch, friction_rate=c * (factor - pitch),
                    yield_angle=F_y / c, plastic_ratio=hardening,
                    description=f"M8 by VDI 2230: mu_G = {mu_G:.3f}, mu_K = {mu_K:.3f}")
    return BoltJoint(joint=joint, mu_G=float(mu_G), mu_K=float(mu_K), lead=lead, k_axial=k_axial,
                     F_yield=F_y, hardening=hardening)


def yield_torque(bj: BoltJoint) -> float:
    """Output torque [N m] at which a joint of :func:`m8_joint` yields, turning forward.

    The prevailing torque plus the torque factor times ``F_yield``: the
    joint's spring and friction rates times its yield angle.

    Parameters
    ----------
    bj : BoltJoint
        A joint of :func:`m8_joint`.
    """
    j = bj.joint
    return j.prevailing_torque + (j.spring_rate + j.friction_rate) * j.yield_angle


def drive_torque_limit(params) -> float:
    """The largest output torque [N m] the drive holds at rest: ``n k_M min(I_max, U_max/R)``.

    The current limit of :func:`cascade.tuning`, or the current the supply
    drives through the standing winding if that is less
    (:func:`cascade.torque_at_current`; no C_0, as in the model).

    Parameters
    ----------
    params : Parameters
        The loaded parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`).
        Uses ``motor``, ``drive``, ``drivetrain`` and ``tasks``.
    """
    from ..models import cascade

    tun = cascade.tuning(params)
    return cascade.torque_at_current(params, min(tun.i_max, tun.u_max / params.motor.R))


def strategy_programs(params, cap, bolt, program=None) -> dict:
    """The three strategies on the M8 joint, as programs: ``{name: (Program, from_snug)}``.

    Derived from the default program's final step (speed, measurement, brake)
    and ``cap``:

    ``torque``
        one step to the torque that gives F_Mzul (nu = 0.9) at the *lowest*
        friction of the class (VDI 2230's rule: the largest preload stays
        permissible), started at head contact;
    ``torque+angle``
        the rundown to the snug torque ``cap.m8["snug_torque"]``, then a final
        angle, *taught* as a plant does it: the angle the tool measures from
        snug to the end in one run on the nominal joint (mean frictions) to the
        torque that gives it F_Mzul at nu (the tool's angle includes the
        gears' twist and the hand's give, so a hand-computed (F - F_snug)/c
        would fall short);
    ``yield``
        one step until the measured gradient falls below
        ``cap.m8["yield_ratio"]`` of its value when armed, armed halfway to
        the nominal joint's yield angle, started at head contact.

    Parameters
    ----------
    params : Parameters
        The loaded parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`).
    cap : CapabilityParams
        ``data/capability.yaml``, loaded (:func:`~nutrunner_helpers.loading.parameters.load_capability`).
    bolt : BoltParams
        The M8 bolt (:func:`~nutrunner_helpers.loading.parameters.load_bolt`): thread, grade, resilience, ``nu``.
    program : Program, optional
        The program whose final step is used (default ``None``: the default program, ``params.program``).

    Raises
    ------
    ValueError
        The teach-in run on the nominal joint is NOK.
    """
    prog = load_program(params=params) if program is None else program
    fr = cap.friction
    t, g = bolt.thread, bolt.grade
    T_A = float(V.tightening_torque(t, g, fr["thread_min"], fr["head_min"], bolt.nu))
    nom = m8_joint(params, bolt, fr["thread_mean"], fr["head_mean"])
    K = float(V.torque_factor(t, fr["thread_mean"], fr["head_mean"]))
    F_aim = float(V.preload_at_yield(t, g, fr["thread_mean"], bolt.nu))
    final = prog.final
    torque = replace(prog, name="torque", steps=(replace(final, target_torque=T_A),))
    rundown = replace(prog.steps[0], snug_torque=cap.m8["snug_torque"], snug_gradient=None, torque_limit=None)
    teach = replace(prog, name="teach-in", steps=(rundown, replace(
        final, target_torque=nom.joint.prevailing_torque + K * F_aim)))
    taught = tighten(params, teach, nom.joint, delay=nominal_draw(cap).delay)
    if not taught.ok:
        raise ValueError(f"the teach-in run of the angle on the nominal M8 joint failed: {'; '.join(taught.nok)}")
    angle_step = replace(final, until="angle", angle=taught.final_angle, target_torque=None)
    t_angle = replace(prog, name="torque+angle", steps=(rundown, angle_step))
    y_step = replace(final, until="yield", yield_ratio=cap.m8["yield_ratio"], target_torque=None,
                     gradient_arm_angle=0.5 * nom.joint.yield_angle)
    yld = replace(prog, name="yield", steps=(y_step,))
    return {"torque": (torque, True), "torque+angle": (t_angle, False), "yield": (yld, True)}


class TighteningRun:
    """``run_one(draw)`` with the exact solver: one :func:`tightening.tighten` per draw.

    ``joint_of(draw)`` gives the joint: a :class:`program.Joint`, or a
    :class:`BoltJoint` (then the preload is computed from the joint's angle at
    the end with the bilinear bolt law).  The draw's ``gain`` and ``delay`` go
    to the transducer and the shut-off.  Returns ``ok``, ``final_torque``
    (the tool's reading), ``peak_torque`` (the joint's largest torque after
    shut-off, what a reference transducer in the joint reads),
    ``final_angle`` [rad], ``stalled`` (the current reached its limit) and,
    for a bolt, ``preload`` [N], ``F_yield`` [N] and ``beyond_yield``.

    ``dt`` [s] is the solver's output grid only: events, peaks and the
    final angle come from each piece's closed form, and a 5 ms grid gives
    the same results as the default 0.2 ms to about 1e-7 (relative, tested),
    in two thirds of the time.
    """

    #: Output grid of the Monte-Carlo runs [s] (see the class docstring).
    DT = 5e-3

    def __init__(self, params, program, joint_of, from_snug: bool = True, dt: float | None = None):
        self.params, self.program, self.joint_of, self.from_snug = params, program, joint_of, from_snug
        self.dt = self.DT if dt is None else dt

    def __call__(self, d: Draw) -> dict:
        j = self.joint_of(d)
        bolt = j if isinstance(j, BoltJoint) else None
        r = tighten(self.params, self.program, bolt.joint if bolt else j, transducer_gain=d.gain,
                    delay=d.delay, from_snug=self.from_snug, dt=self.dt)
        nan = float("nan")
        out = {"ok": r.ok, "nok": "; ".join(r.nok), "final_torque": r.final_torque,
               "peak_torque": r.peak_torque,
               "final_angle": nan if r.final_angle is None else r.final_angle,
               "stalled": _stalled(r)}
        if bolt is not None:
            a_end = float(r.sim.at("joint_angle", float(r.sim.t[-1])))
            out.update(preload=float(bolt.preload(a_end)), F_yield=bolt.F_yield,
                       beyond_yield=bool(a_end > bolt.joint.yield_angle))
        return out


def _stalled(r) -> bool:
    """The current reference reached its limit during the last step (the drive could not keep its speed)."""
    last = len(r.program.steps) - 1
    return any(name == "ihi" and mode.step == last and mode.phase == "run" for _, name, mode in r.sim.events)


def _friction_scale(bolt, cap, d: Draw) -> float:
    """The friction terms of the torque factor at the draw over those at the mean frictions."""
    t, fr = bolt.thread, cap.friction
    pitch = V.VDI_PITCH * t.P
    return ((float(V.torque_factor(t, d.mu_G, d.mu_K)) - pitch)
            / (float(V.torque_factor(t, fr["thread_mean"], fr["head_mean"])) - pitch))


def iso_joint_of(params, cap, bolt, name: str, target_torque: float):
    """``joint_of(draw)`` for an ISO 5393 test joint whose friction part scatters with the draw.

    The joint of ``data/joints.yaml`` (rate from the angle to the target) has
    its friction rate scaled by the draw's friction terms of the M8 torque
    factor over the mean's (:func:`_friction_scale`): the test joint's
    friction scatters as a bolt's does.

    Parameters
    ----------
    params : Parameters
        The loaded parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`). Uses ``joints``.
    cap : CapabilityParams
        ``data/capability.yaml``, loaded (:func:`~nutrunner_helpers.loading.parameters.load_capability`).
    bolt : BoltParams
        The M8 bolt (:func:`~nutrunner_helpers.loading.parameters.load_bolt`): thread, grade, resilience, ``nu``.
    name : str
        The ISO 5393 joint of ``data/joints.yaml``: ``"hard"`` or ``"soft"``.
    target_torque : float
        The target [N m] the joint reaches at its ``angle_to_target``.

    Returns
    -------
    callable
        ``joint_of(draw) -> Joint``, picklable.
    """
    return _IsoJointOf(load_joint(params, name, target_torque=target_torque), bolt, cap)


@dataclass(frozen=True)
class _IsoJointOf:
    """:func:`iso_joint_of`'s ``joint_of`` (a class, so that it pickles for a process pool or a cluster)."""

    base: Joint
    bolt: object
    cap: object

    def __call__(self, d: Draw) -> Joint:
        return replace(self.base, friction_rate=self.base.friction_rate * _friction_scale(self.bolt, self.cap, d))


@dataclass(frozen=True)
class _M8JointOf:
    """The random M8 joint of a draw (:func:`m8_joint`), picklable."""

    params: object
    bolt: object
    base: Joint

    def __call__(self, d: Draw) -> BoltJoint:
        return m8_joint(self.params, self.bolt, d.mu_G, d.mu_K, self.base)


def iso_capability(params, cap, bolt, joint: str = "hard", n: int | None = None, seed: int = 1,
                   program=None, progress=None, workers: int = 1, gain: float | None = None,
                   executor: Executor | None = None) -> dict:
    """The capability test on an ISO 5393 joint: ``n`` tightenings with the default program's final step.

    Started at head contact (``from_snug``), to the final step's target.
    The statistics are of the joint's peak torque (what the standard's
    reference transducer in the joint reads), against USL, LSL = target
    (1 +/- tolerance).  Returns ``joint``, ``n``, ``seed``, ``target``,
    ``capability`` (:class:`Capability`), ``runs`` (arrays, :func:`run`) and
    ``nok`` (number of NOK verdicts).

    ``gain`` [-] is the transducer's measured/true torque.  ``None`` draws it
    for every tightening (a random error, ``transducer_std``); a number gives
    every tightening of the test that one gain: a systematic error of one
    tool's calibration, which moves the mean and leaves the scatter to the
    friction and the delay.  The other inputs are the same draws either way.

    Parameters
    ----------
    params : Parameters
        The loaded parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`).
    cap : CapabilityParams
        ``data/capability.yaml``, loaded (:func:`~nutrunner_helpers.loading.parameters.load_capability`).
    bolt : BoltParams
        The M8 bolt (:func:`~nutrunner_helpers.loading.parameters.load_bolt`): thread, grade, resilience, ``nu``.
    joint : {'hard', 'soft'}, optional
        The ISO 5393 test joint (default ``'hard'``).
    n : int, optional
        Tightenings (default ``None``: ``cap.study['tightenings_per_joint']``).
    seed : int, optional
        Non-negative seed of the draws (default 1).
    program : Program, optional
        The program whose final step is used (default ``None``: the default program, ``params.program``).
    progress : callable, optional
        ``progress(k)`` after each ``k`` tightenings done (see :func:`run`); decides nothing.
    workers : int, optional
        Processes of a pool when no ``executor`` is given (default 1: in this process; see :func:`run`).
    gain : float, optional
        One transducer gain [-] for every tightening (default ``None``: drawn).
    executor : concurrent.futures.Executor, optional
        Runs the tightenings (see :func:`run`); the numbers do not depend on it.

    Returns
    -------
    dict
        ``joint``, ``n``, ``seed``, ``target`` [N m], ``capability``, ``runs``, ``nok``.
    """
    if joint not in ("hard", "soft"):
        raise ValueError(f"joint must be 'hard' or 'soft' (an ISO 5393 test joint), got {joint!r}"
                         if joint in JOINTS else f"unknown joint {joint!r}; choose hard or soft")
    prog = load_program(params=params) if program is None else program
    n = cap.study["tightenings_per_joint"] if n is None else n
    draws = draw(cap, n, seed)
    if gain is not None:
        if not (math.isfinite(gain) and gain > 0):
            raise ValueError(f"iso_capability: the transducer gain must be a positive number, got {gain!r}")
        draws = replace(draws, gain=np.full(len(draws), float(gain)))
    target = prog.final.target_torque
    runner = TighteningRun(params, prog, iso_joint_of(params, cap, bolt, joint, target), from_snug=True)
    runs = run(runner, draws, progress=progress, workers=workers, executor=executor)
    tol, req = cap.requirement["torque_tolerance"], cap.requirement
    c = capability(runs["peak_torque"], target * (1 - tol), target * (1 + tol), req["cm_min"],
                   req["cmk_min"], what=f"{joint} joint")
    return {"joint": joint, "n": len(draws), "seed": draws.seed, "target": target, "capability": c,
            "runs": runs, "nok": int(np.sum(~runs["ok"].astype(bool)))}


def strategy_study(params, cap, bolt, n: int | None = None, seed: int = 1, program=None,
                   progress=None, workers: int = 1, executor: Executor | None = None) -> dict:
    """The three strategies (:func:`strategy_programs`) on the same ``n`` random M8 joints.

    Returns ``{"draws": Draws, name: {...}}`` where each strategy's dict has
    ``program``, ``runs`` (:func:`run`'s arrays), ``alpha_A`` (F_max/F_min),
    ``beyond_yield``, ``below_min`` (below ``requirement.min_preload``) and
    ``stalled`` (shares, 0..1), and ``preload`` (mean, std with ddof = 1,
    min, max [N]).

    Parameters
    ----------
    params : Parameters
        The loaded parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`).
    cap : CapabilityParams
        ``data/capability.yaml``, loaded (:func:`~nutrunner_helpers.loading.parameters.load_capability`).
    bolt : BoltParams
        The M8 bolt (:func:`~nutrunner_helpers.loading.parameters.load_bolt`): thread, grade, resilience, ``nu``.
    n : int, optional
        Joints (default ``None``: ``cap.study['notebook_joints']``).
    seed : int, optional
        Non-negative seed of the draws (default 1).
    program : Program, optional
        The program whose final step is used (default ``None``: the default program, ``params.program``).
    progress : callable, optional
        ``progress(k)`` after each ``k`` tightenings done (see :func:`run`); decides nothing.
    workers : int, optional
        Processes of a pool when no ``executor`` is given (default 1: in this process; see :func:`run`).
    executor : concurrent.futures.Executor, optional
        Runs the tightenings (see :func:`run`); the numbers do not depend on it.
    """
    n = cap.study["notebook_joints"] if n is None else n
    draws = draw(cap, n, seed)
    joint_of = _M8JointOf(params, bolt, load_joint(params, "m8"))
    out = {"draws": draws}
    F_min = cap.requirement["min_preload"]
    for name, (prog, from_snug) in strategy_programs(params, cap, bolt, program).items():
        runs = run(TighteningRun(params, prog, joint_of, from_snug), draws, progress=progress,
                   workers=workers, executor=executor)
        F = runs["preload"]
        out[name] = {"program": prog, "runs": runs, "alpha_A": tightening_factor(F),
                     "beyond_yield": float(np.mean(runs["beyond_yield"])),
                     "below_min": fraction_below(F, F_min),
                     "stalled": float(np.mean(runs["stalled"])),
                     "preload": {"mean": float(np.mean(F)), "std": float(np.std(F, ddof=1)),
                                 "min": float(np.min(F)), "max": float(np.max(F))}}
    return out


class LimitNotReached(SearchError):
    """The overshoot stays within the limit at every speed of the grid: no design speed follows from it."""


def final_speed_for_overshoot(params, program, joint, speeds, limit: float = 0.02, bisections: int = 10,
                              rigid_body: bool = False) -> float:
    """Largest final speed [rad/s] whose peak torque after shut-off stays within ``limit`` of the target.

    Each trial is a whole final step from snug (:func:`tighten` with
    ``from_snug``; ``rigid_body`` holds the tool rigidly instead of in the
    hand).  The overshoot is run first on the rising grid ``speeds``
    [rad/s]; it must stay within ``limit`` [-] up to one grid speed and exceed
    it above.  That bracket is bisected ``bisections`` times; the result is
    the bracket's within-limit end.  The grid should follow the motor: up to
    the speed its drive can hold at the target torque (:func:`holding_speed`),
    since a faster set speed is not reached at the shut-off.

    Parameters
    ----------
    params : Parameters
        The loaded parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`).
    program : Program or path or None
        The program, as :func:`tighten` takes it.
    joint : Joint or str
        The joint, as :func:`tighten` takes it.
    speeds : array_like
        The rising grid of final speeds [rad/s], at least two.
    limit : float, optional
        Allowed overshoot of the peak torque over the target [-] (default 0.02: 2 %).
    bisections : int, optional
        Bisections of the bracket (default 10).
    rigid_body : bool, optional
        Hold the tool rigidly instead of in the hand (default False).

    Raises
    ------
    LimitNotReached
        When every grid speed stays within the limit (a :class:`SearchError`):
        the limit does not bind on this grid, the message names the top speed
        and its overshoot.
    SearchError
        When a run is NOK (it ended early, or by the program's own checks:
        its overshoot is no result), naming its speed and why; or when the
        grid does not bracket the limit once (within, then above).
    """
    what = f"final_speed_for_overshoot ({100 * limit:g} %)"
    rpm = 30.0 / math.pi
    extra = {"rigid_body": True} if rigid_body else {}
    last = {}

    def within(w):
        r = tighten(params, program, joint=joint, final_speed=float(w), from_snug=True, **extra)
        if not r.ok:
            raise SearchError(f"{what}: the run at {w * rpm:.4g} rpm is NOK ({'; '.join(r.nok)});"
                              " no speed is read from it")
        last[float(w)] = r.overshoot
        return r.overshoot <= limit

    speeds = np.asarray(speeds, float)
    if speeds.size < 2 or not np.all(np.diff(speeds) > 0):
        raise SearchError(f"{what}: the speed grid must rise, with at least two speeds")
    ok = [within(w) for w in speeds]
    if all(ok):
        top = float(speeds[-1])
        raise LimitNotReached(f"{what}: the grid does not bracket the limit: the overshoot stays within it up to "
                              f"the grid's top, {top * rpm:.4g} rpm ({100 * last[top]:.3g} %)")
    turns = [k for k in range(len(ok) - 1) if ok[k] != ok[k + 1]]
    if len(turns) != 1 or not ok[0]:
        seq = ", ".join(f"{w * rpm:.4g} rpm {'within' if o else 'above'}" for w, o in zip(speeds, ok))
        raise SearchError(f"{what}: the grid does not bracket the limit once ({seq})")
    lo, hi = speeds[turns[0]], speeds[turns[0] + 1]
    for _ in range(int(bisections)):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if within(mid) else (lo, mid)
    return float(lo)


def holding_speed(params, torque: float) -> float:
    """The output speed [rad/s] at which the drive holds ``torque`` [N m] on its nominal supply.

    From the motor's voltage balance, ``U_N = R i + k_E n w`` with
    ``i = torque / (n k_M)``: a set speed above it is not reached while the joint
    takes ``torque``.

    Parameters
    ----------
    params : Parameters
        The loaded parameters (:func:`~nutrunner_helpers.loading.parameters.load_parameters`).
        Uses ``motor`` and the gear ratio.
    torque : float
        Output torque [N m].
    """
    from ..models.drivetrain import gear_ratio

    m, n = params.motor, gear_ratio(params)
    return (m.U_N - m.R * torque / (n * m.kM)) / (m.kE * n)
