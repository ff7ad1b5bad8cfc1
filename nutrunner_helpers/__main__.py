"""Command line: ``python -m nutrunner_helpers report [--format ...] [--motor ...] [--data DIR]``,
``python -m nutrunner_helpers tighten [--program FILE] [--joint hard|soft|m8] [--final-speed RPM] [--format table|json]``,
``python -m nutrunner_helpers capability [--joint hard|soft] [--n N] [--seed S] [--format table|json]``.

Also ``release --student|--teacher DIR`` (:mod:`.edition`) and ``site DIR`` (:mod:`.site`).

Exit status: 0 when every row was computed, 1 when a row could not be computed
for the given data (it prints as "not computed", with the reason), 2 for bad
input (one line on stderr, nothing computed).
"""
from __future__ import annotations

import argparse
import sys


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m nutrunner_helpers",
                                     description="Nutrunner workbook tools")
    sub = parser.add_subparsers(dest="command", required=True)
    rep = sub.add_parser("report", help="every result of the report, recomputed side by side")
    rep.add_argument("--format", choices=["table", "json", "markdown"], default="table")
    rep.add_argument("--motor", default=None,
                     help="SERIES-WINDING, e.g. 4490H-024B or 3564K-036B, or a bare winding of the default"
                          " series (024B); default: $NUTRUNNER_MOTOR, else data/course.yaml's default_motor")
    rep.add_argument("--data", default=None, help="parameter directory (default: the workbook's data/)")
    tig = sub.add_parser("tighten", help="one tightening with the current-controlled drive")
    tig.add_argument("--program", default=None, help="program YAML (default: data/programs/two_step.yaml)")
    tig.add_argument("--joint", default="hard", help="hard, soft or m8 (data/joints.yaml)")
    tig.add_argument("--final-speed", default=None, help="final step's output speed [rpm]")
    tig.add_argument("--format", choices=["table", "json"], default="table")
    cpb = sub.add_parser("capability", help="Monte-Carlo capability test on an ISO 5393 joint (Cm, Cmk)")
    cpb.add_argument("--joint", default="hard", help="hard or soft (ISO 5393 test joints)")
    cpb.add_argument("--n", default=None, help="tightenings (default: data/capability.yaml, at least 2)")
    cpb.add_argument("--seed", default="1", help="seed of the random draws, a whole number >= 0")
    cpb.add_argument("--workers", default=None, help="processes (default: up to 2); results do not depend on it")
    cpb.add_argument("--progress", choices=["auto", "always", "never"], default="auto",
                     help="progress bar on stderr (auto: in a terminal, after about a second)")
    cpb.add_argument("--format", choices=["table", "json"], default="table")
    rel = sub.add_parser("release", help="the notebooks as a student (no solutions) or teacher edition")
    which = rel.add_mutually_exclusive_group(required=True)
    which.add_argument("--student", dest="edition", action="store_const", const="student",
                       help="remove every worked solution")
    which.add_argument("--teacher", dest="edition", action="store_const", const="teacher",
                       help="keep the solutions")
    rel.add_argument("dir", help="folder to write the notebooks into")
    site = sub.add_parser("site", help="execute every notebook and write the HTML pages")
    site.add_argument("dir", help="folder to write the site into (index.html and one page per notebook)")
    site.add_argument("--jobs", type=int, default=None, help="notebooks executed at once (default: cores, at most 4)")
    args = parser.parse_args(argv)
    if args.command == "tighten":
        return _tighten(args)
    if args.command == "capability":
        return _capability(args)
    if args.command in ("release", "site"):
        return _edition_command(args)

    from .parameters import ParameterError, load_parameters
    from .report import format_rows, report_rows

    try:
        params = load_parameters(args.motor, args.data)
        rows = report_rows(params)
    except ParameterError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except (KeyError, ValueError) as exc:
        print(f"error: {str(exc).strip(chr(39))}", file=sys.stderr)
        return 2
    print(format_rows(rows, args.format, params.motor.name))
    failed = [r["key"] for r in rows if r["status"] == "not computed"]
    if failed:
        print(f"error: {len(failed)} result(s) could not be computed for these data: {', '.join(failed)}",
              file=sys.stderr)
        return 1
    return 0


