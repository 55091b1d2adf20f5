"""The online circle mapper: pillars merge across scans, walls become covering chains."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from planner.online_mapper import CHAIN, PILLAR, MapperConfig, OnlineMapper, fit_circle, map_error

RAYS = 360
ANGLES0 = 2.0 * math.pi * np.arange(RAYS) / RAYS


def circle_scan(x, y, yaw, cx, cy, r, noise, rng, max_range=4.0):
    """Ranges from (x, y) to the circle, with Gaussian noise: the sensor's model, analytically."""
    angles = yaw + ANGLES0
    ux, uy = np.cos(angles), np.sin(angles)
    px, py = cx - x, cy - y
    along = px * ux + py * uy
    across2 = px * px + py * py - along * along
    hit = (along > 0) & (across2 < r * r)
    ranges = np.full(RAYS, np.inf)
    ranges[hit] = along[hit] - np.sqrt(r * r - across2[hit])
    ranges[ranges > max_range] = np.inf
    fin = np.isfinite(ranges)
    ranges[fin] += rng.normal(0.0, noise, fin.sum())
    return angles, ranges


def wall_scan(x, y, yaw, y_wall, x0, x1, noise, rng, max_range=4.0):
    """Ranges from (x, y) (below the wall) to the segment y = y_wall, x0 <= x <= x1."""
    angles = yaw + ANGLES0
    s = np.sin(angles)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(s > 1e-9, (y_wall - y) / s, np.inf)
    xh = x + t * np.cos(angles)
    ranges = np.where((xh >= x0) & (xh <= x1) & (t <= max_range), t, np.inf)
    fin = np.isfinite(ranges)
    ranges[fin] += rng.normal(0.0, noise, fin.sum())
    return angles, ranges


CELL_M = 0.05  # a ROS map's cell, as in tb3_sandbox


def corner_legs(heading, opening):
    """The two walls' inward normals (unit, into the room) of a corner at the origin whose room
    is the wedge of `opening` rad about the direction `heading` (rad): each wall's direction
    ``heading +- opening / 2`` turned a quarter turn towards `heading`."""
    return [
        np.array([math.cos(heading + s * (opening - math.pi) / 2), math.sin(heading + s * (opening - math.pi) / 2)])
        for s in (+1, -1)
    ]


def room_depth(points, heading, opening):
    """How far each ``(K, 2)`` point lies inside the corner's room (m; negative behind a wall):
    its distance to the nearer wall line, the wedge being convex."""
    return np.min([points @ n for n in corner_legs(heading, opening)], axis=0)


def corner_cells(heading, opening, thickness=3 * CELL_M, extent=2.5):
    """Boxes ``xmin, ymin, xmax, ymax`` of the occupied cells of a rasterised corner at the
    origin: a cell whose centre is outside the room, at most `thickness` from it and `extent`
    from the corner (a staircase where a wall does not run along the grid)."""
    n = int(extent / CELL_M) + 4
    g = (np.arange(-n, n) + 0.5) * CELL_M
    c = np.column_stack([a.ravel() for a in np.meshgrid(g, g)])
    depth = room_depth(c, heading, opening)
    behind_both = np.all([c @ nrm < 0 for nrm in corner_legs(heading, opening)], axis=0)
    outside = np.where(behind_both, np.hypot(c[:, 0], c[:, 1]), -depth)
    keep = (depth < 0) & (outside <= thickness) & (np.hypot(c[:, 0], c[:, 1]) <= extent)
    return np.column_stack([c[keep] - CELL_M / 2, c[keep] + CELL_M / 2])


