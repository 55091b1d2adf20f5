"""The disks of one planning call and the blocking tests on them (fixes 1 and 2).

Metres. A segment is *blocked* by a disk when it comes closer to the centre than
``R - TOL`` (touching is allowed). `DiskSet.first_blocker` answers which disk a segment
enters first; small maps are tested in plain Python, mid-sized ones with numpy, large ones
through a uniform grid (`planner.spatial.DiskGrid`).
"""

from __future__ import annotations

import bisect
import math

import numpy as np

from planner.geometry import segment_enters_disk, segments_enter_disks
from planner.problem import TOL, Problem, World
from planner.spatial import DiskGrid

Point = np.ndarray | tuple[float, float]
"""A point ``(x, y)`` in metres: an array or a tuple of floats."""

PYTHON_BELOW = 24  # up to this many disks, blocking tests run in plain Python


class DiskArrays:
    """A world's disks as `bintree-plus` reads them, derived once per world: numpy arrays,
    plain lists and the blocking limits ``R - TOL``."""

    def __init__(self, world: World) -> None:
        self.centres = np.asarray(world.centres, dtype=float)
        self.radii = np.asarray(world.radii, dtype=float)
        self.n = len(self.radii)
        limits = self.radii - TOL
        self.limits = limits
        self.limit2 = np.where(limits > 0.0, limits * limits, -1.0)
        self.cx = self.centres[:, 0].copy()
        self.cy = self.centres[:, 1].copy()
        self.cxl, self.cyl, self.liml = self.cx.tolist(), self.cy.tolist(), limits.tolist()
        self.rl = self.radii.tolist()
        self.rmax = float(self.radii.max()) if self.n else 0.0
        self._grid: DiskGrid | None = None
        self._rows: dict | None = None
        self._by_x: tuple[np.ndarray, list] | None = None
        self._pairs: tuple | None = None  # (): too many pairs

    @classmethod
    def of(cls, world: World) -> DiskArrays:
        return world.derived("bintree_plus.disks", cls)

    def grid(self) -> DiskGrid:
        """The uniform grid over the disks (built on first use)."""
        if self._grid is None:
            self._grid = DiskGrid.build(self.centres, self.radii)
        return self._grid

    def cell_rows(self) -> dict:
        """The grid's cells as `DiskSet.first_blocker` reads them: for each cell, a tuple of
        ``(k, x, y, limit, limit^2, R)`` per disk k registered in it (metres), in the grid's
        order, without the disks whose blocking limit ``R - TOL`` is not positive (they block
        nothing). Made once per world, on first use."""
        if self._rows is None:
            cx, cy, lim, r = self.cxl, self.cyl, self.liml, self.rl
            self._rows = {
                key: tuple((k, cx[k], cy[k], lim[k], lim[k] * lim[k], r[k]) for k in members if lim[k] > 0.0)
                for key, members in self.grid().cells.items()
            }
        return self._rows

    def by_x(self) -> tuple[np.ndarray, list]:
        """The disks' indices sorted by centre x and those x as a plain list (for `bisect`),
        made once per world."""
        if self._by_x is None:
            order = np.argsort(self.cx, kind="stable")
            self._by_x = (order, self.cx[order].tolist())
        return self._by_x

    def close_pairs(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Index arrays ``(i, j)``, ``i < j``, of every pair of disks whose centres are closer
        than `PAIR_REACH` times the largest radius (so every pair of disks that overlap, or
        whose circumscribed polygons of 6 or more sides reach into each other), and some
        farther ones: the centres are binned into square cells of that side and each cell is
        paired with itself and its neighbours (numpy only). Made once; None when the pairs
        would be more than `MAX_PAIRS_PER_DISK` per disk (a few very large disks)."""
        if self._pairs is not None:
            return self._pairs or None
        empty = np.zeros(0, dtype=np.int64)
        n = self.n
        reach = PAIR_REACH * self.rmax
        if n < 2 or not reach > 0.0:
            self._pairs = (empty, empty)
            return self._pairs
        ix = np.floor((self.cx - self.cx.min()) / reach).astype(np.int64)
        iy = np.floor((self.cy - self.cy.min()) / reach).astype(np.int64)
        rows = int(iy.max()) + 3  # a key per cell, with room for a neighbour row on each side
        key = ix * rows + (iy + 1)
        order = np.argsort(key, kind="stable")
        sorted_key = key[order]
        spans = []
        for ox, oy in ((0, 0), (1, -1), (1, 0), (1, 1), (0, 1)):
            near = key + ox * rows + oy
            lo = np.searchsorted(sorted_key, near, side="left")
            spans.append((ox == 0 and oy == 0, lo, np.searchsorted(sorted_key, near, side="right") - lo))
        if sum(int(counts.sum()) for _same, _lo, counts in spans) > MAX_PAIRS_PER_DISK * n:
            self._pairs = ()
            return None
        firsts, seconds = [], []
        for same, lo, counts in spans:
            total = int(counts.sum())
            if total == 0:
                continue
            first = np.repeat(np.arange(n, dtype=np.int64), counts)
            offsets = np.arange(total, dtype=np.int64) - np.repeat(np.cumsum(counts) - counts, counts)
            second = order[np.repeat(lo, counts) + offsets]
            if same:
                keep = first < second
                first, second = first[keep], second[keep]
            firsts.append(np.minimum(first, second))
            seconds.append(np.maximum(first, second))
        self._pairs = (np.concatenate(firsts), np.concatenate(seconds)) if firsts else (empty, empty)
        return self._pairs

    def around(self, x: float, y: float, reach: float) -> np.ndarray | None:
        """Sorted indices of the disks whose bounding box meets the square of half-side
        `reach` (m) around ``(x, y)``, from the grid (a superset of the disks whose centre
        is within `reach`); None on maps below `GRID_AROUND` disks (then: every disk)."""
        if self.n < GRID_AROUND or self.n == 0:
            return None
        grid = self.grid()
        h, (ox, oy), cells = grid.cell, grid.origin, grid.cells
        found: set = set()
        for ix in range(math.floor((x - reach - ox) / h), math.floor((x + reach - ox) / h) + 1):
            for iy in range(math.floor((y - reach - oy) / h), math.floor((y + reach - oy) / h) + 1):
                members = cells.get((ix, iy))
                if members:
                    found.update(members)
        return np.array(sorted(found), dtype=np.int64)

    def around_disk(self, i: int, extra: float) -> np.ndarray | None:
        """`around` the centre of disk i with reach ``R_i + extra + R_max`` (every disk that
        comes within `extra` of disk i), or None on small maps."""
        return self.around(self.cxl[i], self.cyl[i], self.rl[i] + extra + self.rmax)


GRID_AROUND = 256
"""From this many disks on, the disks near a disk are found through the grid (and a prepared
world labels every cluster and fills every polygon at once)."""
PAIR_REACH = 1.0 + 1.0 / math.cos(math.pi / 6) + 1e-6
"""`DiskArrays.close_pairs` finds the disks closer than this many largest radii: a disk and
the circumscribed polygon (6 sides or more) of another."""
MAX_PAIRS_PER_DISK = 64
LINE_MARGIN = 1e-6
"""`DiskSet.first_blocker`'s quick line test passes over a disk only where the squared
distance of its centre from the segment's line exceeds its squared limit by this fraction."""


def _grid(world: World) -> DiskGrid:
    return DiskArrays.of(world).grid()


class DiskSet:
    """Centres, radii and limits of a problem's disks, in numpy arrays and plain lists, with
    the segment-blocking tests. A per-call helper (counts its segment tests in `checks`) over
    the world's `DiskArrays` and grid, which every call on the world shares."""

    def __init__(self, problem: Problem, first_entered: bool, grid_from: int) -> None:
        self.first_entered = first_entered
        arrays = DiskArrays.of(problem.world)
        self.arrays = arrays
        self.centres, self.radii, self.n = arrays.centres, arrays.radii, arrays.n
        self.limits, self.limit2 = arrays.limits, arrays.limit2
        self.cx, self.cy = arrays.cx, arrays.cy
        self.cxl, self.cyl, self.liml, self.rl = arrays.cxl, arrays.cyl, arrays.liml, arrays.rl
        use_grid = first_entered and self.n >= grid_from
        self.grid: DiskGrid | None = problem.world.derived("bintree_plus.grid", _grid) if use_grid else None
        self.rows: dict = arrays.cell_rows() if use_grid else {}
        self.checks = 0

    # ----------------------------------------------------------------- first blocker
    def first_blocker(self, a: Point, b: Point) -> int:
        """The disk segment a -> b enters (closer than ``R - TOL``) first, or -1. With
        `first_entered` off, the seed's rule: the blocker whose centre is nearest to a. Points are
        arrays or ``(x, y)`` tuples (metres)."""
        self.checks += 1
        if self.n == 0:
            return -1
        if self.grid is not None:
            return self._grid_first_blocker(a, b)
        if self.n <= PYTHON_BELOW and self.first_entered:
            return self._py_first_blocker(float(a[0]), float(a[1]), float(b[0]), float(b[1]))
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        blocked = segments_enter_disks(a, b, self.centres, self.limits)[0]
        if not blocked.any():
            return -1
        idx = np.flatnonzero(blocked)
        if len(idx) == 1:
            return int(idx[0])
        ax, ay = float(a[0]), float(a[1])
        dx, dy = float(b[0]) - ax, float(b[1]) - ay
        dd = dx * dx + dy * dy
        rx, ry = self.cx[idx] - ax, self.cy[idx] - ay
        if not self.first_entered or dd == 0.0:
            return int(idx[np.argmin(rx**2 + ry**2)])
        along = (rx * dx + ry * dy) / math.sqrt(dd)
        perp2 = np.maximum(rx**2 + ry**2 - along**2, 0.0)
        entry = along - np.sqrt(np.maximum(self.radii[idx] ** 2 - perp2, 0.0))
        return int(idx[np.argmin(entry)])

    def _entry(self, k: int, ax: float, ay: float, dx: float, dy: float, dd: float, length: float) -> float:
        """Distance along the segment ``a -> a + (dx, dy)`` at which it enters disk `k`
        (``dd = dx^2 + dy^2``, ``length = sqrt(dd)``), or infinity when it does not enter it
        (closer than the blocking limit nowhere)."""
        limit = self.liml[k]
        if limit <= 0.0:
            return math.inf
        px, py = self.cxl[k] - ax, self.cyl[k] - ay
        proj = px * dx + py * dy
        t = proj / dd if dd > 0.0 else 0.0
        t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
        ex, ey = px - t * dx, py - t * dy
        if ex * ex + ey * ey >= limit * limit:
            return math.inf
        if length <= 0.0:
            return 0.0
        along = proj / length
        perp2 = max(px * px + py * py - along * along, 0.0)
        radius = self.rl[k]
        return along - math.sqrt(max(radius * radius - perp2, 0.0))

    def _py_first_blocker(self, ax: float, ay: float, bx: float, by: float) -> int:
        """`first_blocker` in plain Python, faster than numpy for a few disks."""
        dx, dy = bx - ax, by - ay
        dd = dx * dx + dy * dy
        length = math.sqrt(dd)
        best, best_entry = -1, math.inf
        for k in range(self.n):
            entry = self._entry(k, ax, ay, dx, dy, dd, length)
            if entry < best_entry:
                best, best_entry = k, entry
        return best

    def _grid_first_blocker(self, a: Point, b: Point) -> int:
        """`first_blocker` through the uniform grid (`planner.spatial.DiskGrid`): cells are
        walked from a in the order of `DiskGrid.walk` (from `DiskGrid.traversal`, with the
        entry test `_entry` written out in one loop over the cells' rows of
        `DiskArrays.cell_rows`: this is the planner's innermost loop). Once a blocker is found,
        the walk ends with the cell whose far boundary lies beyond its entry point, since a
        disk entered earlier is registered in a cell crossed before. A disk registered in
        several cells is tested in each (quicker than remembering it; an equal entry never
        replaces the first found). A disk whose centre lies farther from the segment's line
        than its limit (with a relative margin of `LINE_MARGIN` on the squared distance, far
        above rounding) is passed over before the exact test, which decides the rest."""
        grid = self.grid
        assert grid is not None  # called only when the grid is built
        ax, ay = float(a[0]), float(a[1])
        dx, dy = float(b[0]) - ax, float(b[1]) - ay
        dd = dx * dx + dy * dy
        length = math.sqrt(dd)
        line = dd * (1.0 + LINE_MARGIN) if dd > 0.0 else -1.0  # < 0: no line test (a point)
        rows = self.rows
        # cells (ix, iy) to (jx, jy); t_max_*: the segment parameter (0 at a, 1 at b) of the
        # next cell boundary along each axis
        ix, iy, jx, jy, step_x, step_y, t_max_x, t_max_y, t_dx, t_dy = grid.traversal(ax, ay, ax + dx, ay + dy)
        best, best_entry, stop = -1, math.inf, 2.0
        for _ in range(abs(jx - ix) + abs(jy - iy) + 1):
            cell = rows.get((ix, iy))
            if cell:
                for k, kx, ky, limit, limit2, radius in cell:
                    px, py = kx - ax, ky - ay
                    cross = px * dy - py * dx
                    if cross * cross >= limit2 * line >= 0.0:
                        continue  # the whole line passes outside the limit
                    proj = px * dx + py * dy
                    t = proj / dd if dd > 0.0 else 0.0
                    t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
                    ex, ey = px - t * dx, py - t * dy
                    if ex * ex + ey * ey >= limit * limit:
                        continue
                    if length <= 0.0:
                        entry = 0.0
                    else:
                        along = proj / length
                        perp2 = max(px * px + py * py - along * along, 0.0)
                        entry = along - math.sqrt(max(radius * radius - perp2, 0.0))
                    if entry < best_entry:
                        best, best_entry = k, entry
                        stop = entry / length if length > 0.0 else 0.0
            # the cell just walked reaches the segment parameter min(t_max_x, t_max_y)
            if t_max_x < t_max_y:
                if t_max_x >= stop:
                    break
                ix += step_x
                t_max_x += t_dx
            else:
                if t_max_y >= stop or (ix == jx and iy == jy):
                    break
                iy += step_y
                t_max_y += t_dy
        return best

    def local_free(self, ax: float, ay: float, bx: float, by: float, disks) -> bool:
        """Segment a -> b enters none of `disks` (a short list: plain Python)."""
        dx, dy = bx - ax, by - ay
        dd = dx * dx + dy * dy
        cx, cy, lim = self.cxl, self.cyl, self.liml
        for k in disks:
            if segment_enters_disk(ax, ay, dx, dy, dd, cx[k], cy[k], lim[k]):
                return False
        return True

    # ----------------------------------------------------------------- whole polylines
    def polyline_free(self, points: np.ndarray) -> bool:
        """No leg of the polyline ``(K, 2)`` enters a disk: leg by leg through the grid or
        in plain Python for a few legs (where numpy's call overhead dominates), else vectorised (disks culled by
        bounding box on large maps)."""
        self.checks += len(points) - 1
        if self.n == 0:
            return True
        legs = len(points) - 1
        if (self.grid is not None and legs <= 4) or legs * self.n <= 160:
            xy = points.tolist()
            everything = range(self.n)
            for (ax, ay), (bx, by) in zip(xy, xy[1:]):
                if self.grid is not None:
                    if self._grid_first_blocker((ax, ay), (bx, by)) >= 0:
                        return False
                elif not self.local_free(ax, ay, bx, by, everything):
                    return False
            return True
        centres, limits = self.culled(points.min(axis=0), points.max(axis=0))
        if len(limits) == 0:
            return True
        return not bool(segments_enter_disks(points[:-1], points[1:], centres, limits).any())

    def culled(self, lo: np.ndarray, hi: np.ndarray):
        """Centres and limits of the disks whose bounding box meets the box ``lo, hi``."""
        if self.n <= 64:
            return self.centres, self.limits
        # the disks whose centre x lies within the largest radius of the box's x range (a
        # slab of the disks sorted by x; 1 micrometre to spare), then the exact box test
        order, xs = self.arrays.by_x()
        spare = self.arrays.rmax + 1e-6
        cand = order[bisect.bisect_left(xs, float(lo[0]) - spare) : bisect.bisect_right(xs, float(hi[0]) + spare)]
        cx, cy, radii = self.cx[cand], self.cy[cand], self.radii[cand]
        keep = (cx + radii > lo[0]) & (cx - radii < hi[0]) & (cy + radii > lo[1]) & (cy - radii < hi[1])
        rows = np.sort(cand[keep])  # in index order, as a pass over every disk finds them
        return self.centres[rows], self.limits[rows]

    def path_free(self, waypoints: np.ndarray, chunk: int = 16) -> bool:
        """The final exact check: no leg enters a disk (``polyline_clearance >= -TOL``),
        tested in chunks of legs against the disks whose bounding box meets the chunk's."""
        self.checks += len(waypoints) - 1
        if self.n == 0:
            return True
        if self.n <= 64:
            return self._vector_free(waypoints, self.centres, self.limits)
        for k in range(0, len(waypoints) - 1, chunk):
            part = waypoints[k : k + chunk + 1]
            if not self._vector_free(part, *self.culled(part.min(axis=0), part.max(axis=0))):
                return False
        return True

    @staticmethod
    def _vector_free(points: np.ndarray, centres: np.ndarray, limits: np.ndarray) -> bool:
        """No leg of `points` comes closer than `limits` to `centres` (one numpy pass)."""
        if len(limits) == 0:
            return True
        return not bool(segments_enter_disks(points[:-1], points[1:], centres, limits).any())
