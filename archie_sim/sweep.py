"""Sweeps: every scenario x every planner config, in parallel, streamed to disk, resumable.

One task is one scenario with the planner configs still to run on it: the worker computes
the optimum once (the reference of every ratio) and runs each config through
`archie_sim.runner.run_one`. Tasks carry the scenario's YAML text and each planner's
``module:Class`` target, so they run on any machine that has the code (see
`archie_sim.executors`).

Time limits: a slow planner is timed over fewer repeats (none starts once a quarter of the
limit is used; the `repeats` column says how many ran). Each run (its repeats and its simulation) is stopped after `time_limit` seconds
inside the worker (SIGALRM where available) and becomes a `limit` row; as a backstop the
executor kills a worker whose whole task overruns, and those runs become `limit` rows too. A
worker that dies turns its scenario's unfinished runs into `error` rows. Finished rows are
on disk already: results.csv is appended to and flushed per task.

Memory: the sweep process keeps, per scenario, its file path and name (the order of the
final sort and the resume check; ~160 bytes measured) and, with ``--resume``, a bit per finished
planner; never scenarios, rows or paths. Scenario files are read as their tasks are built,
rows are sorted at the end by byte offsets (`archie_sim.results.sort_results`), and the
folder's files are cleaned for resuming by streaming copies.
"""

from __future__ import annotations

import contextlib
import dataclasses
import importlib
import os
import signal
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable, Sequence

import numpy as np

from archie_sim import provenance
from archie_sim.errors import ArchieError, PlannerError, ScenarioError, SimError
from archie_sim.executors import Done, make_executor
from archie_sim.results import RunResult, append_rows, copy_clean, header_of, scan_rows, sort_results, write_header
from archie_sim.runner import reference_plan, run_one
from archie_sim.scenario import Scenario, load_scenario, parse_scenario, scenario_paths
from archie_sim.sweepdir import SweepDir, append_jsonl, copy_clean_jsonl, write_trajectory
from planner import registry
from planner.problem import Plan, PlanStatus

DEFAULT_PATHS = ("scenarios/seed",)
DEFAULT_REPEATS = 5
DEFAULT_TIME_LIMIT = 60.0  # seconds per run
HARD_LIMIT_SLACK = 60.0  # seconds added to a task's backstop limit
REPEAT_SHARE = 0.25  # no further timed repeat starts once planning used this share of the limit


class RunTimeLimit(BaseException):
    """Raised by the alarm inside a worker. A BaseException, so that a planner's (or
    `timed_plan`'s) ``except Exception`` cannot swallow it."""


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


@dataclass(frozen=True)
class RunRecord:
    result: RunResult
    waypoints: list
    trajectory: np.ndarray | None = None


@dataclass(frozen=True)
class TaskOutput:
    scenario: str
    scenario_data: dict
    reference: dict  # status, length (m or None), waypoints
    runs: tuple[RunRecord, ...]


# ----------------------------------------------------------------------------- worker side


