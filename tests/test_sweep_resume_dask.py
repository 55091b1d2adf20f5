"""`--resume` after the client of a Dask sweep (``dask-local``) dies: no duplicates, no lost
rows, and paths.jsonl still has every finished run's path."""

import io
import os
import signal
import subprocess
import sys
import time

import pytest

from archie_sim.generate import generate_scenarios
from archie_sim.results import read_results
from archie_sim.scenario import save_scenario
from archie_sim.sweep import SweepOptions, run_sweep
from archie_sim.sweepdir import SweepDir, read_artifacts
from planner import registry, testing

PLANNERS = ["testing-straight", "testing-sleep:seconds=0.3"]
COUNT = 16
SCRIPT = (
    "import sys; from planner import testing; testing.install(); "
    "from archie_sim.cli import main; sys.exit(main(sys.argv[1:]))"
)


def test_resume_after_the_dask_client_is_killed(tmp_path, monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr(registry, "SPECS", {**registry.SPECS, **testing.SPECS})
    maps = tmp_path / "maps"
    for scenario in generate_scenarios(COUNT, 3, seed=9):
        save_scenario(scenario, maps / f"{scenario.name}.yaml")
    out = tmp_path / "out"
    args = ["sweep", str(maps), "--planners", ",".join(PLANNERS), "--no-sim", "--repeats", "1",
            "--executor", "dask-local", "--jobs", "2", "--plots", "none", "--out", str(out)]
    # its own process group: the client, the LocalCluster's scheduler and its worker processes
    process = subprocess.Popen([sys.executable, "-c", SCRIPT, *args], stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, start_new_session=True)
    results = out / "results.csv"
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline:
            if results.exists() and len(results.read_bytes().splitlines()) >= 1 + 3 * len(PLANNERS):
                break
            if process.poll() is not None:
                pytest.fail(f"sweep ended before it was killed: {process.stderr.read().decode()[-2000:]}")
            time.sleep(0.02)
        else:
            pytest.fail("no rows within the deadline")
        os.killpg(process.pid, signal.SIGKILL)  # the client dies mid-run, and its cluster with it
    finally:
        process.wait(timeout=30)
    before = read_results(results)
    assert 3 <= len(before) // len(PLANNERS) < COUNT, "killed too late to test resuming"

    resumed = run_sweep(
        SweepOptions(paths=(str(maps),), planners=tuple(PLANNERS), out=out, simulate=False, repeats=1,
                     jobs=2, resume=True, plots="none", executor="dask-local"),
        stream=io.StringIO(),
    )
    after = read_results(results)
    keys = [r.key for r in after]
    assert len(keys) == len(set(keys)) == COUNT * len(PLANNERS)
    assert resumed.skipped == len({r.key for r in before}) and resumed.ran == len(keys) - resumed.skipped
    by_key = {r.key: r for r in after}
    for row in before:  # finished rows are kept as they were
        assert by_key[row.key] == row
    assert all(r.status == "solved" for r in after)
    artifacts = read_artifacts(SweepDir(out))
    assert len(artifacts.scenarios) == COUNT
    assert {(s, p) for s, paths in artifacts.paths.items() for p in paths} == set(keys)
