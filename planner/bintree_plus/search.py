"""The tree of avoidance choices and its expansion (fix 5).

Metres. A node is a point x reached by a run of waypoints; its children are the avoidance
walks around the obstacle between x and the goal (`planner.bintree_plus.avoidance`), or none
when x sees the goal. With `bound` on, nodes are expanded best-first by ``length so far +
straight distance to the goal`` with branch-and-bound and merging of branches that reach the
same polygon vertex; the first complete path taken off the queue is the best of the tree. On
maps of `weight_from` disks or more the distance to the goal is weighted by
`heuristic_weight` (weighted A*: a path at most that factor longer than the tree's best).
With `bound` off, the seed's level-by-level expansion of every leaf is used.
"""

from __future__ import annotations

import enum
import heapq
import math
from collections import deque

import numpy as np

from planner.bintree_plus.avoidance import LEFT, RIGHT, Avoidance
from planner.bintree_plus.circles import leg_length
from planner.bintree_plus.disks import Point
from planner.problem import PlanStatus


class SearchFailure(enum.Enum):
    """Why a search gave up, or why its answer was refused; none of them proves that no path
    exists. The value is the reason reported in ``stats["fallback_reason"]``."""

    NODE_CAP = "node cap reached"
    NO_BRANCHES = "search ran out of branches"
    UNSAFE_PATH = "internal: the final path entered a disk"

    @property
    def status(self) -> PlanStatus:
        """The status reported when nothing falls back: `limit` for a cap, else `aborted`."""
        return PlanStatus.LIMIT if self is SearchFailure.NODE_CAP else PlanStatus.ABORTED


