"""Timing of `bintree` on the seed maps: status, nodes, depth, length, clearance, median ms.

Run: python bench/bintree_seed.py [--repeats N] [--max-nodes N]
fig91 never finishes at planning radius 0.7 m (its branches cycle), so it runs to the node
cap; it is timed with fewer repeats.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from archie_sim.scenario import load_scenario
from planner.bintree import BintreePlanner
from planner.check import polyline_clearance

SEED = Path(__file__).resolve().parents[1] / "scenarios" / "seed"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=50)
    parser.add_argument("--max-nodes", type=int, default=100_000)
    args = parser.parse_args()
    planner = BintreePlanner(max_nodes=args.max_nodes)
    medians = []
    print(
        f"{'map':8s} {'status':8s} {'nodes':>6s} {'depth':>6s} {'length_m':>9s} {'clearance_m':>12s} "
        f"{'collides':>8s} {'median_ms':>10s}"
    )
    for path in sorted(SEED.glob("*.yaml")):
        problem = load_scenario(path).problem()
        plan = planner.plan(problem)
        repeats = args.repeats if plan.stats["nodes"] < 1000 else 3
        times = []
        for _ in range(repeats):
            start = time.perf_counter()
            planner.plan(problem)
            times.append((time.perf_counter() - start) * 1e3)
        median = statistics.median(times)
        medians.append(median)
        if plan.solved:
            clearance = polyline_clearance(plan.waypoints, problem.centres, problem.radii)
            length, value, collides = f"{plan.length:.4f}", f"{clearance.value:+.4f}", str(clearance.collides)
        else:
            length = value = collides = "-"
        print(
            f"{path.stem:8s} {plan.status.value:8s} {plan.stats['nodes']:6d} {plan.stats['depth']:6d} "
            f"{length:>9s} {value:>12s} {collides:>8s} {median:10.3f}"
        )
    print(f"median over {len(medians)} seed maps: {statistics.median(medians):.3f} ms; max {max(medians):.1f} ms")


if __name__ == "__main__":
    main()
