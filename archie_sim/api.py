"""archie-sim as a Python library: the functions ``import archie_sim`` offers.

`load_scenario` reads a scenario file; `plan` plans one scenario, checks the path exactly and
scores it against the optimum (the row `archie-sim plan` prints); `simulate` walks Archie
along a path in PyBullet, open loop; `sweep` runs a sweep (as `archie-sim sweep`) and returns
its ``results.csv`` as a DataFrame; `read_results` reads a sweep folder's ``results.csv``.

Every function imports what it needs when it is called, so ``import archie_sim`` loads neither
pybullet, matplotlib nor pandas. Bad input raises an `archie_sim.errors.ArchieError` whose
message is the CLI's one line. Units: metres, seconds (simulated unless named ``wall``).
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from planner.errors import ArchieError

if TYPE_CHECKING:
    import pandas

    from archie_sim.runner import RunOutcome
    from archie_sim.scenario import Scenario
    from archie_sim.sim.simulate import SimOutcome
    from planner.registry import PlannerConfig

__all__ = ["load_scenario", "plan", "read_results", "simulate", "sweep"]

DEFAULT_PLANNER = "bintree-plus"


def load_scenario(path: str | os.PathLike) -> Scenario:
    """Read and validate one scenario file (YAML, schema 1 or 2) -> `archie_sim.scenario.Scenario`."""
    from archie_sim.scenario import load_scenario as load

    return load(path)


def _point(value, field: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ArchieError(f"query: {field}: expected (x, y) in metres, got {value!r}") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ArchieError(f"query: {field}: expected finite coordinates, got {value!r}")
    return (x, y)


def _scenario(scenario_or_world, query=None, physical: bool = False) -> Scenario:
    """A `Scenario` from a scenario, a scenario file, a `planner.problem.World` (its planning
    disks as obstacles of a robot of size zero, so that they plan as they are; `query`
    required) or a `planner.problem.Problem` (a world and a query), with `query` (an object
    with `start` and `goal`, or a pair ``(start, goal)``) replacing the start and goal.
    `physical`: a world or problem is refused (the simulation needs the physical obstacles and
    the robot's size)."""
    from archie_sim.scenario import Scenario
    from planner.problem import Problem, World

    if isinstance(scenario_or_world, (str, os.PathLike)):
        scenario = load_scenario(scenario_or_world)
    elif isinstance(scenario_or_world, Scenario):
        scenario = scenario_or_world
    elif isinstance(scenario_or_world, (World, Problem)):
        kind = type(scenario_or_world).__name__
        if physical:
            raise ArchieError(
                f"expected a Scenario or a scenario file (the physical obstacles and the robot's size), got a {kind}"
            )
        if isinstance(scenario_or_world, Problem):
            query = scenario_or_world.query if query is None else query
            scenario_or_world = scenario_or_world.world
        if query is None:
            raise ArchieError("a World has no start and goal: give a query")
        obstacles = tuple((float(x), float(y), float(r)) for x, y, r in scenario_or_world.disks)
        scenario = Scenario(
            name="world", start=(0.0, 0.0), goal=(0.0, 0.0), obstacles=obstacles, hip_length=0.0, margin=0.0
        )
    else:
        raise ArchieError(
            f"expected a Scenario, a scenario file, a World or a Problem, got {type(scenario_or_world).__name__}"
        )
    if query is None:
        return scenario
    if hasattr(query, "start") and hasattr(query, "goal"):
        start, goal = query.start, query.goal
    else:
        try:
            start, goal = query
        except (TypeError, ValueError):
            raise ArchieError(
                f"query: expected (start, goal) or an object with start and goal, got {query!r}"
            ) from None
    start, goal = _point(start, "start"), _point(goal, "goal")
    if scenario.map is not None:
        from archie_sim.scenario.map_ref import check_inside

        check_inside(scenario.file or scenario.name, scenario.map, {"start": start, "goal": goal})
    return dataclasses.replace(scenario, start=start, goal=goal)


def plan(
    scenario_or_world,
    query=None,
    planner: str | PlannerConfig = DEFAULT_PLANNER,
    *,
    repeats: int = 1,
) -> RunOutcome:
    """Plan one scenario with `planner`, check the path exactly and score it against the optimum.

    - `scenario_or_world`: a `Scenario`, the path of a scenario file, a `planner.problem.World`
      (planning disks, already inflated; `query` required) or a `planner.problem.Problem`.
    - `query`: optional start and goal overriding the scenario's, as ``((sx, sy), (gx, gy))``
      in metres or any object with `start` and `goal` attributes (a `planner.problem.Query`).
    - `planner`: a registry name, optionally with parameters (``"bintree:max_depth=1000"``),
      plug-ins included, or a `planner.registry.PlannerConfig`.
    - `repeats`: planning calls to time (the median is reported).

    Returns the `archie_sim.runner.RunOutcome`: ``.plan`` is the `planner.problem.Plan`
    (status, waypoints, length in metres, stats), ``.result`` the scored row as in
    ``results.csv`` (`archie_sim.results.RunResult`: ``ratio`` to the optimum,
    ``optimal_length_m``, exact ``min_clearance_m``, ``collides``, ``plan_ms_median``) and
    ``.reference`` the optimal plan it was scored against. A planner that cannot solve the
    problem gives a status, not an exception."""
    from archie_sim.runner import run_one

    if repeats < 1:
        raise ArchieError(f"repeats: must be at least 1, got {repeats}")
    return run_one(_scenario(scenario_or_world, query), planner, repeats=repeats)


def simulate(
    scenario_or_world,
    path=None,
    query=None,
    *,
    planner: str | PlannerConfig = DEFAULT_PLANNER,
    follower: str | None = None,
    **options,
) -> SimOutcome:
    """Walk Archie along a path in PyBullet, open loop (no replanning), and report what happened.

    - `scenario_or_world`: a `Scenario` or the path of a scenario file (a bare `World` has no
      physical obstacles nor robot size: refused).

    - `path`: a `Plan`, the `RunOutcome` of `plan`, or waypoints ``(K, 2)`` from start to goal
      (metres); None plans the scenario with `planner` first.
    - `query`: optional start and goal overriding the scenario's (as for `plan`); the robot is
      placed at the start.
    - `follower`: ``turn-walk`` (default) or ``pure-pursuit``; `options` go to
      `archie_sim.sim.simulate.simulate_plan` (``timeout_s``, ``timestep``, ``follower_options``,
      ``video="run.gif"``, ``gui``, ...).

    Returns the `archie_sim.sim.simulate.SimOutcome` (``status``: reached, contact, timeout or
    error; ``contact_ticks``, ``min_clearance_m``, ``trajectory`` rows ``t, x, y, yaw``).
    An unsolved plan has nothing to follow: `ArchieError`."""
    from archie_sim.runner import RunOutcome
    from archie_sim.sim.simulate import simulate_plan
    from planner.problem import Plan

    scenario = _scenario(scenario_or_world, query, physical=True)
    if path is None:
        path = plan(scenario, planner=planner)
    if isinstance(path, RunOutcome):
        path = path.plan
    if isinstance(path, Plan):
        if not path.solved:
            raise ArchieError(f"{scenario.name}: nothing to simulate: the plan is {path.status.value}")
        path = path.waypoints
    if follower is not None:
        options["follower"] = follower
    return simulate_plan(scenario, path, **options)


def _sweep_argv(options) -> tuple[str, ...]:
    """The `archie-sim sweep` command line equivalent to `options` (recorded in meta.json)."""
    from archie_sim.sweep import SweepOptions

    default = SweepOptions()
    argv = ["sweep", *options.paths]
    flags = {
        "planners": "--planners",
        "out": "--out",
        "repeats": "--repeats",
        "jobs": "--jobs",
        "budgets": "--budgets",
        "time_limit": "--time-limit",
        "follower": "--follower",
        "executor": "--executor",
        "scheduler": "--scheduler",
        "plots": "--plots",
    }
    for name, flag in flags.items():
        value = getattr(options, name)
        if value != getattr(default, name) and value is not None:
            text = ",".join(map(str, value)) if isinstance(value, tuple) else str(value)
            argv += [flag, text]
    argv += [
        flag
        for name, flag in (("resume", "--resume"), ("force", "--force"), ("tree", "--tree"))
        if getattr(options, name)
    ]
    if not options.simulate:
        argv.append("--no-sim")
    return tuple(argv)


def sweep(
    paths: str | os.PathLike | Iterable[str | os.PathLike] | None = None,
    planners: str | Sequence[str] | None = None,
    out: str | os.PathLike | None = None,
    simulate: bool = False,
    *,
    report: bool = False,
    progress: bool = True,
    **options,
) -> pandas.DataFrame:
    """Run every scenario with every planner (as `archie-sim sweep`) and return the rows of
    its ``results.csv`` (`read_results`).

    - `paths`: scenario files or folders (default: the seed's maps).
    - `planners`: configs as a list or one comma-separated text (default: every available
      planner, plug-ins included).
    - `out`: the sweep folder (default: a new temporary folder); the frame's
      ``attrs["folder"]`` names it.
    - `simulate`: walk every solved path in PyBullet (slower; off by default, unlike the CLI).
    - `report`: also write the report (summary.csv, plots, index.html).
    - `progress`: progress lines on stderr.
    - `options`: the other fields of `archie_sim.sweep.SweepOptions` (``repeats``, ``jobs``,
      ``resume``, ``budgets``, ``time_limit``, ``follower``, ``executor``, ``plots``, ...)."""
    import io
    import tempfile

    from archie_sim.cli.sweep import split_planners
    from archie_sim.sweep import DEFAULT_PATHS, SweepOptions, run_sweep

    known = {f.name for f in dataclasses.fields(SweepOptions)} - {"paths", "planners", "out", "simulate", "argv"}
    for key in options:
        if key not in known:
            import difflib

            close = difflib.get_close_matches(key, sorted(known), n=1)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            raise ArchieError(f"sweep: no option '{key}'{hint} (known: {', '.join(sorted(known))})")
    if paths is None:
        paths = DEFAULT_PATHS
    elif isinstance(paths, (str, os.PathLike)):
        paths = (paths,)
    if isinstance(planners, str):
        planners = split_planners(planners)
    folder = Path(out) if out is not None else Path(tempfile.mkdtemp(prefix="archie-sim-sweep-"))
    if "budgets" in options:
        options["budgets"] = tuple(options["budgets"])
    sweep_options = SweepOptions(
        paths=tuple(str(p) for p in paths),
        planners=tuple(planners) if planners else None,
        out=folder,
        simulate=simulate,
        **options,
    )
    sweep_options = dataclasses.replace(sweep_options, argv=_sweep_argv(sweep_options))
    write = None
    if report:
        from archie_sim.report import write_report

        write = write_report
    run_sweep(sweep_options, report=write, stream=None if progress else io.StringIO())
    return read_results(folder)


def read_results(folder: str | os.PathLike) -> pandas.DataFrame:
    """A sweep folder's ``results.csv`` (or that file itself) as a DataFrame: one row per run,
    the columns of the file in its order (`archie_sim.results.COLUMNS`), typed: text and the
    statuses as str, counts as int, ``collides`` as bool, every other number as float (NaN
    where the file's cell is empty). A truncated last line (a sweep killed mid-write) is
    skipped. ``attrs["folder"]`` is the sweep folder."""
    import numpy as np
    import pandas as pd

    from archie_sim.results import COLUMNS, RunResult, iter_results

    rows = list(iter_results(folder))
    kinds = {f.name: f.type for f in dataclasses.fields(RunResult)}
    columns = {}
    for name in COLUMNS:
        values = [getattr(row, name) for row in rows]
        kind = kinds[name]
        if kind in ("PlanStatus", "SimStatus"):
            columns[name] = pd.Series([v.value for v in values], dtype=object)
        elif kind == "str":
            columns[name] = pd.Series(values, dtype=object)
        elif kind in ("int", "bool"):
            columns[name] = pd.Series(np.array(values, dtype=kind))
        else:
            columns[name] = pd.Series(np.array([math.nan if v is None else v for v in values], dtype=float))
    frame = pd.DataFrame(columns)
    path = Path(folder)
    frame.attrs["folder"] = str(path if path.is_dir() else path.parent)
    return frame
