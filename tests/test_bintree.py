"""`bintree`, the seed's binary-tree planner: worked examples of tangents and waypoints,
the seed maps (Figure 93's detour, collisions reported, fig86 wall), caps, invalid end
points, the id read-back against parent pointers, an independent scalar re-implementation,
and properties on random problems."""

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

from planner.avoidance import avoidance_waypoints
from planner.bintree import BintreePlanner, NodeState
from planner.check import polyline_clearance
from planner.errors import PlannerError
from planner.geometry import line_intersection, tangent_points
from planner.problem import TOL, PlanStatus, Problem, polyline_length
from planner.registry import make

from helpers import blocking_mask, seed_problem

SEED = Path(__file__).resolve().parents[1] / "scenarios" / "seed"
SEED_MAPS = sorted(path.stem for path in SEED.glob("*.yaml"))
COLLIDING = {"fig87", "fig94", "fig95"}  # seed maps where the seed's path enters a disk
CYCLING = {"fig91"}  # never finishes at planning radius 0.7 m: branches cycle (flaw 6)


def cross(u, v):
    return u[0] * v[1] - u[1] * v[0]


# --- tangent points and waypoints: worked examples -------------------------------------


def test_tangent_points_axis_aligned():
    # From (-1, -1) to the unit circle the tangents are the lines x = -1 and y = -1.
    t_minus, t_plus = tangent_points(np.array([-1.0, -1.0]), np.zeros(2), 1.0)
    np.testing.assert_allclose(t_minus, [-1.0, 0.0], atol=1e-12)  # theta - alpha = -pi
    np.testing.assert_allclose(t_plus, [0.0, -1.0], atol=1e-12)  # theta + alpha = -pi/2
    # Seen from X looking at the centre (direction (1, 1)), theta - alpha is on the LEFT.
    assert cross([1.0, 1.0], t_minus - np.array([-1.0, -1.0])) > 0
    assert cross([1.0, 1.0], t_plus - np.array([-1.0, -1.0])) < 0


