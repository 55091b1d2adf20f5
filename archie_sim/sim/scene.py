"""The PyBullet world of one scenario: ground, obstacle cylinders (or a map's walls) and Archie.

A `Scene` owns exactly one `BulletClient` (DIRECT by default, GUI on request); nothing is
global, so several scenes can live in one process. Obstacles are static cylinders of their
*physical* radius (not the planning radius), `OBSTACLE_HEIGHT` tall, standing on the ground.
Archie's base is driven in the plane through velocity control with finite forces (see
`BaseDrive`); its feet hover just above the ground and the ground collides with nothing, so
the only contacts are with obstacles. The body's fixed links are merged into the ``pelvis``
link at load time (one compound collision shape), which makes a physics step cheaper.
The obstacles are static rigid bodies in maximal coordinates (cheaper per step than static
multibodies), grouped `OBSTACLES_PER_BODY` cylinders to a body (one compound shape:
PyBullet's limit per compound), which makes both the scene's construction and a physics step
cheaper than one body per obstacle (`docs/design-notes.md` has the measurements). Obstacle
``i`` is child ``i - first`` of body `obstacle_ids[i]`, where ``first`` is
`obstacle_first[body]`. The obstacle bodies have no visual shapes (the renderer draws their
collision shapes, coloured when `visuals` is on); the ground, which only shows and collides
with nothing, is built only when something will look at it (`visuals`: GUI or video). The
physics is the same with or without visuals.

A map scenario (one with a ``map``) is walked against the map's real walls, not its circle
model: the scene holds the map's blocked cells (the scenario's ``unknown`` rule applied, a
closing border outside the image's extent) as static boxes `OBSTACLE_HEIGHT` tall, merged
into few boxes (`archie_sim.sim.walls`), grouped `OBSTACLES_PER_BODY` to a body as the
cylinders are, and no cylinder. `walls` is then the ``(K, 4)`` array of the boxes
``xmin, ymin, xmax, ymax`` in the scene's frame and "obstacle ``i``" is box ``i``; `walls` is
None for a scenario without a map. The boxes are ordinary static bodies: contacts, closest
points and rays see them as they see cylinders.

Units: metres, radians (counter-clockwise yaw from +x), seconds, newtons.
"""

from __future__ import annotations

import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from archie_sim.errors import SimError
from archie_sim.scenario import Scenario
from archie_sim.sim import bullet, robot
from archie_sim.sim.walls import map_walls

OBSTACLE_HEIGHT = 1.0
DEFAULT_TIMESTEP = 1.0 / 60.0
"""Physics step and control tick (s). At walking speed (0.2 m/s) the robot moves 3.3 mm per
tick, at the turn-rate limit (0.8 rad/s) it turns 0.013 rad (`docs/design-notes.md` compares
it with a finer step)."""
GROUND_THICKNESS = 0.1
OBSTACLE_RGBA = (0.75, 0.3, 0.25, 1.0)
OBSTACLES_PER_BODY = 16
"""Cylinders per static obstacle body (PyBullet's MAX_COMPOUND_COLLISION_SHAPES)."""
GROUND_PADDING = 3.0


class Pose(NamedTuple):
    """Planar pose of the base axis: x, y (m) and yaw (rad, counter-clockwise from +x,
    unwrapped: it keeps counting past +-pi)."""

    x: float
    y: float
    yaw: float


@dataclass(frozen=True)
class BaseDrive:
    """Limits of the planar base actuators: the largest force (N) the x and y drives and the
    largest torque (N m) the yaw drive may apply to reach their target velocities. Finite, so
    that an obstacle stops the robot instead of being pushed through."""

    max_force_n: float = 400.0
    max_torque_nm: float = 60.0


def display_available() -> bool:
    """Whether a GUI window can be opened (an X/Wayland display on Linux; assumed elsewhere)."""
    if sys.platform.startswith("linux"):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


def _stdout_silenced():
    """Silence the C-level standard output (PyBullet's connect prints ``argv[0]=`` there,
    which would corrupt ``--json`` output)."""
    return bullet.fd_silenced(1)


def _connect(gui: bool):
    if gui and not display_available():
        raise SimError("--gui needs a display, but DISPLAY is not set; run without --gui (headless)")
    return bullet.connect(gui)


def load_robot(client, urdf: Path) -> int:
    """Load the robot URDF with a fixed (world-anchored) root; SimError naming the file if it
    is missing or PyBullet cannot parse it."""
    pybullet = bullet.pybullet()

    urdf = Path(urdf)
    if not urdf.is_file():
        raise SimError(f"{urdf}: (file): no such URDF file")
    try:
        # Implicit cylinders: exact shapes (by default PyBullet turns URDF cylinders into hulls).
        # The body's fixed links are merged into one compound link (the pelvis): a 3-link
        # multibody steps about twice as fast as a 12-link one. Merging prints to stdout.
        with _stdout_silenced():
            return client.loadURDF(
                str(urdf),
                basePosition=(0.0, 0.0, 0.0),
                useFixedBase=True,
                flags=pybullet.URDF_USE_IMPLICIT_CYLINDER | pybullet.URDF_MERGE_FIXED_LINKS,
            )
    except pybullet.error as exc:
        raise SimError(f"{urdf}: (file): PyBullet cannot load this URDF ({exc})") from None


