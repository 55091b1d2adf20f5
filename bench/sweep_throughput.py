"""Sweep throughput: scenarios per second and peak memory, per executor, with and without
simulation.

Generates seeded scenarios (`archie_sim.generate.generate_scenarios`) into a temporary
folder, then runs ``archie-sim sweep`` as a subprocess for each (mode, executor) pair and
samples the memory of its whole process tree (psutil, every 0.2 s). Prints, per pair:
wall time of the command (sweep and report), the sweep's own wall time (meta.json
``wall_s``), scenarios and runs per second, peak RSS of the sweep process itself and peak
summed RSS of the process tree (workers included).

    python bench/sweep_throughput.py                       # 1000 no-sim, 20 with simulation
    python bench/sweep_throughput.py --count 1000 --sim-count 1000

Targets on the 2-core reference machine: 1 000 scenarios x (bintree, bintree-plus, optimal)
without simulation under 60 s; with simulation under 10 minutes. A --sim-count smaller than
--count is reported as measured, with the extrapolation to --count printed as such.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

PLANNERS = "bintree,bintree-plus,optimal"


def _tree_rss(proc) -> tuple[int, int]:
    """(RSS of `proc`, summed RSS of `proc` and its descendants), bytes."""
    import psutil

    try:
        own = proc.memory_info().rss
        total = own
        for child in proc.children(recursive=True):
            try:
                total += child.memory_info().rss
            except psutil.Error:
                pass
        return own, total
    except psutil.Error:
        return 0, 0


def run_sweep(folder: Path, out: Path, executor: str, jobs: int, simulate: bool, repeats: int, time_limit: float) -> dict:
    command = [
        sys.executable, "-m", "archie_sim", "sweep", str(folder), "--planners", PLANNERS,
        "--jobs", str(jobs), "--repeats", str(repeats), "--out", str(out), "--plots", "none",
        "--executor", executor, "--time-limit", str(time_limit),
    ]
    if not simulate:
        command.append("--no-sim")
    began = time.perf_counter()
    proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    peak = {"own": 0, "tree": 0}
    try:
        import psutil

        handle = psutil.Process(proc.pid)

        def sample():
            while proc.poll() is None:
                own, tree = _tree_rss(handle)
                peak["own"] = max(peak["own"], own)
                peak["tree"] = max(peak["tree"], tree)
                time.sleep(0.2)

        sampler = threading.Thread(target=sample, daemon=True)
        sampler.start()
    except ImportError:
        sampler = None
    _, err = proc.communicate()
    wall = time.perf_counter() - began
    if sampler is not None:
        sampler.join(timeout=2)
    if proc.returncode != 0:
        raise SystemExit(f"sweep failed ({executor}, sim={simulate}): {err.strip().splitlines()[-1:]}")
    meta = json.loads((out / "meta.json").read_text())
    rows = meta.get("rows", 0)
    return {"wall": wall, "sweep_wall": meta.get("wall_s", wall), "rows": rows,
            "own_mb": peak["own"] / 2**20, "tree_mb": peak["tree"] / 2**20}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=1000, help="scenarios without simulation")
    parser.add_argument("--sim-count", type=int, default=20, help="scenarios with simulation (0: skip)")
    parser.add_argument("--obstacles", default="5-60", help="obstacles per scenario, N or MIN-MAX")
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=1, help="timed planning calls per run (sweep default: 5)")
    parser.add_argument("--time-limit", type=float, default=60.0, help="per-run limit, seconds")
    parser.add_argument("--executors", default="local,dask-local")
    args = parser.parse_args()

    from archie_sim.generate import generate_scenarios
    from archie_sim.scenario import save_scenario

    executors = [e for e in args.executors.split(",") if e]
    if "dask-local" in executors:
        try:
            import distributed  # noqa: F401
        except ImportError:
            print('dask-local skipped: pip install -e ".[dask]"')
            executors.remove("dask-local")
    work = Path(tempfile.mkdtemp(prefix="sweep-bench-"))
    try:
        count = max(args.count, args.sim_count)
        scenarios = generate_scenarios(count, args.obstacles, seed=args.seed)
        folders = {}
        for n in {args.count, args.sim_count} - {0}:
            folder = work / f"scenarios-{n}"
            for scenario in scenarios[:n]:
                save_scenario(scenario, folder / f"{scenario.name}.yaml")
            folders[n] = folder
        print(f"sweep throughput: {PLANNERS}, obstacles {args.obstacles}, seed {args.seed}, --jobs {args.jobs}, "
              f"--repeats {args.repeats}, --time-limit {args.time_limit:g} s, --plots none")
        header = f"{'mode':<8} {'executor':<11} {'scenarios':>9} {'runs':>6} {'wall s':>8} {'sweep s':>8} " \
                 f"{'scen/s':>7} {'runs/s':>7} {'peak MB (sweep)':>16} {'peak MB (tree)':>15}"
        print(header)
        print("-" * len(header))
        for simulate, n in ((False, args.count), (True, args.sim_count)):
            if n <= 0:
                continue
            for executor in executors:
                out = work / f"out-{executor}-{'sim' if simulate else 'nosim'}"
                r = run_sweep(folders[n], out, executor, args.jobs, simulate, args.repeats, args.time_limit)
                rate = n / r["sweep_wall"]
                print(f"{'sim' if simulate else 'no-sim':<8} {executor:<11} {n:>9} {r['rows']:>6} {r['wall']:>8.1f} "
                      f"{r['sweep_wall']:>8.1f} {rate:>7.2f} {r['rows'] / r['sweep_wall']:>7.2f} "
                      f"{r['own_mb']:>16.0f} {r['tree_mb']:>15.0f}", flush=True)
                if simulate and n < args.count:
                    print(f"{'':<8} {'':<11} extrapolated, NOT measured: {args.count} scenarios with simulation "
                          f"~ {args.count / rate / 60:.1f} min at this rate")
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
