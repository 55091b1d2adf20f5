"""Closed-loop runs on map scenarios: the sensor sees the map's real walls (not its circle
model), the run is walked in the open-loop run's frame against those walls, and the map is
scored against them."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_sim_walls import wall_scenario

from archie_sim.sim.closed_loop import simulate_closed_loop
from archie_sim.sim.map_truth import seen_points, wall_map_error, wall_pieces
from archie_sim.sim.scene import Pose, Scene
from archie_sim.sim.sensor import RangeSensor, Sensing, SensorConfig
from archie_sim.sim.walls import box_gaps
from planner.registry import parse_config

EXACT = Sensing(SensorConfig(noise_m=0.0))
FAR = (1e6, -2e6)


def _box_ranges(boxes, x, y, angles, start, stop):
    """Distance along each ray from (x, y) to the nearest box entered between `start` and
    `stop` (slab method); inf where none."""
    c, s = np.cos(angles)[:, None], np.sin(angles)[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        tx0, tx1 = (boxes[None, :, 0] - x) / c, (boxes[None, :, 2] - x) / c
        ty0, ty1 = (boxes[None, :, 1] - y) / s, (boxes[None, :, 3] - y) / s
    enter = np.maximum(np.minimum(tx0, tx1), np.minimum(ty0, ty1))
    leave = np.minimum(np.maximum(tx0, tx1), np.maximum(ty0, ty1))
    t = np.where((enter <= leave) & (enter >= start) & (enter <= stop), enter, np.inf)
    return t.min(axis=1)


@pytest.mark.sim
@pytest.mark.parametrize("exact", [True, False])
def test_the_sensor_on_a_map_scene_sees_the_walls_at_their_analytic_distance(tmp_path, exact):
    """The room's wall across x = 2.45 .. 2.55 (y from 0 to 2 m) 0.45 m ahead of the robot,
    the room's walls round it: every ray's range is the ray's distance to the wall boxes (not
    to the circle model, which bulges up to 0.1 m in front of them)."""
    scenario = wall_scenario(tmp_path, circles=True)
    x, y, yaw = 2.0, 0.8, 0.0
    with Scene(scenario, visuals=False) as scene:
        scene.reset_pose(Pose(x, y, yaw))
        sensor = RangeSensor(scene, SensorConfig(noise_m=0.0, exact_cylinders=exact))
        scan = sensor.scan(0.0, x, y, yaw)
        walls = np.array(scene.walls)
    assert scan.ranges[0] == pytest.approx(0.45, abs=1e-4)  # straight at the wall's face
    expected = _box_ranges(walls, x, y, scan.angles, sensor.start_m, 4.0)
    hits = np.column_stack([x + expected * np.cos(scan.angles), y + expected * np.sin(scan.angles)])
    corners = np.vstack([walls[:, [0, 1]], walls[:, [0, 3]], walls[:, [2, 1]], walls[:, [2, 3]]])
    near_corner = np.array([np.hypot(*(corners - p).T).min() < 0.01 if np.isfinite(p).all() else False for p in hits])
    clear = ~near_corner & ~(np.abs(expected - 4.0) < 0.01)
    assert clear.sum() >= 340
    assert np.array_equal(np.isfinite(scan.ranges[clear]), np.isfinite(expected[clear]))
    both = clear & np.isfinite(expected)
    assert both.sum() >= 300
    assert np.max(np.abs(scan.ranges[both] - expected[both])) <= 1e-4


def _run(tmp_path, origin, circles=False, sensing=EXACT):
    scenario = wall_scenario(tmp_path, circles=circles, origin=origin)
    return scenario, simulate_closed_loop(scenario, parse_config("bintree-plus").make(), sensing)


@pytest.mark.sim
def test_a_closed_loop_run_on_a_small_map_reaches_the_goal_round_the_real_wall(tmp_path):
    """Nothing known (and no circle model at all, so the robot knows only what it sees): the
    robot maps the wall across its way, goes round its end and reaches the goal without
    touching it; every hit of every scan lies on a wall box; the map is scored against the
    walls. The same run on the map moved a million metres away is the same run, moved: the
    loop runs in the open-loop run's local frame, walls and robot alike."""
    near_scenario, near = _run(tmp_path / "near", (0.0, 0.0))
    assert near_scenario.obstacles == () and near_scenario.map is not None
    assert near.sim.status == "reached", near.sim.message
    assert near.sim.contact_ticks == 0 and near.sim.min_clearance_m > 0.0
    assert len(near.replans) >= 2 and near.replans[1].reason == "blocked"
    assert near.sim.trajectory[:, 2].max() > 2.0  # round the wall's end (y = 2 m)
    with Scene(near_scenario, visuals=False) as scene:
        walls = np.array(scene.walls)
    hits = np.vstack([s.hits() for s in near.scans])
    assert len(hits) > 1000
    assert max(box_gaps(walls, px, py).min() for px, py in hits[::7]) <= 2e-3  # Bullet, at corners
    error = near.map_error
    assert error.circles == len(near.mapped) > 0 and error.missed == 0
    assert 0.0 <= error.uncovered_m <= 0.03

    far_scenario, far = _run(tmp_path / "far", FAR)
    assert far.sim.status == "reached" and far.sim.contact_ticks == 0
    assert far.sim.trajectory.shape == near.sim.trajectory.shape
    assert np.allclose(far.sim.trajectory[:, 1:3] - np.array(FAR), near.sim.trajectory[:, 1:3], rtol=0, atol=1e-4)
    assert far.sim.min_clearance_m == pytest.approx(near.sim.min_clearance_m, abs=1e-4)
    assert [r.reason for r in far.replans] == [r.reason for r in near.replans]


