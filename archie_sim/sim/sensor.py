"""A simulated 2-D range sensor (a planar lidar) on Archie's body, in PyBullet.

Each scan casts `SensorConfig.rays` rays in one horizontal plane `height_m` above the ground,
evenly over a full turn starting at the robot's heading (ray k at ``yaw + 2 pi k / rays``,
counter-clockwise), with one ``rayTestBatch`` from the sensor's pose. The sensor sits on the
base axis; its rays start just outside the robot's footprint radius and never hit the robot
itself. Ranges are measured from the base axis (metres), up to `range_m`; each hit's range gets
Gaussian noise of standard deviation `noise_m` from the sensor's own seeded generator (the same
seed and the same poses give the same scans). A ray that hits nothing has range ``inf``.

What the rays meet: the scene's obstacles (the scenario's cylinders, or a map's wall boxes) are
ray-cast in the sensor's `archie_sim.sim.sensor_world.SensorWorld`, a PyBullet client of its own
holding the same obstacles as triangle meshes (a cylinder within 0.05 mm, a box exactly; Bullet's
ray test against a mesh is several times faster than against its implicit cylinders and does
not come up short by millimetres as those do), and any other static body of the scene (anything
added to it) is ray-cast in the scene itself, with a collision mask that leaves out the robot's
links and the obstacle bodies (collision group `OBSTACLE_GROUP` while a sensor looks; their mask
is kept, so the physics is unchanged); the nearer hit counts. With ``exact_cylinders=True`` the
cylinders of a scene without a map are intersected analytically instead (numpy, exact); a map's
walls are ray-cast whatever it says.

Units: metres, radians (counter-clockwise from +x), seconds, hertz.
"""

from __future__ import annotations

import enum
import math
from dataclasses import asdict, dataclass, field, fields
from typing import NamedTuple

import numpy as np

from archie_sim.errors import SimError, suggest
from archie_sim.sim.sensor_world import SensorWorld

START_PAD_M = 1e-3
"""The rays start this far (m) outside the robot's footprint radius."""
OBSTACLE_GROUP = 1 << 10
"""The collision group bit of the scene's obstacle bodies while a sensor looks at the scene."""
STATIC_MASK = -1 ^ 2
"""PyBullet's collision mask of a static body (everything but the static filter group)."""
DYNAMIC_GROUP = 1
"""PyBullet's collision group of moving links (the robot's): the rays leave it out."""


@dataclass(frozen=True)
class SensorConfig:
    """The range sensor's parameters: `rays` per scan (over 360 degrees), `range_m` (m),
    `rate_hz` (scans per simulated second), `noise_m` (standard deviation of the Gaussian
    noise on each range, m), `height_m` (height of the scan plane above the ground, m) and
    the `seed` of the noise; `exact_cylinders`: intersect the obstacle cylinders of a scene
    without a map analytically instead of ray-casting them (see the module; a map's walls are
    always ray-cast). Invalid
    values raise `SimError` with one line."""

    rays: int = 360
    range_m: float = 4.0
    rate_hz: float = 10.0
    noise_m: float = 0.01
    height_m: float = 0.5
    seed: int = 0
    exact_cylinders: bool = False

    def __post_init__(self) -> None:
        checks = (
            (
                "rays",
                isinstance(self.rays, int) and not isinstance(self.rays, bool) and self.rays >= 1,
                "an integer, at least 1",
            ),
            ("range_m", _finite(self.range_m) and self.range_m > 0, "a positive number of metres"),
            ("rate_hz", _finite(self.rate_hz) and self.rate_hz > 0, "a positive number of hertz"),
            ("noise_m", _finite(self.noise_m) and self.noise_m >= 0, "a number of metres, not negative"),
            ("height_m", _finite(self.height_m) and self.height_m >= 0, "a number of metres, not negative"),
            (
                "seed",
                isinstance(self.seed, int) and not isinstance(self.seed, bool) and self.seed >= 0,
                "an integer >= 0",
            ),
            ("exact_cylinders", isinstance(self.exact_cylinders, bool), "true or false"),
        )
        for name, ok, what in checks:
            if not ok:
                raise SimError(f"sensor: {name}: must be {what}, got {getattr(self, name)!r}")

    def check_rate(self, control_rate_hz: float) -> None:
        """SimError when the sensor scans faster than the control loop runs."""
        if self.rate_hz > control_rate_hz + 1e-9:
            raise SimError(f"sensor: rate_hz: {self.rate_hz:g} Hz is above the control rate ({control_rate_hz:g} Hz)")

    def scan_every(self, timestep: float) -> int:
        """Control ticks between two scans (at least 1) for a tick of `timestep` seconds."""
        self.check_rate(1.0 / timestep)
        return max(1, int(round(1.0 / (self.rate_hz * timestep))))

    def to_dict(self) -> dict:
        return asdict(self)


