"""The exact path checker: smallest clearance from a path to the planning disks.

Analytic, no sampling. Clearance of a path to disk i is ``min over the path of |p - C_i| - R_i``
(metres); the path's clearance is the minimum over all disks. Negative means the path enters
a disk; it *collides* only below ``-TOL`` (touching a boundary is allowed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner.geometry import arc_points_distance, segments_points_distance
from planner.problem import TOL, Arc, Problem, Segment


@dataclass(frozen=True)
class Clearance:
    """Smallest clearance (metres), the disk where it occurs and the path element index
    (segment of the polyline, or piece). ``disk == -1`` when there are no disks."""

    value: float
    disk: int
    element: int

    @property
    def collides(self) -> bool:
        return self.value < -TOL


NO_DISKS = Clearance(math.inf, -1, -1)


def polyline_clearance(waypoints, centres, radii) -> Clearance:
    """Clearance of the polyline ``(K, 2)`` to disks ``(N, 2)``/``(N,)``. One point is a
    degenerate polyline (its own clearance)."""
    waypoints = np.asarray(waypoints, dtype=float).reshape(-1, 2)
    radii = np.asarray(radii, dtype=float).reshape(-1)
    if len(radii) == 0 or len(waypoints) == 0:
        return NO_DISKS
    if len(waypoints) == 1:
        waypoints = np.vstack([waypoints, waypoints])
    gaps = segments_points_distance(waypoints[:-1], waypoints[1:], centres) - radii[None, :]
    element, disk = np.unravel_index(int(np.argmin(gaps)), gaps.shape)
    return Clearance(float(gaps[element, disk]), int(disk), int(element))


def pieces_clearance(pieces, centres, radii) -> Clearance:
    """Clearance of an exact path made of `Segment` and `Arc` pieces."""
    radii = np.asarray(radii, dtype=float).reshape(-1)
    if len(radii) == 0 or not pieces:
        return NO_DISKS
    best = NO_DISKS
    for index, piece in enumerate(pieces):
        if isinstance(piece, Segment):
            distances = segments_points_distance(piece.a, piece.b, centres)[0]
        elif isinstance(piece, Arc):
            distances = arc_points_distance(piece.centre, piece.radius, piece.start_angle, piece.sweep, centres)
        else:
            raise TypeError(f"not a path piece: {piece!r}")
        gaps = distances - radii
        disk = int(np.argmin(gaps))
        if gaps[disk] < best.value:
            best = Clearance(float(gaps[disk]), disk, index)
    return best


def plan_clearance(plan, problem: Problem) -> Clearance:
    """Clearance of what a robot would follow: the plan's waypoints polyline."""
    return polyline_clearance(plan.waypoints, problem.centres, problem.radii)
