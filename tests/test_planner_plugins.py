"""Planner plug-ins: `registry.register`, and discovery through the entry-point group
``archie_sim.planners``. The plug-in package `tests/plugins/tiny_planner` is "installed" by
writing its ``.dist-info`` (METADATA and the entry points of its ``pyproject.toml``) and its
module into a temporary folder put on the path: in this process with `monkeypatch`, in
subprocesses through ``PYTHONPATH``, as a real installation would be seen."""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from planner import registry
from planner.contract import check_plan, endpoint_variants
from planner.errors import PlannerError
from planner.registry import PlannerSpec

REPO = Path(__file__).resolve().parents[1]
PLUGIN_SRC = Path(__file__).resolve().parent / "plugins" / "tiny_planner"
PLUGIN_NAMES = ("tiny", "tiny-made")
# entry points of a second, broken distribution: each must give one warning line and be skipped
BROKEN = {
    "gone": "no_such_plugin_module_x:SPEC",  # its module is not installed
    "text": "archie_tiny_planner:__doc__",  # loads to a str
    "raises": "archie_tiny_planner_broken:make_raising",  # a callable that raises
    "dup": "archie_tiny_planner_broken:DUPLICATE",  # takes the name of a built-in planner
    "badname": "archie_tiny_planner_broken:BAD_NAME",  # a spec that fails validation
}
BROKEN_MODULE = """
from planner.registry import PlannerSpec

DUPLICATE = PlannerSpec("optimal", "archie_tiny_planner:TinyPlanner", "takes a built-in's name")
BAD_NAME = PlannerSpec("bad name", "archie_tiny_planner:TinyPlanner", "a space in the name")


def make_raising():
    raise RuntimeError("this plug-in is broken")
"""


def _write_dist(site: Path, name: str, version: str, entry_points: dict[str, str]) -> None:
    info = site / f"{name.replace('-', '_')}-{version}.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: {version}\n")
    lines = [f"[{registry.ENTRY_POINT_GROUP}]", *(f"{key} = {value}" for key, value in entry_points.items())]
    (info / "entry_points.txt").write_text("\n".join(lines) + "\n")


def install_tiny(site: Path) -> Path:
    """The tiny plug-in installed into `site`: its module, and its metadata from its pyproject."""
    project = tomllib.loads((PLUGIN_SRC / "pyproject.toml").read_text())["project"]
    site.mkdir(parents=True, exist_ok=True)
    shutil.copy(PLUGIN_SRC / "archie_tiny_planner.py", site)
    _write_dist(site, project["name"], project["version"], project["entry-points"][registry.ENTRY_POINT_GROUP])
    return site


def install_broken(site: Path) -> Path:
    (site / "archie_tiny_planner_broken.py").write_text(BROKEN_MODULE)
    _write_dist(site, "archie-broken-plugins", "0.2", BROKEN)
    return site


def _fresh_registry(monkeypatch, site: Path) -> None:
    """This process sees `site` as installed, and its registry has not discovered yet."""
    monkeypatch.syspath_prepend(str(site))
    for module in ("archie_tiny_planner", "archie_tiny_planner_broken"):
        monkeypatch.delitem(sys.modules, module, raising=False)
    monkeypatch.setattr(registry, "SPECS", {k: v for k, v in registry.SPECS.items() if k not in registry._PLUGINS})
    monkeypatch.setattr(registry, "_PLUGINS", {})
    monkeypatch.setattr(registry, "_discovered", False)


@pytest.fixture
def tiny_site(tmp_path, monkeypatch):
    site = install_tiny(tmp_path / "site")
    _fresh_registry(monkeypatch, site)
    return site


@pytest.fixture
def broken_site(tmp_path, monkeypatch):
    site = install_broken(install_tiny(tmp_path / "site"))
    _fresh_registry(monkeypatch, site)
    return site


def _env(site: Path) -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), str(REPO)])}


def _archie_sim(site: Path, *args, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "archie_sim", *args],
        check=False,
        env=_env(site),
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=240,
    )


# ---------------------------------------------------------------- discovery


def test_plugins_are_discovered_lazily_once(tiny_site, monkeypatch):
    calls = []
    real = registry._entry_points
    monkeypatch.setattr(registry, "_entry_points", lambda: calls.append(1) or real())
    assert registry.get_spec("optimal").target == "planner.optimal:OptimalPlanner"
    assert calls == [], "a built-in name must not trigger discovery (sweep workers never discover)"
    names = registry.names()
    assert calls == [1]
    assert names[-2:] == list(PLUGIN_NAMES) and "optimal" in names[:-2]  # built-ins first
    assert set(PLUGIN_NAMES) <= set(registry.available())
    assert registry.get_spec("tiny").target == "archie_tiny_planner:TinyPlanner"
    assert registry.get_spec("tiny-made").summary.endswith("from a callable")  # the callable route
    registry.names(), registry.available()
    with pytest.raises(PlannerError, match=r"unknown planner 'tinyy'; did you mean 'tiny'\?"):
        registry.get_spec("tinyy")
    assert calls == [1], "discovery must run once per process"


