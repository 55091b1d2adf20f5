"""`archie-sim run`: JSON keys, trajectory CSV, GIF, errors and exit codes."""

import csv
import json

import numpy as np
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
    args = ["run", str(short_scenario), "--planner", "optimal", "--video", str(gif)]
    assert main(args + ["--video-size", "200x150", "--video-fps", "5"]) == 0
    text = capsys.readouterr().out
    assert "simulation    reached" in text and f"video written to {gif}" in text
    with Image.open(gif) as image:
        assert image.size == (200, 150)
        assert image.info["duration"] == 200  # ms per frame at 5 frames per second
        assert 5 < image.n_frames <= 200
    for bad in (["--video-size", "200"], ["--video-size", "8x8"], ["--video-fps", "0"]):
        with pytest.raises(SystemExit) as exit_:
            main(args + bad)
        assert exit_.value.code == 2
        assert bad[0] in capsys.readouterr().err


def test_video_shows_the_first_contact_and_a_legend(tmp_path, monkeypatch):
    """A straight plan into an obstacle: the GIF gets the first contact's time and pose, and
    every frame from then on draws the contact ring; the legend explains each mark."""
    from archie_sim.sim import video
    from archie_sim.sim.simulate import simulate_plan

    seen = {}
    real = video.frame_shapes
    monkeypatch.setattr(video, "frame_shapes", lambda *a: seen.setdefault(a[2], real(*a)))
    scenario = Scenario(name="bump", start=(0.0, 0.0), goal=(1.2, 0.0), obstacles=((0.6, 0.0, 0.15),))
    gif = tmp_path / "bump.gif"
    outcome = simulate_plan(
        scenario, [[0.0, 0.0], [1.2, 0.0]], video=gif, video_options={"width": 160, "height": 120}, stall_s=1.0
    )
    assert outcome.first_contact_s is not None
    times = sorted(seen)
    assert outcome.first_contact_s in times  # the contact's own tick is a frame
    for t in times:
        shapes = seen[t]
        rings = [s for s in shapes if s.kind == "ring" and s.colour == video.CONTACT_COLOUR and len(s.points) > 20]
        assert len(rings) == (1 if t >= outcome.first_contact_s else 0), t
        texts = [s.text for s in shapes if s.kind == "text"]
        assert {"planned path", "walked so far", "start", "goal", "first contact (footprint)"} <= set(texts)
        assert ("CONTACT at t = " in texts[0]) == (t >= outcome.first_contact_s)
    # The ring lies around the base's pose at the first contact.
    k = int(np.searchsorted(outcome.trajectory[:, 0], outcome.first_contact_s - 1e-9))
    x, y = outcome.trajectory[k, 1:3]
    centre = video.frame_camera(scenario, 160, 120).pixels([[x, y, 0.01]])[0]
    (ring,) = [s for s in seen[times[-1]] if s.kind == "ring" and len(s.points) > 20]
    assert np.allclose(np.mean(ring.points[:-1], axis=0), centre, atol=1.5)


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
