"""Scenario files (YAML, schema 1, and schema 2 which may also name a ROS map): loaded and
validated here, and nowhere else (the map block: `archie_sim.scenario.map_ref`).

A scenario holds *physical* obstacles (cylinders ``[x, y, r]``, metres) and the robot's
size; `Scenario.world()` inflates them into planning disks
``R = r + hip_length / 2 + margin``. Every defect of a file raises `ScenarioError` with one
line of the form ``FILE: FIELD: what is wrong`` per problem (`ScenarioError.problems`: every
problem of a document, at most `MAX_PROBLEMS` and a count of the rest). Reading and YAML
parsing (bounded, no aliases) live in `archie_sim.scenario.reader`.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import yaml

from archie_sim.errors import ScenarioError, SimError, suggest
from archie_sim.names import safe_name
from archie_sim.scenario.map_ref import MapRef, check_inside, map_from_dict
from archie_sim.scenario.reader import (  # noqa: F401 - MAX_FILE_BYTES, loaders: part of this module's surface
    MAX_FILE_BYTES,
    FastLoader,
    WordyLoader,
    clip,
    finite_number,
    folder_files,
    line,
    load_yaml,
    read_scenario_file,
    show,
)
from planner.problem import Problem, Query, World

if TYPE_CHECKING:
    from archie_sim.sim.sensor import Sensing

SCHEMA = 1
SCHEMA_MAP = 2  # schema 2: schema 1 plus an optional `map` block
SCHEMAS = (SCHEMA, SCHEMA_MAP)
DEFAULT_HIP_LENGTH = 0.3
DEFAULT_MARGIN = 0.05
NAME_PATTERN = re.compile(r"[A-Za-z0-9_-]+")  # the whole name: NAME_PATTERN.fullmatch
NAME_MAX = 100
MAX_PROBLEMS = 20
TOP_KEYS = ("schema", "name", "description", "start", "goal", "robot", "obstacles", "map", "sensing")
REQUIRED_KEYS = ("name", "start", "goal", "obstacles")
ROBOT_KEYS = ("hip_length", "margin")
MAX_LENGTH_M = 1e12
"""Largest magnitude (metres) of any number in a file (coordinates, radii, hip_length,
margin) and of a planning radius once inflated: squares of differences stay far from the
float range (a clearance computed from overflowed squares would be NaN)."""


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
    sensing: Sensing | None = None  # the file's `sensing:` block: how a closed-loop run senses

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
        if self.sensing is not None:
            data["sensing"] = self.sensing.to_dict()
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
    raise ScenarioError(line(source, where, what))


class _Problems:
    """The problems of one document, in the order found: `check` runs one check that raises
    `ScenarioError` and keeps its lines (the first `MAX_PROBLEMS`, and a count of the rest)."""

    def __init__(self, source: str):
        self.source = source
        self.lines: list[str] = []
        self.more = 0

    def add(self, text: str) -> None:
        if len(self.lines) < MAX_PROBLEMS:
            self.lines.append(text)
        else:
            self.more += 1

    def fail(self, where: str, what: str) -> None:
        self.add(line(self.source, where, what))

    def check(self, test, *args):
        """``test(*args)``, or None when it raised (its problems kept)."""
        try:
            return test(*args)
        except ScenarioError as exc:
            for text in exc.problems:
                self.add(text)
            return None

    def raise_any(self) -> None:
        if self.lines:
            lines = list(self.lines)
            if self.more:
                lines.append(line(self.source, "(file)", f"{self.more} more problems not shown"))
            raise ScenarioError(lines[0], lines)


def _unknown_keys(found: _Problems, where: str, keys, allowed) -> None:
    for key in keys:
        if key not in allowed:
            hint = suggest(key, allowed, f" (allowed: {', '.join(allowed)})")
            label = key if isinstance(key, str) and NAME_PATTERN.fullmatch(key) else show(key)
            found.fail(f"{where}{clip(label)}", f"unknown key{hint}")


def _number(source: str, where: str, value) -> float:
    number, problem = finite_number(value)
    if problem:
        _fail(source, where, problem)
    if abs(number) > MAX_LENGTH_M:
        _fail(source, where, f"must be within +-{MAX_LENGTH_M:g} m, got {number!r}")
    return number


def _vector(source: str, where: str, value, length: int) -> tuple[float, ...]:
    if not isinstance(value, (list, tuple)) or len(value) != length:
        shape = "[x, y]" if length == 2 else "[x, y, r]"
        _fail(source, where, f"expected a list {shape} of {length} numbers, got {show(value)}")
    found = _Problems(source)
    numbers = tuple(found.check(_number, source, f"{where}[{i}]", v) for i, v in enumerate(value))
    found.raise_any()
    return numbers  # type: ignore[return-value]


def _name(source: str, name) -> str:
    if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name):
        _fail(source, "name", f"expected letters, digits, '-' or '_', got {show(name)}")
    if len(name) > NAME_MAX:
        _fail(source, "name", f"longer than {NAME_MAX} characters ({len(name)})")
    return name


def _description(source: str, description) -> str:
    if description is None:
        return ""
    if not isinstance(description, str):
        _fail(source, "description", f"expected text, got {type(description).__name__}")
    return description


def _robot(found: _Problems, robot) -> tuple[float | None, float | None]:
    """(hip_length, margin), None for each that is wrong."""
    source = found.source
    robot = robot or {}
    if not isinstance(robot, dict):
        found.fail("robot", f"expected a mapping with {', '.join(ROBOT_KEYS)}, got {show(robot)}")
        return None, None
    _unknown_keys(found, "robot.", robot, ROBOT_KEYS)
    values = []
    for key, default in (("hip_length", DEFAULT_HIP_LENGTH), ("margin", DEFAULT_MARGIN)):
        value = found.check(_number, source, f"robot.{key}", robot.get(key, default))
        if value is not None and value < 0:
            found.fail(f"robot.{key}", f"must not be negative, got {value!r}")
            value = None
        values.append(value)
    return values[0], values[1]


def _obstacle(source: str, i: int, raw) -> tuple[float, float, float]:
    x, y, r = _vector(source, f"obstacles[{i}]", raw, 3)
    if r < 0:
        _fail(source, f"obstacles[{i}][2]", f"radius must not be negative, got {r!r}")
    return x, y, r


def _obstacles(found: _Problems, raw_obstacles) -> list | None:
    """The obstacles, None for each that is wrong; None if the list itself is."""
    if raw_obstacles is None:
        return []
    if not isinstance(raw_obstacles, list):
        found.fail("obstacles", f"expected a list of [x, y, r], got {show(raw_obstacles)}")
        return None
    return [found.check(_obstacle, found.source, i, raw) for i, raw in enumerate(raw_obstacles)]


def _check_inflation(found: _Problems, hip_length: float, margin: float, obstacles) -> None:
    """Planning radii ``r + hip_length / 2 + margin`` must stay finite and within
    `MAX_LENGTH_M`."""
    inflation = hip_length / 2.0 + margin
    if not math.isfinite(inflation):
        found.fail("robot", "hip_length / 2 + margin overflows")
    for i, obstacle in enumerate(obstacles):
        if obstacle is not None and not math.isfinite(obstacle[2] + inflation):
            what = f"planning radius r + hip_length / 2 + margin overflows, got {obstacle[2]!r}"
            found.fail(f"obstacles[{i}][2]", what)
        elif obstacle is not None and obstacle[2] + inflation > MAX_LENGTH_M:
            planning = obstacle[2] + inflation
            found.fail(
                f"obstacles[{i}][2]",
                f"planning radius r + hip_length / 2 + margin = {planning!r} m exceeds {MAX_LENGTH_M:g} m",
            )


def scenario_from_dict(data, source: str = "<scenario>") -> Scenario:
    """Validate a parsed YAML document; `source` names it in error messages. The
    `ScenarioError` raised holds every problem found (`problems`); its message is the first."""
    if not isinstance(data, dict):
        got = "nothing (an empty document)" if data is None else type(data).__name__
        _fail(source, "(top level)", f"expected a mapping of keys, got {got}")
    found = _Problems(source)
    _unknown_keys(found, "", data, TOP_KEYS)
    for key in REQUIRED_KEYS:
        if key not in data:
            found.fail(key, "missing required key")
    schema = data.get("schema", SCHEMA)
    if schema not in SCHEMAS or isinstance(schema, bool):
        found.fail("schema", f"unsupported schema {show(schema)} (this archie-sim reads schemas 1 and 2)")
    elif "map" in data and schema != SCHEMA_MAP:
        found.fail("map", "a map needs 'schema: 2'")
    name = found.check(_name, source, data["name"]) if "name" in data else None
    description = found.check(_description, source, data.get("description", ""))
    start = found.check(_vector, source, "start", data["start"], 2) if "start" in data else None
    goal = found.check(_vector, source, "goal", data["goal"], 2) if "goal" in data else None
    hip_length, margin = _robot(found, data.get("robot"))
    obstacles = _obstacles(found, data["obstacles"]) if "obstacles" in data else None
    if hip_length is not None and margin is not None and obstacles is not None:
        _check_inflation(found, hip_length, margin, obstacles)
    map_ref = None
    if "map" in data and schema == SCHEMA_MAP:
        map_ref = found.check(map_from_dict, source, data["map"])
        if map_ref is not None and start is not None and goal is not None:
            found.check(check_inside, source, map_ref, {"start": start, "goal": goal})
    sensing = _sensing(found, data["sensing"]) if "sensing" in data else None
    found.raise_any()
    return Scenario(
        name=name,  # type: ignore[arg-type]
        start=start,  # type: ignore[arg-type]
        goal=goal,  # type: ignore[arg-type]
        obstacles=tuple(obstacles),  # type: ignore[arg-type]
        description=description,  # type: ignore[arg-type]
        hip_length=hip_length,  # type: ignore[arg-type]
        margin=margin,  # type: ignore[arg-type]
        file=source,
        map=map_ref,
        sensing=sensing,
    )


def _sensing(found: _Problems, block) -> Sensing | None:
    """The ``sensing:`` block: the sensor's keys, ``known`` and ``on_failure``; one problem per
    bad key."""
    from archie_sim.sim.sensor import SENSOR_KEYS, sensing_from_dict

    allowed = (*SENSOR_KEYS, "known", "on_failure")
    if not isinstance(block, dict):
        found.fail("sensing", f"expected a mapping of {', '.join(allowed)}, got {show(block)}")
        return None
    _unknown_keys(found, "sensing.", block, allowed)
    good = {}
    for key, value in block.items():
        if key not in allowed:
            continue
        try:
            sensing_from_dict({key: value})
        except SimError as exc:
            where, _, what = str(exc).removeprefix("sensor: ").partition(": ")
            found.fail(f"sensing.{where}", what)
            continue
        good[key] = value
    if len(good) != len(block):
        return None
    return sensing_from_dict(good)


def parse_scenario(text: str, source: str = "<scenario>") -> Scenario:
    """Parse and validate YAML text (e.g. a file's content carried to another machine)."""
    return scenario_from_dict(load_yaml(text, source), source)


def load_scenario(path) -> Scenario:
    """Read and validate one scenario file (a regular file of at most 64 MB)."""
    return parse_scenario(read_scenario_file(path), str(path))


def scenario_paths(paths) -> list[Path]:
    """Expand files and folders (``*.yaml`` / ``*.yml`` inside, sorted, recursively) into a
    list of files; a path that does not exist, or a folder that cannot be read or holds no
    scenario file, is an error."""
    found: list[Path] = []
    for raw in paths:
        path = Path(raw)
        if path.is_dir():
            found.extend(folder_files(path))
        elif path.exists() or path.is_symlink():
            found.append(path)
        else:
            _fail(str(path), "(file)", "no such file or folder")
    return found


class ScenarioNames:
    """The scenario names met so far, keyed by the file names they write in a sweep folder
    (`safe_name`): ``dup`` and ``_dup_`` write the same plot, so they clash. The one
    duplicate-name check of `load_scenarios`, the sweep's catalogue and ``validate``."""

    def __init__(self) -> None:
        self._by_key: dict[str, tuple[str, str]] = {}

    def add(self, name: str, file: str) -> None:
        """Record `name` of `file`; `ScenarioError` (naming both files) if it clashes."""
        key = safe_name(name)
        if key in self._by_key:
            other, other_file = self._by_key[key]
            if other == name:
                _fail(file, "name", f"'{name}' is also the name of {other_file}")
            _fail(file, "name", f"'{name}' writes the same files as '{other}' of {other_file}")
        self._by_key[key] = (name, file)


def load_scenarios(paths) -> list[Scenario]:
    """Load every scenario under `paths`; names must be unique (`ScenarioNames`)."""
    scenarios = [load_scenario(p) for p in scenario_paths(paths)]
    names = ScenarioNames()
    for scenario in scenarios:
        names.add(scenario.name, scenario.file)
    return scenarios
