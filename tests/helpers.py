"""Plain helpers shared by test modules (imported as ``from helpers import ...``; pytest puts
this folder on the path). Kept out of the package: tests are their only users."""

from __future__ import annotations

import numpy as np

from archie_sim.scenario import SEED_DIR, load_scenario
from planner.geometry import segment_points_distance
from planner.problem import TOL, Problem


def seed_problem(name: str) -> Problem:
    """The planning problem of the seed map `name` (e.g. "fig93")."""
    return load_scenario(SEED_DIR / f"{name}.yaml").problem()


def blocking_mask(a, b, centres, radii, tol: float = TOL) -> np.ndarray:
    """``(N,)`` booleans: True where segment ``a -> b`` enters disk i (comes closer to its
    centre than ``R_i - tol``; touching is not blocking). An independent reference for the
    planners' segment-enters-disk kernel: distances, not squared distances."""
    if len(radii) == 0:
        return np.zeros(0, dtype=bool)
    return segment_points_distance(a, b, centres) < np.asarray(radii) - tol
