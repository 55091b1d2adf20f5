"""Avoidance waypoints: how a node of the tree passes the obstacle in its way (fixes 1, 3, 4).

Metres and radians, angles counter-clockwise. From a point x heading for a target, the
obstacle in the way (a disk with its cluster) is passed on its LEFT and on its RIGHT through
the group's extreme polygon vertices seen from x (`Avoidance.extremes`); a leg to such a
vertex that is itself blocked avoids its own blocker on the way (`Avoidance.reach`, up to
`max_leg_depth` nested blockers). From the vertex reached, the walk follows the disk's polygon
until the target is in view (`Avoidance.chain`), jumping across notches of a cluster's hull.
With fix 3 off, the seed's single apex of two tangents is used instead (`apexes`).
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from planner.bintree_plus.circles import tangent_angle
from planner.bintree_plus.disks import DiskSet, Point
from planner.bintree_plus.polygons import Polygons
from planner.clusters import PYTHON_BELOW, TWO_PI, angular_extent, angular_extent_lists
from planner.geometry import segment_enters_disk, segments_points_distance
from planner.problem import TOL, Problem

LEFT = 0
"""Pass the obstacle on the left of the way (counter-clockwise-most seen from X): the path
then travels clockwise around the disk."""
RIGHT = 1
ORIENTATION = {LEFT: -1, RIGHT: +1}
"""Travel orientation around the disk for each side: +1 counter-clockwise, -1 clockwise."""
SAME_POINT = 1e-9
TIE = 1e-9
"""Directions (radians) closer than this seen from a point are one: the farther vertex is the extreme."""
HULL_MARGIN = 1e-9
"""From a point farther than this (metres) outside the bounding box of a cluster's hull, its
extreme vertices are found among the hull's (`Polygons.group_hull_lists`)."""
PYTHON_VERTICES = 56
"""`Avoidance._cluster_extremes` runs in plain Python below this many cluster vertices (where
numpy's per-call overhead dominates), with numpy from it on."""


