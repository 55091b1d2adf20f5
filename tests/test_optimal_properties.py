"""Property tests for `optimal` (hypothesis): bounds, invariance, safety of the polyline."""

import heapq
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from planner import registry
from planner.check import pieces_clearance, polyline_clearance
from planner.geometry import segments_points_distance
from planner.optimal import OptimalPlanner
from planner.problem import TOL, Arc, PlanStatus, Problem, polyline_length

PLANNER = OptimalPlanner()
SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])

coordinate = st.floats(-5.0, 5.0, allow_nan=False)
disk = st.tuples(coordinate, coordinate, st.floats(0.0, 1.6, allow_nan=False))
endpoint = st.tuples(st.floats(-7.0, 7.0), st.floats(-7.0, 7.0))


@st.composite
def problems(draw, max_disks: int = 8):
    disks = draw(st.lists(disk, max_size=max_disks))
    if disks and draw(st.booleans()):
        # a chain of overlapping disks (a wall) through a random point
        x, y, _ = disks[0]
        angle = draw(st.floats(0.0, math.pi))
        r = draw(st.floats(0.3, 0.8))
        disks += [(x + t * math.cos(angle), y + t * math.sin(angle), r) for t in np.arange(-2.0, 2.01, r)]
    problem = Problem.from_disks(draw(endpoint), draw(endpoint), disks or np.zeros((0, 3)))
    assume(problem.endpoint_status() is None)
    return problem


def transform(problem: Problem, angle: float, shift, mirror: bool) -> Problem:
    rotation = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    if mirror:
        rotation = rotation @ np.diag([-1.0, 1.0])
    move = lambda p: np.asarray(p, dtype=float).reshape(-1, 2) @ rotation.T + np.asarray(shift)  # noqa: E731
    return Problem(move(problem.start)[0], move(problem.goal)[0], move(problem.centres), problem.radii)


def straight(problem: Problem) -> float:
    return float(np.hypot(*(problem.goal - problem.start)))


@SETTINGS
@given(problems())
def test_never_shorter_than_the_straight_line(problem):
    result = PLANNER.plan(problem)
    assert result.status in (PlanStatus.SOLVED, PlanStatus.NO_PATH), result.message
    if result.solved:
        assert result.length >= straight(problem) - 1e-9


@SETTINGS
@given(problems(), st.floats(0.0, 2 * math.pi), st.tuples(st.floats(-50, 50), st.floats(-50, 50)), st.booleans())
def test_invariant_under_rigid_motions(problem, angle, shift, mirror):
    moved = transform(problem, angle, shift, mirror)
    assume(moved.endpoint_status() is None)
    a, b = PLANNER.plan(problem), PLANNER.plan(moved)
    assert a.status == b.status
    if a.solved:
        assert b.length == pytest.approx(a.length, rel=1e-7, abs=1e-9)


@SETTINGS
@given(problems())
def test_path_is_continuous_safe_and_close_to_exact(problem):
    result = PLANNER.plan(problem)
    if not result.solved:
        return
    pieces = result.pieces
    assert np.allclose(pieces[0].a, problem.start, atol=1e-9)
    assert np.allclose(pieces[-1].b, problem.goal, atol=1e-9)
    for before, after in zip(pieces[:-1], pieces[1:]):
        assert np.allclose(before.b, after.a, atol=1e-9)
    for piece in pieces:
        if isinstance(piece, Arc):
            assert abs(piece.sweep) < 2 * math.pi
    assert result.length == pytest.approx(sum(p.length for p in pieces), rel=1e-12)
    assert not pieces_clearance(pieces, problem.centres, problem.radii).collides
    waypoints = result.waypoints
    assert np.allclose(waypoints[0], problem.start) and np.allclose(waypoints[-1], problem.goal)
    assert not polyline_clearance(waypoints, problem.centres, problem.radii).collides
    poly = polyline_length(waypoints)
    # the circumscribed polyline is feasible, so the optimum is no longer than it
    assert result.length <= poly + 1e-9
    assert poly <= result.length * 1.005 + 1e-12


