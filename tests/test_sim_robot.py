"""The generated Archie model: proportions, inertia formulas, and the footprint measured from
the model as PyBullet loads it."""

import math
from dataclasses import astuple

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from archie_sim.errors import SimError
from archie_sim.scenario import Scenario
from archie_sim.sim import robot
from archie_sim.sim.scene import Scene, load_robot

pytestmark = pytest.mark.sim

FOOTPRINT_TOL = 1e-6  # metres
COMPOUND_AABB_MARGIN = 0.001
"""The scene merges the body's fixed links into one compound link; PyBullet pads a compound's
AABB by this collision margin (metres) on every side."""


def test_committed_asset_is_the_generated_default():
    assert robot.ASSET_URDF.read_text() == robot.urdf_text(robot.DEFAULT_HIP_LENGTH), (
        "archie_sim/sim/assets/urdf/archie.urdf is stale: regenerate it with `python -m archie_sim.sim.robot`"
    )


def test_generated_file_is_reused_and_deterministic(tmp_path):
    first = robot.urdf_path(0.42, directory=tmp_path)
    second = robot.urdf_path(0.42, directory=tmp_path)
    assert first == second and first.read_text() == robot.urdf_text(0.42)
    assert robot.urdf_path(0.3, directory=tmp_path) != first


@settings(max_examples=40, deadline=None)
@given(st.floats(0.0, 2.0))
def test_every_part_stays_within_the_footprint(hip_length):
    body = robot.body(hip_length)
    assert body.footprint_radius == max(hip_length, robot.MIN_HIP_LENGTH) / 2
    assert body.max_radial_extent() <= body.footprint_radius + 1e-12
    pelvis = body.parts[0]
    assert pelvis.name == "pelvis"
    assert pelvis.max_radial_extent() == pytest.approx(body.footprint_radius)  # pelvis width = hip length


def test_body_is_a_teenager():
    body = robot.body(0.3)
    assert 35.0 <= body.mass <= 60.0
    names = {p.name for p in body.parts}
    assert {"pelvis", "torso", "head", "left_leg", "right_leg", "left_arm", "right_arm"} <= names


@given(st.floats(0.1, 10.0), st.floats(0.01, 1.0), st.floats(0.01, 2.0))
def test_inertia_formulas_limits(mass, radius, length):
    # A capsule without its cylinder is a sphere.
    assert astuple(robot.capsule_inertia(mass, radius, 0.0)) == pytest.approx(
        astuple(robot.sphere_inertia(mass, radius))
    )
    # A cube's moments are equal; a box's satisfy the triangle inequality.
    cube = robot.box_inertia(mass, length, length, length)
    assert cube.ixx == pytest.approx(cube.iyy) == pytest.approx(cube.izz) == pytest.approx(mass * length**2 / 6)
    for inertia in (
        robot.box_inertia(mass, radius, length, 0.3),
        robot.capsule_inertia(mass, radius, length),
        robot.cylinder_inertia(mass, radius, length),
    ):
        assert inertia.ixx + inertia.iyy >= inertia.izz - 1e-12
        assert inertia.ixx + inertia.izz >= inertia.iyy - 1e-12
    # A capsule holds more mass far from its centre than the cylinder of its length minus caps.
    assert robot.capsule_inertia(mass, radius, length).ixx >= robot.cylinder_inertia(mass, radius, length).ixx - 1e-12


def _aabb_reach(scene, yaw):
    """Largest AABB half-extent (x or y) of any collision link relative to the base axis, and
    the highest AABB top, with the base turned to `yaw`."""
    from archie_sim.sim import bullet
    from archie_sim.sim.scene import Pose

    scene.reset_pose(Pose(0.0, 0.0, yaw))
    reach, top = 0.0, 0.0
    for link in range(-1, scene.n_links):
        box = bullet.aabb(scene.client, scene.robot_id, link)
        reach = max(reach, -box.lower[0], box.upper[0], -box.lower[1], box.upper[1])
        top = max(top, box.upper[2])
    return reach, top


