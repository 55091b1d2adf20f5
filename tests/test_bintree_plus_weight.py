"""bintree-plus's weighted best-first order on large maps (`heuristic_weight`, `weight_from`):
off below `weight_from` disks (the same plans as without a weight), and on above it a tree
path at most the weight times the unweighted one, found with fewer expansions."""

import numpy as np
import pytest

from archie_sim.scenario.generate import generate_scenarios
from planner.bintree_plus import BintreePlusPlanner
from planner.problem import Problem, Query, World


def fields(n: int, count: int, seed: int) -> list[Problem]:
    return [s.problem() for s in generate_scenarios(count, n, clusters=5, seed=seed)]


def plans(problem: Problem, planner: BintreePlusPlanner) -> list:
    """Both directions on one prepared world."""
    world = World(problem.centres, problem.radii)
    planner.prepare(world)
    q = problem.query
    return [planner.plan(Problem(world=world, query=query)) for query in (q, Query(q.goal, q.start))]


def test_below_weight_from_the_plans_are_those_without_a_weight():
    for problem in fields(300, 2, seed=21):
        weighted = plans(problem, BintreePlusPlanner(heuristic_weight=1.5, weight_from=301))
        plain = plans(problem, BintreePlusPlanner(heuristic_weight=1.0))
        for a, b in zip(weighted, plain):
            assert a.length == b.length and np.array_equal(a.waypoints, b.waypoints)
            assert a.stats["nodes_expanded"] == b.stats["nodes_expanded"]


def test_a_weighted_search_is_within_its_weight_and_expands_fewer_nodes():
    weight = 1.02
    fewer = 0
    for problem in fields(1500, 2, seed=22):
        weighted = plans(problem, BintreePlusPlanner(heuristic_weight=weight, weight_from=1000, tighten=False))
        plain = plans(problem, BintreePlusPlanner(heuristic_weight=1.0, tighten=False))
        for a, b in zip(weighted, plain):
            assert a.solved and b.solved and not a.stats["fallback"] and not b.stats["fallback"]
            # the tree path (before tightening) is at most `weight` times the tree's shortest
            assert a.stats["coarse_length"] <= weight * b.stats["coarse_length"] + 1e-9
            assert a.stats["nodes_expanded"] <= b.stats["nodes_expanded"]
            fewer += a.stats["nodes_expanded"] < b.stats["nodes_expanded"]
    assert fewer >= 3


def test_the_weight_is_checked():
    with pytest.raises(ValueError):
        BintreePlusPlanner(heuristic_weight=0.99)
    with pytest.raises(ValueError):
        BintreePlusPlanner(heuristic_weight=float("inf"))