def box_scan(x, y, yaw, boxes, noise, rng, max_range=4.0):
    """Ranges from (x, y) to the nearest of the axis-aligned `boxes` (slab method), with
    Gaussian noise, and the exact ranges."""
    angles = yaw + ANGLES0
    ux, uy = np.cos(angles)[:, None], np.sin(angles)[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        tx1, tx2 = (boxes[None, :, 0] - x) / ux, (boxes[None, :, 2] - x) / ux
        ty1, ty2 = (boxes[None, :, 1] - y) / uy, (boxes[None, :, 3] - y) / uy
    t_in = np.maximum(np.minimum(tx1, tx2), np.minimum(ty1, ty2))
    t_out = np.minimum(np.maximum(tx1, tx2), np.maximum(ty1, ty2))
    exact = np.where((t_out >= t_in) & (t_in > 0), t_in, np.inf).min(axis=1)
    exact[exact > max_range] = np.inf
    ranges = exact.copy()
    fin = np.isfinite(ranges)
    ranges[fin] += rng.normal(0.0, noise, fin.sum())
    return angles, ranges, exact


def test_fit_circle_is_exact_on_exact_points():
    a = np.linspace(0.3, 2.0, 12)
    pts = np.column_stack([1.5 + 0.7 * np.cos(a), -2.0 + 0.7 * np.sin(a)])
    cx, cy, r = fit_circle(pts)
    assert abs(cx - 1.5) < 1e-9 and abs(cy + 2.0) < 1e-9 and abs(r - 0.7) < 1e-9


@settings(max_examples=25, deadline=None)
@example(seed=76, cx=0.0, cy=0.0, r=0.203125)  # refits brought two pillars onto one circle
@given(
    seed=st.integers(0, 2**31 - 1),
    cx=st.floats(-3, 3),
    cy=st.floats(-3, 3),
    r=st.floats(0.2, 0.8),
)
def test_one_pillar_from_twenty_poses_stays_one_circle_within_2cm(seed, cx, cy, r):
    rng = np.random.default_rng(seed)
    mapper = OnlineMapper()
    for _ in range(20):
        bearing, distance = rng.uniform(0, 2 * math.pi), rng.uniform(r + 0.6, 3.5)
        x, y = cx + distance * math.cos(bearing), cy + distance * math.sin(bearing)
        angles, ranges = circle_scan(x, y, rng.uniform(-math.pi, math.pi), cx, cy, r, 0.01, rng)
        mapper.update((x, y), angles, ranges)
    circles = mapper.circles()
    assert len(circles) == 1 and mapper.kinds() == (PILLAR,)
    ((mx, my, mr),) = circles
    assert math.hypot(mx - cx, my - cy) <= 0.02
    assert abs(mr - r) <= 0.02


def test_a_pillar_seen_again_is_updated_not_added():
    rng = np.random.default_rng(0)
    mapper = OnlineMapper()
    first = mapper.update((0.0, 0.0), *circle_scan(0.0, 0.0, 0.0, 2.0, 0.0, 0.5, 0.01, rng))
    again = mapper.update((0.0, 0.5), *circle_scan(0.0, 0.5, 0.0, 2.0, 0.0, 0.5, 0.01, rng))
    assert (first.added, first.updated) == (1, 0)
    assert (again.added, again.updated) == (0, 1)
    assert len(mapper) == 1 and len(again.changed) == 1


def test_a_wall_becomes_a_chain_that_covers_it():
    rng = np.random.default_rng(1)
    mapper = OnlineMapper()
    for x in (-1.0, 0.0, 1.0):
        mapper.update((x, 0.0), *wall_scan(x, 0.0, 0.0, 1.5, -2.0, 2.0, 0.01, rng))
    kinds = mapper.kinds()
    assert len(kinds) >= 10 and set(kinds) == {CHAIN}
    circles = mapper.circles()
    # every point of the wall is inside a mapped circle, but within a ray spacing of its ends
    # (where the last ray that hit may fall short of the end)
    xs = np.linspace(-2.0, 2.0, 401)
    d = np.hypot(xs[:, None] - circles[None, :, 0], 1.5 - circles[None, :, 1]) - circles[None, :, 2]
    inner = np.abs(xs) <= 2.0 - 0.04
    assert d.min(axis=1)[inner].max() <= 0.0
    assert d.min(axis=1).max() <= 0.04
    # consecutive links overlap (sorted along the wall)
    c = circles[np.argsort(circles[:, 0])]
    gaps = np.hypot(np.diff(c[:, 0]), np.diff(c[:, 1])) - c[:-1, 2] - c[1:, 2]
    assert gaps.max() < 0.0
    # and no link is far from the wall
    assert np.all(np.abs(circles[:, 1] - 1.5) < 0.05) and circles[:, 2].max() < 0.2
    # a rescan from the same place adds nothing
    before = len(mapper)
    mapper.update((0.0, 0.0), *wall_scan(0.0, 0.0, 0.0, 1.5, -2.0, 2.0, 0.01, rng))
    assert len(mapper) == before


def test_two_touching_pillars_are_split_into_two_circles():
    rng = np.random.default_rng(2)
    angles, a = circle_scan(0.0, 0.0, 0.0, 2.5, -0.45, 0.5, 0.005, rng)
    _, b = circle_scan(0.0, 0.0, 0.0, 2.5, 0.45, 0.5, 0.005, rng)
    mapper = OnlineMapper()
    mapper.update((0.0, 0.0), angles, np.minimum(a, b))
    pillars = mapper.circles()[np.array(mapper.kinds()) == PILLAR]
    assert len(pillars) == 2
    centres = sorted(pillars[:, 1])
    assert abs(centres[0] + 0.45) < 0.05 and abs(centres[1] - 0.45) < 0.05


def test_map_error_counts_missed_and_uncovered():
    truth = [(0.0, 0.0, 0.5), (5.0, 0.0, 0.3)]
    err = map_error([(0.0, 0.0, 0.45)], truth)
    assert (err.circles, err.missed) == (1, 1)
    assert abs(err.uncovered_m - 0.05) < 1e-9
    assert map_error([], truth).missed == 2


def _drop_repeated_reference(xyr, kinds, tol):
    """The rule, written out: in order of age, a pillar that repeats an older kept pillar
    (centres and radii within `tol` together) is dropped; chain circles always stay."""
    keep = [True] * len(xyr)
    for j in range(len(xyr)):
        if kinds[j] != PILLAR:
            continue
        for i in range(j):
            if keep[i] and kinds[i] == PILLAR:
                (xi, yi, ri), (xj, yj, rj) = xyr[i], xyr[j]
                if math.hypot(xi - xj, yi - yj) + abs(ri - rj) <= tol:
                    keep[j] = False
                    break
    return keep


@settings(max_examples=150, deadline=None)
@given(
    st.lists(
        st.tuples(st.integers(0, 4), st.integers(0, 4), st.integers(0, 3), st.booleans(), st.floats(-0.03, 0.03)),
        min_size=2,
        max_size=40,
    )
)
def test_repeated_pillars_are_dropped_newest_first(items):
    """Circles on a coarse lattice jittered by up to 3 cm (so that many pairs repeat within the
    5 cm tolerance, in chains: a repeats b repeats c, a not c): the mapper keeps exactly what
    the rule keeps, in the order the circles were mapped."""
    mapper = OnlineMapper()
    tol = mapper.config.match_tol
    xyr = [(0.04 * x + j, 0.04 * y - j, 0.2 + 0.02 * r) for x, y, r, _, j in items]
    kinds = [PILLAR if pillar else CHAIN for *_, pillar, _ in items]
    mapper._xyr, mapper._kind = list(xyr), list(kinds)
    mapper._fit, mapper._id = [None] * len(xyr), list(range(len(xyr)))
    mapper._drop_repeated_pillars()
    keep = _drop_repeated_reference(xyr, kinds, tol)
    assert mapper._id == [i for i, kept in enumerate(keep) if kept]


@pytest.mark.parametrize(
    ("opening_deg", "heading_deg", "seed"),
    [(120, 62, 0), (120, 45, 1), (90, 0, 2)],  # a hexagon's corners (tb3_sandbox), a square room diagonal to the grid
)
def test_a_wall_corner_seen_from_inside_stays_covered_and_grows_no_circle_into_the_room(opening_deg, heading_deg, seed):
    """A robot walks up a rasterised corner's bisector and stands in front of it, scanning: a
    pillar fitted to one step of the staircase must not grow, scan after scan, into a circle
    fitting the concave corner from the room (the rays reaching the corner pass through it)."""
    rng = np.random.default_rng(seed)
    heading, opening = math.radians(heading_deg), math.radians(opening_deg)
    boxes = corner_cells(heading, opening)
    cfg = MapperConfig()
    mapper = OnlineMapper(cfg)
    u, v = np.array([math.cos(heading), math.sin(heading)]), np.array([-math.sin(heading), math.cos(heading)])
    walk = [d * u + 0.1 * math.sin(3.0 * d) * v for d in np.linspace(3.0, 0.5, 25)]
    hits = []
    for x, y in walk + [walk[-1]] * 50:
        angles, ranges, exact = box_scan(x, y, heading + math.pi, boxes, cfg.noise_m, rng)
        mapper.update((x, y), angles, ranges)
        ok = np.isfinite(exact)
        hits.append(np.column_stack([x + exact[ok] * np.cos(angles[ok]), y + exact[ok] * np.sin(angles[ok])]))
    hits = np.vstack(hits)
    circles = mapper.circles()
    # the corner's points stay covered: each within the pad of a circle (up to the noise)
    d = np.hypot(hits[:, None, 0] - circles[None, :, 0], hits[:, None, 1] - circles[None, :, 1]) - circles[None, :, 2]
    assert d.min(axis=1).max() <= cfg.pad + 3.0 * cfg.noise_m
    # and no circle reaches into the room farther than a chain link on a straight wall can:
    # half a chain step plus the pad, plus a cell of staircase
    a = 2.0 * math.pi * np.arange(72) / 72
    rim = circles[:, None, :2] + circles[:, None, 2:3] * np.stack([np.cos(a), np.sin(a)], axis=-1)[None]
    reach = room_depth(rim.reshape(-1, 2), heading, opening).reshape(len(circles), -1).max(axis=1)
    assert reach.max() <= cfg.chain_step_m / 2 + cfg.pad + CELL_M, (reach.max(), mapper.kinds()[int(np.argmax(reach))])
