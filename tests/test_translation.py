"""The same map moved far from the origin gives the same answers (issue 14, item 1).

Planners plan in the world's local frame (`planner.problem.local_origin`) and report in the
user's; the exact checker computes in the same frame. Compared: statuses, lengths (1e-9
relative), the checker's verdicts, ratios, and the end points of the waypoints (in the user's
frame).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from archie_sim.runner import run_one
from archie_sim.scenario import Scenario
from archie_sim.scenario.generate import generate_scenarios
from planner import registry
from planner.check import pieces_clearance, polyline_clearance
from planner.problem import Arc, Problem, Segment, local_origin

DETERMINISTIC = ["bintree", "bintree-plus", "optimal", "grid-astar"]
OFFSETS = [1e6, 1e7]
RELATIVE = {"bintree": 1e-9, "bintree-plus": 1e-9, "optimal": 1e-9, "grid-astar": 1e-9}
"""The local map at an offset is the map at 0 shifted by up to half a power of two and rounded
to about 1e-9 m: grid-astar builds its grid from its own low corner and decides among grid paths
by integers only (`planner.peers.grid_astar`), so it agrees as closely as the exact planners."""


def moved(scenario: Scenario, offset: float, name: str | None = None) -> Scenario:
    """`scenario` with start, goal and every obstacle moved by `offset` metres in x and y."""
    return dataclasses.replace(
        scenario,
        name=name or scenario.name,
        start=(scenario.start[0] + offset, scenario.start[1] + offset),
        goal=(scenario.goal[0] + offset, scenario.goal[1] + offset),
        obstacles=tuple((x + offset, y + offset, r) for x, y, r in scenario.obstacles),
    )


def test_issue_reproducer_far_from_the_origin():
    """The issue's 3-disk map moved by 1e9 m: `optimal` gave 5.461 m instead of 4.882 m and the
    checker called its path a collision; bintree-plus then scored a ratio of 0.894."""
    base = Scenario(
        name="three",
        start=(0.0, 0.0),
        goal=(4.845, 0.333),
        obstacles=((1.866, 0.604, 0.517), (5.493, -1.481, 0.224), (2.742, 1.445, 0.12)),
    )
    near = {name: run_one(base, name).result for name in ("optimal", "bintree-plus")}
    assert near["optimal"].path_length_m == pytest.approx(4.882, abs=5e-4)
    far_scenario = moved(base, 1e9)
    for name in ("optimal", "bintree-plus", "bintree", "grid-astar"):
        far = run_one(far_scenario, name).result
        assert far.status == "solved", name
        assert not far.collides, f"{name}: the checker calls a touching path a collision at 1e9 m"
        assert far.ratio >= 1.0 - 1e-12, f"{name}: ratio {far.ratio} below 1"
    far = {name: run_one(far_scenario, name).result for name in ("optimal", "bintree-plus")}
    # 1e9 m rounds every input coordinate to 1.2e-7 m: the answer moves by about that much
    for name, row in far.items():
        assert row.path_length_m == pytest.approx(near[name].path_length_m, rel=1e-7), name


def test_local_origin_is_exact_and_zero_near_the_origin():
    centres = np.array([[1.866, 0.604], [5.493, -1.481], [2.742, 1.445]])
    radii = np.array([0.7, 0.4, 0.3])
    assert not np.any(local_origin(centres, radii))  # near zero: planned in the user's coordinates
    assert not np.any(local_origin(np.zeros((0, 2)), np.zeros(0)))
    for offset in (1e6, 1e7, 1e9, -3.3e7, 1e12):
        far = centres + offset
        origin = local_origin(far, radii)
        local = far - origin
        assert np.array_equal(local + origin, far)  # the subtraction is exact
        assert np.all(np.abs(local) < 200.0)  # of the order of the map's size


def cases() -> list[Scenario]:
    from archie_sim.scenario import SEED_DIR, load_scenarios

    generated = generate_scenarios(6, (10, 70), seed=14) + generate_scenarios(2, 60, clusters=4, seed=15)
    return load_scenarios([SEED_DIR]) + generated


@pytest.fixture(scope="module")
def near_answers():
    """Every deterministic planner's row and plan on every case at offset 0."""
    out = {}
    for scenario in cases():
        reference = run_one(scenario, "optimal")
        out[scenario.name] = (
            scenario,
            {name: run_one(scenario, name, reference=reference.plan) for name in DETERMINISTIC},
        )
    return out


