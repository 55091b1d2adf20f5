"""Schema-2 scenarios naming a ROS map, and `archie-sim import ros-map`: the map block's
checks, seeded queries in one region of the true free space, given queries checked with a
reason, exit 2 when none is valid."""

import math
from collections import deque
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from archie_sim.cli import main
from archie_sim.errors import ScenarioError
from archie_sim.scenario import load_scenario, load_scenarios, map_ref, parse_scenario
from archie_sim.scenario.import_ros_map import (
    ENDPOINT_MARGIN,
    import_ros_map,
    label_regions,
)

DATA = Path(__file__).resolve().parent / "data" / "ros_maps"


def write_map(
    folder: Path, occupied: np.ndarray, name: str = "room", resolution: float = 0.05, origin=(0.0, 0.0)
) -> Path:
    """A PGM (occupied black, free white, row 0 on top) and its map_server YAML."""
    folder.mkdir(parents=True, exist_ok=True)
    pixels = np.where(occupied, 0, 254).astype(np.uint8)
    Image.fromarray(pixels).save(folder / f"{name}.pgm")
    path = folder / f"{name}.yaml"
    path.write_text(
        f"image: {name}.pgm\nresolution: {resolution}\norigin: [{origin[0]}, {origin[1]}, 0.0]\n"
        "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    return path


def room(n: int = 100, pillar: bool = True, split: bool = False) -> np.ndarray:
    """An n x n room with one-cell walls round it, a pillar in the middle and optionally a
    full wall down the middle (two rooms)."""
    occ = np.zeros((n, n), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    if pillar:
        ii, jj = np.mgrid[0:n, 0:n]
        occ |= (ii - n / 4) ** 2 + (jj - n / 4) ** 2 <= (n / 12) ** 2
    if split:
        occ[:, n // 2] = True
    return occ


SCENARIO = """schema: 2
name: q1
start: [1.0, 1.0]
goal: [4.0, 4.0]
map:
  file: maps/room.yaml
obstacles: []
"""


@pytest.fixture
def mapped(tmp_path):
    write_map(tmp_path / "maps", room())
    path = tmp_path / "q1.yaml"
    path.write_text(SCENARIO)
    return path


# ---------------------------------------------------------------- schema 2


def test_a_schema_2_scenario_names_its_map_relative_to_itself(mapped):
    scenario = load_scenario(mapped)
    assert scenario.map.file == "maps/room.yaml" and scenario.map.unknown == "occupied"
    assert Path(scenario.map.path) == mapped.parent / "maps" / "room.yaml"
    assert scenario.map.load().shape == (100, 100)
    data = scenario.to_dict()
    assert data["schema"] == 2 and data["map"] == {"file": "maps/room.yaml", "unknown": "occupied"}
    assert parse_scenario(scenario.to_yaml(), str(mapped)) == scenario


def test_schema_1_files_are_unchanged(tmp_path):
    path = tmp_path / "plain.yaml"
    path.write_text("name: plain\nstart: [0, 0]\ngoal: [1, 0]\nobstacles: [[0.5, 1, 0.2]]\n")
    scenario = load_scenario(path)
    assert scenario.map is None
    assert scenario.to_dict()["schema"] == 1 and "map" not in scenario.to_dict()


@pytest.mark.parametrize(
    "change, field, words",
    [
        (lambda t: t.replace("schema: 2", "schema: 1"), "map", "a map needs 'schema: 2'"),
        (lambda t: t.replace("  file: maps/room.yaml", "  file: maps/none.yaml"), "map.file", "no such map file"),
        (lambda t: t.replace("  file: maps/room.yaml", "  path: maps/room.yaml"), "map.path", "unknown key"),
        (lambda t: t.replace("  file: maps/room.yaml", "  unknown: free"), "map.file", "missing required key"),
        (
            lambda t: t.replace("  file: maps/room.yaml", "  file: maps/room.yaml\n  unknown: maybe"),
            "map.unknown",
            "expected occupied or free",
        ),
        (lambda t: t.replace("map:\n  file: maps/room.yaml", "map: maps/room.yaml"), "map", "expected a mapping"),
        (lambda t: t.replace("start: [1.0, 1.0]", "start: [-0.5, 1.0]"), "start", "outside the map's extent"),
        (lambda t: t.replace("goal: [4.0, 4.0]", "goal: [4.0, 5.01]"), "goal", "outside the map's extent"),
    ],
)
def test_bad_map_blocks_give_one_line(mapped, change, field, words):
    mapped.write_text(change(SCENARIO))
    with pytest.raises(ScenarioError) as info:
        load_scenario(mapped)
    message = str(info.value)
    assert message.startswith(f"{mapped}: {field}: ") and words in message and "\n" not in message, message


def test_a_broken_map_is_named_with_the_scenario(mapped):
    yaml_path = mapped.parent / "maps" / "room.yaml"
    yaml_path.write_text(yaml_path.read_text().replace("resolution: 0.05", "resolution: 0"))
    with pytest.raises(ScenarioError) as info:
        load_scenario(mapped)
    assert str(info.value) == (
        f"{mapped}: map.file: {yaml_path}: resolution: must be positive (metres per pixel), got 0.0"
    )


def test_many_scenarios_on_one_map_read_it_once(tmp_path, monkeypatch):
    write_map(tmp_path / "maps", room(), name="once")
    (tmp_path / "scenarios").mkdir()
    for k in range(5):
        text = SCENARIO.replace("maps/room.yaml", "../maps/once.yaml").replace("q1", f"s{k}")
        (tmp_path / "scenarios" / f"s{k}.yaml").write_text(text)
    calls = []
    real = map_ref.load_ros_map
    monkeypatch.setattr(map_ref, "load_ros_map", lambda path: calls.append(path) or real(path))
    map_ref._cached.cache_clear()
    assert len(load_scenarios([tmp_path / "scenarios"])) == 5
    assert len(calls) == 1


# ---------------------------------------------------------------- regions


def _bfs_labels(mask):
    h, w = mask.shape
    labels = np.zeros((h, w), dtype=int)
    n = 0
    for r in range(h):
        for c in range(w):
            if mask[r, c] and not labels[r, c]:
                n += 1
                labels[r, c] = n
                todo = deque([(r, c)])
                while todo:
                    a, b = todo.popleft()
                    for x, y in ((a - 1, b), (a + 1, b), (a, b - 1), (a, b + 1)):
                        if 0 <= x < h and 0 <= y < w and mask[x, y] and not labels[x, y]:
                            labels[x, y] = n
                            todo.append((x, y))
    return labels


@settings(max_examples=80, deadline=None)
@given(shape=st.tuples(st.integers(1, 15), st.integers(1, 15)), density=st.floats(0.2, 0.9), seed=st.integers(0, 2**31))
def test_label_regions_matches_a_flood_fill(shape, density, seed):
    mask = np.random.default_rng(seed).random(shape) < density
    ours, theirs = label_regions(mask), _bfs_labels(mask)
    assert ((ours > 0) == mask).all()
    assert ours.max() == theirs.max()
    # the same partition: a one-to-one map between the labels
    pairs = set(zip(ours[mask].tolist(), theirs[mask].tolist()))
    assert len(pairs) == theirs.max() == len({a for a, _ in pairs}) == len({b for _, b in pairs})


# ---------------------------------------------------------------- import ros-map


def _blocked_distance(m, occupied, x, y):
    """Brute force: distance from (x, y) to the occupied squares and outside the extent."""
    xmin, ymin, xmax, ymax = m.extent
    best = min(x - xmin, xmax - x, y - ymin, ymax - y)
    for row, col in np.argwhere(occupied):
        x0, y0, x1, y1 = m.cell_square(row, col)
        best = min(best, math.hypot(max(x0 - x, 0, x - x1), max(y0 - y, 0, y - y1)))
    return best


def test_drawn_queries_are_valid_seeded_and_loadable(tmp_path):
    occ = room()
    map_path = write_map(tmp_path / "maps", occ)
    result = import_ros_map(map_path, tmp_path / "out", n_queries=6, seed=4, min_distance=2.0)
    assert [p.name for p in result.scenarios] == [f"room-q{k:03d}.yaml" for k in range(6)]
    scenarios = load_scenarios([tmp_path / "out"])  # the CSV and README are not scenarios
    assert len(scenarios) == 6
    m = scenarios[0].map.load()
    circles = np.array(scenarios[0].obstacles)
    assert len(circles) == result.n_circles == len((tmp_path / "out" / "room-circles.csv").read_text().splitlines()) - 1
    for s in scenarios:
        assert s.map.file == "../maps/room.yaml"
        assert s.obstacles == scenarios[0].obstacles
        assert math.dist(s.start, s.goal) >= 2.0
        for point in (s.start, s.goal):
            assert _blocked_distance(m, occ, *point) >= s.inflation + ENDPOINT_MARGIN - 1e-9
            gaps = np.hypot(circles[:, 0] - point[0], circles[:, 1] - point[1]) - circles[:, 2] - s.inflation
            assert gaps.min() >= 0
    again = import_ros_map(map_path, tmp_path / "again", n_queries=6, seed=4, min_distance=2.0)
    assert [p.read_text() for p in again.scenarios] == [p.read_text() for p in result.scenarios]
    other = import_ros_map(map_path, tmp_path / "other", n_queries=6, seed=5, min_distance=2.0)
    assert [p.read_text() for p in other.scenarios] != [p.read_text() for p in result.scenarios]
    readme = (tmp_path / "out" / "README.md").read_text()
    assert "archie-sim import ros-map" in readme and f"{result.n_circles} circles" in readme


def test_start_and_goal_are_drawn_in_one_room(tmp_path):
    map_path = write_map(tmp_path / "maps", room(split=True, pillar=False))
    result = import_ros_map(map_path, tmp_path / "out", n_queries=12, seed=1, min_distance=0.5)
    assert len(result.scenarios) == 12
    for path in result.scenarios:
        s = load_scenario(path)
        assert (s.start[0] < 2.5) == (s.goal[0] < 2.5), (s.start, s.goal)  # the wall stands at x = 2.5


def test_given_queries_are_checked_with_a_reason(tmp_path, capsys):
    map_path = write_map(tmp_path / "maps", room(split=True, pillar=False))
    out = tmp_path / "out"
    args = [
        "import",
        "ros-map",
        str(map_path),
        "--out",
        str(out),
        "--min-distance",
        "1",
        "--query",
        "1,1,1,4",  # valid: both in the left room
        "--query",
        "1,1,4,4",  # across the wall
        "--query",
        "0.1,1,1,4",  # start 0.05 m from the outer wall
        "--query",
        "1,1,1,1.5",  # too close together
        "--query",
        "1,1,1,7",  # goal outside the map
        "--query",
        "0.27,1,1,4",
    ]  # start 0.22 m from the wall: beyond the inflation, not its margin
    assert main(args) == 0
    captured = capsys.readouterr()
    assert "wrote 1 scenarios" in captured.out
    lines = captured.err.strip().splitlines()
    assert len(lines) == 5
    assert "--query 2 (1,1,4,4): start and goal are not in one connected region" in lines[0]
    assert "--query 3 (0.1,1,1,4): start (0.1, 1) lies 0.050 m from an occupied cell" in lines[1]
    assert "--query 4 (1,1,1,1.5): start and goal are 0.500 m apart (at least 1 m needed)" in lines[2]
    assert "--query 5 (1,1,1,7): goal (1, 7) lies outside the map's extent" in lines[3]
    assert (
        "--query 6 (0.27,1,1,4): start (0.27, 1) lies 0.220 m from an occupied cell or the map's edge "
        "(at least 0.250 m needed)" in lines[4]
    )
    assert load_scenario(out / "room-q000.yaml").goal == (1.0, 4.0)


def test_a_query_inside_a_planning_disk_of_the_circle_model_is_refused(tmp_path):
    # with a 0.3 m tolerance the circles bulge up to 0.3 m into the room: a start 0.26-0.31 m
    # from the wall is clear of the wall by the inflation and its margin but not of the circles
    map_path = write_map(tmp_path / "maps", room(pillar=False))
    rejected = []
    with pytest.raises(ScenarioError, match="no valid start/goal pair"):
        import_ros_map(
            map_path,
            tmp_path / "out",
            queries_given=[(0.36, 2.5, 2.5, 2.5), (0.31, 2.0, 3.0, 3.0)],
            tolerance=0.3,
            min_distance=0.5,
            on_reject=rejected.append,
        )
    assert len(rejected) == 2
    assert all("lies inside the planning disk of circle" in line for line in rejected), rejected


def test_no_valid_query_is_exit_2(tmp_path, capsys):
    map_path = write_map(tmp_path / "maps", room())
    assert main(["import", "ros-map", str(map_path), "--out", str(tmp_path / "out"), "--query", "1,1,1,1.2"]) == 2
    err = capsys.readouterr().err
    assert "skipped" in err and f"{map_path}: queries: no valid start/goal pair" in err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    "extra, words",
    [
        (["--tolerance", "0"], "--tolerance: must be positive"),
        (["--tolerance", "0.001"], "--tolerance: tolerance 0.001 m is too small"),
        (["--margin", "-1"], "--margin: must not be negative"),
        (["--queries", "-3"], "--queries: must not be negative"),
    ],
)
def test_bad_options_are_one_line(tmp_path, capsys, extra, words):
    map_path = write_map(tmp_path / "maps", room())
    assert main(["import", "ros-map", str(map_path), "--out", str(tmp_path / "out"), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err, err


def test_the_map_may_not_lie_in_the_output_folder(tmp_path, capsys):
    map_path = write_map(tmp_path / "out" / "maps", room())
    assert main(["import", "ros-map", str(map_path), "--out", str(tmp_path / "out"), "--queries", "1"]) == 2
    assert "--out: the map lies inside the output folder" in capsys.readouterr().err
    assert sorted(p.name for p in (tmp_path / "out").rglob("*")) == ["maps", "room.pgm", "room.yaml"]


def test_a_bad_map_is_exit_2(tmp_path, capsys):
    assert main(["import", "ros-map", str(tmp_path / "none.yaml"), "--out", str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err.strip() == f"archie-sim import: {tmp_path / 'none.yaml'}: (file): no such file"


def test_ros_map_options_do_not_apply_to_ompl_circles(tmp_path, capsys):
    assert main(["import", "ompl-circles", str(tmp_path), "--out", str(tmp_path / "out"), "--queries", "3"]) == 2
    assert "--queries: applies to the ros-map format only" in capsys.readouterr().err


def test_tb3_sandbox_imports_and_plans(tmp_path, capsys):
    out = tmp_path / "tb3"
    assert (
        main(["import", "ros-map", str(DATA / "tb3_sandbox.yaml"), "--out", str(out), "--queries", "4", "--seed", "1"])
        == 0
    )
    assert "wrote 4 scenarios" in capsys.readouterr().out
    assert main(["plan", str(out), "--planner", "optimal", "--json"]) == 0
    import json

    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert len(rows) == 4 and all(row["status"] == "solved" for row in rows)
