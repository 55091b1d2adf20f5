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
GRID_SNAP = 1e-6
"""Cells: a grid span, an end point's place or a square's distance to a disk within this of a
whole cell or of touching counts as that whole cell or as touching. The input is known only up
to its rounding (about 1e-9 m at 1e7 m, 2e-8 cells at the default resolution), and maps with
round coordinates put such values on exact ties, which that rounding would otherwise decide."""
COST_QUANTUM = 2.0**-10
"""The unit (cells) to which a start or goal link's length is rounded before the search: the
point's place in its cell is known only up to the rounding of the input (about 1e-10 m at
1e6 m), so links of equal length must compare equal, not by that noise."""


def cell_of(x: float, h: float) -> int:
    """The index of the cell of side `h` holding coordinate `x` (both metres, `x` relative to
    the grid's low corner); a coordinate within ``GRID_SNAP`` cells below a cell's edge counts
    as on it, so an end point on an edge up to rounding falls in the same cell wherever the
    map lies."""
    return math.floor(x / h + GRID_SNAP)


def segment_free(a, b, centres, radii) -> bool:
    """True when the segment ``a -> b`` stays at least ``R`` from every centre (touching
    allowed, no tolerance)."""
    if len(radii) == 0:
        return True
    return bool(np.all(segments_points_distance(a, b, centres)[0] >= radii))


