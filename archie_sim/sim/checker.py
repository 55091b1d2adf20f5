"""The physical checker: each control tick, is the robot touching an obstacle, and how close
is its collision geometry to the nearest obstacle body?

Contacts come from the contact manifold of the last physics step (`getContactPoints`); a
manifold point counts as touching when its distance is at most `TOUCH_DISTANCE` (Bullet also
keeps speculative points a little apart, which are not touches). Clearance comes from
`getClosestPoints`, culled exactly: the robot lies inside the vertical cylinder of its
footprint radius f around the base axis, so for an obstacle (c, r) at planar distance D from
the axis the true distance is at least ``D - r - f`` (a lower bound) and, since the robot
has geometry on its axis at obstacle height, at most ``D - r``. The checker queries the
body (a group of up to 16 obstacles, see `archie_sim.sim.scene`) of the obstacle with the
smallest lower bound, then only the bodies of obstacles whose lower bound beats the distance
found; a query returns the closest points of every cylinder of the body within reach. The
obstacle a point belongs to is the one of its body whose side surface is nearest the point.
A map scene's obstacles are its wall boxes (`Scene.walls`): the same bounds hold with D - r
replaced by the planar distance from the axis to the box (``archie_sim.sim.walls.box_gaps``),
and a point belongs to the box of its body nearest to it.

For the smallest clearance of a whole run, a tick need not query at all when every lower
bound is already at least the run's minimum so far (`min_distance(x, y, below=run_minimum)`): the
run's minimum stays exact while most ticks, far from any obstacle, cost no query. Nor need
most ticks compute the bounds: each moves by at most the axis displacement (triangle
inequality), so once the smallest bound at a reference position is known, every position
within ``smallest bound - below`` of that reference is skipped without looking at the
obstacles (same answer, no numpy on most ticks). Contacts are read every tick regardless,
with one ``getContactPoints(bodyA=robot)`` for all obstacles. Units: metres.
"""

from __future__ import annotations

import math

import numpy as np

from archie_sim.sim.walls import box_gaps

TOUCH_DISTANCE = 1e-4
"""A contact point at most this far apart (m) is a touch (covers solver jitter)."""


def _distance_field(raw) -> float:
    return raw[8]  # a contact or closest point's distance (see `bullet.ContactPoint`)


