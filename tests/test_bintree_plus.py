"""bintree-plus: safe, complete and near-optimal on the seed maps and on random disks."""

import functools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from planner import registry
from planner.bintree import BintreePlanner
from planner.bintree_plus import BintreePlusPlanner
from planner.check import polyline_clearance
from planner.clusters import DiskClusters, angular_extent
from planner.errors import PlannerError
from planner.optimal import OptimalPlanner
from planner.problem import TOL, PlanStatus, Problem, polyline_length

from helpers import seed_problem

PLUS = BintreePlusPlanner()
OPTIMAL = OptimalPlanner()


def assert_sound(problem: Problem, plan, optimum=None) -> None:
    """Solved, starts and ends where it should, never enters a disk, never beats the optimum."""
    assert plan.status is PlanStatus.SOLVED, plan.message
    assert np.allclose(plan.waypoints[0], problem.start, atol=1e-12)
    assert np.allclose(plan.waypoints[-1], problem.goal, atol=1e-12)
    clearance = polyline_clearance(plan.waypoints, problem.centres, problem.radii)
    assert clearance.value >= -TOL, f"enters disk {clearance.disk} by {-clearance.value:.3g} m"
    if not plan.pieces:  # own path: its length is the polyline's (a fallback keeps optimal's arcs)
        assert plan.length == pytest.approx(polyline_length(plan.waypoints), abs=1e-12)
    if optimum is not None:
        assert optimum.solved
        assert plan.length >= optimum.length * (1 - 1e-9) - TOL


# ---------------------------------------------------------------- the seed maps
SEED_NAMES = ["fig86a", "fig86b", "fig87", "fig88", "fig89", "fig90", "fig91", "fig92", "fig93", "fig94", "fig95"]


@pytest.mark.parametrize("name", SEED_NAMES)
def test_seed_map_is_safe_and_near_optimal(repo_root, name):
    problem = seed_problem(name)
    optimum = OPTIMAL.plan(problem)
    plan = PLUS.plan(problem)
    assert_sound(problem, plan, optimum)
    assert plan.stats["fallback"] == 0
    assert plan.length <= optimum.length * 1.005


def test_figure_93_has_no_detour(repo_root):
    """The seed's single apex passes about half a metre from the disk at (0, -2); here every
    waypoint lies within a few centimetres of a planning circle (the tangent construction)
    and the path is within 0.1 % of the optimum, while the seed's is over 10 % longer."""
    problem = seed_problem("fig93")
    plan = PLUS.plan(problem)
    optimum = OPTIMAL.plan(problem)
    assert_sound(problem, plan, optimum)
    interior = plan.waypoints[1:-1]
    assert len(interior) > 0
    gaps = np.hypot(interior[:, None, 0] - problem.centres[:, 0], interior[:, None, 1] - problem.centres[:, 1])
    nearest_circle = np.min(np.abs(gaps - problem.radii[None, :]), axis=1)
    assert nearest_circle.max() < 0.03
    assert plan.length <= optimum.length * 1.001
    seed = BintreePlanner().plan(problem)
    assert seed.solved and seed.length > 1.1 * optimum.length


def test_figure_86a_wall_is_passed_around_its_end(repo_root):
    problem = seed_problem("fig86a")
    plan = PLUS.plan(problem)
    assert_sound(problem, plan, OPTIMAL.plan(problem))
    wall_end = problem.centres[:, 1].max() + problem.radii.max()
    ys = plan.waypoints[:, 1]
    assert ys.max() >= wall_end - 1e-6 or ys.min() <= -wall_end + 1e-6
    # the seed aborts here (flaw 5), and so does bintree-plus without the cluster fix
    assert BintreePlanner().plan(problem).status is PlanStatus.ABORTED
    assert BintreePlusPlanner(clusters=False, fallback=False).plan(problem).status is PlanStatus.ABORTED


