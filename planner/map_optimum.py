"""The map's own optimum: the exact Euclidean shortest path of a disk among occupancy cells.

Metres and radians; angles counter-clockwise from +x; an orientation ``s`` is ``+1`` for
counter-clockwise travel along a circle and ``-1`` for clockwise (see `planner.tangents`).

The obstacles are the occupied cells of an occupancy grid, each an exact closed square, and
everything outside the grid's extent. The robot is a disk of radius ``rho`` (hip/2 + margin):
a point ``p`` is free when its distance to every occupied cell and to the outside of the
extent is at least ``rho - TOL``. The free space is the complement of the union of the cells
dilated by ``rho`` (rounded squares); its boundary is made of straight offset edges and arcs
of radius ``rho`` around the *convex corners* of the occupied region (grid vertices with
exactly one occupied cell among the four that meet there). A shortest path is therefore made
of segments tangent to those circles and arcs along them: the tangent visibility graph of
`planner.optimal` applies, with circles of one radius ``rho`` centred at the convex corners
and a different blocking test (distance to the occupied cells).

- `prepare_map` (cached per process by `map_geometry`, keyed by the grid's content, the
  resolution, the origin and ``rho``) builds once per map: the grid closed by a ring of
  occupied cells, the *boundary cells* (occupied, with a free neighbour: the only cells a free
  point can be nearest to), a uniform bucket index over them, the convex corners and, for
  each corner, the exact angular intervals of its circle that nearby cells block (each cell
  blocks one open interval; its ends are found by bisection to 1e-13 rad). Corners whose
  circle has no free point are dropped.
- `true_optimum` searches the graph with A* (Euclidean heuristic), edges generated lazily;
  every segment is checked exactly against the boundary cells near it (through the index),
  every arc is free exactly when it contains no point of a blocking interval between two free
  end points.

The length is exact up to floating-point rounding and `TOL` (``exact: true``). `path_clearance`
is the exact smallest distance from a polyline to the occupied cells.
"""

from __future__ import annotations

import bisect
import hashlib
import heapq
import math
import threading
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from planner.problem import TOL, Arc, Plan, PlanStatus, Segment
from planner.tangents import directed_tangents, record_pieces

TWO_PI = 2.0 * math.pi
ANGLE_EPS = 1e-12
"""Angles closer than this (radians) are one point on a circle."""
FREE_SLACK = 1e-7
"""Radians by which a corner's computed free intervals are widened before the exact point
test decides (the bisection ends are inner bounds of the blocked intervals)."""
BISECT_STEPS = 45
CHORD_ERROR = 0.005
"""Largest distance (metres) between an arc and the chords that replace it in `waypoints`."""
DEFAULT_MAX_POPS = 2_000_000
CACHE_SIZE = 8


# --------------------------------------------------------------------------- distances


def points_squares_distance(px, py, x0, y0, side: float) -> np.ndarray:
    """Exact distances from points ``(px, py)`` (``(K,)``) to the closed squares with lower-left
    corners ``(x0, y0)`` (``(M,)``) and side `side`: ``(K, M)`` (0 inside a square)."""
    px = np.asarray(px, dtype=float).reshape(-1, 1)
    py = np.asarray(py, dtype=float).reshape(-1, 1)
    x0 = np.asarray(x0, dtype=float).reshape(1, -1)
    y0 = np.asarray(y0, dtype=float).reshape(1, -1)
    dx = np.maximum(np.maximum(x0 - px, px - (x0 + side)), 0.0)
    dy = np.maximum(np.maximum(y0 - py, py - (y0 + side)), 0.0)
    return np.hypot(dx, dy)


def segments_squares_distance(a, b, x0, y0, side: float) -> np.ndarray:
    """Exact distances from segments ``a[k] -> b[k]`` (``(K, 2)``) to closed squares
    (lower-left ``(x0, y0)`` ``(M,)``, side `side`): ``(K, M)``, 0 where they meet.

    Disjoint convex sets are nearest at a vertex of one of them: the smaller of the end
    points' distances to the square and the square's corners' distances to the segment;
    a segment that meets the square (slab test) is at distance 0."""
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).reshape(-1, 2)
    x0 = np.asarray(x0, dtype=float).reshape(1, -1)
    y0 = np.asarray(y0, dtype=float).reshape(1, -1)
    x1, y1 = x0 + side, y0 + side
    ax, ay = a[:, 0:1], a[:, 1:2]
    bx, by = b[:, 0:1], b[:, 1:2]
    best = np.minimum(points_squares_distance(ax, ay, x0, y0, side), points_squares_distance(bx, by, x0, y0, side))
    dx, dy = bx - ax, by - ay
    dd = dx * dx + dy * dy
    safe = np.where(dd > 0.0, dd, 1.0)
    for cx, cy in ((x0, y0), (x1, y0), (x0, y1), (x1, y1)):
        t = np.clip(((cx - ax) * dx + (cy - ay) * dy) / safe, 0.0, 1.0)
        t = np.where(dd > 0.0, t, 0.0)
        best = np.minimum(best, np.hypot(cx - (ax + t * dx), cy - (ay + t * dy)))
    # slab test: the parameter ranges inside the x and y slabs overlap within [0, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        tx0, tx1 = (x0 - ax) / dx, (x1 - ax) / dx
        ty0, ty1 = (y0 - ay) / dy, (y1 - ay) / dy
    inside_x = (ax >= x0) & (ax <= x1)
    inside_y = (ay >= y0) & (ay <= y1)
    lo_x = np.where(dx != 0.0, np.minimum(tx0, tx1), np.where(inside_x, -np.inf, np.inf))
    hi_x = np.where(dx != 0.0, np.maximum(tx0, tx1), np.where(inside_x, np.inf, -np.inf))
    lo_y = np.where(dy != 0.0, np.minimum(ty0, ty1), np.where(inside_y, -np.inf, np.inf))
    hi_y = np.where(dy != 0.0, np.maximum(ty0, ty1), np.where(inside_y, np.inf, -np.inf))
    meets = np.maximum(np.maximum(lo_x, lo_y), 0.0) <= np.minimum(np.minimum(hi_x, hi_y), 1.0)
    return np.where(meets, 0.0, best)


