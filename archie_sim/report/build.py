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

import os
import sys
from pathlib import Path

import numpy as np

from archie_sim.errors import ResultsError
from archie_sim.names import safe_name
from archie_sim.report.summary import format_table, summarize, write_summary_csv
from archie_sim.results import read_results
from archie_sim.sweep import provenance
from archie_sim.sweep.folder import ArtifactIndex, SweepDir, map_plot_files, read_trajectory

AUTO_ALL_LIMIT = 200  # --plots auto: every scenario up to this many, else failures only
PLOT_MODES = ("none", "failures", "all", "auto")


def write_report(
    sweep: SweepDir | Path | str,
    plots: str = "auto",
    tree: bool = False,
    stream=None,
    single_file: bool = False,
    jobs: int | None = None,
    progress_stream=None,
) -> list:
    """Write the report into the sweep folder, print the summary table on `stream` and return
    it; with `single_file`, also report.html, the whole report in one file with its pictures
    embedded. The pictures are drawn by `jobs` worker processes (default: the number of
    cores; 1: in this process), with their progress on `progress_stream` (default stderr)."""
    from archie_sim.report import plots as report_plots
    from archie_sim.report.drawing import draw_all
    from archie_sim.report.html import write_site
    from archie_sim.report.scenario_plot import (
        TREE_MAX_NODES,
        TREE_NOTE,
        MapImage,
        MapPicture,
        legend_text,
        needs_attention,
        planner_colours,
        query_layer,
        save_map_picture,
        save_picture,
        scenario_picture,
    )

    if not isinstance(sweep, SweepDir):
        sweep = SweepDir(Path(sweep))
    if plots not in PLOT_MODES:
        raise ResultsError(f"--plots: expected one of {', '.join(PLOT_MODES)}, got {plots!r}")
    if not sweep.results.exists():
        what = (
            "holds no results.csv"
            if sweep.root.is_dir()
            else ("is not a folder" if sweep.root.exists() else "no such folder")
        )
        raise ResultsError(f"{sweep.root}: {what}: not the --out folder of an archie-sim sweep")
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
    summary_plots: list = []
    summary_tasks: list = []
    if rows:
        for title, file, function, args in (
            (
                "Ratio to the optimum per scenario and planner",
                "summary-ratio.png",
                report_plots.plot_ratio,
                (rows, planners, colours),
            ),
            (
                "Planning time against number of obstacles (log-log)",
                "summary-time.png",
                report_plots.plot_time,
                (rows, planners, colours),
            ),
            (
                "Physical clearance per planner",
                "summary-clearance.png",
                report_plots.plot_clearance,
                (rows, planners, margins),
            ),
            (
                "Pareto: ratio against planning time per planner config",
                "summary-pareto.png",
                report_plots.plot_pareto,
                (table,),
            ),
        ):
            summary_plots.append((title, sweep.plots / file))
            summary_tasks.append((function, (sweep.plots / file, *args)))

    scenario_plots = []
    missing = 0

    def picture_tasks():
        """The drawing tasks, built one at a time as the pool takes them: the summary plots,
        then one `Picture` per drawn scenario (its lines of paths.jsonl and its trajectories
        are read here, in this process, and let go once the picture is handed over)."""
        nonlocal missing
        yield from summary_tasks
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
            picture = scenario_picture(
                scenario,
                group,
                artifacts.paths.get(name, {}),
                artifacts.references.get(name),
                colours,
                trajectories,
                tree=tree,
            )
            png = sweep.scenario_plot(name)
            scenario_plots.append((name, png, "; ".join(legend_text(r) for r in group)))
            yield save_picture, (picture, png)

        for file, names in map_groups.items():
            queries, first = [], None
            for name in names:
                artifacts = index.artifacts(name)
                scenario = artifacts.scenarios.get(name)
                if scenario is None:
                    continue
                first = first or scenario
                queries.append(query_layer(scenario, by_scenario[name], artifacts.references.get(name)))
            if first is None:
                continue
            picture = MapPicture(
                name=Path(file).stem,
                map=MapImage(path=file, unknown=first.map.unknown if first.map else "occupied"),
                obstacles=np.asarray(first.obstacles, dtype=float).reshape(-1, 3),
                inflation=first.inflation,
                queries=tuple(queries),
            )
            yield save_map_picture, (picture, sweep.plots / map_files[file])

    # One picture per map: every query of each map named by the sweep's map scenarios.
    map_groups: dict[str, list[str]] = {}
    for name, file in index.maps.items():
        if name in by_scenario:
            map_groups.setdefault(file, []).append(name)
    map_files = map_plot_files({file: safe_name(Path(file).stem) for file in map_groups})
    for file, names in map_groups.items():
        title = f"Map {Path(file).stem}: its {len(names)} queries"
        summary_plots.append((title, sweep.plots / map_files[file]))
    total = len(summary_tasks) + sum(1 for name in drawn if name in index) + len(map_groups)
    draw_all(picture_tasks(), total, jobs=jobs or os.cpu_count() or 1, stream=progress_stream)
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
    from archie_sim.report.closed_loop_summary import closed_loop_html, format_closed_loop, summarize_closed_loop
    from archie_sim.report.maps import format_map_table, map_table, maps_html
    from archie_sim.report.strata import strata_section

    maps = map_table(rows, {name: Path(file).stem for name, file in index.maps.items()})
    map_section = maps_html(maps)
    closed_table = summarize_closed_loop(rows, planners)
    closed = closed_loop_html(closed_table)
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
    if maps:
        print(format_map_table(maps), file=stream)
    if closed_table:
        print("closed loop:\n" + format_closed_loop(closed_table), file=stream)
    return table
