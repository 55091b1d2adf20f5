"""The summary table: one row per planner config, failures counted, never averaged away.

Rates are over all runs of the planner (``runs``), except `contact_rate`, which is over the
simulated runs. Ratio quantiles are over the runs whose scenario has an optimum; a run that
did not solve such a scenario counts as an infinite ratio, so a planner failing more than 5 %
of them shows ``inf`` as its 95th percentile.
"""

from __future__ import annotations

import csv
import math
from collections import Counter
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from archie_sim.results import RunResult, format_cell


@dataclass(frozen=True)
class PlannerSummary:
    planner: str
    runs: int
    solved: int
    success_rate: float
    failures: str  # e.g. "aborted=2 limit=1" (statuses other than solved)
    collisions: int
    collision_rate: float
    sim_runs: int
    contacts: int
    contact_rate: float | None
    ratio_median: float | None
    ratio_p95: float | None
    plan_ms_median: float | None


SUMMARY_COLUMNS = tuple(f.name for f in fields(PlannerSummary))


def _quantile(values: Sequence[float], q: float) -> float | None:
    if not values:
        return None
    return float(np.quantile(np.asarray(values, dtype=float), q, method="inverted_cdf"))


def summarize(rows: Iterable[RunResult], order: Sequence[str] | None = None) -> list[PlannerSummary]:
    groups: dict[str, list[RunResult]] = {}
    for row in rows:
        groups.setdefault(row.planner, []).append(row)
    labels = [p for p in (order or []) if p in groups] + sorted(p for p in groups if p not in (order or []))
    table = []
    for label in labels:
        runs = groups[label]
        n = len(runs)
        solved = sum(r.solved for r in runs)
        failures = Counter(r.status for r in runs if not r.solved)
        collisions = sum(r.solved and r.collides for r in runs)
        simulated = [r for r in runs if r.sim_status not in ("skipped", "")]
        contacts = sum(r.sim_touched for r in simulated)
        ratios = [
            (r.ratio if r.solved and r.ratio is not None else math.inf)
            for r in runs
            if r.optimal_length_m is not None
        ]
        times = [r.plan_ms_median for r in runs if r.plan_ms_median is not None]
        table.append(
            PlannerSummary(
                planner=label,
                runs=n,
                solved=solved,
                success_rate=solved / n,
                failures=" ".join(f"{k}={v}" for k, v in sorted(failures.items())),
                collisions=collisions,
                collision_rate=collisions / n,
                sim_runs=len(simulated),
                contacts=contacts,
                contact_rate=contacts / len(simulated) if simulated else None,
                ratio_median=_quantile(ratios, 0.5),
                ratio_p95=_quantile(ratios, 0.95),
                plan_ms_median=float(np.median(times)) if times else None,
            )
        )
    return table


SIGNIFICANT = 6  # significant digits of summary.csv's floats


def write_summary_csv(path: Path, table: Sequence[PlannerSummary]) -> None:
    with open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=SUMMARY_COLUMNS)
        writer.writeheader()
        for row in table:
            writer.writerow({k: format_cell(v, SIGNIFICANT) for k, v in asdict(row).items()})


def _show(value, kind: str) -> str:
    if value is None:
        return "-"
    if kind == "rate":
        return f"{100 * value:.1f}%"
    if kind == "ratio":
        return "inf" if math.isinf(value) else f"{value:.4f}"
    if kind == "ms":
        return f"{value:.2f}"
    return str(value)


DISPLAY = (
    ("planner", "planner", "text"),
    ("runs", "runs", "text"),
    ("success", "success_rate", "rate"),
    ("failures", "failures", "text"),
    ("collide", "collision_rate", "rate"),
    ("contact", "contact_rate", "rate"),
    ("ratio med", "ratio_median", "ratio"),
    ("ratio p95", "ratio_p95", "ratio"),
    ("plan ms med", "plan_ms_median", "ms"),
)


def display_rows(table: Sequence[PlannerSummary]) -> tuple[list[str], list[list[str]]]:
    header = [title for title, _, _ in DISPLAY]
    body = [[_show(getattr(row, name), kind) or "-" for _, name, kind in DISPLAY] for row in table]
    for line in body:
        line[3] = line[3] or "-"
    return header, body


def format_table(table: Sequence[PlannerSummary]) -> str:
    """The summary as fixed-width text (what `sweep` and `report` print)."""
    header, body = display_rows(table)
    widths = [max(len(h), *(len(r[i]) for r in body)) if body else len(h) for i, h in enumerate(header)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths)), "  ".join("-" * w for w in widths)]
    lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths)) for r in body]
    return "\n".join(lines)
