"""The report's HTML: a small static site in the sweep folder, no network and no library.

::

    DIR/index.html                 summary, strata, map scenarios grouped by map, worst cases
                                   (highest ratios, every collision, contact and failure),
                                   summary plots, every scenario linked (anchor: its name)
    DIR/runs.html                  every run in one table, sortable and filterable (a few lines
                                   of inline script); ``runs.html?planner=bintree&sort=ratio&desc=1``
                                   opens it filtered and sorted (keys: the columns' ``data-key``)
    DIR/scenarios/<safe>.html      one page per scenario: its picture (when drawn), every
                                   planner's row, links to its trajectory CSVs and its lines of
                                   paths.jsonl, extracted as DIR/scenarios/<safe>.json
    DIR/report.html                with ``single_file``: all of the above in one file, every
                                   picture embedded as a data URI, links as anchors

Pictures are referenced by relative path (``plots/*.png``), so the site works from the folder
(a browser opening ``file://``, or any static server); only ``report.html`` travels alone.
"""

from __future__ import annotations

import base64
import html
import json
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import urlencode

from archie_sim.names import safe_name
from archie_sim.report.summary import PlannerSummary, html_summary, summarize
from archie_sim.results import RunResult
from archie_sim.tables import Cell, cells_table

STYLE = """
body { font-family: sans-serif; margin: 1.5em; color: #222; max-width: 1400px; }
nav { margin: 0 0 1em; padding: 0.4em 0; border-bottom: 1px solid #ccc; }
nav a { margin-right: 1.2em; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em; font-size: 0.9em; }
table { display: block; max-width: 100%; overflow-x: auto; }  /* a wide table scrolls in its own box */
p, li, code { overflow-wrap: anywhere; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.6em; text-align: left; }
th { background: #eee; }
th[data-key] { cursor: pointer; }
th[aria-sort=ascending]::after { content: " \\25b2"; }
th[aria-sort=descending]::after { content: " \\25bc"; }
td.bad { background: #fde0e0; }
figure { display: inline-block; margin: 0.5em; vertical-align: top; }
figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.85em; color: #555; }
code { background: #f4f4f4; padding: 0 0.2em; }
.filters label { margin-right: 1em; white-space: nowrap; }
.names a { margin-right: 0.8em; white-space: nowrap; }
"""

# The run table's script: filter by every control with a data-col (a select matches a cell
# exactly, or one of its words with data-word; a text input matches a part, any case), sort by
# a click on a header (numbers by the cells' data-v), both also from the page's query string.
SCRIPT = """
(function () {
  var t = document.getElementById('runs'); if (!t) return;
  var body = t.tBodies[0], rows = Array.prototype.slice.call(body.rows), heads = t.tHead.rows[0].cells;
  rows.forEach(function (r, i) { r.dataset.i = i; });
  var controls = Array.prototype.slice.call(document.querySelectorAll('[data-col]'));
  function cell(r, k) { var c = r.cells[k]; return c.hasAttribute('data-v') ? c.dataset.v : c.textContent; }
  function filter() {
    var shown = 0;
    rows.forEach(function (r) {
      var ok = controls.every(function (c) {
        var want = c.value, got = cell(r, +c.dataset.col);
        if (!want) return true;
        if (c.tagName === 'INPUT') return got.toLowerCase().indexOf(want.toLowerCase()) >= 0;
        return c.hasAttribute('data-word') ? got.split(' ').indexOf(want) >= 0 : got === want;
      });
      r.hidden = !ok; if (ok) shown++;
    });
    document.getElementById('shown').textContent = shown;
  }
  function sort(k, desc) {
    var num = heads[k].hasAttribute('data-num');
    function key(r) { var v = cell(r, k); return num ? (v === '' ? NaN : Number(v)) : v; }
    rows.sort(function (a, b) {
      var x = key(a), y = key(b), d;
      if (num && (isNaN(x) || isNaN(y))) d = isNaN(x) - isNaN(y);  // empty cells last
      else d = (x < y ? -1 : x > y ? 1 : 0) * (desc ? -1 : 1);
      return d || a.dataset.i - b.dataset.i;
    });
    rows.forEach(function (r) { body.appendChild(r); });
    Array.prototype.forEach.call(heads, function (h) { h.removeAttribute('aria-sort'); });
    heads[k].setAttribute('aria-sort', desc ? 'descending' : 'ascending');
  }
  Array.prototype.forEach.call(heads, function (h, k) {
    if (h.dataset.key) h.addEventListener('click', function () {
      sort(k, h.getAttribute('aria-sort') === 'ascending');
    });
  });
  controls.forEach(function (c) { c.addEventListener('input', filter); c.addEventListener('change', filter); });
  var q = new URLSearchParams(location.search);
  controls.forEach(function (c) { if (q.has(c.name)) c.value = q.get(c.name); });
  Array.prototype.forEach.call(heads, function (h, k) {
    if (q.get('sort') && h.dataset.key === q.get('sort')) sort(k, q.get('desc') === '1');
  });
  filter();
})();
"""

