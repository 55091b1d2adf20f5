"""Plan, check and (optionally) simulate one scenario with one planner: one `RunResult`.

This is the single place where a plan is timed, scored against the optimum and re-checked
by the exact checker; `plan`, `run` and `sweep` all go through `run_one`.
"""

from __future__ import annotations

import math
import statistics
import time
from dataclasses import dataclass, field, replace

from archie_sim.results import RunResult, stats_json
from archie_sim.scenario import Scenario
from archie_sim.sim.status import SimStatus
from archie_sim.true_optimum import true_reference, true_scores
from planner.check import polyline_clearance
from planner.problem import Plan, PlanStatus, Problem
from planner.registry import PlannerConfig, parse_config

OPTIMAL = PlannerConfig("optimal")


@dataclass(frozen=True, eq=False)
class RunOutcome:
    """Everything one run produced: the row, the plan, the optimum it was scored against,
    the map's own optimum (map scenarios) and the simulation (None when not simulated)."""

    result: RunResult
    plan: Plan
    reference: Plan | None = None
    truth: object | None = None  # planner.map_optimum.TrueOptimum
    sim: object | None = None  # archie_sim.sim.simulate.SimOutcome
    timings_ms: tuple[float, ...] = field(default=())
    closed_loop: object | None = None  # archie_sim.sim.closed_loop.ClosedLoopOutcome, for a sensing run


def timed_plan(
    config: PlannerConfig, problem: Problem, repeats: int = 1, repeat_budget_s: float | None = None
) -> tuple[Plan, list[float]]:
    """Plan `repeats` times (at least once); return the first plan and every wall time (ms).
    With `repeat_budget_s`, no further call starts once the calls so far took that long.
    A planner that raises gives an `error` plan carrying the message: a bug, reported."""
    planner = config.make()
    timings: list[float] = []
    first: Plan | None = None
    for _ in range(max(1, repeats)):
        began = time.perf_counter()
        try:
            plan = planner.plan(problem)
        except Exception as exc:  # noqa: BLE001 - a planner bug becomes a reported status
            plan = Plan.failed(PlanStatus.ERROR, f"{type(exc).__name__}: {exc}")
        timings.append((time.perf_counter() - began) * 1000.0)
        if first is None:
            first = plan
        if plan.status is PlanStatus.ERROR:
            break
        if repeat_budget_s is not None and sum(timings) >= repeat_budget_s * 1000.0:
            break
    return first, timings


def reference_plan(problem: Problem) -> Plan:
    """The optimum every ratio is taken against."""
    plan, _ = timed_plan(OPTIMAL, problem)
    return plan


def run_one(
    scenario: Scenario,
    planner: PlannerConfig | str,
    *,
    repeats: int = 1,
    simulate: bool = False,
    follower: str | None = None,
    reference: Plan | None = None,
    sim_options: dict | None = None,
    repeat_budget_s: float | None = None,
    truth=None,
    sensing=None,
) -> RunOutcome:
    """Plan `scenario` with `planner` (timed over `repeats` calls), score the plan against the
    optimum (computed unless `reference` is given) and, on a map scenario, against the map's
    own optimum (computed unless `truth` is given), check it exactly, and simulate it when
    asked and there is something to follow.

    With `sensing` (an `archie_sim.sim.sensor.Sensing`) and `simulate`, the simulation is a
    closed-loop run instead (`archie_sim.sim.closed_loop.simulate_closed_loop`): the robot
    senses, maps and calls the planner again as it walks, whatever the full-knowledge plan's
    status; the plan columns stay those of the full-knowledge plan, the sim columns and the
    closed-loop columns are the closed-loop run's."""
    config = parse_config(planner) if isinstance(planner, str) else planner
    problem = scenario.problem()
    plan, timings = timed_plan(config, problem, repeats, repeat_budget_s)
    if reference is None:
        reference = plan if config == OPTIMAL else reference_plan(problem)
    optimal_length = reference.length if reference.solved else None

    clearance = polyline_clearance(plan.waypoints, problem.centres, problem.radii) if plan.solved else None
    min_clearance = None
    unchecked = ""  # a clearance that is not a finite number fails closed: collides, with a message
    if clearance is not None and clearance.disk >= 0:
        min_clearance = clearance.value
        if not math.isfinite(min_clearance):
            unchecked = f"exact check failed: clearance is {min_clearance} (coordinates too large?)"
    if truth is None and scenario.map is not None:
        truth = true_reference(scenario)
    scores = true_scores(scenario, plan, optimal_length, truth)
    ratio = None
    if plan.solved and optimal_length:
        ratio = plan.length / optimal_length
    elif plan.solved and optimal_length == 0.0:
        ratio = 1.0
    result = RunResult(
        scenario=scenario.name,
        planner=config.label,
        status=plan.status,
        n_obstacles=scenario.n_obstacles,
        path_length_m=plan.length,
        optimal_length_m=optimal_length,
        ratio=ratio,
        plan_ms_median=statistics.median(timings),
        plan_ms_min=min(timings),
        repeats=len(timings),
        n_waypoints=len(plan.waypoints),
        min_clearance_m=min_clearance,
        collides=bool(min_clearance is not None and clearance is not None and clearance.collides),
        error=plan.message if plan.status in (PlanStatus.ERROR, PlanStatus.LIMIT) else unchecked,
        file=scenario.file,
        stats=stats_json(plan.stats),
        **scores.as_dict(),
    )
    sim = None
    if simulate and sensing is not None:
        return _closed_loop(scenario, config, sensing, result, plan, reference, truth, timings, follower, sim_options)
    if simulate and plan.solved:
        from archie_sim.sim.simulate import simulate_plan

        options = dict(sim_options or {})
        if follower is not None:
            options["follower"] = follower
        sim = simulate_plan(scenario, plan.waypoints, **options)
        result = replace(result, **sim_columns(sim, result.error))
    return RunOutcome(result=result, plan=plan, reference=reference, truth=truth, sim=sim, timings_ms=tuple(timings))


def sim_columns(sim, error: str) -> dict:
    """The row's simulation columns from a `SimOutcome` (`error`: the row's error so far; a
    failed simulation's message is kept where there is none)."""
    return dict(
        sim_status=sim.status,
        sim_contacts=sim.contact_ticks,
        sim_min_clearance_m=sim.min_clearance_m,
        sim_path_length_m=sim.path_length_m,
        sim_duration_s=sim.duration_s,
        sim_wall_s=sim.wall_s,
        tracking_error_max_m=sim.tracking_error_max_m,
        sim_first_contact_s=sim.first_contact_s,
        error=error or (sim.message if sim.status is SimStatus.ERROR else ""),
    )


def _closed_loop(
    scenario, config, sensing, result, plan, reference, truth, timings, follower, sim_options
) -> RunOutcome:
    from archie_sim.sim.closed_loop import simulate_closed_loop

    options = {k: v for k, v in (sim_options or {}).items() if k in CLOSED_LOOP_OPTIONS}
    if follower is not None:
        options["follower"] = follower
    loop = simulate_closed_loop(scenario, config.make(), sensing, reference=reference, **options)
    sim = loop.sim
    result = replace(result, **sim_columns(sim, result.error), **loop.columns(result.optimal_length_m))
    return RunOutcome(
        result=result,
        plan=plan,
        reference=reference,
        truth=truth,
        sim=sim,
        timings_ms=tuple(timings),
        closed_loop=loop,
    )


CLOSED_LOOP_OPTIONS = ("follower_options", "timeout_s", "timestep", "drive", "stall_s", "urdf")
"""The `sim_options` a closed-loop run takes (the open-loop run's others, gui and video, not)."""
