"""Closed loop: Archie maps what its range sensor sees and plans again as it walks.

The robot starts knowing some of the obstacles (`Sensing.known`: ``all``, ``none`` or a
fraction of them, chosen with the sensor's seed) and nothing else. Every control tick is one
physics step, as in `archie_sim.sim.simulate`; every `SensorConfig.scan_every` ticks (tick 0
included) the sensor scans, the hits on known obstacles are dropped and the rest go to the
`planner.online_mapper.OnlineMapper`. The planning disks are the known obstacles and the
mapped circles, each inflated by the robot's ``hip_length / 2 + margin``. The robot plans
(from its current position, with the current map: a new `planner.problem.World` each time)

- after the first scan, and
- after each scan whose added or refitted circles block the rest of the current path: the
  exact segment-enters-disk kernel (`planner.geometry.segments_enter_disks`) from the robot's
  position along the remaining waypoints, against those circles' planning disks less
  `BLOCK_SLACK_M` (so that a refit by a millimetre of a pillar the path skirts does not count),
- after every scan while it has no path to the goal (the last call failed).

A disk that contains the robot's position is shrunk to pass through it for the call (the
robot is where it is; the planner must not report an invalid start for a map that grew
around it). The follower switches to a new path at once (a fresh follower from the robot's
pose). What a failed call does is `Sensing.on_failure`. With ``walk`` (the default) it does
not stop the robot at once: it walks on along the *free part* of
the rest of its route (the path it was following, `free_prefix`: up to where the route first
comes closer than ``R - BLOCK_SLACK_M`` to a planning disk of the call, cut on the disk's
boundary R) and stops there, retrying at every scan. Coming closer is how the map gets
better: a pillar seen at the edge of the range is a short arc, mapped as chain circles that
stick out of it and may cover a free goal or passage; from nearer it is fitted. Without a
route (the first call failed) or with nothing free ahead, the robot stays where it is. With
``stop`` the robot stops where it is at once (the follower is dropped, the
base commanded to zero) and waits there, retrying at every scan, until a call succeeds or
the time limit. The
run ends at the goal, at the time limit, or when the robot, following a path, has not moved
for `stall_s`. Contacts and clearance are
checked against the true obstacles by `archie_sim.sim.checker.PhysicsChecker`, as in the
open-loop run. The same scenario, sensor seed and planner give the same trajectory, replans
and map (only the wall times differ).

A map scenario (one with a ``map``) runs in the frame of its open-loop run
(`archie_sim.sim.simulate.physics_origin`), against the map's real walls: the scene holds the
wall boxes (`archie_sim.sim.scene`), so the sensor sees the walls, and contacts and clearance
are measured to them. The obstacles that can be known are the scenario's circle model (what
an open-loop run gives the planner: ``known: all`` plans once on the model, as the open-loop
run does; a fraction is a fraction of the model's circles); the hits on them are dropped as
for any known obstacle. The map error is taken against the walls, not the model
(`archie_sim.sim.map_truth`: missed wall pieces, and the farthest seen wall point outside the
map).

Units: metres, radians, seconds (simulated unless named ``wall``), milliseconds for ``_ms``.
"""

from __future__ import annotations

import math
import statistics
import time
from dataclasses import dataclass

import numpy as np

from archie_sim.errors import SimError
from archie_sim.scenario import Scenario
from archie_sim.sim import bullet
from archie_sim.sim.checker import PhysicsChecker
from archie_sim.sim.follower import DEFAULT_FOLLOWER, follower_params, make_follower
from archie_sim.sim.map_truth import seen_points, wall_map_error
from archie_sim.sim.scene import DEFAULT_TIMESTEP, BaseDrive, Scene
from archie_sim.sim.sensor import OnFailure, RangeSensor, Scan, Sensing
from archie_sim.sim.simulate import (
    STALL_S,
    SimOutcome,
    TickLog,
    default_timeout,
    local_scenario,
    physics_origin,
)
from archie_sim.sim.status import SimStatus
from archie_sim.sim.tracking import distances_to_polyline
from planner.geometry import segments_enter_disks
from planner.online_mapper import MapError, MapperConfig, OnlineMapper, map_error
from planner.problem import TOL, Plan, PlanStatus, Problem, polyline_length

