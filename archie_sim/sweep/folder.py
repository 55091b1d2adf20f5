"""The layout of a sweep's output folder, and reading/writing its side files.

::

    DIR/results.csv                      one row per scenario x planner (the contract)
    DIR/meta.json                        provenance
    DIR/paths.jsonl                      one JSON object per line: the scenario itself
                                         ("kind": "scenario"), its optimum and difficulty
                                         ("reference") and every planner's waypoints ("path")
    DIR/trajectories/<scenario>__<planner>.csv   executed trajectory: t (s), x, y (m), yaw (rad),
                                         one sample per 0.02 s
    DIR/summary.csv, DIR/plots/*.png, DIR/index.html   the report

Every file is appended to and flushed as results arrive; readers skip a truncated last line,
so an interrupted sweep leaves readable files.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Iterator

import numpy as np

from archie_sim.names import safe_name
from archie_sim.scenario import Scenario, scenario_from_dict


@dataclass(frozen=True)
class SweepDir:
    root: Path

    def __post_init__(self) -> None:
        object.__setattr__(self, "root", Path(self.root))

    results = property(lambda self: self.root / "results.csv")
    meta = property(lambda self: self.root / "meta.json")
    paths = property(lambda self: self.root / "paths.jsonl")
    trajectories = property(lambda self: self.root / "trajectories")
    plots = property(lambda self: self.root / "plots")
    summary = property(lambda self: self.root / "summary.csv")
    index = property(lambda self: self.root / "index.html")

    def trajectory_file(self, scenario: str, planner: str) -> Path:
        return self.trajectories / f"{safe_name(scenario)}__{safe_name(planner)}.csv"

    def scenario_plot(self, scenario: str) -> Path:
        return self.plots / f"scenario-{safe_name(scenario)}.png"


def append_jsonl(path: Path, records: Iterable[dict]) -> None:
    with open(path, "a") as handle:
        for record in records:
            handle.write(json.dumps(record, separators=(",", ":")) + "\n")
        handle.flush()


def read_jsonl(path: Path) -> Iterator[dict]:
    """Every complete JSON line (a truncated or broken line is skipped)."""
    if not Path(path).exists():
        return
    with open(path) as handle:
        for line in handle:
            if not line.endswith("\n"):
                return
            try:
                yield json.loads(line)
            except json.JSONDecodeError:
                continue


def copy_clean_jsonl(path: Path) -> None:
    """Rewrite the file in place keeping only its complete, valid JSON lines (verbatim),
    streamed (used to drop a truncated line before resuming). A missing file is created."""
    path = Path(path)
    if not path.exists():
        path.write_text("")
        return
    tmp = Path(str(path) + ".tmp")
    with open(path, "rb") as source, open(tmp, "wb") as out:
        for line in source:
            if not line.endswith(b"\n"):
                break
            try:
                json.loads(line)
            except ValueError:
                continue
            out.write(line)
    os.replace(tmp, path)


def rewrite_jsonl(path: Path, records: Iterable[dict]) -> None:
    """Replace the file atomically (used to drop a truncated line before resuming)."""
    tmp = Path(str(path) + ".tmp")
    with open(tmp, "w") as handle:
        for record in records:
            handle.write(json.dumps(record, separators=(",", ":")) + "\n")
    os.replace(tmp, path)


TRAJECTORY_DT = 0.02  # seconds between stored trajectory samples (the first and last are kept)


def decimate(trajectory, min_dt: float = TRAJECTORY_DT) -> np.ndarray:
    """Keep samples at least `min_dt` seconds apart (by the t column), plus the last one."""
    array = np.asarray(trajectory, dtype=float).reshape(-1, 4)
    if len(array) <= 2 or min_dt <= 0:
        return array
    keep = [0]
    for i in range(1, len(array)):
        if array[i, 0] - array[keep[-1], 0] >= min_dt - 1e-12:
            keep.append(i)
    if keep[-1] != len(array) - 1:
        keep.append(len(array) - 1)
    return array[keep]


def write_trajectory(path: Path, trajectory, min_dt: float = TRAJECTORY_DT) -> None:
    """A (T, 4) array of t (s), x, y (m), yaw (rad) as CSV with a header, thinned to one
    sample per `min_dt` seconds (every sample when `min_dt` is 0)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    array = decimate(trajectory, min_dt)
    np.savetxt(path, array, fmt="%.5f", delimiter=",", header="t,x,y,yaw", comments="")


def read_trajectory(path: Path) -> np.ndarray:
    return np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2).reshape(-1, 4)


@dataclass
class Artifacts:
    """What a report needs besides results.csv, read back from paths.jsonl: the drawn
    scenarios' geometry, optimum and paths, and every scenario's margin (metres)."""

    scenarios: dict[str, Scenario] = field(default_factory=dict)
    references: dict[str, dict] = field(default_factory=dict)  # scenario -> {status, length, waypoints}
    paths: dict[str, dict[str, list]] = field(default_factory=dict)  # scenario -> planner -> waypoints
    margins: dict[str, float] = field(default_factory=dict)  # scenario -> robot margin (m)


def _collect(found: Artifacts, record: dict) -> None:
    kind = record.get("kind")
    name = record.get("scenario", "")
    if kind == "scenario":
        found.scenarios[name] = scenario_from_dict(record["data"], record.get("file") or name)
    elif kind == "reference":
        found.references[name] = record
    elif kind == "path":
        found.paths.setdefault(name, {})[record.get("planner", "")] = record.get("waypoints") or []


def read_artifacts(sweep: SweepDir) -> Artifacts:
    """Everything in paths.jsonl at once (small sweeps; the report uses `ArtifactIndex`)."""
    found = Artifacts()
    for record in read_jsonl(sweep.paths):
        _collect(found, record)
    for name, scenario in found.scenarios.items():
        found.margins[name] = scenario.margin
    return found


class ArtifactIndex:
    """paths.jsonl read in one streamed pass that keeps, per scenario, only its margin and
    the byte offsets of its lines; `artifacts(name)` then reads that scenario's lines back
    (its geometry, optimum and paths). With `wanted`, offsets are kept for those scenarios
    only. Memory: a float per scenario and a few integers per wanted one, whatever the size
    of the file."""

    def __init__(self, sweep: SweepDir, wanted=None):
        self.path = Path(sweep.paths)
        self.margins: dict[str, float] = {}
        self._offsets: dict[str, list[int]] = {}
        if not self.path.exists():
            return
        with open(self.path, "rb") as handle:
            offset = 0
            for line in handle:
                start, offset = offset, offset + len(line)
                if not line.endswith(b"\n"):
                    break
                try:
                    record = json.loads(line)
                except ValueError:
                    continue
                name = record.get("scenario", "")
                if wanted is None or name in wanted:
                    self._offsets.setdefault(name, []).append(start)
                if record.get("kind") == "scenario":
                    margin = (record.get("data") or {}).get("robot", {}).get("margin")
                    if isinstance(margin, (int, float)):
                        self.margins[name] = float(margin)

    def __contains__(self, name: str) -> bool:
        return name in self._offsets

    def artifacts(self, name: str) -> Artifacts:
        """The `Artifacts` of one scenario (empty where paths.jsonl has nothing on it)."""
        found = Artifacts()
        with open(self.path, "rb") as handle:
            for offset in self._offsets.get(name, ()):
                handle.seek(offset)
                _collect(found, json.loads(handle.readline()))
        if name in found.scenarios:
            found.margins[name] = found.scenarios[name].margin
        return found
