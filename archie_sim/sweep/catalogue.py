"""The scenarios of a sweep, read and validated once, kept as file paths and names only."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from archie_sim.errors import ArchieError, ScenarioError
from archie_sim.scenario import load_scenario, scenario_paths

__all__ = ["Catalogue", "catalogue", "read_text"]


@dataclass(frozen=True)
class Catalogue:
    """The scenarios of a sweep without their content: file paths and names, in load order
    (every file was read and validated once; names are unique)."""

    files: tuple[str, ...]
    rank: dict[str, int]  # name -> position

    @property
    def names(self):
        return self.rank.keys()


def catalogue(paths: Sequence[str]) -> Catalogue:
    """Read and validate every scenario file under `paths` (an invalid one stops the sweep
    before it starts), keeping only its path and name."""
    files: list[str] = []
    rank: dict[str, int] = {}
    for path in scenario_paths(paths):
        scenario = load_scenario(path)
        if scenario.name in rank:
            raise ScenarioError(f"{scenario.file}: name: '{scenario.name}' is also the name of {files[rank[scenario.name]]}")
        rank[scenario.name] = len(files)
        files.append(scenario.file)
    return Catalogue(tuple(files), rank)


def read_text(file: str) -> str:
    """A scenario file's content (what a task carries), read when its task is built."""
    try:
        return Path(file).read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise ArchieError(f"{file}: (file): cannot be read: {exc}") from None
