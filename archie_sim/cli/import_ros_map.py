"""The ``ros-map`` format of `archie-sim import`: ``archie-sim import ros-map MAP.yaml --out DIR
[--queries N] [--seed S] [--query SX,SY,GX,GY ...] [--tolerance M] [--hip-length M]
[--margin M] [--min-distance M] [--unknown occupied|free]``."""

from __future__ import annotations

import argparse
import math
import sys

OPTIONS = ("queries", "seed", "query", "tolerance", "hip_length", "margin", "min_distance", "unknown", "max_radius")


def _query(text: str) -> tuple[float, float, float, float]:
    parts = text.split(",")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != 4 or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"expected SX,SY,GX,GY (four numbers, metres), got {text!r}")
    return values  # type: ignore[return-value]


def add_options(parser) -> None:
    from archie_sim.scenario.schema import DEFAULT_HIP_LENGTH, DEFAULT_MARGIN

    group = parser.add_argument_group("ros-map options")
    group.add_argument(
        "--queries",
        type=int,
        default=None,
        metavar="N",
        help="start/goal pairs to draw at random in the map's free space (default 0)",
    )
    group.add_argument("--seed", type=int, default=None, metavar="S", help="seed of the random queries (default 0)")
    group.add_argument(
        "--query",
        type=_query,
        action="append",
        default=None,
        metavar="SX,SY,GX,GY",
        help="a start/goal pair in metres (repeatable; write --query=-1,2,3,4 when it starts with a minus); "
        "an invalid pair is reported and skipped",
    )
    group.add_argument(
        "--tolerance",
        type=float,
        default=None,
        metavar="M",
        help="how far (metres) the circle model may reach beyond the occupied cells (default 0.10)",
    )
    group.add_argument(
        "--max-radius", type=float, default=None, metavar="M", help="largest circle of the model, metres (default 2.0)"
    )
    group.add_argument(
        "--hip-length",
        type=float,
        default=None,
        metavar="M",
        help=f"the robot's hip length, metres (default {DEFAULT_HIP_LENGTH})",
    )
    group.add_argument(
        "--margin",
        type=float,
        default=None,
        metavar="M",
        help=f"clearance added to the planning disks, metres (default {DEFAULT_MARGIN})",
    )
    group.add_argument(
        "--min-distance",
        type=float,
        default=None,
        metavar="M",
        help="least distance between a query's start and goal, metres (default 3)",
    )
    group.add_argument(
        "--unknown",
        choices=("occupied", "free"),
        default=None,
        help="how the map's unknown cells count (default occupied)",
    )


def refuse_options(args, fmt: str) -> None:
    from archie_sim.errors import ScenarioError

    given = [name for name in OPTIONS if getattr(args, name, None) is not None]
    if given:
        flag = "--" + given[0].replace("_", "-")
        raise ScenarioError(f"{args.folder}: {flag}: applies to the ros-map format only, not {fmt}")


def run(args) -> int:
    from archie_sim.scenario.import_ros_map import DEFAULT_MIN_DISTANCE, import_ros_map
    from archie_sim.scenario.schema import DEFAULT_HIP_LENGTH, DEFAULT_MARGIN
    from planner.occupancy_cover import DEFAULT_MAX_RADIUS, DEFAULT_TOLERANCE

    def pick(value, default):
        return default if value is None else value

    result = import_ros_map(
        args.folder,
        args.out,
        n_queries=pick(args.queries, 0),
        seed=pick(args.seed, 0),
        queries_given=tuple(args.query or ()),
        tolerance=pick(args.tolerance, DEFAULT_TOLERANCE),
        hip_length=pick(args.hip_length, DEFAULT_HIP_LENGTH),
        margin=pick(args.margin, DEFAULT_MARGIN),
        min_distance=pick(args.min_distance, DEFAULT_MIN_DISTANCE),
        unknown=pick(args.unknown, "occupied"),
        max_radius=pick(args.max_radius, DEFAULT_MAX_RADIUS),
        on_reject=lambda line: print(f"archie-sim import: skipped {line}", file=sys.stderr),
    )
    short = f" (drew {result.n_drawn} of {result.n_asked} asked)" if result.n_drawn < result.n_asked else ""
    print(
        f"wrote {len(result.scenarios)} scenarios{short}, {result.n_circles} circles in "
        f"{result.circles_file.name} and {result.readme.name} to {args.out}"
    )
    return 0