BLOCK_SLACK_M = 0.01
"""A remaining path counts as blocked when it comes closer than ``R - BLOCK_SLACK_M`` to a
changed circle's planning disk of radius R (m)."""
MIN_WALK_M = 0.01
"""A free part of a route shorter than this (m) is not walked: the robot waits."""
SAME_CUT_M = 1e-6
"""Two cuts of a route (the ends of its free part) this close (m) are the same cut."""
TIMEOUT_FACTOR = 2.0
"""The default time limit is this many times `default_timeout` of the full-knowledge optimum
(or of the straight line when there is none)."""


@dataclass(frozen=True)
class Replan:
    """One planning call: simulated time `t_s`, planning wall time `wall_ms`, the plan's
    `status`, its `length_m` (None unless solved), the circles mapped at the time, why it was
    called (``start``, ``blocked`` or ``retry``) and the call's CPU time `cpu_ms` (this
    process's, `time.process_time`: what the call cost whatever else the machine runs)."""

    t_s: float
    wall_ms: float
    status: PlanStatus
    length_m: float | None
    map_circles: int
    reason: str
    cpu_ms: float = 0.0


@dataclass(frozen=True, eq=False)
class ClosedLoopOutcome:
    """A closed-loop run: `sim` (what physically happened, as for an open-loop run; its
    tracking error is measured against the path being followed at each tick), the `replans`,
    the `plans` followed (``(t_s, (K, 2) waypoints)``, user frame), the final `mapped` circles
    (``(N, 3)`` physical ``x, y, r``, user frame, known obstacles excluded), the `known`
    obstacles (the same, user frame), the `map_error` of the map (known obstacles included)
    against the true obstacles (a map scenario's: its walls, `archie_sim.sim.map_truth`, and
    `against_walls` is then True), the `scans` (``Scan`` values, user frame), the `sensing`
    and the `mapper`'s thresholds the run used."""

    sim: SimOutcome
    replans: tuple[Replan, ...]
    plans: tuple[tuple[float, np.ndarray], ...]
    mapped: np.ndarray
    known: np.ndarray
    map_error: MapError
    scans: tuple[Scan, ...]
    sensing: Sensing
    mapper: MapperConfig
    against_walls: bool = False

    @property
    def replan_ms(self) -> list[float]:
        return [r.wall_ms for r in self.replans]

    def columns(self, optimal_length_m: float | None) -> dict:
        """The closed-loop columns of `archie_sim.results.RunResult`."""
        ms = self.replan_ms
        length = self.sim.path_length_m
        ratio = None
        if optimal_length_m:
            ratio = length / optimal_length_m
        return {
            "replans": len(self.replans),
            "replan_ms_median": statistics.median(ms) if ms else None,
            "replan_ms_max": max(ms) if ms else None,
            "executed_length_m": length,
            "executed_ratio": ratio,
            "map_circles": self.map_error.circles,
            "map_missed": self.map_error.missed,
            "map_uncovered_m": self.map_error.uncovered_m,
            "replan_cpu_ms_max": max(r.cpu_ms for r in self.replans) if self.replans else None,
        }