def grid_path_length(problem: Problem, spacing: float = 0.35) -> float | None:
    """Length of a feasible path found on an 8-connected grid (plus the straight legs from
    start and goal to every visible grid node near them), or None when the grid finds none.
    Edges are checked exactly, so any length found is that of a collision-free polyline."""
    lo = np.minimum(problem.start, problem.goal) - 3.0
    hi = np.maximum(problem.start, problem.goal) + 3.0
    if problem.n_disks:
        lo = np.minimum(lo, (problem.centres - problem.radii[:, None]).min(axis=0) - 1.0)
        hi = np.maximum(hi, (problem.centres + problem.radii[:, None]).max(axis=0) + 1.0)
    xs = np.arange(lo[0], hi[0] + spacing, spacing)
    ys = np.arange(lo[1], hi[1] + spacing, spacing)
    nodes = np.array([(x, y) for x in xs for y in ys])
    nx, ny = len(xs), len(ys)

    def free(a, b):
        if problem.n_disks == 0:
            return np.ones(len(a), dtype=bool)
        gaps = segments_points_distance(a, b, problem.centres) - (problem.radii - TOL)[None, :]
        return (gaps >= 0).all(axis=1)

    index = lambda i, j: i * ny + j  # noqa: E731
    edges: dict[int, list] = {}
    pairs = []
    for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
        for i in range(nx):
            for j in range(ny):
                i2, j2 = i + di, j + dj
                if 0 <= i2 < nx and 0 <= j2 < ny:
                    pairs.append((index(i, j), index(i2, j2)))
    pairs = np.array(pairs)
    ok = free(nodes[pairs[:, 0]], nodes[pairs[:, 1]])
    s_id, g_id = len(nodes), len(nodes) + 1
    points = np.vstack([nodes, problem.start, problem.goal])
    for end_id, end in ((s_id, problem.start), (g_id, problem.goal)):
        near = np.flatnonzero(np.hypot(*(nodes - end).T) < 2.5 * spacing)
        vis = near[free(np.repeat(end[None, :], len(near), axis=0), nodes[near])]
        pairs = np.vstack([pairs, np.column_stack([np.full(len(vis), end_id), vis])])
        ok = np.concatenate([ok, np.ones(len(vis), dtype=bool)])
    for a, b in pairs[ok].tolist():
        w = float(np.hypot(*(points[a] - points[b])))
        edges.setdefault(a, []).append((b, w))
        edges.setdefault(b, []).append((a, w))
    best = {s_id: 0.0}
    heap = [(0.0, s_id)]
    while heap:
        g, u = heapq.heappop(heap)
        if u == g_id:
            return g
        if g > best.get(u, math.inf):
            continue
        for v, w in edges.get(u, ()):
            if g + w < best.get(v, math.inf):
                best[v] = g + w
                heapq.heappush(heap, (g + w, v))
    return None


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(problems(max_disks=6))
def test_no_longer_than_a_grid_path_and_complete(problem):
    result = PLANNER.plan(problem)
    grid = grid_path_length(problem)
    if grid is not None:
        assert result.solved, "the grid found a feasible path where optimal found none"
        assert result.length <= grid + 1e-9
    if result.solved:
        assert result.length >= straight(problem) - 1e-9


# every other numpy-only planner, registered or not: an import error fails, never skips
OTHERS = [name for name in registry.names() if name != "optimal" and not name.startswith("ompl")]


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(problems(max_disks=6))
def test_no_longer_than_any_collision_free_path_of_another_planner(problem):
    result = PLANNER.plan(problem)
    for name in OTHERS:
        other = registry.make(name).plan(problem)
        if not other.solved:
            continue
        if name == "bintree-plus":  # its own path, not optimal's through the fallback
            assert other.stats["fallback"] == 0, f"bintree-plus fell back: {other.stats['fallback_reason']}"
        if polyline_clearance(other.waypoints, problem.centres, problem.radii).collides:
            continue
        assert result.solved, f"{name} found a collision-free path where optimal found none"
        floor = result.length * (1 - 1e-9) - TOL
        assert polyline_length(other.waypoints) >= floor, name
