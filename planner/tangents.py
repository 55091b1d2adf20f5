"""Directed tangent segments between circles, vectorised over many target circles.

Metres and radians; angles counter-clockwise from +x. A path that runs along a circle does so
with an *orientation* ``s``: ``+1`` counter-clockwise (centre on the left of the direction of
travel), ``-1`` clockwise. A point is a circle of radius 0 (its orientation is irrelevant).

For a segment leaving circle 1 (centre ``C1``, radius ``R1``) with orientation ``s1`` and
arriving on circle 2 with orientation ``s2`` (the path keeps turning the same way on each
circle, so it is smooth there), let ``n`` be the unit normal on the right of the direction of
travel. Then the touching points are ``C1 + s1 R1 n`` and ``C2 + s2 R2 n``, and both lie on one
line, so ``n . (C2 - C1) = s1 R1 - s2 R2``. With ``D = C2 - C1 = d u(beta)`` and
``c = (s1 R1 - s2 R2) / d`` the segment exists when ``|c| <= 1`` and is unique:
``n = u(beta - arccos c)``. Equal orientations give the outer tangents (``d >= |R1 - R2|``),
opposite orientations the inner ones (``d >= R1 + R2``).
"""

from __future__ import annotations

import numpy as np

SLACK = 1e-12
"""Relative slack on ``|c| <= 1``: circles that touch (``d == R1 + R2`` or ``d == |R1 - R2|``)
still get their zero-length tangent through the touching point despite rounding."""


def directed_tangents(c1, r1: float, s1: int, centres, radii, s2: int):
    """Tangent segments from circle ``(c1, r1)`` leaving with orientation `s1` to each circle
    ``centres[k], radii[k]`` (``(K, 2)``, ``(K,)``) arriving with orientation `s2`.

    Returns ``(valid, phi1, phi2, p1, p2)``: ``(K,)`` booleans (the tangent exists), the angle
    of the touching point on circle 1 and on circle k (radians, in ``(-pi, 3 pi)``; only
    meaningful where valid), and the touching points ``(K, 2)``. Coincident centres give no
    tangent.
    """
    c1 = np.asarray(c1, dtype=float)
    rel = np.asarray(centres, dtype=float) - c1
    d = np.hypot(rel[:, 0], rel[:, 1])
    beta = np.arctan2(rel[:, 1], rel[:, 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        c = (s1 * r1 - s2 * np.asarray(radii, dtype=float)) / d
    valid = (d > 0.0) & (np.abs(c) <= 1.0 + SLACK)
    c = np.clip(np.where(valid, c, 0.0), -1.0, 1.0)
    nu = beta - np.arccos(c)
    normal = np.stack([np.cos(nu), np.sin(nu)], axis=-1)
    p1 = c1 + (s1 * r1) * normal
    p2 = np.asarray(centres, dtype=float) + (s2 * np.asarray(radii, dtype=float))[:, None] * normal
    phi1 = nu if s1 > 0 else nu + np.pi
    phi2 = nu if s2 > 0 else nu + np.pi
    return valid, phi1, phi2, p1, p2