WORST_RATIO_COUNT = 20  # the index lists the runs with the highest ratio, this many
LIST_LIMIT = 200  # the index lists at most this many collisions, contacts or failures each
NO_MAP = ""  # the map key of a scenario without a map
NONE = "(none)"  # the run table's map filter value for the scenarios without a map


@dataclass
class ScenarioLines:
    """Where a scenario is in paths.jsonl: its lines (1-based numbers and byte offsets), its
    file and the map it names (resolved path; `NO_MAP` for none)."""

    lines: list[int] = field(default_factory=list)
    offsets: list[int] = field(default_factory=list)
    file: str = ""
    map_key: str = NO_MAP


def scan_paths(path: Path) -> dict[str, ScenarioLines]:
    """One streamed pass over paths.jsonl (a truncated last line is skipped): per scenario,
    its line numbers and offsets, file and map. Memory: a few integers per line."""
    found: dict[str, ScenarioLines] = {}
    if not Path(path).exists():
        return found
    with open(path, "rb") as handle:
        offset = 0
        for number, line in enumerate(handle, start=1):
            start, offset = offset, offset + len(line)
            if not line.endswith(b"\n"):
                break
            try:
                record = json.loads(line)
            except ValueError:
                continue
            if not isinstance(record, dict):
                continue
            entry = found.setdefault(str(record.get("scenario", "")), ScenarioLines())
            entry.lines.append(number)
            entry.offsets.append(start)
            if record.get("kind") == "scenario":
                entry.file = str(record.get("file") or "")
                entry.map_key = _map_key(entry.file, (record.get("data") or {}).get("map"))
    return found


def _map_key(source: str, block) -> str:
    """The resolved path of the map a scenario names (relative to the scenario's file, as
    the scenario reader resolves it), or `NO_MAP`."""
    if not isinstance(block, dict) or not isinstance(block.get("file"), str):
        return NO_MAP
    path = Path(block["file"])
    if not path.is_absolute() and source and not source.startswith("<"):
        path = Path(source).parent / path
    return os.path.normpath(str(path))


def map_labels(keys) -> dict[str, str]:
    """A short label per map key: the map file's stem, with its folder where two maps share
    a stem."""
    keys = sorted({k for k in keys if k != NO_MAP})
    stems = [Path(k).stem for k in keys]
    return {
        k: stem if stems.count(stem) == 1 else f"{stem} ({Path(k).parent.name or '.'})" for k, stem in zip(keys, stems)
    }


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" + ("" if n == 1 else "s")


def _rel(path: Path, root: Path) -> str:
    return Path(os.path.relpath(path, root)).as_posix()


def _num(value, digits: int) -> Cell:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return Cell("", sort="")
    if isinstance(value, float) and math.isinf(value):
        return Cell("inf" if value > 0 else "-inf", sort="Infinity" if value > 0 else "-Infinity")
    return Cell(f"{value:.{digits}f}", sort=repr(float(value)))


