"""The registry of every exercise: each accepts its worked solution, rejects its named wrong answers, waits for None.

The worked solutions follow each notebook's <details> solution or another route than the
check's own (python-control's DC gain for 01, the simulated step for 04, the clamping
simulation for 08 and 10, numpy's sample deviation for 16, a root of the thermal
network's steady state for 17).  A wrong answer must be rejected as an answer (not "not
answered yet"), and its mistake named: the ``Answer.mistake`` a numeric check matched,
or, for a check that lists problems, the name in its message.
"""
import math

import numpy as np
import pytest
from scipy.optimize import brentq
from test_exercises import dc_gain, eigenvalues, prefilter_solution, reduction
from test_exercises_cascade import F_S, worked_13, worked_14

from nutrunner_helpers import checks, tasks
from nutrunner_helpers.course.core import Answer, registry
from nutrunner_helpers.loading.parameters import load_bolt
from nutrunner_helpers.models import vdi2230 as V
from nutrunner_helpers.models.motor import motor_tf, steady_state_speed

REGISTRY = registry()
SAMPLE = list(np.random.default_rng(1).normal(24.6, 0.35, 25))     # notebook 16's kind of sample [N m]
LIMITS = (22.5, 27.5)                                               # [N m]
MU_G, MU_K = 0.10, 0.16                                             # notebook 15's exercise


def _cm(x=SAMPLE, ddof=1):
    s = np.std(x, ddof=ddof)
    return (LIMITS[1] - LIMITS[0]) / (6 * s), min(LIMITS[1] - np.mean(x), np.mean(x) - LIMITS[0]) / (3 * s)


def _current_17(params, reduction=True, hot=True):
    """The current whose steady winding rise reaches the maximum: a root of thermal.steady_state."""
    from nutrunner_helpers import thermal as th

    heat = params.tasks["heat"]
    T_hot = heat["exercise_ambient_temperature"]
    net = th.network(params, heat["rated_r_th2_reduction"] if reduction else 0.0, T_hot)
    if not hot:
        net = net.__class__(**{**net.__dict__, "alpha": 0.0})       # R stays at R0: the cold resistance
    p_f = th.rated_friction_loss(params.motor) or 0.0
    rise = net.T_max - net.T_amb
    f = lambda i: th.steady_state(net, i * i, p_f)[0] - rise        # noqa: E731
    return brentq(f, 0.0, 10 * params.motor.I_N, xtol=1e-12)


def _margins_18(p):
    """Exercise 18 by another route than the check's: the crossovers of the interconnected state space's own
    frequency response, found by brentq on |L(jω)| = 1 and on arg L(jω) = -180°."""
    from nutrunner_helpers.models import loops

    L = loops.cascade_full_loop(p).open_loop
    f = lambda w: complex(np.squeeze(L(1j * w)))                    # noqa: E731
    w_gc = brentq(lambda lw: abs(f(10 ** lw)) - 1.0, 1.0, 5.0, xtol=1e-14)
    w_gc = 10 ** w_gc
    pm = math.pi + np.angle(f(w_gc))
    w_pc = 10 ** brentq(lambda lw: np.angle(f(10 ** lw) * -1.0), math.log10(w_gc), 5.0, xtol=1e-14)
    return math.degrees(pm), pm / w_gc, pm, w_pc
F_19 = 10e3          # notebook 19's exercise: the current loop sampled at 10 kHz [Hz]


def _pm_19(p, hold=True, delays=1):
    """The rule's phase margin [deg] by another route: python-control's crossover and phase of the
    continuous current loop's frequency response, less the hold's and the delays' phase at it."""
    import control

    from nutrunner_helpers.models.cascade import tuning

    tun, m = tuning(p), p.motor
    s = control.tf("s")
    L = tun.kp_i * (1 + s * tun.ti_i) / (s * tun.ti_i) / (m.R + s * m.L)
    w = control.stability_margins(L)[4]
    T = 1 / F_19
    phase = np.angle(complex(L(1j * w)))
    return math.degrees(math.pi + phase - w * ((T / 2 if hold else 0.0) + delays * T))


def _m(p):
    return p.motor


def _w(p):
    return steady_state_speed(p.motor, p.motor.U_N)


def _kpf(p):
    return prefilter_solution(p)


