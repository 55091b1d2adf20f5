"""`archie-sim run SCENARIO [--planner NAME] [--follower MODE] [--json] [--out DIR] [--gui]
[--video FILE.gif [--video-size WxH] [--video-fps N]] [--repeats N] [--timeout S]
[--sensing [--sensor K=V,...] [--known K] [--on-failure walk|stop]]`: plan, then execute the plan in PyBullet; with
``--sensing``, a closed-loop run instead (the robot senses, maps and replans as it walks, see
`archie_sim.sim.closed_loop`).

Prints what physically happened (a readable summary, or with ``--json`` one JSON object with
the results table's columns plus ``sim_message``), writes the executed trajectory
(``t,x,y,yaw``) as CSV into ``--out`` and, with ``--video``, an animated GIF of the run.
"""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

from archie_sim.cli._args import positive_float, positive_int


def register(subparsers) -> None:
    from archie_sim.sim.follower import DEFAULT_FOLLOWER, FOLLOWERS

    parser = subparsers.add_parser(
        "run",
        help="plan one scenario and execute the path in the physics simulation",
        description="Plan the scenario, drive the simulated Archie along the path in PyBullet and "
        "report contacts, clearance, duration and tracking error.",
    )
    parser.add_argument("scenario", metavar="SCENARIO", help="scenario file (YAML)")
    parser.add_argument(
        "--planner", default="bintree", help="planner name, optionally name:key=value,... (default: bintree)"
    )
    parser.add_argument(
        "--follower",
        default=DEFAULT_FOLLOWER,
        choices=list(FOLLOWERS),
        help=f"path follower (default: {DEFAULT_FOLLOWER})",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object (the results table's columns)")
    parser.add_argument("--out", metavar="DIR", help="write the trajectory CSV (t,x,y,yaw) into this folder")
    parser.add_argument("--gui", action="store_true", help="show the PyBullet window (needs a display)")
    parser.add_argument("--video", metavar="FILE.gif", help="render the run headless into an animated GIF")
    parser.add_argument(
        "--video-size",
        type=video_size,
        default=None,
        metavar="WxH",
        help="--video's size in pixels (default 640x480)",
    )
    parser.add_argument(
        "--video-fps",
        type=positive_float,
        default=None,
        metavar="N",
        help="--video's frames per simulated second, also its playback rate (default 10)",
    )
    parser.add_argument("--repeats", type=positive_int, default=1, help="planning calls to time (default: 1)")
    parser.add_argument(
        "--timeout",
        type=positive_float,
        default=None,
        metavar="S",
        help="simulated seconds before giving up (default: 3x the nominal time + 10 s)",
    )
    add_sensing_options(parser)
    parser.set_defaults(func=run)


def video_size(text: str) -> tuple[int, int]:
    """``WIDTHxHEIGHT`` in pixels, each 16 to 4096."""
    import argparse

    width, sep, height = text.lower().partition("x")
    if not (sep and width.isdigit() and height.isdigit() and 16 <= int(width) <= 4096 and 16 <= int(height) <= 4096):
        raise argparse.ArgumentTypeError(
            f"expected WIDTHxHEIGHT in pixels (16 to 4096 each), e.g. 640x480, got {text!r}"
        )
    return int(width), int(height)


def add_sensing_options(parser) -> None:
    """``--sensing``, ``--sensor K=V,...``, ``--known`` and ``--on-failure``: shared by ``run``
    and ``sweep``."""
    parser.add_argument(
        "--sensing",
        action="store_true",
        help="closed loop: start knowing only --known of the obstacles, map what the range sensor sees "
        "and replan as the robot walks (a scenario's sensing: block gives its defaults)",
    )
    parser.add_argument(
        "--sensor",
        default=None,
        metavar="K=V,...",
        help="range sensor parameters over the scenario's sensing: block: rays (360), range_m (4.0), "
        "rate_hz (10), noise_m (0.01), height_m (0.5), seed (0), exact_cylinders (false)",
    )
    parser.add_argument(
        "--known",
        default=None,
        metavar="K",
        help="obstacles known at the start of a closed-loop run: all, none (default) or a fraction in [0, 1]",
    )
    parser.add_argument(
        "--on-failure",
        default=None,
        metavar="walk|stop",
        help="after a failed planning call of a closed-loop run: walk on along the free part of the "
        "route and wait at its end (walk, default) or stop where it is (stop); either way the planner "
        "is called again at every scan",
    )


def sensing_overrides_of(args) -> dict | None:
    """The closed-loop overrides the options ask for (None: not a closed-loop run); SimError
    with one line on a bad value, and when --sensor, --known or --on-failure come without
    --sensing."""
    from archie_sim.errors import SimError
    from archie_sim.sim.sensor import sensing_overrides

    if not args.sensing:
        if args.sensor is not None or args.known is not None:
            raise SimError("--sensor and --known need --sensing")
        if args.on_failure is not None:
            raise SimError("--on-failure needs --sensing")
        return None
    return sensing_overrides(args.sensor, args.known, args.on_failure)


def result_record(outcome) -> dict:
    """The results table's columns of `outcome` as a JSON object (``stats`` as an object),
    plus ``sim_message``."""
    from archie_sim.results import json_cell

    record = {key: json_cell(value) for key, value in dataclasses.asdict(outcome.result).items()}
    try:
        record["stats"] = json.loads(record.get("stats") or "{}")
    except ValueError:
        pass
    record["sim_message"] = outcome.sim.message if outcome.sim is not None else ""
    loop = getattr(outcome, "closed_loop", None)
    if loop is not None:
        record["sensing"] = loop.sensing.to_dict()
        record["replan_calls"] = [
            {"t_s": r.t_s, "wall_ms": r.wall_ms, "status": r.status.value, "length_m": r.length_m, "reason": r.reason}
            for r in loop.replans
        ]
    return record


def trajectory_file(out: Path, scenario: str, planner: str) -> Path:
    """``OUT/<scenario>.<planner>.trajectory.csv``, the planner label made file-name-safe."""
    from archie_sim.sweep.folder import safe_name

    return out / f"{scenario}.{safe_name(planner)}.trajectory.csv"


def _fmt(value, unit: str = "", digits: int = 3) -> str:
    if value is None:
        return "-"
    return f"{value:.{digits}f}{unit}"


def summary(outcome) -> str:
    row = outcome.result
    lines = [
        f"scenario      {row.scenario} ({row.file})",
        f"planner       {row.planner}: {row.status}, {row.n_waypoints} waypoints, "
        f"length {_fmt(row.path_length_m, ' m')} (optimal {_fmt(row.optimal_length_m, ' m')}, "
        f"ratio {_fmt(row.ratio, '', 4)}), planned in {_fmt(row.plan_ms_median, ' ms')}",
        f"plan check    min clearance {_fmt(row.min_clearance_m, ' m', 4)} to the planning disks;"
        f" {'COLLIDES' if row.collides else 'no collision'}",
    ]
    if outcome.sim is None:
        lines.append(f"simulation    {row.sim_status} (nothing to follow: the plan is {row.status})")
    else:
        sim = outcome.sim
        real_time = row.sim_duration_s / row.sim_wall_s if row.sim_wall_s else None
        lines += [
            f"simulation    {row.sim_status}: {sim.message}",
            f"contacts      {row.sim_contacts} ticks, first at {_fmt(row.sim_first_contact_s, ' s', 2)}",
            f"clearance     {_fmt(row.sim_min_clearance_m, ' m', 4)} (robot body to obstacle, physical)",
            f"executed      {_fmt(row.sim_path_length_m, ' m')} in {_fmt(row.sim_duration_s, ' s', 2)} simulated,"
            f" {_fmt(row.sim_wall_s, ' s', 2)} wall ({_fmt(real_time, 'x', 0)} real time)",
            f"tracking      max {_fmt(row.tracking_error_max_m, ' m', 4)} from the planned polyline",
        ]
    loop = getattr(outcome, "closed_loop", None)
    if loop is not None:
        known = loop.sensing.known
        missed, point = (
            ("wall pieces", "seen wall point") if loop.against_walls else ("true obstacles", "obstacle point")
        )
        lines += [
            f"closed loop   {row.replans} planning calls, median {_fmt(row.replan_ms_median, ' ms', 2)},"
            f" max {_fmt(row.replan_ms_max, ' ms', 2)} ({_fmt(row.replan_cpu_ms_max, ' ms', 2)} CPU);"
            f" known at the start: {known}; on failure: {loop.sensing.on_failure}",
            f"exec ratio    {_fmt(row.executed_ratio, '', 4)} (executed length over the full-knowledge optimum)",
            f"map           {row.map_circles} circles, {row.map_missed} {missed} missed,"
            f" farthest uncovered {point} {_fmt(row.map_uncovered_m, ' m', 3)}",
        ]
    return "\n".join(lines)


def run(args) -> int:
    from archie_sim.runner import run_one
    from archie_sim.scenario import load_scenario
    from archie_sim.sweep.folder import write_trajectory
    from planner.registry import parse_config

    scenario = load_scenario(args.scenario)
    config = parse_config(args.planner)
    overrides = sensing_overrides_of(args)
    sensing = None
    if overrides is not None:
        from archie_sim.errors import SimError
        from archie_sim.sim.sensor import sensing_from_dict

        if args.gui:
            raise SimError("--gui is not available with --sensing (--video draws the closed loop from above)")
        sensing = sensing_from_dict(overrides, scenario.sensing)
    options: dict = {"gui": args.gui}
    if args.timeout is not None:
        options["timeout_s"] = args.timeout
    if args.video and sensing is None:
        options["video"] = Path(args.video)
        video_options: dict = {}
        if args.video_size:
            video_options["width"], video_options["height"] = args.video_size
        if args.video_fps:
            if args.video_fps > 100:
                print(f"archie-sim run: --video-fps: expected at most 100, got {args.video_fps:g}", file=sys.stderr)
                return 2
            video_options["fps"] = args.video_fps
        options["video_options"] = video_options
    outcome = run_one(
        scenario,
        config,
        repeats=args.repeats,
        simulate=True,
        follower=args.follower,
        sim_options=options,
        sensing=sensing,
    )
    notes = []
    if outcome.sim is None:
        notes.append(f"nothing simulated: the plan is {outcome.result.status}")
    else:
        if args.out:
            path = trajectory_file(Path(args.out), scenario.name, config.label)
            write_trajectory(path, outcome.sim.trajectory, min_dt=0.0)  # every simulated tick
            notes.append(f"trajectory written to {path}")
        if outcome.closed_loop is not None:
            from archie_sim.report.closed_loop_plot import animate_closed_loop, draw_closed_loop

            if args.out:
                picture = Path(args.out) / f"{path.name.removesuffix('.trajectory.csv')}.closed-loop.png"
                draw_closed_loop(picture, scenario, outcome.closed_loop, config.label)
                notes.append(f"closed-loop picture written to {picture}")
            if args.video:
                animate_closed_loop(Path(args.video), scenario, outcome.closed_loop, config.label)
        if args.video:
            notes.append(f"video written to {args.video}")
    if args.json:
        print(json.dumps(result_record(outcome), default=str))
        for note in notes:
            print(f"archie-sim run: {note}", file=sys.stderr)
    else:
        print(summary(outcome))
        for note in notes:
            print(note)
    return 0
