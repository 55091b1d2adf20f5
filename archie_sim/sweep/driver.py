"""Sweeps: every scenario x every planner config, in parallel, streamed to disk, resumable.

One task is one scenario with the planner configs still to run on it: the worker computes
the optimum once (the reference of every ratio) and runs each config through
`archie_sim.runner.run_one` (`archie_sim.sweep.worker`). Tasks carry the scenario's YAML text and each planner's
``module:Class`` target, so they run on any machine that has the code (see
`archie_sim.sweep.executors`).

Time limits: a slow planner is timed over fewer repeats (none starts once a quarter of the
limit is used; the `repeats` column says how many ran). Each run (its repeats and its
simulation) is stopped after `time_limit` seconds
inside the worker (SIGALRM where available) and becomes a `limit` row; as a backstop the
executor kills a worker whose whole task overruns, and those runs become `limit` rows too. A
worker that dies turns its scenario's unfinished runs into `error` rows. Finished rows are
on disk already: results.csv is appended to and flushed per task. Rows of a worker that died
(``worker: worker process died ...``) are not finished: ``--resume`` runs them again.

The output folder: a folder that holds an earlier sweep's results is never overwritten
silently. Without ``resume`` or ``force`` the sweep refuses to start; ``force`` removes the
files archie-sim wrote there (`archie_sim.sweep.folder.written_files`; a user's own files
stay) and says so; ``resume`` refuses options other than the folder's (`RESUME_OPTIONS`)
unless ``force`` is given too, and then records the change in meta.json
(``resume_changes``).

Memory: the sweep process keeps, per scenario, its file path and name (the order of the
final sort and the resume check; its size is in docs/design-notes.md) and, with ``--resume``, a bit per finished
planner; never scenarios, rows or paths. Scenario files are read as their tasks are built,
rows are sorted at the end by byte offsets (`archie_sim.sweep.store.sort_results`), and the
folder's files are cleaned for resuming by streaming copies.
"""

from __future__ import annotations

import importlib
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from archie_sim.errors import ArchieError, SimError
from archie_sim.scenario import SEED_DIR
from archie_sim.sim.follower import DEFAULT_FOLLOWER, follower_params
from archie_sim.sweep import provenance
from archie_sim.sweep.catalogue import catalogue, read_text
from archie_sim.sweep.executors import make_executor
from archie_sim.sweep.folder import (
    SweepDir,
    append_jsonl,
    copy_clean_jsonl,
    holds_results,
    write_trajectory,
    written_files,
)
from archie_sim.sweep.planners import planner_seeds, resolve_planners
from archie_sim.sweep.progress import Progress
from archie_sim.sweep.store import (
    append_rows,
    copy_clean,
    header_of,
    scan_rows,
    sort_results,
    write_header,
)
from archie_sim.sweep.worker import (
    DEFAULT_REPEATS,
    DEFAULT_TIME_LIMIT,
    SweepTask,
    TaskOutput,
    rerun_on_resume,
    rows_for_failed_task,
    run_task,
)

__all__ = ["DEFAULT_PATHS", "RESUME_OPTIONS", "SweepOptions", "SweepOutcome", "finalize_results", "run_sweep"]

DEFAULT_PATHS = (str(SEED_DIR),)  # the seed maps shipped with the package
HARD_LIMIT_SLACK = 60.0  # seconds added to a task's backstop limit
# The meta.json keys of the options that shape a row: `--resume` refuses to mix rows made
# with other values (option name for messages, meta.json key).
RESUME_OPTIONS = (
    ("--planners", "planners"),
    ("--no-sim", "simulate"),
    ("--follower", "follower"),
    ("--repeats", "repeats"),
    ("--budgets", "budgets_s"),
    ("--time-limit", "time_limit_s"),
    ("--sensing", "sensing"),
)


