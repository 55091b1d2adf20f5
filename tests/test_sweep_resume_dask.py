"""`--resume` after the client of a Dask sweep (``dask-local``) dies: no duplicates, no lost
rows, and paths.jsonl still has every finished run's path."""

import io

import pytest

from archie_sim.scenario.generate import generate_scenarios
from archie_sim.results import read_results
from archie_sim.scenario import save_scenario
from archie_sim.sweep import SweepOptions, run_sweep
from archie_sim.sweep.folder import SweepDir, read_artifacts
from planner import registry, testing

PLANNERS = ["testing-straight", "testing-sleep:seconds=0.3"]
COUNT = 16


def test_resume_after_the_dask_client_is_killed(tmp_path, monkeypatch, kill_sweep_after_rows):
    pytest.importorskip("distributed")
    monkeypatch.setattr(registry, "SPECS", {**registry.SPECS, **testing.SPECS})
    maps = tmp_path / "maps"
    for scenario in generate_scenarios(COUNT, 3, seed=9):
        save_scenario(scenario, maps / f"{scenario.name}.yaml")
    out = tmp_path / "out"
    args = ["sweep", str(maps), "--planners", ",".join(PLANNERS), "--no-sim", "--repeats", "1",
            "--executor", "dask-local", "--jobs", "2", "--plots", "none", "--out", str(out)]
    results = out / "results.csv"
    kill_sweep_after_rows(args, results, 3 * len(PLANNERS), 120)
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
