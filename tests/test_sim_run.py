"""End-to-end physics runs: scene + follower + checker (headless PyBullet)."""

import dataclasses
import math

import numpy as np
import pytest

from archie_sim.errors import SimError
from archie_sim.scenario import Scenario
from archie_sim.sim import robot
from archie_sim.sim.checker import PhysicsChecker
from archie_sim.sim.scene import Pose, Scene
from archie_sim.sim.simulate import SimOutcome, simulate_plan

pytestmark = pytest.mark.sim

SEED_FILES = sorted(
    __import__("pathlib").Path(__file__).resolve().parents[1].joinpath("scenarios", "seed").glob("*.yaml")
)


def forward_reach(hip_length: float) -> float:
    """How far (m) the body below the obstacles' top reaches ahead of the base axis when
    facing +x (the head is above the 1 m cylinders)."""
    reach = 0.0
    for part in robot.body(hip_length).parts:
        if part.name in ("head", "neck"):
            continue
        half = part.size[0] / 2 if part.kind == "box" else part.size[0]
        reach = max(reach, part.xyz[0] + half)
    return reach


def test_the_runner_copies_every_measured_field_of_the_outcome_into_its_row(monkeypatch):
    """Each SimOutcome field the row reports reaches its column (distinct values, so a field
    dropped or copied into the wrong column shows); the trajectory goes to the sweep's files."""
    import archie_sim.sim.simulate as simulate_module
    from archie_sim.runner import run_one
    from archie_sim.sim.status import SimStatus

    outcome = SimOutcome(
        status=SimStatus.CONTACT,
        contact_ticks=7,
        first_contact_s=1.5,
        min_clearance_m=-0.003,
        path_length_m=2.25,
        duration_s=11.0,
        wall_s=0.125,
        tracking_error_max_m=0.0625,
        trajectory=np.zeros((1, 4)),
        message="",
    )
    monkeypatch.setattr(simulate_module, "simulate_plan", lambda *args, **kwargs: outcome)
    scenario = Scenario(name="empty", start=(0.0, 0.0), goal=(2.0, 0.0))
    row = run_one(scenario, "bintree", simulate=True).result
    columns = {
        "sim_status": "status",
        "sim_contacts": "contact_ticks",
        "sim_first_contact_s": "first_contact_s",
        "sim_min_clearance_m": "min_clearance_m",
        "sim_path_length_m": "path_length_m",
        "sim_duration_s": "duration_s",
        "sim_wall_s": "wall_s",
        "tracking_error_max_m": "tracking_error_max_m",
    }
    assert {column: getattr(row, column) for column in columns} == {
        column: getattr(outcome, field) for column, field in columns.items()
    }
    reported = set(columns.values()) | {"trajectory", "message"}
    assert reported == {f.name for f in dataclasses.fields(SimOutcome)}, "a new field: give it a column"


def test_straight_path_in_an_empty_scene_reaches_the_goal():
    scenario = Scenario(name="empty", start=(0.0, 0.0), goal=(2.0, 0.0))
    sim = simulate_plan(scenario, [(0.0, 0.0), (2.0, 0.0)])
    assert sim.status == "reached", sim.message
    assert sim.contact_ticks == 0 and sim.first_contact_s is None and sim.min_clearance_m is None
    assert sim.path_length_m == pytest.approx(2.0, abs=0.011)
    assert sim.tracking_error_max_m < 1e-3
    assert 10.0 <= sim.duration_s < 11.5  # 2 m at 0.2 m/s, plus the slow arrival
    t = sim.trajectory[:, 0]
    assert sim.trajectory.shape[1] == 4 and t[0] == 0.0 and np.all(np.diff(t) > 0)
    assert math.dist(sim.trajectory[-1, 1:3], (2.0, 0.0)) <= 0.01


