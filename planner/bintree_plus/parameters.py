"""`BintreePlusPlanner`: the parameters of `bintree-plus` and its entry point.

See the package docstring (`planner.bintree_plus`) for the fixes the switches control.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from planner.bintree_plus import call, disks
from planner.bintree_plus.call import PlanningCall
from planner.problem import Plan, PlanStatus, Problem, World, in_local_frame


@dataclass(frozen=True)
class BintreePlusPlanner:
    """The seed's binary-tree planner with flaws 1-6 fixed (see `planner.bintree_plus`).

    - `polygon_sides`: vertices of the circumscribed polygon of every disk (search
      waypoints); 24 keeps a wrapped arc within 0.6 % of its length before tightening.
    - `tight_step`: largest angle (radians) of one circumscribed piece after tightening.
    - `max_nodes`: node expansions before the search gives up (then `fallback`).
    - `max_leg_depth`: nested blockers a leg may avoid on the way to its waypoint.
    - `grid_from`: from this many disks on, blocking tests walk a uniform grid
      (`planner.spatial.DiskGrid`) instead of testing every disk with numpy.
    - `hull_steps`: legs along a cluster's hull made in one tree step.
    - `skip_corners`: a child whose first leg turns back sharply is tried straight from
      the waypoint before its parent's (an any-angle repair, as in Theta*).
    - `tighten_passes`: rounds of rebuilding the runs around each disk (each round starts
      from the tangent points the previous one found).
    - `heuristic_weight`, `weight_from`: on maps of `weight_from` disks or more, the
      best-first search orders and bounds its nodes by ``g + heuristic_weight * h`` (weighted
      A*: the tree path it returns is at most `heuristic_weight` times the tree's shortest,
      and it expands far fewer nodes in a dense field, where thousands of partial paths lie
      within a metre of the best); below, by ``g + h`` (the tree's shortest path). 1.0
      switches it off everywhere.
    - `check_legs`, `first_entered`, `multi_waypoints`, `tighten`, `clusters`, `bound`,
      `fallback`: the fixes, each on by default; switch one off to measure its gain.
    """

    name: ClassVar[str] = "bintree-plus"
    polygon_sides: int = 24
    tight_step: float = 0.05
    max_nodes: int = 4000
    max_leg_depth: int = 4
    tighten_passes: int = 1
    grid_from: int = 48
    hull_steps: int = 1
    skip_corners: bool = True
    heuristic_weight: float = 1.005
    weight_from: int = 1000
    check_legs: bool = True
    first_entered: bool = True
    multi_waypoints: bool = True
    tighten: bool = True
    clusters: bool = True
    bound: bool = True
    fallback: bool = True

    def __post_init__(self) -> None:
        if not (isinstance(self.polygon_sides, int) and self.polygon_sides >= 6):
            raise ValueError(f"polygon_sides must be an integer >= 6, got {self.polygon_sides!r}")
        if not (0.0 < self.tight_step <= math.pi / 4):
            raise ValueError(f"tight_step must be in (0, pi/4] radians, got {self.tight_step}")
        if not (isinstance(self.max_nodes, int) and self.max_nodes >= 1):
            raise ValueError(f"max_nodes must be a positive integer, got {self.max_nodes!r}")
        if not (isinstance(self.tighten_passes, int) and self.tighten_passes >= 1):
            raise ValueError(f"tighten_passes must be a positive integer, got {self.tighten_passes!r}")
        if not (1.0 <= self.heuristic_weight < math.inf):
            raise ValueError(f"heuristic_weight must be a finite number >= 1, got {self.heuristic_weight!r}")
        if not (isinstance(self.max_leg_depth, int) and self.max_leg_depth >= 0):
            raise ValueError(f"max_leg_depth must be a non-negative integer, got {self.max_leg_depth!r}")

    def prepare(self, world: World) -> None:
        """Build what every query on `world` shares, once (OMPL's space information): the
        disk arrays, the grid and its cells' rows, the clusters and, on maps of
        `disks.GRID_AROUND` disks or more, every disk's polygon, its neighbours and the validity
        of its vertices, and (clusters on) every cluster's `Group` and vertex set (otherwise each
        is made when a query first needs it). Planning works without it; the answers are the
        same. Prepares the world's local frame, where planning happens."""
        world = world.local
        arrays = disks.DiskArrays.of(world)
        if arrays.n >= self.grid_from and self.first_entered:
            world.derived("bintree_plus.grid", disks._grid)
            arrays.cell_rows()
        arrays.by_x()
        clusters = world.derived("bintree_plus.clusters", call._clusters)
        if arrays.n >= disks.GRID_AROUND:
            cache = call.polygon_cache(world, self.polygon_sides, self.clusters)
            if cache.fill(arrays) and self.clusters:
                cache.fill_groups(arrays, clusters)

    def plan(self, problem: Problem) -> Plan:
        """Plan in the world's local frame, report in the user's (`planner.problem.in_local_frame`)."""
        return in_local_frame(problem, self._plan)

    def _plan(self, problem: Problem) -> Plan:
        status = problem.endpoint_status()
        if status is not None:
            return Plan.failed(status, "start or goal inside a planning disk or not finite")
        try:
            return PlanningCall(self, problem).run()
        except Exception as exc:  # noqa: BLE001 - a bug: reported, never raised
            return Plan.failed(PlanStatus.ERROR, f"{type(exc).__name__}: {exc}")
