"""Closed-loop runs: the robot senses, maps and replans as it walks."""

from __future__ import annotations

import dataclasses
import io
import math

import numpy as np
import pytest

from archie_sim.errors import ScenarioError, SimError
from archie_sim.results import TIMING_COLUMNS, RunResult, read_results
from archie_sim.runner import reference_plan, run_one
from archie_sim.scenario import Scenario, parse_scenario, save_scenario
from archie_sim.sim.closed_loop import free_prefix, simulate_closed_loop
from archie_sim.sim.sensor import Sensing, SensorConfig
from planner.problem import PlanStatus
from planner.registry import parse_config

pytestmark = pytest.mark.sim

EXACT = Sensing(SensorConfig(noise_m=0.0))


def _hidden_pillar() -> Scenario:
    """A straight line to the goal with one pillar on it whose near side is 4.1 m from the
    start (beyond the 4 m sensor range at the start)."""
    return Scenario(name="hidden", start=(0.0, 0.0), goal=(5.0, 0.0), obstacles=((4.4, 0.0, 0.3),))


def test_a_replan_happens_exactly_at_the_scan_where_a_hidden_obstacle_enters_the_range():
    scenario = _hidden_pillar()
    loop = simulate_closed_loop(scenario, parse_config("bintree-plus").make(), EXACT)
    assert loop.sim.status == "reached", loop.sim.message
    assert loop.sim.contact_ticks == 0
    seen = [s for s in loop.scans if np.isfinite(s.ranges).any()]
    first = seen[0]
    before = loop.scans[loop.scans.index(first) - 1]
    # the pillar's near side (x = 4.1) is out of range at the scan before, within it at that scan
    assert 4.1 - before.x > 4.0 >= 4.1 - first.x - 1e-9
    reasons = [(r.reason, r.t_s) for r in loop.replans]
    assert reasons[0] == ("start", 0.0)
    assert reasons[1] == ("blocked", first.t)
    assert loop.replans[1].status is PlanStatus.SOLVED
    # the first plan was the straight line; the new one goes around the pillar
    assert len(loop.plans[0][1]) == 2 and len(loop.plans[1][1]) > 2
    assert loop.plans[1][0] == first.t


def test_the_same_run_twice_is_the_same_run():
    scenario = _hidden_pillar()
    planner = parse_config("bintree-plus").make()
    sensing = Sensing(SensorConfig(seed=5), known="none")
    a = simulate_closed_loop(scenario, planner, sensing)
    b = simulate_closed_loop(scenario, planner, sensing)
    assert np.array_equal(a.sim.trajectory, b.sim.trajectory)
    assert [(r.t_s, r.status, r.length_m, r.reason) for r in a.replans] == [
        (r.t_s, r.status, r.length_m, r.reason) for r in b.replans
    ]
    assert np.array_equal(a.mapped, b.mapped)
    other = simulate_closed_loop(scenario, planner, Sensing(SensorConfig(seed=6)))
    assert not np.array_equal(a.mapped, other.mapped)  # the seed is the noise's


def _ring() -> Scenario:
    """The goal inside a closed ring of overlapping pillars."""
    ring = tuple((5.0 + 1.0 * math.cos(a), 1.0 * math.sin(a), 0.3) for a in np.linspace(0, 2 * math.pi, 13)[:-1])
    return Scenario(name="ring", start=(0.0, 0.0), goal=(5.0, 0.0), obstacles=ring)


def test_an_unreachable_goal_gives_timeout_with_the_replans_recorded():
    """Unknown, the ring's far side is unseen: the robot looks for a way in until the time
    limit; the run ends there, with every call recorded."""
    outcome = run_one(_ring(), "bintree-plus", simulate=True, sensing=EXACT, sim_options={"timeout_s": 10.0})
    row = outcome.result
    assert row.status is PlanStatus.NO_PATH  # with full knowledge
    assert row.sim_status == "timeout" and row.sim_contacts == 0
    assert row.sim_duration_s == pytest.approx(10.0, abs=0.02)
    assert row.replans == len(outcome.closed_loop.replans) >= 2
    assert "timed out after 10.00 s" in outcome.sim.message
    assert row.executed_ratio is None and row.executed_length_m == outcome.sim.path_length_m


