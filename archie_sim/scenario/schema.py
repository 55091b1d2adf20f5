"""Scenario files (YAML, schema 1, and schema 2 which may also name a ROS map): loaded and
validated here, and nowhere else (the map block: `archie_sim.scenario.map_ref`).

A scenario holds *physical* obstacles (cylinders ``[x, y, r]``, metres) and the robot's
size; `Scenario.world()` inflates them into planning disks
``R = r + hip_length / 2 + margin``. Every defect of a file raises `ScenarioError` with one
line of the form ``FILE: FIELD: what is wrong``.
"""

from __future__ import annotations

import difflib
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from archie_sim.errors import ScenarioError
from archie_sim.scenario.map_ref import MapRef, check_inside, map_from_dict
from planner.problem import Problem, Query, World

SCHEMA = 1
SCHEMA_MAP = 2  # schema 2: schema 1 plus an optional `map` block
SCHEMAS = (SCHEMA, SCHEMA_MAP)
DEFAULT_HIP_LENGTH = 0.3
DEFAULT_MARGIN = 0.05
NAME_PATTERN = re.compile(r"^[A-Za-z0-9_-]+$")
TOP_KEYS = ("schema", "name", "description", "start", "goal", "robot", "obstacles", "map")
REQUIRED_KEYS = ("name", "start", "goal", "obstacles")
ROBOT_KEYS = ("hip_length", "margin")
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml when available: ~10x faster


@dataclass(frozen=True)
class Scenario:
    """One validated scenario. Points are ``(x, y)`` tuples in metres; obstacles are
    ``(x, y, r)`` tuples with the physical radius r."""

    name: str
    start: tuple[float, float]
    goal: tuple[float, float]
    obstacles: tuple[tuple[float, float, float], ...] = ()
    description: str = ""
    hip_length: float = DEFAULT_HIP_LENGTH
    margin: float = DEFAULT_MARGIN
    file: str = field(default="", compare=False)
    map: MapRef | None = None

    @property
    def footprint_radius(self) -> float:
        """Radius of the robot's footprint disk: half the hip length (metres)."""
        return self.hip_length / 2.0

    @property
    def inflation(self) -> float:
        """What is added to every physical radius to get the planning radius (metres)."""
        return self.hip_length / 2.0 + self.margin

    @property
    def n_obstacles(self) -> int:
        return len(self.obstacles)

    def world(self) -> World:
        """The planning world: the inflated planning disks (one shared `World` per distinct
        set of disks in a process, see `planner.problem.World.of`)."""
        disks = np.array(self.obstacles, dtype=float).reshape(-1, 3)
        disks[:, 2] += self.inflation
        return World.from_disks(disks)

    def query(self) -> Query:
        """The planning query: start and goal."""
        return Query(self.start, self.goal)

    def problem(self) -> Problem:
        """The planning problem: the query on the world."""
        return Problem(world=self.world(), query=self.query())

    def to_dict(self) -> dict:
        """The file form (schema 1, or 2 with a map), ready for `yaml.safe_dump`."""
        data = {"schema": SCHEMA if self.map is None else SCHEMA_MAP, "name": self.name}
        if self.description:
            data["description"] = self.description
        data["start"] = [float(v) for v in self.start]
        data["goal"] = [float(v) for v in self.goal]
        data["robot"] = {"hip_length": float(self.hip_length), "margin": float(self.margin)}
        if self.map is not None:
            data["map"] = self.map.to_dict()
        data["obstacles"] = [[float(v) for v in ob] for ob in self.obstacles]
        return data

    def to_yaml(self) -> str:
        return dump_yaml(self.to_dict())


def dump_yaml(data: dict) -> str:
    """Scenario-style YAML: block mapping, each point or obstacle on one line."""

    class _Dumper(yaml.SafeDumper):
        pass

    def _flow_list(dumper, value):
        flow = all(not isinstance(v, (list, dict)) for v in value)
        return dumper.represent_sequence("tag:yaml.org,2002:seq", value, flow_style=flow)

    _Dumper.add_representer(list, _flow_list)
    return yaml.dump(data, Dumper=_Dumper, sort_keys=False, default_flow_style=False, width=200)