def _tighten(args) -> int:
    """``tighten``: exit 0 for OK, 1 for NOK, 2 for bad input (one line on stderr)."""
    import json
    import math

    from .parameters import ParameterError, load_parameters
    from .program import load_joint, load_program
    from .tightening import tighten

    try:
        speed = None
        if args.final_speed is not None:
            try:
                rpm = float(args.final_speed)
            except ValueError:
                raise ParameterError(f"--final-speed: expected a number of rpm, got {args.final_speed!r}") from None
            if not (math.isfinite(rpm) and rpm > 0):
                raise ParameterError(f"--final-speed: must be a positive speed in rpm, got {args.final_speed}")
            speed = rpm * math.pi / 30
        params = load_parameters()
        prog = load_program(args.program, params=params)
        if speed is not None:
            prog = prog.with_final(speed=speed)
            from .program import check_speeds
            check_speeds(prog, params)
        joint = load_joint(params, args.joint, target_torque=prog.final.target_torque)
        res = tighten(params, prog, joint)
    except (ParameterError, ValueError, OSError) as exc:
        print(f"error: {str(exc).strip(chr(39))}", file=sys.stderr)
        return 2
    out = res.to_dict()
    if args.format == "json":
        print(json.dumps(out, indent=2))
    else:
        print(_tighten_table(out))
    return 0 if res.ok else 1


def _tighten_table(d: dict) -> str:
    fmt = (lambda x, f: "-" if x is None else format(x, f))
    lines = [f"program    {d['program']}", f"joint      {d['joint']}",
             f"{'step':<10} {'start [s]':>10} {'end [s]':>10}  ended by"]
    for s in d["steps"]:
        lines.append(f"{s['name']:<10} {s['t_start']:>10.4f} {s['t_end']:>10.4f}  {s['ended_by']}")
    lines += [f"final speed      {fmt(d['final_speed_rpm'], '.4g')} rpm",
              f"target torque    {fmt(d['target_torque_Nm'], '.4g')} N m",
              f"shut-off torque  {fmt(d['shutoff_torque_Nm'], '.4f')} N m (measured)",
              f"final torque     {fmt(d['final_torque_Nm'], '.4f')} N m (peak of the measured torque)",
              f"peak torque      {fmt(d['peak_torque_Nm'], '.4f')} N m (joint, after shut-off)",
              f"overshoot        {fmt(d['overshoot_percent'], '.3f')} %",
              f"final angle      {fmt(d['final_angle_deg'], '.2f')} degrees from snug",
              f"peak current     {fmt(d['peak_current_A'], '.2f')} A (limit {d['current_limit_A']:.2f} A)",
              f"result           {d['verdict']}" + ("" if not d["nok"] else ": " + "; ".join(d["nok"]))]
    return "\n".join(lines)


def _whole(text, what: str) -> int:
    """A whole number from the command line, or ValueError naming the option."""
    try:
        return int(str(text).strip())
    except ValueError:
        raise ValueError(f"{what}: expected a whole number, got {text!r}") from None


def _capability(args) -> int:
    """``capability``: exit 0 when the tool passes, 1 when it fails, 2 for bad input (one line)."""
    import json
    import os

    from .capability import check_count, check_seed, iso_capability
    from .parameters import ParameterError, load_bolt, load_capability, load_parameters

    try:
        joint = str(args.joint).strip().lower()
        if joint not in ("hard", "soft"):
            raise ValueError(f"--joint: {args.joint!r} is not an ISO 5393 test joint; choose hard or soft")
        cap = load_capability()
        n = check_count(cap.study["tightenings_per_joint"] if args.n is None else _whole(args.n, "--n"), "--n")
        seed = check_seed(_whole(args.seed, "--seed"), "--seed")
        workers = (min(2, os.cpu_count() or 1) if args.workers is None
                   else check_count(_whole(args.workers, "--workers"), "--workers", least=1))
        params, bolt = load_parameters(), load_bolt()
    except (ParameterError, ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    from tqdm import tqdm

    disable = {"auto": None, "always": False, "never": True}[args.progress]
    with tqdm(total=n, desc=f"{joint} joint", unit="tightening", file=sys.stderr, disable=disable,
              delay=0.0 if args.progress == "always" else 1.0, leave=False) as bar:
        try:
            res = iso_capability(params, cap, bolt, joint, n=n, seed=seed, progress=bar.update,
                                 workers=workers)
        except (ParameterError, ValueError) as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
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
    from .edition import ReleaseError, release
    from .site import SiteError, build_site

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
