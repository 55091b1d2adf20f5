"""Sweeps of map scenarios: every executor gives the same rows (with physics against the
map's walls), a Dask worker gets a map scattered to it, not with each task (and never reads
the map's files), and a killed map sweep resumed loses nothing."""

import csv
import io
import logging
import os

import numpy as np
import pytest
from test_import_ros_map import write_map

from archie_sim.results import TIMING_COLUMNS, read_results
from archie_sim.scenario.import_ros_map import import_ros_map
from archie_sim.sweep import SweepOptions, run_sweep
from archie_sim.sweep.folder import SweepDir, read_artifacts

QUERIES = 6


def _rows(path):
    with open(path, newline="") as handle:
        return [{k: v for k, v in row.items() if k not in TIMING_COLUMNS} for row in csv.DictReader(handle)]


@pytest.fixture
def map_scenarios(tmp_path):
    """`QUERIES` scenarios of a 5 m x 3 m room with a wall across its lower two thirds."""
    occupied = np.zeros((60, 100), dtype=bool)
    occupied[0, :] = occupied[-1, :] = occupied[:, 0] = occupied[:, -1] = True
    occupied[20:, 49:51] = True
    path = write_map(tmp_path / "maps", occupied, name="wall")
    folder = tmp_path / "scenarios"
    import_ros_map(path, folder, n_queries=QUERIES, seed=3, min_distance=1.0)
    return folder


def _sweep(paths, out, **options):
    base = dict(paths=(str(paths),), out=out, simulate=True, repeats=1, jobs=2, plots="none")
    base.update(options)
    return run_sweep(SweepOptions(**base), stream=open(os.devnull, "w"))


@pytest.mark.slow
def test_a_map_sweep_gives_the_same_rows_on_every_executor(map_scenarios, tmp_path):
    pytest.importorskip("distributed")
    planners = ("bintree", "optimal")
    rows = {}
    for executor in ("serial", "local", "dask-local"):
        outcome = _sweep(map_scenarios, tmp_path / executor, planners=planners, executor=executor)
        assert outcome.rows == QUERIES * len(planners)
        rows[executor] = _rows(tmp_path / executor / "results.csv")
    assert rows["local"] == rows["serial"] and rows["dask-local"] == rows["serial"]
    statuses = {r["sim_status"] for r in rows["serial"]}
    assert "reached" in statuses and statuses <= {"reached", "contact", "timeout", "skipped"}  # bintree may abort
    assert all(r["error"] == "" for r in rows["serial"])


@pytest.fixture
def cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        silence_logs=logging.ERROR,
    ) as local:
        yield local


def _loads():
    from archie_sim.scenario.map_ref import map_loads

    return map_loads()


def test_dask_workers_get_the_map_scattered_and_never_read_its_files(map_scenarios, tmp_path, cluster):
    distributed = pytest.importorskip("distributed")
    outcome = _sweep(
        map_scenarios, tmp_path / "out", planners=("bintree",), executor="dask", scheduler=cluster.scheduler_address
    )
    assert outcome.rows == QUERIES
    assert all(r["error"] == "" and r["sim_status"] for r in _rows(tmp_path / "out" / "results.csv"))
    with distributed.Client(cluster.scheduler_address, set_as_default=False) as client:
        loads = client.run(_loads)
    assert len(loads) == 2
    for counts in loads.values():
        assert counts["read"] == 0  # the map came with the tasks, not from the worker's disk
    # The map is scattered to the workers, not sent with each task: one copy per worker as a
    # rule. Dask may hand a worker a second copy when a task is scheduled while the broadcast
    # is still replicating (seen under load), so the bound is two a worker, which a map carried
    # by every task breaks (6 tasks on 2 workers: one of them runs at least 3).
    assert all(c["provided"] <= 2 for c in loads.values()), loads
    assert sum(c["provided"] for c in loads.values()) >= 1


@pytest.mark.parametrize("executor", ["local", pytest.param("dask-local", marks=pytest.mark.slow)])
def test_a_killed_map_sweep_resumed_loses_nothing(
    map_scenarios, tmp_path, testing_planners, kill_blocked_sweep, executor
):
    if executor == "dask-local":
        pytest.importorskip("distributed")
    finished = 2
    gate = tmp_path / "gate"
    planners = ["testing-straight", f"testing-block:after={finished},gate={gate}"]
    out = tmp_path / "out"
    args = ["sweep", str(map_scenarios), "--planners", ",".join(planners), "--repeats", "1"]
    args += ["--executor", executor, "--jobs", "2", "--time-limit", "600", "--plots", "none", "--out", str(out)]
    results = out / "results.csv"
    kill_blocked_sweep(args, results, gate, finished * len(planners), 120)
    before = read_results(results)
    assert len(before) == finished * len(planners)

    (gate / "release").touch()
    options = dict(
        paths=(str(map_scenarios),),
        planners=tuple(planners),
        out=out,
        simulate=True,
        repeats=1,
        time_limit=600.0,
        resume=True,
        plots="none",
        executor=executor,
    )
    resumed = run_sweep(SweepOptions(jobs=2, **options), stream=io.StringIO())
    after = read_results(results)
    keys = [r.key for r in after]
    assert len(keys) == len(set(keys)) == QUERIES * len(planners)
    assert resumed.skipped == len(before) and resumed.ran == len(keys) - len(before)
    by_key = {r.key: r for r in after}
    for row in before:
        assert by_key[row.key] == row
    # Every run was simulated, before the kill and on resume (the straight line of the test
    # planners may cross the wall: contact).
    assert all(r.status == "solved" and r.sim_status in ("reached", "contact") for r in after)
    artifacts = read_artifacts(SweepDir(out))
    assert len(artifacts.scenarios) == QUERIES
    assert {(s, p) for s, paths in artifacts.paths.items() for p in paths} == set(keys)


def test_the_committed_map_scenarios_name_maps_in_the_repository_with_their_licence(repo_root):
    from archie_sim.scenario import load_scenarios

    scenarios = load_scenarios([repo_root / "scenarios" / "maps"])
    assert len(scenarios) == 40
    maps = {os.path.realpath(s.map.path) for s in scenarios}
    assert {os.path.basename(m) for m in maps} == {"tb3_sandbox.yaml", "depot.yaml"}
    for path in maps:
        assert os.path.commonpath([path, str(repo_root)]) == str(repo_root)
        assert os.path.isfile(os.path.join(os.path.dirname(path), "LICENSE-Apache-2.0.txt"))
    assert all(s.obstacles for s in scenarios)  # the circle models
