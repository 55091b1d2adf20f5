"""One of each: the segment-enters-disk kernel (scalar and vector forms agree exactly and
match the exact distance), the point dedupe and the polyline length."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.geometry import (
    dedupe_points,
    pairs_enter_disks,
    segment_enters_disk,
    segment_points_distance,
    segments_enter_disks,
)
from planner.problem import TOL, leg_length, polyline_length

coordinate = st.floats(-20.0, 20.0, allow_nan=False, allow_infinity=False)
point = st.tuples(coordinate, coordinate)
limit = st.one_of(st.floats(-1.0, 8.0, allow_nan=False), st.just(0.0))


@settings(max_examples=300, deadline=None)
@given(
    st.lists(st.tuples(point, point), min_size=1, max_size=6), st.lists(st.tuples(point, limit), min_size=1, max_size=6)
)
def test_scalar_and_vector_kernels_agree(segments, disks):
    a = np.array([s[0] for s in segments])
    b = np.array([s[1] for s in segments])
    centres = np.array([d[0] for d in disks])
    limits = np.array([d[1] for d in disks])
    mask = segments_enter_disks(a, b, centres, limits)
    assert mask.shape == (len(a), len(centres))
    for k in range(len(a)):
        dx, dy = float(b[k, 0] - a[k, 0]), float(b[k, 1] - a[k, 1])
        for n in range(len(centres)):
            scalar = segment_enters_disk(
                float(a[k, 0]),
                float(a[k, 1]),
                dx,
                dy,
                dx * dx + dy * dy,
                float(centres[n, 0]),
                float(centres[n, 1]),
                float(limits[n]),
            )
            assert scalar == bool(mask[k, n])
    # the pairwise form: segment k against disk n for every (k, n) pair, the same booleans
    k, n = np.divmod(np.arange(mask.size), len(centres))
    assert np.array_equal(pairs_enter_disks(a[k], b[k], centres[n], limits[n]), mask.ravel())


@settings(max_examples=300, deadline=None)
@given(point, point, point, st.floats(0.0, 8.0, allow_nan=False))
def test_the_kernel_is_the_distance_test(a, b, centre, radius):
    """Away from the boundary (1e-9 m of rounding either way) the kernel says what the exact
    distance says: entered when closer to the centre than ``R - TOL``."""
    limit = radius - TOL
    distance = float(segment_points_distance(np.array(a), np.array(b), np.array([centre]))[0])
    dx, dy = b[0] - a[0], b[1] - a[1]
    entered = segment_enters_disk(a[0], a[1], dx, dy, dx * dx + dy * dy, centre[0], centre[1], limit)
    if limit <= 0.0:
        assert not entered
    elif distance < limit - 1e-9:
        assert entered
    elif distance > limit + 1e-9:
        assert not entered


def test_kernel_worked_examples():
    # the segment (0, 0) -> (4, 0) against disks of radius 1 (limit 1 - TOL)
    enters = lambda cx, cy, r: segment_enters_disk(0.0, 0.0, 4.0, 0.0, 16.0, cx, cy, r - TOL)  # noqa: E731
    assert enters(2.0, 0.5, 1.0)  # crosses it
    assert not enters(2.0, 1.0, 1.0)  # touches it: allowed
    assert not enters(5.5, 0.0, 1.0)  # beyond the end point
    assert enters(4.5, 0.0, 1.0)  # the end point is inside
    assert not enters(2.0, 0.0, TOL)  # a disk of radius TOL blocks nothing
    assert segment_enters_disk(1.0, 1.0, 0.0, 0.0, 0.0, 1.5, 1.0, 1.0)  # a point segment inside
    assert segments_enter_disks(np.zeros((0, 2)), np.zeros((0, 2)), [[0, 0]], [1.0]).shape == (0, 1)


@settings(max_examples=200, deadline=None)
@given(st.lists(point, min_size=1, max_size=12), st.integers(0, 3))
def test_dedupe_drops_consecutive_repeats_only(points, repeat):
    points = np.array(points)
    doubled = np.repeat(points, repeat + 1, axis=0)
    out = dedupe_points(doubled)
    assert np.array_equal(out[0], points[0])
    steps = np.hypot(*np.diff(out, axis=0).T)
    assert np.all(steps > 1e-12)
    # only steps of at most 1e-12 m were dropped (each moves the later points by that much)
    assert math.isclose(polyline_length(out), polyline_length(doubled), rel_tol=1e-9, abs_tol=2e-12 * len(doubled))


@settings(max_examples=200, deadline=None)
@given(point, st.lists(point, min_size=0, max_size=12))
def test_leg_length_is_the_polyline_length(x, points):
    pts = np.array(points).reshape(-1, 2)
    whole = np.vstack([np.array(x)[None, :], pts])
    assert math.isclose(leg_length(np.array(x), pts), polyline_length(whole), rel_tol=1e-12, abs_tol=1e-12)


def test_dedupe_worked_example():
    points = [[0, 0], [0, 0], [1, 0], [1, 5e-13], [1, 1], [0, 0]]
    assert dedupe_points(points).tolist() == [[0, 0], [1, 0], [1, 1], [0, 0]]
    assert dedupe_points(np.zeros((0, 2))).shape == (0, 2)
    # measured from the last point kept: a creeping run of tiny steps is not lost
    assert dedupe_points([[0, 0], [6e-13, 0], [1.2e-12, 0]]).tolist() == [[0, 0], [1.2e-12, 0]]
