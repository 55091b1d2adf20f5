"""Connected clusters of overlapping disks, found lazily, and their angular extent.

Metres and radians, angles counter-clockwise. Two planning disks belong to one cluster when
they overlap by more than the tolerance (``|C_i - C_j| < R_i + R_j - TOL``: disks that touch
or overlap by less leave a passage a path may take); a cluster is a connected component of
that relation. Components are found on demand by a breadth-first search from one disk (one
vectorised distance pass per member), so a planner pays only for the clusters near its path,
not for the whole map.
"""

from __future__ import annotations

import math

import numpy as np

from planner.problem import TOL

TWO_PI = 2.0 * math.pi
PYTHON_BELOW = 32  # up to this many disks, `angular_extent` runs in plain Python


class DiskClusters:
    """Lazy connected components of overlapping disks ``centres (N, 2)``, ``radii (N,)``.

    A helper with caches (not a value), made once per world (`planner.problem.World.derived`):
    the components it has found stay valid for every later query on the same disks.
    """

    def __init__(self, centres: np.ndarray, radii: np.ndarray, around=None) -> None:
        """`around(i)`, if given: sorted indices of a superset of the disks that can overlap
        disk i (e.g. from a spatial index), tested instead of every disk; the same clusters."""
        self.centres = np.asarray(centres, dtype=float).reshape(-1, 2)
        self.radii = np.asarray(radii, dtype=float).reshape(-1)
        self.around = around
        self._label = np.full(len(self.radii), -1, dtype=int)
        self._members: list[np.ndarray] = []

    @classmethod
    def from_pairs(cls, centres: np.ndarray, radii: np.ndarray, first: np.ndarray, second: np.ndarray) -> DiskClusters:
        """Every cluster at once (numpy only), from candidate pairs ``first[k], second[k]``
        (index arrays: a superset of the overlapping pairs, e.g. the pairs of nearby disks
        from a spatial index); the same clusters as the lazy search, numbered otherwise."""
        out = cls(centres, radii)
        n = len(out.radii)
        c, r = out.centres, out.radii
        gap = np.hypot(c[second, 0] - c[first, 0], c[second, 1] - c[first, 1])
        gap -= r[second] + r[first]
        touch = gap < -TOL
        a, b = first[touch], second[touch]
        root = np.arange(n)
        while len(a):  # each disk points to the smallest disk known in its cluster
            low = np.minimum(root[a], root[b])
            new = root.copy()
            np.minimum.at(new, a, low)
            np.minimum.at(new, b, low)
            new = new[new]
            if np.array_equal(new, root):
                break
            root = new
        _, label = np.unique(root, return_inverse=True)
        order = np.argsort(label, kind="stable")
        bounds = np.searchsorted(label[order], np.arange(int(label.max()) + 2 if n else 1))
        out._label = label.astype(int)
        out._members = [order[bounds[k] : bounds[k + 1]] for k in range(len(bounds) - 1)]
        return out

    def label(self, disk: int) -> int:
        """Cluster number of `disk` (numbers are given in the order clusters are found)."""
        if self._label[disk] < 0:
            self._grow(disk)
        return int(self._label[disk])

    def members(self, label: int) -> np.ndarray:
        """Disk indices of cluster `label` (sorted)."""
        return self._members[label]

    def cluster_of(self, disk: int) -> np.ndarray:
        return self.members(self.label(disk))

    @property
    def found(self) -> int:
        """How many clusters have been found so far (by every caller of this instance)."""
        return len(self._members)

    def _grow(self, seed: int) -> None:
        label = len(self._members)
        self._label[seed] = label
        stack = [seed]
        found = [seed]
        centres, radii = self.centres, self.radii
        while stack:
            i = stack.pop()
            if self.around is not None:
                near = self.around(i)
                gap = np.hypot(centres[near, 0] - centres[i, 0], centres[near, 1] - centres[i, 1])
                gap -= radii[near] + radii[i]
                new = near[(gap < -TOL) & (self._label[near] < 0)]
            else:
                gap = np.hypot(centres[:, 0] - centres[i, 0], centres[:, 1] - centres[i, 1]) - (radii + radii[i])
                new = np.flatnonzero((gap < -TOL) & (self._label < 0))
            if len(new):
                self._label[new] = label
                stack.extend(new.tolist())
                found.extend(new.tolist())
        self._members.append(np.array(sorted(found), dtype=int))


