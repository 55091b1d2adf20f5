"""Sweep throughput: scenarios per second and peak memory, per executor, with and without
simulation.

Generates seeded scenarios (`archie_sim.scenario.generate.generate_scenarios`) into a temporary
folder, then runs ``archie-sim sweep`` as a subprocess for each (mode, executor) pair and
samples the memory of its whole process tree (psutil, every 0.2 s). Prints, per pair:
wall time of the command (sweep and report), the sweep's own wall time (meta.json
``wall_s``), scenarios and runs per second, peak RSS of the sweep process itself and peak
summed RSS of the process tree (workers included).

    python bench/sweep_throughput.py                       # 1000 no-sim, 20 with simulation
    python bench/sweep_throughput.py --count 1000 --sim-count 1000
    python bench/sweep_throughput.py --counts 1000,10000 --sim-count 0 --executors local \
        --planners optimal,bintree-plus                  # memory flat in the scenario count?
    python bench/sweep_throughput.py --counts 1000,10000 --sim-count 0 --executors local \
        --planners testing-straight                      # the machinery alone (planner/testing.py)

With several --counts, the peak memory of each is printed side by side: a sweep streams its
results, so the peak of the sweep process (and of its workers) should be roughly the same at
1 000 and 10 000 scenarios. After each sweep, ``archie-sim report DIR --plots none`` is
run again on its own and its peak RSS printed (the report reads the folder's files back).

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


# Runs the CLI with the test-only planners of planner/testing.py registered (as the tests do).
CLI = (
    "import sys; from planner import testing; testing.install(); "
    "from archie_sim.cli import main; sys.exit(main(sys.argv[1:]))"
)


def run_sweep(
    folder: Path,
    out: Path,
    executor: str,
    jobs: int,
    simulate: bool,
    repeats: int,
    time_limit: float,
    planners: str = PLANNERS,
) -> dict:
    command = [
        sys.executable,
        "-c",
        CLI,
        "sweep",
        str(folder),
        "--planners",
        planners,
        "--jobs",
        str(jobs),
        "--repeats",
        str(repeats),
        "--out",
        str(out),
        "--plots",
        "none",
        "--executor",
        executor,
        "--time-limit",
        str(time_limit),
    ]
    if not simulate:
        command.append("--no-sim")
    result = _measure(command)
    meta = json.loads((out / "meta.json").read_text())
    rows = meta.get("rows", 0)
    return {**result, "sweep_wall": meta.get("wall_s", result["wall"]), "rows": rows}


def run_report(out: Path) -> dict:
    """`archie-sim report DIR --plots none` on its own: wall time and peak RSS (pictures
    are drawn one at a time, so they add time, not memory)."""
    return _measure([sys.executable, "-c", CLI, "report", str(out), "--plots", "none"])


def _measure(command: list[str]) -> dict:
    """Run `command`, sampling the RSS of its process tree every 0.2 s: wall time (s), peak
    RSS of the process itself and peak summed RSS of the tree (MB)."""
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
        raise SystemExit(f"failed: {' '.join(command[3:6])}: {err.strip().splitlines()[-1:]}")
    return {"wall": wall, "own_mb": peak["own"] / 2**20, "tree_mb": peak["tree"] / 2**20}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=1000, help="scenarios without simulation")
    parser.add_argument(
        "--counts", default=None, help="several scenario counts without simulation, e.g. 1000,10000 (overrides --count)"
    )
    parser.add_argument(
        "--planners",
        default=PLANNERS,
        help=f"planner configs (default {PLANNERS}); the testing-* planners of planner/testing.py are available too",
    )
    parser.add_argument("--sim-count", type=int, default=20, help="scenarios with simulation (0: skip)")
    parser.add_argument("--obstacles", default="5-60", help="obstacles per scenario, N or MIN-MAX")
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=1, help="timed planning calls per run (sweep default: 5)")
    parser.add_argument("--time-limit", type=float, default=60.0, help="per-run limit, seconds")
    parser.add_argument("--executors", default="local,dask-local")
    args = parser.parse_args()

    from archie_sim.scenario import save_scenario
    from archie_sim.scenario.generate import generate_scenarios

    executors = [e for e in args.executors.split(",") if e]
    if "dask-local" in executors:
        try:
            import distributed  # noqa: F401
        except ImportError:
            print('dask-local skipped: pip install -e ".[dask]"')
            executors.remove("dask-local")
    counts = [int(c) for c in args.counts.split(",") if c] if args.counts else [args.count]
    work = Path(tempfile.mkdtemp(prefix="sweep-bench-"))
    try:
        count = max(*counts, args.sim_count)
        scenarios = generate_scenarios(count, args.obstacles, seed=args.seed)
        folders = {}
        for n in set(counts + [args.sim_count]) - {0}:
            folder = work / f"scenarios-{n}"
            for scenario in scenarios[:n]:
                save_scenario(scenario, folder / f"{scenario.name}.yaml")
            folders[n] = folder
        del scenarios
        print(
            f"sweep throughput: {args.planners}, obstacles {args.obstacles}, seed {args.seed}, --jobs {args.jobs}, "
            f"--repeats {args.repeats}, --time-limit {args.time_limit:g} s, --plots none"
        )
        header = (
            f"{'mode':<8} {'executor':<11} {'scenarios':>9} {'runs':>6} {'wall s':>8} {'sweep s':>8} "
            f"{'scen/s':>7} {'runs/s':>7} {'peak MB (sweep)':>16} {'peak MB (tree)':>15} "
            f"{'report s':>9} {'peak MB (report)':>17}"
        )
        print(header)
        print("-" * len(header))
        runs = [(False, n) for n in counts] + [(True, args.sim_count)]
        for simulate, n in runs:
            if n <= 0:
                continue
            for executor in executors:
                out = work / f"out-{executor}-{'sim' if simulate else 'nosim'}-{n}"
                r = run_sweep(
                    folders[n], out, executor, args.jobs, simulate, args.repeats, args.time_limit, args.planners
                )
                rep = run_report(out)
                rate = n / r["sweep_wall"]
                print(
                    f"{'sim' if simulate else 'no-sim':<8} {executor:<11} {n:>9} {r['rows']:>6} {r['wall']:>8.1f} "
                    f"{r['sweep_wall']:>8.1f} {rate:>7.2f} {r['rows'] / r['sweep_wall']:>7.2f} "
                    f"{r['own_mb']:>16.0f} {r['tree_mb']:>15.0f} {rep['wall']:>9.1f} {rep['own_mb']:>17.0f}",
                    flush=True,
                )
                if simulate and n < max(counts):
                    print(
                        f"{'':<8} {'':<11} extrapolated, NOT measured: {max(counts)} scenarios with simulation "
                        f"~ {max(counts) / rate / 60:.1f} min at this rate"
                    )
                shutil.rmtree(out, ignore_errors=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
