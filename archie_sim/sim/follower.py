"""Waypoint followers: turn a planned polyline into forward-speed and turn-rate commands.

A follower is a small stateful class built from the waypoints and a frozen parameter
dataclass; each control tick it reads the base `Pose` and returns a `Command`. Followers know
nothing of PyBullet (they are plain geometry), so they are tested without a simulator.

Modes (`FOLLOWERS`):

- ``turn-walk`` (default): like a humanoid, turn on the spot towards the next waypoint, then
  walk the segment with heading correction, slowing down on arrival. Keeps within its arrival
  tolerance of the polyline: the mode for faithful execution of a plan.
- ``pure-pursuit``: smooth; steers towards a point `lookahead_m` ahead along the path without
  stopping at corners. It cuts corners by design; the tracking error reports by how much.

Units: metres, seconds, radians (counter-clockwise); speeds in m/s and rad/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import NamedTuple

import numpy as np

from archie_sim.errors import SimError, suggest
from planner.geometry import dedupe_points

DEFAULT_SPEED = 0.2
TWO_PI = 2.0 * math.pi
DEFAULT_TURN_RATE = 0.8


class Command(NamedTuple):
    """Forward speed (m/s, along the heading), turn rate (rad/s, counter-clockwise) and
    whether the follower has arrived at the goal (then both are zero). Immutable; a
    `NamedTuple` because one is built every control tick."""

    forward: float
    turn: float
    done: bool = False


STOP = Command(0.0, 0.0, True)


def wrap_angle(angle: float) -> float:
    """Angle in [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def clean_waypoints(waypoints, min_step: float = 1e-6) -> np.ndarray:
    """The waypoints as a ``(K, 2)`` float array without consecutive repeats (closer than
    `min_step` metres). SimError if there are none or they are not finite."""
    points = np.asarray(waypoints, dtype=float).reshape(-1, 2)
    if len(points) == 0:
        raise SimError("nothing to follow: the plan has no waypoints")
    if not np.all(np.isfinite(points)):
        raise SimError("the waypoints must be finite numbers")
    return dedupe_points(points, min_step)


def initial_heading(waypoints) -> float:
    """Heading (rad) from the first waypoint towards the first one distinct from it (0 when
    all coincide)."""
    points = clean_waypoints(waypoints)
    if len(points) < 2:
        return 0.0
    d = points[1] - points[0]
    return math.atan2(d[1], d[0])


def turning_angle(waypoints) -> float:
    """Sum of the absolute heading changes at the interior corners (rad)."""
    points = clean_waypoints(waypoints)
    if len(points) < 3:
        return 0.0
    d = np.diff(points, axis=0)
    headings = np.arctan2(d[:, 1], d[:, 0])
    turns = (np.diff(headings) + math.pi) % (2 * math.pi) - math.pi
    return float(np.sum(np.abs(turns)))


# ---------------------------------------------------------------------- turn-walk


@dataclass(frozen=True)
class TurnWalkParams:
    """Parameters of ``turn-walk``.

    - `speed`: forward speed limit (m/s); `turn_rate`: turn-rate limit (rad/s).
    - `corner_tolerance`: an intermediate waypoint counts as reached within this distance (m);
      `goal_tolerance`: the same for the last one. The executed path keeps within about these
      distances of the plan.
    - `heading_tolerance`: the in-place turn ends when the heading is this close (rad).
    - `turn_gain` (1/s), `heading_gain` (1/s), `slow_gain` (1/s): proportional gains of the
      turn, of the heading correction while walking, and of the slow-down on arrival;
      `min_speed` (m/s) keeps the approach from creeping.
    - `hold_distance`: within this distance (m) of the target the heading is held (the bearing
      to a point that close is noise).
    - `return_angle`: a heading error beyond this (rad) while walking (an overshoot) makes the
      robot stop and turn again.
    """

    speed: float = DEFAULT_SPEED
    turn_rate: float = DEFAULT_TURN_RATE
    corner_tolerance: float = 0.01
    goal_tolerance: float = 0.01
    heading_tolerance: float = 0.005
    turn_gain: float = 4.0
    heading_gain: float = 3.0
    slow_gain: float = 1.5
    min_speed: float = 0.03
    min_turn_rate: float = 0.05
    hold_distance: float = 0.05
    return_angle: float = 0.6


class TurnWalk:
    """Turn in place at each waypoint, then walk straight to the next one."""

    mode = "turn-walk"

    def __init__(self, waypoints, params: TurnWalkParams = TurnWalkParams()) -> None:
        self.params = params
        self.points = clean_waypoints(waypoints)
        # Plain floats for the per-tick arithmetic (numpy scalars are slow one at a time).
        self._xy = [(float(px), float(py)) for px, py in self.points]
        self.target = 1  # index of the waypoint being approached
        self.turning = True

    def ahead(self) -> np.ndarray:
        """The ``(K, 2)`` waypoints not reached yet, in order (the goal last)."""
        return self.points[self.target :]

    def command(self, x: float, y: float, yaw: float) -> Command:
        p = self.params
        xy, last = self._xy, len(self._xy) - 1
        while self.target <= last:
            tx, ty = xy[self.target]
            dist = math.hypot(tx - x, ty - y)
            if dist > (p.goal_tolerance if self.target == last else p.corner_tolerance):
                break
            self.target += 1
            self.turning = True
        if self.target > last:
            return STOP
        # wrap_angle and clamping written out: this runs every control tick.
        error = (math.atan2(ty - y, tx - x) - yaw + math.pi) % TWO_PI - math.pi
        size = -error if error < 0.0 else error
        if not self.turning and size > p.return_angle and dist > p.hold_distance:
            self.turning = True
        if self.turning:
            if size <= p.heading_tolerance:
                self.turning = False
            else:
                limit = p.turn_rate
                rate = p.turn_gain * error
                rate = limit if rate > limit else (-limit if rate < -limit else rate)
                if -p.min_turn_rate < rate < p.min_turn_rate:
                    rate = math.copysign(p.min_turn_rate, error)
                return Command(0.0, rate)
        speed = p.slow_gain * dist
        if speed < p.min_speed:
            speed = p.min_speed
        if speed > p.speed:
            speed = p.speed
        cos_error = math.cos(error)
        forward = speed * cos_error if cos_error > 0.0 else 0.0
        if dist <= p.hold_distance:
            return Command(forward, 0.0)
        limit = p.turn_rate
        turn = p.heading_gain * error
        return Command(forward, limit if turn > limit else (-limit if turn < -limit else turn))


# ---------------------------------------------------------------------- pure pursuit


@dataclass(frozen=True)
class PurePursuitParams:
    """Parameters of ``pure-pursuit``: `speed` (m/s) and `turn_rate` (rad/s) limits, the
    `lookahead_m` distance along the path, the `goal_tolerance` (m), the arrival slow-down
    gain `slow_gain` (1/s) and `min_speed` (m/s). When the look-ahead point lies more than
    `spin_angle` (rad) off the heading, the robot turns on the spot first."""

    speed: float = DEFAULT_SPEED
    turn_rate: float = DEFAULT_TURN_RATE
    lookahead_m: float = 0.25
    goal_tolerance: float = 0.01
    slow_gain: float = 1.5
    min_speed: float = 0.03
    spin_angle: float = math.pi / 2


class PurePursuit:
    """Steer along the arc through the look-ahead point; never stops at corners."""

    mode = "pure-pursuit"

    def __init__(self, waypoints, params: PurePursuitParams = PurePursuitParams()) -> None:
        self.params = params
        self.points = clean_waypoints(waypoints)
        seg = np.diff(self.points, axis=0)
        self.seg_len = np.hypot(seg[:, 0], seg[:, 1]) if len(seg) else np.zeros(0)
        self.cum = np.concatenate([[0.0], np.cumsum(self.seg_len)])
        self.progress = 0.0  # arc length (m) of the closest path point found so far
        self.done = len(self.points) < 2

    def ahead(self) -> np.ndarray:
        """The ``(K, 2)`` waypoints past the current progress along the path, in order (the
        goal last; none once done)."""
        if self.done:
            return self.points[:0]
        k = int(np.searchsorted(self.cum, self.progress, side="right"))
        return self.points[min(k, len(self.points) - 1) :]

    def _closest_progress(self, x: float, y: float) -> float:
        """Arc length of the path point closest to (x, y), searched forward from the current
        progress (never backwards, so a path that comes back on itself is followed in order)."""
        best_s, best_d = self.progress, math.inf
        start = int(np.searchsorted(self.cum, self.progress, side="right")) - 1
        for k in range(max(start, 0), len(self.seg_len)):
            if self.cum[k] > self.progress + 2.0 * self.params.lookahead_m and best_d < math.inf:
                break
            a, length = self.points[k], self.seg_len[k]
            if length == 0.0:
                continue
            d = (self.points[k + 1] - a) / length
            t = min(length, max(0.0, (x - a[0]) * d[0] + (y - a[1]) * d[1]))
            s = self.cum[k] + t
            if s < self.progress:
                continue
            dist = math.hypot(a[0] + t * d[0] - x, a[1] + t * d[1] - y)
            if dist < best_d:
                best_s, best_d = s, dist
        return best_s

    def _point_at(self, s: float) -> tuple[float, float]:
        s = min(max(s, 0.0), self.cum[-1])
        k = min(int(np.searchsorted(self.cum, s, side="right")) - 1, len(self.seg_len) - 1)
        t = (s - self.cum[k]) / self.seg_len[k] if self.seg_len[k] > 0 else 0.0
        a, b = self.points[k], self.points[k + 1]
        return a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])

    def command(self, x: float, y: float, yaw: float) -> Command:
        p = self.params
        goal = self.points[-1]
        to_goal = math.hypot(goal[0] - x, goal[1] - y)
        if self.done or to_goal <= p.goal_tolerance:
            self.done = True
            return STOP
        self.progress = self._closest_progress(x, y)
        tx, ty = self._point_at(self.progress + p.lookahead_m)
        dist = math.hypot(tx - x, ty - y)
        error = wrap_angle(math.atan2(ty - y, tx - x) - yaw)
        if abs(error) > p.spin_angle:
            return Command(0.0, math.copysign(p.turn_rate, error))
        speed = min(p.speed, max(p.min_speed, p.slow_gain * to_goal))
        curvature = 2.0 * math.sin(error) / max(dist, 1e-6)
        turn = speed * curvature
        if abs(turn) > p.turn_rate:
            speed = p.turn_rate / abs(curvature)
            turn = math.copysign(p.turn_rate, curvature)
        return Command(speed, turn)


