"""Planning time of one planner in two versions of `planner/`, in one process, query by query.

    python bench/plan_ab.py --base REV [--planner bintree-plus] [--sizes 5000,10000]
                            [--kinds uniform,clusters] [--maps 3] [--sweep 10] [--repeats 3]

The version at git revision `--base` (its `planner/` exported with ``git archive`` into a
temporary folder and imported under another name) and this checkout's are timed on the same
queries, alternately, each query `--repeats` times per version (the fastest counts): on a
shared machine the load then weighs on both alike, so the ratio of their times is a fair
comparison where the absolute times of separate runs are not. The maps and queries are
`bench/plan_scale.py`'s: `--maps` generated fields per size and kind, each prepared once per
version, with its corner-to-corner queries and `--sweep` random ones. Per size and kind it prints
the median time of each version (milliseconds of CPU time), the median over queries of base
time / this checkout's time, how many queries gave the same path length in both, and the
median node expansions.
"""

from __future__ import annotations

import argparse
import importlib
import io
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "bench"))

BASE_NAME = "planner_base"
"""The name the base version's package is imported under."""


def export_base(rev: str, into: Path) -> None:
    """`planner/` at `rev` written into ``into / BASE_NAME``, its imports renamed."""
    archive = subprocess.run(["git", "-C", str(REPO), "archive", rev, "planner"], check=True, capture_output=True)
    with tarfile.open(fileobj=io.BytesIO(archive.stdout)) as tar:
        tar.extractall(into, filter="data")
    (into / "planner").rename(into / BASE_NAME)
    for path in (into / BASE_NAME).rglob("*.py"):
        text = path.read_text()
        text = text.replace("from planner.", f"from {BASE_NAME}.").replace("import planner.", f"import {BASE_NAME}.")
        text = text.replace("from planner import", f"from {BASE_NAME} import")
        text = text.replace('"planner.', f'"{BASE_NAME}.')  # the registry's "module:Class" names
        path.write_text(text)


def load(package: str, planner: str):
    """``(planner instance, problem module)`` of `package`."""
    registry = importlib.import_module(f"{package}.registry")
    return registry.make(planner), importlib.import_module(f"{package}.problem")


def time_versions(versions: dict, scenarios: list, sweep: int, repeats: int) -> list:
    """For each query: ``{version: (seconds, length, expansions)}``."""
    from plan_scale import prepare, queries_of, sweep_queries

    out = []
    for index, scenario in enumerate(scenarios):
        problem = scenario.problem()
        pairs = queries_of(problem, 3) + sweep_queries(problem, sweep, index)
        worlds = {}
        for name, (planner, problem_module) in versions.items():
            worlds[name] = problem_module.World(problem.centres, problem.radii)
            prepare(planner, worlds[name])
        for start, goal in pairs:
            row = {}
            times: dict = {name: [] for name in versions}
            for _ in range(repeats):
                for name, (planner, problem_module) in versions.items():
                    query = problem_module.Problem(world=worlds[name], query=problem_module.Query(start, goal))
                    t0 = time.process_time()
                    plan = planner.plan(query)
                    times[name].append(time.process_time() - t0)
                    row[name] = (plan.length, plan.stats.get("nodes_expanded", 0))
            out.append({name: (min(times[name]), *row[name]) for name in versions})
        print(f"# map {index} done", file=sys.stderr, flush=True)
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--base", required=True, help="git revision of the version to compare against")
    parser.add_argument("--planner", default="bintree-plus")
    parser.add_argument("--sizes", default="5000,10000")
    parser.add_argument("--kinds", default="uniform,clusters")
    parser.add_argument("--maps", type=int, default=3)
    parser.add_argument("--sweep", type=int, default=10)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    from archie_sim.scenario.generate import generate_scenarios

    with tempfile.TemporaryDirectory() as folder:
        export_base(args.base, Path(folder))
        sys.path.insert(0, folder)
        versions = {"base": load(BASE_NAME, args.planner), "this": load("planner", args.planner)}
        print(f"{args.planner}: base {args.base} against this checkout; CPU time, fastest of {args.repeats}")
        head = (
            f"{'kind':<9} {'disks':>6} {'queries':>7} {'base ms':>8} {'this ms':>8} {'base/this':>9} "
            f"{'same length':>11} {'expanded':>8}"
        )
        print(head)
        print("-" * len(head))
        for kind in args.kinds.split(","):
            for n in [int(v) for v in args.sizes.split(",")]:
                clusters = 5 if kind == "clusters" else 0
                scenarios = generate_scenarios(args.maps, n, clusters=clusters, seed=7)
                rows = time_versions(versions, scenarios, args.sweep, args.repeats)
                base = [r["base"][0] for r in rows]
                this = [r["this"][0] for r in rows]
                same = sum(r["base"][1] == r["this"][1] for r in rows)
                print(
                    f"{kind:<9} {n:>6} {len(rows):>7} {1000 * statistics.median(base):>8.1f} "
                    f"{1000 * statistics.median(this):>8.1f} {float(np.median(np.array(base) / np.array(this))):>9.3f} "
                    f"{same:>11} {statistics.median(r['this'][2] for r in rows):>8.0f}",
                    flush=True,
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