def test_synthetic_wall_of_overlapping_disks():
    """A slanted wall of 15 overlapping disks across the way, reaching far on one side."""
    ys = np.linspace(-1.5, 6.0, 16)
    disks = [(5.0 + 0.1 * y, y, 0.45) for y in ys]
    problem = Problem.from_disks([0.0, 0.0], [10.0, 0.5], disks)
    assert DiskClusters(problem.centres, problem.radii).cluster_of(0).tolist() == list(range(16))
    plan = PLUS.plan(problem)
    optimum = OPTIMAL.plan(problem)
    assert_sound(problem, plan, optimum)
    assert plan.waypoints[:, 1].min() <= -1.5 - 0.45 + 1e-6  # around the short end
    assert plan.length <= optimum.length * 1.005
    assert plan.stats["fallback"] == 0


# ---------------------------------------------------------------- statuses
def test_inside_start_and_goal():
    problem = Problem.from_disks([1.0, 0.0], [5.0, 0.0], [(1.2, 0.0, 0.5)])
    assert PLUS.plan(problem).status is PlanStatus.INVALID_START
    problem = Problem.from_disks([0.0, 0.0], [5.0, 0.0], [(4.8, 0.1, 0.5)])
    assert PLUS.plan(problem).status is PlanStatus.INVALID_GOAL


def test_enclosed_goal_is_no_path_proved_by_the_fallback():
    angles = np.linspace(0.0, 2 * math.pi, 12, endpoint=False)
    ring = [(6.0 + 2.0 * math.cos(a), 2.0 * math.sin(a), 0.7) for a in angles]
    problem = Problem.from_disks([0.0, 0.0], [6.0, 0.0], ring)
    plan = PLUS.plan(problem)
    assert plan.status is PlanStatus.NO_PATH
    assert plan.stats["fallback"] == 1
    assert plan.stats["fallback_reason"]
    assert BintreePlusPlanner(fallback=False).plan(problem).status is PlanStatus.ABORTED


def test_start_and_goal_on_boundaries_are_valid():
    problem = Problem.from_disks([0.0, 0.0], [6.0, 0.0], [(-0.5, 0.0, 0.5), (3.0, 0.0, 1.0), (6.5, 0.0, 0.5)])
    assert_sound(problem, PLUS.plan(problem), OPTIMAL.plan(problem))


def test_no_disks_and_free_line():
    problem = Problem.from_disks([0.0, 0.0], [3.0, 4.0], np.zeros((0, 3)))
    plan = PLUS.plan(problem)
    assert plan.solved and plan.length == pytest.approx(5.0)
    same = Problem.from_disks([1.0, 1.0], [1.0, 1.0], [(3.0, 3.0, 1.0)])
    assert PLUS.plan(same).length == 0.0


def test_node_cap_falls_back_to_optimal(repo_root):
    problem = seed_problem("fig86b")
    plan = BintreePlusPlanner(max_nodes=1).plan(problem)
    assert_sound(problem, plan)
    assert plan.stats["fallback"] == 1 and "cap" in plan.stats["fallback_reason"]
    assert BintreePlusPlanner(max_nodes=1, fallback=False).plan(problem).status is PlanStatus.LIMIT


def test_unchecked_legs_show_the_seed_flaw(repo_root):
    """Fix 1 off: a leg is accepted unchecked and the path enters a disk (fig94)."""
    problem = seed_problem("fig94")
    plan = BintreePlusPlanner(check_legs=False).plan(problem)
    assert plan.solved
    assert polyline_clearance(plan.waypoints, problem.centres, problem.radii).collides
    assert not polyline_clearance(PLUS.plan(problem).waypoints, problem.centres, problem.radii).collides


def test_registry_and_parameters():
    planner = registry.make("bintree-plus", polygon_sides=32)
    assert isinstance(planner, BintreePlusPlanner) and planner.name == "bintree-plus"
    with pytest.raises(PlannerError):
        registry.make("bintree-plus", polygon_sides=3)
    with pytest.raises(PlannerError):
        registry.make("bintree-plus", tight_step=0.0)


def test_deterministic(repo_root):
    problem = seed_problem("fig90")
    a, b = PLUS.plan(problem), PLUS.plan(problem)
    assert np.array_equal(a.waypoints, b.waypoints)


