"""`bintree-plus`: the seed's tree planner, made safe, complete and near-optimal.

Metres and radians; angles counter-clockwise from +x. An orientation ``s`` is ``+1`` for
counter-clockwise travel around a disk's centre and ``-1`` for clockwise.

The seed's idea is kept: from a tree node X heading for the goal G, the obstacle in the way
is avoided on its left and on its right through waypoints built from tangents, and the
shortest branch to reach G wins. Each known flaw of the seed (the algorithm note,
`shared/notes/algorithm.md`, flaws 1-6) has its fix, and each fix can be switched off to measure its gain:

1. `check_legs`: every new leg X -> waypoint is checked against all disks; a blocked leg
   avoids its blocker on the way to that waypoint (left and right again, up to
   `max_leg_depth` nested blockers) instead of being accepted.
2. `first_entered`: the obstacle chosen is the one segment X -> G enters first (smallest
   entry parameter), not the one whose centre is nearest to X.
3. `multi_waypoints`: instead of the single apex of two tangent lines, a disk is wrapped by
   as many circumscribed waypoints as the swept arc needs: the vertices of a fixed regular
   `polygon_sides`-gon circumscribed about each disk (so no Figure 93 overshoot and no
   parallel-tangent degeneracy at 180 degrees; fixed vertices also let branches merge).
   `tighten` then shortens the final path: shortcuts where a straight leg is free, and each
   run of waypoints around one disk is rebuilt from the exact tangent points of its
   neighbours with pieces of at most `tight_step` radians. Every change is checked against
   all disks and kept only if collision-free and shorter.
4. `clusters`: a connected cluster of overlapping disks is one obstacle: its left and right
   extremes seen from X (the angular extent of the whole cluster) are the waypoints, taken
   among the cluster's polygon vertices that lie outside every disk. Where a cluster
   surrounds X (a pocket), the extreme *visible* vertices are used; where X lies between a
   disk and its polygon, the tangent from X enters that polygon at an extra point (`entry`).
   Walking around a cluster, a notch between two disks is crossed by a jump to the next
   hull vertex (`hull_steps`).
5. `bound`: best-first expansion by ``length so far + straight distance to G`` with
   branch-and-bound (a branch that cannot beat the best complete path is dropped; the first
   complete path taken off the queue is the best of the tree) and merging of branches that
   reach the same polygon vertex (only the shorter is kept). Off, the tree is expanded level
   by level like the seed's, every complete leaf is kept, and the shortest is chosen.
   (`skip_corners`: a child whose first leg turns back sharply is also tried straight from
   the waypoint before its parent, as Theta* does; the search's cost then follows the
   obstacles near the path, not the map's size, and a uniform grid (`planner.spatial`)
   culls the blocking tests on large maps.)
6. `fallback`: the search is capped at `max_nodes` expansions; when it hits the cap or runs
   out of branches (which proves nothing), the exact `planner.optimal` search answers
   instead, and ``stats["fallback"] = 1`` with ``stats["fallback_reason"]`` says so. A path
   that failed the final exact clearance check (which should never happen) also falls back.
   `no_path` is reported only when that exact search proves it.
"""

from __future__ import annotations

import heapq
import math
from collections import deque
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from planner.check import polyline_clearance
from planner.clusters import TWO_PI, DiskClusters, angular_extent
from planner.geometry import segments_points_distance
from planner.problem import TOL, Plan, PlanStatus, Problem, polyline_length
from planner.spatial import DiskGrid

LEFT = 0
"""Pass the obstacle on the left of the way (counter-clockwise-most seen from X): the path
then travels clockwise around the disk."""
RIGHT = 1
_ORIENTATION = {LEFT: -1, RIGHT: +1}
_SAME_POINT = 1e-9
_PYTHON_BELOW = 24  # up to this many disks, blocking tests run in plain Python


@dataclass(frozen=True)
class BintreePlusPlanner:
    """The seed's binary-tree planner with flaws 1-6 fixed (see the module docstring).

    - `polygon_sides`: vertices of the circumscribed polygon of every disk (search
      waypoints); 24 keeps a wrapped arc within 0.6 % of its length before tightening.
    - `tight_step`: largest angle (radians) of one circumscribed piece after tightening.
    - `max_nodes`: node expansions before the search gives up (then `fallback`).
    - `max_leg_depth`: nested blockers a leg may avoid on the way to its waypoint.
    - `grid_from`: from this many disks on, blocking tests walk a uniform grid
      (`planner.spatial.DiskGrid`) instead of testing every disk with numpy.
    - `hull_steps`: legs along a cluster's hull made in one tree step.
    - `skip_corners`: a child whose first leg turns back sharply is tried straight from
      the waypoint before its parent's (an any-angle repair, as in Theta*).
    - `tighten_passes`: rounds of rebuilding the runs around each disk (each round starts
      from the tangent points the previous one found).
    - `check_legs`, `first_entered`, `multi_waypoints`, `tighten`, `clusters`, `bound`,
      `fallback`: the fixes, each on by default; switch one off to measure its gain.
    """

    name: ClassVar[str] = "bintree-plus"
    polygon_sides: int = 24
    tight_step: float = 0.05
    max_nodes: int = 4000
    max_leg_depth: int = 4
    tighten_passes: int = 1
    grid_from: int = 48
    hull_steps: int = 1
    skip_corners: bool = True
    check_legs: bool = True
    first_entered: bool = True
    multi_waypoints: bool = True
    tighten: bool = True
    clusters: bool = True
    bound: bool = True
    fallback: bool = True

    def __post_init__(self) -> None:
        if not (isinstance(self.polygon_sides, int) and self.polygon_sides >= 6):
            raise ValueError(f"polygon_sides must be an integer >= 6, got {self.polygon_sides!r}")
        if not (0.0 < self.tight_step <= math.pi / 4):
            raise ValueError(f"tight_step must be in (0, pi/4] radians, got {self.tight_step}")
        if not (isinstance(self.max_nodes, int) and self.max_nodes >= 1):
            raise ValueError(f"max_nodes must be a positive integer, got {self.max_nodes!r}")
        if not (isinstance(self.tighten_passes, int) and self.tighten_passes >= 1):
            raise ValueError(f"tighten_passes must be a positive integer, got {self.tighten_passes!r}")
        if not (isinstance(self.max_leg_depth, int) and self.max_leg_depth >= 0):
            raise ValueError(f"max_leg_depth must be a non-negative integer, got {self.max_leg_depth!r}")

    def plan(self, problem: Problem) -> Plan:
        status = problem.endpoint_status()
        if status is not None:
            return Plan.failed(status, "start or goal inside a planning disk or not finite")
        try:
            return _Search(self, problem).run()
        except Exception as exc:  # a bug: reported, never raised
            return Plan.failed(PlanStatus.ERROR, f"{type(exc).__name__}: {exc}")