@contextlib.contextmanager
def time_limit(seconds: float | None):
    """Raise `RunTimeLimit` in this thread after `seconds`: by SIGALRM in the main thread of
    a POSIX process; in another thread (a Dask worker runs tasks in threads) by an
    asynchronous exception raised in this thread by a timer, which takes effect between
    Python bytecodes (not inside one long native call). The executor's backstop remains."""
    if seconds is None or not seconds > 0:
        yield
        return
    if not (hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()):
        with _thread_time_limit(seconds):
            yield
        return

    def _ring(signum, frame):
        raise RunTimeLimit(f"past the time limit of {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, _ring)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


@contextlib.contextmanager
def _thread_time_limit(seconds: float):
    import ctypes

    target = threading.get_ident()
    lock = threading.Lock()
    state = {"done": False}

    def _ring():
        with lock:
            if not state["done"]:
                ctypes.pythonapi.PyThreadState_SetAsyncExc(
                    ctypes.c_ulong(target), ctypes.py_object(_ThreadTimeLimit))
                state["fired"] = True

    timer = threading.Timer(seconds, _ring)
    timer.daemon = True
    timer.start()
    try:
        yield
    except _ThreadTimeLimit:
        raise RunTimeLimit(f"past the time limit of {seconds:g} s") from None
    finally:
        with lock:
            state["done"] = True
        timer.cancel()


class _ThreadTimeLimit(RunTimeLimit):
    """What the timer raises in the worker thread (turned into a `RunTimeLimit` with its
    message by `_thread_time_limit`)."""


def failed_result(scenario: Scenario, label: str, status: str, message: str, optimal_length=None, repeats=0) -> RunResult:
    return RunResult(
        scenario=scenario.name, planner=label, status=status, n_obstacles=scenario.n_obstacles,
        optimal_length_m=optimal_length, repeats=repeats, error=message, file=scenario.file,
    )


def run_task(task: SweepTask) -> TaskOutput:
    """Run one scenario's planners (the worker's function)."""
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
    runs = []
    for ref in task.planners:
        try:
            with time_limit(task.time_limit):
                outcome = run_one(
                    scenario, ref, repeats=task.repeats, simulate=task.simulate,
                    follower=task.follower, reference=reference,
                    repeat_budget_s=task.time_limit * REPEAT_SHARE if task.time_limit else None,
                )
        except RunTimeLimit as exc:
            runs.append(RunRecord(failed_result(scenario, ref.label, "limit", f"run {exc}", optimal_length), []))
            continue
        except Exception as exc:  # noqa: BLE001 - a bug outside plan(): reported, sweep goes on
            runs.append(RunRecord(failed_result(scenario, ref.label, "error", f"{type(exc).__name__}: {exc}", optimal_length), []))
            continue
        trajectory = getattr(outcome.sim, "trajectory", None) if outcome.sim is not None else None
        runs.append(RunRecord(outcome.result, outcome.plan.waypoints.tolist(),
                              None if trajectory is None else np.asarray(trajectory, dtype=float)))
    return TaskOutput(
        scenario=scenario.name,
        scenario_data=scenario.to_dict(),
        reference={"status": reference.status.value, "length": optimal_length,
                   "waypoints": reference.waypoints.tolist(), "message": reference.message},
        runs=tuple(runs),
    )


# ----------------------------------------------------------------------------- planners


def resolve_planners(names: Sequence[str] | None, budgets: Sequence[float] = ()) -> list[PlannerRef]:
    """Planner config texts (default: every available planner) -> refs, with every planner
    that has a ``time_limit`` parameter expanded into one config per budget (seconds)."""
    texts = list(names) if names else registry.available()
    if not texts:
        raise PlannerError("--planners: no planner is available")
    refs: list[PlannerRef] = []
    for text in texts:
        config = registry.parse_config(text)
        spec = registry.get_spec(config.name)
        if not spec.installed():
            config.make()  # raises PlannerError with the install hint
        configs = [config]
        if budgets:
            try:
                has_budget = "time_limit" in registry.parameters(config.name)
            except ImportError as exc:
                raise PlannerError(f"planner '{config.name}' cannot be loaded: {exc}") from None
            if has_budget:
                configs = [config.with_params(time_limit=float(b)) for b in budgets]
        for c in configs:
            ref = PlannerRef(c.name, spec.target, c.params, c.label)
            if ref.label not in (r.label for r in refs):
                refs.append(ref)
    return refs


def parse_budgets(text: str | None) -> list[float]:
    if not text:
        return []
    try:
        budgets = [float(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise ArchieError(f"--budgets: expected seconds separated by commas, got {text!r}") from None
    if not budgets or any(not (b > 0) for b in budgets):
        raise ArchieError(f"--budgets: every budget must be a positive number of seconds, got {text!r}")
    return budgets


# ----------------------------------------------------------------------------- progress


class Progress:
    """A tqdm bar on a terminal; otherwise one line per 10 % (and at least every minute)."""

    def __init__(self, total: int, stream=None, tty: bool | None = None):
        self.total, self.done, self.failed = total, 0, 0
        self.stream = stream or sys.stderr
        self.began = time.perf_counter()
        self._bar = None
        self._next_percent = 10
        self._last_line = self.began
        if tty is None:
            tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        if tty and total:
            from tqdm import tqdm

            self._bar = tqdm(total=total, unit="run", file=self.stream, dynamic_ncols=True)

    def update(self, rows: int, failed: int) -> None:
        self.done += rows
        self.failed += failed
        if self._bar is not None:
            self._bar.update(rows)
            self._bar.set_postfix(failed=self.failed, refresh=False)
            return
        percent = 100 * self.done / self.total if self.total else 100
        now = time.perf_counter()
        if percent >= self._next_percent or now - self._last_line > 60 or self.done == self.total:
            while self._next_percent <= percent:
                self._next_percent += 10
            self._last_line = now
            print(f"sweep: {self.done}/{self.total} runs ({percent:.0f} %), {self.failed} not solved, "
                  f"{now - self.began:.1f} s", file=self.stream, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


# ----------------------------------------------------------------------------- the sweep


@dataclass(frozen=True)
class SweepOptions:
    paths: tuple[str, ...] = DEFAULT_PATHS
    planners: tuple[str, ...] | None = None
    out: Path = Path("reports/latest")
    simulate: bool = True
    repeats: int = DEFAULT_REPEATS
    jobs: int | None = None
    resume: bool = False
    budgets: tuple[float, ...] = ()
    time_limit: float | None = DEFAULT_TIME_LIMIT
    follower: str | None = None
    executor: str = "local"
    scheduler: str | None = None  # tcp://HOST:PORT for executor "dask"
    plots: str = "auto"
    tree: bool = False
    argv: tuple[str, ...] | None = None


@dataclass(frozen=True)
class SweepOutcome:
    sweep: SweepDir
    rows: int  # rows in results.csv at the end
    ran: int  # runs done by this invocation
    skipped: int  # runs found done already (resume)
    wall_s: float


def _check_simulation() -> None:
    try:
        importlib.import_module("archie_sim.simulate")
    except ImportError as exc:
        raise SimError(f"simulation is not available ({exc}); run with --no-sim") from None


@dataclass(frozen=True)
class Catalogue:
    """The scenarios of a sweep without their content: file paths and names, in load order
    (every file was read and validated once; names are unique)."""

    files: tuple[str, ...]
    rank: dict[str, int]  # name -> position

    @property
    def names(self):
        return self.rank.keys()


def catalogue(paths: Sequence[str]) -> Catalogue:
    """Read and validate every scenario file under `paths` (an invalid one stops the sweep
    before it starts), keeping only its path and name."""
    files: list[str] = []
    rank: dict[str, int] = {}
    for path in scenario_paths(paths):
        scenario = load_scenario(path)
        if scenario.name in rank:
            raise ScenarioError(f"{scenario.file}: name: '{scenario.name}' is also the name of {files[rank[scenario.name]]}")
        rank[scenario.name] = len(files)
        files.append(scenario.file)
    return Catalogue(tuple(files), rank)


def _start_files(sweep: SweepDir, resume: bool, labels: Sequence[str]) -> dict[str, int]:
    """Prepare DIR; with `resume`, return which runs are finished, as scenario -> bit mask
    over `labels` (bit k: ``labels[k]`` has a row), with results.csv and paths.jsonl
    rewritten without a truncated last line so that appending is safe (streamed)."""
    sweep.root.mkdir(parents=True, exist_ok=True)
    done: dict[str, int] = {}
    if resume and sweep.results.exists():
        bit = {label: 1 << k for k, label in enumerate(labels)}
        columns = header_of(sweep.results)
        if "scenario" in columns and "planner" in columns:
            i_s, i_p = columns.index("scenario"), columns.index("planner")
            for _, _, cells in scan_rows(sweep.results):
                flag = bit.get(cells[i_p])
                if flag:
                    done[cells[i_s]] = done.get(cells[i_s], 0) | flag
            copy_clean(sweep.results)
        else:
            write_header(sweep.results)
        copy_clean_jsonl(sweep.paths)
        return done
    write_header(sweep.results)
    sweep.paths.write_text("")
    for folder in (sweep.trajectories, sweep.plots):
        if folder.is_dir():
            for old in folder.iterdir():
                if old.is_file():
                    old.unlink()
    return done


def _rows_for_failed_task(done: Done) -> TaskOutput:
    task: SweepTask = done.task
    scenario = parse_scenario(task.scenario_text, task.source)
    status = "limit" if done.timed_out else "error"
    first_line = (done.error or "").strip().splitlines()[-1:] or [""]
    message = f"worker: {first_line[0]}"
    runs = tuple(RunRecord(failed_result(scenario, ref.label, status, message), []) for ref in task.planners)
    return TaskOutput(scenario.name, scenario.to_dict(), {"status": "error", "length": None, "waypoints": []}, runs)


def _store(sweep: SweepDir, output: TaskOutput, source: str) -> None:
    append_rows(sweep.results, (run.result for run in output.runs))
    records = [
        {"kind": "scenario", "scenario": output.scenario, "file": source, "data": output.scenario_data},
        {"kind": "reference", "scenario": output.scenario, **output.reference},
    ]
    for run in output.runs:
        records.append({"kind": "path", "scenario": output.scenario, "planner": run.result.planner,
                        "status": run.result.status, "waypoints": run.waypoints})
        if run.trajectory is not None and len(run.trajectory):
            write_trajectory(sweep.trajectory_file(output.scenario, run.result.planner), run.trajectory)
    append_jsonl(sweep.paths, records)


def finalize_results(sweep: SweepDir, scenario_rank: dict[str, int], planner_order: Sequence[str]) -> int:
    """Rewrite results.csv sorted by scenario (`scenario_rank`: name -> position as loaded;
    others after, by name) then planner (as given), one row per pair (the last written), so
    two sweeps of the same input give the same file apart from timings. Streams the file
    (a few integers per row in memory); returns the number of rows."""
    return sort_results(sweep.results, scenario_rank, {name: i for i, name in enumerate(planner_order)})


def _seeds(refs: Iterable[PlannerRef]) -> dict[str, object]:
    seeds = {}
    for ref in refs:
        try:
            defaults = registry.parameters(ref.name)
        except Exception:  # noqa: BLE001 - provenance must not stop a sweep
            defaults = {}
        params = {**defaults, **dict(ref.params)}
        found = {k: v for k, v in params.items() if "seed" in k}
        if found:
            seeds[ref.label] = found
    return seeds


def run_sweep(options: SweepOptions, report: Callable[..., object] | None = None, stream=None) -> SweepOutcome:
    """Run the sweep described by `options` into ``options.out`` and write its report."""
    began = time.perf_counter()
    stream = stream or sys.stderr
    if options.repeats < 1:
        raise ArchieError(f"--repeats: must be at least 1, got {options.repeats}")
    scenarios = catalogue(options.paths)
    if not scenarios.files:
        raise ArchieError(f"{', '.join(map(str, options.paths))}: (file): no scenario files found")
    refs = resolve_planners(options.planners, options.budgets)
    labels = [ref.label for ref in refs]
    if options.simulate:
        _check_simulation()
    sweep = SweepDir(options.out)
    done = _start_files(sweep, options.resume, labels)
    all_bits = (1 << len(refs)) - 1
    skipped = sum(bin(done.get(name, 0) & all_bits).count("1") for name in scenarios.names)
    total = len(scenarios.files) * len(refs) - skipped

    def make_tasks():  # lazily: each file is read only when its task is handed out
        for file, name in zip(scenarios.files, scenarios.names):
            mask = done.get(name, 0)
            todo = tuple(ref for k, ref in enumerate(refs) if not mask >> k & 1)
            if todo:
                yield SweepTask(_read_text(file), file, todo, options.repeats,
                                options.simulate, options.follower, options.time_limit)

    tasks = make_tasks()
    previous = provenance.read(sweep.meta) if options.resume else None
    meta = provenance.collect(
        list(options.argv) if options.argv is not None else None,
        scenario_count=len(scenarios.files),
        scenario_paths=[str(p) for p in options.paths],
        planners=[ref.label for ref in refs],
        simulate=options.simulate,
        repeats=options.repeats,
        time_limit_s=options.time_limit,
        budgets_s=list(options.budgets),
        follower=options.follower,
        executor=options.executor,
        jobs=options.jobs or os.cpu_count(),
        seeds={"planners": _seeds(refs), "scenarios": "fixed by each scenario file (generated files name their seed)"},
        resumed_runs_skipped=skipped,
    )
    if previous:
        meta["previous"] = {k: previous.get(k) for k in ("command", "started", "finished", "git")}
    provenance.write(sweep.meta, meta)

    progress = Progress(total, stream)
    ran = 0
    hard_limit = None
    if options.time_limit:
        hard_limit = options.time_limit * (len(refs) + 1) + HARD_LIMIT_SLACK
    executor = make_executor(options.executor, options.jobs, scheduler=options.scheduler)
    try:
        if total:
            for finished in executor.map_unordered(run_task, tasks, timeout=hard_limit):
                output = finished.value if finished.ok else _rows_for_failed_task(finished)
                _store(sweep, output, finished.task.source)
                ran += len(output.runs)
                progress.update(len(output.runs), sum(1 for r in output.runs if r.result.status != "solved"))
    finally:
        progress.close()
    rows = finalize_results(sweep, scenarios.rank, labels)
    meta["finished"] = provenance.now()
    meta["wall_s"] = round(time.perf_counter() - began, 3)
    meta["rows"] = rows
    provenance.write(sweep.meta, meta)
    del scenarios, done
    if report is not None:
        report(sweep, plots=options.plots, tree=options.tree)
    return SweepOutcome(sweep, rows, ran, skipped, time.perf_counter() - began)


def _read_text(file: str) -> str:
    """A scenario file's content (what a task carries), read when its task is built."""
    try:
        return Path(file).read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise ArchieError(f"{file}: (file): cannot be read: {exc}") from None
