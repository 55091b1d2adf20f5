"""The circle model of an occupancy grid: Safe, Tight and Closed on generated grids
(hypothesis), worked examples, the distance transforms against brute force, and the real
tb3_sandbox map (nine round pillars, one circle each)."""

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from planner.occupancy_cover import (
    cover_occupancy,
    covered_free_area,
    edt_sq,
    layers,
    naive_cover,
    subdivision,
    within_sq,
)

DATA = Path(__file__).resolve().parent / "data" / "ros_maps"
SLACK = 1e-9


# ---------------------------------------------------------------- independent checkers


def squares_to_cover(occupied, resolution, origin):
    """(N, 4) squares [x0, y0, x1, y1] of the cells that must be covered, found by plain loops:
    occupied cells of the grid with a ring of occupied cells around it (Closed) that have a
    free 4-neighbour inside the grid."""
    occ = np.asarray(occupied, dtype=bool)
    h, w = occ.shape
    ox, oy = origin
    out = []
    for row in range(-1, h + 1):
        for col in range(-1, w + 1):
            inside = 0 <= row < h and 0 <= col < w
            if inside and not occ[row, col]:
                continue
            free_neighbour = any(
                0 <= r < h and 0 <= c < w and not occ[r, c]
                for r, c in ((row - 1, col), (row + 1, col), (row, col - 1), (row, col + 1))
            )
            if free_neighbour:
                out.append(
                    (
                        ox + col * resolution,
                        oy + (h - 1 - row) * resolution,
                        ox + (col + 1) * resolution,
                        oy + (h - row) * resolution,
                    )
                )
    return np.array(out).reshape(-1, 4)


def uncovered_squares(squares, circles):
    """Squares not wholly inside any one circle (all four corners within its radius)."""
    circles = np.asarray(circles).reshape(-1, 3)
    bad = []
    for x0, y0, x1, y1 in squares:
        corners = np.array([(x0, y0), (x0, y1), (x1, y0), (x1, y1)])
        d = np.hypot(corners[:, None, 0] - circles[None, :, 0], corners[:, None, 1] - circles[None, :, 1])
        if not (d <= circles[None, :, 2] + SLACK).all(axis=0).any():
            bad.append((x0, y0, x1, y1))
    return bad


def blocked_distance(points, occupied, resolution, origin):
    """Distance (metres) from each point to the blocked region: the occupied cells and
    everything outside the grid's extent."""
    occ = np.asarray(occupied, dtype=bool)
    h, w = occ.shape
    ox, oy = origin
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    x, y = pts[:, 0], pts[:, 1]
    to_edge = np.minimum.reduce([x - ox, ox + w * resolution - x, y - oy, oy + h * resolution - y])
    dist = np.maximum(to_edge, 0.0)
    rows, cols = np.nonzero(boundary_like(occ))
    if rows.size:
        x0 = ox + cols * resolution
        y0 = oy + (h - 1 - rows) * resolution
        dx = np.maximum(np.maximum(x0[None, :] - x[:, None], x[:, None] - x0[None, :] - resolution), 0.0)
        dy = np.maximum(np.maximum(y0[None, :] - y[:, None], y[:, None] - y0[None, :] - resolution), 0.0)
        dist = np.minimum(dist, np.hypot(dx, dy).min(axis=1))
    col = np.floor((x - ox) / resolution).astype(int)
    row = h - 1 - np.floor((y - oy) / resolution).astype(int)
    inside = (col >= 0) & (col < w) & (row >= 0) & (row < h)
    in_occupied = np.zeros(len(pts), dtype=bool)
    in_occupied[inside] = occ[row[inside], col[inside]]
    dist[in_occupied] = 0.0
    return dist


def boundary_like(occ):
    """Occupied cells with a free 8-neighbour inside the grid, plus all occupied cells on the
    grid's edge: every nearest occupied point of a free point lies on one of them."""
    h, w = occ.shape
    free = np.pad(~occ, 1, constant_values=False)
    near = np.zeros_like(occ)
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            near |= free[1 + dr : 1 + dr + h, 1 + dc : 1 + dc + w]
    return occ & near


