"""The gate fails closed: values are recomputed, not trusted; a solved row missing a value, a
duplicate row, and a planner that got slower on its median are caught; noise is not (issue
14, item 12)."""

import dataclasses
import random
import re

import pytest

from archie_sim.cli import main
from archie_sim.gate import GateInputError, compare, format_report, junit_xml
from archie_sim.results import RunResult
from archie_sim.sweep.store import append_rows, write_header

GOOD = RunResult(
    "fig87",
    "bintree",
    "solved",
    5,
    path_length_m=4.6,
    optimal_length_m=4.4,
    ratio=4.6 / 4.4,
    plan_ms_median=2.0,
    min_clearance_m=0.01,
    sim_status="reached",
)
OTHER = RunResult(
    "fig93",
    "bintree",
    "solved",
    4,
    path_length_m=5.0,
    optimal_length_m=5.0,
    ratio=1.0,
    plan_ms_median=2.0,
    min_clearance_m=0.02,
)


def _write(path, rows):
    path.parent.mkdir(parents=True, exist_ok=True)
    write_header(path)
    append_rows(path, rows)
    return path


@pytest.mark.parametrize(
    "changes, reason",
    [
        (dict(ratio=None), "solved but no ratio"),
        (dict(ratio=float("nan")), "solved but no ratio"),
        (dict(ratio=float("nan"), path_length_m=None), "solved but no path_length_m"),
        (dict(min_clearance_m=None), "solved but no min_clearance_m"),
        (dict(min_clearance_m=float("nan")), "solved but no min_clearance_m"),
        (dict(min_clearance_m=-0.05, collides=False), "path now collides"),
        (dict(path_length_m=5.5), "ratio 1.0455 -> 1.2500"),  # the stored ratio is the old one
    ],
)
def test_blind_spots_fail(changes, reason):
    result = compare([GOOD, OTHER], [dataclasses.replace(GOOD, **changes), OTHER])
    assert result.failed, format_report(result)
    (failure,) = result.failures
    assert any(reason in r for r in failure.reasons), failure.reasons


def test_an_unsolved_row_may_lack_values_and_an_unknown_optimum_is_no_regression():
    no_optimum = dataclasses.replace(GOOD, optimal_length_m=None, ratio=None)
    assert not compare([no_optimum], [no_optimum]).failed
    aborted = dataclasses.replace(GOOD, status="aborted", path_length_m=None, ratio=None, min_clearance_m=None)
    assert not compare([aborted], [aborted]).failed


def test_the_blind_spots_through_the_cli(tmp_path, capsys):
    base = _write(tmp_path / "base.csv", [GOOD, OTHER])
    for name, text in [("nan-ratio", "nan"), ("empty-ratio", "")]:
        rows = (tmp_path / "base.csv").read_text().splitlines()
        cells = rows[1].split(",")
        cells[6] = text  # the ratio column
        new = tmp_path / f"{name}.csv"
        new.write_text("\n".join([rows[0], ",".join(cells), *rows[2:]]) + "\n")
        assert main(["check", str(new), "--baseline", str(base)]) == 1, name


@pytest.mark.parametrize("where", ["results", "baseline"])
def test_duplicate_rows_are_refused(tmp_path, capsys, where):
    bad = dataclasses.replace(GOOD, status="error", error="boom")
    base = _write(tmp_path / "base.csv", [GOOD, OTHER])
    twice = _write(tmp_path / "twice.csv", [bad, OTHER, GOOD])  # the failing copy first
    with pytest.raises(GateInputError, match="rows 2 and 4"):
        compare([GOOD, OTHER], [bad, OTHER, GOOD]) if where == "results" else compare([bad, OTHER, GOOD], [GOOD])
    args = (
        ["check", str(twice), "--baseline", str(base)]
        if where == "results"
        else ["check", str(base), "--baseline", str(twice)]
    )
    capsys.readouterr()
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "twice.csv" in err and "fig87" in err


def _timed_rows(n, rng, factor=1.0, noise=0.15, outliers=0.03):
    """`n` rows per planner with planning times of two runs of the same code on a busy
    machine: lognormal noise and a few rows several times slower."""
    base, new = [], []
    for planner in ("bintree", "optimal"):
        for i in range(n):
            t = rng.uniform(2.0, 200.0)
            row = dataclasses.replace(OTHER, scenario=f"m{i:03d}", planner=planner, plan_ms_median=t)
            slow = rng.uniform(2.0, 4.0) if rng.random() < outliers else 1.0
            base.append(row)
            new.append(dataclasses.replace(row, plan_ms_median=t * factor * slow * rng.lognormvariate(0, noise)))
    return base, new


def test_time_gate_ignores_noise_and_catches_a_slower_planner():
    rng = random.Random(14)
    base, new = _timed_rows(400, rng)
    noisy = compare(base, new, time_factor=1.5)
    assert sum(1 for r in noisy.rows if r.time_factor > 1.5) >= 10  # rows past the factor: noise
    assert not noisy.failed, format_report(noisy)
    base, new = _timed_rows(400, rng, factor=2.0)
    slower = compare(
        base,
        [
            r if r.planner == "bintree" else dataclasses.replace(r, plan_ms_median=b.plan_ms_median)
            for r, b in zip(new, base)
        ],
        time_factor=1.5,
    )
    assert slower.failed and [t.planner for t in slower.slower] == ["bintree"]
    assert not slower.failures  # no row fails on its own
    text = format_report(slower)
    assert re.search(r"SLOWER  bintree: median planning time x(1\.9\d|2\.0\d) over 400 rows", text)
    assert "check: FAILED" in text
    assert 'classname="planning-time" name="bintree"' in junit_xml(slower) and "<failure" in junit_xml(slower)
    # below the floor: a median rise of under 1 ms never fails
    tiny = [dataclasses.replace(r, plan_ms_median=0.2) for r in base]
    assert not compare(tiny, [dataclasses.replace(r, plan_ms_median=0.6) for r in tiny], time_factor=1.5).failed
