"""bintree-plus's quick paths for the extreme vertices of a cluster seen from a point
(`Avoidance._cluster_extremes`, plain Python) pick the vertices the general numpy way picks."""

import numpy as np
import pytest

from archie_sim.scenario.generate import generate_scenarios
from planner.bintree_plus import BintreePlusPlanner
from planner.bintree_plus import avoidance as bp_avoidance
from planner.bintree_plus import call as bp_call
from planner.bintree_plus.avoidance import LEFT, RIGHT, SAME_POINT, Avoidance
from planner.bintree_plus.disks import DiskSet
from planner.bintree_plus.polygons import Polygons
from planner.clusters import TWO_PI
from planner.problem import Problem, World


def general_extremes(polygons: Polygons, x: np.ndarray, blocker: int, extent) -> tuple[list, int]:
    """The extremes by the general way of `Avoidance.extremes` (numpy over the cluster's valid
    vertices, angles from the middle of the free gap, collinear ties to the farthest), and
    how many of the two picks had ties."""
    pts, owners, idx = polygons.group_vertices(blocker)
    rel = pts - x
    far = np.hypot(rel[:, 0], rel[:, 1]) > SAME_POINT
    owners, idx, rel = owners[far], idx[far], rel[far]
    right, left = extent
    cut = left + 0.5 * (TWO_PI - (left - right))
    key = np.mod(np.arctan2(rel[:, 1], rel[:, 0]) - cut, TWO_PI)
    out, tied = [], 0
    for side, sign in ((LEFT, +1), (RIGHT, -1)):
        k = bp_avoidance._extreme(key, rel, sign)
        top = key.max() if sign > 0 else key.min()
        tied += int(np.count_nonzero(np.abs(key - top) <= 1e-9) > 1)
        out.append((side, int(owners[k]), int(idx[k])))
    return out, tied


def viewpoints(problem: Problem, polygons: Polygons, group, rng) -> list:
    """Points around a cluster: random ones near it, valid polygon vertices of the disks near
    it (where the search stands), and points on the extension of its polygons' edges (collinear
    with two vertices: ties)."""
    lo_x, lo_y, hi_x, hi_y = group.bounds
    out = [rng.uniform((lo_x - 3.0, lo_y - 3.0), (hi_x + 3.0, hi_y + 3.0)) for _ in range(40)]
    for i in group.member_list:
        for k in polygons.near(i)[:4]:
            if k not in group.member_set:
                out.extend(polygons.vertices(k)[polygons.valid(k)][::5])
        v, ok = polygons.vertices(i), polygons.valid(i)
        for j in range(polygons.m):
            nxt = (j + 1) % polygons.m
            if ok[j] and ok[nxt]:
                out.append(v[j] + rng.uniform(0.5, 4.0) * (v[j] - v[nxt]))
    return out


@pytest.mark.parametrize("seed", [3, 4])
@pytest.mark.parametrize("python_below", [10**9, 0], ids=["python", "numpy"])
def test_cluster_extremes_equal_the_general_way(seed, python_below, monkeypatch):
    monkeypatch.setattr(bp_avoidance, "PYTHON_VERTICES", python_below)
    problem = generate_scenarios(1, 400, clusters=5, seed=seed)[0].problem()
    world = World(problem.centres, problem.radii)
    BintreePlusPlanner().prepare(world)
    params = BintreePlusPlanner()
    disks = DiskSet(Problem(world=world, query=problem.query), params.first_entered, params.grid_from)
    clusters = world.derived("bintree_plus.clusters", bp_call._clusters)
    cache = bp_call.polygon_cache(world, params.polygon_sides, True)
    polygons = Polygons(disks, clusters, params.polygon_sides, True, cache)
    avoid = Avoidance(params, Problem(world=world, query=problem.query), disks, polygons)
    rng = np.random.default_rng(seed)
    compared = tied = 0
    for group in {id(g): g for g in cache.labelled.values() if len(g.member_list) > 1}.values():
        blocker = group.member_list[0]
        for x in viewpoints(problem, polygons, group, rng):
            x = np.asarray(x, dtype=float)
            extent = bp_avoidance._group_extent(x, group)
            if extent is None or problem.world.inside(x):
                continue
            expected, ties = general_extremes(polygons, x, blocker, extent)
            assert avoid._cluster_extremes(x, blocker, extent) == expected, (x.tolist(), group.label)
            compared += 1
            tied += ties
    assert compared > 1000 and tied > 20, (compared, tied)
    assert RIGHT != LEFT
