"""The map's own optimum in archie-sim: results.csv columns, paths.jsonl's reference record,
`plan --json` keys, the unknown rule, and one preparation per map for a sweep's queries."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from PIL import Image

from archie_sim.cli import main
from archie_sim.results import COLUMNS, CONTRACT_COLUMNS
from archie_sim.runner import run_one
from archie_sim.scenario import load_scenario, map_ref
from archie_sim.scenario.import_ros_map import import_ros_map
from archie_sim.sweep.planners import resolve_planners
from archie_sim.sweep.worker import SweepTask, run_task
from planner import map_optimum

NEW_COLUMNS = ("true_optimal_length_m", "true_ratio", "true_min_clearance_m", "model_cost")


def write_map(folder, pixels: np.ndarray, name: str = "room", resolution: float = 0.05):
    """A PGM of grey values (row 0 on top) and its map_server YAML."""
    folder.mkdir(parents=True, exist_ok=True)
    Image.fromarray(pixels.astype(np.uint8)).save(folder / f"{name}.pgm")
    path = folder / f"{name}.yaml"
    path.write_text(
        f"image: {name}.pgm\nresolution: {resolution}\norigin: [0.0, 0.0, 0.0]\n"
        "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    return path


def walled(n: int = 60, wall: int = 0, gap: bool = True) -> np.ndarray:
    """Grey values of an n x n free room (254) with a black wall down column n/2 (value
    `wall`), open at the bottom when `gap`."""
    pixels = np.full((n, n), 254, dtype=np.uint8)
    pixels[: (2 * n) // 3 if gap else n, n // 2] = wall
    return pixels


SCENARIO = """schema: 2
name: {name}
start: [0.6, 2.4]
goal: [2.4, 2.4]
map:
  file: maps/room.yaml
  unknown: {unknown}
