"""The map's own optimum (`planner.map_optimum`): closed forms, an independent bracket from
shapely buffers of the occupied region with a visibility graph, the exact clearance and the
per-process map cache."""

from __future__ import annotations

import heapq
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from planner import map_optimum
from planner.map_optimum import (
    CHORD_ERROR,
    map_geometry,
    path_clearance,
    points_squares_distance,
    prepare_map,
    segments_squares_distance,
    true_min_clearance,
    true_optimum,
)
from planner.problem import PlanStatus

shapely = pytest.importorskip("shapely")
from shapely.geometry import Point, box  # noqa: E402
from shapely.geometry.polygon import orient  # noqa: E402
from shapely.ops import unary_union  # noqa: E402

RES = 0.1


def _cells(occ: np.ndarray, res: float, origin=(0.0, 0.0)):
    h, _ = occ.shape
    ox, oy = origin
    return [
        box(ox + c * res, oy + (h - 1 - r) * res, ox + (c + 1) * res, oy + (h - r) * res)
        for r, c in zip(*np.nonzero(occ))
    ]


def _polygon_shortest(free, start, goal, bound=math.inf) -> float:
    """Shortest path inside the polygon `free` (visibility graph over its reflex vertices,
    Dijkstra), or inf; only vertices p with |p - start| + |p - goal| <= `bound` are used (a
    path no longer than `bound` has no other)."""
    if free.is_empty or not free.covers(Point(start)) or not free.covers(Point(goal)):
        return math.inf
    parts = getattr(free, "geoms", [free])
    pts = [tuple(start), tuple(goal)]
    for part in parts:
        part = orient(part, 1.0)  # free space on the left of every ring
        for ring in [part.exterior, *part.interiors]:
            ring_pts = np.array(ring.coords)[:-1]
            prev, nxt = np.roll(ring_pts, 1, axis=0), np.roll(ring_pts, -1, axis=0)
            turn = (ring_pts[:, 0] - prev[:, 0]) * (nxt[:, 1] - ring_pts[:, 1]) - (ring_pts[:, 1] - prev[:, 1]) * (
                nxt[:, 0] - ring_pts[:, 0]
            )
            # a shortest path bends only at reflex vertices of the free space (right turns)
            pts.extend(tuple(p) for p in ring_pts[turn < 0].tolist())
    pts = [p for k, p in enumerate(dict.fromkeys(pts)) if k < 2 or math.dist(p, start) + math.dist(p, goal) <= bound]
    n = len(pts)
    ii, jj = np.triu_indices(n, 1)
    arr = np.array(pts)
    lines = shapely.linestrings(np.stack([arr[ii], arr[jj]], axis=1))
    shapely.prepare(free)
    ok = shapely.covers(free, lines)
    adj: list[list[tuple[int, float]]] = [[] for _ in range(n)]
    for i, j, good in zip(ii.tolist(), jj.tolist(), ok.tolist()):
        if good:
            d = math.dist(pts[i], pts[j])
            adj[i].append((j, d))
            adj[j].append((i, d))
    dist = [math.inf] * n
    dist[0] = 0.0
    heap = [(0.0, 0)]
    while heap:
        d, i = heapq.heappop(heap)
        if i == 1:
            return d
        if d > dist[i]:
            continue
        for j, w in adj[i]:
            if d + w < dist[j]:
                dist[j] = d + w
                heapq.heappush(heap, (d + w, j))
    return math.inf


def shapely_bracket(occ, res, rho, start, goal, quad_segs=12, bound=math.inf) -> tuple[float, float]:
    """(lower, upper) bounds on the true optimum: the free space with the cells buffered by an
    inscribed polygon of the rounded squares (a superset of the true free space) and by a
    circumscribed one (a subset); the extent's outside dilated exactly (a rectangle). With
    `bound`, a bound that is below the true lower (upper) bound gives a lower (upper) bound
    above `bound` (inf at worst), so comparing with `bound` stays sound."""
    h, w = occ.shape
    inner = box(rho, rho, w * res - rho, h * res - rho)
    cells = _cells(occ, res)
    union = unary_union(cells) if cells else None
    # GEOS splits a 90-degree join into quad_segs chords with vertices on the circle: chords
    # of a circle of radius r over angle pi/(2 q) stay r cos(pi/(4 q)) from the centre
    r_out = rho / math.cos(math.pi / (2 * quad_segs)) + 1e-7
    r_in = rho - 1e-7
    bounds = []
    for r in (r_in, r_out):
        free = inner if union is None else inner.difference(union.buffer(r, quad_segs=quad_segs))
        bounds.append(_polygon_shortest(free, start, goal, bound))
    return bounds[0], bounds[1]


