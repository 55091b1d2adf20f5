"""Worked examples and properties of the plane geometry and the exact checker."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from planner.check import pieces_clearance, polyline_clearance
from planner.geometry import (
    arc_points_distance,
    line_intersection,
    segment_points_distance,
    segments_points_distance,
    tangent_points,
)
from planner.problem import TOL, Arc, Segment

from helpers import blocking_mask

coord = st.floats(-20, 20, allow_nan=False)
point = st.tuples(coord, coord).map(np.array)


def test_segment_distance_uses_perpendicular_inside_and_ends_outside():
    d = segment_points_distance([0, 0], [4, 0], [[2, 1], [-3, 4], [7, -4], [4, 0]])
    np.testing.assert_allclose(d, [1.0, 5.0, 5.0, 0.0])


def test_degenerate_segment_is_a_point():
    np.testing.assert_allclose(segment_points_distance([1, 1], [1, 1], [[4, 5]]), [5.0])


def test_blocking_is_strict_so_touching_is_free():
    centres = np.array([[2.0, 1.0], [2.0, 0.5]])
    assert blocking_mask([0, 0], [4, 0], centres, [1.0, 1.0]).tolist() == [False, True]


def test_tangent_points_worked_example():
    # From (2, 0) to the unit circle: alpha = 60 degrees.
    t_minus, t_plus = tangent_points([2.0, 0.0], [0.0, 0.0], 1.0)
    np.testing.assert_allclose(t_minus, [0.5, -math.sqrt(3) / 2], atol=1e-12)
    np.testing.assert_allclose(t_plus, [0.5, math.sqrt(3) / 2], atol=1e-12)
    assert tangent_points([0.5, 0.0], [0.0, 0.0], 1.0) is None


def test_tangent_points_from_above_need_no_special_case():
    # theta = 90 degrees: the seed's one-argument arctangent would divide by zero here.
    t_minus, t_plus = tangent_points([0.0, 2.0], [0.0, 0.0], 1.0)
    np.testing.assert_allclose(t_minus, [math.sqrt(3) / 2, 0.5], atol=1e-12)
    np.testing.assert_allclose(t_plus, [-math.sqrt(3) / 2, 0.5], atol=1e-12)


def test_line_intersection_vertical_and_horizontal():
    np.testing.assert_allclose(line_intersection([1, -5], [1, 5], [-3, 2], [8, 2]), [1, 2])
    np.testing.assert_allclose(line_intersection([0, 0], [1, 1], [0, 2], [1, 1]), [1, 1])
    assert line_intersection([0, 0], [1, 0], [0, 1], [5, 1]) is None


@given(point, point, st.lists(point, min_size=1, max_size=6))
def test_vectorised_distances_agree(a, b, points):
    points = np.array(points)
    many = segments_points_distance([a, a], [b, b], points)
    one = segment_points_distance(a, b, points)
    np.testing.assert_allclose(many[0], one, atol=1e-9)
    # Never more than the distance to either end, never negative.
    assert np.all(one <= np.hypot(*(points - a).T) + 1e-9)
    assert np.all(one >= 0)


@given(point, st.floats(0.1, 5), st.floats(-math.pi, math.pi), st.floats(-6, 6), point)
def test_arc_distance_matches_dense_sampling(centre, radius, start, sweep, p):
    exact = arc_points_distance(centre, radius, start, sweep, [p])[0]
    angles = start + np.linspace(0, sweep, 20001)
    samples = centre + radius * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    sampled = np.min(np.hypot(*(samples - p).T))
    assert exact <= sampled + 1e-9
    assert sampled - exact <= radius * abs(sweep) / 20000 + 1e-9


def test_polyline_clearance_names_disk_and_segment():
    clearance = polyline_clearance([[0, 0], [4, 0], [4, 4]], [[2, 0.5], [10, 10]], [1.0, 1.0])
    assert clearance.disk == 0 and clearance.element == 0
    assert clearance.value == pytest.approx(-0.5)
    assert clearance.collides


def test_touching_is_not_a_collision():
    clearance = polyline_clearance([[0, 0], [4, 0]], [[2, 1]], [1.0])
    assert abs(clearance.value) < 1e-12 and not clearance.collides
    assert polyline_clearance([[0, 0], [4, 0]], [[2, 1 - TOL / 2]], [1.0]).collides is False
    assert polyline_clearance([[0, 0], [4, 0]], [[2, 1 - 4 * TOL]], [1.0]).collides is True


def test_pieces_clearance_with_an_arc():
    arc = Arc(centre=[0, 0], radius=1.0, start_angle=-math.pi / 2, sweep=math.pi)  # right half
    pieces = (Segment([0, -1], [0, -1]), arc)
    # A disk of radius 0.5 at (2, 0): nearest arc point (1, 0), clearance 0.5.
    assert pieces_clearance(pieces, [[2, 0]], [0.5]).value == pytest.approx(0.5)
    # At (-2, 0) the arc's nearest points are its ends (0, +-1): sqrt(5) - 0.5.
    assert pieces_clearance((arc,), [[-2, 0]], [0.5]).value == pytest.approx(math.sqrt(5) - 0.5)


def test_no_disks_means_infinite_clearance():
    assert polyline_clearance([[0, 0], [1, 1]], np.zeros((0, 2)), []).value == math.inf
