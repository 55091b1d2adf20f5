"""`optimal` and `bintree-plus` at building scale: per-world preparation and per-query time.

    python bench/plan_scale.py [--sizes 1000,5000,10000] [--maps 3] [--queries 3]
                               [--kinds uniform,clusters] [--planners optimal,bintree-plus] [--lazy]

Maps come from `archie_sim.scenario.generate` (``archie-sim generate --count MAPS --obstacles N
[--clusters 5] --seed 7``). For each map a fresh `World` is *prepared* (what every query on it
shares: for `optimal` the reduction, the grid, the cells and the world's visibility graph, every
circle's departures (`OptimalPlanner.prepare`; with ``--lazy`` without the graph, which the
queries then make for the circles they reach); for `bintree-plus` the disk arrays, the grid and
the cluster finder), then `--queries` queries are planned on it: the map's own
start -> goal, its reverse and the other diagonal (corner to corner, where both ends are
free). Each query is timed twice: *first* (it may fill per-world caches, e.g. `optimal`'s
visible departures of the circles it reaches) and *again* (everything cached); *cold* is the
first of them alone (the first query a fresh world serves). With ``--sweep K`` each world then
serves K more queries, as a sweep of many queries on one map does: start and goal drawn at
random (seeded) outside every disk and at least half the field's diagonal apart, each timed
once in turn; *sweep* is their median. Each size runs in a subprocess, whose peak resident
memory is printed. Times are medians in milliseconds of CPU time (``--wall``: of wall-clock
time); the fitted exponent is the slope of log(median) against log(disks) from the smallest to
the largest size. Quality of `bintree-plus` against `optimal` on the same queries
is printed with and without the queries where it fell back to `optimal`.

Runs against whatever `planner` is on the path (also an older checkout: a planner without
a `prepare` is timed with no preparation).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import statistics
import subprocess
import sys
import time

import numpy as np

LAZY = False
"""`--lazy`: `optimal`'s preparation leaves out the world's visibility graph (each query makes
the departures of the circles it reaches, as one query on a fresh world does)."""

CLOCK = time.process_time
"""Seconds of CPU time of this process: on a shared machine wall-clock time measures the load
(`--wall` switches to it)."""


def prepare(planner, world) -> None:
    """Build what `planner` derives from `world` once, if it has a `prepare` (`optimal` with
    its visibility graph unless `LAZY`)."""
    if not hasattr(planner, "prepare"):
        return
    if planner.name == "optimal":
        planner.prepare(world, departures=not LAZY)
    else:
        planner.prepare(world)


def queries_of(problem, count: int) -> list:
    start, goal = np.array(problem.start), np.array(problem.goal)
    out = [(start, goal), (goal, start)]
    other = (np.array([start[0], goal[1]]), np.array([goal[0], start[1]]))
    if not problem.world.inside(other[0]) and not problem.world.inside(other[1]):
        out.append(other)
    return out[:count]


def sweep_queries(problem, count: int, seed: int) -> list:
    """`count` random queries on `problem`'s world: start and goal uniform over the disks'
    bounding box, outside every disk, at least half its diagonal apart (seeded)."""
    rng = np.random.default_rng(seed)
    low, high = problem.centres.min(axis=0), problem.centres.max(axis=0)
    diagonal = float(np.hypot(*(high - low)))
    out: list = []
    while len(out) < count:
        start, goal = rng.uniform(low, high), rng.uniform(low, high)
        if np.hypot(*(goal - start)) < diagonal / 2:
            continue
        if not problem.world.inside(start) and not problem.world.inside(goal):
            out.append((start, goal))
    return out


def run_size(n: int, kind: str, maps: int, queries: int, planners: list, sweep: int = 0) -> dict:
    """Time `planners` on `maps` generated fields of `n` disks (`kind` uniform or clusters)."""
    from archie_sim.scenario.generate import generate_scenarios

    scenarios = generate_scenarios(maps, n, clusters=5 if kind == "clusters" else 0, seed=7)
    worlds = []
    for index, scenario in enumerate(scenarios):
        problem = scenario.problem()
        worlds.append(
            (problem.centres, problem.radii, queries_of(problem, queries), sweep_queries(problem, sweep, index))
        )
    return time_worlds(worlds, planners)


def run_map(folder: str, queries: int, planners: list) -> dict:
    """Time `planners` on the circle model of an imported map (a folder of `archie-sim import
    ros-map` scenarios, which share it): one world, the first `queries` scenarios' queries."""
    from archie_sim.scenario import load_scenarios

    problems = [scenario.problem() for scenario in load_scenarios([folder])][:queries]
    if not problems:
        raise SystemExit(f"error: {folder}: no scenarios")
    pairs = [(np.array(p.start), np.array(p.goal)) for p in problems]
    rows = time_worlds([(problems[0].centres, problems[0].radii, pairs, [])], planners)
    rows["circles"] = len(problems[0].radii)
    return rows