class Scene:
    """One scenario in its own PyBullet client.

    `urdf` overrides the generated model (default: `robot.urdf_path` for the scenario's hip
    length). `start_yaw` is the initial heading (rad). `visuals` (default: True) builds the
    ground and colours the obstacles; without them the physics is the same, only pictures
    (GUI, `archie_sim.sim.video`) would miss them, and the scene builds faster. `origin`
    (metres) is where the scene's frame lies in the map's: a map's walls are built moved by
    ``-origin`` (the scenario's start, goal and obstacles are taken as given: pass them moved
    too, see `archie_sim.sim.simulate.local_scenario`). Use as a context manager or call
    `close()`.
    """

    def __init__(
        self,
        scenario: Scenario,
        *,
        start_yaw: float = 0.0,
        urdf: Path | str | None = None,
        gui: bool = False,
        timestep: float = DEFAULT_TIMESTEP,
        drive: BaseDrive = BaseDrive(),
        visuals: bool = True,
        origin=(0.0, 0.0),
    ) -> None:
        if not (timestep > 0 and math.isfinite(timestep)):
            raise SimError(f"timestep must be a positive number of seconds, got {timestep!r}")
        self.scenario = scenario
        self.timestep = float(timestep)
        self.drive_limits = drive
        self.gui = gui
        self.visuals = bool(visuals or gui)
        self._last_drive = None  # the last motor targets sent (see `command`)
        self.urdf = Path(urdf) if urdf is not None else robot.urdf_path(scenario.hip_length)
        self.footprint_radius = robot.physical_footprint_radius(scenario.hip_length)
        self.walls = None
        boxes = map_walls(scenario)
        if boxes is not None:
            self.walls = boxes - np.array([origin[0], origin[1], origin[0], origin[1]], dtype=float)
            self.walls.setflags(write=False)
        self._client = None
        self._calls = None
        self._client = _connect(gui)
        try:
            self._build(start_yaw)
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------ construction

    def _build(self, start_yaw: float) -> None:
        pybullet = bullet.pybullet()

        c = self._client
        self._calls = bullet.BoundCalls(c)
        c.setTimeStep(self.timestep)
        c.setGravity(0.0, 0.0, -9.81)
        if self.gui:
            c.configureDebugVisualizer(pybullet.COV_ENABLE_GUI, 0)
        # The ground only shows (it collides with nothing): None without visuals.
        self.ground_id = self._add_ground() if self.visuals else None
        if self.walls is None:
            self.obstacle_ids: tuple[int, ...] = self._add_obstacles(self.scenario.obstacles)
        else:
            self.obstacle_ids = self._add_walls(self.walls)
        self.obstacle_first: dict[int, int] = {}  # obstacle body -> index of its first obstacle
        for i, body in enumerate(self.obstacle_ids):
            self.obstacle_first.setdefault(body, i)
        if self.visuals:
            for body in self.obstacle_first:
                # The renderer draws a body without visual shapes from its collision shapes.
                c.changeVisualShape(body, -1, rgbaColor=OBSTACLE_RGBA)
        self.robot_id = load_robot(c, self.urdf)
        infos = {info.name: info for info in bullet.joint_infos(c, self.robot_id)}
        missing = [name for name in robot.BASE_JOINTS if name not in infos]
        if missing:
            raise SimError(f"{self.urdf}: joints: missing planar base joint(s) {', '.join(missing)}")
        self.base_joints = tuple(infos[name].index for name in robot.BASE_JOINTS)
        self.n_links = c.getNumJoints(self.robot_id)
        self.reset_pose(Pose(float(self.scenario.start[0]), float(self.scenario.start[1]), float(start_yaw)))

    def _add_ground(self) -> int:
        pybullet = bullet.pybullet()

        c = self._client
        xs = [self.scenario.start[0], self.scenario.goal[0]] + [x for x, _, _ in self.scenario.obstacles]
        ys = [self.scenario.start[1], self.scenario.goal[1]] + [y for _, y, _ in self.scenario.obstacles]
        rs = [0.0] + [r for _, _, r in self.scenario.obstacles]
        if self.walls is not None and len(self.walls):
            xs += [float(self.walls[:, 0].min()), float(self.walls[:, 2].max())]
            ys += [float(self.walls[:, 1].min()), float(self.walls[:, 3].max())]
        half = (
            (max(xs) - min(xs)) / 2 + max(rs) + GROUND_PADDING,
            (max(ys) - min(ys)) / 2 + max(rs) + GROUND_PADDING,
            GROUND_THICKNESS / 2,
        )
        centre = ((max(xs) + min(xs)) / 2, (max(ys) + min(ys)) / 2, -GROUND_THICKNESS / 2)
        shape = c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half)
        visual = c.createVisualShape(pybullet.GEOM_BOX, halfExtents=half, rgbaColor=(0.85, 0.85, 0.8, 1.0))
        ground = c.createMultiBody(0.0, shape, visual, centre)
        # The ground collides with nothing: the base is planar and the feet hover.
        c.setCollisionFilterGroupMask(ground, -1, 0, 0)
        return ground

    def _add_obstacles(self, obstacles) -> tuple[int, ...]:
        """Static cylinders, `OBSTACLES_PER_BODY` to a body; the body of each obstacle."""
        pybullet = bullet.pybullet()

        c = self._client
        bodies: list[int] = []
        obstacles = list(obstacles)
        for start in range(0, len(obstacles), OBSTACLES_PER_BODY):
            chunk = obstacles[start : start + OBSTACLES_PER_BODY]
            # A zero-radius obstacle (valid in a file) still needs a shape.
            shape = c.createCollisionShapeArray(
                [pybullet.GEOM_CYLINDER] * len(chunk),
                radii=[max(r, 1e-4) for _, _, r in chunk],
                lengths=[OBSTACLE_HEIGHT] * len(chunk),
                collisionFramePositions=[(x, y, OBSTACLE_HEIGHT / 2) for x, y, _ in chunk],
            )
            # Maximal coordinates: a static btRigidBody, which a physics step skips.
            body = c.createMultiBody(0.0, shape, -1, (0.0, 0.0, 0.0), useMaximalCoordinates=True)
            bodies += [body] * len(chunk)
        return tuple(bodies)

    def _add_walls(self, boxes) -> tuple[int, ...]:
        """Static boxes ``xmin, ymin, xmax, ymax`` (scene frame), `OBSTACLES_PER_BODY` to a
        body; the body of each box."""
        pybullet = bullet.pybullet()

        c = self._client
        bodies: list[int] = []
        for start in range(0, len(boxes), OBSTACLES_PER_BODY):
            chunk = boxes[start : start + OBSTACLES_PER_BODY].tolist()
            half = [((x1 - x0) / 2, (y1 - y0) / 2, OBSTACLE_HEIGHT / 2) for x0, y0, x1, y1 in chunk]
            centres = [((x0 + x1) / 2, (y0 + y1) / 2, OBSTACLE_HEIGHT / 2) for x0, y0, x1, y1 in chunk]
            shape = c.createCollisionShapeArray(
                [pybullet.GEOM_BOX] * len(chunk), halfExtents=half, collisionFramePositions=centres
            )
            body = c.createMultiBody(0.0, shape, -1, (0.0, 0.0, 0.0), useMaximalCoordinates=True)
            bodies += [body] * len(chunk)
        return tuple(bodies)

    # ------------------------------------------------------------------ use

    @property
    def client(self):
        """The scene's `BulletClient`."""
        if self._client is None:
            raise SimError("the scene is closed")
        return self._client

    @property
    def calls(self) -> bullet.BoundCalls:
        """The client's functions with the client id bound (for the control loop)."""
        if self._client is None:
            raise SimError("the scene is closed")
        return self._calls

    def pose(self) -> Pose:
        # The hot path: read the three joint positions straight from PyBullet's tuples.
        x, y, yaw = self.calls.getJointStates(self.robot_id, self.base_joints)
        return Pose(x[0], y[0], yaw[0])

    def reset_pose(self, pose: Pose) -> None:
        """Teleport the base to `pose` at rest (also used to replay a trajectory for video)."""
        c = self.client
        for joint, value in zip(self.base_joints, (pose.x, pose.y, pose.yaw)):
            c.resetJointState(self.robot_id, joint, value, 0.0)
        self._last_drive = None

    def command(self, forward: float, turn: float, yaw: float) -> None:
        """Ask the base for `forward` speed (m/s) along heading `yaw` and `turn` rate (rad/s);
        the drives apply at most `BaseDrive`'s force and torque to get there.

        PyBullet keeps motor targets until they are changed, so targets equal to the last
        ones sent are not sent again (a turn at the rate limit, a stop)."""
        if forward == 0.0:
            target = (0.0, 0.0, turn)
        else:
            target = (forward * math.cos(yaw), forward * math.sin(yaw), turn)
        if target == self._last_drive:
            return
        f, t = self.drive_limits.max_force_n, self.drive_limits.max_torque_nm
        self.calls.setJointMotorControlArray(
            self.robot_id,
            self.base_joints,
            bullet.pybullet().VELOCITY_CONTROL,
            targetVelocities=list(target),
            forces=[f, f, t],
        )
        self._last_drive = target

    def step(self) -> None:
        self.calls.stepSimulation()

    def close(self) -> None:
        if self._client is not None:
            try:
                self._client.disconnect()
            except Exception:  # noqa: BLE001 - already gone
                pass
            self._client = None
            self._calls = None

    def __enter__(self) -> Scene:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:  # a forgotten close() must not leak the physics server
        self.close()
