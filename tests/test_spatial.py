"""The blocking tests on disks, each against brute force: the grid traversal `DiskGrid.walk`,
`DiskGrid.segment_blocker` (used by `optimal`), and `DiskSet.first_blocker` in its three
paths (plain Python, numpy, grid; used by `bintree-plus`).

Metres. A segment *enters* (is blocked by) a disk when it comes closer to the centre than
``R - TOL``. Examples whose answer would turn on rounding (a distance within 1e-7 m of the
limit) are filtered out with `assume`: these tests judge the logic, not the last bit.
"""

import itertools
import math
from unittest import mock

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from planner.bintree_plus import disks as disks_module
from planner.bintree_plus.disks import DiskSet
from planner.problem import TOL, Problem, World
from planner.spatial import DiskGrid

MARGIN = 1e-7  # metres: brute-force answers closer than this to a boundary are not judged
SETTINGS = settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow]
)

# floats, and multiples of 0.5 m (cell corners and edges, where a traversal is most fragile)
coordinate = st.floats(-6.0, 6.0, allow_nan=False, allow_infinity=False) | st.integers(-12, 12).map(lambda i: i / 2)
point = st.tuples(coordinate, coordinate)
# radii from 5 cm: the default grid cell is twice the largest radius (or the mean spacing), so
# tiny disks piled on one point would make a cell of a micrometre and a walk of millions of cells
disk = st.tuples(coordinate, coordinate, st.floats(0.05, 1.5, allow_nan=False, allow_infinity=False))


# ---------------------------------------------------------------- brute force
def distance_to_segment(c, a, b) -> float:
    """Distance (m) from point c to the closed segment a -> b (projection clamped to the ends)."""
    c, a, b = (np.asarray(v, dtype=float) for v in (c, a, b))
    u = b - a
    uu = float(u @ u)
    s = 0.0 if uu == 0.0 else min(max(float((c - a) @ u) / uu, 0.0), 1.0)
    return float(np.linalg.norm(c - (a + s * u)))


def entered(disks, a, b) -> list[int]:
    """Indices of the disks the segment enters (closer than R - TOL to the centre); `assume`s
    that no disk is within MARGIN of that limit."""
    out = []
    for k, (x, y, r) in enumerate(disks):
        gap = distance_to_segment((x, y), a, b) - (r - TOL)
        assume(abs(gap) > MARGIN or r - TOL <= 0.0)
        if r - TOL > 0.0 and gap < 0.0:
            out.append(k)
    return out


def entry_distance(disk, a, b) -> float:
    """Where the line a -> b first meets the disk's circle, as a distance from a along the
    line (m; negative when a is inside the disk): the smaller root of |a + s u - c| = R."""
    x, y, r = disk
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    u = (b - a) / np.linalg.norm(b - a)
    w = np.array([x, y]) - a
    along = float(w @ u)
    return along - math.sqrt(max(r * r - (float(w @ w) - along * along), 0.0))


def cells_crossed(a, b, cell: float, origin) -> set[tuple[int, int]]:
    """The cells whose interior holds a piece of a -> b longer than 1e-7 cells (Liang-Barsky
    clipping of the segment to every cell of its bounding box)."""
    p = (np.asarray(a, dtype=float) - origin) / cell
    q = (np.asarray(b, dtype=float) - origin) / cell
    d = q - p
    out = set()
    for ix in range(math.floor(min(p[0], q[0])), math.floor(max(p[0], q[0])) + 1):
        for iy in range(math.floor(min(p[1], q[1])), math.floor(max(p[1], q[1])) + 1):
            lo, hi = 0.0, 1.0
            for axis, low in ((0, ix), (1, iy)):
                if d[axis] == 0.0:
                    if not low < p[axis] < low + 1:
                        lo, hi = 1.0, 0.0
                    continue
                t1, t2 = sorted(((low - p[axis]) / d[axis], (low + 1 - p[axis]) / d[axis]))
                lo, hi = max(lo, t1), min(hi, t2)
            if (hi - lo) * float(np.hypot(*d)) > 1e-7:
                out.add((ix, iy))
    return out


def square_distance(key, a, b, cell: float, origin) -> float:
    """Distance (cells) between the segment a -> b and the closed square of cell `key`."""
    p = (np.asarray(a, dtype=float) - origin) / cell
    q = (np.asarray(b, dtype=float) - origin) / cell
    ts = np.linspace(0.0, 1.0, 2001)
    pts = p + ts[:, None] * (q - p)
    lo = np.asarray(key, dtype=float)
    gap = np.maximum(np.maximum(lo - pts, pts - (lo + 1.0)), 0.0)
    return float(np.hypot(gap[:, 0], gap[:, 1]).min()) - 0.5 * float(np.hypot(*(q - p))) / 2000