class Avoidance:
    """The avoidance choices of one planning call; `params` is the `BintreePlusPlanner`."""

    def __init__(self, params, problem: Problem, disks: DiskSet, polygons: Polygons, gaps: dict | None = None) -> None:
        self.p = params
        self.problem = problem
        self.disks = disks
        self.polygons = polygons
        self.clusters = polygons.clusters
        self._gaps: dict[int, list] = {} if gaps is None else gaps  # shared by a world's calls
        self._chains: dict = {}  # (side, disk, j, target, hug) -> `chain`'s walk, this call's

    def extremes(self, x: Point, target: Point, blocker: int, visible: bool = False, alone: bool = False):
        """The left and right avoidance waypoints of the obstacle `blocker` (with its
        cluster, or with `alone` by itself: its own valid vertices, those x can see) seen
        from `x` on the way to `target`: a list of ``(side, disk, j)``.

        The extreme vertices are free of the group's disks when x lies outside every
        polygon of the group. Where x is surrounded, or (`visible`) where x lies in the thin
        band between a disk and its polygon, only the vertices x can see are considered.
        Quick ways give the same vertices: a disk alone in closed form (`_single_extremes`),
        a cluster seen from outside its hull's box over the hull only (`_hull_extremes`), else
        over its vertex lists (`_cluster_extremes`)."""
        if not visible and not alone:
            quick = self._single_extremes(x, blocker)
            if quick is not None:
                return quick
            group = self.polygons.group_of(blocker)
            if len(group.member_list) > 1:
                hull = self.polygons.group_hull_lists(blocker)
                x0, x1 = float(x[0]), float(x[1])
                lo_x, lo_y, hi_x, hi_y = hull[4]
                margin = HULL_MARGIN
                if x0 < lo_x - margin or x0 > hi_x + margin or x1 < lo_y - margin or x1 > hi_y + margin:
                    return _hull_extremes(x0, x1, hull[:4])
                extent = _group_extent(x, group)
                if extent is not None:
                    return self._cluster_extremes(x, blocker, extent)
        d, poly = self.disks, self.polygons
        if alone:
            js = np.flatnonzero(poly.valid(blocker))
            pts, owners, idx = poly.vertices(blocker)[js], np.full(len(js), blocker), js
            visible = True
        else:
            pts, owners, idx = poly.group_vertices(blocker)
        if len(pts) == 0:
            return []
        rel = pts - x
        far = np.hypot(rel[:, 0], rel[:, 1]) > SAME_POINT
        if not far.all():
            pts, owners, idx, rel = pts[far], owners[far], idx[far], rel[far]
            if len(pts) == 0:
                return []
        group = None if alone else poly.group_of(blocker)
        members = np.array([blocker]) if group is None else group.members
        angle = np.arctan2(rel[:, 1], rel[:, 0])
        if len(members) == 1:
            i = int(members[0])
            dx, dy = d.cxl[i] - float(x[0]), d.cyl[i] - float(x[1])
            dist = math.hypot(dx, dy)
            r = float(d.radii[i])
            if dist <= r:
                extent = None
            else:
                mid, half = math.atan2(dy, dx), math.asin(r / dist)
                extent = (mid - half, mid + half)
        else:
            assert group is not None  # a group of two or more
            extent = _group_extent(x, group)
        if extent is not None:
            right, left = extent
            cut = left + 0.5 * (TWO_PI - (left - right))  # the middle of the free gap
            key = np.mod(angle - cut, TWO_PI)
        else:  # surrounded (x in a pocket): angles from the heading to the target
            heading = math.atan2(target[1] - x[1], target[0] - x[0])
            key = np.mod(angle - heading + math.pi, TWO_PI) - math.pi
        if extent is None or visible:
            sub = members
            dist = segments_points_distance(np.broadcast_to(x, pts.shape), pts, d.centres[sub])
            seen = np.flatnonzero(~np.any(dist < d.limits[sub][None, :], axis=1))
            if len(seen) == 0:
                return []
            picks = [
                (LEFT, int(seen[_extreme(key[seen], rel[seen], +1)])),
                (RIGHT, int(seen[_extreme(key[seen], rel[seen], -1)])),
            ]
        else:
            picks = [(LEFT, _extreme(key, rel, +1)), (RIGHT, _extreme(key, rel, -1))]
        out = []
        for side, k in picks:
            disk, j = int(owners[k]), int(idx[k])
            if not self.p.clusters and not poly.valid(disk)[j]:
                continue  # the seed's step 3.4: a waypoint inside another disk is deleted
            out.append((side, disk, j))
        return out

    def _cluster_extremes(self, x, blocker: int, extent: tuple[float, float]):
        """`extremes` of a cluster of two or more disks whose angular `extent` seen from x
        leaves a gap (x outside every polygon of it): its extreme valid vertices on each side
        of the gap, as the general way finds them, in one plain-Python pass over the
        cluster's vertex lists (`Polygons.group_vertex_lists`; the same arithmetic as numpy's
        ``arctan2`` and ``mod``, which agree with `math` bit for bit), or with numpy for
        clusters of `PYTHON_VERTICES` vertices or more."""
        lists = self.polygons.group_vertex_lists(blocker)
        if len(lists[0]) >= PYTHON_VERTICES:
            return self._cluster_extremes_numpy(x, blocker, extent)
        right, left = extent
        cut = left + 0.5 * (TWO_PI - (left - right))  # the middle of the free gap
        return _scan_extremes(float(x[0]), float(x[1]), cut, lists)

    def _cluster_extremes_numpy(self, x, blocker: int, extent: tuple[float, float]):
        """`_cluster_extremes` with numpy (quicker for `PYTHON_VERTICES` vertices or more)."""
        pts, owners, idx = self.polygons.group_vertices(blocker)
        if len(pts) == 0:
            return []
        relx, rely = pts[:, 0] - x[0], pts[:, 1] - x[1]
        far = np.hypot(relx, rely) > SAME_POINT
        if not far.all():
            owners, idx, relx, rely = owners[far], idx[far], relx[far], rely[far]
            if len(relx) == 0:
                return []
        right, left = extent
        cut = left + 0.5 * (TWO_PI - (left - right))  # the middle of the free gap
        key = np.mod(np.arctan2(rely, relx) - cut, TWO_PI)
        rel = np.column_stack([relx, rely])
        picks = ((side, _extreme(key, rel, sign)) for side, sign in ((LEFT, +1), (RIGHT, -1)))
        return [(side, int(owners[k]), int(idx[k])) for side, k in picks]

    def _single_extremes(self, x, disk: int):
        """`extremes` for a disk alone in its group, in closed form: the supporting vertex
        on each side is one of the two vertices around the point where the tangent from x
        touches the polygon's circumcircle. None (use the general way) when x is inside
        that circumcircle or a candidate vertex lies inside another disk."""
        d, poly = self.disks, self.polygons
        if self.p.clusters and poly.group_size(disk) != 1:
            return None
        if d.rl[disk] <= TOL:
            return None
        cx, cy = d.cxl[disk], d.cyl[disk]
        x0, x1 = float(x[0]), float(x[1])
        px, py = x0 - cx, x1 - cy
        dist = math.hypot(px, py)
        rho = poly.rho_list[disk]
        vx, vy = poly.vertex_lists(disk)
        ok = poly.valid_list(disk)
        m = poly.m
        step = TWO_PI / m
        theta = math.atan2(py, px)
        if dist <= rho * (1.0 + 1e-9):
            return self._vertex_extremes(x, disk, theta)
        gamma = math.acos(rho / dist)
        out = []
        for side, psi, sign in ((LEFT, theta - gamma, 1.0), (RIGHT, theta + gamma, -1.0)):
            lo = int(math.floor(psi / step)) % m
            hi = (lo + 1) % m
            if not (ok[lo] and ok[hi]):
                return None
            ax, ay = vx[lo] - x0, vy[lo] - x1
            bx, by = vx[hi] - x0, vy[hi] - x1
            turn = ax * by - ay * bx  # > 0: hi is counter-clockwise of lo seen from x
            j = hi if turn * sign > 0 else lo
            out.append((side, disk, j))
        return out

    def _vertex_extremes(self, x, disk: int, theta: float):
        """`_single_extremes` where x is vertex j of the disk's own polygon (the same point,
        bit for bit; `theta`: direction centre -> x): the two polygon edges from x are the
        tangents from x to the disk, so the extreme vertices seen from x are its neighbours,
        j - 1 on the LEFT and j + 1 on the RIGHT. None when x is not a vertex or a neighbour
        lies inside another disk."""
        poly = self.polygons
        m = poly.m
        j = round(theta / (TWO_PI / m)) % m
        vx, vy = poly.vertex_lists(disk)
        if vx[j] != float(x[0]) or vy[j] != float(x[1]):
            return None
        ok = poly.valid_list(disk)
        before, after = (j - 1) % m, (j + 1) % m
        if not (ok[before] and ok[after]):
            return None
        return [(LEFT, disk, before), (RIGHT, disk, after)]

    def reach(self, x, target, blocker: int, depth: int, seen: set) -> list:
        """Waypoints ``(side, disk, j, target, prefix)`` around `blocker` whose leg from `x`
        is free; a blocked leg avoids its own blocker on the way (fix 1). `prefix` is an
        entry point (see `entry`) to pass before vertex j, or None."""
        out: list = []
        detours: list = []
        group = self.polygons.group_set(blocker)
        first_blocker = self.disks.first_blocker
        for side, disk, j in self.extremes(x, target, blocker):
            vx, vy = self.polygons.vertex_lists(disk)
            point = (vx[j], vy[j])
            hit = first_blocker(x, point) if self.p.check_legs else -1
            if hit >= 0 and hit in group:
                # x lies between a disk of the group and its polygon: enter that disk's
                # polygon where the tangent from x meets it, then follow its vertices
                point, j = self.entry(x, side, hit)
                if first_blocker(x, point) >= 0:
                    continue
                key = (hit, j, side, "entry")
                if key not in seen:
                    seen.add(key)
                    out.append((side, hit, j, target, point))
                continue
            if hit < 0:
                key = (disk, j, side)
                if key not in seen:
                    seen.add(key)
                    out.append((side, disk, j, target, None))
            elif depth < self.p.max_leg_depth and hit not in group:
                detours.append((point, hit))
        # detours last, so that a waypoint reached directly keeps its own target
        for point, hit in detours:
            out.extend(self.reach(x, point, hit, depth + 1, seen))
        return out

    def entry(self, x, side: int, disk: int) -> tuple[np.ndarray, int]:
        """Where the tangent from x to `disk` (travelling with `side`'s orientation) meets
        the disk's polygon, for an x inside the polygon but outside the disk: the meeting
        point of that tangent with the tangent of the next polygon edge, and the index of
        the vertex that edge leads to."""
        s = ORIENTATION[side]
        c, r = self.disks.centres[disk], float(self.disks.radii[disk])
        theta, alpha = tangent_angle(x, c, r)
        arrive = theta + s * alpha
        m = self.polygons.m
        step = TWO_PI / m
        edge = TWO_PI * np.arange(m) / m - s * step / 2  # tangent angle of the edge into vertex j
        progress = np.mod(s * (edge - arrive), TWO_PI)
        j = int(np.argmin(progress))
        delta = float(progress[j])
        mid = arrive + s * delta / 2
        point = c + (r / math.cos(delta / 2)) * np.array([math.cos(mid), math.sin(mid)])
        return point, j

    def chain(self, side: int, disk: int, j: int, target, hug: bool = False):
        """`_chain` from vertex j of `disk`, made once per planning call for each starting
        vertex, side, target and `hug` (the walk depends on nothing else; callers never modify
        what it returns)."""
        memo = (side, disk, j, float(target[0]), float(target[1]), hug)
        out = self._chains.get(memo)
        if out is None:
            out = self._chains[memo] = self._chain(side, disk, j, target, hug)
        return out

    def _chain(self, side: int, disk: int, j: int, target, hug: bool = False):
        """Circumscribed waypoints from vertex j of `disk`, travelling in the direction of
        `side`: along the disk's polygon until `target` is in view of the disk, the next leg
        is blocked, or the next vertex lies inside a neighbour. Unless a leg was blocked,
        while the cluster still stands between the current vertex and `target` the walk
        jumps to the same side's extreme vertex of the cluster seen from the current vertex
        (the next vertex of its hull) and goes on, at most `hull_steps` times. With `hug`,
        a notch is passed instead by wrapping the neighbour that holds the next vertex
        (`hug_step`), at most once per disk of the cluster, so that the walk follows the
        cluster's boundary into a pocket (`in_pocket`). Returns the points ``(K, 2)``, the
        disk of each point, the merge key ``(disk, j)`` of the last one, and whether the
        last walk stopped at a notch (see `polygon_steps`)."""
        poly = self.polygons
        multi = self.p.clusters and poly.group_size(disk) > 1
        members = poly.group_of(disk).member_list if multi else []
        pts: list = []
        labels: list = []
        notch = False
        steps = len(members) if hug else self.p.hull_steps
        for jump in range(steps + 1):
            run, j, notch = self.polygon_steps(side, disk, j, target)
            pts.extend(run)
            labels.extend([disk] * len(run))
            if not multi or notch is None or jump == steps:
                break
            cur = pts[-1]
            if self.disks.local_free(cur[0], cur[1], float(target[0]), float(target[1]), members):
                break
            if hug:
                step = self.hug_step(cur, side, disk, j, target, notch, members)
                if step is None:
                    break
                more, more_labels, key, done = step
                pts.extend(more)
                labels.extend(more_labels)
                if done:
                    return np.array(pts), labels, key, False
                disk, j = key
                run, j, notch = self.polygon_steps(side, disk, j, target)
                del run  # the walk ended at vertex j for one of polygon_steps' reasons: the same one
                if notch is None:
                    break
                continue
            nxt = [e for e in self.extremes(np.array(cur), target, disk) if e[0] == side]
            if not nxt:
                break
            _side, d2, j2 = nxt[0]
            if (d2, j2) == (disk, j):
                break
            if self.p.check_legs and self.disks.first_blocker(np.array(cur), poly.vertices(d2)[j2]) >= 0:
                break
            disk, j = d2, j2
        return np.array(pts), labels, (disk, j), notch

    def in_pocket(self, target, disk: int) -> bool:
        """`target` lies in a pocket of the cluster of `disk` (a cluster of two or more
        disks): within its convex hull, where no line through `target` leaves the whole
        cluster on one side (the cluster hides at least half a turn, or surrounds it). A walk
        along the hull (`chain`) passes over such a pocket."""
        if not self.p.clusters:
            return False
        group = self.polygons.group_of(disk)
        if len(group.member_list) < 2 or group.outside_box(float(target[0]), float(target[1])):
            return False  # (outside the box, the members lie within less than half a turn)
        extent = _group_extent(target, group)
        return extent is None or extent[1] - extent[0] >= math.pi

    def hug_step(self, cur, side: int, disk: int, j: int, target, notch: bool, members: list):
        """From `cur` (vertex j of `disk`, where the walk stopped) around the next disk k of
        the cluster: at a notch (`notch`) the one neighbour that holds the next vertex, else
        the first of `members` that the segment from `cur` to `target` enters. The tangent
        from `cur` to k and on around k (`onward`) until `target` comes in view or the first
        valid vertex of k's polygon and its walk. Returns ``(points, labels, key, done)``
        (`done`: `target` in view, `key` then names the end; else `key` is ``(k, j)`` of the
        vertex reached), or None when there is no such single disk, the notch is a narrow
        gap (`gap_neighbours`) or a leg is blocked."""
        d, poly = self.disks, self.polygons
        s = ORIENTATION[side]
        if notch:
            nxt = (j + s) % poly.m
            vx, vy = poly.vertex_lists(disk)
            px, py = vx[nxt], vy[nxt]
            holders = [k for k in poly.near(disk) if (px - d.cxl[k]) ** 2 + (py - d.cyl[k]) ** 2 < d.liml[k] ** 2]
            if len(holders) != 1 or holders[0] in self.gap_neighbours(disk):
                return None  # (a narrow gap stops the walk: `passage` goes on past it)
            k = holders[0]
        else:
            k = d.first_blocker(np.asarray(cur, dtype=float), np.asarray(target, dtype=float))
            if k < 0 or k == disk or k not in members:
                return None
        theta, alpha = tangent_angle(cur, (d.cxl[k], d.cyl[k]), d.rl[k])
        start = (float(cur[0]), float(cur[1]))
        key = ("hug", k, side, round(start[0], 9), round(start[1], 9))
        rest = self.onward(start, side, k, [], theta + s * alpha, target, key)
        if rest is None:
            return None
        pts, labels, end, _group = rest
        return list(map(tuple, pts.tolist())), labels, end, end == key

    def passage(self, q, side: int, disk: int, j: int, target) -> list:
        """The ways past the narrow gap that stops a walk around `disk` at vertex j, if
        there is one: the next vertex in the travel direction of `side` lies inside exactly
        one other disk k, a `gap_neighbours` of `disk`. `q` is the point before vertex j on the
        path. A list of children (see `through`): across the gap, and along it."""
        d, poly = self.disks, self.polygons
        nxt = (j + ORIENTATION[side]) % poly.m
        if poly.valid_list(disk)[nxt]:
            return []
        vx, vy = poly.vertex_lists(disk)
        px, py = vx[nxt], vy[nxt]
        holders = [k for k in poly.near(disk) if (px - d.cxl[k]) ** 2 + (py - d.cyl[k]) ** 2 < d.liml[k] ** 2]
        if len(holders) != 1 or holders[0] not in self.gap_neighbours(disk):
            return []
        out = []
        for cross in (True, False):
            child = self.through(q, side, disk, holders[0], target, cross)
            if child is not None:
                out.append(child)
        return out

    def gap_neighbours(self, disk: int) -> list:
        """Disks k whose gap to `disk` is narrower than the polygon's overshoot (so `disk`'s
        polygon reaches into k) but which do not overlap `disk` by more than `TOL`: the
        tolerance lets a path pass between them where no polygon vertex does."""
        out = self._gaps.get(disk)
        if out is None:
            d = self.disks
            out = []
            if d.rl[disk] > TOL:
                for k in self.polygons.near(disk):
                    gap = math.hypot(d.cxl[k] - d.cxl[disk], d.cyl[k] - d.cyl[disk]) - d.rl[disk] - d.rl[k]
                    if gap >= -TOL and d.rl[k] > TOL:
                        out.append(k)
            self._gaps[disk] = out
        return out

    def through(self, q, side: int, disk: int, k: int, target, cross: bool):
        """A way from `q` past the narrow gap between `disk` and its `gap_neighbours` k,
        passing `disk` on `side`: the tangent from `q` to `disk` and circumscribed corners up
        to the tangent at the gap's direction (pieces fine enough to stay out of k); then,
        with `cross`, the middle of the gap and the same onto k, travelling the other way
        round it; without, on along `disk` past the gap. Onwards (`onward`) the corners end
        where the tangent from `target` leaves the circle, or at the first valid polygon
        vertex beyond the gap, from which the walk goes on (`polygon_steps`). Returns
        ``(points (K, 2), labels, key, (group, side))`` as a child of the tree (the middle of
        a gap is labelled -1), or None when the gap is not on this way round (a sweep of
        half a turn or more) or a leg is blocked."""
        d = self.disks
        s = ORIENTATION[side]
        ci_x, ci_y, ri = d.cxl[disk], d.cyl[disk], d.rl[disk]
        ck_x, ck_y, rk = d.cxl[k], d.cyl[k], d.rl[k]
        gap = math.hypot(ck_x - ci_x, ck_y - ci_y) - ri - rk
        phi = math.atan2(ck_y - ci_y, ck_x - ci_x)
        theta, alpha = tangent_angle(q, (ci_x, ci_y), ri)
        arrive = theta + s * alpha
        sweep = (s * (phi - arrive)) % TWO_PI
        if sweep > TWO_PI - 1e-12:
            sweep = 0.0
        if sweep >= math.pi:
            return None  # the gap is behind: not on this way round
        start = (float(q[0]), float(q[1]))
        target = np.asarray(target, dtype=float)
        if not cross:
            return self.onward(start, side, disk, [(arrive, sweep)], phi, target, ("along", disk, k, side))
        middle = (ci_x + (ri + 0.5 * gap) * math.cos(phi), ci_y + (ri + 0.5 * gap) * math.sin(phi))
        before = self._corner_run(start, disk, s, [(arrive, sweep)], middle)
        if before is None:
            return None
        side2 = RIGHT if side == LEFT else LEFT
        key = ("across", disk, k, side)
        if d.first_blocker(np.array(middle), target) < 0:  # across, and the target in view
            return np.array(before + [middle]), [disk] * len(before) + [-1], key, (self.polygons.group_label(k), side2)
        rest = self.onward(middle, side2, k, [], phi + math.pi, target, key)
        if rest is None:
            return None
        pts, labels, key, arrival = rest
        return np.vstack([np.array(before + [middle]), pts]), [disk] * len(before) + [-1] + labels, key, arrival

    def onward(self, start, side: int, disk: int, spans: list, angle: float, target, key):
        """Corners around `disk` from `start`: over `spans` (``(tangent angle, sweep)``, in
        the orientation of `side`), then on from the tangent at `angle` to where the tangent
        from `target` leaves the circle or, if the edge after the first valid polygon vertex
        comes sooner, to that vertex and the walk beyond it. A child ``(points, labels, key,
        (group, side))`` or None when a leg is blocked."""
        d, poly = self.disks, self.polygons
        s = ORIENTATION[side]
        m = poly.m
        step = TWO_PI / m
        ok = poly.valid_list(disk)
        best_j, best = -1, math.inf
        for j in range(m):  # the edge into vertex j is tangent at step * j - s * step / 2
            if ok[j]:
                progress = (s * (step * j - s * step / 2 - angle)) % TWO_PI
                if progress < best:
                    best_j, best = j, progress
        cx, cy, r = d.cxl[disk], d.cyl[disk], d.rl[disk]
        tt, at = tangent_angle(target, (cx, cy), r)
        leave = (s * (tt - s * at - angle)) % TWO_PI
        if leave > TWO_PI - 1e-12:
            leave = 0.0
        group = (poly.group_label(disk), side)
        if leave <= best + step:  # the target comes in view before the edge after the next vertex
            corners = self._corner_run(start, disk, s, spans + [(angle, leave)], None)
            if not corners:
                return None
            return np.array(corners), [disk] * len(corners), key, group
        if best >= math.pi:
            return None
        vx, vy = poly.vertex_lists(disk)
        corners = self._corner_run(start, disk, s, spans + [(angle, best)], (vx[best_j], vy[best_j]))
        if corners is None:
            return None
        run, j_end, _notch = self.polygon_steps(side, disk, best_j, target)
        pts = corners + run
        return np.array(pts), [disk] * len(pts), (disk, j_end), group

    def _corner_run(self, start, disk: int, s: int, spans: list, end):
        """Circumscribed corners around `disk` over `spans` (``(tangent angle, sweep)`` each,
        orientation `s`; pieces of at most `tight_step`, halved until every leg
        from `start` through the corners to `end` (if given) is free, at most 64 pieces per
        span); a list of points, or None when no such run is free."""
        d = self.disks
        cx, cy, r = d.cxl[disk], d.cyl[disk], d.rl[disk]
        first_blocker = d.first_blocker
        base = self.p.tight_step
        pieces = [max(1, math.ceil(sweep / base)) if sweep > 1e-12 else 0 for _a, sweep in spans]
        while True:
            corners: list[tuple[float, float]] = []
            for (a, sweep), n in zip(spans, pieces):
                if n:
                    h = sweep / n
                    rho = r / math.cos(h / 2)
                    mids = [a + s * (t + 0.5) * h for t in range(n)]
                    corners.extend((cx + rho * math.cos(m), cy + rho * math.sin(m)) for m in mids)
            legs = [start] + corners + ([end] if end is not None else [])
            if all(first_blocker(np.array(a), np.array(b)) < 0 for a, b in itertools.pairwise(legs)):
                return corners
            if not any(pieces) or max(pieces) >= 64:
                return None
            pieces = [2 * n for n in pieces]

    def polygon_steps(self, side: int, disk: int, j: int, target):
        """Vertices of `disk`'s polygon from j on, in the travel direction of `side`, until
        `target` is in view of the disk (`notch` False), the next vertex is invalid (`notch`
        True) or the next edge is blocked (`notch` None). Polygon edges can only enter the
        disks `near` this one. Returns ``[(x, y), ...]``, the last index and `notch`."""
        d, poly = self.disks, self.polygons
        s = ORIENTATION[side]
        m = poly.m
        vx, vy = poly.vertex_lists(disk)
        ok = poly.valid_list(disk)
        near = poly.near(disk) if self.p.check_legs else []
        cx, cy, lim = d.cxl[disk], d.cyl[disk], d.liml[disk]
        tx, ty = float(target[0]), float(target[1])
        picked = [(vx[j], vy[j])]
        notch = False  # True: stopped at a notch; False: the target is in view; None: blocked
        for _ in range(m - 1):
            px, py = vx[j], vy[j]
            # does the disk still stand between this vertex and the target?
            dx, dy = tx - px, ty - py
            if not segment_enters_disk(px, py, dx, dy, dx * dx + dy * dy, cx, cy, lim):
                break
            nxt = (j + s) % m
            if not ok[nxt]:
                notch = True
                break
            if near and not d.local_free(px, py, vx[nxt], vy[nxt], near):
                notch = None
                break
            j = nxt
            picked.append((vx[j], vy[j]))
        return picked, j, notch

    def apexes(self, x, target, blocker: int) -> list:
        """The seed's single apex per side (fix 3 off): the meeting point of the tangent from
        x and the tangent from `target` on that side; ``(side, point)``, None beyond 180
        degrees or inside a disk."""
        c, r = self.disks.centres[blocker], self.disks.radii[blocker]
        out = []
        tx, ax = tangent_angle(x, c, r)
        tg, ag = tangent_angle(target, c, r)
        for side in (LEFT, RIGHT):
            s = ORIENTATION[side]
            arrive = tx + s * ax
            leave = tg - s * ag
            sweep = np.mod(s * (leave - arrive), TWO_PI)
            if sweep >= math.pi - 1e-9:
                continue  # parallel tangents or beyond: the seed's apex is undefined or wrong
            mid = arrive + s * sweep / 2
            point = c + r / math.cos(sweep / 2) * np.array([math.cos(mid), math.sin(mid)])
            if self.problem.inside(point):
                continue
            out.append((side, point))
        return out

    def reach_apex(self, x, target, blocker: int, depth: int) -> list:
        """`reach` for the seed's apexes (fix 3 off): ``(disk, point)`` with a free leg."""
        out = []
        for _side, point in self.apexes(x, target, blocker):
            hit = self.disks.first_blocker(x, point) if self.p.check_legs else -1
            if hit < 0:
                out.append((blocker, point))
            elif depth < self.p.max_leg_depth and hit != blocker:
                out.extend(self.reach_apex(x, point, hit, depth + 1))
        return out