def flags(row: RunResult) -> str:
    """Words naming what is wrong with a run: ``failed``, ``collides``, ``contact``,
    ``sim-<status>`` (a simulation that neither reached the goal nor touched)."""
    words = []
    if not row.solved:
        words.append("failed")
    if row.collides:
        words.append("collides")
    if row.sim_touched:
        words.append("contact")
    elif row.simulated and row.sim_status.value not in ("reached",):
        words.append(f"sim-{row.sim_status.value}")
    return " ".join(words)


# Columns added to results.csv by other parts of archie-sim, shown when some row has a value:
# (attribute, title, digits).
OPTIONAL_COLUMNS = (
    ("true_optimal_length_m", "true optimum m", 3),
    ("true_ratio", "true ratio", 4),
    ("true_min_clearance_m", "true clearance m", 3),
)


@dataclass(frozen=True)
class Column:
    key: str  # data-key, the query-string name
    title: str
    cell: Callable[[RunResult], Cell | str]
    numeric: bool = False
    filter: str = ""  # "text", "select", "word" (a select matching one word of the cell)


def run_columns(rows: Sequence[RunResult], map_of: Callable[[str], str], link: Callable[[str], str]) -> list[Column]:
    """The run table's columns; `map_of` gives a scenario's map label, `link` its page."""

    def status_cell(r: RunResult) -> Cell:
        return Cell(r.status.value, bad=not r.solved)

    columns = [
        Column("scenario", "scenario", lambda r: Cell(r.scenario, href=link(r.scenario)), filter="text"),
        Column("map", "map", lambda r: Cell(map_of(r.scenario), sort=map_of(r.scenario) or NONE), filter="select"),
        Column("planner", "planner", lambda r: r.planner, filter="select"),
        Column("status", "status", status_cell, filter="select"),
        Column("flags", "flags", lambda r: Cell(flags(r), bad=bool(flags(r))), filter="word"),
        Column("ratio", "ratio", lambda r: _num(r.ratio, 4), numeric=True),
        Column("length", "path m", lambda r: _num(r.path_length_m, 3), numeric=True),
        Column("optimum", "optimum m", lambda r: _num(r.optimal_length_m, 3), numeric=True),
    ]
    for attr, title, digits in OPTIONAL_COLUMNS:
        if any(getattr(r, attr, None) is not None for r in rows):
            columns.append(Column(attr, title, lambda r, a=attr, d=digits: _num(getattr(r, a, None), d), numeric=True))
    columns += [
        Column("plan_ms", "plan ms", lambda r: _num(r.plan_ms_median, 2), numeric=True),
        Column("clearance", "clearance m", lambda r: _num(r.min_clearance_m, 3), numeric=True),
        Column("sim", "sim", lambda r: r.sim_status.value, filter="select"),
        Column("contacts", "contacts", lambda r: Cell(str(r.sim_contacts), sort=str(r.sim_contacts)), numeric=True),
        Column("sim_clearance", "sim clearance m", lambda r: _num(r.sim_min_clearance_m, 3), numeric=True),
        Column("tracking", "tracking m", lambda r: _num(r.tracking_error_max_m, 3), numeric=True),
        Column("error", "error", lambda r: r.error[:200]),
    ]
    return columns


def _table(rows: Sequence[RunResult], columns: Sequence[Column], table_id: str | None = None) -> str:
    return cells_table(
        [c.title for c in columns],
        [[c.cell(r) for c in columns] for r in rows],
        table_id=table_id,
        keys=[c.key for c in columns] if table_id else None,
        numeric={c.title for c in columns if c.numeric},
    )