def test_path_through_an_obstacle_reports_contact_and_is_stopped():
    scenario = Scenario(name="wall", start=(0.0, 0.0), goal=(3.0, 0.0), obstacles=((1.5, 0.0, 0.3),))
    sim = simulate_plan(scenario, [(0.0, 0.0), (3.0, 0.0)], stall_s=2.0)
    assert sim.status == "contact", sim.message
    assert sim.contact_ticks > 0
    # The feet's front edges (x = reach, inner corner at |y| = w) meet the cylinder of radius
    # 0.3 at x = 1.5 - sqrt(0.3^2 - w^2): the base stops there, at 0.2 m/s from the start.
    foot = next(p for p in robot.body(0.3).parts if p.name == "left_foot")
    w = foot.xyz[1] - foot.size[1] / 2
    stop_x = 1.5 - math.sqrt(0.3**2 - w**2) - forward_reach(0.3)
    assert sim.first_contact_s == pytest.approx(stop_x / 0.2, abs=0.04)
    assert sim.min_clearance_m <= 1e-4
    assert sim.trajectory[:, 1].max() == pytest.approx(stop_x, abs=1e-3)  # it did not push through
    assert "touched obstacle 0" in sim.message and "stuck" in sim.message


@pytest.mark.parametrize("path", SEED_FILES, ids=lambda p: p.stem)
def test_optimal_plan_on_every_seed_map_is_executed_cleanly(path):
    from archie_sim.scenario import load_scenario
    from planner.registry import parse_config

    scenario = load_scenario(path)
    plan = parse_config("optimal").make().plan(scenario.problem())
    assert plan.solved
    sim = simulate_plan(scenario, plan.waypoints)
    assert sim.status == "reached", sim.message
    assert sim.contact_ticks == 0
    assert sim.tracking_error_max_m < 0.02
    assert 0.0 < sim.min_clearance_m <= scenario.margin + 1e-3  # the optimum grazes the margin


def test_same_run_twice_gives_the_identical_trajectory():
    scenario = Scenario(name="twice", start=(0.0, 0.0), goal=(2.0, 1.5), obstacles=((1.0, 0.6, 0.3),))
    path = [(0.0, 0.0), (0.9, -0.1), (1.8, 0.6), (2.0, 1.5)]
    for follower in ("turn-walk", "pure-pursuit"):
        first = simulate_plan(scenario, path, follower=follower)
        second = simulate_plan(scenario, path, follower=follower)
        assert np.array_equal(first.trajectory, second.trajectory)
        assert (first.status, first.contact_ticks, first.min_clearance_m) == (
            second.status,
            second.contact_ticks,
            second.min_clearance_m,
        )


def test_culled_clearance_equals_the_every_tick_clearance():
    scenario = Scenario(
        name="near", start=(0.0, 0.0), goal=(3.0, 0.0), obstacles=((1.0, 0.55, 0.3), (2.0, -0.6, 0.3), (5.0, 5.0, 1.0))
    )
    path = [(0.0, 0.0), (3.0, 0.0)]
    culled = simulate_plan(scenario, path)
    exact = simulate_plan(scenario, path, exact_every_tick=True)
    assert np.array_equal(culled.trajectory, exact.trajectory)
    assert culled.min_clearance_m == exact.min_clearance_m
    # The pelvis, hip_length wide, passes 0.55 - 0.3 - 0.15 m from obstacle 0.
    assert culled.min_clearance_m == pytest.approx(0.55 - 0.3 - 0.15, abs=1e-3)


def test_checker_distances_match_the_body_geometry():
    scenario = Scenario(name="probe", start=(0.0, 0.0), goal=(1.0, 0.0), obstacles=((1.0, 0.0, 0.5),))
    with Scene(scenario) as scene:
        checker = PhysicsChecker(scene)
        distance, nearest = checker.clearance(0.0, 0.0)
        assert nearest == 0
        foot = next(p for p in robot.body(0.3).parts if p.name == "left_foot")
        corner = (forward_reach(0.3), foot.xyz[1] - foot.size[1] / 2)  # facing it: a toe corner
        # (Bullet rounds box edges by its collision margin: the corner sits up to 0.1 mm back.)
        assert distance == pytest.approx(math.dist((1.0, 0.0), corner) - 0.5, abs=1e-4)
        scene.reset_pose(Pose(0.0, 0.0, math.pi / 2))  # side on: the end of the pelvis
        distance, _ = checker.clearance(0.0, 0.0)
        assert distance == pytest.approx(1.0 - 0.15 - 0.5, abs=1e-5)
        assert checker.clearance(0.0, 0.0, below=0.1) == (None, None)  # cannot beat 0.1 m


