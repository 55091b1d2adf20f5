"""The truth a closed-loop map is scored against on a map scenario: the map's real walls.

A map scenario's physics holds the map's blocked cells as wall boxes (`archie_sim.sim.walls`:
their union is the blocked region as seen from free space), and the range sensor sees those
boxes, not the circle model. So the online map of such a run is scored against the walls:

- a *wall piece* is a connected group of wall boxes (boxes that share an edge or a corner;
  `wall_pieces`), one pillar, shelf or stretch of connected walls, the closing border round
  the image's extent included (with whatever touches it);
- `map_missed` counts the pieces that no circle of the map reaches within `tol_m` (the planar
  distance from the circle to the piece's nearest box), whether or not the sensor saw them,
  as a cylinder scenario counts the obstacles no circle reaches;
- `map_uncovered_m` is the largest distance from a *seen* wall point (where a ray of the run
  hit a wall, before the noise) to the nearest circle of the map (0 when every seen point is
  covered). Only seen points count: a map's walls are long and a run sees a small part of
  them, so the whole boundary of a detected piece (what a cylinder scenario measures for a
  pillar) would measure the unexplored map, not the map's error.

Numpy only. Units: metres.
"""

from __future__ import annotations

import math

import numpy as np

from planner.online_mapper import MapError

__all__ = ["SEEN_CELL_M", "seen_points", "wall_map_error", "wall_pieces"]

TOUCH_M = 1e-6
"""Boxes this close (m) count as touching (their edges come from one grid, up to rounding)."""
SEEN_CELL_M = 0.01
"""Seen wall points are kept one per square of this side (m): the first in the run."""
_CHUNK = 2048


def wall_pieces(boxes: np.ndarray) -> np.ndarray:
    """``(K,)`` piece label (0, 1, ... in order of each piece's first box) of each box
    ``xmin, ymin, xmax, ymax`` of `boxes`; two boxes are in one piece when a chain of boxes,
    each touching the next (an edge or a corner in common), joins them."""
    boxes = np.asarray(boxes, dtype=float).reshape(-1, 4)
    k = len(boxes)
    parent = list(range(k))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for start in range(0, k, _CHUNK):
        b = boxes[start : start + _CHUNK]
        touch = (
            (b[:, None, 0] <= boxes[None, :, 2] + TOUCH_M)
            & (boxes[None, :, 0] <= b[:, None, 2] + TOUCH_M)
            & (b[:, None, 1] <= boxes[None, :, 3] + TOUCH_M)
            & (boxes[None, :, 1] <= b[:, None, 3] + TOUCH_M)
        )
        for i, j in zip(*np.nonzero(touch)):
            a, c = root(start + int(i)), root(int(j))
            if a != c:
                parent[max(a, c)] = min(a, c)
    roots = np.array([root(i) for i in range(k)], dtype=np.int64)
    _, labels = np.unique(roots, return_inverse=True)  # roots are each piece's first box: order kept
    return labels.reshape(-1)


def seen_points(points: list[np.ndarray]) -> np.ndarray:
    """``(S, 2)`` wall points from the per-scan ``(H, 2)`` arrays `points`, one per square of
    side `SEEN_CELL_M` (the first of each square, in scan and ray order)."""
    pts = np.vstack([np.zeros((0, 2))] + [np.asarray(p, dtype=float).reshape(-1, 2) for p in points])
    if len(pts) == 0:
        return pts
    keys = np.floor(pts / SEEN_CELL_M).astype(np.int64)
    _, first = np.unique(keys, axis=0, return_index=True)
    return pts[np.sort(first)]


def _box_circle_gaps(boxes: np.ndarray, circles: np.ndarray) -> np.ndarray:
    """``(K, N)`` planar distance from each box to each circle (negative: the circle's centre
    is closer to the box than its radius)."""
    cx, cy, r = circles[None, :, 0], circles[None, :, 1], circles[None, :, 2]
    dx = np.maximum(np.maximum(boxes[:, None, 0] - cx, cx - boxes[:, None, 2]), 0.0)
    dy = np.maximum(np.maximum(boxes[:, None, 1] - cy, cy - boxes[:, None, 3]), 0.0)
    return np.hypot(dx, dy) - r


def wall_map_error(circles, boxes, seen, tol_m: float = 0.05) -> MapError:
    """`MapError` of the map `circles` ``(N, 3)`` (``x, y, r``) against the wall `boxes`
    ``(K, 4)``, with the seen wall points `seen` ``(S, 2)`` (module docstring); all in one frame.
    `uncovered_m` is None when nothing was seen or nothing is mapped."""
    circles = np.asarray(circles, dtype=float).reshape(-1, 3)
    boxes = np.asarray(boxes, dtype=float).reshape(-1, 4)
    seen = np.asarray(seen, dtype=float).reshape(-1, 2)
    if len(boxes) == 0:
        return MapError(len(circles), 0, None, tol_m)
    labels = wall_pieces(boxes)
    pieces = int(labels.max()) + 1
    if len(circles) == 0:
        return MapError(0, pieces, None, tol_m)
    reached = np.zeros(len(boxes), dtype=bool)
    for start in range(0, len(boxes), _CHUNK):
        reached[start : start + _CHUNK] = (_box_circle_gaps(boxes[start : start + _CHUNK], circles) <= tol_m).any(
            axis=1
        )
    detected = np.zeros(pieces, dtype=bool)
    detected[labels[reached]] = True
    uncovered = None
    if len(seen):
        worst = -math.inf
        for start in range(0, len(seen), _CHUNK):
            p = seen[start : start + _CHUNK]
            d = np.hypot(p[:, None, 0] - circles[None, :, 0], p[:, None, 1] - circles[None, :, 1]) - circles[None, :, 2]
            worst = max(worst, float(d.min(axis=1).max()))
        uncovered = max(0.0, worst)
    return MapError(len(circles), int((~detected).sum()), uncovered, tol_m)
