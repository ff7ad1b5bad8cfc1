"""Exact peaks, overshoot and instants against dense Radau, and their independence of the grid.

The exact solver reads peaks and crossing instants from the closed form of
each linear piece (roots of the derivative).  The reference is Radau at
rtol 1e-10, sampled densely around each peak, so that its own sampling error
(half the curvature times the step squared) is far below the 1e-6 tolerance.
"""
import numpy as np
import pytest

from nutrunner_helpers import tasks as T
from nutrunner_helpers.models.simulation import simulate

REL = 1e-6


def _parabola_max(t, y):
    """The vertex of the parabola through the largest sample and its neighbours (error O(dt^3))."""
    k = int(np.argmax(y))
    if k == 0 or k == len(y) - 1:          # a peak at an end of the run is that sample
        return float(y[k])
    y0, y1, y2 = y[k - 1], y[k], y[k + 1]
    den = y0 - 2 * y1 + y2
    return float(y1 - 0.125 * (y2 - y0) ** 2 / den) if den < 0 else float(y1)


def _radau_peak(res, signal, t_peak, span=4.0, n=8000):
    """The peak of a Radau run of the same loop, sampled densely up to ``span * t_peak``.

    Radau's dense output is less accurate than its steps, so the steps are
    kept short; the peak between samples is the parabola's vertex."""
    horizon = span * t_peak
    ref = simulate(res.loop, horizon, method="Radau", rtol=1e-10, atol=1e-12, n_samples=n,
                   max_step=horizon / 2000)
    return _parabola_max(ref.t, ref[signal])


@pytest.mark.reference      # Radau at rtol 1e-10, seconds of CPU: a step of CI (pytest -m reference)
def test_speed_pi_peak_current_and_overshoot_against_radau(params):
    res, met = T.speed_pi(params)
    t_i, i_pk = res.extremum("current", "max")
    ref_i = _radau_peak(res, "current", t_i)
    assert met["peak_current"] == pytest.approx(ref_i, rel=REL)
    assert met["peak_current"] == pytest.approx(7.268, abs=5e-4), "the issue's dense Radau value"
    t_w, w_pk = res.extremum("speed_motor", "max")
    r = params.tasks["speed_pi"]["reference"]
    # the speed peak is broad: a window around it, sampled densely
    # Radau's dense output is less accurate than its steps: keep the steps short around the peak
    ref = simulate(res.loop, 1.5 * t_w, method="Radau", rtol=1e-10, atol=1e-12, n_samples=20000,
                   max_step=t_w / 2000)
    ov_ref = 100 * (_parabola_max(ref.t, ref["speed_motor"]) - r) / r
    assert met["overshoot"] == pytest.approx(ov_ref, rel=REL, abs=1e-9)


@pytest.mark.reference      # Radau at rtol 1e-10, seconds of CPU: a step of CI (pytest -m reference)
def test_p_only_clamping_peak_output_speed_against_radau(params):
    res, met = T.clamping_run(params, T.clamping_controller(params, "P"))
    t_pk, _ = res.extremum("speed_out", "max")
    assert met["peak_speed_out"] == pytest.approx(_radau_peak(res, "speed_out", t_pk, span=2.0, n=20000), rel=REL)


def test_clamping_pi_peak_current_against_radau(params):
    res, met = T.clamping_run(params, T.clamping_controller(params, "PI"))
    t_pk, _ = res.extremum("current", "max")
    ref = simulate(res.loop, max(4 * t_pk, 1e-3), method="Radau", rtol=1e-10, atol=1e-12, n_samples=8000,
                   max_step=1e-5)
    assert met["peak_current"] == pytest.approx(_parabola_max(ref.t, ref["current"]), rel=REL)
    m = params.motor
    # at t = 0 the rotor stands and the P part gives the full supply: i = U/R
    assert met["peak_current"] == pytest.approx(params.tasks["limits"]["voltage_max"] / m.R, rel=1e-12)


@pytest.mark.reference      # Radau at rtol 1e-10, seconds of CPU: a step of CI (pytest -m reference)
def test_settling_and_crossing_instants_against_radau(params):
    res, met = T.speed_pi(params)
    r = params.tasks["speed_pi"]["reference"]
    ref = simulate(res.loop, params.tasks["speed_pi"]["t_end"], method="Radau", rtol=1e-10, atol=1e-12,
                   n_samples=60000, max_step=1e-4)
    y, t = ref["speed_motor"], ref.t
    out = np.flatnonzero(np.abs(y - r) > 0.02 * r)
    k = int(out[-1])
    t_settle_ref = float(np.interp(0.02 * r, [abs(y[k + 1] - r), abs(y[k] - r)], [t[k + 1], t[k]]))
    assert met["settling_time"] == pytest.approx(t_settle_ref, rel=1e-5)  # linear interpolation of the reference


@pytest.mark.parametrize("case", ["speed_pi", "clamp_P", "clamp_PI"])
def test_a_coarser_grid_does_not_change_a_peak(params, case):
    def run(n):
        if case == "speed_pi":
            return T.speed_pi(params, n_samples=n)[1]
        ctrl = T.clamping_controller(params, case.split("_")[1])
        return T.clamping_run(params, ctrl, n_samples=n)[1]

    coarse, fine = run(60), run(6000)
    for key in ("peak_current", "peak_voltage", "overshoot", "settling_time"):
        assert coarse[key] == pytest.approx(fine[key], rel=1e-9, abs=1e-12, nan_ok=True), key
    if case != "speed_pi":
        assert coarse["peak_speed_out"] == pytest.approx(fine["peak_speed_out"], rel=1e-9)


