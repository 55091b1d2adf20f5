"""``index.html``: one self-contained page (no network, no scripts), images by relative path."""

from __future__ import annotations

import html
import os
from collections.abc import Sequence
from pathlib import Path

from archie_sim.report.summary import PlannerSummary, html_summary

STYLE = """
body { font-family: sans-serif; margin: 1.5em; color: #222; max-width: 1400px; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em; font-size: 0.9em; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.6em; text-align: left; }
th { background: #eee; }
td.bad { background: #fde0e0; }
figure { display: inline-block; margin: 0.5em; vertical-align: top; }
figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.85em; color: #555; }
code { background: #f4f4f4; padding: 0 0.2em; }
"""


def _rel(path: Path, root: Path) -> str:
    return Path(os.path.relpath(path, root)).as_posix()


def write_index(
    path: Path,
    table: Sequence[PlannerSummary],
    summary_plots: Sequence[tuple[str, Path]],
    scenario_plots: Sequence[tuple[str, Path, str]],
    meta: dict | None,
    note: str = "",
    sections: Sequence[str] = (),
) -> Path:
    """`summary_plots`: (title, png); `scenario_plots`: (scenario, png, caption). Only images
    that exist are referenced. `sections`: ready-made HTML blocks placed after the summary
    (e.g. the difficulty strata of `archie_sim.report.strata.strata_section`)."""
    root = path.parent
    esc = html.escape
    parts = [
        "<!DOCTYPE html>",
        "<html lang='en'><head><meta charset='utf-8'>",
        "<title>archie-sim sweep report</title>",
        f"<style>{STYLE}</style></head><body>",
        "<h1>archie-sim sweep report</h1>",
    ]
    if meta:
        git = meta.get("git") or {}
        commit = (
            git.get("commit", "?")[:12] + (" (modified)" if git.get("dirty") else "") if git else "not a git checkout"
        )
        parts.append("<p>")
        parts.append(f"<code>{esc(' '.join(map(str, meta.get('command', []))))}</code><br>")
        parts.append(
            f"archie-sim {esc(str(meta.get('archie_sim_version', '?')))}, commit {esc(commit)}; "
            f"{esc(str(meta.get('scenario_count', '?')))} scenarios; simulation: "
            f"{'yes' if meta.get('simulate') else 'no'}; started {esc(str(meta.get('started')))}, "
            f"finished {esc(str(meta.get('finished')))}; {esc(str(meta.get('cpu', '')))}"
        )
        parts.append("</p>")
    parts.append("<h2>Summary per planner</h2>")
    parts.append(html_summary(table))
    parts.append(
        "<p>Rates are over all runs (contact: over simulated runs). Ratio quantiles count a "
        "failure on a scenario that has an optimum as an infinite ratio. Columns are in "
        "<code>summary.csv</code>; every run is in <code>results.csv</code>.</p>"
    )
    if note:
        parts.append(f"<p>{esc(note)}</p>")
    parts.extend(sections)
    plots = [(t, p) for t, p in summary_plots if p.exists()]
    if plots:
        parts.append("<h2>Summary plots</h2>")
        for title, png in plots:
            parts.append(
                f"<figure><img src='{esc(_rel(png, root))}' alt='{esc(title)}'>"
                f"<figcaption>{esc(title)}</figcaption></figure>"
            )
    pictures = [(n, p, c) for n, p, c in scenario_plots if p.exists()]
    parts.append(f"<h2>Scenarios ({len(pictures)} pictures)</h2>")
    for name, png, caption in pictures:
        parts.append(
            f"<figure id='{esc(name)}'><img src='{esc(_rel(png, root))}' alt='{esc(name)}'>"
            f"<figcaption><b>{esc(name)}</b> {esc(caption)}</figcaption></figure>"
        )
    parts.append("</body></html>")
    path.write_text("\n".join(parts) + "\n")
    return path
