"""A sweep never loses or silently mixes results: an occupied --out folder, --resume with
other options, a dead worker's rows, a bad --out or --follower (issue 14, items 8 to 11)."""

import io
import json

import pytest

from archie_sim.cli import build_parser, main
from archie_sim.errors import ArchieError
from archie_sim.results import read_results
from archie_sim.scenario import save_scenario
from archie_sim.scenario.generate import generate_scenarios
from archie_sim.sweep import SweepOptions, run_sweep
from archie_sim.sweep.executors.base import Done
from archie_sim.sweep.folder import SweepDir, written_files
from archie_sim.sweep.planners import resolve_planners
from archie_sim.sweep.store import append_rows
from archie_sim.sweep.worker import SweepTask, rows_for_failed_task
from planner import registry, testing

PLANNERS = ("testing-straight", "testing-sleep:seconds=0.001")


@pytest.fixture
def maps(tmp_path, monkeypatch):
    monkeypatch.setattr(registry, "SPECS", {**registry.SPECS, **testing.SPECS})
    folder = tmp_path / "maps"
    for scenario in generate_scenarios(4, 2, seed=11):
        save_scenario(scenario, folder / f"{scenario.name}.yaml")
    return folder


def _sweep(maps, out, **changes):
    options = dict(
        paths=(str(maps),),
        planners=PLANNERS,
        out=out,
        simulate=False,
        repeats=1,
        jobs=1,
        executor="serial",
        plots="none",
    )
    options.update(changes)
    return run_sweep(SweepOptions(**options), stream=io.StringIO())


def _plant_user_files(out):
    """Files a user keeps in the folder, some with names close to archie-sim's own."""
    mine = [
        out / "plots" / "my-figure.png",
        out / "plots" / "scenario-not-in-this-sweep.png",
        out / "trajectories" / "notes.csv",
        out / "trajectories" / "elsewhere__testing-straight.csv",
        out / "scenarios" / "not-in-this-sweep.html",
        out / "scenarios" / "notes.txt",
        out / "README.txt",
    ]
    for file in mine:
        file.parent.mkdir(parents=True, exist_ok=True)
        file.write_text("mine\n")
    return mine


# ------------------------------------------------------------------- item 8: occupied folder


def test_a_folder_with_results_is_refused_and_left_alone(maps, tmp_path):
    out = tmp_path / "out"
    _sweep(maps, out)
    before = out.joinpath("results.csv").read_bytes()
    mine = _plant_user_files(out)
    with pytest.raises(ArchieError, match="earlier sweep.*--resume.*--force"):
        _sweep(maps, out, planners=PLANNERS[:1])
    assert out.joinpath("results.csv").read_bytes() == before
    assert all(f.read_text() == "mine\n" for f in mine)


def test_cli_refuses_an_occupied_folder_in_one_line(maps, tmp_path, capsys):
    out = tmp_path / "out"
    _sweep(maps, out)
    capsys.readouterr()
    code = main(
        [
            "sweep",
            str(maps),
            "--planners",
            PLANNERS[0],
            "--no-sim",
            "--repeats",
            "1",
            "--executor",
            "serial",
            "--plots",
            "none",
            "--out",
            str(out),
        ]
    )
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "--force" in err
    assert len(read_results(out)) == 4 * len(PLANNERS)


def test_force_removes_only_what_archie_sim_wrote_and_says_so(maps, tmp_path):
    out = tmp_path / "out"
    _sweep(maps, out)
    sweep = SweepDir(out)
    names = [r.scenario for r in read_results(out)]
    ours = [
        sweep.trajectory_file(names[0], PLANNERS[0]),
        sweep.trajectory_file(names[1], PLANNERS[1]),
        sweep.scenario_plot(names[0]),
        sweep.plots / "summary-ratio.png",
        sweep.scenario_page(names[0]),
        sweep.scenario_extract(names[0]),
        sweep.runs_page,
    ]
    for file in ours:  # as a simulated sweep and its report leave them
        file.parent.mkdir(parents=True, exist_ok=True)
        file.write_text("archie-sim's\n")
    mine = _plant_user_files(out)
    stream = io.StringIO()
    outcome = run_sweep(
        SweepOptions(
            paths=(str(maps),),
            planners=PLANNERS[:1],
            out=out,
            simulate=False,
            repeats=1,
            executor="serial",
            plots="none",
            force=True,
        ),
        stream=stream,
    )
    said = stream.getvalue()
    assert "--force: removing" in said and "results.csv (8 rows)" in said and "2 files in trajectories/" in said
    assert "2 files in plots/" in said and "2 files in scenarios/" in said and "keeping 6 other files" in said
    assert outcome.rows == 4 and {r.planner for r in read_results(out)} == {PLANNERS[0]}
    assert not any(f.exists() for f in ours)
    assert all(f.read_text() == "mine\n" for f in mine)


def test_written_files_covers_a_whole_report(seed_scenarios, tmp_path):
    """Every file a simulated sweep and its report write is in `written_files` (so --force
    can remove it), and nothing else."""
    from archie_sim.report import write_report

    out = tmp_path / "out"
    outcome = run_sweep(
        SweepOptions(
            paths=(seed_scenarios[0].file,),
            planners=("bintree", "optimal"),
            out=out,
            repeats=1,
            executor="serial",
            plots="all",
        ),
        report=lambda s, **kw: write_report(s, stream=io.StringIO(), **kw),
        stream=io.StringIO(),
    )
    every = sorted(p for p in out.rglob("*") if p.is_file())
    assert any(p.parent.name == "trajectories" for p in every) and any(p.name.startswith("scenario-") for p in every)
    assert sorted(written_files(outcome.sweep)) == every


