"""Command line: ``python -m nutrunner_helpers report [--format ...] [--motor ...] [--data DIR]``.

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
    rep.add_argument("--motor", default="024B", help="winding variant: 024B, 036B or 048B")
    rep.add_argument("--data", default=None, help="parameter directory (default: the workbook's data/)")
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
    print(format_rows(rows, args.format, params.motor.variant))
    failed = [r["key"] for r in rows if r["status"] == "not computed"]
    if failed:
        print(f"error: {len(failed)} result(s) could not be computed for these data: {', '.join(failed)}",
              file=sys.stderr)
        return 1
    return 0


def _edition_command(args) -> int:
    """``release`` and ``site``: 0 when written, 1 when a notebook failed to execute, 2 for bad input."""
    from .edition import ReleaseError, release

    try:
        if args.command == "release":
            counts = release(args.dir, args.edition)
            print(f"{args.edition} edition: {len(counts)} notebooks in {args.dir}, "
                  f"{sum(counts.values())} solution(s) removed")
            return 0
        from .site import SiteError, build_site

        pages = build_site(args.dir, jobs=args.jobs)
        print(f"site: {len(pages)} pages in {args.dir} (open {args.dir}/index.html)")
        return 0
    except ReleaseError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except SiteError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"error: {args.dir}: {exc.strerror or exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
