"""A plug-in planner: the straight segment when it is clear of every disk, else the optimum.

Declared to archie-sim through the entry-point group ``archie_sim.planners`` (see
``pyproject.toml`` beside this file): ``tiny`` loads to the `PlannerSpec` `SPEC`,
``tiny-made`` to the callable `make_spec` returning one.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import ClassVar

from planner.check import polyline_clearance
from planner.optimal import OptimalPlanner
from planner.problem import Plan, PlanStatus, Problem
from planner.registry import PlannerSpec


@dataclass(frozen=True)
class TinyPlanner:
    """`min_clearance` (metres): the straight segment is taken when its exact clearance to
    every planning disk is at least this."""

    name: ClassVar[str] = "tiny"
    min_clearance: float = 0.0

    def plan(self, problem: Problem) -> Plan:
        status = problem.endpoint_status()
        if status is not None:
            return Plan.failed(status)
        straight = [problem.start, problem.goal]
        clearance = polyline_clearance(straight, problem.centres, problem.radii)
        if problem.n_disks == 0 or clearance.value >= self.min_clearance:
            return Plan(PlanStatus.SOLVED, straight, stats={"straight": 1})
        plan = OptimalPlanner().plan(problem)
        return dataclasses.replace(plan, stats={**plan.stats, "straight": 0})


SPEC = PlannerSpec("tiny", "archie_tiny_planner:TinyPlanner", "plug-in test: straight if clear, else optimal")


def make_spec() -> PlannerSpec:
    return PlannerSpec("tiny-made", "archie_tiny_planner:TinyPlanner", "plug-in test: the same, from a callable")