# ------------------------------------------------------------------- item 9: resume's options


@pytest.mark.parametrize(
    "changes, named",
    [
        (dict(planners=PLANNERS[:1]), "--planners"),
        (dict(repeats=2), "--repeats"),
        (dict(time_limit=5.0), "--time-limit"),
        (dict(budgets=(0.5,)), "--budgets"),
        (dict(simulate=True, follower="pure-pursuit"), "--no-sim"),
    ],
)
def test_resume_with_other_options_is_refused_naming_them(maps, tmp_path, changes, named):
    out = tmp_path / "out"
    _sweep(maps, out)
    before = out.joinpath("results.csv").read_bytes()
    with pytest.raises(ArchieError, match=named):
        _sweep(maps, out, resume=True, **changes)
    assert out.joinpath("results.csv").read_bytes() == before


def test_resume_force_with_other_options_records_them(maps, tmp_path):
    out = tmp_path / "out"
    _sweep(maps, out, repeats=2)
    (out / "results.csv").write_text((out / "results.csv").read_text().rsplit("\n", 3)[0] + "\n")  # lose 2 rows
    outcome = _sweep(maps, out, repeats=1, planners=PLANNERS, resume=True, force=True)
    assert outcome.ran == 2 and outcome.rows == 8
    meta = json.loads((out / "meta.json").read_text())
    assert meta["repeats"] == 1 and meta["previous"]["repeats"] == 2
    (record,) = meta["resume_changes"]
    assert record["changes"] == [{"option": "--repeats", "before": 2, "now": 1}]
    _sweep(maps, out, repeats=1, resume=True)  # same options as last time: accepted, history kept
    assert len(json.loads((out / "meta.json").read_text())["resume_changes"]) == 1


def test_resume_with_the_same_options_is_accepted(maps, tmp_path):
    out = tmp_path / "out"
    _sweep(maps, out)
    again = _sweep(maps, out, resume=True, jobs=2, executor="local")  # jobs and executor do not shape rows
    assert again.ran == 0 and again.skipped == 8


# ------------------------------------------------------------------- item 10: dead workers


def test_resume_reruns_the_rows_of_a_worker_that_died(maps, tmp_path):
    out = tmp_path / "out"
    _sweep(maps, out)
    results = read_results(out)
    victim = results[0].scenario
    task = SweepTask(
        (maps / f"{victim}.yaml").read_text(), str(maps / f"{victim}.yaml"), tuple(resolve_planners(PLANNERS))
    )
    dead = rows_for_failed_task(Done(task, error="worker process died (exit code -9)"))
    kept = [r for r in results if r.scenario != victim]
    (out / "results.csv").write_text((out / "results.csv").read_text().splitlines()[0] + "\n")
    append_rows(out / "results.csv", [*kept, *(run.result for run in dead.runs)])
    assert sum(r.status == "error" for r in read_results(out)) == len(PLANNERS)
    outcome = _sweep(maps, out, resume=True)
    assert outcome.ran == len(PLANNERS) and outcome.skipped == len(kept)
    after = read_results(out)
    assert len(after) == len(results) and all(r.status == "solved" for r in after)


# ------------------------------------------------------------------- item 11: bad --out, --follower


def test_out_pointing_at_a_file_is_one_line(maps, tmp_path, capsys):
    file = tmp_path / "a-file"
    file.write_text("x")
    code = main(["sweep", str(maps), "--planners", PLANNERS[0], "--no-sim", "--out", str(file)])
    err = capsys.readouterr().err
    assert code == 2 and err.strip().count("\n") == 0 and "not a folder" in err
    assert file.read_text() == "x"


def test_unknown_follower_is_refused_before_the_sweep(maps, tmp_path, capsys):
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as stopped:  # argparse: usage and one error line
        main(["sweep", str(maps), "--planners", PLANNERS[0], "--follower", "foo", "--out", str(out)])
    err = capsys.readouterr().err
    assert stopped.value.code == 2 and "'foo'" in err and "turn-walk" in err and not out.exists()
    with pytest.raises(ArchieError, match="foo"):
        _sweep(maps, out, follower="foo", simulate=True)
    assert not out.exists()


def test_sweep_help_and_defaults_come_from_the_modules(monkeypatch, capsys):
    from archie_sim.report import build
    from archie_sim.sim import follower
    from archie_sim.sweep import executors, worker

    monkeypatch.setenv("COLUMNS", "400")  # help on one line per option
    monkeypatch.setattr(worker, "DEFAULT_REPEATS", 7)
    monkeypatch.setattr(worker, "DEFAULT_TIME_LIMIT", 12.5)
    monkeypatch.setattr(executors, "EXECUTORS", ("local", "serial", "other"))
    monkeypatch.setattr(build, "PLOT_MODES", ("none", "some"))
    monkeypatch.setattr(follower, "FOLLOWERS", {**follower.FOLLOWERS, "crawl": follower.FOLLOWERS["turn-walk"]})
    args = build_parser().parse_args(["sweep", "--executor", "other", "--plots", "some", "--follower", "crawl"])
    assert (args.repeats, args.time_limit, args.executor, args.plots) == (7, 12.5, "other", "some")
    with pytest.raises(SystemExit):
        build_parser().parse_args(["sweep", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "turn-walk, pure-pursuit, crawl" in text and "default 7" in text and "default 12.5" in text
