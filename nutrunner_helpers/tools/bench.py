"""Benchmark: the workbook's solver and slider against the alternatives, side by side.

``python -m nutrunner_helpers.bench [--format json] [--repeat N]``

Case: the final clamping of section 10 (the prefilter PI of data/tasks.yaml
with the screw's thread friction, stopped at the final aim torque); the
label is built from the parameters it runs.  All timings are medians
measured in this one run, so the ratios compare like with like on whatever
machine runs it.  This is a benchmark, not a test: nothing here passes or
fails.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time

import numpy as np

os.environ.setdefault("MPLBACKEND", "Agg")


def _median_time(fn, repeat):
    times = []
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def capability_timing(n: int = 1000, workers: int | None = None) -> dict:
    """Wall time of ``n`` Monte-Carlo tightenings of the capability test (hard joint, from snug).

    ``workers`` defaults to the cores, at most 2 (the results do not depend on it).

    Parameters
    ----------
    n : int, optional
        Tightenings timed (default 1000).
    workers : int, optional
        Processes (default ``None``: the cores, at most 2).
    """
    from ..loading.parameters import load_bolt, load_capability, load_parameters
    from ..studies.capability import iso_capability

    params, cap, bolt = load_parameters(), load_capability(), load_bolt()
    workers = min(2, os.cpu_count() or 1) if workers is None else workers
    iso_capability(params, cap, bolt, "hard", n=2, seed=0)              # warm caches once
    t0, c0 = time.perf_counter(), time.process_time()
    res = iso_capability(params, cap, bolt, "hard", n=n, seed=1, workers=workers)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return {"name": f"capability: {n} tightenings, hard joint, from snug, {workers} worker(s)",
            "tightenings": n, "workers": workers, "wall_s": wall, "parent_cpu_s": cpu,
            "ms_per_tightening": 1e3 * wall / n, "cm": res["capability"].cm}


def run(repeat: int = 15, short_horizon: float = 0.02) -> dict:
    """Timings of the clamping run: the exact solver against Radau, LSODA, RK45, python-control; the sliders.

    Parameters
    ----------
    repeat : int, optional
        Runs per case; the median is taken (default 15).
    short_horizon : float, optional
        Horizon [s] of the slow methods (RK45, python-control), whose times are scaled to the full
        run (default 0.02).

    Returns
    -------
    dict
        ``case``, ``stop_time_s``, ``cases`` (one dict a method: ``name``, ``median_ms``, ``rel_error``, ``note``)
        and the slider timings [ms].
    """
    import control

    from ..loading.parameters import load_parameters
    from ..models.simulation import control_nlsys, simulate
    from ..studies import tasks as T
    from ..views.widgets import clamping_view

    params = load_parameters()
    ctrl = T.clamping_controller(params, "PI+prefilter")
    target = params.tasks["stress_friction"]["target_torque_final"]
    mu = params.screw.mu
    clamp = lambda **kw: T.clamping_run(params, ctrl, target, mu=mu, **kw)

    # reference: Radau, rtol 1e-10
    t0 = time.perf_counter()
    ref, mref = clamp(method="Radau", rtol=1e-10, atol=1e-12)
    t_ref = time.perf_counter() - t0
    t_stop = ref.stop_time

    def errors(res, met):
        """Relative errors against the reference.  The final angle is nearly fixed by
        the stop condition itself, so the stop time and the whole output-speed trace
        are compared too."""
        w = np.interp(ref.t, res.t, res["speed_out"])
        return {"final_angle": abs(met["angle"] - mref["angle"]) / abs(mref["angle"]),
                "peak_current": abs(met["peak_current"] - mref["peak_current"]) / mref["peak_current"],
                "stop_time": abs(res.stop_time - t_stop) / t_stop,
                "speed_out_max": float(np.max(np.abs(w - ref["speed_out"])) / np.max(ref["speed_out"]))}

    cases = []
    t_wb, (res, met) = _median_time(lambda: clamp(), repeat)
    cases.append({"name": "workbook exact piecewise-linear", "median_ms": 1e3 * t_wb,
                  "rel_error": errors(res, met), "horizon_s": t_stop, "note": "full run, stop event"})

    for rtol, atol, tag in ((1e-3, 1e-6, "default tolerances"), (1e-8, 1e-10, "rtol 1e-8")):
        t_ls, (rls, mls) = _median_time(lambda: clamp(method="LSODA", rtol=rtol, atol=atol), max(3, repeat // 3))
        cases.append({"name": f"solve_ivp LSODA ({tag})", "median_ms": 1e3 * t_ls,
                      "rel_error": errors(rls, mls), "horizon_s": t_stop, "note": "full run, stop event"})

    # The simulation alone (no read-outs), exact against LSODA at rtol 1e-8: the exact run's exact
    # peaks and crossings cost it more than reading the LSODA run's samples costs LSODA.  Each run
    # builds its loop anew, as clamping_run does (a loop keeps its modes' propagators).
    task = params.tasks["clamping_control"]

    def fresh_loop():
        return T.drivetrain_loop(params, ctrl, task["reference"], k_j=None, mu=mu, stop_torque=target)

    t_sim, _ = _median_time(lambda: simulate(fresh_loop(), task["t_max"], n_samples=1500), repeat)
    t_sim_ls, _ = _median_time(lambda: simulate(fresh_loop(), task["t_max"], n_samples=1500, method="LSODA",
                                                rtol=1e-8, atol=1e-10), max(3, repeat // 3))
    simulation_only = {"exact_ms": 1e3 * t_sim, "lsoda_rtol_1e-8_ms": 1e3 * t_sim_ls, "lsoda_over_exact": t_sim_ls / t_sim,
                       "note": "simulate() alone on a new loop each run, same stop event, no read-outs"}
    loop = res.loop

    # Explicit methods crawl on the -1.2e6 1/s eigenvalue: run a short horizon and scale.
    scale = t_stop / short_horizon
    t_rk, _ = _median_time(lambda: simulate(loop, short_horizon, method="RK45", n_samples=50,
                                            rtol=1e-3, atol=1e-6), 3)
    cases.append({"name": "solve_ivp RK45 (default tolerances)", "median_ms": 1e3 * t_rk * scale,
                  "rel_error": None, "horizon_s": short_horizon,
                  "note": f"measured on {short_horizon} s, scaled x{scale:.1f} to the full run"})

    sys_ = control_nlsys(loop)
    tt = np.linspace(0.0, short_horizon, 51)
    r = np.asarray(loop.reference(tt))
    t_pc, _ = _median_time(lambda: control.input_output_response(sys_, tt, r, np.zeros(5)), 3)
    cases.append({"name": "python-control input_output_response (default RK45)",
                  "median_ms": 1e3 * t_pc * scale, "rel_error": None, "horizon_s": short_horizon,
                  "note": f"measured on {short_horizon} s, scaled x{scale:.1f}; no stop event"})
    cases.append({"name": "reference: solve_ivp Radau rtol 1e-10", "median_ms": 1e3 * t_ref,
                  "rel_error": None, "horizon_s": t_stop, "note": "one run"})

    # slider update on the heaviest view (clamping with friction, stop event), full Agg redraw
    import matplotlib.pyplot as plt

    panel = clamping_view(params, mu=mu)
    values = np.linspace(0.30, 0.45, max(repeat, 10))
    sims, totals = [], []
    panel.sliders["kp"].unobserve_all()
    for v in values:
        panel.sliders["kp"].value = float(v)
        panel.update(full_draw=True)
        sims.append(panel.timings[-1][0])
        totals.append(panel.timings[-1][1])
    plt.close(panel.fig)

    # notebook 14's slider: a whole tightening program (rundown, final step, shut-off, brake), full redraw
    from ..views.tightening_views import program_view

    panel14 = program_view(params)
    sims14, totals14 = [], []
    panel14.sliders["final_speed"].unobserve_all()
    for v in np.linspace(40.0, 80.0, max(repeat, 10)):
        panel14.sliders["final_speed"].value = float(v)
        panel14.update(full_draw=True)
        sims14.append(panel14.timings[-1][0])
        totals14.append(panel14.timings[-1][1])
    plt.close(panel14.fig)

    # notebooks 17 and 19: their first slider (the one the browser suite presses), full redraw
    from ..views.digital_view import DigitalPanel
    from ..views.heat_view import HeatPanel

    later = {}
    for tag, cls, name in (("17", HeatPanel, "rate"), ("19", DigitalPanel, "f_current")):
        pnl = cls(params)
        sl = pnl.sliders[name]
        sl.unobserve_all()
        start = float(sl.value)
        for k in range(1, max(repeat, 10) + 1):
            sl.value = start + k * float(sl.step)
            pnl.update(full_draw=True)
        later[tag] = (statistics.median(t[0] for t in pnl.timings[-max(repeat, 10):]),
                      statistics.median(t[1] for t in pnl.timings[-max(repeat, 10):]), name)
        plt.close(pnl.fig)

    wb = cases[0]["median_ms"]
    ratios = {c["name"]: c["median_ms"] / wb for c in cases[1:]}
    case = (f"clamping PI: P={ctrl.kp:.4g} V·s/rad, I={ctrl.ki:.4g} V/rad, K_pf={ctrl.prefilter:.5g},"
            f" mu={mu:g}, stop at {target:g} N m")
    return {"case": case,
            "slider_view": "notebook 09 clamping view (3 axes), P moved; simulation + set_data + full Agg redraw",
            "stop_time_s": t_stop, "cases": cases, "simulation_only": simulation_only,
            "slider_update_ms": 1e3 * statistics.median(totals),
            "slider_simulation_ms": 1e3 * statistics.median(sims),
            "slider14_view": "notebook 14 program view (3 axes, steps shaded), final speed moved; "
                             "simulation + set_data + full Agg redraw",
            "slider14_update_ms": 1e3 * statistics.median(totals14),
            "slider14_simulation_ms": 1e3 * statistics.median(sims14),
            "slider14_vs_09": statistics.median(totals14) / statistics.median(totals),
            "sliders_later": {tag: {"slider": nm, "update_ms": 1e3 * tot, "simulation_ms": 1e3 * sim}
                              for tag, (sim, tot, nm) in later.items()},
            "ratios": ratios}


def equal_accuracy(repeat: int = 5, rtols=(1e-8, 1e-9, 1e-10, 1e-11, 1e-12)) -> dict:
    """The exact clamping run against LSODA tightened until it is as accurate, not at one tolerance.

    The errors are taken against Radau at rtol 1e-12 (:func:`run`'s reference, rtol 1e-10, is itself
    good to about 1e-10 only, no finer than what is compared here), in two measures: the largest
    error of the output-speed trace over the run as a share of its peak (on the common output
    grid), and the relative error of the stop time.  The exact run's errors set the levels;
    LSODA's tolerance goes down a decade at a time (``atol`` is ``rtol / 100``) until both of its
    errors are no larger, and the tolerance at which each is reached is reported.

    Parameters
    ----------
    repeat : int, optional
        Runs per timing; the median is taken (default 5).
    rtols : sequence of float, optional
        LSODA's relative tolerances tried, loosest first [-] (default 1e-8 to 1e-12).

    Returns
    -------
    dict
        ``reference_ms``; ``exact`` (``median_ms``, ``speed_error``, ``stop_time_error``);
        ``lsoda`` (one dict a tolerance: ``rtol`` and the same keys); ``matched`` (per measure,
        ``rtol`` and ``lsoda_over_exact`` at the loosest tolerance that reaches the exact run's
        error, or ``None`` if none does).
    """
    from ..loading.parameters import load_parameters
    from ..studies import tasks as T

    params = load_parameters()
    ctrl = T.clamping_controller(params, "PI+prefilter")
    target = params.tasks["stress_friction"]["target_torque_final"]
    clamp = lambda **kw: T.clamping_run(params, ctrl, target, mu=params.screw.mu, **kw)
    t0 = time.perf_counter()
    ref, _ = clamp(method="Radau", rtol=1e-12, atol=1e-14)
    t_ref = time.perf_counter() - t0

    def errors(res):
        w = np.interp(ref.t, res.t, res["speed_out"])
        return {"speed_error": float(np.max(np.abs(w - ref["speed_out"])) / np.max(ref["speed_out"])),
                "stop_time_error": abs(res.stop_time - ref.stop_time) / ref.stop_time}

    t_ex, (res, _) = _median_time(lambda: clamp(), max(repeat, 15))
    exact = {"median_ms": 1e3 * t_ex, **errors(res)}
    rows, matched = [], {"speed_error": None, "stop_time_error": None}
    for rtol in rtols:
        t_ls, (rls, _) = _median_time(lambda: clamp(method="LSODA", rtol=rtol, atol=rtol * 1e-2), repeat)
        rows.append({"rtol": rtol, "median_ms": 1e3 * t_ls, **errors(rls)})
        for key in matched:
            if matched[key] is None and rows[-1][key] <= exact[key]:
                matched[key] = {"rtol": rtol, "lsoda_over_exact": rows[-1]["median_ms"] / exact["median_ms"]}
        if all(matched.values()):
            break
    return {"reference_ms": 1e3 * t_ref, "exact": exact, "lsoda": rows, "matched": matched}


def tightening_cases(repeat: int = 15) -> dict:
    """One full tightening (rundown, snug, final step, shut-off, brake) with the cascade,
    exact against Radau at rtol 1e-10, on each joint; medians of this run.

    Parameters
    ----------
    repeat : int, optional
        Runs per case; the median is taken (default 15).
    """
    from ..loading.parameters import load_parameters
    from ..models.tightening import tighten

    params = load_parameters()
    rows = []
    for joint in ("hard", "soft", "m8"):
        t_ex, res = _median_time(lambda: tighten(params, joint=joint), repeat)
        t_sn, _ = _median_time(lambda: tighten(params, joint=joint, from_snug=True), repeat)
        t0 = time.perf_counter()
        ref = tighten(params, joint=joint, method="Radau")
        t_ref = time.perf_counter() - t0
        rows.append({"joint": joint, "exact_ms": 1e3 * t_ex, "from_snug_ms": 1e3 * t_sn,
                     "radau_ms": 1e3 * t_ref, "radau_over_exact": t_ref / t_ex,
                     "events": len(res.sim.events),
                     "rel_error_peak_torque": abs(res.peak_torque - ref.peak_torque) / ref.peak_torque,
                     "rel_error_final_angle": abs(res.final_angle - ref.final_angle) / abs(ref.final_angle)})
    return {"case": "tightening program data/programs/two_step.yaml with the cascade", "rows": rows}


def digital_cases(repeat: int = 5, horizon: float = 0.5, short_horizon: float = 0.01) -> dict:
    """Notebook 19's sampled drive on the report's clamping task (its joint rate, its speed), side by side.

    The exact engine over ``horizon`` with every sample a clock event (both loops, both quantisers);
    the engine's Radau path with the same held inputs, measured on ``short_horizon`` and scaled;
    python-control's ``forced_response`` of the lifted zoh loop (linear: no quantisers, no limits)
    beside the exact engine on that same linear loop.  Medians of this run; nothing passes or fails.

    Parameters
    ----------
    repeat : int
        Runs per median.
    horizon : float
        The run's length [s].
    short_horizon : float
        The Radau path's length [s], scaled to ``horizon``.
    """
    import control

    from ..loading.parameters import load_parameters
    from ..models import digital as D
    from ..models.screw import joint_stiffness

    params = load_parameters()
    s = D.settings(params)
    lin = D.DigitalSettings(**{**s.__dict__, "counts": None, "adc_bits": None})
    tun = D.speed_tuning(params, s)
    k_j = joint_stiffness(params.screw)
    w = tun.n * params.tasks["clamping_control"]["reference"]

    def exact(settings, t_end, method="exact", saturate=True):
        return D.simulate_drive(D.SampledDrive(params, tun, settings, speed=w, joint_rate=k_j, saturate=saturate),
                                t_end, method=method)

    exact(s, 10 * s.t_speed)                                        # warm the caches once
    t_ex, res = _median_time(lambda: exact(s, horizon), repeat)
    t_lin, res_lin = _median_time(lambda: exact(lin, horizon, saturate=False), repeat)
    t_rad, _ = _median_time(lambda: exact(s, short_horizon, method="Radau"), 1)
    sysd = D.lifted_loop(params, tun, lin, joint_rate=k_j)
    k = np.arange(int(round(horizon / lin.t_speed)) + 1)
    t_pc, out = _median_time(lambda: control.forced_response(sysd, k * lin.t_speed, np.full(k.size, w)), repeat)
    dev = float(np.max(np.abs(out.outputs[0] - np.array([res_lin.at("angle_motor", t) for t in k * lin.t_speed]))))
    scale = horizon / short_horizon
    return {"case": (f"sampled drive, report's clamping (k_j = {k_j:.4g} N m/rad, {w:.4g} rad/s at the motor), "
                     f"{horizon:g} s: current PI at {1 / s.t_current:.4g} Hz, speed PI at {1 / s.t_speed:.4g} Hz, "
                     f"{s.counts} counts, {s.adc_bits} bits"),
            "speed_samples": int(round(horizon / s.t_speed)), "events": len(res.events),
            "exact_ms": 1e3 * t_ex, "exact_linear_ms": 1e3 * t_lin,
            "radau_ms_scaled": 1e3 * t_rad * scale, "radau_note": f"measured on {short_horizon} s, scaled x{scale:.0f}",
            "forced_response_ms": 1e3 * t_pc, "forced_response_vs_exact_linear_max_angle_rad": dev,
            "target_ms": 20.0}


def main(argv=None) -> int:
    """The ``bench`` command: time the solvers and print a table (or JSON).

    Parameters
    ----------
    argv : list of str, optional
        The command line's arguments (default ``None``: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status, 0.
    """
    ap = argparse.ArgumentParser(prog="python -m nutrunner_helpers.bench", description=__doc__.splitlines()[0])
    ap.add_argument("--format", choices=["table", "json"], default="table")
    ap.add_argument("--repeat", type=int, default=15)
    args = ap.parse_args(argv)
    if args.repeat < 1:
        ap.error(f"--repeat must be at least 1 (a median needs one run), got {args.repeat}")
    out = run(args.repeat)
    out["equal_accuracy"] = equal_accuracy(max(1, min(args.repeat, 5)))
    out["tightening"] = tightening_cases(args.repeat)
    out["capability"] = capability_timing()
    out["digital"] = digital_cases(max(1, min(args.repeat, 5)))
    if args.format == "json":
        print(json.dumps(out, indent=1))
        return 0
    print(out["case"] + f"; the run stops at {out['stop_time_s']:.4f} s")
    print(f"{'method':55s} {'median ms':>11s} {'x workbook':>10s}  rel. error: angle / peak current / stop time / speed trace")
    wb = out["cases"][0]["median_ms"]
    for c in out["cases"]:
        err = c["rel_error"]
        e = "-" if err is None else " / ".join(f"{err[k]:.1e}" for k in ("final_angle", "peak_current", "stop_time", "speed_out_max"))
        print(f"{c['name']:55s} {c['median_ms']:11.2f} {c['median_ms'] / wb:10.1f}  {e}   {c['note']}")
    so = out["simulation_only"]
    print(f"simulation alone (no read-outs): exact {so['exact_ms']:.2f} ms, LSODA rtol 1e-8 {so['lsoda_rtol_1e-8_ms']:.2f} ms "
          f"({so['lsoda_over_exact']:.1f} x)")
    ea = out["equal_accuracy"]
    print(f"at equal accuracy, errors against Radau rtol 1e-12 ({ea['reference_ms']:.0f} ms): exact run "
          f"{ea['exact']['median_ms']:.2f} ms, speed trace {ea['exact']['speed_error']:.1e}, stop time "
          f"{ea['exact']['stop_time_error']:.1e}")
    for r in ea["lsoda"]:
        print(f"  LSODA rtol {r['rtol']:g}: {r['median_ms']:.2f} ms, speed trace {r['speed_error']:.1e}, "
              f"stop time {r['stop_time_error']:.1e}")
    for key, what in (("speed_error", "speed trace"), ("stop_time_error", "stop time")):
        m = ea["matched"][key]
        print(f"  as accurate in the {what}: " + (f"LSODA at rtol {m['rtol']:g}, x{m['lsoda_over_exact']:.1f} the exact run"
                                                  if m else "no tolerance tried"))
    print(f"slider update, simulation + full redraw (median): {out['slider_update_ms']:.1f} ms "
          f"(simulation alone {out['slider_simulation_ms']:.1f} ms)")
    print(f"notebook 14 slider update, simulation + full redraw (median): {out['slider14_update_ms']:.1f} ms "
          f"(simulation alone {out['slider14_simulation_ms']:.1f} ms), x{out['slider14_vs_09']:.2f} notebook 09's")
    for tag, v in out["sliders_later"].items():
        print(f"notebook {tag} slider '{v['slider']}' update, simulation + full redraw (median): {v['update_ms']:.1f} ms "
              f"(simulation alone {v['simulation_ms']:.1f} ms)")
    tig = out["tightening"]
    print(tig["case"])
    print(f"{'joint':6s} {'exact ms':>9s} {'from snug ms':>13s} {'Radau ms':>10s} {'x exact':>8s} {'events':>7s}"
          "  rel. error peak torque / final angle")
    for r in tig["rows"]:
        print(f"{r['joint']:6s} {r['exact_ms']:9.2f} {r['from_snug_ms']:13.2f} {r['radau_ms']:10.0f} "
              f"{r['radau_over_exact']:8.0f} {r['events']:7d}  {r['rel_error_peak_torque']:.1e} / "
              f"{r['rel_error_final_angle']:.1e}")
    c = out["capability"]
    print(f"{c['name']}: {c['wall_s']:.2f} s wall, {c['ms_per_tightening']:.2f} ms each"
          f" ({c['ms_per_tightening'] / wb:.1f} x the workbook clamping run)")
    g = out["digital"]
    print(g["case"])
    print(f"  exact engine: {g['exact_ms']:.1f} ms for {g['events']} clock events ({g['speed_samples']} speed samples; "
          f"the issue's aim: {g['target_ms']:g} ms); the linear loop {g['exact_linear_ms']:.1f} ms")
    print(f"  engine's Radau path: {g['radau_ms_scaled']:.0f} ms ({g['radau_note']}), "
          f"x{g['radau_ms_scaled'] / g['exact_ms']:.0f} the exact engine")
    print(f"  python-control forced_response, lifted zoh loop (linear): {g['forced_response_ms']:.2f} ms, "
          f"x{g['forced_response_ms'] / g['exact_linear_ms']:.3f} the exact engine on the same linear loop "
          f"(largest angle difference {g['forced_response_vs_exact_linear_max_angle_rad']:.1e} rad)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
