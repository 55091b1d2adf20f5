"""The project against its committed baseline: re-plan the seed maps (no simulation) and run
the gate against reports/baseline. Regenerate the baseline, after an intended change, with
``archie-sim sweep scenarios/seed --out reports/baseline`` (from the repository root)."""

import io

from archie_sim.gate import compare, format_report
from archie_sim.results import read_results
from archie_sim.sweep import SweepOptions, run_sweep
from planner.registry import available

REGENERATE = "archie-sim sweep scenarios/seed --out reports/baseline"


def test_seed_maps_against_the_baseline(repo_root, tmp_path):
    baseline_file = repo_root / "reports" / "baseline" / "results.csv"
    # committed: a missing baseline is a failure, never a silently disabled gate
    assert baseline_file.is_file(), f"no baseline at {baseline_file} (create it with: {REGENERATE})"
    baseline = read_results(baseline_file)
    planners = [p for p in dict.fromkeys(r.planner for r in baseline) if p.split(":")[0] in available()]
    assert planners, "no planner of the baseline is available"
    baseline = [r for r in baseline if r.planner in planners]
    options = SweepOptions(
        paths=(str(repo_root / "scenarios" / "seed"),),
        planners=tuple(planners),
        out=tmp_path / "now",
        simulate=False,
        repeats=1,
        plots="none",
    )
    run_sweep(options, report=None, stream=io.StringIO())
    result = compare(baseline, read_results(tmp_path / "now"))
    assert not result.failed, "\n" + format_report(result)
