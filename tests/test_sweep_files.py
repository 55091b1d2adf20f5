"""Streaming helpers of a sweep folder: results.csv scanned and sorted by byte offsets,
paths.jsonl indexed instead of loaded, and the one CSV cell formatter."""

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from archie_sim.difficulty import Difficulty
from archie_sim.report.strata import read_difficulty, write_difficulty
from archie_sim.results import RunResult, format_cell, read_results
from archie_sim.sweep.folder import ArtifactIndex, SweepDir, append_jsonl, copy_clean_jsonl, read_artifacts
from archie_sim.sweep.store import append_rows, copy_clean, scan_rows, sort_results, write_header


def _row(scenario, planner, error="", ratio=1.0):
    return RunResult(scenario, planner, "solved", 3, ratio=ratio, error=error)


def test_sort_keeps_the_last_row_per_pair_in_rank_order_and_multiline_cells(tmp_path):
    path = tmp_path / "results.csv"
    write_header(path)
    append_rows(
        path,
        [
            _row("b", "p2"),
            _row("a", "p1", error='line one\nline "two"\r\nthree'),
            _row("zz", "p1"),
            _row("b", "p1"),
            _row("b", "p2", ratio=2.0),
            _row("yy", "p1"),
            _row("a", "other"),
        ],
    )
    with open(path, "a") as handle:
        handle.write('c,p1,solved,3,,,"unfinished\n')  # a truncated last row, inside a quote
    assert len(list(scan_rows(path))) == 7
    n = sort_results(path, {"a": 0, "b": 1}, {"p1": 0, "p2": 1})
    rows = read_results(path)
    assert n == len(rows) == 6
    assert [r.key for r in rows] == [("a", "p1"), ("a", "other"), ("b", "p1"), ("b", "p2"), ("yy", "p1"), ("zz", "p1")]
    assert rows[0].error == 'line one\nline "two"\r\nthree'
    assert rows[3].ratio == 2.0  # the last one written wins


def test_copy_clean_drops_a_truncated_row_and_a_broken_json_line(tmp_path):
    path = tmp_path / "results.csv"
    write_header(path)
    append_rows(path, [_row("a", "p"), _row("b", "p")])
    with open(path, "a") as handle:
        handle.write("c,p,sol")
    copy_clean(path)
    assert [r.key for r in read_results(path)] == [("a", "p"), ("b", "p")]
    assert path.read_text().endswith("\n")
    jsonl = tmp_path / "paths.jsonl"
    jsonl.write_text('{"a": 1}\n{broken\n{"b": 2}\n{"c":')
    copy_clean_jsonl(jsonl)
    assert jsonl.read_text() == '{"a": 1}\n{"b": 2}\n'


def test_artifact_index_reads_back_what_read_artifacts_reads(tmp_path, seed_scenarios):
    sweep = SweepDir(tmp_path)
    for scenario in seed_scenarios[:3]:
        append_jsonl(
            sweep.paths,
            [
                {"kind": "scenario", "scenario": scenario.name, "file": scenario.file, "data": scenario.to_dict()},
                {
                    "kind": "reference",
                    "scenario": scenario.name,
                    "status": "solved",
                    "length": 1.0,
                    "waypoints": [list(scenario.start), list(scenario.goal)],
                },
                {
                    "kind": "path",
                    "scenario": scenario.name,
                    "planner": "p",
                    "status": "solved",
                    "waypoints": [[0, 0], [1, 1]],
                },
            ],
        )
    everything = read_artifacts(sweep)
    wanted = seed_scenarios[1].name
    index = ArtifactIndex(sweep, wanted={wanted})
    assert index.margins == everything.margins and len(index.margins) == 3
    one = index.artifacts(wanted)
    assert one.scenarios == {wanted: everything.scenarios[wanted]}
    assert one.references[wanted] == everything.references[wanted]
    assert one.paths == {wanted: everything.paths[wanted]}
    assert index.artifacts(seed_scenarios[0].name).scenarios == {}  # not wanted: no offsets kept


def test_format_cell_writes_each_csv_as_before():
    # results.csv (9 decimals, exact read-back), summary.csv (6 significant digits) and
    # difficulty.csv share it; the values each file can hold are written as their own
    # formatters wrote them
    assert [format_cell(v) for v in (None, True, False, 3, "x", 0.1 + 0.2, math.inf, -math.inf, math.nan)] == [
        "",
        "true",
        "false",
        "3",
        "x",
        "0.3",
        "inf",
        "-inf",
        "",
    ]
    assert [format_cell(v, 6) for v in (None, 2 / 3, 1234567.0, math.inf, 12, "a=1")] == [
        "",
        "0.666667",
        "1.23457e+06",
        "inf",
        "12",
        "a=1",
    ]


@settings(max_examples=60, deadline=None)
@given(
    st.floats(min_value=0.0, max_value=1e6, allow_nan=False) | st.just(math.inf) | st.none(),
    st.integers(min_value=0, max_value=10_000),
)
def test_difficulty_csv_round_trips(tmp_path_factory, gap, n):
    path = tmp_path_factory.mktemp("d") / "difficulty.csv"
    row = Difficulty(
        "s", n, None if gap is None else 2.0, gap, None if gap is None else gap / 0.3, "0-1" if gap else ""
    )
    write_difficulty(path, [row])
    (back,) = read_difficulty(path)
    assert back.n_obstacles == n and back.gap_pair == row.gap_pair
    for name in ("optimal_length_m", "narrowest_gap_m", "narrowest_gap_over_width"):
        a, b = getattr(row, name), getattr(back, name)
        assert (a is None and b is None) or math.isclose(a, b, rel_tol=0, abs_tol=1e-9) or a == b


def test_statuses_are_enums_written_as_their_values():
    import pytest

    from archie_sim.errors import ResultsError
    from archie_sim.sim.status import SimStatus
    from planner.problem import PlanStatus

    row = RunResult("s", "p", "solved", 1, sim_status="contact")
    assert row.status is PlanStatus.SOLVED and row.sim_status is SimStatus.CONTACT
    cells = row.to_row()
    assert (cells["status"], cells["sim_status"]) == ("solved", "contact")
    assert RunResult.from_row(cells) == row
    assert RunResult.from_row({**cells, "sim_status": ""}).sim_status is SimStatus.SKIPPED  # an older file
    with pytest.raises(ResultsError, match="x.csv: status: cannot read 'bogus'"):
        RunResult.from_row({**cells, "status": "bogus"}, "x.csv")
