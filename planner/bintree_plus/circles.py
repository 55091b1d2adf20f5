"""Small closed-form helpers on circles used by `bintree-plus` (`leg_length` is
`planner.problem.leg_length`).

Metres and radians; angles counter-clockwise from +x.
"""

from __future__ import annotations

import math

from planner.problem import leg_length

__all__ = ["leg_length", "tangent_angle"]


def tangent_angle(point, centre, radius: float) -> tuple[float, float]:
    """``theta`` (direction centre -> point) and ``alpha = arccos(R / d)`` (0 on or inside
    the circle): the tangent points from `point` are at ``theta -+ alpha``."""
    dx, dy = float(point[0] - centre[0]), float(point[1] - centre[1])
    d = math.hypot(dx, dy)
    theta = math.atan2(dy, dx)
    alpha = math.acos(min(1.0, radius / d)) if d > 0 else 0.0
    return theta, alpha
