"""How far an executed trajectory strays from the planned polyline (metres)."""

from __future__ import annotations

import numpy as np

from planner.geometry import segments_points_distance


def distances_to_polyline(polyline, points, chunk: int = 4096) -> np.ndarray:
    """Distance from each of ``points`` ``(N, 2)`` to the polyline ``(K, 2)``: ``(N,)``.
    A one-point polyline is a point."""
    poly = np.asarray(polyline, dtype=float).reshape(-1, 2)
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(points) == 0:
        return np.zeros(0)
    if len(poly) == 1:
        return np.hypot(*(points - poly[0]).T)
    out = np.empty(len(points))
    for start in range(0, len(points), chunk):
        block = points[start : start + chunk]
        out[start : start + len(block)] = segments_points_distance(poly[:-1], poly[1:], block).min(axis=0)
    return out


def tracking_error_max(polyline, points) -> float:
    """Largest distance (m) from any executed position to the planned polyline (0 if none)."""
    d = distances_to_polyline(polyline, points)
    return float(d.max()) if len(d) else 0.0
