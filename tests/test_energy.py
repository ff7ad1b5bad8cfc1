"""Energy of one tightening: eq. (55) against the whole cycle (issue 11, item 5).

Each test holds :func:`energy.cycle_energy` against a route that does not
use it: a hand-integrated power, the energy balance of each phase (terms
from the mechanical states), or the quasi-static closed form of the rundown.
"""
import numpy as np
import pytest

from nutrunner_helpers import energy, tasks
from nutrunner_helpers.loading.parameters import BatteryParams


class _Run:
    """The two signals and the time axis that cycle_energy reads."""

    def __init__(self, t, voltage, current):
        self.t = np.asarray(t, float)
        self._s = {"voltage": np.broadcast_to(voltage, self.t.shape).astype(float),
                   "current": np.broadcast_to(current, self.t.shape).astype(float)}

    def __getitem__(self, name):
        return self._s[name]


BATTERY = BatteryParams(voltage=24.0, capacity=2.5 * 3600.0)      # 216 kJ


def test_constant_power_by_hand():
    # rundown: 24 V x 10 A for 1.5 s = 360 J; clamping 24 V x 5 A for 0.5 s = 60 J
    run = _Run(np.linspace(0, 1.5, 7), 24.0, 10.0)
    clamp = _Run(np.linspace(0, 0.5, 5), 24.0, 5.0)
    out = energy.cycle_energy(run, clamp, BATTERY)
    assert out["rundown"] == pytest.approx(360.0, rel=1e-12)
    assert out["clamping"] == pytest.approx(60.0, rel=1e-12)
    assert out["cycle_eq55"] == pytest.approx(120.0, rel=1e-12)
    assert out["cycle"] == pytest.approx(420.0, rel=1e-12)
    assert out["nuts_eq55"] == pytest.approx(216000.0 / 120.0, rel=1e-12)
    assert out["nuts_cycle"] == pytest.approx(216000.0 / 420.0, rel=1e-12)
    assert out["rundown_over_clamping"] == pytest.approx(6.0, rel=1e-12)


def test_equal_phases_give_equal_counts():
    # where eq. (55)'s assumption holds, both counts agree
    run = _Run(np.linspace(0, 2.0, 11), 12.0, np.linspace(0, 4.0, 11))   # ramp: V I T / 2 = 48 J
    clamp = _Run(np.linspace(0, 1.0, 3), 24.0, 2.0)                     # 48 J
    out = energy.cycle_energy(run, clamp, BATTERY)
    assert out["rundown"] == pytest.approx(48.0, rel=1e-12)
    assert out["nuts_cycle"] == pytest.approx(out["nuts_eq55"], rel=1e-12)


def test_energy_fed_back_counts_negative():
    run = _Run([0.0, 1.0, 2.0], 10.0, [1.0, 1.0, -1.0])   # +10 J, then 0 J net over the second second
    clamp = _Run([0.0, 1.0], 10.0, 1.0)
    assert energy.cycle_energy(run, clamp, BATTERY)["rundown"] == pytest.approx(10.0, rel=1e-12)


@pytest.fixture(scope="module")
def phases(params):
    """Each phase on a grid and on one twice as fine: (coarse, fine) pairs."""
    runs = [tasks.rundown_pi(params, n_samples=n)[0] for n in (3200, 6400)]
    clamps = [tasks.final_tightening(params, n_samples=n)[0] for n in (10000, 20000)]
    for name, res in (("rundown", runs[1]), ("final tightening", clamps[1])):
        assert res.status in ("ok", "target reached") and not res.flags, f"{name}: {res.status} {res.flags}"
    return runs, clamps


def test_each_phase_closes_its_energy_balance(phases):
    """The electrical energy of each phase equals the sum of its losses and stored energies.

    The parts come from the mechanical states, the total from voltage and
    current.  Pointwise the balance is exact, so what is left is the trapezoid
    rule's O(h^2) error.  Doubling the grid divides a pure h^2 residual by 4:
    then the fine residual is (r_coarse - r_fine)/3 (Richardson).  The
    tolerance is twice that, which still fails when the residual does not
    shrink at least 2.5 times (a term missing from the balance does not shrink).
    """
    runs, clamps = phases
    out = energy.cycle_energy(runs[1], clamps[1], BATTERY)
    for name, (coarse, fine) in (("rundown", runs), ("clamping", clamps)):
        r_c, r_f = (energy.energy_split(res)["residual_relative"] for res in (coarse, fine))
        split = energy.energy_split(fine)
        tol = 2 * abs(r_c - r_f) / 3
        assert tol < 1e-3, f"{name}: the grid is too coarse for a meaningful balance"
        assert out[name] == pytest.approx(split["electrical"] - split["residual"], rel=tol), name


def test_rundown_against_quasi_static_closed_form(params, phases):
    """The rundown costs a w2^2 integrated over the profile, to within the lag's effect.

    The simulation lags the ramps by e_ramp of the flat speed; the power goes
    with w2^2, so the lag moves the energy by at most 2 e_ramp times the share
    of the energy spent on the ramps.
    """
    run = phases[0][0]
    res, met = tasks.rundown_pi(params)
    prof = tasks.rundown_profile(params)
    n = tasks.gear_ratios(params)["n"]
    t = np.linspace(prof.times[0], prof.times[-1], 20001)
    r = prof(t)
    e_qs = energy.quasi_static_energy(params.motor, params.drivetrain, n, t, r)
    ramps = np.abs(np.gradient(r, t)) > 1e-9
    ramp_share = energy.quasi_static_energy(params.motor, params.drivetrain, n, t, np.where(ramps, r, 0.0)) / e_qs
    tol = 2 * met["ramp_error_closed_form"] / 100 * ramp_share
    e_sim = energy.cycle_energy(run, run, BATTERY)["rundown"]
    assert e_sim == pytest.approx(e_qs, rel=tol)


def test_eq55_assumption_fails_for_the_workbooks_rundown(params, phases):
    run, clamp = phases[0][1], phases[1][1]
    out = energy.cycle_energy(run, clamp, params.battery, params.tasks["energy"]["phases_per_clamping"])
    # eq. (55) holds only if the rundown costs one clamping; ours costs well over that
    assert out["rundown_over_clamping"] > 1.5
    assert out["nuts_cycle"] < out["nuts_eq55"]
    assert out["nuts_eq55"] == pytest.approx(
        params.battery.voltage * params.battery.capacity / (2 * out["clamping"]), rel=1e-12)
