"""Command line: ``python -m nutrunner_helpers report [--format ...] [--motor ...] [--data DIR]``,
``python -m nutrunner_helpers tighten [--program FILE] [--joint hard|soft|m8] [--final-speed RPM] [--data DIR] [--format table|json]``,
``python -m nutrunner_helpers capability [--joint hard|soft] [--n N] [--seed S] [--workers W] [--data DIR] [--format table|json]``,
``python -m nutrunner_helpers margins [--format table|json] [--motor ...] [--data DIR]`` (notebook 18).

Also ``release --student|--teacher DIR`` (:mod:`.tools.edition`) and ``site DIR`` (:mod:`.tools.website`).

Exit status: 0 when every row was computed, 1 when a row could not be computed
for the given data (it prints as "not computed", with the reason), 2 for bad
input (one line on stderr, nothing computed).

The command line is one more input file: each value goes through the same
schema and range as a file's, and its message names the option.  Names from
data are printed escaped (:func:`.loading.schema.shown`), so that no name can forge a
line of the output.
"""
from __future__ import annotations

import argparse
import sys


def main(argv=None) -> int:
    from .studies.capability import CLI_N_MAX

    parser = argparse.ArgumentParser(prog="python -m nutrunner_helpers",
                                     description="Nutrunner workbook tools")
    sub = parser.add_subparsers(dest="command", required=True)
    rep = sub.add_parser("report", help="every result of the report, recomputed side by side")
    rep.add_argument("--format", choices=["table", "json", "markdown"], default="table")
    rep.add_argument("--motor", default=None,
                     help="SERIES-WINDING, e.g. 4490H-024B or 3564K-036B, or a bare winding of the default"
                          " series (024B); the name splits at its last dash (4490H-X-024B); default:"
                          " $NUTRUNNER_MOTOR, else data/course.yaml's default_motor")
    rep.add_argument("--data", default=None, help="parameter directory (default: the workbook's data/)")
    tig = sub.add_parser("tighten", help="one tightening with the current-controlled drive")
    tig.add_argument("--program", default=None, help="program YAML (default: DATA/programs/two_step.yaml)")
    tig.add_argument("--joint", default="hard", help="hard, soft or m8 (data/joints.yaml)")
    tig.add_argument("--final-speed", default=None,
                     help="final step's output speed [rpm], a plain number (digits 0-9, like 60 or 4.5e1),"
                          " checked as a program file's speed is")
    tig.add_argument("--data", default=None, help="parameter directory (default: the workbook's data/)")
    tig.add_argument("--format", choices=["table", "json"], default="table")
    cpb = sub.add_parser("capability", help="Monte-Carlo capability test on an ISO 5393 joint (Cm, Cmk)")
    cpb.add_argument("--joint", default="hard", help="hard or soft (ISO 5393 test joints)")
    cpb.add_argument("--n", default=None,
                     help=f"tightenings, 2 to {CLI_N_MAX} (more is refused: at about 20 ms a tightening,"
                          f" {CLI_N_MAX} take minutes; default: data/capability.yaml)")
    cpb.add_argument("--seed", default="1", help="seed of the random draws, a whole number >= 0")
    cpb.add_argument("--workers", default=None,
                     help="processes, 1 to the CPU count (os.cpu_count(); more is refused; default: up to 2);"
                          " results do not depend on it")
    cpb.add_argument("--progress", choices=["auto", "always", "never"], default="auto",
                     help="progress per tightening on stderr (auto and always: redrawn in a terminal,"
                          " every 2 s when stderr is not one; never: none)")
    cpb.add_argument("--data", default=None, help="parameter directory (default: the workbook's data/)")
    cpb.add_argument("--format", choices=["table", "json"], default="table")
    mar = sub.add_parser("margins", help="every loop's gain, phase and delay margins and M_s (notebook 18)")
    mar.add_argument("--format", choices=["table", "json"], default="table")
    mar.add_argument("--motor", default=None, help="SERIES-WINDING, as for report (default: $NUTRUNNER_MOTOR,"
                                                   " else data/course.yaml's default_motor)")
    mar.add_argument("--data", default=None, help="parameter directory (default: the workbook's data/)")
    rel = sub.add_parser("release", help="the notebooks as a student (no solutions) or teacher edition")
    which = rel.add_mutually_exclusive_group(required=True)
    which.add_argument("--student", dest="edition", action="store_const", const="student",
                       help="remove every worked solution")
    which.add_argument("--teacher", dest="edition", action="store_const", const="teacher",
                       help="keep the solutions")
    which.add_argument("--otter", dest="edition", action="store_const", const="otter",
                       help="an otter-grader assignment: every exercise a question, built by otter assign")
    rel.add_argument("--roster", default=None, help="with --otter: a CSV of student ids (column 'student'); each"
                                                    " gets a personal motor and a hand-out folder")
    rel.add_argument("--cell-time-limit", type=float, default=300.0,
                     help="with --otter: seconds one cell may run when graded (default 300)")
    rel.add_argument("--notebooks", default=None, help="with --otter: only these notebooks, comma-separated stems")
    grd = sub.add_parser("grade", help="grade a folder of submitted notebooks with the otter assignment")
    grd.add_argument("assignment", help="the folder release --otter wrote")
    grd.add_argument("submissions", help="one folder per student id, holding the submitted notebooks")
    grd.add_argument("out", help="a new folder: gradebook.csv and feedback/<student>.md")
    grd.add_argument("--time-limit", type=float, default=900.0, help="seconds for one notebook (default 900)")
    grd.add_argument("--jobs", type=int, default=1, help="notebooks graded at once (default 1)")
    rel.add_argument("dir", help="folder to write the notebooks into")
    site = sub.add_parser("site", help="execute every notebook and write the HTML pages")
    site.add_argument("dir", help="folder to write the site into (index.html and one page per notebook)")
    site.add_argument("--jobs", type=int, default=None, help="notebooks executed at once (default: cores, at most 4)")
    args = parser.parse_args(argv)
    if args.command == "tighten":
        return _tighten(args)
    if args.command == "capability":
        return _capability(args)
    if args.command == "release" and args.edition == "otter":
        return _otter_release(args)
    if args.command == "grade":
        return _grade(args)
    if args.command in ("release", "site"):
        return _edition_command(args)
    if args.command == "margins":
        return _margins(args)
    return _report(args)


