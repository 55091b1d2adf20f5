"""Quality of `bintree-plus` against the seed (`bintree`) and the optimum, with a per-fix ablation.

    python bench/bintree_plus_quality.py [--count 500] [--obstacles 5-250] [--clusters 3]
                                         [--seed 0] [--repeats 3] [--no-ablation]
                                         [--sizes 120,1000] [--size-cases 20]

For each map set (the seed maps, then `--count` scenarios from `archie_sim.scenario.generate` with
`--obstacles` disks and `--clusters` walls/U-traps of overlapping disks each) and each planner
it prints one row:

- `collide`: share of solved paths whose waypoints polyline enters a disk (exact checker,
  `planner.check.polyline_clearance` below ``-TOL``);
- `success`: share of the cases `optimal` solves that the planner solves collision-free;
- `ratio_med`, `ratio_p95`: median and 95th percentile of path length / optimal length over
  the collision-free solved cases;
- `ms_med`: median planning time (per case the median of `--repeats` calls timed with
  ``time.perf_counter``, then the median over cases);
- `fallback`: cases where `bintree-plus` handed over to `optimal` (``stats["fallback"]``).

The ablation rows are `bintree-plus` with one fix switched off (``-check_legs`` etc.; see
`planner.bintree_plus`; ``-bound`` runs with ``max_nodes=1000``); with a fix off the fallback
still answers where the tree gives up, so compare their `fallback` counts, and the
``-fallback`` row shows what the tree alone solves. `--sizes` adds a timing table at fixed disk counts (no clusters,
`--size-cases` maps each). Timings on a shared machine are noisy: compare rows of one run.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from planner.bintree import BintreePlanner
from planner.bintree_plus import BintreePlusPlanner
from planner.check import polyline_clearance
from planner.optimal import OptimalPlanner

REPO = Path(__file__).resolve().parents[1]
SEED_DIR = REPO / "scenarios" / "seed"
FIXES = ("check_legs", "first_entered", "multi_waypoints", "tighten", "clusters", "bound")


def planners(ablation: bool) -> dict[str, object]:
    out = {"bintree": BintreePlanner(), "bintree-plus": BintreePlusPlanner(), "optimal": OptimalPlanner()}
    if ablation:
        for fix in FIXES:
            # without the bound the tree grows exponentially: a smaller cap keeps the bench short
            extra = {"max_nodes": 1000} if fix == "bound" else {}
            out[f"bintree-plus -{fix}"] = BintreePlusPlanner(**{fix: False}, **extra)
        out["bintree-plus -fallback"] = BintreePlusPlanner(fallback=False)
    return out


def timed(planner, problem, repeats: int):
    times, plan = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        plan = planner.plan(problem)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), plan


def percentile(values, q: float) -> float:
    return float(np.percentile(values, q)) if values else math.nan


def evaluate(problems, named: dict, repeats: int) -> dict[str, dict]:
    """Per planner: counts, ratios, times over `problems` (optimal is the reference)."""
    rows = {
        name: {"solved": 0, "collide": 0, "ok": 0, "ratios": [], "ms": [], "fallback": 0, "status": {}}
        for name in named
    }
    reference = OptimalPlanner()
    solvable = 0
    worst = {name: (0.0, None) for name in named}
    for index, problem in enumerate(problems):
        optimum = reference.plan(problem)
        if optimum.solved:
            solvable += 1
        for name, planner in named.items():
            seconds, plan = timed(planner, problem, repeats)
            row = rows[name]
            row["ms"].append(seconds * 1e3)
            row["status"][plan.status.value] = row["status"].get(plan.status.value, 0) + 1
            row["fallback"] += int(plan.stats.get("fallback", 0) or 0)
            if not plan.solved:
                continue
            row["solved"] += 1
            if polyline_clearance(plan.waypoints, problem.centres, problem.radii).collides:
                row["collide"] += 1
                continue
            if optimum.solved:
                row["ok"] += 1
                ratio = plan.length / optimum.length if optimum.length > 0 else 1.0
                row["ratios"].append(ratio)
                if ratio > worst[name][0]:
                    worst[name] = (ratio, index)
    for name in named:
        rows[name]["solvable"] = solvable
        rows[name]["worst"] = worst[name]
    return rows


def print_table(title: str, rows: dict, n_cases: int) -> None:
    print(f"\n## {title} ({n_cases} cases)")
    header = (
        f"{'planner':<28} {'collide':>8} {'success':>8} {'ratio_med':>10} {'ratio_p95':>10} "
        f"{'ms_med':>8} {'fallback':>8}  statuses"
    )
    print(header)
    print("-" * len(header))
    for name, row in rows.items():
        collide = row["collide"] / row["solved"] if row["solved"] else 0.0
        success = row["ok"] / row["solvable"] if row["solvable"] else math.nan
        med = statistics.median(row["ratios"]) if row["ratios"] else math.nan
        p95 = percentile(row["ratios"], 95)
        ms = statistics.median(row["ms"]) if row["ms"] else math.nan
        fallback = str(row["fallback"]) if name.startswith("bintree-plus") else "-"
        statuses = " ".join(f"{k}={v}" for k, v in sorted(row["status"].items()))
        print(
            f"{name:<28} {collide:>8.1%} {success:>8.1%} {med:>10.5f} {p95:>10.5f} {ms:>8.2f} {fallback:>8}  {statuses}"
        )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=500)
    parser.add_argument("--obstacles", default="5-250")
    parser.add_argument("--clusters", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--no-ablation", action="store_true")
    parser.add_argument(
        "--sizes", default="120,1000", help="comma-separated disk counts for the timing table ('' for none)"
    )
    parser.add_argument("--size-cases", type=int, default=20)
    args = parser.parse_args(argv)

    from archie_sim.scenario import load_scenarios
    from archie_sim.scenario.generate import generate_scenarios, parse_obstacles

    named = planners(not args.no_ablation)
    seed_problems = [s.problem() for s in load_scenarios([SEED_DIR])]
    print_table("seed maps", evaluate(seed_problems, named, args.repeats), len(seed_problems))

    if args.count:
        lo, hi = parse_obstacles(args.obstacles)
        scenarios = generate_scenarios(args.count, (lo, hi), clusters=args.clusters, seed=args.seed)
        problems = [s.problem() for s in scenarios]
        rows = evaluate(problems, named, args.repeats)
        print_table(f"generated: {lo}-{hi} disks, {args.clusters} clusters, seed {args.seed}", rows, len(problems))
        ratio, index = rows["bintree-plus"]["worst"]
        if index is not None:
            print(f"worst bintree-plus ratio {ratio:.5f} at generated index {index} ({scenarios[index].description})")

    sizes = [int(s) for s in args.sizes.split(",") if s.strip()]
    if sizes:
        timing = {"bintree-plus": named["bintree-plus"], "optimal": named["optimal"]}
        print(f"\n## timing at fixed sizes ({args.size_cases} generated maps each, no clusters)")
        print(f"{'disks':>6} {'planner':<14} {'ms_med':>8} {'ms_p95':>8} {'ratio_med':>10} {'fallback':>8}")
        for n in sizes:
            problems = [s.problem() for s in generate_scenarios(args.size_cases, n, seed=args.seed + n)]
            rows = evaluate(problems, timing, args.repeats)
            for name, row in rows.items():
                med = statistics.median(row["ratios"]) if row["ratios"] else math.nan
                fallback = str(row["fallback"]) if name == "bintree-plus" else "-"
                print(
                    f"{n:>6} {name:<14} {statistics.median(row['ms']):>8.2f} "
                    f"{percentile(row['ms'], 95):>8.2f} {med:>10.5f} {fallback:>8}"
                )
    return 0


if __name__ == "__main__":
    sys.exit(main())