# --------------------------------------------------------------------------- the prepared map


class BucketIndex:
    """Boundary cells (lower-left corners ``x0, y0``, side `side`) in square buckets of side
    `size` (metres), each cell in the bucket of its lower-left corner."""

    def __init__(self, x0: np.ndarray, y0: np.ndarray, side: float, size: float, extent: tuple) -> None:
        self.x0, self.y0, self.side, self.size = x0, y0, side, size
        self.lo = (float(extent[0]) - 2 * side, float(extent[1]) - 2 * side)
        self.nx = int(math.ceil((extent[2] - self.lo[0]) / size)) + 2
        self.ny = int(math.ceil((extent[3] - self.lo[1]) / size)) + 2
        bx, by = self._bucket(x0, y0)
        ids = by * self.nx + bx
        self.order = np.argsort(ids, kind="stable")
        counts = np.bincount(ids, minlength=self.nx * self.ny)
        self.start = np.concatenate([[0], np.cumsum(counts)])[:-1]
        self.count = counts

    def _bucket(self, x, y):
        bx = np.clip(np.floor((np.asarray(x) - self.lo[0]) / self.size).astype(np.int64), 0, self.nx - 1)
        by = np.clip(np.floor((np.asarray(y) - self.lo[1]) / self.size).astype(np.int64), 0, self.ny - 1)
        return bx, by

    def cells_near_segment(self, a, b, reach: float) -> np.ndarray:
        """Indices of every cell whose lower-left corner may lie within `reach` of the
        segment (a superset): the buckets within the needed Chebyshev radius of samples
        spaced at most one bucket apart."""
        ax, ay, bx_, by_ = float(a[0]), float(a[1]), float(b[0]), float(b[1])
        length = math.hypot(bx_ - ax, by_ - ay)
        k = max(1, int(math.ceil(length / self.size)))
        t = np.arange(k + 1) / k
        xs, ys = ax + t * (bx_ - ax), ay + t * (by_ - ay)
        # a segment point is within size/2 of a sample; a corner within reach of it lies
        # within reach + size/2 of the sample's bucket
        r = int(math.ceil((reach + 0.5 * self.size) / self.size))
        return self._gather(xs, ys, r)

    def cells_near_points(self, xs, ys, reach: float) -> np.ndarray:
        r = int(math.ceil(reach / self.size))
        return self._gather(np.asarray(xs, dtype=float), np.asarray(ys, dtype=float), r)

    def _gather(self, xs, ys, r: int) -> np.ndarray:
        bx, by = self._bucket(xs, ys)
        off = np.arange(-r, r + 1)
        gx = (bx[:, None, None] + off[None, :, None]).clip(0, self.nx - 1)
        gy = (by[:, None, None] + off[None, None, :]).clip(0, self.ny - 1)
        ids = np.unique((gy * self.nx + gx).ravel())
        counts = self.count[ids]
        keep = counts > 0
        ids, counts = ids[keep], counts[keep]
        total = int(counts.sum())
        if total == 0:
            return np.zeros(0, dtype=np.int64)
        starts = self.start[ids]
        offsets = np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts)
        return self.order[np.repeat(starts, counts) + offsets]


