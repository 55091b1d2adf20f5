"""The comparison planners side by side: per suite, planner and budget, the success rate, the
rate of solved paths that enter a planning disk (exact check), the median and 95th-percentile
ratio to the optimum (over solved paths, colliding ones included) and the median planning time.

Run: python bench/peers.py [--budgets 0.01,0.05,0.25,1] [--queries 40] [--planners ...]
Suites: the seed maps (scenarios/seed) and the first --queries OMPL circle queries
(scenarios/ompl_circles). Every run goes through `archie_sim.runner.run_one` against one
`optimal` reference per scenario, so the scoring is the sweep's. The OMPL planners run at
every budget (their `time_limit`); the others once. The default takes about 5 minutes on
one core; OMPL planners are skipped (with a note) when `ompl` is not installed.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from archie_sim.runner import reference_plan, run_one
from archie_sim.scenario import load_scenarios
from planner import registry

ROOT = Path(__file__).resolve().parents[1]
ANYTIME = ("ompl-rrtstar", "ompl-prmstar", "ompl-bitstar", "ompl-informedrrtstar")
OTHERS = ("bintree-plus", "grid-astar", "grid-astar:resolution=0.2")


def _configs(planners: list[str], budgets: list[float]) -> list[registry.PlannerConfig]:
    configs = []
    for text in planners:
        config = registry.parse_config(text)
        if not registry.get_spec(config.name).installed():
            print(f"note: {config.name} skipped: {registry.get_spec(config.name).install_hint or 'not installed'}")
            continue
        if config.name in ANYTIME:
            configs.extend(config.with_params(time_limit=b) for b in budgets)
        else:
            configs.append(config)
    return configs


def _percentile(values, q):
    return float(np.percentile(values, q)) if values else float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budgets", default="0.01,0.05,0.25,1", help="time limits (s) of the anytime planners")
    parser.add_argument("--queries", type=int, default=40, help="how many OMPL circle queries (0..100)")
    parser.add_argument("--planners", default=",".join(OTHERS + ANYTIME), help="comma-separated configs; ';' inside")
    args = parser.parse_args()
    budgets = [float(b) for b in args.budgets.split(",") if b.strip()]
    planners = [p.strip().replace(";", ",") for p in args.planners.split(",") if p.strip()]
    configs = _configs(planners, budgets)
    suites = {
        "seed": load_scenarios([ROOT / "scenarios" / "seed"]),
        "circles": load_scenarios([ROOT / "scenarios" / "ompl_circles"])[: args.queries],
    }
    began = time.perf_counter()
    header = (
        f"{'suite':8s} {'planner':36s} {'n':>4s} {'success':>8s} {'collide':>8s} "
        f"{'ratio_med':>10s} {'ratio_p95':>10s} {'ms_med':>9s}"
    )
    lines = []
    for suite, scenarios in suites.items():
        references = {s.name: reference_plan(s.problem()) for s in scenarios}
        for config in configs:
            rows = [run_one(s, config, reference=references[s.name]).result for s in scenarios]
            solved = [r for r in rows if r.solved]
            ratios = [r.ratio for r in solved if r.ratio is not None]
            collide = sum(r.collides for r in solved) / len(solved) if solved else float("nan")
            line = (
                f"{suite:8s} {config.label:36s} {len(rows):4d} {len(solved) / len(rows):8.2f} {collide:8.2f} "
                f"{(statistics.median(ratios) if ratios else float('nan')):10.4f} {_percentile(ratios, 95):10.4f} "
                f"{statistics.median(r.plan_ms_median for r in rows):9.2f}"
            )
            lines.append(line)
            print(line if len(lines) > 1 else header + "\n" + line, flush=True)
    print(
        f"(success: solved / runs; collide: solved paths entering a disk by more than 1e-9 m; "
        f"ratio over solved paths; {time.perf_counter() - began:.0f} s in all)"
    )


if __name__ == "__main__":
    main()