def test_waypoints_from_vertical_and_horizontal_tangents():
    x, g = np.array([-1.0, -1.0]), np.array([1.0, 1.0])
    found = avoidance_waypoints([x], g, [[0.0, 0.0]], [1.0])
    assert found.valid.all() and not found.parallel.any()
    np.testing.assert_allclose(found.points[0, 0], [-1.0, 1.0], atol=1e-12)  # x = -1 meets y = 1
    np.testing.assert_allclose(found.points[0, 1], [1.0, -1.0], atol=1e-12)  # y = -1 meets x = 1
    # The same with the scalar helpers of planner.geometry.
    tx, tg = tangent_points(x, np.zeros(2), 1.0), tangent_points(g, np.zeros(2), 1.0)
    np.testing.assert_allclose(line_intersection(x, tx[0], g, tg[1]), [-1.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(line_intersection(x, tx[1], g, tg[0]), [1.0, -1.0], atol=1e-12)
    # Left means left of X -> G (counter-clockwise side).
    assert cross(g - x, found.points[0, 0] - x) > 0 > cross(g - x, found.points[0, 1] - x)


def test_waypoints_symmetric_case_closed_form():
    # X = (-2, 0), G = (2, 0), R = 1: waypoints (0, +-R / sin(alpha)) = (0, +-2/sqrt(3)).
    found = avoidance_waypoints([[-2.0, 0.0]], [2.0, 0.0], [[0.0, 0.0]], [1.0])
    np.testing.assert_allclose(found.points[0], [[0.0, 2 / math.sqrt(3)], [0.0, -2 / math.sqrt(3)]], atol=1e-12)


def test_parallel_tangents_give_no_waypoint_and_no_nan():
    # X = (-1, 0.5), G = (1, 0.5), unit disk: the right-hand tangents are x = -1 and x = 1.
    found = avoidance_waypoints([[-1.0, 0.5]], [1.0, 0.5], [[0.0, 0.0]], [1.0])
    assert found.parallel[0].tolist() == [False, True]
    assert found.valid[0].tolist() == [True, False]
    np.testing.assert_allclose(found.points[0, 0], [0.0, 1.25], atol=1e-12)
    assert np.all(np.isfinite(found.points))


def test_point_inside_the_disk_has_no_tangent():
    found = avoidance_waypoints([[0.2, 0.0]], [3.0, 0.0], [[0.0, 0.0]], [1.0])
    assert found.no_tangent.tolist() == [True] and not found.valid.any() and not found.parallel.any()
    assert np.all(np.isfinite(found.points))


finite = st.floats(-5, 5, allow_nan=False, allow_infinity=False)


@st.composite
def blocked_pair(draw):
    """X and G outside a disk at the origin, the segment X -> G passing through a point Q
    inside it (so the disk blocks it); X and G may be close to the disk."""
    radius = draw(st.floats(0.2, 2.0))
    rho, phi, psi = draw(st.floats(0, 0.98)) * radius, draw(st.floats(-4, 4)), draw(st.floats(-4, 4))
    q = rho * np.array([math.cos(phi), math.sin(phi)])
    direction = np.array([math.cos(psi), math.sin(psi)])
    x = q - draw(st.floats(0, 6)) * direction
    g = q + draw(st.floats(0, 6)) * direction
    assume(np.hypot(*x) > radius + 1e-3 and np.hypot(*g) > radius + 1e-3)
    assert blocking_mask(x, g, np.zeros((1, 2)), np.array([radius]))[0]
    return x, g, radius


@given(blocked_pair())
def test_avoider_matches_the_scalar_geometry_helpers(case):
    x, g, radius = case
    found = avoidance_waypoints([x], g, [[0.0, 0.0]], [radius])
    tx, tg = tangent_points(x, np.zeros(2), radius), tangent_points(g, np.zeros(2), radius)
    for k, (a, b) in enumerate([(tx[0], tg[1]), (tx[1], tg[0])]):
        expected = line_intersection(x, a, g, b)
        assert found.valid[0, k] == (expected is not None)
        if expected is not None:
            np.testing.assert_allclose(found.points[0, k], expected, rtol=1e-9, atol=1e-9)


@given(blocked_pair())
def test_waypoint_closed_form_and_sides(case):
    x, g, radius = case
    found = avoidance_waypoints([x], g, [[0.0, 0.0]], [radius])
    theta_x, alpha_x = math.atan2(x[1], x[0]), math.acos(radius / math.hypot(*x))
    theta_g, alpha_g = math.atan2(g[1], g[0]), math.acos(radius / math.hypot(*g))
    arcs = [(theta_g + alpha_g, theta_x - alpha_x), (theta_x + alpha_x, theta_g - alpha_g)]  # k = 0, 1
    for k, (begin, end) in enumerate(arcs):
        delta = (end - begin) % (2 * math.pi)
        if abs(math.cos(delta / 2)) < 1e-2 or not found.valid[0, k]:
            continue
        mid = begin + delta / 2
        expected = radius / math.cos(delta / 2) * np.array([math.cos(mid), math.sin(mid)])
        np.testing.assert_allclose(found.points[0, k], expected, rtol=1e-6, atol=1e-6)
        side = cross(g - x, found.points[0, k] - x)
        if delta < math.pi - 1e-2:  # below 180 degrees: left is left, right is right
            assert (side > 0) if k == 0 else (side < 0)
        assert np.hypot(*found.points[0, k]) >= radius - 1e-9  # never inside its own disk


# --- the planner on small worked problems ------------------------------------------------


def test_no_disks_gives_the_straight_line():
    plan = BintreePlanner().plan(Problem([0, 0], [3, 4], np.zeros((0, 2)), np.zeros(0)))
    assert plan.status is PlanStatus.SOLVED and plan.length == pytest.approx(5.0)
    np.testing.assert_array_equal(plan.waypoints, [[0, 0], [3, 4]])
    assert plan.stats["nodes"] == 1 and plan.stats["depth"] == 1


def test_one_disk_both_sides_tie_and_left_wins():
    problem = Problem.from_disks([-2, 0], [2, 0], [[0, 0, 1]])
    growth = BintreePlanner().grow(problem)
    assert growth.stats["nodes"] == 3 and growth.stats["leaves_complete"] == 2
    plan = BintreePlanner().plan(problem)
    np.testing.assert_allclose(plan.waypoints, [[-2, 0], [0, 2 / math.sqrt(3)], [2, 0]], atol=1e-12)
    assert plan.length == pytest.approx(8 / math.sqrt(3), rel=1e-12)
    assert growth.best == (1, 2)  # left child of the root: id 1 * 1 + 0 at level 2


def test_mirror_image_ties_go_to_the_left_child():
    # Symmetric about x = 0: both sides have the same total up to rounding; the tie rule
    # (totals within TOL) picks the lowest id, the left (+x seen going from (0, 3) to (0, 0)).
    disks = [[0, 2.25, 0.30456573], [0, 1.25, 1], [0, 1, 0.5], [2, 0, 1]]
    plan = BintreePlanner().plan(Problem.from_disks([0, 3], [0, 0], disks))
    assert plan.status is PlanStatus.SOLVED and plan.waypoints[1, 0] > 0


def test_parallel_child_is_dropped_and_counted():
    plan = BintreePlanner().plan(Problem.from_disks([-1, 0.5], [1, 0.5], [[0, 0, 1]]))
    assert plan.status is PlanStatus.SOLVED and plan.stats["parallel"] == 1
    np.testing.assert_allclose(plan.waypoints, [[-1, 0.5], [0, 1.25], [1, 0.5]], atol=1e-12)


def test_new_leg_is_not_checked_against_other_disks():
    # Flaw 1: the waypoint around the first disk is reached through a second one.
    problem = Problem.from_disks([-3, 0], [3, 0], [[0, 0, 1], [-1.5, 0.9, 0.4], [-1.5, -0.9, 0.4]])
    plan = BintreePlanner().plan(problem)
    assert plan.status is PlanStatus.SOLVED
    assert polyline_clearance(plan.waypoints, problem.centres, problem.radii).collides


def test_invalid_end_points():
    disks = [[0, 0, 1]]
    assert BintreePlanner().plan(Problem.from_disks([0.5, 0], [3, 0], disks)).status is PlanStatus.INVALID_START
    assert BintreePlanner().plan(Problem.from_disks([-3, 0], [0, 0.2], disks)).status is PlanStatus.INVALID_GOAL
    assert BintreePlanner().plan(Problem.from_disks([np.nan, 0], [3, 0], disks)).status is PlanStatus.INVALID_START
    on_boundary = Problem.from_disks([-1, 0], [3, 0], disks)  # touching is allowed: a valid start
    assert on_boundary.endpoint_status() is None
    # from a point on the circle (within the tolerance) the seed's tangent is the tangent line
    # at the point, the limit of the tangents from outside: never a degenerate line that made
    # its branches fail (and never a radial line from a point a picometre inside)
    plan = BintreePlanner().plan(on_boundary)
    assert plan.status is PlanStatus.SOLVED
    inside = BintreePlanner().plan(Problem.from_disks([-1 + 1e-12, 0], [3, 0], disks))
    assert inside.status is PlanStatus.SOLVED and inside.length == pytest.approx(plan.length, abs=1e-9)


def test_wall_of_overlapping_disks_aborts():
    wall = [[2.0, y, 0.5] for y in np.arange(-3.0, 3.01, 0.5)]
    plan = BintreePlanner().plan(Problem.from_disks([0, 0], [4, 0], wall))
    assert plan.status is PlanStatus.ABORTED and "every branch failed" in plan.message
    assert plan.stats["deleted"] == 2 and plan.stats["leaves_failed"] == 1


def test_caps_give_limit():
    problem = seed_problem("fig91")
    plan = BintreePlanner(max_nodes=500, max_depth=None).plan(problem)
    assert plan.status is PlanStatus.LIMIT and "max_nodes=500" in plan.message
    assert plan.stats["nodes"] <= 500 and plan.stats["open"] > 0
    plan = BintreePlanner(max_depth=6).plan(problem)
    assert plan.status is PlanStatus.LIMIT and "max_depth=6" in plan.message and plan.stats["depth"] == 6
    # A cap never turns a finished tree into a limit.
    assert BintreePlanner(max_nodes=3).plan(seed_problem("fig87")).status is PlanStatus.SOLVED
    assert BintreePlanner(max_nodes=2).plan(seed_problem("fig87")).status is PlanStatus.LIMIT


def test_parameters_are_checked_through_the_registry():
    assert make("bintree").max_nodes == 100_000 and make("bintree").max_depth == 100
    assert make("bintree", max_depth=None).max_depth is None
    assert make("bintree", max_depth=5).max_depth == 5
    for bad in (dict(max_nodes=0), dict(max_nodes=1.5), dict(max_depth=0), dict(max_depth=True)):
        with pytest.raises(PlannerError):
            make("bintree", **bad)


# --- the seed maps -----------------------------------------------------------------------


@pytest.mark.parametrize("name", SEED_MAPS)
def test_seed_map_outcome(name):
    problem = seed_problem(name)
    plan = BintreePlanner(max_nodes=3000).plan(problem)
    if name in CYCLING:
        assert plan.status is PlanStatus.LIMIT
        return
    if name == "fig86a":  # the wall across the way: both root waypoints fall in neighbours
        assert plan.status is PlanStatus.ABORTED
        return
    assert plan.status is PlanStatus.SOLVED
    np.testing.assert_array_equal(plan.waypoints[0], problem.start)
    np.testing.assert_array_equal(plan.waypoints[-1], problem.goal)
    assert plan.length == pytest.approx(polyline_length(plan.waypoints), abs=1e-9)
    clearance = polyline_clearance(plan.waypoints, problem.centres, problem.radii)
    assert clearance.collides == (name in COLLIDING)  # reported by the checker, not hidden
    if name in COLLIDING:
        assert clearance.value < -0.02
    # Every waypoint of the seed's path is outside every disk (step 3.4).
    for point in plan.waypoints:
        assert not problem.inside(point)


def test_fig93_shows_the_seeds_detour():
    problem = seed_problem("fig93")
    assert problem.radii == pytest.approx(0.7)
    plan = BintreePlanner().plan(problem)
    assert plan.status is PlanStatus.SOLVED
    obstacle = np.array([0.0, -2.0])
    offsets = [np.hypot(*(p - obstacle)) - 0.7 for p in plan.waypoints[1:-1]]
    detour = [offset for offset in offsets if 0.3 <= offset <= 0.8]
    assert detour, f"no waypoint half a metre off the (0, -2) circle: {offsets}"


def test_fig86b_goes_along_the_elongated_obstacle():
    problem = seed_problem("fig86b")
    plan = BintreePlanner().plan(problem)
    assert plan.status is PlanStatus.SOLVED
    assert not polyline_clearance(plan.waypoints, problem.centres, problem.radii).collides
    # Over the chain (centres at y = 0.5, planning radius 0.5): the path runs along y = 1.
    np.testing.assert_allclose(plan.waypoints[1:, 1], 1.0, atol=1e-9)
    assert len(plan.waypoints) == 3


def test_fig86a_wall_aborts_at_the_root():
    # Flaw 5: both root waypoints (3, +-0.507) fall inside the neighbouring disks (3, +-0.4),
    # so the tree aborts although a path around the ends of the wall exists.
    plan = BintreePlanner().plan(seed_problem("fig86a"))
    assert plan.status is PlanStatus.ABORTED
    assert plan.stats["nodes"] == 1 and plan.stats["deleted"] == 2


# --- the tree: ids, read-back, and an independent re-implementation -------------------------


def assert_tree_consistent(growth):
    tree = growth.tree
    for level in tree.levels:
        ids = [int(i) for i in level.ids]
        assert ids == sorted(set(ids)), "ids unique and ascending within a level"
        assert np.all(np.isfinite(level.waypoints)) and not np.any(np.isnan(level.lengths))
    for node in tree.nodes():
        if node.state is not NodeState.COMPLETE:
            continue
        by_ids = tree.read_path(node.id, node.level)
        by_parents = [node]
        while by_parents[-1].parent is not None:
            by_parents.append(tree.node(*by_parents[-1].parent))
        assert [n.key for n in by_ids] == [n.key for n in reversed(by_parents)]
        legs = polyline_length(np.array([n.waypoint for n in by_ids]))
        assert node.length == pytest.approx(legs, abs=1e-9)


@pytest.mark.parametrize("name", ["fig86b", "fig90", "fig92", "fig94"])
def test_read_back_through_ids_equals_parent_pointers(name):
    growth = BintreePlanner().grow(seed_problem(name))
    assert growth.status is PlanStatus.SOLVED
    assert_tree_consistent(growth)


def test_read_back_beyond_64_bit_ids():
    growth = BintreePlanner(max_depth=40).grow(seed_problem("fig91"))
    deep = [n for n in growth.tree.nodes() if n.state is NodeState.COMPLETE and n.level >= 30]
    assert deep and max(n.id for n in deep) > 2**63
    assert_tree_consistent(growth)


def on_tangent(point, touch, centre):
    """A second point of the tangent line from `point` through its tangent point `touch`; for a
    point on the circle (its own tangent point) the line is the tangent at the point."""
    if np.hypot(*(touch - point)) > 1e-9:
        return touch
    radial = point - centre
    return point + np.array([-radial[1], radial[0]])


def reference_plan(problem, max_nodes):
    """The seed's steps, one leaf at a time, with planner.geometry's scalar helpers and
    parent pointers: (status, waypoints, nodes)."""
    if problem.endpoint_status() is not None:
        return problem.endpoint_status(), None, 0
    nodes = {(1, 1): (problem.start, 0.0, None)}
    leaves, complete = [(1, 1)], []
    while leaves:
        children = []
        for key in leaves:
            x, length, _ = nodes[key]
            blocked = blocking_mask(x, problem.goal, problem.centres, problem.radii)
            if not blocked.any():
                complete.append((length + np.hypot(*(problem.goal - x)), key[1], key[0]))
                continue
            index = np.flatnonzero(blocked)
            chosen = index[np.argmin(np.hypot(*(problem.centres[index] - x).T))]
            c, r = problem.centres[chosen], problem.radii[chosen]
            tx, tg = tangent_points(x, c, r), tangent_points(problem.goal, c, r)
            if tx is None or tg is None:
                continue
            for k, (a, b) in enumerate([(tx[0], tg[1]), (tx[1], tg[0])]):
                p = line_intersection(x, on_tangent(x, a, c), problem.goal, on_tangent(problem.goal, b, c))
                if p is None or problem.inside(p):
                    continue
                children.append(((key[0] * key[1] + k, key[1] + 1), (p, length + np.hypot(*(p - x)), key)))
        if len(nodes) + len(children) > max_nodes:
            return PlanStatus.LIMIT, None, len(nodes)
        nodes.update(children)
        leaves = [key for key, _ in children]
    if not complete:
        return PlanStatus.ABORTED, None, len(nodes)
    shortest = min(complete)[0]
    _, level, node_id = min((0.0, lvl, i) for total, lvl, i in complete if total <= shortest + TOL)
    path, key = [problem.goal], (node_id, level)
    while key is not None:
        path.append(nodes[key][0])
        key = nodes[key][2]
    return PlanStatus.SOLVED, np.array(path[::-1]), len(nodes)


@pytest.mark.parametrize("name", SEED_MAPS)
def test_seed_maps_match_the_reference(name):
    problem = seed_problem(name)
    status, waypoints, nodes = reference_plan(problem, 400)
    plan = BintreePlanner(max_nodes=400, max_depth=None).plan(problem)
    assert plan.status is status and plan.stats["nodes"] == nodes
    if status is PlanStatus.SOLVED:
        np.testing.assert_allclose(plan.waypoints, waypoints, atol=1e-9)


@st.composite
def random_problem(draw):
    n = draw(st.integers(0, 8))
    coordinate = st.floats(-3, 3, allow_nan=False, allow_infinity=False)
    disks = [[draw(coordinate), draw(coordinate), draw(st.floats(0.2, 1.2))] for _ in range(n)]
    start = [draw(st.floats(-4, 4)), draw(st.floats(-4, 4))]
    goal = [draw(st.floats(-4, 4)), draw(st.floats(-4, 4))]
    return Problem.from_disks(start, goal, disks if disks else np.zeros((0, 3)))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_problem())
@example(Problem.from_disks([0.0, 1.0], [0.5, 3.0], [[0.0, 0.0, 1.0]]))  # a start on a boundary
@example(Problem.from_disks([0.0, 1.0], [0.0, -3.0], [[0.0, 0.0, 1.0]]))
def test_random_problems_match_the_reference(problem):
    status, waypoints, nodes = reference_plan(problem, 300)
    plan = BintreePlanner(max_nodes=300).plan(problem)
    assert plan.status is status
    if status is PlanStatus.SOLVED:
        assert plan.stats["nodes"] == nodes
        np.testing.assert_allclose(plan.waypoints, waypoints, atol=1e-9)


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_problem())
def test_random_problems_properties(problem):
    planner = BintreePlanner(max_nodes=300)
    plan = planner.plan(problem)
    assert isinstance(plan.status, PlanStatus) and plan.status is not PlanStatus.ERROR, plan.message
    if plan.status is PlanStatus.SOLVED:
        assert np.all(np.isfinite(plan.waypoints))
        np.testing.assert_array_equal(plan.waypoints[0], problem.start)
        np.testing.assert_array_equal(plan.waypoints[-1], problem.goal)
        assert math.isfinite(plan.length)
        assert plan.length == pytest.approx(polyline_length(plan.waypoints), rel=1e-9, abs=1e-9)
        assert plan.length >= np.hypot(*(problem.goal - problem.start)) - 1e-9
    growth = planner.grow(problem)
    if growth.tree is not None:
        assert_tree_consistent(growth)
    assert all(isinstance(v, int) for v in plan.stats.values())
