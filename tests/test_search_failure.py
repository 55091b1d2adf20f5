"""bintree-plus's search fails with a typed `SearchFailure`, whose status is reported when
nothing falls back and whose reason names it when `optimal` answers instead."""

from __future__ import annotations

import math

import numpy as np

from planner.bintree_plus import BintreePlusPlanner
from planner.bintree_plus.call import PlanningCall
from planner.bintree_plus.search import SearchFailure
from planner.problem import PlanStatus, Problem

BLOCKED = Problem.from_disks([0.0, 0.0], [6.0, 0.3], [(3.0, 0.0, 1.0), (4.5, 1.5, 0.5)])
ANGLES = np.linspace(0.0, 2 * math.pi, 12, endpoint=False)
ENCLOSED = Problem.from_disks(
    [0.0, 0.0], [6.0, 0.0], [(6.0 + 2.0 * math.cos(a), 2.0 * math.sin(a), 0.7) for a in ANGLES]
)


def test_the_search_returns_typed_failures():
    capped = PlanningCall(BintreePlusPlanner(max_nodes=1), BLOCKED).search.best_first()
    assert capped is SearchFailure.NODE_CAP
    assert PlanningCall(BintreePlusPlanner(max_nodes=1, bound=False), BLOCKED).search.levels() is SearchFailure.NODE_CAP
    assert PlanningCall(BintreePlusPlanner(), ENCLOSED).search.best_first() is SearchFailure.NO_BRANCHES


def test_each_failure_has_its_status_without_fallback():
    assert SearchFailure.NODE_CAP.status is PlanStatus.LIMIT
    assert SearchFailure.NO_BRANCHES.status is PlanStatus.ABORTED
    assert SearchFailure.UNSAFE_PATH.status is PlanStatus.ABORTED
    capped = BintreePlusPlanner(max_nodes=1, fallback=False).plan(BLOCKED)
    assert capped.status is PlanStatus.LIMIT and capped.message == "node cap reached"
    enclosed = BintreePlusPlanner(fallback=False).plan(ENCLOSED)
    assert enclosed.status is PlanStatus.ABORTED and enclosed.message == "search ran out of branches"


def test_the_fallback_names_the_failure():
    capped = BintreePlusPlanner(max_nodes=1).plan(BLOCKED)
    assert capped.solved and capped.stats["fallback"] == 1
    assert capped.stats["fallback_reason"] == SearchFailure.NODE_CAP.value
    enclosed = BintreePlusPlanner().plan(ENCLOSED)
    assert enclosed.status is PlanStatus.NO_PATH
    assert enclosed.stats["fallback_reason"] == SearchFailure.NO_BRANCHES.value
