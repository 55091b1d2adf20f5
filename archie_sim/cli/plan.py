"""`archie-sim plan SCENARIO... [--planner NAME] [--repeats N] [--json]`: plan and score."""

from __future__ import annotations

import json
import sys

from archie_sim.cli._args import positive_int
from archie_sim.results import json_cell
from archie_sim.runner import RunOutcome, run_one
from archie_sim.scenario import load_scenarios
from archie_sim.tables import text_line
from planner.registry import parse_config


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "plan",
        help="plan scenarios and score the paths against the optimum",
        description="Plan each scenario, check the path exactly and compare it with the optimum.",
    )
    parser.add_argument("scenarios", nargs="+", metavar="SCENARIO", help="scenario files or folders")
    parser.add_argument(
        "--planner", default="bintree", help="planner name, optionally name:key=value,... (default: bintree)"
    )
    parser.add_argument(
        "--repeats", type=positive_int, default=1, help="planning calls to time; the median is reported (default: 1)"
    )
    parser.add_argument("--json", action="store_true", help="one JSON object per scenario per line")
    parser.set_defaults(func=run)


def plan_record(outcome: RunOutcome) -> dict:
    """The contract's JSON object for `plan --json`."""
    row = outcome.result
    return {
        "scenario": row.scenario,
        "file": row.file,
        "planner": row.planner,
        "status": row.status,
        "n_obstacles": row.n_obstacles,
        "length": json_cell(row.path_length_m),
        "optimal_length": json_cell(row.optimal_length_m),
        "ratio": json_cell(row.ratio),
        "plan_ms": row.plan_ms_median,
        "waypoints": [[float(x), float(y)] for x, y in outcome.plan.waypoints],
        "min_clearance": json_cell(row.min_clearance_m),
        "collides": row.collides,
        "stats": outcome.plan.stats,
        "message": outcome.plan.message,
        "true_optimal_length": json_cell(row.true_optimal_length_m),
        "true_ratio": json_cell(row.true_ratio),
        "true_min_clearance": json_cell(row.true_min_clearance_m),
    }


def _fmt(value, digits: int = 3) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


COLUMNS = (  # title, width (characters), flush right
    ("scenario", 14, False),
    ("planner", 14, False),
    ("status", 13, False),
    ("obst", 4, True),
    ("length_m", 9, True),
    ("optimal_m", 9, True),
    ("ratio", 7, True),
    ("clear_m", 8, True),
    ("collides", 8, True),
    ("plan_ms", 8, True),
)
"""The columns of the text output: fixed widths, so that each line is printed as it is planned."""
_WIDTHS = [width for _, width, _ in COLUMNS]
_RIGHT = {k for k, (_, _, right) in enumerate(COLUMNS) if right}


def _line(cells) -> str:
    return text_line(cells, _WIDTHS, _RIGHT, sep=" ")


def run(args) -> int:
    config = parse_config(args.planner)
    scenarios = load_scenarios(args.scenarios)
    out = sys.stdout
    if not args.json:
        print(_line([title for title, _, _ in COLUMNS]), file=out)
    for scenario in scenarios:
        outcome = run_one(scenario, config, repeats=args.repeats)
        if args.json:
            print(json.dumps(plan_record(outcome), default=str), file=out, flush=True)
            continue
        row = outcome.result
        cells = [
            row.scenario,
            row.planner,
            str(row.status),
            str(row.n_obstacles),
            _fmt(row.path_length_m),
            _fmt(row.optimal_length_m),
            _fmt(row.ratio, 4),
            _fmt(row.min_clearance_m),
            "yes" if row.collides else "no",
            f"{row.plan_ms_median:.3f}",
        ]
        print(_line(cells), file=out, flush=True)
    return 0