def free_cells(x0: float, y0: float, resolution: float, shape: tuple[int, int], centres, radii) -> np.ndarray:
    """Boolean ``(nx, ny)`` grid: True where the cell's closed square is wholly outside every
    disk (distance from the centre to the nearest point of the square greater than
    ``R + GRID_SNAP h``: a square that touches a disk up to rounding is blocked, whatever the
    rounding).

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
        blocked = np.hypot(dx[:, None], dy[None, :]) <= radius + GRID_SNAP * h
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
        nx = int(math.ceil((high[0] - low[0]) / h - GRID_SNAP))
        ny = int(math.ceil((high[1] - low[1]) / h - GRID_SNAP))
        stats: dict[str, object] = {"resolution": h, "grid": [nx, ny], "cells": nx * ny, "direct": False}
        if nx * ny > self.max_cells:
            return Plan.failed(
                PlanStatus.LIMIT,
                f"grid of {nx} x {ny} = {nx * ny} cells exceeds max_cells={self.max_cells}; use a coarser resolution",
                **stats,
            )
        # all grid arithmetic relative to the grid's own low corner: the same map moved by any
        # offset gives the same relative coordinates (up to the rounding of its input)
        start_rel, goal_rel, centres_rel = start - low, goal - low, centres - low
        if problem.n_disks:  # the end points' own distances, as rounded in this frame
            own = np.minimum(np.hypot(*(centres_rel - start_rel).T), np.hypot(*(centres_rel - goal_rel).T))
            radii = np.minimum(radii, own)
        free = free_cells(0.0, 0.0, h, (nx, ny), centres_rel, problem.radii)
        stats["free_cells"] = int(free.sum())

        sources = self._connections(start_rel, free, centres_rel, radii)
        targets = self._connections(goal_rel, free, centres_rel, radii)
        stats["start_links"] = len(sources)
        stats["goal_links"] = len(targets)
        if not sources or not targets:
            which = "start" if not sources else "goal"
            return Plan.failed(
                PlanStatus.LIMIT,
                f"the {which} cannot be joined to a free grid cell at resolution {h} m "
                "(not a proof that no path exists)",
                proof=False,
                expanded=0,
                **stats,
            )

        goal_quanta = (round(goal_rel[0] / h / COST_QUANTUM), round(goal_rel[1] / h / COST_QUANTUM))
        cells, expanded = self._search(free, sources, targets, goal_quanta)
        stats["expanded"] = expanded
        if cells is None:
            return Plan.failed(
                PlanStatus.LIMIT,
                f"grid search exhausted at resolution {h} m (not a proof that no path exists)",
                proof=False,
                **stats,
            )
        ij = np.array([divmod(c, ny) for c in cells], dtype=float)
        path = np.vstack([start_rel[None, :], (ij + 0.5) * h, goal_rel[None, :]])
        if self.smooth:
            path = shortcut(path, centres_rel, radii)
        path = path + low
        path[0], path[-1] = start, goal
        stats["raw_waypoints"] = len(cells) + 2
        stats["raw_length"] = polyline_length(np.vstack([start[None, :], (ij + 0.5) * h + low, goal[None, :]]))
        return Plan(PlanStatus.SOLVED, path, stats=stats)

    def _connections(self, point, free, centres, radii) -> dict[int, int]:
        """Free cells near `point` (metres, relative to the grid's low corner) joined to it by an
        exact free segment: cell index -> cost in units of `COST_QUANTUM` cells (the distance
        from the point to the cell's centre, rounded). The nearest ring that yields any
        connection wins."""
        nx, ny = free.shape
        h = self.resolution
        ci, cj = cell_of(point[0], h), cell_of(point[1], h)
        for ring in range(self.connect_rings + 1):
            found: dict[int, int] = {}
            for i in range(ci - ring, ci + ring + 1):
                for j in range(cj - ring, cj + ring + 1):
                    if max(abs(i - ci), abs(j - cj)) != ring or not (0 <= i < nx and 0 <= j < ny):
                        continue
                    if not free[i, j]:
                        continue
                    centre = np.array([(i + 0.5) * h, (j + 0.5) * h])
                    if segment_free(point, centre, centres, radii):
                        found[i * ny + j] = round(math.hypot(*(centre - point)) / h / COST_QUANTUM)
            if found:
                return found
        return {}

    def _search(self, free, sources, targets, goal_quanta):
        """A* over flat cell indices ``i * ny + j``, in cell units and frame-free: a cost is
        ``q * COST_QUANTUM + a + b sqrt(2)`` for the (rounded) start link ``q`` and ``a``
        straight and ``b`` diagonal moves, computed from those integers only; the heuristic
        is the distance from the cell's centre to the goal rounded to ``COST_QUANTUM`` cells
        (``goal_quanta``, in those units from the grid's low corner), less one quantum
        (consistent, and admissible against the rounded link costs); ties break by the smaller
        cost so far, then by `off_line` (the cell's distance, in integer units, from the line
        between the cheapest start link's cell and the cheapest goal link's cell), then the cell
        index, and a cell reached again at an equal cost takes the parent nearer that line
        (straighter grid paths, which the smoothing shortens further). Every decision is thus a
        function of integers, the same wherever the map lies. Returns (cells from start to goal
        or None, number of expansions)."""
        nx, ny = free.shape
        free_flat = free.ravel().tolist()
        moves = [(di, dj, int(di != 0 and dj != 0)) for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj]

        # the goal in cell-index units
        gx, gy = goal_quanta[0] * COST_QUANTUM - 0.5, goal_quanta[1] * COST_QUANTUM - 0.5

        si, sj = divmod(min(sources, key=lambda cell: (sources[cell], cell)), ny)
        ti, tj = divmod(min(targets, key=lambda cell: (targets[cell], cell)), ny)

        def off_line(i: int, j: int) -> int:
            return abs((i - si) * (tj - sj) - (j - sj) * (ti - si))

        def heuristic(i: int, j: int) -> float:
            return max(0.0, math.hypot(i - gx, j - gy) - COST_QUANTUM)

        GOAL = -1
        best: dict[int, float] = {}
        state: dict[int, tuple[float, int, int]] = {}  # cell -> (start link, straight, diagonal)
        parent: dict[int, int] = {}
        heap: list[tuple[float, float, int, int]] = []
        for cell, link in sources.items():
            g = link * COST_QUANTUM
            best[cell] = g
            state[cell] = (g, 0, 0)
            parent[cell] = -2
            heapq.heappush(heap, (g + heuristic(*divmod(cell, ny)), g, off_line(*divmod(cell, ny)), cell))
        closed = set()
        goal_cost = math.inf
        goal_parent = None
        expanded = 0
        while heap:
            _, g, _, cell = heapq.heappop(heap)
            if cell == GOAL:
                break
            if cell in closed or g > best.get(cell, math.inf):
                continue
            closed.add(cell)
            expanded += 1
            if cell in targets:
                total = g + targets[cell] * COST_QUANTUM
                if total < goal_cost:
                    goal_cost = total
                    goal_parent = cell
                    heapq.heappush(heap, (total, total, -1, GOAL))
            i, j = divmod(cell, ny)
            link, a, b = state[cell]
            costs = (link + (a + 1) + b * _SQRT2, link + a + (b + 1) * _SQRT2)  # straight, diagonal
            for di, dj, diagonal in moves:
                ni, nj = i + di, j + dj
                if not (0 <= ni < nx and 0 <= nj < ny):
                    continue
                neighbour = ni * ny + nj
                if not free_flat[neighbour] or neighbour in closed:
                    continue
                candidate = costs[diagonal]
                known = best.get(neighbour, math.inf)
                if candidate > known:
                    continue
                if candidate == known and not (
                    parent[neighbour] >= 0 and off_line(i, j) < off_line(*divmod(parent[neighbour], ny))
                ):
                    continue
                best[neighbour] = candidate
                state[neighbour] = (link, a, b + 1) if diagonal else (link, a + 1, b)
                parent[neighbour] = cell
                f = candidate + max(0.0, math.hypot(ni - gx, nj - gy) - COST_QUANTUM)
                heapq.heappush(heap, (f, candidate, abs((ni - si) * (tj - sj) - (nj - sj) * (ti - si)), neighbour))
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
