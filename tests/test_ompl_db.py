"""`archie-sim export-ompl-db`: OMPL's benchmark database schema, read back with sqlite3."""

import sqlite3

import pytest

import archie_sim
from archie_sim.cli import main
from archie_sim.export.ompl_db import export_ompl_db
from archie_sim.results import RunResult
from archie_sim.sweep.store import append_rows, write_header


def _results(folder):
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "results.csv"
    write_header(path)
    append_rows(
        path,
        [
            RunResult("a", "optimal", "solved", 2, 5.0, 5.0, 1.0, 2.0, 1.5, 3, 4, 0.0, False),
            RunResult("a", "ompl-rrtstar:time_limit=0.05", "solved", 2, 5.5, 5.0, 1.1, 60.0, 55.0, 1, 6, -0.01, True),
            RunResult("b", "optimal", "solved", 1, 3.0, 3.0, 1.0, 1.0, 1.0, 1, 3, 0.2, False),
            RunResult(
                "b",
                "ompl-rrtstar:time_limit=0.05",
                "limit",
                1,
                None,
                3.0,
                None,
                50.0,
                50.0,
                1,
                0,
                None,
                False,
                error="no exact solution",
            ),
        ],
    )
    return path


def _rows(db, sql):
    return db.execute(sql).fetchall()


def test_one_experiment_per_results_file(tmp_path):
    out = export_ompl_db(_results(tmp_path / "sweep"), tmp_path / "r.db")
    db = sqlite3.connect(out)
    tables = {name for (name,) in _rows(db, "SELECT name FROM sqlite_master WHERE type IN ('table', 'view')")}
    assert {
        "experiments",
        "plannerConfigs",
        "enums",
        "runs",
        "progress",
        "bestPlannerConfigs",
        "bestPlannerConfigsPerExperiment",
    } <= tables
    experiments = _rows(db, "SELECT name, runcount, timelimit, version FROM experiments")
    assert experiments == [("sweep", 2, 0.05, f"archie-sim {archie_sim.__version__}")]
    assert _rows(db, "SELECT name, settings FROM plannerConfigs ORDER BY id") == [
        ("optimal", ""),
        ("ompl-rrtstar:time_limit=0.05", "time_limit = 0.05;"),
    ]
    runs = _rows(
        db,
        "SELECT plannerConfigs.name, e.description, time, solved, solution_length, solution_clearance, "
        "solution_collides, ratio_to_optimal, s.description FROM runs "
        "JOIN plannerConfigs ON plannerConfigs.id = runs.plannerid "
        "JOIN enums e ON e.name = 'scenario' AND e.value = runs.scenario "
        "JOIN enums s ON s.name = 'status' AND s.value = runs.status ORDER BY runs.id",
    )
    assert runs == [
        ("optimal", "a", 0.002, 1, 5.0, 0.0, 0, 1.0, "solved"),
        ("ompl-rrtstar:time_limit=0.05", "a", 0.06, 1, 5.5, -0.01, 1, 1.1, "solved"),
        ("optimal", "b", 0.001, 1, 3.0, 0.2, 0, 1.0, "solved"),
        ("ompl-rrtstar:time_limit=0.05", "b", 0.05, 0, None, None, None, None, "limit"),
    ]
    assert _rows(db, "SELECT COUNT(*) FROM progress") == [(0,)]
    best = dict(_rows(db, "SELECT plannerid, avg_solved FROM bestPlannerConfigs"))
    assert best == {1: 1.0, 2: 0.5}
    db.close()


def test_per_scenario_experiments_and_cli(tmp_path, capsys):
    _results(tmp_path / "sweep")
    out = tmp_path / "r.db"
    assert main(["export-ompl-db", str(tmp_path / "sweep"), "--out", str(out), "--per-scenario"]) == 0
    assert "wrote" in capsys.readouterr().out
    db = sqlite3.connect(out)
    assert _rows(db, "SELECT name, runcount FROM experiments ORDER BY id") == [("a", 1), ("b", 1)]
    assert _rows(db, "SELECT experimentid, COUNT(*) FROM runs GROUP BY experimentid") == [(1, 2), (2, 2)]
    db.close()


def test_missing_results_is_exit_2(tmp_path, capsys):
    assert main(["export-ompl-db", str(tmp_path / "none"), "--out", str(tmp_path / "r.db")]) == 2
    assert "no such results file" in capsys.readouterr().err


def test_ompls_own_script_accepts_the_database(tmp_path):
    tools = pytest.importorskip("ompl.tools", reason="the ompl extra is not installed (pip install -e '.[ompl]')")
    out = export_ompl_db(_results(tmp_path / "sweep"), tmp_path / "r.db")
    tools.computeViews(str(out), False)  # OMPL's own view builder runs on our tables
    db = sqlite3.connect(out)
    assert dict(_rows(db, "SELECT plannerid, avg_solved FROM bestPlannerConfigs")) == {1: 1.0, 2: 0.5}
    db.close()


def test_schema_matches_what_ompls_script_builds_from_a_log(tmp_path):
    tools = pytest.importorskip("ompl.tools", reason="the ompl extra is not installed (pip install -e '.[ompl]')")
    log = tmp_path / "bench.log"
    log.write_text(
        "OMPL version 2.0.1\nExperiment circles\nRunning on vm\nStarting at 2026-01-01 00:00:00\n"
        "<<<|\nsetup\n|>>>\n<<<|\ncpu\n|>>>\n1 is the random seed\n0.05 seconds per run\n"
        "1000 MB per run\n1 runs per planner\n0.1 seconds spent to collect the data\n0 enum types\n"
        "1 planners\ngeometric_RRTstar\n0 common properties\n3 properties for each run\n"
        "time REAL\nsolved BOOLEAN\nsolution length REAL\n1 runs\n0.05; 1; 5.5; \n.\n"
    )
    reference = tmp_path / "ompl.db"
    tools.readBenchmarkLog(str(reference), [str(log)], False)
    ours = export_ompl_db(_results(tmp_path / "sweep"), tmp_path / "r.db")

    def columns(path, table):
        db = sqlite3.connect(path)
        names = [(row[1], row[2]) for row in db.execute(f"PRAGMA table_info({table})")]
        db.close()
        return names

    for table in ("experiments", "plannerConfigs", "enums", "progress"):
        assert columns(ours, table) == columns(reference, table), table
    reference_runs = columns(reference, "runs")
    assert [name for name, _ in reference_runs] == [
        "id",
        "experimentid",
        "plannerid",
        "time",
        "solved",
        "solution_length",
    ]
    assert set(reference_runs) <= set(columns(ours, "runs"))  # same names, same types