def _otter_release(args) -> int:
    """``release --otter DIR [--roster CSV]``: 0 when built, 2 for bad input (one line)."""
    from .tools.assignment import build_course
    from .tools.edition import ReleaseError

    notebooks = [n.strip() for n in args.notebooks.split(",")] if args.notebooks else None
    try:
        info = build_course(args.dir, args.roster, notebooks=notebooks, cell_seconds=args.cell_time_limit)
    except (ReleaseError, ValueError, OSError) as exc:
        return _error(exc)
    print(f"{len(info['questions'])} questions, {len(info['motors'])} hand-outs in {args.dir}")
    return 0


def _grade(args) -> int:
    """``grade ASSIGNMENT SUBMISSIONS OUT``: 0 when every notebook was graded, 2 for bad input (one line)."""
    from .tools.grading import grade_folder

    try:
        rows = grade_folder(args.assignment, args.submissions, args.out, args.time_limit, args.jobs)
    except (ValueError, OSError, KeyError) as exc:
        return _error(exc)
    total = sum(r["points"] for r in rows)
    print(f"{len({r['student'] for r in rows})} students, {len(rows)} rows, {total:g} points: {args.out}/gradebook.csv")
    return 0


def _error(exc) -> int:
    """Print ``error: <message>`` as one line on stderr, control characters escaped; return 2."""
    from .loading.schema import shown

    text = str(exc.args[0]) if isinstance(exc, KeyError) and exc.args else str(exc)   # a KeyError quotes itself
    text = " ".join(text.splitlines())
    print(f"error: {shown(text)}", file=sys.stderr)
    return 2


def _report(args) -> int:
    """``report``: 0 when every row was computed, 1 when one was not, 2 for bad input (one line)."""
    from .loading.parameters import ParameterError, load_parameters
    from .studies.report import format_rows, report_rows

    try:
        params = load_parameters(args.motor, args.data)
        rows = report_rows(params)
    except (ParameterError, KeyError, ValueError, OSError) as exc:
        return _error(exc)
    print(format_rows(rows, args.format, params.motor.name))
    failed = [r["key"] for r in rows if r["status"] == "not computed"]
    if failed:
        print(f"error: {len(failed)} result(s) could not be computed for these data: {', '.join(failed)}",
              file=sys.stderr)
        return 1
    return 0


