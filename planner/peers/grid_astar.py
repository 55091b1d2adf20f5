"""`grid-astar`: 8-connected A* on an occupancy grid over the planning disks.

Conventions: metres, ``(x, y)`` points, the grid's cell ``(i, j)`` is the square
``[x0 + i h, x0 + (i + 1) h] x [y0 + j h, y0 + (j + 1) h]`` with ``h`` the resolution, and the
search runs over cell centres.

Safety, by construction:
- a cell is *free* only when its whole closed square is outside every disk: the nearest point
  of the square to each centre is farther than that disk's radius (an exact test, no
  sampling);
- a grid move (straight or diagonal) is the segment between two cell centres, which lies in
  the union of the two (free) squares, so it never enters a disk;
- start and goal join the grid by segments tested exactly against every disk, and
  line-of-sight smoothing only ever replaces a run of waypoints by a segment that passes the
  same exact test (without the tolerance, so the exact checker's ``TOL`` is pure slack). A
  start or goal up to ``TOL`` inside a disk is on its boundary: that disk's radius is then
  taken as the end point's own distance from its centre in these segment tests.

Completeness: resolution-limited. A gap narrower than about two cells is invisible to the
grid, so when the grid search exhausts the status is `limit` (the resolution is the cap),
never `no_path`, which the contract keeps for proofs (``stats["proof"]`` is False and the
message says so).
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np

from planner.geometry import segments_points_distance
from planner.problem import Plan, PlanStatus, Problem, in_local_frame, polyline_length

_SQRT2 = math.sqrt(2.0)


def segment_free(a, b, centres, radii) -> bool:
    """True when the segment ``a -> b`` stays at least ``R`` from every centre (touching
    allowed, no tolerance)."""
    if len(radii) == 0:
        return True
    return bool(np.all(segments_points_distance(a, b, centres)[0] >= radii))


def free_cells(x0: float, y0: float, resolution: float, shape: tuple[int, int], centres, radii) -> np.ndarray:
    """Boolean ``(nx, ny)`` grid: True where the cell's closed square is wholly outside every
    disk (distance from the centre to the nearest point of the square greater than R).

    Vectorised per disk over the cells of the disk's bounding box only."""
    nx, ny = shape
    free = np.ones(shape, dtype=bool)
    h = resolution
    for (cx, cy), radius in zip(np.asarray(centres, dtype=float), np.asarray(radii, dtype=float)):
        i_lo = max(0, int(math.floor((cx - radius - x0) / h)) - 1)
        i_hi = min(nx, int(math.ceil((cx + radius - x0) / h)) + 1)
        j_lo = max(0, int(math.floor((cy - radius - y0) / h)) - 1)
        j_hi = min(ny, int(math.ceil((cy + radius - y0) / h)) + 1)
        if i_lo >= i_hi or j_lo >= j_hi:
            continue
        xs_lo = x0 + np.arange(i_lo, i_hi) * h
        ys_lo = y0 + np.arange(j_lo, j_hi) * h
        # nearest point of each square to the centre, per axis
        dx = np.clip(cx, xs_lo, xs_lo + h) - cx
        dy = np.clip(cy, ys_lo, ys_lo + h) - cy
        blocked = np.hypot(dx[:, None], dy[None, :]) <= radius
        free[i_lo:i_hi, j_lo:j_hi] &= ~blocked
    return free