def _ss(p):
    return tasks.clamping_steady_state(p, 12.0)


def _aim(p):
    ctrl = tasks.clamping_controller(p, "PI+prefilter")
    return tasks.aim_torque_for_stress(p, ctrl, sigma=630e6, mu=0.15)


def _dev(p):
    t, full, red, dev = reduction(p)
    return full, dev


#: name -> (worked solution, {mistake name: wrong answer}); each a function of the parameters
#: giving the arguments after the check's first (params, or notebook 15's bolt).
def _nuts(p):
    """Eq. (55)'s count and the copper loss's share of the clamping energy."""
    en = tasks.clamping_energy(p, n_samples=4000)
    return en["nuts"], en["split"]["copper"] / en["energy"]


CASES = {
    "exercise_01_dc_gain": (
        lambda p: (float(np.real(motor_tf(p.motor).dcgain())),),
        {"leaving out the friction C_v": lambda p: (1 / p.motor.kE,),
         "the inverse": lambda p: (1 / dc_gain(p.motor),)}),
    "exercise_02_no_load_current": (
        lambda p: ((_m(p).C0 + _m(p).Cv * _w(p)) / _m(p).kM,),
        {"the datasheet's I_0": lambda p: (p.motor.I0,),
         "forgetting C_0": lambda p: (_m(p).Cv * _w(p) / _m(p).kM,)}),
    "exercise_03_gains": (
        lambda p: (0.1, 20.0),
        {"report's gains": lambda p: (p.tasks["speed_pi"]["kp"], p.tasks["speed_pi"]["ki"]),
         "P only": lambda p: (0.1, 0.0)}),
    "exercise_04_reduction_error": (
        lambda p: (100 * float(np.max(_dev(p)[1])) / _dev(p)[0][-1],),
        {"the deviation in rad/s": lambda p: (float(np.max(_dev(p)[1])),),
         "a fraction": lambda p: (float(np.max(_dev(p)[1])) / _dev(p)[0][-1],)}),
    "exercise_05_gear_set": (
        lambda p: (21, 75, 21, 75),
        {"undercut": lambda p: (12, 42, 12, 48), "swap": lambda p: (61, 17, 17, 61)}),
    "exercise_06_time_constant": (
        lambda p: (-1 / eigenvalues(p).real.max(),),
        {"milliseconds": lambda p: (-1e3 / eigenvalues(p).real.max(),),
         "the fastest eigenvalue": lambda p: (-1 / eigenvalues(p).real.min(),)}),
    "exercise_07_gains": (
        lambda p: (3.0, 300.0),
        {"P only": lambda p: (3.0, 0.0),
         "report's gains": lambda p: (p.tasks["rundown_pi"]["kp"], p.tasks["rundown_pi"]["ki"])}),
    "exercise_08_angle": (
        lambda p: (12.0, _ss(p)["phi2"]),
        {"degrees": lambda p: (12.0, math.degrees(_ss(p)["phi2"])),
         "the motor angle": lambda p: (12.0, _ss(p)["phi1"])}),
    "exercise_09_gains": (
        _kpf,
        {"no prefilter": lambda p: (*_kpf(p)[:2], 1.0), "inverted": lambda p: (*_kpf(p)[:2], 1 / _kpf(p)[2])}),
    "exercise_10_aim_torque": (
        lambda p: (0.15, _aim(p)),
        {"stress in MPa": lambda p: (0.15, 630.0),
         "report's aim torque": lambda p: (0.15, p.tasks["stress_friction"]["target_torque_final"])}),
    "exercise_11_nuts": (
        lambda p: (_nuts(p)[0] / (1 - _nuts(p)[1]),),          # the share of the energy that is left, in eq. (55)
        {"the unchanged count": lambda p: (_nuts(p)[0],),
         "the copper share off the count": lambda p: (_nuts(p)[0] * (1 - _nuts(p)[1]),)}),
    "exercise_13_cascade_gains": (
        lambda p: (F_S, *worked_13(p)[:2]),
        {"L/T_σ": lambda p: (F_S, p.motor.L / worked_13(p)[2], worked_13(p)[1]),
         "a torque gain": lambda p: (F_S, worked_13(p)[0], worked_13(p)[1] * p.motor.kM)}),
    "exercise_14_final_speed": (
        lambda p: (worked_14(p)[0],),
        {"the motor speed": lambda p: (worked_14(p)[0] * worked_14(p)[1],),
         "no delay": lambda p: (worked_14(p, delay=0.0)[0],)}),
    "exercise_15_torque": (
        lambda p: (MU_G, MU_K, float(V.tightening_torque((b := load_bolt(p.data_dir)).thread, b.grade, MU_G, MU_K,
                                                         b.nu))),
        {"nu = 1": lambda p: (MU_G, MU_K, float(V.tightening_torque((b := load_bolt(p.data_dir)).thread, b.grade,
                                                                    MU_G, MU_K, 1.0))),
         "no head friction": lambda p: (MU_G, MU_K, float(V.tightening_torque((b := load_bolt(p.data_dir)).thread,
                                                                              b.grade, MU_G, 0.0, b.nu)))}),
    "exercise_16_capability": (
        lambda p: (SAMPLE, *LIMITS, *_cm()),
        {"sigma instead of 6 sigma": lambda p: (SAMPLE, *LIMITS, 6 * _cm()[0], _cm()[1]),
         "the population sigma": lambda p: (SAMPLE, *LIMITS, *_cm(ddof=0))}),
    "exercise_18_margins": (
        lambda p: _margins_18(p)[:2],
        {"degrees confused with radians": lambda p: (_margins_18(p)[2], _margins_18(p)[1]),
         "the delay margin in rad": lambda p: (_margins_18(p)[0], _margins_18(p)[2]),
         "the wrong crossover": lambda p: (_margins_18(p)[0], _margins_18(p)[2] / _margins_18(p)[3])}),
    "exercise_19_phase_margin": (
        lambda p: (F_19, _pm_19(p)),
        {"T/2 forgotten": lambda p: (F_19, _pm_19(p, hold=False)),
         "the delay counted twice": lambda p: (F_19, _pm_19(p, delays=2))}),
    "exercise_17_derated_current": (
        lambda p: (_current_17(p),),
        {"the cold resistance": lambda p: (_current_17(p, hot=False),),
         "R_th2 as printed": lambda p: (_current_17(p, reduction=False),)}),
}


