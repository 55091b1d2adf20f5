"""The scenarios of a sweep, read and validated once, kept as file paths and names only."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from archie_sim.scenario import load_scenario, scenario_paths
from archie_sim.scenario.schema import ScenarioNames, read_scenario_file

__all__ = ["Catalogue", "catalogue", "read_text"]


@dataclass(frozen=True)
class Catalogue:
    """The scenarios of a sweep without their content: file paths and names, in load order
    (every file was read and validated once; names are unique), and the map each map
    scenario names."""

    files: tuple[str, ...]
    rank: dict[str, int]  # name -> position
    maps: dict[str, str] = field(default_factory=dict)  # scenario file -> its map's resolved path

    @property
    def names(self):
        return self.rank.keys()


def catalogue(paths: Sequence[str]) -> Catalogue:
    """Read and validate every scenario file under `paths` (an invalid one stops the sweep
    before it starts), keeping only its path and name."""
    files: list[str] = []
    rank: dict[str, int] = {}
    maps: dict[str, str] = {}
    names = ScenarioNames()
    for path in scenario_paths(paths):
        scenario = load_scenario(path)
        names.add(scenario.name, scenario.file)
        rank[scenario.name] = len(files)
        files.append(scenario.file)
        if scenario.map is not None:
            maps[scenario.file] = scenario.map.path
    return Catalogue(tuple(files), rank, maps)


def read_text(file: str) -> str:
    """A scenario file's content (what a task carries), read when its task is built (bounded
    as every scenario read: `ScenarioError` naming the file)."""
    return read_scenario_file(file)
