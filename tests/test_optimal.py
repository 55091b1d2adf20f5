"""Worked examples for `optimal`: closed forms, statuses and degenerate disk layouts."""

import math

import numpy as np
import pytest

from planner.check import pieces_clearance, polyline_clearance
from planner.geometry import cross
from planner.optimal import OptimalPlanner, reduce_disks
from planner.problem import TOL, Arc, PlanStatus, Problem, Segment, polyline_length
from planner.tangents import directed_tangents

PLANNER = OptimalPlanner()


def plan(start, goal, disks):
    problem = Problem.from_disks(start, goal, disks)
    return problem, PLANNER.plan(problem)


def one_disk_length(d_start: float, d_goal: float, radius: float, angle_between: float) -> float:
    """Closed form around one disk: two tangents and the arc between the tangent points,
    for start and goal at distances d_start, d_goal from the centre, `angle_between` apart
    as seen from the centre."""
    a_s = math.acos(radius / d_start)
    a_g = math.acos(radius / d_goal)
    arc = angle_between - a_s - a_g
    return math.sqrt(d_start**2 - radius**2) + math.sqrt(d_goal**2 - radius**2) + radius * arc


def assert_valid(problem, result, rel=5e-3):
    assert result.status is PlanStatus.SOLVED
    assert np.allclose(result.waypoints[0], problem.start) and np.allclose(result.waypoints[-1], problem.goal)
    assert not polyline_clearance(result.waypoints, problem.centres, problem.radii).collides
    assert not pieces_clearance(result.pieces, problem.centres, problem.radii).collides
    assert result.length == pytest.approx(sum(p.length for p in result.pieces), rel=1e-12)
    poly = polyline_length(result.waypoints)
    assert result.length - 1e-9 <= poly <= result.length * (1 + rel)


def test_one_disk_closed_form():
    problem, result = plan((-3.0, 0.0), (3.0, 0.0), [(0.0, 0.0, 1.0)])
    assert_valid(problem, result)
    assert result.length == pytest.approx(one_disk_length(3.0, 3.0, 1.0, math.pi), rel=1e-12)
    kinds = [type(p) for p in result.pieces]
    assert kinds == [Segment, Arc, Segment]


def test_one_disk_asymmetric_closed_form():
    start, goal = np.array([-2.0, 0.5]), np.array([4.0, -1.0])
    centre, radius = np.array([0.3, -0.1]), 1.1
    problem, result = plan(start, goal, [(*centre, radius)])
    assert_valid(problem, result)
    u, v = start - centre, goal - centre
    between = math.acos(np.dot(u, v) / np.linalg.norm(u) / np.linalg.norm(v))
    expected = one_disk_length(np.linalg.norm(u), np.linalg.norm(v), radius, between)
    assert result.length == pytest.approx(expected, rel=1e-12)


def test_arc_direction_is_explicit():
    # the disk sits a little below the line: the path goes over the top, which from left
    # to right is clockwise (negative sweep)
    problem, result = plan((-3.0, 0.0), (3.0, 0.0), [(0.0, -0.2, 1.0)])
    arcs = [p for p in result.pieces if isinstance(p, Arc)]
    assert len(arcs) == 1 and arcs[0].sweep < 0  # over the top, left to right: clockwise
    assert arcs[0].point_at(arcs[0].start_angle + arcs[0].sweep / 2)[1] > 0


def test_straight_line_when_free():
    problem, result = plan((0.0, 0.0), (5.0, 0.0), [(2.0, 2.0, 1.0), (3.0, -1.0, 0.5)])
    assert result.status is PlanStatus.SOLVED
    assert len(result.waypoints) == 2
    assert result.length == pytest.approx(5.0)


def test_no_disks():
    problem, result = plan((1.0, 1.0), (4.0, 5.0), np.zeros((0, 3)))
    assert result.status is PlanStatus.SOLVED and len(result.waypoints) == 2
    assert result.length == pytest.approx(5.0)


def test_grazing_a_disk_is_straight():
    # the straight line touches the disk exactly: touching is allowed
    problem, result = plan((0.0, 1.0), (4.0, 1.0), [(2.0, 0.0, 1.0)])
    assert len(result.waypoints) == 2 and result.length == pytest.approx(4.0)


def test_enclosed_goal_is_no_path():
    ring = [(3.0 * math.cos(a), 3.0 * math.sin(a), 0.8) for a in np.linspace(0, 2 * math.pi, 16, endpoint=False)]
    problem, result = plan((6.0, 0.0), (0.0, 0.0), ring)
    assert problem.endpoint_status() is None
    assert result.status is PlanStatus.NO_PATH
    # and the other way round: enclosed start
    _, result = plan((0.0, 0.0), (6.0, 0.0), ring)
    assert result.status is PlanStatus.NO_PATH