class PhysicsChecker:
    """Checks one `Scene`'s robot against its obstacles."""

    def __init__(self, scene) -> None:
        self.scene = scene
        self.client = scene.calls
        self.robot_id = scene.robot_id
        self.obstacle_ids = scene.obstacle_ids
        self._first = dict(scene.obstacle_first)  # body -> scenario index of its first obstacle
        self.walls = scene.walls
        if self.walls is None:
            obstacles = np.array(scene.scenario.obstacles, dtype=float).reshape(-1, 3)
        else:
            obstacles = np.zeros((0, 3))
        self.centres = obstacles[:, :2]
        self.radii = np.maximum(obstacles[:, 2], 1e-4)
        self.footprint = scene.footprint_radius
        self._get_contacts = self.client.getContactPoints
        self._get_closest = self.client.getClosestPoints
        self._bound_at = None  # (x, y, smallest lower bound there) of the last full bound check

    def obstacle_at(self, body: int, point) -> int:
        """Scenario index of the obstacle of `body` whose side surface is nearest `point`
        (a point on that body, world frame)."""
        first = self._first[body]
        last = first
        while last + 1 < len(self.obstacle_ids) and self.obstacle_ids[last + 1] == body:
            last += 1
        if last == first:
            return first
        if self.walls is not None:
            return first + int(np.argmin(box_gaps(self.walls[first : last + 1], point[0], point[1])))
        centres, radii = self.centres[first : last + 1], self.radii[first : last + 1]
        gap = np.abs(np.hypot(centres[:, 0] - point[0], centres[:, 1] - point[1]) - radii)
        return first + int(np.argmin(gap))

    def touching(self) -> tuple[int, int | None]:
        """(Number of manifold points robot-obstacle within `TOUCH_DISTANCE` after the last
        step, scenario index of the first one's obstacle or None). The per-tick call: one
        PyBullet call, no values built when nothing touches."""
        raw = self._get_contacts(bodyA=self.robot_id)
        if not raw:
            return 0, None
        first = self._first
        hits = [r for r in raw if r[8] <= TOUCH_DISTANCE and r[2] in first]
        return len(hits), (self.obstacle_at(hits[0][2], hits[0][6]) if hits else None)

    def _cannot_beat(self, x: float, y: float, below: float) -> bool:
        """Whether no obstacle can be closer than `below` with the axis at (x, y), judged from
        the bounds at the last reference position without touching the obstacle arrays."""
        ref = self._bound_at
        if ref is None:
            return False
        # 1e-12 m keeps floating-point rounding from ever skipping a tick the full test would not.
        return ref[2] - math.hypot(x - ref[0], y - ref[1]) - 1e-12 >= below

    def clearance(self, x: float, y: float, below: float | None = None) -> tuple[float | None, int | None]:
        """Smallest signed distance (m) robot-obstacle with the base axis at (x, y), and the
        index of that obstacle; (None, None) without obstacles, or when `below` is given and
        no obstacle can be closer than `below`."""
        distance, body, position, index = self._nearest(x, y, below)
        if index is None and body is not None:
            index = self.obstacle_at(body, position)
        return distance, index

    def min_distance(self, x: float, y: float, below: float | None = None) -> float | None:
        """The distance of `clearance` without naming the obstacle (the control loop's call)."""
        return self._nearest(x, y, below)[0]

    def _axis_gaps(self, x: float, y: float) -> np.ndarray:
        """Planar distance (m) from the base axis at (x, y) to each obstacle (0 inside a box,
        negative inside a cylinder)."""
        if self.walls is not None:
            return box_gaps(self.walls, x, y)
        return np.hypot(self.centres[:, 0] - x, self.centres[:, 1] - y) - self.radii

    def _nearest(self, x: float, y: float, below: float | None):
        """(distance, body, point on that body, index or None) for `clearance`; all None when
        there is nothing to report."""
        if len(self.obstacle_ids) == 0:
            return None, None, None, None
        if below is not None and self._cannot_beat(x, y, below):
            return None, None, None, None
        axis_gap = self._axis_gaps(x, y)
        lower = axis_gap - self.footprint
        smallest = float(lower.min())
        self._bound_at = (x, y, smallest)
        if below is not None and smallest >= below:
            return None, None, None, None
        # Candidates in order of their lower bound: all of them, or those that can beat `below`.
        candidates = np.arange(len(lower)) if below is None else np.flatnonzero(lower < below)
        candidates = candidates[np.argsort(lower[candidates], kind="stable")]
        best, best_body, best_position = below, None, None
        asked = set()
        query, robot_id, bodies = self._get_closest, self.robot_id, self.obstacle_ids
        for i, bound, gap in zip(candidates.tolist(), lower[candidates].tolist(), axis_gap[candidates].tolist()):
            if best is not None and bound >= best:
                break
            body = bodies[i]
            if body in asked:
                continue
            asked.add(body)
            # The true distance is at most axis_gap (geometry on the axis); ask a bit beyond.
            reach = (gap if best is None else min(best, gap)) + 0.01
            raw = query(bodyA=robot_id, bodyB=body, distance=max(reach, 0.01))
            if raw:
                point = min(raw, key=_distance_field)
                if best is None or point[8] < best:
                    best, best_body, best_position = point[8], body, point[6]
        if best_body is None:
            if below is not None:
                return None, None, None, None
            # Nothing within reach: cannot happen for a robot with geometry on its axis.
            i = int(candidates[0])
            return float(axis_gap[i]), bodies[i], None, i
        return float(best), best_body, best_position, None