# --------------------------------------------------------------------------- closed forms


def test_straight_line_when_clear():
    occ = np.zeros((20, 20), bool)
    occ[2:4, 2:4] = True
    geometry = prepare_map(occ, RES, (0.0, 0.0), 0.2)
    result = true_optimum(geometry, (0.5, 0.5), (1.5, 0.7))
    assert result.plan.status is PlanStatus.SOLVED
    assert result.length == pytest.approx(math.hypot(1.0, 0.2), rel=1e-12)
    assert result.exact and result.bracket is None


def test_wrap_around_one_corner_is_tangent_arc_tangent():
    # a block filling the lower-left quarter of a 2 m x 2 m map; the path wraps its corner (1, 1)
    occ = np.zeros((20, 20), bool)
    occ[10:, :10] = True
    rho = 0.2
    geometry = prepare_map(occ, RES, (0.0, 0.0), rho)
    result = true_optimum(geometry, (0.5, 1.5), (1.5, 0.5))
    d = math.sqrt(0.5)
    theta = math.pi - 2.0 * math.acos(rho / d)
    expected = 2.0 * math.sqrt(d * d - rho * rho) + rho * theta
    assert result.plan.status is PlanStatus.SOLVED
    assert result.length == pytest.approx(expected, rel=1e-12)
    kinds = [type(p).__name__ for p in result.plan.pieces]
    assert kinds == ["Segment", "Arc", "Segment"]


def test_wrap_around_a_block_in_the_open():
    # a 2 x 2 cell block; going around its lower side touches both lower corners
    occ = np.zeros((20, 20), bool)
    occ[9:11, 9:11] = True
    rho = 0.2
    geometry = prepare_map(occ, RES, (0.0, 0.0), rho)
    result = true_optimum(geometry, (0.5, 1.0), (1.5, 1.0))
    d = math.hypot(0.4, 0.1)
    tangent = math.sqrt(d * d - rho * rho)
    sweep = 1.5 * math.pi - (math.atan2(0.1, -0.4) + math.acos(rho / d))
    assert result.length == pytest.approx(2 * tangent + 2 * rho * sweep + 0.2, rel=1e-12)


def test_origin_shifts_the_map():
    occ = np.zeros((20, 20), bool)
    occ[10:, :10] = True
    a = true_optimum(prepare_map(occ, RES, (0.0, 0.0), 0.2), (0.5, 1.5), (1.5, 0.5))
    b = true_optimum(prepare_map(occ, RES, (-10.0, 3.0), 0.2), (-9.5, 4.5), (-8.5, 3.5))
    assert b.length == pytest.approx(a.length, rel=1e-9)
    assert np.allclose(b.plan.waypoints - (-10.0, 3.0), a.plan.waypoints, atol=1e-9)
    assert tuple(b.plan.waypoints[0]) == (-9.5, 4.5)


def test_no_path_and_invalid_ends():
    occ = np.zeros((20, 20), bool)
    occ[:, 10] = True  # a wall across the whole map
    geometry = prepare_map(occ, RES, (0.0, 0.0), 0.2)
    assert true_optimum(geometry, (0.5, 1.0), (1.5, 1.0)).plan.status is PlanStatus.NO_PATH
    assert true_optimum(geometry, (0.95, 1.0), (1.5, 1.0)).plan.status is PlanStatus.INVALID_START
    assert true_optimum(geometry, (0.5, 1.0), (2.5, 1.0)).plan.status is PlanStatus.INVALID_GOAL
    # a wall with a gap of 0.4 m: just wide enough for a 0.4 m disk; one of 0.3 m is not
    occ2 = occ.copy()
    occ2[8:12, 10] = False
    assert true_optimum(prepare_map(occ2, RES, (0.0, 0.0), 0.2), (0.5, 1.0), (1.5, 1.0)).plan.solved
    occ3 = occ.copy()
    occ3[9:12, 10] = False
    narrow = true_optimum(prepare_map(occ3, RES, (0.0, 0.0), 0.2), (0.5, 1.0), (1.5, 1.0))
    assert narrow.plan.status is PlanStatus.NO_PATH


