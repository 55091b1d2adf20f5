"""Plane geometry for disks and segments, vectorised over ``(N, 2)`` arrays.

Metres and radians; angles counter-clockwise from +x. Functions take one point as a
``(2,)`` array or many as ``(N, 2)``; they never modify their inputs.
"""

from __future__ import annotations

import math

import numpy as np

from planner.problem import TOL


def unit(angle) -> np.ndarray:
    """``(cos a, sin a)``; for an array of angles, an ``(N, 2)`` array."""
    angle = np.asarray(angle, dtype=float)
    return np.stack([np.cos(angle), np.sin(angle)], axis=-1)


def cross(u, v):
    """z-component of the cross product of 2-vectors (broadcasts over leading axes)."""
    u = np.asarray(u, dtype=float)
    v = np.asarray(v, dtype=float)
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def segment_points_distance(a, b, points) -> np.ndarray:
    """Distance from the segment ``a -> b`` to each of ``points`` ``(N, 2)``: ``(N,)``.

    The seed's equations (89)-(92): the foot of the perpendicular is used when it falls
    inside the segment (``0 < t < 1``), otherwise the nearer end point.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    d = b - a
    dd = float(d @ d)
    if dd == 0.0:
        return np.hypot(*(points - a).T)
    t = np.clip(((points - a) @ d) / dd, 0.0, 1.0)
    foot = a + t[:, None] * d
    return np.hypot(*(points - foot).T)


def segments_points_distance(a, b, points) -> np.ndarray:
    """Distances from K segments ``a[k] -> b[k]`` (``(K, 2)`` each) to N points: ``(K, N)``."""
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).reshape(-1, 2)
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    d = b - a  # (K, 2)
    dd = np.einsum("ij,ij->i", d, d)  # (K,)
    rel = points[None, :, :] - a[:, None, :]  # (K, N, 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.einsum("knj,kj->kn", rel, d) / dd[:, None]
    t = np.where(dd[:, None] > 0.0, np.clip(t, 0.0, 1.0), 0.0)
    foot = a[:, None, :] + t[..., None] * d[:, None, :]
    diff = points[None, :, :] - foot
    return np.hypot(diff[..., 0], diff[..., 1])


def segment_enters_disk(
    ax: float, ay: float, dx: float, dy: float, dd: float, cx: float, cy: float, limit: float
) -> bool:
    """The segment-enters-disk kernel, scalar form (plain Python floats, for the hot loops
    that test a few disks): True when the segment from ``(ax, ay)`` to ``(ax + dx, ay + dy)``
    (``dd = dx^2 + dy^2``) comes closer to ``(cx, cy)`` than `limit` (metres; a disk's
    ``R - TOL``; a limit <= 0 is never entered). The foot of the perpendicular is clamped to the
    segment (``0 <= t <= 1``). `segments_enter_disks` is the vector form, with the same
    arithmetic operation by operation."""
    if limit <= 0.0:
        return False
    px, py = cx - ax, cy - ay
    t = (px * dx + py * dy) / dd if dd > 0.0 else 0.0
    t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
    ex, ey = px - t * dx, py - t * dy
    return ex * ex + ey * ey < limit * limit


def segments_enter_disks(a: np.ndarray, b: np.ndarray, centres: np.ndarray, limits: np.ndarray) -> np.ndarray:
    """The segment-enters-disk kernel, vector form: ``(K, N)`` booleans, True where segment
    ``a[k] -> b[k]`` (``(K, 2)`` each) comes closer to ``centres[n]`` than ``limits[n]``
    (``(N, 2)``, ``(N,)``, metres). Same arithmetic as `segment_enters_disk`."""
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).reshape(-1, 2)
    centres = np.asarray(centres, dtype=float).reshape(-1, 2)
    limits = np.asarray(limits, dtype=float).reshape(-1)
    if len(a) == 0 or len(centres) == 0:
        return np.zeros((len(a), len(centres)), dtype=bool)
    return _enters(a[:, None, :], b[:, None, :], centres[None, :, :], limits[None, :])


def pairs_enter_disks(a: np.ndarray, b: np.ndarray, centres: np.ndarray, limits: np.ndarray) -> np.ndarray:
    """The segment-enters-disk kernel over pairs: ``(M,)`` booleans, True where segment
    ``a[m] -> b[m]`` comes closer to ``centres[m]`` than ``limits[m]`` (``(M, 2)``, ``(M, 2)``,
    ``(M, 2)``, ``(M,)``, metres). Same arithmetic as `segment_enters_disk`."""
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).reshape(-1, 2)
    centres = np.asarray(centres, dtype=float).reshape(-1, 2)
    return _enters(a, b, centres, np.asarray(limits, dtype=float).reshape(-1))


def _enters(a: np.ndarray, b: np.ndarray, centres: np.ndarray, limits: np.ndarray) -> np.ndarray:
    """The kernel's arithmetic on arrays that broadcast (points on the last axis)."""
    dx = b[..., 0] - a[..., 0]
    dy = b[..., 1] - a[..., 1]
    px = centres[..., 0] - a[..., 0]
    py = centres[..., 1] - a[..., 1]
    dd = dx * dx + dy * dy
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(dd > 0.0, (px * dx + py * dy) / dd, 0.0)
    np.clip(t, 0.0, 1.0, out=t)
    ex = px - t * dx
    ey = py - t * dy
    lim = np.maximum(limits, 0.0)
    return ex * ex + ey * ey < lim * lim