def test_enclosed_goal_in_a_large_map_is_no_path():
    # the search from the goal exhausts the pocket long before the forward search would
    # exhaust the whole field
    ring = [(1.5 * math.cos(a), 1.5 * math.sin(a), 0.4) for a in np.linspace(0, 2 * math.pi, 20, endpoint=False)]
    rng = np.random.default_rng(0)
    extra = np.column_stack([rng.uniform(3, 20, (300, 2)), rng.uniform(0.2, 0.5, 300)])
    problem = Problem.from_disks((25.0, 25.0), (0.0, 0.3), np.vstack([ring, extra]))
    assert problem.endpoint_status() is None
    result = PLANNER.plan(problem)
    assert result.status is PlanStatus.NO_PATH
    # open the ring: now there is a path, and it is found
    opened = Problem.from_disks((25.0, 25.0), (0.0, 0.3), np.vstack([ring[1:], extra]))
    problem, result = opened, PLANNER.plan(opened)
    assert_valid(problem, result)


def test_invalid_endpoints():
    _, result = plan((0.0, 0.0), (5.0, 0.0), [(0.2, 0.0, 1.0)])
    assert result.status is PlanStatus.INVALID_START
    _, result = plan((0.0, 0.0), (5.0, 0.0), [(5.0, 0.3, 1.0)])
    assert result.status is PlanStatus.INVALID_GOAL


def test_start_and_goal_on_boundary_are_valid():
    problem, result = plan((-1.0, 0.0), (1.0, 0.0), [(0.0, 0.0, 1.0)])
    assert_valid(problem, result)
    assert result.length == pytest.approx(math.pi, rel=1e-12)  # half the circle
    # start on the boundary, goal far away
    problem, result = plan((-1.0, 0.0), (3.0, 0.0), [(0.0, 0.0, 1.0)])
    assert_valid(problem, result)
    assert result.length == pytest.approx(math.sqrt(8.0) + (math.pi - math.acos(1 / 3.0)), rel=1e-12)


def test_arc_longer_than_pi_around_a_disk_with_a_long_fin():
    # a long fin of overlapping disks sticks out of a unit disk along +x; start and goal sit
    # on either side of the fin: the short way wraps round the unit disk by more than pi
    fin = [(x, 0.0, 0.2) for x in np.arange(1.1, 8.0, 0.25)]
    problem, result = plan((1.5, 0.3), (1.5, -0.3), [(0.0, 0.0, 1.0)] + fin)
    assert_valid(problem, result)
    arcs = [p for p in result.pieces if isinstance(p, Arc) and p.radius == 1.0]
    assert len(arcs) == 1 and arcs[0].sweep > math.pi  # counter-clockwise, over the top
    alpha = math.acos(1 / math.hypot(1.5, 0.3))
    theta = math.atan2(0.3, 1.5)
    expected = 2 * math.sqrt(1.5**2 + 0.3**2 - 1) + (2 * math.pi - 2 * (theta + alpha))
    assert result.length == pytest.approx(expected, rel=1e-12)


def test_wall_of_overlapping_disks_goes_round_the_end():
    wall = [(3.0, y, 0.5) for y in np.arange(-2.0, 2.01, 0.4)]  # y = -2 ... 2
    problem, result = plan((0.0, 0.0), (6.0, 0.0), wall)
    assert_valid(problem, result)
    # around the end disk at (3, +-2): two tangents from (0,0) and (6,0) plus an arc
    end = np.array([3.0, 2.0])
    d = float(np.hypot(*end))
    tangent = math.sqrt(d * d - 0.25)
    # angle at the end centre between start and goal, measured over the top (the path's side)
    between = 2 * math.pi - 2 * math.atan2(3.0, 2.0)
    expected = 2 * tangent + 0.5 * (between - 2 * math.acos(0.5 / d))
    assert result.length == pytest.approx(expected, rel=1e-9)


def test_gap_between_touching_disks_is_passable():
    # two disks touching at (0, 0): the path may pass through the touching point
    disks = [(0.0, 1.0, 1.0), (0.0, -1.0, 1.0)]
    problem, result = plan((-3.0, 0.0), (3.0, 0.0), disks)
    assert_valid(problem, result)
    assert result.length == pytest.approx(6.0)


def test_coincident_and_nested_disks_change_nothing():
    base = [(0.0, 0.0, 1.0)]
    _, reference = plan((-3.0, 0.2), (3.0, -0.1), base)
    variants = [
        base * 3,  # coincident
        base + [(0.2, 0.1, 0.5)],  # nested inside
        base + [(0.5, 0.0, 0.5)],  # nested, touching inside
        base + [(2.0, 2.0, 0.0)],  # radius 0 blocks nothing
    ]
    for disks in variants:
        problem, result = plan((-3.0, 0.2), (3.0, -0.1), disks)
        assert_valid(problem, result)
        assert result.length == pytest.approx(reference.length, rel=1e-12)


