"""`optimal`: the exact Euclidean shortest path among the planning disks.

Metres and radians; angles counter-clockwise from +x; an orientation ``s`` is ``+1`` for
counter-clockwise travel along a circle and ``-1`` for clockwise (see `planner.tangents`).

The shortest path among disks (overlapping, nested or coincident) is made of straight
segments tangent to the circles and arcs along them. The tangent visibility graph is searched
with A* (Euclidean heuristic), built lazily:

- A vertex is a *departure* ``(circle i, orientation s, k)``: the k-th point, in angular order,
  where a tangent segment leaves circle i turning with orientation s (towards another circle,
  arriving with either orientation, or towards the goal). A circle's departures are made the
  first time the search reaches the circle (one vectorised pass over every other circle);
  departures inside another disk are dropped.
- An *arrival* is the end of one tangent segment on a circle; it has a single incoming edge,
  so the segment is checked for blocking only when the arrival is popped (lazy evaluation).
  From an arrival or a departure the path continues along the circle, in its orientation, to
  the next departure, if no other disk covers that arc. Only segments whose direction agrees
  with the orientation on both circles exist, so the path is smooth at every tangent point.
- Arc freedom is exact: a disk j that circle i enters covers an open angular interval of it;
  between two free points an arc is blocked exactly when it contains the middle of such an
  interval.
- Segment blocking ("closer to a centre than ``R - TOL``") is decided eagerly with numpy for
  segments near their circle and lazily, through a uniform grid (`planner.spatial`), for long
  ones.
- Visibility-limited departures (`OptimalPlanner.visibility`): a tangent segment leaves circle
  i along the tangent ray at its departure angle. Each disk near circle i blocks the tangent
  rays of an interval of departure angles (per orientation) within a known distance; the disks
  are taken ring by ring of cells around circle i until these intervals cover every angle,
  which bounds the circles visible from i. Only tangents to those circles are made, tested
  exactly against the disks of that neighbourhood, and kept for the world (they do not
  depend on the query; the goal's two tangents are added per query). The blocked intervals
  are shrunk by a margin far above rounding, so they drop only segments the exact test
  blocks: the answers are those of the plain search.
- The world's visibility graph (`OptimalPlanner.prepare`): every circle's visible departures
  made once for the world, so that a query only links its start and goal to them and runs A*.
- The informed set (`OptimalPlanner.informed`): a world's first query is searched within the
  ellipse ``|start - x| + |x - goal| <= U`` of an upper bound U (bintree-plus's path length),
  whose outside blocks tangent rays like the map's box; a path found no longer than U is the
  optimum, else the search runs again without the ellipse.

Disks of radius at most `TOL` block nothing and disks inside another disk change nothing, so
both are dropped first. `waypoints` replaces each arc by a circumscribed polygon (every piece
tangent to the circle), refined where it would enter a neighbouring disk.
"""

from __future__ import annotations

import bisect
import contextlib
import gc
import heapq
import math
from dataclasses import dataclass
from typing import ClassVar, NamedTuple

import numpy as np

from planner.geometry import (
    arc_points_distance,
    dedupe_points,
    pairs_enter_disks,
    segment_points_distance,
    segments_enter_disks,
    segments_points_distance,
)
from planner.problem import (
    TOL,
    Arc,
    Plan,
    PlanStatus,
    Problem,
    Query,
    Segment,
    World,
    in_local_frame,
)
from planner.spatial import DiskGrid
from planner.tangents import directed_tangents, record_pieces

TWO_PI = 2.0 * math.pi
REVERSE_AFTER = 256
REVERSE_EVERY = 8
ANGLE_EPS = 1e-12
"""Angles closer than this (radians) are one point: a departure this far behind an arrival
is taken with a zero arc, not a full turn."""
REACH_ANGLE = 1e-7
"""Radians: a departure angle this close to a step of the reach (`_reach_steps`) keeps its
tangent (the filter cannot tell on which side it lies)."""
REACH_MARGIN = 1e-7
"""Metres by which the closed-form arrival distance of `_within_reach_rows` may fall short of
the one `directed_tangents` gives (rounding is below 1e-12 m on maps of kilometres)."""
COVER_GROWTH = 1.25
"""A level of `_Search._cover_levels` beyond the sixth takes the rings from m to this times m."""
COARSE_RINGS = 2.0
"""With `OptimalPlanner.coarse_levels`, a level beyond the second takes the rings from m to
this times m."""
BATCH_RING = 1
"""`OptimalPlanner.batch`: a circle's departures are made together with those of the circles
whose centre cell is within this many cells of its own (the search usually reaches them too),
at most `BATCH_MAX` (the nearest)."""
BATCH_MAX = 16
CORRIDOR_PAIRS = 64
"""Largest mean number of (segment, disk) pairs per segment `_Cover.corridors` makes."""
JOIN_MARGIN = 1e-9
"""Radians: in a batch two blocked intervals count as one only if they overlap by more, so
that a batch finds a circle covered only where the single-circle levels do too."""
INFORMED_MARGIN = 1e-7
"""`OptimalPlanner.informed`: the informed set's length is the bintree-plus path's times one
plus this, far above rounding, so that an optimum as long as that path still lies inside (the
answer's certificate, a length no longer than the bound, does not rely on it)."""
GOAL_BLOCK = 3
"""`_Search._goal_rows`: the goal's tangents are made for the circles whose centre cell is within
this many cells of a circle the search reaches (about 50 circles, a cell holding about one)."""
PREPARE_BATCH = 64
"""Circles whose departures `OptimalPlanner.prepare` makes in one `_Search.batch_departures`."""
ELLIPSE_SAMPLES = 128
"""Points per circle from which `_ellipse_exit_rows` finds the outside of the informed set."""
GROUP = 10.0
"""Radians between the bases of two (circle, orientation) groups of intervals in a batch (an
interval lies in ``[-1, 2 pi + 1]`` from its base)."""


@dataclass(frozen=True)
class OptimalPlanner:
    """Exact shortest path via the tangent visibility graph and A*.

    - `max_arc_step`: largest angle (radians) of one circumscribed polygon piece in
      `waypoints`; 0.2 keeps the polyline within 0.34 % of the exact length.
    - `eager_disks`: up to this many disks every tangent segment of a newly reached circle
      is checked at once (vectorised); above it, only against disks near the circle, the
      rest lazily through the grid.
    - `local_reach`: metres beyond a circle within which its segments are checked eagerly
      on large maps (default: 4 times the largest radius).
    - `visibility`: above `eager_disks`, a circle's departures go only towards circles that
      can be visible from it (see the module docstring), found from cells around it and
      kept for the world; off, towards every circle.
    - `batch`: with `visibility` and above `batch_disks` disks (below, a batch costs more than
      it saves: measured with bench/plan_scale.py), a circle's visible departures are made
      together with those
      of the circles around it (`_Search.batch_departures`, vectorised over the circles, a
      filter by the reach of each departure angle, blocking through the cells); the same
      departures.
    - `reach_windows`: in a batch, the disks to make tangents to are first narrowed by the
      largest reach over the departure angles whose rays can meet them (`_window_reach`).
    - `spatial_index`: the reduction and each circle's overlapping neighbours are found from
      disks near it (a window in x, cells) instead of from every disk; same results.
    - `goal_rows`: with `visibility`, the goal's tangents from every circle are made once per
      query (vectorised, `_Search._goal_rows`) instead of per reached circle, and a segment
      to the goal whose direction from the goal a nearer disk blocks (`_cover_levels` of the
      goal as a circle of radius 0) is dropped without its grid test; the same departures.
    - `envelope`: with `visibility`, on a circle whose levels cover every angle, a candidate
      departure is also dropped untested where the envelope of its blockers (`_envelope`:
      per bin of departure angle the smallest distance within which one blocker of the bin
      stops the tangent ray) says that it is blocked, a tighter bound than the levels' reach;
      about half the segment tests go (measured on 10 000 disks); the same departures.
    - `coarse_levels`: a single circle's levels (`_Search._cover_levels`) take the rings in
      fewer, larger steps (`COARSE_RINGS`): fewer passes, a larger reach. Whether the levels
      cover every angle does not depend on the steps (the union only grows), and a circle
      they do not cover is redone with the usual steps (its untested departures depend on
      them): the same departures.
    - `angular_reach`: with `envelope`, a batch takes the disks to make tangents to within
      the largest, over the departure angles, of the smaller of the levels' step and the
      envelope (`_angular_reach`) instead of within the levels' last reach: every tangent
      ray is blocked within it, so no circle farther is visible; the same departures.
    - `informed`: with `visibility` above `eager_disks`, the search is first confined to the
      query's informed set, the ellipse of points x with ``|start - x| + |x - goal| <= U``,
      U the length of `bintree-plus`'s path (its own fallback off) times ``1 +
      INFORMED_MARGIN``: a tangent segment with ``|start - p1| + length + |p2 - goal| > U``
      is dropped untested, and the ellipse's outside blocks tangent rays in the levels as the
      map's box does (`_ellipse_exit_rows`). Departures are then the query's, not the world's.
      Every path no longer than U lies in the ellipse, so a path the confined search finds no
      longer than U is the optimum; otherwise (no bintree-plus path, or one the disks block)
      the search is run again without the ellipse. ``stats["informed"]`` is 1 when the
      confined search's answer is returned. Only a world's first query is confined: the
      departures of a world that serves more queries are made for the world instead, and
      every later query reuses them (a sweep on one map).
    """

    name: ClassVar[str] = "optimal"
    max_arc_step: float = 0.2
    eager_disks: int = 40
    local_reach: float | None = None
    visibility: bool = True
    spatial_index: bool = True
    batch: bool = True
    batch_disks: int = 1500
    reach_windows: bool = True
    goal_rows: bool = True
    envelope: bool = True
    coarse_levels: bool = True
    angular_reach: bool = True
    informed: bool = True

    def __post_init__(self) -> None:
        if not (0.0 < self.max_arc_step <= math.pi / 2):
            raise ValueError(f"max_arc_step must be in (0, pi/2] radians, got {self.max_arc_step}")
        if self.eager_disks < 0:
            raise ValueError(f"eager_disks must not be negative, got {self.eager_disks}")
        if self.batch_disks < 0:
            raise ValueError(f"batch_disks must not be negative, got {self.batch_disks}")
        if self.local_reach is not None and not self.local_reach >= 0:
            raise ValueError(f"local_reach must be a non-negative number of metres, got {self.local_reach}")

    def plan(self, problem: Problem) -> Plan:
        """Plan in the world's local frame, report in the user's (`planner.problem.in_local_frame`)."""
        with cyclic_gc_paused():
            return in_local_frame(problem, self._plan)

    def prepare(self, world: World, departures: bool = True, progress=None) -> None:
        """Build what every query on `world` shares, once (OMPL's space information): the
        reduced disks, the grid and the cells and, with `departures` and `visibility` above
        `eager_disks`, the world's tangent visibility graph, every circle's visible departures
        (seconds on 10 000 disks; without it each is made when a query first reaches the
        circle, and a query on a fresh world pays for those). Planning works without it; the
        answers are the same. `progress(done, total)`, if given, is called after each batch of
        circles. Prepares the world's local frame, where planning happens."""
        local = world.local
        prepared = _Prepared.of(local, self.spatial_index)
        if prepared.n <= self.eager_disks:
            return
        prepared.grid()
        cells = prepared.cells()
        if not (departures and self.visibility):
            return
        origin = np.zeros(2)  # departures do not depend on the query: any will do
        search = _Search(self, Problem(world=local, query=Query(origin, origin)))
        order = np.lexsort((cells.iy, cells.ix)).tolist()  # neighbours in one batch
        todo = [i for i in order if i not in prepared.departures]
        for first in range(0, len(todo), PREPARE_BATCH):
            search.batch_departures(todo[first : first + PREPARE_BATCH])
            if progress is not None:
                progress(min(first + PREPARE_BATCH, len(todo)), len(todo))
        prepared.complete = True

    def _plan(self, problem: Problem) -> Plan:
        status = problem.endpoint_status()
        if status is not None:
            return Plan.failed(status)
        try:
            bound = self._informed_bound(problem)
            if bound is not None:
                plan = _Search(self, problem, bound=bound).run()
                if plan.solved and plan.length is not None and plan.length <= bound:
                    return plan
            return _Search(self, problem).run()
        except Exception as exc:  # noqa: BLE001 - a bug: report it as a status, never raise
            return Plan.failed(PlanStatus.ERROR, f"{type(exc).__name__}: {exc}")

    def _informed_bound(self, problem: Problem) -> float | None:
        """The length U (m) of the informed set (`informed`), or None: off, a small map, or no
        `bintree-plus` path."""
        if not (self.informed and self.visibility):
            return None
        prepared = _Prepared.of(problem.world, self.spatial_index)
        if prepared.n <= self.eager_disks or prepared.complete:
            return None  # complete: nothing to save
        if prepared.grid().segment_blocker(problem.start, problem.goal)[0] < 0:
            return None  # the straight line: nothing to search
        prepared.queries += 1
        if prepared.queries > 1:
            return None  # served before: fill the world's departures
        from planner.bintree_plus import BintreePlusPlanner

        plan = BintreePlusPlanner(fallback=False).plan(problem)
        if not plan.solved or plan.length is None or not math.isfinite(plan.length):
            return None
        return plan.length * (1.0 + INFORMED_MARGIN)


