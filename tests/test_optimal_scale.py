"""`optimal`'s accelerations for large maps give the plain search's answers.

`visibility` (departures only towards circles that can be visible, from blocked tangent-ray
intervals) and `spatial_index` (reduction and neighbours from nearby disks) must not change
any answer: each map is planned with both on and with both off, on one shared world for the
accelerated planner (two queries, so the second reuses the first's departures) and on a
fresh world for the plain one.
"""

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from archie_sim.scenario.generate import generate_scenarios
from planner import optimal as optimal_module
from planner.geometry import segments_enter_disks
from planner.optimal import OptimalPlanner, reduce_disks
from planner.problem import TOL, Arc, Problem, Query, World

REPO = Path(__file__).resolve().parents[1]
FAST = OptimalPlanner()
PLAIN = OptimalPlanner(visibility=False, spatial_index=False)


def compare_on_maps(count: int, n_disks: int, seed: int) -> None:
    worst = 0.0
    for clusters in (0, 5):
        for scenario in generate_scenarios(count // 2, n_disks, clusters=clusters, seed=seed):
            problem = scenario.problem()
            world = World(problem.centres, problem.radii)
            for start, goal in ((problem.start, problem.goal), (problem.goal, problem.start)):
                fast = FAST.plan(Problem(world=world, query=Query(start, goal)))
                plain = PLAIN.plan(Problem(world=World(problem.centres, problem.radii), query=Query(start, goal)))
                assert fast.status is plain.status, (scenario.name, fast.message, plain.message)
                if plain.solved:
                    rel = abs(fast.length - plain.length) / plain.length
                    worst = max(worst, rel)
                    assert rel <= 1e-9, (scenario.name, fast.length, plain.length)
            # the accelerated search made fewer departures than the plain one
            assert fast.stats["expanded"] <= plain.stats["expanded"]
    assert worst <= 1e-9


def test_accelerations_change_no_answer_300_disks():
    compare_on_maps(10, 300, seed=12)


@pytest.mark.slow
@pytest.mark.timeout(3600)
def test_accelerations_change_no_answer_2000_disks():
    compare_on_maps(10, 2000, seed=12)


def test_windowed_reduction_is_the_plain_one():
    rng = np.random.default_rng(3)
    centres = rng.uniform(0, 30, (3000, 2))
    radii = rng.uniform(0.0, 1.5, 3000)
    centres[100:200] = centres[:100] + rng.uniform(-0.2, 0.2, (100, 2))  # nested and near-nested pairs
    centres[200:210], radii[200:210] = centres[:10], radii[:10]  # identical disks
    fast = reduce_disks(centres, radii)
    assert np.array_equal(fast, reduce_disks(centres, radii, windowed=False))
    assert len(fast) < 3000 - 10


def test_neighbours_from_cells_are_every_disk_entered():
    rng = np.random.default_rng(5)
    centres = rng.uniform(0, 20, (400, 2))
    radii = rng.uniform(0.2, 1.2, 400)
    problem = Problem((-1.0, -1.0), (21.0, 21.0), centres, radii)
    fast = optimal_module._Search(FAST, problem)
    plain = optimal_module._Search(PLAIN, problem)
    plain._neighbours = {}  # its own cache, not the world's
    for i in range(fast.n):
        a, b = fast.neighbours(i), plain.neighbours(i)
        assert a[0].tolist() == b[0].tolist() and a[1] == b[1]


def tangent_ray_enters(ci, ri, theta: float, s: int, length: float, centre, radius: float) -> bool:
    """The tangent ray of circle (ci, ri) at departure angle theta, orientation s, over
    `length` metres, enters the disk (centre, radius) by the segment kernel."""
    p = np.asarray(ci) + ri * np.array([math.cos(theta), math.sin(theta)])
    u = np.array([math.cos(theta + s * math.pi / 2), math.sin(theta + s * math.pi / 2)])
    return bool(
        segments_enter_disks(p[None, :], (p + length * u)[None, :], np.asarray(centre)[None, :], [radius - TOL])[0, 0]
    )


def ray_points(starts, ends, fractions, cx: float, cy: float, ri: float, t: float, s: int):
    """Points ``(x, y)`` at tangent distance t (m) along the tangent rays (orientation s) of the
    circle ``((cx, cy), ri)`` whose departure angles lie at `fractions` of each open interval
    ``(starts[k], ends[k])``, departure angles in ``[0, 2 pi]`` only (pieces reach past it)."""
    for a, b in zip(starts.tolist(), ends.tolist()):
        for f in fractions:
            theta = a + f * (b - a)
            if not (a < theta < b) or not (0.0 <= theta <= 2 * math.pi):
                continue
            yield (
                cx + ri * math.cos(theta) + t * math.cos(theta + s * math.pi / 2),
                cy + ri * math.sin(theta) + t * math.sin(theta + s * math.pi / 2),
            )


coord = st.floats(-5.0, 5.0, allow_nan=False)


@settings(max_examples=150, deadline=None)
@given(
    cx=coord,
    cy=coord,
    ri=st.floats(0.0, 2.0),
    kx=coord,
    ky=coord,
    rk=st.floats(0.01, 2.0),
    fractions=st.lists(st.floats(0.0, 1.0), min_size=1, max_size=8),
)
def test_blocked_intervals_hold_only_blocked_rays(cx, cy, ri, kx, ky, rk, fractions):
    ci = np.array([cx, cy])
    pieces = {1: ([], []), -1: ([], [])}
    reach = optimal_module._blocked_intervals(ci, ri, np.array([[kx, ky]]), np.array([rk]), pieces)
    for s in (1, -1):
        starts, ends = optimal_module._merge(*pieces[s])
        for a, b in zip(starts.tolist(), ends.tolist()):
            for f in fractions:
                theta = a + f * (b - a)
                if not (a < theta < b) or not (0.0 <= theta <= 2 * math.pi):
                    continue
                # blocked within the reported reach: a ray long enough to get that far
                assert tangent_ray_enters(ci, ri, theta, s, reach + 1e-3, (kx, ky), rk)


@settings(max_examples=100, deadline=None)
@given(
    cx=st.floats(0.5, 9.5),
    cy=st.floats(0.5, 9.5),
    ri=st.floats(0.0, 0.5),
    reach=st.floats(0.6, 30.0),
    fractions=st.lists(st.floats(0.0, 1.0), min_size=1, max_size=8),
)
def test_exit_intervals_hold_only_rays_out_of_the_box(cx, cy, ri, reach, fractions):
    box = (0.0, 0.0, 10.0, 10.0)
    pieces = {1: ([], []), -1: ([], [])}
    optimal_module._exit_intervals(np.array([cx, cy]), ri, reach, box, pieces)
    t = math.sqrt(max(reach * reach - ri * ri, 0.0))
    for s in (1, -1):
        starts, ends = optimal_module._merge(*pieces[s])
        for x, y in ray_points(starts, ends, fractions, cx, cy, ri, t, s):
            assert not (0.0 <= x <= 10.0 and 0.0 <= y <= 10.0)


def test_merge_and_inside_open_intervals():
    starts, ends = optimal_module._merge([np.array([0.5, 0.1, 2.0, 1.0])], [np.array([1.0, 0.6, 3.0, 1.5])])
    assert starts.tolist() == [0.1, 1.0, 2.0] and ends.tolist() == [1.0, 1.5, 3.0]  # 1.0 itself is not covered
    inside = optimal_module._inside(starts, ends, np.array([0.1, 0.3, 1.0, 1.2, 1.5, 2.5, 3.5]))
    assert inside.tolist() == [False, True, False, True, False, True, False]
    assert not optimal_module._full(starts, ends)
    assert optimal_module._full(*optimal_module._merge([np.array([-1.0, 3.0])], [np.array([3.5, 2 * math.pi + 1])]))


def depot_problem():
    from archie_sim.scenario import load_scenarios

    return load_scenarios([REPO / "scenarios" / "maps" / "depot" / "depot-q000.yaml"])[0].problem()


def batched_departures(planner: OptimalPlanner, problem: Problem) -> dict:
    """Every circle's departures made by `batch_departures`, in the batches `make_circle` forms."""
    search = optimal_module._Search(planner, Problem(world=World(problem.centres, problem.radii), query=problem.query))
    cells = search.prepared.cells()
    for i in range(search.n):
        if i not in search.prepared.departures:
            around = cells.square(int(cells.ix[i]), int(cells.iy[i]), optimal_module.BATCH_RING).tolist()
            todo = [j for j in around if j != i and j not in search.prepared.departures]
            search.batch_departures([i] + todo[: optimal_module.BATCH_MAX - 1])
    return search.prepared.departures


@pytest.mark.parametrize("field", ["uniform", "clusters", "depot"])
def test_batched_departures_are_the_single_circle_ones(field):
    """`batch_departures` (every circle of a map, in the batches `make_circle` forms) gives
    each circle exactly the departures `visible_departures` gives it alone, array by array:
    on generated fields, and on the depot's circle model (large wall disks: segments are
    tested by sectors there, `CORRIDOR_PAIRS`)."""
    if field == "depot":
        problem = depot_problem()
    else:
        problem = generate_scenarios(1, 300, clusters=5 if field == "clusters" else 0, seed=21)[0].problem()
    single = optimal_module._Search(
        OptimalPlanner(batch=False), Problem(world=World(problem.centres, problem.radii), query=problem.query)
    )
    made = batched_departures(FAST, problem)
    for i in range(single.n):
        alone, _ = single.visible_departures(i)
        together, _ = made[i]
        for orientation in (1, -1):
            for a, b in zip(alone[orientation], together[orientation]):
                assert a.dtype == b.dtype and np.array_equal(a, b), (i, orientation)


@pytest.mark.parametrize("reach_windows", [True, False])
def test_the_planner_with_batches_gives_the_single_circle_answers(reach_windows):
    """The batches as `make_circle` chooses them (`batch_disks=0`: on every map), with and
    without `reach_windows`, plan what the single-circle departures plan: same status, same
    waypoints."""
    batched = OptimalPlanner(batch_disks=0, reach_windows=reach_windows)
    single = OptimalPlanner(batch=False)
    for clusters in (0, 5):
        for scenario in generate_scenarios(3, 300, clusters=clusters, seed=21):
            problem = scenario.problem()
            world = World(problem.centres, problem.radii)
            for start, goal in ((problem.start, problem.goal), (problem.goal, problem.start)):
                a = batched.plan(Problem(world=world, query=Query(start, goal)))
                b = single.plan(Problem(world=World(problem.centres, problem.radii), query=Query(start, goal)))
                assert a.status is b.status, scenario.name
                assert np.array_equal(np.asarray(a.waypoints), np.asarray(b.waypoints)), scenario.name
    with pytest.raises(ValueError, match="batch_disks must not be negative"):
        OptimalPlanner(batch_disks=-1)


@pytest.mark.parametrize("field", ["uniform", "clusters", "depot"])
def test_goal_rows_give_the_per_circle_goal_departures(field):
    """`goal_rows` (the goal's tangents from every circle at once, the ones whose direction
    from the goal a nearer disk blocks dropped untested) gives every circle exactly the goal
    departures that the per-circle tangents and grid tests give, for both ends of the query;
    the filter does drop some."""
    if field == "depot":
        problem = depot_problem()
    else:
        problem = generate_scenarios(1, 600, clusters=5 if field == "clusters" else 0, seed=23)[0].problem()
    dropped = 0
    for start, goal in ((problem.start, problem.goal), (problem.goal, problem.start)):
        world = World(problem.centres, problem.radii)
        rows = optimal_module._Search(FAST, Problem(world=world, query=Query(start, goal)))
        single = optimal_module._Search(OptimalPlanner(goal_rows=False), Problem(world=world, query=Query(start, goal)))
        for i in range(rows.n):
            assert rows._goal_departures(i) == single._goal_departures(i), i
        dropped += sum(rows._goal_rows(None)[-1])
        assert rows.stats["edges_checked"] < single.stats["edges_checked"]
    assert dropped > 0


@pytest.mark.parametrize("field", ["uniform", "clusters", "depot"])
def test_envelope_changes_no_departure(field, monkeypatch):
    """`envelope` on and off give every circle the same departures, array by array, alone
    (`visible_departures`) and in batches (`batch_departures`); on, fewer segments reach the
    exact test."""
    if field == "depot":
        problem = depot_problem()
    else:
        problem = generate_scenarios(1, 400, clusters=5 if field == "clusters" else 0, seed=29)[0].problem()
    tested = {"sectors": 0, "cells": 0}
    sectors, cells_test = optimal_module._segments_free_sectors, optimal_module._segments_free_cells

    def count_sectors(ci, a, b, nc, nr):
        tested["sectors"] += len(a)
        return sectors(ci, a, b, nc, nr)

    def count_cells(cover, a, b, centres, radii):
        tested["cells"] += len(a)
        return cells_test(cover, a, b, centres, radii)

    monkeypatch.setattr(optimal_module, "_segments_free_sectors", count_sectors)
    monkeypatch.setattr(optimal_module, "_segments_free_cells", count_cells)
    counts = {}
    made = {}
    for envelope in (True, False):
        tested.update(sectors=0, cells=0)
        alone = optimal_module._Search(
            OptimalPlanner(batch=False, envelope=envelope),
            Problem(world=World(problem.centres, problem.radii), query=problem.query),
        )
        batched = optimal_module._Search(
            OptimalPlanner(envelope=envelope), Problem(world=World(problem.centres, problem.radii), query=problem.query)
        )
        cells = batched.prepared.cells()
        for i in range(alone.n):
            alone.prepared.departures[i] = alone.visible_departures(i)
            if i not in batched.prepared.departures:
                around = cells.square(int(cells.ix[i]), int(cells.iy[i]), optimal_module.BATCH_RING).tolist()
                todo = [j for j in around if j != i and j not in batched.prepared.departures]
                batched.batch_departures([i] + todo[: optimal_module.BATCH_MAX - 1])
        made[envelope] = (alone.prepared.departures, batched.prepared.departures)
        counts[envelope] = dict(tested)
    for which in (0, 1):
        on, off = made[True][which], made[False][which]
        assert sorted(on) == sorted(off)
        for i in off:
            for orientation in (1, -1):
                for a, b in zip(on[i][0][orientation], off[i][0][orientation]):
                    assert a.dtype == b.dtype and np.array_equal(a, b), (which, i, orientation)
    assert counts[True]["sectors"] < counts[False]["sectors"]
    if field != "depot":  # the depot's large wall disks are tested by sectors (`CORRIDOR_PAIRS`)
        assert counts[True]["cells"] < counts[False]["cells"]


@settings(max_examples=150, deadline=None)
@given(
    ri=st.floats(0.0, 2.0),
    disks=st.lists(st.tuples(st.floats(-8.0, 8.0), st.floats(-8.0, 8.0), st.floats(0.05, 1.5)), min_size=1, max_size=6),
    theta=st.floats(0.0, 2 * math.pi, exclude_max=True),
    s=st.sampled_from([1, -1]),
)
def test_envelope_holds_only_blocked_rays(ri, disks, theta, s):
    """Where `_envelope` of the blockers' intervals (as `_cover_levels` collects them) gives a
    finite distance at a departure angle, the tangent ray there, that long, enters a disk."""
    ci = np.array([0.0, 0.0])
    c = np.array([[x, y] for x, y, _ in disks])
    r = np.array([radius for _, _, radius in disks])
    pieces = {1: ([], []), -1: ([], [])}
    blockers: dict = {1: ([], [], []), -1: ([], [], [])}
    optimal_module._blocked_intervals(ci, ri, c, r, pieces, blockers)
    group = 0 if s > 0 else 1
    columns = [[np.concatenate(col) if col else np.zeros(0) for col in blockers[o]] for o in (1, -1)]
    env = optimal_module._envelope(
        *(np.concatenate([columns[0][q], columns[1][q]]) for q in range(3)),
        2,
        group=np.repeat([0, 1], [len(columns[0][0]), len(columns[1][0])]),
    )
    width = 2 * math.pi / optimal_module.ENVELOPE_BINS
    bound = env[group * optimal_module.ENVELOPE_BINS + min(int(theta / width), optimal_module.ENVELOPE_BINS - 1)]
    if math.isfinite(bound):
        length = math.sqrt(max((bound + 1e-3) ** 2 - ri * ri, 0.0))  # arrives bound + 1 mm from the centre
        assert any(tangent_ray_enters(ci, ri, theta, s, length, c[k], r[k]) for k in range(len(r)))


@pytest.mark.parametrize("field", [(80, 0), (120, 3), "depot"])
def test_coarse_levels_change_no_departure(field):
    """`coarse_levels` on and off give every circle the same departures (`visible_departures`),
    array by array, the circles the levels do not cover (sparse fields: many) among them."""
    if field == "depot":
        problem = depot_problem()
    else:
        problem = generate_scenarios(1, field[0], clusters=field[1], seed=31)[0].problem()
    searches = [
        optimal_module._Search(
            OptimalPlanner(batch=False, coarse_levels=coarse),
            Problem(world=World(problem.centres, problem.radii), query=problem.query),
        )
        for coarse in (True, False)
    ]
    uncovered = 0
    for i in range(searches[0].n):
        (on, _), (off, _) = (search.visible_departures(i) for search in searches)
        for orientation in (1, -1):
            for a, b in zip(on[orientation], off[orientation]):
                assert a.dtype == b.dtype and np.array_equal(a, b), (i, orientation)
        search = searches[1]
        cells = search.prepared.cells()
        uncovered += not search._cover_levels(search.c[i], search.rl[i], *cells.cell(search.cx[i], search.cy[i]), i)[1]
    assert uncovered > 0 or field == "depot"


@pytest.mark.parametrize("clusters", [0, 5])
def test_angular_reach_changes_no_departure(clusters, monkeypatch):
    """`angular_reach` on and off give every circle the same departures in batches, array by
    array; on, fewer disks are candidates (pairs given to `_window_reach`)."""
    problem = generate_scenarios(1, 500, clusters=clusters, seed=37)[0].problem()
    pairs = {True: 0, False: 0}
    window = optimal_module._window_reach
    made = {}
    for on in (True, False):

        def counted(ci, ri, c, r, group1, bins, on=on):
            pairs[on] += len(ci)
            return window(ci, ri, c, r, group1, bins)

        monkeypatch.setattr(optimal_module, "_window_reach", counted)
        made[on] = batched_departures(OptimalPlanner(angular_reach=on), problem)
    assert sorted(made[True]) == sorted(made[False])
    for i in made[False]:
        for orientation in (1, -1):
            for a, b in zip(made[True][i][0][orientation], made[False][i][0][orientation]):
                assert a.dtype == b.dtype and np.array_equal(a, b), (i, orientation)
    assert pairs[True] < pairs[False]


def field_queries(n_disks: int, seed: int, count: int = 2):
    """(world centres, radii, [(start, goal), ...]) of `count` generated fields per kind."""
    out = []
    for clusters in (0, 5):
        for scenario in generate_scenarios(count, n_disks, clusters=clusters, seed=seed):
            problem = scenario.problem()
            pairs = [(problem.start, problem.goal), (problem.goal, problem.start)]
            out.append((scenario.name, problem.centres, problem.radii, pairs))
    return out


@pytest.mark.parametrize("batch_disks", [0, 1500])
def test_informed_search_gives_the_plain_answers(batch_disks):
    """`informed` (the search confined to the ellipse of bintree-plus's path length) plans what
    the search without it plans, and the confined search's own answer is the one returned
    (``stats["informed"] == 1``: not the rerun without the ellipse), with batches
    (`batch_disks=0`) and single circles."""
    informed = OptimalPlanner(batch_disks=batch_disks)
    plain = OptimalPlanner(batch_disks=batch_disks, informed=False)
    confined = 0
    for name, centres, radii, pairs in field_queries(300, seed=41):
        for start, goal in pairs:
            a = informed.plan(Problem(world=World(centres, radii), query=Query(start, goal)))
            b = plain.plan(Problem(world=World(centres, radii), query=Query(start, goal)))
            assert a.status is b.status, name
            if b.solved:
                assert abs(a.length - b.length) <= 1e-9 * b.length, (name, a.length, b.length)
                assert a.stats["informed"] == 1, name
                confined += 1
    assert confined >= 6


def test_informed_search_with_the_optimum_as_bound(monkeypatch):
    """The ellipse at its tightest (the optimum's own length times 1 + 1e-9 as the bound) still
    holds the optimum: every query is answered by the confined search, the same length; a
    bound below the optimum is caught and the search without it answers."""
    plain = OptimalPlanner(informed=False)
    cases = []
    for name, centres, radii, pairs in field_queries(300, seed=43):
        for start, goal in pairs:
            reference = plain.plan(Problem(world=World(centres, radii), query=Query(start, goal)))
            if reference.solved:
                cases.append((name, centres, radii, start, goal, reference.length))
    assert len(cases) >= 6
    for factor, expect in ((1.0 + 1e-9, 1), (0.999, 0)):
        for batch_disks in (0, 1500):
            planner = OptimalPlanner(batch_disks=batch_disks)
            for name, centres, radii, start, goal, length in cases:
                monkeypatch.setattr(OptimalPlanner, "_informed_bound", lambda self, problem, b=length * factor: b)
                plan = planner.plan(Problem(world=World(centres, radii), query=Query(start, goal)))
                assert plan.solved and abs(plan.length - length) <= 1e-9 * length, (name, factor)
                assert plan.stats["informed"] == expect, (name, factor)


@settings(max_examples=150, deadline=None)
@given(
    cx=st.floats(-6.0, 6.0),
    cy=st.floats(-6.0, 6.0),
    ri=st.floats(0.0, 1.0),
    reach=st.floats(0.05, 20.0),
    foci=st.tuples(*[st.floats(-10.0, 10.0)] * 4),
    extra=st.floats(0.0, 10.0),
    fractions=st.lists(st.floats(0.0, 1.0), min_size=1, max_size=8),
)
def test_ellipse_exits_hold_only_rays_out_of_the_ellipse(cx, cy, ri, reach, foci, extra, fractions):
    """Where `_ellipse_exit_rows` says a tangent ray is out of the ellipse at distance `reach`
    from the circle's centre, its point there is outside (``|x - a| + |x - b| > length``)."""
    ax, ay, bx, by = foci
    length = math.hypot(bx - ax, by - ay) + extra
    rows = optimal_module._ellipse_exit_rows(np.array([[cx, cy]]), np.array([ri]), np.array([ri + reach]), foci, length)
    t = math.sqrt((ri + reach) ** 2 - ri * ri)
    for s in (1, -1):
        starts, ends, who = rows[s]
        assert set(who.tolist()) <= {0}
        merged = optimal_module._merge([starts], [ends])
        for x, y in ray_points(*merged, fractions, cx, cy, ri, t, s):
            assert math.hypot(x - ax, y - ay) + math.hypot(x - bx, y - by) > length


def test_ellipse_exits_cover_most_of_the_outside():
    """A circle on the ellipse's major axis with a reach past its minor semi-axis: the rays out
    of the ellipse at that distance are found, all but a few of them (checked on 2 000 angles)."""
    foci, length = (-10.0, 0.0, 10.0, 0.0), 20.5  # minor semi-axis about 2.25 m
    ci, ri, reach = np.array([[0.0, 0.0]]), np.array([0.5]), np.array([6.0])
    rows = optimal_module._ellipse_exit_rows(ci, ri, reach, foci, length)
    t = math.sqrt(reach[0] ** 2 - ri[0] ** 2)
    for s in (1, -1):
        starts, ends = optimal_module._merge([rows[s][0]], [rows[s][1]])
        theta = np.linspace(0.0, 2 * math.pi, 2000, endpoint=False)
        x = ri[0] * np.cos(theta) + t * np.cos(theta + s * math.pi / 2)
        y = ri[0] * np.sin(theta) + t * np.sin(theta + s * math.pi / 2)
        outside = np.hypot(x + 10.0, y) + np.hypot(x - 10.0, y) > length
        found = optimal_module._inside(starts, ends, theta)
        assert not (found & ~outside).any()
        assert found.sum() >= 0.9 * outside.sum() and outside.sum() > 500


@pytest.mark.parametrize("batch_disks", [0, 1500])
def test_the_informed_sets_outside_blocks_rays_in_the_search(batch_disks, monkeypatch):
    """The confined search uses the informed set's outside as it uses the map's box: with
    `_ellipse_exit_rows` emptied, the same bound gives the same answers but tests more
    segments, never fewer (in batches, `batch_disks=0`, and for single circles); the rows are
    asked for by the batches' levels and the single circles' both."""
    import sys

    planner = OptimalPlanner(batch_disks=batch_disks)
    callers = set()
    original = optimal_module._ellipse_exit_rows

    def real(*args):  # the rows, and which method asked for them
        callers.add(sys._getframe(1).f_code.co_name)
        return original(*args)

    def none(ci, ri, reach, foci, length):
        empty = (np.zeros(0), np.zeros(0), np.zeros(0, dtype=np.int64))
        return {1: empty, -1: empty}

    tested = {real: 0, none: 0}
    for name, centres, radii, pairs in field_queries(300, seed=67, count=1):
        start, goal = pairs[0]
        plans = {}
        for exits in (real, none):
            monkeypatch.setattr(optimal_module, "_ellipse_exit_rows", exits)
            plans[exits] = planner.plan(Problem(world=World(centres, radii), query=Query(start, goal)))
        a, b = plans[real], plans[none]
        assert a.stats["informed"] == b.stats["informed"] == 1, name
        assert abs(a.length - b.length) <= 1e-9 * b.length, name
        assert a.stats["edges_checked"] <= b.stats["edges_checked"], name
        tested[real] += a.stats["edges_checked"]
        tested[none] += b.stats["edges_checked"]
    assert tested[real] < tested[none]
    assert callers == ({"_exit_rows", "_exit_intervals"} if batch_disks == 0 else {"_exit_intervals"}), callers


@pytest.mark.parametrize("batch_disks", [0, 1500])
def test_segments_beyond_the_bound_are_dropped_untested(batch_disks, monkeypatch):
    """The confined search drops the tangent segments no path within the bound can use
    (`_beyond_bound`) from the start's departures, the goal's, and the circles' (in batches
    and alone): with nothing dropped the same bound gives the same answers but tests more
    segments, never fewer."""
    import sys

    original = optimal_module._Search._beyond_bound
    callers = set()

    def recorded(self, p1, p2):
        if self.bound is not None:
            callers.add(sys._getframe(1).f_code.co_name)
        return original(self, p1, p2)

    def nothing(self, p1, p2):
        return np.zeros(len(p1), dtype=bool)

    planner = OptimalPlanner(batch_disks=batch_disks)
    tested = {recorded: 0, nothing: 0}
    for name, centres, radii, pairs in field_queries(300, seed=67, count=1):
        start, goal = pairs[0]
        plans = {}
        for drop in (recorded, nothing):
            monkeypatch.setattr(optimal_module._Search, "_beyond_bound", drop)
            plans[drop] = planner.plan(Problem(world=World(centres, radii), query=Query(start, goal)))
            tested[drop] += plans[drop].stats["edges_checked"]
        a, b = plans[recorded], plans[nothing]
        assert a.stats["informed"] == b.stats["informed"] == 1, name
        assert abs(a.length - b.length) <= 1e-9 * b.length, name
        assert a.stats["edges_checked"] <= b.stats["edges_checked"], name
    assert tested[recorded] < tested[nothing]
    circles = "batch_departures" if batch_disks == 0 else "visible_departures"
    assert {"steps", "_goal_rows", circles} <= callers, callers


def test_circles_outside_the_informed_set_are_no_targets(monkeypatch):
    """`_Search.useful` keeps every circle with a point in the informed set (checked on 360
    points of each) and leaves some out; the confined search asks for it where it picks the
    circles to make departures to (in batches and alone), and with every circle kept the same
    bound gives the same answers but makes more tangents."""
    import sys

    name, centres, radii, pairs = field_queries(300, seed=67, count=1)[1]
    low, high = centres.min(axis=0), centres.max(axis=0)
    for a, b in ((0.4, 0.6), (0.6, 0.4), (0.35, 0.5)):  # foci inside the field: circles all round
        ends = (low + a * (high - low), low + b * (high - low))
        bound = 1.3 * math.hypot(*(ends[1] - ends[0]))
        query = Query(*ends)
        search = optimal_module._Search(FAST, Problem(world=World(centres, radii), query=query), bound=bound)
        useful = search.useful()
        phi = np.linspace(0.0, 2 * math.pi, 360, endpoint=False)
        x = search.c[:, 0, None] + search.r[:, None] * np.cos(phi)
        y = search.c[:, 1, None] + search.r[:, None] * np.sin(phi)
        focal = np.hypot(x - ends[0][0], y - ends[0][1]) + np.hypot(x - ends[1][0], y - ends[1][1])
        inside = (focal <= bound).any(axis=1)
        assert useful[inside].all() and inside.any() and not useful.all()
    start, goal = pairs[0]

    original = optimal_module._Search.useful
    callers = set()

    def recorded(self):
        if self.bound is not None:
            callers.add(sys._getframe(1).f_code.co_name)
        return original(self)

    def every(self):
        return np.ones(self.n, dtype=bool)

    tangents = optimal_module.directed_tangents
    made = [0]

    def counted(ci, ri, s1, tc, *rest):
        made[0] += len(tc)
        return tangents(ci, ri, s1, tc, *rest)

    monkeypatch.setattr(optimal_module, "directed_tangents", counted)
    tested = {}
    for keep in (recorded, every):
        monkeypatch.setattr(optimal_module._Search, "useful", keep)
        plans, tested[keep] = [], []
        for b in (0, 1500):
            made[0] = 0
            problem = Problem(world=World(centres, radii), query=Query(start, goal))
            plans.append(OptimalPlanner(batch_disks=b).plan(problem))
            tested[keep].append(made[0])
        assert all(plan.stats["informed"] == 1 for plan in plans), name
        lengths = [plan.length for plan in plans]
        if keep is recorded:
            reference = lengths
        assert np.allclose(lengths, reference, rtol=1e-9, atol=0.0), name
    assert all(a < b for a, b in zip(tested[recorded], tested[every])), tested
    assert {"make_circle", "visible_departures", "batch_departures"} <= callers, callers


def test_prepared_world_gives_the_lazy_answers():
    """`OptimalPlanner.prepare` makes every circle's departures (in its own batches), each the
    one `visible_departures` makes alone; queries on the prepared world plan the lazily
    planned waypoints, and skip the informed set (nothing left to save)."""
    problem = generate_scenarios(1, 300, clusters=5, seed=47)[0].problem()
    world = World(problem.centres, problem.radii)
    seen = []
    FAST.prepare(world, progress=lambda done, total: seen.append((done, total)))
    prepared = optimal_module._Prepared.of(world.local)
    assert prepared.complete and sorted(prepared.departures) == list(range(prepared.n))
    assert seen and seen[-1][0] == seen[-1][1] == prepared.n
    single = optimal_module._Search(
        OptimalPlanner(batch=False), Problem(world=World(problem.centres, problem.radii), query=problem.query)
    )
    for i in range(prepared.n):
        alone, _ = single.visible_departures(i)
        for orientation in (1, -1):
            for a, b in zip(alone[orientation], prepared.departures[i][0][orientation]):
                assert a.dtype == b.dtype and np.array_equal(a, b), (i, orientation)
    for start, goal in ((problem.start, problem.goal), (problem.goal, problem.start)):
        a = FAST.plan(Problem(world=world, query=Query(start, goal)))
        b = FAST.plan(Problem(world=World(problem.centres, problem.radii), query=Query(start, goal)))
        assert a.status is b.status and a.stats["informed"] == 0
        assert np.allclose(np.asarray(a.waypoints), np.asarray(b.waypoints), rtol=0.0, atol=1e-9)


def test_informed_keeps_a_circle_whose_centre_is_outside_the_ellipse(monkeypatch):
    """Worked example: the path from (0, 0) to (10, 0) passes over disk A, then under disk B,
    whose centre (6.7, 0.9) lies outside the ellipse of the path's own length (10.1807 against
    10.0637 m): B is still a target of the confined search (a circle counts if any of its
    points can be inside), with bintree-plus's bound and with the tightest one."""
    rng = np.random.default_rng(0)
    far = np.column_stack([rng.uniform(0, 10, 50), rng.uniform(30, 40, 50)])  # above `eager_disks`
    centres = np.vstack([[[3.3, -0.6], [6.7, 0.9]], far])
    radii = np.concatenate([[1.0, 1.0], np.full(50, 0.2)])
    query = Query((0.0, 0.0), (10.0, 0.0))
    plain = OptimalPlanner(informed=False).plan(Problem(world=World(centres, radii), query=query))
    assert plain.length == pytest.approx(10.063650724, abs=1e-9)
    assert math.hypot(6.7, 0.9) + math.hypot(3.3, 0.9) > plain.length
    assert sum(isinstance(piece, Arc) for piece in plain.pieces) == 2
    for tight in (False, True):
        if tight:
            monkeypatch.setattr(OptimalPlanner, "_informed_bound", lambda self, problem: plain.length * (1 + 1e-9))
        plan = OptimalPlanner().plan(Problem(world=World(centres, radii), query=query))
        assert plan.stats["informed"] == 1 and abs(plan.length - plain.length) <= 1e-9, tight


def test_only_a_worlds_first_query_is_confined():
    """A world's first query is confined to its informed set and leaves the world's departures
    empty; the next query on the same world makes them for the world (a sweep on one map
    reuses them) and is not confined; both answers are the plain search's."""
    _name, centres, radii, pairs = field_queries(300, seed=53, count=1)[0]
    world = World(centres, radii)
    plain = OptimalPlanner(informed=False)
    for k, (start, goal) in enumerate(pairs):
        plan = FAST.plan(Problem(world=world, query=Query(start, goal)))
        reference = plain.plan(Problem(world=World(centres, radii), query=Query(start, goal)))
        assert plan.solved and abs(plan.length - reference.length) <= 1e-9 * reference.length
        assert plan.stats["informed"] == (1 if k == 0 else 0)
        made = len(optimal_module._Prepared.of(world.local).departures)
        assert (made == 0) if k == 0 else (made > 0)


def test_the_cyclic_gc_is_paused_during_a_search_and_restored(monkeypatch):
    """`OptimalPlanner.plan` runs its search with the cyclic garbage collector paused and
    leaves it as it found it, on or off, also when the search fails with an error."""
    import gc

    seen = []
    run = optimal_module._Search.run

    def recording(self):
        seen.append(gc.isenabled())
        return run(self)

    monkeypatch.setattr(optimal_module._Search, "run", recording)
    _name, centres, radii, pairs = field_queries(100, seed=59, count=1)[0]
    start, goal = pairs[0]
    assert gc.isenabled()
    try:
        for before in (True, False):
            (gc.enable if before else gc.disable)()
            plan = OptimalPlanner(informed=False).plan(Problem(world=World(centres, radii), query=Query(start, goal)))
            assert plan.solved and gc.isenabled() is before
        monkeypatch.setattr(optimal_module._Search, "steps", lambda self: 1 / 0)
        gc.enable()
        plan = OptimalPlanner(informed=False).plan(Problem(world=World(centres, radii), query=Query(start, goal)))
        assert plan.status.value == "error" and gc.isenabled()
    finally:
        gc.enable()
    assert seen and not any(seen)


def test_a_free_straight_line_asks_bintree_plus_nothing(monkeypatch):
    """A query whose straight line is free plans it without a bintree-plus run and leaves the
    world's first informed query to the next one."""
    from planner.bintree_plus import BintreePlusPlanner

    calls = []
    bp_plan = BintreePlusPlanner.plan
    monkeypatch.setattr(BintreePlusPlanner, "plan", lambda self, problem: calls.append(1) or bp_plan(self, problem))
    _name, centres, radii, pairs = field_queries(300, seed=61, count=1)[0]
    world = World(centres, radii)
    low = centres.min(axis=0) - radii.max() - 1.0
    straight = FAST.plan(Problem(world=world, query=Query(low, low + np.array([0.0, 0.5]))))
    assert straight.solved and len(straight.waypoints) == 2 and calls == []
    start, goal = pairs[0]
    plan = FAST.plan(Problem(world=world, query=Query(start, goal)))
    assert plan.solved and plan.stats["informed"] == 1 and calls == [1]
