"""Summary pictures of a sweep: ratio per scenario, planning time against obstacle count,
physical clearance, and the Pareto picture of ratio against planning time.

Failed runs are drawn as failures (a cross in a "failed" band above the ratios), never left
out. matplotlib is imported lazily (Agg backend).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from archie_sim.report.scenario_plot import DPI, pyplot
from archie_sim.report.summary import PlannerSummary
from archie_sim.results import RunResult

MAX_SCENARIO_AXIS = 60  # beyond this many scenarios the ratio plot shows sorted curves


def _save(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI, bbox_inches="tight")
    return path


def _by_planner(rows: Sequence[RunResult], planners: Sequence[str]) -> dict[str, list[RunResult]]:
    groups = {p: [] for p in planners}
    for row in rows:
        groups.setdefault(row.planner, []).append(row)
    return groups


def plot_ratio(path: Path, rows: Sequence[RunResult], planners: Sequence[str], colours: dict[str, str]) -> Path:
    plt = pyplot()
    scenarios = list(dict.fromkeys(r.scenario for r in rows))
    groups = _by_planner(rows, planners)
    solved_ratios = [r.ratio for r in rows if r.solved and r.ratio is not None and math.isfinite(r.ratio)]
    top = max(solved_ratios + [1.05])
    fail_y = top + 0.08 * max(top - 1.0, 0.1)
    fig, ax = plt.subplots(figsize=(max(7.0, min(0.35 * len(scenarios), 18.0)), 4.5), dpi=100)
    try:
        if len(scenarios) <= MAX_SCENARIO_AXIS:
            x_of = {name: i for i, name in enumerate(scenarios)}
            width = 0.6 / max(len(groups), 1)
            for k, (label, group) in enumerate(groups.items()):
                offset = (k - (len(groups) - 1) / 2) * width
                ok = [r for r in group if r.solved and r.ratio is not None]
                bad = [r for r in group if not r.solved and r.optimal_length_m is not None]
                colour = colours.get(label)
                ax.scatter(
                    [x_of[r.scenario] + offset for r in ok],
                    [r.ratio for r in ok],
                    color=colour,
                    s=22,
                    label=label,
                    zorder=3,
                    edgecolors=["red" if r.collides else colour for r in ok],
                    linewidths=1.2,
                )
                ax.scatter(
                    [x_of[r.scenario] + offset for r in bad],
                    [fail_y] * len(bad),
                    marker="x",
                    color=colour,
                    s=40,
                    zorder=3,
                )
            ax.set_xticks(range(len(scenarios)))
            ax.set_xticklabels(scenarios, rotation=60, ha="right", fontsize=7)
            ax.set_xlabel("scenario")
        else:
            for label, group in groups.items():
                values = sorted(
                    r.ratio if r.solved and r.ratio is not None else math.inf
                    for r in group
                    if r.optimal_length_m is not None
                )
                if not values:
                    continue
                frac = (np.arange(len(values)) + 1) / len(values)
                ax.plot(
                    frac,
                    [v if math.isfinite(v) else fail_y for v in values],
                    color=colours.get(label),
                    label=label,
                    lw=1.4,
                )
            ax.set_xlabel("fraction of scenarios (sorted by ratio)")
        ax.axhline(1.0, color="black", lw=0.6, label="ratio 1: the optimum")
        ax.axhline(fail_y, color="#d32f2f", lw=0.5, ls=":", label="failed runs are drawn at this height")
        ax.text(ax.get_xlim()[0], fail_y, " failed", color="#d32f2f", va="bottom", fontsize=8)
        ax.set_ylabel("path length / optimum")
        ax.set_title("Ratio to the optimum (x: failed; red edge: path collides)", fontsize=10)
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
        ax.grid(True, lw=0.3, alpha=0.5)
        return _save(fig, path)
    finally:
        plt.close(fig)


def plot_time(path: Path, rows: Sequence[RunResult], planners: Sequence[str], colours: dict[str, str]) -> Path:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 4.5), dpi=100)
    try:
        for label, group in _by_planner(rows, planners).items():
            pts = [
                (max(r.n_obstacles, 1), r.plan_ms_median, r.solved)
                for r in group
                if r.plan_ms_median is not None and r.plan_ms_median > 0
            ]
            if not pts:
                continue
            colour = colours.get(label)
            ok = [(n, t) for n, t, s in pts if s]
            bad = [(n, t) for n, t, s in pts if not s]
            if ok:
                ax.scatter(*zip(*ok), color=colour, s=18, label=label)
            if bad:
                ax.scatter(*zip(*bad), facecolors="none", edgecolors=colour, s=18, label=f"{label} (not solved)")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("number of obstacles")
        ax.set_ylabel("planning time, median (ms)")
        ax.set_title("Planning time against obstacle count", fontsize=10)
        ax.grid(True, which="both", lw=0.3, alpha=0.5)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
        else:
            ax.text(0.5, 0.5, "no timed runs", transform=ax.transAxes, ha="center")
        return _save(fig, path)
    finally:
        plt.close(fig)


def physical_clearance(row: RunResult, margin: float | None) -> float | None:
    """Smallest distance between the robot's body and an obstacle, metres: measured in the
    simulation when it ran, else from the plan (clearance to the planning disk + margin)."""
    if row.sim_min_clearance_m is not None:
        return row.sim_min_clearance_m
    if row.solved and row.min_clearance_m is not None and margin is not None:
        return row.min_clearance_m + margin
    return None


def plot_clearance(path: Path, rows: Sequence[RunResult], planners: Sequence[str], margins: dict[str, float]) -> Path:
    plt = pyplot()
    groups = _by_planner(rows, planners)
    simulated = any(r.sim_min_clearance_m is not None for r in rows)
    data, labels = [], []
    for label, group in groups.items():
        values = [v for v in (physical_clearance(r, margins.get(r.scenario)) for r in group) if v is not None]
        data.append(values or [float("nan")])
        labels.append(f"{label}\n(n={len(values)})")
    fig, ax = plt.subplots(figsize=(max(6.0, 1.2 * len(labels) + 2), 4.5), dpi=100)
    try:
        parts = ax.boxplot(data, showfliers=True)
        for artist in (a for group in parts.values() for a in group):
            artist.set_gid("boxplot")  # explained by the legend's box entry
        ax.set_xticks(range(1, len(labels) + 1))
        ax.set_xticklabels(labels, fontsize=8)
        zero = ax.axhline(0.0, color="#d32f2f", lw=0.8, ls="--", label="0 m: touching (below: contact)")
        source = "PyBullet closest points" if simulated else "plan: clearance to planning disk + margin"
        ax.set_ylabel("physical clearance (m)")
        ax.set_title(f"Smallest robot-obstacle distance per run ({source}); below 0: contact", fontsize=10)
        ax.grid(True, axis="y", lw=0.3, alpha=0.5)
        from matplotlib.lines import Line2D

        ax.legend(
            handles=[
                zero,
                Line2D(
                    [],
                    [],
                    color="black",
                    lw=1.0,
                    marker="s",
                    mfc="none",
                    ms=7,
                    ls="-",
                    label="box: quartiles, orange line: median, whiskers: 1.5 IQR",
                ),
                Line2D([], [], ls="none", marker="o", mfc="none", mec="black", ms=5, label="outlier"),
            ],
            fontsize=7,
            loc="upper left",
            bbox_to_anchor=(1.01, 1.0),
            frameon=False,
        )
        return _save(fig, path)
    finally:
        plt.close(fig)


def plot_pareto(path: Path, table: Sequence[PlannerSummary]) -> Path:
    """Median ratio against median planning time per planner config (lower left is better).
    One colour and one legend entry per planner; its budgets (configs) are joined by a line in
    order of time and labelled with their parameters only, so that labels stay readable."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 4.8), dpi=100)
    try:
        finite = [s.ratio_median for s in table if s.ratio_median is not None and math.isfinite(s.ratio_median)]
        top = max(finite + [1.05])
        fail_y = top + 0.08 * max(top - 1.0, 0.1)
        families: dict[str, list[tuple[float, float, PlannerSummary]]] = {}
        for s in table:
            if s.plan_ms_median is None or s.plan_ms_median <= 0:
                continue
            y = s.ratio_median if s.ratio_median is not None and math.isfinite(s.ratio_median) else fail_y
            families.setdefault(s.planner.split(":")[0], []).append((s.plan_ms_median, y, s))
        palette = plt.get_cmap("tab10").colors
        for index, (family, points) in enumerate(families.items()):
            points.sort(key=lambda p: p[0])
            colour = palette[index % len(palette)]
            solved = ", ".join(f"{100 * p[2].success_rate:.0f}%" for p in points)
            ax.plot(
                [p[0] for p in points],
                [p[1] for p in points],
                color=colour,
                lw=1.0,
                marker="o",
                ms=5,
                zorder=3,
                label=f"{family} (solved {solved})",
            )
            for x, y, s in points:
                if y == fail_y:
                    ax.scatter([x], [y], color=colour, marker="x", s=40, zorder=4)
                _, _, params = s.planner.partition(":")
                if params:
                    ax.annotate(
                        params.replace("time_limit=", "") + (" s" if "time_limit=" in params else ""),
                        (x, y),
                        fontsize=6.5,
                        color=colour,
                        xytext=(3, 3),
                        textcoords="offset points",
                    )
        if any(p[1] == fail_y for points in families.values() for p in points):
            ax.axhline(fail_y, color="#d32f2f", lw=0.5, ls=":", label="failed (median ratio inf): drawn at this height")
        ax.set_xscale("log")
        ax.set_xlabel("planning time, median over runs (ms)")
        ax.set_ylabel("ratio to optimum, median (failures = inf)")
        ax.set_title("Pareto: ratio against planning time per planner config (lower left is better)", fontsize=10)
        ax.grid(True, which="both", lw=0.3, alpha=0.5)
        if families:
            ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
        return _save(fig, path)
    finally:
        plt.close(fig)
