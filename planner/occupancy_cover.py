"""The seed's circle model of an occupancy map: cover the occupied cells with few circles.

The seed approximates real obstacles by circles "according to the dimension of the obstacle"
(walls as chains of intersecting circles). `cover_occupancy` does this for a grid of cells
with two guarantees:

- *Safe*: every boundary cell (an occupied cell with a free 4-neighbour) lies wholly inside
  one circle, so inside the union of the circles.
- *Tight*: no point of any circle is farther than `tolerance` from the blocked region.
- *Closed*: the ring of cells just outside the grid counts as occupied, so the ring cells
  that touch a free edge cell are boundary cells and are covered too.

The *blocked region* is the union of the occupied cells and everything outside the grid's
extent (a map blocks everything outside its image). Conventions: the grid is ``(H, W)``,
row 0 at the top; cell (row, col) is the square [ox + col*res, ox + (col+1)*res] x
[oy + (H-1-row)*res, oy + (H-row)*res] in metres, with ``origin = (ox, oy)``.

Candidate centres are the nodes of the lattice of half cells (cell centres, edge midpoints
and corners). About each node two lower bounds on the largest Tight radius are computed, and
the larger is used:

- *by cells*: a free cell whose centre lies farther than `tolerance` from every occupied
  cell centre is *far*. The largest distance from a cell's points to an occupied cell is
  reached at a corner and equals the distance between the two centres, so every point of a
  cell that is not far lies within `tolerance` of the blocked region, and a circle that meets
  no far square is Tight. Its radius bound is the exact distance from the node to the union
  of far squares (the nearest point of a square to a node is a node).
- *by nodes*: every point lies within sqrt(1/2) half cells of a node, and the distance to the
  blocked region is 1-Lipschitz; so a circle is Tight if no node within its radius plus
  sqrt(1/2) lies farther than `tolerance` minus sqrt(1/2) from the blocked region (exact at
  the nodes, for the same reason).

Both are exact Euclidean distance transforms on the lattice, compared in integers. The cover
is then greedy: take the first uncovered boundary cell in row-major order; among the nodes
whose largest Tight circle holds it (all four corners), choose the one that holds most
uncovered boundary cells, give it the smallest radius that holds them; repeat; then drop
circles whose cells are all held by others and shrink each circle to the cells it holds
first. Where the tolerance is too small for one cell's circumscribed circle to be Tight by
cells, the grid is first cut into ``s x s`` sub-cells (s odd, `subdivision`), which changes
nothing above but the lattice.
"""

from __future__ import annotations

import math

import numpy as np

DEFAULT_TOLERANCE = 0.10
DEFAULT_MAX_RADIUS = 2.0
MAX_FINE_CELLS = 40_000_000
_BIG = 1 << 20  # "no site": larger than any lattice index


def edt_sq(mask: np.ndarray, chunk: int = 1024) -> np.ndarray:
    """Exact squared Euclidean distance (index units) from each element of the 2-D boolean
    `mask` to the nearest True element (int64). Where the mask has no True element the result
    is at least ``2**40``. Separable algorithm of Felzenszwalb and Huttenlocher: a 1-D pass
    down the columns, then the lower envelope of parabolas along the rows, vectorised over
    rows."""
    mask = np.asarray(mask, dtype=bool)
    h, w = mask.shape
    f_all = np.empty((h, w), dtype=np.float64)
    idx = np.arange(h, dtype=np.int64)[:, None]
    for c0 in range(0, w, chunk):
        m = mask[:, c0 : c0 + chunk]
        last = np.where(m, idx, -_BIG)
        np.maximum.accumulate(last, axis=0, out=last)
        nxt = np.where(m, idx, _BIG + h)
        nxt = np.minimum.accumulate(nxt[::-1], axis=0)[::-1]
        f_all[:, c0 : c0 + chunk] = np.minimum(idx - last, nxt - idx).astype(np.float64) ** 2
    out = np.empty((h, w), dtype=np.int64)
    xs = np.arange(w)
    for start in range(0, h, chunk):
        out[start : start + chunk] = _envelope(f_all[start : start + chunk], xs)
    return out