# ---------------------------------------------------------------- clusters helper
def test_angular_extent_of_a_single_disk_and_a_surrounding_ring():
    right, left = angular_extent([0.0, 0.0], np.array([[2.0, 0.0]]), np.array([1.0]))
    assert math.cos(right - (-math.pi / 6)) == pytest.approx(1.0)
    assert left - right == pytest.approx(math.pi / 3)
    angles = np.linspace(0.0, 2 * math.pi, 10, endpoint=False)
    ring = np.column_stack([2 * np.cos(angles), 2 * np.sin(angles)])
    assert angular_extent([0.0, 0.0], ring, np.full(10, 0.8)) is None
    # the same ring seen from outside: one interval narrower than pi
    right, left = angular_extent([10.0, 0.0], ring, np.full(10, 0.8))
    assert 0 < left - right < math.pi


# ---------------------------------------------------------------- properties
disk = st.tuples(st.floats(0.5, 9.5), st.floats(-3.0, 3.0), st.floats(0.2, 1.2))


# A goal in a pocket of a cluster (on the boundary of disk 0, between its neighbours): the
# walk around the cluster jumped across the pocket; in (b) the goal is where disk 0 touches
# another disk of the cluster.
POCKET_A = [(9.5, 0.0, 0.5), (1.0, -1.0, 0.25), (1.0, 1.0, 0.5)]
POCKET_B = POCKET_A + [(5.422765231054544, 0.0, 0.25), (1.0, 3.0, 1.0), (1.0, 0.0, 1.0)]


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(disks=st.lists(disk, min_size=0, max_size=14), gy=st.floats(-2.0, 2.0), clustered=st.booleans())
@example(disks=POCKET_A, gy=0.0, clustered=True)
@example(disks=POCKET_B, gy=0.0, clustered=True)
def test_property_safe_complete_never_below_optimum(disks, gy, clustered):
    if clustered and disks:  # pull the disks into a chain so that they overlap
        x0, y0, _ = disks[0]
        disks = [(x0 + 0.3 * k * math.cos(y), y0 + 0.5 * k * math.sin(y), r) for k, (_, y, r) in enumerate(disks)]
    problem = Problem.from_disks([0.0, 0.0], [10.0, gy], np.array(disks).reshape(-1, 3))
    plan = PLUS.plan(problem)
    expected = problem.endpoint_status()
    if expected is not None:
        assert plan.status is expected
        return
    optimum = OPTIMAL.plan(problem)
    if optimum.status is PlanStatus.NO_PATH:
        # the tree search cannot prove that no path exists: only the fallback to optimal can
        assert plan.status is PlanStatus.NO_PATH
        assert plan.stats["fallback"] == 1 and "ran out of branches" in plan.stats["fallback_reason"]
        return
    assert_sound(problem, plan, optimum)
    assert plan.stats["fallback"] == 0, plan.stats["fallback_reason"]  # bintree-plus's own path
    assert plan.length <= optimum.length * 1.05 + 1e-9


def pocket_problem(raw, gx: float = 10.0) -> Problem:
    """The property test's 'clustered' transform of `raw`, from (0, 0) to (gx, 0)."""
    x0, y0, _ = raw[0]
    disks = [(x0 + 0.3 * k * math.cos(y), y0 + 0.5 * k * math.sin(y), r) for k, (_, y, r) in enumerate(raw)]
    return Problem.from_disks([0.0, 0.0], [gx, 0.0], np.array(disks))


@pytest.mark.parametrize("gx", [10.0, 10.0 - 0.5 * TOL, 10.001, 10.01])
def test_goal_in_a_pocket_of_a_cluster_is_reached_inside_it(gx):
    """Disks 1 and 2 overlap disk 0 below and above, so the goal (on or just off disk 0's
    boundary, facing away from the start) lies in a pocket of the cluster: the shortest path
    passes below disk 1 and follows disk 0 up to the goal (10.508 m), not over disk 2 and
    down into the pocket (11.61 m)."""
    problem = pocket_problem(POCKET_A, gx)
    assert problem.endpoint_status() is None
    optimum = OPTIMAL.plan(problem)
    plan = PLUS.plan(problem)
    assert_sound(problem, plan, optimum)
    assert plan.stats["fallback"] == 0, plan.stats["fallback_reason"]
    assert plan.length <= optimum.length * 1.01
    assert plan.waypoints[1:-1, 1].min() < -0.5  # below disk 1
    assert plan.waypoints[1:-1, 1].max() < 0.0  # never over disk 2


