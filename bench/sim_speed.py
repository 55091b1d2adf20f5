"""Real-time factor of the simulation (simulated seconds per wall second), headless.

For every seed map: plan with `optimal` (or, if that planner is not available, a straight
start-goal line), simulate with the default follower, the physical checker running every
control tick, and print simulated s, wall s and their ratio; then the overall figure. Run:

    python bench/sim_speed.py [--maps scenarios/seed] [--follower turn-walk] [--exact] [--repeats 3]
                              [--ros-map tests/data/ros_maps/depot.yaml] [--ros-queries 3]

Then the map case: `--ros-queries` queries (seed 1) imported from the ROS map `--ros-map`
(default `depot`) into a temporary folder and walked against the map's walls (its blocked
cells as boxes, `archie_sim.sim.walls`), with its own real-time factor (`--ros-queries 0`
skips it), and with `--closed-loop` its closed-loop case too (the sensor ray-casts the walls).

`--closed-loop` adds the closed-loop case on the seed maps (`archie_sim.sim.closed_loop`: the
default range sensor scanning at 10 Hz, the online mapper, replanning with `--planner`,
default bintree-plus, starting with no obstacle known), with its own table and overall
factor, and the ratio of the closed-loop and open-loop factors (both measured in this run).
`--sensor KEY=VALUE,...` (repeatable; the `--sensor` syntax of `archie-sim run`) replaces the
default sensor by one or more sensors: each gets its own table, their runs interleaved map by
map (so that the machine's load falls on all of them alike), and with two or more the ratio
of each one's factor to the first's. The load average is printed before and after.

`--exact` queries the clearance on every tick instead of only where it can lower the run's
minimum (same result, slower). The machine is shared: compare figures within one run. Beside
the wall-clock factor it prints the CPU-time factor (simulated s per CPU s of this process,
PyBullet DIRECT runs in it), which other processes competing for the cores disturb less.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

from archie_sim.scenario import load_scenarios
from archie_sim.sim.simulate import simulate_plan


def reference_waypoints(scenario):
    try:
        from planner.registry import parse_config

        plan = parse_config("optimal").make().plan(scenario.problem())
        if plan.solved:
            return plan.waypoints, "optimal"
        return None, f"optimal: {plan.status.value}"
    except Exception as exc:  # noqa: BLE001 - fall back when the planner is missing
        return [scenario.start, scenario.goal], f"straight line ({type(exc).__name__})"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--maps", default="scenarios/seed")
    parser.add_argument("--follower", default="turn-walk")
    parser.add_argument("--exact", action="store_true", help="clearance query on every tick")
    parser.add_argument("--repeats", type=int, default=3, help="runs per map; the fastest wall time counts")
    parser.add_argument(
        "--ros-map", default=str(Path(__file__).resolve().parents[1] / "tests/data/ros_maps/depot.yaml")
    )
    parser.add_argument("--ros-queries", type=int, default=3, help="queries of the ROS map case (0: none)")
    parser.add_argument(
        "--closed-loop", action="store_true", help="also the closed-loop case (sensor, mapper, replans)"
    )
    parser.add_argument("--planner", default="bintree-plus", help="the closed-loop case's planner")
    parser.add_argument(
        "--sensor",
        action="append",
        default=[],
        help="a closed-loop sensor, KEY=VALUE,... (repeatable: one table each; default: the default sensor)",
    )
    args = parser.parse_args(argv)
    print(f"load average {load_average()}")
    open_rtf = table(load_scenarios([args.maps]), args, "seed maps")
    if args.closed_loop and open_rtf:
        factors = closed_loop_case(args, load_scenarios([args.maps]), "seed maps")
        for text, loop_rtf in factors.items():
            print(f"closed loop ({text}) / open loop real-time factor: {loop_rtf / open_rtf:.2f}")
        first = next(iter(factors.values()))
        for text, loop_rtf in list(factors.items())[1:]:
            print(f"closed loop ({text}) / closed loop ({next(iter(factors))}): {loop_rtf / first:.2f}")
    if args.ros_queries > 0:
        from archie_sim.scenario.import_ros_map import import_ros_map
        from archie_sim.sim.walls import map_walls

        with tempfile.TemporaryDirectory() as folder:
            import_ros_map(args.ros_map, folder, n_queries=args.ros_queries, seed=1)
            scenarios = load_scenarios([folder])
            print(f"\nROS map {args.ros_map}: {len(map_walls(scenarios[0]))} wall boxes")
            table(scenarios, args, "the ROS map's queries, against its walls")
            if args.closed_loop:
                closed_loop_case(args, scenarios, "the ROS map's queries, against its walls")
    print(f"load average {load_average()}")
    return 0


def load_average() -> str:
    """The 1, 5 and 15 minute load averages (``uptime``'s), as text."""
    try:
        return " ".join(f"{v:.2f}" for v in os.getloadavg())
    except OSError:
        return "unavailable"


def table(scenarios, args, what: str) -> float | None:
    """Print the open-loop table of `scenarios`; return the overall wall-clock factor."""
    total_sim = total_wall = total_cpu = 0.0
    width = max(8, *(len(s.name) for s in scenarios))
    print(
        f"{'map':<{width}} {'path':<9} {'status':<8} {'sim_s':>7} {'wall_s':>7} {'ticks/s':>8} {'rtf':>6} "
        f"{'cpu_s':>6} {'cpu_rtf':>7}"
    )
    for scenario in scenarios:
        waypoints, source = reference_waypoints(scenario)
        if waypoints is None:
            print(f"{scenario.name:<{width}} skipped ({source})")
            continue
        runs, cpus = [], []
        for _ in range(args.repeats):
            cpu0 = time.process_time()
            runs.append(simulate_plan(scenario, waypoints, follower=args.follower, exact_every_tick=args.exact))
            cpus.append(time.process_time() - cpu0)
        best = min(runs, key=lambda r: r.wall_s)
        cpu = min(cpus)
        ticks = len(best.trajectory) - 1
        total_sim += best.duration_s
        total_wall += best.wall_s
        total_cpu += cpu
        print(
            f"{scenario.name:<{width}} {source:<9} {best.status:<8} {best.duration_s:7.2f} {best.wall_s:7.3f} "
            f"{ticks / best.wall_s:8.0f} {best.duration_s / best.wall_s:5.0f}x "
            f"{cpu:6.3f} {best.duration_s / cpu:6.0f}x",
            flush=True,
        )
    if total_wall:
        mode = "clearance every tick" if args.exact else "clearance where it can lower the minimum"
        print(
            f"{what}: real-time factor {total_sim / total_wall:.0f}x wall "
            f"({total_sim:.1f} simulated s in {total_wall:.2f} wall s),"
            f" {total_sim / total_cpu:.0f}x CPU ({total_cpu:.2f} CPU s); contacts every tick, {mode}"
        )
        return total_sim / total_wall
    return None


def closed_loop_case(args, scenarios, what: str) -> dict[str, float]:
    """The closed-loop tables of `scenarios`, one per sensor of `args.sensor` (the runs
    interleaved map by map); returns each sensor's overall wall-clock real-time factor, keyed
    by its ``--sensor`` text (``default`` for the default sensor)."""
    from archie_sim.runner import reference_plan
    from archie_sim.sim.closed_loop import simulate_closed_loop
    from archie_sim.sim.sensor import Sensing, parse_sensor_text
    from planner.registry import parse_config

    texts = args.sensor or ["default"]
    sensings = {t: Sensing(parse_sensor_text("" if t == "default" else t)) for t in texts}
    planner = parse_config(args.planner).make()
    rows: dict[str, list[str]] = {t: [] for t in texts}
    totals = {t: [0.0, 0.0, 0.0] for t in texts}  # simulated s, wall s, CPU s
    width = max(8, *(len(s.name) for s in scenarios))
    for scenario in scenarios:
        reference = reference_plan(scenario.problem())
        runs: dict[str, list] = {t: [] for t in texts}
        cpus: dict[str, list[float]] = {t: [] for t in texts}
        for _ in range(args.repeats):
            for text, sensing in sensings.items():
                cpu0 = time.process_time()
                runs[text].append(
                    simulate_closed_loop(scenario, planner, sensing, reference=reference, follower=args.follower)
                )
                cpus[text].append(time.process_time() - cpu0)
        for text in texts:
            best = min(runs[text], key=lambda r: r.sim.wall_s)
            cpu = min(cpus[text])
            sim = best.sim
            total = totals[text]
            total[0] += sim.duration_s
            total[1] += sim.wall_s
            total[2] += cpu
            ratio = sim.path_length_m / reference.length if reference.solved and reference.length else float("nan")
            rows[text].append(
                f"{scenario.name:<{width}} {sim.status:<8} {sim.duration_s:7.2f} {sim.wall_s:7.3f} "
                f"{sim.duration_s / sim.wall_s:5.0f}x"
                f" {sim.duration_s / cpu:6.0f}x {len(best.scans):5d} {len(best.replans):7d}"
                f" {max(best.replan_ms):13.2f} {ratio:6.3f}"
            )
    factors = {}
    for text, sensing in sensings.items():
        print(f"\nclosed loop, {what}: {args.planner}, sensor {text}: {sensing.to_dict()}")
        print(
            f"{'map':<{width}} {'status':<8} {'sim_s':>7} {'wall_s':>7} {'rtf':>6} {'cpu_rtf':>7} {'scans':>5}"
            f" {'replans':>7} {'replan_max_ms':>13} {'ratio':>6}"
        )
        print("\n".join(rows[text]))
        sim_s, wall_s, cpu_s = totals[text]
        factors[text] = sim_s / wall_s
        print(
            f"{what}: closed-loop real-time factor ({text}): {sim_s / wall_s:.0f}x wall ({sim_s:.1f} simulated s in"
            f" {wall_s:.2f} wall s), {sim_s / cpu_s:.0f}x CPU ({cpu_s:.2f} CPU s)"
        )
    return factors


if __name__ == "__main__":
    sys.exit(main())
