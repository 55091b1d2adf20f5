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
    DIR/runs.html, DIR/scenarios/<scenario>.html, .json   the report's run table and scenario
                                         pages (`archie_sim.report.html`)
    DIR/report.html                      the report in one file (``--single-file``)
    DIR/difficulty.csv                   the report's difficulty strata

Every file is appended to and flushed as results arrive; readers skip a truncated last line,
so an interrupted sweep leaves readable files. `written_files` lists what archie-sim wrote
in a folder (and nothing of a user's own), for ``sweep --force``.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from archie_sim.names import safe_name
from archie_sim.scenario import Scenario, scenario_from_dict

__all__ = [
    "SweepDir",
    "TOP_FILES",
    "TMP_FILES",
    "SUMMARY_PLOTS",
    "RESULT_FILES",
    "TRAJECTORY_DT",
    "holds_results",
    "written_files",
    "append_jsonl",
    "read_jsonl",
    "copy_clean_jsonl",
    "decimate",
    "write_trajectory",
    "read_trajectory",
    "Artifacts",
    "read_artifacts",
    "ArtifactIndex",
    "map_file_of",
    "map_plot_files",
    "map_plot_names",
]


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
    runs_page = property(lambda self: self.root / "runs.html")
    single_file = property(lambda self: self.root / "report.html")
    pages = property(lambda self: self.root / "scenarios")

    def trajectory_file(self, scenario: str, planner: str) -> Path:
        return self.trajectories / f"{safe_name(scenario)}__{safe_name(planner)}.csv"

    def scenario_plot(self, scenario: str) -> Path:
        return self.plots / f"scenario-{safe_name(scenario)}.png"

    def scenario_page(self, scenario: str) -> Path:
        return self.pages / f"{safe_name(scenario)}.html"

    def scenario_extract(self, scenario: str) -> Path:
        """The scenario's lines of paths.jsonl as one JSON document (linked from its page)."""
        return self.pages / f"{safe_name(scenario)}.json"


# The files archie-sim writes at the top of DIR and in DIR/plots besides the scenario
# pictures (`archie_sim.report.build`; tests/test_sweep_folder_trust.py checks that a report
# writes nothing else), and the temporary files of atomic rewrites.
TOP_FILES = (
    "results.csv",
    "meta.json",
    "paths.jsonl",
    "summary.csv",
    "index.html",
    "difficulty.csv",
    "runs.html",
    "report.html",
)
TMP_FILES = ("results.csv.tmp", "meta.json.tmp", "paths.jsonl.tmp")
SUMMARY_PLOTS = ("summary-ratio.png", "summary-time.png", "summary-clearance.png", "summary-pareto.png")
RESULT_FILES = ("results.csv", "meta.json", "paths.jsonl")  # a folder with one of these holds results


def holds_results(sweep: SweepDir) -> bool:
    """Whether DIR holds an earlier sweep's results (results.csv, meta.json or paths.jsonl)."""
    return any((sweep.root / name).is_file() for name in RESULT_FILES)


def _names_in(sweep: SweepDir) -> tuple[set[str], set[str]]:
    """The safe names of the scenarios and planner labels of DIR's results.csv, paths.jsonl
    and meta.json (streamed; names only)."""
    import csv

    scenarios: set[str] = set()
    planners: set[str] = set()
    if sweep.results.is_file():
        with open(sweep.results, newline="", errors="surrogateescape") as handle:
            for row in csv.DictReader(handle):
                scenarios.add(safe_name(row.get("scenario") or ""))
                planners.add(safe_name(row.get("planner") or ""))
    for record in read_jsonl(sweep.paths):
        if isinstance(record, dict):
            scenarios.add(safe_name(str(record.get("scenario", ""))))
            if record.get("kind") == "path":
                planners.add(safe_name(str(record.get("planner", ""))))
    try:
        meta = json.loads(sweep.meta.read_text())
        planners.update(safe_name(str(label)) for label in meta.get("planners") or ())
    except (OSError, ValueError, AttributeError, TypeError):
        pass
    return scenarios, planners


def map_plot_names(sweep: SweepDir) -> set[str]:
    """The file names ``map-<map>.png`` (``map-<map>-<k>.png`` for the k-th of maps whose
    file names repeat) the report gives the maps that DIR's paths.jsonl scenarios name (streamed)."""
    stems: dict[str, str] = {}
    for record in read_jsonl(sweep.paths):
        if isinstance(record, dict) and record.get("kind") == "scenario":
            raw = (record.get("data") or {}).get("map")
            if isinstance(raw, dict) and isinstance(raw.get("file"), str):
                file = map_file_of(str(record.get("file") or ""), raw["file"])
                stems.setdefault(file, safe_name(Path(file).stem))
    return set(map_plot_files(stems).values())


def map_plot_files(stems: dict[str, str]) -> dict[str, str]:
    """Map YAML file -> the name of its map-wide picture, from each file's safe stem (in the
    order given): ``map-<stem>.png``, then ``map-<stem>-2.png`` ... for stems that repeat."""
    seen: dict[str, int] = {}
    names = {}
    for file, stem in stems.items():
        seen[stem] = seen.get(stem, 0) + 1
        names[file] = f"map-{stem}.png" if seen[stem] == 1 else f"map-{stem}-{seen[stem]}.png"
    return names


def written_files(sweep: SweepDir) -> list[Path]:
    """The files of DIR that archie-sim wrote: the known files at the top, the summary,
    scenario and map pictures in plots/ and the trajectories in trajectories/ whose names are those
    archie-sim gives the scenarios and planners named in DIR's results.csv, paths.jsonl or
    meta.json. A file of any other name (a user's own) is never listed."""
    found = [sweep.root / name for name in TOP_FILES + TMP_FILES if (sweep.root / name).is_file()]
    scenarios, planners = _names_in(sweep)
    if sweep.plots.is_dir():
        maps = map_plot_names(sweep)
        for file in sorted(sweep.plots.iterdir()):
            name = file.name
            ours = (
                name in SUMMARY_PLOTS
                or name in maps
                or (name.startswith("scenario-") and name.endswith(".png") and name[9:-4] in scenarios)
            )
            if ours and file.is_file():
                found.append(file)
    if sweep.pages.is_dir():
        for file in sorted(sweep.pages.iterdir()):
            stem, dot, ext = file.name.rpartition(".")
            if dot and ext in ("html", "json") and stem in scenarios and file.is_file():
                found.append(file)
    if sweep.trajectories.is_dir():
        for file in sorted(sweep.trajectories.iterdir()):
            stem = file.name[:-4] if file.name.endswith(".csv") else None
            if stem is None or not file.is_file():
                continue
            parts = stem.split("__")
            if any(
                "__".join(parts[:k]) in scenarios and "__".join(parts[k:]) in planners for k in range(1, len(parts))
            ):
                found.append(file)
    return found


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


TRAJECTORY_DT = 0.02  # seconds between stored trajectory samples (the first and last are kept)


def decimate(trajectory, min_dt: float = TRAJECTORY_DT, keep_times=()) -> np.ndarray:
    """Keep samples at least `min_dt` seconds apart (by the t column), plus the last one and
    the samples at the times of `keep_times` (seconds; e.g. the first contact's tick)."""
    array = np.asarray(trajectory, dtype=float).reshape(-1, 4)
    if len(array) <= 2 or min_dt <= 0:
        return array
    keep = [0]
    for i in range(1, len(array)):
        if array[i, 0] - array[keep[-1], 0] >= min_dt - 1e-12:
            keep.append(i)
    if keep[-1] != len(array) - 1:
        keep.append(len(array) - 1)
    wanted = [t for t in keep_times if t is not None]
    if wanted:
        rows = np.searchsorted(array[:, 0], np.asarray(wanted, dtype=float) - 1e-9)
        keep = sorted(set(keep) | {int(r) for r in rows if r < len(array)})
    return array[keep]


def write_trajectory(path: Path, trajectory, min_dt: float = TRAJECTORY_DT, keep_times=()) -> None:
    """A (T, 4) array of t (s), x, y (m), yaw (rad) as CSV with a header, thinned to one
    sample per `min_dt` seconds (every sample when `min_dt` is 0) but keeping the samples at
    `keep_times` (seconds): the sweep keeps the first contact's pose this way."""
    path.parent.mkdir(parents=True, exist_ok=True)
    array = decimate(trajectory, min_dt, keep_times)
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
    """Everything in paths.jsonl at once, in memory. The straightforward reading that the
    tests hold `ArtifactIndex` (what the report uses, in bounded memory) against."""
    found = Artifacts()
    for record in read_jsonl(sweep.paths):
        _collect(found, record)
    for name, scenario in found.scenarios.items():
        found.margins[name] = scenario.margin
    return found


def map_file_of(source: str, file: str) -> str:
    """The map YAML file a scenario's ``map.file`` names, resolved as the scenario reader does
    (relative to the scenario file `source`'s folder) and normalised."""
    path = Path(file)
    if not path.is_absolute():
        path = (Path(source).parent if not source.startswith("<") else Path(".")) / path
    return os.path.normpath(path)


class ArtifactIndex:
    """paths.jsonl read in one streamed pass that keeps, per scenario, only its margin and
    the byte offsets of its lines; `artifacts(name)` then reads that scenario's lines back
    (its geometry, optimum and paths). With `wanted`, offsets are kept for those scenarios
    and the map scenarios only (`maps`: map scenario -> its map YAML file, for the report's
    map-wide pictures). Memory: a float per scenario and a few integers per wanted one, whatever the size
    of the file."""

    def __init__(self, sweep: SweepDir, wanted=None):
        self.path = Path(sweep.paths)
        self.margins: dict[str, float] = {}
        self.maps: dict[str, str] = {}  # map scenario -> its map YAML file (resolved as the scenario reader does)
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
                if record.get("kind") == "scenario":
                    raw_map = (record.get("data") or {}).get("map")
                    if isinstance(raw_map, dict) and isinstance(raw_map.get("file"), str):
                        self.maps[name] = map_file_of(record.get("file") or name, raw_map["file"])
                if wanted is None or name in wanted or name in self.maps:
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
