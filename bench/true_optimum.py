"""Time of the map's own optimum (`planner.map_optimum`): per-map preparation, then per query.

For each map: read it, prepare it once (`prepare_map`: boundary cells, convex corners, their
free arcs, the bucket index), draw N seeded queries as `archie-sim import ros-map` does
(`archie_sim.scenario.import_ros_map.draw_queries`), and time `true_optimum` on each. Prints
one table (preparation s, queries solved, median / p90 / max s per query, the slowest query)
and the machine's load average. Run:

    python bench/true_optimum.py [--maps depot,100by100_10] [--queries 50] [--seed 1] [--profile]

Maps are names in ../shared/data/ros_maps/ (or paths to map YAML files). The machine is
shared: compare figures measured in one run. `--profile` prints cProfile's top functions of
the queries of each map.
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import statistics
import time
from pathlib import Path

import numpy as np

from archie_sim.scenario.import_ros_map import FreeSpace, draw_queries
from archie_sim.scenario.ros_map import load_ros_map
from archie_sim.scenario.schema import DEFAULT_HIP_LENGTH, DEFAULT_MARGIN
from planner.map_optimum import prepare_map, true_optimum

MAPS = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "ros_maps"


def _map_path(name: str) -> Path:
    path = Path(name)
    if path.suffix in (".yaml", ".yml"):
        return path
    for base in (MAPS, Path("/work/shared/data/ros_maps"), Path("tests/data/ros_maps")):
        if (base / f"{name}.yaml").is_file():
            return base / f"{name}.yaml"
    raise SystemExit(f"{name}: no such map")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--maps", default="depot,100by100_10")
    parser.add_argument("--queries", type=int, default=50)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--min-distance", type=float, default=3.0)
    parser.add_argument("--profile", action="store_true")
    args = parser.parse_args(argv)
    rho = DEFAULT_HIP_LENGTH / 2 + DEFAULT_MARGIN
    rows = []
    for name in args.maps.split(","):
        path = _map_path(name)
        m = load_ros_map(path)
        occupied = m.occupied("occupied")
        t0 = time.perf_counter()
        geometry = prepare_map(occupied, m.resolution, m.origin, rho)
        prep = time.perf_counter() - t0
        space = FreeSpace(m, occupied, rho)
        pairs = draw_queries(space, np.zeros((0, 3)), rho, args.min_distance, args.queries, args.seed)
        times, solved, worst = [], 0, (0.0, None)
        profiler = cProfile.Profile() if args.profile else None
        for start, goal in pairs:
            t1 = time.perf_counter()
            if profiler:
                profiler.enable()
            result = true_optimum(geometry, start, goal)
            if profiler:
                profiler.disable()
            dt = time.perf_counter() - t1
            times.append(dt)
            solved += result.plan.solved
            if dt > worst[0]:
                worst = (dt, (start, goal, result.plan.status.value, result.plan.stats))
        times.sort()
        p90 = times[min(len(times) - 1, int(0.9 * len(times)))] if times else float("nan")
        rows.append(
            (
                path.stem,
                m.shape,
                len(geometry.x0),
                geometry.n,
                geometry.n_corners_all,
                prep,
                len(pairs),
                solved,
                statistics.median(times) if times else float("nan"),
                p90,
                max(times, default=float("nan")),
            )
        )
        print(f"{path.stem}: slowest query {worst[0]:.3f} s: {worst[1]}", flush=True)
        if profiler:
            pstats.Stats(profiler).sort_stats("cumulative").print_stats(15)
    print()
    print(
        f"{'map':<14} {'cells':>11} {'boundary':>9} {'corners':>13} {'prep_s':>7} {'queries':>8} {'solved':>7} "
        f"{'median_s':>9} {'p90_s':>7} {'max_s':>7}"
    )
    for name, shape, nb, n, n_all, prep, q, s, med, p90, mx in rows:
        print(
            f"{name:<14} {shape[0]:>5}x{shape[1]:<5} {nb:>9} {n:>6}/{n_all:<6} {prep:>7.2f} {q:>8} {s:>7} "
            f"{med:>9.3f} {p90:>7.3f} {mx:>7.3f}"
        )
    print(f"load average: {' '.join(f'{x:.2f}' for x in os.getloadavg())} ({os.cpu_count()} cores)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