def within_sq(mask: np.ndarray, t_sq: float) -> np.ndarray:
    """Boolean: elements whose squared Euclidean distance (index units) to the nearest True
    element of `mask` is at most `t_sq`. Exact; cheap when `t_sq` is small."""
    mask = np.asarray(mask, dtype=bool)
    h, w = mask.shape
    idx = np.arange(w, dtype=np.int64)[None, :]
    last = np.where(mask, idx, -_BIG)
    np.maximum.accumulate(last, axis=1, out=last)
    nxt = np.where(mask, idx, _BIG + w)
    nxt = np.minimum.accumulate(nxt[:, ::-1], axis=1)[:, ::-1]
    row_sq = np.minimum(idx - last, nxt - idx) ** 2  # along the row, to the nearest True
    del last, nxt
    reach = math.isqrt(math.floor(t_sq))
    out = row_sq <= t_sq
    for dy in range(1, min(reach, h - 1) + 1):
        lim = t_sq - dy * dy
        out[dy:] |= row_sq[:-dy] <= lim
        out[:-dy] |= row_sq[dy:] <= lim
    return out


def _envelope(f: np.ndarray, xs: np.ndarray) -> np.ndarray:
    """``min_q f[:, q] + (x - q)**2`` for each x in `xs` (increasing), each row of `f` on its
    own: the lower envelope of parabolas, vectorised over rows."""
    n_rows, n = f.shape
    if n_rows == 0:
        return np.zeros((0, xs.size), dtype=np.int64)
    rows = np.arange(n_rows)
    v = np.zeros((n_rows, n), dtype=np.int64)
    z = np.empty((n_rows, n + 1), dtype=np.float64)
    z[:, 0] = -np.inf
    z[:, 1] = np.inf
    k = np.zeros(n_rows, dtype=np.int64)
    for q in range(1, n):
        fq = f[:, q] + q * q
        active = rows
        kk = k
        while True:
            vk = v[active, kk]
            s = (fq[active] - (f[active, vk] + vk * vk)) / (2.0 * (q - vk))
            pop = s <= z[active, kk]
            if not pop.any():
                break
            keep = ~pop
            # rows that stop popping are placed now; the others pop one and retry
            ra, ka, sa = active[keep], kk[keep] + 1, s[keep]
            v[ra, ka] = q
            z[ra, ka] = sa
            z[ra, ka + 1] = np.inf
            k[ra] = ka
            active, kk = active[pop], kk[pop] - 1
        ka = kk + 1
        v[active, ka] = q
        z[active, ka] = s
        z[active, ka + 1] = np.inf
        k[active] = ka
    out = np.empty((n_rows, xs.size), dtype=np.float64)
    k = np.zeros(n_rows, dtype=np.int64)
    for i, x in enumerate(xs):
        while True:
            step = z[rows, k + 1] < x
            if not step.any():
                break
            k[step] += 1
        vk = v[rows, k]
        out[:, i] = (x - vk) ** 2 + f[rows, vk]
    return np.rint(np.minimum(out, 2.0**62)).astype(np.int64)


def boundary_cells(occupied: np.ndarray) -> np.ndarray:
    """Boolean mask of the occupied cells with a free 4-neighbour (cells outside the grid
    count as occupied)."""
    occ = np.asarray(occupied, dtype=bool)
    free = np.pad(~occ, 1, constant_values=False)
    touches = free[:-2, 1:-1] | free[2:, 1:-1] | free[1:-1, :-2] | free[1:-1, 2:]
    return occ & touches


def closed_grid(occupied: np.ndarray, pad: int = 1) -> np.ndarray:
    """The grid with `pad` rings of occupied cells around it (the Closed rule)."""
    return np.pad(np.asarray(occupied, dtype=bool), pad, constant_values=True)


_BULGE = (math.sqrt(2.0) - 1.0) / 2.0  # how far a square's circumscribed circle bulges past an edge, in sides


def layers(s: int) -> int:
    """How many rows of sub-cells beyond a cell's edge its circumscribed circle enters, with
    the cell cut into s x s sub-cells."""
    return math.floor(_BULGE * s) + 1


def subdivision(resolution: float, tolerance: float, limit: int = 51) -> int:
    """The odd number s of sub-cells per cell side the cover works with: the smallest odd s
    for which a boundary cell's circumscribed circle is Tight by sub-cells, that is
    ``tolerance * s >= layers(s) * resolution``. ValueError when none up to `limit` is (the
    tolerance must exceed (sqrt(2) - 1) / 2 = 0.207 cells: no circle holding a cell is
    tighter)."""
    for s in range(1, limit + 1, 2):
        if tolerance * s >= layers(s) * resolution * (1 - 1e-12):
            return s
    raise ValueError(
        f"tolerance {tolerance} m is too small for cells of {resolution} m: the circle round a cell "
        f"bulges {_BULGE * resolution:.4g} m past its edges"
    )