@pytest.mark.parametrize("offset", OFFSETS)
def test_every_deterministic_planner_answers_the_same_far_away(near_answers, offset):
    differences = []
    for scenario, rows in near_answers.values():
        far_scenario = moved(scenario, offset)
        reference = run_one(far_scenario, "optimal")
        for name in DETERMINISTIC:
            near = rows[name]
            far = run_one(far_scenario, name, reference=reference.plan)
            a, b = near.result, far.result
            label = f"{scenario.name} {name} at {offset:g} m"
            if a.status != b.status:
                differences.append(f"{label}: status {a.status} -> {b.status}")
                continue
            if a.collides != b.collides:
                differences.append(f"{label}: collides {a.collides} -> {b.collides}")
            relative = RELATIVE[name]
            if a.path_length_m is not None and abs(b.path_length_m - a.path_length_m) > relative * a.path_length_m:
                differences.append(f"{label}: length {a.path_length_m!r} -> {b.path_length_m!r}")
            if a.ratio is not None and abs(b.ratio - a.ratio) > 2 * relative * a.ratio:
                differences.append(f"{label}: ratio {a.ratio!r} -> {b.ratio!r}")
            if near.plan.solved:
                # (a symmetric map may be passed on the other side: same length, mirrored path)
                assert np.array_equal(far.plan.waypoints[0], far_scenario.start), label
                assert np.array_equal(far.plan.waypoints[-1], far_scenario.goal), label
    assert not differences, "\n".join(differences)


def test_the_checker_is_translation_invariant():
    """A path that touches a disk, written down 1e7 m away, is not a collision; one that
    enters it by a millimetre still is."""
    problem = Problem.from_disks([0.0, 0.0], [4.0, 0.0], [[2.0, 1.0, 1.0]])
    touching = np.array([[0.0, 0.0], [4.0, 0.0]])
    entering = np.array([[0.0, 0.0], [2.0, 0.001], [4.0, 0.0]])
    for offset in (0.0, 1e6, 1e7, 1e9):
        centres = problem.centres + offset
        assert not polyline_clearance(touching + offset, centres, problem.radii).collides, offset
        assert polyline_clearance(entering + offset, centres, problem.radii).collides, offset
        value = polyline_clearance(touching + offset, centres, problem.radii).value
        assert abs(value) < 1e-6, offset


def test_a_moved_problem_is_planned_in_its_local_frame():
    problem = Problem.from_disks([1e7, 1e7], [1e7 + 4.0, 1e7], [[1e7 + 2.0, 1e7 + 0.1, 1.0]])
    local = problem.local()
    assert np.all(np.abs(local.centres) < 100.0)
    assert local.world is problem.world.local  # made once per world
    plan = registry.make("optimal").plan(problem)
    assert plan.solved and np.array_equal(plan.waypoints[0], problem.start)
    for piece in plan.pieces:
        assert np.all(np.abs(piece.a - 1e7) < 100.0)  # pieces reported in the user's frame


def test_the_simulation_runs_in_the_local_frame():
    """fig87 moved by 1e6 m: PyBullet's single-precision geometry would see the map to about
    6 cm; built in the local frame, the run is the same (trajectory reported in the user's)."""
    from archie_sim.scenario import SEED_DIR, load_scenario

    pytest.importorskip("pybullet")
    scenario = load_scenario(SEED_DIR / "fig87.yaml")
    near = run_one(scenario, "optimal", simulate=True)
    far = run_one(moved(scenario, 1e6), "optimal", simulate=True)
    assert near.result.sim_status == "reached"
    assert far.result.sim_status == near.result.sim_status
    assert far.result.sim_contacts == near.result.sim_contacts
    assert far.result.sim_min_clearance_m == pytest.approx(near.result.sim_min_clearance_m, abs=1e-6)
    assert far.result.sim_path_length_m == pytest.approx(near.result.sim_path_length_m, rel=1e-6)
    assert far.sim.trajectory.shape == near.sim.trajectory.shape
    assert np.allclose(far.sim.trajectory[:, 1:3] - 1e6, near.sim.trajectory[:, 1:3], rtol=0, atol=1e-6)


def test_the_checker_computes_in_the_local_frame():
    """Coordinates on a 2^-10 m grid moved by 2^30 m are exact, so the clearance must be the
    one computed near zero; in the user's frame the foot of the perpendicular alone would be
    rounded to 1.2e-7 m."""
    waypoints = np.array([[0.0, 0.0], [4.0, 0.5], [6.25, -1.0]])
    centres = np.array([[2.125, 1.75], [5.0, -2.5]])
    radii = np.array([1.0, 0.75])
    near = polyline_clearance(waypoints, centres, radii)
    offset = 2.0**30
    far = polyline_clearance(waypoints + offset, centres + offset, radii)
    assert (far.disk, far.element) == (near.disk, near.element)
    assert abs(far.value - near.value) < 1e-12
    pieces = [Segment(waypoints[0], waypoints[1]), Arc(np.array([5.0, 0.5]), 1.0, math.pi, math.pi / 2)]
    moved_pieces = [
        Segment(waypoints[0] + offset, waypoints[1] + offset),
        Arc(np.array([5.0, 0.5]) + offset, 1.0, math.pi, math.pi / 2),
    ]
    near, far = pieces_clearance(pieces, centres, radii), pieces_clearance(moved_pieces, centres + offset, radii)
    assert (far.disk, far.element) == (near.disk, near.element)
    assert abs(far.value - near.value) < 1e-12