def angular_extent(point, centres: np.ndarray, radii: np.ndarray) -> tuple[float, float] | None:
    """The directions from `point` that hit a connected set of disks, as one counter-clockwise
    interval ``(right, left)`` of absolute angles (radians, ``left >= right``, ``left - right
    < 2 pi``); None when the disks surround `point` (every direction hits one).

    Each disk hides the directions within ``asin(R / d)`` of its centre's direction. The
    union of these intervals on the circle is taken; if it leaves a gap, the interval returned
    runs from the end of the largest gap counter-clockwise to its start. `point` must not be
    inside a disk (a disk that touches it hides a half-plane).
    """
    centres = np.asarray(centres, dtype=float).reshape(-1, 2)
    if len(centres) <= PYTHON_BELOW:
        xs, ys = centres[:, 0].tolist(), centres[:, 1].tolist()
        return angular_extent_lists(point, xs, ys, np.asarray(radii, dtype=float).reshape(-1).tolist())
    rel = centres - np.asarray(point, dtype=float)
    d = np.hypot(rel[:, 0], rel[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        half = np.where(d > 0.0, np.arcsin(np.clip(np.asarray(radii) / np.where(d > 0, d, 1.0), 0.0, 1.0)), math.pi)
    if np.any(half >= math.pi):
        return None
    centre_angle = np.arctan2(rel[:, 1], rel[:, 0])
    starts = np.mod(centre_angle - half, TWO_PI)
    order = np.argsort(starts)
    starts = starts[order]
    ends = starts + 2.0 * half[order]
    return _extent(zip(starts.tolist(), ends.tolist()))


def angular_extent_lists(point, xs: list, ys: list, rs: list) -> tuple[float, float] | None:
    """`angular_extent` of the disks ``(xs[k], ys[k])``, ``rs[k]`` given as plain lists, in
    plain Python (faster than numpy for a few disks); the same arithmetic."""
    intervals = _hidden_intervals_py(point, xs, ys, rs)
    if intervals is None:
        return None
    return _extent(intervals)


def _extent(intervals) -> tuple[float, float] | None:
    """`angular_extent` from the hidden intervals ``(start, end)`` sorted by start."""
    merged: list[list[float]] = []
    for s, e in intervals:
        if merged and s <= merged[-1][1]:
            if e > merged[-1][1]:
                merged[-1][1] = e
        else:
            merged.append([s, e])
    # the last interval may wrap past 2 pi onto the first ones
    while len(merged) > 1 and merged[-1][1] >= merged[0][0] + TWO_PI:
        first = merged.pop(0)
        merged[-1][1] = max(merged[-1][1], first[1] + TWO_PI)
    if merged[-1][1] - merged[0][0] >= TWO_PI and len(merged) == 1:
        return None
    best_gap, best = -1.0, 0
    for k in range(len(merged)):
        nxt = merged[(k + 1) % len(merged)][0] + (TWO_PI if k + 1 == len(merged) else 0.0)
        gap = nxt - merged[k][1]
        if gap > best_gap:
            best_gap, best = gap, k
    if best_gap <= 0.0:
        return None
    right = merged[(best + 1) % len(merged)][0]
    left = merged[best][1]
    while left < right:
        left += TWO_PI
    return right, left


def _hidden_intervals_py(point, xs: list, ys: list, rs: list) -> list[tuple[float, float]] | None:
    """`angular_extent`'s hidden direction intervals ``(start, end)`` (start in
    ``[0, 2 pi)``, sorted by start) in plain Python, faster than numpy for a few disks; None
    when a centre coincides with `point`."""
    px, py = float(point[0]), float(point[1])
    out = []
    for cx, cy, r in zip(xs, ys, rs):
        dx, dy = cx - px, cy - py
        d = math.hypot(dx, dy)
        if d <= 0.0:
            return None
        half = math.asin(min(max(r / d, 0.0), 1.0))
        start = (math.atan2(dy, dx) - half) % TWO_PI
        out.append((start, start + 2.0 * half))
    out.sort(key=lambda se: se[0])
    return out
