"""Measures of a path among obstacles: which segments joining two obstacle centres the path
meets, and the narrowest gap between two obstacles that it passes through.

Metres and radians; angles counter-clockwise from +x. Obstacles are ``(x, y, r)`` rows. The
path is a sequence of exact pieces (`Segment`, `Arc`), as in `Plan.pieces`, or the segments
of a waypoint polyline (`path_pieces`).

The path *passes between* obstacles i and j when it meets the straight segment joining their
centres ``C_i C_j`` (a crossing or a touch). A path that runs exactly along a centre segment
(collinear with it) is not counted as passing between that pair. The gap between them is the
free distance between their physical boundaries, ``|C_i - C_j| - r_i - r_j``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from planner.geometry import angle_in_sweep, cross
from planner.problem import Arc, Plan, Segment

__all__ = ["arc_meets", "narrowest_gap", "path_pieces", "segments_meet"]

_EPS = 1e-12  # tolerance on the intersection parameters (dimensionless)


def segments_meet(p, q, a, b) -> np.ndarray:
    """``(K,)`` booleans: True where segment ``p -> q`` (one, ``(2,)``) meets segment
    ``a[k] -> b[k]`` (``(K, 2)``), touching included; parallel pairs count as not meeting."""
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).reshape(-1, 2)
    r = q - p
    s = b - a
    denom = cross(r, s)  # (K,)
    ap = a - p
    with np.errstate(divide="ignore", invalid="ignore"):
        t = cross(ap, s) / denom  # position along p -> q
        u = cross(ap, r) / denom  # position along a -> b
    eps = _EPS
    return (np.abs(denom) > eps) & (t >= -eps) & (t <= 1 + eps) & (u >= -eps) & (u <= 1 + eps)


def arc_meets(arc: Arc, a, b) -> np.ndarray:
    """``(K,)`` booleans: True where the arc meets segment ``a[k] -> b[k]`` (``(K, 2)``)."""
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).reshape(-1, 2)
    s = b - a
    rel = a - arc.centre
    qa = np.einsum("ij,ij->i", s, s)
    qb = 2.0 * np.einsum("ij,ij->i", s, rel)
    qc = np.einsum("ij,ij->i", rel, rel) - arc.radius**2
    disc = qb * qb - 4.0 * qa * qc
    hit = np.zeros(len(a), dtype=bool)
    ok = (disc >= 0) & (qa > 0)
    root = np.sqrt(np.where(ok, disc, 0.0))
    for sign in (-1.0, 1.0):
        with np.errstate(divide="ignore", invalid="ignore"):
            u = (-qb + sign * root) / (2.0 * qa)
        on = ok & (u >= -_EPS) & (u <= 1 + _EPS)
        point = rel + u[:, None] * s
        angle = np.arctan2(point[:, 1], point[:, 0])
        hit |= on & angle_in_sweep(angle, arc.start_angle, arc.sweep)
    return hit


def path_pieces(plan: Plan) -> tuple:
    """The exact pieces of a solved plan, or the segments of its waypoint polyline."""
    if plan.pieces:
        return plan.pieces
    points = plan.waypoints
    return tuple(Segment(points[k], points[k + 1]) for k in range(len(points) - 1))


def _piece_box(piece) -> tuple[float, float, float, float]:
    """A bounding box ``(xmin, ymin, xmax, ymax)`` of a piece (an arc's whole circle)."""
    if isinstance(piece, Arc):
        cx, cy = float(piece.centre[0]), float(piece.centre[1])
        r = float(piece.radius)
        return cx - r, cy - r, cx + r, cy + r
    a, b = np.asarray(piece.a, float), np.asarray(piece.b, float)
    return min(a[0], b[0]), min(a[1], b[1]), max(a[0], b[0]), max(a[1], b[1])


def _pairs_met(pieces, boxes, a, b) -> np.ndarray:
    """``(K,)`` booleans: the path meets centre segment ``a[k] -> b[k]``."""
    lo = np.minimum(a, b)
    hi = np.maximum(a, b)
    met = np.zeros(len(a), dtype=bool)
    pad = 1e-9  # metres
    for piece, (x0, y0, x1, y1) in zip(pieces, boxes):
        near = np.flatnonzero(
            ~met & (lo[:, 0] <= x1 + pad) & (hi[:, 0] >= x0 - pad) & (lo[:, 1] <= y1 + pad) & (hi[:, 1] >= y0 - pad)
        )
        if len(near) == 0:
            continue
        if isinstance(piece, Arc):
            met[near] = arc_meets(piece, a[near], b[near])
        else:
            met[near] = segments_meet(np.asarray(piece.a, float), np.asarray(piece.b, float), a[near], b[near])
    return met


def narrowest_gap(pieces: Sequence, obstacles) -> tuple[float, tuple[int, int] | None]:
    """Smallest physical gap ``|C_i - C_j| - r_i - r_j`` (metres) over the pairs of obstacles
    ``(x, y, r)`` whose centre segment the path `pieces` meets, and that pair (``i < j``);
    ``(inf, None)`` when the path passes between no pair.

    Pairs are tested in order of growing gap, in chunks, so the search usually stops after
    the first chunk; a bounding-box test skips pairs far from each piece."""
    disks = np.asarray(obstacles, dtype=float).reshape(-1, 3)
    n = len(disks)
    if n < 2 or not pieces:
        return math.inf, None
    i, j = np.triu_indices(n, k=1)
    gaps = np.hypot(*(disks[j, :2] - disks[i, :2]).T) - disks[i, 2] - disks[j, 2]
    order = np.argsort(gaps, kind="stable")
    boxes = [_piece_box(piece) for piece in pieces]
    chunk, begin = 512, 0
    while begin < len(order):
        part = order[begin : begin + chunk]
        met = _pairs_met(pieces, boxes, disks[i[part], :2], disks[j[part], :2])
        if met.any():
            k = int(part[int(np.argmax(met))])  # first met in gap order: the narrowest
            return float(gaps[k]), (int(i[k]), int(j[k]))
        begin += chunk
        chunk *= 4
    return math.inf, None