@dataclass(frozen=True, eq=False)
class MapGeometry:
    """What `prepare_map` derives from one grid and one ``rho``, shared by every query.

    Coordinates are in the grid's local frame: metres from `origin` (the lower-left corner of
    the lower-left cell). `cx, cy` are the kept convex corners,
    `free_lo, free_hi` ``(n, F)`` its free angular intervals (``lo <= angle <= hi`` in
    ``[0, 4 pi)``, NaN where unused), `reps` the sorted angles inside its blocked intervals
    (doubled over two turns), `nb` the boundary cells within ``2 rho`` of it."""

    resolution: float
    origin: tuple[float, float]
    shape: tuple[int, int]
    rho: float
    occupied: np.ndarray  # (H, W) bool, row 0 at the top (as given)
    x0: np.ndarray  # boundary cells, lower-left corners (local frame)
    y0: np.ndarray
    index: BucketIndex
    cx: np.ndarray
    cy: np.ndarray
    free_lo: np.ndarray
    free_hi: np.ndarray
    reps: tuple
    nb: tuple
    n_corners_all: int

    @property
    def n(self) -> int:
        return int(len(self.cx))

    @property
    def extent_local(self) -> tuple[float, float, float, float]:
        h, w = self.shape
        return (0.0, 0.0, w * self.resolution, h * self.resolution)

    def clearance_points(self, xs, ys) -> np.ndarray:
        """Exact distances (metres) from local points to the occupied region (0 inside a cell
        or outside the extent)."""
        xs = np.asarray(xs, dtype=float).reshape(-1)
        ys = np.asarray(ys, dtype=float).reshape(-1)
        out = np.zeros(len(xs))
        h, w = self.shape
        res = self.resolution
        for k in range(len(xs)):
            x, y = xs[k], ys[k]
            if not (0.0 <= x <= w * res and 0.0 <= y <= h * res):
                continue
            col = min(int(math.floor(x / res)), w - 1)
            row = h - 1 - min(int(math.floor(y / res)), h - 1)
            if self.occupied[row, col]:
                continue
            out[k] = self._nearest(np.array([[x, y]]), np.array([[x, y]]))
        return out

    def _nearest(self, a: np.ndarray, b: np.ndarray) -> float:
        """Smallest distance from the segment a -> b (``(1, 2)`` each) to any boundary cell,
        exact (growing the searched neighbourhood until the nearest cell is inside it)."""
        reach = 4.0 * self.rho + 2.0 * self.resolution
        length = float(np.hypot(*(b - a)[0]))
        while True:
            cand = self.index.cells_near_segment(a[0], b[0], reach)
            if len(cand):
                d = float(segments_squares_distance(a, b, self.x0[cand], self.y0[cand], self.resolution).min())
                # cells whose corner is farther than `reach` are at least reach - side*sqrt2 away
                if d <= reach - self.resolution * math.sqrt(2.0):
                    return d
            if reach > 4.0 * (sum(self.extent_local[2:]) + length):
                if len(self.x0) == 0:
                    return math.inf
                return float(segments_squares_distance(a, b, self.x0, self.y0, self.resolution).min())
            reach *= 2.0

    def segment_free(self, a, b) -> bool:
        """The segment (local frame) keeps at least ``rho - TOL`` from every boundary cell."""
        res = self.resolution
        cand = self.index.cells_near_segment(a, b, self.rho + res * math.sqrt(2.0))
        if len(cand) == 0:
            return True
        # cheap filter: a square whose centre is at least rho + half its diagonal from the
        # segment keeps clear of it; the others are measured exactly
        ax, ay, bx, by = float(a[0]), float(a[1]), float(b[0]), float(b[1])
        dx, dy = bx - ax, by - ay
        dd = dx * dx + dy * dy
        px = self.x0[cand] + 0.5 * res - ax
        py = self.y0[cand] + 0.5 * res - ay
        t = np.clip((px * dx + py * dy) / dd, 0.0, 1.0) if dd > 0.0 else np.zeros(len(cand))
        ex, ey = px - t * dx, py - t * dy
        reach = self.rho + 0.5 * res * math.sqrt(2.0) + 1e-9
        close = cand[ex * ex + ey * ey < reach * reach]
        if len(close) == 0:
            return True
        limit = self.rho - TOL
        if limit <= 0.5 * res * math.sqrt(2.0):
            d = segments_squares_distance(
                np.array([[ax, ay]]), np.array([[bx, by]]), self.x0[close], self.y0[close], res
            )
            return bool(d.min() >= limit)
        # a segment that meets a square has an end inside it or passes within half a diagonal
        # of one of its corners: with limit above half a diagonal the vertex distances decide
        x0, y0 = self.x0[close], self.y0[close]
        for qx, qy in ((ax, ay), (bx, by)):
            ux = np.maximum(np.maximum(x0 - qx, qx - (x0 + res)), 0.0)
            uy = np.maximum(np.maximum(y0 - qy, qy - (y0 + res)), 0.0)
            if np.any(ux * ux + uy * uy < limit * limit):
                return False
        if dd == 0.0:
            return True
        cx = np.concatenate([x0, x0 + res, x0, x0 + res]) - ax
        cy = np.concatenate([y0, y0, y0 + res, y0 + res]) - ay
        t = np.clip((cx * dx + cy * dy) / dd, 0.0, 1.0)
        ex, ey = cx - t * dx, cy - t * dy
        return not bool(np.any(ex * ex + ey * ey < limit * limit))

    def point_free(self, x: float, y: float) -> bool:
        """A local point may hold the robot's centre (inside the extent, in a free cell, at
        least ``rho - TOL`` from every occupied cell)."""
        h, w = self.shape
        res = self.resolution
        if not (math.isfinite(x) and math.isfinite(y) and 0.0 <= x <= w * res and 0.0 <= y <= h * res):
            return False
        col = min(int(math.floor(x / res)), w - 1)
        row = h - 1 - min(int(math.floor(y / res)), h - 1)
        if self.occupied[row, col]:
            return False
        cand = self.index.cells_near_points([x], [y], self.rho + res * math.sqrt(2.0))
        if len(cand) == 0:
            return True
        return bool(points_squares_distance([x], [y], self.x0[cand], self.y0[cand], res).min() >= self.rho - TOL)