def test_a_failing_planner_leaves_the_robot_stopped_and_retrying_at_every_scan():
    outcome = run_one(
        _ring(), "bintree-plus", simulate=True, sensing=Sensing(known="all"), sim_options={"timeout_s": 3.0}
    )
    replans = outcome.closed_loop.replans
    assert [r.reason for r in replans] == ["start"] + ["retry"] * 30  # one per scan, 10 Hz, t = 0 .. 3 s
    assert all(r.status is PlanStatus.NO_PATH and r.length_m is None for r in replans)
    assert [r.t_s for r in replans] == pytest.approx([k / 10 for k in range(31)])
    assert outcome.result.sim_status == "timeout" and outcome.sim.path_length_m == 0.0
    assert "the last call gave no_path" in outcome.sim.message


def test_known_all_needs_one_plan_and_maps_nothing_new():
    scenario = _hidden_pillar()
    loop = simulate_closed_loop(scenario, parse_config("bintree-plus").make(), Sensing(known="all"))
    assert [r.reason for r in loop.replans] == ["start"]
    assert len(loop.mapped) == 0 and len(loop.known) == 1
    assert loop.map_error.circles == 1 and loop.map_error.missed == 0
    assert loop.sim.status == "reached"


def test_known_fraction_is_chosen_with_the_seed():
    a = Sensing(SensorConfig(seed=1), known=0.5).known_indices(10)
    assert len(a) == 5 and np.array_equal(a, Sensing(SensorConfig(seed=1), known="0.5").known_indices(10))
    assert not np.array_equal(a, Sensing(SensorConfig(seed=2), known=0.5).known_indices(10))
    with pytest.raises(SimError, match=r"^known: must be all, none or a fraction in \[0, 1\], got 1.5$"):
        Sensing(known=1.5)


def test_closed_loop_columns_fill_and_round_trip(tmp_path):
    scenario = _hidden_pillar()
    outcome = run_one(scenario, "bintree-plus", simulate=True, sensing=EXACT)
    row = outcome.result
    assert row.closed_loop and row.replans == len(outcome.closed_loop.replans) >= 2
    assert row.map_missed == 0 and row.map_circles >= 1
    assert row.executed_length_m == row.sim_path_length_m
    assert row.executed_ratio == pytest.approx(row.executed_length_m / row.optimal_length_m)
    assert 0.98 <= row.executed_ratio < 1.1  # the follower may cut a corner by its tolerance
    assert row.replan_ms_max >= row.replan_ms_median > 0
    calls = outcome.closed_loop.replans
    assert row.replan_cpu_ms_max == max(r.cpu_ms for r in calls) and all(r.cpu_ms >= 0 for r in calls)
    back = RunResult.from_row(row.to_row())
    assert back.to_row() == row.to_row() and isinstance(back.replans, int) and isinstance(back.map_circles, int)
    open_loop = run_one(scenario, "bintree-plus", simulate=True).result
    assert open_loop.replans is None and not open_loop.closed_loop
    assert RunResult.from_row(open_loop.to_row()).map_circles is None


