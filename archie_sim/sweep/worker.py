"""What a sweep worker runs: one task is one scenario with the planner configs still to run
on it. The worker computes the optimum once (the reference of every ratio), on a map
scenario the map's own optimum once too (`archie_sim.true_optimum`, stored with the reference
as ``true_optimum``), and the scenario's `archie_sim.difficulty.Difficulty` (stored with the
reference, so the report never plans), then runs each config through `archie_sim.runner.run_one`. Tasks carry
the scenario's YAML text and each planner's ``module:Class`` target, so they run on any
machine that has the code.

A map scenario's map is shared, not carried by each task: `SweepTask.split_shared` gives an
executor that runs tasks elsewhere (Dask) the map as one value keyed by its content hash,
which it sends once per worker, and `SweepTask.with_shared` puts it back on the worker, where
`run_task` provides it (`archie_sim.scenario.map_ref.provide`) before reading the scenario.
The local pool's workers read the map's files themselves, once per worker process.

A slow planner is timed over fewer repeats (none starts once `REPEAT_SHARE` of the limit is
used; the `repeats` column says how many ran). Each run (its repeats and its simulation) is
stopped after `time_limit` seconds and becomes a `limit` row.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, replace

import numpy as np

from archie_sim.difficulty import scenario_difficulty
from archie_sim.results import RunResult
from archie_sim.runner import reference_plan, run_one
from archie_sim.scenario import Scenario, map_ref, parse_scenario
from archie_sim.scenario.ros_map import RosMap
from archie_sim.sweep.executors.base import WORKER_DIED, Done
from archie_sim.sweep.timeouts import RunTimeLimit, time_limit
from archie_sim.true_optimum import true_reference, true_scores
from planner.map_optimum import TrueOptimum
from planner.problem import Plan, PlanStatus

__all__ = [
    "PlannerRef",
    "RunRecord",
    "SweepTask",
    "TaskOutput",
    "failed_result",
    "rerun_on_resume",
    "rows_for_failed_task",
    "run_task",
]

DEFAULT_REPEATS = 5
DEFAULT_TIME_LIMIT = 60.0  # seconds per run
REPEAT_SHARE = 0.25  # no further timed repeat starts once planning used this share of the limit


@dataclass(frozen=True)
class PlannerRef:
    """A planner config resolved to what a worker needs to build it without the registry:
    the label (the `planner` column), the ``module:Class`` target and the parameters."""

    name: str
    target: str
    params: tuple[tuple[str, object], ...] = ()
    label: str = ""

    def make(self):
        module_name, _, class_name = self.target.partition(":")
        cls = getattr(importlib.import_module(module_name), class_name)
        return cls(**dict(self.params))


@dataclass(frozen=True)
class SweepTask:
    scenario_text: str  # the scenario's YAML
    source: str  # where it came from (the `file` column)
    planners: tuple[PlannerRef, ...]
    repeats: int = DEFAULT_REPEATS
    simulate: bool = False
    follower: str | None = None
    time_limit: float | None = DEFAULT_TIME_LIMIT
    sensing: dict | None = None  # closed loop: overrides of the scenario's sensing: block (None: open loop)
    map_path: str | None = None  # the map file as the scenario resolves it (set by split_shared)
    map_data: RosMap | None = None  # its map, shared by the executor (set by with_shared)

    def split_shared(self) -> tuple[SweepTask, tuple[tuple[str, object], ...]]:
        """(this task without its map, the ``(content key, map)`` pairs to share): what an
        executor sends once per worker instead of once per task; no pairs without a map."""
        scenario = parse_scenario(self.scenario_text, self.source)
        if scenario.map is None:
            return self, ()
        ros_map = scenario.map.load()
        light = replace(self, map_path=scenario.map.path, map_data=None)
        return light, ((f"archie-sim-map-{map_ref.map_digest(ros_map)}", ros_map),)

    def with_shared(self, values) -> SweepTask:
        """The task of `split_shared` with its shared values back (on the worker)."""
        return replace(self, map_data=values[0]) if values else self


@dataclass(frozen=True)
class RunRecord:
    result: RunResult
    waypoints: list
    trajectory: np.ndarray | None = None


@dataclass(frozen=True)
class TaskOutput:
    scenario: str
    scenario_data: dict
    reference: dict  # status, length (m or None), waypoints, message, difficulty (`Difficulty.to_record`),
    # and on a map scenario true_optimum (`planner.map_optimum.TrueOptimum.to_record`)
    runs: tuple[RunRecord, ...]


def failed_result(
    scenario: Scenario, label: str, status: PlanStatus, message: str, optimal_length=None, repeats=0, truth=None
) -> RunResult:
    scores = true_scores(scenario, None, optimal_length, truth)
    return RunResult(
        scenario=scenario.name,
        planner=label,
        status=status,
        n_obstacles=scenario.n_obstacles,
        optimal_length_m=optimal_length,
        repeats=repeats,
        error=message,
        file=scenario.file,
        **scores.as_dict(),
    )


def run_task(task: SweepTask) -> TaskOutput:
    """Run one scenario's planners (the worker's function)."""
    if task.map_data is not None and task.map_path:
        map_ref.provide(task.map_path, task.map_data)
    scenario = parse_scenario(task.scenario_text, task.source)
    problem = scenario.problem()
    try:
        with time_limit(task.time_limit):
            reference = reference_plan(problem)
    except RunTimeLimit as exc:
        reference = Plan.failed(PlanStatus.LIMIT, f"optimum {exc}")
    except Exception as exc:  # noqa: BLE001 - e.g. the optimal planner cannot be imported
        reference = Plan.failed(PlanStatus.ERROR, f"optimum: {type(exc).__name__}: {exc}")
    optimal_length = reference.length if reference.solved else None
    truth = None
    if scenario.map is not None:
        try:
            with time_limit(task.time_limit):
                truth = true_reference(scenario)
        except RunTimeLimit as exc:
            truth = TrueOptimum(Plan.failed(PlanStatus.LIMIT, f"true optimum {exc}"), exact=False)
        except Exception as exc:  # noqa: BLE001 - reported with the reference, the sweep goes on
            truth = TrueOptimum(Plan.failed(PlanStatus.ERROR, f"true optimum: {type(exc).__name__}: {exc}"), False)
    difficulty = scenario_difficulty(scenario, reference).to_record()
    sensing = None
    if task.sensing is not None:
        from archie_sim.sim.sensor import sensing_from_dict

        sensing = sensing_from_dict(task.sensing, scenario.sensing)
    runs = []
    for ref in task.planners:
        try:
            with time_limit(task.time_limit):
                outcome = run_one(
                    scenario,
                    ref,
                    repeats=task.repeats,
                    simulate=task.simulate,
                    follower=task.follower,
                    reference=reference,
                    truth=truth,
                    repeat_budget_s=task.time_limit * REPEAT_SHARE if task.time_limit else None,
                    sensing=sensing,
                )
        except RunTimeLimit as exc:
            result = failed_result(scenario, ref.label, PlanStatus.LIMIT, f"run {exc}", optimal_length, truth=truth)
            runs.append(RunRecord(result, []))
            continue
        except Exception as exc:  # noqa: BLE001 - a bug outside plan(): reported, sweep goes on
            message = f"{type(exc).__name__}: {exc}"
            result = failed_result(scenario, ref.label, PlanStatus.ERROR, message, optimal_length, truth=truth)
            runs.append(RunRecord(result, []))
            continue
        trajectory = getattr(outcome.sim, "trajectory", None) if outcome.sim is not None else None
        runs.append(
            RunRecord(
                outcome.result,
                outcome.plan.waypoints.tolist(),
                None if trajectory is None else np.asarray(trajectory, dtype=float),
            )
        )
    record = {
        "status": reference.status.value,
        "length": optimal_length,
        "waypoints": reference.waypoints.tolist(),
        "message": reference.message,
        "difficulty": difficulty,
    }
    if truth is not None:
        record["true_optimum"] = truth.to_record()
    return TaskOutput(scenario=scenario.name, scenario_data=scenario.to_dict(), reference=record, runs=tuple(runs))


FAILED_TASK_PREFIX = "worker: "  # the `error` of the rows of a task that did not come back


def rerun_on_resume(status: str, error: str) -> bool:
    """Whether a results.csv row is one of a task whose worker died (`WORKER_DIED`): not a
    finished run, so ``--resume`` runs it again."""
    return status == PlanStatus.ERROR.value and error.startswith(FAILED_TASK_PREFIX + WORKER_DIED)


def rows_for_failed_task(done: Done) -> TaskOutput:
    task: SweepTask = done.task
    scenario = parse_scenario(task.scenario_text, task.source)
    status = PlanStatus.LIMIT if done.timed_out else PlanStatus.ERROR
    first_line = (done.error or "").strip().splitlines()[-1:] or [""]
    message = f"{FAILED_TASK_PREFIX}{first_line[0]}"
    runs = tuple(RunRecord(failed_result(scenario, ref.label, status, message), []) for ref in task.planners)
    difficulty = scenario_difficulty(scenario, Plan.failed(PlanStatus.ERROR)).to_record()
    reference = {"status": PlanStatus.ERROR.value, "length": None, "waypoints": [], "difficulty": difficulty}
    return TaskOutput(scenario.name, scenario.to_dict(), reference, runs)