def test_extent_is_blocked():
    occ = np.zeros((10, 30), bool)
    geometry = prepare_map(occ, RES, (0.0, 0.0), 0.2)
    # start and goal at the edge's distance rho: the straight line along it is free
    assert true_optimum(geometry, (0.2, 0.2), (2.8, 0.2)).length == pytest.approx(2.6, rel=1e-12)
    assert true_optimum(geometry, (0.1, 0.5), (2.8, 0.5)).plan.status is PlanStatus.INVALID_START


# --------------------------------------------------------------------------- the bracket

GRIDS = st.integers(4, 8).flatmap(
    lambda h: st.integers(4, 8).flatmap(
        lambda w: st.lists(st.booleans(), min_size=h * w, max_size=h * w).map(lambda v: np.array(v).reshape(h, w))
    )
)


def _check_against_shapely(occ, rho, start, goal):
    geometry = prepare_map(occ, RES, (0.0, 0.0), rho)
    result = true_optimum(geometry, start, goal)
    if result.plan.status in (PlanStatus.INVALID_START, PlanStatus.INVALID_GOAL):
        return None
    bound = math.inf if result.length is None else result.length * (1 + 1e-9) + 1e-9
    lo, hi = shapely_bracket(occ, RES, rho, start, goal, bound=bound)
    if result.plan.status is PlanStatus.NO_PATH:
        assert hi == math.inf
        return result
    assert result.plan.status is PlanStatus.SOLVED, result.plan.message
    assert lo - 1e-7 <= result.length, (lo, result.length, hi)
    assert result.length <= hi + 1e-7, (lo, result.length, hi)
    # the drawn polyline keeps within CHORD_ERROR of the free space, and its clearance is exact
    assert path_clearance(geometry, result.plan.waypoints) >= rho - CHORD_ERROR - 1e-9
    return result


BRACKET_SETTINGS = settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@BRACKET_SETTINGS
@given(
    occ=GRIDS.map(lambda g: g & (np.random.default_rng(int(g.sum())).random(g.shape) < 0.35)),
    rho=st.floats(0.02, 0.1),
    data=st.data(),
)
def test_true_optimum_within_shapely_bracket(occ, rho, data):
    h, w = occ.shape
    geometry = prepare_map(occ, RES, (0.0, 0.0), rho)
    # start and goal: free points on a lattice of quarter cells
    grid = [(x * RES / 4, y * RES / 4) for x in range(1, 4 * w) for y in range(1, 4 * h)]
    free = [p for p in grid if geometry.point_free(*p)]
    assume(len(free) >= 2)
    start = data.draw(st.sampled_from(free))
    goal = data.draw(st.sampled_from(free))
    assume(start != goal)
    _check_against_shapely(occ, rho, start, goal)


def _two_routes() -> np.ndarray:
    occ = np.zeros((20, 20), bool)
    occ[7:, 10] = True
    occ[12:17, 10] = False
    return occ


