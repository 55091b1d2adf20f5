"""bintree-plus's neighbour lookups through the grid (maps of `GRID_AROUND` disks or more)
find exactly what a pass over every disk finds: clusters, polygon neighbours and validity,
and the tightening gaps."""

import numpy as np
import pytest

from archie_sim.scenario.generate import generate_scenarios
from planner.bintree_plus import BintreePlusPlanner
from planner.bintree_plus import call as bp_call
from planner.bintree_plus import disks as bp_disks
from planner.bintree_plus.disks import GRID_AROUND, DiskArrays, DiskSet
from planner.bintree_plus.polygons import Polygons
from planner.bintree_plus.search import SearchFailure
from planner.bintree_plus.tighten import Tightener
from planner.problem import Problem, Query, World


def field(n: int, seed: int, touching: int = 0) -> Problem:
    """A generated field of n disks with clusters, plus `touching` disks each 10 micrometres
    from one of the first disks (narrow gaps, as tightening looks for)."""
    problem = generate_scenarios(1, n, clusters=5, seed=seed)[0].problem()
    centres, radii = np.array(problem.centres), np.array(problem.radii)
    extra_c, extra_r = [], []
    for k in range(touching):
        u = np.array([np.cos(k), np.sin(k)])
        extra_r.append(0.4)
        extra_c.append(centres[k] + (radii[k] + 0.4 + 1e-5) * u)
    if touching:
        centres, radii = np.vstack([centres, extra_c]), np.concatenate([radii, extra_r])
    return Problem(problem.start, problem.goal, centres, radii)


def parts(problem: Problem, monkeypatch=None):
    world = World(problem.centres, problem.radii)
    params = BintreePlusPlanner()
    disks = DiskSet(Problem(world=world, query=problem.query), params.first_entered, params.grid_from)
    clusters = bp_call._clusters(world)
    return disks, clusters, Polygons(disks, clusters, params.polygon_sides, True), Tightener(disks, params.tight_step)


def lookups(problem: Problem) -> dict:
    """Everything the grid lookups feed, for every disk (computed at once: the parts are lazy):
    polygon neighbours and validity one disk at a time, and again through the batch
    preparation of each cluster (`group_vertices`) on fresh caches."""
    disks, clusters, polygons, tightener = parts(problem)
    n = problem.n_disks
    labels = [clusters.label(i) for i in range(n)]
    members = [clusters.members(k).tolist() for k in range(clusters.found)]
    near = [polygons.near(i) for i in range(n)]
    valid = [polygons.valid(i).tolist() for i in range(n)]
    gaps = [tightener.gaps(i) for i in range(n)]
    batch = parts(problem)[2]
    for i in range(n):
        batch.group_vertices(i)
    near_batch = [batch.near(i) for i in range(n)]
    valid_batch = [batch.valid(i).tolist() for i in range(n)]
    return {
        "labels": labels,
        "members": members,
        "near": near,
        "valid": valid,
        "gaps": gaps,
        "near_batch": near_batch,
        "valid_batch": valid_batch,
    }


def test_grid_lookups_equal_a_pass_over_every_disk(monkeypatch):
    problem = field(600, seed=4, touching=12)
    assert problem.n_disks >= GRID_AROUND
    fast = lookups(problem)
    monkeypatch.setattr(bp_disks, "GRID_AROUND", 10**9)
    monkeypatch.setattr(DiskArrays, "around", lambda self, x, y, reach: None)
    plain = lookups(problem)
    for key in fast:
        assert fast[key] == plain[key], key
    assert sum(len(near) for near in fast["near"]) > 0 and sum(len(g) for g in fast["gaps"]) > 0
    assert max(len(m) for m in fast["members"]) > 1  # the field has clusters


def test_plans_on_a_large_map_equal_those_without_the_grid_lookups(monkeypatch):
    problem = field(400, seed=9)
    fast = BintreePlusPlanner().plan(Problem(world=World(problem.centres, problem.radii), query=problem.query))
    monkeypatch.setattr(bp_disks, "GRID_AROUND", 10**9)
    monkeypatch.setattr(DiskArrays, "around", lambda self, x, y, reach: None)
    plain = BintreePlusPlanner().plan(Problem(world=World(problem.centres, problem.radii), query=problem.query))
    assert fast.status is plain.status and fast.length == plain.length
    assert np.array_equal(fast.waypoints, plain.waypoints)


