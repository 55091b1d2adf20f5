"""The sweep's results.csv as a store: written row by row as runs finish, then cleaned,
de-duplicated and sorted in place by byte offsets.

results.csv may hold tens of thousands of rows: these functions read and rewrite it by byte
offsets, keeping a few integers per row in memory, never the rows themselves. The row schema
(`RunResult`, `COLUMNS`, `format_cell`) and reading the file back are in `archie_sim.results`.
"""

from __future__ import annotations

import csv
import os
from array import array
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path

import numpy as np

from archie_sim.results import COLUMNS, RunResult

__all__ = ["append_rows", "copy_clean", "header_of", "scan_rows", "sort_results", "write_header"]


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
