"""The circle model of ROS maps: the greedy cover against the naive one.

    python bench/map_cover.py [MAP.yaml ...] [--tolerance 0.10] [--max-radius 2.0] [--samples 4]
                              [--unknown occupied|free]

Without arguments: tb3_sandbox and depot from tests/data/ros_maps, and 100by100_10 from
../shared/data/ros_maps when it is there. For each map and model it prints the number of
circles, the free area the circles cover (m^2, and % of the map's free area; estimated on
``samples x samples`` points per cell), the largest radius and the wall time of building
the model (`time.perf_counter`, one run; reading the map is not counted). The greedy model is
`planner.occupancy_cover.cover_occupancy` (Safe, Tight within the tolerance, Closed); the
naive one is one circumscribed circle per boundary cell. Timings on a shared machine are
noisy.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DEFAULT_MAPS = [
    REPO / "tests" / "data" / "ros_maps" / "tb3_sandbox.yaml",
    REPO / "tests" / "data" / "ros_maps" / "depot.yaml",
]
SHARED_CANDIDATES = [REPO.parent / "shared", REPO.parent.parent / "shared"]


def default_maps() -> list[Path]:
    maps = list(DEFAULT_MAPS)
    for shared in SHARED_CANDIDATES:
        big = shared / "data" / "ros_maps" / "100by100_10.yaml"
        if big.is_file():
            maps.append(big)
            break
    return maps


def main(argv=None) -> int:
    sys.path.insert(0, str(REPO))
    from archie_sim.scenario.ros_map import load_ros_map
    from planner.occupancy_cover import (
        DEFAULT_MAX_RADIUS,
        DEFAULT_TOLERANCE,
        cover_occupancy,
        covered_free_area,
        naive_cover,
    )

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("maps", nargs="*", type=Path)
    parser.add_argument("--tolerance", type=float, default=DEFAULT_TOLERANCE)
    parser.add_argument("--max-radius", type=float, default=DEFAULT_MAX_RADIUS)
    parser.add_argument("--samples", type=int, default=4)
    parser.add_argument("--unknown", choices=("occupied", "free"), default="occupied")
    args = parser.parse_args(argv)
    maps = args.maps or default_maps()
    print(
        f"tolerance {args.tolerance} m, max radius {args.max_radius} m, unknown {args.unknown}, "
        f"area on {args.samples}x{args.samples} points per cell"
    )
    header = (
        f"{'map':<14} {'cells':>11} {'free m^2':>10} {'model':<7} {'circles':>8} {'covered m^2':>12} "
        f"{'% free':>7} {'max r m':>8} {'time s':>7}"
    )
    print(header)
    print("-" * len(header))
    for path in maps:
        m = load_ros_map(path)
        occupied = m.occupied(args.unknown)
        free_area = float((~occupied).sum()) * m.resolution**2
        shape = f"{m.shape[0]}x{m.shape[1]}"
        for model in ("greedy", "naive"):
            t0 = time.perf_counter()
            if model == "greedy":
                circles = cover_occupancy(
                    occupied, m.resolution, m.origin, tolerance=args.tolerance, max_radius=args.max_radius
                )
            else:
                circles = naive_cover(occupied, m.resolution, m.origin)
            elapsed = time.perf_counter() - t0
            area = covered_free_area(circles, occupied, m.resolution, m.origin, samples=args.samples)
            share = 100.0 * area / free_area if free_area else 0.0
            max_r = float(circles[:, 2].max()) if len(circles) else 0.0
            print(
                f"{path.stem:<14} {shape:>11} {free_area:>10.2f} {model:<7} {len(circles):>8} {area:>12.3f} "
                f"{share:>7.2f} {max_r:>8.3f} {elapsed:>7.2f}",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
