"""The sweep: files written, deterministic rows, error/limit/crash rows, budgets, progress."""

import dataclasses
import io
import json

import pytest

from archie_sim.errors import ArchieError
from archie_sim.results import TIMING_COLUMNS, read_results
from archie_sim.scenario import save_scenario
from archie_sim.sweep import SweepOptions, parse_budgets, resolve_planners, run_sweep
from archie_sim.sweep.progress import Progress


@pytest.fixture
def two_scenarios(tmp_path, seed_scenarios):
    from archie_sim.scenario.generate import generate_scenarios

    folder = tmp_path / "maps"
    small = generate_scenarios(1, 4, seed=3)[0]
    save_scenario(small, folder / f"{small.name}.yaml")
    fig87 = next(s for s in seed_scenarios if s.name == "fig87")
    save_scenario(fig87, folder / "fig87.yaml")
    return folder


def _sweep(folder, out, planners, **kw):
    options = SweepOptions(
        paths=(str(folder),), planners=tuple(planners), out=out, simulate=False, repeats=1, jobs=2, **kw
    )
    from archie_sim.report import write_report

    return run_sweep(options, report=lambda s, **k: write_report(s, stream=io.StringIO(), **k), stream=io.StringIO())


def _untimed(rows):
    return [dataclasses.replace(r, **{c: None for c in TIMING_COLUMNS}) for r in rows]


def test_sweep_writes_every_file_and_the_same_rows_twice(tmp_path, two_scenarios, testing_planners):
    planners = ["testing-straight", "optimal"]
    first = _sweep(two_scenarios, tmp_path / "a", planners)
    second = _sweep(two_scenarios, tmp_path / "b", planners)
    assert first.rows == second.rows == 4 and first.ran == 4
    for out in ("a", "b"):
        root = tmp_path / out
        for name in (
            "results.csv",
            "meta.json",
            "paths.jsonl",
            "summary.csv",
            "index.html",
            "plots/summary-ratio.png",
            "plots/summary-time.png",
            "plots/summary-clearance.png",
            "plots/summary-pareto.png",
            "plots/scenario-fig87.png",
        ):
            assert (root / name).is_file(), name
    a, b = read_results(tmp_path / "a"), read_results(tmp_path / "b")
    assert _untimed(a) == _untimed(b)
    assert [(r.scenario, r.planner) for r in a][:2] == [("fig87", "testing-straight"), ("fig87", "optimal")]
    optimal = [r for r in a if r.planner == "optimal"]
    assert all(r.status == "solved" and r.ratio == pytest.approx(1.0) for r in optimal)
    meta = json.loads((tmp_path / "a" / "meta.json").read_text())
    for key in (
        "command",
        "archie_sim_version",
        "git",
        "python",
        "packages",
        "platform",
        "cpu",
        "started",
        "finished",
        "seeds",
        "planners",
        "scenario_count",
    ):
        assert key in meta, key
    assert meta["planners"] == planners and meta["scenario_count"] == 2 and meta["finished"]
    assert meta["packages"]["numpy"]


def test_raising_sleeping_and_crashing_planners_become_rows(tmp_path, two_scenarios, testing_planners):
    planners = ["testing-raise", "testing-sleep:seconds=30", "testing-straight"]
    outcome = _sweep(two_scenarios, tmp_path / "out", planners, time_limit=2.0)  # ample for the others
    rows = {(r.scenario, r.planner): r for r in read_results(outcome.sweep.results)}
    assert len(rows) == 6
    for (_scenario, planner), row in rows.items():
        if planner == "testing-raise":
            assert row.status == "error" and "RuntimeError: testing-raise always raises" in row.error
        elif planner.startswith("testing-sleep"):
            assert row.status == "limit" and "time limit" in row.error
        else:
            assert row.status == "solved"


def test_a_dying_worker_loses_only_its_scenario(tmp_path, two_scenarios, testing_planners):
    outcome = _sweep(two_scenarios, tmp_path / "out", ["testing-straight", "testing-sleep:crash=true"])
    rows = read_results(outcome.sweep.results)
    assert len(rows) == 4
    crashed = [r for r in rows if r.planner == "testing-sleep:crash=true"]
    assert all(r.status == "error" and "worker process died" in r.error for r in crashed)
    # the crash takes the whole scenario task down: its other run is an error row too, never lost
    straight = [r for r in rows if r.planner == "testing-straight"]
    assert len(crashed) == len(straight) == 2
    assert all(r.status == "error" and "worker process died" in r.error for r in straight)


def test_budgets_expand_planners_with_a_time_limit(testing_planners):
    refs = resolve_planners(["testing-straight", "testing-raise"], parse_budgets("0.01,1"))
    assert [r.label for r in refs] == [
        "testing-straight:time_limit=0.01",
        "testing-straight:time_limit=1.0",
        "testing-raise",
    ]
    with pytest.raises(ArchieError, match="--budgets"):
        parse_budgets("0.1,-1")
    with pytest.raises(ArchieError, match="unknown planner"):
        resolve_planners(["testing-strait"])


def test_progress_is_line_based_without_a_terminal():
    stream = io.StringIO()
    progress = Progress(40, stream, tty=False)
    for _ in range(40):
        progress.update(1, 0)
    lines = stream.getvalue().splitlines()
    assert len(lines) == 10 and lines[-1].startswith("sweep: 40/40 runs (100 %)")


def test_cli_sweep_bad_input_exits_2(tmp_path, capsys):
    from archie_sim.cli import main

    assert main(["sweep", str(tmp_path / "missing"), "--no-sim", "--out", str(tmp_path / "o")]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(["sweep", "--planners", "bintre", "--no-sim", "--out", str(tmp_path / "o")]) == 2
    assert "did you mean 'bintree'" in capsys.readouterr().err
