"""Independent cross-check of `optimal` against third-party polygon shortest-path libraries.

Every disk is replaced by a regular N-gon: inscribed (vertices on the circle: smaller
obstacles, so the polygon shortest path is a lower bound) and circumscribed (edges tangent to
the circle: larger obstacles, an upper bound, and that path is feasible for the disks).
Overlapping polygons are merged with shapely's `unary_union` first; holes of the union are
pockets the path cannot reach, so only outer rings are kept. Each obstacle's polygon gets its
own rotation phase, so no two polygons share exactly collinear edges (a known trap of
extremitypathfinder). The optimum must lie between the two bounds, and the bounds must be
close (the library really found the polygon optimum). Maps are small (at most 6 disks):
polygon preparation is slow.

pyvisgraph runs in the default suite. extremitypathfinder (2.7) needs numpy < 2, so it cannot
share the project's environment; its half of the test runs in a venv of its own, with
``tests/crosscheck_epf.sh`` (it skips elsewhere, saying so).
"""

import functools
import math

import numpy as np
import pytest

from planner.optimal import OptimalPlanner
from planner.problem import Problem

shapely = pytest.importorskip("shapely", reason="shapely (test extra) is not installed")
from shapely.geometry import LinearRing, LineString, Polygon  # noqa: E402
from shapely.ops import unary_union  # noqa: E402

SIDES = 32
PLANNER = OptimalPlanner()


def ngon(x: float, y: float, radius: float, phase: float, circumscribed: bool) -> Polygon:
    rho = radius / math.cos(math.pi / SIDES) if circumscribed else radius
    angles = phase + 2 * math.pi * np.arange(SIDES) / SIDES
    return Polygon(np.column_stack([x + rho * np.cos(angles), y + rho * np.sin(angles)]))


def merged_obstacles(problem: Problem, circumscribed: bool, seed: int):
    """Outer rings (clockwise, without the closing point) of the merged polygons, and the
    merged geometry itself."""
    rng = np.random.default_rng(seed)
    polygons = [
        ngon(x, y, r, rng.uniform(0, 2 * math.pi / SIDES), circumscribed)
        for (x, y), r in zip(problem.centres, problem.radii)
    ]
    union = unary_union(polygons)
    parts = list(union.geoms) if hasattr(union, "geoms") else [union]
    rings = []
    for part in parts:
        coords = list(part.exterior.coords)[:-1]
        if LinearRing(coords).is_ccw:
            coords.reverse()
        rings.append([(float(a), float(b)) for a, b in coords])
    return rings, union


MAP_COUNT = 6


@functools.cache
def maps():
    """Small seeded maps: 1-6 disks, often overlapping, start and goal well clear of the
    circumscribed polygons, the straight line blocked."""
    rng = np.random.default_rng(20240601)
    out = []
    while len(out) < MAP_COUNT:
        n = int(rng.integers(1, 7))
        centres = rng.uniform(-2.0, 2.0, (n, 2))
        radii = rng.uniform(0.3, 1.0, n)
        start = np.array([-4.0, rng.uniform(-1.5, 1.5)])
        goal = np.array([4.0, rng.uniform(-1.5, 1.5)])
        reach = radii / math.cos(math.pi / SIDES) + 0.05
        if any(np.any(np.hypot(*(centres - p).T) < reach) for p in (start, goal)):
            continue
        problem = Problem.from_disks(start, goal, np.column_stack([centres, radii]))
        result = PLANNER.plan(problem)
        if result.solved and len(result.pieces) > 1:
            out.append((problem, result))
    return tuple(out)


def pyvisgraph_length(problem: Problem, rings):
    vg = pytest.importorskip("pyvisgraph", reason="pyvisgraph is not installed (pip install pyvisgraph)")
    graph = vg.VisGraph()
    graph.build([[vg.Point(x, y) for x, y in ring] for ring in rings], status=False)
    path = graph.shortest_path(vg.Point(*problem.start), vg.Point(*problem.goal))
    points = [(p.x, p.y) for p in path]
    return points


def extremitypathfinder_length(problem: Problem, rings):
    epf = pytest.importorskip(
        "extremitypathfinder",
        reason="extremitypathfinder is not installed (it needs numpy < 2): run tests/crosscheck_epf.sh",
    )
    env = epf.PolygonEnvironment()
    box = 20.0
    env.store([(-box, -box), (box, -box), (box, box), (-box, box)], rings, validate=True)
    path, _ = env.find_shortest_path(tuple(problem.start), tuple(problem.goal))
    return [(float(x), float(y)) for x, y in path]


LIBRARIES = {"pyvisgraph": pyvisgraph_length, "extremitypathfinder": extremitypathfinder_length}


@pytest.mark.parametrize("library", sorted(LIBRARIES))
@pytest.mark.parametrize("index", range(MAP_COUNT))
def test_optimum_lies_between_inscribed_and_circumscribed_polygon_paths(library, index):
    problem, result = maps()[index]
    shortest = LIBRARIES[library]
    lower_rings, _ = merged_obstacles(problem, circumscribed=False, seed=index)
    upper_rings, upper_union = merged_obstacles(problem, circumscribed=True, seed=index)
    lower_path = shortest(problem, lower_rings)
    upper_path = shortest(problem, upper_rings)
    for path in (lower_path, upper_path):
        assert np.allclose(path[0], problem.start) and np.allclose(path[-1], problem.goal)
    # the upper bound must be a real path around the circumscribed polygons
    assert not LineString(upper_path).intersects(upper_union.buffer(-1e-7)), f"{library} path crosses an obstacle"
    lower = LineString(lower_path).length
    upper = LineString(upper_path).length
    assert lower * (1 - 1e-9) <= result.length <= upper * (1 + 1e-9)
    # a 32-gon is within 0.5 % of its circle: the bracket pins the optimum down
    assert upper - lower <= 0.01 * result.length