class TreeSearch:
    """One tree search from `start` to `goal`; counts `expanded` and `pushed` nodes. A search
    returns ``(points, labels)`` (the waypoints and the disk each wraps, -1 for the ends) or
    the `SearchFailure` saying why it gave up."""

    def __init__(self, params, avoidance: Avoidance, start: np.ndarray, goal: np.ndarray) -> None:
        self.p = params
        self.avoid = avoidance
        self.disks = avoidance.disks
        self.polygons = avoidance.polygons
        self.start = start
        self.goal = goal
        self.expanded = 0
        self.pushed = 0
        self._children: dict = {}  # (x, came) -> children, for a node re-expanded with a lower g
        # the weight of the straight-line distance to the goal in `best_first`'s order and bound
        self.weight = float(params.heuristic_weight) if self.disks.n >= params.weight_from else 1.0

    def children(self, x: Point, came=None):
        """``(points (K, 2), disks, key, came)`` for each child of a node at x, or None when
        x sees the goal. `came` is ``(group, side)`` of the walk that ended at x: a child
        turning back around that same group on the other side is not made (a shortest path
        never reverses around the obstacle it is wrapping). The same x and `came` give the same
        children (they depend on neither the length nor the path so far): computed once."""
        memo = (float(x[0]), float(x[1]), came)
        out = self._children.get(memo, False)
        if out is False:
            out = self._make_children(x, came)
            self._children[memo] = out
        return out

    def _make_children(self, x: Point, came):
        """`children`, computed."""
        blocker = self.disks.first_blocker(x, self.goal)
        if blocker < 0:
            return None
        out: list[tuple] = []
        avoid, poly = self.avoid, self.polygons
        if not self.p.multi_waypoints:
            for disk, point in avoid.reach_apex(x, self.goal, blocker, 0):
                out.append((point[None, :], [disk], (disk, round(point[0], 9), round(point[1], 9)), None))
            return out
        for side, disk, j, target, prefix in avoid.reach(x, self.goal, blocker, 0, set()):
            group = poly.group_label(disk)
            if came is not None and came[0] == group and came[1] != side:
                continue
            if prefix is not None and not (
                poly.valid(disk)[j]
                and self.disks.local_free(  # type: ignore[call-arg]  # the vertex unpacks to (x, y)
                    prefix[0], prefix[1], *poly.vertices(disk)[j].tolist(), poly.near(disk)
                )
            ):
                out.append(
                    (prefix[None, :], [disk], (disk, "entry", round(prefix[0], 9), round(prefix[1], 9)), (group, side))
                )
                continue
            # along the cluster's hull; and where the target lies in a pocket of the cluster,
            # also along its boundary (the hull passes over the pocket)
            walked = None
            for hug in (False, True) if avoid.in_pocket(target, disk) else (False,):
                pts, labels, key, notch = avoid.chain(side, disk, j, target, hug)
                if walked is not None and key == walked[1] and np.array_equal(pts, walked[0]):
                    continue  # the same walk
                walked = (pts, key)
                if prefix is not None:
                    pts = np.vstack([prefix[None, :], pts])
                    labels = [disk] + labels
                self._walk(out, x, side, target, (pts, labels, key, notch), (group, side))
        if avoid.in_pocket(self.goal, blocker):
            # the goal in a pocket of the blocker's cluster, whose entrance may lie between
            # the hull's extremes: past the blocker alone, then along the cluster's boundary
            for side, disk, j in avoid.extremes(x, self.goal, blocker, alone=True):
                group = poly.group_label(disk)
                if came is not None and came[0] == group and came[1] != side:
                    continue
                if self.disks.first_blocker(x, poly.vertices(disk)[j]) >= 0:
                    continue
                self._walk(out, x, side, self.goal, avoid.chain(side, disk, j, self.goal, True), (group, side))
        # straight from x through a narrow gap beside the blocker: around the blocker or
        # around its neighbour first, on either side
        for k in avoid.gap_neighbours(blocker):
            for first, second in ((blocker, k), (k, blocker)):
                group = poly.group_label(first)
                for side in (LEFT, RIGHT):
                    if came is not None and came[0] == group and came[1] != side:
                        continue
                    for cross in (True, False):
                        through = avoid.through(x, side, first, second, self.goal, cross)
                        if through is not None:
                            out.append(through)
        return out

    def _walk(self, out: list, x, side: int, target, walk, arrival) -> None:
        """Append the child made of `walk` (``(points, labels, key, notch)`` of
        `Avoidance.chain` from x) to `out`, and where the walk stopped at a notch the ways
        past its gap, if the tolerance allows one (`Avoidance.passage`)."""
        pts, labels, key, notch = walk
        out.append((pts, labels, key, arrival))
        if notch:
            before = pts[-2] if len(pts) > 1 else x
            for more, more_labels, key2, arrival2 in self.avoid.passage(before, side, labels[-1], key[1], target):
                out.append((np.vstack([pts[:-1], more]), labels[:-1] + more_labels, key2, arrival2))

    def path(self, nodes, k):
        """Points and labels from the start to the goal through node k."""
        points, labels = [self.goal], [-1]
        while k > 0:
            pts, disks, parent, _g = nodes[k]
            points.extend(pts[::-1])
            labels.extend(disks[::-1])
            k = parent
        points.append(self.start)
        labels.append(-1)
        return points[::-1], labels[::-1]

    def best_first(self):
        """Fix 5: best-first expansion with branch-and-bound and merging at polygon vertices,
        ordered by ``g + weight * h`` (`weight` 1: the tree's shortest path; above 1, weighted
        A*: a path at most `weight` times as long, the first complete path taken off the queue;
        complete paths are queued at their length, with no weight)."""
        # node: (points leading to it (K, 2), disk, parent, g); node 0 is the start
        nodes = [(self.start[None, :], -1, -1, 0.0)]
        ends = [(float(self.start[0]), float(self.start[1]))]  # node -> its last point (x, y)
        came: dict = {}  # node -> (group, side) of the walk that reached it
        best_g: dict = {}
        gx, gy = float(self.goal[0]), float(self.goal[1])
        w = self.weight
        heap = [(w * math.hypot(gx - float(self.start[0]), gy - float(self.start[1])), 0.0, 0, False)]
        best_total = math.inf
        while heap:
            f, g, k, done = heapq.heappop(heap)
            if f >= best_total and not done:
                continue
            if done:
                return self.path(nodes, k)
            if self.expanded >= self.p.max_nodes:
                return SearchFailure.NODE_CAP
            self.expanded += 1
            x = ends[k]
            kids = self.children(x, came.get(k))
            if kids is None:
                total = g + math.hypot(gx - x[0], gy - x[1])
                if total < best_total:
                    best_total = total
                    heapq.heappush(heap, (total, total, k, True))
                continue
            kp = nodes[k][2]
            for pts, disk, key, arrival in kids:
                parent, g2 = k, g + leg_length(x, pts)
                if self.p.skip_corners and kp >= 0:
                    pts, disk, parent, g2 = self.skip_corner(nodes, ends, k, pts, disk, parent, g2)
                prior = best_g.get(key)
                if prior is not None and g2 >= prior - 1e-12:
                    continue
                last = pts[-1]
                lx, ly = float(last[0]), float(last[1])
                f2 = g2 + w * math.hypot(gx - lx, gy - ly)
                if f2 >= best_total:
                    continue
                best_g[key] = g2
                nodes.append((pts, disk, parent, g2))
                ends.append((lx, ly))
                if arrival is not None:
                    came[len(nodes) - 1] = arrival
                self.pushed += 1
                heapq.heappush(heap, (f2, g2, len(nodes) - 1, False))
        return SearchFailure.NO_BRANCHES

    def skip_corner(self, nodes, ends, k, pts, labels, parent, g2, bend: float = 0.35):
        """Any-angle repair (as in Theta*): a child of node k whose first leg turns back
        sharply (more than `bend` radians) at k's waypoint x is tried straight from the
        waypoint before x; if that leg is free the child skips x. Returns the child's
        (points, labels, parent, g); `ends` holds each node's last point."""
        own, own_labels, kp, _g = nodes[k]
        xx, xy = ends[k]
        before = own[-2] if len(own) > 1 else ends[kp]
        first = pts[0]
        ax, ay = xx - float(before[0]), xy - float(before[1])
        bx, by = float(first[0]) - xx, float(first[1]) - xy
        na, nb = math.hypot(ax, ay), math.hypot(bx, by)
        if na == 0.0 or nb == 0.0 or (ax * bx + ay * by) > math.cos(bend) * na * nb:
            return pts, labels, parent, g2
        if self.disks.first_blocker(before, pts[0]) >= 0:
            return pts, labels, parent, g2
        merged = np.vstack([own[:-1], pts]) if len(own) > 1 else pts
        merged_labels = list(own_labels[:-1]) + list(labels) if len(own) > 1 else list(labels)
        g_new = nodes[kp][3] + leg_length(ends[kp], merged)
        if g_new < g2:
            return merged, merged_labels, kp, g_new
        return pts, labels, parent, g2

    def levels(self):
        """Fix 5 off: the seed's level-by-level expansion of every leaf, no bound, no merge."""
        nodes = [(self.start[None, :], -1, -1, 0.0)]
        frontier = deque([0])
        best, best_total = None, math.inf
        while frontier:
            if self.expanded >= self.p.max_nodes:
                return SearchFailure.NODE_CAP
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
                g2 = g + leg_length(x, pts)
                nodes.append((pts, disk, k, g2))
                self.pushed += 1
                frontier.append(len(nodes) - 1)
        if best is None:
            return SearchFailure.NO_BRANCHES
        return self.path(nodes, best)
