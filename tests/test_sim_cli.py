"""`archie-sim run`: JSON keys, trajectory CSV, GIF, errors and exit codes."""

import csv
import json

import pytest

from archie_sim.cli import main
from archie_sim.results import CONTRACT_COLUMNS
from archie_sim.scenario import Scenario, save_scenario
from archie_sim.sweep.folder import TRAJECTORY_DT

pytestmark = pytest.mark.sim


@pytest.fixture
def short_scenario(tmp_path):
    """A 0.8 m walk past one obstacle: a few simulated seconds."""
    scenario = Scenario(name="short", start=(0.0, 0.0), goal=(0.8, 0.0), obstacles=((0.4, 0.7, 0.2),))
    return save_scenario(scenario, tmp_path / "short.yaml")


def test_json_has_the_results_columns_and_the_csv_the_trajectory(short_scenario, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(short_scenario), "--planner", "optimal", "--json", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    lines = captured.out.strip().splitlines()
    assert len(lines) == 1, "stdout must hold exactly one JSON object"
    record = json.loads(lines[0])
    assert set(CONTRACT_COLUMNS) <= set(record)
    assert record["scenario"] == "short" and record["planner"] == "optimal"
    assert record["sim_status"] == "reached" and record["sim_contacts"] == 0
    assert record["tracking_error_max_m"] < 0.02 and isinstance(record["stats"], dict)
    path = out / "short.optimal.trajectory.csv"
    assert str(path) in captured.err
    with open(path) as handle:
        rows = list(csv.reader(handle))
    assert rows[0] == ["t", "x", "y", "yaw"]
    assert float(rows[1][0]) == 0.0 and len(rows) > 100
    assert float(rows[-1][0]) == pytest.approx(record["sim_duration_s"])
    ticks = [float(t) for t, *_ in rows[1:]]
    assert max(b - a for a, b in zip(ticks, ticks[1:])) < TRAJECTORY_DT  # every sample, not thinned


def test_video_writes_an_animated_gif(short_scenario, tmp_path, capsys):
    from PIL import Image

    gif = tmp_path / "run.gif"
    assert main(["run", str(short_scenario), "--planner", "optimal", "--video", str(gif)]) == 0
    text = capsys.readouterr().out
    assert "simulation    reached" in text and f"video written to {gif}" in text
    with Image.open(gif) as image:
        assert image.size == (320, 240)
        assert 10 < image.n_frames <= 200


def test_bad_scenario_is_one_line_and_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nstart: [0, 0]\ngoal: [1, 0]\nobstacles: [[1, 1]]\n")
    assert main(["run", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(bad) in err[0] and "obstacles[0]" in err[0]


def test_gui_without_display_is_exit_2(short_scenario, monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    assert main(["run", str(short_scenario), "--planner", "bintree", "--gui"]) == 2
    assert "needs a display" in capsys.readouterr().err


def test_unknown_follower_is_a_usage_error(short_scenario, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["run", str(short_scenario), "--follower", "moonwalk"])
    assert exit_info.value.code == 2
