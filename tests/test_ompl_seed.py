"""OMPL's planners are reproducible when stopped by an iteration count: the same seed gives
the same path in one process, after other solves, and in a fresh process (issue 14, item 13).
A time budget alone stays machine-dependent (README), so nothing here depends on timing: the
time limit is far above what the iterations take, and `stopped_by` says which stopped it."""

import json
import subprocess
import sys

import pytest

pytest.importorskip("ompl", reason="the ompl extra is not installed (pip install -e '.[ompl]')")

from planner import registry
from planner.problem import Problem

COUNTED = ["ompl-bitstar", "ompl-rrtstar", "ompl-informedrrtstar"]
ITERATIONS = 300
GENEROUS_S = 120.0  # a cap far above the time ITERATIONS take on any machine
DISKS = [[1.0, 0.2, 0.45], [2.2, -0.3, 0.5], [3.1, 0.4, 0.35], [1.8, 1.2, 0.4]]


def _problem():
    return Problem.from_disks([0.0, 0.0], [4.2, 0.3], DISKS)


def _solve(name, seed=1):
    plan = registry.make(name, time_limit=GENEROUS_S, iterations=ITERATIONS, seed=seed).plan(_problem())
    assert plan.stats["stopped_by"] == "iterations" and plan.solved, (plan.status, plan.message)
    return plan.waypoints.tolist()


SCRIPT = """
import json, sys
from tests.test_ompl_seed import _solve
print(json.dumps({name: _solve(name) for name in sys.argv[1:]}))
"""


def test_counted_iterations_are_reproducible_in_and_across_processes(repo_root):
    first = {name: _solve(name) for name in COUNTED}
    for name in COUNTED:
        _solve(name, seed=7)  # other solves in between: the seed is set again before every solve
    again = {name: _solve(name) for name in COUNTED}
    assert again == first
    fresh = subprocess.run(
        [sys.executable, "-c", SCRIPT, *COUNTED], cwd=repo_root, capture_output=True, text=True, timeout=600, check=True
    )
    assert json.loads(fresh.stdout) == first
    assert any(_solve(name, seed=7) != first[name] for name in COUNTED)  # the seed is used


def test_iterations_are_validated():
    import planner.peers.ompl_planners as module

    for bad in (0, -3, 2.5, True):
        with pytest.raises(ValueError, match="iterations"):
            module.OmplBITstarPlanner(iterations=bad)
    with pytest.raises(ValueError, match="second thread"):
        module.OmplPRMstarPlanner(iterations=100)
