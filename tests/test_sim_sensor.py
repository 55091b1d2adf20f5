"""The range sensor against analytic ranges, and its configuration's validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from archie_sim.errors import SimError
from archie_sim.scenario import Scenario
from archie_sim.sim import bullet
from archie_sim.sim.scene import Scene
from archie_sim.sim.sensor import RangeSensor, SensorConfig, parse_sensor_text

CYLINDER_TOL = 1e-4  # a ray-cast cylinder (a polygon within MESH_TOL_M): where the ray meets it steeply
GRAZING_TOL = 5e-3  # within a few mm where it grazes it (the outer fifth of the silhouette)


def _scene(obstacles):
    return Scene(Scenario(name="s", start=(0.0, 0.0), goal=(9.0, 9.0), obstacles=tuple(obstacles)), visuals=False)


def _cylinder_ranges(angles, x, y, cx, cy, r):
    """Distance along each ray from (x, y) to the circle (cx, cy, r); inf where it misses."""
    out = np.full(len(angles), np.inf)
    for k, a in enumerate(angles):
        ux, uy = math.cos(a), math.sin(a)
        px, py = cx - x, cy - y
        along = px * ux + py * uy
        across2 = px * px + py * py - along * along
        if along > 0 and across2 < r * r:
            out[k] = along - math.sqrt(r * r - across2)
    return out


@pytest.mark.parametrize("exact", [True, False])
@pytest.mark.parametrize("pose", [(0.0, 0.0, 0.0), (0.4, -0.7, 1.1), (-1.0, 0.5, -2.5)])
def test_cylinder_ranges_are_analytic(pose, exact):
    x, y, yaw = pose
    cx, cy, r = 2.0, 0.3, 0.5
    with _scene([(cx, cy, r)]) as scene:
        scene.reset_pose(scene.pose()._replace(x=x, y=y, yaw=yaw))
        scan = RangeSensor(scene, SensorConfig(noise_m=0.0, exact_cylinders=exact)).scan(0.0, x, y, yaw)
    expected = _cylinder_ranges(scan.angles, x, y, cx, cy, r)
    if exact:  # intersected analytically: the same arithmetic to rounding
        assert np.array_equal(np.isfinite(scan.ranges), np.isfinite(expected))
        assert np.allclose(scan.ranges[np.isfinite(expected)], expected[np.isfinite(expected)], atol=1e-9)
    # Rays that graze the silhouette may fall either way: compare where both agree by a margin.
    sure = np.isfinite(expected) | ~np.isfinite(scan.ranges)
    hit = np.isfinite(expected) & np.isfinite(scan.ranges)
    assert hit.sum() >= 10
    error = np.abs(scan.ranges[hit] - expected[hit])
    across = np.abs(np.sin(scan.angles[hit] - math.atan2(cy - y, cx - x))) * math.hypot(cx - x, cy - y)
    assert np.all(error[across < 0.8 * r] <= CYLINDER_TOL)
    assert np.all(error <= GRAZING_TOL)
    grazing = np.isfinite(scan.ranges) & ~np.isfinite(expected)
    assert grazing.sum() <= 2 and sure.sum() >= len(expected) - 2
    assert scan.angles[0] == pytest.approx(yaw)  # ray 0 along the heading, then counter-clockwise
    assert scan.angles[90] - scan.angles[0] == pytest.approx(math.pi / 2)


def test_wall_ranges_are_analytic():
    """A box wall whose face is the line y = 1.5: range = 1.5 / sin(angle) for rays that reach it."""
    with _scene([]) as scene:
        pb = bullet.pybullet()
        shape = scene.client.createCollisionShape(pb.GEOM_BOX, halfExtents=(3.0, 0.1, 0.5))
        scene.client.createMultiBody(0.0, shape, -1, (0.0, 1.6, 0.5))
        scan = RangeSensor(scene, SensorConfig(noise_m=0.0)).scan(0.0, 0.0, 0.0, 0.0)
    a = scan.angles
    s = np.sin(a)
    with np.errstate(divide="ignore"):
        expected = np.where(s > 0, 1.5 / s, np.inf)
    # the wall ends at x = +-3: rays beyond it (or past 4 m) miss
    x_hit = expected * np.cos(a)
    expected[(np.abs(x_hit) > 3.0) | (expected > 4.0)] = np.inf
    clear = np.abs(np.abs(x_hit) - 3.0) > 0.05
    clear &= ~(np.isfinite(expected) & (np.abs(expected - 4.0) < 0.05))
    assert np.array_equal(np.isfinite(scan.ranges[clear]), np.isfinite(expected[clear]))
    both = clear & np.isfinite(expected)
    assert both.sum() >= 60
    assert np.max(np.abs(scan.ranges[both] - expected[both])) <= 1e-4


def test_analytic_and_ray_cast_cylinders_agree_on_a_mixed_scene():
    """Cylinders and a box wall added to the scene: the analytic cylinders plus rayTestBatch for
    the wall give what rayTestBatch alone gives (the wall cast in the scene, the cylinders in the
    sensor world), the wall's hits included."""
    obstacles = [(1.5, 0.0, 0.3), (-1.0, 1.2, 0.4), (0.3, -2.0, 0.5), (1.6, 0.5, 0.3)]
    with _scene(obstacles) as scene:
        pb = bullet.pybullet()
        shape = scene.client.createCollisionShape(pb.GEOM_BOX, halfExtents=(0.1, 3.0, 0.5))
        scene.client.createMultiBody(0.0, shape, -1, (-2.5, 0.0, 0.5))
        exact = RangeSensor(scene, SensorConfig(noise_m=0.0)).scan(0.0, 0.0, 0.0, 0.2)
        plain = RangeSensor(scene, SensorConfig(noise_m=0.0, exact_cylinders=False)).scan(0.0, 0.0, 0.0, 0.2)
    both = np.isfinite(exact.ranges) & np.isfinite(plain.ranges)
    assert (np.isfinite(exact.ranges) != np.isfinite(plain.ranges)).sum() <= 4  # silhouette rays
    assert both.sum() > 150
    assert np.max(np.abs(exact.ranges[both] - plain.ranges[both])) <= GRAZING_TOL
    wall = np.abs(np.cos(exact.angles)) > 0.9  # rays towards -x beyond the cylinders see the wall
    assert np.any(np.abs(exact.ranges[wall & both] - 2.4 / np.abs(np.cos(exact.angles[wall & both]))) < 1e-4)


