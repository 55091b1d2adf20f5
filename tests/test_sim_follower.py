"""Followers and tracking error without PyBullet: an ideal unicycle executes the commands."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from archie_sim.errors import SimError
from archie_sim.sim.follower import (
    FOLLOWERS,
    PurePursuit,
    TurnWalk,
    TurnWalkParams,
    clean_waypoints,
    follower_params,
    initial_heading,
    make_follower,
    wrap_angle,
)
from archie_sim.sim.scene import DEFAULT_TIMESTEP
from archie_sim.sim.tracking import distances_to_polyline, tracking_error_max
from planner.problem import polyline_length as path_length

pytestmark = pytest.mark.sim

DT = DEFAULT_TIMESTEP  # the simulation's control tick (s)


def unicycle(follower, start, yaw, max_steps=200_000):
    """Integrate the commands exactly as a perfect base would; returns (points, arrived)."""
    x, y = start
    points = [(x, y)]
    for _ in range(max_steps):
        command = follower.command(x, y, yaw)
        if command.done:
            return np.array(points), True
        assert abs(command.forward) <= follower.params.speed + 1e-12
        assert abs(command.turn) <= follower.params.turn_rate + 1e-12
        x += command.forward * math.cos(yaw) * DT
        y += command.forward * math.sin(yaw) * DT
        yaw += command.turn * DT
        points.append((x, y))
    return np.array(points), False


polylines = st.lists(st.tuples(st.floats(-3, 3), st.floats(-3, 3)), min_size=2, max_size=5).filter(
    lambda pts: all(math.dist(a, b) > 0.05 for a, b in zip(pts, pts[1:]))
)


@settings(max_examples=15, deadline=None)
@given(polylines)
def test_turn_walk_stays_within_tolerance_of_any_polyline(points):
    follower = TurnWalk(points)
    executed, arrived = unicycle(follower, points[0], initial_heading(points))
    assert arrived
    params = follower.params
    assert math.dist(executed[-1], points[-1]) <= params.goal_tolerance
    assert tracking_error_max(points, executed) <= max(params.corner_tolerance, params.goal_tolerance) + 1e-3


def test_pure_pursuit_cuts_a_right_angle_corner():
    points = [(0.0, 0.0), (2.0, 0.0), (2.0, 2.0)]
    follower = PurePursuit(points)
    executed, arrived = unicycle(follower, points[0], 0.0)
    assert arrived
    error = tracking_error_max(points, executed)
    # The cut is bounded by the look-ahead distance and clearly larger than turn-walk's.
    assert 0.02 < error < follower.params.lookahead_m
    tw, _ = unicycle(TurnWalk(points), points[0], 0.0)
    assert tracking_error_max(points, tw) < error


def test_turn_walk_turns_on_the_spot_first():
    follower = TurnWalk([(0.0, 0.0), (0.0, 1.0)])
    command = follower.command(0.0, 0.0, 0.0)
    assert command.forward == 0.0 and command.turn == pytest.approx(0.8)


def test_waypoints_are_cleaned_and_validated():
    assert clean_waypoints([(0, 0), (0, 0), (1, 0), (1, 0)]).tolist() == [[0, 0], [1, 0]]
    with pytest.raises(SimError, match="no waypoints"):
        clean_waypoints(np.zeros((0, 2)))
    with pytest.raises(SimError, match="finite"):
        clean_waypoints([(0, 0), (math.nan, 1)])
    assert initial_heading([(0, 0), (0, 0), (0, 2)]) == pytest.approx(math.pi / 2)


def test_unknown_mode_and_parameter_are_explained():
    with pytest.raises(SimError, match="did you mean 'pure-pursuit'"):
        make_follower("pure-persuit", [(0, 0), (1, 0)])
    with pytest.raises(SimError, match="did you mean 'speed'"):
        follower_params("turn-walk", sped=0.1)
    assert follower_params("turn-walk", speed=0.1) == TurnWalkParams(speed=0.1)
    assert set(FOLLOWERS) == {"turn-walk", "pure-pursuit"}


@given(st.floats(-50, 50))
def test_wrap_angle_range(angle):
    wrapped = wrap_angle(angle)
    assert -math.pi <= wrapped < math.pi
    assert math.isclose(math.cos(wrapped), math.cos(angle), abs_tol=1e-9)
    assert math.isclose(math.sin(wrapped), math.sin(angle), abs_tol=1e-9)


def test_tracking_error_worked_example():
    poly = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0)]
    points = [(0.5, 0.1), (1.2, 0.5), (2.0, 2.0), (-0.3, 0.0)]
    d = distances_to_polyline(poly, points)
    assert d == pytest.approx([0.1, 0.2, math.hypot(1.0, 1.0), 0.3])
    assert tracking_error_max(poly, points) == pytest.approx(math.sqrt(2))
    assert path_length([(0, 0), (3, 4), (3, 5)]) == pytest.approx(6.0)
    assert distances_to_polyline([(1.0, 1.0)], [(4.0, 5.0)]) == pytest.approx([5.0])


@pytest.mark.parametrize("mode", ["turn-walk", "pure-pursuit"])
def test_ahead_is_the_waypoints_not_reached_yet(mode):
    points = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0)]
    follower = make_follower(mode, points)
    assert follower.ahead().tolist() == [[1.0, 0.0], [1.0, 1.0]]
    follower.command(0.5, 0.0, 0.0)
    assert follower.ahead().tolist() == [[1.0, 0.0], [1.0, 1.0]]
    follower.command(1.0, 0.0, math.pi / 2)  # at the corner
    assert follower.ahead().tolist() == [[1.0, 1.0]]
    assert follower.command(1.0, 1.0, math.pi / 2).done and len(follower.ahead()) == 0