def test_scenario_sensing_block_is_validated_and_round_trips():
    text = "name: s\nstart: [0, 0]\ngoal: [3, 0]\nobstacles: []\nsensing:\n  rays: 90\n  known: 0.25\n"
    scenario = parse_scenario(text, "s.yaml")
    assert scenario.sensing == Sensing(SensorConfig(rays=90), known=0.25)
    assert parse_scenario(scenario.to_yaml()) == scenario
    stopping = parse_scenario(text + "  on_failure: stop\n", "s.yaml")
    assert stopping.sensing == Sensing(SensorConfig(rays=90), known=0.25, on_failure="stop")
    assert parse_scenario(stopping.to_yaml()) == stopping
    for bad, message in (
        ("  colour: 1\n", "s.yaml: sensing.colour: unknown key"),
        ("  rays: 0\n", "s.yaml: sensing.rays: must be an integer, at least 1, got 0"),
        ("  noise_m: -1\n", "s.yaml: sensing.noise_m: must be a number of metres, not negative, got -1"),
        ("  known: most\n", "s.yaml: sensing.known: must be all, none or a fraction in [0, 1], got 'most'"),
        ("  on_failure: halt\n", "s.yaml: sensing.on_failure: must be walk or stop, got 'halt'"),
        ("  on_failure: 1\n", "s.yaml: sensing.on_failure: must be walk or stop, got 1"),
    ):
        with pytest.raises(ScenarioError) as info:
            parse_scenario("name: s\nstart: [0, 0]\ngoal: [3, 0]\nobstacles: []\nsensing:\n" + bad, "s.yaml")
        assert str(info.value).startswith(message), str(info.value)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--sensing", "--sensor", "rays=0"], "archie-sim run: sensor: rays: must be an integer, at least 1, got 0"),
        (["--sensing", "--sensor", "range_m=0"], "archie-sim run: sensor: range_m: must be a positive number"),
        (["--sensing", "--sensor", "rate_hz=-1"], "archie-sim run: sensor: rate_hz: must be a positive number"),
        (["--sensing", "--sensor", "noise_m=-1"], "archie-sim run: sensor: noise_m: must be a number of metres"),
        (["--sensing", "--sensor", "rate_hz=61"], "archie-sim run: sensor: rate_hz: 61 Hz is above the control rate"),
        (["--sensing", "--known", "lots"], "archie-sim run: known: must be all, none or a fraction"),
        (["--sensor", "rays=10"], "archie-sim run: --sensor and --known need --sensing"),
        (["--sensing", "--on-failure", "halt"], "archie-sim run: on_failure: must be walk or stop, got 'halt'"),
        (["--on-failure", "stop"], "archie-sim run: --on-failure needs --sensing"),
    ],
)
def test_cli_bad_sensor_input_is_one_line_exit_2(argv, message, capsys, repo_root):
    from archie_sim.cli import main

    code = main(["run", str(repo_root / "scenarios" / "seed" / "fig87.yaml"), *argv])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith(message) and err.count("\n") == 1, err


def test_sweep_with_one_or_two_jobs_gives_the_same_closed_loop_rows(tmp_path, seed_scenarios):
    from archie_sim.sweep import SweepOptions, run_sweep

    folder = tmp_path / "maps"
    for scenario in seed_scenarios:
        if scenario.name in ("fig87", "fig88"):
            save_scenario(scenario, folder / f"{scenario.name}.yaml")
    rows = []
    for jobs in (1, 2):
        options = SweepOptions(
            paths=(str(folder),),
            planners=("bintree-plus",),
            out=tmp_path / f"out{jobs}",
            simulate=True,
            repeats=1,
            jobs=jobs,
            sensing={"seed": 3},
        )
        run_sweep(options, report=None, stream=io.StringIO())
        rows.append([dataclasses.replace(r, **{c: None for c in TIMING_COLUMNS}) for r in read_results(options.out)])
    assert len(rows[0]) == 2 and all(r.closed_loop and r.sim_status == "reached" for r in rows[0])
    assert rows[0] == rows[1]


def test_reference_sets_the_default_time_limit():
    scenario = _hidden_pillar()
    reference = reference_plan(scenario.problem())
    loop = simulate_closed_loop(scenario, parse_config("optimal").make(), EXACT, reference=reference)
    assert loop.sim.status == "reached"