def _filters(rows: Sequence[RunResult], columns: Sequence[Column]) -> str:
    esc = html.escape
    parts = ["<p class='filters'>"]
    for k, c in enumerate(columns):
        if c.filter == "text":
            parts.append(
                f"<label>{esc(c.title)} <input type='search' name='{esc(c.key)}' data-col='{k}' "
                f"placeholder='part of the name'></label>"
            )
        elif c.filter in ("select", "word"):
            cells = [c.cell(r) for r in rows]
            values = [(t.text if t.sort is None else t.sort) if isinstance(t, Cell) else t for t in cells]
            if c.filter == "word":
                values = [w for v in values for w in v.split()]
            choices = sorted(set(values))
            if c.key == "map" and choices == [NONE]:
                continue  # no map scenario: no map filter
            options = "".join(f"<option value='{esc(v)}'>{esc(v)}</option>" for v in choices)
            word = " data-word" if c.filter == "word" else ""
            parts.append(
                f"<label>{esc(c.title)} <select name='{esc(c.key)}' data-col='{k}'{word}>"
                f"<option value=''>all</option>{options}</select></label>"
            )
    parts.append(f"<span><b id='shown'>{len(rows)}</b> of {len(rows)} runs shown</span></p>")
    return "".join(parts)


def _page(title: str, body: Sequence[str], depth: int = 0, extra_nav: Sequence[str] = (), nav=None) -> str:
    esc = html.escape
    up = "../" * depth
    if nav is None:
        nav = [f"<a href='{up}index.html'>Summary</a>", f"<a href='{up}runs.html'>All runs</a>"]
    nav = [*nav, *extra_nav]
    return "\n".join(
        [
            "<!DOCTYPE html>",
            "<html lang='en'><head><meta charset='utf-8'>",
            f"<title>{esc(title)}</title>",
            f"<style>{STYLE}</style></head><body>",
            f"<nav>{''.join(nav)}</nav>",
            *body,
            "</body></html>",
            "",
        ]
    )


def _meta_paragraph(meta: dict | None) -> str:
    if not meta:
        return ""
    esc = html.escape
    git = meta.get("git") or {}
    commit = git.get("commit", "?")[:12] + (" (modified)" if git.get("dirty") else "") if git else "not a git checkout"
    return (
        f"<p><code>{esc(' '.join(map(str, meta.get('command', []))))}</code><br>"
        f"archie-sim {esc(str(meta.get('archie_sim_version', '?')))}, commit {esc(commit)}; "
        f"{esc(str(meta.get('scenario_count', '?')))} scenarios; simulation: "
        f"{'yes' if meta.get('simulate') else 'no'}; started {esc(str(meta.get('started')))}, "
        f"finished {esc(str(meta.get('finished')))}; {esc(str(meta.get('cpu', '')))}</p>"
    )