@pytest.mark.sim
def test_known_all_on_a_map_plans_once_on_the_circle_model_as_the_open_loop_run(tmp_path):
    scenario, loop = _run(tmp_path, FAR, circles=True, sensing=Sensing(SensorConfig(noise_m=0.0), known="all"))
    assert [r.reason for r in loop.replans] == ["start"]
    assert len(loop.known) == len(scenario.obstacles) and len(loop.mapped) == 0
    assert np.allclose(loop.known, np.array(scenario.obstacles))  # reported in the user's frame
    assert loop.sim.status == "reached" and loop.sim.contact_ticks == 0, loop.sim.message
    error = loop.map_error  # the model covers every wall: nothing missed, every seen point inside
    assert error.missed == 0 and error.uncovered_m <= 2e-3 and error.circles == len(scenario.obstacles)
    from PIL import Image

    from archie_sim.report.closed_loop_plot import draw_closed_loop

    png = np.asarray(Image.open(draw_closed_loop(tmp_path / "cl.png", scenario, loop)).convert("RGB")).astype(int)
    wall_grey = (np.abs(png - 48) <= 3).all(axis=2)  # the map image's occupied cells (0.19 grey)
    model_grey = (np.abs(png - 208) <= 3).all(axis=2)  # the circle model's fill (#b0b0b0 at 0.6)
    assert wall_grey.sum() > 500 and model_grey.sum() < 2000, (wall_grey.sum(), model_grey.sum())


def test_wall_pieces_join_boxes_that_share_an_edge_or_a_corner():
    boxes = np.array(
        [
            [0.0, 0.0, 1.0, 1.0],
            [5.0, 5.0, 6.0, 6.0],  # alone
            [1.0, 0.2, 2.0, 0.8],  # shares an edge with box 0
            [2.0, 0.8, 3.0, 1.5],  # a corner with box 2
            [3.0 + 1e-3, 0.0, 4.0, 0.5],  # 1 mm apart from box 3
        ]
    )
    assert wall_pieces(boxes).tolist() == [0, 1, 0, 0, 2]
    assert wall_pieces(np.zeros((0, 4))).tolist() == []


def test_wall_map_error_counts_missed_pieces_and_the_farthest_seen_point_outside_the_map():
    boxes = np.array([[0.0, 0.0, 1.0, 1.0], [1.0, 0.0, 2.0, 1.0], [5.0, 0.0, 6.0, 1.0]])  # two pieces
    circles = np.array([[0.5, -0.3, 0.26]])  # 4 cm below the first piece
    seen = np.array([[0.5, 0.0], [1.5, 0.0]])
    error = wall_map_error(circles, boxes, seen)
    assert (error.circles, error.missed) == (1, 1)
    assert error.uncovered_m == pytest.approx(math.hypot(1.0, 0.3) - 0.26)
    assert wall_map_error(circles, boxes, [[0.5, -0.05]]).uncovered_m == 0.0  # inside the circle
    assert wall_map_error(circles, boxes, np.zeros((0, 2))).uncovered_m is None
    assert wall_map_error(_with_radius(circles, 0.24), boxes, seen).missed == 2  # 6 cm: beyond 5 cm
    assert wall_map_error(np.zeros((0, 3)), boxes, seen).missed == 2


def _with_radius(circles, r):
    out = np.array(circles, dtype=float)
    out[:, 2] = r
    return out


def test_seen_points_keep_the_first_point_of_each_centimetre_square():
    a = np.array([[0.001, 0.001], [0.5, 0.5]])
    b = np.array([[0.004, 0.002], [0.021, 0.0]])
    assert seen_points([a, b]).tolist() == [[0.001, 0.001], [0.5, 0.5], [0.021, 0.0]]
    assert seen_points([]).shape == (0, 2)


@pytest.mark.sim
def test_a_sensor_above_the_walls_walks_into_one_and_the_contact_names_the_map_wall(tmp_path):
    """Scanning 1.5 m up, over the 1 m walls, the robot sees nothing, walks straight at the
    wall and touches it: a contact with a wall of the map, as the open-loop run says it."""
    scenario, loop = _run(tmp_path, (0.0, 0.0), sensing=Sensing(SensorConfig(noise_m=0.0, height_m=1.5)))
    assert not any(np.isfinite(s.ranges).any() for s in loop.scans)
    assert loop.sim.status == "contact" and loop.sim.contact_ticks > 0
    assert loop.sim.message.startswith("touched a wall of the map (box "), loop.sim.message
    assert 2.45 - 0.3 < loop.sim.trajectory[:, 1].max() < 2.45  # the footprint at the wall's face


@pytest.mark.sim
def test_run_prints_the_map_error_of_a_map_scenario_in_wall_pieces(tmp_path, capsys):
    from archie_sim.cli import main

    scenario = wall_scenario(tmp_path, circles=False)
    assert main(["run", scenario.file, "--sensing", "--sensor", "height_m=1.5", "--planner", "bintree-plus"]) == 0
    out = capsys.readouterr().out
    assert "map           0 circles, 1 wall pieces missed, farthest uncovered seen wall point -" in out, out
    labels = [line[:14].strip() for line in out.splitlines() if line[:1].isalpha()]
    assert len(labels) == len(set(labels)), labels  # each summary line has a label of its own
    assert "exec ratio" in labels