def test_a_failed_call_walks_the_robot_to_the_end_of_the_free_part_of_its_path():
    """The goal turns out to lie against a hidden pillar: once the pillar is mapped the planner
    reports an invalid goal; the robot walks on along its old path up to the pillar's planning
    disk and stops there, retrying, instead of walking on into the pillar."""
    scenario = Scenario(name="blocked-goal", start=(0.0, 0.0), goal=(5.0, 0.0), obstacles=((5.35, 0.0, 0.3),))
    outcome = run_one(scenario, "bintree-plus", simulate=True, sensing=EXACT, sim_options={"timeout_s": 40.0})
    replans = outcome.closed_loop.replans
    assert replans[0].status is PlanStatus.SOLVED and replans[-1].status is PlanStatus.INVALID_GOAL
    assert [r.reason for r in replans[1:3]] == ["blocked", "retry"]
    # a call at every scan from the first failure on, while walking and once stopped
    assert np.diff([r.t_s for r in replans[1:]]) == pytest.approx(0.1)
    row = outcome.result
    assert row.sim_status == "timeout" and row.sim_contacts == 0
    assert "the last call gave invalid_goal" in outcome.sim.message
    x_end = outcome.sim.trajectory[-1, 1]
    inflation = scenario.inflation
    # the planning disk's near side is at x = 5.35 - 0.3 - inflation = 4.85; the follower stops within its tolerance
    assert 5.05 - inflation - 0.02 < x_end <= 5.05 - inflation + 1e-6
    assert outcome.sim.trajectory[-1, 0] == pytest.approx(40.0, abs=0.02)


def test_a_goal_the_map_covers_from_afar_is_reached_once_seen_from_closer():
    """The goal is 0.26 m from a pillar's side, free by 0.06 m beyond the inflation. At the
    edge of the sensor's range the pillar shows a short arc, mapped as a chain circle that
    covers the goal: the call fails (invalid goal). The robot walks on along the free part of
    its path, sees the pillar from closer, fits it and gets there (gen-s0-n60-0117 and
    gen-s0-n100-0116 of the closed-loop sweep stopped for good at the first failure)."""
    scenario = Scenario(name="edge-goal", start=(0.0, 0.0), goal=(5.0, 0.0), obstacles=((5.76, 0.0, 0.5),))
    outcome = run_one(scenario, "bintree-plus", simulate=True, sensing=EXACT, sim_options={"timeout_s": 30.0})
    replans = outcome.closed_loop.replans
    assert PlanStatus.INVALID_GOAL in [r.status for r in replans]
    assert replans[-1].status is PlanStatus.SOLVED
    row = outcome.result
    assert row.sim_status == "reached" and row.sim_contacts == 0, outcome.sim.message
    assert row.sim_min_clearance_m > 0.0


def test_free_prefix_cuts_the_route_where_it_first_enters_a_disk():
    route = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    # segment 0 enters the second disk at x = 0.6, the third at x = 1.0; the first not at all
    centres = np.array([[2.0, 1.0], [1.0, 0.3], [1.5, 0.0]])
    radii = np.array([0.5, 0.5, 0.5])
    free, beyond = free_prefix(route, centres, radii - 0.01, radii)
    assert free.tolist() == [[0.0, 0.0], pytest.approx([0.6, 0.0])]
    assert beyond.tolist() == route[1:].tolist()
    # grazing within the slack is not entering: the route runs on to the first disk
    free, beyond = free_prefix(route, centres[:2], np.array([0.5, 0.29]), radii[:2])
    assert free.tolist() == [[0.0, 0.0], [2.0, 0.0], pytest.approx([2.0, 0.5])]
    assert beyond.tolist() == route[2:].tolist()
    # a route that starts inside a disk is cut at its start; one that enters none is all free
    free, _ = free_prefix(np.array([[1.0, 0.5], [1.0, 2.0]]), centres, radii - 0.01, radii)
    assert free.tolist() == [[1.0, 0.5], [1.0, 0.5]]
    free, beyond = free_prefix(route, centres + 5.0, radii - 0.01, radii)
    assert free.tolist() == route.tolist() and len(beyond) == 0


