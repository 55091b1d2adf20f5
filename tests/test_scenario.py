"""Scenario files: worked examples, and the exact one-line errors users see."""

import math

import numpy as np
import pytest

from archie_sim.errors import ScenarioError
from archie_sim.scenario import Scenario, load_scenario, load_scenarios, parse_scenario

GOOD = """\
schema: 1
name: fig87
description: Third test case
start: [0.0, 0.0]
goal: [4.0, 0.0]
robot:
  hip_length: 0.3
  margin: 0.05
obstacles:
  - [1.0, 1.0, 0.5]
  - [3.0, 0.0, 0.5]
"""


def test_good_file_and_planning_radius():
    scenario = parse_scenario(GOOD, "good.yaml")
    assert scenario.name == "fig87"
    assert scenario.start == (0.0, 0.0) and scenario.goal == (4.0, 0.0)
    problem = scenario.problem()
    np.testing.assert_allclose(problem.radii, [0.7, 0.7])
    np.testing.assert_allclose(problem.centres, [[1, 1], [3, 0]])


def test_defaults_without_schema_and_robot():
    scenario = parse_scenario("name: a\nstart: [0, 0]\ngoal: [1, 1]\nobstacles: []\n")
    assert scenario.hip_length == 0.3 and scenario.margin == 0.05
    assert scenario.problem().n_disks == 0


def test_point_robot_is_valid():
    text = GOOD.replace("hip_length: 0.3", "hip_length: 0").replace("margin: 0.05", "margin: 0")
    np.testing.assert_allclose(parse_scenario(text).problem().radii, [0.5, 0.5])


def test_round_trip_through_yaml():
    scenario = parse_scenario(GOOD, "good.yaml")
    again = parse_scenario(scenario.to_yaml(), "again.yaml")
    assert again == scenario


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda t: t.replace("goal:", "gaol:"), "bad.yaml: gaol: unknown key; did you mean 'goal'?"),
        (lambda t: t.replace("name: fig87\n", ""), "bad.yaml: name: missing required key"),
        (lambda t: t.replace("margin:", "margn:"), "bad.yaml: robot.margn: unknown key; did you mean 'margin'?"),
        (lambda t: t.replace("[4.0, 0.0]", "[4.0]"), "bad.yaml: goal: expected a list [x, y] of 2 numbers, got [4.0]"),
        (lambda t: t.replace("[4.0, 0.0]", "[4.0, .nan]"), "bad.yaml: goal[1]: must be finite, got nan"),
        (
            lambda t: t.replace("[1.0, 1.0, 0.5]", "[1.0, 1.0, -0.5]"),
            "bad.yaml: obstacles[0][2]: radius must not be negative, got -0.5",
        ),
        (
            lambda t: t.replace("[3.0, 0.0, 0.5]", "[3.0, inf, 0.5]"),
            "bad.yaml: obstacles[1][1]: expected a number, got str 'inf'",
        ),
        (
            lambda t: t.replace("[3.0, 0.0, 0.5]", "[3.0, .inf, 0.5]"),
            "bad.yaml: obstacles[1][1]: must be finite, got inf",
        ),
        (
            lambda t: t.replace("[3.0, 0.0, 0.5]", "[3.0, 0.0]"),
            "bad.yaml: obstacles[1]: expected a list [x, y, r] of 3 numbers, got [3.0, 0.0]",
        ),
        (
            lambda t: t.replace("hip_length: 0.3", "hip_length: wide"),
            "bad.yaml: robot.hip_length: expected a number, got str 'wide'",
        ),
        (
            lambda t: t.replace("hip_length: 0.3", "hip_length: -0.3"),
            "bad.yaml: robot.hip_length: must not be negative, got -0.3",
        ),
        (
            lambda t: t.replace("schema: 1", "schema: 3"),
            "bad.yaml: schema: unsupported schema 3 (this archie-sim reads schemas 1 and 2)",
        ),
        (
            lambda t: t.replace("name: fig87", "name: fig 87"),
            "bad.yaml: name: expected letters, digits, '-' or '_', got 'fig 87'",
        ),
        (
            lambda t: t.replace("start: [0.0, 0.0]", "start: [true, 0.0]"),
            "bad.yaml: start[0]: expected a number, got bool True",
        ),
        (lambda t: "- just\n- a list\n", "bad.yaml: (top level): expected a mapping of keys, got list"),
        (
            lambda t: t.replace("goal: [4.0, 0.0]", "goal: [4.0, 0.0"),
            "bad.yaml: line 6: not valid YAML: expected ',' or ']', but got ':'",
        ),
    ],
)
def test_bad_files_give_one_exact_line(edit, message):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(edit(GOOD), "bad.yaml")
    assert str(info.value) == message
    assert "\n" not in str(info.value)


def test_missing_file_names_it(tmp_path):
    with pytest.raises(ScenarioError, match=r"nope\.yaml: \(file\): no such file"):
        load_scenario(tmp_path / "nope.yaml")


def test_duplicate_names_in_a_folder(tmp_path):
    (tmp_path / "a.yaml").write_text(GOOD)
    (tmp_path / "b.yaml").write_text(GOOD)
    with pytest.raises(ScenarioError, match=r"b\.yaml: name: 'fig87' is also the name of .*a\.yaml"):
        load_scenarios([tmp_path])


def test_inside_start_is_a_status_not_an_error():
    scenario = parse_scenario(GOOD.replace("start: [0.0, 0.0]", "start: [1.0, 1.2]"))
    assert scenario.problem().endpoint_status().value == "invalid_start"


def test_start_exactly_on_the_boundary_is_valid():
    # Planning radius 0.7 around (3, 0): a start at (2.3, 0) touches the disk.
    scenario = parse_scenario(GOOD.replace("start: [0.0, 0.0]", "start: [2.3, 0.0]"))
    assert scenario.problem().endpoint_status() is None


def test_every_seed_map_loads(seed_scenarios):
    scenarios = seed_scenarios
    names = [s.name for s in scenarios]
    assert names == ["fig86a", "fig86b"] + [f"fig{n}" for n in range(87, 96)]
    for scenario in scenarios:
        assert scenario.problem().endpoint_status() is None, scenario.name
        if not scenario.name.startswith("fig86"):
            assert all(math.isclose(r, 0.5) for _, _, r in scenario.obstacles)
            np.testing.assert_allclose(scenario.problem().radii, 0.7)
    assert isinstance(scenarios[0], Scenario)