def test_goal_where_two_disks_of_a_cluster_touch_is_reached_through_the_crease():
    """The goal (10, 0) is the point where disk 0 (centre (9.5, 0), R 0.5) touches disk 5
    (centre (11, 0), R 1), in a pocket of one cluster: only the common tangent x = 10 sees
    it, and bintree-plus's own search must find that way (no fallback)."""
    problem = pocket_problem(POCKET_B)
    assert problem.centres[5].tolist() == [11.0, 0.0] and problem.radii[5] == 1.0
    optimum = OPTIMAL.plan(problem)
    plan = PLUS.plan(problem)
    assert_sound(problem, plan, optimum)
    assert plan.stats["fallback"] == 0, plan.stats["fallback_reason"]
    assert plan.length <= optimum.length * 1.01
    assert abs(plan.waypoints[-2, 0] - 10.0) < 1e-3  # the last leg runs along the crease


# Random disks around a goal (10, 0) on the boundary of disk 0: (231) the walk past the
# pocket's first notch must follow the cluster's boundary rather than its hull; (389) a walk
# along the boundary stops at the narrow gap beside the goal (where the tolerance lets it
# through) rather than wrapping the disk beyond it.
GOAL_ON_A_BOUNDARY = {
    "random-231": [
        (8.906149571642981, -0.24873946688200202, 1.1217754151351227),
        (8.312814927924059, 0.041248477187840304, 0.7234861584169443),
        (8.568199874558163, 0.7845978243344236, 0.7273761797741218),
        (9.606194312577362, 1.1768461968771589, 0.20255962992003687),
        (11.249541803247208, -1.636125064832597, 0.8162072478717319),
        (8.546880674226948, -1.95286267860903, 0.6778312993280619),
        (9.922194857905755, 0.9758941350180073, 0.8892324487279051),
    ],
    "random-389": [
        (9.563985605181283, -0.013799251108612345, 0.43623270374914563),
        (8.524580786980355, 1.456041677674233, 0.5547437528122612),
        (9.393806606885274, 0.3446383409246643, 0.6730074758778406),
        (9.185968776184714, 0.7745507144998935, 0.44220897212925003),
        (9.894455334471346, -1.946596263587728, 0.2560100371423893),
        (10.283450949943472, 0.008970829591236185, 0.28359287157369023),
    ],
}


@pytest.mark.parametrize("name", sorted(GOAL_ON_A_BOUNDARY))
def test_goal_on_a_boundary_in_a_pocket_is_reached_near_the_optimum(name):
    problem = Problem.from_disks([0.0, 0.0], [10.0, 0.0], np.array(GOAL_ON_A_BOUNDARY[name]))
    assert problem.endpoint_status() is None
    optimum = OPTIMAL.plan(problem)
    plan = PLUS.plan(problem)
    assert_sound(problem, plan, optimum)
    assert plan.stats["fallback"] == 0, plan.stats["fallback_reason"]
    assert plan.length <= optimum.length * 1.05


@pytest.mark.slow
def test_generated_maps_with_clusters_are_safe_and_complete():
    from archie_sim.scenario.generate import generate_scenarios

    for scenario in generate_scenarios(40, (5, 120), clusters=3, seed=7):
        problem = scenario.problem()
        optimum = OPTIMAL.plan(problem)
        plan = PLUS.plan(problem)
        if optimum.solved:
            assert_sound(problem, plan, optimum)
            assert plan.stats["fallback"] == 0, f"{scenario.name}: {plan.stats['fallback_reason']}"
        else:
            assert plan.status is optimum.status


