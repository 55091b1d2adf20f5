"""`archie-sim generate`: seeded random scenario files (same seed, same files)."""

from __future__ import annotations

import sys
from pathlib import Path

# Light imports (no PyBullet, no plotting): the defaults come from the modules that apply them.
from archie_sim.scenario import DEFAULT_HIP_LENGTH, DEFAULT_MARGIN
from archie_sim.scenario.generate import DEFAULT_RADIUS


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "generate",
        help="write seeded random scenario files",
        description="Write COUNT seeded random scenarios (start near (0,0), goal near (W,W), "
        "both outside every planning radius). The same seed gives the same files.",
    )
    parser.add_argument("--count", type=int, required=True, help="number of scenarios")
    parser.add_argument(
        "--obstacles",
        required=True,
        metavar="N|MIN-MAX",
        help="disks per scenario, or a range drawn per scenario (e.g. 5-250)",
    )
    parser.add_argument(
        "--field",
        type=float,
        default=None,
        metavar="W",
        help="side of the square field in metres (default grows with sqrt(N))",
    )
    parser.add_argument(
        "--radius",
        type=float,
        nargs=2,
        default=DEFAULT_RADIUS,
        metavar=("MIN", "MAX"),
        help=f"physical radius range in metres (default {DEFAULT_RADIUS[0]} {DEFAULT_RADIUS[1]})",
    )
    parser.add_argument(
        "--clusters",
        type=int,
        default=0,
        metavar="K",
        help="walls/chains and U-shaped traps of overlapping disks per scenario",
    )
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument(
        "--hip-length", type=float, default=DEFAULT_HIP_LENGTH, help="robot hip length, metres (default %(default)s)"
    )
    parser.add_argument(
        "--margin", type=float, default=DEFAULT_MARGIN, help="clearance margin, metres (default %(default)s)"
    )
    parser.add_argument("--out", required=True, type=Path, metavar="DIR", help="folder to write into")
    parser.set_defaults(func=run)


def run(args) -> int:
    from archie_sim.scenario import save_scenario
    from archie_sim.scenario.generate import generate_scenarios

    scenarios = generate_scenarios(
        args.count,
        args.obstacles,
        field=args.field,
        radius=tuple(args.radius),
        clusters=args.clusters,
        seed=args.seed,
        hip_length=args.hip_length,
        margin=args.margin,
    )
    for scenario in scenarios:
        save_scenario(scenario, args.out / f"{scenario.name}.yaml")
    print(f"wrote {len(scenarios)} scenarios to {args.out}", file=sys.stderr)
    return 0
