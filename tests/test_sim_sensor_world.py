"""The sensor's world: obstacles as triangle meshes, against the circles and boxes they stand for
and against Bullet's own ray test on the scene's implicit shapes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from archie_sim.scenario import Scenario
from archie_sim.sim import sensor_world
from archie_sim.sim.scene import OBSTACLE_HEIGHT, Scene
from archie_sim.sim.sensor_world import MESH_TOL_M, SensorWorld, box_outline, cylinder_outline, polygon_sides

STEEP_TOL = MESH_TOL_M / 0.6 + 1e-6  # a ray meeting the circle where |across| < 0.8 r
GRAZING_TOL = 5e-3  # Bullet's implicit cylinders against the exact circle, where a ray grazes one


@settings(max_examples=200, deadline=None)
@given(r=st.floats(1e-3, 20.0), x=st.floats(-50, 50), y=st.floats(-50, 50))
def test_a_cylinder_outline_lies_within_the_tolerance_of_its_circle(r, x, y):
    outline = cylinder_outline(x, y, r)
    n = len(outline)
    assert n == polygon_sides(r)
    mids = (outline + np.roll(outline, -1, axis=0)) / 2
    for points in (outline, mids):
        d = np.hypot(points[:, 0] - x, points[:, 1] - y) - r
        assert np.all(np.abs(d) <= MESH_TOL_M + 1e-12 * (1 + abs(x) + abs(y)))
    e1, e2 = np.roll(outline, -1, axis=0) - outline, np.roll(outline, -2, axis=0) - outline
    turn = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    assert np.all(turn > 0)  # convex, counter-clockwise


def _rays(x, y, n, start=0.3, reach=4.0, h=0.5):
    a = 2 * math.pi * np.arange(n) / n
    c, s = np.cos(a), np.sin(a)
    starts = np.column_stack([x + start * c, y + start * s, np.full(n, h)])
    ends = np.column_stack([x + reach * c, y + reach * s, np.full(n, h)])
    return a, starts, ends


def _circle_fractions(starts, ends, circles):
    """Exact fraction along each ray to the nearest circle entered from outside; inf if none."""
    d = ends[:, :2] - starts[:, :2]
    out = np.full(len(starts), np.inf)
    for cx, cy, r in circles:
        p = starts[:, :2] - (cx, cy)
        a = (d * d).sum(axis=1)
        b = 2 * (p * d).sum(axis=1)
        c = (p * p).sum(axis=1) - r * r
        disc = b * b - 4 * a * c
        ok = (disc > 0) & (c > 0)
        t = np.where(ok, (-b - np.sqrt(np.where(ok, disc, 0.0))) / (2 * a), np.inf)
        t = np.where((t >= 0) & (t <= 1), t, np.inf)
        out = np.minimum(out, t)
    return out


def _across(starts, ends, circles, hit):
    """For each ray, |distance| from the centre of the circle it hits to the ray's line, over r."""
    d = ends[:, :2] - starts[:, :2]
    u = d / np.hypot(d[:, 0], d[:, 1])[:, None]
    best = np.full(len(starts), np.inf)
    rel = np.full(len(starts), np.inf)
    for cx, cy, r in circles:
        p = np.array([cx, cy]) - starts[:, :2]
        along = (p * u).sum(axis=1)
        across = np.abs(p[:, 0] * u[:, 1] - p[:, 1] * u[:, 0])
        near = (across < r) & (along > 0) & (along < best)
        best = np.where(near, along, best)
        rel = np.where(near, across / r, rel)
    return rel[hit]


@pytest.mark.parametrize("per_body", [sensor_world.MAX_VERTICES_PER_BODY, 1000])
def test_mesh_cylinders_give_the_circles_ranges(monkeypatch, per_body):
    """300 random cylinders (with 1 000 vertices a body: several bodies) from 20 random poses."""
    monkeypatch.setattr(sensor_world, "MAX_VERTICES_PER_BODY", per_body)
    rng = np.random.default_rng(5)
    circles = np.column_stack([rng.uniform(0, 30, 300), rng.uniform(0, 30, 300), rng.uniform(0.05, 0.8, 300)])
    outlines = [cylinder_outline(*c) for c in circles]
    hits = 0
    with SensorWorld(outlines, OBSTACLE_HEIGHT) as world:
        assert len(world.bodies) > (50 if per_body == 1000 else 0)
        for _ in range(20):
            x, y = rng.uniform(2, 28, 2)
            if np.any(np.hypot(circles[:, 0] - x, circles[:, 1] - y) < circles[:, 2] + 0.35):
                continue
            _, starts, ends = _rays(x, y, 720)
            got = world.cast(starts, ends)
            want = _circle_fractions(starts, ends, circles)
            span = 3.7
            both = np.isfinite(got) & np.isfinite(want)
            assert (np.isfinite(got) != np.isfinite(want)).sum() <= 4  # silhouette rays
            steep = _across(starts, ends, circles, both) < 0.8
            err = np.abs(got[both] - want[both]) * span
            assert np.all(err[steep] <= STEEP_TOL)
            assert np.all(err <= GRAZING_TOL)
            hits += int(both.sum())
    assert hits > 1000


