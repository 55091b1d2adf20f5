"""The Python API (`archie_sim.api`, offered by ``import archie_sim``), and the README's
example run as it is written."""

from __future__ import annotations

import csv
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import archie_sim
import archie_sim.api
from archie_sim.errors import ArchieError
from archie_sim.results import COLUMNS, format_cell


def _readme_blocks(repo_root):
    """The ``python`` block of the README's "Python API" section and the ``text`` block after it."""
    text = (repo_root / "README.md").read_text()
    section = text[text.index("\n## Python API\n") :]
    section = section[: section.index("\n## ", 1)]
    code = re.search(r"```python\n(.*?)```", section, re.DOTALL).group(1)
    printed = re.search(r"```text\n(.*?)```", section, re.DOTALL).group(1)
    return code, printed


@pytest.mark.sim
def test_readme_example_runs_and_prints_what_the_readme_says(repo_root, tmp_path, monkeypatch, capsys):
    code, printed = _readme_blocks(repo_root)
    assert len(code.strip().splitlines()) <= 14
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "README.md (Python API)", "exec"), {"__name__": "__main__"})
    assert capsys.readouterr().out == printed
    assert (tmp_path / "sweep" / "results.csv").is_file()


def test_import_archie_sim_is_light(repo_root):
    heavy = "[m for m in ('pybullet', 'matplotlib', 'pandas', 'archie_sim.api') if m in sys.modules]"
    script = (
        f"import sys, archie_sim; print({heavy}); print(sorted(set(archie_sim.__all__) - set(dir(archie_sim)))); "
        f"archie_sim.plan, archie_sim.simulate, archie_sim.read_results; print({heavy})"
    )
    process = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=repo_root, check=True)
    # nothing heavy on import, every name listed by dir(), and only the API module once its names are used
    assert process.stdout.splitlines() == ["[]", "[]", "['archie_sim.api']"]


def test_all_names_resolve():
    assert set(archie_sim.__all__) == {"__version__", "load_scenario", "plan", "simulate", "read_results"}
    for name in archie_sim.__all__:
        assert getattr(archie_sim, name) is not None
        assert name in dir(archie_sim)
    for name in ("load_scenario", "plan", "simulate", "read_results"):
        assert getattr(archie_sim, name) is getattr(archie_sim.api, name)
    assert archie_sim.sweep.run_sweep  # the subpackage; the sweep function is archie_sim.api.sweep
    with pytest.raises(AttributeError, match="has no attribute 'nope'"):
        archie_sim.nope  # noqa: B018


# ---------------------------------------------------------------- plan


@pytest.fixture(scope="module")
def fig93(repo_root):
    return repo_root / "scenarios" / "seed" / "fig93.yaml"


def test_plan_returns_the_plan_scored(fig93):
    outcome = archie_sim.plan(fig93)
    assert outcome.result.planner == "bintree-plus"  # the default planner
    assert outcome.plan.solved and outcome.reference.solved
    assert outcome.result.ratio == pytest.approx(outcome.plan.length / outcome.reference.length)
    assert outcome.result.path_length_m == outcome.plan.length and outcome.result.collides is False
    again = archie_sim.plan(archie_sim.load_scenario(fig93), planner="bintree")
    assert again.result.planner == "bintree" and again.result.ratio == pytest.approx(1.1633, abs=1e-4)
    assert archie_sim.plan(str(fig93), planner="bintree:max_depth=3").result.planner == "bintree:max_depth=3"


def test_plan_with_a_query(fig93):
    scenario = archie_sim.load_scenario(fig93)
    start, goal = (0.0, 0.0), (4.0, 1.0)
    for query in ((start, goal), SimpleNamespace(start=np.array(start), goal=list(goal))):
        outcome = archie_sim.plan(scenario, query, planner="optimal")
        np.testing.assert_array_equal(outcome.plan.waypoints[[0, -1]], [start, goal])
        assert outcome.result.ratio == 1.0 and outcome.result.scenario == "fig93"
    assert scenario.goal == (1.0, -3.0)  # the scenario itself is unchanged
    inside = archie_sim.plan(scenario, ((1.0, 1.0), goal))
    assert inside.plan.status.value == "invalid_start"