def simulate_closed_loop(
    scenario: Scenario,
    planner,
    sensing: Sensing | None = None,
    *,
    reference: Plan | None = None,
    follower: str | None = DEFAULT_FOLLOWER,
    follower_options: dict | None = None,
    timeout_s: float | None = None,
    timestep: float = DEFAULT_TIMESTEP,
    drive: BaseDrive = BaseDrive(),
    stall_s: float = STALL_S,
    mapper: MapperConfig | None = None,
    urdf=None,
) -> ClosedLoopOutcome:
    """Walk Archie from `scenario`'s start to its goal, sensing, mapping and planning with
    `planner` (an object with ``plan(Problem) -> Plan``, e.g. ``PlannerConfig.make()``) as it
    goes, sensing as `sensing` says (default: `Sensing()`). `reference` (the full-knowledge
    optimum) sets the default time limit. SimError on
    bad set-up (sensor, follower); a PyBullet failure mid-run gives status ``error``."""
    pybullet = bullet.pybullet()
    began = time.perf_counter()
    sensing = sensing or Sensing()
    mode = follower or DEFAULT_FOLLOWER
    params = follower_params(mode, **(follower_options or {}))
    sensing.sensor.check_rate(1.0 / timestep)
    origin = physics_origin(scenario)  # the scene's frame, as for an open-loop run
    local = local_scenario(scenario, origin)
    if timeout_s is None:
        ends = np.array([scenario.start, scenario.goal], dtype=float)
        points = reference.waypoints if reference is not None and reference.solved else ends
        timeout_s = TIMEOUT_FACTOR * default_timeout(points, params.speed, params.turn_rate)
    if not (timeout_s > 0 and math.isfinite(timeout_s)):
        raise SimError(f"timeout must be a positive number of seconds, got {timeout_s!r}")
    start, goal = np.array(local.start, dtype=float), np.array(local.goal, dtype=float)
    yaw0 = math.atan2(goal[1] - start[1], goal[0] - start[0]) if np.any(goal != start) else 0.0
    model = np.array(local.obstacles, dtype=float).reshape(-1, 3)  # a map's circle model
    known = model[sensing.known_indices(len(model))]
    cfg = mapper or MapperConfig(noise_m=sensing.sensor.noise_m)
    with Scene(local, start_yaw=yaw0, urdf=urdf, timestep=timestep, drive=drive, visuals=False, origin=origin) as scene:
        loop = _Loop(scene, planner, sensing, cfg, known, goal, mode, params, scenario.inflation, stall_s)
        try:
            loop.execute(timeout_s)
        except pybullet.error as exc:
            loop.error = f"pybullet: {exc}"
        finally:
            loop.sensor.close()
        walls = scene.walls
    wall_s = time.perf_counter() - began
    trajectory = np.array(loop.rows, dtype=float).reshape(-1, 4)
    xy = trajectory[:, 1:3].copy()
    status, message = loop.verdict()
    mapped = loop.mapper.circles()
    if walls is None:
        error = map_error(np.vstack([known, mapped]), model)
    else:  # the walls the sensor saw and the physics holds, not the circle model
        error = wall_map_error(np.vstack([known, mapped]), walls, seen_points(loop.seen))
    shift = np.asarray(origin, dtype=float)
    trajectory[:, 1:3] += shift
    plans = tuple((t, np.asarray(p) + shift) for t, p in loop.plans)
    mapped_user = mapped.copy()
    mapped_user[:, :2] += shift
    known_user = known.copy()
    known_user[:, :2] += shift
    scans = tuple(s._replace(x=s.x + float(shift[0]), y=s.y + float(shift[1])) for s in loop.scans)
    sim = SimOutcome(
        status=status,
        contact_ticks=loop.log.contact_ticks,
        first_contact_s=loop.log.first_contact_s,
        min_clearance_m=loop.log.min_clearance,
        path_length_m=polyline_length(xy),
        duration_s=float(trajectory[-1, 0]) if len(trajectory) else 0.0,
        wall_s=wall_s,
        tracking_error_max_m=loop.tracking_error(xy),
        trajectory=trajectory,
        message=message,
    )
    return ClosedLoopOutcome(
        sim=sim,
        replans=tuple(loop.replans),
        plans=plans,
        mapped=mapped_user,
        known=known_user,
        map_error=error,
        scans=scans,
        sensing=sensing,
        mapper=cfg,
        against_walls=walls is not None,
    )