class _Search:
    """One planning call: the disks, lazy polygon vertices and clusters, and the tree."""

    def __init__(self, planner: BintreePlusPlanner, problem: Problem) -> None:
        self.p = planner
        self.problem = problem
        self.start = np.asarray(problem.start, dtype=float)
        self.goal = np.asarray(problem.goal, dtype=float)
        self.centres = np.asarray(problem.centres, dtype=float)
        self.radii = np.asarray(problem.radii, dtype=float)
        self.n = len(self.radii)
        limits = self.radii - TOL
        self.limits = limits
        self.limit2 = np.where(limits > 0.0, limits * limits, -1.0)
        self.cx = self.centres[:, 0].copy()
        self.cy = self.centres[:, 1].copy()
        self.cxl, self.cyl, self.liml = self.cx.tolist(), self.cy.tolist(), limits.tolist()
        self._near: dict[int, list] = {}
        self._vlists: dict[int, tuple[list, list]] = {}
        self._oklists: dict[int, list] = {}
        self.rl = self.radii.tolist()
        use_grid = planner.first_entered and self.n >= planner.grid_from
        self.grid = DiskGrid.build(self.centres, self.radii) if use_grid else None
        m = planner.polygon_sides
        self.m = m
        angles = TWO_PI * np.arange(m) / m
        self.unit = np.column_stack([np.cos(angles), np.sin(angles)])
        self.rho = self.radii / math.cos(math.pi / m)
        self._vertices: dict[int, np.ndarray] = {}
        self._valid: dict[int, np.ndarray] = {}
        self._cluster_vertices: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self.clusters = DiskClusters(self.centres, self.radii)
        self.checks = 0
        self.expanded = 0
        self.pushed = 0

    # ----------------------------------------------------------------- blocking tests
    def first_blocker(self, a: np.ndarray, b: np.ndarray) -> int:
        """The disk segment a -> b enters (closer than ``R - TOL``) first, or -1. With
        `first_entered` off, the seed's rule: the blocker whose centre is nearest to a."""
        self.checks += 1
        if self.n == 0:
            return -1
        if self.grid is not None:
            return self._grid_first_blocker(a, b)
        if self.n <= _PYTHON_BELOW and self.p.first_entered:
            return self._py_first_blocker(float(a[0]), float(a[1]), float(b[0]), float(b[1]))
        ax, ay = float(a[0]), float(a[1])
        dx, dy = float(b[0]) - ax, float(b[1]) - ay
        dd = dx * dx + dy * dy
        rx = self.cx - ax
        ry = self.cy - ay
        if dd > 0.0:
            proj = rx * dx + ry * dy
            t = proj * (1.0 / dd)
            np.clip(t, 0.0, 1.0, out=t)
            ex = rx - t * dx
            ey = ry - t * dy
        else:
            proj = np.zeros(self.n)
            ex, ey = rx, ry
        blocked = ex * ex + ey * ey < self.limit2
        if not blocked.any():
            return -1
        idx = np.flatnonzero(blocked)
        if len(idx) == 1:
            return int(idx[0])
        if not self.p.first_entered or dd == 0.0:
            near = rx[idx] ** 2 + ry[idx] ** 2
            return int(idx[np.argmin(near)])
        along = proj[idx] / math.sqrt(dd)
        perp2 = np.maximum(rx[idx] ** 2 + ry[idx] ** 2 - along**2, 0.0)
        entry = along - np.sqrt(np.maximum(self.radii[idx] ** 2 - perp2, 0.0))
        return int(idx[np.argmin(entry)])

    def _py_first_blocker(self, ax: float, ay: float, bx: float, by: float) -> int:
        """`first_blocker` in plain Python, faster than numpy for a few disks."""
        dx, dy = bx - ax, by - ay
        dd = dx * dx + dy * dy
        length = math.sqrt(dd)
        cx, cy, lim, rr = self.cxl, self.cyl, self.liml, self.rl
        best, best_entry = -1, math.inf
        for k in range(self.n):
            limit = lim[k]
            if limit <= 0.0:
                continue
            px, py = cx[k] - ax, cy[k] - ay
            proj = px * dx + py * dy
            t = proj / dd if dd > 0.0 else 0.0
            t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
            ex, ey = px - t * dx, py - t * dy
            if ex * ex + ey * ey >= limit * limit:
                continue
            if length > 0.0:
                along = proj / length
                perp2 = max(px * px + py * py - along * along, 0.0)
                entry = along - math.sqrt(max(rr[k] * rr[k] - perp2, 0.0))
            else:
                entry = 0.0
            if entry < best_entry:
                best, best_entry = k, entry
        return best

    def _grid_first_blocker(self, a: np.ndarray, b: np.ndarray) -> int:
        """`first_blocker` through the uniform grid (`planner.spatial.DiskGrid`): cells are
        walked from a; once a blocker is found, the walk ends at the cell holding its entry
        point, since a disk entered earlier is registered in a cell crossed before it."""
        grid = self.grid
        ax, ay = float(a[0]), float(a[1])
        dx, dy = float(b[0]) - ax, float(b[1]) - ay
        dd = dx * dx + dy * dy
        length = math.sqrt(dd)
        cx, cy, lim, rr = self.cxl, self.cyl, self.liml, self.rl
        cells = grid.cells
        seen: set = set()
        walked: set = set()
        best, best_entry, stop = -1, math.inf, None
        for key in grid.walk((ax, ay), (ax + dx, ay + dy)):
            walked.add(key)
            members = cells.get(key)
            if members:
                for k in members:
                    if k in seen:
                        continue
                    seen.add(k)
                    limit = lim[k]
                    if limit <= 0.0:
                        continue
                    px, py = cx[k] - ax, cy[k] - ay
                    proj = px * dx + py * dy
                    t = proj / dd if dd > 0.0 else 0.0
                    t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
                    ex, ey = px - t * dx, py - t * dy
                    if ex * ex + ey * ey >= limit * limit:
                        continue
                    if length > 0.0:
                        along = proj / length
                        perp2 = max(px * px + py * py - along * along, 0.0)
                        entry = along - math.sqrt(max(rr[k] * rr[k] - perp2, 0.0))
                    else:
                        entry = 0.0
                    if entry < best_entry:
                        best, best_entry = k, entry
                        s = min(max(entry / length, 0.0), 1.0) if length > 0.0 else 0.0
                        stop = (
                            math.floor((ax + s * dx - grid.origin[0]) / grid.cell),
                            math.floor((ay + s * dy - grid.origin[1]) / grid.cell),
                        )
            if stop is not None and stop in walked:
                break
        return best

    def local_free(self, ax: float, ay: float, bx: float, by: float, disks) -> bool:
        """Segment a -> b enters none of `disks` (a short list: plain Python)."""
        dx, dy = bx - ax, by - ay
        dd = dx * dx + dy * dy
        cx, cy, lim = self.cxl, self.cyl, self.liml
        for k in disks:
            if lim[k] <= 0.0:
                continue
            px, py = cx[k] - ax, cy[k] - ay
            t = (px * dx + py * dy) / dd if dd > 0.0 else 0.0
            t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
            ex, ey = px - t * dx, py - t * dy
            if ex * ex + ey * ey < lim[k] * lim[k]:
                return False
        return True

    # ----------------------------------------------------------------- polygon vertices
    def vertices(self, disk: int) -> np.ndarray:
        """``(M, 2)`` vertices of the circumscribed polygon of `disk` (vertex j at angle
        ``2 pi j / M``, distance ``R / cos(pi / M)`` from the centre)."""
        v = self._vertices.get(disk)
        if v is None:
            v = self.centres[disk] + self.rho[disk] * self.unit
            self._vertices[disk] = v
        return v

    def near(self, disk: int) -> list:
        """Other disks that a vertex or an edge of `disk`'s polygon can enter."""
        out = self._near.get(disk)
        if out is None:
            gap = np.hypot(self.cx - self.cx[disk], self.cy - self.cy[disk]) - self.radii - self.rho[disk]
            gap[disk] = 1.0
            out = np.flatnonzero(gap < 0.0).tolist()
            self._near[disk] = out
        return out

    def _vertex_lists(self, disk: int) -> tuple[list, list]:
        out = self._vlists.get(disk)
        if out is None:
            v = self.vertices(disk)
            out = (v[:, 0].tolist(), v[:, 1].tolist())
            self._vlists[disk] = out
        return out

    def _valid_list(self, disk: int) -> list:
        out = self._oklists.get(disk)
        if out is None:
            out = self.valid(disk).tolist()
            self._oklists[disk] = out
        return out

    def valid(self, disk: int) -> np.ndarray:
        """``(M,)`` booleans: vertex j of `disk` lies outside every disk (touching allowed)."""
        ok = self._valid.get(disk)
        if ok is None:
            v = self.vertices(disk)
            near = self.near(disk)
            if near:
                dist = np.hypot(v[:, None, 0] - self.cx[near], v[:, None, 1] - self.cy[near])
                ok = ~np.any(dist < self.limits[near][None, :], axis=1)
            else:
                ok = np.ones(self.m, dtype=bool)
            self._valid[disk] = ok
        return ok

    def group(self, disk: int) -> np.ndarray:
        """The disks treated as one obstacle with `disk`: its cluster, or itself alone."""
        if self.p.clusters:
            return self.clusters.cluster_of(disk)
        return np.array([disk])

    def group_vertices(self, disk: int):
        """Valid vertices of the group of `disk`: points ``(K, 2)``, owner disks, indices.
        The first call for a group prepares `near` and `valid` of all its members at once."""
        label = self.clusters.label(disk) if self.p.clusters else -1 - disk
        cached = self._cluster_vertices.get(label)
        if cached is None:
            members = [i for i in self.group(disk).tolist() if self.radii[i] > TOL]
            self._prepare(members)
            pts, owners, idx = [], [], []
            for i in members:
                ok = self._valid[i] if self.p.clusters else np.ones(self.m, dtype=bool)
                js = np.flatnonzero(ok)
                pts.append(self.vertices(i)[js])
                owners.append(np.full(len(js), i))
                idx.append(js)
            if pts:
                cached = (np.vstack(pts), np.concatenate(owners), np.concatenate(idx))
            else:
                cached = (np.zeros((0, 2)), np.zeros(0, dtype=int), np.zeros(0, dtype=int))
            self._cluster_vertices[label] = cached
        return cached

    def _prepare(self, members: list) -> None:
        """`near` and `valid` for several disks in two vectorised passes."""
        todo = [i for i in members if i not in self._valid]
        if not todo:
            return
        rows = np.array(todo)
        gap = np.hypot(self.cx[rows, None] - self.cx[None, :], self.cy[rows, None] - self.cy[None, :])
        gap -= self.radii[None, :] + self.rho[rows, None]
        gap[np.arange(len(rows)), rows] = 1.0
        close = gap < 0.0
        cols = np.flatnonzero(close.any(axis=0))
        verts = self.centres[rows][:, None, :] + self.rho[rows][:, None, None] * self.unit[None, :, :]
        if len(cols):
            dist = np.hypot(verts[:, :, None, 0] - self.cx[cols], verts[:, :, None, 1] - self.cy[cols])
            inside = (dist < self.limits[cols]) & close[:, cols][:, None, :]
            ok_all = ~inside.any(axis=2)
        else:
            ok_all = np.ones((len(rows), self.m), dtype=bool)
        for k, i in enumerate(todo):
            self._vertices[i] = verts[k]
            self._near[i] = np.flatnonzero(close[k]).tolist()
            self._valid[i] = ok_all[k]

    # ----------------------------------------------------------------- avoidance choices
    def extremes(self, x: np.ndarray, target: np.ndarray, blocker: int, visible: bool = False):
        """The left and right avoidance waypoints of the obstacle `blocker` (with its
        cluster) seen from `x` on the way to `target`: a list of ``(side, disk, j)``.

        The extreme vertices are free of the group's disks when x lies outside every
        polygon of the group. Where x is surrounded, or (`visible`) where x lies in the thin
        band between a disk and its polygon, only the vertices x can see are considered."""
        if not visible:
            quick = self._single_extremes(x, blocker)
            if quick is not None:
                return quick
        pts, owners, idx = self.group_vertices(blocker)
        if len(pts) == 0:
            return []
        rel = pts - x
        far = np.hypot(rel[:, 0], rel[:, 1]) > _SAME_POINT
        if not far.all():
            pts, owners, idx, rel = pts[far], owners[far], idx[far], rel[far]
            if len(pts) == 0:
                return []
        members = self.group(blocker)
        angle = np.arctan2(rel[:, 1], rel[:, 0])
        if len(members) == 1:
            i = int(members[0])
            dx, dy = self.cxl[i] - float(x[0]), self.cyl[i] - float(x[1])
            d = math.hypot(dx, dy)
            r = float(self.radii[i])
            if d <= r:
                extent = None
            else:
                mid, half = math.atan2(dy, dx), math.asin(r / d)
                extent = (mid - half, mid + half)
        else:
            extent = angular_extent(x, self.centres[members], self.radii[members])
        if extent is not None:
            right, left = extent
            cut = left + 0.5 * (TWO_PI - (left - right))  # the middle of the free gap
            key = np.mod(angle - cut, TWO_PI)
        else:  # surrounded (x in a pocket): angles from the heading to the target
            heading = math.atan2(target[1] - x[1], target[0] - x[0])
            key = np.mod(angle - heading + math.pi, TWO_PI) - math.pi
        if extent is None or visible:
            sub = members
            dist = segments_points_distance(np.broadcast_to(x, pts.shape), pts, self.centres[sub])
            seen = np.flatnonzero(~np.any(dist < self.limits[sub][None, :], axis=1))
            if len(seen) == 0:
                return []
            picks = [(LEFT, int(seen[_extreme(key[seen], rel[seen], +1)])), (RIGHT, int(seen[_extreme(key[seen], rel[seen], -1)]))]
        else:
            picks = [(LEFT, _extreme(key, rel, +1)), (RIGHT, _extreme(key, rel, -1))]
        out = []
        for side, k in picks:
            disk, j = int(owners[k]), int(idx[k])
            if not self.p.clusters and not self.valid(disk)[j]:
                continue  # the seed's step 3.4: a waypoint inside another disk is deleted
            out.append((side, disk, j))
        return out

    def _single_extremes(self, x, disk: int):
        """`extremes` for a disk alone in its group, in closed form: the supporting vertex
        on each side is one of the two vertices around the point where the tangent from x
        touches the polygon's circumcircle. None (use the general way) when x is inside
        that circumcircle or a candidate vertex lies inside another disk."""
        if self.p.clusters:
            if len(self.clusters.cluster_of(disk)) != 1:
                return None
        if self.radii[disk] <= TOL:
            return None
        cx, cy = self.cxl[disk], self.cyl[disk]
        px, py = float(x[0]) - cx, float(x[1]) - cy
        d = math.hypot(px, py)
        rho = float(self.rho[disk])
        if d <= rho * (1.0 + 1e-9):
            return None
        theta = math.atan2(py, px)
        gamma = math.acos(rho / d)
        vx, vy = self._vertex_lists(disk)
        ok = self._valid_list(disk)
        step = TWO_PI / self.m
        out = []
        for side, psi, sign in ((LEFT, theta - gamma, 1.0), (RIGHT, theta + gamma, -1.0)):
            lo = int(math.floor(psi / step)) % self.m
            hi = (lo + 1) % self.m
            if not (ok[lo] and ok[hi]):
                return None
            ax, ay = vx[lo] - x[0], vy[lo] - x[1]
            bx, by = vx[hi] - x[0], vy[hi] - x[1]
            turn = ax * by - ay * bx  # > 0: hi is counter-clockwise of lo seen from x
            j = hi if turn * sign > 0 else lo
            out.append((side, disk, j))
        return out

    def reach(self, x, target, blocker: int, depth: int, seen: set) -> list:
        """Waypoints ``(side, disk, j, target, prefix)`` around `blocker` whose leg from `x`
        is free; a blocked leg avoids its own blocker on the way (fix 1). `prefix` is an
        entry point (see `entry`) to pass before vertex j, or None."""
        out: list = []
        detours: list = []
        group = self.group(blocker)
        for side, disk, j in self.extremes(x, target, blocker):
            point = self.vertices(disk)[j]
            hit = self.first_blocker(x, point) if self.p.check_legs else -1
            if hit >= 0 and hit in group:
                # x lies between a disk of the group and its polygon: enter that disk's
                # polygon where the tangent from x meets it, then follow its vertices
                point, j = self.entry(x, side, hit)
                if self.first_blocker(x, point) >= 0:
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
        s = _ORIENTATION[side]
        c, r = self.centres[disk], float(self.radii[disk])
        theta, alpha = _tangent_angle(x, c, r)
        arrive = theta + s * alpha
        step = TWO_PI / self.m
        edge = TWO_PI * np.arange(self.m) / self.m - s * step / 2  # tangent angle of the edge into vertex j
        progress = np.mod(s * (edge - arrive), TWO_PI)
        j = int(np.argmin(progress))
        delta = float(progress[j])
        mid = arrive + s * delta / 2
        point = c + (r / math.cos(delta / 2)) * np.array([math.cos(mid), math.sin(mid)])
        return point, j

    def chain(self, x, side: int, disk: int, j: int, target):
        """Circumscribed waypoints from vertex j of `disk`, travelling in the direction of
        `side`: along the disk's polygon until `target` is in view of the disk, the next leg
        is blocked, or the next vertex lies inside a neighbour. Unless a leg was blocked,
        while the cluster still stands between the current vertex and `target` the walk
        jumps to the same side's extreme vertex of the cluster seen from the current vertex
        (the next vertex of its hull) and goes on, at most `hull_steps` times. Returns the points ``(K, 2)``, the disk of each point, and the
        merge key ``(disk, j)`` of the last one."""
        multi = self.p.clusters and len(self.group(disk)) > 1
        members = self.group(disk).tolist() if multi else []
        pts: list = []
        labels: list = []
        for jump in range(self.p.hull_steps + 1):
            run, j, notch = self.polygon_steps(side, disk, j, target)
            pts.extend(run)
            labels.extend([disk] * len(run))
            if not multi or notch is None or jump == self.p.hull_steps:
                break
            cur = pts[-1]
            if self.local_free(cur[0], cur[1], float(target[0]), float(target[1]), members):
                break
            nxt = [e for e in self.extremes(np.array(cur), target, disk) if e[0] == side]
            if not nxt:
                break
            _side, d2, j2 = nxt[0]
            if (d2, j2) == (disk, j):
                break
            if self.p.check_legs and self.first_blocker(np.array(cur), self.vertices(d2)[j2]) >= 0:
                break
            disk, j = d2, j2
        return np.array(pts), labels, (disk, j)

    def polygon_steps(self, side: int, disk: int, j: int, target):
        """Vertices of `disk`'s polygon from j on, in the travel direction of `side`, until
        `target` is in view of the disk (`notch` False), the next vertex is invalid (`notch`
        True) or the next edge is blocked (`notch` None). Polygon edges can only enter the disks `near` this one.
        Returns ``[(x, y), ...]``, the last index and `notch`."""
        s = _ORIENTATION[side]
        vx, vy = self._vertex_lists(disk)
        ok = self._valid_list(disk)
        near = self.near(disk) if self.p.check_legs else []
        cx, cy, lim = self.cxl[disk], self.cyl[disk], self.liml[disk]
        tx, ty = float(target[0]), float(target[1])
        picked = [(vx[j], vy[j])]
        notch = False  # True: stopped at a notch; False: the target is in view; None: blocked
        for step in range(self.m - 1):
            px, py = vx[j], vy[j]
            # does the disk still stand between this vertex and the target?
            dx, dy = tx - px, ty - py
            dd = dx * dx + dy * dy
            qx, qy = cx - px, cy - py
            t = (qx * dx + qy * dy) / dd if dd > 0.0 else 0.0
            t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
            ex, ey = qx - t * dx, qy - t * dy
            if ex * ex + ey * ey >= lim * lim:
                break
            nxt = (j + s) % self.m
            if not ok[nxt]:
                notch = True
                break
            if near and not self.local_free(px, py, vx[nxt], vy[nxt], near):
                notch = None
                break
            j = nxt
            picked.append((vx[j], vy[j]))
        return picked, j, notch

    def apexes(self, x, target, blocker: int) -> list:
        """The seed's single apex per side (fix 3 off): the meeting point of the tangent from
        x and the tangent from `target` on that side; ``(side, point)``, None beyond 180
        degrees or inside a disk."""
        c, r = self.centres[blocker], self.radii[blocker]
        out = []
        tx, ax = _tangent_angle(x, c, r)
        tg, ag = _tangent_angle(target, c, r)
        for side in (LEFT, RIGHT):
            s = _ORIENTATION[side]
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
        out = []
        for side, point in self.apexes(x, target, blocker):
            hit = self.first_blocker(x, point) if self.p.check_legs else -1
            if hit < 0:
                out.append((blocker, point))
            elif depth < self.p.max_leg_depth and hit != blocker:
                out.extend(self.reach_apex(x, point, hit, depth + 1))
        return out

    # ----------------------------------------------------------------- the tree
    def children(self, x: np.ndarray, came=None):
        """``(points (K, 2), disks, key, came)`` for each child of a node at x, or None when
        x sees the goal. `came` is ``(group, side)`` of the walk that ended at x: a child
        turning back around that same group on the other side is not made (a shortest path
        never reverses around the obstacle it is wrapping)."""
        blocker = self.first_blocker(x, self.goal)
        if blocker < 0:
            return None
        out = []
        if not self.p.multi_waypoints:
            for disk, point in self.reach_apex(x, self.goal, blocker, 0):
                out.append((point[None, :], [disk], (disk, round(point[0], 9), round(point[1], 9)), None))
            return out
        for side, disk, j, target, prefix in self.reach(x, self.goal, blocker, 0, set()):
            group = self.clusters.label(disk) if self.p.clusters else -1 - disk
            if came is not None and came[0] == group and came[1] != side:
                continue
            if prefix is not None and not (
                self.valid(disk)[j]
                and self.local_free(prefix[0], prefix[1], *self.vertices(disk)[j].tolist(), self.near(disk))
            ):
                out.append((prefix[None, :], [disk], (disk, "entry", round(prefix[0], 9), round(prefix[1], 9)), (group, side)))
                continue
            pts, labels, key = self.chain(x, side, disk, j, target)
            if prefix is not None:
                pts = np.vstack([prefix[None, :], pts])
                labels = [disk] + labels
            out.append((pts, labels, key, (group, side)))
        return out

    def run(self) -> Plan:
        if self.first_blocker(self.start, self.goal) < 0:
            return self.finish([self.start, self.goal], [-1, -1], coarse=None)
        found = self.search_best_first() if self.p.bound else self.search_levels()
        if isinstance(found, str):
            return self.give_up(found)
        points, labels = found
        return self.finish(points, labels, coarse=polyline_length(np.array(points)))

    def _path(self, nodes, k):
        points, labels = [self.goal], [-1]
        while k > 0:
            pts, disks, parent, _g = nodes[k]
            points.extend(pts[::-1])
            labels.extend(disks[::-1])
            k = parent
        points.append(self.start)
        labels.append(-1)
        return points[::-1], labels[::-1]

    def search_best_first(self):
        # node: (points leading to it (K, 2), disk, parent, g); node 0 is the start
        nodes = [(self.start[None, :], -1, -1, 0.0)]
        came: dict = {}  # node -> (group, side) of the walk that reached it
        best_g: dict = {}
        heap = [(float(np.hypot(*(self.goal - self.start))), 0.0, 0, False)]
        best_total = math.inf
        while heap:
            f, g, k, done = heapq.heappop(heap)
            if f >= best_total and not done:
                continue
            if done:
                return self._path(nodes, k)
            if self.expanded >= self.p.max_nodes:
                return "node cap reached"
            self.expanded += 1
            x = nodes[k][0][-1]
            kids = self.children(x, came.get(k))
            if kids is None:
                total = g + float(np.hypot(*(self.goal - x)))
                if total < best_total:
                    best_total = total
                    heapq.heappush(heap, (total, total, k, True))
                continue
            kp = nodes[k][2]
            for pts, disk, key, arrival in kids:
                parent, g2 = k, g + _length(x, pts)
                if self.p.skip_corners and kp >= 0:
                    pts, disk, parent, g2 = self.skip_corner(nodes, k, pts, disk, parent, g2)
                prior = best_g.get(key)
                if prior is not None and g2 >= prior - 1e-12:
                    continue
                f2 = g2 + float(np.hypot(*(self.goal - pts[-1])))
                if f2 >= best_total:
                    continue
                best_g[key] = g2
                nodes.append((pts, disk, parent, g2))
                if arrival is not None:
                    came[len(nodes) - 1] = arrival
                self.pushed += 1
                heapq.heappush(heap, (f2, g2, len(nodes) - 1, False))
        return "search ran out of branches"

    def skip_corner(self, nodes, k, pts, labels, parent, g2, bend: float = 0.35):
        """Any-angle repair (as in Theta*): a child of node k whose first leg turns back
        sharply (more than `bend` radians) at k's waypoint x is tried straight from the
        waypoint before x; if that leg is free the child skips x. Returns the child's
        (points, labels, parent, g)."""
        own, own_labels, kp, _g = nodes[k]
        x = own[-1]
        before = own[-2] if len(own) > 1 else nodes[kp][0][-1]
        a = x - before
        b = pts[0] - x
        na, nb = math.hypot(a[0], a[1]), math.hypot(b[0], b[1])
        if na == 0.0 or nb == 0.0 or (a[0] * b[0] + a[1] * b[1]) > math.cos(bend) * na * nb:
            return pts, labels, parent, g2
        if self.first_blocker(before, pts[0]) >= 0:
            return pts, labels, parent, g2
        merged = np.vstack([own[:-1], pts]) if len(own) > 1 else pts
        merged_labels = list(own_labels[:-1]) + list(labels) if len(own) > 1 else list(labels)
        g_new = nodes[kp][3] + _length(nodes[kp][0][-1], merged)
        if g_new < g2:
            return merged, merged_labels, kp, g_new
        return pts, labels, parent, g2

    def search_levels(self):
        """Fix 5 off: the seed's level-by-level expansion of every leaf, no bound, no merge."""
        nodes = [(self.start[None, :], -1, -1, 0.0)]
        frontier = deque([0])
        best, best_total = None, math.inf
        while frontier:
            if self.expanded >= self.p.max_nodes:
                return "node cap reached"
            k = frontier.popleft()
            self.expanded += 1
            x = nodes[k][0][-1]
            g = nodes[k][3]
            kids = self.children(x)
            if kids is None:
                total = g + float(np.hypot(*(self.goal - x)))
                if total < best_total:
                    best, best_total = k, total
                continue
            for pts, disk, _key, _arrival in kids:
                g2 = g + _length(x, pts)
                nodes.append((pts, disk, k, g2))
                self.pushed += 1
                frontier.append(len(nodes) - 1)
        if best is None:
            return "search ran out of branches"
        return self._path(nodes, best)

    # ----------------------------------------------------------------- tightening
    def polyline_free(self, points: np.ndarray) -> bool:
        """No leg of the polyline ``(K, 2)`` enters a disk (disks culled by bounding box on
        large maps)."""
        self.checks += len(points) - 1
        if self.n == 0:
            return True
        centres, limits = self._culled(points.min(axis=0), points.max(axis=0))
        if len(limits) == 0:
            return True
        dist = segments_points_distance(points[:-1], points[1:], centres)
        return not bool(np.any(dist < limits[None, :]))

    def _culled(self, lo: np.ndarray, hi: np.ndarray):
        """Centres and limits of the disks whose bounding box meets the box ``lo, hi``."""
        if self.n <= 64:
            return self.centres, self.limits
        keep = (
            (self.cx + self.radii > lo[0])
            & (self.cx - self.radii < hi[0])
            & (self.cy + self.radii > lo[1])
            & (self.cy - self.radii < hi[1])
        )
        return self.centres[keep], self.limits[keep]

    def path_free(self, waypoints: np.ndarray, chunk: int = 16) -> bool:
        """The final exact check: no leg enters a disk (``polyline_clearance >= -TOL``),
        tested in chunks of legs against the disks whose bounding box meets the chunk's."""
        if self.n <= 64:
            return self.polyline_free(waypoints)
        for k in range(0, len(waypoints) - 1, chunk):
            if not self.polyline_free(waypoints[k : k + chunk + 1]):
                return False
        return True

    def shortcut(self, points: list, labels: list, window: int = 8):
        """Greedy: from each kept point, jump to the farthest of the next `window` points in
        free view (tested in one vectorised pass per point, against the disks near them)."""
        n = len(points)
        if n <= 2:
            return points, labels
        pts = np.array(points)
        out_p, out_l = [points[0]], [labels[0]]
        if n * n * max(self.n, 1) <= 40000:  # small: every pair in one pass
            ii, jj = np.triu_indices(n, k=2)
            self.checks += len(ii)
            free = np.zeros((n, n), dtype=bool)
            if self.n:
                dist = segments_points_distance(pts[ii], pts[jj], self.centres)
                free[ii, jj] = ~np.any(dist < self.limits[None, :], axis=1)
            else:
                free[ii, jj] = True
            i = 0
            while i < n - 1:
                j = n - 1
                while j > i + 1 and not free[i, j]:
                    j -= 1
                out_p.append(points[j])
                out_l.append(labels[j])
                i = j
            return out_p, out_l
        i = 0
        while i < n - 1:
            j = i + 1
            last = min(n - 1, i + window)
            if last >= i + 2:
                block = pts[i : last + 1]
                centres, limits = self._culled(block.min(axis=0), block.max(axis=0))
                ends = pts[i + 2 : last + 1]
                self.checks += len(ends)
                if len(limits):
                    dist = segments_points_distance(np.broadcast_to(pts[i], ends.shape), ends, centres)
                    free = np.flatnonzero(~np.any(dist < limits[None, :], axis=1))
                else:
                    free = np.arange(len(ends))
                if len(free):
                    j = i + 2 + int(free[-1])
            out_p.append(points[j])
            out_l.append(labels[j])
            i = j
        return out_p, out_l

    def rewrap(self, points: list, labels: list):
        """Rebuild every run of waypoints around one disk from the exact tangent points of
        the run's neighbours, with pieces of at most `tight_step`; keep it if free and
        shorter. Returns the new path and whether anything changed."""
        out_p, out_l = [points[0]], [labels[0]]
        i, n = 1, len(points)
        changed = False
        last_start = None  # where the previous run begins in out_p
        while i < n - 1:
            disk = labels[i]
            k = i
            while k + 1 < n - 1 and labels[k + 1] == disk:
                k += 1
            run = points[i : k + 1]
            prev, nxt = out_p[-1], points[k + 1]
            if disk >= 0 and last_start is not None and last_start >= 1:
                # does the path still need the previous disk at all? wrap this one from
                # the point before the previous run
                before = out_p[last_start - 1]
                skip = self.wrap(before, nxt, disk, run)
                if skip is not None:
                    old = np.vstack([*out_p[last_start - 1 :], *run, nxt])
                    cand = np.vstack([before[None, :], skip, nxt[None, :]]) if len(skip) else np.vstack([before, nxt])
                    if polyline_length(cand) < polyline_length(old) - 1e-12 and self.polyline_free(cand):
                        del out_p[last_start:], out_l[last_start:]
                        out_p.extend(skip)
                        out_l.extend([disk] * len(skip))
                        changed = True
                        last_start = None if len(skip) == 0 else len(out_p) - len(skip)
                        i = k + 1
                        continue
            new = self.wrap(prev, nxt, disk, run) if disk >= 0 else None
            if new is not None:
                old = np.vstack([prev, *run, nxt])
                cand = np.vstack([prev[None, :], new, nxt[None, :]]) if len(new) else np.vstack([prev, nxt])
                if polyline_length(cand) < polyline_length(old) - 1e-12 and self.polyline_free(cand):
                    run = list(new)
                    changed = True
            if disk >= 0 and len(run):
                last_start = len(out_p)
            out_p.extend(run)
            out_l.extend([disk] * len(run))
            i = k + 1
        out_p.append(points[-1])
        out_l.append(labels[-1])
        return out_p, out_l, changed

    def wrap(self, prev, nxt, disk: int, run) -> np.ndarray | None:
        c, r = self.centres[disk], self.radii[disk]
        path = np.vstack([prev, *run, nxt]) - c
        ang = np.arctan2(path[:, 1], path[:, 0])
        turns = np.mod(np.diff(ang) + math.pi, TWO_PI) - math.pi
        total = float(turns.sum())
        if abs(total) < 1e-12:
            return None
        s = 1 if total > 0 else -1
        tp, ap = _tangent_angle(prev, c, r)
        tn, an = _tangent_angle(nxt, c, r)
        arrive = tp + s * ap
        leave = tn - s * an
        sweep = float(np.mod(s * (leave - arrive), TWO_PI))
        estimate = abs(total) - ap - an
        if abs(sweep - TWO_PI - estimate) < abs(sweep - estimate):
            sweep -= TWO_PI
        if sweep <= 1e-12:
            return np.zeros((0, 2))
        pieces = max(1, math.ceil(sweep / self.p.tight_step))
        h = sweep / pieces
        if h >= math.pi / 2:
            return None
        mids = arrive + s * (np.arange(pieces) + 0.5) * h
        return c + (r / math.cos(h / 2)) * np.column_stack([np.cos(mids), np.sin(mids)])

    # ----------------------------------------------------------------- answers
    def stats(self, **extra) -> dict:
        out = {
            "nodes_expanded": self.expanded,
            "nodes_pushed": self.pushed,
            "segment_checks": self.checks,
            "clusters_found": self.clusters.found,
            "fallback": 0,
        }
        out.update(extra)
        return out

    def finish(self, points: list, labels: list, coarse) -> Plan:
        if self.p.tighten and len(points) > 2:
            points, labels = self.shortcut(points, labels)
            for _ in range(self.p.tighten_passes):
                points, labels, changed = self.rewrap(points, labels)
                if not changed:
                    break
        waypoints = np.array(points, dtype=float)
        waypoints[0], waypoints[-1] = self.start, self.goal
        if self.p.check_legs and not self.path_free(waypoints):
            clearance = polyline_clearance(waypoints, self.centres, self.radii)
            return self.give_up(f"internal: path entered disk {clearance.disk} by {-clearance.value:.3g} m")
        extra = {"coarse_length": coarse} if coarse is not None else {}
        return Plan(
            status=PlanStatus.SOLVED,
            waypoints=waypoints,
            length=polyline_length(waypoints),
            stats=self.stats(**extra),
        )

    def give_up(self, reason: str) -> Plan:
        if not self.p.fallback:
            status = PlanStatus.LIMIT if "cap" in reason else PlanStatus.ABORTED
            return Plan.failed(status, reason, **self.stats())
        from planner.optimal import OptimalPlanner

        exact = OptimalPlanner().plan(self.problem)
        stats = self.stats(fallback=1, fallback_reason=reason)
        stats.update({f"optimal_{k}": v for k, v in exact.stats.items()})
        return Plan(
            status=exact.status,
            waypoints=exact.waypoints,
            length=exact.length,
            pieces=exact.pieces,
            stats=stats,
            message=exact.message or f"fallback to optimal: {reason}",
        )


