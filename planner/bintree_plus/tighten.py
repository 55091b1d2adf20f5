"""Tightening of the search's path (fix 3, second half): shortcuts and exact re-wrapping.

Metres and radians, angles counter-clockwise. `Tightener.shortcut` drops waypoints where a
straight leg is free; `Tightener.rewrap` rebuilds each run of waypoints around one disk from
the exact tangent points of its neighbours, with circumscribed pieces of at most `tight_step`
radians, around the disk the path between those neighbours rests on (the run's own, or the
first one the straight leg between them enters). Every change is checked against all disks
and kept only when collision-free and shorter, so tightening never creates a collision.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from planner.bintree_plus.circles import tangent_angle
from planner.bintree_plus.disks import DiskSet
from planner.clusters import TWO_PI
from planner.geometry import segments_enter_disks, segments_points_distance
from planner.problem import TOL, polyline_length


class Tightener:
    """Shortens a path ``points`` (list of ``(2,)``) with ``labels`` (the disk each point
    wraps, -1 for none) without ever letting a leg enter a disk of `disks`."""

    def __init__(self, disks: DiskSet, tight_step: float, gaps: dict | None = None, near=None) -> None:
        """`near` (optional): ``near(disk)``, the disks that come within ``rho`` of the disk's
        centre plus their radius, for a ``rho`` of at least ``R / cos(tight_step / 2)``
        (`Polygons.near` of polygons of no more than ``2 pi / tight_step`` sides): the only
        disks a rebuilt run's inner legs can enter."""
        self.disks = disks
        self.tight_step = tight_step
        self._gaps: dict[int, list] = {} if gaps is None else gaps  # shared by a world's calls
        self.near = near

    def shortcut(self, points: list, labels: list, window: int = 8):
        """Greedy: from each kept point, jump to the farthest of the next `window` points in
        free view (tested in one vectorised pass per point, against the disks near them; on
        maps with the grid, leg by leg from the farthest point back, which stops at the first
        free one: each leg against the disks the path wraps in between, then through the grid)."""
        d = self.disks
        n = len(points)
        if n <= 2:
            return points, labels
        pts = np.array(points)
        out_p, out_l = [points[0]], [labels[0]]
        if n * n * max(d.n, 1) <= 40000:  # small: every pair in one pass
            ii, jj = np.triu_indices(n, k=2)
            d.checks += len(ii)
            free = np.zeros((n, n), dtype=bool)
            if d.n:
                dist = segments_points_distance(pts[ii], pts[jj], d.centres)
                free[ii, jj] = ~np.any(dist < d.limits[None, :], axis=1)
            else:
                free[ii, jj] = True
            i = 0
            while i < n - 1:
                j = n - 1
                while j > i + 1 and not free[i, j]:
                    j -= 1
                out_p.append(points[j])
                out_l.append(labels[j])
                i = j
            return out_p, out_l
        i = 0
        if d.grid is not None:  # a large map: leg by leg through the grid, farthest first
            xy = pts.tolist()
            blocker, free = d._grid_first_blocker, d.local_free
            while i < n - 1:
                j = i + 1
                last = min(n - 1, i + window)
                d.checks += max(0, last - i - 1)
                ax, ay = xy[i]
                for k in range(last, i + 1, -1):
                    # the disks wrapped in between first (the likely blockers; the walk's
                    # arithmetic), then the walk
                    bx, by = xy[k]
                    wrapped = {label for label in labels[i + 1 : k] if label >= 0}
                    if free(ax, ay, bx, by, wrapped) and blocker(xy[i], xy[k]) < 0:
                        j = k
                        break
                out_p.append(points[j])
                out_l.append(labels[j])
                i = j
            return out_p, out_l
        while i < n - 1:
            j = i + 1
            last = min(n - 1, i + window)
            if last >= i + 2:
                block = pts[i : last + 1]
                centres, limits = d.culled(block.min(axis=0), block.max(axis=0))
                ends = pts[i + 2 : last + 1]
                d.checks += len(ends)
                if len(limits):
                    dist = segments_points_distance(np.broadcast_to(pts[i], ends.shape), ends, centres)
                    free = np.flatnonzero(~np.any(dist < limits[None, :], axis=1))
                else:
                    free = np.arange(len(ends))
                if len(free):
                    j = i + 2 + int(free[-1])
            out_p.append(points[j])
            out_l.append(labels[j])
            i = j
        return out_p, out_l

    def rewrap(self, points: list, labels: list):
        """Rebuild every run of waypoints around one disk from the exact tangent points of
        the run's neighbours, with pieces of at most `tight_step`, around that disk or the
        disk the taut string rests on instead (`_rebuild`); keep it if free and shorter.
        Returns the new path and whether anything changed."""
        out_p, out_l = [points[0]], [labels[0]]
        i, n = 1, len(points)
        changed = False
        last_start = None  # where the previous run begins in out_p
        while i < n - 1:
            disk = labels[i]
            k = i
            while k + 1 < n - 1 and labels[k + 1] == disk:
                k += 1
            run = points[i : k + 1]
            prev, nxt = out_p[-1], points[k + 1]
            if disk >= 0 and last_start is not None and last_start >= 1:
                # does the path still need the previous disk at all? wrap this one from
                # the point before the previous run
                before = out_p[last_start - 1]
                old = [*out_p[last_start - 1 :], *run, nxt]
                skip = self._free_wrap(before, nxt, disk, run, old, keep_clear=out_l[last_start])
                if skip is not None:
                    del out_p[last_start:], out_l[last_start:]
                    out_p.extend(skip)
                    out_l.extend([disk] * len(skip))
                    changed = True
                    last_start = None if len(skip) == 0 else len(out_p) - len(skip)
                    i = k + 1
                    continue
            rebuilt = self._rebuild(prev, nxt, disk, run) if disk >= 0 else None
            if rebuilt is not None:
                run, disk = rebuilt
                changed = True
            if disk >= 0 and len(run):
                last_start = len(out_p)
            out_p.extend(run)
            out_l.extend([disk] * len(run))
            i = k + 1
        out_p.append(points[-1])
        out_l.append(labels[-1])
        return out_p, out_l, changed

    def _rebuild(self, prev, nxt, disk: int, run: list):
        """The run of waypoints around `disk` between `prev` and `nxt` rebuilt, as ``(points,
        disk)``: wrapped around `disk` itself, or where that wrap is not free, around the
        blocker of the straight leg prev -> nxt instead (`DiskSet.first_blocker`: the first disk
        it enters, or with `first_entered` off the seed's choice). A taut string rests on that
        one: the search's waypoints are the extremes of the obstacle in its way, which need not
        be the disks a shortest path touches. None when neither wrap is free and shorter."""
        old = [prev, *run, nxt]
        new = self._free_wrap(prev, nxt, disk, run, old)
        if new is not None:
            return new, disk
        other = self.disks.first_blocker(prev, nxt)
        if other < 0 or other == disk:
            return None
        new = self._free_wrap(prev, nxt, other, run, old)
        return (new, other) if new else None  # (an empty wrap would be the blocked leg itself)

    def _free_wrap(self, a, b, disk: int, run: list, old: list, keep_clear: int | None = None):
        """`wrap` of `run` around `disk` from a to b, as a list of corners, where the polyline
        a, corners, b is shorter than `old` and free (`_wrap_free`; with `keep_clear`, first
        `_misses` of that disk, the quick refusal); else None."""
        new = self.wrap(a, b, disk, run)
        if new is None or not _shorter([a, *new, b], old):
            return None
        cand = np.vstack([a[None, :], new, b[None, :]]) if len(new) else np.vstack([a, b])
        if keep_clear is not None and not self._misses(cand, keep_clear):
            return None
        return list(new) if self._wrap_free(cand, disk) else None

    def _misses(self, cand: np.ndarray, disk: int) -> bool:
        """No leg of the polyline ``cand`` enters `disk`: the quick refusal of a run that would
        drop the disk the path needs. The arithmetic of the exact tests, so a False here is a
        False in `_wrap_free` (whose grid walks also pass over a disk far enough from a leg's
        line before the exact test, which can differ only for a disk whose limit ``R - TOL`` is
        a few nanometres; there this refusal agrees with the final `DiskSet.path_free`)."""
        xy = cand.tolist()
        free = self.disks.local_free
        return all(free(ax, ay, bx, by, (disk,)) for (ax, ay), (bx, by) in zip(xy, xy[1:]))

    def _wrap_free(self, cand: np.ndarray, disk: int) -> bool:
        """`DiskSet.polyline_free` of a rebuilt run ``cand`` (an end, corners around `disk`
        from `wrap`, an end): with `near` and the grid, its first and last legs through the
        grid and the legs between the corners (chords of a circle of radius at most
        ``R / cos(tight_step / 2)``) against `disk` and ``near(disk)`` only, in one numpy pass."""
        d = self.disks
        if self.near is None or d.grid is None or len(cand) <= 5:
            return d.polyline_free(cand)
        d.checks += len(cand) - 1
        xy = cand.tolist()
        if d._grid_first_blocker(xy[0], xy[1]) >= 0 or d._grid_first_blocker(xy[-2], xy[-1]) >= 0:
            return False
        ks = [disk, *self.near(disk)]
        inner = cand[1:-1]
        return not bool(segments_enter_disks(inner[:-1], inner[1:], d.centres[ks], d.limits[ks]).any())

    def wrap(self, prev, nxt, disk: int, run) -> np.ndarray | None:
        """Circumscribed points ``(K, 2)`` around `disk` from the tangent point seen from
        `prev` to the one seen from `nxt`, turning the way `run` turns (K = 0: a straight
        leg suffices); None when `run` does not turn or a piece would reach 90 degrees."""
        d = self.disks
        cx, cy, r = d.cxl[disk], d.cyl[disk], d.rl[disk]
        # plain Python: these are a few points, where numpy's per-call overhead dominates
        angles = [math.atan2(float(q[1]) - cy, float(q[0]) - cx) for q in (prev, *run, nxt)]
        total = 0.0
        for a0, a1 in zip(angles, angles[1:]):
            total += (a1 - a0 + math.pi) % TWO_PI - math.pi
        if abs(total) < 1e-12:
            return None
        s = 1 if total > 0 else -1
        c = (cx, cy)
        tp, ap = tangent_angle(prev, c, r)
        tn, an = tangent_angle(nxt, c, r)
        arrive = tp + s * ap
        leave = tn - s * an
        sweep = (s * (leave - arrive)) % TWO_PI
        estimate = abs(total) - ap - an
        if abs(sweep - TWO_PI - estimate) < abs(sweep - estimate):
            sweep -= TWO_PI
        if sweep <= 1e-12:
            return np.zeros((0, 2))
        # tangent breakpoints: the ends, and the direction of every narrow gap to a neighbour
        # within the sweep (a corner there would enter the neighbour)
        cuts = sorted({0.0, sweep, *(t for t in ((s * (g - arrive)) % TWO_PI for g in self.gaps(disk)) if t < sweep)})
        out: list = []
        for lo, hi in itertools.pairwise(cuts):
            pieces = max(1, math.ceil((hi - lo) / self.tight_step))
            h = (hi - lo) / pieces
            if h >= math.pi / 2:
                return None
            rho = r / math.cos(h / 2)
            out.extend(
                [
                    cx + rho * math.cos(arrive + s * (lo + (k + 0.5) * h)),
                    cy + rho * math.sin(arrive + s * (lo + (k + 0.5) * h)),
                ]
                for k in range(pieces)
            )
        return np.array(out)

    def gaps(self, disk: int) -> list:
        """Directions (radians) from `disk`'s centre to the neighbours whose gap to it is
        narrower than a tightening corner's overshoot but not an overlap beyond ``TOL``."""
        out = self._gaps.get(disk)
        if out is None:
            d = self.disks
            r = d.rl[disk]
            reach = r / math.cos(self.tight_step / 2) - r
            cand = d.arrays.around_disk(disk, reach)
            if cand is None:
                cand = np.arange(d.n)
            gap = np.hypot(d.cx[cand] - d.cx[disk], d.cy[cand] - d.cy[disk]) - d.radii[cand] - r
            gap[cand == disk] = math.inf
            near = cand[(gap >= -TOL) & (gap < reach) & (d.radii[cand] > TOL)]
            out = [math.atan2(d.cyl[k] - d.cyl[disk], d.cxl[k] - d.cxl[disk]) for k in near.tolist()]
            self._gaps[disk] = out
        return out


def _shorter(cand: list, old: list) -> bool:
    """``polyline_length(cand) < polyline_length(old) - 1e-12`` (points as rows ``(2,)``),
    decided from plain-Python sums of the legs where they differ by more than a bound on
    the rounding of both ways of summing (``1e-15`` of the total length per point), else by
    `polyline_length` itself: the same answer, without numpy for all but near-ties."""
    lc, lo = _length(cand), _length(old)
    slack = 1e-15 * (len(cand) + len(old) + 2) * (lc + lo)
    if lc < lo - 1e-12 - slack:
        return True
    if lc > lo - 1e-12 + slack:
        return False
    return polyline_length(np.vstack(cand)) < polyline_length(np.vstack(old)) - 1e-12


def _length(points: list) -> float:
    """The length of the polyline through `points` (rows ``(2,)``), leg after leg."""
    total = 0.0
    hypot = math.hypot
    px, py = float(points[0][0]), float(points[0][1])
    for q in points[1:]:
        qx, qy = float(q[0]), float(q[1])
        total += hypot(qx - px, qy - py)
        px, py = qx, qy
    return total
