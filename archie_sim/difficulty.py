"""How hard one scenario is (`Difficulty`), computed by the sweep worker next to the
scenario's optimum and stored with it in ``paths.jsonl`` (the report only reads it).

Three measures:

- ``n_obstacles``: number of physical obstacles in the file;
- ``optimal_length_m``: length of the exact optimum (metres; None where no path exists);
- ``narrowest_gap_m`` and ``narrowest_gap_over_width``: the narrowest gap *between two
  physical obstacles* that the optimal path passes through, in metres and divided by the
  robot's width (its hip length).

The narrowest gap, precisely. The optimal path *passes between* obstacles i and j when it
meets the straight segment joining their centres ``C_i C_j`` (a crossing or a touch; the
exact pieces, segments and arcs, are used when the plan has them, otherwise its waypoint
polyline; `planner.measures.narrowest_gap`). The gap between them is the free distance
between their physical boundaries, ``|C_i - C_j| - r_i - r_j`` (metres). The narrowest gap is
the smallest such gap over every pair the path passes between; ``inf`` when it passes
between no pair (open ground), None when no optimal path exists. Because the path never
enters a planning disk, a gap it passes through is at least ``hip_length + 2 * margin``, so
``narrowest_gap_over_width`` is at least ``1 + 2 * margin / hip_length`` (1.33 with the
defaults): values near that bound are the tightest squeezes the inflation allows. For a
point robot (``hip_length == 0``) the ratio is ``inf`` (every gap is infinitely wide relative
to a zero width). A path that runs exactly along a centre segment (collinear with it) is not
counted as passing between that pair.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from planner.measures import narrowest_gap, path_pieces
from planner.problem import Plan

__all__ = ["COLUMNS", "Difficulty", "scenario_difficulty"]


@dataclass(frozen=True)
class Difficulty:
    """How hard one scenario is (see the module docstring for the definitions)."""

    scenario: str
    n_obstacles: int
    optimal_length_m: float | None
    narrowest_gap_m: float | None
    narrowest_gap_over_width: float | None
    gap_pair: str = ""  # "i-j": indices of the two obstacles of the narrowest gap, "" if none

    def to_record(self) -> dict:
        """A JSON-ready dict (standard JSON: an infinite gap, open ground or a point robot's
        ratio, is stored as ``null``; None gaps are told apart by ``optimal_length_m``, which
        is None exactly when no optimum exists). The scenario's name is not included."""
        solved = self.optimal_length_m is not None

        def number(value):
            return None if value is None or (solved and math.isinf(value)) else value

        return {
            "n_obstacles": self.n_obstacles,
            "optimal_length_m": self.optimal_length_m,
            "narrowest_gap_m": number(self.narrowest_gap_m),
            "narrowest_gap_over_width": number(self.narrowest_gap_over_width),
            "gap_pair": self.gap_pair,
        }

    @classmethod
    def from_record(cls, scenario: str, record: dict) -> Difficulty:
        """The inverse of `to_record`."""
        length = record.get("optimal_length_m")
        solved = length is not None

        def number(value):
            if value is None:
                return math.inf if solved else None
            return float(value)

        return cls(
            scenario=scenario,
            n_obstacles=int(record["n_obstacles"]),
            optimal_length_m=None if length is None else float(length),
            narrowest_gap_m=number(record.get("narrowest_gap_m")),
            narrowest_gap_over_width=number(record.get("narrowest_gap_over_width")),
            gap_pair=str(record.get("gap_pair") or ""),
        )


COLUMNS = tuple(f.name for f in fields(Difficulty))


def scenario_difficulty(scenario, reference: Plan) -> Difficulty:
    """The `Difficulty` of a `Scenario` whose optimal plan is `reference` (solved or not)."""
    if not reference.solved:
        return Difficulty(scenario.name, scenario.n_obstacles, None, None, None)
    gap, pair = narrowest_gap(path_pieces(reference), scenario.obstacles)
    if math.isinf(gap):
        over = math.inf
    elif scenario.hip_length > 0:
        over = gap / scenario.hip_length
    else:
        over = math.inf
    return Difficulty(
        scenario=scenario.name,
        n_obstacles=scenario.n_obstacles,
        optimal_length_m=float(reference.length),
        narrowest_gap_m=gap,
        narrowest_gap_over_width=over,
        gap_pair=f"{pair[0]}-{pair[1]}" if pair else "",
    )
