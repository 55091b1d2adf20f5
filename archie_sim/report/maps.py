"""The report's map section: per map and planner, success and the ratio to the map's own
optimum (`true_ratio`), and the circle model's own cost (`model_cost`, per scenario).

Map scenarios are told apart by the ``map`` block of their stored scenario (paths.jsonl, as
`archie_sim.sweep.folder.ArtifactIndex.maps` reads it); a map is named by its file's stem.
Quantiles are the inverted-CDF ones of the summary; a run that did not solve a scenario with a
true optimum counts as an infinite `true_ratio`, as in the summary's ratio.
"""

from __future__ import annotations

import html
import math

from archie_sim.report.summary import quantile
from archie_sim.results import RunResult
from archie_sim.tables import html_table, text_table

MAP_COLUMNS = (
    "map",
    "planner",
    "runs",
    "solved",
    "success",
    "true_ratio_median",
    "true_ratio_p95",
    "model_cost_median",
)


def map_table(rows, maps: dict[str, str]) -> list[dict]:
    """One dict per (map, planner), in order of first appearance."""
    groups: dict[tuple[str, str], list[RunResult]] = {}
    for row in rows:
        name = maps.get(row.scenario)
        if name is not None:
            groups.setdefault((name, row.planner), []).append(row)
    table = []
    for (name, planner), group in groups.items():
        solved = sum(r.solved for r in group)
        ratios = [
            r.true_ratio if (r.solved and r.true_ratio is not None) else math.inf
            for r in group
            if r.true_optimal_length_m is not None
        ]
        costs = {r.scenario: r.model_cost for r in group if r.model_cost is not None}
        table.append(
            {
                "map": name,
                "planner": planner,
                "runs": len(group),
                "solved": solved,
                "success": solved / len(group),
                "true_ratio_median": quantile(ratios, 0.5),
                "true_ratio_p95": quantile(ratios, 0.95),
                "model_cost_median": quantile(list(costs.values()), 0.5),
            }
        )
    return table


def _cells(entry: dict) -> list[str]:
    def num(v, digits=4):
        return "-" if v is None else ("inf" if math.isinf(v) else f"{v:.{digits}f}")

    return [
        entry["map"],
        entry["planner"],
        str(entry["runs"]),
        str(entry["solved"]),
        f"{100.0 * entry['success']:.1f}%",
        num(entry["true_ratio_median"]),
        num(entry["true_ratio_p95"]),
        num(entry["model_cost_median"]),
    ]


def format_map_table(table: list[dict]) -> str:
    return text_table(list(MAP_COLUMNS), [_cells(e) for e in table])


def maps_html(table: list[dict]) -> str:
    """The HTML block of a `map_table` (empty without map scenarios)."""
    if not table:
        return ""
    note = (
        "Scores against each map's own optimum: the exact shortest path of the robot's disk "
        "(hip/2 + margin) among the occupied cells. true_ratio = path length / true optimum "
        "(p95 inf: more than 5 % unsolved); model_cost = the circle model's optimum / true optimum."
    )
    return "<h2>Maps</h2><p>" + html.escape(note) + "</p>" + html_table(list(MAP_COLUMNS), [_cells(e) for e in table])
