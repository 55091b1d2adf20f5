"""A 2 000-scenario sweep without simulation: every row, and the sweep process's memory bounded
(rows are streamed to disk, tasks fed to the workers as they free up)."""

import csv
import os
import tracemalloc

import pytest


@pytest.mark.slow
def test_a_2000_scenario_sweep_keeps_memory_bounded(tmp_path):
    from archie_sim.generate import generate_scenarios
    from archie_sim.scenario import save_scenario
    from archie_sim.strata import sweep_difficulty
    from archie_sim.sweep import SweepOptions, run_sweep

    folder = tmp_path / "scenarios"
    for scenario in generate_scenarios(2000, "5-60", seed=21):
        save_scenario(scenario, folder / f"{scenario.name}.yaml")
    tracemalloc.start()
    try:
        outcome = run_sweep(
            SweepOptions(paths=(str(folder),), planners=("bintree-plus", "optimal"), out=tmp_path / "out",
                         simulate=False, repeats=1, jobs=2),
            stream=open(os.devnull, "w"),
        )
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert outcome.rows == 4000
    with open(tmp_path / "out" / "results.csv", newline="") as handle:
        keys = [(r["scenario"], r["planner"]) for r in csv.DictReader(handle)]
    assert len(set(keys)) == 4000
    # Python allocations of the sweep process itself (workers excluded): the scenarios'
    # names and the rows being sorted at the end are all it holds, a few tens of MB
    assert peak < 96 * 2**20, f"peak {peak / 2**20:.0f} MB"
    assert len(sweep_difficulty(tmp_path / "out")) == 2000