@dataclass(frozen=True)
class GridAStarPlanner:
    """8-connected A* on an occupancy grid of square cells.

    Parameters:
    - `resolution`: cell side (metres).
    - `smooth`: shorten the grid path by exact line-of-sight shortcuts (never creates a
      collision: every shortcut passes the exact segment-vs-disk test).
    - `padding_cells`: free border around the bounding box of start, goal and disks (cells).
    - `connect_rings`: when the cell holding the start (or goal) is not free or not reachable
      by a free segment, try the cells up to this many rings around it.
    - `max_cells`: a grid larger than this gives status `limit` instead of using the memory.
    """

    name = "grid-astar"

    resolution: float = 0.05
    smooth: bool = True
    padding_cells: int = 3
    connect_rings: int = 3
    max_cells: int = 4_000_000

    def __post_init__(self) -> None:
        if not (math.isfinite(self.resolution) and self.resolution > 0):
            raise ValueError(f"resolution must be a positive number of metres, got {self.resolution!r}")
        if self.padding_cells < 1 or self.connect_rings < 0 or self.max_cells < 1:
            raise ValueError("padding_cells must be >= 1, connect_rings >= 0 and max_cells >= 1")

    def plan(self, problem: Problem) -> Plan:
        """Plan in the world's local frame, report in the user's (`planner.problem.in_local_frame`)."""
        return in_local_frame(problem, self._plan)

    def _plan(self, problem: Problem) -> Plan:
        bad = problem.endpoint_status()
        if bad is not None:
            return Plan.failed(bad, f"{bad.value.replace('_', ' ')}: inside a planning disk or not finite")
        start, goal = problem.start, problem.goal
        centres, radii = problem.centres, problem.radii
        # an end point up to TOL inside a disk is on its boundary: the segments are tested
        # against that disk at the end point's own distance (the rest of the grid is exact)
        if problem.n_disks:
            radii = np.minimum(radii, np.minimum(np.hypot(*(centres - start).T), np.hypot(*(centres - goal).T)))
        if self.smooth and segment_free(start, goal, centres, radii):
            return Plan(PlanStatus.SOLVED, np.array([start, goal]), stats={"direct": True, "expanded": 0})

        h = self.resolution
        pad = self.padding_cells * h
        points = np.vstack([start, goal])
        low = points.min(axis=0)
        high = points.max(axis=0)
        if problem.n_disks:
            low = np.minimum(low, (centres - problem.radii[:, None]).min(axis=0))
            high = np.maximum(high, (centres + problem.radii[:, None]).max(axis=0))
        low = low - pad
        high = high + pad
        nx = int(math.ceil((high[0] - low[0]) / h))
        ny = int(math.ceil((high[1] - low[1]) / h))
        stats: dict[str, object] = {"resolution": h, "grid": [nx, ny], "cells": nx * ny, "direct": False}
        if nx * ny > self.max_cells:
            return Plan.failed(
                PlanStatus.LIMIT,
                f"grid of {nx} x {ny} = {nx * ny} cells exceeds max_cells={self.max_cells}; use a coarser resolution",
                **stats,
            )
        x0, y0 = float(low[0]), float(low[1])
        free = free_cells(x0, y0, h, (nx, ny), centres, problem.radii)
        stats["free_cells"] = int(free.sum())

        def centre_of(index: int) -> np.ndarray:
            i, j = divmod(index, ny)
            return np.array([x0 + (i + 0.5) * h, y0 + (j + 0.5) * h])

        sources = self._connections(start, x0, y0, free, centres, radii)
        targets = self._connections(goal, x0, y0, free, centres, radii)
        stats["start_links"] = len(sources)
        stats["goal_links"] = len(targets)
        if not sources or not targets:
            which = "start" if not sources else "goal"
            return Plan.failed(
                PlanStatus.LIMIT,
                f"the {which} cannot be joined to a free grid cell at resolution {h} m (not a proof that no path exists)",
                proof=False,
                expanded=0,
                **stats,
            )

        cells, expanded = self._search(free, sources, targets, goal, x0, y0)
        stats["expanded"] = expanded
        if cells is None:
            return Plan.failed(
                PlanStatus.LIMIT,
                f"grid search exhausted at resolution {h} m (not a proof that no path exists)",
                proof=False,
                **stats,
            )
        path = np.vstack([start[None, :], np.array([centre_of(c) for c in cells]), goal[None, :]])
        stats["raw_waypoints"] = len(path)
        stats["raw_length"] = polyline_length(path)
        if self.smooth:
            path = shortcut(path, centres, radii)
        return Plan(PlanStatus.SOLVED, path, stats=stats)

    def _connections(self, point, x0, y0, free, centres, radii) -> dict[int, float]:
        """Free cells near `point` joined to it by an exact free segment: cell index -> cost
        (metres). The nearest ring that yields any connection wins."""
        nx, ny = free.shape
        h = self.resolution
        ci = int(math.floor((point[0] - x0) / h))
        cj = int(math.floor((point[1] - y0) / h))
        for ring in range(self.connect_rings + 1):
            found: dict[int, float] = {}
            for i in range(ci - ring, ci + ring + 1):
                for j in range(cj - ring, cj + ring + 1):
                    if max(abs(i - ci), abs(j - cj)) != ring or not (0 <= i < nx and 0 <= j < ny):
                        continue
                    if not free[i, j]:
                        continue
                    centre = np.array([x0 + (i + 0.5) * h, y0 + (j + 0.5) * h])
                    if segment_free(point, centre, centres, radii):
                        found[i * ny + j] = float(math.hypot(*(centre - point)))
            if found:
                return found
        return {}

    def _search(self, free, sources, targets, goal, x0, y0):
        """A* over flat cell indices ``i * ny + j`` with the Euclidean distance to the goal as
        heuristic (consistent for unit and diagonal moves). Returns (cells from start to goal
        or None, number of expansions)."""
        nx, ny = free.shape
        h = self.resolution
        free_flat = free.ravel().tolist()
        gx = (goal[0] - x0) / h - 0.5  # goal in cell-index units
        gy = (goal[1] - y0) / h - 0.5
        moves = [(di, dj, h * (_SQRT2 if di and dj else 1.0)) for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj]
        GOAL = -1
        best: dict[int, float] = {}
        parent: dict[int, int] = {}
        heap: list[tuple[float, float, int]] = []

        def heuristic(index: int) -> float:
            i, j = divmod(index, ny)
            return h * math.hypot(i - gx, j - gy)

        for cell, cost in sources.items():
            best[cell] = cost
            parent[cell] = -2
            heapq.heappush(heap, (cost + heuristic(cell), cost, cell))
        closed = set()
        goal_cost = math.inf
        goal_parent = None
        expanded = 0
        while heap:
            f, g, cell = heapq.heappop(heap)
            if cell == GOAL:
                break
            if cell in closed or g > best.get(cell, math.inf):
                continue
            closed.add(cell)
            expanded += 1
            if cell in targets:
                total = g + targets[cell]
                if total < goal_cost:
                    goal_cost = total
                    goal_parent = cell
                    heapq.heappush(heap, (total, total, GOAL))
            i, j = divmod(cell, ny)
            for di, dj, step in moves:
                ni, nj = i + di, j + dj
                if not (0 <= ni < nx and 0 <= nj < ny):
                    continue
                neighbour = ni * ny + nj
                if not free_flat[neighbour] or neighbour in closed:
                    continue
                candidate = g + step
                if candidate < best.get(neighbour, math.inf):
                    best[neighbour] = candidate
                    parent[neighbour] = cell
                    heapq.heappush(heap, (candidate + heuristic(neighbour), candidate, neighbour))
        if goal_parent is None:
            return None, expanded
        cells = [goal_parent]
        while parent[cells[-1]] != -2:
            cells.append(parent[cells[-1]])
        cells.reverse()
        return cells, expanded


def shortcut(path: np.ndarray, centres, radii) -> np.ndarray:
    """Greedy line-of-sight smoothing: from each kept waypoint jump to the farthest later
    waypoint reachable by a segment that passes the exact test (distance >= R to every
    centre). The next waypoint is always reachable (the input's own segment), so the result
    is never worse than the input and never collides if the input did not."""
    path = np.asarray(path, dtype=float)
    if len(path) <= 2 or len(radii) == 0:
        return np.array([path[0], path[-1]]) if len(radii) == 0 else path
    kept = [0]
    i = 0
    last = len(path) - 1
    while i < last:
        ends = path[i + 1 :]
        distances = segments_points_distance(np.repeat(path[i][None, :], len(ends), axis=0), ends, centres)
        ok = np.all(distances >= radii[None, :], axis=1)
        ok[0] = True  # the input's own segment (free by construction)
        i = i + 1 + int(np.flatnonzero(ok)[-1])
        kept.append(i)
    return path[kept]
