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
import os
from array import array
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Iterator, Mapping

from archie_sim.errors import ResultsError

SIM_STATUSES = ("reached", "contact", "timeout", "skipped", "error")


@dataclass(frozen=True, slots=True)
class RunResult:
    scenario: str
    planner: str
    status: str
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
    sim_status: str = "skipped"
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

    def to_row(self) -> dict[str, str]:
        return {name: format_cell(getattr(self, name)) for name in COLUMNS}

    @classmethod
    def from_row(cls, row: dict[str, str], source: str = "results.csv") -> "RunResult":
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
        return self.status == "solved"

    @property
    def sim_touched(self) -> bool:
        return self.sim_status == "contact" or self.sim_contacts > 0


COLUMNS = tuple(f.name for f in dataclasses.fields(RunResult))
CONTRACT_COLUMNS = COLUMNS[: COLUMNS.index("error") + 1]
TIMING_COLUMNS = ("plan_ms_median", "plan_ms_min", "sim_wall_s")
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


def _parse_cell(text: str, kind: str):
    if kind == "str":
        return text
    if kind == "bool":
        if text.lower() not in ("true", "false"):
            raise ValueError(text)
        return text.lower() == "true"
    if kind == "int":
        return int(text) if text != "" else 0
    if text == "":
        return None
    return float(text)


def write_header(path: Path) -> None:
    with open(path, "w", newline="") as handle:
        csv.DictWriter(handle, fieldnames=COLUMNS).writeheader()


def append_rows(path: Path, results: Iterable[RunResult]) -> None:
    """Append rows and flush them to disk at once, so an interrupted sweep loses nothing."""
    with open(path, "a", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=COLUMNS)
        for result in results:
            writer.writerow(result.to_row())
        handle.flush()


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


# ----------------------------------------------------------------------------- streaming
# results.csv may hold tens of thousands of rows: these read and rewrite it by byte offsets,
# keeping a few integers per row in memory, never the rows themselves.


def scan_rows(path) -> Iterator[tuple[int, bytes, list[str]]]:
    """Every complete row of a results.csv as (byte offset, its raw bytes with the line end,
    its cells), header excluded. A row whose quoted cell holds a line break is one row; a
    truncated last row and a row with the wrong number of cells are skipped."""
    with open(path, "rb") as handle:
        header_raw = handle.readline()
        width = len(next(csv.reader([header_raw.decode("utf-8", "surrogateescape")]), []))
        offset = len(header_raw)
        start, pending, quotes = offset, [], 0
        for line in handle:
            if not pending:
                start = offset
            pending.append(line)
            offset += len(line)
            quotes += line.count(b'"')
            if quotes % 2:  # inside a quoted cell: this line break belongs to it
                continue
            raw = b"".join(pending)
            pending, quotes = [], 0
            if not raw.endswith(b"\n"):
                return  # truncated last row
            cells = next(csv.reader([raw.decode("utf-8", "surrogateescape")]), [])
            if len(cells) == width:
                yield start, raw, cells


def header_of(path) -> list[str]:
    with open(path, newline="") as handle:
        return next(csv.reader(handle), [])


def copy_clean(path) -> None:
    """Rewrite results.csv in place without a truncated or malformed row (before appending)."""
    path = Path(path)
    tmp = Path(str(path) + ".tmp")
    with open(path, "rb") as source, open(tmp, "wb") as out:
        out.write(source.readline())
        for _, raw, _ in scan_rows(path):
            out.write(raw)
    os.replace(tmp, path)


def _renumber(keys, extra: dict[str, int], ranked: int, big: int):
    """Give the provisional ids ``big + i`` of unranked names (``extra``: name -> i) the
    ranks after the `ranked` ones, alphabetically."""
    import numpy as np

    if extra:
        final = np.empty(len(extra), dtype=np.int64)
        for k, name in enumerate(sorted(extra)):
            final[extra[name]] = ranked + k
        mask = keys >= big
        keys[mask] = final[keys[mask] - big]
    return keys


def sort_results(path, scenario_rank: Mapping[str, int], planner_rank: Mapping[str, int]) -> int:
    """Rewrite results.csv in place sorted by scenario (by `scenario_rank`, then unranked
    names alphabetically) and planner (likewise), one row per pair (the last one written
    wins); returns the number of rows. Memory: four integers per row (offsets and ranks),
    plus the unranked names."""
    import numpy as np

    path = Path(path)
    columns = header_of(path)
    i_s, i_p = columns.index("scenario"), columns.index("planner")
    s_keys, p_keys, offsets, lengths = array("q"), array("q"), array("q"), array("q")
    extra_s: dict[str, int] = {}
    extra_p: dict[str, int] = {}
    big = 1 << 40  # unranked names: provisional ids above every rank, renumbered below
    for offset, raw, cells in scan_rows(path):
        s = scenario_rank.get(cells[i_s])
        if s is None:
            s = big + extra_s.setdefault(cells[i_s], len(extra_s))
        p = planner_rank.get(cells[i_p])
        if p is None:
            p = big + extra_p.setdefault(cells[i_p], len(extra_p))
        s_keys.append(s)
        p_keys.append(p)
        offsets.append(offset)
        lengths.append(len(raw))
    s_arr = _renumber(np.array(s_keys, dtype=np.int64), extra_s, len(scenario_rank), big)
    p_arr = _renumber(np.array(p_keys, dtype=np.int64), extra_p, len(planner_rank), big)
    order = np.lexsort((np.arange(len(s_arr)), p_arr, s_arr))
    if len(order):  # the last row of each (scenario, planner) pair
        s_sorted, p_sorted = s_arr[order], p_arr[order]
        last = np.ones(len(order), dtype=bool)
        last[:-1] = (s_sorted[1:] != s_sorted[:-1]) | (p_sorted[1:] != p_sorted[:-1])
        order = order[last]
    tmp = Path(str(path) + ".tmp")
    with open(path, "rb") as source, open(tmp, "wb") as out:
        out.write(source.readline())
        for k in order.tolist():
            source.seek(offsets[k])
            out.write(source.read(lengths[k]))
    os.replace(tmp, path)
    return len(order)
