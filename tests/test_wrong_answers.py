"""Answers that must be right at the edges: a checker that fails closed on NaN, a load-time
range for coordinates, points within the tolerance of a boundary, and narrow passages."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from archie_sim.cli import main
from archie_sim.errors import ScenarioError
from archie_sim.runner import run_one
from archie_sim.scenario import Scenario, parse_scenario
from planner.check import pieces_clearance, polyline_clearance
from planner.problem import TOL, Arc, Problem, Segment
from planner.registry import parse_config

# ---------------------------------------------------------------- item 2: NaN fails closed

HUGE = {"start": (0.0, 0.0), "goal": (1.0e200, 0.0), "obstacles": ((5.0e199, 0.0, 1.0),)}


def test_a_nan_clearance_collides():
    clearance = polyline_clearance([[0.0, 0.0], [1.0e200, 0.0]], [[5.0e199, 0.0]], [1.0])
    assert np.isnan(clearance.value)
    assert clearance.collides
    exact = pieces_clearance((Segment([0.0, 0.0], [1.0e200, 0.0]),), [[5.0e199, 0.0]], [1.0])
    assert np.isnan(exact.value) and exact.collides


def test_a_nan_inside_a_path_of_pieces_is_not_hidden_by_later_pieces():
    pieces = (Segment([0.0, 0.0], [1.0e200, 0.0]), Arc([0.0, 10.0], 1.0, 0.0, 1.0))
    clearance = pieces_clearance(pieces, [[5.0e199, 0.0], [0.0, 10.0]], [1.0, 0.5])
    assert np.isnan(clearance.value) and clearance.collides and clearance.element == 0


def test_no_disks_never_collides_and_finite_clearances_are_unchanged():
    assert not polyline_clearance([[0, 0], [1, 0]], np.zeros((0, 2)), []).collides
    assert not polyline_clearance([[0, 0], [4, 0]], [[2, 1]], [1.0]).collides  # touching
    assert polyline_clearance([[0, 0], [4, 0]], [[2, 1]], [1.0 + 2e-9]).collides


@pytest.mark.parametrize("planner", ["bintree", "bintree-plus", "optimal"])
def test_the_row_of_a_path_with_an_unchecked_clearance_collides(planner):
    scenario = Scenario(name="huge", hip_length=0.0, margin=0.0, **HUGE)  # built in code: no loader
    result = run_one(scenario, planner).result
    assert result.status == "solved"
    assert result.collides, "a NaN clearance must never pass"
    assert "not finite" in result.error or "nan" in result.error


HUGE_FILE = """\
name: huge
start: [0, 0]
goal: [1.0e+200, 0]
robot: {hip_length: 0, margin: 0}
obstacles:
  - [5.0e+199, 0, 1]