def _margins(args) -> int:
    """``margins``: every loop's margins; 0 when every loop's closed loop is stable, 1 when one is not, 2 for bad input."""
    import json

    from .loading.parameters import ParameterError, load_parameters
    from .studies.margins import loop_rows

    try:
        params = load_parameters(args.motor, args.data)
        rows = loop_rows(params)
    except (ParameterError, KeyError, ValueError, OSError) as exc:
        return _error(exc)
    if args.format == "json":
        print(json.dumps({"motor": params.motor.name, "loops": rows}, indent=2))
    else:
        fmt = (lambda x, f, none="inf": none.rjust(int(f.split(".")[0])) if x is None else format(x, f))
        lines = [f"motor {params.motor.name}",
                 f"{'loop':<14} {'GM [-]':>8} {'w_pc [rad/s]':>12} {'PM [deg]':>9} {'w_gc [rad/s]':>12}"
                 f" {'M_s [-]':>8} {'delay margin [ms]':>18}  stable"]
        for r in rows:
            dm = r["delay_margin_s"]
            lines.append(f"{r['loop']:<14} {fmt(r['gain_margin'], '8.3f')} {fmt(r['phase_crossover_rad_s'], '12.1f', 'none')}"
                         f" {r['phase_margin_deg']:9.2f} {fmt(r['gain_crossover_rad_s'], '12.1f')} {r['peak_sensitivity']:8.3f}"
                         f" {fmt(None if dm is None else 1e3 * dm, '18.4f')}  {'yes' if r['stable'] else 'NO'}")
        print("\n".join(lines))
    return 0 if all(r["stable"] for r in rows) else 1


def _input_file(text, option: str):
    """The path of an input file named on the command line, or ParameterError (one line, the path whole).

    Checked before anything reads it: an empty name, a NUL byte, a symlink
    loop, a missing file, a directory or a device are each one line.
    """
    import os
    import stat
    from pathlib import Path

    from .loading.parameters import ParameterError
    from .loading.schema import display_name, short

    if not str(text).strip():
        raise ParameterError(f"{option}: empty path")
    try:
        path = Path(text)
        st = os.stat(path)
    except ValueError as exc:                                # an embedded NUL byte
        raise ParameterError(f"{option}: {short(text)}: not a usable path ({exc})") from None
    except OSError as exc:
        raise ParameterError(f"{option}: {display_name(text)}: {exc.strerror or type(exc).__name__}") from None
    if not stat.S_ISREG(st.st_mode):
        what = "is a directory" if stat.S_ISDIR(st.st_mode) else "is not a regular file"
        raise ParameterError(f"{option}: {display_name(text)}: {what}, expected a program YAML file")
    try:
        path.resolve()
    except (OSError, RuntimeError) as exc:                   # a loop met on the way (Python < 3.13)
        raise ParameterError(f"{option}: {display_name(text)}: {exc}") from None
    return path


def _final_speed(text, params) -> float:
    """``--final-speed`` in rad/s: the schema's step speed (unit rpm), below the supply's no-load speed."""
    import math

    from .loading.parameters import ParameterError, option_value
    from .loading.schema import PROGRAM_QUANTITIES
    from .models.drivetrain import gear_ratio
    from .models.program import no_load_speed_out

    speed = option_value(text, "--final-speed", "rpm", PROGRAM_QUANTITIES["step"]["speed"])
    top = no_load_speed_out(params, gear_ratio(params))
    if not speed < top:
        raise ParameterError(f"--final-speed: {speed * 30 / math.pi:.4g} rpm is not below the supply's"
                             f" no-load speed at the output, {top * 30 / math.pi:.4g} rpm")
    return speed


def _check_targets(prog, params) -> None:
    """Every ``target_torque`` step's target lies in the tool's torque range (``tool.yaml``).

    A target in N·mm where N·m was meant (25 N·mm = 0.025 N·m) is refused
    here, naming the program file and the step, before the joint is built
    from it.
    """
    from .loading.parameters import ParameterError
    from .loading.schema import shown

    lo, hi = params.tool.min_torque, params.tool.max_torque
    for i, s in enumerate(prog.steps):
        if s.target_torque is not None and not lo <= s.target_torque <= hi:
            raise ParameterError(f"{prog.file}: steps[{i}].target_torque: {s.target_torque:.4g} N·m (step"
                                 f" {shown(s.name)}) lies outside the tool's torque range, tool.yaml:"
                                 f" values.min_torque..values.max_torque = {lo:g}..{hi:g} N·m"
                                 " (a unit such as N·mm where N·m was meant?)")


def _default_program(data):
    """The default program of the parameter directory (``None``: the workbook's)."""
    from pathlib import Path

    return None if data is None else Path(data) / "programs" / "two_step.yaml"


