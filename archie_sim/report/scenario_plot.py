"""One picture per scenario: obstacles, planning radii, every planner's path, the optimum,
executed trajectories, start and goal; the legend gives each planner's ratio or failure.

matplotlib is imported inside the functions (Agg backend), never at module import.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from archie_sim.results import RunResult
from archie_sim.scenario import Scenario
from archie_sim.sim.status import SimStatus
from planner.problem import PlanStatus

OPTIMAL_LABEL = "optimal"
TREE_MAX_NODES = 5000  # the drawn tree is grown to at most this many nodes


def pyplot():
    """matplotlib's pyplot on the non-interactive Agg backend."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def planner_colours(labels: Sequence[str]) -> dict[str, str]:
    """A fixed colour per planner label (in the order given), the same in every picture."""
    palette = [
        "#1f77b4",
        "#ff7f0e",
        "#2ca02c",
        "#d62728",
        "#9467bd",
        "#8c564b",
        "#e377c2",
        "#17becf",
        "#bcbd22",
        "#7f7f7f",
    ]
    return {label: palette[i % len(palette)] for i, label in enumerate(labels)}


def legend_text(row: RunResult) -> str:
    """``bintree: ratio 1.0423`` or ``bintree: aborted``, with collisions and contacts flagged."""
    if row.solved:
        text = f"{row.planner}: ratio {row.ratio:.4f}" if row.ratio is not None else f"{row.planner}: solved"
        if row.collides:
            text += f", COLLIDES ({row.min_clearance_m:+.3f} m)"
    else:
        text = f"{row.planner}: {row.status.upper()}"
    if row.sim_touched:
        text += f", sim contact ({row.sim_contacts})"
    elif row.sim_status not in (SimStatus.SKIPPED, SimStatus.REACHED):
        text += f", sim {row.sim_status}"
    return text


TREE_NOTE = "bintree's tree regrown by the report"


def tree_edges(scenario: Scenario, max_nodes: int = TREE_MAX_NODES) -> tuple[list, bool]:
    """bintree's tree as (parent waypoint, child waypoint) pairs, and whether the `max_nodes`
    cap cut it short. The sweep does not store the tree: this runs bintree's public `grow`
    again (default parameters except `max_nodes`), so it is the tree of bintree's default
    config, whatever parameters the sweep's bintree rows used."""
    from planner.bintree import BintreePlanner

    growth = BintreePlanner(max_nodes=max_nodes).grow(scenario.problem())
    if growth.tree is None:
        return [], False
    nodes = list(growth.tree.nodes())
    where = {node.key: node.waypoint for node in nodes}
    edges = [(where[node.parent], node.waypoint) for node in nodes if node.parent in where]
    return edges, growth.status is PlanStatus.LIMIT


def draw_scenario(
    path: Path,
    scenario: Scenario,
    rows: Sequence[RunResult],
    paths: dict[str, list],
    reference: dict | None,
    colours: dict[str, str],
    trajectories: dict[str, np.ndarray] | None = None,
    tree: bool = False,
) -> Path:
    """Write the scenario's PNG to `path` and return it."""
    plt = pyplot()
    from matplotlib.patches import Circle

    fig, ax = plt.subplots(figsize=(7.5, 6.5), dpi=100)
    try:
        inflation = scenario.inflation
        for x, y, r in scenario.obstacles:
            ax.add_patch(Circle((x, y), r, facecolor="#9e9e9e", edgecolor="#616161", lw=0.8, zorder=1))
            ax.add_patch(Circle((x, y), r + inflation, fill=False, edgecolor="#616161", lw=0.7, ls="--", zorder=1))
        if tree and any(row.planner.split(":")[0] == "bintree" for row in rows):
            from matplotlib.collections import LineCollection

            edges, cut = tree_edges(scenario)
            if edges:
                ax.add_collection(LineCollection(edges, colors="#c8c8c8", linewidths=0.6, zorder=2))
                ends = np.array([b for _, b in edges])
                ax.plot(
                    ends[:, 0],
                    ends[:, 1],
                    ".",
                    color="#b0b0b0",
                    ms=3,
                    zorder=2,
                    label=f"{TREE_NOTE} ({len(edges) + 1} nodes{', cut at the cap' if cut else ''})",
                )
        if reference and reference.get("waypoints") and reference.get("status") == PlanStatus.SOLVED:
            ref = np.asarray(reference["waypoints"], dtype=float)
            ax.plot(
                ref[:, 0],
                ref[:, 1],
                color="black",
                lw=2.6,
                alpha=0.45,
                zorder=3,
                label=f"optimum: {reference['length']:.3f} m",
            )
        elif reference:
            ax.plot([], [], color="black", lw=2.6, alpha=0.45, label=f"optimum: {reference.get('status', '?')}")
        for row in rows:
            colour = colours.get(row.planner, "#333333")
            points = paths.get(row.planner) or []
            label = legend_text(row)
            if row.planner == OPTIMAL_LABEL and reference and reference.get("status") == PlanStatus.SOLVED:
                ax.plot([], [], color=colour, lw=1.4, label=label)  # drawn as the optimum
            elif len(points) >= 2:
                pts = np.asarray(points, dtype=float)
                ax.plot(pts[:, 0], pts[:, 1], "-", color=colour, lw=1.4, zorder=4, label=label)
                ax.plot(pts[1:-1, 0], pts[1:-1, 1], "o", color=colour, ms=3, zorder=4)
            else:
                ax.plot([], [], ls="none", marker="x", color=colour, label=label)
            trajectory = (trajectories or {}).get(row.planner)
            if trajectory is not None and len(trajectory):
                ax.plot(trajectory[:, 1], trajectory[:, 2], ":", color=colour, lw=1.2, zorder=5)
        if trajectories:
            ax.plot([], [], ":", color="#333333", lw=1.2, label="executed trajectory (sim)")
        ax.plot(*scenario.start, "o", color="#2e7d32", ms=9, zorder=6, label="start")
        ax.plot(*scenario.goal, "*", color="#c62828", ms=13, zorder=6, label="goal")
        ax.set_aspect("equal")
        ax.autoscale_view()
        ax.grid(True, lw=0.3, alpha=0.5)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_title(
            f"{scenario.name}: {scenario.n_obstacles} obstacles (filled: physical, dashed: planning radius)", fontsize=9
        )
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, bbox_inches="tight")
    finally:
        plt.close(fig)
    return path


def needs_attention(rows: Sequence[RunResult]) -> bool:
    """A scenario worth a picture under ``--plots failures``: some planner did not solve it,
    collided, touched in simulation or did not reach the goal."""
    return any(
        (not r.solved and r.status is not PlanStatus.NO_PATH)
        or r.collides
        or r.sim_touched
        or r.sim_status not in (SimStatus.SKIPPED, SimStatus.REACHED)
        for r in rows
    )
