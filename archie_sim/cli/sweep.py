"""`archie-sim sweep`: every scenario x every planner, in parallel, into DIR with its report."""

from __future__ import annotations

import sys
from pathlib import Path

from archie_sim.cli._args import positive_float, positive_int
from archie_sim.cli.report import add_report_options


def register(subparsers) -> None:
    from archie_sim.sim.follower import DEFAULT_FOLLOWER, FOLLOWERS
    from archie_sim.sweep.executors import EXECUTORS
    from archie_sim.sweep.worker import DEFAULT_REPEATS, DEFAULT_TIME_LIMIT

    parser = subparsers.add_parser(
        "sweep",
        help="run every scenario with every planner; write results.csv, meta.json and the report",
        description="Run every scenario with every planner (in parallel processes), streaming rows "
        "to DIR/results.csv, then write the report (summary.csv, plots/, index.html).",
    )
    parser.add_argument(
        "paths",
        nargs="*",
        metavar="PATH",
        help="scenario files or folders (default: the seed maps shipped with archie-sim)",
    )
    parser.add_argument(
        "--planners",
        default=None,
        metavar="LIST",
        help="comma-separated planner configs, e.g. bintree,optimal,ompl-rrtstar:time_limit=0.1 "
        "(default: every available planner)",
    )
    parser.add_argument("--no-sim", dest="simulate", action="store_false", help="plan and check only, no physics")
    parser.add_argument(
        "--repeats",
        type=positive_int,
        default=DEFAULT_REPEATS,
        help=f"planning calls timed per run (median; default {DEFAULT_REPEATS})",
    )
    parser.add_argument("--jobs", type=positive_int, default=None, help="worker processes (default: number of cores)")
    parser.add_argument(
        "--out", type=Path, default=Path("reports/latest"), metavar="DIR", help="output folder (default reports/latest)"
    )
    parser.add_argument(
        "--resume",
        action="store_true",
        help="keep DIR's finished rows and run only the missing ones (and those of a worker that "
        "died); refused when other options than DIR was made with are given",
    )
    parser.add_argument(
        "--force",
        action="store_true",
        help="run into a DIR that holds an earlier sweep: remove the files archie-sim wrote there "
        "(a user's own files stay); with --resume, accept other options (recorded in meta.json)",
    )
    parser.add_argument(
        "--budgets",
        default=None,
        metavar="LIST",
        help="seconds, e.g. 0.01,0.05,0.25,1: planners with a time_limit parameter run once per budget",
    )
    parser.add_argument(
        "--time-limit",
        type=positive_float,
        default=DEFAULT_TIME_LIMIT,
        metavar="S",
        help="per-run limit in seconds (planning repeats and simulation); past it the row is 'limit' "
        f"(default {DEFAULT_TIME_LIMIT:g})",
    )
    parser.add_argument(
        "--follower",
        default=None,
        choices=tuple(FOLLOWERS),
        metavar="MODE",
        help=f"path follower for the simulation: {', '.join(FOLLOWERS)} (default {DEFAULT_FOLLOWER})",
    )
    parser.add_argument(
        "--executor",
        default="local",
        choices=EXECUTORS,
        help="local (process pool, default), serial, dask (an existing Dask cluster, with "
        "--scheduler) or dask-local (a private Dask LocalCluster of --jobs workers on 127.0.0.1: TLS "
        "with credentials made for the run, no dashboard); "
        'the dask executors need pip install -e ".[dask]"',
    )
    parser.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="address of the Dask scheduler for --executor dask, e.g. tls://HOST:8786 (TLS "
        "credentials from Dask's configuration, distributed.comm.tls.*; tcp:// is unauthenticated)",
    )
    from archie_sim.cli.run import add_sensing_options

    add_sensing_options(parser)
    add_report_options(parser)
    parser.set_defaults(func=run)


def split_planners(text: str | None) -> tuple[str, ...] | None:
    """``a,b:k=1,j=2,c`` -> (a, b:k=1,j=2, c): a ``key=value`` item without ``:`` belongs to
    the config before it."""
    if not text:
        return None
    items: list[str] = []
    for part in (p.strip() for p in text.split(",")):
        if not part:
            continue
        if "=" in part and ":" not in part and items:
            items[-1] += "," + part
        else:
            items.append(part)
    return tuple(items)


def run(args) -> int:
    from archie_sim.cli.run import sensing_overrides_of
    from archie_sim.errors import SimError
    from archie_sim.report import write_report
    from archie_sim.sweep import DEFAULT_PATHS, SweepOptions, parse_budgets, run_sweep

    sensing = sensing_overrides_of(args)
    if sensing is not None and not args.simulate:
        raise SimError("--sensing needs the simulation (drop --no-sim)")

    options = SweepOptions(
        paths=tuple(args.paths) or DEFAULT_PATHS,
        planners=split_planners(args.planners),
        out=args.out,
        simulate=args.simulate,
        repeats=args.repeats,
        jobs=args.jobs,
        resume=args.resume,
        force=args.force,
        budgets=tuple(parse_budgets(args.budgets)),
        time_limit=args.time_limit,
        follower=args.follower,
        executor=args.executor,
        scheduler=args.scheduler,
        plots=args.plots,
        tree=args.tree,
        single_file=args.single_file,
        argv=tuple(sys.argv[1:]),
        sensing=sensing,
    )
    outcome = run_sweep(options, report=write_report)
    print(
        f"sweep: {outcome.ran} runs done, {outcome.skipped} already done, {outcome.rows} rows in "
        f"{outcome.sweep.results} ({outcome.wall_s:.1f} s wall)",
        file=sys.stderr,
    )
    print(f"report: {outcome.sweep.index}", file=sys.stderr)
    if args.single_file:
        print(f"report in one file: {outcome.sweep.single_file}", file=sys.stderr)
    return 0