WORKED = [
    # a comb: the path must weave between teeth
    (
        "comb",
        np.array(
            [
                [0, 0, 0, 0, 0, 0, 0, 0],
                [0, 1, 0, 0, 0, 1, 0, 0],
                [0, 1, 0, 1, 0, 1, 0, 0],
                [0, 1, 0, 1, 0, 1, 0, 0],
                [0, 0, 0, 1, 0, 0, 0, 0],
                [0, 0, 0, 1, 0, 0, 0, 0],
            ],
            bool,
        ),
        0.04,
        (0.05, 0.05),
        (0.75, 0.05),
    ),
    # a diagonal staircase: many corners on one side
    (
        "stairs",
        np.vstack([(np.eye(8, dtype=bool) | np.eye(8, k=1, dtype=bool))[:5], np.zeros((3, 8), bool)]),
        0.06,
        (0.1, 0.1),
        (0.7, 0.7),
    ),
    # diagonal neighbours only (corners shared by two cells are not convex corners)
    (
        "checker",
        np.array(
            [
                [0, 0, 0, 0, 0, 0],
                [0, 1, 0, 0, 0, 0],
                [0, 0, 1, 0, 0, 0],
                [0, 0, 0, 1, 0, 0],
                [0, 0, 0, 0, 0, 0],
                [0, 0, 0, 0, 0, 0],
            ],
            bool,
        ),
        0.05,
        (0.05, 0.2),
        (0.45, 0.45),
    ),
    # a wall with a hole: through the hole (turning little) or round the wall's top end (a
    # U-turn, shorter): what an arc costs decides
    (
        "two-routes",
        _two_routes(),
        0.2,
        (0.7408818981580902, 1.0842914442898999),
        (1.5610641381902952, 0.9793172764294031),
    ),
    # two diagonal walls with a gap of 0.141 m between their nearest corners: too narrow for a
    # 0.16 m disk, though the start's tangent reaches the circle of the corner at (0.5, 0.5) on
    # one side of the gap and the goal's leaves it on the other (its sector holds two free arcs)
    ("gap", np.eye(12, dtype=bool)[::-1] & ~np.isin(np.arange(12), [5])[None, :], 0.08, (0.58, 0.1), (0.1, 0.58)),
    ("gap-wide", np.eye(12, dtype=bool)[::-1] & ~np.isin(np.arange(12), [5])[None, :], 0.07, (0.57, 0.1), (0.1, 0.57)),
]


@pytest.mark.parametrize("name, occ, rho, start, goal", WORKED, ids=[w[0] for w in WORKED])
def test_worked_maps_within_shapely_bracket(name, occ, rho, start, goal):
    result = _check_against_shapely(occ, rho, start, goal)
    if name == "gap":
        assert result is not None and result.plan.status is PlanStatus.NO_PATH
        return
    assert result is not None and result.plan.solved
    straight = math.dist(start, goal)
    assert result.length > straight + 1e-3  # the obstacles matter in every worked map


# --------------------------------------------------------------------------- clearance


def test_segments_squares_distance_cases():
    x0, y0 = np.array([0.0]), np.array([0.0])
    cases = [
        (((-1.0, 0.5), (2.0, 0.5)), 0.0),  # through the square
        (((-1.0, 2.0), (2.0, 2.0)), 1.0),  # above it
        (((2.0, 2.0), (3.0, 3.0)), math.sqrt(2.0)),  # towards a corner
        (((0.5, 0.5), (0.6, 0.6)), 0.0),  # inside
        (((-1.0, 1.5), (1.5, -1.0)), 0.0),  # across a corner
        (((2.0, -5.0), (2.0, 5.0)), 1.0),  # beside it
    ]
    for (a, b), expected in cases:
        got = segments_squares_distance(np.array([a]), np.array([b]), x0, y0, 1.0)[0, 0]
        assert got == pytest.approx(expected, abs=1e-12), (a, b)


def test_true_min_clearance():
    occ = np.zeros((20, 20), bool)
    occ[9:11, 9:11] = True  # the square [0.9, 1.1]^2
    geometry = prepare_map(occ, RES, (0.0, 0.0), 0.2)
    assert true_min_clearance(geometry, [(0.5, 1.5), (1.5, 1.5)]) == pytest.approx(0.4 - 0.2, abs=1e-12)
    assert true_min_clearance(geometry, [(0.2, 1.0), (1.8, 1.0)]) == pytest.approx(-0.2, abs=1e-12)
    # along the walls of the extent at rho: touching, not entering
    assert true_min_clearance(geometry, [(0.2, 0.2), (0.2, 1.8), (1.8, 1.8)]) == pytest.approx(0.0, abs=1e-12)
    # leaving the extent is entering the blocked outside
    assert true_min_clearance(geometry, [(0.5, 0.5), (0.5, -0.5), (1.5, 0.5)]) == pytest.approx(-0.2)
    # far from everything but the walls: the exact distance is found beyond the first reach
    big = np.zeros((200, 200), bool)
    big[0, 0] = True
    far = prepare_map(big, RES, (0.0, 0.0), 0.2)
    assert path_clearance(far, [(10.0, 10.0), (10.0, 10.5)]) == pytest.approx(9.5, abs=1e-12)


