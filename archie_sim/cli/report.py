"""`archie-sim report DIR`: redraw a sweep folder's report from its files."""

from __future__ import annotations

import sys
from pathlib import Path

from archie_sim.cli._args import positive_int


class _ReportConstant:
    """A constant of `archie_sim.report.build`, read only when argparse needs it (for --help,
    or to check a given --plots value): importing the report package costs far more than the
    rest of the command line, which needs only these values."""

    def __init__(self, name: str) -> None:
        self.name = name

    def value(self):
        from archie_sim.report import build

        return getattr(build, self.name)

    def __iter__(self):
        return iter(self.value())

    def __contains__(self, item) -> bool:
        return item in self.value()

    def __str__(self) -> str:
        return str(self.value())


def add_report_options(parser) -> None:
    """--plots, --tree and --single-file; without --plots, `write_report`'s own default applies."""
    plots = parser.add_argument(
        "--plots",
        choices=_ReportConstant("PLOT_MODES"),
        default=None,
        metavar="MODE",
        help="scenario pictures to draw (%(choices)s): none, failures (any planner not solved, colliding or "
        "touching), all, or auto, the default (all up to %(auto_limit)s scenarios, else failures)",
    )
    plots.auto_limit = _ReportConstant("AUTO_ALL_LIMIT")  # for %(auto_limit)s in the help
    parser.add_argument(
        "--tree",
        action="store_true",
        help="draw bintree's tree of candidate waypoints in light grey; the sweep does not "
        "store it: the report regrows it by running bintree again (default parameters, "
        "at most 5000 nodes)",
    )
    parser.add_argument(
        "--single-file",
        action="store_true",
        help="also write DIR/report.html: the whole report (summary, run table, every scenario) in one file "
        "with its pictures embedded, to send or keep as a CI artefact",
    )


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "report",
        help="(re)write a sweep folder's summary.csv, plots and HTML pages (index.html, runs.html, scenarios/)",
        description="Redraw the report of a sweep folder from results.csv, paths.jsonl and "
        "trajectories/ (no simulation, and no planning except that --tree regrows bintree's tree).",
    )
    parser.add_argument("dir", type=Path, metavar="DIR", help="a sweep's output folder")
    add_report_options(parser)
    parser.add_argument(
        "--jobs", type=positive_int, default=None, help="processes drawing the pictures (default: number of cores)"
    )
    parser.set_defaults(func=run)


def run(args) -> int:
    from archie_sim.report import write_report
    from archie_sim.sweep.folder import SweepDir

    sweep = SweepDir(args.dir)
    options = {} if args.plots is None else {"plots": args.plots}
    if args.single_file:
        options["single_file"] = True
    write_report(sweep, tree=args.tree, jobs=args.jobs, **options)
    print(f"report: {sweep.index}", file=sys.stderr)
    if args.single_file:
        print(f"report in one file: {sweep.single_file}", file=sys.stderr)
    return 0
