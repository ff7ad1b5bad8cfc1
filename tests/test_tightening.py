"""The cascade and the tightening program (notebooks 13-14): closed forms, a reference
solver, the program's monitoring, and bad input."""
from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from nutrunner_helpers import cascade, tightening
from nutrunner_helpers.loading.parameters import ParameterError, load_parameters
from nutrunner_helpers.models.drivetrain import gear_ratio
from nutrunner_helpers.models.program import Joint, load_joint, load_program
from nutrunner_helpers.solver import hybrid as H


@pytest.fixture(scope="module")
def params():
    return load_parameters()


@pytest.fixture(scope="module")
def runs(params):
    return {j: tightening.tighten(params, joint=j) for j in ("hard", "soft", "m8")}


# -- the tuning rules against their closed forms -----------------------------------------
def test_modulus_optimum_closes_to_the_ideal_second_order_loop(params):
    import control

    tun = cascade.tuning(params)
    info = control.step_info(cascade.current_loop_tf(params, tun), SettlingTimeThreshold=0.02)
    # ideal form 1/(1 + 2 s T + 2 s^2 T^2): damping 1/sqrt(2), overshoot exp(-pi)
    assert info["Overshoot"] == pytest.approx(100 * math.exp(-math.pi), abs=0.01)
    # after the PI's zero cancels T_a, the poles are those of 2 T^2 s^2 + 2 T s + 1
    poles = np.sort_complex(control.poles(control.minreal(cascade.current_loop_tf(params, tun), verbose=False)))
    T = tun.t_sigma
    ideal = np.sort_complex(np.roots([2 * T * T, 2 * T, 1.0]))
    assert len(poles) == 2
    assert np.allclose(poles, ideal, rtol=1e-6)


@pytest.mark.parametrize("a", [1.5, 2.0, 3.0])
def test_symmetrical_optimum_phase_margin_and_crossover(params, a):
    import control

    tun = cascade.tuning(params, a=a)
    open_loop, _, _ = cascade.speed_loop_tfs(params, tun)
    gm, pm, wg, wc = control.margin(open_loop)
    assert math.radians(pm) == pytest.approx(cascade.phase_margin_so(a), rel=1e-6)
    assert wc == pytest.approx(1 / (a * tun.t_sub), rel=1e-6)


def test_tuning_refuses_nonsense(params):
    with pytest.raises(ValueError, match="a > 1"):
        cascade.tuning(params, a=1.0)
    with pytest.raises(ValueError, match="T_sigma"):
        cascade.tuning(params, t_sigma=-1e-4)
    with pytest.raises(ValueError, match="I_max"):
        cascade.tuning(params, i_max=0.0)


# -- the exact solver against a tight reference ------------------------------------------
@pytest.mark.parametrize("joint", ["hard", "soft", "m8"])
def test_final_step_matches_radau(params, joint):
    """From snug (the final step, shut-off and brake): exact against Radau at rtol 1e-10."""
    exact = tightening.tighten(params, joint=joint, from_snug=True)
    ref = tightening.tighten(params, joint=joint, from_snug=True, method="Radau")
    assert exact.ok and ref.ok
    assert [e[1] for e in exact.sim.events] == [e[1] for e in ref.sim.events]
    assert exact.peak_torque == pytest.approx(ref.peak_torque, rel=1e-6)
    assert exact.final_angle == pytest.approx(ref.final_angle, rel=1e-6)
    assert exact.shutoff_time == pytest.approx(ref.shutoff_time, rel=1e-9)


@pytest.mark.reference
@pytest.mark.parametrize("joint", ["hard", "soft", "m8"])
def test_whole_tightening_matches_radau(params, runs, joint):
    """Rundown, snug, final step, shut-off and brake: exact against Radau at rtol 1e-10."""
    exact = runs[joint]
    ref = tightening.tighten(params, joint=joint, method="Radau")
    assert [e[1] for e in exact.sim.events] == [e[1] for e in ref.sim.events]
    assert exact.peak_torque == pytest.approx(ref.peak_torque, rel=1e-6)
    assert exact.final_angle == pytest.approx(ref.final_angle, rel=1e-6)


