"""The ``map`` block of a schema-2 scenario file: ``map: {file: PATH, unknown: occupied|free}``.

PATH names a ROS ``map_server`` YAML file, relative to the scenario file's folder (or
absolute); ``unknown`` (default ``occupied``) says how the map's unknown cells count. The
map is read and checked with `archie_sim.scenario.ros_map`; a map read once in a process is
kept (keyed by its resolved path, size and modification time) so many scenarios on one map
read it once. Every defect raises `ScenarioError` with one line ``FILE: FIELD: what``.

A process that does not have the map's files (a Dask worker on another machine) can be
handed the map instead: `provide(path, ros_map)` makes the map at `path` (as the scenario
resolves it) that `RosMap` in this process, before the scenario is read; `map_digest` is a
map's content hash (what a sweep shares once per worker, `archie_sim.sweep.worker`).
`map_loads` counts, per process, the map files read and the distinct maps provided.
"""

from __future__ import annotations

import functools
import hashlib
import os
import threading
import weakref
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

from archie_sim.errors import ScenarioError
from archie_sim.scenario.reader import line
from archie_sim.scenario.ros_map import UNKNOWN_AS, RosMap, load_ros_map

MAP_KEYS = ("file", "unknown")
PROVIDED_MAPS = 8  # maps provided to a process that it keeps (least recently provided first out)

_provided: OrderedDict[str, RosMap] = OrderedDict()  # normalised path -> map
_lock = threading.Lock()
_loads = {"read": 0, "provided": 0}
_digests: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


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


def provide(path, ros_map: RosMap) -> None:
    """Make `ros_map` the map of the map file `path` in this process (see the module); a map
    already provided for `path` is replaced, and counted only when it is another object."""
    key = os.path.normpath(str(path))
    with _lock:
        if _provided.get(key) is not ros_map:
            _loads["provided"] += 1
        _provided[key] = ros_map
        _provided.move_to_end(key)
        while len(_provided) > PROVIDED_MAPS:
            _provided.popitem(last=False)


def provided_map(path) -> RosMap | None:
    """The map provided for `path` in this process, or None."""
    with _lock:
        return _provided.get(os.path.normpath(str(path)))


def map_loads() -> dict:
    """This process's counts: ``read`` map files read (`load_ros_map` calls of the cache) and
    ``provided`` distinct maps handed over with `provide`."""
    with _lock:
        return dict(_loads)


def map_digest(ros_map: RosMap) -> str:
    """A content hash (hex) of a map's cells, resolution and origin (computed once per map
    object)."""
    with _lock:
        digest = _digests.get(ros_map)
    if digest is None:
        h = hashlib.sha256()
        h.update(repr((ros_map.shape, float(ros_map.resolution), tuple(map(float, ros_map.origin)))).encode())
        h.update(memoryview(ros_map.occupancy.tobytes()))
        digest = h.hexdigest()
        with _lock:
            _digests[ros_map] = digest
    return digest


def cached_map(path) -> RosMap:
    """The map provided for `path` (`provide`), else `load_ros_map` with a per-process cache
    keyed by the resolved path, size and mtime."""
    given = provided_map(path)
    if given is not None:
        return given
    resolved = Path(path).resolve()
    try:
        stat = resolved.stat()
        key = (str(resolved), stat.st_size, stat.st_mtime_ns)
    except OSError:
        return load_ros_map(path)  # reports the missing file in its own words
    return _cached(key, str(path))


@functools.lru_cache(maxsize=8)
def _cached(key, path: str) -> RosMap:
    with _lock:
        _loads["read"] += 1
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
    if provided_map(path) is None and not path.is_file():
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
