"""Small closed-form helpers on circles and polylines used by `bintree-plus`.

Metres and radians; angles counter-clockwise from +x.
"""

from __future__ import annotations

import math

import numpy as np


def tangent_angle(point, centre, radius: float) -> tuple[float, float]:
    """``theta`` (direction centre -> point) and ``alpha = arccos(R / d)`` (0 on or inside
    the circle): the tangent points from `point` are at ``theta -+ alpha``."""
    dx, dy = float(point[0] - centre[0]), float(point[1] - centre[1])
    d = math.hypot(dx, dy)
    theta = math.atan2(dy, dx)
    alpha = math.acos(min(1.0, radius / d)) if d > 0 else 0.0
    return theta, alpha


def leg_length(x: np.ndarray, pts: np.ndarray) -> float:
    """Length of the polyline from x through `pts` ``(K, 2)`` (metres)."""
    px, py = float(x[0]), float(x[1])
    total = 0.0
    for qx, qy in pts.tolist():
        total += math.hypot(qx - px, qy - py)
        px, py = qx, qy
    return total
