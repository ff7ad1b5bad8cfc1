"""Notebook 19's digital drive: the engine's sampled run against python-control, the quantisers, the guards."""
import math

import numpy as np
import pytest

from nutrunner_helpers.loading.parameters import load_parameters
from nutrunner_helpers.models import digital as D
from nutrunner_helpers.studies import digital as SD


@pytest.fixture(scope="module")
def setup():
    params = load_parameters()
    s = D.settings(params)
    return params, s, D.speed_tuning(params, s)


def test_the_engine_equals_python_controls_lifted_zoh_loop(setup):
    import control

    params, s, tun = setup
    lin = D.DigitalSettings(**{**s.__dict__, "counts": None, "adc_bits": None})
    w = 50.0
    res = D.simulate_drive(D.SampledDrive(params, tun, lin, speed=w, saturate=False), 12 * lin.t_speed)
    k = np.arange(12)
    out = control.forced_response(D.lifted_loop(params, tun, lin), k * lin.t_speed, np.full(k.size, w))
    eng = np.array([res.at("speed_motor", t) for t in k * lin.t_speed])
    assert np.max(np.abs(eng - out.outputs[1])) <= 1e-9 * np.max(np.abs(eng))
    assert len(res.events) == 12 * lin.divider and res.status == "horizon"      # 20 kHz clock: no guard trips


def test_the_zoh_pi_is_the_forward_rectangle_the_drive_runs(setup):
    import control

    params, s, tun = setup
    num, den = control.tfdata(D.pi_discrete(tun.kp_i, tun.ti_i, s.t_current))
    assert np.allclose(num[0][0], [tun.kp_i, tun.kp_i * (s.t_current / tun.ti_i - 1)], rtol=1e-12, atol=0)
    assert np.allclose(den[0][0], [1.0, -1.0], rtol=1e-12, atol=0)


def test_the_quantisers(setup):
    _, s, _ = setup
    q = s.count_angle
    assert D.encoder_angle(2.5 * q, s) == 2 * q and D.encoder_angle(-0.5 * q, s) == -q     # whole counts, below
    assert D.adc_current(0.6 * s.lsb, s) == s.lsb and D.adc_current(0.4 * s.lsb, s) == 0.0
    assert D.adc_current(10 * s.adc_full_scale, s) == (2 ** (s.adc_bits - 1) - 1) * s.lsb  # clipped to the codes
    ideal = D.settings(load_parameters(), ideal=True)
    assert D.encoder_angle(0.123, ideal) == 0.123 and D.adc_current(0.123, ideal) == 0.123


@pytest.mark.parametrize("kw, word", [({"divider": 2.5}, "speed divider"), ({"counts": 3}, "encoder counts"),
                                      ({"delay": 2}, "delay"), ({"f_current": -1.0}, "rate")])
def test_settings_refuse_in_one_line(kw, word):
    with pytest.raises(ValueError, match=word) as err:
        D.settings(load_parameters(), **kw)
    assert "\n" not in str(err.value)


def test_the_margins_agree_with_python_control_where_it_works(setup):
    import control

    params, s, tun = setup
    L = D.current_open_loop(params, tun, s.t_current, 1)
    gm, pm, *_ = control.stability_margins(L)
    assert SD.gain_margin(L) == pytest.approx(gm, rel=1e-6)
    assert math.degrees(SD.phase_margin(L)[0]) == pytest.approx(pm, rel=1e-6)
    L0 = D.current_open_loop(params, tun, s.t_current, 0)                  # no delay: python-control's gm is ~1e-14
    assert SD.gain_margin(L0) == pytest.approx(1 / abs(complex(L0(-1.0))), rel=1e-9)


def test_the_drive_yaml_counts_are_whole(tmp_path):
    import shutil

    from nutrunner_helpers.loading.parameters import TREE_DATA_DIR
    from nutrunner_helpers.loading.schema import ParameterError

    data = tmp_path / "data"
    shutil.copytree(TREE_DATA_DIR, data)
    f = data / "drive.yaml"
    f.write_text(f.read_text().replace("encoder_counts:             {value: 4096,", "encoder_counts:             {value: 4096.5,"))
    with pytest.raises(ParameterError, match="digital.encoder_counts: 4096.5 must be a whole number"):
        load_parameters(data_dir=data)