def circle_samples(circles, rings: int = 6, angles: int = 32):
    """Points on and inside each circle: its centre and `rings` concentric rings, the outer
    one the circle itself."""
    out = []
    theta = np.linspace(0.0, 2 * math.pi, angles, endpoint=False)
    for x, y, r in np.asarray(circles).reshape(-1, 3):
        out.append([(x, y)])
        for k in range(1, rings + 1):
            rho = r * k / rings
            out.append(np.column_stack([x + rho * np.cos(theta), y + rho * np.sin(theta)]))
    return np.concatenate(out) if out else np.zeros((0, 2))


def check_cover(occupied, resolution, origin, tolerance, circles):
    squares = squares_to_cover(occupied, resolution, origin)
    assert uncovered_squares(squares, circles) == []  # Safe and Closed
    if len(circles):
        worst = blocked_distance(circle_samples(circles), occupied, resolution, origin).max()
        assert worst <= tolerance + SLACK, f"a circle point lies {worst} m from the blocked region"  # Tight


# ---------------------------------------------------------------- generated grids


@st.composite
def grids(draw):
    h = draw(st.integers(1, 12))
    w = draw(st.integers(1, 12))
    kind = draw(st.sampled_from(["blobs", "walls", "cells", "edges", "empty", "full"]))
    occ = np.zeros((h, w), dtype=bool)
    if kind == "blobs":
        density = draw(st.floats(0.1, 0.7))
        seed = draw(st.integers(0, 2**31))
        occ = np.random.default_rng(seed).random((h, w)) < density
    elif kind == "walls":
        for _ in range(draw(st.integers(1, 3))):
            if draw(st.booleans()):
                r = draw(st.integers(0, h - 1))
                c0 = draw(st.integers(0, w - 1))
                occ[r, c0 : draw(st.integers(c0 + 1, w))] = True
            else:
                c = draw(st.integers(0, w - 1))
                r0 = draw(st.integers(0, h - 1))
                occ[r0 : draw(st.integers(r0 + 1, h)), c] = True
    elif kind == "cells":
        for _ in range(draw(st.integers(1, 4))):
            occ[draw(st.integers(0, h - 1)), draw(st.integers(0, w - 1))] = True
    elif kind == "edges":
        side = draw(st.sampled_from(["top", "bottom", "left", "right"]))
        depth = draw(st.integers(1, 2))
        {"top": occ[:depth], "bottom": occ[-depth:], "left": occ[:, :depth], "right": occ[:, -depth:]}[side][...] = True
    elif kind == "full":
        occ[:] = True
    return occ


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    grid=grids(),
    resolution=st.sampled_from([0.05, 0.1, 0.2]),
    tolerance=st.one_of(st.sampled_from([0.05, 0.1, 0.17]), st.floats(0.045, 0.3)),
    max_radius=st.sampled_from([0.25, 1.0]),
    origin=st.tuples(st.sampled_from([0.0, -1.3]), st.sampled_from([0.0, 2.7])),
)
def test_cover_is_safe_tight_and_closed(grid, resolution, tolerance, max_radius, origin):
    circles = cover_occupancy(grid, resolution, origin, tolerance=tolerance, max_radius=max_radius)
    assert circles.shape[1] == 3 and (circles[:, 2] > 0).all()
    assert (circles[:, 2] <= max_radius + SLACK).all()
    check_cover(grid, resolution, origin, tolerance, circles)


@settings(max_examples=40, deadline=None)
@given(grid=grids(), resolution=st.sampled_from([0.05, 0.2]))
def test_naive_cover_is_safe_and_has_one_circle_per_boundary_cell(grid, resolution):
    circles = naive_cover(grid, resolution, (0.0, 0.0))
    squares = squares_to_cover(grid, resolution, (0.0, 0.0))
    assert len(circles) == len(squares)
    assert uncovered_squares(squares, circles) == []


@settings(max_examples=60, deadline=None)
@given(
    shape=st.tuples(st.integers(1, 16), st.integers(1, 16)),
    density=st.floats(0.0, 0.3),
    seed=st.integers(0, 2**31),
    t_sq=st.sampled_from([0, 1, 2, 4, 4.5, 8, 30]),
)
def test_distance_transforms_match_brute_force(shape, density, seed, t_sq):
    mask = np.random.default_rng(seed).random(shape) < density
    ii, jj = np.mgrid[0 : shape[0], 0 : shape[1]]
    sites = np.argwhere(mask)
    if sites.size:
        brute = ((ii[..., None] - sites[:, 0]) ** 2 + (jj[..., None] - sites[:, 1]) ** 2).min(axis=-1)
        assert (edt_sq(mask) == brute).all()
        assert (within_sq(mask, t_sq) == (brute <= t_sq)).all()
    else:
        assert (edt_sq(mask) >= 2**40).all()
        assert not within_sq(mask, t_sq).any()


