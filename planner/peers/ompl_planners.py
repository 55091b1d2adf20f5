"""OMPL's asymptotically optimal sampling planners, through the optional `ompl` package (PyPI,
``pip install -e ".[ompl]"``): `ompl-rrtstar`, `ompl-prmstar`, `ompl-bitstar`,
`ompl-informedrrtstar`.

`ompl` is imported only inside `plan`, so `planner` imports without it. Planning runs in the
world's local frame (`planner.problem.in_local_frame`; ``stats["bounds"]`` are in that frame).
The planning space is the plane, OMPL's ``RealVectorStateSpace(2)``, bounded by the bounding box of start, goal and
planning disks plus `padding` metres on every side. A state is valid when it is not inside a
planning disk (``|p - C| >= R - TOL``, the contract's test). The objective is path length.

What the parameters mean:
- `time_limit` (seconds): the planning budget. These planners are anytime: they keep
  improving until the budget is spent, so a call takes the whole `time_limit` (plus the
  simplification) even when the first solution came early.
- `simplify`: run OMPL's path simplifier (``PathSimplifier.simplifyMax``: shortcutting and
  smoothing, each new segment checked by OMPL's own discrete motion check) on the solution.
- `iterations` (optional, a whole number >= 1): stop after this many checks of the planner's
  termination condition (about one per planner iteration), or at `time_limit`, whichever
  comes first. ``stats["stopped_by"]`` says which. Stopped by `iterations`, the plan is
  reproducible: the same on every run and machine. Not for `ompl-prmstar`: PRM* checks the
  condition from a second thread, which a Python condition cannot serve (ValueError).
- `seed` (an integer >= 1; OMPL rejects 0): set with ``ompl.util.RNG.setSeed`` before every
  solve, before the planner is built, so every random generator of the call is seeded from
  it. The sample sequence is then reproducible; with a time budget alone the path still
  depends on how many iterations fit into `time_limit`, which varies with the machine's
  speed and load.
- `resolution` (a fraction): OMPL's state validity checking resolution, the largest step
  between two states that OMPL checks along a motion, as a fraction of the space's maximum
  extent (the diagonal of the bounds). ``stats["motion_check_step_m"]`` gives it in metres:
  e.g. about 0.07 m on the seed maps and about 0.95 m on OMPL's circle field at the default
  0.01 (OMPL's own default). OMPL checks only those points, so a motion can cut through the
  thin edge of a disk between two checks: archie-sim re-checks every path exactly (the runner
  reports ``collides``), and this module never repairs a path.

Statuses: `solved` for an exact solution; `limit` when the budget ran out with no exact
solution (an approximate one is not accepted); `invalid_start` / `invalid_goal` from
`Problem.endpoint_status`; `no_path` only if OMPL itself proves infeasibility; `error` for
OMPL's crash or abort statuses.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from planner.problem import TOL, Plan, PlanStatus, Problem, World, in_local_frame


@dataclass(frozen=True)
class _OmplPlanner:
    """Shared parameters and the planning call; subclasses name the OMPL planner."""

    name = ""
    ompl_class = ""
    counts_iterations = True  # `iterations` is supported

    time_limit: float = 0.25
    simplify: bool = True
    seed: int = 1
    resolution: float = 0.01
    padding: float = 0.5
    iterations: int | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.time_limit) and self.time_limit > 0):
            raise ValueError(f"time_limit must be a positive number of seconds, got {self.time_limit!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 1:
            raise ValueError(f"seed must be a whole number >= 1 (OMPL rejects 0), got {self.seed!r}")
        if not (0 < self.resolution <= 1):
            raise ValueError(f"resolution must be a fraction in (0, 1], got {self.resolution!r}")
        if not (math.isfinite(self.padding) and self.padding >= 0):
            raise ValueError(f"padding must be a non-negative number of metres, got {self.padding!r}")
        if self.iterations is not None and (
            isinstance(self.iterations, bool) or not isinstance(self.iterations, int) or self.iterations < 1
        ):
            raise ValueError(f"iterations must be a whole number >= 1, got {self.iterations!r}")
        if self.iterations is not None and not self.counts_iterations:
            raise ValueError(
                f"{self.name}: iterations is not supported (OMPL's {self.ompl_class} checks its "
                "termination condition from a second thread); use time_limit"
            )

    def plan(self, problem: Problem) -> Plan:
        bad = problem.endpoint_status()
        if bad is not None:
            return Plan.failed(bad, f"{bad.value.replace('_', ' ')}: inside a planning disk or not finite")
        from ompl import util as ou

        previous_level = ou.getLogLevel()
        ou.setLogLevel(ou.LogLevel.LOG_NONE)
        try:
            return in_local_frame(problem, self._plan)
        finally:
            ou.setLogLevel(previous_level)

    def _plan(self, problem: Problem) -> Plan:
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou

        ou.RNG.setSeed(self.seed)
        low, high = _bounds(problem, self.padding)
        space = ob.RealVectorStateSpace(2)
        bounds = ob.RealVectorBounds(2)
        for axis in (0, 1):
            bounds.setLow(axis, float(low[axis]))
            bounds.setHigh(axis, float(high[axis]))
        space.setBounds(bounds)
        si = ob.SpaceInformation(space)
        si.setStateValidityChecker(_validity_checker(problem))
        si.setStateValidityCheckingResolution(self.resolution)
        si.setup()

        start = si.allocState()
        goal = si.allocState()
        for axis in (0, 1):
            start[axis] = float(problem.start[axis])
            goal[axis] = float(problem.goal[axis])
        pdef = ob.ProblemDefinition(si)
        pdef.setStartAndGoalStates(start, goal)
        objective = ob.PathLengthOptimizationObjective(si)
        pdef.setOptimizationObjective(objective)
        planner = getattr(og, self.ompl_class)(si)
        planner.setProblemDefinition(pdef)
        planner.setup()

        stats: dict[str, object] = {
            "ompl_planner": self.ompl_class,
            "seed": self.seed,
            "time_limit_s": self.time_limit,
            "resolution": self.resolution,
            "motion_check_step_m": float(si.getMaximumExtent() * self.resolution),
            "bounds": [[float(low[0]), float(low[1])], [float(high[0]), float(high[1])]],
        }
        began = time.perf_counter()
        if self.iterations is None:
            status = planner.solve(self.time_limit)
        else:
            checks = _Countdown(self.iterations)
            counted = ob.PlannerTerminationCondition(checks)
            either = ob.plannerOrTerminationCondition(ob.timedPlannerTerminationCondition(self.time_limit), counted)
            status = planner.solve(either)
            del either, counted  # before the Python callable: nanobind reports leaks otherwise
            stats["iterations"] = self.iterations
            stats["stopped_by"] = "iterations" if checks.reached else "time_limit"
        stats["solve_ms"] = (time.perf_counter() - began) * 1000.0
        kind = status.getStatus().name
        stats["ompl_status"] = kind
        exact = kind == "EXACT_SOLUTION" and pdef.hasExactSolution()
        if not exact:
            return _failure(kind, self.time_limit, stats, self.iterations)

        path = pdef.getSolutionPath()
        stats["raw_states"] = path.getStateCount()
        stats["raw_length"] = float(path.length())
        if self.simplify:
            began = time.perf_counter()
            og.PathSimplifier(si, pdef.getGoal(), objective).simplifyMax(path)
            stats["simplify_ms"] = (time.perf_counter() - began) * 1000.0
        waypoints = np.array([[state[0], state[1]] for state in path.getStates()], dtype=float)
        stats["states"] = len(waypoints)
        return Plan(PlanStatus.SOLVED, waypoints, stats=stats)


def _bounds(problem: Problem, padding: float) -> tuple[np.ndarray, np.ndarray]:
    """Bounding box of start, goal and disks, grown by `padding` metres (at least 1e-3 m so
    the box is never flat)."""
    points = np.vstack([problem.start, problem.goal])
    low = points.min(axis=0)
    high = points.max(axis=0)
    if problem.n_disks:
        low = np.minimum(low, (problem.centres - problem.radii[:, None]).min(axis=0))
        high = np.maximum(high, (problem.centres + problem.radii[:, None]).max(axis=0))
    pad = max(padding, 1e-3)
    return low - pad, high + pad


def _validity_checker(problem: Problem):
    """A state is valid when no centre is closer than ``R - TOL`` (the contract's "inside");
    the arrays are derived once per world."""
    if problem.n_disks == 0:
        return lambda state: True
    cx, cy, limit_sq = problem.world.derived("ompl.validity", _validity_arrays)

    def valid(state) -> bool:
        dx = cx - state[0]
        dy = cy - state[1]
        return bool(np.all(dx * dx + dy * dy >= limit_sq))

    return valid


def _validity_arrays(world: World) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    limit = world.radii - TOL
    return world.centres[:, 0].copy(), world.centres[:, 1].copy(), np.where(limit > 0, limit * limit, -1.0)


class _Countdown:
    """A termination condition's callable: true from the (`limit` + 1)-th call on."""

    def __init__(self, limit: int):
        self.limit = limit
        self.calls = 0

    @property
    def reached(self) -> bool:
        return self.calls > self.limit

    def __call__(self) -> bool:
        self.calls += 1
        return self.calls > self.limit


def _failure(kind: str, time_limit: float, stats: dict, iterations: int | None = None) -> Plan:
    if kind in ("TIMEOUT", "APPROXIMATE_SOLUTION"):
        budget = f"time_limit={time_limit} s" + (f" and iterations={iterations}" if iterations else "")
        return Plan.failed(PlanStatus.LIMIT, f"no exact solution within {budget} (OMPL: {kind})", **stats)
    if kind == "INFEASIBLE":
        return Plan.failed(PlanStatus.NO_PATH, "OMPL proved the problem infeasible", **stats)
    if kind == "INVALID_START":
        return Plan.failed(PlanStatus.INVALID_START, "OMPL rejected the start", **stats)
    if kind == "INVALID_GOAL":
        return Plan.failed(PlanStatus.INVALID_GOAL, "OMPL rejected the goal", **stats)
    return Plan.failed(PlanStatus.ERROR, f"OMPL returned {kind}", **stats)


@dataclass(frozen=True)
class OmplRRTstarPlanner(_OmplPlanner):
    """OMPL's RRT* (``ompl.geometric.RRTstar``)."""

    name = "ompl-rrtstar"
    ompl_class = "RRTstar"


@dataclass(frozen=True)
class OmplPRMstarPlanner(_OmplPlanner):
    """OMPL's PRM* (``ompl.geometric.PRMstar``)."""

    name = "ompl-prmstar"
    ompl_class = "PRMstar"
    counts_iterations = False


@dataclass(frozen=True)
class OmplBITstarPlanner(_OmplPlanner):
    """OMPL's BIT* (``ompl.geometric.BITstar``)."""

    name = "ompl-bitstar"
    ompl_class = "BITstar"


@dataclass(frozen=True)
class OmplInformedRRTstarPlanner(_OmplPlanner):
    """OMPL's Informed RRT* (``ompl.geometric.InformedRRTstar``)."""

    name = "ompl-informedrrtstar"
    ompl_class = "InformedRRTstar"
