"""`--resume` after a killed sweep: no duplicates, no lost rows."""

import io

from archie_sim.scenario.generate import generate_scenarios
from archie_sim.results import read_results
from archie_sim.scenario import save_scenario
from archie_sim.sweep import SweepOptions, run_sweep
from planner import registry, testing

PLANNERS = ["testing-straight", "testing-sleep:seconds=0.15"]


def test_resume_after_kill(tmp_path, monkeypatch, kill_sweep_after_rows):
    monkeypatch.setattr(registry, "SPECS", {**registry.SPECS, **testing.SPECS})
    maps = tmp_path / "maps"
    for scenario in generate_scenarios(12, 3, seed=5):
        save_scenario(scenario, maps / f"{scenario.name}.yaml")
    out = tmp_path / "out"
    args = ["sweep", str(maps), "--planners", ",".join(PLANNERS), "--no-sim", "--repeats", "1",
            "--jobs", "1", "--plots", "none", "--out", str(out)]
    results = out / "results.csv"
    kill_sweep_after_rows(args, results, 3 * len(PLANNERS), 60)
    before = read_results(results)
    assert 3 <= len(before) // len(PLANNERS) < 12, "killed too late to test resuming"

    resumed = run_sweep(
        SweepOptions(paths=(str(maps),), planners=tuple(PLANNERS), out=out, simulate=False, repeats=1,
                     jobs=2, resume=True, plots="none"),
        stream=io.StringIO(),
    )
    after = read_results(results)
    keys = [r.key for r in after]
    assert len(keys) == len(set(keys)) == 12 * len(PLANNERS)
    assert resumed.skipped == len({r.key for r in before}) and resumed.ran == len(keys) - resumed.skipped
    by_key = {r.key: r for r in after}
    for row in before:  # finished rows are kept as they were
        assert by_key[row.key] == row
    assert all(r.status == "solved" for r in after)
    again = run_sweep(
        SweepOptions(paths=(str(maps),), planners=tuple(PLANNERS), out=out, simulate=False, repeats=1,
                     jobs=1, resume=True, plots="none"),
        stream=io.StringIO(),
    )
    assert again.ran == 0 and len(read_results(results)) == len(keys)
