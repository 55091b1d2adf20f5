"""A map scenario is walked against the map's real walls (its blocked cells as boxes), not
its circle model: the boxes hold every blocked cell that touches free space and nothing
free; a scenario whose circles were emptied by hand plans straight through a wall and the
simulation reports the contact, while the circle model keeps the robot off the walls."""

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from test_import_ros_map import write_map

from archie_sim.runner import run_one
from archie_sim.scenario import Scenario, load_scenario, save_scenario
from archie_sim.scenario.map_ref import MapRef
from archie_sim.sim.checker import PhysicsChecker
from archie_sim.sim.scene import Pose, Scene
from archie_sim.sim.walls import border_cells, box_gaps, map_walls, wall_boxes
from planner.occupancy_cover import cover_occupancy

RES = 0.05


def raster(boxes, shape, resolution, origin, border):
    """How many boxes cover each cell of the padded grid (border cells on every side)."""
    h, w = shape
    count = np.zeros((h + 2 * border, w + 2 * border), dtype=int)
    for x0, y0, x1, y1 in boxes:
        c0 = round((x0 - origin[0]) / resolution) + border
        c1 = round((x1 - origin[0]) / resolution) + border
        r0 = h - round((y1 - origin[1]) / resolution) + border  # top row
        r1 = h - round((y0 - origin[1]) / resolution) + border
        count[r0:r1, c0:c1] += 1
    return count


@settings(max_examples=150, deadline=None)
@given(
    arrays(bool, st.tuples(st.integers(1, 14), st.integers(1, 14)), elements=st.booleans()),
    st.integers(1, 3),
    st.sampled_from([(0.0, 0.0), (-3.25, 7.5)]),
)
def test_the_boxes_hold_every_blocked_cell_that_touches_free_space_and_nothing_free(occupied, border, origin):
    boxes = wall_boxes(occupied, RES, origin, border=border)
    grid = np.ones((occupied.shape[0] + 2 * border, occupied.shape[1] + 2 * border), dtype=bool)
    grid[border:-border, border:-border] = occupied
    count = raster(boxes, occupied.shape, RES, origin, border)
    assert count.max(initial=0) <= 1  # no two boxes overlap
    assert not np.any(count[~grid])  # nothing free is walled
    free = ~grid
    near = np.zeros_like(grid)
    near[1:] |= free[:-1]
    near[:-1] |= free[1:]
    near[:, 1:] |= free[:, :-1]
    near[:, :-1] |= free[:, 1:]
    assert np.all(count[grid & near] == 1)  # every blocked cell next to free space is walled
    if not free.any():
        assert len(boxes) == 0


def test_a_solid_block_is_one_box_and_the_closing_border_is_built():
    occupied = np.zeros((10, 20), dtype=bool)
    occupied[2:6, 4:9] = True  # rows 2..5 from the top, columns 4..8
    boxes = wall_boxes(occupied, 0.1, (1.0, 2.0), border=1)
    block = [b for b in boxes.tolist() if b[0] > 1.0 and b[2] < 3.0 and b[1] > 2.0 and b[3] < 3.0]
    assert block == [pytest.approx([1.4, 2.4, 1.9, 2.8])]
    # The border: the frame just outside the extent [1, 3] x [2, 3] is walled all round.
    assert box_gaps(boxes, 0.95, 2.5).min() == 0.0 and box_gaps(boxes, 3.05, 2.5).min() == 0.0
    assert box_gaps(boxes, 2.0, 1.95).min() == 0.0 and box_gaps(boxes, 2.0, 3.05).min() == 0.0
    assert box_gaps(boxes, 2.0, 2.1).min() == pytest.approx(0.1)  # a free point 0.1 m from the border
    assert border_cells(0.05) == 5 and border_cells(1.0) == 1


def wall_map(folder, origin=(0.0, 0.0)):
    """A 5 m x 3 m room (0.05 m cells) with a wall across its lower two thirds at x = 2.5 m."""
    occupied = np.zeros((60, 100), dtype=bool)
    occupied[0, :] = occupied[-1, :] = occupied[:, 0] = occupied[:, -1] = True
    occupied[20:, 49:51] = True  # rows 20.. from the top: y from 0 to 2 m
    return write_map(folder, occupied, name="wall", resolution=RES, origin=origin), occupied


def wall_scenario(tmp_path, circles: bool, origin=(0.0, 0.0)) -> Scenario:
    path, occupied = wall_map(tmp_path / "maps", origin)
    obstacles = ()
    if circles:
        model = cover_occupancy(occupied, RES, origin)
        obstacles = tuple((float(x), float(y), float(r)) for x, y, r in model)
    scenario = Scenario(
        name="through-the-wall" + ("" if circles else "-emptied"),
        start=(origin[0] + 1.0, origin[1] + 0.8),
        goal=(origin[0] + 4.0, origin[1] + 0.8),
        obstacles=obstacles,
        map=MapRef(file="maps/wall.yaml", path=str(path)),
    )
    return load_scenario(save_scenario(scenario, tmp_path / f"{scenario.name}.yaml"))


