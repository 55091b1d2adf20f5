"""Difficulty strata: the narrowest gap on hand-made maps, difficulty.csv, per-stratum table."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from archie_sim.results import RunResult
from archie_sim.scenario import Scenario
from archie_sim.report.strata import (
    Difficulty,
    narrowest_gap,
    read_difficulty,
    scenario_difficulty,
    strata_table,
    stratum_of,
    write_difficulty,
)
from planner.problem import Arc, Plan, PlanStatus, Segment


def straight(a, b):
    return Plan(PlanStatus.SOLVED, waypoints=[a, b])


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
        (2.0, 1.5, 0.4), (2.0, -1.5, 0.4),
        (5.0, 0.6, 0.3), (5.0, -0.6, 0.3),
        (8.0, 1.0, 0.3), (8.0, 1.7, 0.3),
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


def test_difficulty_of_a_scenario_with_a_given_optimum():
    scenario = Scenario(
        name="gate", start=(0.0, 0.0), goal=(4.0, 0.0),
        obstacles=((2.0, 0.7, 0.2), (2.0, -0.7, 0.2)), hip_length=0.3, margin=0.05,
    )
    d = scenario_difficulty(scenario, straight((0, 0), (4, 0)))
    assert d.n_obstacles == 2
    assert d.optimal_length_m == pytest.approx(4.0)
    assert d.narrowest_gap_m == pytest.approx(1.0)
    assert d.narrowest_gap_over_width == pytest.approx(1.0 / 0.3)
    assert d.gap_pair == "0-1"
    assert stratum_of(d, "narrowest_gap_over_width") == "[3, 5)"
    failed = scenario_difficulty(scenario, Plan.failed(PlanStatus.NO_PATH))
    assert failed.optimal_length_m is None and failed.narrowest_gap_over_width is None
    assert stratum_of(failed, "optimal_length_m") == "no path"


def test_point_robot_ratio_is_infinite():
    scenario = Scenario(
        name="p", start=(0.0, 0.0), goal=(4.0, 0.0),
        obstacles=((2.0, 0.7, 0.2), (2.0, -0.7, 0.2)), hip_length=0.0, margin=0.0,
    )
    d = scenario_difficulty(scenario, straight((0, 0), (4, 0)))
    assert d.narrowest_gap_m == pytest.approx(1.0)
    assert d.narrowest_gap_over_width == math.inf


def test_difficulty_with_the_registered_optimal_planner():
    from planner import registry

    if "optimal" not in registry.available():
        pytest.skip("the optimal planner is not registered yet")
    try:
        registry.make("optimal")
    except Exception as exc:  # noqa: BLE001
        pytest.skip(f"optimal planner not importable yet: {exc}")
    # a gate just wide enough for the inflated robot, and a long way round
    scenario = Scenario(
        name="gate", start=(0.0, 0.0), goal=(4.0, 0.0),
        obstacles=((2.0, 0.45, 0.2), (2.0, -0.45, 0.2), (2.0, 1.6, 0.6), (2.0, -1.6, 0.6)),
    )
    d = scenario_difficulty(scenario)
    assert d.optimal_length_m == pytest.approx(4.0)
    assert d.narrowest_gap_m == pytest.approx(0.5)
    assert d.narrowest_gap_over_width >= 1 + 2 * scenario.margin / scenario.hip_length - 1e-9


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(0.05, 0.5)), min_size=2, max_size=8
    ),
    st.lists(st.tuples(st.floats(-6, 6), st.floats(-6, 6)), min_size=2, max_size=6),
)
def test_polyline_gap_matches_shapely(obstacles, points):
    """Independent check: the pairs a polyline meets, found by shapely."""
    from shapely.geometry import LineString

    pieces = [Segment(points[k], points[k + 1]) for k in range(len(points) - 1)]
    if any(p.length < 1e-6 for p in pieces):
        return
    path = LineString(points)
    expected = math.inf
    for i in range(len(obstacles)):
        for j in range(i + 1, len(obstacles)):
            (xi, yi, ri), (xj, yj, rj) = obstacles[i], obstacles[j]
            centre = LineString([(xi, yi), (xj, yj)])
            if centre.length < 1e-6:
                return  # coincident centres: degenerate
            u = np.array([xj - xi, yj - yi]) / centre.length
            for piece in pieces:
                v = (piece.b - piece.a) / piece.length
                if abs(u[0] * v[1] - u[1] * v[0]) < 1e-6:
                    return  # (nearly) parallel: collinear cases are documented as not counted
            # skip near-degenerate configurations where exact and shapely may disagree
            if path.distance(centre) < 1e-6 and not path.crosses(centre):
                return  # a touch or a near-miss: exact and shapely tolerances may disagree
            if path.intersects(centre):
                if path.intersection(centre).geom_type not in ("Point", "MultiPoint"):
                    return  # collinear overlap: documented as not counted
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


def test_difficulty_csv_round_trip(tmp_path):
    rows = [
        Difficulty("a", 3, 4.5, 0.6, 2.0, "0-2"),
        Difficulty("b", 0, 1.0, math.inf, math.inf, ""),
        Difficulty("c", 7, None, None, None, ""),
    ]
    write_difficulty(tmp_path, rows[:2])
    write_difficulty(tmp_path, rows[2:], append=True)
    assert read_difficulty(tmp_path) == rows


def _results():
    return [
        RunResult("easy", "p", "solved", 2, ratio=1.0, optimal_length_m=1.0),
        RunResult("easy", "q", "solved", 2, ratio=1.2, optimal_length_m=1.0),
        RunResult("hard", "p", "solved", 60, ratio=1.5, optimal_length_m=12.0),
        RunResult("hard", "q", "aborted", 60, optimal_length_m=12.0),
        RunResult("hard2", "p", "solved", 60, ratio=1.1, collides=True, optimal_length_m=11.0),
        RunResult("hard2", "q", "solved", 60, ratio=1.3, sim_status="contact", sim_contacts=3, optimal_length_m=11.0),
        RunResult("nopath", "p", "no_path", 8),
    ]


def _difficulties():
    return [
        Difficulty("easy", 2, 1.0, math.inf, math.inf),
        Difficulty("hard", 60, 12.0, 0.42, 1.4, "1-2"),
        Difficulty("hard2", 60, 11.0, 0.6, 2.0, "3-4"),
        Difficulty("nopath", 8, None, None, None),
    ]


def test_strata_table_counts_failures_like_the_summary():
    table = strata_table(_results(), _difficulties())
    by = {(r.dimension, r.stratum, r.planner): r for r in table.itertuples()}
    hard_p = by[("n_obstacles", "[50, 100)", "p")]
    assert (hard_p.runs, hard_p.solved, hard_p.collisions) == (2, 2, 1)  # hard2/p collides
    assert hard_p.ratio_median == pytest.approx(1.1)  # inverted-cdf median of (1.1, 1.5)
    hard_q = by[("n_obstacles", "[50, 100)", "q")]
    assert (hard_q.runs, hard_q.solved, hard_q.failures) == (2, 1, "aborted=1")
    assert hard_q.ratio_p95 == math.inf  # the aborted run counts as an infinite ratio
    assert (hard_q.sim_runs, hard_q.contacts) == (1, 1)
    assert by[("narrowest_gap_over_width", "open", "q")].success_rate == 1.0
    assert by[("narrowest_gap_over_width", "[0, 1.5)", "p")].solved == 1
    no = by[("optimal_length_m", "no path", "p")]
    assert (no.runs, no.solved) == (1, 0)
    assert no.ratio_median is None or math.isnan(no.ratio_median)
    # every run appears once per dimension
    for dimension in ("n_obstacles", "optimal_length_m", "narrowest_gap_over_width"):
        assert table[table.dimension == dimension].runs.sum() == len(_results())
    # bins in order along each dimension
    gaps = list(dict.fromkeys(table[table.dimension == "narrowest_gap_over_width"].stratum))
    assert gaps == ["[0, 1.5)", "[2, 3)", "open", "no path"]


def test_one_stratum_holding_everything_equals_the_summary():
    from archie_sim.report.summary import summarize

    everything = [Difficulty(r.scenario, 1, 1.0, math.inf, math.inf) for r in _results()]
    table = strata_table(_results(), everything, dimensions=("n_obstacles",))
    expected = summarize(_results(), ["p", "q"])
    assert list(table.planner) == ["p", "q"]
    for row, summary in zip(table.itertuples(), expected):
        assert (row.runs, row.solved, row.collisions, row.contacts) == (summary.runs, summary.solved, summary.collisions, summary.contacts)
        assert row.ratio_p95 == summary.ratio_p95


def test_strata_table_from_a_dataframe_matches_rows(tmp_path):
    import pandas as pd

    from archie_sim.sweep.store import append_rows, write_header

    path = tmp_path / "results.csv"
    write_header(path)
    append_rows(path, _results())
    frame = pd.read_csv(path, keep_default_na=True)
    a = strata_table(_results(), _difficulties())
    b = strata_table(frame, _difficulties())
    pd.testing.assert_frame_equal(a, b)


def test_unknown_scenarios_and_html(tmp_path):
    from archie_sim.report.strata import strata_html, strata_text

    table = strata_table(_results(), _difficulties()[:1])
    assert "unknown" in set(table.stratum)
    page = strata_html(table)
    assert page.count("<table>") == 3 and "open" in page
    text = strata_text(table)
    assert "Number of obstacles" in text and "unknown" in text