def test_output_grid_does_not_move_the_results(params):
    fine = tightening.tighten(params, joint="hard", dt=5e-5)
    coarse = tightening.tighten(params, joint="hard", dt=1e-3)
    # a tenth of the Radau criterion (1e-6): the grid changes only the round-off of the
    # propagation over 20x more steps, not the events or the read-outs
    assert coarse.peak_torque == pytest.approx(fine.peak_torque, rel=1e-7)
    assert coarse.shutoff_time == pytest.approx(fine.shutoff_time, rel=1e-12)


# -- physics the runs must show --------------------------------------------------------------
def test_every_joint_tightens_ok_and_stops(runs):
    for joint, r in runs.items():
        assert r.ok, (joint, r.nok, r.sim.status)
        assert [s["name"] for s in r.steps] == ["rundown", "final", "brake"]
        assert r.sim.final["speed_out"] == 0.0          # the nut sticks after the brake
        assert r.peak_torque > r.target_torque


def test_current_reference_within_limit_and_current_within_the_loop_overshoot(runs):
    for r in runs.values():
        i_max = r.tuning.i_max
        assert r.sim.peak("current_reference") <= i_max * (1 + 1e-9)   # events located to ~1e-12 s
        # the current follows its limited reference with at most the modulus optimum's overshoot
        assert r.sim.peak("current") <= i_max * (1 + math.exp(-math.pi)) * (1 + 1e-6)


def test_shutoff_comes_one_sample_plus_the_delay_after_the_crossing(runs):
    for r in runs.values():
        meas = r.program.measurement
        t_cross = [t for t, d in r.sim.crossings("torque_measured", r.target_torque) if d > 0][0]
        lag = r.shutoff_time - t_cross
        assert meas.delay - 1e-12 <= lag <= meas.delay + meas.period + 1e-12


def test_stall_torque_at_the_current_limit_is_n_kM_Imax(params):
    """At 500 % of the rated current the cascade cannot reach 25 N m: it holds n kM I_max."""
    i_max = params.tasks["limits"]["current_max_ratio"] * params.motor.I_N
    res = tightening.clamping_cascade(params, i_max=i_max)
    assert not res.ok and any("not done" in x for x in res.nok)
    held = res.sim.at("torque_transmission", res.sim.t[-1] - res.program.brake.duration)
    n = gear_ratio(params)
    assert held == pytest.approx(n * params.motor.kM * i_max, rel=1e-3)
    assert cascade.torque_at_current(params, i_max) == pytest.approx(n * params.motor.kM * i_max)


def test_from_snug_starts_in_a_steady_state(params):
    model_run = tightening.tighten(params, joint="hard", from_snug=True)
    z0 = model_run.sim.pieces[0].Z[:, 0]
    M = model_run.sim.pieces[0].M
    dz = M @ z0
    # every non-position state is at rest; the positions move at the steady speeds
    moving = [tightening.STATE_NAMES.index(s) for s in ("phi1", "phi2")]
    rest = [k for k in range(tightening.NX) if k not in moving]
    assert np.max(np.abs(dz[rest])) < 1e-9 * np.max(np.abs(dz[moving]))


def test_energy_estimate_bounds_the_hard_joint_overshoot(params, runs):
    r = runs["hard"]
    est = tightening.energy_overshoot(params, r.joint, r.program.final.speed, r.shutoff_torque)
    # the brake takes some of the energy (upper estimate), the spring part is the whole rate
    assert r.peak_torque < est * 1.001
    assert r.peak_torque > r.shutoff_torque


# -- the program's monitoring ------------------------------------------------------------------
def _program(tmp_path, body: str):
    path = tmp_path / "prog.yaml"
    path.write_text(textwrap.dedent(body))
    return path


_GRADIENT_PROGRAM = """
    source: "test program"
    name: gradient snug
    measurement:
      sample_rate: {value: 5, unit: kHz}
      filter_time: {value: 0, unit: ms}
      delay: {value: 0.5, unit: ms}
    steps:
      - name: rundown
        until: snug
        speed: {value: 300, unit: rpm}
        snug_gradient: {value: 20, unit: N*m/rad}
        gradient_arm_angle: {value: 45, unit: deg}
        torque_limit: {value: 5, unit: N*m}
        max_time: {value: 2, unit: s}
      - name: final
        until: target_torque
        speed: {value: 60, unit: rpm}
        target_torque: {value: 25, unit: N*m}
        angle_min: {value: 5, unit: deg}
        max_time: {value: 3, unit: s}
    brake: {mode: short_circuit, duration: {value: 50, unit: ms}}
"""