def cover_occupancy(
    occupied,
    resolution: float,
    origin=(0.0, 0.0),
    tolerance: float = DEFAULT_TOLERANCE,
    max_radius: float = DEFAULT_MAX_RADIUS,
) -> np.ndarray:
    """Circles ``(N, 3)`` of ``[x, y, r]`` (metres) covering the boolean ``(H, W)`` grid
    `occupied` (row 0 at the top) whose cells have side `resolution` (metres) and whose
    lower-left corner is `origin`: Safe, Tight within `tolerance` (metres) and Closed as the
    module says, with radii at most `max_radius` (metres; a larger bound gives fewer, larger
    circles where obstacles are large). Deterministic."""
    occ = np.asarray(occupied, dtype=bool)
    if occ.ndim != 2:
        raise ValueError(f"occupied must be a 2-D array, got shape {occ.shape}")
    if not (resolution > 0 and math.isfinite(resolution)):
        raise ValueError(f"resolution must be a positive number of metres, got {resolution!r}")
    if not (tolerance > 0 and math.isfinite(tolerance)):
        raise ValueError(f"tolerance must be a positive number of metres, got {tolerance!r}")
    if not (max_radius > 0 and math.isfinite(max_radius)):
        raise ValueError(f"max_radius must be a positive number of metres, got {max_radius!r}")
    ox, oy = (float(v) for v in origin)
    height, width = occ.shape
    s = subdivision(resolution, tolerance)
    h = resolution / s  # side of a sub-cell
    pad = math.ceil((max_radius + tolerance) / resolution) + 2
    fine_cells = (height + 2 * pad) * (width + 2 * pad) * s * s
    if fine_cells > MAX_FINE_CELLS:
        raise ValueError(
            f"tolerance {tolerance} m is too small for a {height} x {width} grid at {resolution} m "
            f"({s} x {s} sub-cells per cell would be needed)"
        )
    grid = closed_grid(occ, pad)
    bnd = boundary_cells(grid)
    if not bnd.any():
        return np.zeros((0, 3))
    fine = np.repeat(np.repeat(grid, s, axis=0), s, axis=1) if s > 1 else grid
    cap_sq = math.floor((2.0 * max_radius / h) ** 2)
    r2 = np.maximum(_radius_by_cells(fine, tolerance / h), _radius_by_nodes(fine, tolerance / h))
    del fine
    np.minimum(r2, cap_sq, out=r2)
    chosen = _greedy(bnd, r2, s, cap_sq)
    chosen = _prune(bnd, chosen, s)
    circles = np.empty((len(chosen), 3))
    for n, (li, lj, rr) in enumerate(chosen):
        u = li / (2.0 * s) - pad  # row coordinate from the top of the unpadded grid, in cells
        v = lj / (2.0 * s) - pad
        circles[n] = (ox + v * resolution, oy + (height - u) * resolution, math.sqrt(rr) * h / 2.0)
    return circles


def _radius_by_cells(fine: np.ndarray, t: float) -> np.ndarray:
    """Squared Tight radius (half sub-cell units, int32, floored) about every lattice node,
    by whole cells: a free cell whose centre lies farther than `t` (sub-cells) from every
    occupied centre is far (its farthest point may be), and the radius is the distance to
    the nearest far square."""
    far = ~fine & ~within_sq(fine, t * t * (1 + 1e-12))
    shape = (2 * fine.shape[0] + 1, 2 * fine.shape[1] + 1)
    if not far.any():
        return np.full(shape, np.iinfo(np.int32).max, dtype=np.int32)
    return np.minimum(edt_sq(lattice_of(far)), np.iinfo(np.int32).max).astype(np.int32)


_SQRT_HALF = math.sqrt(0.5)


def _radius_by_nodes(fine: np.ndarray, t: float) -> np.ndarray:
    """Squared Tight radius (half sub-cell units, int32, floored) about every lattice node,
    by nodes: every point lies within sqrt(1/2) of a node and the distance to the occupied
    squares is 1-Lipschitz, so a circle is Tight if no node within its radius + sqrt(1/2)
    lies farther than ``t - sqrt(1/2)`` from them (nodes' distances are exact: the nearest
    point of a square to a node is a node)."""
    lattice = lattice_of(fine)
    lim = 2.0 * t - _SQRT_HALF
    if lim <= 0:
        return np.zeros(lattice.shape, dtype=np.int32)
    bad = ~within_sq(lattice, lim * lim * (1 - 1e-12))
    del lattice
    if not bad.any():
        return np.full(bad.shape, np.iinfo(np.int32).max, dtype=np.int32)
    dist = np.sqrt(edt_sq(bad).astype(np.float64)) - _SQRT_HALF
    np.maximum(dist, 0.0, out=dist)
    r2 = np.floor(np.minimum(dist * dist * (1 - 1e-12), np.iinfo(np.int32).max))
    return r2.astype(np.int32)


