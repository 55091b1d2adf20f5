"""A simulated 2-D range sensor (a planar lidar) on Archie's body, in PyBullet.

Each scan casts `SensorConfig.rays` rays in one horizontal plane `height_m` above the ground,
evenly over a full turn starting at the robot's heading (ray k at ``yaw + 2 pi k / rays``,
counter-clockwise), with one ``rayTestBatch`` from the sensor's pose. The sensor sits on the
base axis; its rays start just outside the robot's footprint radius, so they never hit the
robot itself (and a hit on the robot, should one happen, is dropped as well). A ray sees
whatever static body the scene holds, whatever its shape. Ranges are measured from the base
axis (metres), up to `range_m`; each hit's range gets Gaussian noise of standard deviation
`noise_m` from the sensor's own seeded generator (the same seed and the same poses give the
same scans). A ray that hits nothing has range ``inf``.

Units: metres, radians (counter-clockwise from +x), seconds, hertz.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import NamedTuple

import numpy as np

from archie_sim.errors import SimError, suggest

START_PAD_M = 1e-3
"""The rays start this far (m) outside the robot's footprint radius."""


@dataclass(frozen=True)
class SensorConfig:
    """The range sensor's parameters: `rays` per scan (over 360 degrees), `range_m` (m),
    `rate_hz` (scans per simulated second), `noise_m` (standard deviation of the Gaussian
    noise on each range, m), `height_m` (height of the scan plane above the ground, m) and
    the `seed` of the noise. Invalid values raise `SimError` with one line."""

    rays: int = 360
    range_m: float = 4.0
    rate_hz: float = 10.0
    noise_m: float = 0.01
    height_m: float = 0.5
    seed: int = 0

    def __post_init__(self) -> None:
        checks = (
            ("rays", isinstance(self.rays, int) and not isinstance(self.rays, bool) and self.rays >= 1, "at least 1"),
            ("range_m", _finite(self.range_m) and self.range_m > 0, "a positive number of metres"),
            ("rate_hz", _finite(self.rate_hz) and self.rate_hz > 0, "a positive number of hertz"),
            ("noise_m", _finite(self.noise_m) and self.noise_m >= 0, "a number of metres, not negative"),
            ("height_m", _finite(self.height_m) and self.height_m >= 0, "a number of metres, not negative"),
            ("seed", isinstance(self.seed, int) and not isinstance(self.seed, bool) and self.seed >= 0, "an integer >= 0"),
        )
        for name, ok, what in checks:
            if not ok:
                raise SimError(f"sensor: {name}: must be {what}, got {getattr(self, name)!r}")

    def check_rate(self, control_rate_hz: float) -> None:
        """SimError when the sensor scans faster than the control loop runs."""
        if self.rate_hz > control_rate_hz + 1e-9:
            raise SimError(
                f"sensor: rate_hz: {self.rate_hz:g} Hz is above the control rate ({control_rate_hz:g} Hz)"
            )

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
    overrides: dict = {}
    for item in (part.strip() for part in (text or "").split(",")):
        if not item:
            continue
        key, eq, raw = item.partition("=")
        key = key.strip()
        if not eq:
            raise SimError(f"sensor: {key}: expected key=value")
        if key not in SENSOR_KEYS:
            sensor_config({key: None}, base)  # raises naming the known keys
        if key in ("rays", "seed"):
            try:
                overrides[key] = int(raw)
            except ValueError:
                raise SimError(f"sensor: {key}: must be an integer, got {raw.strip()!r}") from None
        else:
            try:
                overrides[key] = float(raw)
            except ValueError:
                raise SimError(f"sensor: {key}: must be a number, got {raw.strip()!r}") from None
    return sensor_config(overrides, base)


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
    """The sensor on one `archie_sim.sim.scene.Scene`'s robot."""

    def __init__(self, scene, config: SensorConfig = SensorConfig()) -> None:
        config.check_rate(1.0 / scene.timestep)
        self.config = config
        self._ray_batch = scene.calls.rayTestBatch
        self.robot_id = scene.robot_id
        self.start_m = scene.footprint_radius + START_PAD_M
        if self.start_m >= config.range_m:
            raise SimError(
                f"sensor: range_m: {config.range_m:g} m does not reach past the robot's body ({self.start_m:g} m)"
            )
        self._rng = np.random.default_rng(config.seed)
        self._offsets = 2.0 * math.pi * np.arange(config.rays) / config.rays

    def scan(self, t: float, x: float, y: float, yaw: float) -> Scan:
        """Cast the rays from the base axis at ``(x, y)`` with heading `yaw`."""
        cfg = self.config
        angles = yaw + self._offsets
        c, s = np.cos(angles), np.sin(angles)
        h = cfg.height_m
        starts = np.column_stack([x + self.start_m * c, y + self.start_m * s, np.full(len(c), h)])
        ends = np.column_stack([x + cfg.range_m * c, y + cfg.range_m * s, np.full(len(c), h)])
        raw = self._ray_batch(starts.tolist(), ends.tolist(), numThreads=1)
        span = cfg.range_m - self.start_m
        ranges = np.full(len(angles), np.inf)
        robot = self.robot_id
        for k, hit in enumerate(raw):
            if hit[0] >= 0 and hit[0] != robot:
                ranges[k] = self.start_m + hit[2] * span
        hit = np.isfinite(ranges)
        if cfg.noise_m > 0:
            noise = self._rng.normal(0.0, cfg.noise_m, len(angles))  # one draw per ray: the stream
            ranges[hit] += noise[hit]  # stays aligned whatever is hit
        return Scan(float(t), float(x), float(y), float(yaw), angles, ranges)
