"""The ``map`` block of a schema-2 scenario file: ``map: {file: PATH, unknown: occupied|free}``.

PATH names a ROS ``map_server`` YAML file, relative to the scenario file's folder (or
absolute); ``unknown`` (default ``occupied``) says how the map's unknown cells count. The
map is read and checked with `archie_sim.scenario.ros_map`; a map read once in a process is
kept (keyed by its resolved path, size and modification time) so many scenarios on one map
read it once. Every defect raises `ScenarioError` with one line ``FILE: FIELD: what``.
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass
from pathlib import Path

from archie_sim.errors import ScenarioError
from archie_sim.scenario.reader import line
from archie_sim.scenario.ros_map import UNKNOWN_AS, RosMap, load_ros_map

MAP_KEYS = ("file", "unknown")


@dataclass(frozen=True)
class MapRef:
    """A scenario's map: `file` as written in the scenario (for writing it back), `path` the
    resolved map YAML file, `unknown` how unknown cells count (``occupied`` or ``free``)."""

    file: str
    path: str
    unknown: str = "occupied"

    def load(self) -> RosMap:
        """The map (read once per process and file version)."""
        return cached_map(self.path)

    def to_dict(self) -> dict:
        return {"file": self.file, "unknown": self.unknown}


def cached_map(path) -> RosMap:
    """`load_ros_map` with a per-process cache keyed by the resolved path, size and mtime."""
    resolved = Path(path).resolve()
    try:
        stat = resolved.stat()
        key = (str(resolved), stat.st_size, stat.st_mtime_ns)
    except OSError:
        return load_ros_map(path)  # reports the missing file in its own words
    return _cached(key, str(path))


@functools.lru_cache(maxsize=8)
def _cached(key, path: str) -> RosMap:
    return load_ros_map(path)


def _fail(source: str, where: str, what: str):
    raise ScenarioError(line(source, where, what))


def map_from_dict(source: str, raw) -> MapRef:
    """Validate a scenario's ``map`` block (`source` names the scenario file: relative map
    paths start from its folder) and read the map it names."""
    if not isinstance(raw, dict):
        _fail(source, "map", f"expected a mapping {{file: PATH, unknown: occupied|free}}, got {raw!r}")
    for key in raw:
        if key not in MAP_KEYS:
            _fail(source, f"map.{key}", f"unknown key (allowed: {', '.join(MAP_KEYS)})")
    if "file" not in raw:
        _fail(source, "map.file", "missing required key")
    file = raw["file"]
    if not isinstance(file, str) or not file.strip():
        _fail(source, "map.file", f"expected the path of a ROS map YAML file, got {file!r}")
    unknown = raw.get("unknown", "occupied")
    if unknown not in UNKNOWN_AS:
        _fail(source, "map.unknown", f"expected occupied or free, got {unknown!r}")
    path = Path(file)
    if not path.is_absolute():
        base = Path(source).parent if not source.startswith("<") else Path(".")
        path = base / path
    if not path.is_file():
        _fail(source, "map.file", f"{file}: no such map file (looked for {os.path.normpath(path)})")
    try:
        cached_map(path)
    except ScenarioError as exc:
        _fail(source, "map.file", str(exc))
    return MapRef(file=file, path=str(path), unknown=unknown)


def check_inside(source: str, ref: MapRef, points: dict) -> None:
    """Each named point ``{field: (x, y)}`` must lie inside the map's extent."""
    m = ref.load()
    xmin, ymin, xmax, ymax = m.extent
    for where, (x, y) in points.items():
        if not m.contains(x, y):
            _fail(
                source,
                where,
                f"({x:g}, {y:g}) lies outside the map's extent [{xmin:g}, {xmax:g}] x [{ymin:g}, {ymax:g}]",
            )