def test_a_limit_touched_within_one_output_step_is_found(params):
    """Notebook 03's tuning map at P = 0.216 V·s/rad, I = 120 V/rad: the voltage sits on its
    lower limit for 0.65 ms, inside one step of a 100-sample grid (3 ms).  The event search steps at
    the mode's fine step, not the output grid's, so a coarse run finds the same switches, and
    reads the same overshoot and settling time, as a fine one; Radau finds them too."""
    def run(n):
        return T.speed_pi(params, kp=0.216, ki=120.0, n_samples=n)

    (coarse, m_c), (fine, m_f) = run(100), run(2000)
    t_end = float(coarse.t[-1])
    events = [(t, name) for t, name, _ in fine.events]
    assert len(events) >= 2 and events[1][0] - events[0][0] < t_end / 100, \
        "the episode must be shorter than the coarse grid's step, or this test tests nothing"
    assert [n for _, n in events] == [n for _, n, _ in coarse.events]
    assert [t for t, _, _ in coarse.events] == pytest.approx([t for t, _ in events], rel=1e-9)
    for key in ("overshoot", "peak_current", "settling_time"):
        assert m_c[key] == pytest.approx(m_f[key], rel=1e-9), key
    t_w = coarse.extremum("speed_motor", "max")[0]
    ref = simulate(coarse.loop, 1.5 * t_w, method="Radau", rtol=1e-10, atol=1e-12, n_samples=20000,
                   max_step=t_w / 2000)
    r = params.tasks["speed_pi"]["reference"]
    assert m_c["overshoot"] == pytest.approx(100 * (_parabola_max(ref.t, ref["speed_motor"]) - r) / r, rel=1e-6)
    u, u_min = ref["voltage"], params.tasks["limits"]["voltage_min"]
    assert [n for _, n in events[:2]] == ["lo", "in"], "down to the lower voltage limit and back"
    on_limit = ref.t[np.abs(u - u_min) <= 1e-9 * np.abs(u).max()]      # Radau's samples on the limit
    dt = float(ref.t[1] - ref.t[0])
    assert on_limit[0] == pytest.approx(events[0][0], abs=dt) and on_limit[-1] == pytest.approx(events[1][0], abs=dt)


def test_a_blown_up_chunk_does_not_hide_a_limit_at_its_start(params, monkeypatch):
    """Pure I control (P = 0, I = 500 V/rad) on the motor: the linear mode is unstable, and one
    chunk of the run grows to 1e10 before its end.  The round-off floor of the lower voltage
    limit (on which the run starts) is taken at each sample, so the chunk's end does not raise
    it at the start: the voltage reaches 0 V again at Radau's instant (it peaks at 4.2 V at 1 ms)."""
    from nutrunner_helpers.solver import hybrid as H

    monkeypatch.setattr(H, "_MAX_EVENTS", 3)          # the first events are all this test reads
    res, _ = T.speed_pi(params, kp=0.0, ki=500.0, t_end=30.0)
    t_lo, name, _ = res.events[0]
    assert name == "lo"
    ref = simulate(res.loop, 1.5 * t_lo, method="Radau", rtol=1e-10, atol=1e-12, n_samples=1001,
                   max_step=t_lo / 1000)
    u = ref["voltage"]
    first_on = ref.t[int(np.argmax((ref.t > 0.5 * t_lo) & (np.abs(u) <= 1e-9 * np.abs(u).max())))]
    dt = float(ref.t[1] - ref.t[0])
    assert first_on == pytest.approx(t_lo, abs=1.01 * dt), "Radau's first sample on 0 V, one sample after the event"
    assert u.max() < params.tasks["limits"]["voltage_max"], "the upper limit is not reached before"


def test_an_unstable_loops_peaks_do_not_depend_on_the_samples(params):
    """Notebook 03's map at P = 0.02 V·s/rad, I = 140 V/rad: the linear loop is unstable and swings
    between its voltage limits (about a hundred switches in 60 ms).  Its peak current is read from the
    closed form like a stable loop's: the same on 100 samples as on 2000 (their samples read 1.60 A
    and 6.76 A), and Radau's, densely sampled, up to its sampling error."""
    (coarse, m_c), (fine, m_f) = (T.speed_pi(params, kp=0.02, ki=140.0, n_samples=n) for n in (100, 2000))
    assert m_c["status"] == "unstable" and len(coarse.events) > 50, "the case must be the unstable, switching one"
    for key in ("peak_current", "peak_voltage", "overshoot"):
        assert m_c[key] == pytest.approx(m_f[key], rel=1e-9), key
    t_peak = max((coarse.extremum("current", k)[0] for k in ("max", "min")),
                 key=lambda t: abs(coarse.at("current", t)))
    ref = simulate(coarse.loop, 1.05 * t_peak, method="Radau", rtol=1e-10, atol=1e-12, n_samples=5001,
                   max_step=t_peak / 5000)
    i = np.abs(ref["current"])
    assert m_c["peak_current"] == pytest.approx(_parabola_max(ref.t, i), rel=1e-5)
    assert float(np.max(np.abs(coarse["current"]))) < 0.5 * m_c["peak_current"], \
        "the coarse samples must miss the peak, or this test tests nothing"