def test_two_scenes_in_one_process_are_independent():
    a_scn = Scenario(name="a", start=(0.0, 0.0), goal=(1.0, 0.0), obstacles=((2.0, 0.0, 0.5),))
    b_scn = Scenario(name="b", start=(5.0, 5.0), goal=(6.0, 5.0))

    def drive(scene, ticks):
        poses = []
        for _ in range(ticks):
            scene.command(0.2, 0.3, scene.pose().yaw)
            scene.step()
            poses.append(scene.pose())
        return poses

    with Scene(a_scn) as alone:
        solo = drive(alone, 200)
    with Scene(a_scn) as a, Scene(b_scn, start_yaw=1.0) as b:
        assert a.client is not b.client
        assert len(a.obstacle_ids) == 1 and len(b.obstacle_ids) == 0
        interleaved = []
        for _ in range(200):
            interleaved += drive(a, 1)
            drive(b, 1)
        assert interleaved == solo
        assert b.pose().x > 5.0 and b.pose().yaw > 1.0
        a.close()
        drive(b, 5)  # closing one leaves the other working
    with pytest.raises(SimError, match="closed"):
        a.pose()


def test_timeout_in_simulated_seconds():
    scenario = Scenario(name="far", start=(0.0, 0.0), goal=(10.0, 0.0))
    sim = simulate_plan(scenario, [(0.0, 0.0), (10.0, 0.0)], timeout_s=2.0)
    assert sim.status == "timeout" and "timed out" in sim.message
    assert sim.duration_s == pytest.approx(2.0, abs=0.01)


def test_pure_pursuit_cuts_the_corner_and_says_so():
    scenario = Scenario(name="corner", start=(0.0, 0.0), goal=(1.5, 1.5))
    path = [(0.0, 0.0), (1.5, 0.0), (1.5, 1.5)]
    smooth = simulate_plan(scenario, path, follower="pure-pursuit")
    sharp = simulate_plan(scenario, path, follower="turn-walk")
    assert smooth.status == sharp.status == "reached"
    assert sharp.tracking_error_max_m < 0.02 < smooth.tracking_error_max_m
    assert smooth.duration_s < sharp.duration_s


def test_point_robot_loads_with_its_minimum_size():
    scenario = Scenario(
        name="point", start=(0.0, 0.0), goal=(1.0, 0.0), hip_length=0.0, margin=0.0, obstacles=((1.0, 1.0, 0.5),)
    )
    sim = simulate_plan(scenario, [(0.0, 0.0), (1.0, 0.0)])
    assert sim.status == "reached"
    assert sim.min_clearance_m == pytest.approx(0.5 - robot.MIN_HIP_LENGTH / 2, abs=1e-3)


def test_setup_errors_are_sim_errors(monkeypatch, tmp_path):
    scenario = Scenario(name="s", start=(0.0, 0.0), goal=(1.0, 0.0))
    with pytest.raises(SimError, match="timeout"):
        simulate_plan(scenario, [(0, 0), (1, 0)], timeout_s=-1.0)
    with pytest.raises(SimError, match="unknown follower"):
        simulate_plan(scenario, [(0, 0), (1, 0)], follower="moonwalk")
    with pytest.raises(SimError, match=r"missing\.urdf"):
        simulate_plan(scenario, [(0, 0), (1, 0)], urdf=tmp_path / "missing.urdf")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    with pytest.raises(SimError, match="needs a display"):
        simulate_plan(scenario, [(0, 0), (1, 0)], gui=True)