@contextlib.contextmanager
def cyclic_gc_paused():
    """Python's cyclic garbage collector paused for the block (restored after, if it was on).
    A search keeps hundreds of thousands of tuples alive in its queue; each collection of the
    oldest generation would walk all of them and the world's caches, and reference counting
    frees them anyway (a search makes no reference cycles). The switch is the process's: with
    planning calls in several threads at once, one may switch it back on while another
    searches (slower, not wrong)."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def reduce_disks(centres: np.ndarray, radii: np.ndarray, *, windowed: bool = True) -> np.ndarray:
    """Indices of the disks that matter: radius above `TOL` and not inside another disk
    (of identical disks the first is kept). `windowed`: each disk is compared only with the
    disks whose centre's x is within the largest radius of its own (a disk inside another is
    that close to it), instead of with every disk; the same result."""
    keep = np.flatnonzero(radii > TOL)
    c, r = centres[keep], radii[keep]
    n = len(keep)
    removed = np.zeros(n, dtype=bool)
    block = 512
    if windowed and n > block:
        order = np.argsort(c[:, 0], kind="stable")
        xs = c[order, 0]
        reach = float(r.max()) * (1.0 + 1e-9) + 1e-9
        for lo in range(0, n, block):
            hi = min(n, lo + block)
            rows = order[lo:hi]
            a = int(np.searchsorted(xs, xs[lo] - reach, side="left"))
            b = int(np.searchsorted(xs, xs[hi - 1] + reach, side="right"))
            cols = order[a:b]
            removed[rows] = _contained(c, r, rows, cols)
        return keep[~removed]
    everything = np.arange(n)
    for lo in range(0, n, block):
        hi = min(n, lo + block)
        removed[lo:hi] = _contained(c, r, everything[lo:hi], everything)
    return keep[~removed]


def _contained(c: np.ndarray, r: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """For each disk of `rows`: it lies strictly inside a disk of `cols`, or coincides with one
    of lower index (indices into ``c (N, 2)``, ``r (N,)``)."""
    d = np.hypot(c[rows, None, 0] - c[None, cols, 0], c[rows, None, 1] - c[None, cols, 1])  # (b, m)
    # contains[a, k]: disk rows[a] contains disk cols[k]; contained_by[a, k]: cols[k] contains rows[a]
    contains = d + r[None, cols] <= r[rows, None] + 1e-12
    contained_by = d + r[rows, None] <= r[None, cols] + 1e-12
    contained_by &= rows[:, None] != cols[None, :]
    mutual = contained_by & contains
    strict = contained_by & ~contains
    earlier = cols[None, :] < rows[:, None]
    return strict.any(axis=1) | (mutual & earlier).any(axis=1)


@dataclass
class _Circle:
    """What the search knows about one circle, for one orientation: its departures sorted by
    angle (Python lists, for fast scalar access)."""

    angles: list  # departure angle on this circle, in [0, 2 pi)
    target: list  # circle index arrived on, or -1 for the goal
    s2: list  # orientation on the target circle
    x1: list  # departure point
    y1: list
    x2: list  # arrival point
    y2: list
    phi2: list  # arrival angle on the target circle
    length: list  # segment length (m)
    verified: list  # segment already known to be free


class _Prepared:
    """What `optimal` derives from a world once and shares between its queries: the reduced
    disks (`reduce_disks`), their coordinates as plain lists, the neighbour cache of
    `_Search.neighbours`, the uniform grid of long-segment blocking tests, the disks binned
    by cell (`_Cells`) and each circle's visible departures (`_Search.visible_departures`)."""

    def __init__(self, world: World, windowed: bool = True) -> None:
        index = reduce_disks(world.centres, world.radii, windowed=windowed)
        self.index = index
        self.c = world.centres[index]
        self.r = world.radii[index]
        self.n = len(index)
        self.rmax = float(self.r.max()) if self.n else 0.0
        self.cx = self.c[:, 0].tolist()
        self.cy = self.c[:, 1].tolist()
        self.rl = self.r.tolist()
        self.neighbours: dict[int, tuple] = {}
        self.departures: dict[int, tuple] = {}
        self.complete = False  # every circle's departures are made (`OptimalPlanner.prepare`)
        self.queries = 0  # queries that asked for an informed set (`OptimalPlanner.informed`)
        self._grid: DiskGrid | None = None
        self._cells: _Cells | None = None
        self._cover: _Cover | None = None

    @classmethod
    def of(cls, world: World, spatial_index: bool = True) -> _Prepared:
        if spatial_index:
            return world.derived("optimal.prepared", cls)
        return world.derived("optimal.prepared.plain", lambda w: cls(w, windowed=False))

    def grid(self) -> DiskGrid:
        """The uniform grid over the reduced disks (built on first use)."""
        if self._grid is None:
            self._grid = DiskGrid.build(self.c, self.r)
        return self._grid

    def cover(self) -> _Cover:
        """The reduced disks registered in every cell they meet (built on first use)."""
        if self._cover is None:
            self._cover = _Cover(self.c, self.r)
        return self._cover

    def cells(self) -> _Cells:
        """The reduced disks binned by the cell of their centre (built on first use)."""
        if self._cells is None:
            self._cells = _Cells(self.c, self.r)
        return self._cells


class _Cells:
    """Disks binned by the square cell (side `h`, metres) holding their centre, each disk in
    one cell, for the disks near a point: `square` (centres within a Chebyshev distance of
    cells) and `ring` (exactly that distance)."""

    def __init__(self, centres: np.ndarray, radii: np.ndarray) -> None:
        n = len(radii)
        span = np.ptp(centres, axis=0) + 2.0 * float(radii.max())
        spacing = math.sqrt(max(float(span[0] * span[1]), 1e-12) / n)
        self.h = max(2.0 * float(radii.max()), spacing, 1e-6)
        self.x0, self.y0 = float(centres[:, 0].min()), float(centres[:, 1].min())
        lo = (centres - radii[:, None]).min(axis=0) - 1e-6
        hi = (centres + radii[:, None]).max(axis=0) + 1e-6
        self.box = (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))
        ij = np.floor((centres - [self.x0, self.y0]) / self.h).astype(np.int64)
        self.nx, self.ny = int(ij[:, 0].max()) + 1, int(ij[:, 1].max()) + 1
        self.ix, self.iy = ij[:, 0], ij[:, 1]
        flat = ij[:, 0] * self.ny + ij[:, 1]
        self.order = np.argsort(flat, kind="stable")
        self.starts_array = np.searchsorted(flat[self.order], np.arange(self.nx * self.ny + 1))
        self.starts = self.starts_array.tolist()

    def cell(self, x: float, y: float) -> tuple[int, int]:
        return math.floor((x - self.x0) / self.h), math.floor((y - self.y0) / self.h)

    def max_ring(self, ix: int, iy: int) -> int:
        """The Chebyshev distance (cells) from cell ``(ix, iy)`` beyond which there is no disk."""
        return max(ix, self.nx - 1 - ix, iy, self.ny - 1 - iy, 0)

    def _columns(self, ix_lo: int, ix_hi: int, iy_lo: int, iy_hi: int) -> list:
        iy_lo, iy_hi = max(iy_lo, 0), min(iy_hi, self.ny - 1)
        if iy_lo > iy_hi:
            return []
        starts, order, ny = self.starts, self.order, self.ny
        out = []
        for ix in range(max(ix_lo, 0), min(ix_hi, self.nx - 1) + 1):
            a, b = starts[ix * ny + iy_lo], starts[ix * ny + iy_hi + 1]
            if b > a:
                out.append(order[a:b])
        return out

    def square(self, ix: int, iy: int, m: int) -> np.ndarray:
        """Sorted indices of the disks whose centre cell is within `m` cells of ``(ix, iy)``."""
        parts = self._columns(ix - m, ix + m, iy - m, iy + m)
        return np.sort(np.concatenate(parts)) if parts else np.zeros(0, dtype=np.int64)

    def rings(self, ix: int, iy: int, m0: int, m1: int) -> np.ndarray:
        """Indices of the disks whose centre cell is `m0` to `m1` cells from ``(ix, iy)``."""
        if m0 == m1:
            return self.ring(ix, iy, m0)
        parts = self._columns(ix - m1, ix + m1, iy - m1, iy + m1)
        if not parts:
            return np.zeros(0, dtype=np.int64)
        found = np.concatenate(parts)
        if m0 == 0:
            return found
        cheb = np.maximum(np.abs(self.ix[found] - ix), np.abs(self.iy[found] - iy))
        return found[cheb >= m0]

    def blocks(self, ix: np.ndarray, iy: np.ndarray, m0, m1) -> tuple[np.ndarray, np.ndarray]:
        """Pairs ``(k, j)``, grouped by k in increasing order: disk j's centre cell is `m0` to
        `m1` cells (Chebyshev; ints or ``(K,)`` arrays) from cell ``(ix[k], iy[k])``."""
        k = len(ix)
        m0 = np.broadcast_to(np.asarray(m0, dtype=np.int64), (k,))
        m1 = np.broadcast_to(np.asarray(m1, dtype=np.int64), (k,))
        width = 2 * m1 + 1
        slot = np.repeat(np.arange(k), width)
        dx = np.arange(len(slot)) - np.repeat(np.cumsum(width) - width, width) - m1[slot]
        x, y, lo, hi = ix[slot] + dx, iy[slot], m0[slot], m1[slot]
        hole = np.abs(dx) < lo  # a column through the inner square: the cells below and above it
        slot = np.concatenate([slot, slot[hole]])
        x = np.concatenate([x, x[hole]])
        y_lo = np.concatenate([y - hi, (y + lo)[hole]])
        y_hi = np.concatenate([np.where(hole, y - lo, y + hi), (y + hi)[hole]])
        y_lo, y_hi = np.maximum(y_lo, 0), np.minimum(y_hi, self.ny - 1)
        use = (x >= 0) & (x < self.nx) & (y_lo <= y_hi)
        order = np.argsort(slot[use], kind="stable")
        slot, x, y_lo, y_hi = slot[use][order], x[use][order], y_lo[use][order], y_hi[use][order]
        first = self.starts_array[x * self.ny + y_lo]
        many = self.starts_array[x * self.ny + y_hi + 1] - first
        pair = np.repeat(slot, many)
        offset = np.arange(len(pair)) - np.repeat(np.cumsum(many) - many, many)
        return pair, self.order[np.repeat(first, many) + offset]

    def ring(self, ix: int, iy: int, m: int) -> np.ndarray:
        """Indices of the disks whose centre cell is exactly `m` cells from ``(ix, iy)``."""
        if m == 0:
            parts = self._columns(ix, ix, iy, iy)
        else:
            parts = self._columns(ix - m, ix - m, iy - m, iy + m) + self._columns(ix + m, ix + m, iy - m, iy + m)
            parts += self._columns(ix - m + 1, ix + m - 1, iy - m, iy - m)
            parts += self._columns(ix - m + 1, ix + m - 1, iy + m, iy + m)
        return np.concatenate(parts) if parts else np.zeros(0, dtype=np.int64)