def _padded(occupied: np.ndarray) -> np.ndarray:
    """``(H+2, W+2)`` grid indexed ``[k, c]`` with k growing with y (row 0 at the bottom),
    the extent closed by a ring of occupied cells; padded cell ``(k, c)`` is the square with
    lower-left corner ``((c - 1) res, (k - 1) res)`` in the local frame."""
    return np.pad(np.asarray(occupied, dtype=bool)[::-1], 1, constant_values=True)


def prepare_map(occupied, resolution: float, origin=(0.0, 0.0), rho: float = 0.2) -> MapGeometry:
    """Build the `MapGeometry` of a grid (``(H, W)`` bool, row 0 at the top, True = blocked),
    its cell side `resolution` (metres), `origin` (the lower-left corner of the lower-left
    cell) and the robot disk's radius `rho` (metres, > 1e-6)."""
    occupied = np.array(occupied, dtype=bool)
    if occupied.ndim != 2 or occupied.size == 0:
        raise ValueError(f"occupied must be a non-empty 2-D array, got shape {occupied.shape}")
    res = float(resolution)
    if not (res > 0 and math.isfinite(res)):
        raise ValueError(f"resolution must be a positive number of metres, got {resolution!r}")
    rho = float(rho)
    if not (rho > 1e-6 and math.isfinite(rho)):
        raise ValueError(f"rho must be above 1e-6 m, got {rho!r}")
    occupied.setflags(write=False)
    h, w = occupied.shape
    grid = _padded(occupied)
    free = ~grid
    fp = np.pad(free, 1, constant_values=False)
    nb4 = fp[:-2, 1:-1] | fp[2:, 1:-1] | fp[1:-1, :-2] | fp[1:-1, 2:]
    nbd = fp[:-2, :-2] | fp[:-2, 2:] | fp[2:, :-2] | fp[2:, 2:]
    bnd = grid & (nb4 | nbd)
    ks, cs = np.nonzero(bnd)
    x0 = (cs - 1) * res
    y0 = (ks - 1) * res
    extent = (0.0, 0.0, w * res, h * res)
    size = 2.0 * (rho + 1.5 * res)
    index = BucketIndex(x0, y0, res, size, extent)

    # convex corners: vertex (k, c) of the padded grid (lower-left corner of padded cell
    # (k, c)) with exactly one occupied cell among its four; beyond the ring is blocked
    g = np.pad(grid, 1, constant_values=True)  # g[k + 1, c + 1] = grid[k, c]
    ll, lr = g[:-1, :-1], g[:-1, 1:]
    ul, ur = g[1:, :-1], g[1:, 1:]
    count = ll.astype(np.int8) + lr + ul + ur
    vk, vc = np.nonzero(count == 1)
    # the free sector lies opposite the occupied cell: LL -> [0, pi/2], LR -> [pi/2, pi],
    # UR -> [pi, 3pi/2], UL -> [3pi/2, 2pi]
    quad = np.select([ll[vk, vc], lr[vk, vc], ur[vk, vc]], [0, 1, 2], 3)
    # the vertex where g's cells (k, c) and (k + 1, c + 1) meet is the lower-left corner of
    # padded cell (k, c)
    px = (vc - 1) * res
    py = (vk - 1) * res
    inside = (px > -0.5 * res) & (px < w * res + 0.5 * res) & (py > -0.5 * res) & (py < h * res + 0.5 * res)
    px, py, quad = px[inside], py[inside], quad[inside]
    n_all = len(px)
    lo_q = quad * (math.pi / 2)

    free_lo, free_hi, reps, nbs, keep = _corner_intervals(px, py, lo_q, x0, y0, res, rho, index)
    return MapGeometry(
        resolution=res,
        origin=(float(origin[0]), float(origin[1])),
        shape=(h, w),
        rho=rho,
        occupied=occupied,
        x0=x0,
        y0=y0,
        index=index,
        cx=px[keep],
        cy=py[keep],
        free_lo=free_lo,
        free_hi=free_hi,
        reps=reps,
        nb=nbs,
        n_corners_all=n_all,
    )


