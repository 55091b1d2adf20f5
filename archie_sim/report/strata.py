"""Difficulty strata: how hard each scenario is, and success and ratio per band of difficulty.

A regression on hard maps must not be diluted by many easy ones, so results are grouped by
three measures of one scenario's difficulty (`Difficulty`):

- ``n_obstacles``: number of physical obstacles in the file;
- ``optimal_length_m``: length of the exact optimum (metres; None where no path exists);
- ``narrowest_gap_m`` and ``narrowest_gap_over_width``: the narrowest gap *between two
  physical obstacles* that the optimal path passes through, in metres and divided by the
  robot's width (its hip length).

The narrowest gap, precisely. The optimal path *passes between* obstacles i and j when it
meets the straight segment joining their centres ``C_i C_j`` (a crossing or a touch; the
exact pieces, segments and arcs, are used when the plan has them, otherwise its waypoint
polyline). The gap between them is the free distance between their physical boundaries,
``|C_i - C_j| - r_i - r_j`` (metres). The narrowest gap is the smallest such gap over every
pair the path passes between; ``inf`` when it passes between no pair (open ground), None
when no optimal path exists. Because the path never enters a planning disk, a gap it passes
through is at least ``hip_length + 2 * margin``, so ``narrowest_gap_over_width`` is at least
``1 + 2 * margin / hip_length`` (1.33 with the defaults): values near that bound are the
tightest squeezes the inflation allows. For a point robot (``hip_length == 0``) the ratio is
``inf`` (every gap is infinitely wide relative to a zero width). A path that runs exactly
along a centre segment (collinear with it) is not counted as passing between that pair.

Strata use fixed bin edges (not quantiles), so a baseline and a new sweep are cut the same
way. Within each stratum the report's per-planner summary is computed with the same
definitions as the main table (`archie_sim.report.summary.summarize`): rates over every run
of the stratum, and a run that fails a scenario with an optimum counts as an infinite ratio,
so failures are never dropped.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from archie_sim.results import format_cell
from planner.geometry import angle_in_sweep, cross
from planner.problem import Arc, Plan, PlanStatus, Segment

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


@dataclass(frozen=True)
class Difficulty:
    """How hard one scenario is (see the module docstring for the definitions)."""

    scenario: str
    n_obstacles: int
    optimal_length_m: float | None
    narrowest_gap_m: float | None
    narrowest_gap_over_width: float | None
    gap_pair: str = ""  # "i-j": indices of the two obstacles of the narrowest gap, "" if none


COLUMNS = tuple(f.name for f in fields(Difficulty))


# ---------------------------------------------------------------------------------------
# Geometry: which centre segments does a path meet?


def _segments_meet(p, q, a, b) -> np.ndarray:
    """``(K,)`` booleans: True where segment ``p -> q`` (one, ``(2,)``) meets segment
    ``a[k] -> b[k]`` (``(K, 2)``), touching included; parallel pairs count as not meeting."""
    r = q - p
    s = b - a
    denom = cross(r, s)  # (K,)
    ap = a - p
    with np.errstate(divide="ignore", invalid="ignore"):
        t = cross(ap, s) / denom  # position along p -> q
        u = cross(ap, r) / denom  # position along a -> b
    eps = 1e-12
    return (np.abs(denom) > eps) & (t >= -eps) & (t <= 1 + eps) & (u >= -eps) & (u <= 1 + eps)


def _arc_meets(arc: Arc, a, b) -> np.ndarray:
    """``(K,)`` booleans: True where the arc meets segment ``a[k] -> b[k]``."""
    s = b - a
    rel = a - arc.centre
    qa = np.einsum("ij,ij->i", s, s)
    qb = 2.0 * np.einsum("ij,ij->i", s, rel)
    qc = np.einsum("ij,ij->i", rel, rel) - arc.radius**2
    disc = qb * qb - 4.0 * qa * qc
    hit = np.zeros(len(a), dtype=bool)
    ok = (disc >= 0) & (qa > 0)
    root = np.sqrt(np.where(ok, disc, 0.0))
    for sign in (-1.0, 1.0):
        with np.errstate(divide="ignore", invalid="ignore"):
            u = (-qb + sign * root) / (2.0 * qa)
        on = ok & (u >= -1e-12) & (u <= 1 + 1e-12)
        point = rel + u[:, None] * s
        angle = np.arctan2(point[:, 1], point[:, 0])
        hit |= on & angle_in_sweep(angle, arc.start_angle, arc.sweep)
    return hit


def path_pieces(plan: Plan) -> tuple:
    """The exact pieces of a solved plan, or segments of its waypoint polyline."""
    if plan.pieces:
        return plan.pieces
    points = plan.waypoints
    return tuple(Segment(points[k], points[k + 1]) for k in range(len(points) - 1))


def _piece_box(piece) -> tuple[float, float, float, float]:
    """A bounding box ``(xmin, ymin, xmax, ymax)`` of a piece (an arc's whole circle)."""
    if isinstance(piece, Arc):
        cx, cy = float(piece.centre[0]), float(piece.centre[1])
        r = float(piece.radius)
        return cx - r, cy - r, cx + r, cy + r
    a, b = np.asarray(piece.a, float), np.asarray(piece.b, float)
    return min(a[0], b[0]), min(a[1], b[1]), max(a[0], b[0]), max(a[1], b[1])


def _pairs_met(pieces, boxes, a, b) -> np.ndarray:
    """``(K,)`` booleans: the path meets centre segment ``a[k] -> b[k]``."""
    lo = np.minimum(a, b)
    hi = np.maximum(a, b)
    met = np.zeros(len(a), dtype=bool)
    pad = 1e-9
    for piece, (x0, y0, x1, y1) in zip(pieces, boxes):
        near = np.flatnonzero(
            ~met & (lo[:, 0] <= x1 + pad) & (hi[:, 0] >= x0 - pad) & (lo[:, 1] <= y1 + pad) & (hi[:, 1] >= y0 - pad)
        )
        if len(near) == 0:
            continue
        if isinstance(piece, Arc):
            met[near] = _arc_meets(piece, a[near], b[near])
        else:
            met[near] = _segments_meet(np.asarray(piece.a, float), np.asarray(piece.b, float), a[near], b[near])
    return met


def narrowest_gap(pieces: Sequence, obstacles) -> tuple[float, tuple[int, int] | None]:
    """Smallest physical gap ``|C_i - C_j| - r_i - r_j`` (metres) over the pairs of obstacles
    ``(x, y, r)`` whose centre segment the path `pieces` meets, and that pair (``i < j``);
    ``(inf, None)`` when the path passes between no pair.

    Pairs are tested in order of growing gap, in chunks, so the search usually stops after
    the first chunk; a bounding-box test skips pairs far from each piece."""
    disks = np.asarray(obstacles, dtype=float).reshape(-1, 3)
    n = len(disks)
    if n < 2 or not pieces:
        return math.inf, None
    i, j = np.triu_indices(n, k=1)
    gaps = np.hypot(*(disks[j, :2] - disks[i, :2]).T) - disks[i, 2] - disks[j, 2]
    order = np.argsort(gaps, kind="stable")
    boxes = [_piece_box(piece) for piece in pieces]
    chunk, begin = 512, 0
    while begin < len(order):
        part = order[begin : begin + chunk]
        met = _pairs_met(pieces, boxes, disks[i[part], :2], disks[j[part], :2])
        if met.any():
            k = int(part[int(np.argmax(met))])  # first met in gap order: the narrowest
            return float(gaps[k]), (int(i[k]), int(j[k]))
        begin += chunk
        chunk *= 4
    return math.inf, None


def scenario_difficulty(scenario, reference: Plan | None = None) -> Difficulty:
    """The `Difficulty` of a `Scenario`. `reference` is its optimal plan (computed with the
    registry's ``optimal`` planner when not given)."""
    if reference is None:
        from archie_sim.runner import reference_plan

        reference = reference_plan(scenario.problem())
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
                text = row.get(name, "")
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


def _as_results(results) -> Iterable:
    """`RunResult` rows from RunResult rows or a pandas DataFrame of ``results.csv``."""
    if not (hasattr(results, "to_dict") and hasattr(results, "columns")):
        return results
    from archie_sim.results import RunResult

    def text(value) -> str:
        if value is None or (isinstance(value, float) and math.isnan(value)):
            return ""
        if isinstance(value, bool):
            return "true" if value else "false"
        if isinstance(value, float) and value.is_integer() and abs(value) < 2**53:
            return str(int(value))  # an int column read as float (pandas), or a round float
        return str(value)

    return (RunResult.from_row({k: text(v) for k, v in row.items()}, "results") for row in results.to_dict("records"))


STRATA_COLUMNS = ("dimension", "stratum")


def strata_table(results, difficulties: Iterable[Difficulty], dimensions: Sequence[str] = DIMENSIONS):
    """The sweep's per-planner summary (`archie_sim.report.summary.summarize`: the same
    success, collision and contact rates and ratio quantiles as the main table, failures on a
    scenario with an optimum counted as an infinite ratio) computed within each stratum.

    `results` are `RunResult` rows or a DataFrame of ``results.csv``; a scenario without a
    difficulty row goes to the stratum ``"unknown"``. Returns a pandas DataFrame with columns
    ``dimension, stratum`` then the `PlannerSummary` fields, sorted by dimension, bin (in
    increasing difficulty order of the values) and planner (in order of first appearance)."""
    import pandas as pd

    from archie_sim.report.summary import SUMMARY_COLUMNS, summarize

    by_name = {d.scenario: d for d in difficulties}
    groups: dict[tuple[str, str], list] = {}
    planners: dict[str, None] = {}
    for row in _as_results(results):
        planners.setdefault(row.planner)
        difficulty = by_name.get(row.scenario)
        for dimension in dimensions:
            label = stratum_of(difficulty, dimension) if difficulty else "unknown"
            groups.setdefault((dimension, label), []).append(row)
    order = list(planners)
    keys = sorted(
        groups,
        key=lambda k: (list(dimensions).index(k[0]), _bin_order(k[1], _EDGES[k[0]]) if k[1] != "unknown" else 2e300),
    )
    records = []
    for dimension, label in keys:
        for summary in summarize(groups[(dimension, label)], order):
            records.append({"dimension": dimension, "stratum": label, **dataclasses.asdict(summary)})
    return pd.DataFrame(records, columns=[*STRATA_COLUMNS, *SUMMARY_COLUMNS])


_TITLES = {
    "n_obstacles": "Number of obstacles",
    "optimal_length_m": "Length of the optimum",
    "narrowest_gap_over_width": "Narrowest gap on the optimal path / robot width",
}


def _summaries(frame) -> list:
    from archie_sim.report.summary import SUMMARY_COLUMNS, PlannerSummary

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


def _display(table) -> list[tuple[str, list[str], list[tuple[str, list[str], object]]]]:
    """Per dimension: its title, the header, and (stratum, displayed cells, summary) rows."""
    from archie_sim.report.summary import display_rows

    blocks = []
    for dimension in dict.fromkeys(table["dimension"]):
        sub = table[table["dimension"] == dimension]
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


def strata_html(table) -> str:
    """The strata tables as self-contained HTML (one table per dimension, a row per stratum
    and planner), styled like the report's summary table."""
    import html

    esc = html.escape
    if table is None or len(table) == 0:
        return "<h2>Difficulty strata</h2>\n<p>No difficulty data.</p>"
    parts = ["<h2>Difficulty strata</h2>", f"<p>{STRATA_NOTE}</p>"]
    for title, header, rows in _display(table):
        parts.append(f"<h3>{esc(title)}</h3>")
        parts.append("<table><tr>" + "".join(f"<th>{esc(h)}</th>" for h in header) + "</tr>")
        previous = None
        for label, cells, summary in rows:
            bad = {2: summary.success_rate < 1, 4: summary.collision_rate > 0, 5: bool(summary.contact_rate)}
            first = esc(label) if label != previous else ""
            previous = label
            parts.append(
                f"<tr><td>{first}</td>"
                + "".join(f"<td class='bad'>{esc(c)}</td>" if bad.get(i) else f"<td>{esc(c)}</td>" for i, c in enumerate(cells))
                + "</tr>"
            )
        parts.append("</table>")
    return "\n".join(parts)


def strata_text(table) -> str:
    """The strata tables as fixed-width text (for a terminal)."""
    if table is None or len(table) == 0:
        return "no difficulty data"
    lines = []
    for title, header, rows in _display(table):
        body = [[label, *cells] for label, cells, _ in rows]
        widths = [max(len(h), *(len(r[i]) for r in body)) for i, h in enumerate(header)]
        lines.append(title)
        lines.append("  ".join(h.ljust(w) for h, w in zip(header, widths)))
        lines.append("  ".join("-" * w for w in widths))
        lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths)) for r in body]
        lines.append("")
    return "\n".join(lines).rstrip()