"""


@pytest.mark.parametrize(
    "text, message",
    [
        (HUGE_FILE, "huge.yaml: goal[0]: must be within +-1e+12 m, got 1e+200"),
        (
            HUGE_FILE.replace("goal: [1.0e+200, 0]", "goal: [1, 0]"),
            "huge.yaml: obstacles[0][0]: must be within +-1e+12 m, got 5e+199",
        ),
        (
            HUGE_FILE.replace("goal: [1.0e+200, 0]", "goal: [1, 0]").replace("[5.0e+199, 0, 1]", "[5, 0, -2.0e+12]"),
            "huge.yaml: obstacles[0][2]: must be within +-1e+12 m, got -2000000000000.0",
        ),
        (
            HUGE_FILE.replace("goal: [1.0e+200, 0]", "goal: [1, 0]").replace("hip_length: 0", "hip_length: 1.7e+308"),
            "huge.yaml: robot.hip_length: must be within +-1e+12 m, got 1.7e+308",
        ),
        (
            HUGE_FILE.replace("goal: [1.0e+200, 0]", "goal: [1, 0]").replace("margin: 0", "margin: 1.0e+13"),
            "huge.yaml: robot.margin: must be within +-1e+12 m, got 10000000000000.0",
        ),
        # each number in range, the planning radius beyond it once inflated
        (
            HUGE_FILE.replace("goal: [1.0e+200, 0]", "goal: [1, 0]")
            .replace("hip_length: 0", "hip_length: 1.0e+12")
            .replace("[5.0e+199, 0, 1]", "[5, 0, 6.0e+11]"),
            "huge.yaml: obstacles[0][2]: planning radius r + hip_length / 2 + margin = 1100000000000.0 m "
            "exceeds 1e+12 m",
        ),
    ],
)
def test_coordinates_beyond_the_supported_range_are_refused_at_load_time(text, message):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text, "huge.yaml")
    assert str(info.value) == message


def test_the_range_limit_itself_is_accepted():
    text = HUGE_FILE.replace("[1.0e+200, 0]", "[1.0e+12, -1.0e+12]").replace("[5.0e+199, 0, 1]", "[-1.0e+12, 0, 1]")
    scenario = parse_scenario(text, "edge.yaml")
    assert scenario.goal == (1e12, -1e12)


def test_plan_on_a_huge_file_is_one_line_and_exit_2(tmp_path, capsys):
    path = tmp_path / "huge.yaml"
    path.write_text(HUGE_FILE)
    assert main(["plan", str(path), "--planner", "optimal"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"archie-sim plan: {path}: goal[0]: must be within +-1e+12 m, got 1e+200"]


# ---------------------------------------------------------------- item 3: within TOL of a boundary

PLANNERS = {name: parse_config(name).make() for name in ("bintree", "bintree-plus", "optimal", "grid-astar")}
DISK = [1.0, 0.0, 0.5]


def test_a_start_a_picometre_inside_a_disk_is_on_its_boundary():
    problem = Problem.from_disks([0.500000000001, 0.0], [2.5, 0.05], [DISK])
    for name, planner in PLANNERS.items():
        plan = planner.plan(problem)
        assert plan.solved, (name, plan.status, plan.message)
        assert not polyline_clearance(plan.waypoints, problem.centres, problem.radii).collides, name
    assert PLANNERS["optimal"].plan(problem).length == pytest.approx(2.3536551658875715, abs=1e-9)


def _boundary_pair(theta, inward, far, swap):
    """The problem with an end point exactly on the disk's boundary (up to rounding) at angle
    `theta` and the same with that point moved `inward` metres towards the centre."""
    r = DISK[2]
    on = [DISK[0] + r * math.cos(theta), DISK[1] + r * math.sin(theta)]
    off = [DISK[0] + (r - inward) * math.cos(theta), DISK[1] + (r - inward) * math.sin(theta)]
    ends = (lambda point: (far, point)) if swap else (lambda point: (point, far))
    return Problem.from_disks(*ends(on), [DISK]), Problem.from_disks(*ends(off), [DISK])


def _check_boundary_behaviour(theta, inward, far, swap):
    exact, inside = _boundary_pair(theta, inward, far, swap)
    assert inside.endpoint_status() is None  # the tolerance calls it valid ...
    reference = PLANNERS["optimal"].plan(exact)
    assert reference.solved
    for name, planner in PLANNERS.items():  # ... so every planner treats it as on the boundary
        on, off = planner.plan(exact), planner.plan(inside)
        assert off.status == on.status, (name, on.status, off.status, off.message)
        assert off.solved, (name, off.status, off.message)
        assert off.length >= reference.length - 1e-8, name
        if name in ("bintree", "optimal"):
            assert off.length == pytest.approx(on.length, abs=1e-6), name
        # bintree-plus may take the other side where its coarse tree sees two near-equal ways
        # (from the top of the disk to a goal below it); grid-astar's shortcuts are
        # resolution-limited: both are held to their quality, not to the same path
        if name != "bintree":  # bintree keeps the seed's flaw 1 (unchecked legs)
            clearance = polyline_clearance(off.waypoints, inside.centres, inside.radii)
            assert clearance.value >= -TOL, (name, clearance)
        if name == "bintree-plus":
            assert off.stats["fallback"] == 0
            assert off.length <= 1.05 * reference.length
    assert PLANNERS["optimal"].plan(inside).length == pytest.approx(reference.length, abs=1e-8)


boundary_cases = {
    "theta": st.floats(0.0, 2 * math.pi),
    "inward": st.one_of(st.just(0.0), st.floats(0.0, 0.999 * TOL), st.just(1e-12), st.just(0.999 * TOL)),
    "far": st.sampled_from([(2.5, 0.05), (-1.0, 0.3), (1.0, -2.0), (3.0, 2.0), (0.2, 0.9)]),
    "swap": st.booleans(),
}


@settings(max_examples=100, deadline=None)
@given(**boundary_cases)
def test_every_planner_treats_a_point_within_tol_inside_as_on_the_boundary(theta, inward, far, swap):
    _check_boundary_behaviour(theta, inward, far, swap)


@pytest.mark.slow
@settings(max_examples=800, deadline=None)
@given(**boundary_cases)
def test_every_planner_treats_a_point_within_tol_inside_as_on_the_boundary_many(theta, inward, far, swap):
    _check_boundary_behaviour(theta, inward, far, swap)


def test_grid_astar_leaves_a_start_on_a_boundary_at_every_angle():
    for degree in range(360):
        theta = math.radians(degree)
        start = [DISK[0] + DISK[2] * math.cos(theta), DISK[1] + DISK[2] * math.sin(theta)]
        plan = PLANNERS["grid-astar"].plan(Problem.from_disks(start, [2.5, 0.05], [DISK]))
        assert plan.solved, (degree, plan.status, plan.message)


# ---------------------------------------------------------------- item 4: narrow passages

PLUS, OPTIMAL = PLANNERS["bintree-plus"], PLANNERS["optimal"]


def _through_the_gap(start, goal, disks):
    problem = Problem.from_disks(start, goal, disks)
    best, plan = OPTIMAL.plan(problem), PLUS.plan(problem)
    assert best.solved and plan.solved
    assert plan.stats["fallback"] == 0, plan.stats  # the tree itself, not the exact search
    assert polyline_clearance(plan.waypoints, problem.centres, problem.radii).value >= -TOL
    return plan.length / best.length, best


def test_bintree_plus_passes_a_tenth_of_a_millimetre_gap_between_two_large_disks():
    ratio, best = _through_the_gap([-5, 1], [9, -1], [[2, 10.00005, 10], [2, -10.00005, 10]])
    assert best.length == pytest.approx(14.153, abs=1e-3)  # through the gap (around: 52.4 m)
    assert 1.0 - 1e-12 <= ratio <= 1.0005


def test_bintree_plus_passes_between_two_disks_touching_at_a_point():
    ratio, best = _through_the_gap([0, 0.2], [4, -0.2], [[2, 0.5, 0.5], [2, -0.5, 0.5]])
    assert best.length == pytest.approx(4.020, abs=1e-3)  # through the contact point
    assert 1.0 - 1e-12 <= ratio <= 1.0005


@pytest.mark.timeout(60)
def test_optimal_ends_on_disks_overlapping_by_less_than_tol():
    # its circumscribed polygon used to be refined without end near the 5e-10 m overlap
    r1, r2, rot = 2.380043280715331, 5.665926309688803, 4.4798711060217675
    centre = (r1 + r2 - 5e-10) * np.array([math.cos(rot), math.sin(rot)])
    problem = Problem.from_disks(
        [7.365474463161909, -4.404337472728675], [-8.547027529869816, -0.5853113521841575], [[0, 0, r1], [*centre, r2]]
    )
    plan = OPTIMAL.plan(problem)
    assert plan.solved, plan.message
    assert polyline_clearance(plan.waypoints, problem.centres, problem.radii).value >= -TOL


def _two_disk_gap(r1, r2, gap, rotation, across, offsets):
    """Two disks `gap` metres apart (negative: overlapping) along the direction `rotation`,
    start and goal `across` metres to either side of the gap, shifted by `offsets` along it."""
    u = np.array([math.cos(rotation), math.sin(rotation)])
    n = np.array([-u[1], u[0]])
    middle = (r1 + 0.5 * gap) * u
    scale = min(r1, r2)
    start = middle + across * scale * n + offsets[0] * scale * u
    goal = middle - across * scale * n + offsets[1] * scale * u
    return start, goal, [[0.0, 0.0, r1], [*((r1 + r2 + gap) * u), r2]]


gap_cases = {
    "r1": st.floats(0.2, 10.0),
    "r2": st.floats(0.2, 10.0),
    "gap": st.sampled_from([-0.9 * TOL, -1e-10, 0.0, 1e-10, 1e-6, 1e-4, 1e-3, -1e-6]),
    "rotation": st.floats(0.0, 2 * math.pi),
    "across": st.floats(0.75, 4.5),
    "offsets": st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3)),
}


def _check_gap(r1, r2, gap, rotation, across, offsets):
    start, goal, disks = _two_disk_gap(r1, r2, gap, rotation, across, offsets)
    problem = Problem.from_disks(start, goal, disks)
    if problem.endpoint_status() is not None:
        return
    best, plan = OPTIMAL.plan(problem), PLUS.plan(problem)
    assert best.solved and plan.solved
    assert plan.stats["fallback"] == 0, plan.stats
    clearance = polyline_clearance(plan.waypoints, problem.centres, problem.radii)
    assert clearance.value >= -TOL, clearance  # never through disks overlapping by more than TOL
    assert plan.length <= 1.005 * best.length  # bintree-plus's usual quality, through the gap or not


@settings(max_examples=200, deadline=None)
@given(**gap_cases)
def test_bintree_plus_finds_narrow_passages_between_two_disks(r1, r2, gap, rotation, across, offsets):
    _check_gap(r1, r2, gap, rotation, across, offsets)


@pytest.mark.xfail(strict=True, reason="known: bintree-plus 1.17 x optimal past a 1e-10 m gap beside a large disk")
def test_known_shortfall_past_a_gap_beside_a_large_disk():
    """Found by the property test above on a random draw (CI, 2026-12-15), also on the code of
    the previous session: a 7.5 m disk 1e-10 m from a 0.2 m one, the start and goal 3.5 m across;
    bintree-plus's path is 1.665 m against the optimum's 1.423 m. Known, not fixed yet."""
    _check_gap(7.5, 0.203125, 1e-10, 0.0, 3.5, (0.0, -0.15625))


@pytest.mark.slow
@settings(max_examples=1500, deadline=None)
@given(**gap_cases)
def test_bintree_plus_finds_narrow_passages_between_two_disks_many(r1, r2, gap, rotation, across, offsets):
    _check_gap(r1, r2, gap, rotation, across, offsets)


@pytest.mark.parametrize(
    "case",
    [
        (0.25, 6.0, -9e-10, 5.8125, 4.0, (0.0, 0.25)),  # along a large disk, past a small one
        (0.203125, 0.30078125, -9e-10, 0.0, 0.75, (0.125, 0.203125)),  # a walk stopped at the overlap
    ],
)
def test_disks_overlapping_by_less_than_tol_are_not_one_obstacle(case):
    ratio, _best = _through_the_gap(*_two_disk_gap(*case))
    assert ratio <= 1.0005