def test_the_closed_loop_runs_with_the_pure_pursuit_follower():
    loop = simulate_closed_loop(_hidden_pillar(), parse_config("bintree-plus").make(), EXACT, follower="pure-pursuit")
    assert [r.reason for r in loop.replans][:2] == ["start", "blocked"]
    assert loop.sim.status == "reached" and loop.sim.contact_ticks == 0, loop.sim.message


def test_closed_loop_picture_and_animation_are_written(tmp_path):
    from PIL import Image

    from archie_sim.report.closed_loop_plot import animate_closed_loop, draw_closed_loop

    scenario = _hidden_pillar()
    loop = simulate_closed_loop(scenario, parse_config("bintree-plus").make(), EXACT)
    png = draw_closed_loop(tmp_path / "cl.png", scenario, loop, "bintree-plus")
    gif = animate_closed_loop(tmp_path / "cl.gif", scenario, loop, "bintree-plus", frames=4)
    assert Image.open(png).size[0] > 300
    with Image.open(gif) as image:
        assert image.n_frames == 4


def test_the_animation_replays_the_map_with_the_run_s_mapper_thresholds():
    from archie_sim.report.closed_loop_plot import MapReplay
    from planner.online_mapper import MapperConfig

    wall = tuple((1.5 + 0.1 * k, 1.0, 0.05) for k in range(20))  # a row of posts: chain circles
    scenario = Scenario(name="posts", start=(0.0, 0.0), goal=(5.0, 0.0), obstacles=wall)
    config = MapperConfig(noise_m=0.01, chain_step_m=0.5, pad_m=0.04)
    loop = simulate_closed_loop(scenario, parse_config("bintree-plus").make(), Sensing(), mapper=config)
    assert loop.mapper == config
    replayed = MapReplay(loop).until(loop.sim.duration_s)
    assert replayed.shape == loop.mapped.shape and len(replayed) > 0
    assert np.allclose(replayed, loop.mapped, atol=1e-9)


def test_closed_loop_summary_counts_failures_and_contacts():
    from archie_sim.report.closed_loop_summary import format_closed_loop, summarize_closed_loop

    def row(planner, sim_status, optimal=10.0, ratio=1.0, ms=(1.0, 2.0), contacts=0, replans=3):
        return RunResult(
            scenario=f"s{id(object())}",
            planner=planner,
            status="solved",
            n_obstacles=1,
            optimal_length_m=optimal,
            sim_status=sim_status,
            sim_contacts=contacts,
            replans=replans,
            replan_ms_median=ms[0],
            replan_ms_max=ms[1],
            replan_cpu_ms_max=ms[1] / 2,
            executed_ratio=ratio,
        )

    rows = [
        row("a", "reached", ratio=1.02),
        row("a", "reached", ratio=1.10, ms=(3.0, 90.0)),
        row("a", "contact", ratio=1.05, contacts=7),
        row("a", "timeout", optimal=None, ratio=None),  # no path: not counted in success
        RunResult(scenario="lim", planner="a", status="limit", n_obstacles=1, optimal_length_m=5.0),
        row("b", "reached"),
    ]
    a, b = summarize_closed_loop(rows, ["a", "b"])
    assert (a.runs, a.with_path, a.reached) == (5, 4, 2) and a.success == 0.5
    assert (a.contact_runs, a.contact_ticks) == (1, 7)
    assert a.ratio_median == pytest.approx(1.06) and a.ratio_max == pytest.approx(1.10)
    assert a.replan_ms_max == 90.0 and a.replan_cpu_ms_max == 45.0 and b.success == 1.0
    assert format_closed_loop([a, b]).splitlines()[1].split()[-2:] == ["90.00", "45.00"]
    assert "50.0% (2/4)" in format_closed_loop([a, b])
    assert summarize_closed_loop([r for r in rows if r.scenario == "lim"]) == []  # no closed-loop row


