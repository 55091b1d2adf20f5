"""The seed's avoidance waypoints [82]-[88], vectorised over many (point, disk) pairs.

For a point X (a tree leaf), the goal G and a disk (C, R), in metres and radians with angles
counter-clockwise from +x:

- ``theta_X = atan2(X - C)``, ``alpha_X = arccos(R / |X - C|)``; the tangent points from X
  are ``C + R u(theta_X - alpha_X)`` and ``C + R u(theta_X + alpha_X)``; from G likewise.
  This is `planner.geometry.tangent_points`, computed for M pairs at once with the same
  tests (no tangent when ``|X - C| < R - TOL``; ``min(1, R / d)`` inside the arccos).
- The two lines that bound the same side of the disk meet at that side's waypoint. The lines
  are intersected in homogeneous coordinates exactly as `planner.geometry.line_intersection`
  does (same degeneracy test), so vertical and horizontal lines need no special case.

Sides, seen from X looking toward G:

- ``k = 0``, **left**: the line from X through ``C + R u(theta_X - alpha_X)`` (the tangent
  point that is on the left seen from X looking at C) meets the line from G through
  ``C + R u(theta_G + alpha_G)``. Whenever the swept arc ``Delta`` between these two tangent
  points is below 180 degrees the waypoint lies on the left of the directed line X -> G
  (counter-clockwise side: ``cross(G - X, P - X) > 0``), at ``C + R / cos(Delta / 2) u(mid)``.
- ``k = 1``, **right**: X's tangent at ``theta_X + alpha_X`` with G's at
  ``theta_G - alpha_G``, the mirror image.

The seed's flaw 3 is kept: at ``Delta`` = 180 degrees the lines are parallel (that side gets
no waypoint, `parallel` is True); beyond it they meet on the other side, far away, and that
point is returned as the seed would.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.problem import TOL

__all__ = [
    "LEFT",
    "RIGHT",
    "Waypoints",
    "Avoider",
    "avoidance_waypoints",
]

LEFT = 0
RIGHT = 1

_PARALLEL_SCALE = 1e-12  # as in planner.geometry.line_intersection
_SIGNS = np.array([-1.0, 1.0])  # X's tangent angle theta_X -/+ alpha_X for k = 0 / 1


@dataclass(frozen=True, eq=False)
class Waypoints:
    """Avoidance waypoints of M (point, disk) pairs.

    - `points`: ``(M, 2, 2)``; ``points[m, k]`` is side `k`'s waypoint (0 left, 1 right),
      meaningful only where `valid` is True (elsewhere it is 0, never NaN).
    - `no_tangent`: ``(M,)``: X (or G) is inside the disk, so neither side has a waypoint.
    - `parallel`: ``(M, 2)``: that side's tangent lines are parallel (or degenerate).
    - `valid`: ``(M, 2)``: neither of the above and the waypoint is finite.
    """

    points: np.ndarray
    no_tangent: np.ndarray
    parallel: np.ndarray
    valid: np.ndarray


def _tangent_angles(dx: np.ndarray, dy: np.ndarray, radii: np.ndarray):
    """``theta``, ``alpha`` and the inside mask for offsets ``point - centre``, exactly as
    `planner.geometry.tangent_points` decides them, and the mask of points on the boundary
    within the tolerance (``|point - centre| < R + TOL``, not inside)."""
    distance = np.hypot(dx, dy)
    inside = distance < radii - TOL
    theta = np.arctan2(dy, dx)
    positive = distance > 0.0
    ratio = radii / np.where(positive, distance, 1.0)
    alpha = np.where(positive, np.arccos(np.minimum(1.0, ratio)), 0.0)
    return theta, alpha, inside, ~inside & (distance < radii + TOL)


def _tangent_lines(px, py, tx, ty, theta, alpha, signs, on_boundary):
    """Homogeneous lines ``(a, b, c)`` from the points ``(px, py)`` through their tangent
    points ``(tx, ty)`` at angles ``theta + signs * alpha`` about the centre (arrays that
    broadcast together). For a point on the boundary within the tolerance the two points
    (nearly) coincide, so its line is built from its direction ``theta + signs (pi/2 + alpha)``
    instead: the tangent line at the point, the limit of the tangent from a point approaching
    the circle (never a radial or undefined line)."""
    a, b, c = py - ty, tx - px, px * ty - py * tx
    if np.any(on_boundary):
        heading = theta + signs * (0.5 * np.pi + alpha)
        hx, hy = np.cos(heading), np.sin(heading)
        a = np.where(on_boundary, -hy, a)
        b = np.where(on_boundary, hx, b)
        c = np.where(on_boundary, px * hy - py * hx, c)
    return a, b, c


@dataclass(frozen=True, eq=False)
class Avoider:
    """The goal's side of [82]-[88], computed once per problem: for every disk i and side k
    the homogeneous line through G and G's tangent point (``theta_G + alpha_G`` for k = 0,
    ``theta_G - alpha_G`` for k = 1). `waypoints` then only computes X's side."""

    goal: np.ndarray
    centres: np.ndarray
    radii: np.ndarray
    goal_lines: np.ndarray  # (N, 2, 3): a, b, c of a x + b y + c w = 0
    goal_inside: np.ndarray  # (N,): G inside disk i (no tangent)

    @classmethod
    def build(cls, goal, centres, radii) -> Avoider:
        goal = np.asarray(goal, dtype=float).reshape(2)
        centres = np.asarray(centres, dtype=float).reshape(-1, 2)
        radii = np.asarray(radii, dtype=float).reshape(-1)
        theta, alpha, inside, edge = _tangent_angles(goal[0] - centres[:, 0], goal[1] - centres[:, 1], radii)
        angles = theta[:, None] - _SIGNS[None, :] * alpha[:, None]  # (N, 2): +alpha for k=0
        tx = centres[:, 0, None] + radii[:, None] * np.cos(angles)
        ty = centres[:, 1, None] + radii[:, None] * np.sin(angles)
        a, b, c = _tangent_lines(
            goal[0], goal[1], tx, ty, theta[:, None], alpha[:, None], -_SIGNS[None, :], edge[:, None]
        )
        lines = np.stack([a, b, c], axis=-1)
        return cls(goal=goal, centres=centres, radii=radii, goal_lines=lines, goal_inside=inside)

    def waypoints(self, points, chosen) -> Waypoints:
        """Left and right avoidance waypoints of M points ``(M, 2)``, each avoiding disk
        ``chosen[m]``."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        chosen = np.asarray(chosen, dtype=np.intp).reshape(-1)
        px, py = points[:, 0], points[:, 1]
        cx, cy = self.centres[chosen].T
        radii = self.radii[chosen]
        theta, alpha, inside, edge = _tangent_angles(px - cx, py - cy, radii)
        no_tangent = inside | self.goal_inside[chosen]
        angles = theta[:, None] + _SIGNS * alpha[:, None]  # (M, 2): -alpha for k=0
        tx = cx[:, None] + radii[:, None] * np.cos(angles)
        ty = cy[:, None] + radii[:, None] * np.sin(angles)
        px, py = px[:, None], py[:, None]
        # line X -> X's tangent point
        a1, b1, c1 = _tangent_lines(px, py, tx, ty, theta[:, None], alpha[:, None], _SIGNS[None, :], edge[:, None])
        lines = self.goal_lines[chosen]  # (M, 2, 3)
        a2, b2, c2 = lines[..., 0], lines[..., 1], lines[..., 2]
        x = b1 * c2 - c1 * b2
        y = c1 * a2 - a1 * c2
        w = a1 * b2 - b1 * a2
        scale = np.maximum(np.maximum(np.abs(x), np.abs(y)), 1.0) * _PARALLEL_SCALE
        degenerate = ~(np.abs(w) > scale)  # also True where w is NaN
        no_tangent_2 = no_tangent[:, None]
        parallel = degenerate & ~no_tangent_2
        w[degenerate] = 1.0
        result = np.empty(x.shape + (2,))
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            np.divide(x, w, out=result[..., 0])
            np.divide(y, w, out=result[..., 1])
        valid = ~(degenerate | no_tangent_2) & np.isfinite(result).all(axis=-1)
        result[~valid] = 0.0
        return Waypoints(points=result, no_tangent=no_tangent, parallel=parallel, valid=valid)


def avoidance_waypoints(points, goal, centres, radii) -> Waypoints:
    """Left and right avoidance waypoints for M points ``(M, 2)``, one goal ``(2,)`` and the
    disk chosen for each point (``centres (M, 2)``, ``radii (M,)``)."""
    centres = np.asarray(centres, dtype=float).reshape(-1, 2)
    return Avoider.build(goal, centres, radii).waypoints(points, np.arange(centres.shape[0]))