@dataclass(frozen=True)
class SweepOptions:
    paths: tuple[str, ...] = DEFAULT_PATHS
    planners: tuple[str, ...] | None = None
    out: Path = Path("reports/latest")
    simulate: bool = True
    repeats: int = DEFAULT_REPEATS
    jobs: int | None = None
    resume: bool = False
    force: bool = False  # replace an earlier sweep's files; with resume: accept other options
    budgets: tuple[float, ...] = ()
    time_limit: float | None = DEFAULT_TIME_LIMIT
    follower: str | None = None
    executor: str = "local"
    scheduler: str | None = None  # tls://HOST:PORT (or tcp://) for executor "dask"
    plots: str | None = None  # scenario pictures (--plots); None: the report's default
    tree: bool = False
    single_file: bool = False  # the report also in one file, report.html
    argv: tuple[str, ...] | None = None
    sensing: dict | None = None  # closed loop: overrides of each scenario's sensing: block (None: open loop)


@dataclass(frozen=True)
class SweepOutcome:
    sweep: SweepDir
    rows: int  # rows in results.csv at the end
    ran: int  # runs done by this invocation
    skipped: int  # runs found done already (resume)
    wall_s: float


def _check_simulation() -> None:
    try:
        importlib.import_module("archie_sim.sim.simulate")
    except ImportError as exc:
        raise SimError(f"simulation is not available ({exc}); run with --no-sim") from None


def _remove_earlier(sweep: SweepDir, stream) -> None:
    """``--force``: remove the files archie-sim wrote in DIR, saying which."""
    files = written_files(sweep)
    rows = 0
    if sweep.results.is_file():
        rows = sum(1 for _ in scan_rows(sweep.results)) if header_of(sweep.results) else 0
    top = [f.name + (f" ({rows} rows)" if f == sweep.results else "") for f in files if f.parent == sweep.root]
    folders = (sweep.plots, sweep.trajectories, sweep.pages)
    counts = {folder: sum(1 for f in files if f.parent == folder) for folder in folders}
    kept = 0
    for folder in folders:
        if folder.is_dir():
            kept += sum(1 for f in folder.iterdir()) - counts[folder]
    what = top + [f"{n} files in {folder.name}/" for folder, n in counts.items() if n]
    print(
        f"sweep: --force: removing what archie-sim wrote in {sweep.root}: {', '.join(what) or 'nothing'}"
        + (f"; keeping {kept} other files in plots/, trajectories/ and scenarios/" if kept else ""),
        file=stream,
    )
    for file in files:
        file.unlink()


def _start_files(
    sweep: SweepDir, resume: bool, labels: Sequence[str], force: bool = False, stream=None
) -> dict[str, int]:
    """Prepare DIR; with `resume`, return which runs are finished, as scenario -> bit mask
    over `labels` (bit k: ``labels[k]`` has a row that is not a dead worker's), with
    results.csv and paths.jsonl rewritten without a truncated last line so that appending is
    safe (streamed). Without `resume`, a DIR that holds results is refused unless `force`,
    which removes archie-sim's files there first."""
    done: dict[str, int] = {}
    if resume and sweep.results.exists():
        bit = {label: 1 << k for k, label in enumerate(labels)}
        columns = header_of(sweep.results)
        if "scenario" in columns and "planner" in columns:
            i_s, i_p = columns.index("scenario"), columns.index("planner")
            i_st = columns.index("status") if "status" in columns else None
            i_e = columns.index("error") if "error" in columns else None
            for _, _, cells in scan_rows(sweep.results):
                flag = bit.get(cells[i_p])
                if flag and not (i_st is not None and i_e is not None and rerun_on_resume(cells[i_st], cells[i_e])):
                    done[cells[i_s]] = done.get(cells[i_s], 0) | flag
            copy_clean(sweep.results)
        else:
            write_header(sweep.results)
        copy_clean_jsonl(sweep.paths)
        return done
    if not resume and holds_results(sweep):
        if not force:
            raise ArchieError(
                f"{sweep.root}: --out: holds the results of an earlier sweep; "
                "add --resume to finish it, or --force to replace it"
            )
        _remove_earlier(sweep, stream or sys.stderr)
    sweep.root.mkdir(parents=True, exist_ok=True)
    write_header(sweep.results)
    sweep.paths.write_text("")
    return done