class _Loop:
    """The control loop of one closed-loop run (scene frame throughout)."""

    def __init__(self, scene, planner, sensing: Sensing, cfg, known, goal, mode, params, inflation, stall_s):
        self.scene = scene
        self.on_failure = sensing.on_failure  # after a failed call: walk the route's free part, or stop
        self.planner = planner
        self.sensor = RangeSensor(scene, sensing.sensor)
        self.every = sensing.sensor.scan_every(scene.timestep)
        self.mapper = OnlineMapper(cfg)
        self.known = known
        self.goal = goal
        self.mode, self.params = mode, params
        self.inflation = float(inflation)
        self.checker = PhysicsChecker(scene)
        self.follower = None
        self.to_goal = False  # the follower's path is a plan to the goal, not a route's free part
        self.beyond = np.zeros((0, 2))  # the route's waypoints past the end of the follower's path
        self.plans: list[tuple[float, np.ndarray]] = []
        self.plan_ticks: list[int] = []  # tick at which each plan started
        self.replans: list[Replan] = []
        self.scans: list[Scan] = []
        self.rows: list[tuple[float, float, float, float]] = []
        self.log = TickLog(stall_s, 0.0, 0.0, 0.0, 0.0)
        self.arrived = False
        self.error = ""
        self._pad = cfg.pad + 2.0 * cfg.noise_m  # a hit this close to a known obstacle is its
        self.walls = scene.walls
        self.seen: list[np.ndarray] = []  # on a map: each scan's wall points, before the noise

    # ------------------------------------------------------------------ sensing and planning

    def _scan(self, t: float, x: float, y: float, yaw: float):
        scan = self.sensor.scan(t, x, y, yaw)
        self.scans.append(scan)
        if self.walls is not None:
            self.seen.append(scan._replace(ranges=self.sensor.exact_ranges).hits())
        ranges = scan.ranges
        if len(self.known):
            hit = np.isfinite(ranges)
            if hit.any():
                pts = scan.hits()
                k = self.known
                d = np.hypot(pts[:, None, 0] - k[None, :, 0], pts[:, None, 1] - k[None, :, 1]) - k[None, :, 2]
                on_known = (d <= self._pad).any(axis=1)
                if on_known.any():
                    ranges = ranges.copy()
                    ranges[np.flatnonzero(hit)[on_known]] = np.inf
        return self.mapper.update((x, y), scan.angles, ranges)

    def _rest(self, x: float, y: float) -> np.ndarray:
        """The rest of the route from the robot's position ``(K, 2)``: the follower's waypoints
        not reached yet, then those beyond the end of its path."""
        ahead = self.follower.ahead() if self.follower is not None else np.zeros((0, 2))
        return np.vstack([[x, y], ahead, self.beyond])

    def _blocked(self, x: float, y: float, changed: np.ndarray) -> bool:
        if self.follower is None or len(changed) == 0:
            return False
        rest = self._rest(x, y)
        if len(rest) < 2:
            return False
        limits = changed[:, 2] + self.inflation - BLOCK_SLACK_M
        return bool(segments_enter_disks(rest[:-1], rest[1:], changed[:, :2], limits).any())

    def _plan(self, t: float, tick: int, x: float, y: float, reason: str) -> None:
        disks = np.vstack([self.known, self.mapper.circles()])
        disks[:, 2] += self.inflation
        # A disk around the robot's position is shrunk to pass through it.
        d = np.hypot(disks[:, 0] - x, disks[:, 1] - y)
        inside = d < disks[:, 2] - TOL
        disks[inside, 2] = d[inside]
        rest = self._rest(x, y)
        problem = Problem((x, y), self.goal, disks[:, :2], disks[:, 2])
        began, began_cpu = time.perf_counter(), time.process_time()
        try:
            plan = self.planner.plan(problem)
        except Exception as exc:  # noqa: BLE001 - a planner bug is a failed call, recorded
            plan = Plan.failed(PlanStatus.ERROR, f"{type(exc).__name__}: {exc}")
        wall_ms = (time.perf_counter() - began) * 1000.0
        cpu_ms = (time.process_time() - began_cpu) * 1000.0
        length = plan.length if plan.solved else None
        self.replans.append(Replan(t, wall_ms, plan.status, length, len(self.mapper), reason, cpu_ms))
        if plan.solved and len(plan.waypoints) >= 1:
            self._follow(t, tick, np.asarray(plan.waypoints, dtype=float).reshape(-1, 2), np.zeros((0, 2)))
            self.to_goal = True
            return
        self.to_goal = False
        if self.on_failure is OnFailure.STOP:  # stop where it is: no follower, the base commanded to zero
            self.follower, self.beyond = None, rest[1:]
            return
        free, beyond = free_prefix(rest, disks[:, :2], disks[:, 2] - BLOCK_SLACK_M, disks[:, 2])
        if polyline_length(free) < MIN_WALK_M:
            self.follower, self.beyond = None, rest[1:]
        elif not self._walking_to(free[-1], beyond):
            self._follow(t, tick, free, beyond)

    def _walking_to(self, end: np.ndarray, beyond: np.ndarray) -> bool:
        """Whether the robot already follows a free part that ends at `end` with `beyond` after
        it (the same cut as before, to `SAME_CUT_M`: the follower is kept, not restarted at
        every scan)."""
        f = self.follower
        return (
            f is not None
            and bool(np.allclose(f.points[-1], end, rtol=0.0, atol=SAME_CUT_M))
            and self.beyond.shape == beyond.shape
            and bool(np.array_equal(self.beyond, beyond))
        )

    @property
    def _heads_to_goal(self) -> bool:
        """The route being followed ends at the goal: a plan, or a free part the map left uncut."""
        return self.to_goal or len(self.beyond) == 0

    def _follow(self, t: float, tick: int, points: np.ndarray, beyond: np.ndarray) -> None:
        self.follower = make_follower(self.mode, points, self.params)
        self.beyond = beyond
        self.plans.append((t, points))
        self.plan_ticks.append(tick)

    def _wait(self) -> None:
        """The end of a route's free part: stop there, the rest of the route kept."""
        assert self.follower is not None
        self.beyond = np.vstack([self.follower.points[-1:], self.beyond])
        self.follower = None

    # ------------------------------------------------------------------ the loop

    def execute(self, timeout_s: float) -> None:
        scene, checker = self.scene, self.checker
        dt = scene.timestep
        max_ticks = int(math.ceil(timeout_s / dt))
        pose = scene.pose()
        x, y, yaw = pose.x, pose.y, pose.yaw
        self.rows.append((0.0, x, y, yaw))
        drive, step = scene.command, scene.step
        joint_states, robot_id, joints = scene.calls.getJointStates, scene.robot_id, scene.base_joints
        touching, clearance = checker.touching, checker.min_distance
        log = self.log
        log.hold(0.0, x, y, yaw)
        log.clearance(clearance(x, y, None))
        every = self.every
        for tick in range(0, max_ticks + 1):
            t = tick * dt
            if tick % every == 0:
                update = self._scan(t, x, y, yaw)
                if tick == 0:
                    self._plan(t, tick, x, y, "start")
                elif not self.to_goal:
                    self._plan(t, tick, x, y, "retry")
                elif self._blocked(x, y, update.changed):
                    self._plan(t, tick, x, y, "blocked")
            if tick == max_ticks:
                break
            if self.follower is not None:
                forward, turn, done = self.follower.command(x, y, yaw)
                if done and self._heads_to_goal:
                    self.arrived = True
                    drive(0.0, 0.0, yaw)
                    return
                if done:
                    self._wait()
            if self.follower is None:
                forward, turn = 0.0, 0.0
                log.hold(t, x, y, yaw)  # waiting for a path is not a stall
            drive(forward, turn, yaw)
            step()
            t = (tick + 1) * dt
            sx, sy, syaw = joint_states(robot_id, joints)
            x, y, yaw = sx[0], sy[0], syaw[0]
            self.rows.append((t, x, y, yaw))
            n_touching, touched = touching()
            distance = clearance(x, y, log.min_clearance)
            if log.tick(t, x, y, yaw, n_touching, touched, distance):
                return
        if self.follower is not None and self._heads_to_goal:
            self.arrived = self.follower.command(x, y, yaw).done

    def tracking_error(self, xy: np.ndarray) -> float:
        """Largest distance from an executed position to the path being followed then."""
        worst = 0.0
        bounds = self.plan_ticks + [len(xy)]
        for (_, points), a, b in zip(self.plans, bounds[:-1], bounds[1:]):
            if b > a:
                d = distances_to_polyline(points, xy[a:b])
                worst = max(worst, float(d.max()))
        return worst

    def verdict(self) -> tuple[SimStatus, str]:
        if self.error:
            return SimStatus.ERROR, f"simulation failed: {self.error}"
        last = self.rows[-1]
        gap = math.hypot(self.goal[0] - last[1], self.goal[1] - last[2])
        failed = f"; the last call gave {self.replans[-1].status}" if not self.to_goal and self.replans else ""
        walls = self.walls is not None
        return self.log.verdict(self.arrived, last[0], gap, walls, f"{len(self.replans)} planning calls", failed)