def _tangent_angle(point, centre, radius: float) -> tuple[float, float]:
    """``theta`` (direction centre -> point) and ``alpha = arccos(R / d)`` (0 on or inside
    the circle): the tangent points from `point` are at ``theta -+ alpha``."""
    dx, dy = float(point[0] - centre[0]), float(point[1] - centre[1])
    d = math.hypot(dx, dy)
    theta = math.atan2(dy, dx)
    alpha = math.acos(min(1.0, radius / d)) if d > 0 else 0.0
    return theta, alpha


def _extreme(key: np.ndarray, rel: np.ndarray, sign: int, eps: float = 1e-9) -> int:
    """Index of the largest (`sign` +1) or smallest (-1) angle in `key`; among vertices
    collinear with the extreme one (within `eps` radians), the farthest (`rel` are the
    offsets from the viewpoint), so that a straight run of hull vertices is one leg."""
    k = int(np.argmax(key)) if sign > 0 else int(np.argmin(key))
    ties = np.flatnonzero(np.abs(key - key[k]) <= eps)
    if len(ties) > 1:
        k = int(ties[np.argmax(rel[ties, 0] ** 2 + rel[ties, 1] ** 2)])
    return k


def _length(x: np.ndarray, pts: np.ndarray) -> float:
    """Length of the polyline from x through `pts` ``(K, 2)`` (metres)."""
    px, py = float(x[0]), float(x[1])
    total = 0.0
    for qx, qy in pts.tolist():
        total += math.hypot(qx - px, qy - py)
        px, py = qx, qy
    return total
