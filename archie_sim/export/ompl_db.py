"""Export a results table as the SQLite database that OMPL's benchmark statistics script
(``ompl_benchmark_statistics.py``) writes, so the results open in Planner Arena.

The tables and their columns follow that script: ``experiments`` (one row per experiment),
``plannerConfigs`` (one row per planner label), ``enums`` (names of enumerated values),
``runs`` (one row per scenario x planner, run properties as columns: the script turns a
property ``solution length REAL`` into the column ``solution_length``), ``progress`` (left
empty: archie-sim records no anytime progress) and the views ``bestPlannerConfigs`` and
``bestPlannerConfigsPerExperiment``.

Grouping: by default the whole results file is ONE experiment and each scenario is one run of
every planner, so Planner Arena's per-planner box plots show the spread over scenarios of
time, success, clearance and (the comparable measure across maps) the ratio to the optimum.
``per_scenario=True`` makes one experiment per scenario instead (one run per planner each).

Units: ``time`` seconds (median planning wall time), lengths and clearances metres.
"""

from __future__ import annotations

import json
import math
import platform
import sqlite3
from datetime import UTC, datetime
from pathlib import Path

from archie_sim import __version__
from archie_sim.errors import ResultsError
from archie_sim.results import RunResult, read_results
from archie_sim.sim.status import SimStatus
from planner.problem import PlanStatus
from planner.registry import parse_config

SCHEMA = """
CREATE TABLE experiments
    (id INTEGER PRIMARY KEY AUTOINCREMENT, name VARCHAR(512),
    totaltime REAL, timelimit REAL, memorylimit REAL, runcount INTEGER,
    version VARCHAR(128), hostname VARCHAR(1024), cpuinfo TEXT,
    date DATETIME, seed VARCHAR(24), setup TEXT);
CREATE TABLE plannerConfigs
    (id INTEGER PRIMARY KEY AUTOINCREMENT, name VARCHAR(512) NOT NULL, settings TEXT);
CREATE TABLE enums
    (name VARCHAR(512), value INTEGER, description TEXT, PRIMARY KEY (name, value));
CREATE TABLE runs
    (id INTEGER PRIMARY KEY AUTOINCREMENT, experimentid INTEGER, plannerid INTEGER,
    FOREIGN KEY (experimentid) REFERENCES experiments(id) ON DELETE CASCADE,
    FOREIGN KEY (plannerid) REFERENCES plannerConfigs(id) ON DELETE CASCADE);
CREATE TABLE progress
    (runid INTEGER, time REAL, PRIMARY KEY (runid, time),
    FOREIGN KEY (runid) REFERENCES runs(id) ON DELETE CASCADE);
"""

STATUSES = tuple(status.value for status in PlanStatus)  # the enum's values, in its order
SIM_STATUSES = tuple(status.value for status in SimStatus)

# Run properties: (column, SQL type as in OMPL's logs, value from a RunResult).
RUN_PROPERTIES = (
    ("time", "REAL", lambda r: None if r.plan_ms_median is None else r.plan_ms_median / 1000.0),
    ("solved", "BOOLEAN", lambda r: int(r.solved)),
    ("status", "ENUM", lambda r: STATUSES.index(r.status) if r.status in STATUSES else None),
    ("solution_length", "REAL", lambda r: r.path_length_m),
    ("solution_clearance", "REAL", lambda r: r.min_clearance_m),
    ("solution_segments", "INTEGER", lambda r: max(r.n_waypoints - 1, 0) if r.solved else None),
    ("solution_collides", "BOOLEAN", lambda r: int(r.collides) if r.solved else None),
    ("optimal_length", "REAL", lambda r: r.optimal_length_m),
    ("ratio_to_optimal", "REAL", lambda r: r.ratio),
    ("scenario", "ENUM", None),  # filled from the scenario index
    ("obstacles", "INTEGER", lambda r: r.n_obstacles),
    ("sim_status", "ENUM", lambda r: SIM_STATUSES.index(r.sim_status) if r.sim_status in SIM_STATUSES else None),
    ("sim_contacts", "INTEGER", lambda r: r.sim_contacts),
    ("sim_clearance", "REAL", lambda r: r.sim_min_clearance_m),
    ("tracking_error_max", "REAL", lambda r: r.tracking_error_max_m),
)