def _corner_intervals(px, py, lo_q, x0, y0, res, rho, index):
    """Per corner: free intervals, blocked-interval representatives and nearby cells; the
    mask of corners that have a free point."""
    n = len(px)
    limit = rho - TOL
    pair_c, pair_q = [], []
    for i in range(n):
        cand = index.cells_near_points([px[i]], [py[i]], 2.0 * rho + res * math.sqrt(2.0))
        if len(cand) == 0:
            continue
        d = points_squares_distance([px[i]], [py[i]], x0[cand], y0[cand], res)[0]
        sel = cand[d < 2.0 * rho - TOL]
        pair_c.append(np.full(len(sel), i))
        pair_q.append(sel)
    pc = np.concatenate(pair_c) if pair_c else np.zeros(0, dtype=np.int64)
    pq = np.concatenate(pair_q) if pair_q else np.zeros(0, dtype=np.int64)
    ccx, ccy = px[pc], py[pc]
    qx0, qy0 = x0[pq], y0[pq]
    # the corner's own cell: the one whose corner it is (distance 0)
    nx_ = np.clip(ccx, qx0, qx0 + res)
    ny_ = np.clip(ccy, qy0, qy0 + res)
    own = (nx_ == ccx) & (ny_ == ccy)
    # representative direction: to the nearest point of the cell (own cell: to its centre)
    rx = np.where(own, qx0 + 0.5 * res - ccx, nx_ - ccx)
    ry = np.where(own, qy0 + 0.5 * res - ccy, ny_ - ccy)
    rep = np.arctan2(ry, rx)

    def blocked(theta):
        x = ccx + rho * np.cos(theta)
        y = ccy + rho * np.sin(theta)
        dx = np.maximum(np.maximum(qx0 - x, x - (qx0 + res)), 0.0)
        dy = np.maximum(np.maximum(qy0 - y, y - (qy0 + res)), 0.0)
        return np.hypot(dx, dy) < limit

    ok = blocked(rep) & ~own
    # bisection for the ends (inner bounds: the last blocked angles)
    ends = []
    for sign in (1.0, -1.0):
        a = np.zeros(len(pc))  # offset from rep known blocked
        b = np.full(len(pc), math.pi)  # offset known free
        for _ in range(BISECT_STEPS):
            m = 0.5 * (a + b)
            hit = blocked(rep + sign * m)
            a = np.where(hit, m, a)
            b = np.where(hit, b, m)
        ends.append(a)
    blo = rep - ends[1]
    bhi = rep + ends[0]
    # own cell: the exact complement of the sector
    sec = lo_q[pc]
    blo = np.where(own, sec + math.pi / 2, blo)
    bhi = np.where(own, sec + TWO_PI, bhi)
    use = ok | own
    mids = np.where(own, sec + 1.25 * math.pi, 0.5 * (blo + bhi))
    pc, blo, bhi, mids = pc[use], blo[use], bhi[use], mids[use]

    order = np.argsort(pc, kind="stable")
    pc, blo, bhi, mids = pc[order], blo[order], bhi[order], mids[order]
    bounds = np.searchsorted(pc, np.arange(n + 1))
    # nearby cells per corner (every cell closer than 2 rho), from the pair lists (sorted)
    all_c = np.concatenate(pair_c) if pair_c else np.zeros(0, dtype=np.int64)
    nb_bounds = np.searchsorted(all_c, np.arange(n + 1))

    fmax = 4
    free_lo = np.full((n, fmax), np.nan)
    free_hi = np.full((n, fmax), np.nan)
    keep = np.zeros(n, dtype=bool)
    reps_out, nbs_out = [], []
    for i in range(n):
        a, b = bounds[i], bounds[i + 1]
        s0 = float(lo_q[i])
        s1 = s0 + math.pi / 2
        # blocked intervals shifted to start in [s0 - 2pi, s0 + 2pi), clipped to the sector
        free = [(s0, s1)]
        for lo_b, hi_b in zip(blo[a:b].tolist(), bhi[a:b].tolist()):
            shift = math.floor((lo_b - s0 + math.pi) / TWO_PI) * TWO_PI
            for off in (-TWO_PI, 0.0, TWO_PI):
                l2, h2 = lo_b - shift + off, hi_b - shift + off
                if h2 <= s0 or l2 >= s1:
                    continue
                nxt = []
                for fl, fh in free:
                    if h2 <= fl or l2 >= fh:
                        nxt.append((fl, fh))
                        continue
                    if l2 > fl:
                        nxt.append((fl, l2))
                    if h2 < fh:
                        nxt.append((h2, fh))
                free = nxt
        if not free:
            continue
        keep[i] = True
        if len(free) > fmax:
            free = free[: fmax - 1] + [(free[fmax - 1][0], free[-1][1])]
        for k, (fl, fh) in enumerate(free):
            free_lo[i, k] = fl
            free_hi[i, k] = fh
        m = sorted(float(v) % TWO_PI for v in mids[a:b].tolist())
        reps_out.append(m + [v + TWO_PI for v in m])
        nbs_out.append(pq[nb_bounds[i] : nb_bounds[i + 1]])
    return free_lo[keep], free_hi[keep], tuple(reps_out), tuple(nbs_out), keep


# --------------------------------------------------------------------------- the cache

_CACHE: OrderedDict = OrderedDict()
_CACHE_LOCK = threading.Lock()
BUILDS = {"count": 0}
"""How many times `map_geometry` built a `MapGeometry` in this process (for tests)."""


def map_key(occupied: np.ndarray, resolution: float, origin, rho: float) -> tuple:
    occ = np.ascontiguousarray(np.asarray(occupied, dtype=bool))
    digest = hashlib.blake2b(np.packbits(occ).tobytes(), digest_size=16).hexdigest()
    return (occ.shape, digest, float(resolution), float(origin[0]), float(origin[1]), float(rho))


def map_geometry(occupied, resolution: float, origin=(0.0, 0.0), rho: float = 0.2) -> MapGeometry:
    """`prepare_map`, made once per process for each distinct grid, resolution, origin and
    ``rho`` (a small least-recently-used cache) and shared by every query."""
    key = map_key(occupied, resolution, origin, rho)
    with _CACHE_LOCK:
        found = _CACHE.get(key)
        if found is not None:
            _CACHE.move_to_end(key)
            return found
    geometry = prepare_map(occupied, resolution, origin, rho)
    with _CACHE_LOCK:
        BUILDS["count"] += 1
        _CACHE[key] = geometry
        while len(_CACHE) > CACHE_SIZE:
            _CACHE.popitem(last=False)
    return geometry