HIP_LENGTHS = [0.0, 0.05, 0.3, 0.5, 1.2]


@pytest.mark.parametrize("hip_length", HIP_LENGTHS)
def test_loaded_model_aabbs_within_footprint(hip_length):
    """Per-link collision AABBs of the model as the scene loads it (the body merged into the
    pelvis link), base facing +x and +y (where the AABBs of these primitives are tight): every
    half-extent from the base axis, less the compound margin, is at most the footprint radius
    max(hip_length / 2, MIN_HIP_LENGTH / 2), and the pelvis reaches it."""
    scenario = Scenario(name="probe", start=(0.0, 0.0), goal=(1.0, 0.0), hip_length=hip_length)
    footprint = robot.physical_footprint_radius(hip_length)
    with Scene(scenario) as scene:
        for yaw in (0.0, math.pi / 2):
            reach, top = _aabb_reach(scene, yaw)
            assert reach - COMPOUND_AABB_MARGIN <= footprint + FOOTPRINT_TOL
            assert reach - COMPOUND_AABB_MARGIN == pytest.approx(footprint, abs=1e-6)
            assert top - COMPOUND_AABB_MARGIN == pytest.approx(robot.HEIGHT, abs=1e-6)


@pytest.mark.parametrize("hip_length", [0.0, 0.3, 1.2])
def test_loaded_model_support_within_footprint_in_every_direction(hip_length):
    """Exact closest points between the loaded robot and a wall probe whose face is the
    tangent line of the footprint circle, in 72 directions: the robot never crosses it, so its
    collision geometry lies within the circumscribed 72-gon (0.1 % beyond the circle)."""
    from archie_sim.sim import bullet

    pybullet = bullet.pybullet()
    scenario = Scenario(name="probe", start=(0.0, 0.0), goal=(1.0, 0.0), hip_length=hip_length)
    footprint = robot.physical_footprint_radius(hip_length)
    with Scene(scenario) as scene:
        c = scene.client
        shape = c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=(0.5, 3.0, 1.0))
        gaps = []
        for k in range(72):
            angle = k * math.pi / 36
            centre = ((footprint + 0.5) * math.cos(angle), (footprint + 0.5) * math.sin(angle), 1.0)
            wall = c.createMultiBody(0.0, shape, -1, centre, c.getQuaternionFromEuler((0.0, 0.0, angle)))
            points = bullet.closest_points(c, scene.robot_id, wall, 1.0)
            gaps.append(min(p.distance for p in points))
            c.removeBody(wall)
        assert min(gaps) >= -1e-5
        assert min(gaps) == pytest.approx(0.0, abs=1e-5)  # the pelvis touches the circle


def test_missing_urdf_is_a_clear_error(tmp_path):
    scenario = Scenario(name="probe", start=(0.0, 0.0), goal=(1.0, 0.0))
    missing = tmp_path / "nowhere" / "archie.urdf"
    with pytest.raises(SimError, match=f"{missing}.*no such URDF file"):
        Scene(scenario, urdf=missing)


def test_broken_urdf_is_a_clear_error(tmp_path):
    scenario = Scenario(name="probe", start=(0.0, 0.0), goal=(1.0, 0.0))
    broken = tmp_path / "broken.urdf"
    broken.write_text(robot.urdf_text(0.3)[:700])  # cut mid-file
    with pytest.raises(SimError, match=f"{broken}.*cannot load"):
        Scene(scenario, urdf=broken)


def test_urdf_without_planar_joints_is_named(tmp_path):
    scenario = Scenario(name="probe", start=(0.0, 0.0), goal=(1.0, 0.0))
    text = robot.urdf_text(0.3).replace("base_yaw_joint", "spin")
    odd = tmp_path / "odd.urdf"
    odd.write_text(text)
    with pytest.raises(SimError, match=f"{odd}: joints: missing planar base joint.*base_yaw_joint"):
        Scene(scenario, urdf=odd)


def test_load_robot_checks_the_file_first(tmp_path):
    with pytest.raises(SimError, match="no such URDF file"):
        load_robot(None, tmp_path / "x.urdf")