def _context(params, ex):
    return load_bolt(params.data_dir) if ex.context == "bolt" else params


def test_the_registry_holds_every_exercise_of_every_notebook_once():
    import json
    import re
    from pathlib import Path

    called = set()
    for path in (Path(__file__).resolve().parents[1] / "notebooks").glob("[0-9][0-9]_*.ipynb"):
        for cell in json.loads(path.read_text(encoding="utf-8"))["cells"]:
            for name in re.findall(r"checks\.(exercise_\w+)\(", "".join(cell["source"])):
                called.add(name)
                assert REGISTRY[name].notebook == path.stem, name
    assert called == set(REGISTRY), "every exercise a notebook calls is registered, and no other"
    assert set(CASES) == set(REGISTRY), "each registered exercise has a worked solution and named mistakes here"
    for name, ex in REGISTRY.items():
        assert getattr(checks, name) is ex.check, f"checks.{name} is not the registered check"


@pytest.mark.parametrize("name", sorted(REGISTRY))
def test_each_exercise_accepts_rejects_and_waits(params, name):
    ex = REGISTRY[name]
    ctx = _context(params, ex)
    solution, mistakes = CASES[name]
    ok = ex.check(ctx, *solution(params))
    assert isinstance(ok, Answer) and ok, f"{name}: the worked solution is rejected: {ok!r}"
    assert len(mistakes) >= 2
    for mistake, wrong in mistakes.items():
        ans = ex.check(ctx, *wrong(params))
        assert isinstance(ans, Answer) and not ans and ans.answered, f"{name}, {mistake}: {ans!r}"
        if ans.mistake is not None:
            assert ans.mistake == mistake, f"{name}: {mistake!r} was taken for {ans.mistake!r}"
        else:
            assert mistake.lower() in ans.message.lower(), f"{name}: {mistake!r} not named in {ans.message!r}"
    waiting = ex.check(ctx, *([None] * len(ex.answers)))
    assert not waiting and not waiting.answered and repr(waiting).startswith("NOT ANSWERED YET: "), repr(waiting)