class Site:
    """What every page needs: the rows by scenario, each scenario's map and lines of
    paths.jsonl, its picture, and how one page links to another (files, or anchors in the
    single file)."""

    def __init__(self, sweep, rows, planners, scenario_plots, single: bool = False):
        self.sweep = sweep
        self.rows = list(rows)
        self.planners = list(planners)
        self.single = single
        self.by_scenario: dict[str, list[RunResult]] = {}
        for row in self.rows:
            self.by_scenario.setdefault(row.scenario, []).append(row)
        self.names = list(self.by_scenario)
        self.lines = scan_paths(sweep.paths)
        labels = map_labels(entry.map_key for entry in self.lines.values())
        self.map_label = {
            name: labels.get(self.lines[name].map_key, "") if name in self.lines else "" for name in self.names
        }
        self.pictures = {name: (png, caption) for name, png, caption in scenario_plots if png.exists()}
        self._columns: dict[int, list[Column]] = {}

    def map_of(self, name: str) -> str:
        return self.map_label.get(name, "")

    def link(self, name: str, depth: int = 0) -> str:
        """The link to a scenario's page from a page `depth` folders down."""
        if self.single:
            return f"#s-{safe_name(name)}"
        return ("" if depth else "scenarios/") + f"{safe_name(name)}.html"

    def image(self, png: Path, depth: int = 0) -> str:
        if self.single:
            return "data:image/png;base64," + base64.b64encode(png.read_bytes()).decode("ascii")
        return ("../" * depth) + _rel(png, self.sweep.root)

    def runs_link(self, query: str = "") -> str:
        return "#sec-runs" if self.single else "runs.html" + (f"?{query}" if query else "")

    def columns(self, depth: int = 0) -> list[Column]:
        """The run table's columns for a page `depth` folders down (made once per depth)."""
        if depth not in self._columns:
            self._columns[depth] = run_columns(self.rows, self.map_of, lambda name: self.link(name, depth))
        return self._columns[depth]

    # ------------------------------------------------------------------ parts of pages

    def maps_section(self) -> list[str]:
        esc = html.escape
        groups: dict[str, list[str]] = {}
        for name in self.names:
            if self.map_of(name):
                groups.setdefault(self.map_of(name), []).append(name)
        if not groups:
            return []
        parts = [
            "<h2 id='sec-maps'>Map scenarios by map</h2>",
            "<p>Scenarios that name a ROS map, grouped by their map: the summary of each map's runs "
            "and its scenarios.</p>",
        ]
        for label in sorted(groups):
            names = groups[label]
            rows = [r for n in names for r in self.by_scenario[n]]
            key = self.lines[names[0]].map_key if names[0] in self.lines else ""
            query = urlencode({"map": label})
            parts.append(f"<h3 id='map-{esc(safe_name(label))}'>{esc(label)}</h3>")
            parts.append(
                f"<p><code>{esc(key)}</code>: {_count(len(names), 'scenario')}, {_count(len(rows), 'run')} "
                f"(<a href='{esc(self.runs_link(query))}'>in the run table</a>)</p>"
            )
            parts.append(html_summary(summarize(rows, [p for p in self.planners if any(r.planner == p for r in rows)])))
        return parts

    def worst_section(self, depth: int = 0) -> list[str]:
        esc = html.escape
        columns = self.columns(depth)
        ratio = sorted(
            (r for r in self.rows if r.solved and r.ratio is not None),
            key=lambda r: (-r.ratio, r.scenario, r.planner),
        )[:WORST_RATIO_COUNT]
        parts = ["<h2 id='sec-worst'>Worst cases</h2>"]
        lists = [
            (f"The {len(ratio)} runs with the highest ratio", ratio, "sort=ratio&desc=1"),
            (
                "Every collision (a planned path entering a planning disk)",
                [r for r in self.rows if r.collides],
                "flags=collides",
            ),
            ("Every contact in simulation", [r for r in self.rows if r.sim_touched], "flags=contact"),
            ("Every failure (not solved)", [r for r in self.rows if not r.solved], "flags=failed"),
        ]
        for title, rows, query in lists:
            shown = rows[:LIST_LIMIT]
            more = f", the first {len(shown)} shown" if len(shown) < len(rows) else ""
            parts.append(
                f"<h3>{esc(title)}: {len(rows)}{more} "
                f"<small>(<a href='{esc(self.runs_link(query))}'>in the run table</a>)</small></h3>"
            )
            parts.append(_table(shown, columns) if shown else "<p>None.</p>")
        return parts

    def scenario_index(self, depth: int = 0) -> list[str]:
        """Every scenario linked, grouped by map; each link's id is the scenario's name (the
        anchors of earlier reports, ``index.html#NAME``)."""
        esc = html.escape
        groups: dict[str, list[str]] = {}
        for name in self.names:
            groups.setdefault(self.map_of(name), []).append(name)
        parts = [f"<h2 id='sec-scenarios'>Scenarios ({len(self.names)}, {len(self.pictures)} pictures)</h2>"]
        for label in sorted(groups, key=lambda g: (g != "", g)):
            names = groups[label]
            title = f"map {label}" if label else ("scenarios without a map" if len(groups) > 1 else "")
            if title:
                parts.append(f"<h3>{esc(title)} ({len(names)})</h3>")
            links = "".join(
                f"<a id='{esc(name)}' href='{esc(self.link(name, depth))}'>{esc(name)}"
                f"{'' if name in self.pictures else '*'}</a> "
                for name in names
            )
            parts.append(f"<p class='names'>{links}</p>")
        if len(self.pictures) < len(self.names):
            parts.append("<p>* no picture drawn (see <code>--plots</code>); its page has its rows and files.</p>")
        return parts

    def scenario_body(self, name: str, depth: int) -> list[str]:
        esc = html.escape
        sweep, rows = self.sweep, self.by_scenario[name]
        entry = self.lines.get(name, ScenarioLines())
        parts = []
        facts = []
        if self.map_of(name):
            facts.append(f"map <b>{esc(self.map_of(name))}</b> (<code>{esc(entry.map_key)}</code>)")
        if entry.file or rows[0].file:
            facts.append(f"scenario file <code>{esc(entry.file or rows[0].file)}</code>")
        facts.append(f"{rows[0].n_obstacles} obstacles")
        parts.append("<p>" + "; ".join(facts) + "</p>")
        if name in self.pictures:
            png, caption = self.pictures[name]
            parts.append(
                f"<figure><img src='{esc(self.image(png, depth))}' alt='{esc(name)}'>"
                f"<figcaption>{esc(caption)}</figcaption></figure>"
            )
        else:
            parts.append("<p>No picture drawn for this scenario (see <code>--plots</code>).</p>")
        columns = [c for c in self.columns(depth) if c.key not in ("scenario", "map")]
        parts.append(_table(rows, columns))
        files = []
        for row in rows:
            file = sweep.trajectory_file(name, row.planner)
            if file.is_file():
                relative = _rel(file, sweep.root)
                if self.single:
                    files.append(f"<li>{esc(row.planner)}: <code>{esc(relative)}</code> (in the sweep folder)</li>")
                else:
                    files.append(f"<li><a href='../{esc(relative)}'>{esc(row.planner)}: {esc(relative)}</a></li>")
        if files:
            parts.append("<h3>Executed trajectories (CSV: t s, x m, y m, yaw rad)</h3><ul>" + "".join(files) + "</ul>")
        if entry.lines:
            numbers = ", ".join(map(str, entry.lines))
            if self.single:
                parts.append(f"<p><code>paths.jsonl</code> lines {numbers} (in the sweep folder).</p>")
            else:
                extract = f"{safe_name(name)}.json"
                parts.append(
                    f"<p><code>paths.jsonl</code> lines {numbers}: the scenario, its optimum and every path, "
                    f"extracted as <a href='{esc(extract)}'>{esc(extract)}</a>.</p>"
                )
        return parts

    def write_extract(self, name: str, path: Path) -> None:
        """The scenario's lines of paths.jsonl as one JSON document a browser can open
        (``records``: the lines themselves, verbatim, one per line)."""
        entry = self.lines.get(name) or ScenarioLines()
        records = []
        if entry.offsets:
            with open(self.sweep.paths, "rb") as handle:
                for offset in entry.offsets:
                    handle.seek(offset)
                    records.append(handle.readline().rstrip(b"\n").decode("utf-8"))
        head = json.dumps({"scenario": name, "source": "paths.jsonl", "lines": entry.lines})[:-1]
        path.write_text(head + ', "records": [\n' + ",\n".join(records) + "\n]}\n")


