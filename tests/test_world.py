"""One world, many queries: what planners derive from the disks is built once per world and
gives the same plans as a fresh world."""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import pytest

from planner import optimal as optimal_module
from planner import registry
from planner.bintree_plus import call as bp_call
from planner.bintree_plus import disks as bp_disks
from planner.bintree_plus import polygons as bp_polygons
from planner.problem import Problem, ProblemError, Query, World
from planner.spatial import DiskGrid

OMPL_CIRCLES = Path(__file__).resolve().parents[1] / "scenarios" / "ompl_circles"


def field_disks(n: int = 60, seed: int = 3) -> np.ndarray:
    """`n` disks on a jittered grid (enough for the grid paths of optimal and bintree-plus)."""
    rng = np.random.default_rng(seed)
    side = int(np.ceil(np.sqrt(n)))
    cells = np.array([(i, j) for i in range(side) for j in range(side)][:n], dtype=float)
    centres = 1.6 * cells + rng.uniform(-0.3, 0.3, size=cells.shape) + 1.0
    radii = rng.uniform(0.3, 0.6, size=n)
    return np.column_stack([centres, radii])


QUERIES = [((0.0, 0.0), (14.0, 13.0)), ((14.0, 0.0), (0.0, 13.5)), ((0.0, 7.0), (14.5, 6.0))]


def same_plan(a, b, stats: bool = True) -> None:
    assert a.status is b.status
    assert np.array_equal(a.waypoints, b.waypoints)
    assert a.length == b.length
    if stats:
        assert a.stats == b.stats


class Counter:
    """Wraps a callable and counts its calls."""

    def __init__(self, function):
        self.function = function
        self.calls = 0

    def __call__(self, *args, **kwargs):
        self.calls += 1
        return self.function(*args, **kwargs)


@pytest.fixture
def counted(monkeypatch):
    """Counters on every builder of a world-derived structure."""
    counters = {
        "reduce_disks": Counter(optimal_module.reduce_disks),
        "grid": Counter(DiskGrid.build),
        "disk_arrays": Counter(bp_disks.DiskArrays),
        "clusters": Counter(bp_call.DiskClusters),
        "polygon_cache": Counter(bp_polygons.PolygonCache),
    }
    monkeypatch.setattr(optimal_module, "reduce_disks", counters["reduce_disks"])
    monkeypatch.setattr(DiskGrid, "build", counters["grid"])
    monkeypatch.setattr(
        bp_disks.DiskArrays, "of", classmethod(lambda cls, w: w.derived("bintree_plus.disks", counters["disk_arrays"]))
    )
    monkeypatch.setattr(bp_call, "DiskClusters", counters["clusters"])
    monkeypatch.setattr(bp_call, "PolygonCache", counters["polygon_cache"])
    return counters


@pytest.mark.parametrize("name", ["optimal", "bintree-plus"])
def test_queries_on_one_world_build_each_structure_once(counted, name):
    disks = field_disks()
    world = World(disks[:, :2], disks[:, 2])  # not interned: nothing built yet
    planner = registry.make(name)
    plans = [planner.plan(Problem(world=world, query=Query(s, g))) for s, g in QUERIES]
    assert all(plan.solved for plan in plans)
    if name == "bintree-plus":
        assert all(plan.stats["fallback"] == 0 for plan in plans)
        expected = {"disk_arrays": 1, "clusters": 1, "polygon_cache": 1, "grid": 1, "reduce_disks": 0}
    else:  # and bintree-plus's, once, for the informed set's bound (`OptimalPlanner.informed`)
        expected = {"reduce_disks": 1, "grid": 2, "disk_arrays": 1, "clusters": 1, "polygon_cache": 1}
    assert {key: counter.calls for key, counter in counted.items()} == expected
    # the same queries, each on a fresh world, give the same plans (and, but for optimal, the
    # same counters: it confines only a world's first query to its informed set, and searches
    # the later ones of a shared world without it, to the same path)
    for (start, goal), plan in zip(QUERIES, plans):
        fresh = World(disks[:, :2], disks[:, 2])
        same_plan(planner.plan(Problem(world=fresh, query=Query(start, goal))), plan, stats=name != "optimal")


@pytest.mark.parametrize("name", ["bintree", "grid-astar"])
def test_other_planners_are_unchanged_by_a_shared_world(name):
    disks = field_disks()
    world = World(disks[:, :2], disks[:, 2])
    planner = registry.make(name)
    shared = [planner.plan(Problem(world=world, query=Query(s, g))) for s, g in QUERIES]
    for (start, goal), plan in zip(QUERIES, shared):
        same_plan(planner.plan(Problem.from_disks(start, goal, disks)), plan)


def test_worlds_are_interned_by_disk_content():
    disks = field_disks(12)
    a = World.from_disks(disks)
    assert World.of(disks[:, :2].copy(), disks[:, 2].copy()) is a
    assert Problem.from_disks((0, 0), (1, 1), disks).world is a
    assert Problem((0, 0), (1, 1), disks[:, :2], disks[:, 2]).world is a
    moved = disks.copy()
    moved[0, 0] = np.nextafter(moved[0, 0], np.inf)  # one bit of difference: another world
    assert World.from_disks(moved) is not a


def test_the_ompl_circle_queries_share_one_world():
    from archie_sim.scenario import load_scenarios

    scenarios = load_scenarios([OMPL_CIRCLES])
    assert len(scenarios) == 100
    worlds = {id(scenario.world()) for scenario in scenarios}
    assert len(worlds) == 1
    assert len({tuple(scenario.start) + tuple(scenario.goal) for scenario in scenarios}) > 1
    assert scenarios[0].problem().world is scenarios[1].world()


def test_a_world_pickles_as_its_disks():
    disks = field_disks()
    world = World.from_disks(disks)
    problem = Problem(world=world, query=Query((0, 0), (14, 13)))
    registry.make("optimal").plan(problem)  # fills the derived cache
    assert world._derived
    data = pickle.dumps(problem)
    assert len(data) < 4096  # the derived structures are not pickled
    back = pickle.loads(data)
    assert back.world is world  # re-interned in this process
    assert np.array_equal(back.start, problem.start) and np.array_equal(back.goal, problem.goal)


def test_problem_forms_and_errors():
    world = World.from_disks([[2, 0, 1]])
    query = Query([0, 0], [4, 0])
    problem = Problem(world=world, query=query)
    assert problem.centres is world.centres and problem.start is query.start
    assert Problem([0, 0], [4, 0]).n_disks == 0
    assert Problem([0, 0], [4, 0], world=world).world is world
    with pytest.raises(ProblemError, match="not both"):
        Problem([0, 0], [4, 0], [[2, 0]], [1], world=world)
    with pytest.raises(ProblemError, match="not both"):
        Problem([0, 0], [4, 0], query=query)
    with pytest.raises(ProblemError, match="finite"):
        World.from_disks([[np.inf, 0, 1]])
    with pytest.raises(ProblemError, match="start must be a point"):
        Query([0, 0, 0], [1, 1])
    with pytest.raises(AttributeError):
        problem.world = world
