"""The two-node heat model against other routes: Radau at a tight tolerance, the
modal closed form, the balance in steady state, the datasheet's rated point."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from nutrunner_helpers import thermal as th, workshift as ws
from nutrunner_helpers.course.exercises_heat import derated_current
from nutrunner_helpers.loading.parameters import ParameterError, load_parameters
from nutrunner_helpers.loading.units import absolute_temperature_to_kelvin, kelvin_to


@pytest.fixture(scope="module")
def params():
    return load_parameters()


@pytest.fixture(scope="module")
def net(params):
    return th.network(params, params.tasks["heat"]["rated_r_th2_reduction"])


def _rhs(net, i_sq, p_h):
    """The network's equations written out as in the module docstring (R(T) included)."""
    def f(t, x):
        T_w = net.T_amb + x[0]
        p_w = i_sq * net.R0 * (1 + net.alpha * (T_w - net.T0))
        q12 = (x[0] - x[1]) / net.R1
        return [(p_w - q12) / net.C1, (p_h + q12 - x[1] / net.R2) / net.C2]
    return f


def test_temperatures_load_with_their_offset(params):
    m = params.motor
    assert m.T_amb == pytest.approx(295.15, abs=1e-12) and m.T_w_max == pytest.approx(398.15, abs=1e-12)
    assert params.materials.T_ref_cu == pytest.approx(293.15, abs=1e-12)
    assert absolute_temperature_to_kelvin(77.0, "°F") == pytest.approx(298.15, abs=1e-12)
    assert kelvin_to(398.15, "°C") == pytest.approx(125.0, abs=1e-12)
    # copper's coefficient was printed per degree Celsius: a difference, no offset
    assert params.materials.alpha_cu == pytest.approx(3.93e-3, rel=1e-12)


def test_a_temperature_in_a_wrong_unit_is_refused(tmp_path):
    import shutil

    from nutrunner_helpers.loading.parameters import DATA_DIR

    d = tmp_path / "data"
    shutil.copytree(DATA_DIR, d)
    path = d / "motors" / "4490H.yaml"
    text = path.read_text(encoding="utf-8")
    path.write_text(text.replace('symbol: T_amb,           unit: "°C"', 'symbol: T_amb,           unit: "V"'),
                    encoding="utf-8")
    with pytest.raises(ParameterError, match=r"4490H\.yaml: rows\.ambient_temperature.*absolute temperature"):
        load_parameters(data_dir=d)
    path.write_text(text.replace('"024B": 125,', '"024B": -400,'), encoding="utf-8")
    with pytest.raises(ParameterError, match=r"winding_temperature_max.*outside the physical range"):
        load_parameters(data_dir=d)


