"""`--resume` after a killed sweep (local pool, or the client of a ``dask-local`` sweep): no
duplicates, no lost rows, and paths.jsonl still has every finished run's path.

The kill is deterministic: the ``testing-block`` planner lets the first `FINISHED` scenarios
through and then blocks until released, so the sweep is always stuck mid-run when it is
killed, with exactly `FINISHED` scenarios' rows written."""

import io

import pytest

from archie_sim.results import read_results
from archie_sim.scenario import save_scenario
from archie_sim.scenario.generate import generate_scenarios
from archie_sim.sweep import SweepOptions, run_sweep
from archie_sim.sweep.folder import SweepDir, read_artifacts

COUNT = 12
FINISHED = 3


@pytest.mark.parametrize("executor", ["local", "dask-local"])
def test_resume_after_kill(tmp_path, testing_planners, kill_blocked_sweep, executor):
    if executor == "dask-local":
        pytest.importorskip("distributed")
    gate = tmp_path / "gate"
    planners = ["testing-straight", f"testing-block:after={FINISHED},gate={gate}"]
    maps = tmp_path / "maps"
    for scenario in generate_scenarios(COUNT, 3, seed=5):
        save_scenario(scenario, maps / f"{scenario.name}.yaml")
    out = tmp_path / "out"
    args = [
        "sweep",
        str(maps),
        "--planners",
        ",".join(planners),
        "--no-sim",
        "--repeats",
        "1",
        "--executor",
        executor,
        "--jobs",
        "2",
        "--time-limit",
        "600",
        "--plots",
        "none",
        "--out",
        str(out),
    ]
    results = out / "results.csv"
    kill_blocked_sweep(args, results, gate, FINISHED * len(planners), 120)
    before = read_results(results)
    assert len(before) == FINISHED * len(planners)  # every further task is blocked: no more rows

    (gate / "release").touch()  # from now on testing-block plans at once
    options = dict(
        paths=(str(maps),),
        planners=tuple(planners),
        out=out,
        simulate=False,
        repeats=1,
        time_limit=600.0,
        resume=True,
        plots="none",
        executor=executor,
    )  # the folder's options
    resumed = run_sweep(SweepOptions(jobs=2, **options), stream=io.StringIO())
    after = read_results(results)
    keys = [r.key for r in after]
    assert len(keys) == len(set(keys)) == COUNT * len(planners)
    assert resumed.skipped == len({r.key for r in before}) and resumed.ran == len(keys) - resumed.skipped
    by_key = {r.key: r for r in after}
    for row in before:  # finished rows are kept as they were
        assert by_key[row.key] == row
    assert all(r.status == "solved" for r in after)
    artifacts = read_artifacts(SweepDir(out))
    assert len(artifacts.scenarios) == COUNT
    assert {(s, p) for s, paths in artifacts.paths.items() for p in paths} == set(keys)

    again = run_sweep(SweepOptions(jobs=1, **options), stream=io.StringIO())
    assert again.ran == 0 and len(read_results(results)) == len(keys)


class _Crash(Exception):
    """Stands for the sweep process dying in the middle of storing a task."""


@pytest.mark.parametrize("writer", ["append_rows", "append_jsonl"])
def test_resume_after_a_crash_between_the_writes_of_a_task(tmp_path, monkeypatch, writer):
    """A sweep that dies after writing some of a task's files (here: the third task's
    `writer` call fails) and is resumed ends with every scenario's row, scenario record and
    path: a run counted done on resume has its paths.jsonl records."""
    import archie_sim.sweep.driver as driver

    maps = tmp_path / "maps"
    for scenario in generate_scenarios(5, 3, seed=5):
        save_scenario(scenario, maps / f"{scenario.name}.yaml")
    options = dict(paths=(str(maps),), planners=("bintree",), out=tmp_path / "out", simulate=False, plots="none")
    real, calls = getattr(driver, writer), []

    def failing(*args, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            raise _Crash
        return real(*args, **kwargs)

    monkeypatch.setattr(driver, writer, failing)
    with pytest.raises(_Crash):
        run_sweep(SweepOptions(jobs=1, **options), stream=io.StringIO())
    monkeypatch.setattr(driver, writer, real)
    run_sweep(SweepOptions(jobs=1, resume=True, **options), stream=io.StringIO())
    rows = read_results(tmp_path / "out" / "results.csv")
    artifacts = read_artifacts(SweepDir(tmp_path / "out"))
    assert sorted(r.scenario for r in rows) == sorted(artifacts.scenarios) == sorted(artifacts.paths)
    assert len(rows) == 5