def test_plan_a_world_and_a_query(fig93):
    from planner.problem import Problem, Query

    scenario = archie_sim.load_scenario(fig93)
    expected = archie_sim.plan(scenario, planner="bintree")
    query = Query((0.0, 0.0), (1.0, -3.0))
    for args in ((scenario.world(), query), (scenario.problem(),), (Problem(world=scenario.world(), query=query),)):
        outcome = archie_sim.plan(*args, planner="bintree")
        np.testing.assert_array_equal(outcome.plan.waypoints, expected.plan.waypoints)
        assert outcome.result.ratio == expected.result.ratio and outcome.result.n_obstacles == 11
    moved = archie_sim.plan(scenario.problem(), ((0.0, 0.0), (4.0, 1.0)), planner="optimal")  # the query wins
    np.testing.assert_array_equal(moved.plan.waypoints[-1], (4.0, 1.0))


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda s: archie_sim.plan(s, query=(1, 2, 3)), r"^query: expected \(start, goal\)"),
        (lambda s: archie_sim.plan(s, query=((0, 0), (1, "x"))), r"^query: goal: expected \(x, y\) in metres"),
        (lambda s: archie_sim.plan(s, query=((0, float("nan")), (1, 1))), r"^query: start: expected finite"),
        (lambda s: archie_sim.plan(s, planner="bintre"), r"^unknown planner 'bintre'; did you mean 'bintree'"),
        (lambda s: archie_sim.plan(s, repeats=0), r"^repeats: must be at least 1"),
        (lambda s: archie_sim.plan(s.obstacles), r"^expected a Scenario, a scenario file, a World or a Problem, got"),
        (lambda s: archie_sim.plan(s.world()), r"^a World has no start and goal: give a query"),
        (lambda s: archie_sim.simulate(s.world(), query=((0, 0), (1, 1))), r"^expected a Scenario or a scenario file"),
        (lambda s: archie_sim.plan("no/such/file.yaml"), r"^no/such/file.yaml: \(file\): no such file"),
    ],
)
def test_plan_bad_input_is_one_clear_error(fig93, call, message):
    with pytest.raises(ArchieError, match=message):
        call(archie_sim.load_scenario(fig93))


# ---------------------------------------------------------------- simulate


@pytest.mark.sim
def test_simulate_follows_the_given_path(fig93):
    outcome = archie_sim.plan(fig93, planner="optimal")
    from_outcome = archie_sim.simulate(fig93, outcome)
    assert from_outcome.reached and from_outcome.contact_ticks == 0
    from_waypoints = archie_sim.simulate(fig93, outcome.plan.waypoints)
    np.testing.assert_array_equal(from_outcome.trajectory, from_waypoints.trajectory)
    planned_first = archie_sim.simulate(fig93, planner="optimal")  # no path: plans first
    np.testing.assert_array_equal(from_outcome.trajectory, planned_first.trajectory)
    short = archie_sim.simulate(fig93, outcome.plan, timeout_s=2.0)
    assert short.status.value == "timeout" and short.duration_s <= 2.0 + 1e-9  # the options reach the run
    smooth = archie_sim.simulate(fig93, outcome.plan, follower="pure-pursuit")
    assert smooth.reached and smooth.duration_s < from_outcome.duration_s  # pure pursuit does not stop to turn
    np.testing.assert_allclose(from_outcome.trajectory[0, 1:3], (0.0, 0.0))


def test_simulate_refuses_an_unsolved_plan(repo_root):
    fig86a = repo_root / "scenarios" / "seed" / "fig86a.yaml"
    outcome = archie_sim.plan(fig86a, planner="bintree")
    assert not outcome.plan.solved
    with pytest.raises(ArchieError, match=r"^fig86a: nothing to simulate: the plan is aborted"):
        archie_sim.simulate(fig86a, outcome)


# ---------------------------------------------------------------- sweep and read_results


def _csv_rows(folder):
    with open(folder / "results.csv", newline="") as handle:
        return list(csv.DictReader(handle))


@pytest.fixture(scope="module")
def swept(repo_root, tmp_path_factory):
    out = tmp_path_factory.mktemp("api") / "sweep"
    seed = repo_root / "scenarios" / "seed"
    frame = archie_sim.api.sweep(
        [seed / "fig93.yaml", seed / "fig86a.yaml"],
        planners=["bintree", "optimal"],
        out=out,
        repeats=2,
        jobs=1,
        progress=False,
    )
    return frame, out