# ---------------------------------------------------------------- regressions
# Random maps where earlier versions took a long way round: a viewpoint inside a neighbour's
# polygon band (1008), a detour waypoint shadowing a direct one (1411), a zigzag corner (390).
REGRESSIONS = {
    "random-1008": (
        [0.0, 0.0],
        [10.0, 1.648064],
        [
            [0.441801, -1.647682, 0.540265],
            [0.441801, -1.647682, 0.540265],
            [0.441801, -1.647682, 0.270132],
            [2.090295, 3.873944, 0.13313],
            [1.510408, -1.667021, 1.295945],
            [1.876672, 0.302261, 0.393724],
            [4.567999, -0.402015, 0.551702],
            [6.547044, 2.92379, 1.10719],
            [8.088119, -2.706243, 1.311267],
            [1.378672, -3.749985, 1.391375],
            [6.502111, -2.097231, 0.723513],
            [1.852086, 1.268289, 0.199473],
            [6.717482, 1.837539, 0.72363],
            [2.832382, 0.424804, 1.428205],
        ],
    ),
    "random-1411": (
        [0.0, 0.0],
        [10.0, 1.563388],
        [
            [3.206049, 0.253412, 0.846624],
            [4.624248, -0.554468, 0.166188],
            [5.317456, -0.380395, 0.237858],
            [6.129917, 1.125539, 0.788195],
            [9.926124, -1.904565, 0.622437],
            [3.71881, 2.558953, 0.912203],
            [3.603308, 0.062193, 0.436062],
            [6.840075, 1.368214, 0.01659],
            [0.480237, 3.271448, 0.146248],
            [2.603575, 0.268934, 1.372902],
            [2.17044, 2.021927, 0.372651],
            [3.990953, 1.200308, 1.134057],
            [6.58038, 3.730793, 1.19812],
            [5.93219, -0.471671, 0.269759],
        ],
    ),
    "random-390": (
        [0.0, 0.0],
        [10.0, -2.63412],
        [
            [0.674736, -1.133221, 0.181357],
            [5.192082, 3.317483, 0.679426],
            [3.620845, 2.008846, 0.226175],
            [6.406451, -2.947893, 1.168655],
            [5.213995, -1.113368, 0.748364],
            [0.808022, -1.602178, 0.24229],
            [0.242143, 1.654077, 1.173846],
            [9.75739, 2.474569, 0.911236],
            [6.060989, -3.110638, 1.330871],
            [7.671263, -2.587081, 0.0891],
            [7.935372, 2.35183, 1.459564],
            [6.80511, -1.258579, 0.178938],
            [7.827912, -1.724853, 0.904394],
            [6.32158, -0.213724, 1.147231],
            [5.321762, 1.230761, 0.596636],
            [4.576644, -0.533534, 1.009337],
            [4.688191, 0.614217, 0.071938],
            [3.219824, 3.081466, 1.314537],
            [9.138112, -2.170914, 0.29536],
            [6.274767, 2.769085, 0.383877],
            [8.929447, -0.49888, 1.084516],
            [9.596373, 2.654552, 0.757557],
            [4.476, 1.623437, 0.05645],
            [3.092564, -3.142969, 0.29946],
        ],
    ),
}


@pytest.mark.parametrize("name", sorted(REGRESSIONS))
def test_regression_maps_are_near_optimal(name):
    start, goal, disks = REGRESSIONS[name]
    problem = Problem.from_disks(start, goal, disks)
    optimum = OPTIMAL.plan(problem)
    plan = PLUS.plan(problem)
    assert_sound(problem, plan, optimum)
    assert plan.stats["fallback"] == 0
    assert plan.length <= optimum.length * 1.01


# ---------------------------------------------------------------- large maps: the grid path
@functools.cache
def large_maps() -> tuple:
    """Generated maps of 48 to 160 disks, walls and traps among them: bintree-plus tests its
    segments through the grid (`grid_from=48`) on every one."""
    from archie_sim.scenario.generate import generate_scenarios

    return tuple(generate_scenarios(6, (48, 160), clusters=3, seed=11))