class _Cover:
    """Disks registered in every square cell (side `h`, metres: the mean spacing of the
    centres) that their bounding box meets, as compressed rows (`starts`, `members`): a disk
    that a segment enters is registered in a cell the segment crosses."""

    def __init__(self, centres: np.ndarray, radii: np.ndarray) -> None:
        n = len(radii)
        span = np.ptp(centres, axis=0) + 2.0 * float(radii.max())
        self.h = max(math.sqrt(max(float(span[0] * span[1]), 1e-12) / n), 1e-6)
        self.x0 = float((centres[:, 0] - radii).min()) - 1e-6
        self.y0 = float((centres[:, 1] - radii).min()) - 1e-6
        lo = np.floor((centres - radii[:, None] - [self.x0, self.y0]) / self.h).astype(np.int64)
        hi = np.floor((centres + radii[:, None] - [self.x0, self.y0]) / self.h).astype(np.int64)
        self.nx, self.ny = int(hi[:, 0].max()) + 1, int(hi[:, 1].max()) + 1
        wx, wy = hi[:, 0] - lo[:, 0] + 1, hi[:, 1] - lo[:, 1] + 1
        many = wx * wy
        disk = np.repeat(np.arange(n), many)
        k = np.arange(len(disk)) - np.repeat(np.cumsum(many) - many, many)
        cx = lo[disk, 0] + k // wy[disk]
        cy = lo[disk, 1] + k % wy[disk]
        flat = cx * self.ny + cy
        order = np.argsort(flat, kind="stable")
        self.members = disk[order]
        self.starts = np.searchsorted(flat[order], np.arange(self.nx * self.ny + 1))

    def corridors(self, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """Pairs ``(k, j)`` (possibly repeated): disk j is registered in a cell that the box of
        a piece (at most ``h`` long) of segment ``a[k] -> b[k]`` meets, so in every cell the
        segment crosses. None if that is more than `CORRIDOR_PAIRS` per segment (large disks
        registered in many cells: other tests are cheaper)."""
        length = np.hypot(b[:, 0] - a[:, 0], b[:, 1] - a[:, 1])
        count = np.maximum(np.ceil(length / self.h).astype(np.int64), 1)  # pieces per segment
        row = np.repeat(np.arange(len(a)), count)
        step = np.arange(len(row)) - np.repeat(np.cumsum(count) - count, count)
        total = np.repeat(count, count)
        t0, t1 = step / total, (step + 1) / total
        dx, dy = b[row, 0] - a[row, 0], b[row, 1] - a[row, 1]
        xa, xb = a[row, 0] + t0 * dx, a[row, 0] + t1 * dx
        ya, yb = a[row, 1] + t0 * dy, a[row, 1] + t1 * dy
        h, x0, y0 = self.h, self.x0, self.y0
        ix0 = np.maximum(np.floor((np.minimum(xa, xb) - x0) / h).astype(np.int64), 0)
        ix1 = np.minimum(np.floor((np.maximum(xa, xb) - x0) / h).astype(np.int64), self.nx - 1)
        iy0 = np.maximum(np.floor((np.minimum(ya, yb) - y0) / h).astype(np.int64), 0)
        iy1 = np.minimum(np.floor((np.maximum(ya, yb) - y0) / h).astype(np.int64), self.ny - 1)
        # a piece's box is at most h wide: 2 cells per axis, 3 if rounding stretches it
        ox = np.repeat(np.arange(3), 3)[None, :]
        oy = np.tile(np.arange(3), 3)[None, :]
        cx, cy = ix0[:, None] + ox, iy0[:, None] + oy
        use = (cx <= ix1[:, None]) & (cy <= iy1[:, None])
        flat = (cx * self.ny + cy)[use]
        row = np.broadcast_to(row[:, None], use.shape)[use]
        lo = self.starts[flat]
        many = self.starts[flat + 1] - lo
        if int(many.sum()) > CORRIDOR_PAIRS * len(a):
            return None
        pair_row = np.repeat(row, many)
        offset = np.arange(len(pair_row)) - np.repeat(np.cumsum(many) - many, many)
        return pair_row, self.members[np.repeat(lo, many) + offset]


class _Search:
    """One planning call (mutable working state over the world's `_Prepared` disks; a
    backward search shares them with its forward search)."""

    def __init__(
        self, planner: OptimalPlanner, problem: Problem, shared: _Search | None = None, bound: float | None = None
    ) -> None:
        """A search from `problem.start` to `problem.goal`; with `shared`, the search from the
        goal back to the start over the same prepared disks (for early `no_path`). `bound`: the
        length (m) of the informed set the search is confined to (`OptimalPlanner.informed`)."""
        self.planner = planner
        self.problem = problem
        ends = (problem.start, problem.goal) if shared is None else (problem.goal, problem.start)
        self.start = np.array(ends[0], dtype=float)
        self.goal = np.array(ends[1], dtype=float)
        if shared is None:
            prepared = _Prepared.of(problem.world, planner.spatial_index)
        else:
            prepared = shared.prepared
        self.prepared: _Prepared = prepared
        self.index, self.c, self.r, self.n, self.rmax = (
            prepared.index,
            prepared.c,
            prepared.r,
            prepared.n,
            prepared.rmax,
        )
        self.cx, self.cy, self.rl = prepared.cx, prepared.cy, prepared.rl
        self._neighbours = prepared.neighbours
        self.eager = self.n <= planner.eager_disks
        reach = planner.local_reach if planner.local_reach is not None else 4.0 * self.rmax
        self.reach = float(reach)
        self.grid = None if self.eager else prepared.grid()
        self.circles: dict[tuple[int, int], _Circle] = {}
        self.made: set[int] = set()
        self.bound = bound
        # departures: the world's, or the query's within the informed set. The query's may
        # keep a segment that a disk blocks, where only paths longer than the bound use it
        # (the answer is accepted only no longer than the bound): never copy them into the
        # world's
        self.store: dict[int, tuple] = prepared.departures if bound is None else {}
        self._useful: np.ndarray | None = None
        self._target_arrays = None
        self._goal_cache: tuple | None = None  # `_goal_rows`
        self._goal_levels: list = []
        self._goal_made = np.zeros(0, dtype=bool)
        self.stats = {
            "disks_used": self.n,
            "nodes": 2,
            "expanded": 0,
            "edges_checked": 0,
            "circles": 0,
            "informed": int(bound is not None),
        }

    # ----------------------------------------------------------------- geometry helpers

    def neighbours(self, i: int):
        """Disks that circle i enters by more than TOL (indices) and the sorted middles of the
        angular intervals of circle i they cover (doubled over two turns, for wrap-around
        lookups). Kept for the world (`_Prepared.neighbours`): a few numbers per circle."""
        cached = self._neighbours.get(i)
        if cached is not None:
            return cached
        if self.planner.spatial_index and not self.eager:
            # only disks with a centre within R_i + R_max can overlap circle i
            cells = self.prepared.cells()
            near = cells.square(*cells.cell(self.cx[i], self.cy[i]), int((self.rl[i] + self.rmax) / cells.h) + 1)
            rel = self.c[near] - self.c[i]
            d = np.hypot(rel[:, 0], rel[:, 1])
            mask = (np.abs(d - self.r[i]) < self.r[near] - TOL) & (near != i)
            nb = near[mask]
            rel = self.c[nb] - self.c[i]
            mids = np.sort(np.mod(np.arctan2(rel[:, 1], rel[:, 0]), TWO_PI)).tolist()
            result = (nb, mids + [m + TWO_PI for m in mids])
            self._neighbours[i] = result
            return result
        rel = self.c - self.c[i]
        d = np.hypot(rel[:, 0], rel[:, 1])
        mask = np.abs(d - self.r[i]) < self.r - TOL
        mask[i] = False
        nb = np.flatnonzero(mask)
        mids = np.sort(np.mod(np.arctan2(rel[nb, 1], rel[nb, 0]), TWO_PI)).tolist()
        result = (nb, mids + [m + TWO_PI for m in mids])
        self._neighbours[i] = result
        return result

    def point_free(self, i: int, x: float, y: float) -> bool:
        """The point (on circle i) is not inside any disk circle i enters."""
        nb = self.neighbours(i)[0]
        cx, cy, rl = self.cx, self.cy, self.rl
        for k in nb.tolist():
            limit = rl[k] - TOL
            if (x - cx[k]) ** 2 + (y - cy[k]) ** 2 < limit * limit:
                return False
        return True

    def arc_clear(self, i: int, start: float, sweep: float) -> bool:
        """The counter-clockwise arc of circle i from `start` (in [0, 2 pi)) over `sweep`
        >= 0, between two free points, enters no disk."""
        if sweep <= ANGLE_EPS:
            return True
        mids = self.neighbours(i)[1]
        if not mids:
            return True
        return bisect.bisect_right(mids, start) >= bisect.bisect_left(mids, start + sweep)

    def segment_free(self, a, b, skip: tuple[int, ...]) -> bool:
        self.stats["edges_checked"] += 1
        if self.n == 0:
            return True
        if self.grid is not None:
            blocker, _ = self.grid.segment_blocker(a, b, skip)
            return blocker < 0
        gaps = segment_points_distance(a, b, self.c) - (self.r - TOL)
        if skip:
            gaps[list(skip)] = 0.0
        return bool(np.all(gaps >= 0.0))

    # ----------------------------------------------------------------- circles

    def make_circle(self, i: int) -> None:
        """Departures of circle i for both orientations (towards every other circle, with
        both arrival orientations, and towards the goal). With `visibility` (above
        `eager_disks`), the `visible_departures` of circle i (the world's, or with a bound the
        query's unless the world's exist) and the goal's two."""
        self.made.add(i)
        self.stats["circles"] += 1
        if self.eager or not self.planner.visibility:
            self._make_circle_plain(i)
            return
        base = self.prepared.departures.get(i)  # the world's hold the query's
        if base is None:
            base = self.store.get(i)
        if base is None:
            if self.planner.batch and self.n > self.planner.batch_disks:
                cells = self.prepared.cells()
                around = cells.square(int(cells.ix[i]), int(cells.iy[i]), BATCH_RING)
                world, store = self.prepared.departures, self.store
                fresh = [j != i and j not in world and j not in store for j in around.tolist()]
                around = around[np.array(fresh, dtype=bool) & self.useful()[around]]
                if len(around) >= BATCH_MAX:  # the nearest ones
                    gap = np.hypot(self.c[around, 0] - self.cx[i], self.c[around, 1] - self.cy[i])
                    around = around[np.sort(np.argsort(gap, kind="stable")[: BATCH_MAX - 1])]
                self.batch_departures([i] + around.tolist())
            else:
                self.store[i] = self.visible_departures(i)
            base = self.store[i]
        columns, checked = base
        self.stats["edges_checked"] += checked
        goal = self._goal_departures(i)
        for orientation in (1, -1):
            cols = [col.tolist() for col in columns[orientation]]  # the world keeps arrays (less memory)
            row = goal.get(orientation)
            if row is not None:  # after departures at the same angle, as a stable sort puts it
                k = bisect.bisect_right(cols[0], row[0])
                cols = [col[:k] + [value] + col[k:] for col, value in zip(cols, row)]
            self.circles[(i, orientation)] = _Circle(*cols)
            self.stats["nodes"] += len(cols[0])

    def _near(self, i: int, reach: float) -> np.ndarray:
        """Sorted indices of the disks whose centre is within `reach` (m) of circle i's centre
        (and possibly a few more), from the cells."""
        cells = self.prepared.cells()
        return cells.square(*cells.cell(self.cx[i], self.cy[i]), int(reach / cells.h) + 1)

    def useful(self) -> np.ndarray:
        """``(n,)`` booleans: the circle has a point in the informed set (``|start - c| + |c -
        goal| - 2 R <= U`` is necessary); all True without a bound."""
        if self._useful is None:
            if self.bound is None:
                self._useful = np.ones(self.n, dtype=bool)
            else:
                lower = _focal_sum(self.c[:, 0], self.c[:, 1], self._foci()) - 2.0 * self.r
                self._useful = lower <= self.bound
        return self._useful

    def _foci(self) -> tuple[float, float, float, float]:
        """The start and the goal as ``(ax, ay, bx, by)`` (metres), the informed set's foci."""
        s, g = self.start, self.goal
        return float(s[0]), float(s[1]), float(g[0]), float(g[1])

    def _beyond_bound(self, p1: np.ndarray, p2: np.ndarray) -> np.ndarray:
        """``(K,)`` booleans: the tangent segments p1 -> p2 lie on no path from start to goal
        no longer than the bound (``|start - p1| + |p1 - p2| + |p2 - goal| > U``); all False
        without a bound."""
        if self.bound is None:
            return np.zeros(len(p1), dtype=bool)
        s, g = self.start, self.goal
        total = (
            np.hypot(p1[:, 0] - s[0], p1[:, 1] - s[1])
            + np.hypot(p2[:, 0] - p1[:, 0], p2[:, 1] - p1[:, 1])
            + np.hypot(p2[:, 0] - g[0], p2[:, 1] - g[1])
        )
        return total > self.bound

    def _exit_rows(self, ci: np.ndarray, ri: np.ndarray, reach: np.ndarray) -> dict:
        """`_exit_rows` of circles ``ci (K, 2), ri (K,)`` at reaches ``reach (K,)`` out of the
        region this search explores: the map's box, and with a bound the informed set too
        (`_ellipse_exit_rows`, its rows after the box's)."""
        exits = _exit_rows(ci, ri, reach, self.prepared.cells().box)
        if self.bound is None:
            return exits
        more = _ellipse_exit_rows(ci, ri, reach, self._foci(), self.bound)
        return {s: tuple(np.concatenate([exits[s][q], more[s][q]]) for q in range(3)) for s in (1, -1)}

    def _exit_intervals(self, centre: np.ndarray, radius: float, reach: float, pieces: dict) -> None:
        """`_exit_intervals` of one circle out of the region this search explores (as
        `_exit_rows`), appended to `pieces`."""
        _exit_intervals(centre, radius, reach, self.prepared.cells().box, pieces)
        if self.bound is not None:
            exits = _ellipse_exit_rows(centre[None, :], np.array([radius]), np.array([reach]), self._foci(), self.bound)
            for s in (1, -1):
                pieces[s][0].append(exits[s][0])
                pieces[s][1].append(exits[s][1])

    def _goal_rows(self, i: int | None = None) -> tuple:
        """The goal's tangents from the circles (`goal_rows`): rows ``2 k`` (s = +1) and ``2 k +
        1`` (s = -1) of circle k, as lists ``(valid, departure angle in [0, 2 pi), arrival angle
        in [0, 2 pi), p1, p2, length (m), blocked)``, None where not made yet. Circle i's rows
        are made on the first call naming it, with those of the circles whose centre cell is
        within `GOAL_BLOCK` cells of its own (vectorised, so that a query makes the rows of the
        area its search explores, not of every circle); ``i=None`` makes every circle's. Each
        row is the arithmetic `directed_tangents` does for circle k alone, element by element.
        `blocked`: the segment's direction from the goal is in an interval of `_cover_levels`
        of the goal (a circle of radius 0: direction = departure angle + pi / 2) whose reach
        (m) it exceeds, so a disk enters it (the segment is tangent to circle k at p1: circle k
        blocks none of its directions); or the segment is beyond the search's bound."""
        gx, gy = float(self.goal[0]), float(self.goal[1])
        cells = self.prepared.cells()
        if self._goal_cache is None:
            self._goal_levels = self._cover_levels(self.goal, 0.0, *cells.cell(gx, gy), -1)[0]
            self._goal_made = np.zeros(self.n, dtype=bool)
            self._goal_cache = tuple([None] * (2 * self.n) for _ in range(7))
        if i is None:
            ids = np.flatnonzero(~self._goal_made)
        elif self._goal_made[i]:
            return self._goal_cache
        else:
            ids = cells.square(int(cells.ix[i]), int(cells.iy[i]), GOAL_BLOCK)
            ids = ids[~self._goal_made[ids]]
        if len(ids) == 0:
            return self._goal_cache
        self._goal_made[ids] = True
        k = len(ids)
        twice = np.repeat(ids, 2)
        valid, phi1, phi2, p1, p2 = directed_tangents(
            self.c[twice],
            self.r[twice],
            np.tile([1, -1], k),
            np.tile(self.goal, (2 * k, 1)),
            np.zeros(2 * k),
            np.ones(2 * k, dtype=np.int64),
        )
        seglen = np.hypot(p2[:, 0] - p1[:, 0], p2[:, 1] - p1[:, 1])
        angle = np.mod(np.arctan2(p1[:, 1] - gy, p1[:, 0] - gx) - 0.5 * math.pi, TWO_PI)
        far = np.hypot(p1[:, 0] - gx, p1[:, 1] - gy)
        blocked = self._beyond_bound(p1, p2)
        for level_reach, merged in self._goal_levels:
            sel = np.flatnonzero(valid & (far > level_reach) & ~blocked)
            if len(sel):
                starts, ends = merged[1]
                blocked[sel] = _inside(starts, ends, angle[sel])
        rows = (2 * twice + np.tile([0, 1], k)).tolist()
        made = (
            valid.tolist(),
            np.mod(phi1, TWO_PI).tolist(),
            np.mod(phi2, TWO_PI).tolist(),
            p1.tolist(),
            p2.tolist(),
            seglen.tolist(),
            blocked.tolist(),
        )
        for column, values in zip(self._goal_cache, made):
            for row, value in zip(rows, values):
                column[row] = value
        return self._goal_cache

    def _goal_departures(self, i: int) -> dict:
        """The departures of circle i towards the goal (one per orientation, if its point is
        free of the disks circle i enters and the segment of every disk, through the grid),
        as `_Circle` rows."""
        if self.planner.goal_rows:
            return self._goal_departures_rows(i)
        ci, ri = self.c[i], float(self.r[i])
        valid, phi1, phi2, p1, p2 = directed_tangents(
            ci, ri, np.array([1, -1]), np.tile(self.goal, (2, 1)), np.zeros(2), np.array([1, 1])
        )
        seglen = np.hypot(p2[:, 0] - p1[:, 0], p2[:, 1] - p1[:, 1]).tolist()
        angles, arrive = np.mod(phi1, TWO_PI).tolist(), np.mod(phi2, TWO_PI).tolist()
        p1l, p2l = p1.tolist(), p2.tolist()
        nb = self.neighbours(i)[0].tolist()
        out = {}
        for row, ok in enumerate(valid.tolist()):
            if not ok:
                continue
            (x1, y1), (x2, y2) = p1l[row], p2l[row]
            inside = self._inside_any(x1, y1, nb)  # departures inside a disk circle i enters are dropped
            if inside or not self.segment_free((x1, y1), (x2, y2), (i,)):
                continue
            out[1 if row == 0 else -1] = (angles[row], -1, 1, x1, y1, x2, y2, arrive[row], seglen[row], True)
        return out

    def _inside_any(self, x: float, y: float, disks) -> bool:
        """Whether ``(x, y)`` lies strictly inside one of `disks` (indices), shrunk by TOL."""
        cx, cy, rl = self.cx, self.cy, self.rl
        for k in disks:
            dx, dy, limit = x - cx[k], y - cy[k], rl[k] - TOL
            if dx * dx + dy * dy < limit * limit:
                return True
        return False

    def _goal_departures_rows(self, i: int) -> dict:
        """`_goal_departures` from `_goal_rows`: the same rows."""
        valid, angles, arrive, p1l, p2l, seglen, blocked = self._goal_rows(i)
        nb = self.neighbours(i)[0].tolist()
        out = {}
        for row in (2 * i, 2 * i + 1):
            if not valid[row]:
                continue
            (x1, y1), (x2, y2) = p1l[row], p2l[row]
            inside = self._inside_any(x1, y1, nb)  # departures inside a disk circle i enters are dropped
            if inside or blocked[row] or not self.segment_free((x1, y1), (x2, y2), (i,)):
                continue
            out[1 if row == 2 * i else -1] = (angles[row], -1, 1, x1, y1, x2, y2, arrive[row], seglen[row], True)
        return out

    def visible_departures(self, i: int):
        """The departures of circle i towards the circles that can be visible from it (query
        independent, kept for the world; with a bound, those within the query's informed set,
        kept for the query): per orientation the `_Circle` columns as arrays, sorted by angle,
        and the number of segments tested.

        Rings of cells around circle i give blockers whose blocked tangent-ray intervals
        (`_blocked_intervals`) accumulate into levels ``(reach, intervals)``: a segment
        arriving farther than `reach` from the centre and departing at an angle in the
        intervals is blocked. Once the intervals cover every angle (both orientations), only
        circles nearer than the last reach plus the largest radius are targets, and their
        segments are tested exactly against every disk of that neighbourhood. Otherwise (the
        edge of the map), every circle is a target and the survivors are tested as without
        `visibility` (near disks now, long segments through the grid when popped)."""
        c, r = self.c, self.r
        ci, ri = c[i], float(r[i])
        cells = self.prepared.cells()
        ix, iy = cells.cell(self.cx[i], self.cy[i])

        def no_blockers() -> dict | None:  # each blocker's intervals, for the envelope
            return {s: ([], [], []) for s in (1, -1)} if self.planner.envelope else None

        blockers = no_blockers()
        coarse = self.planner.coarse_levels
        levels, covered, reach = self._cover_levels(ci, ri, ix, iy, i, blockers, coarse)
        if coarse and not covered:  # its untested departures depend on the usual levels
            blockers = no_blockers()
            levels, covered, reach = self._cover_levels(ci, ri, ix, iy, i, blockers)
        if covered:
            near = self._near(i, reach + COVER_MARGIN + self.rmax)
        else:
            near = np.arange(self.n)
        cand = near[(near != i) & self.useful()[near]]
        k = len(cand)
        tc = np.tile(c[cand], (4, 1))
        tr = np.tile(r[cand], 4)
        target = np.tile(cand, 4)
        s1 = np.repeat([1, 1, -1, -1], k)
        s2 = np.repeat([1, -1, 1, -1], k)
        valid, phi1, phi2, p1, p2 = directed_tangents(ci, ri, s1, tc, tr, s2)
        valid &= ~self._beyond_bound(p1, p2)
        nb = self.neighbours(i)[0]
        if len(nb):
            # departures inside a disk that circle i enters are dropped
            dx = p1[:, 0, None] - self.c[nb, 0][None, :]
            dy = p1[:, 1, None] - self.c[nb, 1][None, :]
            limit = self.r[nb] - TOL
            valid &= ~(dx * dx + dy * dy < (limit * limit)[None, :]).any(axis=1)
        rows = np.flatnonzero(valid)
        angle = np.mod(phi1[rows], TWO_PI)
        far = np.hypot(p2[rows, 0] - ci[0], p2[rows, 1] - ci[1])
        blocked = np.zeros(len(rows), dtype=bool)
        for level_reach, merged in levels:
            beyond = far > level_reach
            for orientation in (1, -1):
                sel = np.flatnonzero(beyond & (s1[rows] == orientation) & ~blocked)
                if len(sel):
                    starts, ends = merged[orientation]
                    blocked[sel] = _inside(starts, ends, angle[sel])
        if covered and blockers is not None:
            parts = [[np.concatenate(column) if column else np.zeros(0) for column in blockers[s]] for s in (1, -1)]
            group = np.repeat([0, 1], [len(parts[0][0]), len(parts[1][0])])
            a, b, v = (np.concatenate([parts[0][q], parts[1][q]]) for q in range(3))
            env = _envelope(a, b, v, 2, group=group)
            sel = np.flatnonzero(~blocked)
            blocked[sel] = _envelope_blocks(env, (s1[rows[sel]] < 0).astype(np.int64), angle[sel], far[sel])
        rows = rows[~blocked]
        p1, p2 = p1[rows], p2[rows]
        if covered:
            # exactly, against every disk of the neighbourhood whose bounding box meets the
            # bounding box of the segments of one sector of directions from the centre
            free = _segments_free_sectors(ci, p1, p2, c[near], r[near])
            verified = np.ones(len(rows), dtype=bool)
        else:
            rel = c - ci
            local = np.flatnonzero(np.hypot(rel[:, 0], rel[:, 1]) - r < ri + self.reach)
            free = _segments_free(p1, p2, c[local], r[local] - TOL)
            verified = np.hypot(p2[:, 0] - ci[0], p2[:, 1] - ci[1]) <= ri + self.reach
        keep = np.flatnonzero(free)
        rows, p1, p2, verified = rows[keep], p1[keep], p2[keep], verified[keep]
        angles = np.mod(phi1[rows], TWO_PI)
        arrive = np.mod(phi2[rows], TWO_PI)
        seglen = np.hypot(p2[:, 0] - p1[:, 0], p2[:, 1] - p1[:, 1])
        columns = {}
        for orientation in (1, -1):
            part = np.flatnonzero(s1[rows] == orientation)
            order = part[np.argsort(angles[part], kind="stable")]
            columns[orientation] = (
                angles[order],
                target[rows[order]],
                s2[rows[order]],
                p1[order, 0],
                p1[order, 1],
                p2[order, 0],
                p2[order, 1],
                arrive[order],
                seglen[order],
                verified[order],
            )
        return columns, len(rows) + int(blocked.sum())

    def batch_departures(self, ids: list) -> None:
        """`visible_departures` of the circles `ids` at once, kept in `store`: vectorised
        over the circles, every level of `_cover_levels` for all of them together. A circle
        whose levels do not cover every angle (or not with `JOIN_MARGIN` to spare) gets
        `visible_departures` of its own. The departures of a covered circle are every tangent
        segment that leaves it outside the disks it enters and enters no disk, in
        `visible_departures`' order: the same."""
        prepared, cells = self.prepared, self.prepared.cells()
        c, r = self.c, self.r
        ids_a = np.asarray(ids, dtype=np.int64)
        k = len(ids_a)
        ci, ri = c[ids_a], r[ids_a]
        ix, iy = cells.ix[ids_a], cells.iy[ids_a]
        top = np.maximum.reduce([ix, cells.nx - 1 - ix, iy, cells.ny - 1 - iy, np.zeros(k, dtype=np.int64)])
        reach = np.zeros(k)
        merged = (np.zeros(0), np.zeros(0), np.zeros(0, dtype=np.int64))
        levels: list = []  # (slots active, reach per group, starts, ends, group)
        own: list = []  # each blocker's pieces (starts, ends, group, distance) for `_envelope`
        active = np.arange(k)
        covered = np.zeros(k, dtype=bool)
        m = 0
        while len(active):
            last = m if m < 6 else int(COVER_GROWTH * m)
            slot, disk = cells.blocks(ix[active], iy[active], m, last)
            slot = active[slot]
            keep = disk != ids_a[slot]
            slot, disk = slot[keep], disk[keep]
            m = last + 1
            pieces, distance = _blocked_rows(ci[slot], ri[slot], c[disk], r[disk])
            if len(slot):
                np.maximum.at(reach, slot, distance)
            exits = self._exit_rows(ci[active], ri[active], reach[active])
            starts, ends, group = [merged[0]], [merged[1]], [merged[2]]
            for s, odd in ((1, 0), (-1, 1)):
                a, b, who = pieces[s]
                g = 2 * slot[who] + odd
                if self.planner.envelope:
                    own.append((a, b, g, distance[who]))
                starts.append(a + GROUP * g)
                ends.append(b + GROUP * g)
                group.append(g)
                a, b, who = exits[s]
                g = 2 * active[who] + odd
                starts.append(a + GROUP * g)
                ends.append(b + GROUP * g)
                group.append(g)
            merged = _merge_groups(np.concatenate(starts), np.concatenate(ends), np.concatenate(group))
            levels.append((np.repeat(reach + COVER_MARGIN, 2), *merged))
            full = _full_groups(merged[0], merged[1], merged[2], 2 * k).reshape(k, 2).all(axis=1)
            covered |= full
            done = covered[active] | (top[active] < m)
            if done.any():
                live = ~np.isin(merged[2] // 2, active[done])
                merged = (merged[0][live], merged[1][live], merged[2][live])
            active = active[~done]
        for slot in np.flatnonzero(~covered).tolist():
            self.store[ids[slot]] = self.visible_departures(ids[slot])
        done_slots = np.flatnonzero(covered)
        if len(done_slots) == 0:
            return
        points, value = _reach_steps(levels, 2 * k)
        env = None
        if self.planner.envelope and own:
            a, b, g, v = (np.concatenate([part[q] for part in own]) for q in range(4))
            env = _envelope(a, b, v, 2 * k, group=g)
        bins = _reach_bins(points, value, 2 * k)
        # candidates: the disks within the last reach of each covered circle, by index
        far_reach = reach[done_slots] + COVER_MARGIN
        if self.planner.angular_reach and env is not None:
            far_reach = np.minimum(far_reach, _angular_reach(bins, env, 2 * k)[done_slots])
        span = np.floor((far_reach + self.rmax) / cells.h).astype(np.int64) + 1
        slot, disk = cells.blocks(ix[done_slots], iy[done_slots], 0, span)
        slot = done_slots[slot]
        order = np.argsort(slot * self.n + disk, kind="stable")
        slot, disk = slot[order], disk[order]
        keep = disk != ids_a[slot]
        slot, disk = slot[keep], disk[keep]
        near_slots, near_disks = slot, disk  # blockers of the exact test: every disk near
        if self.bound is not None:
            keep = self.useful()[disk]
            slot, disk = slot[keep], disk[keep]
        if self.planner.reach_windows:
            ahead = _window_reach(ci[slot], ri[slot], c[disk], r[disk], 2 * slot, bins)
            pick = np.flatnonzero(ahead.any(axis=0))
            slot, disk, ahead = slot[pick], disk[pick], ahead[:, pick]
        bases = (GROUP * (2 * slot), GROUP * (2 * slot + 1))
        near = _within_reach_rows(ci[slot], ri[slot], c[disk], r[disk], *bases, points, value, env, 2 * slot)
        if self.planner.reach_windows:
            near &= np.repeat(ahead, 2, axis=0)  # blocks (+,+), (+,-) leave with s1 = +1
        block, pair = np.nonzero(near)
        # rows in visible_departures' order: circle, then block (s1, s2), then target index
        order = np.lexsort((pair, block, slot[pair]))
        block, pair = block[order], pair[order]
        rslot, target = slot[pair], disk[pair]
        s1 = np.where(block < 2, 1, -1)
        s2 = np.where(block % 2 == 0, 1, -1)
        valid, phi1, phi2, p1, p2 = directed_tangents(ci[rslot], ri[rslot], s1, c[target], r[target], s2)
        valid &= ~self._beyond_bound(p1, p2)
        # departures inside a disk that their circle enters are dropped
        nbs = [self.neighbours(int(ids_a[j]))[0] for j in range(k)]
        count = np.array([len(nb) for nb in nbs])
        if count.sum():
            flat = np.concatenate(nbs)
            first = np.cumsum(count) - count
            many = count[rslot]
            row = np.repeat(np.arange(len(rslot)), many)
            which = flat[np.repeat(first[rslot], many) + np.arange(len(row)) - np.repeat(np.cumsum(many) - many, many)]
            dx = p1[row, 0] - c[which, 0]
            dy = p1[row, 1] - c[which, 1]
            limit = r[which] - TOL
            valid[row[dx * dx + dy * dy < limit * limit]] = False
        rows = np.flatnonzero(valid)
        free = _segments_free_cells(prepared.cover(), p1[rows], p2[rows], c, r)
        if free is None:  # per circle, against its neighbourhood
            free = np.ones(len(rows), dtype=bool)
            for j in np.unique(rslot[rows]).tolist():
                mine = np.flatnonzero(rslot[rows] == j)
                local = near_disks[near_slots == j]
                free[mine] = _segments_free_sectors(ci[j], p1[rows[mine]], p2[rows[mine]], c[local], r[local])
        tested = np.bincount(rslot[rows], minlength=k)
        rows = rows[free]
        rslot, s1r = rslot[rows], s1[rows]
        angles = np.mod(phi1[rows], TWO_PI)
        arrive = np.mod(phi2[rows], TWO_PI)
        q1, q2 = p1[rows], p2[rows]
        seglen = np.hypot(q2[:, 0] - q1[:, 0], q2[:, 1] - q1[:, 1])
        # per circle and orientation, by angle (stable: ties keep the row order)
        order = np.lexsort((angles, -s1r, rslot))
        key = 2 * rslot[order] + (s1r[order] < 0)
        bounds = np.searchsorted(key, np.arange(2 * k + 1))
        cols = (angles, target[rows], s2[rows], q1[:, 0], q1[:, 1], q2[:, 0], q2[:, 1], arrive, seglen)
        cols = tuple(col[order] for col in cols)
        for j in done_slots.tolist():
            columns = {}
            for orientation, odd in ((1, 0), (-1, 1)):
                a, b = bounds[2 * j + odd], bounds[2 * j + odd + 1]
                columns[orientation] = tuple(col[a:b] for col in cols) + (np.ones(b - a, dtype=bool),)
            self.store[ids[j]] = (columns, int(tested[j]))

    def _cover_levels(
        self,
        centre: np.ndarray,
        radius: float,
        ix: int,
        iy: int,
        exclude: int,
        blockers: dict | None = None,
        coarse: bool = False,
    ):
        """Levels ``(reach, {s: intervals})`` of blocked tangent-ray departure angles of the
        circle ``(centre, radius)`` (a point for radius 0) in cell ``(ix, iy)``, from rings of
        cells around it (disk `exclude` left out), until the intervals cover every angle for
        both orientations or the rings hold no more disks. Returns the levels, whether they
        cover every angle, and the last reach (m). `blockers` (``{s: (starts, ends, values)}``
        of lists): each blocker's own intervals are appended to it, with their distances
        (`_blocked_intervals`). `coarse`: the rings in the steps of `COARSE_RINGS`. With a
        bound, the outside of the informed set blocks too (`_ellipse_exit_rows`), so "covered"
        and the reach are the query's."""
        c, r = self.c, self.r
        cells = self.prepared.cells()
        top = cells.max_ring(ix, iy)
        merged = {s: (np.zeros(0), np.zeros(0)) for s in (1, -1)}
        levels: list = []
        reach = 0.0
        covered = False
        m = 0
        while m <= top and not covered:
            # the rings m .. last in one batch, then one level
            if coarse:
                last = min(top, m if m < 2 else int(COARSE_RINGS * m))
            else:
                last = min(top, m if m < 6 else int(COVER_GROWTH * m))
            ring = cells.rings(ix, iy, m, last)
            m = last + 1
            if exclude >= 0:
                ring = ring[ring != exclude]
            if len(ring) == 0:
                continue
            pieces: dict[int, tuple[list, list]] = {s: ([merged[s][0]], [merged[s][1]]) for s in (1, -1)}
            reach = max(reach, _blocked_intervals(centre, radius, c[ring], r[ring], pieces, blockers))
            self._exit_intervals(centre, radius, reach, pieces)
            merged = {s: _merge(*pieces[s]) for s in (1, -1)}
            levels.append((reach + COVER_MARGIN, merged))
            covered = all(_full(*merged[s]) for s in (1, -1))
        return levels, covered, reach

    def _make_circle_plain(self, i: int) -> None:
        """`make_circle` towards every circle (small maps, or `visibility` off)."""
        ci, ri = self.c[i], float(self.r[i])
        # combinations (s1, s2) = (+,+), (+,-), (-,+), (-,-) over every circle (circle i
        # itself gives no tangent: coincident centre), then the goal (a point) once per s1
        tc, tr, target, s1, s2 = self._targets()
        valid, phi1, phi2, p1, p2 = directed_tangents(ci, ri, s1, tc, tr, s2)
        nb = self.neighbours(i)[0]
        rel = self.c - ci
        dist = np.hypot(rel[:, 0], rel[:, 1])  # centre distances (the world keeps only `nb`)
        if len(nb):
            # departures inside a disk that circle i enters are dropped
            dx = p1[:, 0, None] - self.c[nb, 0][None, :]
            dy = p1[:, 1, None] - self.c[nb, 1][None, :]
            limit = self.r[nb] - TOL
            valid &= ~(dx * dx + dy * dy < (limit * limit)[None, :]).any(axis=1)
        rows = np.flatnonzero(valid)
        p1, p2 = p1[rows], p2[rows]
        # eager blocking test against the disks near circle i (all disks on small maps)
        local = np.arange(self.n) if self.eager else np.flatnonzero(dist - self.r < ri + self.reach)
        free = _segments_free(p1, p2, self.c[local], self.r[local] - TOL)
        self.stats["edges_checked"] += len(rows)
        if self.eager:
            verified = np.ones(len(rows), dtype=bool)
        else:
            verified = np.hypot(p2[:, 0] - ci[0], p2[:, 1] - ci[1]) <= ri + self.reach
        keep = np.flatnonzero(free)
        rows, p1, p2, verified = rows[keep], p1[keep], p2[keep], verified[keep]
        angles = np.mod(phi1[rows], TWO_PI)
        arrive = np.mod(phi2[rows], TWO_PI)
        seglen = np.hypot(p2[:, 0] - p1[:, 0], p2[:, 1] - p1[:, 1])
        for orientation in (1, -1):
            part = np.flatnonzero(s1[rows] == orientation)
            order = part[np.argsort(angles[part], kind="stable")]
            self.circles[(i, orientation)] = _Circle(
                angles=angles[order].tolist(),
                target=target[rows[order]].tolist(),
                s2=s2[rows[order]].tolist(),
                x1=p1[order, 0].tolist(),
                y1=p1[order, 1].tolist(),
                x2=p2[order, 0].tolist(),
                y2=p2[order, 1].tolist(),
                phi2=arrive[order].tolist(),
                length=seglen[order].tolist(),
                verified=verified[order].tolist(),
            )
            self.stats["nodes"] += len(order)

    def _targets(self):
        """The tangent targets of any circle, built once: centres, radii, index (-1 for the
        goal), leaving and arriving orientations."""
        if self._target_arrays is None:
            n = self.n
            self._target_arrays = (
                np.concatenate([np.tile(self.c, (4, 1)), np.tile(self.goal, (2, 1))]),
                np.concatenate([np.tile(self.r, 4), [0.0, 0.0]]),
                np.concatenate([np.tile(np.arange(n), 4), [-1, -1]]),
                np.concatenate([np.repeat([1, 1, -1, -1], n), [1, -1]]),
                np.concatenate([np.repeat([1, -1, 1, -1], n), [1, 1]]),
            )
        return self._target_arrays

    # ----------------------------------------------------------------- search

    def run(self) -> Plan:
        """The straight line if it is free, else A*. Once the forward search has made
        `REVERSE_AFTER` pops, a search from the goal back to the start advances by one pop
        every `REVERSE_EVERY` forward pops: an enclosed goal is then proved unreachable after
        exhausting its small pocket rather than everything reachable from the start."""
        start, goal = self.start, self.goal
        if self.n == 0 or self.segment_free(start, goal, ()):
            length = float(math.hypot(*(goal - start)))
            return Plan(
                status=PlanStatus.SOLVED,
                waypoints=np.array([start, goal]),
                length=length,
                pieces=(Segment(start, goal),),
                stats=self.stats,
            )
        forward = self.steps()
        backward = None
        backward_search = None
        pops = 0
        while True:
            try:
                next(forward)
            except StopIteration as stop:
                return stop.value
            pops += 1
            if pops == REVERSE_AFTER and self.bound is None:  # a bound comes with a path
                backward_search = _Search(self.planner, self.problem, shared=self)
                backward_search.stats = self.stats  # one set of counters
                backward = backward_search.steps()
            if backward is not None and pops % REVERSE_EVERY == 0:
                try:
                    next(backward)
                except StopIteration as stop:
                    if stop.value.status is PlanStatus.NO_PATH:
                        return Plan.failed(PlanStatus.NO_PATH, "the start is not reachable from the goal", **self.stats)
                    backward = None  # the goal reaches the start: let the forward search finish

    def steps(self):
        """A* from `start` to `goal`, one pop per `yield`; returns the `Plan`."""
        start, goal = self.start, self.goal
        gx, gy = float(goal[0]), float(goal[1])
        heap: list = []
        counter = 0
        # arrivals from the start: entries (f, seq, g, kind, payload, record)
        orient = np.repeat([1, -1], self.n)
        valid, _, phi2, _, p2 = directed_tangents(start, 0.0, 1, np.tile(self.c, (2, 1)), np.tile(self.r, 2), orient)
        sx, sy = float(start[0]), float(start[1])
        rows = np.flatnonzero(valid)
        if not self.eager and self.planner.visibility:
            # drop the segments whose direction a nearer disk blocks (`_cover_levels` of the
            # start as a circle of radius 0: direction = departure angle + pi / 2)
            cells = self.prepared.cells()
            levels, _covered, _reach = self._cover_levels(start, 0.0, *cells.cell(sx, sy), -1)
            ends = p2[rows]
            angle = np.mod(np.arctan2(ends[:, 1] - sy, ends[:, 0] - sx) - 0.5 * math.pi, TWO_PI)
            far = np.hypot(ends[:, 0] - sx, ends[:, 1] - sy)
            blocked = np.zeros(len(rows), dtype=bool)
            for level_reach, merged in levels:
                sel = np.flatnonzero((far > level_reach) & ~blocked)
                if len(sel):
                    starts, ends = merged[1]
                    blocked[sel] = _inside(starts, ends, angle[sel])
            rows = rows[~blocked]
        rows = rows[~self._beyond_bound(np.tile(start, (len(rows), 1)), p2[rows])]
        # eager blocking test against the disks near the start (all disks on small maps)
        if self.eager:
            local = np.arange(self.n)
        else:
            local = np.flatnonzero(np.hypot(*(self.c - start).T) - self.r < self.reach)
        ends = p2[rows]
        free = _segments_free(np.repeat(start[None, :], len(rows), axis=0), ends, self.c[local], self.r[local] - TOL)
        self.stats["edges_checked"] += len(rows)
        if self.eager:
            verified = np.ones(len(rows), dtype=bool)
        else:
            verified = np.hypot(ends[:, 0] - sx, ends[:, 1] - sy) <= self.reach
        rows, verified = rows[free].tolist(), verified[free].tolist()
        phi2 = np.mod(phi2, TWO_PI).tolist()
        p2l = p2.tolist()
        for row, checked in zip(rows, verified):
            x2, y2 = p2l[row]
            g = math.hypot(x2 - sx, y2 - sy)
            f = g + math.hypot(x2 - gx, y2 - gy)
            j, s2 = row % self.n, (1 if row < self.n else -1)
            payload = (j, s2, phi2[row], (x2, y2), (sx, sy), -1, checked)
            heap.append((f, counter, g, 0, payload, None))
            counter += 1
            self.stats["nodes"] += 1
        heapq.heapify(heap)
        best: dict[tuple[int, int, int], float] = {}
        closed: set[tuple[int, int, int]] = set()
        pop, push = heapq.heappop, heapq.heappush
        while heap:
            yield
            f, _, g, kind, payload, record = pop(heap)
            if kind == 1:  # departure (i, s, k)
                key = payload
                if key in closed:
                    continue
                closed.add(key)
                self.stats["expanded"] += 1
                i, s, k = key
                circle = self.circles[(i, s)]
                m = len(circle.angles)
                if m > 1:
                    k2 = (k + 1) % m if s > 0 else (k - 1) % m
                    a, b = circle.angles[k], circle.angles[k2]
                    sweep = (b - a) % TWO_PI if s > 0 else (a - b) % TWO_PI
                    lo = a if s > 0 else b
                    key2 = (i, s, k2)
                    g2 = g + self.rl[i] * sweep
                    if key2 not in closed and g2 < best.get(key2, math.inf) and self.arc_clear(i, lo, sweep):
                        best[key2] = g2
                        x, y = circle.x1[k2], circle.y1[k2]
                        counter += 1
                        push(
                            heap,
                            (g2 + math.hypot(x - gx, y - gy), counter, g2, 1, key2, (record, ("arc", i, a, s * sweep))),
                        )
                x1, y1 = circle.x1[k], circle.y1[k]
                x2, y2 = circle.x2[k], circle.y2[k]
                g2 = g + circle.length[k]
                j = circle.target[k]
                counter += 1
                if j < 0:
                    push(heap, (g2, counter, g2, 2, ((x1, y1), i, circle.verified[k]), record))
                else:
                    payload2 = (j, circle.s2[k], circle.phi2[k], (x2, y2), (x1, y1), i, circle.verified[k])
                    push(heap, (g2 + math.hypot(x2 - gx, y2 - gy), counter, g2, 0, payload2, record))
                    self.stats["nodes"] += 1
            elif kind == 0:  # arrival on circle j
                j, s2, phi2, p2, p1, i, verified = payload
                self.stats["expanded"] += 1
                if not self.point_free(j, p2[0], p2[1]):
                    continue
                skip = (j,) if i < 0 else (i, j)
                if not verified and not self.segment_free(p1, p2, skip):
                    continue
                if j not in self.made:
                    self.make_circle(j)
                circle = self.circles[(j, s2)]
                angles = circle.angles
                m = len(angles)
                if m == 0:
                    continue
                if s2 > 0:
                    k = bisect.bisect_left(angles, phi2 - ANGLE_EPS) % m
                    sweep = (angles[k] - phi2) % TWO_PI
                    if sweep > TWO_PI - ANGLE_EPS:
                        sweep = 0.0
                    lo = phi2
                else:
                    k = (bisect.bisect_right(angles, phi2 + ANGLE_EPS) - 1) % m
                    sweep = (phi2 - angles[k]) % TWO_PI
                    if sweep > TWO_PI - ANGLE_EPS:
                        sweep = 0.0
                    lo = angles[k]
                key2 = (j, s2, k)
                g2 = g + self.rl[j] * sweep
                if key2 in closed or g2 >= best.get(key2, math.inf) or not self.arc_clear(j, lo, sweep):
                    continue
                best[key2] = g2
                x, y = circle.x1[k], circle.y1[k]
                counter += 1
                rec = ((record, ("seg", p1, p2)), ("arc", j, phi2, s2 * sweep))
                push(heap, (g2 + math.hypot(x - gx, y - gy), counter, g2, 1, key2, rec))
            else:  # goal candidate
                p1, i, verified = payload
                self.stats["expanded"] += 1
                if not verified and not self.segment_free(p1, (gx, gy), (i,)):
                    continue
                record = (record, ("seg", p1, (gx, gy)))
                return self.finish(record, g)
        return Plan.failed(PlanStatus.NO_PATH, "the goal is not reachable from the start", **self.stats)

    # ----------------------------------------------------------------- output

    def finish(self, record, length: float) -> Plan:
        pieces, disks = record_pieces(record, self.c, lambda i: self.rl[i])
        if not pieces:
            pieces.append(Segment(self.start, self.goal))
            disks.append(None)
        points = [self.start]
        for piece, disk in zip(pieces, disks):
            if isinstance(piece, Segment):
                points.append(piece.b)
            else:
                points.extend(self.circumscribe(piece, disk))
        points[-1] = self.goal
        waypoints = _dedupe(np.array(points))
        exact = float(sum(p.length for p in pieces))
        return Plan(
            status=PlanStatus.SOLVED,
            waypoints=waypoints,
            length=exact,
            pieces=tuple(pieces),
            stats=self.stats,
        )

    def circumscribe(self, arc: Arc, i: int) -> list:
        """Polyline points replacing `arc` (without its start point, with its end point): every
        piece tangent to the circle at the angles ``psi``, with corners at radius
        ``R / cos(delta / 2)``; refined where a piece would enter a neighbouring disk."""
        step = self.planner.max_arc_step
        pieces = max(1, math.ceil(abs(arc.sweep) / step - 1e-9))
        psi = [arc.start_angle + arc.sweep * t / pieces for t in range(pieces + 1)]
        centre, radius = arc.centre, arc.radius
        reach = radius / math.cos(min(step, abs(arc.sweep)) / 2) + TOL
        d = np.hypot(*(self.c - centre).T)
        near = np.flatnonzero((d < reach + self.r) & (np.arange(self.n) != i))
        points = _tangent_polygon(centre, radius, psi)
        if len(near) == 0:
            return points[1:]
        nc, nr = self.c[near], self.r[near]
        lo, hi = min(psi[0], psi[-1]), max(psi[0], psi[-1])
        # the polygon may come as close to a neighbour as half-way from the arc's own gap to
        # it (an arc may pass up to TOL inside a disk that overlaps its circle by less) to -TOL
        own = arc_points_distance(centre, radius, arc.start_angle, arc.sweep, nc) - nr
        limits = np.minimum(-0.5 * TOL, 0.5 * (own - TOL))[None, :]
        for _ in range(60):
            poly = np.array(points)
            gaps = segments_points_distance(poly[:-1], poly[1:], nc) - nr[None, :]
            bad = np.argwhere(gaps < limits)
            if len(bad) == 0:
                return points[1:]
            if len(psi) > 100_000:
                break  # refinement cannot help: report it rather than grow without end
            new = set()
            for seg, disk in bad.tolist():
                # polyline segment `seg` lies on the tangent at psi[seg]
                rel = nc[disk] - centre
                beta = math.atan2(rel[1], rel[0])
                beta = lo + (beta - lo) % TWO_PI
                if lo < beta < hi and min(abs(beta - p) for p in psi) > 1e-12:
                    new.add(beta)
                    continue
                if seg > 0:
                    new.add(0.5 * (psi[seg - 1] + psi[seg]))
                if seg < len(psi) - 1:
                    new.add(0.5 * (psi[seg] + psi[seg + 1]))
            psi = sorted(set(psi) | new, reverse=arc.sweep < 0)
            points = _tangent_polygon(centre, radius, psi)
        raise RuntimeError("circumscribed polygon could not be kept outside the neighbouring disks")


SECTORS = 16
"""Sectors of directions by which a circle's candidate segments are grouped for the exact test."""
COVER_MARGIN = 1e-6
"""Metres added to a level's reach: a segment must arrive this much farther to be dropped."""
COVER_ANGLE = 1e-7
"""Radians by which every blocked interval of departure angles is shrunk at both ends (far
above the rounding of ``arccos`` near +-1)."""


def _blocked_intervals(
    ci: np.ndarray, ri: float, c: np.ndarray, r: np.ndarray, pieces: dict, blockers: dict | None = None
) -> float:
    """Append to ``pieces[s] = (starts, ends)`` the open intervals of departure angles
    ``theta`` on circle ``(ci, ri)`` whose tangent ray (orientation s: from
    ``ci + ri u(theta)`` along ``u(theta + s pi / 2)``) enters a disk ``c (K, 2), r (K,)``
    by a margin: the foot of the disk's centre on the ray lies on it (or the departure point
    itself is inside) and is closer to the centre than ``R - TOL`` minus the margin. Angles
    are in ``[0, 2 pi)``; an interval across 0 is split into two pieces reaching 1 radian
    past the ends. Returns the largest distance (m) from ``ci`` of such a blocking point
    (``d + R``), 0 if none. `blockers` (``{s: (starts, ends, values)}`` of lists): the
    same pieces are appended to it, each with the distance (m) from ``ci`` within which it
    blocks the ray (``d + R`` for a foot, ``ri`` where the departure point itself is inside)."""
    blocking = _TangentBlocking.of(ci, ri, c, r)
    foot, start = blocking.foot, blocking.start
    if not (foot.any() or start.any()):
        return 0.0
    if blockers is not None:
        values = np.concatenate([(blocking.d + blocking.rho)[foot], np.full(int(start.sum()), float(ri))])
    for s in (1, -1):
        a, b, wrap = _wrapped(*blocking.interval(s))
        starts, ends = pieces[s]
        starts.append(a)
        ends.append(b)
        if blockers is not None:
            starts, ends, held = blockers[s]
            starts.append(a)
            ends.append(b)
            held.append(np.concatenate([values, values[wrap]]))
    return float(np.max(np.concatenate([(blocking.d + blocking.rho)[foot], np.full(int(start.any()), ri)])))


class _TangentBlocking(NamedTuple):
    """Where the tangent rays of circle ``(ci, ri)`` enter disks ``c (K, 2), r (K,)`` (see
    `_blocked_intervals`), per disk: its distance `d` and bearing `beta` from ``ci``, its
    radius less the margins `rho`, and the relative angles ``psi = theta - beta`` blocked:
    ``(lo, hi)`` where the foot of the centre on the ray is inside (`foot`), ``|psi| < half``
    where the departure point itself is (`start`). Radians, metres."""

    d: np.ndarray
    beta: np.ndarray
    rho: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    half: np.ndarray
    foot: np.ndarray
    start: np.ndarray

    @classmethod
    def of(cls, ci: np.ndarray, ri, c: np.ndarray, r: np.ndarray) -> _TangentBlocking:
        rel = c - ci
        d = np.hypot(rel[:, 0], rel[:, 1])
        beta = np.arctan2(rel[:, 1], rel[:, 0])
        rho = r - TOL - (1e-6 + 1e-8 * d)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            lo_c = (ri + rho) / d  # relative angle psi = theta - beta: cos(psi) in (lo_c', hi_c')
            hi_c = (ri - rho) / d
            inside_c = (ri * ri + d * d - rho * rho) / (2.0 * ri * d)
        ok = (rho > 0.0) & (d > 0.0)
        foot = ok & (hi_c < 1.0) & (lo_c > -1.0)
        lo = np.arccos(np.clip(np.where(foot, lo_c, 1.0), -1.0, 1.0)) + COVER_ANGLE
        hi = np.arccos(np.clip(np.where(foot, hi_c, 1.0), -1.0, 1.0)) - COVER_ANGLE
        foot &= hi > lo
        start = ok & (ri > 0.0) & (inside_c < 1.0)
        half = np.arccos(np.clip(np.where(start, inside_c, 1.0), -1.0, 1.0)) - COVER_ANGLE
        start &= half > 0.0
        return cls(d, beta, rho, lo, hi, half, foot, start)

    def interval(self, s: int) -> tuple[np.ndarray, np.ndarray]:
        """The blocked departure angles of orientation `s`, ``(a, b)``, the foot intervals then
        the start ones (s = -1: psi in [0, pi]; s = +1: psi in [-pi, 0]; the start: |psi| < half)."""
        beta, foot, start = self.beta, self.foot, self.start
        a = np.concatenate([(beta - self.hi if s > 0 else beta + self.lo)[foot], (beta - self.half)[start]])
        b = np.concatenate([(beta - self.lo if s > 0 else beta + self.hi)[foot], (beta + self.half)[start]])
        return a, b


def _wrapped(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Intervals ``(a, b)`` (radians) moved so that each start is in ``[0, 2 pi)``; one that
    ends past ``2 pi`` is split into two pieces reaching 1 radian past the ends. Returns
    ``(starts, ends, wrap)``: the pieces (the moved intervals first, then the second pieces of
    those that wrap) and which intervals wrap."""
    shift = np.floor(a / TWO_PI) * TWO_PI
    a, b = a - shift, b - shift
    wrap = b > TWO_PI
    starts = np.concatenate([a, np.full(int(wrap.sum()), -1.0)])
    ends = np.concatenate([np.where(wrap, TWO_PI + 1.0, b), b[wrap] - TWO_PI])
    return starts, ends, wrap


def _exit_intervals(ci: np.ndarray, ri: float, reach: float, box: tuple, pieces: dict) -> None:
    """Append to `pieces` (as `_blocked_intervals`) the departure angles whose tangent ray
    is outside `box` ``(x_lo, y_lo, x_hi, y_hi)`` (which holds every disk and circle i) at
    distance `reach` (m) from ``ci``: past it the ray never comes back into the box, so it
    arrives on no circle farther away."""
    if reach <= ri:
        return
    alpha = math.acos(ri / reach)  # the ray's point at distance `reach` is at angle theta + s alpha
    lo_x, lo_y, hi_x, hi_y = box
    cx, cy = float(ci[0]), float(ci[1])
    arcs = []  # angles phi of the points ci + reach u(phi) outside the box, per side
    for centre, ratio in (
        (0.0, (hi_x - cx) / reach),
        (math.pi, (cx - lo_x) / reach),
        (0.5 * math.pi, (hi_y - cy) / reach),
        (-0.5 * math.pi, (cy - lo_y) / reach),
    ):
        if ratio < 1.0:
            half = math.acos(max(ratio, -1.0)) - COVER_ANGLE
            if half > 0.0:
                arcs.append((centre - half, centre + half))
    if not arcs:
        return
    for s in (1, -1):
        a, b, _ = _wrapped(np.array([lo for lo, _ in arcs]) - s * alpha, np.array([hi for _, hi in arcs]) - s * alpha)
        starts, ends = pieces[s]
        starts.append(a)
        ends.append(b)


def _merge(starts: list, ends: list) -> tuple[np.ndarray, np.ndarray]:
    """The union of open intervals (lists of arrays of starts and ends) as sorted disjoint
    open intervals ``(starts, ends)``."""
    if not starts:
        return np.zeros(0), np.zeros(0)
    s = np.concatenate(starts)
    e = np.concatenate(ends)
    if len(s) == 0:
        return s, e
    order = np.argsort(s, kind="stable")
    s, e = s[order], e[order]
    run = np.maximum.accumulate(e)
    new = np.ones(len(s), dtype=bool)
    new[1:] = s[1:] >= run[:-1]
    first = np.flatnonzero(new)
    return s[first], np.maximum.reduceat(e, first)


def _full(starts: np.ndarray, ends: np.ndarray) -> bool:
    """The intervals `_merge` gave cover every angle of ``[0, 2 pi]``."""
    return len(starts) > 0 and starts[0] < 0.0 and ends[0] > TWO_PI


def _inside(starts: np.ndarray, ends: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``x`` lies strictly inside one of the sorted disjoint open intervals."""
    if len(starts) == 0:
        return np.zeros(len(x), dtype=bool)
    k = np.searchsorted(starts, x, side="right") - 1
    kk = np.maximum(k, 0)
    return (k >= 0) & (x > starts[kk]) & (x < ends[kk])


def _segments_free(a: np.ndarray, b: np.ndarray, centres: np.ndarray, limits: np.ndarray) -> np.ndarray:
    """``(K,)`` booleans: segment ``a[k] -> b[k]`` comes no closer to any centre than its
    limit (``R - TOL``)."""
    if len(a) == 0 or len(centres) == 0:
        return np.ones(len(a), dtype=bool)
    return np.logical_not(segments_enter_disks(a, b, centres, limits).any(axis=1))


def _blocked_rows(ci: np.ndarray, ri, c: np.ndarray, r: np.ndarray):
    """`_blocked_intervals` per pair: circle ``ci[k], ri[k]`` (or one circle) and disk
    ``c[k], r[k]``. Returns ``({s: (starts, ends, pair)}, distance)``: the open intervals of
    departure angles (wrapped as there) with the pair each comes from, and per pair the
    largest distance (m) from the circle's centre of its blocking point (0 if it blocks
    none)."""
    blocking = _TangentBlocking.of(ci, ri, c, r)
    foot, start = blocking.foot, blocking.start
    distance = np.where(foot, blocking.d + blocking.rho, np.where(start, ri, 0.0))
    out = {}
    pair = np.concatenate([np.flatnonzero(foot), np.flatnonzero(start)])
    for s in (1, -1):
        a, b, wrap = _wrapped(*blocking.interval(s))
        out[s] = (a, b, np.concatenate([pair, pair[wrap]]))
    return out, distance


def _exit_rows(ci: np.ndarray, ri: np.ndarray, reach: np.ndarray, box: tuple):
    """`_exit_intervals` for circles ``ci (K, 2), ri (K,)`` at reaches ``reach (K,)``: per
    orientation ``(starts, ends, circle)``."""
    lo_x, lo_y, hi_x, hi_y = box
    far = reach > ri
    safe = np.where(far, reach, 1.0)
    alpha = np.arccos(np.where(far, ri / safe, 1.0))
    sides = []
    for centre, ratio in (
        (0.0, (hi_x - ci[:, 0]) / safe),
        (math.pi, (ci[:, 0] - lo_x) / safe),
        (0.5 * math.pi, (hi_y - ci[:, 1]) / safe),
        (-0.5 * math.pi, (ci[:, 1] - lo_y) / safe),
    ):
        half = np.arccos(np.clip(ratio, -1.0, 1.0)) - COVER_ANGLE
        use = far & (ratio < 1.0) & (half > 0.0)
        sides.append((np.flatnonzero(use), centre - half[use], centre + half[use]))
    who = np.concatenate([w for w, _, _ in sides])
    lo = np.concatenate([a for _, a, _ in sides])
    hi = np.concatenate([b for _, _, b in sides])
    out = {}
    for s in (1, -1):
        a, b, wrap = _wrapped(lo - s * alpha[who], hi - s * alpha[who])
        out[s] = (a, b, np.concatenate([who, who[wrap]]))
    return out


def _ellipse_exit_rows(ci: np.ndarray, ri: np.ndarray, reach: np.ndarray, foci: tuple, length: float):
    """Like `_exit_rows` for the outside of the ellipse ``|x - a| + |x - b| <= length`` (foci
    ``(ax, ay, bx, by)``, metres) instead of the box: per orientation ``(starts, ends,
    circle)``, the departure angles of circles ``ci (K, 2), ri (K,)`` whose tangent ray is
    outside the ellipse at distance ``reach[k]`` from ``ci[k]``. A segment along such a ray
    that arrives farther passes through that point, so every path along it is longer than
    `length`. The outside arcs of the circle ``(ci, reach)`` are found from `ELLIPSE_SAMPLES`
    points on it: where a point is outside by e (m), so is every point within ``e / (2
    reach)`` radians of it (each of the two distances changes by at most `reach` per
    radian), less `COVER_ANGLE`; the arcs are a part of the outside, never more."""
    far = np.flatnonzero(reach > ri)
    rho = reach[far]
    alpha = np.arccos(ri[far] / rho)  # the ray's point at distance rho is at angle theta + s alpha
    phi = np.arange(ELLIPSE_SAMPLES) * (TWO_PI / ELLIPSE_SAMPLES)
    x = ci[far, 0, None] + rho[:, None] * np.cos(phi)[None, :]
    y = ci[far, 1, None] + rho[:, None] * np.sin(phi)[None, :]
    excess = _focal_sum(x, y, foci) - length
    half = excess / (2.0 * rho[:, None]) - COVER_ANGLE
    row, col = np.nonzero(half > 0.0)
    half = np.minimum(half[row, col], math.pi)
    who = far[row]
    out = {}
    for s in (1, -1):
        lo = phi[col] - half - s * alpha[row]
        a, b, wrap = _wrapped(lo, lo + 2.0 * half)
        out[s] = (a, b, np.concatenate([who, who[wrap]]))
    return out


def _focal_sum(x: np.ndarray, y: np.ndarray, foci: tuple) -> np.ndarray:
    """``|p - a| + |p - b|`` (m) for the points ``p = (x, y)`` and foci ``(ax, ay, bx, by)``:
    the length of the shortest path from a through p to b."""
    ax, ay, bx, by = foci
    return np.hypot(x - ax, y - ay) + np.hypot(x - bx, y - by)


def _merge_groups(starts: np.ndarray, ends: np.ndarray, group: np.ndarray):
    """`_merge` of intervals in groups, each group's at its base ``GROUP * group`` (the
    intervals of group g lie in ``GROUP * g + [-1, 2 pi + 1]``): sorted ``(starts, ends,
    group)`` of every group at once. Intervals join only when they overlap by more than
    `JOIN_MARGIN` (so a union may be listed as pieces that overlap by less)."""
    if len(starts) == 0:
        return starts, ends, group
    order = np.argsort(starts, kind="stable")
    s, e, g = starts[order], ends[order], group[order]
    run = np.maximum.accumulate(e)
    new = np.ones(len(s), dtype=bool)
    new[1:] = s[1:] >= run[:-1] - JOIN_MARGIN
    first = np.flatnonzero(new)
    return s[first], np.maximum.reduceat(e, first), g[first]


def _full_groups(starts: np.ndarray, ends: np.ndarray, group: np.ndarray, count: int) -> np.ndarray:
    """``(count,)`` booleans: the group's merged intervals (`_merge_groups`) cover every angle
    of ``[0, 2 pi]`` from its base with room to spare (one interval from below to above)."""
    full = np.zeros(count, dtype=bool)
    base = GROUP * group
    one = (starts < base - 0.5) & (ends > base + TWO_PI + JOIN_MARGIN)
    full[group[one]] = True
    return full


def _within_reach_rows(ci, ri, c, r, base1, base2, points, value, env=None, group1=None):
    """Which of the four tangents (blocks ``(s1, s2) = (+,+), (+,-), (-,+), (-,-)``) from
    circle ``ci[k], ri[k]`` to disk ``c[k], r[k]`` the levels of its batch do not block: the
    arrival (closed form ``|p2 - ci|^2 = d^2 + R^2 + 2 s2 R d cos``) no farther than the reach
    of the departure angle, found at ``angle + base`` (`base1`, `base2` per pair for s1 = +1,
    -1) in the step function ``points, value`` (`_reach_steps`). A tangent within
    `REACH_ANGLE` of a step, or that may not exist, is kept. With `env` (`_envelope` over
    the groups, ``group1[k]`` that of s1 = +1 and ``group1[k] + 1`` of s1 = -1) a tangent that
    `_envelope_blocks` finds blocked goes too. Returns ``(4, K)`` booleans."""
    rel = c - ci
    d = np.hypot(rel[:, 0], rel[:, 1])
    beta = np.arctan2(rel[:, 1], rel[:, 0])
    keep = np.empty((4, len(d)), dtype=bool)
    for block, (s1, s2) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        k2 = s2 * r
        with np.errstate(divide="ignore", invalid="ignore"):
            cos = (s1 * ri - k2) / d
        exists = (d > 0.0) & (np.abs(cos) <= 1.0 + 1e-9)
        cos = np.clip(np.where(exists, cos, 0.0), -1.0, 1.0)
        local = np.mod(beta - np.arccos(cos) + (0.0 if s1 > 0 else math.pi), TWO_PI)
        theta = local + (base1 if s1 > 0 else base2)
        far = np.sqrt(np.maximum(d * d + r * r + 2.0 * k2 * d * cos, 0.0))
        lo = np.searchsorted(points, theta - REACH_ANGLE, side="left")
        hi = np.searchsorted(points, theta + REACH_ANGLE, side="right")
        piece = np.clip(lo - 1, 0, len(value) - 1)
        keep[block] = ~exists | (hi > lo) | (far - REACH_MARGIN <= value[piece])
        if env is not None:
            keep[block] &= ~exists | ~_envelope_blocks(env, group1 + (0 if s1 > 0 else 1), local, far)
    return keep


def _reach_steps(levels: list, groups: int) -> tuple[np.ndarray, np.ndarray]:
    """The levels of a batch (each ``(reach per group, starts, ends)`` in group coordinates,
    `_merge_groups`) as one step function: sorted breakpoints (every group's ``[0, 2 pi]``
    at its base among them) and on each open piece the smallest reach (m) of a level whose
    intervals hold it (inf if none)."""
    bases = GROUP * np.arange(groups)
    ends = [bases, bases + TWO_PI]
    for _, starts, stops, group in levels:
        g = GROUP * group
        ends.append(np.clip(starts, g, g + TWO_PI))
        ends.append(np.clip(stops, g, g + TWO_PI))
    points = np.unique(np.concatenate(ends))
    mids = 0.5 * (points[:-1] + points[1:])
    owner = np.clip(np.floor((mids + 2.0) / GROUP).astype(np.int64), 0, groups - 1)
    value = np.full(len(mids), math.inf)
    for reach, starts, stops, _ in levels:
        inside = _inside(starts, stops, mids)
        value[inside] = np.minimum(value[inside], reach[owner[inside]])
    return points, value


ENVELOPE_BINS = 1024
"""Bins of departure angle per (circle, orientation) in `_envelope`."""
ENVELOPE_SPAN = 64
"""Bins: `_envelope` leaves out the intervals that hold more (near blockers, whose distance
the levels' reach already bounds about as well), where binning costs most."""


def _envelope(starts: np.ndarray, ends: np.ndarray, distance: np.ndarray, groups: int, *, group) -> np.ndarray:
    """The lower envelope of blockers' distances, binned: ``(groups * ENVELOPE_BINS,)``, per
    group (a circle and orientation) and bin of departure angle (``[q w, (q + 1) w]``, ``w =
    2 pi / ENVELOPE_BINS``) the smallest `distance` (m) of an interval ``(starts, ends)``
    (radians, from the group's own 0, as `_wrapped` gives them) that holds the whole bin, inf
    where none does (an interval that holds more than `ENVELOPE_SPAN` bins is left out). An
    interval's ray is blocked within its distance at every angle of it, so at every angle of
    the bin: the tangent ray there is blocked within the bin's value."""
    width = TWO_PI / ENVELOPE_BINS
    if len(starts) == 0:
        return np.full(groups * ENVELOPE_BINS, math.inf)
    lo = np.maximum(np.floor(starts / width).astype(np.int64) + 1, 0)
    hi = np.minimum(np.floor(ends / width).astype(np.int64) - 1, ENVELOPE_BINS - 1)
    many = hi - lo + 1
    many[(many < 0) | (many > ENVELOPE_SPAN)] = 0
    total = int(many.sum())
    at = np.repeat(group * ENVELOPE_BINS + lo, many) + np.arange(total) - np.repeat(np.cumsum(many) - many, many)
    env = np.full(groups * ENVELOPE_BINS, math.inf)
    np.minimum.at(env, at, np.repeat(distance, many))
    return env


def _envelope_blocks(env: np.ndarray, group: np.ndarray, theta: np.ndarray, far: np.ndarray) -> np.ndarray:
    """``(K,)`` booleans: a departure at angle ``theta[k]`` (radians, in ``[0, 2 pi)``) of group
    ``group[k]`` arriving ``far[k]`` metres from its circle's centre is blocked by the
    envelope `env` (`_envelope`): farther, by `REACH_MARGIN` and `COVER_MARGIN`, than the
    larger value of the bins of ``theta +- REACH_ANGLE`` (the angle may be off by rounding)."""
    width = TWO_PI / ENVELOPE_BINS
    base = group * ENVELOPE_BINS
    q0 = np.minimum(np.floor(np.mod(theta - REACH_ANGLE, TWO_PI) / width).astype(np.int64), ENVELOPE_BINS - 1)
    q1 = np.minimum(np.floor(np.mod(theta + REACH_ANGLE, TWO_PI) / width).astype(np.int64), ENVELOPE_BINS - 1)
    bound = np.maximum(env[base + q0], env[base + q1])
    return far - REACH_MARGIN > bound + COVER_MARGIN


WINDOW_BINS = 256
"""Bins of departure angle per (circle, orientation) in `_reach_bins`."""


def _reach_bins(points: np.ndarray, value: np.ndarray, groups: int) -> np.ndarray:
    """The step function of `_reach_steps` as the largest reach (m) in each of `WINDOW_BINS`
    bins of departure angle per group, twice over (``(groups, 2 * WINDOW_BINS)``, flattened),
    for maxima over windows that wrap past 2 pi."""
    width = TWO_PI / WINDOW_BINS
    owner = np.floor((0.5 * (points[:-1] + points[1:]) + 2.0) / GROUP).astype(np.int64)
    base = GROUP * owner
    lo = np.clip(np.floor((points[:-1] - base) / width).astype(np.int64), 0, WINDOW_BINS - 1)
    hi = np.clip(np.floor((points[1:] - base) / width).astype(np.int64), 0, WINDOW_BINS - 1)
    use = (owner >= 0) & (owner < groups) & (points[1:] > base) & (points[:-1] < base + TWO_PI)
    lo, hi, owner, val = lo[use], hi[use], owner[use], value[use]
    many = hi - lo + 1
    at = (
        np.repeat(owner * WINDOW_BINS + lo, many) + np.arange(int(many.sum())) - np.repeat(np.cumsum(many) - many, many)
    )
    bins = np.zeros(groups * WINDOW_BINS)
    np.maximum.at(bins, at, np.repeat(val, many))
    bins = bins.reshape(groups, WINDOW_BINS)
    return np.concatenate([bins, bins], axis=1).ravel()


def _angular_reach(bins: np.ndarray, env: np.ndarray, groups: int) -> np.ndarray:
    """Per circle of a batch (groups ``2 j``, ``2 j + 1``), a distance (m) within which every
    tangent ray is blocked: the largest over the bins of `_reach_bins` (the levels' step,
    margin included, largest over each closed bin) of the smaller of it and the envelope's
    largest value over the bin (`_envelope`, plus `COVER_MARGIN`). At an angle where the
    step breaks, the ray is blocked within the value of either side (the intervals are
    shrunk by `COVER_ANGLE`, so their end points are blocked too)."""
    step = bins.reshape(groups, 2 * WINDOW_BINS)[:, :WINDOW_BINS]
    bound = env.reshape(groups, WINDOW_BINS, ENVELOPE_BINS // WINDOW_BINS).max(axis=2) + COVER_MARGIN
    per_group = np.minimum(step, bound).max(axis=1)
    return per_group.reshape(-1, 2).max(axis=1)


def _window_reach(ci, ri, c, r, group1, bins: np.ndarray) -> np.ndarray:
    """``(2, K)`` booleans, for s1 = +1 and -1: a tangent ray of circle ``ci[k], ri[k]``
    (groups ``group1`` and ``group1 + 1`` of `_reach_bins`) can arrive on disk ``c[k], r[k]``
    within the reach of its departure angle. A ray leaving at theta is at bearing
    ``theta + s arccos(ri / rho)`` from the centre at distance rho, and a point of the disk
    is at a bearing within ``arcsin(R / d)`` of its centre's and at a distance in
    ``[d - R, d + R]``: the departure angles of rays meeting the disk form a window, and the
    largest reach over its bins must reach ``d - R``. Windows are widened by `REACH_ANGLE`."""
    rel = c - ci
    d = np.hypot(rel[:, 0], rel[:, 1])
    beta = np.mod(np.arctan2(rel[:, 1], rel[:, 0]), TWO_PI)
    with np.errstate(divide="ignore", invalid="ignore"):
        alpha = np.arcsin(np.clip(r / d, 0.0, 1.0))
        near_end = np.arccos(np.clip(ri / np.maximum(d - r, ri), -1.0, 1.0))
        far_end = np.arccos(np.clip(ri / np.maximum(d + r, ri), -1.0, 1.0))
    hold = ~(d > r)  # the disk holds the centre: every direction
    width = TWO_PI / WINDOW_BINS
    out = np.empty((2, len(d)), dtype=bool)
    for row, s in enumerate((1, -1)):
        if s > 0:
            lo, hi = beta - alpha - far_end, beta + alpha - near_end
        else:
            lo, hi = beta - alpha + near_end, beta + alpha + far_end
        lo, hi = lo - REACH_ANGLE, hi + REACH_ANGLE
        span = hi - lo
        start = np.mod(lo, TWO_PI)
        b0 = np.clip(np.floor(start / width).astype(np.int64), 0, WINDOW_BINS - 1)
        b1 = np.clip(np.floor((start + span) / width).astype(np.int64), b0, 2 * WINDOW_BINS - 1)
        at = (group1 + row) * (2 * WINDOW_BINS)
        edges = np.empty(2 * len(d), dtype=np.int64)
        edges[0::2], edges[1::2] = at + b0, at + b1 + 1
        top = np.maximum.reduceat(bins, np.minimum(edges, len(bins) - 1))[0::2] if len(d) else np.zeros(0)
        last = edges[1::2] >= len(bins)  # a window ending at the array's end: reduceat stops short
        if last.any():
            top[last] = np.maximum(top[last], bins[-1])
        out[row] = hold | ~(span < TWO_PI) | (top >= d - r - REACH_MARGIN)
    return out


def _segments_free_sectors(ci: np.ndarray, a: np.ndarray, b: np.ndarray, nc: np.ndarray, nr: np.ndarray):
    """`_segments_free` of segments ``a[k] -> b[k]`` leaving circle centre `ci`, grouped by the
    sector of directions (`SECTORS`) from `ci` to ``b``, each group against the disks
    ``nc, nr`` (holding every disk that can block them) whose bounding box meets the group's."""
    free = np.ones(len(a), dtype=bool)
    sector = np.floor(np.mod(np.arctan2(b[:, 1] - ci[1], b[:, 0] - ci[0]), TWO_PI) * (SECTORS / TWO_PI))
    for k in np.unique(sector).tolist():
        group = np.flatnonzero(sector == k)
        ends = np.concatenate([a[group], b[group]])
        lo, hi = ends.min(axis=0), ends.max(axis=0)
        local = np.flatnonzero(
            (nc[:, 0] + nr >= lo[0]) & (nc[:, 0] - nr <= hi[0]) & (nc[:, 1] + nr >= lo[1]) & (nc[:, 1] - nr <= hi[1])
        )
        free[group] = _segments_free(a[group], b[group], nc[local], nr[local] - TOL)
    return free


def _segments_free_cells(
    cover: _Cover, a: np.ndarray, b: np.ndarray, centres: np.ndarray, radii: np.ndarray
) -> np.ndarray | None:
    """`_segments_free` of the segments ``a[k] -> b[k]`` against the disks ``centres, radii``
    registered in `cover` (every disk, indices into them), each segment against the disks of
    the cells it crosses only (`_Cover.corridors`): the same booleans, by the same arithmetic.
    None where `_Cover.corridors` gives up."""
    free = np.ones(len(a), dtype=bool)
    if len(a) == 0:
        return free
    pairs = cover.corridors(a, b)
    if pairs is None:
        return None
    row, disk = pairs
    if len(row) == 0:
        return free
    free[row[pairs_enter_disks(a[row], b[row], centres[disk], radii[disk] - TOL)]] = False
    return free


def _tangent_polygon(centre, radius: float, psi: list) -> list:
    """Points ``P(psi_0), V_0, ..., V_{m-1}, P(psi_m)``: the polyline made of the tangent lines
    at the angles `psi` (monotonic), corners where consecutive tangents meet."""
    cx, cy = float(centre[0]), float(centre[1])
    points = [np.array([cx + radius * math.cos(psi[0]), cy + radius * math.sin(psi[0])])]
    for a, b in zip(psi[:-1], psi[1:]):
        mid, half = 0.5 * (a + b), 0.5 * abs(b - a)
        rho = radius / math.cos(half)
        points.append(np.array([cx + rho * math.cos(mid), cy + rho * math.sin(mid)]))
    points.append(np.array([cx + radius * math.cos(psi[-1]), cy + radius * math.sin(psi[-1])]))
    return points


def _dedupe(points: np.ndarray) -> np.ndarray:
    """`dedupe_points`, keeping the last point too when every point coincides (a solved
    plan has two waypoints)."""
    out = dedupe_points(points)
    return out if len(out) > 1 else points[[0, len(points) - 1]]
