"""meta.json is a reproducibility record (issue 15, item 6): the effective value of every
default the rows depend on, a SHA-256 of each scenario file and of each map a scenario names
(and its image), the installed packages' versions; and it stays true after --resume: changed
inputs or defaults are refused (or, with --force, recorded), added scenarios are recorded."""

import hashlib
import importlib.metadata
import io
import json
import shutil

import pytest

from archie_sim.cli import main
from archie_sim.errors import ArchieError
from archie_sim.scenario import save_scenario
from archie_sim.scenario.generate import generate_scenarios
from archie_sim.sweep import SweepOptions, run_sweep
from archie_sim.sweep.provenance import effective_defaults
from planner import registry, testing

PLANNERS = ("testing-straight",)


@pytest.fixture(scope="module")
def made_inputs(tmp_path_factory, repo_root):
    """Two generated scenarios and one on the tb3_sandbox ROS map (its YAML and image copied
    beside them), made once: `inputs` copies them for each test."""
    root = tmp_path_factory.mktemp("record")
    folder = root / "maps"
    for scenario in generate_scenarios(2, 2, seed=5):
        save_scenario(scenario, folder / f"{scenario.name}.yaml")
    ros = root / "ros"
    ros.mkdir()
    for name in ("tb3_sandbox.yaml", "tb3_sandbox.pgm"):
        shutil.copy(repo_root / "tests" / "data" / "ros_maps" / name, ros / name)
    argv = ["import", "ros-map", str(ros / "tb3_sandbox.yaml"), "--queries", "1", "--seed", "1"]
    assert main([*argv, "--out", str(folder / "tb3")]) == 0
    return root


@pytest.fixture
def inputs(made_inputs, tmp_path, monkeypatch):
    """This test's copy of the inputs (tmp_path/maps, the map in tmp_path/ros, which the map
    scenario names by a relative path), with the test planners registered."""
    monkeypatch.setattr(registry, "SPECS", {**registry.SPECS, **testing.SPECS})
    for name in ("maps", "ros"):
        shutil.copytree(made_inputs / name, tmp_path / name)
    return tmp_path / "maps"


def _sweep(paths, out, **changes):
    options = dict(
        paths=tuple(str(p) for p in paths),
        planners=PLANNERS,
        out=out,
        simulate=False,
        repeats=1,
        jobs=1,
        executor="serial",
        plots="none",
    )
    options.update(changes)
    return run_sweep(SweepOptions(**options), stream=io.StringIO())


def _meta(out):
    return json.loads((out / "meta.json").read_text())