def test_step_response_closed_form_against_radau(net):
    """Two exponentials with the modal time constants against Radau at rtol 1e-10."""
    frozen = th.ThermalNetwork(**{**net.__dict__, "alpha": 0.0})   # the closed form holds R fixed
    p_w, p_h = 20.0, 5.0
    t = np.linspace(0.0, 6000.0, 61)
    closed = th.step_response(frozen, t, p_w, p_h)
    ref = solve_ivp(_rhs(frozen, p_w / frozen.R0, p_h), (0, t[-1]), [0.0, 0.0], method="Radau",
                    t_eval=t, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(closed, ref.y, rtol=1e-7, atol=1e-7)
    # and it has the two time constants: after 10 fast constants only the slow mode is left
    tau_fast, tau_slow = th.time_constants(frozen)
    later = t[t > 10 * tau_fast]
    gap = (th.step_response(frozen, [1e9], p_w, p_h)[:, 0][:, None] - th.step_response(frozen, later, p_w, p_h))
    ratios = gap[0, 1:] / gap[0, :-1]
    np.testing.assert_allclose(ratios, math.exp(-(later[1] - later[0]) / tau_slow), rtol=1e-6)


def test_modes_differ_from_the_printed_time_constants(params, net):
    """The coupled network's modes are not tau_w1, tau_w2 themselves (they interact)."""
    tau_fast, tau_slow = th.time_constants(net)
    m = params.motor
    assert tau_fast < m.tau_w1 and tau_slow < m.tau_w2
    # product of the modes = C1 C2 R1 R2 / (1 + R2/R1 + C2 R2... ) : det of A
    A, _ = th.matrices(net)
    assert tau_fast * tau_slow == pytest.approx(1 / np.linalg.det(A), rel=1e-12)


def test_exact_piece_with_hot_copper_against_radau(net):
    """One piece with i^2 R(T) (linear in T_w): the matrix exponential against Radau."""
    i_sq, p_h = 40.0 ** 2, 3.0
    x = th.propagate(net, [5.0, 2.0], 30.0, i_sq, p_h)
    ref = solve_ivp(_rhs(net, i_sq, p_h), (0, 30.0), [5.0, 2.0], method="Radau", rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(x, ref.y[:, -1], rtol=1e-8)


def test_steady_state_against_its_closed_form(net):
    i_sq, p_h = 9.0 ** 2, 4.0
    th_w = th.steady_state(net, i_sq, p_h)[0]
    r_amb = net.R0 * (1 + net.alpha * (net.T_amb - net.T0))
    closed = (i_sq * r_amb * (net.R1 + net.R2) + p_h * net.R2) / (1 - net.alpha * i_sq * net.R0 * (net.R1 + net.R2))
    assert th_w == pytest.approx(closed, rel=1e-12)
    # beyond the runaway current there is no steady state
    i_run = 1.0 / math.sqrt(net.alpha * net.R0 * (net.R1 + net.R2))
    assert np.isinf(th.steady_state(net, (1.01 * i_run) ** 2)[0])
    assert np.isfinite(th.steady_state(net, (0.99 * i_run) ** 2)[0])


def _rated_tolerance(params):
    """Half a unit of each printed digit that enters the rated point, propagated (first order)."""
    import dataclasses

    m = params.motor
    half = th.printed_half_units(m)
    base = th.rated_point(params)["T_w"]
    total = 0.0
    for attr, h in half.items():
        moved = dataclasses.replace(params, motor=dataclasses.replace(m, **{attr: getattr(m, attr) + h}))
        total += abs(th.rated_point(moved)["T_w"] - base)
    return total


def test_rated_current_reproduces_the_maximum_winding_temperature(params):
    """The datasheet's own definition: I_N at 22 °C, R_th2 reduced by 25 %, gives +125 °C."""
    tol = _rated_tolerance(params)
    assert 1.0 < tol < 10.0                       # a few kelvin from the printed digits
    rp = th.rated_point(params)
    assert abs(rp["T_w"] - params.motor.T_w_max) <= tol
    # the check can fail: copper loss alone, or R_th2 as printed, miss it by far more
    assert abs(th.rated_point(params, with_friction=False)["T_w"] - params.motor.T_w_max) > 3 * tol
    assert abs(th.rated_point(params, r_th2_reduction=0.0)["T_w"] - params.motor.T_w_max) > 3 * tol
    # second route: the current that holds 125 °C at 22 °C, solved in closed form
    assert derated_current(params, params.motor.T_amb) == pytest.approx(params.motor.I_N, rel=0.02)


def test_printed_half_units_read_the_digits_as_printed():
    """Against the digits read by hand off each sheet (a trailing zero counts)."""
    rpm = 2 * math.pi / 60
    m = load_parameters("4490H-024B").motor                 # R 0.22 Ω, R_th2 3.9 K/W, C_v 7.72e-4 mNm/min⁻¹, n_N 9650
    half = th.printed_half_units(m)
    assert half["R"] == pytest.approx(0.005, rel=1e-12)
    assert half["R_th2"] == pytest.approx(0.05, rel=1e-12)
    assert half["Cv"] == pytest.approx(0.005e-4 * 1e-3 / rpm, rel=1e-12)
    assert half["n_N"] == pytest.approx(0.5 * rpm, rel=1e-12)
    assert th.printed_half_units(load_parameters("4490H-048B").motor, ("R",))["R"] == pytest.approx(0.05, rel=1e-12)  # 0.7 Ω
    k = load_parameters("3564K-036B").motor                 # C_0 printed 1.10 mNm, tau_w2 1 175 s
    half = th.printed_half_units(k, ("C0", "tau_w2", "R"))
    assert half == pytest.approx({"C0": 0.005e-3, "tau_w2": 0.5, "R": 0.05}, rel=1e-12)


def test_rated_point_needs_a_rated_speed():
    """The 3564 K sheet prints no rated speed: the check says why, and nothing silently uses 0."""
    second = load_parameters("3564K-036B")
    assert second.motor.n_N is None
    assert th.rated_friction_loss(second.motor) is None
    why = th.rated_point_premise(second)
    assert why.startswith("not applicable to this motor") and "rated speed" in why
    with pytest.raises(ValueError, match="rated speed"):
        th.rated_point(second)
    # copper loss alone needs no speed, and uses the sheet's own 55 % reduction
    net = th.network(second, 0.55)
    assert th.rated_point(second, with_friction=False)["T_w"] == pytest.approx(
        th.rated_point(second, net, with_friction=False)["T_w"], rel=1e-12)
    assert th.rated_point_premise(load_parameters("4490H-024B")) is None
    # the exercise's balance has no friction loss to leave out
    T = second.tasks["heat"]["exercise_ambient_temperature"]
    assert derated_current(second, T, friction=False) == derated_current(second, T)


def test_periodic_steady_state_is_a_fixed_point_of_radau(params, net):
    pulse = th.Pulse(duration=2.0, i_sq=700.0, p_housing=0.5)
    period = 30.0
    pss = th.periodic_steady_state(net, pulse, period)
    x0 = pss["T_start"] - net.T_amb
    on = solve_ivp(_rhs(net, pulse.i_sq, pulse.p_housing), (0, pulse.duration), x0, method="Radau",
                   rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(on.y[:, -1], pss["T_peak"] - net.T_amb, rtol=1e-8)
    off = solve_ivp(_rhs(net, 0.0, 0.0), (0, period - pulse.duration), on.y[:, -1], method="Radau",
                    rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(off.y[:, -1], x0, rtol=1e-8)
    # the history from ambient converges to it (the slow mode has decayed after 40 of its constants;
    # the copper's R(T) slows the decay a little below the no-current modes)
    t, T = th.history(net, pulse, period, 40 * th.time_constants(net)[1], n_off=0)
    assert T[0, -1] == pytest.approx(pss["T_start"][0], abs=1e-6)


def test_max_rate_puts_the_peak_on_the_limit(net):
    pulse = th.Pulse(duration=2.0, i_sq=700.0)
    rate = th.max_rate(net, pulse)
    assert 0 < rate < 1 / pulse.duration
    assert th.periodic_steady_state(net, pulse, 1 / rate)["T_w_peak"] == pytest.approx(net.T_max, abs=1e-6)
    assert th.periodic_steady_state(net, pulse, 1 / (1.01 * rate))["T_w_peak"] > net.T_max
    assert th.max_rate(net, th.Pulse(duration=2.0, i_sq=1.0)) == math.inf       # never hot
    assert th.max_rate(net, th.Pulse(duration=60.0, i_sq=200.0 ** 2)) == 0.0     # one is too many


def test_lumped_pulse_against_the_full_waveform(params, net):
    """Replacing i^2(t) by its mean over the tightening: bounded against the sampled waveform."""
    t = ws.tightening(params, n_samples=4000)
    pulse = ws.report_pulse(params, t)
    x = np.array([40.0, 30.0])                    # a warm motor
    x_full = x.copy()
    for res in (t.rundown, t.clamping):
        i2 = res["current"] ** 2
        for k in range(len(res.t) - 1):
            x_full = th.propagate(net, x_full, res.t[k + 1] - res.t[k], 0.5 * (i2[k] + i2[k + 1]))
    x_lumped = th.propagate(net, x, pulse.duration, pulse.i_sq, 0.0)
    rise = x_full[0] - th.propagate(net, x, pulse.duration)[0]
    assert rise > 1.0
    assert abs(x_lumped[0] - x_full[0]) < 0.05 * rise


def test_heat_view_moves_its_lines(params):
    """The live view: a slider step moves the lines of the one figure and the readout."""
    import matplotlib
    matplotlib.use("Agg")
    from nutrunner_helpers.views.heat_view import HeatPanel

    panel = HeatPanel(params)
    fig = panel.fig
    before = panel.lines["report"].get_ydata().copy()
    panel.set(rate=1.0)
    heat = panel.last["heat"]
    after = panel.lines["report"].get_ydata()
    assert panel.fig is fig and not np.array_equal(before, after)
    assert "highest rate" in panel.readout.value
    # a hotter workshop lowers the highest rate
    panel.set(ambient=40.0)
    assert panel.last["heat"]["report"][2] < heat["report"][2]
    panel.set(resistance=0.0)
    assert panel.last["runs"]["report"].loss == 0.0


def test_heat_view_says_when_no_rate_is_too_high():
    """The 3564K-036B's cascade stays below the maximum even back to back: the readout says so, not 'inf'."""
    import matplotlib
    matplotlib.use("Agg")
    from nutrunner_helpers.views.heat_view import HeatPanel

    second = load_parameters("3564K-036B")
    assert not ws.failure(ws.cascade_tightening(second)), "the cascade tightening must end normally"
    panel = HeatPanel(second)
    panel.set(rate=2.0)
    heat = panel.last["heat"]
    assert np.isinf(heat["cascade"][2]) and np.isfinite(heat["report"][2])
    assert "no rate limit" in panel.readout.value and "inf" not in panel.readout.value



@pytest.mark.parametrize("sign", [1.0, -1.0], ids=["forward", "braking backwards"])
def test_pulse_heats_the_housing_as_the_rated_point_does(params, sign):
    """Held at the rated speed, the pulse's housing loss is rated_point's ``(C_0 + C_v n_N) n_N``.

    Both friction rows, not C_v alone: ``C_v w^2`` would miss the sheet's ``C_0 n_N`` (for the 4490 H
    024 B, 4.96 of the 12.4 mN m at 9650 min^-1).  A backwards turn is a loss too.
    """
    m = params.motor
    t = np.linspace(0.0, 0.2, 21)
    sig = {"current": np.zeros_like(t), "speed_motor": np.full_like(t, sign * m.n_N)}
    run = type("R", (), {"status": "ok", "flags": [], "t": t, "__getitem__": lambda self, k: sig[k]})()
    pulse = th.pulse_from_runs(params, [run])
    p_rated = th.rated_point(params)["p_friction"]
    assert pulse.p_housing == pytest.approx(p_rated, rel=1e-12)
    assert abs(pulse.p_housing - m.Cv * m.n_N ** 2) > 0.3 * p_rated      # the viscous term alone fails


def test_a_winding_already_past_its_limit_has_no_time_left():
    """theta0 above the limit with a steady state below it: 0 s, not "never" (inf)."""
    net = th.network(load_parameters())
    rise = net.T_max - net.T_amb
    i_small = 0.0                                         # no current: it only cools
    assert th.time_to_limit(net, i_small, theta0=(rise + 5.0, rise)) == 0.0
    assert th.time_to_limit(net, i_small, theta0=(0.0, 0.0)) == math.inf
