"""grid-astar: worked examples, statuses, and a property test that its paths never collide."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner import registry
from planner.check import polyline_clearance
from planner.peers.grid_astar import GridAStarPlanner, free_cells, shortcut
from planner.problem import PlanStatus, Problem


def test_goes_around_one_disk_safely():
    problem = Problem.from_disks([0, 0], [4, 0], [[2, 0, 1]])
    plan = GridAStarPlanner(resolution=0.05).plan(problem)
    assert plan.solved
    np.testing.assert_array_equal(plan.waypoints[0], [0, 0])
    np.testing.assert_array_equal(plan.waypoints[-1], [4, 0])
    assert not polyline_clearance(plan.waypoints, problem.centres, problem.radii).collides
    optimum = 2 * np.sqrt(3) + np.pi / 3  # tangent, arc, tangent
    assert optimum <= plan.length < optimum * 1.03


def test_unsmoothed_path_is_longer_and_still_safe():
    problem = Problem.from_disks([0, 0], [4, 0], [[2, 0, 1]])
    raw = GridAStarPlanner(resolution=0.1, smooth=False).plan(problem)
    smooth = GridAStarPlanner(resolution=0.1).plan(problem)
    assert raw.solved and smooth.solved
    assert smooth.length < raw.length
    assert not polyline_clearance(raw.waypoints, problem.centres, problem.radii).collides


def test_registry_makes_it(seed_scenarios):
    planner = registry.make("grid-astar", resolution=0.1)
    plan = planner.plan(seed_scenarios[0].problem())
    assert plan.solved and plan.stats["resolution"] == 0.1


def test_cell_is_free_only_when_its_whole_square_is_outside():
    # one disk of radius 1 at the origin, cells of 1 m from (-2, -2)
    free = free_cells(-2.0, -2.0, 1.0, (4, 4), np.array([[0.0, 0.0]]), np.array([1.0]))
    # the four cells touching the origin are blocked; so are the edge-adjacent ones whose
    # nearest point is at distance exactly 1 (not farther than R); corners are free
    expected = np.array(
        [
            [True, False, False, True],
            [False, False, False, False],
            [False, False, False, False],
            [True, False, False, True],
        ]
    )
    np.testing.assert_array_equal(free, expected)


def test_walled_in_goal_is_limit_and_says_it_is_not_a_proof():
    ring = [[3 + 1.2 * np.cos(a), 1.2 * np.sin(a), 0.5] for a in np.linspace(0, 2 * np.pi, 12, endpoint=False)]
    plan = GridAStarPlanner(resolution=0.05).plan(Problem.from_disks([0, 0], [3, 0], ring))
    assert plan.status is PlanStatus.LIMIT
    assert "not a proof" in plan.message and plan.stats["proof"] is False


def test_too_many_cells_is_a_limit():
    plan = GridAStarPlanner(resolution=0.001, max_cells=1000).plan(Problem.from_disks([0, 0], [4, 0], [[2, 0, 1]]))
    assert plan.status is PlanStatus.LIMIT and "max_cells" in plan.message


def test_inside_start_and_goal():
    disks = [[0, 0, 1], [5, 0, 1]]
    assert GridAStarPlanner().plan(Problem.from_disks([0, 0], [3, 0], disks)).status is PlanStatus.INVALID_START
    assert GridAStarPlanner().plan(Problem.from_disks([3, 0], [5, 0], disks)).status is PlanStatus.INVALID_GOAL


def test_start_on_a_boundary_joins_the_grid():
    problem = Problem.from_disks([1, 0], [-3, 0.5], [[0, 0, 1], [-1.5, 0, 0.4]])
    plan = GridAStarPlanner(resolution=0.05).plan(problem)
    assert plan.solved
    assert not polyline_clearance(plan.waypoints, problem.centres, problem.radii).collides


def test_bad_parameters_are_rejected():
    with pytest.raises(ValueError):
        GridAStarPlanner(resolution=0)
    with pytest.raises(ValueError):
        GridAStarPlanner(padding_cells=0)


def test_shortcut_keeps_ends_and_only_shortens():
    path = np.array([[0, 0], [1, 1], [2, 0], [3, 1], [4, 0]], dtype=float)
    out = shortcut(path, np.array([[2.0, 3.0]]), np.array([0.5]))
    np.testing.assert_array_equal(out, [[0, 0], [4, 0]])


disk = st.tuples(st.floats(0, 6), st.floats(0, 6), st.floats(0.05, 1.2))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    disks=st.lists(disk, min_size=0, max_size=10),
    start=st.tuples(st.floats(-1, 7), st.floats(-1, 7)),
    goal=st.tuples(st.floats(-1, 7), st.floats(-1, 7)),
    resolution=st.sampled_from([0.07, 0.13, 0.3]),
    smooth=st.booleans(),
)
def test_grid_astar_never_collides(disks, start, goal, resolution, smooth):
    problem = Problem.from_disks(start, goal, disks)
    plan = GridAStarPlanner(resolution=resolution, smooth=smooth).plan(problem)
    assert plan.status is not PlanStatus.ERROR
    expected = problem.endpoint_status()
    if expected is not None:
        assert plan.status is expected
        return
    if plan.solved:
        np.testing.assert_array_equal(plan.waypoints[0], problem.start)
        np.testing.assert_array_equal(plan.waypoints[-1], problem.goal)
        assert not polyline_clearance(plan.waypoints, problem.centres, problem.radii).collides
    else:
        assert plan.status is PlanStatus.LIMIT
