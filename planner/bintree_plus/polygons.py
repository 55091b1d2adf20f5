"""Circumscribed polygons of the disks: the search's waypoints (fixes 3 and 4).

Metres and radians. Every disk of radius R is circumscribed by a fixed regular M-gon, vertex
j at angle ``2 pi j / M`` and distance ``R / cos(pi / M)`` from the centre; a vertex is
*valid* when it lies outside every disk (touching allowed). With clusters on, the obstacle
formed by a disk is its connected cluster of overlapping disks (`planner.clusters`), and its
waypoints are the valid vertices of all the cluster's polygons. Everything is computed lazily
and cached, so a call pays only for the disks near its path.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from planner.bintree_plus.disks import DiskSet
from planner.clusters import TWO_PI, DiskClusters
from planner.problem import TOL


@dataclass(frozen=True, eq=False)
class Group:
    """One obstacle as the search reads it: a disk's cluster (or the disk alone), with its
    members as an array, a list and a set, their centres and radii (arrays and plain lists)
    and the bounding box ``(x_lo, y_lo, x_hi, y_hi)`` of the member disks (metres)."""

    label: int
    members: np.ndarray
    member_list: list
    member_set: frozenset
    centres: np.ndarray
    radii: np.ndarray
    xs: list
    ys: list
    rs: list
    bounds: tuple[float, float, float, float]

    @classmethod
    def of(cls, label: int, members: np.ndarray, centres: np.ndarray, radii: np.ndarray) -> Group:
        c, r = centres[members], radii[members]
        listed = members.tolist()
        bounds = (
            float((c[:, 0] - r).min()),
            float((c[:, 1] - r).min()),
            float((c[:, 0] + r).max()),
            float((c[:, 1] + r).max()),
        )
        return cls(
            label, members, listed, frozenset(listed), c, r, c[:, 0].tolist(), c[:, 1].tolist(), r.tolist(), bounds
        )

    def outside_box(self, x: float, y: float, margin: float = 1e-6) -> bool:
        """``(x, y)`` lies more than `margin` metres outside the bounding box: then a line
        through it leaves every member on one side."""
        lo_x, lo_y, hi_x, hi_y = self.bounds
        return x < lo_x - margin or x > hi_x + margin or y < lo_y - margin or y > hi_y + margin


class PolygonCache:
    """The lazily filled caches of `Polygons`, shared by every call on one world with the
    same polygon sides and cluster switch (each entry depends on the disks only)."""

    def __init__(self, radii: np.ndarray, sides: int) -> None:
        angles = TWO_PI * np.arange(sides) / sides
        self.unit = np.column_stack([np.cos(angles), np.sin(angles)])
        self.rho = radii / math.cos(math.pi / sides)
        self.rho_list = self.rho.tolist()
        self.vertices: dict[int, np.ndarray] = {}
        self.valid: dict[int, np.ndarray] = {}
        self.near: dict[int, list] = {}
        self.vlists: dict[int, tuple[list, list]] = {}
        self.oklists: dict[int, list] = {}
        self.cluster_vertices: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self.cluster_lists: dict[int, tuple[list, list, list, list]] = {}
        self.cluster_hulls: dict[int, tuple] = {}
        self.groups: dict[int, Group] = {}  # by disk
        self.labelled: dict[int, Group] = {}  # by label
        self._matrices: tuple[np.ndarray, np.ndarray] | None = None  # (vertices, valid) of every disk, from `fill`

    def fill(self, disks) -> bool:
        """Vertices, `near` lists and validity of every disk at once (numpy), from the close
        pairs of the world's `DiskArrays` (`disks`); False (nothing done) where there are
        too many pairs. The arithmetic of `Polygons._prepare`, so the same values."""
        pairs = disks.close_pairs()
        if pairs is None:
            return False
        n, m = disks.n, len(self.unit)
        cx, cy, radii, limits = disks.cx, disks.cy, disks.radii, disks.limits
        verts = disks.centres[:, None, :] + self.rho[:, None, None] * self.unit[None, :, :]
        a, b = pairs
        d = np.hypot(cx[a] - cx[b], cy[a] - cy[b])
        # (i, k): the polygon of disk i reaches into disk k, both ways round
        i = np.concatenate([a, b])
        k = np.concatenate([b, a])
        gap = np.concatenate([d, d])
        gap -= radii[k] + self.rho[i]
        close = gap < 0.0
        i, k = i[close], k[close]
        order = np.lexsort((k, i))
        i, k = i[order], k[order]
        dist = np.hypot(verts[i, :, 0] - cx[k, None], verts[i, :, 1] - cy[k, None])
        inside = np.zeros((n, m), dtype=np.int64)
        np.add.at(inside, i, (dist < limits[k, None]).astype(np.int64))
        valid = inside == 0
        bounds = np.searchsorted(i, np.arange(n + 1))
        near = k.tolist()
        self._matrices = (verts, valid)
        xs, ys, oks = verts[:, :, 0].tolist(), verts[:, :, 1].tolist(), valid.tolist()
        for disk in range(n):
            self.vertices[disk] = verts[disk]
            self.valid[disk] = valid[disk]
            self.near[disk] = near[bounds[disk] : bounds[disk + 1]]
            self.vlists[disk] = (xs[disk], ys[disk])
            self.oklists[disk] = oks[disk]
        return True

    def fill_groups(self, disks, clusters: DiskClusters) -> None:
        """The `Group` of every disk's cluster and the valid vertices of every cluster of two
        or more disks, at once (after `fill`, with clusters on): what `Polygons.group_of` and
        `Polygons.group_vertices` would make on first use, the same values."""
        centres, radii = disks.centres, disks.radii
        cx, cy, rl = disks.cxl, disks.cyl, disks.rl
        todo: list[Group] = []
        for disk in range(disks.n):
            if disk in self.groups:
                continue
            label = clusters.label(disk)
            group = self.labelled.get(label)
            if group is None:
                members = clusters.members(label)
                if len(members) == 1:  # `Group.of` written out for a disk alone: the same values
                    x, y, r = cx[disk], cy[disk], rl[disk]
                    box = (x - r, y - r, x + r, y + r)
                    group = Group(
                        label, members, [disk], frozenset((disk,)), centres[members], radii[members], [x], [y], [r], box
                    )
                else:
                    group = Group.of(label, members, centres, radii)
                self.labelled[label] = group
                if len(group.member_list) > 1 and label not in self.cluster_vertices:
                    todo.append(group)
            self.groups[disk] = group
        # the vertex sets of the clusters of two or more disks in one pass: each member's
        # valid vertices in the order of its members and of its vertex indices
        if not todo or self._matrices is None:
            for group in todo:
                members = [i for i in group.member_list if radii[i] > TOL]
                self._set_vertices(group.label, _vertex_set(members, self.vertices, self.valid, True, len(self.unit)))
            return
        verts, valid = self._matrices
        big = radii > TOL
        rows = [group.members[big[group.members]] for group in todo]
        order = np.concatenate(rows)
        counts = valid[order].sum(axis=1)
        k, js = np.nonzero(valid[order])
        owners = order[k]
        pts = verts[owners, js]
        ends = np.cumsum(
            [int(counts[a:b].sum()) for a, b in itertools.pairwise([0, *np.cumsum([len(r) for r in rows])])]
        )
        for group, lo, hi in zip(todo, [0, *ends[:-1]], ends):
            self._set_vertices(group.label, (pts[lo:hi], owners[lo:hi], js[lo:hi]))

    def _set_vertices(self, label: int, vertex_set: tuple) -> None:
        """Keep a cluster's vertex set ``(points, owners, indices)`` and its plain lists."""
        self.cluster_vertices[label] = vertex_set
        lists = self.cluster_lists[label] = _vertex_lists(vertex_set)
        self.cluster_hulls[label] = _hull_lists(lists)