def _resume_changes(sweep: SweepDir, previous: dict | None, now: dict) -> list[dict]:
    """The options of `RESUME_OPTIONS` whose values differ between the folder's meta.json
    (`previous`) and this sweep (`now`), as ``{"option", "before", "now"}``; the follower
    counts only where a simulation runs. A folder with rows and no readable meta.json is a
    difference (its options are unknown)."""
    if previous is None:
        if sweep.results.is_file() and any(True for _ in scan_rows(sweep.results)):
            return [{"option": "meta.json", "before": None, "now": "missing or unreadable"}]
        return []
    changes = []
    for option, key in RESUME_OPTIONS:
        if key not in previous:
            continue
        before, after = previous.get(key), now.get(key)
        if key == "follower" and not (previous.get("simulate") or now.get("simulate")):
            continue
        if key == "follower":
            before, after = before or DEFAULT_FOLLOWER, after or DEFAULT_FOLLOWER
        if key in ("planners", "budgets_s"):
            before, after = list(before or ()), list(after or ())
        if before != after:
            changes.append({"option": option, "before": before, "now": after})
    return changes


def _record_resume(meta: dict, previous: dict, resumed: dict, skipped: int) -> None:
    """A resumed sweep's meta.json: the inputs of the scenarios whose rows were made earlier
    and that this sweep was not given are kept from the folder's record (so every row's input
    file stays recorded), and `resumes` lists each resume (when, runs skipped, scenarios
    added and not given, packages whose version changed)."""
    given = {entry["name"] for entry in meta["inputs"]["scenarios"]}
    earlier = previous.get("inputs") or {}
    kept = [e for e in earlier.get("scenarios") or () if e.get("name") not in given]
    meta["inputs"]["scenarios"] = kept + meta["inputs"]["scenarios"]
    maps = {e.get("file"): e for e in earlier.get("maps") or ()}
    maps.update({e["file"]: e for e in meta["inputs"]["maps"]})
    needed = {e.get("map") for e in meta["inputs"]["scenarios"] if e.get("map")}
    meta["inputs"]["maps"] = [maps[f] for f in sorted(maps) if f in needed]
    before, now = previous.get("packages") or {}, meta.get("packages") or {}
    packages = {k: [before.get(k), now.get(k)] for k in sorted(set(before) | set(now)) if before.get(k) != now.get(k)}
    entry = {"resumed": meta["started"], "runs_skipped": skipped, **resumed}
    if packages:
        entry["packages_changed"] = packages
    meta["resumes"] = list(previous.get("resumes") or ()) + [entry]


def _store(sweep: SweepDir, output: TaskOutput, source: str) -> None:
    """Write one finished task: its trajectories and paths.jsonl records first, its
    results.csv rows last. `--resume` counts a run done by its row, so a sweep killed between
    the writes reruns the task (paths.jsonl then holds its records twice; readers keep the
    last) instead of keeping a row whose scenario and path were never written."""
    records = [
        {"kind": "scenario", "scenario": output.scenario, "file": source, "data": output.scenario_data},
        {"kind": "reference", "scenario": output.scenario, **output.reference},
    ]
    for run in output.runs:
        records.append(
            {
                "kind": "path",
                "scenario": output.scenario,
                "planner": run.result.planner,
                "status": run.result.status,
                "waypoints": run.waypoints,
            }
        )
        if run.trajectory is not None and len(run.trajectory):
            write_trajectory(
                sweep.trajectory_file(output.scenario, run.result.planner),
                run.trajectory,
                keep_times=(run.result.sim_first_contact_s,),  # the report marks the contact there
            )
    append_jsonl(sweep.paths, records)
    append_rows(sweep.results, (run.result for run in output.runs))


def _show(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list):
        return "[" + ", ".join(map(str, value)) + "]"
    return "none" if value is None else str(value)


def _sensing_record(overrides: dict) -> dict:
    """meta.json's ``sensing``: every default of a closed-loop run (the sensor's, ``known`` and
    ``on_failure``)
    with the sweep's overrides applied (a scenario's own sensing: block may change them for
    that scenario), and the overrides themselves."""
    from archie_sim.sim.sensor import sensing_from_dict

    return {"defaults": sensing_from_dict(overrides).to_dict(), "overrides": dict(overrides)}


