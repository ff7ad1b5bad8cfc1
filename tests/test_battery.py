"""The pack model and the solver's source resistance against other routes."""
import math

import numpy as np
import pytest
from scipy.integrate import quad

from nutrunner_helpers import battery as bat, checks, tasks, workshift as ws
from nutrunner_helpers.course.exercises_heat import derated_current
from nutrunner_helpers.loading.parameters import load_parameters


@pytest.fixture(scope="module")
def params():
    return load_parameters()


@pytest.fixture(scope="module")
def pk(params):
    return bat.pack(params)


def test_pack_from_its_cells(params, pk):
    b = params.battery
    assert pk.resistance == pytest.approx(6 * b.cell_resistance + b.pack_resistance, rel=1e-12)
    assert pk.cutoff == pytest.approx(15.0, rel=1e-12)
    assert bat.ocv(pk, 1.0) == pytest.approx(6 * 4.175, rel=1e-12)
    # the pack's energy: the exact integral of the table against adaptive quadrature
    ref = quad(lambda s: float(bat.ocv(pk, s)), 0.0, 1.0, points=list(pk.soc), limit=200,
               epsabs=1e-12, epsrel=1e-13)[0]
    assert bat.ocv_energy(pk, 1.0, 0.0) == pytest.approx(pk.capacity * ref, rel=1e-12)
    assert bat.ocv_energy(pk, 0.73, 0.21) == pytest.approx(
        pk.capacity * quad(lambda s: float(bat.ocv(pk, s)), 0.21, 0.73, points=list(pk.soc), limit=200,
                           epsabs=1e-12, epsrel=1e-13)[0], rel=1e-12)


def test_energy_balance_closes_over_many_table_points(pk):
    """chemical (from the state of charge) = terminal + loss (in time), to 1e-9."""
    t = np.linspace(0.0, 3000.0, 31)
    i_b = 2.5 + 1.5 * np.sin(np.arange(30))                    # a charge that crosses many table points
    i_b[5] = -3.0                                              # and some charging
    out = bat.discharge(pk, 0.95, t, i_b)
    assert out["soc"][-1] < 0.2                                # it did cross many points
    assert abs(out["residual"]) <= 1e-9 * out["chemical"]
    # the terminal energy is not the chemical one held at the start: the route matters
    assert abs(float(bat.ocv(pk, 0.95)) * np.sum(i_b * np.diff(t)) - out["chemical"]) > 1e-3 * out["chemical"]


def test_energy_balance_of_one_tightening(params, pk):
    t = ws.tightening(params, pk, 0.5)
    out = ws.energy_balance(pk, t)
    assert abs(out["residual"]) <= 1e-9 * out["chemical"]
    # the terminal energy is the motor's electrical input (a trapezoid of u i: its own route)
    assert out["terminal"] == pytest.approx(t.motor, rel=2e-3)
    assert out["loss"] == pytest.approx(t.loss, rel=2e-3)


def test_battery_current_from_the_power_balance(pk):
    u0 = 23.0
    i = np.array([0.0, 5.0, 40.0, 80.0])
    p_full = (u0 - pk.resistance * i) * i                     # full duty: the terminal feeds the motor
    np.testing.assert_allclose(bat.battery_current(pk, u0, p_full), i, rtol=1e-12, atol=1e-12)
    p = np.array([-100.0, 10.0, 500.0])
    ib = bat.battery_current(pk, u0, p)
    np.testing.assert_allclose(bat.terminal_voltage(pk, u0, ib) * ib, p, rtol=1e-12)
    assert np.isnan(bat.battery_current(pk, u0, 1.01 * u0 ** 2 / (4 * pk.resistance)))


@pytest.mark.parametrize("r_s", [0.05, 0.1316, 0.2])
def test_source_resistance_exact_against_radau(params, r_s):
    """The clamping from a sagging source: the exact solver against Radau at rtol 1e-10."""
    u_ocv = 22.0
    ex, _ = tasks.final_tightening(params, u_max=u_ocv, source_resistance=r_s, n_samples=4000)
    ref, _ = tasks.final_tightening(params, u_max=u_ocv, source_resistance=r_s, method="Radau",
                                    rtol=1e-10, atol=1e-12, n_samples=4000)
    assert ex.status == ref.status == "target reached"
    assert ex.stop_time == pytest.approx(ref.stop_time, rel=1e-8)
    for name in ("current", "voltage", "speed_out"):
        assert ex.at(name, 0.3) == pytest.approx(np.interp(0.3, ref.t, ref[name]), rel=1e-5, abs=1e-6)
    # the inrush at standstill: the terminal voltage divides between the pack and the winding
    R = params.motor.R
    assert ex["current"][0] == pytest.approx(u_ocv / (R + r_s), rel=1e-12)
    assert ex["voltage"][0] == pytest.approx(u_ocv * R / (R + r_s), rel=1e-12)


