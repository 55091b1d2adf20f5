"""`archie-sim import ompl-circles`: 100 valid point-robot scenarios, and bad input named by
file and line."""

from pathlib import Path

import pytest

from archie_sim.cli import main
from archie_sim.errors import ScenarioError
from archie_sim.scenario import load_scenarios
from archie_sim.scenario.ompl_circles import circle_scenarios, read_obstacles, read_queries

DATA = Path(__file__).resolve().parent / "data" / "ompl_circles"  # OMPL's raw files (BSD, see README)


def _write(folder: Path, obstacles: str, queries: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "circle_obstacles.txt").write_text(obstacles)
    (folder / "circle_queries.txt").write_text(queries)
    return folder


SMALL_OBSTACLES = "units: meter\t\t\t\n\tx\ty\tr\n1\t2\t0\t1\n2\t5\t5\t0.5\n"
SMALL_QUERIES = "0\tstart:\t0\t0\n0\tgoal:\t4\t0\n1\tstart:\t0\t1.5\n1\tgoal:\t6\t6\n"


def test_small_input_round_trips(tmp_path, capsys):
    folder = _write(tmp_path / "in", SMALL_OBSTACLES, SMALL_QUERIES)
    assert main(["import", "ompl-circles", str(folder), "--out", str(tmp_path / "out")]) == 0
    assert "wrote 2 scenarios" in capsys.readouterr().out
    scenarios = load_scenarios([tmp_path / "out"])
    assert [s.name for s in scenarios] == ["ompl-circles-q000", "ompl-circles-q001"]
    first = scenarios[0]
    assert first.start == (0.0, 0.0) and first.goal == (4.0, 0.0)
    assert first.obstacles == ((2.0, 0.0, 1.0), (5.0, 5.0, 0.5))
    assert first.hip_length == 0.0 and first.margin == 0.0
    assert "OMPL" in first.description and "BSD" in first.description
    readme = (tmp_path / "out" / "README.md").read_text()
    assert "ompl/ompl" in readme and "tests/resources" in readme and "BSD" in readme


@pytest.mark.parametrize(
    "obstacles, queries, message",
    [
        (SMALL_OBSTACLES + "3\t1\t1\n", SMALL_QUERIES, r"circle_obstacles.txt: line 5: expected 'id x y r'"),
        (SMALL_OBSTACLES + "3\t1\tx\t1\n", SMALL_QUERIES, r"circle_obstacles.txt: line 5: y: expected a number"),
        (
            SMALL_OBSTACLES + "3\t1\t1\t-1\n",
            SMALL_QUERIES,
            r"circle_obstacles.txt: line 5: r: radius must not be negative",
        ),
        (SMALL_OBSTACLES + "3\t1\t1\tnan\n", SMALL_QUERIES, r"circle_obstacles.txt: line 5: r: must be finite"),
        (
            SMALL_OBSTACLES,
            SMALL_QUERIES + "2\tstart:\t1\t1\n",
            r"circle_queries.txt: line 5: query 2 has a start but no goal",
        ),
        (
            SMALL_OBSTACLES,
            SMALL_QUERIES + "1\tgoal:\t1\t1\n",
            r"circle_queries.txt: line 5: query 1 has a second goal \(first on line 4\)",
        ),
        (SMALL_OBSTACLES, SMALL_QUERIES + "2\tbegin:\t1\t1\n", r"circle_queries.txt: line 5: expected 'id start: x y'"),
        (SMALL_OBSTACLES, "", r"circle_queries.txt: \(file\): no queries found"),
    ],
)
def test_bad_lines_are_named(tmp_path, obstacles, queries, message):
    folder = _write(tmp_path, obstacles, queries)
    with pytest.raises(ScenarioError, match=message):
        circle_scenarios(folder)


def test_missing_files_and_folder(tmp_path, capsys):
    with pytest.raises(ScenarioError, match=r"circle_obstacles.txt: \(file\): no such file"):
        read_obstacles(tmp_path / "circle_obstacles.txt")
    with pytest.raises(ScenarioError, match=r"circle_queries.txt: \(file\): no such file"):
        read_queries(tmp_path / "circle_queries.txt")
    assert main(["import", "ompl-circles", str(tmp_path / "nowhere"), "--out", str(tmp_path / "o")]) == 2
    assert "no such folder" in capsys.readouterr().err


def test_unknown_format_is_a_usage_error(tmp_path):
    with pytest.raises(SystemExit) as exit_info:
        main(["import", "movingai", str(tmp_path), "--out", str(tmp_path)])
    assert exit_info.value.code == 2


def test_real_data_gives_100_valid_scenarios(tmp_path):
    assert main(["import", "ompl-circles", str(DATA), "--out", str(tmp_path)]) == 0
    scenarios = load_scenarios([tmp_path])
    assert len(scenarios) == 100
    assert all(s.n_obstacles == 70 for s in scenarios)
    assert all(s.problem().endpoint_status() is None for s in scenarios)


def test_committed_scenarios_match_a_fresh_import(repo_root, tmp_path):
    committed = repo_root / "scenarios" / "ompl_circles"
    assert len(list(committed.glob("*.yaml"))) == 100
    main(["import", "ompl-circles", str(DATA), "--out", str(tmp_path)])
    for path in sorted(committed.iterdir()):
        assert path.read_text() == (tmp_path / path.name).read_text(), path.name