def _sensor_defaults(overrides: dict) -> dict:
    """meta.json's ``defaults.sensor`` for a closed-loop sweep: the sensor's parameters,
    ``known`` and ``on_failure`` (the sweep's overrides applied; a scenario's sensing: block may change them for
    that scenario), the mapper's thresholds and the replanning rule's constants."""
    import json

    from archie_sim.sim import closed_loop
    from archie_sim.sim.sensor import sensing_from_dict
    from planner.online_mapper import MapperConfig

    sensing = sensing_from_dict(overrides)
    record = {
        **sensing.to_dict(),
        "mapper": MapperConfig(noise_m=sensing.sensor.noise_m).to_dict(),
        "block_slack_m": closed_loop.BLOCK_SLACK_M,
        "min_walk_m": closed_loop.MIN_WALK_M,
        "timeout_factor": closed_loop.TIMEOUT_FACTOR,
    }
    return json.loads(json.dumps(record))


def _with_recorded_walk(previous: dict | None) -> dict | None:
    """`previous` (a folder's meta.json) as a copy in which a closed-loop sweep recorded before
    ``on_failure`` existed says ``on_failure: walk`` in its ``sensing.defaults`` and
    ``defaults.sensor``, so that `--resume` does not count the new key as a change. Only a record
    that holds ``min_walk_m`` walked (the rule came with that constant); an older one stopped,
    and is left as it is (refused as before: its ``min_walk_m``, and now ``on_failure``, are
    missing)."""
    import copy

    defaults = (previous or {}).get("defaults")
    sensor = defaults.get("sensor") if isinstance(defaults, dict) else None
    if not isinstance(sensor, dict) or "min_walk_m" not in sensor or "on_failure" in sensor:
        return previous
    previous = copy.deepcopy(previous)
    previous["defaults"]["sensor"]["on_failure"] = "walk"
    sensing = previous.get("sensing")
    if isinstance(sensing, dict) and isinstance(sensing.get("defaults"), dict):
        sensing["defaults"].setdefault("on_failure", "walk")
    return previous


def finalize_results(sweep: SweepDir, scenario_rank: dict[str, int], planner_order: Sequence[str]) -> int:
    """Rewrite results.csv sorted by scenario (`scenario_rank`: name -> position as loaded;
    others after, by name) then planner (as given), one row per pair (the last written), so
    two sweeps of the same input give the same file apart from timings. Streams the file
    (a few integers per row in memory); returns the number of rows."""
    return sort_results(sweep.results, scenario_rank, {name: i for i, name in enumerate(planner_order)})