@settings(max_examples=60, deadline=None)
@given(grid=grids(), tolerance=st.floats(0.02, 0.3), by=st.sampled_from(["cells", "nodes"]))
@example(grid=np.zeros((1, 1), dtype=bool), tolerance=0.046875, by="nodes")  # needs the sqrt(1/2) term
def test_each_tight_radius_bound_is_tight_at_every_node(grid, tolerance, by):
    """The lemma under the cover: about every lattice node, the circle of the radius either
    bound gives (not only the radii the greedy uses) stays within tolerance. At one cell per
    cell (no subdivision), whatever the tolerance."""
    from planner.occupancy_cover import _radius_by_cells, _radius_by_nodes

    resolution = 0.1
    padded = np.pad(grid, 2, constant_values=True)  # as the cover pads: outside is blocked
    bound = {"cells": _radius_by_cells, "nodes": _radius_by_nodes}[by]
    r2 = bound(padded, tolerance / resolution).astype(np.float64)
    h = padded.shape[0]
    li, lj = np.nonzero((r2 > 0) & (r2 < 2**30))  # nodes with a circle, and a far point somewhere
    if li.size == 0:
        return
    x = lj / 2.0 * resolution
    y = (h - li / 2.0) * resolution
    r = np.sqrt(r2[li, lj]) / 2.0 * resolution
    worst = blocked_distance(circle_samples(np.column_stack([x, y, r]), rings=4, angles=24), padded, resolution, (0, 0))
    assert worst.max() <= tolerance + SLACK


# ---------------------------------------------------------------- worked examples


def test_a_single_cell_gets_its_circumscribed_circle():
    occ = np.zeros((9, 9), dtype=bool)
    occ[3, 5] = True  # the square [0.5, 0.6] x [0.5, 0.6] (row 3 of 9 from the top)
    circles = cover_occupancy(occ, 0.1, (0.0, 0.0))
    check_cover(occ, 0.1, (0.0, 0.0), 0.1, circles)
    inner = circles[(np.abs(circles[:, :2] - 0.45) < 0.45).all(axis=1)]  # the others close the ring
    assert len(inner) == 1 and inner[0].tolist() == pytest.approx([0.55, 0.55, 0.1 * math.sqrt(0.5)])


def test_an_empty_grid_is_closed_by_its_ring():
    occ = np.zeros((4, 6), dtype=bool)
    circles = cover_occupancy(occ, 0.1, (0.0, 0.0), max_radius=1.0)
    ring = squares_to_cover(occ, 0.1, (0.0, 0.0))
    assert len(ring) == 2 * 4 + 2 * 6  # the ring cells beside the grid's edge cells, no corners
    assert uncovered_squares(ring, circles) == []
    assert len(circles) < len(ring)
    # circles may reach outside the extent (blocked) but no farther than tolerance into the grid
    check_cover(occ, 0.1, (0.0, 0.0), 0.1, circles)


def test_a_full_grid_needs_no_circle():
    assert cover_occupancy(np.ones((3, 3), dtype=bool), 0.1).shape == (0, 3)


def _disk_grid(n: int, resolution: float, cx: float, cy: float, radius: float) -> np.ndarray:
    """An n x n grid (origin 0, 0) with the cells whose centre lies within `radius` of (cx, cy)."""
    centres = (np.arange(n) + 0.5) * resolution
    x = centres[None, :]
    y = (n - 1 - np.arange(n) + 0.5)[:, None] * resolution
    return (x - cx) ** 2 + (y - cy) ** 2 <= radius**2


