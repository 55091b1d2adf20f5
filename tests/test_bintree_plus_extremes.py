"""bintree-plus's quick paths for the extreme vertices of a cluster seen from a point
(`Avoidance._cluster_extremes`, plain Python, and from outside the cluster's hull
`_hull_extremes` over the hull of `Polygons.group_hull_lists`) pick the vertices the general
numpy way picks."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from archie_sim.scenario.generate import generate_scenarios
from planner.bintree_plus import BintreePlusPlanner
from planner.bintree_plus import avoidance as bp_avoidance
from planner.bintree_plus import call as bp_call
from planner.bintree_plus.avoidance import LEFT, RIGHT, SAME_POINT, Avoidance
from planner.bintree_plus.disks import DiskSet
from planner.bintree_plus.polygons import Polygons, _hull_lists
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
@pytest.mark.parametrize("way", ["cluster", "extremes"])
def test_cluster_extremes_equal_the_general_way(seed, python_below, way, monkeypatch):
    """`_cluster_extremes` itself, and `extremes` (which takes the hull's way from outside
    the hull's box)."""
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
    compared = tied = hulled = 0
    for group in {id(g): g for g in cache.labelled.values() if len(g.member_list) > 1}.values():
        blocker = group.member_list[0]
        lo_x, lo_y, hi_x, hi_y = polygons.group_hull_lists(blocker)[4]
        for x in viewpoints(problem, polygons, group, rng):
            x = np.asarray(x, dtype=float)
            extent = bp_avoidance._group_extent(x, group)
            if extent is None or problem.world.inside(x):
                continue
            expected, ties = general_extremes(polygons, x, blocker, extent)
            if way == "cluster":
                got = avoid._cluster_extremes(x, blocker, extent)
            else:
                got = avoid.extremes(x, x, blocker)
                hulled += not (lo_x <= x[0] <= hi_x and lo_y <= x[1] <= hi_y)
            assert got == expected, (x.tolist(), group.label)
            compared += 1
            tied += ties
    assert compared > 1000 and tied > 20, (compared, tied)
    assert way == "cluster" or hulled > 500, hulled
    assert RIGHT != LEFT


grid_coordinate = st.integers(-4, 4).map(float)  # a coarse grid: many exactly collinear points, ties


@settings(max_examples=300)
@given(
    points=st.lists(st.tuples(grid_coordinate, grid_coordinate), min_size=1, max_size=40, unique=True),
    side=st.integers(0, 3),
    along=grid_coordinate,
    out=st.integers(1, 5).map(float),
)
def test_hull_extremes_equal_a_scan_of_every_vertex(points, side, along, out):
    """Seen from a point outside the box of the vertices, the extremes of the hull are the
    extremes of all the vertices (`_scan_extremes`, cut away from the box); on a grid, so
    that the point often lines up with two vertices (a tie, the farther wins)."""
    xs, ys = [p[0] for p in points], [p[1] for p in points]
    lists = (xs, ys, list(range(len(xs))), [10 * k for k in range(len(xs))])
    hx, hy, owners, idx, box = _hull_lists(lists)
    assert set(zip(hx, hy)) <= set(points) and [10 * k for k in owners] == idx
    assert box == (min(xs), min(ys), max(xs), max(ys))
    lo_x, lo_y, hi_x, hi_y = box
    x0, x1 = [(lo_x - out, along), (hi_x + out, along), (along, lo_y - out), (along, hi_y + out)][side]
    cut = math.atan2(x1 - 0.5 * (lo_y + hi_y), x0 - 0.5 * (lo_x + hi_x))
    assert bp_avoidance._hull_extremes(x0, x1, (hx, hy, owners, idx)) == bp_avoidance._scan_extremes(x0, x1, cut, lists)


def test_hull_lists_worked_example():
    """A square with a point inside and one on an edge (kept: points on edges stay)."""
    xs, ys = [0.0, 2.0, 2.0, 0.0, 1.0, 1.0], [0.0, 0.0, 2.0, 2.0, 1.0, 0.0]
    hx, hy, owners, _idx, box = _hull_lists((xs, ys, list(range(6)), list(range(6))))
    assert list(zip(hx, hy)) == [(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0)]
    assert 4 not in owners and box == (0.0, 0.0, 2.0, 2.0)


@pytest.mark.parametrize(
    "points, expected",
    [
        ([(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)], [(LEFT, 2, 2), (RIGHT, 1, 1)]),  # tie on the right
        ([(0.0, 0.0), (1.0, 0.0), (0.0, -1.0)], [(LEFT, 1, 1), (RIGHT, 2, 2)]),  # tie on the left
    ],
)
def test_hull_extremes_worked_examples(points, expected):
    """Seen from (-1, 0): (0, 0) and (1, 0) line up with it, and the farther, (1, 0), is the
    extreme on that side."""
    xs, ys = [p[0] for p in points], [p[1] for p in points]
    hull = _hull_lists((xs, ys, [0, 1, 2], [0, 1, 2]))
    assert bp_avoidance._hull_extremes(-1.0, 0.0, hull[:4]) == expected