def test_radius_zero_disks_block_nothing():
    problem, result = plan((0.0, 0.0), (4.0, 0.0), [(2.0, 0.0, 0.0), (1.0, 0.0, 0.0)])
    assert result.status is PlanStatus.SOLVED and result.length == pytest.approx(4.0)


def test_reduce_disks():
    centres = np.array([[0, 0], [0, 0], [0.1, 0], [5, 5], [5, 5], [9, 9]], dtype=float)
    radii = np.array([1.0, 1.0, 0.5, 0.0, 1.0, 2.0])
    assert reduce_disks(centres, radii).tolist() == [0, 4, 5]


def test_overlapping_pair_uses_outer_tangent_and_free_arcs():
    # two overlapping disks side by side across the way; path over the top runs along both
    disks = [(0.0, 0.0, 1.0), (1.2, 0.0, 1.0)]
    problem, result = plan((0.6, -3.0), (0.6, 3.0), disks)
    assert_valid(problem, result)
    # symmetric: the left and right detours have equal length. Around the outer boundary on
    # the right: a tangent from the start to disk 1, its arc, a tangent to the goal (disk 0
    # stays clear of both tangents); start and goal are sqrt(0.6^2 + 3^2) m from disk 1's
    # centre, seen 2 atan(3 / 0.6) apart the short way (across the lens), so 2 pi minus that
    # the way round
    d = math.hypot(0.6, 3.0)
    around = 2 * math.pi - 2 * math.atan2(3.0, 0.6)
    assert result.length == pytest.approx(one_disk_length(d, d, 1.0, around), rel=1e-12)
    assert result.length > 6.8  # never through the lens where the disks overlap (6 m straight)
    kinds = [type(piece) for piece in result.pieces]
    assert kinds == [Segment, Arc, Segment]
    arc = result.pieces[1]
    assert arc.radius == 1.0 and tuple(arc.centre) in ((0.0, 0.0), (1.2, 0.0))
    side = np.sign(arc.centre[0] - 0.6)  # the whole path on the outer side of that disk
    assert np.all(side * (result.waypoints[:, 0] - 0.6) >= -1e-12)


def test_polyline_refined_next_to_a_nearly_touching_disk():
    # a small disk almost touching the big one where the path runs along the big one's arc
    disks = [(0.0, 0.0, 2.0), (0.0, 2.0 + 2e-4, 0.3)]
    problem, result = plan((-4.0, 0.9), (4.0, 0.9), disks)
    assert_valid(problem, result)


def test_directed_tangents_touch_both_circles():
    c1, r1 = np.array([0.0, 0.0]), 1.0
    centres = np.array([[4.0, 1.0], [-3.0, 2.0], [0.5, 0.2]])
    radii = np.array([0.5, 1.5, 0.3])
    for s1 in (1, -1):
        for s2 in (1, -1):
            valid, phi1, phi2, p1, p2 = directed_tangents(c1, r1, s1, centres, radii, s2)
            for k in np.flatnonzero(valid):
                direction = p2[k] - p1[k]
                # the segment is perpendicular to both radii and turns the way asked
                assert abs(np.dot(direction, p1[k] - c1)) < 1e-9
                assert abs(np.dot(direction, p2[k] - centres[k])) < 1e-9
                ccw1 = cross(p1[k] - c1, direction)
                ccw2 = cross(p2[k] - centres[k], direction)
                assert np.sign(ccw1) == s1 and np.sign(ccw2) == s2
            # the last circle lies inside circle 1 (0.54 m + 0.3 m < 1 m): no tangent at all
            assert not valid[2]
    valid, *_ = directed_tangents(c1, r1, 1, centres[2:], radii[2:], -1)
    assert not valid[0]  # inner tangent of overlapping circles does not exist


def test_parameters_are_checked():
    with pytest.raises(ValueError):
        OptimalPlanner(max_arc_step=0.0)
    with pytest.raises(ValueError):
        OptimalPlanner(max_arc_step=2.0)


def test_lazy_grid_path_equals_eager_path():
    rng = np.random.default_rng(3)
    for _ in range(5):
        disks = np.column_stack([rng.uniform(0, 10, (50, 2)), rng.uniform(0.2, 0.7, 50)])
        problem = Problem.from_disks((-1.0, -1.0), (11.0, 11.0), disks)
        if problem.endpoint_status() is not None:
            continue
        eager = OptimalPlanner(eager_disks=1000).plan(problem)
        lazy = OptimalPlanner(eager_disks=0, local_reach=0.5).plan(problem)
        assert eager.status == lazy.status
        if eager.solved:
            assert lazy.length == pytest.approx(eager.length, rel=1e-12)
            assert_valid(problem, lazy)


def test_seed_maps_solved_and_safe(seed_scenarios):
    for scenario in seed_scenarios:
        problem = scenario.problem()
        result = PLANNER.plan(problem)
        assert_valid(problem, result)
        assert result.length >= float(np.hypot(*(problem.goal - problem.start))) - TOL
