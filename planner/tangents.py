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

import math
from collections.abc import Callable

import numpy as np

from planner.problem import TOL, Arc, Segment

SLACK = 1e-12
"""Relative slack on ``|c| <= 1``: circles that touch (``d == R1 + R2`` or ``d == |R1 - R2|``)
still get their zero-length tangent through the touching point despite rounding."""


def directed_tangents(c1, r1: float, s1, centres, radii, s2):
    """Tangent segments from circle ``(c1, r1)`` leaving with orientation `s1` to each circle
    ``centres[k], radii[k]`` (``(K, 2)``, ``(K,)``) arriving with orientation `s2`. The
    orientations are ``+1``/``-1`` or ``(K,)`` arrays of them (one per target); the circle
    may be one per target too (``(K, 2)``, ``(K,)``).

    Returns ``(valid, phi1, phi2, p1, p2)``: ``(K,)`` booleans (the tangent exists), the angle
    of the touching point on circle 1 and on circle k (radians, in ``(-pi, 3 pi)``; only
    meaningful where valid), and the touching points ``(K, 2)``. Coincident centres give no
    tangent. A point up to `TOL` inside a circle (or circles overlapping by up to `TOL`) gets
    the degenerate tangent through the nearest boundary point, as if on the boundary.
    """
    c1 = np.asarray(c1, dtype=float)
    centres = np.asarray(centres, dtype=float)
    radii = np.asarray(radii, dtype=float)
    s1 = np.asarray(s1, dtype=float)
    s2 = np.asarray(s2, dtype=float)
    rel = centres - c1
    d = np.hypot(rel[:, 0], rel[:, 1])
    beta = np.arctan2(rel[:, 1], rel[:, 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        c = (s1 * r1 - s2 * radii) / d
    # within the tolerance a point on a boundary is on it, and circles that overlap by at most
    # TOL touch: ``|s1 R1 - s2 R2| <= d + TOL`` gives the tangent through the touching point
    valid = (d > 0.0) & ((np.abs(c) <= 1.0 + SLACK) | (np.abs(s1 * r1 - s2 * radii) <= d + TOL))
    c = np.clip(np.where(valid, c, 0.0), -1.0, 1.0)
    nu = beta - np.arccos(c)
    nx, ny = np.cos(nu), np.sin(nu)
    k1 = s1 * r1
    k2 = s2 * radii
    p1 = np.empty((len(d), 2))
    p1[:, 0] = c1[..., 0] + k1 * nx
    p1[:, 1] = c1[..., 1] + k1 * ny
    p2 = np.empty((len(d), 2))
    p2[:, 0] = centres[:, 0] + k2 * nx
    p2[:, 1] = centres[:, 1] + k2 * ny
    phi1 = np.where(s1 > 0, nu, nu + np.pi)
    phi2 = np.where(s2 > 0, nu, nu + np.pi)
    return valid, phi1, phi2, p1, p2


def record_pieces(record, centres, radius_of: Callable[[int], float]) -> tuple[list, list]:
    """The path a tangent-graph search reached, as pieces: `record` is its linked record
    ``(parent_record, item)`` of items ``("seg", a, b)`` and ``("arc", i, start_angle, sweep)``
    (circle ``i`` at ``centres[i]`` of radius ``radius_of(i)``), last item first. Returns
    ``(pieces, owners)``: `Segment`s and `Arc`s from start to goal and, for each, the circle of
    an arc (None for a segment). Pieces shorter than 1e-12 m are left out, and consecutive arcs
    on one circle turning the same way are one arc."""
    items = []
    while record is not None:
        record, item = record
        items.append(item)
    items.reverse()
    pieces: list = []
    owners: list = []
    for item in items:
        if item[0] == "seg":
            a, b = item[1], item[2]
            if math.hypot(b[0] - a[0], b[1] - a[1]) > 1e-12:
                pieces.append(Segment(a, b))
                owners.append(None)
            continue
        _, i, angle, sweep = item
        radius = radius_of(i)
        if abs(sweep) * radius <= 1e-12:
            continue
        if owners and owners[-1] == i and pieces[-1].sweep * sweep > 0:
            # consecutive arcs on one circle (through departures not taken): one arc
            sweep += pieces[-1].sweep
            angle = pieces[-1].start_angle
            pieces.pop()
            owners.pop()
        pieces.append(Arc(centres[i], radius, angle, sweep))
        owners.append(i)
    return pieces, owners