def test_a_plugin_is_found_by_name_before_any_listing(tiny_site):
    config = registry.parse_config("tiny:min_clearance=0.5")
    assert config.make().min_clearance == 0.5
    assert registry.parameters("tiny") == {"min_clearance": 0.0}


def test_plugins_survive_a_replaced_registry(tiny_site, monkeypatch):
    registry.names()
    monkeypatch.setattr(registry, "SPECS", {"optimal": registry.SPECS["optimal"]})  # as `testing_planners` does
    assert registry.names() == ["optimal", *PLUGIN_NAMES]


def test_no_plugins_installed_changes_nothing(tmp_path, monkeypatch, capsys):
    _fresh_registry(monkeypatch, tmp_path)
    monkeypatch.setattr(registry, "_entry_points", list)
    before = dict(registry.SPECS)
    assert registry.names() == list(before) and registry.SPECS == before
    assert capsys.readouterr().err == ""


def test_broken_plugins_warn_one_line_each_and_are_skipped(broken_site, capsys):
    names = registry.names()
    assert set(PLUGIN_NAMES) <= set(names)
    assert registry.get_spec("optimal").target == "planner.optimal:OptimalPlanner"  # not replaced by "dup"
    assert "bad name" not in names
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == len(BROKEN), lines
    for line, (name, value) in zip(lines, sorted(BROKEN.items())):
        assert line.startswith(
            f"archie-sim: warning: planner plug-in entry point '{name} = {value}' "
            "(package archie-broken-plugins 0.2) skipped: "
        ), line
    by_name = dict(zip(sorted(BROKEN), lines))
    assert by_name["gone"].endswith("ModuleNotFoundError: No module named 'no_such_plugin_module_x'")
    assert by_name["text"].endswith("loads to str, not a PlannerSpec or a callable returning one")
    assert by_name["raises"].endswith("RuntimeError: this plug-in is broken")
    assert by_name["dup"].endswith("the name 'optimal' is taken by planner.optimal:OptimalPlanner")
    assert "badname" in by_name and "name: expected letters" in by_name["badname"]
    registry.names()
    assert capsys.readouterr().err == "", "the warnings are given once per process"


def test_entry_points_that_cannot_be_listed_warn(tmp_path, monkeypatch, capsys):
    _fresh_registry(monkeypatch, tmp_path)

    def broken():
        raise OSError("unreadable site-packages")

    monkeypatch.setattr(registry, "_entry_points", broken)
    assert "optimal" in registry.names()
    assert capsys.readouterr().err == (
        "archie-sim: warning: planner plug-ins (archie_sim.planners) cannot be listed: "
        "OSError: unreadable site-packages\n"
    )


# ---------------------------------------------------------------- the contract


def test_the_plugin_meets_the_contract(tiny_site, seed_scenarios):
    spec = registry.get_spec("tiny")
    planner = registry.make("tiny")
    optimal = registry.make("optimal")
    straight = 0
    problems = [s.problem() for s in seed_scenarios]
    for problem in problems:
        plan = planner.plan(problem)
        check_plan(spec, problem, plan, optimal.plan(problem))
        straight += plan.stats.get("straight", 0)
        for variant in endpoint_variants(problem):
            check_plan(spec, variant, planner.plan(variant))
    always_straight = registry.make("tiny", min_clearance=-1e9)
    collided = [p for p in problems if always_straight.plan(p).solved]
    assert len(collided) == len(problems)
    with pytest.raises(AssertionError, match="path enters disk"):
        for problem in problems:  # the checker sees the plug-in's own paths: a straight line collides
            check_plan(spec, problem, always_straight.plan(problem), optimal.plan(problem))


