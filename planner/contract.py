"""The planner contract, written down once and checked over every registered planner.

`check_plan` asserts what every planner promises for one problem; `check_planner` runs a
planner over a problem and its mirror cases (inside start, inside goal). Used by
`tests/test_planner_contract.py` for every name in `planner.registry.available()`.
"""

from __future__ import annotations

import numpy as np

from planner.check import polyline_clearance
from planner.problem import TOL, Plan, PlanStatus, Problem, Query, polyline_length
from planner.registry import PlannerSpec


class ContractViolation(AssertionError):
    """A planner broke its contract; the message says which promise."""


def _require(condition: bool, message: str) -> None:
    if not condition:
        raise ContractViolation(message)


def check_plan(spec: PlannerSpec, problem: Problem, plan: Plan, optimum: Plan | None = None) -> None:
    """Assert the promises of one plan. `optimum` is the `optimal` plan of the same problem."""
    _require(isinstance(plan, Plan), f"{spec.name}: plan() returned {type(plan).__name__}, not a Plan")
    _require(isinstance(plan.status, PlanStatus), f"{spec.name}: status {plan.status!r} is not a PlanStatus")
    _require(plan.status is not PlanStatus.ERROR, f"{spec.name}: status error: {plan.message}")
    expected = problem.endpoint_status()
    if expected is not None:
        _require(plan.status is expected, f"{spec.name}: expected {expected.value}, got {plan.status.value}")
        return
    if not plan.solved:
        _require(len(plan.waypoints) == 0, f"{spec.name}: unsolved plan with waypoints")
        if spec.complete and optimum is not None and optimum.solved:
            raise ContractViolation(f"{spec.name}: {plan.status.value} where optimal finds a path")
        return
    waypoints = plan.waypoints
    _require(waypoints.ndim == 2 and waypoints.shape[1] == 2, f"{spec.name}: waypoints shape {waypoints.shape}")
    _require(bool(np.all(np.isfinite(waypoints))), f"{spec.name}: non-finite waypoint")
    _require(np.allclose(waypoints[0], problem.start, atol=1e-9), f"{spec.name}: path does not begin at the start")
    _require(np.allclose(waypoints[-1], problem.goal, atol=1e-9), f"{spec.name}: path does not end at the goal")
    _require(plan.length is not None and np.isfinite(plan.length), f"{spec.name}: solved without a finite length")
    assert plan.length is not None  # required just above
    straight = float(np.hypot(*(problem.goal - problem.start)))
    _require(plan.length >= straight - 1e-9, f"{spec.name}: length {plan.length} below the straight line {straight}")
    clearance = polyline_clearance(waypoints, problem.centres, problem.radii)
    if spec.safe:
        _require(not clearance.collides, f"{spec.name}: path enters disk {clearance.disk} by {-clearance.value:.3g} m")
    if optimum is not None and optimum.solved and not clearance.collides:
        assert optimum.length is not None  # a solved plan has a length
        floor = optimum.length * (1 - 1e-9) - TOL
        _require(
            plan.length >= floor, f"{spec.name}: collision-free length {plan.length} below the optimum {optimum.length}"
        )
        _require(polyline_length(waypoints) >= floor, f"{spec.name}: collision-free polyline shorter than the optimum")


def endpoint_variants(problem: Problem) -> list[Problem]:
    """The problem with its start, then its goal, moved to the centre of the first disk (two
    queries on the same world)."""
    if problem.n_disks == 0 or problem.radii[0] <= TOL:
        return []
    centre = problem.centres[0]
    return [
        Problem(world=problem.world, query=Query(centre, problem.goal)),
        Problem(world=problem.world, query=Query(problem.start, centre)),
    ]