def _finite(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _settings(label: str) -> str:
    """OMPL stores a planner's settings as ``key = value;`` lines."""
    try:
        config = parse_config(label)
    except Exception:  # noqa: BLE001 - a label from an older or foreign planner list
        return ""
    return "".join(f"{key} = {value};" for key, value in config.params)


def _time_limit(labels) -> float:
    limits = []
    for label in labels:
        try:
            params = dict(parse_config(label).params)
        except Exception:  # noqa: BLE001
            continue
        if "time_limit" in params:
            limits.append(float(params["time_limit"]))
    return max(limits) if limits else 0.0


def _meta(results_path: Path) -> dict:
    folder = results_path if results_path.is_dir() else results_path.parent
    meta_path = folder / "meta.json"
    if not meta_path.exists():
        return {}
    try:
        return json.loads(meta_path.read_text())
    except (OSError, ValueError) as exc:
        raise ResultsError(f"{meta_path}: (file): cannot be read: {exc}") from None


def export_ompl_db(results_path, out, *, per_scenario: bool = False, name: str | None = None) -> Path:
    """Write `out` (replaced if it exists) from the results at `results_path` (a
    ``results.csv`` or its folder). Returns the database path."""
    results_path = Path(results_path)
    rows = read_results(results_path)
    if not rows:
        raise ResultsError(f"{results_path}: (file): no result rows to export")
    meta = _meta(results_path)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.exists():
        out.unlink()
    folder = results_path if results_path.is_dir() else results_path.parent
    base_name = name or folder.name or "archie-sim"
    scenarios = sorted({r.scenario for r in rows})
    labels = list(dict.fromkeys(r.planner for r in rows))

    db = sqlite3.connect(out)
    try:
        db.execute("PRAGMA foreign_keys = ON")
        db.executescript(SCHEMA)
        for column, kind, _ in RUN_PROPERTIES:
            db.execute(f"ALTER TABLE runs ADD {column} {kind}")
        enums = {"status": STATUSES, "sim_status": SIM_STATUSES, "scenario": scenarios}
        for enum_name, values in enums.items():
            db.executemany(
                "INSERT INTO enums VALUES (?, ?, ?)", [(enum_name, i, text) for i, text in enumerate(values)]
            )
        planner_ids = {}
        for label in labels:
            cursor = db.execute("INSERT INTO plannerConfigs (name, settings) VALUES (?, ?)", (label, _settings(label)))
            planner_ids[label] = cursor.lastrowid

        groups = [(s, [r for r in rows if r.scenario == s]) for s in scenarios] if per_scenario else [(None, rows)]
        for scenario, group in groups:
            experiment_id = _insert_experiment(db, base_name if scenario is None else scenario, group, meta)
            columns = ["experimentid", "plannerid"] + [c for c, _, _ in RUN_PROPERTIES]
            insert = f"INSERT INTO runs ({', '.join(columns)}) VALUES ({', '.join('?' * len(columns))})"
            for result in group:
                values = [experiment_id, planner_ids[result.planner]]
                for _column, _, getter in RUN_PROPERTIES:
                    values.append(scenarios.index(result.scenario) if getter is None else _finite(getter(result)))
                db.execute(insert, values)
        _create_views(db)
        db.commit()
    finally:
        db.close()
    return out


def _insert_experiment(db, name: str, group: list[RunResult], meta: dict) -> int:
    runs_per_planner: dict[str, int] = {}
    for result in group:
        runs_per_planner[result.planner] = runs_per_planner.get(result.planner, 0) + 1
    total = sum((r.plan_ms_median or 0.0) * max(r.repeats, 1) for r in group) / 1000.0
    setup = json.dumps(
        {
            "command": meta.get("command"),
            "scenarios": sorted({r.scenario for r in group}),
            "planners": list(runs_per_planner),
            "git": meta.get("git"),
        },
        indent=1,
    )
    cursor = db.execute(
        "INSERT INTO experiments (name, totaltime, timelimit, memorylimit, runcount, version, hostname, "
        "cpuinfo, date, seed, setup) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
        (
            name,
            total,
            _time_limit(runs_per_planner),
            0.0,
            max(runs_per_planner.values()),
            f"archie-sim {meta.get('archie_sim_version', __version__)}",
            meta.get("hostname") or platform.node(),
            meta.get("cpu") or platform.processor(),
            meta.get("started") or datetime.now(UTC).isoformat(timespec="seconds"),
            str(meta.get("seeds", meta.get("seed", 0))),
            setup,
        ),
    )
    return cursor.lastrowid


def _create_views(db) -> None:
    """The two summary views OMPL's script adds (best configuration of each planner by
    success rate, then mean time), overall and per experiment."""
    per_run = (
        "SELECT plannerid, plannerConfigs.name AS plannerName, experimentid, solved, time AS total_time "
        "FROM plannerConfigs INNER JOIN experiments INNER JOIN runs "
        "ON plannerConfigs.id = runs.plannerid AND experiments.id = runs.experimentid"
    )
    db.execute(
        "CREATE VIEW bestPlannerConfigsPerExperiment AS "
        "SELECT plannerid, experimentid, MIN(avg_solved) AS avg_solved, avg_total_time FROM ("
        "SELECT plannerid, plannerName, experimentid, AVG(solved) AS avg_solved, AVG(total_time) AS avg_total_time "
        f"FROM ({per_run}) GROUP BY plannerid, experimentid) "
        "GROUP BY plannerName, experimentid ORDER BY avg_solved DESC, avg_total_time ASC"
    )
    db.execute(
        "CREATE VIEW bestPlannerConfigs AS "
        "SELECT plannerid, MIN(avg_solved) AS avg_solved, avg_total_time FROM ("
        "SELECT plannerid, plannerName, AVG(solved) AS avg_solved, AVG(total_time) AS avg_total_time "
        f"FROM ({per_run}) GROUP BY plannerid) "
        "GROUP BY plannerName ORDER BY avg_solved DESC, avg_total_time ASC"
    )