def test_the_contract_test_runs_over_plugins(tmp_path):
    site = install_tiny(tmp_path / "site")
    process = subprocess.run(
        [
            sys.executable,
            "-m",
            "pytest",
            str(REPO / "tests" / "test_planner_contract.py"),
            "-v",
            "-k",
            "tiny",
            "-p",
            "no:cacheprovider",
            "-o",
            "addopts=",
        ],
        check=False,
        env=_env(site),
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert process.returncode == 0, process.stdout[-3000:] + process.stderr[-2000:]
    for name in PLUGIN_NAMES:
        passed = [line for line in process.stdout.splitlines() if f"[{name}] PASSED" in line]
        assert any("test_contract_on_seed_and_random_maps" in line for line in passed), process.stdout[-2000:]
        assert len(passed) >= 4, passed  # the seed and random maps, inside start/goal, determinism, empty world


# ---------------------------------------------------------------- archie-sim plan and sweep


def test_archie_sim_plan_with_a_plugin(tmp_path, repo_root):
    site = install_broken(install_tiny(tmp_path / "site"))
    fig93 = str(repo_root / "scenarios" / "seed" / "fig93.yaml")
    process = _archie_sim(site, "plan", fig93, "--planner", "tiny", "--json")
    assert process.returncode == 0, process.stderr
    record = json.loads(process.stdout)
    assert (record["planner"], record["status"], record["collides"]) == ("tiny", "solved", False)
    assert record["stats"]["straight"] == 0 and record["ratio"] == pytest.approx(1.0)
    warnings = process.stderr.splitlines()
    assert len(warnings) == len(BROKEN) and all(w.startswith("archie-sim: warning: planner plug-in") for w in warnings)

    process = _archie_sim(site, "plan", fig93, "--planner", "tiny:min_clearance=-100", "--json")
    record = json.loads(process.stdout)
    assert (record["planner"], record["stats"]["straight"], record["collides"]) == ("tiny:min_clearance=-100", 1, True)

    process = _archie_sim(site, "plan", fig93, "--planner", "tiny-mad")
    assert process.returncode == 2
    assert process.stderr.splitlines()[-1].startswith(
        "archie-sim plan: unknown planner 'tiny-mad'; did you mean 'tiny-made'?"
    )


def test_a_sweep_row_from_a_plugin(tmp_path, repo_root):
    site = install_tiny(tmp_path / "site")
    out = tmp_path / "sweep"
    fig93 = str(repo_root / "scenarios" / "seed" / "fig93.yaml")
    process = _archie_sim(
        site,
        "sweep",
        fig93,
        "--planners",
        "tiny,optimal",
        "--no-sim",
        "--repeats",
        "1",
        "--jobs",
        "1",
        "--plots",
        "none",
        "--out",
        str(out),
    )
    assert process.returncode == 0, process.stderr[-3000:]
    with open(out / "results.csv", newline="") as handle:
        rows = {row["planner"]: row for row in csv.DictReader(handle)}
    assert set(rows) == {"tiny", "optimal"}
    tiny = rows["tiny"]
    assert (tiny["scenario"], tiny["status"], tiny["collides"]) == ("fig93", "solved", "false")
    assert float(tiny["ratio"]) == pytest.approx(1.0) and json.loads(tiny["stats"])["straight"] == 0


# ---------------------------------------------------------------- register


def test_register_validates_and_refuses_duplicates(monkeypatch):
    monkeypatch.setattr(registry, "SPECS", dict(registry.SPECS))
    spec = PlannerSpec("mine", "planner.optimal:OptimalPlanner", "test", requires=["numpy"])
    registered = registry.register(spec)
    assert registered.requires == ("numpy",) and registry.get_spec("mine") is registered
    assert registry.make("mine").plan(_empty()).solved
    with pytest.raises(PlannerError, match=r"^planner 'mine' is already registered .*replace=True"):
        registry.register(spec)
    with pytest.raises(PlannerError, match=r"^planner 'optimal' is already registered"):
        registry.register(PlannerSpec("optimal", "planner.bintree:BintreePlanner", "test"))
    other = registry.register(PlannerSpec("mine", "planner.bintree:BintreePlanner", "other"), replace=True)
    assert registry.get_spec("mine") is other
    assert "mine" in registry.names()


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"name": "my:planner"}, r"^planner spec 'my:planner': name: expected letters"),
        ({"name": ""}, r"^planner spec '': name: expected letters"),
        ({"name": 3}, r"^planner spec: name: expected letters"),
        ({"target": "planner.optimal.OptimalPlanner"}, r"target: expected 'module:Class'"),
        ({"target": "planner.optimal:"}, r"target: expected 'module:Class'"),
        ({"summary": None}, r"summary: expected text"),
        ({"requires": "ompl"}, r"requires: expected a tuple of module names"),
        ({"requires": ("ompl", "not a module")}, r"requires: expected a tuple of module names"),
        ({"safe": "yes"}, r"safe: expected true or false"),
        ({"deterministic": 1}, r"deterministic: expected true or false"),
    ],
)
def test_register_rejects_a_bad_spec(monkeypatch, changes, message):
    monkeypatch.setattr(registry, "SPECS", dict(registry.SPECS))
    fields = {"name": "mine", "target": "planner.optimal:OptimalPlanner", "summary": "test", **changes}
    with pytest.raises(PlannerError, match=message):
        registry.register(PlannerSpec(**fields))
    assert "mine" not in registry.SPECS


def test_register_rejects_what_is_not_a_spec(monkeypatch):
    monkeypatch.setattr(registry, "SPECS", dict(registry.SPECS))
    with pytest.raises(PlannerError, match=r"^a planner spec must be a PlannerSpec, got dict"):
        registry.register({"name": "mine", "target": "planner.optimal:OptimalPlanner"})


def _empty():
    from planner.problem import Problem

    return Problem([0, 0], [3, 4], np.zeros((0, 2)), [])


def test_a_registered_planner_runs_in_a_sweep(monkeypatch, repo_root, tmp_path):
    from archie_sim.api import sweep

    monkeypatch.setattr(registry, "SPECS", dict(registry.SPECS))
    registry.register(
        PlannerSpec("mine-straight", "planner.testing:StraightPlanner", "test", safe=False, complete=False)
    )
    frame = sweep(
        repo_root / "scenarios" / "seed" / "fig93.yaml",
        planners="mine-straight",
        out=tmp_path / "sweep",
        repeats=1,
        jobs=1,
        progress=False,
    )  # a spawned worker
    assert list(zip(frame.planner, frame.status, frame.collides)) == [("mine-straight", "solved", True)]
