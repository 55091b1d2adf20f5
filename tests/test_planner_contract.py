"""One contract, every registered planner (Gymnasium's checker habit)."""

import numpy as np
import pytest

from planner import registry
from planner.contract import check_plan, endpoint_variants
from planner.errors import PlannerError
from planner.problem import Problem

PLANNERS = registry.available()
# planners that may hand a problem over to `optimal` (stats["fallback"] = 1): where the
# contract test claims that the planner itself solved a map, its own search must have
FALLBACK_PLANNERS = ("bintree-plus",)


def _random_problems(count: int, seed: int = 7):
    rng = np.random.default_rng(seed)
    problems = []
    while len(problems) < count:
        n = int(rng.integers(1, 25))
        side = 2.0 * np.sqrt(n) + 2.0
        disks = np.column_stack([rng.uniform(0, side, (n, 2)), rng.uniform(0.2, 0.8, n)])
        problem = Problem.from_disks([-0.5, -0.5], [side + 0.5, side + 0.5], disks)
        if problem.endpoint_status() is None:
            problems.append(problem)
    return problems


@pytest.fixture(scope="module")
def problems(seed_scenarios):
    return [s.problem() for s in seed_scenarios] + _random_problems(12)


@pytest.fixture(scope="module")
def optima(problems):
    optimal = registry.make("optimal")  # the reference: an import error here is a failure
    return [optimal.plan(p) for p in problems]


def test_the_reference_planners_are_registered_and_importable():
    for name in ("optimal", "bintree", "bintree-plus", "grid-astar"):
        assert name in PLANNERS, f"{name} is not available"


@pytest.mark.parametrize("name", PLANNERS)
def test_contract_on_seed_and_random_maps(name, problems, optima):
    spec = registry.get_spec(name)
    planner = registry.make(name)
    for problem, optimum in zip(problems, optima):
        plan = planner.plan(problem)
        check_plan(spec, problem, plan, optimum)
        if name in FALLBACK_PLANNERS and optimum.solved:
            assert plan.stats["fallback"] == 0, f"{name} fell back: {plan.stats['fallback_reason']}"


@pytest.mark.parametrize("name", PLANNERS)
def test_inside_start_and_goal_are_statuses(name, problems):
    spec = registry.get_spec(name)
    planner = registry.make(name)
    for variant in endpoint_variants(problems[0]):
        check_plan(spec, variant, planner.plan(variant))


@pytest.mark.parametrize("name", PLANNERS)
def test_deterministic(name, problems):
    if not registry.get_spec(name).deterministic:
        pytest.skip(f"{name} depends on its wall-clock budget")
    planner = registry.make(name)
    for problem in problems[:4]:
        first, second = planner.plan(problem), planner.plan(problem)
        assert first.status == second.status
        np.testing.assert_array_equal(first.waypoints, second.waypoints)


@pytest.mark.parametrize("name", PLANNERS)
def test_empty_world_is_a_straight_line(name):
    plan = registry.make(name).plan(Problem([0, 0], [3, 4], np.zeros((0, 2)), []))
    assert plan.solved
    assert plan.length == pytest.approx(5.0, rel=1e-6)


def test_unknown_planner_and_parameter_messages():
    with pytest.raises(PlannerError, match=r"^unknown planner 'bintre'; did you mean 'bintree'\?"):
        registry.make("bintre")
    if "bintree" in PLANNERS:
        with pytest.raises(
            PlannerError, match=r"^planner 'bintree' has no parameter 'max_node'; did you mean 'max_nodes'\?"
        ):
            registry.make("bintree", max_node=3)


def test_missing_dependency_says_how_to_install(monkeypatch):
    spec = registry.PlannerSpec(
        "needs-x",
        "planner.optimal:OptimalPlanner",
        "test",
        requires=("no_such_module_x",),
        install_hint='pip install -e ".[x]"',
    )
    monkeypatch.setitem(registry.SPECS, "needs-x", spec)
    with pytest.raises(
        PlannerError, match=r"needs no_such_module_x, which is not installed: pip install -e \"\.\[x\]\""
    ):
        registry.make("needs-x")
    assert "needs-x" not in registry.available()


def test_config_labels_round_trip():
    config = registry.parse_config("optimal")
    assert config.label == "optimal" and config.params == ()
    with pytest.raises(PlannerError, match="expected key=value"):
        registry.parse_config("optimal:fast")