# ---------------------------------------------------------------------------------------
# A sweep folder


def sweep_difficulty(sweep_dir, write: bool = True) -> list[Difficulty]:
    """Difficulty of every scenario of a sweep, read from its ``paths.jsonl`` (the scenario
    and its optimum's waypoints, as stored by the sweep: no planning again), streamed line
    by line; written to ``DIR/difficulty.csv`` when `write`. The optimum's waypoint polyline
    (arcs replaced by circumscribed polygon pieces) stands for its exact path here."""
    from archie_sim.scenario import scenario_from_dict
    from archie_sim.sweep.folder import SweepDir, read_jsonl

    sweep = SweepDir(sweep_dir)
    pending: dict = {}
    found: dict[str, Difficulty] = {}
    for record in read_jsonl(sweep.paths):
        kind = record.get("kind")
        name = record.get("scenario", "")
        if kind == "scenario":
            pending[name] = scenario_from_dict(record["data"], record.get("file") or name)
        elif kind == "reference" and name in pending:
            scenario = pending.pop(name)
            if record.get("status") == "solved" and len(record.get("waypoints") or []) >= 2:
                plan = Plan(PlanStatus.SOLVED, waypoints=record["waypoints"], length=record.get("length"))
            else:
                plan = Plan.failed(PlanStatus(record.get("status") or "error"))
            found[name] = scenario_difficulty(scenario, plan)
    rows = list(found.values())
    if write:
        write_difficulty(sweep.root / DIFFICULTY_FILE, rows)
    return rows


def sweep_strata(sweep_dir, results=None):
    """The strata table of a sweep folder (results.csv, or the `results` rows already read
    from it, joined with its difficulty)."""
    from archie_sim.results import iter_results

    return strata_table(iter_results(sweep_dir) if results is None else results, sweep_difficulty(sweep_dir))


def strata_section(sweep_dir, results=None) -> str:
    """The report page's strata section for a sweep folder (writes difficulty.csv);
    `results`: its rows when the caller has read them already."""
    return strata_html(sweep_strata(sweep_dir, results))
