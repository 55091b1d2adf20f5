"""Planning time of every registered planner on the seed maps and on seeded random maps.

    python bench/plan_time.py [--repeats 5] [--cases 8] [--sizes 10,30,60,120,250,1000]
                              [--planners optimal,bintree] [--seed 0] [--budget 15] [--warm]
                              [--maps 3] [--queries 3] [--kinds uniform,clusters] [--sweep 0] [--lazy]

Sizes from `SCALE_FROM` disks up are building scale (``--sizes 1000,5000,10000``): they are
timed by `bench/plan_scale.py` for `optimal` and `bintree-plus` (those of `--planners`), with
the world and the query apart (per-world preparation, first query, repeated query, in CPU
time), on `--maps` generated fields per kind (uniform, ``--clusters 5``) and `--queries`
queries each, with fitted exponents, peak memory and bintree-plus's quality; the options
`--maps`, `--queries`, `--kinds`, `--sweep` (random queries more per field, timed once each
in turn, as a sweep of many queries on one map serves them), `--ros-maps` (folders of
`archie-sim import ros-map` scenarios: each map's circle model one world, its scenarios'
queries) and `--lazy` (`optimal`'s worlds prepared without their visibility graph, which
the queries then make) are theirs. The
smaller sizes and the seed maps make the table below (left out when every size is building
scale).

For each planner and map set it prints the number of cases, how many were solved, the median
planning time (milliseconds; per case the median of `--repeats` calls timed with
``time.perf_counter``, each call on a fresh world unless `--warm`, then the median over
cases), how many solved paths enter a disk (exact checker), the slowest case, and the median ratio of
the path length to the optimum (`optimal`'s exact length) over the cases both solved.
Random maps come from `archie_sim.scenario.generate` (square field growing with sqrt(N) so the density
stays passable, radii 0.2-0.6 m, start and goal at opposite corners outside every disk).
`--budget` (seconds) bounds the time spent on one planner and one map size: once exceeded, the
remaining cases of that row are left out (the cases column says how many ran). Timings on a
shared machine are noisy: compare rows of one run.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

from planner import registry
from planner.check import polyline_clearance
from planner.problem import Problem, World

REPO = Path(__file__).resolve().parents[1]
SCALE_FROM = 1000
"""Disks from which a size is timed at building scale (`bench/plan_scale.py`)."""
SCALE_PLANNERS = ("optimal", "bintree-plus")
SEED_DIR = REPO / "scenarios" / "seed"


def seed_problems() -> list[Problem]:
    from archie_sim.scenario import load_scenarios

    return [scenario.problem() for scenario in load_scenarios([SEED_DIR])]


def random_problems(n_disks: int, cases: int, seed: int) -> list[Problem]:
    from archie_sim.scenario.generate import generate_scenarios

    return [scenario.problem() for scenario in generate_scenarios(cases, n_disks, seed=seed + n_disks)]


def time_plan(planner, problem: Problem, repeats: int, budget_left: float, warm: bool = False):
    """(median seconds, last plan). Stops repeating once one call takes over a quarter of
    the remaining budget. Each call is given a fresh world (everything a planner derives from
    the disks is built inside the timed call), unless `warm`: then the calls share one world
    and all but the first reuse what the first built."""
    times = []
    plan = None
    for _ in range(repeats):
        given = problem if warm else Problem(world=World(problem.centres, problem.radii), query=problem.query)
        t0 = time.perf_counter()
        plan = planner.plan(given)
        times.append(time.perf_counter() - t0)
        if times[-1] > budget_left / 4:
            break
    return statistics.median(times), plan


def load_planners(names: list[str]) -> dict[str, object]:
    planners = {}
    for name in names:
        try:
            planners[name] = registry.make(name)
        except Exception as exc:  # noqa: BLE001 - not installed, not written yet, import error: say so, go on
            print(f"note: skipping planner '{name}': {type(exc).__name__}: {exc}", file=sys.stderr)
    return planners


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5, help="timed calls per case (median)")
    parser.add_argument("--cases", type=int, default=8, help="random maps per size")
    parser.add_argument("--sizes", default="10,30,60,120,250,1000", help="comma-separated disk counts")
    parser.add_argument("--planners", default=None, help="comma-separated names (default: every available planner)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random maps")
    parser.add_argument("--budget", type=float, default=15.0, help="seconds per planner and map size")
    parser.add_argument("--no-seed-maps", action="store_true", help="leave out the seed maps")
    parser.add_argument(
        "--warm",
        action="store_true",
        help="repeated calls share one world (per-query time once the world's structures exist)",
    )
    parser.add_argument("--maps", type=int, default=3, help="building scale: generated fields per size and kind")
    parser.add_argument("--queries", type=int, default=3, help="building scale: queries per field")
    parser.add_argument("--kinds", default="uniform,clusters", help="building scale: uniform and/or clusters")
    parser.add_argument(
        "--sweep", type=int, default=0, help="building scale: random queries more per field (a sweep on one map)"
    )
    parser.add_argument(
        "--ros-maps", default="", help="building scale: comma-separated folders of imported map scenarios"
    )
    parser.add_argument(
        "--lazy", action="store_true", help="building scale: prepare optimal's worlds without their visibility graph"
    )
    args = parser.parse_args(argv)
    try:
        sizes = [int(s) for s in args.sizes.split(",") if s.strip()]
    except ValueError:
        print(f"error: --sizes: expected comma-separated disk counts, got {args.sizes!r}", file=sys.stderr)
        return 2
    large = [n for n in sizes if n >= SCALE_FROM]
    sizes = [n for n in sizes if n < SCALE_FROM]
    ros_maps = [v for v in args.ros_maps.split(",") if v.strip()]
    if sizes or not (large or ros_maps):
        status = small_table(args, sizes)
        if status:
            return status
    if large or ros_maps:
        wanted = args.planners.split(",") if args.planners else list(SCALE_PLANNERS)
        scale = [name for name in SCALE_PLANNERS if name in wanted]
        if not scale:
            print(f"error: --planners: building scale times {' and '.join(SCALE_PLANNERS)} only", file=sys.stderr)
            return 2
        if sizes:
            print()
        print(f"building scale: {', '.join(map(str, large)) or 'no'} generated sizes (bench/plan_scale.py)")
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        import plan_scale

        plan_scale.report(
            large,
            args.kinds.split(","),
            scale,
            args.maps,
            args.queries,
            ros_maps=ros_maps,
            sweep=args.sweep,
            lazy=args.lazy,
        )
    return 0


def small_table(args, sizes: list[int]) -> int:
    """The table of every planner on the seed maps and the random maps of `sizes`."""
    names = args.planners.split(",") if args.planners else registry.available()
    for name in registry.names():
        if name not in registry.available() and (args.planners is None or name in names):
            print(f"note: planner '{name}' is registered but its dependencies are not installed", file=sys.stderr)
    if "optimal" not in names:
        names = names + ["optimal"]  # the reference for every ratio
        report_optimal = False
    else:
        report_optimal = True
    planners = load_planners(names)
    if "optimal" not in planners:
        print("error: the reference planner 'optimal' cannot be loaded", file=sys.stderr)
        return 2
    reference = planners["optimal"]

    suites: list[tuple[str, list[Problem]]] = []
    if not args.no_seed_maps:
        suites.append(("seed", seed_problems()))
    for n in sizes:
        suites.append((str(n), random_problems(n, args.cases, args.seed)))

    header = (
        f"{'planner':<14} {'obstacles':>9} {'cases':>5} {'solved':>6} {'collides':>8} "
        f"{'median ms':>10} {'max ms':>10} {'median ratio':>12}"
    )
    print(header)
    print("-" * len(header))
    order = [n for n in names if n in planners and (n != "optimal" or report_optimal)]
    order = (["optimal"] if report_optimal else []) + [n for n in order if n != "optimal"]
    optima: dict[tuple[str, int], object] = {}
    for name in order:
        planner = planners[name]
        for label, problems in suites:
            started = time.perf_counter()
            medians, ratios, solved, collides, ran = [], [], 0, 0, 0
            for index, problem in enumerate(problems):
                left = args.budget - (time.perf_counter() - started)
                if ran and left <= 0:
                    break
                seconds, plan = time_plan(planner, problem, args.repeats, max(left, 1e-3), args.warm)
                ran += 1
                medians.append(seconds)
                key = (label, index)
                if key not in optima:
                    optima[key] = plan if name == "optimal" else reference.plan(problem)
                best = optima[key]
                if plan.solved:
                    solved += 1
                    collides += polyline_clearance(plan.waypoints, problem.centres, problem.radii).collides
                    if best.solved and best.length > 0:
                        ratios.append(plan.length / best.length)
            ms = 1000 * statistics.median(medians)
            worst = 1000 * max(medians)
            ratio = f"{statistics.median(ratios):.4f}" if ratios else "-"
            print(
                f"{name:<14} {label:>9} {ran:>5} {solved:>6} {collides:>8} {ms:>10.3f} {worst:>10.3f} {ratio:>12}",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