def test_gradient_snug_and_cross_thread_check(params, tmp_path):
    prog = load_program(_program(tmp_path, _GRADIENT_PROGRAM))
    good = tightening.tighten(params, prog, joint="hard")
    assert good.ok, good.nok
    hard = load_joint(params, "hard")
    seized = Joint(**{**hard.__dict__, "name": "cross-threaded", "prevailing_torque": 6.0})
    bad = tightening.tighten(params, prog, joint=seized)
    assert not bad.ok and any("cross-thread" in x for x in bad.nok)


def test_angle_window_and_timeout_give_named_nok(params):
    hard = load_joint(params, "hard")
    early = Joint(**{**hard.__dict__, "spring_rate": hard.spring_rate * 20, "friction_rate": hard.friction_rate * 20})
    r = tightening.tighten(params, joint=early)
    assert not r.ok and any("below the window" in x for x in r.nok)
    prog = load_program().with_final(max_time=0.3)
    r = tightening.tighten(params, prog, joint="soft")
    assert not r.ok and any("final: not done within" in x for x in r.nok)


def test_active_brake_and_yield_control(params):
    prog = load_program()
    from dataclasses import replace

    active = replace(prog, brake=replace(prog.brake, mode="active"))
    r = tightening.tighten(params, active, joint="hard")
    assert r.ok and r.sim.final["speed_out"] == 0.0
    hard = load_joint(params, "hard")
    bolt = Joint(**{**hard.__dict__, "yield_angle": math.radians(20), "plastic_ratio": 0.05})
    yield_prog = prog.with_final(until="yield", yield_ratio=0.5, target_torque=None,
                                 gradient_arm_angle=math.radians(5))
    r = tightening.tighten(params, yield_prog, joint=bolt)
    assert r.ok, r.nok
    # shut off after the bolt yields: the joint beyond its yield angle at the shut-off, and
    # the torque there below what the elastic line would give at that angle
    a_off = r.sim.at("joint_angle", r.shutoff_time)
    assert a_off > bolt.yield_angle
    assert r.sim.at("torque_joint", r.shutoff_time) < bolt.prevailing_torque + bolt.rate * a_off


# -- bad input -----------------------------------------------------------------------------------
@pytest.mark.parametrize("change, where", [
    ("until: snug\n        speed", "until: 'snug' needs"),
    ("{value: 300, unit: rpm}", "steps[0].speed"),
])
def test_bad_programs_name_the_file_and_key(tmp_path, change, where):
    text = _GRADIENT_PROGRAM
    if change.startswith("until"):
        text = text.replace("        snug_gradient: {value: 20, unit: N*m/rad}\n", "")
    else:
        text = text.replace("{value: 300, unit: rpm}", "{value: -300, unit: rpm}")
    with pytest.raises(ParameterError) as exc:
        load_program(_program(tmp_path, text))
    msg = str(exc.value)
    assert "prog.yaml" in msg and where in msg and "\n" not in msg


def test_speed_above_the_supply_is_refused(params):
    with pytest.raises(ParameterError, match="no-load speed"):
        from nutrunner_helpers.models.program import check_speeds

        check_speeds(load_program().with_final(speed=100.0), params)


