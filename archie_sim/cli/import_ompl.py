"""`archie-sim import ompl-circles DIR --out FOLDER`: turn OMPL's circle benchmark into
scenario files (one per query, point robot) plus an attribution README."""

from __future__ import annotations

FORMATS = ("ompl-circles",)


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "import",
        help="convert external benchmark data into scenario files",
        description=(
            "Convert external benchmark data into archie-sim scenario files. "
            "ompl-circles: DIR holds OMPL's circle_obstacles.txt and circle_queries.txt "
            "(ompl/ompl, tests/resources); one scenario per query, for a point robot."
        ),
    )
    parser.add_argument("format", choices=FORMATS, help="the input format")
    parser.add_argument("folder", metavar="DIR", help="folder holding the input files")
    parser.add_argument("--out", required=True, metavar="FOLDER", help="where to write the scenario files")
    parser.set_defaults(func=run)


def run(args) -> int:
    from archie_sim.scenario.ompl_circles import import_circles

    written = import_circles(args.folder, args.out)
    scenarios = [p for p in written if p.suffix == ".yaml"]
    print(f"wrote {len(scenarios)} scenarios and {written[-1].name} to {args.out}")
    return 0