def _finite(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


SENSOR_KEYS = tuple(f.name for f in fields(SensorConfig))


def sensor_config(overrides: dict | None = None, base: SensorConfig | None = None) -> SensorConfig:
    """`base` (default: the defaults) with `overrides` (name -> value) applied; SimError on an
    unknown key."""
    base = base or SensorConfig()
    values = base.to_dict()
    for key, value in (overrides or {}).items():
        if key not in values:
            hint = suggest(key, SENSOR_KEYS, f" (known: {', '.join(SENSOR_KEYS)})")
            raise SimError(f"sensor: {key}: unknown parameter{hint}")
        values[key] = value
    return SensorConfig(**values)


def parse_sensor_text(text: str, base: SensorConfig | None = None) -> SensorConfig:
    """``rays=180,range_m=3`` -> a `SensorConfig` (the CLI's ``--sensor``); SimError with one line
    on a malformed item, an unknown key or a bad value."""
    return sensor_config(parse_sensor_overrides(text), base)


def parse_sensor_overrides(text: str) -> dict:
    """``rays=180,range_m=3`` -> ``{"rays": 180, "range_m": 3.0}``, checked as `parse_sensor_text`
    checks it (against the defaults)."""
    overrides: dict = {}
    for item in (part.strip() for part in (text or "").split(",")):
        if not item:
            continue
        key, eq, raw = item.partition("=")
        key = key.strip()
        if not eq:
            raise SimError(f"sensor: {key}: expected key=value")
        if key not in SENSOR_KEYS:
            sensor_config({key: None})  # raises naming the known keys
        if key == "exact_cylinders":
            if raw.strip().lower() not in ("true", "false", "1", "0"):
                raise SimError(f"sensor: {key}: must be true or false, got {raw.strip()!r}")
            overrides[key] = raw.strip().lower() in ("true", "1")
        elif key in ("rays", "seed"):
            try:
                overrides[key] = int(raw)
            except ValueError:
                raise SimError(f"sensor: {key}: must be an integer, got {raw.strip()!r}") from None
        else:
            try:
                overrides[key] = float(raw)
            except ValueError:
                raise SimError(f"sensor: {key}: must be a number, got {raw.strip()!r}") from None
    sensor_config(overrides)  # every value checked now, with one line
    return overrides


KNOWN_CHOICES = ("all", "none")


def parse_known(value) -> str | float:
    """``all``, ``none`` or a fraction in [0, 1] (given as a number or its text); SimError
    with one line otherwise."""
    if isinstance(value, str):
        text = value.strip().lower()
        if text in KNOWN_CHOICES:
            return text
        try:
            value = float(text)
        except ValueError:
            raise SimError(f"known: must be all, none or a fraction in [0, 1], got {value!r}") from None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (0.0 <= float(value) <= 1.0):
        raise SimError(f"known: must be all, none or a fraction in [0, 1], got {value!r}")
    return float(value)


class OnFailure(str, enum.Enum):
    """What the robot does after a failed planning call (`archie_sim.sim.closed_loop`): walk
    on along the free part of the route it had and wait at its end, or stop where it is. The
    string values are the outward contract (the ``on_failure`` key, ``--on-failure``)."""

    WALK = "walk"
    STOP = "stop"

    def __str__(self) -> str:
        return self.value


ON_FAILURE_CHOICES = tuple(choice.value for choice in OnFailure)


def parse_on_failure(value) -> OnFailure:
    """`OnFailure` from ``walk`` or ``stop`` (any case, surrounding blanks ignored) or an
    `OnFailure`; SimError with one line otherwise."""
    if isinstance(value, str) and value.strip().lower() in ON_FAILURE_CHOICES:
        return OnFailure(value.strip().lower())
    raise SimError(f"on_failure: must be {' or '.join(ON_FAILURE_CHOICES)}, got {value!r}")


@dataclass(frozen=True)
class Sensing:
    """How a closed-loop run senses: the sensor's parameters, what is `known` at the start
    (``all``, ``none`` or the fraction of obstacles, chosen with the sensor's seed) and what
    the robot does after a failed planning call, `on_failure` (``walk``, the default: on along
    the free part of its route, then wait; ``stop``: stop where it is; in both it retries at
    every scan, see `archie_sim.sim.closed_loop`)."""

    sensor: SensorConfig = field(default_factory=SensorConfig)
    known: str | float = "none"
    on_failure: OnFailure = OnFailure.WALK

    def __post_init__(self) -> None:
        object.__setattr__(self, "known", parse_known(self.known))
        object.__setattr__(self, "on_failure", parse_on_failure(self.on_failure))

    def to_dict(self) -> dict:
        return {**self.sensor.to_dict(), "known": self.known, "on_failure": self.on_failure.value}

    def known_indices(self, n: int) -> np.ndarray:
        """Indices (sorted) of the obstacles known at the start, out of `n`."""
        if self.known == "all":
            return np.arange(n)
        if self.known == "none" or n == 0:
            return np.zeros(0, dtype=int)
        k = int(round(float(self.known) * n))
        order = np.random.default_rng(self.sensor.seed).permutation(n)
        return np.sort(order[:k])


class Scan(NamedTuple):
    """One scan: simulated time `t` (s), the sensor's pose ``x, y, yaw`` (m, rad), the ray
    `angles` (``(rays,)``, world frame, rad) and their `ranges` (``(rays,)``, m from the base
    axis, ``inf`` where nothing was hit)."""

    t: float
    x: float
    y: float
    yaw: float
    angles: np.ndarray
    ranges: np.ndarray

    def hits(self) -> np.ndarray:
        """``(H, 2)`` world points of the rays that hit something, in ray order."""
        ok = np.isfinite(self.ranges)
        r, a = self.ranges[ok], self.angles[ok]
        return np.column_stack([self.x + r * np.cos(a), self.y + r * np.sin(a)])


class RangeSensor:
    """The sensor on one `archie_sim.sim.scene.Scene`'s robot. It owns a `SensorWorld` (unless
    its cylinders are intersected analytically): use as a context manager or call `close()`."""

    def __init__(self, scene, config: SensorConfig = SensorConfig()) -> None:
        from archie_sim.sim.scene import OBSTACLE_HEIGHT

        config.check_rate(1.0 / scene.timestep)
        self.config = config
        self._calls = scene.calls
        self.robot_id = scene.robot_id
        self.start_m = scene.footprint_radius + START_PAD_M
        if self.start_m >= config.range_m:
            raise SimError(
                f"sensor: range_m: {config.range_m:g} m does not reach past the robot's body ({self.start_m:g} m)"
            )
        self._rng = np.random.default_rng(config.seed)
        self._offsets = 2.0 * math.pi * np.arange(config.rays) / config.rays
        # The scene's other static bodies: cast in the scene, the robot and the obstacles left out.
        self._mask = -1 ^ DYNAMIC_GROUP ^ OBSTACLE_GROUP  # the scene's only moving body is the robot
        for body in sorted(set(scene.obstacle_ids)):
            scene.calls.setCollisionFilterGroupMask(body, -1, OBSTACLE_GROUP, STATIC_MASK)
        self._skip = {scene.robot_id, *scene.obstacle_ids}
        if scene.ground_id is not None:
            self._skip.add(scene.ground_id)  # it collides with nothing, rays included
        self._n_bodies = -1
        self._cast = True
        self._cylinders = np.zeros((0, 3))
        self._world: SensorWorld | None = None
        if config.exact_cylinders and scene.walls is None:
            if len(scene.obstacle_ids) and 0.0 <= config.height_m <= OBSTACLE_HEIGHT:  # the plane cuts them
                cylinders = np.array(scene.scenario.obstacles, dtype=float).reshape(-1, 3)
                cylinders[:, 2] = np.maximum(cylinders[:, 2], 1e-4)  # as the scene builds them
                self._cylinders = cylinders
        elif len(scene.obstacle_ids):
            self._world = SensorWorld.of_scene(scene)
        self.exact_ranges = np.zeros(0)
        """The ranges of the last scan before the noise (``inf`` where nothing was hit)."""

    def scan(self, t: float, x: float, y: float, yaw: float) -> Scan:
        """Cast the rays from the base axis at ``(x, y)`` with heading `yaw`."""
        cfg = self.config
        angles = yaw + self._offsets
        c, s = np.cos(angles), np.sin(angles)
        h = cfg.height_m
        starts = np.column_stack([x + self.start_m * c, y + self.start_m * s, np.full(len(c), h)])
        ends = np.column_stack([x + cfg.range_m * c, y + cfg.range_m * s, np.full(len(c), h)])
        span = cfg.range_m - self.start_m
        ranges = np.full(len(angles), np.inf)
        if self._world is not None:  # only the rays that can meet an obstacle; inf stays inf
            rays = self._world.fan_rays(x, y, yaw, cfg.rays, cfg.range_m)
            ranges[rays] = self.start_m + self._world.cast(starts[rays], ends[rays]) * span
        if self._must_cast():
            raw = self._calls.rayTestBatch(starts.tolist(), ends.tolist(), numThreads=1, collisionFilterMask=self._mask)
            robot = self.robot_id
            for k, hit in enumerate(raw):
                if hit[0] >= 0 and hit[0] != robot:
                    ranges[k] = min(ranges[k], self.start_m + hit[2] * span)
        if len(self._cylinders):
            np.minimum(ranges, self._cylinder_ranges(x, y, c, s), out=ranges)
        self.exact_ranges = ranges.copy()
        hit = np.isfinite(ranges)
        if cfg.noise_m > 0:
            noise = self._rng.normal(0.0, cfg.noise_m, len(angles))  # one draw per ray: the stream
            ranges[hit] += noise[hit]  # stays aligned whatever is hit
        return Scan(float(t), float(x), float(y), float(yaw), angles, ranges)

    def _must_cast(self) -> bool:
        """Whether the scene holds static bodies besides the robot, the ground and the
        obstacles (which the sensor world or the analytic cylinders stand for)."""
        n = self._calls.getNumBodies()
        if n != self._n_bodies:  # bodies were added or removed: look again
            ids = {self._calls.getBodyUniqueId(i) for i in range(n)}
            self._cast = bool(ids - self._skip)
            self._n_bodies = n
        return self._cast

    def close(self) -> None:
        """Close the sensor world's PyBullet client (the scene stays open)."""
        if self._world is not None:
            self._world.close()
            self._world = None

    def __enter__(self) -> RangeSensor:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _cylinder_ranges(self, x: float, y: float, c: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Exact range along each ray (unit direction ``(c, s)``) to the nearest obstacle
        cylinder entered between the ray's start and its end; inf where none."""
        cyl = self._cylinders
        px, py = cyl[:, 0] - x, cyl[:, 1] - y
        near = np.hypot(px, py) - cyl[:, 2] <= self.config.range_m
        out = np.full(len(c), np.inf)
        if not near.any():
            return out
        px, py, r = px[near], py[near], cyl[near, 2]
        along = c[:, None] * px[None, :] + s[:, None] * py[None, :]
        across2 = (px * px + py * py)[None, :] - along * along
        inside = r[None, :] ** 2 - across2
        with np.errstate(invalid="ignore"):
            t = along - np.sqrt(np.where(inside > 0.0, inside, np.nan))
        t = np.where((inside > 0.0) & (t >= self.start_m) & (t <= self.config.range_m), t, np.inf)
        return t.min(axis=1)


__all__ = [
    "ON_FAILURE_CHOICES",
    "SENSOR_KEYS",
    "OnFailure",
    "RangeSensor",
    "Scan",
    "Sensing",
    "SensorConfig",
    "parse_known",
    "parse_on_failure",
    "parse_sensor_overrides",
    "parse_sensor_text",
    "sensing_from_dict",
    "sensing_overrides",
    "sensor_config",
]


def sensing_overrides(sensor_text: str | None, known: str | None, on_failure: str | None = None) -> dict:
    """The CLI's ``--sensor TEXT``, ``--known VALUE`` and ``--on-failure RULE`` as overrides
    of a scenario's block (an option not given is no override)."""
    overrides = parse_sensor_overrides(sensor_text or "")
    if known is not None:
        overrides["known"] = parse_known(known)
    if on_failure is not None:
        overrides["on_failure"] = parse_on_failure(on_failure)
    return overrides


def sensing_from_dict(data: dict, base: Sensing | None = None) -> Sensing:
    """A `Sensing` from a mapping of sensor keys, ``known`` and ``on_failure`` (a scenario's
    ``sensing:`` block), over `base`; SimError ``sensor: KEY: what`` (or ``known: what``,
    ``on_failure: what``) on a bad one."""
    base = base or Sensing()
    data = dict(data or {})
    known = data.pop("known", base.known)
    on_failure = data.pop("on_failure", base.on_failure)
    return Sensing(
        sensor=sensor_config(data, base.sensor), known=parse_known(known), on_failure=parse_on_failure(on_failure)
    )