# --------------------------------------------------------------------------- the search


@dataclass(frozen=True)
class TrueOptimum:
    """The map's optimum for one query: `plan` (user frame; `Plan.length` exact, `pieces`
    segments and arcs, `waypoints` the arcs sampled within `CHORD_ERROR`), `exact` (the
    length is exact up to rounding) and `bracket` (``(lo, hi)`` metres when only bounds are
    known, else None)."""

    plan: Plan
    exact: bool = True
    bracket: tuple[float, float] | None = None

    @property
    def length(self) -> float | None:
        return self.plan.length

    def to_record(self) -> dict:
        """The ``reference["true_optimum"]`` record of paths.jsonl."""
        return {
            "status": self.plan.status.value,
            "length": self.plan.length,
            "waypoints": self.plan.waypoints.tolist(),
            "exact": bool(self.exact and self.plan.solved),
            "bracket": None if self.bracket is None else [float(self.bracket[0]), float(self.bracket[1])],
        }


def true_optimum(geometry: MapGeometry, start, goal, max_pops: int = DEFAULT_MAX_POPS) -> TrueOptimum:
    """The shortest path of the robot disk from `start` to `goal` (user frame, metres)."""
    ox, oy = geometry.origin
    s = (float(start[0]) - ox, float(start[1]) - oy)
    g = (float(goal[0]) - ox, float(goal[1]) - oy)
    if not geometry.point_free(*s):
        return TrueOptimum(Plan.failed(PlanStatus.INVALID_START, "start is too close to an occupied cell"), False)
    if not geometry.point_free(*g):
        return TrueOptimum(Plan.failed(PlanStatus.INVALID_GOAL, "goal is too close to an occupied cell"), False)
    try:
        plan = _Search(geometry, s, g, max_pops).run()
    except Exception as exc:  # noqa: BLE001 - a bug: reported as a status, never raised
        plan = Plan.failed(PlanStatus.ERROR, f"{type(exc).__name__}: {exc}")
    if plan.solved:
        plan = plan.moved((ox, oy), ends=(np.array(s), np.array(g), np.asarray(start, float), np.asarray(goal, float)))
    return TrueOptimum(plan, exact=plan.solved)


