"""The map's own optimum for a map scenario: `planner.map_optimum` on the scenario's map.

The map is read once per process (`archie_sim.scenario.map_ref.cached_map`) and prepared once
per process for each (map content, unknown rule, robot radius) (`planner.map_optimum.
map_geometry`), so a sweep of many queries on one map prepares it once per worker. The robot
disk's radius is the scenario's `inflation` (hip_length / 2 + margin, metres).
"""

from __future__ import annotations

import threading
import weakref
from dataclasses import dataclass

from archie_sim.scenario import Scenario
from planner.map_optimum import MapGeometry, TrueOptimum, map_geometry, true_min_clearance, true_optimum
from planner.problem import Plan, PlanStatus

_BY_MAP: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # RosMap -> {(unknown, radius): geometry}
_LOCK = threading.Lock()


def scenario_geometry(scenario: Scenario) -> MapGeometry | None:
    """The prepared map of a map scenario (None without a map). Looked up per loaded map and
    (unknown rule, radius) first, so that a run does not hash the whole grid again to find it
    in `map_geometry`'s content-keyed cache."""
    if scenario.map is None:
        return None
    m = scenario.map.load()
    key = (scenario.map.unknown, scenario.inflation)
    with _LOCK:
        per_map = _BY_MAP.setdefault(m, {})
        found = per_map.get(key)
    if found is None:
        found = map_geometry(m.occupied(scenario.map.unknown), m.resolution, m.origin, scenario.inflation)
        with _LOCK:
            per_map[key] = found
    return found


def _geometry(scenario: Scenario) -> MapGeometry:
    geometry = scenario_geometry(scenario)
    assert geometry is not None  # callers check scenario.map first
    return geometry


def true_reference(scenario: Scenario) -> TrueOptimum | None:
    """The scenario's true optimum (None without a map); a failure is a status, never raised."""
    if scenario.map is None:
        return None
    try:
        geometry = _geometry(scenario)
    except Exception as exc:  # noqa: BLE001 - e.g. a radius too small to prepare the map with
        return TrueOptimum(Plan.failed(PlanStatus.ERROR, f"true optimum: {type(exc).__name__}: {exc}"), exact=False)
    return true_optimum(geometry, scenario.start, scenario.goal)


@dataclass(frozen=True)
class TrueScores:
    """The results.csv cells of a map scenario's run (None where not applicable)."""

    true_optimal_length_m: float | None = None
    true_ratio: float | None = None
    true_min_clearance_m: float | None = None
    model_cost: float | None = None

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def true_scores(scenario: Scenario, plan: Plan | None, optimal_length: float | None, truth: TrueOptimum | None):
    """`TrueScores` of `plan` (None: a run without a plan) on a map scenario; all None without
    a map. `true_ratio` is path length / true optimum, `model_cost` the circle model's optimum
    over the true optimum, `true_min_clearance_m` the plan's exact distance to the occupied cells
    minus the robot radius."""
    if scenario.map is None or truth is None:
        return TrueScores()
    true_length = truth.length if truth.plan.solved else None
    ratio = clearance = cost = None
    if plan is not None and plan.solved and plan.length is not None:
        if true_length:
            ratio = plan.length / true_length
        elif true_length == 0.0:
            ratio = 1.0
        clearance = true_min_clearance(_geometry(scenario), plan.waypoints)
    if optimal_length is not None and true_length:
        cost = optimal_length / true_length
    return TrueScores(true_length, ratio, clearance, cost)
