"""Pure geometry and planners for archie-sim (numpy and the standard library only).

Start here: `planner.problem` (Problem, Plan, PlanStatus), `planner.registry` (make a planner
by name), `planner.check` (exact clearance of a path).
"""

from planner.errors import ArchieError, PlannerError, ProblemError
from planner.problem import TOL, Arc, Plan, PlanStatus, Problem, Query, Segment, World

__all__ = [
    "ArchieError",
    "PlannerError",
    "ProblemError",
    "TOL",
    "Arc",
    "Plan",
    "PlanStatus",
    "Problem",
    "Query",
    "Segment",
    "World",
]