def test_a_planning_call_s_cpu_time_leaves_out_its_waiting(testing_planners):
    """`Replan.cpu_ms` is the call's CPU time: a planner that sleeps 50 ms costs ~0 of it."""
    from planner.registry import parse_config

    planner = parse_config("testing-sleep:seconds=0.05").make()
    loop = simulate_closed_loop(_hidden_pillar(), planner, EXACT, timeout_s=1.0)
    assert loop.replans
    for call in loop.replans:
        assert call.wall_ms >= 50.0 and 0.0 <= call.cpu_ms < 25.0, call


class _FirstThenRaise:
    """Plans the straight line at its first call, raises at every later one."""

    def __init__(self) -> None:
        self.calls = 0

    def plan(self, problem):
        from planner.testing import StraightPlanner

        self.calls += 1
        if self.calls > 1:
            raise RuntimeError("planner down")
        return StraightPlanner().plan(problem)


def test_a_failed_call_on_a_route_nothing_blocks_walks_on_and_arrives(monkeypatch):
    """After a failed call the robot walks the free part of its route; when nothing cuts it,
    that part ends at the goal and reaching it is arriving (one follower, not one a scan)."""
    from archie_sim.sim import closed_loop
    from planner.problem import PlanStatus

    forced = iter([True])  # the first blocked check says blocked: the second call fails
    monkeypatch.setattr(closed_loop._Loop, "_blocked", lambda self, x, y, changed: next(forced, False))
    scenario = Scenario(name="open", start=(0.0, 0.0), goal=(3.0, 0.0), obstacles=())
    loop = simulate_closed_loop(scenario, _FirstThenRaise(), EXACT, timeout_s=60.0)
    assert [r.reason for r in loop.replans[:3]] == ["start", "blocked", "retry"]
    assert all(r.status is PlanStatus.ERROR for r in loop.replans[1:])
    assert loop.sim.status == "reached", loop.sim.message
    assert len(loop.plans) == 1  # the free part is the rest of the plan: its follower is kept


# ------------------------------------------------------------------ after a failed call: walk or stop


