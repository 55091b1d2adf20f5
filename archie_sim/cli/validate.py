"""`archie-sim validate FILES...`: check scenario files without planning."""

from __future__ import annotations

import sys

from archie_sim.errors import ScenarioError
from archie_sim.scenario import load_scenario, scenario_paths


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "validate",
        help="check scenario files without planning",
        description="Validate scenario files; every problem is one line naming the file and the field.",
    )
    parser.add_argument("files", nargs="+", metavar="FILE", help="scenario files or folders")
    parser.set_defaults(func=run)


def run(args) -> int:
    bad = 0
    names: dict[str, str] = {}
    paths = []
    for raw in args.files:
        try:
            paths.extend(scenario_paths([raw]))
        except ScenarioError as exc:
            print(exc, file=sys.stderr)
            bad += 1
    for path in paths:
        try:
            scenario = load_scenario(path)
        except ScenarioError as exc:
            print(exc, file=sys.stderr)
            bad += 1
            continue
        if scenario.name in names:
            print(f"{path}: name: '{scenario.name}' is also the name of {names[scenario.name]}", file=sys.stderr)
            bad += 1
            continue
        names[scenario.name] = str(path)
        problem = scenario.problem()
        note = ""
        status = problem.endpoint_status()
        if status is not None:
            note = f" (will plan as {status.value})"
        print(f"{path}: ok: {scenario.name}, {scenario.n_obstacles} obstacles{note}")
    return 2 if bad else 0
