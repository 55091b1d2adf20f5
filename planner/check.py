"""The exact path checker: smallest clearance from a path to the planning disks.

Analytic, no sampling. Clearance of a path to disk i is ``min over the path of |p - C_i| - R_i``
(metres); the path's clearance is the minimum over all disks. Negative means the path enters
a disk; it *collides* only below ``-TOL`` (touching a boundary is allowed), give or take the
representation of its coordinates (`Clearance.slack`). Distances are computed in the disks'
local frame (`planner.problem.local_origin`), so the answer does not depend on where the map
lies. A clearance that is not a finite number (NaN where squares overflow, infinite
waypoints) fails closed: it collides.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner.geometry import arc_points_distance, segments_points_distance
from planner.problem import TOL, Arc, Segment, local_origin


@dataclass(frozen=True)
class Clearance:
    """Smallest clearance (metres), the disk where it occurs and the path element index
    (segment of the polyline, or piece). ``disk == -1`` when there are no disks.

    `slack` (metres) is how far the path's own coordinates can be from the path meant, from
    their floating-point representation alone: one unit in the last place of the largest
    coordinate (about 2e-9 m at 1e7 m, 4e-15 m at 20 m). The path collides only below
    ``-(TOL + slack)``, so a path that touches a disk is not called a collision because it
    was written down far from the origin."""

    value: float
    disk: int
    element: int
    slack: float = 0.0

    @property
    def collides(self) -> bool:
        """True below ``-(TOL + slack)``, and whenever disks exist but the clearance is not
        finite (a NaN `value` means the check could not be computed: never a pass)."""
        if self.disk < 0:
            return False
        return not (math.isfinite(self.value) and self.value >= -(TOL + self.slack))


NO_DISKS = Clearance(math.inf, -1, -1)


def polyline_clearance(waypoints, centres, radii) -> Clearance:
    """Clearance of the polyline ``(K, 2)`` to disks ``(N, 2)``/``(N,)``. One point is a
    degenerate polyline (its own clearance)."""
    found = _segment_gaps(waypoints, centres, radii)
    if found is None:
        return NO_DISKS
    gaps, slack = found.gaps, found.slack
    element, disk = np.unravel_index(int(np.argmin(gaps)), gaps.shape)
    return Clearance(float(gaps[element, disk]), int(disk), int(element), slack)


def _local(points: np.ndarray, centres, radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points and centres in the disks' local frame (`planner.problem.local_origin`), where
    distances are computed without the cancellation of large coordinates."""
    centres = np.asarray(centres, dtype=float).reshape(-1, 2)
    origin = local_origin(centres, radii)
    if not np.any(origin != 0.0):
        return points, centres
    return points - origin, centres - origin


@dataclass(frozen=True)
class _SegmentGaps:
    """A polyline's segments against disks: the polyline ``(K, 2)`` (a single point doubled),
    it and the centres in the disks' local frame, the radii, the ``(K - 1, N)`` gaps (distance
    to each centre minus the radius, metres) and the representation slack."""

    waypoints: np.ndarray
    local: np.ndarray
    centres: np.ndarray
    radii: np.ndarray
    gaps: np.ndarray
    slack: float


def _segment_gaps(waypoints, centres, radii) -> _SegmentGaps | None:
    """`_SegmentGaps` of a polyline and disks, or None when either is empty."""
    waypoints = np.asarray(waypoints, dtype=float).reshape(-1, 2)
    radii = np.asarray(radii, dtype=float).reshape(-1)
    if len(radii) == 0 or len(waypoints) == 0:
        return None
    if len(waypoints) == 1:
        waypoints = np.vstack([waypoints, waypoints])
    slack = _slack(waypoints)
    local, centres = _local(waypoints, centres, radii)
    gaps = segments_points_distance(local[:-1], local[1:], centres) - radii[None, :]
    return _SegmentGaps(waypoints, local, centres, radii, gaps, slack)