def time_worlds(worlds: list, planners: list) -> dict:
    """For each world ``(centres, radii, [(start, goal), ...], [(start, goal), ...])`` and
    planner: a fresh `World` prepared, then each query of the first list planned twice (first,
    again; the world's first call also counted as cold), then each of the second once (sweep);
    times, plans and peak memory."""
    from planner import registry
    from planner.check import polyline_clearance
    from planner.problem import Problem, Query, World

    made = {name: registry.make(name) for name in planners}
    rows: dict = {
        name: {"prepare": [], "cold": [], "first": [], "again": [], "sweep": [], "plans": []} for name in planners
    }

    def record(name: str, plan, centres, radii) -> None:
        collides = bool(plan.solved and polyline_clearance(plan.waypoints, centres, radii).collides)
        rows[name]["plans"].append(
            {
                "status": str(plan.status),
                "length": plan.length,
                "collides": collides,
                "fallback": int(plan.stats.get("fallback", 0)),
            }
        )

    for centres, radii, pairs, more in worlds:
        for name in planners:
            world = World(centres, radii)
            t0 = CLOCK()
            prepare(made[name], world)
            rows[name]["prepare"].append(CLOCK() - t0)
            for start, goal in pairs:
                query = Problem(world=world, query=Query(start, goal))
                t0 = CLOCK()
                plan = made[name].plan(query)
                rows[name]["first"].append(CLOCK() - t0)
                t0 = CLOCK()
                made[name].plan(query)
                rows[name]["again"].append(CLOCK() - t0)
                record(name, plan, centres, radii)
            if pairs:
                rows[name]["cold"].append(rows[name]["first"][-len(pairs)])
            for start, goal in more:
                t0 = CLOCK()
                plan = made[name].plan(Problem(world=world, query=Query(start, goal)))
                rows[name]["sweep"].append(CLOCK() - t0)
                record(name, plan, centres, radii)
    rows["peak_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return rows


def median(values: list) -> float:
    return statistics.median(values) if values else math.nan


def quantile(values: list, q: float) -> float:
    return float(np.quantile(np.array(values), q)) if values else float("nan")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", default="1000,5000,10000")
    parser.add_argument("--maps", type=int, default=3)
    parser.add_argument("--queries", type=int, default=3)
    parser.add_argument("--kinds", default="uniform,clusters")
    parser.add_argument(
        "--sweep", type=int, default=0, help="random queries more per world after the fixed ones (timed once each)"
    )
    parser.add_argument("--planners", default="optimal,bintree-plus")
    parser.add_argument("--wall", action="store_true", help="time with the wall clock instead of CPU time")
    parser.add_argument(
        "--lazy", action="store_true", help="prepare optimal's worlds without their visibility graph (queries make it)"
    )
    parser.add_argument(
        "--ros-maps", default="", help="comma-separated folders of imported map scenarios (one world each)"
    )
    parser.add_argument("--one", default=None, help=argparse.SUPPRESS)  # internal: "n,kind" in this process
    args = parser.parse_args(argv)
    planners = args.planners.split(",")
    global CLOCK, LAZY
    if args.wall:
        CLOCK = time.perf_counter
    LAZY = args.lazy
    if args.one:
        what, _, arg = args.one.partition(",")
        if what == "map":
            print(json.dumps(run_map(arg, args.queries, planners)))
        else:
            print(json.dumps(run_size(int(what), arg, args.maps, args.queries, planners, args.sweep)))
        return 0
    sizes = [int(v) for v in args.sizes.split(",") if v.strip()]
    ros_maps = [v for v in args.ros_maps.split(",") if v.strip()]
    report(sizes, args.kinds.split(","), planners, args.maps, args.queries, args.wall, ros_maps, args.sweep, args.lazy)
    return 0


def report(
    sizes: list,
    kinds: list,
    planners: list,
    maps: int,
    queries: int,
    wall: bool = False,
    ros_maps: tuple = (),
    sweep: int = 0,
    lazy: bool = False,
) -> None:
    """Run every (kind, size) in a subprocess of its own and print the tables: times per
    planner with the fitted exponents, peak memory, and bintree-plus's quality against optimal
    when both ran; then the table of each imported map of `ros_maps` (its circle count, one
    world, its scenarios' queries). The load average is printed before and after (the machine
    is shared)."""
    print(f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    results: dict = {}
    kinds = kinds if sizes else []
    jobs = [(kind, n, f"{n},{kind}") for kind in kinds for n in sizes]
    jobs += [("map", folder, f"map,{folder}") for folder in ros_maps]
    for kind, n, one in jobs:
        cmd = [sys.executable, __file__, "--one", one, "--maps", str(maps)]
        cmd += ["--queries", str(queries), "--planners", ",".join(planners), "--sweep", str(sweep)]
        cmd += ["--wall"] if wall else []
        cmd += ["--lazy"] if lazy else []
        out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
        results[(kind, n)] = json.loads(out.splitlines()[-1])
        print(f"# done {kind} {n}", file=sys.stderr, flush=True)
    print(f"times: medians in ms of {'wall-clock' if wall else 'CPU'} time")
    if lazy:
        print("optimal prepared without its visibility graph (--lazy): each query makes the departures it needs")
    else:
        print("optimal prepared with its visibility graph (every circle's departures; --lazy leaves it out)")
    print("prepare: per world (built once, shared by its queries); first: per query on that world, filling its")
    print("caches; again: the same query repeated (every cache filled); cold: a fresh world's first query;")
    print(f"sweep: {sweep} random queries more per world, each once, after those (a sweep on one map)")
    head = (
        f"{'planner':<13} {'kind':<9} {'disks':>6} {'queries':>7} {'prepare ms':>10} {'cold ms':>8} {'first ms':>9} "
        f"{'again ms':>9} {'max first':>9} {'sweep ms':>9} {'max sweep':>9} {'peak MB':>8}"
    )
    print(head)
    print("-" * len(head))
    for name in planners:
        for kind in kinds:
            for n in sizes:
                row = results[(kind, n)][name]
                print(
                    f"{name:<13} {kind:<9} {n:>6} {len(row['first']) + len(row['sweep']):>7} "
                    f"{1000 * statistics.median(row['prepare']):>10.1f} {1000 * median(row['cold']):>8.1f} "
                    f"{1000 * statistics.median(row['first']):>9.1f} {1000 * statistics.median(row['again']):>9.1f} "
                    f"{1000 * max(row['first']):>9.1f} {1000 * median(row['sweep']):>9.1f} "
                    f"{1000 * max(row['sweep'], default=math.nan):>9.1f} {results[(kind, n)]['peak_mb']:>8.0f}"
                )
            peak = max(results[(kind, n)]["peak_mb"] for n in sizes)
            print(f"  {name} {kind}: peak memory {peak:.0f} MB (largest size {sizes[-1]}; one process per size)")
            if len(sizes) > 1:
                lo, hi = sizes[0], sizes[-1]
                for what in ("cold", "first", "again", "sweep")[: 4 if sweep else 3]:
                    a = median(results[(kind, lo)][name][what])
                    b = median(results[(kind, hi)][name][what])
                    slope = math.log(b / a) / math.log(hi / lo)
                    nlogn = math.log((hi * math.log(hi)) / (lo * math.log(lo))) / math.log(hi / lo)
                    print(
                        f"  {name} {kind} {what}: fitted exponent {slope:.2f} "
                        f"({lo} -> {hi}; n log n would be {nlogn:.2f})"
                    )
    if "optimal" in planners and "bintree-plus" in planners:
        print()
        head = (
            f"{'kind':<9} {'disks':>6} {'queries':>7} {'opt solved':>10} {'bp solved':>9} "
            f"{'collides':>8} {'fallback':>8} "
            f"{'median':>8} {'p95':>8} {'median nf':>9} {'p95 nf':>8}"
        )
        print("bintree-plus / optimal length ratio (nf: without the queries that fell back)")
        print(head)
        print("-" * len(head))
        for kind, n in [(kind, n) for kind in kinds for n in sizes] + [("map", folder) for folder in ros_maps]:
            opt = results[(kind, n)]["optimal"]["plans"]
            bp = results[(kind, n)]["bintree-plus"]["plans"]
            ratios, ratios_nf = [], []
            for a, b in zip(opt, bp):
                if a["status"] == "solved" and b["status"] == "solved" and a["length"] > 0:
                    ratios.append(b["length"] / a["length"])
                    if not b["fallback"]:
                        ratios_nf.append(b["length"] / a["length"])
            label = os.path.basename(os.path.normpath(n)) if kind == "map" else n
            print(
                f"{kind:<9} {label:>6} {len(opt):>7} {sum(p['status'] == 'solved' for p in opt):>10} "
                f"{sum(p['status'] == 'solved' and not p['fallback'] for p in bp):>9} "
                f"{sum(p['collides'] for p in bp):>8} {sum(p['fallback'] for p in bp):>8} "
                f"{quantile(ratios, 0.5):>8.5f} {quantile(ratios, 0.95):>8.5f} "
                f"{quantile(ratios_nf, 0.5):>9.5f} {quantile(ratios_nf, 0.95):>8.5f}"
            )
    if ros_maps:
        print()
        print("imported maps: one world each (the circle model), its scenarios' queries")
        head = (
            f"{'planner':<13} {'map':<24} {'circles':>7} {'queries':>7} {'prepare ms':>10} {'first ms':>9} "
            f"{'again ms':>9} {'max first':>9} {'solved':>6} {'peak MB':>8}"
        )
        print(head)
        print("-" * len(head))
        for name in planners:
            for folder in ros_maps:
                result = results[("map", folder)]
                row = result[name]
                print(
                    f"{name:<13} {os.path.basename(os.path.normpath(folder)):<24} {result['circles']:>7} "
                    f"{len(row['first']):>7} {1000 * statistics.median(row['prepare']):>10.1f} "
                    f"{1000 * statistics.median(row['first']):>9.1f} {1000 * statistics.median(row['again']):>9.1f} "
                    f"{1000 * max(row['first']):>9.1f} {sum(p['status'] == 'solved' for p in row['plans']):>6} "
                    f"{result['peak_mb']:>8.0f}"
                )
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    raise SystemExit(main())