def run_sweep(options: SweepOptions, report: Callable[..., object] | None = None, stream=None) -> SweepOutcome:
    """Run the sweep described by `options` into ``options.out`` and write its report."""
    began = time.perf_counter()
    stream = stream or sys.stderr
    if options.repeats < 1:
        raise ArchieError(f"--repeats: must be at least 1, got {options.repeats}")
    if options.follower is not None:
        follower_params(options.follower)  # SimError naming the known modes
    if options.sensing is not None:
        from archie_sim.sim.scene import DEFAULT_TIMESTEP
        from archie_sim.sim.sensor import sensing_from_dict

        sensing_from_dict(options.sensing).sensor.check_rate(1.0 / DEFAULT_TIMESTEP)  # one line, before any run
    out = Path(options.out)
    if out.exists() and not out.is_dir():
        raise ArchieError(f"{out}: --out: exists and is not a folder")
    scenarios = catalogue(options.paths)
    if not scenarios.files:
        raise ArchieError(f"{', '.join(map(str, options.paths))}: (file): no scenario files found")
    refs = resolve_planners(options.planners, options.budgets)
    labels = [ref.label for ref in refs]
    if options.simulate:
        _check_simulation()
    sweep = SweepDir(options.out)
    previous = _with_recorded_walk(provenance.read(sweep.meta)) if options.resume else None
    option_values = {
        "planners": labels,
        "simulate": options.simulate,
        "repeats": options.repeats,
        "time_limit_s": options.time_limit,
        "budgets_s": list(options.budgets),
        "follower": options.follower,
        "sensing": None if options.sensing is None else _sensing_record(options.sensing),
    }
    changes = _resume_changes(sweep, previous, option_values) if options.resume else []
    if changes and not options.force:
        said = "; ".join(f"{c['option']} {_show(c['before'])} -> {_show(c['now'])}" for c in changes)
        raise ArchieError(
            f"{sweep.meta}: --resume: other options than the folder was made with ({said}); "
            "rerun with the folder's options, or add --force to mix them (recorded in meta.json)"
        )
    inputs = provenance.input_digests(scenarios.names, scenarios.files, scenarios.maps)
    defaults = provenance.effective_defaults(options.simulate, options.follower, options.repeats, options.time_limit)
    if options.sensing is not None:
        defaults["sensor"] = _sensor_defaults(options.sensing)
    input_changes: list[dict] = []
    resumed: dict = {}
    if previous:
        input_changes, resumed = provenance.resume_differences(previous, inputs, defaults)
    if input_changes and not options.force:
        said = "; ".join(provenance.describe_change(c) for c in input_changes[:3])
        more = f"; {len(input_changes) - 3} more" if len(input_changes) > 3 else ""
        raise ArchieError(
            f"{sweep.meta}: --resume: the inputs differ from those the folder's rows were made with "
            f"({said}{more}); rerun with the folder's files, or add --force to mix them (recorded in meta.json)"
        )
    changes += input_changes
    done = _start_files(sweep, options.resume, labels, options.force, stream)
    all_bits = (1 << len(refs)) - 1
    skipped = sum(bin(done.get(name, 0) & all_bits).count("1") for name in scenarios.names)
    total = len(scenarios.files) * len(refs) - skipped

    def make_tasks():  # lazily: each file is read only when its task is handed out
        for file, name in zip(scenarios.files, scenarios.names):
            mask = done.get(name, 0)
            todo = tuple(ref for k, ref in enumerate(refs) if not mask >> k & 1)
            if todo:
                yield SweepTask(
                    read_text(file),
                    file,
                    todo,
                    options.repeats,
                    options.simulate,
                    options.follower,
                    options.time_limit,
                    sensing=options.sensing,
                )

    tasks = make_tasks()
    meta = provenance.collect(
        list(options.argv) if options.argv is not None else None,
        scenario_count=len(scenarios.files),
        scenario_paths=[str(p) for p in options.paths],
        **option_values,
        executor=options.executor,
        jobs=options.jobs or os.cpu_count(),
        seeds={
            "planners": planner_seeds(refs),
            "scenarios": "fixed by each scenario file (generated files name their seed)",
        },
        resumed_runs_skipped=skipped,
        defaults=defaults,
        inputs=inputs,
    )
    if previous:
        meta["previous"] = {k: previous.get(k) for k in ("command", "started", "finished", "git")}
        meta["previous"].update({key: previous.get(key) for _, key in RESUME_OPTIONS if key in previous})
        meta["previous"].update({key: previous[key] for key in ("packages", "defaults") if key in previous})
        if previous.get("resume_changes"):
            meta["resume_changes"] = list(previous["resume_changes"])
    if changes:  # --resume --force with other options or inputs: the rows mix them, say so
        meta.setdefault("resume_changes", []).append({"resumed": meta["started"], "changes": changes})
    if previous is not None and options.resume:
        _record_resume(meta, previous, resumed, skipped)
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
                output = finished.value if finished.ok else rows_for_failed_task(finished)
                _store(sweep, output, finished.task.source)
                ran += len(output.runs)
                progress.update(len(output.runs), sum(1 for r in output.runs if not r.result.solved))
    finally:
        progress.close()
    rows = finalize_results(sweep, scenarios.rank, labels)
    meta["finished"] = provenance.now()
    meta["wall_s"] = round(time.perf_counter() - began, 3)
    meta["rows"] = rows
    provenance.write(sweep.meta, meta)
    if report is not None:
        extra = {} if options.plots is None else {"plots": options.plots}
        if options.single_file:
            extra["single_file"] = True
        report(sweep, tree=options.tree, jobs=options.jobs, **extra)
    return SweepOutcome(sweep, rows, ran, skipped, time.perf_counter() - began)