def lattice_of(cells: np.ndarray) -> np.ndarray:
    """The half-cell lattice ``(2H+1, 2W+1)``: True at every node (centre, edge midpoint or
    corner) of a True cell's closed square."""
    h, w = cells.shape
    lat = np.zeros((2 * h + 1, 2 * w + 1), dtype=bool)
    lat[1::2, 1::2] = cells
    rows = np.zeros((h + 1, w), dtype=bool)  # nodes on horizontal edges (even row, odd col)
    rows[:-1] |= cells
    rows[1:] |= cells
    lat[0::2, 1::2] = rows
    cols = np.zeros((h, w + 1), dtype=bool)  # nodes on vertical edges (odd row, even col)
    cols[:, :-1] |= cells
    cols[:, 1:] |= cells
    lat[1::2, 0::2] = cols
    corners = np.zeros((h + 1, w + 1), dtype=bool)
    corners[:-1, :-1] |= cells
    corners[:-1, 1:] |= cells
    corners[1:, :-1] |= cells
    corners[1:, 1:] |= cells
    lat[0::2, 0::2] = corners
    return lat


def _far_corner_sq(li, lj, bi, bj, s: int):
    """Squared distance (half sub-cell units) from lattice nodes (li, lj) to the farthest
    corner of cells (bi, bj); broadcasts."""
    top = 2 * s * bi
    left = 2 * s * bj
    dy = np.maximum(np.abs(li - top), np.abs(li - top - 2 * s))
    dx = np.maximum(np.abs(lj - left), np.abs(lj - left - 2 * s))
    return dy * dy + dx * dx


_MAX_CANDIDATES = 1500


def _best(li, lj, lr, ui, uj, s: int):
    """Among candidate nodes (li, lj) with squared radii lr, the one holding most of the cells
    (ui, uj), then the one needing the smallest radius: (index, held mask, needed r^2)."""
    d = _far_corner_sq(li[:, None], lj[:, None], ui[None, :], uj[None, :], s)
    held = d <= lr[:, None]
    gain = held.sum(axis=1)
    need = np.where(held, d, 0).max(axis=1)
    best = int(np.lexsort((lj, li, need, -gain))[0])
    return best, held[best], int(need[best])


def _greedy(bnd: np.ndarray, r2: np.ndarray, s: int, cap_sq: int) -> list[tuple[int, int, int]]:
    """Greedy cover of the boundary cells: ``[(li, lj, radius_sq)]`` in lattice nodes and
    squared half sub-cell units."""
    lh, lw = r2.shape
    reach = math.isqrt(cap_sq) + 1  # lattice units from a cell's corner to a candidate
    span = reach // s + 2  # cells around b whose squares a candidate can hold
    uncovered = bnd.copy()
    chosen: list[tuple[int, int, int]] = []
    for bi, bj in np.argwhere(bnd):
        if not uncovered[bi, bj]:
            continue
        i0, i1 = max(2 * s * bi - reach, 0), min(2 * s * (bi + 1) + reach + 1, lh)
        j0, j1 = max(2 * s * bj - reach, 0), min(2 * s * (bj + 1) + reach + 1, lw)
        li, lj = np.mgrid[i0:i1, j0:j1]
        li, lj = li.ravel(), lj.ravel()
        lr = r2[i0:i1, j0:j1].ravel().astype(np.int64)
        ok = _far_corner_sq(li, lj, bi, bj, s) <= lr
        li, lj, lr = li[ok], lj[ok], lr[ok]
        if li.size == 0:
            raise AssertionError(f"boundary cell {bi, bj} cannot be covered: this is a bug")
        a0, a1 = max(bi - span, 0), min(bi + span + 1, bnd.shape[0])
        b0, b1 = max(bj - span, 0), min(bj + span + 1, bnd.shape[1])
        ui, uj = np.nonzero(uncovered[a0:a1, b0:b1])
        ui, uj = ui + a0, uj + b0
        stride = 1
        while li.size > _MAX_CANDIDATES * stride * stride:
            stride *= 2
        if stride > 1:  # coarse pass on every stride-th node, then all nodes near the best
            coarse = np.nonzero((li % stride == 0) & (lj % stride == 0))[0]
            if coarse.size:
                k, _, _ = _best(li[coarse], lj[coarse], lr[coarse], ui, uj, s)
                near = np.nonzero((np.abs(li - li[coarse[k]]) < stride) & (np.abs(lj - lj[coarse[k]]) < stride))[0]
                li, lj, lr = li[near], lj[near], lr[near]
        k, held, need = _best(li, lj, lr, ui, uj, s)
        uncovered[ui[held], uj[held]] = False
        chosen.append((int(li[k]), int(lj[k]), need))
    return chosen


