"""The report of a sweep folder, drawn from its files: the summary (`summary`), difficulty
strata (`strata`), summary plots (`plots`), scenario pictures (`scenario_plot`) and the HTML
page (`html`); `build.write_report` ties them together. A report reads results; it never
plans, except that ``--tree`` regrows bintree's tree to draw it (and says so)."""

from __future__ import annotations

from archie_sim.report.build import AUTO_ALL_LIMIT, PLOT_MODES, write_report

__all__ = ["AUTO_ALL_LIMIT", "PLOT_MODES", "write_report"]