# ---------------------------------------------------------------- DiskGrid.walk
def test_walk_worked_examples():
    grid = DiskGrid.build(np.zeros((0, 2)), np.zeros(0), cell=1.0)
    assert list(grid.walk((0.5, 0.5), (0.5, 0.5))) == [(0, 0)]
    assert list(grid.walk((0.5, 0.5), (3.5, 0.5))) == [(0, 0), (1, 0), (2, 0), (3, 0)]
    assert list(grid.walk((0.5, 0.5), (-1.5, 0.5))) == [(0, 0), (-1, 0), (-2, 0)]
    assert list(grid.walk((0.5, 0.2), (2.5, 1.8))) == [(0, 0), (1, 0), (1, 1), (2, 1)]
    assert list(grid.walk((0.5, 0.5), (0.5, -1.5))) == [(0, 0), (0, -1), (0, -2)]


@SETTINGS
@given(a=point, b=point, cell=st.floats(0.05, 3.0), origin=point)
def test_walk_visits_every_crossed_cell_in_order_and_no_other(a, b, cell, origin):
    grid = DiskGrid(np.zeros((0, 2)), np.zeros(0), cell, origin)
    walk = list(grid.walk(a, b))

    def key(p):
        return math.floor((p[0] - origin[0]) / cell), math.floor((p[1] - origin[1]) / cell)

    assert walk[0] == key(a)
    on_edge = any(abs(v - round(v)) < 1e-9 for v in ((b[0] - origin[0]) / cell, (b[1] - origin[1]) / cell))
    assert walk[-1] == key(b) or on_edge  # b on a cell edge: the walk may end in the cell beside
    assert len(walk) == len(set(walk))
    for (x0, y0), (x1, y1) in itertools.pairwise(walk):  # a 4-connected staircase, one cell a step
        assert abs(x1 - x0) + abs(y1 - y0) == 1
        assert (x1 - x0) * (b[0] - a[0]) >= 0 and (y1 - y0) * (b[1] - a[1]) >= 0
    assert cells_crossed(a, b, cell, origin) <= set(walk)
    for k in walk:  # every cell walked touches the segment (up to rounding)
        assert square_distance(k, a, b, cell, origin) < 1e-6


# ---------------------------------------------------------------- DiskGrid.segment_blocker
@SETTINGS
@given(
    disks=st.lists(disk, max_size=40),
    a=point,
    b=point,
    cell=st.none() | st.floats(0.1, 4.0),
    skip=st.sets(st.integers(0, 39), max_size=5),
)
def test_segment_blocker_agrees_with_brute_force(disks, a, b, cell, skip):
    table = np.array(disks, dtype=float).reshape(-1, 3)
    grid = DiskGrid.build(table[:, :2], table[:, 2], cell)
    blocked = [k for k in entered(disks, a, b) if k not in skip]
    found, tests = grid.segment_blocker(a, b, tuple(skip))
    if blocked:
        assert found in blocked
    else:
        assert found == -1
    assert 0 <= tests <= len(disks)


def test_segment_blocker_worked_example():
    grid = DiskGrid.build([[2.0, 0.0], [5.0, 0.0], [5.0, 3.0]], [1.0, 1.0, 1.0])
    assert grid.segment_blocker((0.0, 0.0), (8.0, 0.0)) == (0, 1)  # the walk stops at the first blocker
    assert grid.segment_blocker((0.0, 0.0), (8.0, 0.0), skip=(0,))[0] == 1
    assert grid.segment_blocker((0.0, 0.0), (8.0, 0.0), skip=(0, 1))[0] == -1
    assert grid.segment_blocker((0.0, 1.0), (8.0, 1.0))[0] == -1  # touching is allowed
    assert grid.segment_blocker((0.0, 1.0), (8.0, 1.0 - 1e-6))[0] in (0, 1)


