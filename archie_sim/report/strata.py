"""Difficulty strata: success and ratio per band of difficulty, and ``difficulty.csv``.

A regression on hard maps must not be diluted by many easy ones, so results are grouped by
three measures of one scenario's difficulty (`archie_sim.difficulty.Difficulty`: the number of
obstacles, the length of the optimum, and the narrowest gap on the optimal path over the
robot's width). The sweep worker computes them next to the optimum and stores them in
``paths.jsonl``; this module only reads them (it never plans), writes them to
``difficulty.csv`` and bins them.

Strata use fixed bin edges (not quantiles), so a baseline and a new sweep are cut the same
way. Within each stratum the report's per-planner summary is computed with the same
definitions as the main table (`archie_sim.report.summary.summarize_frame`): rates over every
run of the stratum, and a run that fails a scenario with an optimum counts as an infinite
ratio, so failures are never dropped.
"""

from __future__ import annotations

import csv
import dataclasses
import html
import math
from collections.abc import Iterable, Sequence
from pathlib import Path

import pandas as pd

from archie_sim.difficulty import COLUMNS, Difficulty
from archie_sim.report.summary import (
    SUMMARY_COLUMNS,
    PlannerSummary,
    alarms,
    display_rows,
    runs_frame,
    summarize_frame,
)
from archie_sim.results import format_cell
from archie_sim.tables import html_table, text_table

__all__ = [
    "DIFFICULTY_FILE",
    "DIMENSIONS",
    "Difficulty",
    "read_difficulty",
    "strata_html",
    "strata_section",
    "strata_table",
    "strata_text",
    "stratum_of",
    "sweep_difficulty",
    "write_difficulty",
]

DIFFICULTY_FILE = "difficulty.csv"

OBSTACLE_EDGES = (0, 5, 20, 50, 100, 200)
"""Bins of ``n_obstacles``: ``[0, 5), [5, 20), ... [200, inf)``."""
LENGTH_EDGES = (0.0, 2.0, 5.0, 10.0, 20.0, 50.0)
"""Bins of ``optimal_length_m`` (metres)."""
GAP_EDGES = (0.0, 1.5, 2.0, 3.0, 5.0)
"""Bins of ``narrowest_gap_over_width`` (dimensionless); ``inf`` is its own stratum, "open"."""

DIMENSIONS = ("n_obstacles", "optimal_length_m", "narrowest_gap_over_width")
NO_PATH = "no path"
OPEN = "open"
UNKNOWN = "unknown"  # a scenario without a difficulty
NOT_RECORDED = "difficulty not recorded in this folder; re-run the sweep"


# ---------------------------------------------------------------------------------------
# difficulty.csv


def write_difficulty(path, rows: Iterable[Difficulty], append: bool = False) -> Path:
    """Write (or append to) a ``difficulty.csv``; a header is written to a new file."""
    path = Path(path)
    if path.is_dir():
        path = path / DIFFICULTY_FILE
    new = not append or not path.exists() or path.stat().st_size == 0
    with open(path, "w" if not append else "a", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=COLUMNS)
        if new:
            writer.writeheader()
        for row in rows:
            writer.writerow({name: format_cell(getattr(row, name)) for name in COLUMNS})
        handle.flush()
    return path


def read_difficulty(path) -> list[Difficulty]:
    """Read a ``difficulty.csv`` (a file, or the sweep folder holding one). A truncated last
    line is skipped; a scenario listed twice keeps its last row."""
    path = Path(path)
    if path.is_dir():
        path = path / DIFFICULTY_FILE
    rows: dict[str, Difficulty] = {}
    with open(path, newline="") as handle:
        for row in csv.DictReader(handle):
            if None in row.values() or None in row:
                continue

            def num(name):
                text = row.get(name, "")  # noqa: B023 - called at once, within this iteration
                return None if text == "" else float(text)

            rows[row["scenario"]] = Difficulty(
                scenario=row["scenario"],
                n_obstacles=int(row["n_obstacles"]),
                optimal_length_m=num("optimal_length_m"),
                narrowest_gap_m=num("narrowest_gap_m"),
                narrowest_gap_over_width=num("narrowest_gap_over_width"),
                gap_pair=row.get("gap_pair", ""),
            )
    return list(rows.values())