def test_cli_json_in_a_fresh_process():
    out = subprocess.run([sys.executable, "-m", "nutrunner_helpers", "tighten", "--joint", "hard",
                          "--format", "json"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d["verdict"] == "OK" and d["joint"] == "hard" and d["peak_torque_Nm"] > d["target_torque_Nm"]


def test_cli_bad_input_exits_2_with_one_line(tmp_path, capsys):
    from nutrunner_helpers.__main__ import main

    no_stop = _program(tmp_path, _GRADIENT_PROGRAM.replace("        snug_gradient: {value: 20, unit: N*m/rad}\n", ""))
    for args, what in ((["--joint", "wood"], "unknown joint"), (["--final-speed", "-5"], "--final-speed"),
                       (["--final-speed", "fast"], "--final-speed"), (["--program", str(no_stop)], "prog.yaml"),
                       (["--program", str(tmp_path / "missing.yaml")], "missing.yaml")):
        assert main(["tighten", *args]) == 2, args
        out = capsys.readouterr()
        assert out.out == "" and len(out.err.strip().splitlines()) == 1, (args, out.err)
        assert out.err.startswith("error:") and what in out.err, (args, out.err)


def test_a_badly_damped_speed_loop_swings_between_its_limits_and_still_finishes(params):
    """a = 1.2 (phase margin 10 degrees): the current reference swings between +-I_max
    through the whole final step, hundreds of limit events, but the run reaches its
    shut-off and brake: a guard that stopped it (the old cap of 500 events did, and
    called it NOK) would decide a verdict the physics does not."""
    r = tightening.tighten(params, joint="hard", a=1.2)
    limits = [e for e in r.sim.events if e[1] in ("ihi", "ilo")]
    assert r.sim.status == "ok" and len(r.sim.events) < H._MAX_EVENTS
    assert len(limits) > 100 and limits[-1][0] > r.snug_time, "it swings on into the final step"
    assert r.shutoff_time is not None and r.ok
    calm = tightening.tighten(params, joint="hard", a=1.5)
    assert calm.ok and len([e for e in calm.sim.events if e[1] in ("ihi", "ilo")]) < len(limits) / 10


def test_a_long_quiet_step_costs_nothing(params):
    """Work follows the simulated events, not the step times: a final step of 1e5 s whose target
    the drive cannot reach (it stalls at the current limit), and a brake of 1e5 s, hold the state
    at rest once it has settled, so they give as many samples as a run of seconds."""
    import dataclasses

    prog = load_program(None, params=params)
    normal = tightening.tighten(params, prog, joint="hard")
    stall = tightening.tighten(params, prog.with_final(max_time=1e5, target_torque=60.0), joint="hard")
    assert stall.verdict == "NOK" and any("not done within" in r for r in stall.nok)
    assert stall.sim.t[-1] > 1e5 and len(stall.sim.t) < 20 * len(normal.sim.t)
    long_brake = tightening.tighten(params, dataclasses.replace(prog, brake=dataclasses.replace(prog.brake, duration=1e5)),
                         joint="hard")
    assert long_brake.verdict == normal.verdict == "OK"
    assert long_brake.final_torque == pytest.approx(normal.final_torque, rel=1e-9)
    assert long_brake.peak_torque == pytest.approx(normal.peak_torque, rel=1e-9)
    assert len(long_brake.sim.t) < 20 * len(normal.sim.t)


def test_a_run_that_never_shuts_off_reports_the_largest_torque_the_bolt_got(params):
    """A drive that stalls short of its target never shuts off; the joint's torque peaks while it
    pushes and falls under the brake.  The peak is the run's largest joint torque (against 20 001
    instants of ``SimResult.at``), not the brake's."""
    prog = load_program(None, params=params).with_final(max_time=2.0, target_torque=60.0)
    r = tightening.tighten(params, prog, joint="hard")
    assert r.verdict == "NOK" and r.shutoff_time is None and any("not done within" in x for x in r.nok)
    sim = r.sim
    dense = max(sim.at("torque_joint", float(t)) for t in np.linspace(0.0, float(sim.t[-1]), 20001))
    assert dense <= r.peak_torque * (1 + 1e-12) and r.peak_torque == pytest.approx(dense, rel=1e-4)
    t_brake = next(t for t, name, mode in sim.events if getattr(mode, "phase", None) == "brake")
    under_brake = sim.extremum("torque_joint", "max", t_from=t_brake)[1]
    assert under_brake < 0.95 * r.peak_torque, (under_brake, r.peak_torque)


def test_every_joint_reads_the_same_on_a_fine_and_a_coarse_output_grid(params):
    """The output grid moves no result by more than 1.5e-8 (0.05 ms against 1 ms, all three joints).

    The augmented state's constant coordinate is 1 exactly: the last row of ``expm(M h)`` is the
    unit row only to 4e-13, and its powers let the "1" of the samples drift by 1.4e-8 over a
    tightening, more on a finer grid.  Every constant term of an event function rode on it: the
    shut-off fired where the measured torque was 25 - 3.5e-7 N m, and the soft joint's peak moved
    by 4.3e-8 between these grids (2.1e-8 for m8).  The samples' "1" is now reset, as their time is."""
    for joint in ("hard", "soft", "m8"):
        fine = tightening.tighten(params, joint=joint, dt=5e-5)
        coarse = tightening.tighten(params, joint=joint, dt=1e-3)
        for key in ("peak_torque", "final_torque", "shutoff_torque", "final_angle"):
            assert getattr(coarse, key) == pytest.approx(getattr(fine, key), rel=1.5e-8), (joint, key)
