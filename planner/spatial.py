"""A uniform grid over disks, to find quickly which disks a segment can enter.

Metres. Each disk is registered in every cell its bounding box overlaps, so a disk that a
segment enters is registered in some cell the segment crosses (the segment's points inside
the open disk include points interior to crossed cells). Cells are walked from the segment's
start with a grid traversal (Amanatides and Woo), so a blocked segment usually stops early.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from planner.geometry import segment_enters_disk
from planner.problem import TOL


@dataclass(frozen=True, eq=False)
class DiskGrid:
    """Disks ``centres (N, 2)``, ``radii (N,)`` binned into square cells of side `cell` (m)."""

    centres: np.ndarray
    radii: np.ndarray
    cell: float
    origin: tuple[float, float] = (0.0, 0.0)
    cells: dict = field(default_factory=dict)
    _xs: list = field(default_factory=list)
    _ys: list = field(default_factory=list)
    _rs: list = field(default_factory=list)

    @classmethod
    def build(cls, centres, radii, cell: float | None = None) -> DiskGrid:
        """Bin the disks; the default cell side is twice the largest radius (at least the
        mean spacing of the centres), so each disk sits in a handful of cells."""
        centres = np.asarray(centres, dtype=float).reshape(-1, 2)
        radii = np.asarray(radii, dtype=float).reshape(-1)
        n = len(radii)
        if cell is None:
            if n:
                span = np.ptp(centres, axis=0) + 2 * radii.max()
                spacing = math.sqrt(max(span[0] * span[1], 1e-12) / n)
                cell = max(2.0 * float(radii.max()), spacing, 1e-6)
            else:
                cell = 1.0
        origin = (
            (float(centres[:, 0].min() - radii.max()), float(centres[:, 1].min() - radii.max())) if n else (0.0, 0.0)
        )
        cells: dict[tuple[int, int], list[int]] = {}
        lo = np.floor((centres - radii[:, None] - origin) / cell).astype(int)
        hi = np.floor((centres + radii[:, None] - origin) / cell).astype(int)
        for k in range(n):
            for ix in range(lo[k, 0], hi[k, 0] + 1):
                for iy in range(lo[k, 1], hi[k, 1] + 1):
                    cells.setdefault((ix, iy), []).append(k)
        return cls(
            centres, radii, float(cell), origin, cells, centres[:, 0].tolist(), centres[:, 1].tolist(), radii.tolist()
        )

    def walk(self, a, b):
        """The cells ``(ix, iy)`` the segment ``a -> b`` crosses, in order from `a`."""
        ix, iy, jx, jy, step_x, step_y, t_max_x, t_max_y, t_dx, t_dy = self.traversal(a[0], a[1], b[0], b[1])
        for _ in range(abs(jx - ix) + abs(jy - iy) + 1):
            yield ix, iy
            if ix == jx and iy == jy:
                return
            if t_max_x < t_max_y:
                ix += step_x
                t_max_x += t_dx
            else:
                iy += step_y
                t_max_y += t_dy

    def traversal(self, ax: float, ay: float, bx: float, by: float) -> tuple:
        """The state `walk` starts from for the segment ``(ax, ay) -> (bx, by)`` (Amanatides
        and Woo): the first and last cells ``ix, iy, jx, jy``, the steps ``step_x, step_y``
        and the segment parameters ``t_max_x, t_max_y`` of the next cell boundaries and
        ``t_dx, t_dy`` between boundaries (infinite along an axis the segment does not move)."""
        h = self.cell
        gx = (ax - self.origin[0]) / h
        gy = (ay - self.origin[1]) / h
        hx = (bx - self.origin[0]) / h
        hy = (by - self.origin[1]) / h
        ix, iy = math.floor(gx), math.floor(gy)
        jx, jy = math.floor(hx), math.floor(hy)
        dx, dy = hx - gx, hy - gy
        step_x = 1 if dx > 0 else -1
        step_y = 1 if dy > 0 else -1
        t_max_x = ((ix + (dx > 0)) - gx) / dx if dx != 0 else math.inf
        t_max_y = ((iy + (dy > 0)) - gy) / dy if dy != 0 else math.inf
        t_dx = abs(1.0 / dx) if dx != 0 else math.inf
        t_dy = abs(1.0 / dy) if dy != 0 else math.inf
        return ix, iy, jx, jy, step_x, step_y, t_max_x, t_max_y, t_dx, t_dy

    def segment_blocker(self, a, b, skip: tuple[int, ...] = ()) -> tuple[int, int]:
        """The first disk found that segment ``a -> b`` enters (closer to its centre than
        ``R - TOL``), or -1; and the number of disk tests made. Disks in `skip` are not
        tested (e.g. the circles a tangent segment touches)."""
        ax, ay = float(a[0]), float(a[1])
        dx, dy = float(b[0]) - ax, float(b[1]) - ay
        dd = dx * dx + dy * dy
        xs, ys, rs = self._xs, self._ys, self._rs
        seen = set(skip)
        tests = 0
        cells = self.cells
        for key in self.walk((ax, ay), (ax + dx, ay + dy)):
            members = cells.get(key)
            if not members:
                continue
            for k in members:
                if k in seen:
                    continue
                seen.add(k)
                tests += 1
                if segment_enters_disk(ax, ay, dx, dy, dd, xs[k], ys[k], rs[k] - TOL):
                    return k, tests
        return -1, tests