def _tighten(args) -> int:
    """``tighten``: exit 0 for OK, 1 for NOK, 2 for bad input (one line on stderr)."""
    import json

    from .loading.parameters import ParameterError, load_parameters
    from .models.program import load_joint, load_program
    from .models.tightening import tighten

    try:
        params = load_parameters(None, args.data)
        speed = None if args.final_speed is None else _final_speed(args.final_speed, params)
        path = _default_program(args.data) if args.program is None else _input_file(args.program, "--program")
        prog = load_program(path, params=params)
        if speed is not None:
            prog = prog.with_final(speed=speed)
        _check_targets(prog, params)
        joint = load_joint(params, args.joint, target_torque=prog.final.target_torque)
        res = tighten(params, prog, joint)
    except (ParameterError, ValueError, OSError) as exc:
        return _error(exc)
    out = res.to_dict()
    if args.format == "json":
        print(json.dumps(out, indent=2))
    else:
        print(_tighten_table(out))
    return 0 if res.ok else 1


def _tighten_table(d: dict) -> str:
    """The table of one tightening; every name from data (program, joint, steps, reasons) escaped."""
    from .loading.schema import shown

    fmt = (lambda x, f: "-" if x is None else format(x, f))
    lines = [f"program    {shown(d['program'])}", f"joint      {shown(d['joint'])}",
             f"{'step':<10} {'start [s]':>10} {'end [s]':>10}  ended by"]
    for s in d["steps"]:
        lines.append(f"{shown(s['name']):<10} {s['t_start']:>10.4f} {s['t_end']:>10.4f}  {shown(s['ended_by'])}")
    lines += [f"final speed      {fmt(d['final_speed_rpm'], '.4g')} rpm",
              f"target torque    {fmt(d['target_torque_Nm'], '.4g')} N m",
              f"shut-off torque  {fmt(d['shutoff_torque_Nm'], '.4f')} N m (measured)",
              f"final torque     {fmt(d['final_torque_Nm'], '.4f')} N m (peak of the measured torque)",
              f"peak torque      {fmt(d['peak_torque_Nm'], '.4f')} N m (joint, after shut-off)",
              f"overshoot        {fmt(d['overshoot_percent'], '.3f')} %",
              f"final angle      {fmt(d['final_angle_deg'], '.2f')} degrees from snug",
              f"peak current     {fmt(d['peak_current_A'], '.2f')} A (limit {d['current_limit_A']:.2f} A)",
              f"result           {shown(d['verdict'])}"
              + ("" if not d["nok"] else ": " + "; ".join(shown(r) for r in d["nok"]))]
    return "\n".join(lines)


def _whole(text, what: str) -> int:
    """A whole number from the command line (plain ASCII digits), or ValueError naming the option.

    ``1_000`` and other scripts' digits (``٢٥``), which ``int`` would take, are refused.
    """
    import re

    from .loading.schema import short

    raw = str(text).strip()
    if not re.fullmatch(r"[+-]?[0-9]{1,12}", raw):
        raise ValueError(f"{what}: expected a whole number (plain digits 0-9), got {short(text)}")
    return int(raw)


def _workers(text) -> int:
    """``--workers``: default up to 2; at least 1 and at most ``os.cpu_count()`` (more is refused)."""
    import os

    from .studies.capability import check_count

    cpus = os.cpu_count() or 1
    if text is None:
        return min(2, cpus)
    return check_count(_whole(text, "--workers"), "--workers", least=1, most=cpus,
                       why_most=f"the CPU count of this machine, os.cpu_count() = {cpus}")


def _announce(params, cap, bolt, joint: str, prog, n: int, workers: int) -> None:
    """Say on stderr how long the study will take: one nominal tightening timed, times ``n``.

    The clock informs this line only; no result depends on it.
    """
    import time

    from .studies.capability import TighteningRun, iso_joint_of, nominal_draw

    runner = TighteningRun(params, prog, iso_joint_of(params, cap, bolt, joint, prog.final.target_torque))
    t0 = time.perf_counter()
    runner(nominal_draw(cap))
    one = time.perf_counter() - t0
    parallel = workers if n >= 2 * workers else 1
    print(f"capability: {n} tightenings on the {joint} joint with {parallel} worker(s): about"
          f" {max(1, round(one * n / parallel))} s on this machine (one took {1e3 * one:.0f} ms)",
          file=sys.stderr)