# ---------------------------------------------------------------- DiskSet.first_blocker
def disk_set(disks, path: str) -> DiskSet:
    """A `DiskSet` whose `first_blocker` takes `path`: "python", "numpy", "grid" or
    "fine-grid" (the grid with cells of 0.3 m, so that walks cross many cells and end early)."""
    problem = Problem.from_disks([0.0, 0.0], [1.0, 0.0], np.array(disks, dtype=float).reshape(-1, 3))
    if path == "fine-grid" and len(disks):  # a world of its own (`World.of` shares one per disks)
        problem = Problem(world=World(problem.centres, problem.radii), query=problem.query)
        arrays = disks_module.DiskArrays.of(problem.world)
        arrays._grid = DiskGrid.build(arrays.centres, arrays.radii, cell=0.3)
    gridded = path in ("grid", "fine-grid")
    result = DiskSet(problem, first_entered=True, grid_from=1 if gridded else 10**9)
    assert (result.grid is not None) == (gridded and len(disks) > 0)
    assert path != "fine-grid" or result.grid is None or result.grid.cell == 0.3
    return result


def first_blocker(disks, path: str, a, b) -> int:
    with mock.patch.object(disks_module, "PYTHON_BELOW", len(disks) if path == "python" else -1):
        return disk_set(disks, path).first_blocker(np.asarray(a, dtype=float), np.asarray(b, dtype=float))


PATHS = ["python", "numpy", "grid", "fine-grid"]


@pytest.mark.parametrize("path", PATHS)
@SETTINGS
@given(disks=st.lists(disk, max_size=60), a=point, b=point)
def test_first_blocker_is_the_disk_entered_first(path, disks, a, b):
    assume(math.dist(a, b) > 1e-6)
    blocked = entered(disks, a, b)
    found = first_blocker(disks, path, a, b)
    if not blocked:
        assert found == -1
        return
    assert found in blocked
    first = min(entry_distance(disks[k], a, b) for k in blocked)
    assert entry_distance(disks[found], a, b) == pytest.approx(first, abs=1e-7)


@pytest.mark.parametrize("path", PATHS)
def test_first_blocker_worked_example(path):
    # a row of disks along the x axis, listed far to near; from the left the nearest is first
    disks = [(9.0, 0.0, 1.0), (6.0, 0.2, 1.0), (3.0, -0.3, 1.0), (3.0, 5.0, 1.0)]
    assert first_blocker(disks, path, (0.0, 0.0), (12.0, 0.0)) == 2
    assert first_blocker(disks, path, (12.0, 0.0), (0.0, 0.0)) == 0
    assert first_blocker(disks, path, (0.0, 4.0), (12.0, 4.0)) == -1  # touches disk 3 only
    # a big disk entered before a small one whose centre lies nearer the start
    overlap = [(2.0, 0.5, 0.6), (2.5, 3.0, 3.2)]
    assert first_blocker(overlap, path, (-2.0, 0.0), (6.0, 0.0)) == 1
    # a big disk met in the walk's first cells but entered late, and a small disk entered
    # before it, met later: the walk must go on to the cell of the big disk's entry point
    late = [(5.0, 2.9, 3.0), (3.5, 0.0, 0.3)]
    assert first_blocker(late, path, (0.0, 0.0), (10.0, 0.0)) == 1
    assert first_blocker([(y, x, r) for x, y, r in late], path, (0.0, 0.0), (0.0, 10.0)) == 1
    # radius-zero disks (and radii below TOL) block nothing
    points = [(1.0, 0.0, 0.0), (2.0, 0.0, TOL / 2), (3.0, 0.0, 0.5)]
    assert first_blocker(points, path, (0.0, 0.0), (4.0, 0.0)) == 2
    # grazing: a leg passing a relative 1e-9 inside the limit R - TOL is blocked, 1e-9 outside it is not
    # (the grid's quick line test must not pass over the first)
    limit = 1.0 - TOL
    for y, found in ((limit * (1.0 - 1e-9), 0), (limit * (1.0 + 1e-9), -1)):
        assert first_blocker([(3.0, 0.0, 1.0)], path, (0.0, y), (6.0, y)) == found
        assert first_blocker([(3.0, 0.0, 1.0)], path, (0.7, 0.3 + y), (5.3, -0.3 + y)) in (found, 0)


def test_the_seed_rule_picks_the_blocker_nearest_the_start():
    """`first_entered` off (the seed's rule): of the disks entered, the one whose centre is
    nearest to a, even if another is entered earlier."""
    disks = [(2.0, 0.5, 0.6), (2.5, 3.0, 3.2), (9.0, 9.0, 0.5)]
    problem = Problem.from_disks([0.0, 0.0], [1.0, 0.0], disks)
    seed_rule = DiskSet(problem, first_entered=False, grid_from=1)
    assert seed_rule.grid is None
    assert seed_rule.first_blocker(np.array([-2.0, 0.0]), np.array([6.0, 0.0])) == 0