def write_site(
    sweep,
    rows: Sequence[RunResult],
    planners: Sequence[str],
    table: Sequence[PlannerSummary],
    summary_plots: Sequence[tuple[str, Path]],
    scenario_plots: Sequence[tuple[str, Path, str]],
    meta: dict | None,
    note: str = "",
    sections: Sequence[str] = (),
    single_file: bool = False,
) -> Path:
    """Write index.html, runs.html and scenarios/ into the sweep folder (`sweep`: a
    `SweepDir`), and with `single_file` also report.html; return index.html's path.
    `summary_plots`: (title, png); `scenario_plots`: (scenario, png, caption): only images
    that exist are referenced. `sections`: ready-made HTML blocks placed after the summary
    (e.g. the difficulty strata of `archie_sim.report.strata.strata_section`)."""
    site = Site(sweep, rows, planners, scenario_plots)
    sweep.pages.mkdir(parents=True, exist_ok=True)
    sweep.index.write_text(
        _page("archie-sim sweep report", _index_body(site, table, summary_plots, meta, note, sections))
    )
    sweep.runs_page.write_text(_page("archie-sim: every run", _runs_body(site)))
    for k, name in enumerate(site.names):
        nav = []
        if k:
            nav.append(f"<a href='{html.escape(site.link(site.names[k - 1], 1))}'>previous</a>")
        if k + 1 < len(site.names):
            nav.append(f"<a href='{html.escape(site.link(site.names[k + 1], 1))}'>next</a>")
        body = [f"<h1>{html.escape(name)}</h1>", *site.scenario_body(name, 1)]
        sweep.scenario_page(name).write_text(_page(f"archie-sim: {name}", body, depth=1, extra_nav=nav))
        site.write_extract(name, sweep.scenario_extract(name))
    if single_file:
        write_single_file(sweep, rows, planners, table, summary_plots, scenario_plots, meta, note, sections)
    return sweep.index


