"""The closed-loop columns of a sweep, per planner: success where a path exists, contacts,
executed ratio and replan time (the report's closed-loop section and its printed table).

A run *succeeds* when it reached the goal without touching anything (``sim_status`` is
``reached``); "where a path exists" counts the runs whose full-knowledge optimum exists
(``optimal_length_m`` set). Units: milliseconds for ``_ms``.
"""

from __future__ import annotations

import statistics
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from archie_sim.results import RunResult
from archie_sim.sim.status import SimStatus
from archie_sim.tables import html_table


@dataclass(frozen=True)
class ClosedLoopSummary:
    """One planner's closed-loop runs: `runs`, `with_path` (runs with a full-knowledge
    optimum), `reached` (of those, reached without contact), `contact_runs` (runs that
    touched an obstacle) and their `contact_ticks`, the `executed_ratio` median and maximum
    (runs that reached the goal), the median of the runs' `replans`, the median of their
    median planning call time and the largest call time (ms, wall), and the largest call in
    CPU time of its process (ms; what a call cost whatever else the machine ran)."""

    planner: str
    runs: int
    with_path: int
    reached: int
    contact_runs: int
    contact_ticks: int
    ratio_median: float | None
    ratio_max: float | None
    replans_median: float | None
    replan_ms_median: float | None
    replan_ms_max: float | None
    replan_cpu_ms_max: float | None = None

    @property
    def success(self) -> float | None:
        """Share of the runs with a path that reached the goal without contact."""
        return self.reached / self.with_path if self.with_path else None


def summarize_closed_loop(rows: Iterable[RunResult], order: Sequence[str] = ()) -> list[ClosedLoopSummary]:
    """One `ClosedLoopSummary` per planner, in `order` then as found; empty unless some row is
    closed-loop. Every row counts then (a sweep is closed-loop or not as a whole): a run
    stopped at the sweep's time limit has no closed-loop columns and counts as a failure."""
    rows = list(rows)
    if not any(row.closed_loop for row in rows):
        return []
    groups: dict[str, list[RunResult]] = {}
    for row in rows:
        groups.setdefault(row.planner, []).append(row)
    names = [p for p in order if p in groups] + [p for p in groups if p not in order]
    table = []
    for name in names:
        group = groups[name]
        with_path = [r for r in group if r.optimal_length_m is not None]
        reached = [r for r in with_path if r.sim_status is SimStatus.REACHED]
        ratios = [r.executed_ratio for r in group if r.sim_status is SimStatus.REACHED and r.executed_ratio is not None]
        medians = [r.replan_ms_median for r in group if r.replan_ms_median is not None]
        maxima = [r.replan_ms_max for r in group if r.replan_ms_max is not None]
        cpu = [r.replan_cpu_ms_max for r in group if r.replan_cpu_ms_max is not None]
        replans = [r.replans for r in group if r.replans is not None]
        table.append(
            ClosedLoopSummary(
                planner=name,
                runs=len(group),
                with_path=len(with_path),
                reached=len(reached),
                contact_runs=sum(1 for r in group if r.sim_touched),
                contact_ticks=sum(r.sim_contacts for r in group),
                ratio_median=statistics.median(ratios) if ratios else None,
                ratio_max=max(ratios) if ratios else None,
                replans_median=statistics.median(replans) if replans else None,
                replan_ms_median=statistics.median(medians) if medians else None,
                replan_ms_max=max(maxima) if maxima else None,
                replan_cpu_ms_max=max(cpu) if cpu else None,
            )
        )
    return table


HEADER = (
    "planner",
    "runs",
    "with path",
    "success",
    "contact runs",
    "contact ticks",
    "exec ratio median",
    "exec ratio max",
    "replans median",
    "replan ms median",
    "replan ms max",
    "replan cpu ms max",
)


def _cells(s: ClosedLoopSummary) -> list[str]:
    def num(value, fmt):
        return "-" if value is None else format(value, fmt)

    success = "-" if s.success is None else f"{100 * s.success:.1f}% ({s.reached}/{s.with_path})"
    return [
        s.planner,
        str(s.runs),
        str(s.with_path),
        success,
        str(s.contact_runs),
        str(s.contact_ticks),
        num(s.ratio_median, ".4f"),
        num(s.ratio_max, ".4f"),
        num(s.replans_median, "g"),
        num(s.replan_ms_median, ".2f"),
        num(s.replan_ms_max, ".2f"),
        num(s.replan_cpu_ms_max, ".2f"),
    ]


def format_closed_loop(table: Sequence[ClosedLoopSummary]) -> str:
    """A fixed-width text table ('' without closed-loop rows)."""
    if not table:
        return ""
    rows = [list(HEADER)] + [_cells(s) for s in table]
    widths = [max(len(r[i]) for r in rows) for i in range(len(HEADER))]
    return "\n".join("  ".join(cell.ljust(w) for cell, w in zip(row, widths)).rstrip() for row in rows)


def closed_loop_html(table: Sequence[ClosedLoopSummary]) -> str:
    """The closed-loop section of a `summarize_closed_loop` table ('' without rows)."""
    if not table:
        return ""
    return (
        "<h2>Closed loop</h2>"
        "<p>The robot mapped what its range sensor saw and planned again as it walked. Success: reached the goal "
        "without contact, over the runs whose full-knowledge optimum exists; executed ratio: executed length over "
        "that optimum (runs that reached the goal); replan ms: wall time of one planning call.</p>"
        + html_table(HEADER, [_cells(s) for s in table])
    )
