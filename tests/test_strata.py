"""Difficulty: the measure of a scenario with a given optimum, computed and stored by the
sweep worker, read back (never planned) by the report; difficulty.csv; per-stratum table."""

import json
import math

import pytest

from archie_sim.difficulty import Difficulty, scenario_difficulty
from archie_sim.report.strata import (
    NOT_RECORDED,
    read_difficulty,
    strata_section,
    strata_table,
    stratum_of,
    sweep_difficulty,
    write_difficulty,
)
from archie_sim.results import RunResult
from archie_sim.scenario import Scenario
from planner.problem import Plan, PlanStatus


def straight(a, b):
    return Plan(PlanStatus.SOLVED, waypoints=[a, b])


def test_difficulty_of_a_scenario_with_a_given_optimum():
    scenario = Scenario(
        name="gate",
        start=(0.0, 0.0),
        goal=(4.0, 0.0),
        obstacles=((2.0, 0.7, 0.2), (2.0, -0.7, 0.2)),
        hip_length=0.3,
        margin=0.05,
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
        name="p",
        start=(0.0, 0.0),
        goal=(4.0, 0.0),
        obstacles=((2.0, 0.7, 0.2), (2.0, -0.7, 0.2)),
        hip_length=0.0,
        margin=0.0,
    )
    d = scenario_difficulty(scenario, straight((0, 0), (4, 0)))
    assert d.narrowest_gap_m == pytest.approx(1.0)
    assert d.narrowest_gap_over_width == math.inf


def _gate_scenario():
    # a gate just wide enough for the inflated robot, and a long way round
    return Scenario(
        name="gate",
        start=(0.0, 0.0),
        goal=(4.0, 0.0),
        obstacles=((2.0, 0.45, 0.2), (2.0, -0.45, 0.2), (2.0, 1.6, 0.6), (2.0, -1.6, 0.6)),
    )


def test_the_sweep_worker_stores_the_difficulty_of_its_optimum():
    from archie_sim.sweep import SweepTask, run_task

    scenario = _gate_scenario()
    output = run_task(SweepTask(scenario.to_yaml(), "gate.yaml", (), repeats=1, time_limit=None))
    assert output.reference["status"] == "solved"
    d = Difficulty.from_record("gate", json.loads(json.dumps(output.reference["difficulty"], allow_nan=False)))
    assert d.optimal_length_m == pytest.approx(4.0)
    assert d.narrowest_gap_m == pytest.approx(0.5) and d.gap_pair == "0-1"
    assert d.narrowest_gap_over_width >= 1 + 2 * scenario.margin / scenario.hip_length - 1e-9


@pytest.mark.parametrize(
    "row",
    [
        Difficulty("a", 3, 4.5, 0.6, 2.0, "0-2"),
        Difficulty("b", 0, 1.0, math.inf, math.inf, ""),
        Difficulty("p", 2, 4.0, 1.0, math.inf, "0-1"),  # a point robot
        Difficulty("c", 7, None, None, None, ""),
    ],
)
def test_difficulty_record_is_standard_json_and_round_trips(row):
    text = json.dumps(row.to_record(), allow_nan=False)
    assert Difficulty.from_record(row.scenario, json.loads(text)) == row


def _folder(tmp_path, references):
    lines = [
        json.dumps({"kind": "reference", "scenario": name, "status": "solved", **extra}) for name, extra in references
    ]
    (tmp_path / "paths.jsonl").write_text("".join(line + "\n" for line in lines))
    return tmp_path


def test_report_reads_the_stored_difficulty_and_never_plans(tmp_path, monkeypatch):
    import archie_sim.runner

    def no_planning(*args, **kwargs):
        raise AssertionError("the report planned")

    monkeypatch.setattr(archie_sim.runner, "reference_plan", no_planning)
    monkeypatch.setattr(archie_sim.runner, "timed_plan", no_planning)
    stored = Difficulty("hard", 60, 12.0, 0.42, 1.4, "1-2")
    folder = _folder(tmp_path, [("hard", {"difficulty": stored.to_record()})])
    assert sweep_difficulty(folder) == ([stored], 0)
    assert read_difficulty(folder) == [stored]
    page = strata_section(folder, results=[RunResult("hard", "p", "solved", 60, ratio=1.5, optimal_length_m=12.0)])
    assert "[0, 1.5)" in page and "[50, 100)" in page and NOT_RECORDED not in page


def test_a_folder_without_stored_difficulty_says_so(tmp_path):
    import io

    folder = _folder(tmp_path, [("old", {})])
    warn = io.StringIO()
    rows = [RunResult("old", "p", "solved", 3, ratio=1.0, optimal_length_m=1.0)]
    page = strata_section(folder, results=rows, warn=warn)
    assert NOT_RECORDED in page and warn.getvalue().strip() == f"archie-sim report: {NOT_RECORDED}"
    assert not (folder / "difficulty.csv").exists()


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
        assert (row.runs, row.solved, row.collisions, row.contacts) == (
            summary.runs,
            summary.solved,
            summary.collisions,
            summary.contacts,
        )
        assert row.ratio_p95 == summary.ratio_p95


def test_unknown_scenarios_and_html(tmp_path):
    from archie_sim.report.strata import strata_html, strata_text

    table = strata_table(_results(), _difficulties()[:1])
    assert "unknown" in set(table.stratum)
    page = strata_html(table)
    assert page.count("<table>") == 3 and "open" in page
    text = strata_text(table)
    assert "Number of obstacles" in text and "unknown" in text