# ---------------------------------------------------------------------------------------
# Strata


def _bin_label(value, edges, unit: str = "") -> str:
    """Label of the fixed bin holding `value`: ``"[a, b)"`` or ``">= last"``."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return NO_PATH
    if math.isinf(value):
        return OPEN
    for lo, hi in zip(edges, edges[1:]):
        if lo <= value < hi:
            return f"[{_fmt(lo)}, {_fmt(hi)}){unit}"
    if value < edges[0]:
        return f"< {_fmt(edges[0])}{unit}"
    return f">= {_fmt(edges[-1])}{unit}"


def _fmt(x) -> str:
    return f"{x:g}"


def _bin_order(label: str, edges) -> float:
    """Where a stratum label sorts along its dimension: bins by their lower edge, then
    ``open``, ``unknown`` and ``no path``."""
    if label == UNKNOWN:
        return 2e300
    if label == NO_PATH:
        return math.inf
    if label == OPEN:
        return 1e300
    if label.startswith("<"):
        return -math.inf
    if label.startswith(">="):
        return float(edges[-1])
    return float(label[1:].split(",")[0])


def stratum_of(difficulty: Difficulty, dimension: str) -> str:
    """The stratum label of a scenario along one of `DIMENSIONS`."""
    if dimension == "n_obstacles":
        return _bin_label(difficulty.n_obstacles, OBSTACLE_EDGES)
    if dimension == "optimal_length_m":
        return _bin_label(difficulty.optimal_length_m, LENGTH_EDGES, " m")
    if dimension == "narrowest_gap_over_width":
        return _bin_label(difficulty.narrowest_gap_over_width, GAP_EDGES)
    raise ValueError(f"unknown stratum dimension {dimension!r} (known: {', '.join(DIMENSIONS)})")


_EDGES = {"n_obstacles": OBSTACLE_EDGES, "optimal_length_m": LENGTH_EDGES, "narrowest_gap_over_width": GAP_EDGES}


STRATA_COLUMNS = ("dimension", "stratum")


def strata_table(results, difficulties: Iterable[Difficulty], dimensions: Sequence[str] = DIMENSIONS) -> pd.DataFrame:
    """The sweep's per-planner summary (`archie_sim.report.summary.summarize_frame`: the same
    success, collision and contact rates and ratio quantiles as the main table, failures on a
    scenario with an optimum counted as an infinite ratio) computed within each stratum.

    `results` are `RunResult` rows; a scenario without a difficulty goes to the stratum
    ``"unknown"``. Returns a DataFrame with columns ``dimension, stratum`` then the
    `PlannerSummary` fields, sorted by dimension, bin (in increasing difficulty order of the
    values) and planner (in order of first appearance)."""
    frame = runs_frame(results)
    order = list(dict.fromkeys(frame["planner"]))
    by_name = {d.scenario: d for d in difficulties}
    records = []
    for dimension in dimensions:
        labels = {name: stratum_of(d, dimension) for name, d in by_name.items()}
        strata = frame["scenario"].map(labels).fillna(UNKNOWN)
        for label in sorted(strata.unique(), key=lambda text: _bin_order(text, _EDGES[dimension])):
            for summary in summarize_frame(frame[strata == label], order):
                records.append({"dimension": dimension, "stratum": label, **dataclasses.asdict(summary)})
    return pd.DataFrame(records, columns=[*STRATA_COLUMNS, *SUMMARY_COLUMNS])


_TITLES = {
    "n_obstacles": "Number of obstacles",
    "optimal_length_m": "Length of the optimum",
    "narrowest_gap_over_width": "Narrowest gap on the optimal path / robot width",
}


def _summaries(frame: pd.DataFrame) -> list[PlannerSummary]:
    """The `PlannerSummary` values of a strata table's rows (NaN read back as None)."""
    out = []
    for row in frame.to_dict("records"):
        values = {}
        for name in SUMMARY_COLUMNS:
            value = row[name]
            if isinstance(value, float) and math.isnan(value):
                value = None
            values[name] = value
        out.append(PlannerSummary(**values))
    return out