def _prune(bnd: np.ndarray, chosen, s: int) -> list[tuple[int, int, int]]:
    """Drop circles whose boundary cells are all held by other circles (smallest first), then
    shrink each circle to the cells assigned to it (each cell to the first circle holding it)."""
    held = []
    count = np.zeros(bnd.shape, dtype=np.int32)
    for li, lj, rr in chosen:
        reach = (math.isqrt(rr) + 1) // (2 * s) + 2
        ci, cj = li // (2 * s), lj // (2 * s)
        a0, a1 = max(ci - reach, 0), min(ci + reach + 1, bnd.shape[0])
        b0, b1 = max(cj - reach, 0), min(cj + reach + 1, bnd.shape[1])
        ui, uj = np.nonzero(bnd[a0:a1, b0:b1])
        ui, uj = ui + a0, uj + b0
        d = _far_corner_sq(li, lj, ui, uj, s)
        inside = d <= rr
        held.append((ui[inside], uj[inside], d[inside]))
        count[ui[inside], uj[inside]] += 1
    alive = [True] * len(chosen)
    for n in sorted(range(len(chosen)), key=lambda n: (chosen[n][2], n)):
        ui, uj, _ = held[n]
        if (count[ui, uj] >= 2).all():
            alive[n] = False
            count[ui, uj] -= 1
    owner = np.full(bnd.shape, -1, dtype=np.int64)
    for n in range(len(chosen) - 1, -1, -1):
        if alive[n]:
            ui, uj, _ = held[n]
            owner[ui, uj] = n
    out = []
    for n, (li, lj, _) in enumerate(chosen):
        if not alive[n]:
            continue
        ui, uj, d = held[n]
        mine = owner[ui, uj] == n
        if mine.any():
            out.append((li, lj, int(d[mine].max())))
    return out


def naive_cover(occupied, resolution: float, origin=(0.0, 0.0)) -> np.ndarray:
    """The naive model: one circumscribed circle per boundary cell of the closed grid
    ``(N, 3)``, metres."""
    occ = np.asarray(occupied, dtype=bool)
    height = occ.shape[0]
    bnd = boundary_cells(closed_grid(occ, 1))
    rows, cols = np.nonzero(bnd)
    ox, oy = (float(v) for v in origin)
    x = ox + (cols - 1 + 0.5) * resolution
    y = oy + (height - (rows - 1 + 0.5)) * resolution
    return np.column_stack([x, y, np.full(x.shape, resolution * math.sqrt(0.5))])


def covered_free_area(circles, occupied, resolution: float, origin=(0.0, 0.0), samples: int = 4) -> float:
    """Area (m^2) of the free cells that lies inside the union of `circles` ``(N, 3)``,
    estimated on ``samples x samples`` points per cell."""
    occ = np.asarray(occupied, dtype=bool)
    height, width = occ.shape
    ox, oy = (float(v) for v in origin)
    k = int(samples)
    hit = np.zeros((height * k, width * k), dtype=bool)
    step = resolution / k
    for x, y, r in np.asarray(circles, dtype=float).reshape(-1, 3):
        # sample point (a, b) of the fine grid: x = ox + (b + 0.5) * step, y = oy + (H*k - a - 0.5) * step
        b0 = max(math.floor((x - r - ox) / step), 0)
        b1 = min(math.ceil((x + r - ox) / step) + 1, width * k)
        a0 = max(math.floor(height * k - (y + r - oy) / step) - 1, 0)
        a1 = min(math.ceil(height * k - (y - r - oy) / step) + 1, height * k)
        if b0 >= b1 or a0 >= a1:
            continue
        px = ox + (np.arange(b0, b1) + 0.5) * step
        py = oy + (height * k - np.arange(a0, a1) - 0.5) * step
        hit[a0:a1, b0:b1] |= (py[:, None] - y) ** 2 + (px[None, :] - x) ** 2 <= r * r
    free = np.repeat(np.repeat(~occ, k, axis=0), k, axis=1)
    return float((hit & free).sum()) * step * step
