"""One row of ``results.csv``: the outcome of one scenario x planner run.

The column names and their order up to `error` are the outward contract; columns after it
are additions (old readers ignore them). Units are in the names: ``_m`` metres, ``_ms``
milliseconds, ``_s`` seconds. Empty cells (None) mean "not applicable": no path, no
simulation, no optimum.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from archie_sim.errors import ResultsError
from archie_sim.sim.status import SimStatus
from planner.problem import PlanStatus

__all__ = [
    "RunResult",
    "COLUMNS",
    "CONTRACT_COLUMNS",
    "TIMING_COLUMNS",
    "format_cell",
    "json_cell",
    "read_results",
    "iter_results",
    "stats_json",
]


@dataclass(frozen=True, slots=True)
class RunResult:
    """One row. `status` and `sim_status` are enums (`PlanStatus`, `SimStatus`; given as
    the enum or its string value, and written as the value)."""

    scenario: str
    planner: str
    status: PlanStatus
    n_obstacles: int
    path_length_m: float | None = None
    optimal_length_m: float | None = None
    ratio: float | None = None
    plan_ms_median: float | None = None
    plan_ms_min: float | None = None
    repeats: int = 0
    n_waypoints: int = 0
    min_clearance_m: float | None = None
    collides: bool = False
    sim_status: SimStatus = SimStatus.SKIPPED
    sim_contacts: int = 0
    sim_min_clearance_m: float | None = None
    sim_path_length_m: float | None = None
    sim_duration_s: float | None = None
    sim_wall_s: float | None = None
    tracking_error_max_m: float | None = None
    error: str = ""
    # Additions after the contract's columns.
    file: str = ""
    sim_first_contact_s: float | None = None
    stats: str = "{}"  # the planner's stats as a JSON object
    # The map's own optimum (map scenarios only; `archie_sim.true_optimum`).
    true_optimal_length_m: float | None = None
    true_ratio: float | None = None  # path_length_m / true_optimal_length_m
    true_min_clearance_m: float | None = None  # exact distance to the occupied cells minus hip/2 + margin
    model_cost: float | None = None  # optimal_length_m / true_optimal_length_m (the circle model's cost)
    # Closed-loop runs (sensing, mapping, replanning; `archie_sim.sim.closed_loop`); empty otherwise.
    replans: int | None = None  # planning calls during the run, the first included
    replan_ms_median: float | None = None
    replan_ms_max: float | None = None
    executed_length_m: float | None = None  # the executed base path
    executed_ratio: float | None = None  # executed_length_m / optimal_length_m (full knowledge)
    map_circles: int | None = None  # circles in the final map (known obstacles included)
    map_missed: int | None = None  # true obstacles (a map scenario: wall pieces) no mapped circle reaches
    map_uncovered_m: float | None = None  # farthest detected obstacle point (a map: seen wall point) outside the map
    replan_cpu_ms_max: float | None = None  # the longest planning call in CPU time of the process (ms)

    def __post_init__(self) -> None:
        object.__setattr__(self, "status", PlanStatus(self.status))
        object.__setattr__(self, "sim_status", SimStatus(self.sim_status or SimStatus.SKIPPED))

    def to_row(self) -> dict[str, str]:
        return {name: format_cell(getattr(self, name)) for name in COLUMNS}

    @classmethod
    def from_row(cls, row: dict[str, str], source: str = "results.csv") -> RunResult:
        values = {}
        for f in dataclasses.fields(cls):
            text = row.get(f.name)
            if text is None:
                if f.default is dataclasses.MISSING:
                    raise ResultsError(f"{source}: {f.name}: missing column")
                values[f.name] = f.default
                continue
            try:
                values[f.name] = _parse_cell(text, _KINDS[f.name])
            except ValueError:
                raise ResultsError(f"{source}: {f.name}: cannot read {text!r}") from None
        return cls(**values)

    @property
    def key(self) -> tuple[str, str]:
        return (self.scenario, self.planner)

    @property
    def solved(self) -> bool:
        return self.status is PlanStatus.SOLVED

    @property
    def simulated(self) -> bool:
        """The plan was executed in the simulation (whatever the outcome)."""
        return self.sim_status is not SimStatus.SKIPPED

    @property
    def closed_loop(self) -> bool:
        """The run sensed and replanned as it walked (the closed-loop columns are filled)."""
        return self.replans is not None

    @property
    def sim_touched(self) -> bool:
        return self.sim_status is SimStatus.CONTACT or self.sim_contacts > 0


COLUMNS = tuple(f.name for f in dataclasses.fields(RunResult))
CONTRACT_COLUMNS = COLUMNS[: COLUMNS.index("error") + 1]  # the outward contract, in order (docs/contract.md)
TIMING_COLUMNS = (  # vary run to run: leave out to compare sweeps
    "plan_ms_median",
    "plan_ms_min",
    "sim_wall_s",
    "replan_ms_median",
    "replan_ms_max",
    "replan_cpu_ms_max",
)
_KINDS = {f.name: f.type for f in dataclasses.fields(RunResult)}


def format_cell(value, significant: int | None = None) -> str:
    """One CSV cell, as every CSV of a sweep folder writes it (results.csv, summary.csv,
    difficulty.csv): None (and NaN) -> empty, booleans ``true``/``false``, infinities
    ``inf``/``-inf``, other floats rounded to 9 decimals (``repr``, so they read back exactly)
    or, with `significant`, to that many significant digits (``%g``); anything else ``str``."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        if math.isnan(value):
            return ""
        if not math.isfinite(value):
            return "inf" if value > 0 else "-inf"
        return f"{value:.{significant}g}" if significant else repr(round(value, 9))
    return str(value)


def json_cell(value):
    """One cell as a JSON value (``run --json``, ``plan --json``): a non-finite float becomes
    null, as JSON has no infinity; anything else is returned as it is."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _parse_cell(text: str, kind: str):
    if kind == "str":
        return text
    if kind == "PlanStatus":
        return PlanStatus(text)
    if kind == "SimStatus":
        return SimStatus(text) if text else SimStatus.SKIPPED  # an empty cell: not simulated
    if kind == "bool":
        if text.lower() not in ("true", "false"):
            raise ValueError(text)
        return text.lower() == "true"
    if kind == "int":
        return int(text) if text != "" else 0
    if kind == "int | None":
        return int(text) if text != "" else None
    if text == "":
        return None
    return float(text)


def read_results(path) -> list[RunResult]:
    """Read a results.csv (ours, or an older one with only the contract's columns). A
    truncated last line (a sweep killed mid-write) is skipped."""
    return list(iter_results(path))


def iter_results(path) -> Iterator[RunResult]:
    path = Path(path)
    if path.is_dir():
        path = path / "results.csv"
    if not path.exists():
        raise ResultsError(f"{path}: (file): no such results file")
    with open(path, newline="") as handle:
        reader = csv.DictReader(handle)
        missing = [c for c in ("scenario", "planner", "status") if c not in (reader.fieldnames or [])]
        if missing:
            raise ResultsError(f"{path}: {missing[0]}: missing column (is this a results.csv?)")
        shared: dict[str, str] = {}  # one string object per distinct text (names repeat)
        for line, row in enumerate(reader, start=2):
            if None in row.values() or None in row:
                continue  # truncated or malformed trailing line
            row = {k: shared.setdefault(v, v) if len(v) < 200 else v for k, v in row.items()}
            yield RunResult.from_row(row, f"{path}:{line}")
        shared.clear()


def stats_json(stats) -> str:
    return json.dumps(stats, sort_keys=True, default=str)
