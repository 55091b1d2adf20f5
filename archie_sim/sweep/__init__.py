"""Sweeps: every scenario x every planner config, in parallel, streamed to disk, resumable.

The modules follow the data flow: `catalogue` (the scenario files), `planners` (configs and
budgets), `worker` (one task: one scenario's runs, with `timeouts`), `executors` (where tasks
run), `folder` (the sweep folder's files), `progress`, `provenance` (meta.json) and `driver`
(`run_sweep`, which ties them together).
"""

from __future__ import annotations

from archie_sim.sweep.driver import (
    DEFAULT_PATHS,
    SweepOptions,
    SweepOutcome,
    finalize_results,
    run_sweep,
)
from archie_sim.sweep.planners import parse_budgets, resolve_planners
from archie_sim.sweep.worker import (
    DEFAULT_REPEATS,
    DEFAULT_TIME_LIMIT,
    PlannerRef,
    SweepTask,
    run_task,
)

__all__ = [
    "DEFAULT_PATHS",
    "DEFAULT_REPEATS",
    "DEFAULT_TIME_LIMIT",
    "PlannerRef",
    "SweepOptions",
    "SweepOutcome",
    "SweepTask",
    "finalize_results",
    "parse_budgets",
    "resolve_planners",
    "run_sweep",
    "run_task",
]