@settings(max_examples=30, deadline=None)
@given(
    occ=GRIDS,
    pts=st.lists(st.tuples(st.floats(0.0, 0.8), st.floats(0.0, 0.8)), min_size=2, max_size=5),
)
def test_path_clearance_matches_brute_force(occ, pts):
    assume(occ.any())
    h, w = occ.shape
    pts = np.array([(min(x, w * RES), min(y, h * RES)) for x, y in pts])
    geometry = prepare_map(occ, RES, (0.0, 0.0), 0.05)
    rows, cols = np.nonzero(occ)
    x0 = cols * RES
    y0 = (h - 1 - rows) * RES
    d = segments_squares_distance(pts[:-1], pts[1:], x0, y0, RES).min()
    # the outside of the extent: the distance to the edges of the extent (pts are inside it)
    edge = min(pts[:, 0].min(), pts[:, 1].min(), w * RES - pts[:, 0].max(), h * RES - pts[:, 1].max())
    assert path_clearance(geometry, pts) == pytest.approx(min(d, edge), abs=1e-12)


# --------------------------------------------------------------------------- the cache


def test_map_is_prepared_once_for_many_queries(monkeypatch):
    monkeypatch.setattr(map_optimum, "_CACHE", type(map_optimum._CACHE)())
    calls = []
    real = map_optimum.prepare_map
    monkeypatch.setattr(map_optimum, "prepare_map", lambda *a, **k: calls.append(1) or real(*a, **k))
    occ = np.zeros((20, 20), bool)
    occ[9:11, 9:11] = True
    rng = np.random.default_rng(0)
    for _ in range(100):
        geometry = map_geometry(occ.copy(), RES, (0.0, 0.0), 0.2)
        s, g = rng.uniform(0.2, 1.8, 2), rng.uniform(0.2, 1.8, 2)
        true_optimum(geometry, s, g)
    assert len(calls) == 1
    map_geometry(occ, RES, (0.0, 0.0), 0.25)  # another rho is another geometry
    flipped = occ.copy()
    flipped[0, 0] = True
    map_geometry(flipped, RES, (0.0, 0.0), 0.2)  # another grid too
    assert len(calls) == 3


@pytest.mark.slow
@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    occ=GRIDS.map(lambda g: g & (np.random.default_rng(int(g.sum()) + 7).random(g.shape) < 0.45)),
    rho=st.floats(0.02, 0.15),
    data=st.data(),
)
def test_true_optimum_within_shapely_bracket_many(occ, rho, data):
    test_true_optimum_within_shapely_bracket.hypothesis.inner_test(occ, rho, data)


def test_segment_and_point_tests_match_brute_force():
    # the bucket index must find every cell near a segment: compare with all cells
    rng = np.random.default_rng(4)
    occ = rng.random((60, 80)) < 0.005
    res, rho = 0.05, 0.2
    geometry = prepare_map(occ, res, (0.0, 0.0), rho)
    h, w = occ.shape
    grid = np.pad(occ[::-1], 1, constant_values=True)  # the extent's ring included
    ks, cs = np.nonzero(grid)
    x0, y0 = (cs - 1) * res, (ks - 1) * res
    agree = free = 0
    for _ in range(400):
        a = rng.uniform((0, 0), (w * res, h * res))
        b = a + rng.normal(0.0, rng.choice([0.1, 0.5, 2.0]), 2)
        exact = segments_squares_distance(a[None], b[None], x0, y0, res).min() >= rho - 1e-9
        assert geometry.segment_free(a, b) == exact, (a, b)
        free += exact
        inside = 0 <= a[0] <= w * res and 0 <= a[1] <= h * res
        point = inside and points_squares_distance([a[0]], [a[1]], x0, y0, res).min() >= rho - 1e-9
        assert geometry.point_free(*a) == point, a
        agree += 1
    assert 20 < free < 380  # both outcomes were tried