def _index_body(site: Site, table, summary_plots, meta, note, sections) -> list[str]:
    esc = html.escape
    parts = ["<h1>archie-sim sweep report</h1>", _meta_paragraph(meta)]
    parts.append("<h2 id='sec-summary'>Summary per planner</h2>")
    parts.append(html_summary(table))
    parts.append(
        "<p>Rates are over all runs (contact: over simulated runs). Ratio quantiles count a "
        "failure on a scenario that has an optimum as an infinite ratio. Columns are in "
        f"<code>summary.csv</code>; every run is in <code>results.csv</code> and in "
        f"<a href='{esc(site.runs_link())}'>the run table</a>.</p>"
    )
    if note:
        parts.append(f"<p>{esc(note)}</p>")
    parts.extend(sections)
    parts.extend(site.maps_section())
    parts.extend(site.worst_section())
    plots = [(t, p) for t, p in summary_plots if p.exists()]
    if plots:
        parts.append("<h2 id='sec-plots'>Summary plots</h2>")
        for title, png in plots:
            parts.append(
                f"<figure><img src='{esc(site.image(png))}' alt='{esc(title)}'>"
                f"<figcaption>{esc(title)}</figcaption></figure>"
            )
    parts.extend(site.scenario_index())
    return parts


def _runs_body(site: Site) -> list[str]:
    columns = site.columns()
    return [
        "<h1 id='sec-runs'>Every run</h1>",
        "<p>One row per scenario and planner (the rows of <code>results.csv</code>). Click a column's title to "
        "sort by it (again to reverse); the filters combine. Flags: <code>failed</code> (not solved), "
        "<code>collides</code> (the planned path enters a planning disk), <code>contact</code> (touched an "
        "obstacle in simulation), <code>sim-STATUS</code> (a simulation that did not reach the goal).</p>",
        _filters(site.rows, columns),
        _table(site.rows, columns, table_id="runs"),
        f"<script>{SCRIPT}</script>",
    ]


def write_single_file(sweep, rows, planners, table, summary_plots, scenario_plots, meta, note="", sections=()) -> Path:
    """``report.html``: the index, the run table and every scenario in one file, pictures
    embedded as data URIs and links as anchors (for a CI artefact: it needs nothing else)."""
    esc = html.escape
    site = Site(sweep, rows, planners, scenario_plots, single=True)
    body = _index_body(site, table, summary_plots, meta, note, sections)
    body += _runs_body(site)
    body.append("<h1 id='sec-pages'>Scenario by scenario</h1>")
    for name in site.names:
        body.append(f"<h2 id='s-{esc(safe_name(name))}'>{esc(name)}</h2>")
        body.extend(site.scenario_body(name, 0))
    nav = [
        "<a href='#sec-summary'>Summary</a>",
        "<a href='#sec-runs'>All runs</a>",
        "<a href='#sec-pages'>Scenarios</a>",
    ]
    sweep.single_file.write_text(_page("archie-sim sweep report (one file)", body, nav=nav))
    return sweep.single_file