# ---------------------------------------------------------------------- registry

FOLLOWERS = {
    TurnWalk.mode: (TurnWalk, TurnWalkParams),
    PurePursuit.mode: (PurePursuit, PurePursuitParams),
}
DEFAULT_FOLLOWER = TurnWalk.mode


def follower_params(mode: str, **overrides):
    """The parameter value of `mode` with `overrides` applied; SimError on an unknown mode or
    parameter."""
    if mode not in FOLLOWERS:
        hint = suggest(mode, FOLLOWERS, f" (known: {', '.join(FOLLOWERS)})")
        raise SimError(f"unknown follower mode {mode!r}{hint}")
    params_type = FOLLOWERS[mode][1]
    known = {f.name for f in fields(params_type)}
    for key in overrides:
        if key not in known:
            hint = suggest(key, known, f" (known: {', '.join(sorted(known))})")
            raise SimError(f"follower {mode}: unknown parameter {key!r}{hint}")
    return params_type(**overrides)


def make_follower(mode: str, waypoints, params=None, **overrides):
    """A fresh follower of `mode` for `waypoints`; `params` (a value of the mode's parameter
    type) or keyword `overrides` of its defaults."""
    if params is None:
        params = follower_params(mode, **overrides)
    elif overrides:
        raise SimError("give follower params or overrides, not both")
    cls, params_type = FOLLOWERS[mode] if mode in FOLLOWERS else (None, None)
    if cls is None:
        follower_params(mode)  # raises with a hint
    if not isinstance(params, params_type):
        raise SimError(f"follower {mode}: params must be a {params_type.__name__}, got {type(params).__name__}")
    return cls(waypoints, params)