def test_close_pairs_hold_every_pair_within_reach():
    rng = np.random.default_rng(3)
    centres = rng.uniform(0.0, 30.0, size=(400, 2))
    radii = rng.uniform(0.05, 0.6, size=400)
    arrays = DiskArrays.of(World(centres, radii))
    first, second = arrays.close_pairs()
    found = set(zip(first.tolist(), second.tolist()))
    assert len(found) == len(first) and all(i < j for i, j in found)  # each pair once, i < j
    reach = bp_disks.PAIR_REACH * arrays.rmax
    d = np.hypot(*(centres[:, None, :] - centres[None, :, :]).transpose(2, 0, 1))
    within = {(i, j) for i, j in zip(*np.nonzero(d < reach)) if i < j}
    assert within and within <= found


def test_close_pairs_give_up_beside_a_very_large_disk():
    rng = np.random.default_rng(5)
    centres = np.vstack([rng.uniform(0.0, 20.0, size=(300, 2)), [[10.0, 10.0]]])
    radii = np.concatenate([rng.uniform(0.05, 0.2, size=300), [30.0]])
    assert DiskArrays.of(World(centres, radii)).close_pairs() is None


def test_a_prepared_world_has_the_lazy_polygons_and_clusters():
    problem = field(600, seed=4, touching=12)
    world = World(problem.centres, problem.radii)
    BintreePlusPlanner().prepare(world)
    prepared = bp_call.polygon_cache(world, 24, True)
    lazy = parts(problem)[2]
    for i in range(problem.n_disks):
        assert prepared.near[i] == lazy.near(i), i
        assert np.array_equal(prepared.valid[i], lazy.valid(i)), i
        assert np.array_equal(prepared.vertices[i], lazy.vertices(i)), i
    assert sum(len(prepared.near[i]) for i in range(problem.n_disks)) > 0
    assert not all(prepared.valid[i].all() for i in range(problem.n_disks))
    # the plain lists, every cluster's Group and the vertex set of every cluster of two or more
    for i in range(problem.n_disks):
        assert prepared.vlists[i] == lazy.vertex_lists(i), i
        assert prepared.oklists[i] == lazy.valid_list(i), i
        group = lazy.group_of(i)
        assert prepared.groups[i].member_list == group.member_list, i
        assert prepared.groups[i].bounds == group.bounds, i
        if len(group.member_list) > 1:
            for mine, theirs in zip(prepared.cluster_vertices[group.label], lazy.group_vertices(i)):
                assert np.array_equal(mine, theirs), i
    assert sum(len(g.member_list) > 1 for g in prepared.labelled.values()) > 10


@pytest.mark.parametrize("seed", [9, 10, 11])
def test_plans_on_a_prepared_world_equal_those_on_a_fresh_one(seed):
    """Both directions on a prepared world (every polygon built at once) and on fresh worlds
    (built lazily as the search reaches them): the same plans."""
    problem = field(400, seed=seed)
    world = World(problem.centres, problem.radii)
    BintreePlusPlanner().prepare(world)
    for query in (problem.query, Query(problem.query.goal, problem.query.start)):
        fresh = BintreePlusPlanner().plan(Problem(world=World(problem.centres, problem.radii), query=query))
        prepared = BintreePlusPlanner().plan(Problem(world=world, query=query))
        assert prepared.stats["nodes_expanded"] > 0
        assert fresh.status is prepared.status and fresh.length == prepared.length
        assert np.array_equal(fresh.waypoints, prepared.waypoints)


def test_culled_disks_equal_a_pass_over_every_disk():
    """`DiskSet.culled` (a slab of the disks sorted by x, then the box test) finds exactly the
    disks whose bounding box meets the box, in index order, as a test of every disk does."""
    problem = field(600, seed=4)
    disks = parts(problem)[0]
    rng = np.random.default_rng(8)
    c, r = problem.centres, problem.radii
    found = 0
    for _ in range(300):
        lo = rng.uniform(c.min(axis=0), c.max(axis=0))
        hi = lo + rng.uniform(0.0, 1.0, size=2) * rng.choice([0.05, 0.5, 5.0, 50.0])
        centres, limits = disks.culled(lo, hi)
        every = np.flatnonzero(
            (c[:, 0] + r > lo[0]) & (c[:, 0] - r < hi[0]) & (c[:, 1] + r > lo[1]) & (c[:, 1] - r < hi[1])
        )
        assert np.array_equal(centres, c[every]) and np.array_equal(limits, disks.limits[every])
        found += len(every)
    assert found > 300