def test_runner_fills_the_simulation_columns():
    from archie_sim.runner import run_one
    from archie_sim.scenario import load_scenario

    scenario = load_scenario(next(p for p in SEED_FILES if p.stem == "fig88"))
    outcome = run_one(scenario, "optimal", simulate=True, follower="turn-walk")
    row = outcome.result
    assert row.sim_status == "reached" and row.sim_contacts == 0
    assert row.sim_duration_s == outcome.sim.duration_s and row.tracking_error_max_m < 0.02
    assert row.sim_path_length_m == pytest.approx(row.path_length_m, rel=0.02)


def test_a_pybullet_failure_mid_run_is_status_error(monkeypatch):
    from archie_sim.sim import bullet

    pybullet = bullet.pybullet()

    calls = {"n": 0}
    original = Scene.step

    def flaky(self):
        calls["n"] += 1
        if calls["n"] == 50:
            raise pybullet.error("lost the physics server")
        original(self)

    monkeypatch.setattr(Scene, "step", flaky)
    scenario = Scenario(name="flaky", start=(0.0, 0.0), goal=(1.0, 0.0))
    sim = simulate_plan(scenario, [(0.0, 0.0), (1.0, 0.0)])
    assert sim.status == "error" and "lost the physics server" in sim.message
    assert len(sim.trajectory) == 50  # t = 0 and the 49 ticks before the failure


def test_scene_without_visuals_has_the_same_physics():
    scenario = Scenario(name="vis", start=(0.0, 0.0), goal=(2.0, 0.0), obstacles=((1.0, 0.0, 0.3),))
    poses = {}
    for visuals in (True, False):
        with Scene(scenario, visuals=visuals) as scene:
            assert (scene.ground_id is None) is (not visuals)
            track = []
            for _ in range(400):  # walks into the obstacle and is stopped by it
                scene.command(0.2, 0.0, scene.pose().yaw)
                scene.step()
                track.append(scene.pose())
            poses[visuals] = track
            assert PhysicsChecker(scene).touching()[0] > 0
    assert poses[True] == poses[False]


def test_importing_pybullet_prints_nothing():
    import subprocess
    import sys

    code = "from archie_sim.sim import bullet; bullet.pybullet(); print('done')"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout == "done\n" and done.stderr == ""


def test_obstacles_beyond_the_first_body_of_sixteen_are_found_by_index():
    from archie_sim.sim.scene import OBSTACLES_PER_BODY

    far = tuple((0.7 * i, 2.0 + 0.3 * (i % 3), 0.2) for i in range(OBSTACLES_PER_BODY + 4))
    blocking = (1.5, 0.0, 0.3)
    scenario = Scenario(name="many", start=(0.0, 0.0), goal=(3.0, 0.0), obstacles=far + (blocking,))
    assert OBSTACLES_PER_BODY < len(far) < 2 * OBSTACLES_PER_BODY  # the blocking one is in the second body
    sim = simulate_plan(scenario, [(0.0, 0.0), (3.0, 0.0)], stall_s=1.0)
    assert sim.status == "contact" and f"touched obstacle {len(far)} " in sim.message
    exact = simulate_plan(scenario, [(0.0, 0.0), (3.0, 0.0)], stall_s=1.0, exact_every_tick=True)
    assert exact.min_clearance_m == sim.min_clearance_m
    with Scene(scenario) as scene:
        checker = PhysicsChecker(scene)
        scene.reset_pose(Pose(0.7 * 17, 2.0 + 0.3 * (17 % 3) - 0.6, 0.0))  # side on, below obstacle 17
        distance, nearest = checker.clearance(0.7 * 17, 2.0 + 0.3 * (17 % 3) - 0.6)
        assert nearest == 17 and distance == pytest.approx(0.6 - 0.2 - 0.15, abs=1e-5)