def save_scenario(scenario: Scenario, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(scenario.to_yaml())
    return path


def _fail(source: str, where: str, what: str):
    raise ScenarioError(f"{source}: {where}: {what}")


def _unknown_keys(source: str, where: str, keys, allowed) -> None:
    for key in keys:
        if key not in allowed:
            close = difflib.get_close_matches(str(key), allowed, n=1)
            hint = f"; did you mean '{close[0]}'?" if close else f" (allowed: {', '.join(allowed)})"
            _fail(source, f"{where}{key}", f"unknown key{hint}")


def _number(source: str, where: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        _fail(source, where, f"expected a number, got {type(value).__name__} {value!r}")
    if not math.isfinite(value):
        _fail(source, where, f"must be finite, got {value!r}")
    return float(value)


def _vector(source: str, where: str, value, length: int) -> tuple[float, ...]:
    if not isinstance(value, (list, tuple)) or len(value) != length:
        shape = "[x, y]" if length == 2 else "[x, y, r]"
        _fail(source, where, f"expected a list {shape} of {length} numbers, got {value!r}")
    return tuple(_number(source, f"{where}[{i}]", v) for i, v in enumerate(value))


def scenario_from_dict(data, source: str = "<scenario>") -> Scenario:
    """Validate a parsed YAML document; `source` names it in error messages."""
    if not isinstance(data, dict):
        _fail(source, "(top level)", f"expected a mapping of keys, got {type(data).__name__}")
    _unknown_keys(source, "", data, TOP_KEYS)
    for key in REQUIRED_KEYS:
        if key not in data:
            _fail(source, key, "missing required key")
    schema = data.get("schema", SCHEMA)
    if schema not in SCHEMAS or isinstance(schema, bool):
        _fail(source, "schema", f"unsupported schema {schema!r} (this archie-sim reads schemas 1 and 2)")
    if "map" in data and schema != SCHEMA_MAP:
        _fail(source, "map", "a map needs 'schema: 2'")
    name = data["name"]
    if not isinstance(name, str) or not NAME_PATTERN.match(name):
        _fail(source, "name", f"expected letters, digits, '-' or '_', got {name!r}")
    description = data.get("description", "")
    if description is None:
        description = ""
    if not isinstance(description, str):
        _fail(source, "description", f"expected text, got {type(description).__name__}")
    start = _vector(source, "start", data["start"], 2)
    goal = _vector(source, "goal", data["goal"], 2)
    robot = data.get("robot") or {}
    if not isinstance(robot, dict):
        _fail(source, "robot", f"expected a mapping with {', '.join(ROBOT_KEYS)}, got {robot!r}")
    _unknown_keys(source, "robot.", robot, ROBOT_KEYS)
    hip_length = _number(source, "robot.hip_length", robot.get("hip_length", DEFAULT_HIP_LENGTH))
    margin = _number(source, "robot.margin", robot.get("margin", DEFAULT_MARGIN))
    if hip_length < 0:
        _fail(source, "robot.hip_length", f"must not be negative, got {hip_length!r}")
    if margin < 0:
        _fail(source, "robot.margin", f"must not be negative, got {margin!r}")
    raw_obstacles = data["obstacles"]
    if raw_obstacles is None:
        raw_obstacles = []
    if not isinstance(raw_obstacles, list):
        _fail(source, "obstacles", f"expected a list of [x, y, r], got {raw_obstacles!r}")
    obstacles = []
    for i, raw in enumerate(raw_obstacles):
        x, y, r = _vector(source, f"obstacles[{i}]", raw, 3)
        if r < 0:
            _fail(source, f"obstacles[{i}][2]", f"radius must not be negative, got {r!r}")
        obstacles.append((x, y, r))
    map_ref = None
    if "map" in data:
        map_ref = map_from_dict(source, data["map"])
        check_inside(source, map_ref, {"start": start, "goal": goal})
    return Scenario(
        name=name,
        start=start,
        goal=goal,
        obstacles=tuple(obstacles),
        description=description,
        hip_length=hip_length,
        margin=margin,
        file=source,
        map=map_ref,
    )


def parse_scenario(text: str, source: str = "<scenario>") -> Scenario:
    """Parse and validate YAML text (e.g. a file's content carried to another machine)."""
    try:
        try:
            data = yaml.load(text, Loader=_LOADER)
        except yaml.YAMLError:
            data = yaml.safe_load(text)  # the pure-Python parser words errors best
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else "(file)"
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        _fail(source, where, f"not valid YAML: {problem}")
    return scenario_from_dict(data, source)


def load_scenario(path) -> Scenario:
    """Read and validate one scenario file."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        _fail(str(path), "(file)", "no such file")
    except IsADirectoryError:
        _fail(str(path), "(file)", "is a folder, not a scenario file")
    except (OSError, UnicodeDecodeError) as exc:
        _fail(str(path), "(file)", f"cannot be read: {exc}")
    return parse_scenario(text, str(path))


def scenario_paths(paths) -> list[Path]:
    """Expand files and folders (``*.yaml`` / ``*.yml`` inside, sorted, recursively) into a
    list of files; a path that does not exist is an error."""
    found: list[Path] = []
    for raw in paths:
        path = Path(raw)
        if path.is_dir():
            found.extend(sorted(p for p in path.rglob("*") if p.suffix in (".yaml", ".yml") and p.is_file()))
        elif path.exists():
            found.append(path)
        else:
            _fail(str(path), "(file)", "no such file or folder")
    return found


def load_scenarios(paths) -> list[Scenario]:
    """Load every scenario under `paths`; names must be unique."""
    scenarios = [load_scenario(p) for p in scenario_paths(paths)]
    seen: dict[str, str] = {}
    for scenario in scenarios:
        if scenario.name in seen:
            _fail(scenario.file, "name", f"'{scenario.name}' is also the name of {seen[scenario.name]}")
        seen[scenario.name] = scenario.file
    return scenarios