obstacles: []
"""


def test_columns_are_appended_after_the_contract():
    first = COLUMNS.index(NEW_COLUMNS[0])  # together, after the contract (other additions may follow)
    assert COLUMNS[first : first + len(NEW_COLUMNS)] == NEW_COLUMNS and first > COLUMNS.index("error")
    assert not set(NEW_COLUMNS) & set(CONTRACT_COLUMNS)


def test_a_scenario_without_a_map_has_empty_cells(tmp_path, capsys):
    seed = "scenarios/seed/fig87.yaml"
    row = run_one(load_scenario(seed), "bintree").result
    assert all(getattr(row, c) is None for c in NEW_COLUMNS)
    assert all(row.to_row()[c] == "" for c in NEW_COLUMNS)
    assert main(["plan", seed, "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert record["true_optimal_length"] is None and record["true_ratio"] is None
    assert record["true_min_clearance"] is None


def test_emptied_obstacles_plan_through_the_wall_and_score_it(tmp_path, capsys):
    write_map(tmp_path / "maps", walled())
    path = tmp_path / "s.yaml"
    path.write_text(SCENARIO.format(name="through", unknown="occupied"))
    assert main(["plan", str(path), "--planner", "optimal", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    # the circle model is empty: the planner goes straight through the wall
    assert record["length"] == pytest.approx(1.8)
    rho = 0.15 + 0.05
    assert record["true_min_clearance"] == pytest.approx(-rho)
    # the true optimum goes round the wall's lower end, so the planned path is shorter
    assert record["true_optimal_length"] > 1.8 + 1.0
    assert record["true_ratio"] == pytest.approx(1.8 / record["true_optimal_length"])


def test_unknown_cells_count_as_the_scenario_says(tmp_path):
    write_map(tmp_path / "maps", walled(wall=128, gap=False))  # a wall of unknown cells, no gap
    rows = {}
    for unknown in ("occupied", "free"):
        path = tmp_path / f"{unknown}.yaml"
        path.write_text(SCENARIO.format(name=unknown, unknown=unknown))
        rows[unknown] = run_one(load_scenario(path), "optimal").result
    assert rows["occupied"].true_optimal_length_m is None  # no way round a closed wall
    assert rows["free"].true_optimal_length_m == pytest.approx(1.8)
    assert rows["free"].model_cost == pytest.approx(1.0)


def test_a_sweep_of_100_queries_prepares_the_map_once(tmp_path, monkeypatch):
    map_path = write_map(tmp_path / "maps", walled())
    result = import_ros_map(map_path, tmp_path / "scenarios", n_queries=100, seed=3, min_distance=0.5)
    assert len(result.scenarios) == 100
    monkeypatch.setattr(map_optimum, "_CACHE", type(map_optimum._CACHE)())
    map_ref._cached.cache_clear()
    calls = []
    real = map_optimum.prepare_map
    monkeypatch.setattr(map_optimum, "prepare_map", lambda *a, **k: calls.append(1) or real(*a, **k))
    planners = tuple(resolve_planners(["bintree"]))
    outputs = []
    for path in result.scenarios:
        task = SweepTask(path.read_text(), str(path), planners, repeats=1)
        outputs.append(run_task(task))
    assert len(calls) == 1
    solved = 0
    for output in outputs:
        truth = output.reference["true_optimum"]
        assert set(truth) == {"status", "length", "waypoints", "exact", "bracket"}
        assert truth["status"] == "solved" and truth["exact"] is True and truth["bracket"] is None
        row = output.runs[0].result
        assert row.true_optimal_length_m == truth["length"]
        assert row.model_cost == pytest.approx(output.reference["length"] / truth["length"])
        # the circle model is Safe: its optimum is never shorter than the map's own
        assert row.model_cost >= 1.0 - 1e-9
        if row.solved:
            solved += 1
            assert row.true_ratio == pytest.approx(row.path_length_m / truth["length"])
            if not row.collides:  # a path outside the circle model's disks keeps out of every cell
                assert row.true_min_clearance_m >= -1e-9
        waypoints = np.array(truth["waypoints"])
        assert tuple(waypoints[0]) == tuple(output.scenario_data["start"])
        assert tuple(waypoints[-1]) == tuple(output.scenario_data["goal"])
    assert solved > 50


def _row(scenario, planner, solved, length=None, truth=None, cost=None):
    from archie_sim.results import RunResult

    return RunResult(
        scenario=scenario,
        planner=planner,
        status="solved" if solved else "aborted",
        n_obstacles=1,
        path_length_m=length if solved else None,
        true_optimal_length_m=truth,
        true_ratio=(length / truth) if solved and truth else None,
        model_cost=cost,
    )


def test_map_table_counts_failures_as_infinite_ratios():
    from archie_sim.report.maps import map_table

    rows = [
        _row("a-q0", "p", True, 2.0, 2.0, 1.01),
        _row("a-q1", "p", True, 3.3, 3.0, 1.03),
        _row("a-q2", "p", False, None, 3.0, 1.02),
        _row("b-q0", "p", True, 1.0, 1.0, 1.0),
        _row("plain", "p", True, 1.0, None, None),  # not a map scenario
    ]
    table = map_table(rows, {"a-q0": "a", "a-q1": "a", "a-q2": "a", "b-q0": "b"})
    assert [(e["map"], e["runs"], e["solved"]) for e in table] == [("a", 3, 2), ("b", 1, 1)]
    a = table[0]
    assert a["true_ratio_median"] == pytest.approx(1.1)
    assert a["true_ratio_p95"] == math.inf
    assert a["model_cost_median"] == pytest.approx(1.02)


def test_a_map_sweep_reports_per_map(tmp_path, capsys):
    map_path = write_map(tmp_path / "maps", walled())
    import_ros_map(map_path, tmp_path / "scenarios", n_queries=3, seed=1, min_distance=0.5)
    out = tmp_path / "sweep"
    argv = [
        "sweep",
        str(tmp_path / "scenarios"),
        "scenarios/seed/fig87.yaml",
        "--planners",
        "optimal",
        "--no-sim",
        "--repeats",
        "1",
        "--jobs",
        "1",
        "--executor",
        "serial",
        "--out",
        str(out),
        "--plots",
        "none",
    ]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "true_ratio_median" in printed
    assert "<h2>Maps</h2>" in (out / "index.html").read_text()
    lines = [json.loads(line) for line in (out / "paths.jsonl").read_text().splitlines()]
    references = {r["scenario"]: r for r in lines if r["kind"] == "reference"}
    assert "true_optimum" not in references["fig87"]
    assert all("true_optimum" in r for name, r in references.items() if name.startswith("room-"))


def test_the_circle_model_never_beats_the_map_on_a_real_map(tmp_path):
    # the cover is Safe, so the circles' free space lies inside the map's: the circle model's
    # optimum is never shorter than the map's own, and it never enters a cell
    out = tmp_path / "tb3"
    import_ros_map("tests/data/ros_maps/tb3_sandbox.yaml", out, n_queries=8, seed=2)
    rows = [run_one(load_scenario(path), "optimal").result for path in sorted(out.glob("*-q*.yaml"))]
    assert len(rows) == 8
    for row in rows:
        assert row.true_optimal_length_m is not None
        assert row.model_cost >= 1.0 - 1e-9, row
        assert row.true_min_clearance_m >= -1e-9, row
    assert max(r.model_cost for r in rows) > 1.0 + 1e-4  # the model does cost something