@pytest.mark.parametrize("radius", [0.1, 0.2, 0.23, 0.5, 1.0])
def test_a_round_pillar_is_one_circle(radius):
    occ = _disk_grid(80, 0.05, 2.0, 2.01, radius)
    circles = cover_occupancy(occ, 0.05, (0.0, 0.0))
    inner = circles[np.hypot(circles[:, 0] - 2.0, circles[:, 1] - 2.01) < radius + 0.2]
    assert len(inner) == 1  # the others close the ring round the 4 m map, outside it
    x, y, r = inner[0]
    assert math.hypot(x - 2.0, y - 2.01) <= 0.05
    assert radius < r <= radius + 0.1
    check_cover(occ, 0.05, (0.0, 0.0), 0.10, circles)


def test_a_thin_wall_is_a_chain_and_tolerance_buys_fewer_circles():
    occ = np.zeros((20, 60), dtype=bool)
    occ[10, 5:55] = True  # 2.5 m long, one 0.05 m cell thick
    counts = {}
    for tolerance in (0.05, 0.1, 0.2):
        circles = cover_occupancy(occ, 0.05, (0.0, 0.0), tolerance=tolerance)
        check_cover(occ, 0.05, (0.0, 0.0), tolerance, circles)
        counts[tolerance] = len(circles)
    assert counts[0.05] > counts[0.1] > counts[0.2] >= 2
    assert counts[0.1] < 50 // 2  # far fewer than one circle per wall cell


def test_a_thick_block_is_covered_by_few_large_circles():
    occ = np.zeros((60, 60), dtype=bool)
    occ[10:50, 10:50] = True  # a 2 m square
    circles = cover_occupancy(occ, 0.05, (0.0, 0.0), max_radius=2.0)
    check_cover(occ, 0.05, (0.0, 0.0), 0.10, circles)
    assert len(circles) <= 40  # 156 boundary cells
    assert circles[:, 2].max() > 0.5


def test_subdivision_is_odd_and_enough():
    assert subdivision(0.05, 0.10) == 1
    assert subdivision(0.10, 0.10) == 1
    assert subdivision(0.20, 0.10) == 3
    assert subdivision(0.20, 0.05) == 9  # s = 5 and 7 leave the second row of sub-cells too far
    assert layers(1) == 1 and layers(3) == 1 and layers(5) == 2 and layers(9) == 2 and layers(11) == 3
    with pytest.raises(ValueError, match="too small"):
        subdivision(0.1, 0.02)


def test_bad_arguments_are_value_errors():
    occ = np.zeros((3, 3), dtype=bool)
    for kwargs in ({"resolution": 0.0}, {"resolution": 0.1, "tolerance": 0.0}, {"resolution": 0.1, "max_radius": -1}):
        with pytest.raises(ValueError):
            cover_occupancy(occ, **kwargs)
    with pytest.raises(ValueError):
        cover_occupancy(np.zeros(3, dtype=bool), 0.1)


def test_covered_free_area_of_a_known_overlap():
    occ = np.zeros((10, 10), dtype=bool)
    occ[4:6, 4:6] = True  # a 0.2 m square in the middle of a 1 m map
    # one disk centred in the square, radius 0.2: pi * 0.04 minus the square's 0.04 m^2
    area = covered_free_area([[0.5, 0.5, 0.2]], occ, 0.1, (0.0, 0.0), samples=40)
    assert area == pytest.approx(math.pi * 0.04 - 0.04, rel=0.02)
    assert covered_free_area(np.zeros((0, 3)), occ, 0.1) == 0.0


# ---------------------------------------------------------------- the real map


def test_tb3_sandbox_pillars_are_one_circle_each_and_the_cover_is_safe_and_tight():
    from archie_sim.scenario.ros_map import load_ros_map

    m = load_ros_map(DATA / "tb3_sandbox.yaml")
    occ = m.occupied()
    circles = cover_occupancy(occ, m.resolution, m.origin)
    check_cover(occ, m.resolution, m.origin, 0.10, circles)
    # the nine pillars stand on a 3 x 3 grid about 1.1 m apart around (0, 0)
    for px in (-1.1, 0.0, 1.1):
        for py in (-1.1, 0.0, 1.1):
            near = np.hypot(circles[:, 0] - px, circles[:, 1] - py) < 0.4
            assert near.sum() == 1, (px, py, circles[near])
            assert 0.15 < circles[near][0, 2] < 0.35
    assert len(circles) < len(naive_cover(occ, m.resolution, m.origin)) / 10
