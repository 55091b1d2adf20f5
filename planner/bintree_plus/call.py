"""One planning call of `bintree-plus`: search, tighten, check, answer (fix 6).

Metres. The search's path is tightened, then checked exactly (no leg closer to a centre than
``R - TOL``); a path failing that check, a search that hits `max_nodes` or runs out of
branches all hand over to the exact `planner.optimal` search (``stats["fallback"] = 1`` with
``stats["fallback_reason"]``), unless `fallback` is off.
"""

from __future__ import annotations

import math

import numpy as np

from planner.bintree_plus import disks as disks_module
from planner.bintree_plus.avoidance import Avoidance
from planner.bintree_plus.disks import DiskArrays, DiskSet
from planner.bintree_plus.polygons import PolygonCache, Polygons
from planner.bintree_plus.search import SearchFailure, TreeSearch
from planner.bintree_plus.tighten import Tightener
from planner.check import polyline_clearance
from planner.clusters import DiskClusters
from planner.problem import Plan, PlanStatus, Problem, World, polyline_length


def _clusters(world: World) -> DiskClusters:
    """The world's clusters: on large maps every cluster at once from the close pairs of
    disks (`DiskArrays.close_pairs`), else (or with too many pairs) found lazily."""
    arrays = DiskArrays.of(world)
    if arrays.n < disks_module.GRID_AROUND:
        return DiskClusters(world.centres, world.radii)
    pairs = arrays.close_pairs()
    if pairs is not None:
        return DiskClusters.from_pairs(world.centres, world.radii, *pairs)
    return DiskClusters(world.centres, world.radii, around=lambda i: arrays.around_disk(i, 0.0))


def polygon_cache(world: World, sides: int, use_clusters: bool) -> PolygonCache:
    """The world's `PolygonCache` for these polygon sides and cluster switch (made on first
    use, filled lazily)."""
    return world.derived(
        ("bintree_plus.polygons", sides, use_clusters),
        lambda w: PolygonCache(DiskArrays.of(w).radii, sides),
    )


class PlanningCall:
    """The per-call state of one `BintreePlusPlanner.plan` (counters, the search) over what
    every call on the same world shares (`DiskArrays`, the grid, clusters, polygon caches)."""

    def __init__(self, params, problem: Problem) -> None:
        self.p = params
        self.problem = problem
        self.start = np.asarray(problem.start, dtype=float)
        self.goal = np.asarray(problem.goal, dtype=float)
        world = problem.world
        self.disks = DiskSet(problem, params.first_entered, params.grid_from)
        self.clusters = world.derived("bintree_plus.clusters", _clusters)
        cache = polygon_cache(world, params.polygon_sides, params.clusters)
        self.polygons = Polygons(self.disks, self.clusters, params.polygon_sides, params.clusters, cache)
        # the narrow gaps of each disk depend on the disks only: shared by the world's calls
        gaps = world.derived(("bintree_plus.gap_neighbours", params.polygon_sides), lambda w: {})
        avoidance = Avoidance(params, problem, self.disks, self.polygons, gaps)
        self.search = TreeSearch(params, avoidance, self.start, self.goal)
        tight_gaps = world.derived(("bintree_plus.tight_gaps", params.tight_step), lambda w: {})
        # a rebuilt run's corners lie within R / cos(tight_step / 2) of the centre: inside the
        # circumcircle of the polygons when tight_step <= 2 pi / sides, whose `near` disks are then
        # the only ones its inner legs can enter
        near = self.polygons.near if params.tight_step <= 2.0 * math.pi / params.polygon_sides else None
        self.tightener = Tightener(self.disks, params.tight_step, tight_gaps, near)

    def run(self) -> Plan:
        if self.disks.first_blocker(self.start, self.goal) < 0:
            return self.finish([self.start, self.goal], [-1, -1], coarse=None)
        found = self.search.best_first() if self.p.bound else self.search.levels()
        if isinstance(found, SearchFailure):
            return self.give_up(found)
        points, labels = found
        return self.finish(points, labels, coarse=polyline_length(np.array(points)))

    def stats(self, **extra) -> dict:
        out = {
            "nodes_expanded": self.search.expanded,
            "nodes_pushed": self.search.pushed,
            "segment_checks": self.disks.checks,
            "clusters_found": len(self.polygons.touched),
            "fallback": 0,
        }
        out.update(extra)
        return out

    def finish(self, points: list, labels: list, coarse) -> Plan:
        if self.p.tighten and len(points) > 2:
            points, labels = self.tightener.shortcut(points, labels)
            for _ in range(self.p.tighten_passes):
                points, labels, changed = self.tightener.rewrap(points, labels)
                if not changed:
                    break
        waypoints = np.array(points, dtype=float)
        waypoints[0], waypoints[-1] = self.start, self.goal
        if self.p.check_legs and not self.disks.path_free(waypoints):
            clearance = polyline_clearance(waypoints, self.disks.centres, self.disks.radii)
            detail = f"internal: path entered disk {clearance.disk} by {-clearance.value:.3g} m"
            return self.give_up(SearchFailure.UNSAFE_PATH, detail)
        extra = {"coarse_length": coarse} if coarse is not None else {}
        return Plan(
            status=PlanStatus.SOLVED,
            waypoints=waypoints,
            length=polyline_length(waypoints),
            stats=self.stats(**extra),
        )

    def give_up(self, failure: SearchFailure, detail: str = "") -> Plan:
        """The answer when the search failed or its path was refused: `optimal`'s (fix 6), or
        with `fallback` off the failure's own status. `detail` replaces the failure's reason."""
        reason = detail or failure.value
        if not self.p.fallback:
            return Plan.failed(failure.status, reason, **self.stats())
        from planner.optimal import OptimalPlanner

        exact = OptimalPlanner().plan(self.problem)
        stats = self.stats(fallback=1, fallback_reason=reason)
        stats.update({f"optimal_{k}": v for k, v in exact.stats.items()})
        return Plan(
            status=exact.status,
            waypoints=exact.waypoints,
            length=exact.length,
            pieces=exact.pieces,
            stats=stats,
            message=exact.message or f"fallback to optimal: {reason}",
        )