def _hull_extremes(x0: float, x1: float, lists: tuple) -> list:
    """`_scan_extremes` of the vertex lists ``(xs, ys, owners, indices)`` of a convex hull
    seen from ``(x0, x1)`` outside it, by cross products: the most counter-clockwise vertex
    (LEFT) and the most clockwise (RIGHT); of vertices within ``TIE`` radians of each other
    the farther."""
    xs, ys, owners, idx = lists
    tie2 = TIE * TIE
    li = ri = 0
    lx = rx = xs[0] - x0
    ly = ry = ys[0] - x1
    ln = rn = lx * lx + ly * ly
    for k in range(1, len(xs)):
        vx, vy = xs[k] - x0, ys[k] - x1
        vn = vx * vx + vy * vy
        cross = lx * vy - ly * vx
        if cross > 0.0 if cross * cross > tie2 * ln * vn else vn > ln:
            li, lx, ly, ln = k, vx, vy, vn
        cross = rx * vy - ry * vx
        if cross < 0.0 if cross * cross > tie2 * rn * vn else vn > rn:
            ri, rx, ry, rn = k, vx, vy, vn
    return [(LEFT, owners[li], idx[li]), (RIGHT, owners[ri], idx[ri])]


def _scan_extremes(x0: float, x1: float, cut: float, lists: tuple) -> list:
    """The extreme vertices ``[(LEFT, disk, j), (RIGHT, disk, j)]`` among the vertex lists
    ``(xs, ys, owners, indices)`` seen from ``(x0, x1)``, all of which it sees within an arc
    that leaves out the direction `cut` (radians): the largest and the smallest key
    ``(atan2 - cut) mod 2 pi`` (ties within `TIE`: the farthest), in plain Python."""
    xs, ys, owners, idx = lists
    atan2, hypot = math.atan2, math.hypot
    keys: list[float] = []
    rows: list[int] = []
    for k in range(len(xs)):
        rx, ry = xs[k] - x0, ys[k] - x1
        if hypot(rx, ry) > SAME_POINT:
            keys.append((atan2(ry, rx) - cut) % TWO_PI)
            rows.append(k)
    if not keys:
        return []
    out = []
    for side, value in ((LEFT, max(keys)), (RIGHT, min(keys))):
        k = keys.index(value)
        ties = [t for t, v in enumerate(keys) if abs(v - value) <= TIE]
        if len(ties) > 1:
            far = [(xs[rows[t]] - x0) ** 2 + (ys[rows[t]] - x1) ** 2 for t in ties]
            k = ties[far.index(max(far))]
        out.append((side, owners[rows[k]], idx[rows[k]]))
    return out


def _group_extent(point, group) -> tuple[float, float] | None:
    """`planner.clusters.angular_extent` of the member disks of `group` (a `Group`) seen from
    `point`, from the group's cached lists when it is small."""
    if len(group.member_list) <= PYTHON_BELOW:
        return angular_extent_lists(point, group.xs, group.ys, group.rs)
    return angular_extent(point, group.centres, group.radii)


def _extreme(key: np.ndarray, rel: np.ndarray, sign: int, eps: float = TIE) -> int:
    """Index of the largest (`sign` +1) or smallest (-1) angle in `key`; among vertices
    collinear with the extreme one (within `eps` radians), the farthest (`rel` are the
    offsets from the viewpoint), so that a straight run of hull vertices is one leg."""
    k = int(np.argmax(key)) if sign > 0 else int(np.argmin(key))
    ties = np.flatnonzero(np.abs(key - key[k]) <= eps)
    if len(ties) > 1:
        k = int(ties[np.argmax(rel[ties, 0] ** 2 + rel[ties, 1] ** 2)])
    return k