def _in_free(geometry: MapGeometry, idx: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Angles (any value) inside a free interval (widened by `FREE_SLACK`) of corners `idx`."""
    lo = geometry.free_lo[idx]
    hi = geometry.free_hi[idx]
    a = np.mod(angle, TWO_PI)[:, None]
    ok = (a >= lo - FREE_SLACK) & (a <= hi + FREE_SLACK)
    ok |= (a + TWO_PI >= lo - FREE_SLACK) & (a + TWO_PI <= hi + FREE_SLACK)
    ok |= (a - TWO_PI >= lo - FREE_SLACK) & (a - TWO_PI <= hi + FREE_SLACK)
    return ok.any(axis=1)


class _Search:
    """One query's A* over the tangent graph of the corner circles (local frame)."""

    def __init__(self, geometry: MapGeometry, start, goal, max_pops: int) -> None:
        self.m = geometry
        self.start = np.array(start, dtype=float)
        self.goal = np.array(goal, dtype=float)
        self.rho = geometry.rho
        self.n = geometry.n
        self.c = np.column_stack([geometry.cx, geometry.cy]) if self.n else np.zeros((0, 2))
        self.cxl = geometry.cx.tolist()
        self.cyl = geometry.cy.tolist()
        self.max_pops = max_pops
        self.circles: dict[tuple[int, int], tuple] = {}
        self.stats = {"corners": self.n, "expanded": 0, "segments_checked": 0, "circles": 0}

    def point_free(self, i: int, x: float, y: float) -> bool:
        nb = self.m.nb[i]
        if len(nb) == 0:
            return True
        d = points_squares_distance([x], [y], self.m.x0[nb], self.m.y0[nb], self.m.resolution)
        return bool(d.min() >= self.rho - TOL)

    def arc_clear(self, i: int, start: float, sweep: float) -> bool:
        if sweep <= ANGLE_EPS:
            return True
        mids = self.m.reps[i]
        return bisect.bisect_right(mids, start) >= bisect.bisect_left(mids, start + sweep)

    def segment_free(self, a, b) -> bool:
        self.stats["segments_checked"] += 1
        return self.m.segment_free(a, b)

    def make_circle(self, i: int) -> None:
        """Departures of circle i for both orientations, towards every corner circle (both
        arrival orientations) and the goal, whose tangent points lie in free arcs of both."""
        self.stats["circles"] += 1
        ci = self.c[i]
        rho = self.rho
        # cone prefilter: with equal radii the departure angle is beta - s1 pi/2 for the outer
        # tangent and within arcsin(2 rho / d) of it for the inner one (beta: direction to j)
        rel = self.c - ci
        d = np.hypot(rel[:, 0], rel[:, 1])
        beta = np.arctan2(rel[:, 1], rel[:, 0])
        with np.errstate(divide="ignore", invalid="ignore"):
            half = np.arcsin(np.clip(2.0 * rho / d, 0.0, 1.0)) + 1e-6
        lo_i = self.m.free_lo[i]
        hi_i = self.m.free_hi[i]
        parts = []
        for orientation in (1, -1):
            x = beta - orientation * (0.5 * math.pi)
            near = np.zeros(self.n, dtype=bool)
            for lo, hi in zip(lo_i.tolist(), hi_i.tolist()):
                if lo != lo:  # NaN: unused
                    continue
                near |= np.mod(x - (lo - half - FREE_SLACK), TWO_PI) <= (hi - lo) + 2.0 * (half + FREE_SLACK)
            near[i] = False
            parts.append(np.flatnonzero(near))
        cand_p, cand_m = parts
        k1, k2 = len(cand_p), len(cand_m)
        tj = np.concatenate([cand_p, cand_p, cand_m, cand_m])
        tc = np.concatenate([self.c[tj], np.tile(self.goal, (2, 1))])
        tr = np.concatenate([np.full(len(tj), rho), [0.0, 0.0]])
        target = np.concatenate([tj, [-1, -1]])
        s1 = np.concatenate([np.ones(2 * k1, dtype=int), -np.ones(2 * k2, dtype=int), [1, -1]])
        s2 = np.concatenate(
            [np.ones(k1, dtype=int), -np.ones(k1, dtype=int), np.ones(k2, dtype=int), -np.ones(k2, dtype=int), [1, 1]]
        )
        valid, phi1, phi2, p1, p2 = directed_tangents(ci, rho, s1, tc, tr, s2)
        valid &= _in_free(self.m, np.full(len(valid), i), phi1)
        rows = np.flatnonzero(valid)
        corner = target[rows] >= 0
        if corner.any():
            sub = rows[corner]
            ok = _in_free(self.m, target[sub], phi2[sub])
            rows = np.concatenate([sub[ok], rows[~corner]])
        # departures: exact point test against the cells near circle i
        nb = self.m.nb[i]
        if len(rows) and len(nb):
            d = points_squares_distance(p1[rows, 0], p1[rows, 1], self.m.x0[nb], self.m.y0[nb], self.m.resolution)
            rows = rows[d.min(axis=1) >= rho - TOL]
        angles = np.mod(phi1[rows], TWO_PI)
        arrive = np.mod(phi2[rows], TWO_PI)
        seglen = np.hypot(p2[rows, 0] - p1[rows, 0], p2[rows, 1] - p1[rows, 1])
        for orientation in (1, -1):
            part = np.flatnonzero(s1[rows] == orientation)
            order = part[np.argsort(angles[part], kind="stable")]
            r = rows[order]
            self.circles[(i, orientation)] = (
                angles[order].tolist(),
                target[r].tolist(),
                s2[r].tolist(),
                p1[r].tolist(),
                p2[r].tolist(),
                arrive[order].tolist(),
                seglen[order].tolist(),
            )

    def run(self) -> Plan:
        sx, sy = float(self.start[0]), float(self.start[1])
        gx, gy = float(self.goal[0]), float(self.goal[1])
        if self.segment_free(self.start, self.goal):
            seg = Segment(self.start, self.goal)
            return Plan(PlanStatus.SOLVED, np.array([self.start, self.goal]), seg.length, (seg,), self.stats)
        heap: list = []
        counter = 0
        n = self.n
        if n:
            orient = np.repeat([1, -1], n)
            valid, _, phi2, _, p2 = directed_tangents(
                self.start, 0.0, 1, np.tile(self.c, (2, 1)), np.full(2 * n, self.rho), orient
            )
            idx = np.tile(np.arange(n), 2)
            valid &= _in_free(self.m, idx, phi2)
            for row in np.flatnonzero(valid).tolist():
                x2, y2 = float(p2[row, 0]), float(p2[row, 1])
                gcost = math.hypot(x2 - sx, y2 - sy)
                f = gcost + math.hypot(x2 - gx, y2 - gy)
                j, s2 = row % n, (1 if row < n else -1)
                heap.append((f, counter, gcost, 0, (j, s2, float(phi2[row]) % TWO_PI, (x2, y2), (sx, sy)), None))
                counter += 1
        heapq.heapify(heap)
        best: dict = {}
        closed: set = set()
        made: set = set()
        pops = 0
        while heap:
            pops += 1
            if pops > self.max_pops:
                return Plan.failed(PlanStatus.LIMIT, f"more than {self.max_pops} pops", **self.stats)
            f, _, gcost, kind, payload, record = heapq.heappop(heap)
            if kind == 1:  # departure (i, s, k)
                if payload in closed:
                    continue
                closed.add(payload)
                self.stats["expanded"] += 1
                i, s, k = payload
                angles, target, s2l, p1l, p2l, arrive, seglen = self.circles[(i, s)]
                m = len(angles)
                if m > 1:
                    k2 = (k + 1) % m if s > 0 else (k - 1) % m
                    a, b = angles[k], angles[k2]
                    sweep = (b - a) % TWO_PI if s > 0 else (a - b) % TWO_PI
                    lo = a if s > 0 else b
                    key2 = (i, s, k2)
                    g2 = gcost + self.rho * sweep
                    if key2 not in closed and g2 < best.get(key2, math.inf) and self.arc_clear(i, lo, sweep):
                        best[key2] = g2
                        x, y = p1l[k2]
                        counter += 1
                        rec = (record, ("arc", i, a, s * sweep))
                        heapq.heappush(heap, (g2 + math.hypot(x - gx, y - gy), counter, g2, 1, key2, rec))
                x1, y1 = p1l[k]
                g2 = gcost + seglen[k]
                j = target[k]
                counter += 1
                if j < 0:
                    heapq.heappush(heap, (g2, counter, g2, 2, (x1, y1), record))
                else:
                    x2, y2 = p2l[k]
                    payload2 = (j, s2l[k], arrive[k], (x2, y2), (x1, y1))
                    heapq.heappush(heap, (g2 + math.hypot(x2 - gx, y2 - gy), counter, g2, 0, payload2, record))
            elif kind == 0:  # arrival on circle j
                j, s2, phi2, p2, p1 = payload
                self.stats["expanded"] += 1
                if not self.point_free(j, p2[0], p2[1]):
                    continue
                if not self.segment_free(p1, p2):
                    continue
                if j not in made:
                    made.add(j)
                    self.make_circle(j)
                angles, _, _, p1l, _, _, _ = self.circles[(j, s2)]
                m = len(angles)
                if m == 0:
                    continue
                if s2 > 0:
                    k = bisect.bisect_left(angles, phi2 - ANGLE_EPS) % m
                    sweep = (angles[k] - phi2) % TWO_PI
                    lo = phi2
                else:
                    k = (bisect.bisect_right(angles, phi2 + ANGLE_EPS) - 1) % m
                    sweep = (phi2 - angles[k]) % TWO_PI
                    lo = angles[k]
                if sweep > TWO_PI - ANGLE_EPS:
                    sweep = 0.0
                    lo = phi2 if s2 > 0 else angles[k]
                key2 = (j, s2, k)
                g2 = gcost + self.rho * sweep
                if key2 in closed or g2 >= best.get(key2, math.inf) or not self.arc_clear(j, lo, sweep):
                    continue
                best[key2] = g2
                x, y = p1l[k]
                counter += 1
                rec = ((record, ("seg", p1, p2)), ("arc", j, phi2, s2 * sweep))
                heapq.heappush(heap, (g2 + math.hypot(x - gx, y - gy), counter, g2, 1, key2, rec))
            else:  # goal candidate
                p1 = payload
                self.stats["expanded"] += 1
                if not self.segment_free(p1, (gx, gy)):
                    continue
                return self.finish((record, ("seg", p1, (gx, gy))))
        return Plan.failed(PlanStatus.NO_PATH, "the goal is not reachable from the start", **self.stats)

    def finish(self, record) -> Plan:
        pieces, _ = record_pieces(record, self.c, lambda i: self.rho)
        points = [self.start]
        for piece in pieces:
            if isinstance(piece, Segment):
                points.append(piece.b)
            else:
                points.extend(arc_samples(piece)[1:])
        points[-1] = self.goal
        pts = np.array(points)
        keep = np.ones(len(pts), dtype=bool)
        keep[1:] = np.hypot(*np.diff(pts, axis=0).T) > 1e-12
        keep[-1] = True
        pts = pts[keep]
        if len(pts) < 2:
            pts = np.array([self.start, self.goal])
        length = float(sum(p.length for p in pieces))
        return Plan(PlanStatus.SOLVED, pts, length, tuple(pieces), self.stats)


def arc_samples(arc: Arc, chord_error: float = CHORD_ERROR) -> list:
    """Points on `arc` from its start to its end, consecutive chords within `chord_error`
    (metres) of the arc."""
    r = arc.radius
    step = 2.0 * math.acos(max(-1.0, 1.0 - chord_error / r)) if chord_error < r else math.pi / 2
    step = min(step, math.pi / 8)
    k = max(1, int(math.ceil(abs(arc.sweep) / step)))
    return [arc.point_at(arc.start_angle + arc.sweep * t / k) for t in range(k + 1)]


def path_clearance(geometry: MapGeometry, waypoints) -> float:
    """Exact smallest distance (metres) from the polyline `waypoints` (user frame) to the
    occupied region (0 where it enters a cell or leaves the extent)."""
    pts = np.asarray(waypoints, dtype=float).reshape(-1, 2) - np.array(geometry.origin)
    if len(pts) == 0:
        return math.nan
    if not np.all(np.isfinite(pts)):
        return 0.0
    # a polyline that starts in the free space and leaves it crosses a boundary cell (the ring
    # round the extent included): the segment distances see it
    if float(geometry.clearance_points(pts[:1, 0], pts[:1, 1])[0]) == 0.0:
        return 0.0
    if len(pts) == 1:
        return float(geometry.clearance_points(pts[:, 0], pts[:, 1])[0])
    return min(geometry._nearest(pts[k : k + 1], pts[k + 1 : k + 2]) for k in range(len(pts) - 1))


def true_min_clearance(geometry: MapGeometry, waypoints) -> float:
    """`path_clearance` minus ``rho``: negative where the robot's footprint plus margin,
    following the polyline, would enter an occupied cell (or leave the extent)."""
    return path_clearance(geometry, waypoints) - geometry.rho
