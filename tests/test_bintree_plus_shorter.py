"""bintree-plus's rebuilt-run length test in plain Python (`tighten._shorter`) answers exactly
as the numpy comparison it replaces, near-ties included."""

import numpy as np

from planner.bintree_plus.tighten import _shorter
from planner.problem import polyline_length


def test_shorter_equals_the_numpy_comparison_also_at_the_threshold():
    rng = np.random.default_rng(0)
    kinds = {True: 0, False: 0}
    near = 0
    for k in range(4000):
        old = list(np.cumsum(rng.normal(0.0, 3.0, size=(int(rng.integers(2, 40)), 2)), axis=0) + 100.0)
        cand = [p.copy() for p in old]
        leg = cand[-1] - cand[-2]
        if k % 2:  # lengthen or shorten the last leg by about the 1e-12 threshold, give or take rounding
            delta = -1e-12 + rng.uniform(-3e-14, 3e-14)
            near += 1
        else:
            delta = rng.uniform(-0.5, 0.5)
        cand[-1] = cand[-1] + delta * leg / np.linalg.norm(leg)
        expected = polyline_length(np.vstack(cand)) < polyline_length(np.vstack(old)) - 1e-12
        assert _shorter(cand, old) == expected, k
        kinds[bool(expected)] += 1
    assert min(kinds.values()) > 500 and near == 2000