def test_shortcuts_through_the_grid_equal_the_vectorised_ones():
    """`Tightener.shortcut` on a map with the grid (leg by leg, farthest first) keeps the same
    points as its vectorised pass over the disks near each window."""
    problem = field(600, seed=4)
    disks, _clusters, _polygons, tightener = parts(problem)
    assert disks.grid is not None
    rng = np.random.default_rng(12)
    lo, hi = problem.centres.min(axis=0), problem.centres.max(axis=0)
    dropped = 0
    for _ in range(60):
        walk = np.cumsum(rng.normal(0.0, 0.8, size=(40, 2)), axis=0) + rng.uniform(lo, hi)
        points = [p for p in walk if not problem.world.inside(p)]
        labels = list(range(len(points)))
        fast = tightener.shortcut(points, labels)
        grid, disks.grid = disks.grid, None
        try:
            plain = tightener.shortcut(points, labels)
        finally:
            disks.grid = grid
        assert fast[1] == plain[1]
        dropped += len(points) - len(fast[1])
    assert dropped > 100


def test_a_rebuilt_run_is_free_exactly_when_every_leg_is():
    """`Tightener._wrap_free` (inner legs against the wrapped disk's `near` disks, ends through
    the grid) agrees with `DiskSet.polyline_free` on runs rebuilt around random disks of a dense
    field, blocked at an end, blocked between corners, and free."""
    problem = field(600, seed=6, touching=20)
    world = World(problem.centres, problem.radii)
    call = bp_call.PlanningCall(BintreePlusPlanner(), Problem(world=world, query=problem.query))
    tightener, disks = call.tightener, call.disks
    rng = np.random.default_rng(3)
    kinds = {"free": 0, "ends": 0, "inner": 0}
    crowded = [i for i in range(problem.n_disks) if call.polygons.near(i)]
    for _ in range(3000):
        i = int(rng.choice(crowded))
        c, r = problem.centres[i], float(problem.radii[i])
        a0, a1 = rng.uniform(0.0, 2 * np.pi, size=2)
        prev = c + (r + rng.uniform(0.02, 0.6)) * np.array([np.cos(a0), np.sin(a0)])
        nxt = c + (r + rng.uniform(0.02, 0.6)) * np.array([np.cos(a1), np.sin(a1)])
        mid = c + 1.05 * r * np.array([np.cos(0.5 * (a0 + a1)), np.sin(0.5 * (a0 + a1))])
        new = tightener.wrap(prev, nxt, i, [mid])
        if new is None or len(new) < 4 or problem.world.inside(prev) or problem.world.inside(nxt):
            continue
        cand = np.vstack([prev[None, :], new, nxt[None, :]])
        every = disks.polyline_free(cand)
        assert tightener._wrap_free(cand, i) == every
        ends = disks.polyline_free(cand[:2]) and disks.polyline_free(cand[-2:])
        kinds["free" if every else ("inner" if ends else "ends")] += 1
    assert min(kinds.values()) >= 10, kinds


def test_children_are_remembered_per_point_and_arrival():
    """`TreeSearch.children` remembers a node's children by its point and the walk that
    reached it (`came`: a child turning back around that walk's group is not made), so asking
    for a point's children with one arrival and then another gives each arrival's own
    children, as a fresh search does."""
    problem = generate_scenarios(1, 400, clusters=5, seed=5)[0].problem()
    world = World(problem.centres, problem.radii)
    asked = []
    search = bp_call.PlanningCall(BintreePlusPlanner(), Problem(world=world, query=problem.query)).search
    children = search.children

    def recording(x, came=None):
        asked.append(((float(x[0]), float(x[1])), came))
        return children(x, came)

    search.children = recording
    assert not isinstance(search.best_first(), SearchFailure)
    differ = 0
    for x, came in [(x, came) for x, came in asked if came is not None][:40]:
        fresh = bp_call.PlanningCall(BintreePlusPlanner(), Problem(world=world, query=problem.query)).search
        other = (came[0], 1 - came[1])
        first, second = fresh.children(x, other), fresh.children(x, came)
        alone = bp_call.PlanningCall(BintreePlusPlanner(), Problem(world=world, query=problem.query)).search
        assert [kid[2] for kid in second or []] == [kid[2] for kid in alone.children(x, came) or []]
        differ += [kid[2] for kid in first or []] != [kid[2] for kid in second or []]
    assert differ > 0