def free_prefix(route: np.ndarray, centres: np.ndarray, limits: np.ndarray, radii: np.ndarray):
    """The free part of `route` ``(K, 2)``: ``(prefix, beyond)``, the route up to the first
    point of its first segment that comes closer than `limits` ``(N,)`` to one of the disks
    (`centres` ``(N, 2)``), cut where that segment enters the disk of radius `radii` (its
    first entry into any such disk; at the segment's start when it begins inside), and the
    waypoints after that segment. The whole route and no points beyond when it enters none.
    Metres."""
    route = np.asarray(route, dtype=float).reshape(-1, 2)
    if len(route) < 2 or len(centres) == 0:
        return route, route[:0]
    hits = segments_enter_disks(route[:-1], route[1:], centres, limits)
    entering = np.flatnonzero(hits.any(axis=1))
    if len(entering) == 0:
        return route, route[:0]
    k = int(entering[0])
    a, b = route[k], route[k + 1]
    which = np.flatnonzero(hits[k])
    d = b - a
    p = a[None, :] - centres[which]
    qa = float(d @ d)
    qb = p @ d
    qc = np.einsum("ij,ij->i", p, p) - radii[which] ** 2
    root = np.sqrt(np.maximum(qb * qb - qa * qc, 0.0))
    s = float(np.clip(np.min((-qb - root) / qa), 0.0, 1.0)) if qa > 0.0 else 0.0
    return np.vstack([route[: k + 1], a + s * d]), route[k + 1 :]