def test_robot_itself_is_not_seen():
    with _scene([]) as scene:
        scan = RangeSensor(scene, SensorConfig(height_m=0.8)).scan(0.0, 0.0, 0.0, 0.0)  # hip height: the pelvis
    assert not np.isfinite(scan.ranges).any()


def test_noise_is_seeded_and_gaussian():
    with _scene([(3.0, 0.0, 0.9)]) as scene:
        a = RangeSensor(scene, SensorConfig(noise_m=0.01, seed=7)).scan(0.0, 0.0, 0.0, 0.0)
        b = RangeSensor(scene, SensorConfig(noise_m=0.01, seed=7)).scan(0.0, 0.0, 0.0, 0.0)
        c = RangeSensor(scene, SensorConfig(noise_m=0.01, seed=8)).scan(0.0, 0.0, 0.0, 0.0)
        exact = RangeSensor(scene, SensorConfig(noise_m=0.0)).scan(0.0, 0.0, 0.0, 0.0)
        noisy = RangeSensor(scene, SensorConfig(noise_m=0.01, seed=7))
        d = noisy.scan(0.0, 0.0, 0.0, 0.0)
    assert np.array_equal(a.ranges, b.ranges)
    assert np.array_equal(noisy.exact_ranges, exact.ranges) and np.array_equal(d.ranges, a.ranges)
    hit = np.isfinite(exact.ranges)
    assert not np.array_equal(a.ranges[hit], c.ranges[hit])
    error = a.ranges[hit] - exact.ranges[hit]
    assert 0.005 < float(np.std(error)) < 0.02


@pytest.mark.parametrize(
    "text, message",
    [
        ("rays=0", "sensor: rays: must be an integer, at least 1"),
        ("range_m=0", "sensor: range_m: must be a positive number"),
        ("range_m=-1", "sensor: range_m: must be a positive number"),
        ("rate_hz=0", "sensor: rate_hz: must be a positive number"),
        ("noise_m=-0.1", "sensor: noise_m: must be a number of metres, not negative"),
        ("rays=2.5", "sensor: rays: must be an integer"),
        ("colour=red", "sensor: colour: unknown parameter"),
        ("rays", "sensor: rays: expected key=value"),
    ],
)
def test_bad_sensor_parameters_are_one_line_errors(text, message):
    with pytest.raises(SimError) as info:
        parse_sensor_text(text)
    assert str(info.value).startswith(message)
    assert "\n" not in str(info.value)


def test_rate_above_the_control_rate_is_refused():
    config = SensorConfig(rate_hz=61.0)
    with pytest.raises(SimError, match=r"sensor: rate_hz: 61 Hz is above the control rate \(60 Hz\)"):
        config.scan_every(1.0 / 60.0)
    assert SensorConfig(rate_hz=60.0).scan_every(1.0 / 60.0) == 1
    assert SensorConfig().scan_every(1.0 / 60.0) == 6