@pytest.mark.parametrize("index", range(6))
def test_large_map_is_planned_through_the_grid_without_fallback(index):
    problem = large_maps()[index].problem()
    assert problem.n_disks >= PLUS.grid_from
    optimum = OPTIMAL.plan(problem)
    plan = PLUS.plan(problem)
    assert_sound(problem, plan, optimum)
    assert plan.stats["fallback"] == 0, plan.stats["fallback_reason"]
    assert plan.stats["nodes_expanded"] > 0  # a real search, not the straight line
    assert plan.length <= optimum.length * 1.01
    without_grid = BintreePlusPlanner(grid_from=10**9).plan(problem)
    assert without_grid.stats["fallback"] == 0
    np.testing.assert_array_equal(plan.waypoints, without_grid.waypoints)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(disks=st.lists(disk, min_size=1, max_size=14), gy=st.floats(-2.0, 2.0))
def test_property_grid_walk_agrees_with_the_exact_checker(disks, gy):
    """The grid-walk blocking test (used on large maps) forced on small ones: bintree-plus's
    own path (no fallback), the very plan of the plain-Python blocking test."""
    problem = Problem.from_disks([0.0, 0.0], [10.0, gy], np.array(disks).reshape(-1, 3))
    plan = BintreePlusPlanner(grid_from=1).plan(problem)
    if problem.endpoint_status() is not None:
        assert plan.status is problem.endpoint_status()
        return
    optimum = OPTIMAL.plan(problem)
    if not optimum.solved:
        assert plan.status is optimum.status
        assert plan.stats["fallback"] == 1  # only optimal proves no_path
        return
    assert_sound(problem, plan, optimum)
    assert plan.stats["fallback"] == 0, plan.stats["fallback_reason"]
    plain = PLUS.plan(problem)
    assert plain.stats["fallback"] == 0
    np.testing.assert_array_equal(plan.waypoints, plain.waypoints)


@pytest.mark.parametrize(
    ("overlap", "together"),
    [(0.0, False), (0.5e-9, False), (2e-9, True), (0.1, True)],
)
def test_clusters_join_disks_only_when_they_overlap_by_more_than_the_tolerance(overlap, together):
    # disks that touch, or overlap by less than TOL, leave a passage the checker allows
    centres = np.array([[0.0, 0.0], [2.0 - overlap, 0.0]])
    clusters = DiskClusters(centres, np.array([1.0, 1.0]))
    assert (clusters.label(0) == clusters.label(1)) is together


# Maps where bintree-plus's own path is longer than 1.05 x the optimum (found by the property
# test above with many more examples than it runs by default; the paths must squeeze between two
# different clusters, or through a gap that is listed on one side only, which the choice of a
# cluster's outer vertices cannot produce). Known and not fixed yet: each must still fail, so
# that a fix shows here (strict) and the case moves into the property test's examples.
KNOWN_SHORTFALLS = [
    ([(1, -1, 1), (1, -2, 1), (2, 0, 1), (2, 2.5, 1.125), (3.5, 0.5, 1), (4.5, 2, 1), (0.75, 0, 0.40625)], 0.0),
    ([(1, -1, 1), (2, 2, 1), (1.484375, 0, 0.7421875), (0.5, 1.4453125, 1)], 0.0),
    ([(2, 1.5, 0.75), (3, 0, 1), (1.75, 0.25, 0.5)], 2.0),
]


@pytest.mark.xfail(strict=True, reason="known: bintree-plus > 1.05 x optimal between clusters (see KNOWN_SHORTFALLS)")
@pytest.mark.parametrize(("disks", "gy"), KNOWN_SHORTFALLS)
def test_known_shortfalls_between_clusters(disks, gy):
    problem = Problem.from_disks([0.0, 0.0], [10.0, gy], np.array(disks, dtype=float).reshape(-1, 3))
    plan, optimum = PLUS.plan(problem), OPTIMAL.plan(problem)
    assert_sound(problem, plan, optimum)
    assert plan.stats["fallback"] == 0 and plan.length <= optimum.length * 1.05 + 1e-9