def _display(table: pd.DataFrame) -> list[tuple[str, list[str], list[tuple[str, list[str], PlannerSummary]]]]:
    """Per dimension: its title, the header, and (stratum, displayed cells, summary) rows."""
    blocks = []
    for dimension, sub in table.groupby("dimension", sort=False):
        summaries = _summaries(sub)
        header, body = display_rows(summaries)
        rows = [(label, cells, summary) for label, cells, summary in zip(sub["stratum"], body, summaries)]
        blocks.append((_TITLES.get(dimension, dimension), ["stratum", *header], rows))
    return blocks


STRATA_NOTE = (
    "The summary above, within bands of difficulty, so that a regression on hard maps is not "
    "diluted by easy ones. Gap = the narrowest space between two physical obstacles that the "
    "optimal path passes between (it meets the segment joining their centres), divided by the "
    "robot's hip length; 'open' = it passes between none; 'no path' = no optimum. Per-scenario "
    "values are in <code>difficulty.csv</code>."
)


def strata_html(table: pd.DataFrame | None, note: str = "") -> str:
    """The strata tables as self-contained HTML (one table per dimension, a row per stratum
    and planner, the stratum named on its first row), styled like the report's summary
    table; `note`: a line of plain text shown under the heading."""
    esc = html.escape
    heading = "<h2>Difficulty strata</h2>"
    if table is None or len(table) == 0:
        return f"{heading}\n<p>{esc(note) if note else 'No difficulty data.'}</p>"
    parts = [heading, f"<p>{STRATA_NOTE}</p>"]
    if note:
        parts.append(f"<p>{esc(note)}</p>")
    for title, header, rows in _display(table):
        parts.append(f"<h3>{esc(title)}</h3>")
        body, bad, previous = [], [], None
        for label, cells, summary in rows:
            body.append([label if label != previous else "", *cells])
            bad.append(alarms(summary))
            previous = label
        parts.append(html_table(header, body, bad))
    return "\n".join(parts)


def strata_text(table: pd.DataFrame | None) -> str:
    """The strata tables as fixed-width text (for a terminal)."""
    if table is None or len(table) == 0:
        return "no difficulty data"
    lines = []
    for title, header, rows in _display(table):
        lines += [title, text_table(header, [[label, *cells] for label, cells, _ in rows]), ""]
    return "\n".join(lines).rstrip()


# ---------------------------------------------------------------------------------------
# A sweep folder


def sweep_difficulty(sweep_dir, write: bool = True) -> tuple[list[Difficulty], int]:
    """The difficulty of every scenario of a sweep as stored by its workers in ``paths.jsonl``
    (the ``difficulty`` of each ``reference`` line; a scenario run again keeps its last),
    streamed line by line, and the number of scenarios without one (swept by an older
    version). The rows are written to ``DIR/difficulty.csv`` when `write` and there are any.
    Nothing is computed here."""
    from archie_sim.sweep.folder import SweepDir, read_jsonl

    sweep = SweepDir(sweep_dir)
    found: dict[str, Difficulty] = {}
    missing: set[str] = set()
    for record in read_jsonl(sweep.paths):
        if record.get("kind") != "reference":
            continue
        name = record.get("scenario", "")
        stored = record.get("difficulty")
        if isinstance(stored, dict):
            found[name] = Difficulty.from_record(name, stored)
            missing.discard(name)
        elif name not in found:
            missing.add(name)
    rows = list(found.values())
    if write and rows:
        write_difficulty(sweep.root / DIFFICULTY_FILE, rows)
    return rows, len(missing)


def strata_section(sweep_dir, results=None, warn=None) -> str:
    """The report page's strata section for a sweep folder (writes difficulty.csv from the
    stored difficulty); `results`: its rows when the caller has read them already; `warn`: a
    text stream told, in one line, when some or all of the difficulty was not recorded."""
    from archie_sim.results import iter_results

    difficulties, missing = sweep_difficulty(sweep_dir)
    note = ""
    if missing:
        note = NOT_RECORDED if not difficulties else f"{missing} scenarios: {NOT_RECORDED}"
        if warn is not None:
            print(f"archie-sim report: {note}", file=warn)
    if not difficulties:
        return strata_html(None, note)
    rows = iter_results(sweep_dir) if results is None else results
    return strata_html(strata_table(rows, difficulties), note)
