"""The report of a sweep folder: summary.csv, summary PNGs, scenario PNGs and the HTML site
(index.html, runs.html, scenarios/; with ``single_file`` also report.html: `archie_sim.report.html`).

Everything is redrawn from the folder's files (results.csv, paths.jsonl with each scenario's
stored difficulty, trajectories/), so `archie-sim report DIR` needs no simulation and no
planner, except that ``tree=True`` (``--tree``) regrows bintree's tree to draw it.

Memory: the rows of results.csv are held (compact, slotted `RunResult` objects: the summary,
its quantiles and the summary plots need them all); paths.jsonl is never loaded whole: one
streamed pass keeps each scenario's margin and the byte offsets of the drawn scenarios'
lines, and each picture reads its scenario's lines back, draws and lets them go.
"""

from __future__ import annotations

import sys
from pathlib import Path

from archie_sim.errors import ResultsError
from archie_sim.report.summary import format_table, summarize, write_summary_csv
from archie_sim.results import read_results
from archie_sim.sweep import provenance
from archie_sim.sweep.folder import ArtifactIndex, SweepDir, read_trajectory

AUTO_ALL_LIMIT = 200  # --plots auto: every scenario up to this many, else failures only
PLOT_MODES = ("none", "failures", "all", "auto")


def write_report(
    sweep: SweepDir | Path | str, plots: str = "auto", tree: bool = False, stream=None, single_file: bool = False
) -> list:
    """Write the report into the sweep folder, print the summary table and return it; with
    `single_file`, also report.html, the whole report in one file with its pictures embedded."""
    from archie_sim.report import plots as report_plots
    from archie_sim.report.html import write_site
    from archie_sim.report.scenario_plot import (
        TREE_MAX_NODES,
        TREE_NOTE,
        draw_scenario,
        legend_text,
        needs_attention,
        planner_colours,
    )

    if not isinstance(sweep, SweepDir):
        sweep = SweepDir(Path(sweep))
    if plots not in PLOT_MODES:
        raise ResultsError(f"--plots: expected one of {', '.join(PLOT_MODES)}, got {plots!r}")
    if not sweep.results.exists():
        raise ResultsError(f"{sweep.results}: (file): no results.csv in {sweep.root}")
    stream = stream or sys.stdout
    rows = read_results(sweep.results)
    meta = provenance.read(sweep.meta)
    planners = list(dict.fromkeys((meta or {}).get("planners") or [])) + [r.planner for r in rows]
    planners = [p for p in dict.fromkeys(planners) if any(r.planner == p for r in rows)]
    colours = planner_colours(planners)
    table = summarize(rows, planners)
    write_summary_csv(sweep.summary, table)
    by_scenario: dict[str, list] = {}
    for row in rows:
        by_scenario.setdefault(row.scenario, []).append(row)
    mode = plots
    if mode == "auto":
        mode = "all" if len(by_scenario) <= AUTO_ALL_LIMIT else "failures"
    drawn = [
        name for name, group in by_scenario.items() if mode == "all" or (mode == "failures" and needs_attention(group))
    ]
    index = ArtifactIndex(sweep, wanted=set(drawn))
    sweep.plots.mkdir(parents=True, exist_ok=True)

    margins = index.margins
    summary_plots = []
    if rows:
        summary_plots = [
            (
                "Ratio to the optimum per scenario and planner",
                report_plots.plot_ratio(sweep.plots / "summary-ratio.png", rows, planners, colours),
            ),
            (
                "Planning time against number of obstacles (log-log)",
                report_plots.plot_time(sweep.plots / "summary-time.png", rows, planners, colours),
            ),
            (
                "Physical clearance per planner",
                report_plots.plot_clearance(sweep.plots / "summary-clearance.png", rows, planners, margins),
            ),
            (
                "Pareto: ratio against planning time per planner config",
                report_plots.plot_pareto(sweep.plots / "summary-pareto.png", table),
            ),
        ]

    scenario_plots = []
    missing = 0
    for name in drawn:
        group = by_scenario[name]
        artifacts = index.artifacts(name)  # this scenario's lines of paths.jsonl only
        scenario = artifacts.scenarios.get(name)
        if scenario is None:
            missing += 1
            continue
        trajectories = {}
        for row in group:
            file = sweep.trajectory_file(name, row.planner)
            if file.exists():
                trajectories[row.planner] = read_trajectory(file)
        png = draw_scenario(
            sweep.scenario_plot(name),
            scenario,
            group,
            artifacts.paths.get(name, {}),
            artifacts.references.get(name),
            colours,
            trajectories,
            tree=tree,
        )
        caption = "; ".join(legend_text(r) for r in group)
        scenario_plots.append((name, png, caption))
    note = ""
    if missing:
        note = f"{missing} scenarios have no stored geometry in paths.jsonl and are not drawn."
    if mode != "all":
        note += f" Scenario pictures: {mode} (of {len(by_scenario)} scenarios)."
    if tree and scenario_plots:
        tree_note = (
            f"Grey trees: {TREE_NOTE} (bintree run again with its default parameters, at most "
            f"{TREE_MAX_NODES} nodes; the sweep does not store trees)."
        )
        note += " " + tree_note
        print(f"archie-sim report: --tree: {tree_note}", file=sys.stderr)
    from archie_sim.report.closed_loop_summary import closed_loop_section, format_closed_loop, summarize_closed_loop
    from archie_sim.report.maps import format_map_table, map_table, maps_section, scenario_maps
    from archie_sim.report.strata import strata_section

    map_section = maps_section(sweep.root, rows)
    closed = closed_loop_section(rows, planners)
    write_site(
        sweep,
        rows,
        planners,
        table,
        summary_plots,
        scenario_plots,
        meta,
        note.strip(),
        sections=[strata_section(sweep.root, results=rows, warn=sys.stderr)]
        + ([map_section] if map_section else [])
        + ([closed] if closed else []),
        single_file=single_file,
    )
    print(format_table(table), file=stream)
    if map_section:
        print(format_map_table(map_table(rows, scenario_maps(sweep.paths))), file=stream)
    if closed:
        print("closed loop:\n" + format_closed_loop(summarize_closed_loop(rows, planners)), file=stream)
    return table