def _slack(points: np.ndarray) -> float:
    """One unit in the last place of the largest finite coordinate of `points` (metres)."""
    finite = np.abs(points[np.isfinite(points)])
    return math.ulp(float(finite.max())) if finite.size else 0.0


def pieces_clearance(pieces, centres, radii) -> Clearance:
    """Clearance of an exact path made of `Segment` and `Arc` pieces."""
    radii = np.asarray(radii, dtype=float).reshape(-1)
    if len(radii) == 0 or not pieces:
        return NO_DISKS
    best = NO_DISKS
    centres = np.asarray(centres, dtype=float).reshape(-1, 2)
    origin = local_origin(centres, radii)
    local = centres - origin
    slack = 0.0
    for index, piece in enumerate(pieces):
        if isinstance(piece, Segment):
            distances = segments_points_distance(piece.a - origin, piece.b - origin, local)[0]
            slack = max(slack, _slack(np.vstack([piece.a, piece.b])))
        elif isinstance(piece, Arc):
            distances = arc_points_distance(piece.centre - origin, piece.radius, piece.start_angle, piece.sweep, local)
            slack = max(slack, _slack(np.vstack([piece.centre])) + math.ulp(piece.radius))
        else:
            raise TypeError(f"not a path piece: {piece!r}")
        gaps = distances - radii
        disk = int(np.argmin(gaps))  # the first NaN, if any
        if math.isnan(gaps[disk]):
            return Clearance(math.nan, disk, index, slack)
        if gaps[disk] < best.value:
            best = Clearance(float(gaps[disk]), disk, index)
    return Clearance(best.value, best.disk, best.element, slack)


@dataclass(frozen=True)
class Entry:
    """Where a polyline first enters a planning disk: `point` ``(x, y)`` (metres) on that
    disk's boundary circle (the segment's first point when it starts inside the disk),
    `disk` its index and `element` the index of the segment."""

    point: tuple[float, float]
    disk: int
    element: int


def first_entry(waypoints, centres, radii) -> Entry | None:
    """The first place, walking the polyline ``(K, 2)`` from its start, where it enters a disk
    of ``(N, 2)``/``(N,)`` in the sense of `polyline_clearance` (deeper than ``TOL + slack``,
    a clearance that is not a finite number counting as an entry): the first segment that
    collides with some disk, and on it the earliest crossing of the boundary circle of the
    disks it collides with. None exactly when `polyline_clearance` says the path does not
    collide."""
    found = _segment_gaps(waypoints, centres, radii)
    if found is None:
        return None
    waypoints, local, centres, radii, gaps = found.waypoints, found.local, found.centres, found.radii, found.gaps
    entered = ~(gaps >= -(TOL + found.slack))  # NaN enters: fails closed, as `Clearance.collides`
    hit = np.flatnonzero(entered.any(axis=1))
    if len(hit) == 0:
        return None
    element = int(hit[0])
    a, d = local[element], local[element + 1] - local[element]
    best_t, best_disk = math.inf, -1
    for disk in np.flatnonzero(entered[element]).tolist():
        t = _entry_parameter(a, d, centres[disk], float(radii[disk]))
        if t < best_t:
            best_t, best_disk = t, disk
    start, end = waypoints[element], waypoints[element + 1]
    point = start + best_t * (end - start)
    return Entry((float(point[0]), float(point[1])), int(best_disk), element)


def _entry_parameter(a: np.ndarray, d: np.ndarray, centre: np.ndarray, radius: float) -> float:
    """The smallest t in [0, 1] where ``a + t d`` reaches the circle (`centre`, `radius`):
    0 when `a` lies inside it; the foot of the perpendicular when rounding leaves the
    segment just short of the circle."""
    f = a - centre
    ff, dd = float(f @ f), float(d @ d)
    if not ff > radius * radius or dd == 0.0:
        return 0.0
    b = float(f @ d)
    disc = b * b - dd * (ff - radius * radius)
    t = -b / dd if not disc > 0.0 else (-b - math.sqrt(disc)) / dd
    return min(max(t, 0.0), 1.0)
