"""Execute a planned path in PyBullet: scene + follower + physical checker -> `SimOutcome`.

`simulate_plan` builds a fresh `Scene` (its own client), puts Archie at the start facing the
first waypoint, and every control tick (one physics step, `timestep` seconds) asks the
follower for a command, steps the physics and checks contacts and clearance. The run ends
when the follower arrives at the goal, when the simulated time exceeds the timeout, or when
the robot has not moved for `stall_s` seconds (blocked). The same inputs give the identical
trajectory (PyBullet in DIRECT mode is deterministic and nothing here is random).

Units: metres, radians, seconds (simulated unless named ``wall``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from archie_sim.errors import SimError
from archie_sim.scenario import Scenario
from archie_sim.sim import bullet
from archie_sim.sim.checker import PhysicsChecker
from archie_sim.sim.follower import (
    DEFAULT_FOLLOWER,
    clean_waypoints,
    follower_params,
    initial_heading,
    make_follower,
    turning_angle,
)
from archie_sim.sim.scene import DEFAULT_TIMESTEP, BaseDrive, Scene
from archie_sim.sim.status import SimStatus
from archie_sim.sim.tracking import tracking_error_max
from planner.problem import local_origin, polyline_length

TIMEOUT_FACTOR = 3.0
TIMEOUT_SLACK_S = 10.0
CORNER_ALLOWANCE_S = 1.0
STALL_S = 10.0
STALL_MOVE_M = 0.01
STALL_TURN_RAD = 0.05


@dataclass(frozen=True, eq=False)
class SimOutcome:
    """What physically happened.

    - `status`: ``reached``; ``contact`` (the robot touched an obstacle at some tick, even if
      it reached the goal afterwards); ``timeout`` (simulated time ran out, or the robot was
      stuck); ``error`` (the simulation failed; see `message`).
    - `contact_ticks`: control ticks with at least one touching contact point.
    - `first_contact_s`: simulated time of the first such tick, or None.
    - `min_clearance_m`: smallest signed distance between the robot's collision geometry and
      any obstacle body over the run (negative = penetration); None without obstacles.
    - `path_length_m`: length of the executed base path; `duration_s`: simulated time;
      `wall_s`: wall-clock time of the whole simulation (set-up included, video
      rendering excluded).
    - `tracking_error_max_m`: largest distance from an executed base position to the planned
      polyline.
    - `trajectory`: ``(T, 4)`` array of rows ``t, x, y, yaw`` (yaw unwrapped), one per tick
      from t = 0.
    """

    status: SimStatus
    contact_ticks: int
    first_contact_s: float | None
    min_clearance_m: float | None
    path_length_m: float
    duration_s: float
    wall_s: float
    tracking_error_max_m: float
    trajectory: np.ndarray
    message: str

    @property
    def reached(self) -> bool:
        return self.status is SimStatus.REACHED


def default_timeout(waypoints, speed: float, turn_rate: float) -> float:
    """A generous budget (s): `TIMEOUT_FACTOR` x (walking time + turning time + a second per
    corner) + `TIMEOUT_SLACK_S`."""
    points = clean_waypoints(waypoints)
    length = polyline_length(points)
    turning = turning_angle(points) + math.pi  # the first turn is at most pi
    nominal = length / speed + turning / turn_rate + CORNER_ALLOWANCE_S * max(0, len(points) - 2)
    return TIMEOUT_FACTOR * nominal + TIMEOUT_SLACK_S


def simulate_plan(
    scenario: Scenario,
    waypoints,
    *,
    follower: str | None = DEFAULT_FOLLOWER,
    follower_options: dict | None = None,
    timeout_s: float | None = None,
    timestep: float = DEFAULT_TIMESTEP,
    drive: BaseDrive = BaseDrive(),
    stall_s: float = STALL_S,
    exact_every_tick: bool = False,
    urdf=None,
    gui: bool = False,
    realtime: bool | None = None,
    video=None,
    video_options: dict | None = None,
) -> SimOutcome:
    """Drive Archie along `waypoints` (``(K, 2)``, start to goal) in `scenario`'s world.

    `follower` is a mode of `archie_sim.sim.follower.FOLLOWERS` with `follower_options` overriding
    its parameters; `timeout_s` defaults to `default_timeout`. The clearance is queried only
    where it can lower the run's minimum (exact for `min_clearance_m`); `exact_every_tick`
    queries it on every tick instead (slower, same result). `urdf` replaces the generated
    model. `gui` opens a window (needs a display) and runs at real time unless `realtime` is
    False. `video` (a ``.gif`` path) renders the run headless afterwards (see
    `archie_sim.sim.video.render_gif`, options in `video_options`). Set-up problems (bad follower,
    missing or broken URDF, no display) raise `SimError`; a PyBullet failure during the run
    gives status ``error``; any other exception (e.g. a caller's time limit) propagates, and
    the scene is closed either way.
    """
    pybullet = bullet.pybullet()

    began = time.perf_counter()
    mode = follower or DEFAULT_FOLLOWER
    params = follower_params(mode, **(follower_options or {}))
    origin = physics_origin(scenario)  # the scene is built in a local frame
    scenario = local_scenario(scenario, origin)
    points = clean_waypoints(np.asarray(waypoints, dtype=float).reshape(-1, 2) - origin)
    if timeout_s is None:
        timeout_s = default_timeout(points, params.speed, params.turn_rate)
    if not (timeout_s > 0 and math.isfinite(timeout_s)):
        raise SimError(f"timeout must be a positive number of seconds, got {timeout_s!r}")
    if realtime is None:
        realtime = gui
    yaw0 = initial_heading(np.vstack([scenario.start, points]))
    visuals = gui or video is not None  # obstacle visuals only for something that looks
    with Scene(
        scenario, start_yaw=yaw0, urdf=urdf, gui=gui, timestep=timestep, drive=drive, visuals=visuals, origin=origin
    ) as scene:
        run = _Run(scene, make_follower(mode, points, params), timeout_s, stall_s, realtime, exact_every_tick)
        try:
            run.execute()
        except pybullet.error as exc:  # a PyBullet failure mid-run is reported, not raised
            run.error = f"pybullet: {exc}"
        trajectory = np.array(run.rows, dtype=float).reshape(-1, 4)
        wall_s = time.perf_counter() - began
        if video is not None and not run.error:
            from archie_sim.sim.video import render_gif

            render_gif(scene, trajectory, points, video, contact_s=run.log.first_contact_s, **(video_options or {}))
    xy = trajectory[:, 1:3].copy()  # local frame
    status, message = run.verdict(points)
    if np.any(origin != 0.0):
        trajectory[:, 1:3] += origin  # reported in the user's frame
    return SimOutcome(
        status=status,
        contact_ticks=run.log.contact_ticks,
        first_contact_s=run.log.first_contact_s,
        min_clearance_m=run.log.min_clearance,
        path_length_m=polyline_length(xy),
        duration_s=float(trajectory[-1, 0]) if len(trajectory) else 0.0,
        wall_s=wall_s,
        tracking_error_max_m=tracking_error_max(points, xy),
        trajectory=trajectory,
        message=message,
    )


def physics_origin(scenario: Scenario) -> np.ndarray:
    """The origin (metres, the user's frame) of the frame the physics runs in: the world's
    local origin (`planner.problem.local_origin` of the planning disks), or for a map
    scenario the local origin of the map's extent (the walls are what the physics holds,
    whatever the circle model says)."""
    if scenario.map is None:
        return scenario.world().origin
    xmin, ymin, xmax, ymax = scenario.map.load().extent
    return local_origin(np.array([[xmin, ymin], [xmax, ymax]], dtype=float), np.zeros(2))


def local_scenario(scenario: Scenario, origin) -> Scenario:
    """`scenario` with start, goal and obstacles moved by ``-origin`` (metres): the frame the
    physics runs in, so that PyBullet's single-precision geometry sees coordinates of the
    order of the map's size however far from zero the map lies. The scenario itself when the
    origin is zero."""
    ox, oy = float(origin[0]), float(origin[1])
    if ox == 0.0 and oy == 0.0:
        return scenario
    return replace(
        scenario,
        start=(scenario.start[0] - ox, scenario.start[1] - oy),
        goal=(scenario.goal[0] - ox, scenario.goal[1] - oy),
        obstacles=tuple((x - ox, y - oy, r) for x, y, r in scenario.obstacles),
    )


class TickLog:
    """What the control ticks of one run have seen: the ticks with a touching contact, the
    first of them (time, obstacle or wall box index), the smallest clearance (m) and the stall
    clock: the robot is *stalled* once it has neither moved `STALL_MOVE_M` nor turned
    `STALL_TURN_RAD` from where it was last seen doing so for more than `stall_s` seconds.
    Shared by the open-loop (`_Run`) and closed-loop (`archie_sim.sim.closed_loop`) loops."""

    def __init__(self, stall_s: float, t: float, x: float, y: float, yaw: float) -> None:
        self.stall_s = stall_s
        self.contact_ticks = 0
        self.first_contact_s: float | None = None
        self.first_contact_obstacle: int | None = None
        self.min_clearance: float | None = None
        self.stalled = False
        self.hold(t, x, y, yaw)

    def hold(self, t: float, x: float, y: float, yaw: float) -> None:
        """Restart the stall clock at this pose (the robot is meant to stand still)."""
        self._ref_x, self._ref_y, self._ref_yaw, self._ref_t = x, y, yaw, t

    def clearance(self, distance: float | None) -> None:
        """Lower the smallest clearance to `distance` (m; None: not measured)."""
        if distance is not None and (self.min_clearance is None or distance < self.min_clearance):
            self.min_clearance = distance

    def tick(self, t: float, x: float, y: float, yaw: float, touching: int, obstacle, distance) -> bool:
        """Record the tick ending at time `t` at pose ``x, y, yaw``, with `touching` contact
        points (the first on `obstacle`) and clearance `distance`; True once stalled."""
        if touching:
            self.contact_ticks += 1
            if self.first_contact_s is None:
                self.first_contact_s = t
                self.first_contact_obstacle = obstacle
        self.clearance(distance)
        if math.hypot(x - self._ref_x, y - self._ref_y) > STALL_MOVE_M or abs(yaw - self._ref_yaw) > STALL_TURN_RAD:
            self.hold(t, x, y, yaw)
        elif t - self._ref_t > self.stall_s:
            self.stalled = True
        return self.stalled

    def verdict(self, arrived: bool, t: float, gap: float, walls: bool, calls: str = "", last: str = ""):
        """``(status, message)`` of a run that ended at time `t`, `gap` metres from the goal,
        `arrived` or not, in a scene with map `walls` or not; `calls` (e.g. ``"3 planning
        calls"``) is added in brackets to the ending, `last` after it when the run timed out."""
        note = f" ({calls})" if calls else ""
        if arrived:
            ending = f"reached the goal at t={t:.2f} s{note}"
        elif self.stalled:
            ending = f"stuck for {self.stall_s:g} s at t={t:.2f} s, {gap:.3f} m from the goal{note}"
        else:
            ending = f"timed out after {t:.2f} s, {gap:.3f} m from the goal{note}{last}"
        if self.contact_ticks:
            index = self.first_contact_obstacle
            where = f"obstacle {index}" if index is not None else "an obstacle"
            if walls:
                where = "a wall of the map" + (f" (box {index})" if index is not None else "")
            touched = f"touched {where} at t={self.first_contact_s:.2f} s ({self.contact_ticks} ticks in contact)"
            return SimStatus.CONTACT, f"{touched}; {ending}"
        return (SimStatus.REACHED if arrived else SimStatus.TIMEOUT), ending


class _Run:
    """The control loop of one simulation and what it has seen so far."""

    def __init__(
        self, scene: Scene, follower, timeout_s: float, stall_s: float, realtime: bool, exact_every_tick: bool
    ) -> None:
        self.exact_every_tick = exact_every_tick
        self.scene = scene
        self.follower = follower
        self.checker = PhysicsChecker(scene)
        self.timeout_s = timeout_s
        self.stall_s = stall_s
        self.realtime = realtime
        self.rows: list[tuple[float, float, float, float]] = []
        self.log = TickLog(stall_s, 0.0, 0.0, 0.0, 0.0)
        self.arrived = False
        self.error = ""

    def execute(self) -> None:
        """Run the ticks. The loop is the hot path of every simulation: per tick it makes
        four PyBullet calls (motor targets, unless unchanged; step; joint states; contact
        points) plus a closest-points query only on ticks that could lower the run's
        minimum clearance, with the functions looked up once."""
        scene, follower, checker = self.scene, self.follower, self.checker
        dt = scene.timestep
        max_ticks = int(math.ceil(self.timeout_s / dt))
        pose = scene.pose()
        x, y, yaw = pose.x, pose.y, pose.yaw
        rows = self.rows
        rows.append((0.0, x, y, yaw))
        log = self.log
        log.hold(0.0, x, y, yaw)
        record = log.tick
        follow, drive, step = follower.command, scene.command, scene.step
        joint_states, robot_id, joints = scene.calls.getJointStates, scene.robot_id, scene.base_joints
        touching, clearance = checker.touching, checker.min_distance
        exact, realtime = self.exact_every_tick, self.realtime
        wall0 = time.perf_counter()
        for tick in range(1, max_ticks + 1):
            forward, turn, done = follow(x, y, yaw)
            if done:
                self.arrived = True
                drive(0.0, 0.0, yaw)
                return
            drive(forward, turn, yaw)
            step()
            t = tick * dt
            sx, sy, syaw = joint_states(robot_id, joints)
            x, y, yaw = sx[0], sy[0], syaw[0]
            rows.append((t, x, y, yaw))
            n_touching, touched = touching()
            distance = clearance(x, y, None if exact else log.min_clearance)
            if record(t, x, y, yaw, n_touching, touched, distance):
                return
            if realtime:
                lag = t - (time.perf_counter() - wall0)
                if lag > 0:
                    time.sleep(lag)
        # Arrival on the very last tick still counts.
        self.arrived = follower.command(x, y, yaw).done

    def verdict(self, points) -> tuple[SimStatus, str]:
        if self.error:
            return SimStatus.ERROR, f"simulation failed: {self.error}"
        last = self.rows[-1]
        gap = math.hypot(points[-1][0] - last[1], points[-1][1] - last[2])
        return self.log.verdict(self.arrived, last[0], gap, self.scene.walls is not None)