def _sha(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_meta_records_each_scenario_file_and_map_with_its_sha256(inputs, tmp_path):
    out = tmp_path / "out"
    _sweep([inputs], out)
    recorded = _meta(out)["inputs"]
    files = sorted(inputs.rglob("*.yaml"))
    assert sorted(e["file"] for e in recorded["scenarios"]) == sorted(map(str, files))
    for entry in recorded["scenarios"]:
        assert entry["sha256"] == _sha(tmp_path / entry["file"]), entry["name"]
    (on_map,) = [e for e in recorded["scenarios"] if "map" in e]
    (ros_map,) = recorded["maps"]
    assert on_map["map"] == ros_map["file"] == str(tmp_path / "ros" / "tb3_sandbox.yaml")
    assert ros_map["sha256"] == _sha(tmp_path / "ros" / "tb3_sandbox.yaml")
    assert ros_map["image"] == str(tmp_path / "ros" / "tb3_sandbox.pgm")
    assert ros_map["image_sha256"] == _sha(tmp_path / "ros" / "tb3_sandbox.pgm")


def test_meta_records_the_installed_versions(inputs, tmp_path):
    out = tmp_path / "out"
    _sweep([inputs], out)
    packages = _meta(out)["packages"]
    for name in ("archie-sim", "numpy", "pybullet", "pandas", "matplotlib", "ompl", "dask"):
        try:
            installed = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            installed = None
        assert packages[name] == installed, name


def test_meta_records_the_effective_defaults_without_simulation(inputs, tmp_path):
    out = tmp_path / "out"
    _sweep([inputs], out, repeats=2, time_limit=7.0)
    defaults = _meta(out)["defaults"]
    assert defaults["planning"]["repeats"] == 2 and defaults["planning"]["time_limit_s"] == 7.0
    from archie_sim.sweep.worker import REPEAT_SHARE

    assert defaults["planning"]["repeat_share"] == REPEAT_SHARE
    assert defaults["simulation"] is None and defaults["sensor"] is None  # open loop, no sensor


@pytest.mark.parametrize("follower", [None, "pure-pursuit"])
def test_the_simulation_defaults_are_those_the_simulation_uses(follower):
    """Each recorded value is the one a run takes when nothing overrides it: the follower's
    parameters (speed, turn rate, ...), the physics time step, the drive limits."""
    import dataclasses
    import inspect

    from archie_sim.sim import follower as followers
    from archie_sim.sim.simulate import simulate_plan

    record = effective_defaults(True, follower, 1, None)["simulation"]
    used = inspect.signature(simulate_plan).parameters
    mode = follower or used["follower"].default
    assert record["follower"]["mode"] == mode
    params_type = followers.FOLLOWERS[mode][1]
    assert record["follower"]["params"] == {f.name: f.default for f in dataclasses.fields(params_type)}
    assert record["follower"]["params"]["speed"] == followers.DEFAULT_SPEED
    assert record["timestep_s"] == used["timestep"].default
    assert record["stall"]["s"] == used["stall_s"].default
    assert record["drive"] == dataclasses.asdict(used["drive"].default)


# ------------------------------------------------------------------ --resume keeps it true


def test_resume_with_the_same_inputs_records_the_resume(inputs, tmp_path):
    out = tmp_path / "out"
    _sweep([inputs], out)
    first = _meta(out)
    _sweep([inputs], out, resume=True)
    meta = _meta(out)
    assert meta["inputs"] == first["inputs"] and "resume_changes" not in meta
    (entry,) = meta["resumes"]
    assert entry["runs_skipped"] == 3 and entry["scenarios_added"] == [] and entry["scenarios_not_given"] == []
    assert meta["previous"]["packages"] == first["packages"]


def test_resume_refuses_a_changed_scenario_file_and_force_records_it(inputs, tmp_path):
    out = tmp_path / "out"
    _sweep([inputs], out)
    changed = sorted(inputs.glob("*.yaml"))[0]
    before = _sha(changed)
    changed.write_text(changed.read_text() + "# edited\n")
    with pytest.raises(ArchieError) as refused:
        _sweep([inputs], out, resume=True)
    message = str(refused.value)
    assert "--resume: the inputs differ" in message and f"scenario file {changed.stem}" in message
    assert "\n" not in message
    _sweep([inputs], out, resume=True, force=True)
    meta = _meta(out)
    (record,) = meta["resume_changes"]
    (change,) = record["changes"]
    assert change["option"] == "scenario file" and change["scenario"] == changed.stem
    assert change["before"] == before and change["now"] == _sha(changed)
    assert {e["name"]: e["sha256"] for e in meta["inputs"]["scenarios"]}[changed.stem] == _sha(changed)


@pytest.mark.parametrize("which", ["tb3_sandbox.yaml", "tb3_sandbox.pgm"])
def test_resume_refuses_a_changed_map(inputs, tmp_path, which):
    out = tmp_path / "out"
    _sweep([inputs], out)
    file = tmp_path / "ros" / which
    data = bytearray(file.read_bytes())
    if which.endswith(".yaml"):
        data += b"# edited\n"
    else:
        data[-1] ^= 0x01  # one pixel
    file.write_bytes(bytes(data))
    with pytest.raises(ArchieError, match="map (file|image) .*tb3_sandbox"):
        _sweep([inputs], out, resume=True)


def test_resume_refuses_a_changed_default(inputs, tmp_path):
    out = tmp_path / "out"
    _sweep([inputs], out)
    meta = _meta(out)
    meta["defaults"]["planning"]["repeat_share"] = 0.5  # as if the folder was made by other code
    (out / "meta.json").write_text(json.dumps(meta))
    with pytest.raises(ArchieError, match="default planning.repeat_share 0.5 -> 0.25"):
        _sweep([inputs], out, resume=True)


def test_resume_records_scenarios_added_and_keeps_those_not_given(inputs, tmp_path):
    out = tmp_path / "out"
    files = sorted(inputs.glob("*.yaml"))
    _sweep([files[0]], out)
    first = _meta(out)["inputs"]["scenarios"]
    _sweep([files[1]], out, resume=True)
    meta = _meta(out)
    (entry,) = meta["resumes"]
    assert entry["scenarios_added"] == [files[1].stem] and entry["scenarios_not_given"] == [files[0].stem]
    recorded = {e["name"]: e for e in meta["inputs"]["scenarios"]}
    assert recorded[files[0].stem] == first[0]  # its rows are in the folder: still recorded
    assert recorded[files[1].stem]["sha256"] == _sha(files[1])