def _capability(args) -> int:
    """``capability``: exit 0 when the tool passes, 1 when it fails, 2 for bad input (one line)."""
    import json

    from .loading.parameters import ParameterError, load_bolt, load_capability, load_parameters
    from .loading.schema import short
    from .models.program import load_program
    from .studies.capability import CLI_N_MAX, check_count, check_seed, iso_capability

    try:
        joint = str(args.joint).strip().lower()
        if joint not in ("hard", "soft"):
            raise ValueError(f"--joint: {short(args.joint)} is not an ISO 5393 test joint; choose hard or soft")
        n = None if args.n is None else check_count(_whole(args.n, "--n"), "--n", most=CLI_N_MAX,
                                                   why_most="the limit of this command, see --help")
        seed = check_seed(_whole(args.seed, "--seed"), "--seed")
        workers = _workers(args.workers)
        cap = load_capability(args.data)
        n = check_count(cap.study["tightenings_per_joint"], "capability.yaml: study.tightenings_per_joint",
                        most=CLI_N_MAX, why_most="the limit of the capability command") if n is None else n
        params, bolt = load_parameters(None, args.data), load_bolt(args.data)
        prog = load_program(_default_program(args.data), params=params)
        _check_targets(prog, params)
        _announce(params, cap, bolt, joint, prog, n, workers)
    except (ParameterError, ValueError, OSError) as exc:
        return _error(exc)
    from tqdm import tqdm

    every = 0.1 if sys.stderr.isatty() else 2.0
    with tqdm(total=n, desc=f"{joint} joint", unit="tightening", file=sys.stderr,
              disable=args.progress == "never", mininterval=every, leave=False) as bar:
        try:
            res = iso_capability(params, cap, bolt, joint, n=n, seed=seed, program=prog, progress=bar.update,
                                 workers=workers)
        except (ParameterError, ValueError) as exc:
            return _error(exc)
    c = res["capability"]
    out = {"joint": joint, "n": c.n, "seed": seed, "target_torque_Nm": res["target"], "lsl_Nm": c.lsl,
           "usl_Nm": c.usl, "mean_Nm": c.mean, "std_Nm": c.std, "six_sigma_Nm": c.six_sigma,
           "six_sigma_percent": 100 * c.six_sigma / c.mean, "cm": c.cm, "cmk": c.cmk,
           "cm_min": c.cm_min, "cmk_min": c.cmk_min, "verdict": c.verdict, "nok": res["nok"],
           "statistic": "peak joint torque after shut-off (a reference transducer in the joint)"}
    if args.format == "json":
        print(json.dumps(out, indent=2))
    else:
        print(_capability_table(out))
    return 0 if c.passed else 1


def _capability_table(d: dict) -> str:
    return "\n".join([
        f"capability test on the ISO 5393 {d['joint']} joint (simplified, in the manner of the standard)",
        f"tightenings      {d['n']} (seed {d['seed']}); NOK verdicts {d['nok']}",
        f"statistic        {d['statistic']}",
        f"tolerance        {d['lsl_Nm']:.4g} .. {d['usl_Nm']:.4g} N m (target {d['target_torque_Nm']:.4g} N m)",
        f"mean             {d['mean_Nm']:.4f} N m",
        f"std (sample)     {d['std_Nm']:.4f} N m",
        f"6 sigma          {d['six_sigma_Nm']:.4f} N m ({d['six_sigma_percent']:.2f} % of the mean)",
        f"Cm               {d['cm']:.3f} (required >= {d['cm_min']:g})",
        f"Cmk              {d['cmk']:.3f} (required >= {d['cmk_min']:g})",
        f"verdict          {d['verdict']}"])


def _edition_command(args) -> int:
    """``release`` and ``site``: 0 when written, 1 when a notebook failed to execute, 2 for bad input.

    Every error is one line on stderr, ``<command>: <path>: <why>``.
    """
    # Both imported before the ``try``: an ``except`` clause names each class, so neither may be
    # bound inside the ``try`` (that made every OSError of ``release`` an UnboundLocalError).
    from .tools.edition import ReleaseError, release
    from .tools.website import SiteError, build_site

    try:
        if args.command == "release":
            counts = release(args.dir, args.edition)
            print(f"{args.edition} edition: {len(counts)} notebooks in {args.dir}, "
                  f"{sum(counts.values())} solution(s) removed")
            return 0
        pages = build_site(args.dir, jobs=args.jobs)
        print(f"site: {len(pages)} pages in {args.dir} (open {args.dir}/index.html)")
        return 0
    except ReleaseError as exc:
        return _one_line(args.command, str(exc), 2)
    except SiteError as exc:
        return _one_line(args.command, str(exc), 1)
    except OSError as exc:
        where = exc.filename if exc.filename is not None else args.dir
        return _one_line(args.command, f"{where}: {exc.strerror or exc}", 2)


def _one_line(command: str, message: str, status: int) -> int:
    """Print ``command: message`` on stderr as one line; return ``status``."""
    print(f"{command}: " + " ".join(message.splitlines()), file=sys.stderr)
    return status


if __name__ == "__main__":
    sys.exit(main())
