"""The Dask executors: same rows as the local pool, worker loss, time limits, missing extra."""

import csv
import math
import os
import signal
import sys
import threading
import time

import pytest

from archie_sim.results import TIMING_COLUMNS


def _rows(path):
    with open(path, newline="") as handle:
        return [{k: v for k, v in row.items() if k not in TIMING_COLUMNS} for row in csv.DictReader(handle)]


@pytest.fixture
def scenarios(tmp_path):
    from archie_sim.scenario import save_scenario
    from archie_sim.scenario.generate import generate_scenarios

    folder = tmp_path / "scenarios"
    for scenario in generate_scenarios(6, "5-25", seed=11):
        save_scenario(scenario, folder / f"{scenario.name}.yaml")
    return folder


@pytest.fixture
def cluster():
    distributed = pytest.importorskip("distributed")
    import logging

    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        silence_logs=logging.ERROR,
    ) as local:
        yield local


def _sweep(paths, out, **options):
    from archie_sim.sweep import SweepOptions, run_sweep

    base = dict(paths=(str(paths),), out=out, simulate=False, repeats=1, jobs=2)
    base.update(options)
    return run_sweep(SweepOptions(**base), stream=open(os.devnull, "w"))


def test_dask_local_gives_the_same_rows_as_the_local_pool(scenarios, tmp_path):
    pytest.importorskip("distributed")
    planners = ("bintree", "optimal")
    _sweep(scenarios, tmp_path / "local", planners=planners, executor="local")
    outcome = _sweep(scenarios, tmp_path / "dask", planners=planners, executor="dask-local")
    assert outcome.rows == 12
    local, dask = _rows(tmp_path / "local" / "results.csv"), _rows(tmp_path / "dask" / "results.csv")
    assert len(local) == 12
    assert dask == local
    assert {r["status"] for r in dask} <= {"solved", "aborted", "limit", "no_path"}


def test_killing_a_worker_mid_sweep_still_yields_every_row(scenarios, tmp_path, cluster, testing_planners):
    """Every testing-block call blocks until released, so the worker killed is certainly
    running a task: it is killed first, then the calls are released."""
    gate = tmp_path / "gate"
    out = tmp_path / "killed"
    planners = (f"testing-block:after=0,gate={gate}", "optimal")
    done = {}

    def sweep():
        done["outcome"] = _sweep(
            scenarios, out, planners=planners, executor="dask", scheduler=cluster.scheduler_address
        )

    runner = threading.Thread(target=sweep)
    runner.start()
    try:
        deadline = time.monotonic() + 120
        while not list(gate.glob("blocked-*")) and time.monotonic() < deadline:
            time.sleep(0.02)
        blocked = list(gate.glob("blocked-*"))
        assert blocked, "no task ever started"
        os.kill(int(min(blocked).read_text()), signal.SIGKILL)  # the worker process running that task
    finally:
        (gate / "release").touch()
    runner.join(timeout=180)
    assert not runner.is_alive()
    rows = _rows(out / "results.csv")
    keys = [(r["scenario"], r["planner"]) for r in rows]
    assert len(keys) == len(set(keys)) == 12
    # the interrupted task was re-run on another worker: nothing lost, nothing failed
    assert all(r["status"] == "solved" for r in rows), [r["error"] for r in rows if r["status"] != "solved"]
    assert len(list(gate.glob("call-*"))) >= 6 + 1  # one call per scenario, and the re-run


def test_a_task_past_its_timeout_is_reported_and_stopped(cluster):
    from archie_sim.sweep.executors.dask import DaskExecutor

    executor = DaskExecutor(scheduler=cluster.scheduler_address, retries=0)
    # a task of an hour: if the timeout did not stop it, pytest-timeout fails the test
    outcomes = {d.task: d for d in executor.map_unordered(time.sleep, [0.1, 3600.0, 0.2], timeout=3.0)}
    assert outcomes[0.1].ok and outcomes[0.2].ok
    slow = outcomes[3600.0]
    assert slow.timed_out and not slow.ok and "limit 3 s" in slow.error


def test_an_exception_in_the_task_comes_back_as_an_error(cluster):
    from archie_sim.sweep.executors.dask import DaskExecutor

    executor = DaskExecutor(scheduler=cluster.scheduler_address, retries=1)
    outcomes = {d.task: d for d in executor.map_unordered(math.sqrt, [4.0, -1.0])}
    assert outcomes[4.0].value == 2.0
    assert "ValueError" in outcomes[-1.0].error


def test_bounded_window_streams_many_tasks(cluster):
    from archie_sim.sweep.executors.dask import DaskExecutor

    submitted = []

    def tasks():
        for i in range(200):
            submitted.append(i)
            yield float(i)

    executor = DaskExecutor(scheduler=cluster.scheduler_address, window=4)
    seen = 0
    for _done in executor.map_unordered(math.sqrt, tasks()):
        seen += 1
        # never more than the window ahead of what came back
        assert len(submitted) <= seen + 4
    assert seen == 200


def test_without_the_extra_one_line_says_how_to_install(monkeypatch, tmp_path, capsys, repo_root):
    from archie_sim import cli

    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    seed = str(repo_root / "scenarios" / "seed")
    code = cli.main(["sweep", seed, "--no-sim", "--executor", "dask-local", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and 'pip install -e ".[dask]"' in err[0]


def test_dask_needs_a_scheduler_address(tmp_path, capsys, repo_root):
    pytest.importorskip("distributed")
    from archie_sim import cli

    seed = str(repo_root / "scenarios" / "seed")
    code = cli.main(["sweep", seed, "--no-sim", "--executor", "dask", "--out", str(tmp_path / "o")])
    assert code == 2
    assert "--scheduler" in capsys.readouterr().err


def test_an_unreachable_scheduler_is_one_clear_line(tmp_path, capsys):
    pytest.importorskip("distributed")
    from archie_sim.sweep.executors.dask import DaskExecutor, DaskExecutorError

    executor = DaskExecutor(scheduler="tcp://127.0.0.1:9", connect_timeout=2)
    with pytest.raises(DaskExecutorError, match="cannot reach the Dask scheduler"):
        list(executor.map_unordered(math.sqrt, [1.0]))


def test_the_per_run_time_limit_holds_in_dask_worker_threads(scenarios, tmp_path, testing_planners):
    """A run past --time-limit is a `limit` row under both executors (SIGALRM in a local
    pool process, an asynchronous exception in a Dask worker thread)."""
    pytest.importorskip("distributed")
    import shutil

    folder = tmp_path / "one"
    folder.mkdir()
    first = sorted(scenarios.iterdir())[0]
    shutil.copy(first, folder / first.name)
    rows = {}
    for executor in ("local", "dask-local"):
        _sweep(
            folder,
            tmp_path / executor,
            planners=("testing-sleep:busy=true,seconds=30", "optimal"),
            executor=executor,
            time_limit=1.0,
            jobs=1,
        )
        rows[executor] = _rows(tmp_path / executor / "results.csv")
    assert rows["local"] == rows["dask-local"]
    slow, fast = rows["local"]
    assert slow["status"] == "limit" and "time limit of 1 s" in slow["error"]
    assert fast["status"] == "solved"
