"""`planner.measures`: the narrowest gap a path passes through, on hand-made maps and
against shapely as an independent oracle."""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from planner.measures import arc_meets, narrowest_gap, segments_meet
from planner.problem import Arc, Segment


def test_straight_path_between_two_disks():
    obstacles = [(2.0, 1.0, 0.4), (2.0, -1.0, 0.4)]
    gap, pair = narrowest_gap([Segment((0, 0), (4, 0))], obstacles)
    assert gap == pytest.approx(2.0 - 0.8)
    assert pair == (0, 1)


def test_path_above_both_disks_is_open():
    obstacles = [(2.0, 1.0, 0.4), (2.0, -1.0, 0.4)]
    pieces = [Segment((0, 0), (2, 2)), Segment((2, 2), (4, 0))]
    assert narrowest_gap(pieces, obstacles) == (math.inf, None)


def test_narrowest_of_several_gaps_and_far_pairs_do_not_count():
    # a wide gate at x=2 (gap 2.2), a narrow one at x=5 (gap 0.6), and a tight pair at x=8
    # that lies entirely above the path (not passed between)
    obstacles = [
        (2.0, 1.5, 0.4),
        (2.0, -1.5, 0.4),
        (5.0, 0.6, 0.3),
        (5.0, -0.6, 0.3),
        (8.0, 1.0, 0.3),
        (8.0, 1.7, 0.3),
    ]
    gap, pair = narrowest_gap([Segment((0, 0), (10, 0))], obstacles)
    assert gap == pytest.approx(1.2 - 0.6)
    assert pair == (2, 3)


def test_touching_a_centre_segment_counts():
    obstacles = [(1.0, 0.0, 0.2), (1.0, 2.0, 0.2)]
    # the path ends exactly on the segment joining the centres
    gap, _ = narrowest_gap([Segment((0, 1), (1, 1))], obstacles)
    assert gap == pytest.approx(1.6)


def test_arc_that_wraps_past_a_neighbour():
    obstacles = [(0.0, 0.0, 0.5), (0.0, 3.0, 0.5)]
    # arc of radius 1 about obstacle 0, counter-clockwise from -90 degrees
    short = Arc((0.0, 0.0), 1.0, -math.pi / 2, 0.9 * math.pi)  # ends at +72 degrees
    long = Arc((0.0, 0.0), 1.0, -math.pi / 2, 1.1 * math.pi)  # passes +90 degrees
    assert narrowest_gap([short], obstacles) == (math.inf, None)
    gap, pair = narrowest_gap([long], obstacles)
    assert gap == pytest.approx(2.0) and pair == (0, 1)
    clockwise = Arc((0.0, 0.0), 1.0, -math.pi / 2, -1.1 * math.pi)  # via 180 degrees, ends at 108
    gap, _ = narrowest_gap([clockwise], obstacles)
    assert gap == pytest.approx(2.0)
    clockwise_short = Arc((0.0, 0.0), 1.0, -math.pi / 2, -0.9 * math.pi)
    assert narrowest_gap([clockwise_short], obstacles)[0] == math.inf


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(0.05, 0.5)), min_size=2, max_size=8),
    st.lists(st.tuples(st.floats(-6, 6), st.floats(-6, 6)), min_size=2, max_size=6),
)
def test_polyline_gap_matches_shapely(obstacles, points):
    """Independent check: the pairs a polyline meets, found by shapely."""
    from shapely.geometry import LineString

    pieces = [Segment(points[k], points[k + 1]) for k in range(len(points) - 1)]
    assume(all(p.length >= 1e-6 for p in pieces))
    path = LineString(points)
    expected = math.inf
    for i in range(len(obstacles)):
        for j in range(i + 1, len(obstacles)):
            (xi, yi, ri), (xj, yj, rj) = obstacles[i], obstacles[j]
            centre = LineString([(xi, yi), (xj, yj)])
            assume(centre.length >= 1e-6)  # coincident centres: degenerate
            u = np.array([xj - xi, yj - yi]) / centre.length
            for piece in pieces:
                v = (piece.b - piece.a) / piece.length
                # (nearly) parallel: collinear cases are documented as not counted
                assume(abs(u[0] * v[1] - u[1] * v[0]) >= 1e-6)
            # skip near-degenerate configurations where exact and shapely may disagree
            # a touch or a near-miss: exact and shapely tolerances may disagree
            assume(not (path.distance(centre) < 1e-6 and not path.crosses(centre)))
            if path.intersects(centre):
                # collinear overlap: documented as not counted
                assume(path.intersection(centre).geom_type in ("Point", "MultiPoint"))
                expected = min(expected, math.hypot(xi - xj, yi - yj) - ri - rj)
    gap, _ = narrowest_gap(pieces, obstacles)
    if math.isinf(expected):
        assert math.isinf(gap) or gap >= expected
    else:
        assert gap == pytest.approx(expected, abs=1e-9)


@settings(max_examples=30, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(-3, 3), st.floats(-3, 3))
def test_gap_is_invariant_under_rigid_motion(theta, dx, dy):
    obstacles = np.array([(2.0, 1.0, 0.4), (2.0, -1.0, 0.4), (3.0, 0.5, 0.2), (1.0, -3.0, 0.5)])
    points = np.array([(0.0, 0.0), (2.5, -0.2), (4.0, 0.0)])
    rot = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]])
    moved_points = points @ rot.T + [dx, dy]
    moved = obstacles.copy()
    moved[:, :2] = obstacles[:, :2] @ rot.T + [dx, dy]

    def pieces(p):
        return [Segment(p[k], p[k + 1]) for k in range(len(p) - 1)]

    a = narrowest_gap(pieces(points), obstacles)
    b = narrowest_gap(pieces(moved_points), moved)
    assert a[1] == b[1]
    assert a[0] == pytest.approx(b[0], abs=1e-9)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-3, 3), min_size=8, max_size=8))
def test_segments_meet_agrees_with_shapely(xs):
    """A crossing or touch of two non-parallel segments, against shapely."""
    from shapely.geometry import LineString

    p, q, a, b = np.array(xs).reshape(4, 2)
    r, s = q - p, b - a
    assume(np.hypot(*r) > 1e-3 and np.hypot(*s) > 1e-3)
    assume(abs(r[0] * s[1] - r[1] * s[0]) > 1e-3 * np.hypot(*r) * np.hypot(*s))  # clearly not parallel
    one, other = LineString([p, q]), LineString([a, b])
    assume(one.distance(other) > 1e-6 or one.crosses(other))  # no near-touch (tolerances differ)
    assert bool(segments_meet(p, q, a[None], b[None])[0]) == one.intersects(other)


def test_arc_meets_only_on_its_sweep():
    # a unit arc about the origin, counter-clockwise from 0 to 90 degrees
    arc = Arc((0.0, 0.0), 1.0, 0.0, math.pi / 2)
    a = np.array([(0.5, 0.5), (-0.5, -0.5), (0.5, 0.5), (2.0, 2.0)])
    b = np.array([(2.0, 2.0), (-2.0, -2.0), (0.6, 0.6), (3.0, 3.0)])
    # crosses at 45 degrees; crosses the circle at 225 (off the arc); stays inside; stays outside
    assert segments_meet((0, 0), (1, 0), a[:1], b[:1]).tolist() == [False]
    assert arc_meets(arc, a, b).tolist() == [True, False, False, False]
