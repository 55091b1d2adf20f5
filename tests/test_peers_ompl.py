"""OMPL's planners through the `ompl` package (skipped when it is not installed; CI installs
the `ompl` extra), and the install hint when it is missing."""

import importlib.util

import numpy as np
import pytest

from planner import registry
from planner.check import polyline_clearance
from planner.errors import PlannerError
from planner.problem import PlanStatus, Problem

OMPL_PLANNERS = ["ompl-rrtstar", "ompl-prmstar", "ompl-bitstar", "ompl-informedrrtstar"]


def test_missing_ompl_says_how_to_install(monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "ompl" else real(name, *a))
    for name in OMPL_PLANNERS:
        assert name in registry.names() and name not in registry.available()
        with pytest.raises(PlannerError, match=r"needs ompl, which is not installed: pip install -e \"\.\[ompl\]\""):
            registry.make(name)


def test_planner_package_imports_without_ompl():
    import planner.peers.ompl_planners as module  # imports ompl only inside plan()

    assert module.OmplBITstarPlanner.name == "ompl-bitstar"
    with pytest.raises(ValueError, match="seed"):
        module.OmplRRTstarPlanner(seed=0)
    with pytest.raises(ValueError, match="time_limit"):
        module.OmplRRTstarPlanner(time_limit=0)


# Budgets (seconds) wide enough that a loaded machine still finds an exact solution: the
# anytime planners spend the whole budget, so a test costs what its budget says.
BUDGET = 1.0


@pytest.mark.parametrize("name", OMPL_PLANNERS)
def test_solves_a_small_map(name):
    pytest.importorskip("ompl", reason="the ompl extra is not installed (pip install -e '.[ompl]')")
    problem = Problem.from_disks([0, 0], [4, 0], [[2, 0, 1], [2, 2.2, 0.5]])
    plan = registry.make(name, time_limit=BUDGET, seed=3).plan(problem)
    assert plan.status is PlanStatus.SOLVED, plan.message
    np.testing.assert_allclose(plan.waypoints[0], [0, 0], atol=1e-9)
    np.testing.assert_allclose(plan.waypoints[-1], [4, 0], atol=1e-9)
    optimum = 2 * np.sqrt(3) + np.pi / 3
    clearance = polyline_clearance(plan.waypoints, problem.centres, problem.radii)
    # a path that enters a disk a little can be shorter than the optimum, never by much
    assert plan.length > optimum * 0.99
    assert clearance.value > -0.1
    stats = plan.stats
    assert stats["seed"] == 3 and stats["time_limit_s"] == BUDGET and stats["ompl_status"] == "EXACT_SOLUTION"
    # the motion check step is the resolution times the diagonal of the bounds (metres)
    (x0, y0), (x1, y1) = stats["bounds"]
    assert stats["motion_check_step_m"] == pytest.approx(0.01 * np.hypot(x1 - x0, y1 - y0))


@pytest.mark.parametrize("name", ["ompl-rrtstar", "ompl-bitstar"])
def test_statuses(name):
    pytest.importorskip("ompl", reason="the ompl extra is not installed (pip install -e '.[ompl]')")
    planner = registry.make(name, time_limit=0.02)
    disks = [[0, 0, 1], [5, 0, 1]]
    assert planner.plan(Problem.from_disks([0, 0], [3, 0], disks)).status is PlanStatus.INVALID_START
    assert planner.plan(Problem.from_disks([3, 0], [5, 0], disks)).status is PlanStatus.INVALID_GOAL
    ring = [[3 + 1.2 * np.cos(a), 1.2 * np.sin(a), 0.5] for a in np.linspace(0, 2 * np.pi, 12, endpoint=False)]
    walled = planner.plan(Problem.from_disks([0, 0], [3, 0], ring))
    assert walled.status is PlanStatus.LIMIT and "time_limit" in walled.message
    assert len(walled.waypoints) == 0


def test_simplify_shortens_the_path():
    """The plan is the simplified path, shorter than the raw one it was made from and close to
    the optimum; with `simplify` off the plan is the raw path itself. (OMPL only promises that
    simplifying never lengthens a path.)"""
    pytest.importorskip("ompl", reason="the ompl extra is not installed (pip install -e '.[ompl]')")
    problem = Problem.from_disks([0, 0], [4, 0], [[2, 0, 1]])
    optimum = 2 * np.sqrt(3) + np.pi / 3  # two tangents of sqrt(3) m and a sixth of the circle
    raw = registry.make("ompl-rrtstar", time_limit=BUDGET / 2, simplify=False).plan(problem)
    simple = registry.make("ompl-rrtstar", time_limit=BUDGET / 2).plan(problem)
    assert raw.solved and simple.solved
    assert "simplify_ms" in simple.stats and "simplify_ms" not in raw.stats
    assert raw.length == pytest.approx(raw.stats["raw_length"], rel=1e-12)
    assert raw.stats["states"] == raw.stats["raw_states"]
    # a sampled path is never exactly taut: shortcutting and smoothing always shorten it
    assert simple.length < simple.stats["raw_length"] * (1 - 1e-6)
    assert optimum * 0.99 < simple.length < optimum * 1.02  # may cut a disk's edge between motion checks
