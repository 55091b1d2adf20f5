"""Sweeps of 500 and 2 000 scenarios without simulation: every row, and the memory of the
sweep process growing by at most a few hundred bytes per scenario between the two (rows are
streamed to disk and sorted by byte offsets, scenario files read as their tasks are handed
out, tasks fed to the workers as they free up); the report's growth is bounded too (it
holds compact rows, never paths.jsonl)."""

import csv
import io
import os
import tracemalloc

import pytest

PLANNERS = ("bintree-plus", "optimal")
SWEEP_BYTES_PER_SCENARIO = 1024  # measured: ~160 (its file path, name and rank)
REPORT_BYTES_PER_SCENARIO = 4 * 1024  # measured: ~1 500 (two rows, a difficulty, plot points)


def _peak(fn):
    """(fn's value, peak bytes of Python allocations in this process while it ran)."""
    tracemalloc.start()
    try:
        value = fn()
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return value, peak


@pytest.mark.slow
def test_sweep_memory_grows_by_bytes_per_scenario_from_500_to_2000(tmp_path):
    from archie_sim.report import write_report
    from archie_sim.report.strata import sweep_difficulty
    from archie_sim.scenario import save_scenario
    from archie_sim.scenario.generate import generate_scenarios
    from archie_sim.sweep import SweepOptions, run_sweep

    scenarios = generate_scenarios(2000, "5-60", seed=21)
    sweeps, reports = {}, {}
    for n in (20, 500, 2000):  # 20: warm-up (first-time imports and caches), not compared
        folder = tmp_path / f"scenarios-{n}"
        for scenario in scenarios[:n]:
            save_scenario(scenario, folder / f"{scenario.name}.yaml")
        out = tmp_path / f"out-{n}"
        options = SweepOptions(paths=(str(folder),), planners=PLANNERS, out=out, simulate=False, repeats=1, jobs=2)
        outcome, sweeps[n] = _peak(lambda: run_sweep(options, stream=open(os.devnull, "w")))  # noqa: B023 - called at once
        assert outcome.rows == 2 * n
        with open(out / "results.csv", newline="") as handle:
            keys = [(r["scenario"], r["planner"]) for r in csv.DictReader(handle)]
        assert len(set(keys)) == len(keys) == 2 * n
        _, reports[n] = _peak(lambda: write_report(out, plots="none", stream=io.StringIO()))  # noqa: B023 - called at once
    difficulties, missing = sweep_difficulty(tmp_path / "out-2000", write=False)
    assert len(difficulties) == 2000 and missing == 0
    sweep_growth = (sweeps[2000] - sweeps[500]) / 1500
    report_growth = (reports[2000] - reports[500]) / 1500
    print(
        f"sweep peak {sweeps[500] / 2**20:.2f} -> {sweeps[2000] / 2**20:.2f} MB ({sweep_growth:.0f} B/scenario); "
        f"report peak {reports[500] / 2**20:.2f} -> {reports[2000] / 2**20:.2f} MB ({report_growth:.0f} B/scenario)"
    )
    assert sweep_growth < SWEEP_BYTES_PER_SCENARIO, f"sweep: {sweep_growth:.0f} bytes per scenario"
    assert report_growth < REPORT_BYTES_PER_SCENARIO, f"report: {report_growth:.0f} bytes per scenario"
