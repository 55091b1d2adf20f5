"""The summary table: one row per planner config, failures counted, never averaged away.

Rates are over all runs of the planner (``runs``), except `contact_rate`, which is over the
simulated runs. Ratio quantiles are over the runs whose scenario has an optimum; a run that
did not solve such a scenario counts as an infinite ratio, so a planner failing more than 5 %
of them shows ``inf`` as its 95th percentile.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np
import pandas as pd

from archie_sim.results import RunResult, format_cell
from archie_sim.tables import html_table, text_table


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


def quantile(values, q: float) -> float | None:
    """The inverted-CDF `q`-quantile of `values` (the smallest value with at least a share
    `q` of them at or below it), or None when there are none."""
    values = np.asarray(values, dtype=float)
    if not len(values):
        return None
    return float(np.quantile(values, q, method="inverted_cdf"))


def runs_frame(rows: Iterable[RunResult]) -> pd.DataFrame:
    """One line per run with what the summary counts: ``scenario``, ``planner``, ``status``,
    ``solved``, ``collides`` (a solved path that collides), ``simulated``, ``touched`` (a
    simulated run that touched), ``ratio`` (NaN where the scenario has no optimum, ``inf``
    for a run that did not solve one that has) and ``plan_ms`` (NaN where not timed)."""
    records = []
    for r in rows:
        simulated = r.simulated
        ratio = math.nan
        if r.optimal_length_m is not None:
            ratio = r.ratio if r.solved and r.ratio is not None else math.inf
        records.append(
            (
                r.scenario,
                r.planner,
                r.status,
                r.solved,
                r.solved and r.collides,
                simulated,
                simulated and r.sim_touched,
                ratio,
                math.nan if r.plan_ms_median is None else r.plan_ms_median,
            )
        )
    columns = ["scenario", "planner", "status", "solved", "collides", "simulated", "touched", "ratio", "plan_ms"]
    return pd.DataFrame.from_records(records, columns=columns)


def summarize_frame(frame: pd.DataFrame, order: Sequence[str] | None = None) -> list[PlannerSummary]:
    """The summary of a `runs_frame`, one `PlannerSummary` per planner: those of `order`
    first (in that order), then the others by name."""
    if frame.empty:
        return []
    groups = frame.groupby("planner", sort=False)
    counts = groups[["solved", "collides", "simulated", "touched"]].sum()
    sizes = groups.size()
    failures = frame[~frame["solved"]].groupby(["planner", "status"]).size()
    present = set(sizes.index)
    labels = [p for p in (order or []) if p in present] + sorted(p for p in present if p not in (order or []))
    table = []
    for label in labels:
        n = int(sizes[label])
        solved, collisions, simulated, contacts = (int(counts.at[label, c]) for c in counts.columns)
        group = groups.get_group(label)
        ratios = group["ratio"].dropna().to_numpy()
        times = group["plan_ms"].dropna().to_numpy()
        failed = failures[label] if label in failures.index.get_level_values(0) else {}
        table.append(
            PlannerSummary(
                planner=label,
                runs=n,
                solved=solved,
                success_rate=solved / n,
                failures=" ".join(f"{k}={int(v)}" for k, v in sorted(dict(failed).items())),
                collisions=collisions,
                collision_rate=collisions / n,
                sim_runs=simulated,
                contacts=contacts,
                contact_rate=contacts / simulated if simulated else None,
                ratio_median=quantile(ratios, 0.5),
                ratio_p95=quantile(ratios, 0.95),
                plan_ms_median=float(np.median(times)) if len(times) else None,
            )
        )
    return table


def summarize(rows: Iterable[RunResult], order: Sequence[str] | None = None) -> list[PlannerSummary]:
    """The summary of `rows`, one `PlannerSummary` per planner (`summarize_frame`)."""
    return summarize_frame(runs_frame(rows), order)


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
"""The displayed columns: (title, `PlannerSummary` field, how it is shown)."""

ALARMS = {
    "success_rate": lambda s: s.success_rate < 1,
    "collision_rate": lambda s: s.collision_rate > 0,
    "contact_rate": lambda s: bool(s.contact_rate),
}
"""The fields whose displayed cell is highlighted (in HTML) when the test holds."""


def display_rows(table: Sequence[PlannerSummary]) -> tuple[list[str], list[list[str]]]:
    """The displayed header and cells of the summary (`DISPLAY`); a missing value is ``-``."""
    header = [title for title, _, _ in DISPLAY]
    body = [[_show(getattr(row, name), kind) or "-" for _, name, kind in DISPLAY] for row in table]
    return header, body


def alarms(summary: PlannerSummary) -> set[str]:
    """The titles of the displayed columns to highlight for this summary (`ALARMS`)."""
    return {title for title, name, _ in DISPLAY if name in ALARMS and ALARMS[name](summary)}


def format_table(table: Sequence[PlannerSummary]) -> str:
    """The summary as fixed-width text (what `sweep` and `report` print)."""
    return text_table(*display_rows(table))


def html_summary(table: Sequence[PlannerSummary]) -> str:
    """The summary as an HTML table, alarming cells highlighted."""
    header, body = display_rows(table)
    return html_table(header, body, [alarms(summary) for summary in table])
