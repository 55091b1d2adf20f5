"""Real-time factor of the simulation (simulated seconds per wall second), headless.

For every seed map: plan with `optimal` (or, if that planner is not available, a straight
start-goal line), simulate with the default follower, the physical checker running every
control tick, and print simulated s, wall s and their ratio; then the overall figure. Run:

    python bench/sim_speed.py [--maps scenarios/seed] [--follower turn-walk] [--exact] [--repeats 3]
                              [--ros-map tests/data/ros_maps/depot.yaml] [--ros-queries 3]

Then the map case: `--ros-queries` queries (seed 1) imported from the ROS map `--ros-map`
(default `depot`) into a temporary folder and walked against the map's walls (its blocked
cells as boxes, `archie_sim.sim.walls`), with its own real-time factor (`--ros-queries 0`
skips it).

`--closed-loop` adds the closed-loop case on the seed maps (`archie_sim.sim.closed_loop`: the
default range sensor scanning at 10 Hz, the online mapper, replanning with `--planner`,
default bintree-plus, starting with no obstacle known), with its own table and overall
factor, and the ratio of the closed-loop and open-loop factors (both measured in this run).

`--exact` queries the clearance on every tick instead of only where it can lower the run's
minimum (same result, slower). The machine is shared: compare figures within one run. Beside
the wall-clock factor it prints the CPU-time factor (simulated s per CPU s of this process,
PyBullet DIRECT runs in it), which other processes competing for the cores disturb less.
"""

from __future__ import annotations

import argparse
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
    args = parser.parse_args(argv)
    open_rtf = table(load_scenarios([args.maps]), args, "seed maps")
    if args.closed_loop and open_rtf:
        loop_rtf = closed_loop_case(args)
        print(f"closed loop / open loop real-time factor: {loop_rtf / open_rtf:.2f}")
    if args.ros_queries > 0:
        from archie_sim.scenario.import_ros_map import import_ros_map
        from archie_sim.sim.walls import map_walls

        with tempfile.TemporaryDirectory() as folder:
            import_ros_map(args.ros_map, folder, n_queries=args.ros_queries, seed=1)
            scenarios = load_scenarios([folder])
            print(f"\nROS map {args.ros_map}: {len(map_walls(scenarios[0]))} wall boxes")
            table(scenarios, args, "the ROS map's queries, against its walls")
    return 0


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


def closed_loop_case(args) -> float:
    """The closed-loop table on the seed maps; returns the overall wall-clock real-time factor."""
    from archie_sim.runner import reference_plan
    from archie_sim.sim.closed_loop import simulate_closed_loop
    from archie_sim.sim.sensor import Sensing
    from planner.registry import parse_config

    sensing = Sensing()
    planner = parse_config(args.planner).make()
    print(f"\nclosed loop: {args.planner}, sensor {sensing.to_dict()}")
    print(
        f"{'map':<8} {'status':<8} {'sim_s':>7} {'wall_s':>7} {'rtf':>6} {'cpu_rtf':>7} {'scans':>5} {'replans':>7}"
        f" {'replan_max_ms':>13} {'ratio':>6}"
    )
    total_sim = total_wall = total_cpu = 0.0
    for scenario in load_scenarios([args.maps]):
        reference = reference_plan(scenario.problem())
        runs, cpus = [], []
        for _ in range(args.repeats):
            cpu0 = time.process_time()
            runs.append(simulate_closed_loop(scenario, planner, sensing, reference=reference, follower=args.follower))
            cpus.append(time.process_time() - cpu0)
        best = min(runs, key=lambda r: r.sim.wall_s)
        cpu = min(cpus)
        sim = best.sim
        total_sim += sim.duration_s
        total_wall += sim.wall_s
        total_cpu += cpu
        ratio = sim.path_length_m / reference.length if reference.solved and reference.length else float("nan")
        print(
            f"{scenario.name:<8} {sim.status:<8} {sim.duration_s:7.2f} {sim.wall_s:7.3f} "
            f"{sim.duration_s / sim.wall_s:5.0f}x"
            f" {sim.duration_s / cpu:6.0f}x {len(best.scans):5d} {len(best.replans):7d} {max(best.replan_ms):13.2f}"
            f" {ratio:6.3f}",
            flush=True,
        )
    rtf = total_sim / total_wall
    print(
        f"closed-loop real-time factor: {rtf:.0f}x wall ({total_sim:.1f} simulated s in {total_wall:.2f} wall s),"
        f" {total_sim / total_cpu:.0f}x CPU ({total_cpu:.2f} CPU s)"
    )
    return rtf


if __name__ == "__main__":
    sys.exit(main())
