"""`archie-sim export-ompl-db RESULTS --out results.db`: write a results table as the SQLite
database of OMPL's benchmark statistics script, for Planner Arena."""

from __future__ import annotations


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "export-ompl-db",
        help="export results as an OMPL benchmark database (opens in Planner Arena)",
        description=(
            "Write RESULTS (a results.csv or the folder holding it) as the SQLite database that "
            "OMPL's ompl_benchmark_statistics.py produces: experiments, plannerConfigs, runs "
            "(time, solved, solution length, clearance, ratio to the optimum, ...), enums, progress "
            "(empty). By default the whole table is one experiment with one run per scenario and "
            "planner; --per-scenario makes one experiment per scenario."
        ),
    )
    parser.add_argument("results", metavar="RESULTS", help="results.csv or the folder holding it")
    parser.add_argument("--out", required=True, metavar="FILE", help="database to write (replaced if it exists)")
    parser.add_argument("--per-scenario", action="store_true", help="one experiment per scenario")
    parser.add_argument("--name", help="experiment name (default: the results folder's name)")
    parser.set_defaults(func=run)


def run(args) -> int:
    from archie_sim.export.ompl_db import export_ompl_db

    path = export_ompl_db(args.results, args.out, per_scenario=args.per_scenario, name=args.name)
    print(f"wrote {path}")
    return 0
