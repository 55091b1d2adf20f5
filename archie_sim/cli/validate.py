"""`archie-sim validate FILES...`: check scenario files without planning."""

from __future__ import annotations

import sys

from archie_sim.errors import ArchieError, ScenarioError
from archie_sim.scenario import load_scenario, scenario_paths
from archie_sim.scenario.schema import ScenarioNames


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "validate",
        help="check scenario files without planning",
        description="Validate scenario files; every problem of every file is one line naming the file and the field.",
    )
    parser.add_argument("files", nargs="+", metavar="FILE", help="scenario files or folders")
    parser.set_defaults(func=run)


def run(args) -> int:
    """Every problem of every file, one line each on stderr; exit 2 if there was any."""
    bad = 0
    names = ScenarioNames()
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
            names.add(scenario.name, str(path))
            status = scenario.problem().endpoint_status()
        except ScenarioError as exc:
            print("\n".join(exc.problems), file=sys.stderr)
            bad += 1
            continue
        except ArchieError as exc:  # the planning problem refused what the schema let through
            print(f"{path}: (problem): {exc}", file=sys.stderr)
            bad += 1
            continue
        note = f" (will plan as {status.value})" if status is not None else ""
        print(f"{path}: ok: {scenario.name}, {scenario.n_obstacles} obstacles{note}")
    return 2 if bad else 0