def test_mesh_boxes_give_the_boxes_ranges():
    """Wall boxes: a box is its own four faces, so the ranges are exact (to float rounding)."""
    boxes = np.array([(1.0, -2.0, 1.2, 2.0), (-3.0, 1.5, 3.0, 1.7), (-2.2, -1.0, -1.9, 0.5)])
    with SensorWorld([box_outline(*b) for b in boxes], OBSTACLE_HEIGHT) as world:
        a, starts, ends = _rays(0.0, 0.0, 360)
        got = world.cast(starts, ends) * 3.7 + 0.3
    want = np.full(len(a), np.inf)
    c, s = np.cos(a), np.sin(a)
    for x0, y0, x1, y1 in boxes:  # slab intersection
        with np.errstate(divide="ignore", invalid="ignore"):
            tx = np.sort(np.stack([(x0 - 0) / c, (x1 - 0) / c]), axis=0)
            ty = np.sort(np.stack([(y0 - 0) / s, (y1 - 0) / s]), axis=0)
        t_in = np.maximum(tx[0], ty[0])
        t_out = np.minimum(tx[1], ty[1])
        ok = (t_in <= t_out) & (t_in >= 0.3) & (t_in <= 4.0)
        want = np.where(ok, np.minimum(want, t_in), want)
    edge = np.zeros(len(a), dtype=bool)
    for x0, y0, x1, y1 in boxes:  # rays through a corner may fall either way
        for cx, cy in ((x0, y0), (x1, y0), (x1, y1), (x0, y1)):
            edge |= np.abs(np.angle(np.exp(1j * (a - math.atan2(cy, cx))))) < 0.01
    assert np.array_equal(np.isfinite(got[~edge]), np.isfinite(want[~edge]))
    both = ~edge & np.isfinite(want)
    assert both.sum() > 100
    assert np.max(np.abs(got[both] - want[both])) <= 1e-5


def test_the_sensor_world_agrees_with_bullets_ray_test_on_the_scene():
    """The scene's implicit cylinders, ray-cast by Bullet in the scene itself (an independent
    method, short by a few mm), see what the sensor world sees."""
    rng = np.random.default_rng(9)
    obstacles = tuple(
        (float(x), float(y), float(r)) for x, y, r in zip(*rng.uniform(-4, 4, (2, 40)), rng.uniform(0.1, 0.5, 40))
    )
    with Scene(Scenario(name="s", start=(0.0, 0.0), goal=(9.0, 9.0), obstacles=obstacles), visuals=False) as scene:
        robot = scene.robot_id
        with SensorWorld.of_scene(scene) as world:
            checked = 0
            for x, y in rng.uniform(-3, 3, (10, 2)):
                if any(math.hypot(ox - x, oy - y) < r + 0.35 for ox, oy, r in obstacles):
                    continue
                _, starts, ends = _rays(x, y, 360)
                got = world.cast(starts, ends)
                raw = scene.calls.rayTestBatch(starts.tolist(), ends.tolist(), numThreads=1)
                bullet = np.array([h[2] if h[0] >= 0 and h[0] != robot else np.inf for h in raw])
                both = np.isfinite(got) & np.isfinite(bullet)
                gap = np.full(len(got), np.inf)
                gap[both] = np.abs(got[both] - bullet[both]) * 3.7
                agree = gap <= GRAZING_TOL
                # silhouette rays: one method grazes a cylinder the other passes (to a farther one
                # or to none); every cylinder in sight has two silhouette edges
                seen = (np.isfinite(got) | np.isfinite(bullet)).sum()
                assert seen - agree.sum() <= 0.05 * seen
                checked += int(agree.sum())
    assert checked > 300


@pytest.fixture(scope="module")
def cylinders_and_boxes():
    """A sensor world of 40 cylinders and 20 boxes scattered over 20 x 20 m."""
    rng = np.random.default_rng(21)
    outlines = [cylinder_outline(*rng.uniform(0.0, 20.0, 2), rng.uniform(0.05, 1.0)) for _ in range(40)]
    for _ in range(20):
        x0, y0 = rng.uniform(0.0, 20.0, 2)
        outlines.append(box_outline(x0, y0, x0 + rng.uniform(0.05, 3.0), y0 + rng.uniform(0.05, 3.0)))
    with SensorWorld(outlines, OBSTACLE_HEIGHT) as world:
        yield world


@settings(max_examples=150, deadline=None)
@given(
    x=st.floats(-3.0, 23.0),
    y=st.floats(-3.0, 23.0),
    yaw=st.floats(-10.0, 10.0),
    rays=st.sampled_from([1, 7, 90, 360, 1000]),
    reach=st.floats(0.3, 12.0),
)
def test_the_fan_rays_are_every_ray_that_meets_an_obstacle(cylinders_and_boxes, x, y, yaw, rays, reach):
    """Casting only `SensorWorld.fan_rays` gives the ranges casting every ray of the fan gives
    (a ray left out meets nothing), and leaves some out where obstacles are sparse."""
    world = cylinders_and_boxes
    angles = yaw + 2.0 * math.pi * np.arange(rays) / rays
    c, s = np.cos(angles), np.sin(angles)
    starts = np.column_stack([x + 0.2 * c, y + 0.2 * s, np.full(rays, 0.5)])
    ends = np.column_stack([x + reach * c, y + reach * s, np.full(rays, 0.5)])
    every = world.cast(starts, ends)
    chosen = world.fan_rays(x, y, yaw, rays, reach)
    assert np.all(np.diff(chosen) > 0)
    some = np.full(rays, np.inf)
    some[chosen] = world.cast(starts[chosen], ends[chosen])
    assert np.array_equal(every, some)


def test_the_fan_rays_leave_out_directions_with_nothing_in_reach(cylinders_and_boxes):
    world = cylinders_and_boxes
    assert len(world.fan_rays(10.0, 10.0, 0.0, 360, 4.0)) < 360
    assert len(world.fan_rays(-30.0, -30.0, 0.0, 360, 4.0)) == 0  # everything out of reach