def test_emptied_circles_plan_through_the_wall_and_the_simulation_touches_it(tmp_path):
    scenario = wall_scenario(tmp_path, circles=False)
    assert scenario.obstacles == () and scenario.map is not None
    outcome = run_one(scenario, "optimal", simulate=True)
    assert outcome.plan.solved and len(outcome.plan.waypoints) == 2  # straight through
    result = outcome.result
    assert result.sim_status == "contact", outcome.sim.message
    assert result.sim_contacts > 0 and result.sim_min_clearance_m <= 1e-3
    assert "a wall of the map" in outcome.sim.message
    # The robot's footprint meets the wall's face at x = 2.45 m (the follower keeps y).
    foot = outcome.sim.trajectory[:, 1].max()
    assert 2.45 - 0.3 < foot < 2.45


def test_the_circle_model_keeps_the_robot_off_the_same_walls(tmp_path):
    scenario = wall_scenario(tmp_path, circles=True)
    outcome = run_one(scenario, "optimal", simulate=True)
    assert outcome.plan.solved and len(outcome.plan.waypoints) > 2  # round the wall's end
    result = outcome.result
    assert result.sim_status == "reached", outcome.sim.message
    assert result.sim_contacts == 0 and result.sim_min_clearance_m > 0.0
    # The scene holds the walls, not the circles, and the clearance is measured to them: at
    # 0.45 m from the wall's face (x = 2.45 m) the robot's body (footprint radius 0.15 m) is
    # between 0.30 and 0.45 m from it; the circles bulge beyond the face, so closer.
    with Scene(scenario) as scene:
        assert scene.walls is not None and len(scene.obstacle_ids) == len(map_walls(scenario))
        scene.reset_pose(Pose(2.0, 0.8, 0.0))
        to_walls, _ = PhysicsChecker(scene).clearance(2.0, 0.8)
    with Scene(replace(scenario, map=None)) as scene:
        assert scene.walls is None and len(scene.obstacle_ids) == len(scenario.obstacles)
        scene.reset_pose(Pose(2.0, 0.8, 0.0))
        to_circles, _ = PhysicsChecker(scene).clearance(2.0, 0.8)
    assert 0.45 - 0.15 <= to_walls <= 0.45
    assert to_circles < to_walls - 0.02


def test_a_map_far_from_zero_is_walked_in_its_local_frame(tmp_path):
    near = run_one(wall_scenario(tmp_path / "near", circles=True), "optimal", simulate=True)
    far = run_one(wall_scenario(tmp_path / "far", circles=True, origin=(1e6, -2e6)), "optimal", simulate=True)
    assert far.result.sim_status == near.result.sim_status == "reached"
    assert far.result.sim_min_clearance_m == pytest.approx(near.result.sim_min_clearance_m, abs=1e-4)
    assert far.sim.trajectory.shape == near.sim.trajectory.shape
    shift = np.array([1e6, -2e6])
    assert np.allclose(far.sim.trajectory[:, 1:3] - shift, near.sim.trajectory[:, 1:3], rtol=0, atol=1e-4)


def test_the_walls_are_made_once_per_map_and_unknown_rule(tmp_path):
    scenario = wall_scenario(tmp_path, circles=False)
    first = map_walls(scenario)
    assert map_walls(replace(scenario, name="other")) is first
    assert not first.flags.writeable
    assert map_walls(replace(scenario, map=None)) is None
    assert math.isclose(float(first[:, 2].max()), 5.0 + 0.25)  # the closing border, 0.25 m thick


def test_validate_and_run_take_a_map_scenario(tmp_path, capsys):
    import json

    from archie_sim.cli import main

    scenario = wall_scenario(tmp_path, circles=False)
    assert main(["validate", scenario.file]) == 0
    assert "ok: through-the-wall-emptied" in capsys.readouterr().out
    assert main(["run", scenario.file, "--planner", "optimal", "--json"]) == 0
    row = json.loads(capsys.readouterr().out)
    assert row["sim_status"] == "contact" and "a wall of the map" in row["sim_message"]
    missing = tmp_path / "elsewhere" / "lost.yaml"
    missing.parent.mkdir()
    missing.write_text(open(scenario.file).read())  # its map path now leads nowhere
    assert main(["run", str(missing)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "map.file" in err[0] and "no such map file" in err[0]