def test_sweep_gives_the_rows_of_results_csv(swept):
    frame, out = swept
    rows = _csv_rows(out)
    assert list(frame.columns) == list(COLUMNS) and len(frame) == len(rows) == 4
    for record, row in zip(frame.to_dict("records"), rows):
        assert {k: format_cell(v) for k, v in record.items()} == row
    assert frame.attrs["folder"] == str(out)
    assert list(zip(frame.scenario, frame.planner, frame.status)) == [
        ("fig93", "bintree", "solved"),
        ("fig93", "optimal", "solved"),
        ("fig86a", "bintree", "aborted"),
        ("fig86a", "optimal", "solved"),
    ]
    assert set(frame.sim_status) == {"skipped"} and set(frame.repeats) == {2}  # no simulation by default
    meta = json.loads((out / "meta.json").read_text())
    assert meta["command"] == [
        "archie-sim",
        "sweep",
        *meta["scenario_paths"],
        "--planners",
        "bintree,optimal",
        "--out",
        str(out),
        "--repeats",
        "2",
        "--jobs",
        "1",
        "--no-sim",
    ]


def test_read_results_types(swept):
    frame, out = swept
    again = archie_sim.read_results(out / "results.csv")
    assert again.equals(frame) and again.attrs["folder"] == str(out)
    assert frame.dtypes["ratio"] == np.float64 and frame.dtypes["repeats"] == np.int64
    assert frame.dtypes["collides"] == np.bool_ and frame.dtypes["status"] == object  # noqa: E721 - a numpy dtype
    assert np.isnan(frame.ratio[2]) and frame.ratio[1] == 1.0
    assert all(type(s) is str for s in frame.status)  # plain text, not the enum
    assert frame.sim_path_length_m.isna().all() and frame.dtypes["sim_path_length_m"] == np.float64


def test_read_results_skips_a_truncated_line_and_reads_an_empty_file(swept, tmp_path):
    _, out = swept
    text = (out / "results.csv").read_text()
    (tmp_path / "results.csv").write_text(text + "fig95,bintree,solv")
    assert len(archie_sim.read_results(tmp_path)) == 4
    (tmp_path / "results.csv").write_text(text.splitlines()[0] + "\n")
    empty = archie_sim.read_results(tmp_path)
    assert len(empty) == 0 and list(empty.columns) == list(COLUMNS) and empty.dtypes["ratio"] == np.float64
    with pytest.raises(ArchieError, match="no such results file"):
        archie_sim.read_results(tmp_path / "nowhere")


def test_sweep_options(repo_root, tmp_path, capsys):
    fig93 = repo_root / "scenarios" / "seed" / "fig93.yaml"
    with pytest.raises(ArchieError, match=r"^sweep: no option 'repeat'; did you mean 'repeats'\?"):
        archie_sim.api.sweep(fig93, planners="optimal", out=tmp_path, repeat=1)
    archie_sim.api.sweep(fig93, planners="optimal", out=tmp_path / "loud", repeats=1, executor="serial")
    assert "sweep: 1/1 runs (100 %)" in capsys.readouterr().err
    frame = archie_sim.api.sweep(fig93, planners="optimal", repeats=1, jobs=1, executor="serial", progress=False)
    assert capsys.readouterr().err == ""
    folder = Path(frame.attrs["folder"])
    try:
        assert folder.name.startswith("archie-sim-sweep-") and list(frame.planner) == ["optimal"]
        assert archie_sim.read_results(folder).equals(frame)
    finally:
        shutil.rmtree(folder)


def test_a_query_on_a_map_must_lie_inside_it(tmp_path):
    from PIL import Image

    (tmp_path / "maps").mkdir()
    Image.fromarray(np.full((40, 40), 254, dtype=np.uint8)).save(tmp_path / "maps" / "room.pgm")
    (tmp_path / "maps" / "room.yaml").write_text(
        "image: room.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\n"
        "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    path = tmp_path / "q1.yaml"
    path.write_text(
        "schema: 2\nname: q1\nstart: [0.5, 0.5]\ngoal: [1.5, 1.5]\nmap:\n  file: maps/room.yaml\nobstacles: []\n"
    )
    assert archie_sim.plan(path, ((0.2, 0.2), (1.8, 1.0)), planner="optimal").plan.solved
    with pytest.raises(ArchieError, match=r"q1.yaml: goal: \(3, 1\) lies outside the map's extent"):
        archie_sim.plan(path, ((0.2, 0.2), (3.0, 1.0)))