class Polygons:
    """Lazy polygon vertices, validity, neighbours and cluster vertex sets of a `DiskSet`.

    A per-call view: `touched` collects the cluster labels this call asked for (its
    ``clusters_found``); with `cache` (a `PolygonCache` of the same world, sides and cluster
    switch) the vertices and sets computed by earlier calls are reused."""

    def __init__(
        self, disks: DiskSet, clusters: DiskClusters, sides: int, use_clusters: bool, cache: PolygonCache | None = None
    ) -> None:
        self.disks = disks
        self.clusters = clusters
        self.use_clusters = use_clusters
        self.m = sides
        cache = cache if cache is not None else PolygonCache(disks.radii, sides)
        self.unit = cache.unit
        self.rho = cache.rho
        self.rho_list = cache.rho_list
        self._vertices = cache.vertices
        self._valid = cache.valid
        self._near = cache.near
        self._vlists = cache.vlists
        self._oklists = cache.oklists
        self._cluster_vertices = cache.cluster_vertices
        self._cluster_lists = cache.cluster_lists
        self._cluster_hulls = cache.cluster_hulls
        self._groups = cache.groups
        self._labelled = cache.labelled
        self.touched: set[int] = set()

    def vertices(self, disk: int) -> np.ndarray:
        """``(M, 2)`` vertices of the circumscribed polygon of `disk` (vertex j at angle
        ``2 pi j / M``, distance ``R / cos(pi / M)`` from the centre)."""
        v = self._vertices.get(disk)
        if v is None:
            v = self.disks.centres[disk] + self.rho[disk] * self.unit
            self._vertices[disk] = v
        return v

    def near(self, disk: int) -> list:
        """Other disks that a vertex or an edge of `disk`'s polygon can enter."""
        out = self._near.get(disk)
        if out is None:
            d = self.disks
            cand = d.arrays.around_disk(disk, float(self.rho[disk] - d.radii[disk]))
            if cand is None:
                gap = np.hypot(d.cx - d.cx[disk], d.cy - d.cy[disk]) - d.radii - self.rho[disk]
                gap[disk] = 1.0
                out = np.flatnonzero(gap < 0.0).tolist()
            else:
                gap = np.hypot(d.cx[cand] - d.cx[disk], d.cy[cand] - d.cy[disk]) - d.radii[cand] - self.rho[disk]
                out = cand[(gap < 0.0) & (cand != disk)].tolist()
            self._near[disk] = out
        return out

    def vertex_lists(self, disk: int) -> tuple[list, list]:
        """`vertices` of `disk` as two plain lists (x, y)."""
        out = self._vlists.get(disk)
        if out is None:
            v = self.vertices(disk)
            out = (v[:, 0].tolist(), v[:, 1].tolist())
            self._vlists[disk] = out
        return out

    def valid_list(self, disk: int) -> list:
        """`valid` of `disk` as a plain list."""
        out = self._oklists.get(disk)
        if out is None:
            out = self.valid(disk).tolist()
            self._oklists[disk] = out
        return out

    def valid(self, disk: int) -> np.ndarray:
        """``(M,)`` booleans: vertex j of `disk` lies outside every disk (touching allowed)."""
        ok = self._valid.get(disk)
        if ok is None:
            d = self.disks
            v = self.vertices(disk)
            near = self.near(disk)
            if near:
                dist = np.hypot(v[:, None, 0] - d.cx[near], v[:, None, 1] - d.cy[near])
                ok = ~np.any(dist < d.limits[near][None, :], axis=1)
            else:
                ok = np.ones(self.m, dtype=bool)
            self._valid[disk] = ok
        return ok

    def group_of(self, disk: int) -> Group:
        """The `Group` (obstacle) of `disk`: its cluster, or itself alone with clusters off
        (label ``-1 - disk``). With clusters on, its label counts as touched."""
        out = self._groups.get(disk)
        if out is None:
            if self.use_clusters:
                label = self.clusters.label(disk)
                out = self._labelled.get(label)
                if out is None:
                    d = self.disks
                    out = Group.of(label, self.clusters.members(label), d.centres, d.radii)
                    self._labelled[label] = out
            else:
                out = Group.of(-1 - disk, np.array([disk]), self.disks.centres, self.disks.radii)
            self._groups[disk] = out
        if self.use_clusters:
            self.touched.add(out.label)
        return out

    def group(self, disk: int) -> np.ndarray:
        """The disks treated as one obstacle with `disk`: its cluster, or itself alone."""
        return self.group_of(disk).members

    def group_set(self, disk: int) -> frozenset:
        """`group` of `disk` as a set (fast membership tests)."""
        return self.group_of(disk).member_set

    def group_size(self, disk: int) -> int:
        """How many disks `group` of `disk` holds."""
        return len(self.group_of(disk).member_list)

    def group_label(self, disk: int) -> int:
        """A number naming the obstacle of `disk`: its cluster's label, or ``-1 - disk``."""
        return self.group_of(disk).label

    def group_vertices(self, disk: int):
        """Valid vertices of the group of `disk`: points ``(K, 2)``, owner disks, indices.
        The first call for a group prepares `near` and `valid` of all its members at once."""
        label = self.group_label(disk)
        cached = self._cluster_vertices.get(label)
        if cached is None:
            radii = self.disks.radii
            members = [i for i in self.group(disk).tolist() if radii[i] > TOL]
            self._prepare(members)
            for i in members:
                self.vertices(i)
            cached = _vertex_set(members, self._vertices, self._valid, self.use_clusters, self.m)
            self._cluster_vertices[label] = cached
        return cached

    def group_vertex_lists(self, disk: int) -> tuple[list, list, list, list]:
        """`group_vertices` of `disk` as plain lists: x, y, owner disk and index."""
        label = self.group_label(disk)
        out = self._cluster_lists.get(label)
        if out is None:
            out = self._cluster_lists[label] = _vertex_lists(self.group_vertices(disk))
        return out

    def group_hull_lists(self, disk: int) -> tuple:
        """The convex hull of `group_vertex_lists` of `disk` (counter-clockwise, points on
        its edges kept) as plain lists x, y, owner disk and index, and its bounding box
        ``(x_lo, y_lo, x_hi, y_hi)`` (metres): seen from a point outside that box, the
        extreme vertices of the group are vertices of the hull."""
        label = self.group_label(disk)
        out = self._cluster_hulls.get(label)
        if out is None:
            out = self._cluster_hulls[label] = _hull_lists(self.group_vertex_lists(disk))
        return out

    def _prepare(self, members: list) -> None:
        """`near` and `valid` for several disks in two vectorised passes."""
        todo = [i for i in members if i not in self._valid]
        if not todo:
            return
        d = self.disks
        rows = np.array(todo)
        arrays = d.arrays
        # the disks near the members (a square around them, from the grid), or every disk
        lo = (d.centres[rows] - self.rho[rows, None]).min(axis=0)
        hi = (d.centres[rows] + self.rho[rows, None]).max(axis=0)
        mid, half = 0.5 * (lo + hi), 0.5 * float((hi - lo).max())
        universe = arrays.around(float(mid[0]), float(mid[1]), half + arrays.rmax)
        if universe is None:
            universe = np.arange(d.n)
        gap = np.hypot(d.cx[rows, None] - d.cx[None, universe], d.cy[rows, None] - d.cy[None, universe])
        gap -= d.radii[None, universe] + self.rho[rows, None]
        gap[rows[:, None] == universe[None, :]] = 1.0
        close = gap < 0.0
        cols = universe[np.flatnonzero(close.any(axis=0))]
        close = close[:, np.flatnonzero(close.any(axis=0))]
        verts = d.centres[rows][:, None, :] + self.rho[rows][:, None, None] * self.unit[None, :, :]
        if len(cols):
            dist = np.hypot(verts[:, :, None, 0] - d.cx[cols], verts[:, :, None, 1] - d.cy[cols])
            inside = (dist < d.limits[cols]) & close[:, None, :]
            ok_all = ~inside.any(axis=2)
        else:
            ok_all = np.ones((len(rows), self.m), dtype=bool)
        for k, i in enumerate(todo):
            self._vertices[i] = verts[k]
            self._near[i] = cols[np.flatnonzero(close[k])].tolist()
            self._valid[i] = ok_all[k]