def dedupe_points(points, min_step: float = 1e-12) -> np.ndarray:
    """``(K, 2)`` points without consecutive repeats: a point is kept when it is more than
    `min_step` metres from the last point kept (the first point is always kept)."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(points) == 0:
        return points
    keep = [0]
    for k in range(1, len(points)):
        if np.hypot(*(points[k] - points[keep[-1]])) > min_step:
            keep.append(k)
    return points[keep]


def tangent_points(point, centre, radius: float):
    """The two points where lines from `point` touch the circle ``(centre, radius)``.

    Returns ``(t_minus, t_plus)`` at angles ``theta - alpha`` and ``theta + alpha`` about the
    centre, with ``theta = atan2(point - centre)`` and ``alpha = arccos(R / |point - centre|)``.
    Seen from `point` looking at the centre, `t_minus` is on the left and `t_plus` on the
    right. Returns None when `point` is inside the circle (no tangent exists); a point on the
    circle is its own tangent point.
    """
    point = np.asarray(point, dtype=float)
    centre = np.asarray(centre, dtype=float)
    offset = point - centre
    distance = math.hypot(offset[0], offset[1])
    if distance < radius - TOL:
        return None
    theta = math.atan2(offset[1], offset[0])
    alpha = math.acos(min(1.0, radius / distance)) if distance > 0 else 0.0
    return (centre + radius * unit(theta - alpha), centre + radius * unit(theta + alpha))


def line_intersection(p1, p2, q1, q2):
    """Intersection of the infinite lines through ``p1, p2`` and ``q1, q2``, or None when
    they are parallel (or a line is degenerate). Homogeneous coordinates: vertical and
    horizontal lines need no special case."""
    l1 = np.cross([p1[0], p1[1], 1.0], [p2[0], p2[1], 1.0])
    l2 = np.cross([q1[0], q1[1], 1.0], [q2[0], q2[1], 1.0])
    x, y, w = np.cross(l1, l2)
    scale = max(abs(x), abs(y), 1.0) * 1e-12
    if abs(w) <= scale or not np.isfinite(w):
        return None
    return np.array([x / w, y / w])


def angle_in_sweep(angle, start_angle: float, sweep: float) -> np.ndarray:
    """True where `angle` lies on the arc from `start_angle` sweeping `sweep` (signed)."""
    angle = np.asarray(angle, dtype=float)
    if abs(sweep) >= 2 * math.pi:
        return np.ones(angle.shape, dtype=bool)
    if sweep >= 0:
        offset = np.mod(angle - start_angle, 2 * math.pi)
        return offset <= sweep
    offset = np.mod(start_angle - angle, 2 * math.pi)
    return offset <= -sweep


def arc_points_distance(centre, radius: float, start_angle: float, sweep: float, points) -> np.ndarray:
    """Distance from an arc (centre, radius, start angle, signed sweep) to each point: ``(N,)``.

    Exact: where the direction from the arc's centre to the point falls within the sweep the
    nearest arc point is on that ray, otherwise it is one of the two end points.
    """
    centre = np.asarray(centre, dtype=float)
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    rel = points - centre
    rho = np.hypot(rel[:, 0], rel[:, 1])
    phi = np.arctan2(rel[:, 1], rel[:, 0])
    on_ray = np.abs(rho - radius)
    end_a = centre + radius * unit(start_angle)
    end_b = centre + radius * unit(start_angle + sweep)
    to_ends = np.minimum(np.hypot(*(points - end_a).T), np.hypot(*(points - end_b).T))
    inside = angle_in_sweep(phi, start_angle, sweep) | (rho == 0.0)
    return np.where(inside, on_ray, to_ends)