def test_stall_against_a_sagging_source(params):
    """Too weak a source stalls the clamping: the held torque is n k_M OCV / (R + R_s) at rest."""
    from nutrunner_helpers.models.drivetrain import gear_ratio

    u_ocv, r_s = 22.0, 0.4
    res, met = tasks.final_tightening(params, u_max=u_ocv, source_resistance=r_s, t_max=3.0)
    assert res.status == "did not reach the target torque within t_max"
    m = params.motor
    stall = gear_ratio(params) * m.kM * u_ocv / (m.R + r_s)
    assert met["torque_end"] == pytest.approx(stall, rel=1e-4)
    assert res["voltage"][-1] == pytest.approx(u_ocv * m.R / (m.R + r_s), rel=1e-4)


def test_zero_source_resistance_is_the_ideal_supply(params):
    a, _ = tasks.final_tightening(params)
    b, _ = tasks.final_tightening(params, u_max=params.tasks["limits"]["voltage_max"], source_resistance=0.0)
    assert a.stop_time == b.stop_time and np.array_equal(a["current"], b["current"])


def test_the_sagging_pack_costs_tightenings(params, pk):
    pc = ws.per_charge(params, pk, [1.0, 0.5, 0.1, 0.02])
    assert pc["pack"] < pc["ideal"] < pc["eq55"]
    assert 0.0 < pc["soc_stop"] < 0.2
    assert np.all(np.diff(pc["charge"]) > 0)                   # an emptier pack draws more charge each time
    # a pack without resistance and full to the end only loses the OCV's fall below 24 V
    stiff = pk.with_resistance(0.0)
    assert ws.tightening(params, stiff, 0.5).loss == 0.0


def test_exercise_17_rejects_the_common_mistakes(params):
    T = params.tasks["heat"]["exercise_ambient_temperature"]
    right = derated_current(params, T)
    assert checks.exercise_17_derated_current(params, right)
    assert checks.exercise_17_derated_current(params, float(f"{right:.3g}"))
    for wrong, word in ((derated_current(params, T, hot_resistance=False), "22 °C"),
                        (derated_current(params, T, reduction=False), "R_th2"),
                        (derated_current(params, T, friction=False), "friction"),
                        (derated_current(params, params.motor.T_amb), "hotter"),
                        (1000 * right, "milli"), (None, "no answer"), ("6.35", "text"),
                        (math.nan, "finite"), (-right, "positive")):
        ans = checks.exercise_17_derated_current(params, wrong)
        assert not ans and word.lower() in ans.message.lower(), (wrong, ans)


@pytest.mark.parametrize("name, cells", [("4490H-024B", 6), ("4490H-048B", 12), ("3564K-036B", 9), ("3564K-012B", 3)])
def test_pack_follows_the_motor(name, cells):
    """The same cells per volt as the report's 6S pack on its 24 V winding."""
    p = load_parameters(name)
    u = p.tasks["limits"]["voltage_max"]
    assert bat.cells_in_series(p) == cells
    pk = bat.pack(p)
    assert bat.ocv(pk, 1.0) == pytest.approx(cells * p.battery.ocv_cell_voltage[-1], rel=1e-12)
    assert pk.resistance == pytest.approx(cells * p.battery.cell_resistance + p.battery.pack_resistance, rel=1e-12)
    # full charge stays within the report's pack's ratio of charged to nominal voltage
    assert bat.ocv(pk, 1.0) / u == pytest.approx(6 * p.battery.ocv_cell_voltage[-1] / p.battery.voltage, rel=0.05)
    sb = bat.supply_battery(p)
    assert sb.voltage == u and sb.capacity == p.battery.capacity


def test_exercise_17_on_a_sheet_without_rated_speed():
    p = load_parameters("3564K-036B")
    T = p.tasks["heat"]["exercise_ambient_temperature"]
    right = derated_current(p, T)
    assert checks.exercise_17_derated_current(p, float(f"{right:.3g}"))
    for wrong, word in ((derated_current(p, T, hot_resistance=False), "22 °C"),
                        (derated_current(p, T, reduction=False), "55 %"),
                        (derated_current(p, p.motor.T_amb), "hotter")):
        ans = checks.exercise_17_derated_current(p, wrong)
        assert not ans and word.lower() in ans.message.lower(), (wrong, ans)


def test_the_operator_file_describes_the_battery_file_s_pack():
    """operator.yaml's battery mass is for the pack of battery.yaml: its note names that cell count (it said 7 for a 6S pack)."""
    import re

    import yaml

    from nutrunner_helpers.loading.parameters import DATA_DIR
    cells = yaml.safe_load((DATA_DIR / "battery.yaml").read_text(encoding="utf-8"))["values"]["cells_in_series"]["value"]
    note = yaml.safe_load((DATA_DIR / "operator.yaml").read_text(encoding="utf-8"))["values"]["battery_mass"]["note"]
    counts = {int(c) for c in re.findall(r"(\d+) (?:Li-ion |18650 )*cells", note)} | {int(c) for c in re.findall(r"(\d+)S\d*P", note)}
    assert counts == {cells}, f"operator.yaml battery_mass note names {counts} cells, battery.yaml has {cells}"