def test_a_clock_off_the_output_step_takes_the_taylor_step(setup, monkeypatch):
    """A clock whose period is truly 4e-13 shorter than the engine's step (beyond the instants'
    round-off, within the grid's tolerance) goes the clock path with its Taylor step in most periods,
    and agrees with the general loop's expm of each period to 5e-12 of each state's largest value
    (a fresh expm's round-off in each of 400 periods, accumulated: 1.0e-12 here, before the clock
    path's period was taken as exact and after)."""
    from nutrunner_helpers.solver import hybrid

    params, s, tun = setup
    lin = D.DigitalSettings(**{**s.__dict__, "counts": None, "adc_bits": None})
    h = lin.t_current * (1 + 4e-13)

    def run():
        drive = D.SampledDrive(params, tun, lin, speed=50.0, saturate=False)
        z0, mode = drive.initial()
        pieces, events, status = hybrid.run(drive, z0, mode, 400 * lin.t_current, h)
        assert status == "horizon" and len(events) == 400
        return pieces

    fast = run()
    off = [abs((p.t[-1] - p.t[0]) - h) > 2 * math.ulp(p.t[-1]) for p in fast]
    assert len(fast) == 400 and sum(off) > 300             # one piece a period, most off the step
    monkeypatch.setattr(hybrid, "_one_step", lambda *a: False)
    slow = run()
    A, B = (np.column_stack([p.Z[:, -1] for p in ps]) for ps in (fast, slow))
    assert np.max(np.abs(A - B) / (np.max(np.abs(B), axis=1, keepdims=True) + 1e-300)) <= 5e-12


def test_the_sample_to_sample_path_is_the_engines_general_loop(setup, monkeypatch):
    """The engine's clock path (one product with expm(M T) per period, k T - (k-1) T taken as the
    period it is) against its general loop (expm of each period as it comes), over 0.1 s at 20 kHz:
    the same events, the same modes, the same states to 1e-12 of each state's largest value, and the
    linear loop against python-control's lifted zoh loop over the whole run (late samples included,
    where k T - (k-1) T is no longer T in floating point)."""
    import control

    from nutrunner_helpers.solver import hybrid

    params, s, tun = setup
    lin = D.DigitalSettings(**{**s.__dict__, "counts": None, "adc_bits": None})
    t_end = 2000 * lin.t_current

    def run():
        return D.simulate_drive(D.SampledDrive(params, tun, lin, speed=50.0, saturate=False), t_end)

    fast = run()
    calls = []
    monkeypatch.setattr(hybrid, "_clock_steps", lambda *a: calls.append(1) or (_ for _ in ()).throw(AssertionError))
    monkeypatch.setattr(hybrid, "_one_step", lambda *a: False)
    slow = run()
    assert not calls
    assert [e[1:] for e in fast.events] == [e[1:] for e in slow.events] and fast.status == slow.status == "horizon"
    assert np.allclose([e[0] for e in fast.events], [e[0] for e in slow.events], rtol=0, atol=1e-15)
    scale = np.max(np.abs(slow.x), axis=1, keepdims=True)
    assert np.max(np.abs(fast.x - slow.x) / scale) <= 1e-12
    k = np.arange(int(round(t_end / lin.t_speed)))
    out = control.forced_response(D.lifted_loop(params, tun, lin), k * lin.t_speed, np.full(k.size, 50.0))
    eng = np.array([fast.at("speed_motor", t) for t in k * lin.t_speed])
    assert np.max(np.abs(eng - out.outputs[1])) <= 1e-9 * np.max(np.abs(eng))


