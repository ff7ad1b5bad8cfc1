"""Command line: ``python -m nutrunner_helpers report [--format ...] [--motor ...] [--data DIR]``.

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
    args = parser.parse_args(argv)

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


if __name__ == "__main__":
    sys.exit(main())