def _vertex_set(members: list, vertices: dict, valid: dict, use_valid: bool, m: int):
    """`Polygons.group_vertices` of the disks `members` (their `vertices` and `valid` made):
    the valid vertices (every vertex unless `use_valid`) ``(K, 2)``, owner disks, indices."""
    pts, owners, idx = [], [], []
    for i in members:
        ok = valid[i] if use_valid else np.ones(m, dtype=bool)
        js = np.flatnonzero(ok)
        pts.append(vertices[i][js])
        owners.append(np.full(len(js), i))
        idx.append(js)
    if pts:
        return (np.vstack(pts), np.concatenate(owners), np.concatenate(idx))
    return (np.zeros((0, 2)), np.zeros(0, dtype=int), np.zeros(0, dtype=int))


def _vertex_lists(vertex_set: tuple) -> tuple[list, list, list, list]:
    """A vertex set ``(points (K, 2), owners, indices)`` as plain lists: x, y, owner, index."""
    pts, owners, idx = vertex_set
    return pts[:, 0].tolist(), pts[:, 1].tolist(), owners.tolist(), idx.tolist()


def _hull_lists(lists: tuple[list, list, list, list]) -> tuple:
    """`Polygons.group_hull_lists` of the vertex lists ``(xs, ys, owners, indices)``: the
    rows of the convex hull (Andrew's monotone chain, collinear points kept) and its box."""
    xs, ys, owners, idx = lists
    if not xs:
        return [], [], [], [], (-math.inf, -math.inf, math.inf, math.inf)  # (no point is outside)
    order = sorted(range(len(xs)), key=lambda k: (xs[k], ys[k]))

    def chain(rows: list) -> list:
        out: list = []
        for k in rows:
            while len(out) >= 2:
                a, b = out[-2], out[-1]
                turn = (xs[b] - xs[a]) * (ys[k] - ys[a]) - (ys[b] - ys[a]) * (xs[k] - xs[a])
                if turn >= 0.0:
                    break
                out.pop()
            out.append(k)
        return out

    lower, upper = chain(order), chain(order[::-1])
    rows = list(dict.fromkeys(lower[:-1] + upper[:-1])) or order[:1]
    hx, hy = [xs[k] for k in rows], [ys[k] for k in rows]
    return hx, hy, [owners[k] for k in rows], [idx[k] for k in rows], (min(hx), min(hy), max(hx), max(hy))