def test_the_margins_grid_from_one_schur_form_is_the_solve_at_each_point(setup):
    """The frequency grid that brackets the sampled speed loop's crossings (one Schur form, back
    substitution for every point) against a solve of (zI - A) x = B at each point, at three rates
    with and without the delay: within 1e-8, so it brackets the crossings the exact route refines."""
    params, _, tun = setup
    for f_c, delay in ((4e3, 0), (20e3, 1), (40e3, 1)):
        s = D.settings(params, f_current=f_c, delay=delay)
        L = D.speed_open_loop(params, tun, s)
        f, w, v = SD._response(L)
        A, B, C = (np.asarray(x, dtype=float) for x in (L.A, L.B, L.C))
        k = np.arange(0, w.size, 97)
        exact = np.array([C[0] @ np.linalg.solve(np.exp(1j * wk * s.t_speed) * np.eye(A.shape[0]) - A, B[:, 0])
                          for wk in w[k]]) + float(np.asarray(L.D)[0, 0])
        assert np.max(np.abs(v[k] - exact) / np.abs(exact)) <= 1e-8
        assert np.array_equal([f(wk) for wk in w[k[:3]]], exact[:3])


def test_the_panel_takes_a_browsers_slider_value_as_the_count_it_shows():
    """JupyterLab's slider sent 4096 counts as 4095.9999999999995 (its own float steps), and the panel
    ran a 4095-count encoder under a label of 4096 (wait 343.6 us instead of 331.5 us at the defaults):
    the panel's settings and readout at such values are those of the defaults."""
    from nutrunner_helpers.views.digital_view import DigitalPanel

    params = load_parameters()
    panel = DigitalPanel(params)
    d = panel.defaults
    browser = {**d, "counts": float(np.nextafter(d["counts"], 0.0)), "bits": float(np.nextafter(d["bits"], 0.0))}
    assert browser["counts"] != d["counts"]
    assert panel._settings(browser) == panel._settings(d)
    assert panel._settings(browser).counts == int(d["counts"]) and panel._settings(browser).adc_bits == int(d["bits"])
    at = {name: SD.shutoff(params, panel._settings(v), panel.tun)["wait"] for name, v in (("d", d), ("b", browser))}
    assert at["d"] == at["b"]


@pytest.mark.parametrize("case", ["quantised", "no delay", "shut-off", "blown up"])
def test_the_drives_own_periods_are_the_engines_period_loop(setup, monkeypatch, case):
    """The drive's ``clock_periods`` (its periods in Python's floats, the plant by three rows of
    expm(M T)) against the engine's own period loop with ``apply`` (13-by-13 products): the same
    events and modes, the same status and shut-off instants, the same states to 1e-12 of each
    state's largest value; and it really ran (no period of its own, a different piece count)."""
    from dataclasses import replace

    from nutrunner_helpers.models.screw import joint_stiffness

    params, s, tun = setup
    k_j, w = joint_stiffness(params.screw), tun.n * params.tasks["clamping_control"]["reference"]
    kw, settings, t_end = {}, s, 0.05
    if case == "no delay":
        settings = replace(s, delay=0)
    elif case == "shut-off":
        kw, t_end = {"target": 2.0}, 0.5
    elif case == "blown up":
        tun = replace(tun, kp_i=40 * tun.kp_i)
        kw = {"saturate": False}

    def run():
        drive = D.SampledDrive(params, tun, settings, speed=w, joint_rate=k_j, **kw)
        return drive, D.simulate_drive(drive, t_end)

    calls = []
    own = D.SampledDrive.clock_periods
    monkeypatch.setattr(D.SampledDrive, "clock_periods", lambda self, *a: calls.append(1) or own(self, *a))
    d_fast, fast = run()
    assert calls, "the drive's own periods did not run"
    monkeypatch.setattr(D.SampledDrive, "clock_periods", None)
    d_slow, slow = run()
    assert fast.status == slow.status == {"shut-off": "stopped", "blown up": "unstable"}.get(case, "horizon")
    assert [e[1:] for e in fast.events] == [e[1:] for e in slow.events]
    assert [e[0] for e in fast.events] == [e[0] for e in slow.events]
    assert (d_fast.t_detect, d_fast.t_release) == (d_slow.t_detect, d_slow.t_release)
    if case == "shut-off":
        assert d_fast.t_detect is not None and d_fast.t_release is not None
    scale = np.max(np.abs(slow.x), axis=1, keepdims=True) + 1e-300
    assert fast.x.shape == slow.x.shape and np.max(np.abs(fast.x - slow.x) / scale) <= 1e-12
    assert abs(fast.peak("current") - slow.peak("current")) <= 1e-12 * abs(slow.peak("current"))
