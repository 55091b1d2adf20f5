"""`archie-sim report DIR`: redraw a sweep folder's report from its files."""

from __future__ import annotations

import sys
from pathlib import Path

from archie_sim.cli.sweep import add_report_options


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "report",
        help="(re)write a sweep folder's summary.csv, plots and index.html",
        description="Redraw the report of a sweep folder from results.csv, paths.jsonl and "
        "trajectories/ (no simulation, and no planning except that --tree regrows bintree's tree).",
    )
    parser.add_argument("dir", type=Path, metavar="DIR", help="a sweep's output folder")
    add_report_options(parser)
    parser.set_defaults(func=run)


def run(args) -> int:
    from archie_sim.report import write_report
    from archie_sim.sweep.folder import SweepDir

    sweep = SweepDir(args.dir)
    write_report(sweep, plots=args.plots, tree=args.tree)
    print(f"report: {sweep.index}", file=sys.stderr)
    return 0