def test_on_failure_is_walk_unless_asked_and_is_parsed_as_the_other_sensing_keys(tmp_path, repo_root, capsys):
    from archie_sim.cli import build_parser, main
    from archie_sim.cli.run import sensing_overrides_of
    from archie_sim.sim.sensor import sensing_from_dict, sensing_overrides

    assert Sensing().on_failure == "walk" and Sensing().to_dict()["on_failure"] == "walk"
    assert Sensing(on_failure=" Stop ").on_failure == "stop"
    with pytest.raises(SimError, match=r"^on_failure: must be walk or stop, got 'halt'$"):
        Sensing(on_failure="halt")
    # a scenario's block and the options: each key over the base, the others kept
    base = Sensing(SensorConfig(rays=90), known=0.25, on_failure="stop")
    assert sensing_from_dict({}, base) == base
    assert sensing_from_dict({"on_failure": "walk"}, base) == Sensing(SensorConfig(rays=90), known=0.25)
    assert sensing_from_dict({"rays": 10}, base).on_failure == "stop"
    assert sensing_overrides(None, None, "stop") == {"on_failure": "stop"} and sensing_overrides(None, None) == {}
    fig87 = str(repo_root / "scenarios" / "seed" / "fig87.yaml")
    for argv in (["run", fig87], ["sweep", fig87]):
        args = build_parser().parse_args([*argv, "--sensing", "--on-failure", "stop"])
        assert sensing_overrides_of(args) == {"on_failure": "stop"}
        assert sensing_overrides_of(build_parser().parse_args([*argv, "--sensing"])) == {}
    code = main(["sweep", fig87, "--sensing", "--on-failure", "halt", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and err == "archie-sim sweep: on_failure: must be walk or stop, got 'halt'\n"
    assert not (tmp_path / "out").exists()


class _Scripted:
    """Plans the straight line, except at the calls numbered in `fail` (1 is the first): those
    report no path."""

    def __init__(self, fail) -> None:
        self.fail, self.calls = set(fail), 0

    def plan(self, problem):
        from planner.problem import Plan
        from planner.testing import StraightPlanner

        self.calls += 1
        if self.calls in self.fail:
            return Plan.failed(PlanStatus.NO_PATH, "scripted")
        return StraightPlanner().plan(problem)


def _failing_then_solving(monkeypatch, on_failure: str):
    """An open field, the straight line planned at the start; at the tenth scan (t = 1 s, the
    robot walking) the blocked check is forced, and that call and the next two fail; the
    fourth call from there succeeds. Returns the run and the ticks of the first failed and of
    the next successful call."""
    from archie_sim.sim import closed_loop

    forced = iter([False] * 9 + [True])
    monkeypatch.setattr(closed_loop._Loop, "_blocked", lambda self, x, y, changed: next(forced, False))
    scenario = Scenario(name="open", start=(0.0, 0.0), goal=(3.0, 0.0), obstacles=())
    sensing = Sensing(SensorConfig(noise_m=0.0), on_failure=on_failure)
    loop = simulate_closed_loop(scenario, _Scripted({2, 3, 4}), sensing, timeout_s=60.0)
    calls = [(r.reason, r.status) for r in loop.replans]
    assert calls == [("start", PlanStatus.SOLVED), ("blocked", PlanStatus.NO_PATH)] + [
        ("retry", PlanStatus.NO_PATH)
    ] * 2 + [("retry", PlanStatus.SOLVED)], calls
    dt = loop.sim.trajectory[1, 0]
    failed, solved = (int(round(loop.replans[k].t_s / dt)) for k in (1, 4))
    return loop, failed, solved


def test_with_stop_the_robot_stands_between_a_failed_call_and_the_next_good_one(monkeypatch):
    """``stop``: the failed call drops the follower and commands the base to zero; the robot
    brakes within one physics step (less than one tick's travel at walking speed) and then
    does not move until the call that succeeds. ``walk`` walks on at speed meanwhile (the
    route is free). Both then reach the goal; the same run twice is the same run."""
    from archie_sim.sim.follower import DEFAULT_FOLLOWER, follower_params

    speed = follower_params(DEFAULT_FOLLOWER).speed
    stop, failed, solved = _failing_then_solving(monkeypatch, "stop")
    xy = stop.sim.trajectory[:, 1:3]
    dt = stop.sim.trajectory[1, 0]
    braking = float(np.hypot(*(xy[failed + 1] - xy[failed])))
    assert 0.0 < braking < speed * dt
    assert np.abs(xy[failed + 1 : solved + 1] - xy[failed + 1]).max() <= 1e-9  # stands still
    assert stop.sim.status == "reached" and stop.sim.contact_ticks == 0, stop.sim.message
    assert len(stop.plans) == 2  # the start's plan, then the successful call's: nothing in between

    walk, failed_w, solved_w = _failing_then_solving(monkeypatch, "walk")
    assert (failed_w, solved_w) == (failed, solved)
    steps = np.hypot(*np.diff(walk.sim.trajectory[failed : solved + 1, 1:3], axis=0).T)
    assert steps.min() > 0.5 * speed * dt  # walks on, at speed, the whole time
    assert walk.sim.status == "reached"

    again, _, _ = _failing_then_solving(monkeypatch, "stop")
    assert np.array_equal(again.sim.trajectory, stop.sim.trajectory)
    assert [(r.t_s, r.status, r.length_m, r.reason) for r in again.replans] == [
        (r.t_s, r.status, r.length_m, r.reason) for r in stop.replans
    ]


def test_with_stop_a_goal_the_map_covers_from_afar_is_never_reached():
    """The scenario of the walk test above, with issue 13's rule: the robot stops where the
    first call fails (the pillar's chain circle at the edge of the range covers the goal);
    standing there it never sees the pillar better, and every call to the time limit fails.
    The run's record says which rule it ran."""
    from archie_sim.cli.run import result_record

    scenario = Scenario(name="edge-goal", start=(0.0, 0.0), goal=(5.0, 0.0), obstacles=((5.76, 0.0, 0.5),))
    sensing = Sensing(SensorConfig(noise_m=0.0), on_failure="stop")
    outcome = run_one(scenario, "bintree-plus", simulate=True, sensing=sensing, sim_options={"timeout_s": 30.0})
    replans = outcome.closed_loop.replans
    first = next(k for k, r in enumerate(replans) if r.status is not PlanStatus.SOLVED)
    assert all(r.status is PlanStatus.INVALID_GOAL for r in replans[first:])
    assert [r.reason for r in replans[first + 1 :]] == ["retry"] * (len(replans) - first - 1)
    assert np.diff([r.t_s for r in replans[first:]]) == pytest.approx(0.1)  # every scan to the end
    trajectory = outcome.sim.trajectory
    dt = trajectory[1, 0]
    k = int(round(replans[first].t_s / dt))
    assert np.abs(trajectory[k + 1 :, 1:3] - trajectory[k + 1, 1:3]).max() <= 1e-9
    row = outcome.result
    assert row.sim_status == "timeout" and row.sim_contacts == 0
    assert "the last call gave invalid_goal" in outcome.sim.message
    assert result_record(outcome)["sensing"]["on_failure"] == "stop"


def test_resume_refuses_another_on_failure_and_accepts_a_folder_recorded_before_it(tmp_path, testing_planners):
    """meta.json records ``on_failure`` (``sensing.defaults``, ``defaults.sensor``); `--resume`
    with another value is refused like any other option. A folder recorded before the key
    existed walked when it records ``min_walk_m`` (resumed with ``walk``, refused with
    ``stop``) and stopped when it does not (refused, as before)."""
    import json

    from archie_sim.errors import ArchieError
    from archie_sim.sweep import SweepOptions, run_sweep

    folder = tmp_path / "maps"
    save_scenario(Scenario(name="open", start=(0.0, 0.0), goal=(1.0, 0.0), obstacles=()), folder / "open.yaml")

    def sweep(out, sensing, resume=False):
        options = SweepOptions(
            paths=(str(folder),),
            planners=("testing-straight",),
            out=out,
            repeats=1,
            jobs=1,
            executor="serial",
            plots="none",
            resume=resume,
            sensing=sensing,
        )
        return run_sweep(options, report=None, stream=io.StringIO())

    stopped = tmp_path / "stopped"
    assert sweep(stopped, {"on_failure": "stop"}).ran == 1
    meta = json.loads((stopped / "meta.json").read_text())
    assert meta["sensing"]["overrides"] == {"on_failure": "stop"}
    assert meta["sensing"]["defaults"]["on_failure"] == "stop" and meta["defaults"]["sensor"]["on_failure"] == "stop"
    with pytest.raises(ArchieError, match=r"--resume: other options .*--sensing"):
        sweep(stopped, {}, resume=True)
    assert sweep(stopped, {"on_failure": "stop"}, resume=True).skipped == 1

    walked = tmp_path / "walked"
    sweep(walked, {})
    meta = json.loads((walked / "meta.json").read_text())
    assert meta["sensing"]["defaults"]["on_failure"] == "walk" and meta["defaults"]["sensor"]["on_failure"] == "walk"
    del meta["sensing"]["defaults"]["on_failure"], meta["defaults"]["sensor"]["on_failure"]  # as recorded before
    (walked / "meta.json").write_text(json.dumps(meta))
    assert sweep(walked, {}, resume=True).skipped == 1
    with pytest.raises(ArchieError, match=r"--resume: other options .*--sensing"):
        sweep(walked, {"on_failure": "stop"}, resume=True)
    meta = json.loads((walked / "meta.json").read_text())
    del meta["sensing"]["defaults"]["on_failure"], meta["defaults"]["sensor"]["on_failure"]
    del meta["defaults"]["sensor"]["min_walk_m"]  # before the walking rule: it stopped
    (walked / "meta.json").write_text(json.dumps(meta))
    with pytest.raises(ArchieError, match=r"--resume: other options .*--sensing"):
        sweep(walked, {}, resume=True)
