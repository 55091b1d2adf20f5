"""An online circle map built from range scans: the seed's obstacle model, made from data.

Each scan (the sensor's position and its hit points in ray order, with their ranges) is cut
into *clusters*: runs of consecutive hits (neighbouring rays) whose points are at most a gap
apart (`MapperConfig.gap_m`, or three ray spacings at that range if wider). A cluster is
first matched against the *pillars* already mapped: points that lie on a pillar's circle
(within `match_m`) are added to that pillar's least-squares fit, which is solved again (an
algebraic, Kasa, circle fit over every point the pillar has ever received: a pillar seen
again is updated, never duplicated). A refit is kept only when no ray of the scan passes
through the new circle shrunk by the matching tolerance (`_seen_through`: free space the
sensor saw cannot be inside a pillar); otherwise the pillar keeps its circle and its fit,
and the points still count as its own (they lie on it). Without this rule a wall's corner
seen from inside, a staircase of occupied cells, captures a small pillar fitted to one of
its steps: the points of the wall within `match_m` of the circle pull it out towards the
sensor, the bigger circle reaches more of the wall, and scan after scan it grows into a
circle that fits the concave corner from the free side, far past the wall's data (the rays
that reach the corner pass through it). The cluster's other points are fitted with a new
circle; the fit is accepted as a pillar when it is convex towards the sensor, its RMS
residual is at most `fit_m`, its radius in [`min_r_m`, `max_r_m`] and its points span at
least `min_arc_rad` of it. A cluster that does not fit is split where it is concave (two
pillars side by side: a range profile with two valleys) and the parts tried again; what
still does not fit (a wall, a box) becomes a *chain* of overlapping circles along its
points (`chain_step_m` of points per circle, consecutive circles sharing an end point), as
in the seed's Figure 86, made only for points no mapped circle covers yet. A chain circle
whose centre a later pillar contains (an arc first seen too short to fit) is dropped.

Numpy only. Units: metres, radians (counter-clockwise).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import NamedTuple

import numpy as np


@dataclass(frozen=True)
class MapperConfig:
    """The mapper's thresholds (metres unless named ``_rad``).

    - `gap_m`: largest distance between consecutive hits of one cluster.
    - `noise_m`: the sensor's range noise; the tolerances below grow with it.
    - `match_m`: a point within this of a pillar's circle belongs to it (plus 3 x noise).
    - `fit_m`: largest RMS residual of an accepted circle fit (plus 1.5 x noise).
    - `min_points`: fewest points of a fit.
    - `min_r_m`, `max_r_m`: radii a pillar may have; `min_arc_rad`: the arc its points span.
    - `chain_step_m`: length of points one chain circle covers; `pad_m`: what every chain
      circle adds around its points (plus 3 x noise), also the tolerance of "covered".
    """

    gap_m: float = 0.15
    noise_m: float = 0.01
    match_m: float = 0.02
    fit_m: float = 0.01
    min_points: int = 5
    min_r_m: float = 0.03
    max_r_m: float = 1.5
    min_arc_rad: float = math.radians(100.0)
    chain_step_m: float = 0.2
    pad_m: float = 0.02

    def to_dict(self) -> dict:
        return asdict(self)

    @property
    def match_tol(self) -> float:
        return self.match_m + 3.0 * self.noise_m

    @property
    def fit_tol(self) -> float:
        return self.fit_m + 1.5 * self.noise_m

    @property
    def pad(self) -> float:
        return self.pad_m + 3.0 * self.noise_m


PILLAR = "pillar"
CHAIN = "chain"


@dataclass
class _Pillar:
    """A pillar's fit: sums over its points (relative to `ref`) of the Kasa normal equations."""

    ref: np.ndarray
    sums: np.ndarray = field(default_factory=lambda: np.zeros(9))  # n, x, y, xx, xy, yy, xz, yz, z

    def add(self, points: np.ndarray) -> None:
        p = points - self.ref
        x, y = p[:, 0], p[:, 1]
        terms = np.empty((8, len(p)))  # x, y, xx, xy, yy, xz, yz, z: each row summed alone
        terms[0], terms[1] = x, y
        np.multiply(x, x, out=terms[2])
        np.multiply(x, y, out=terms[3])
        np.multiply(y, y, out=terms[4])
        np.add(terms[2], terms[4], out=terms[7])
        np.multiply(x, terms[7], out=terms[5])
        np.multiply(y, terms[7], out=terms[6])
        self.sums[0] += len(p)
        self.sums[1:] += terms.sum(axis=1)

    def circle(self) -> tuple[float, float, float] | None:
        return _solve_kasa(self.sums, self.ref)


def _solve_kasa(sums: np.ndarray, ref: np.ndarray) -> tuple[float, float, float] | None:
    """The circle minimising sum (x^2 + y^2 + D x + E y + F)^2 (its normal equations, solved
    by Cramer's rule); None when degenerate."""
    n, sx, sy, sxx, sxy, syy, sxz, syz, sz = sums.tolist()
    # [[sxx, sxy, sx], [sxy, syy, sy], [sx, sy, n]] (D, E, F) = -(sxz, syz, sz)
    a, b, c, d, e, f, g, h, k = sxx, sxy, sx, sxy, syy, sy, sx, sy, n
    det = a * (e * k - f * h) - b * (d * k - f * g) + c * (d * h - e * g)
    scale = max(abs(a), abs(e), abs(k), 1e-300)
    if not math.isfinite(det) or abs(det) <= 1e-12 * scale**3:
        return None
    r1, r2, r3 = -sxz, -syz, -sz
    dd = (r1 * (e * k - f * h) - b * (r2 * k - f * r3) + c * (r2 * h - e * r3)) / det
    ee = (a * (r2 * k - f * r3) - r1 * (d * k - f * g) + c * (d * r3 - r2 * g)) / det
    ff = (a * (e * r3 - r2 * h) - b * (d * r3 - r2 * g) + r1 * (d * h - e * g)) / det
    cx, cy = -dd / 2.0, -ee / 2.0
    r2_ = cx * cx + cy * cy - ff
    if not (math.isfinite(r2_) and r2_ > 0):
        return None
    return float(cx + ref[0]), float(cy + ref[1]), math.sqrt(r2_)


def fit_circle(points: np.ndarray) -> tuple[float, float, float] | None:
    """Algebraic (Kasa) least-squares circle ``(cx, cy, r)`` through ``(K, 2)`` points; None
    for fewer than 3 points or collinear ones."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(points) < 3:
        return None
    pillar = _Pillar(points.mean(axis=0))
    pillar.add(points)
    return pillar.circle()


@dataclass(frozen=True, eq=False)
class MapUpdate:
    """What one scan changed: how many circles were `added`, how many pillars `updated`
    (refitted) and how many chain circles `dropped` (inside a new pillar), and the circles
    added or refitted, `changed` (``(K, 3)`` rows ``x, y, r``, as they are after the scan)."""

    added: int = 0
    updated: int = 0
    dropped: int = 0
    changed: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))

    @property
    def any(self) -> bool:
        return bool(self.added or self.updated or self.dropped)


class _Scan(NamedTuple):
    """One scan's hits: the sensor's `origin` ``(x, y)``, each hit ray's unit direction
    `dirs` ``(K, 2)`` and its range `ranges` ``(K,)`` (m)."""

    origin: tuple[float, float]
    dirs: np.ndarray
    ranges: np.ndarray


class OnlineMapper:
    """The map: circles ``(x, y, r)`` (physical radii, metres), each a pillar or a chain link."""

    def __init__(self, config: MapperConfig = MapperConfig()) -> None:
        self.config = config
        self._xyr: list[tuple[float, float, float]] = []
        self._kind: list[str] = []
        self._fit: list[_Pillar | None] = []
        self._id: list[int] = []  # a circle's identity (indices shift when chains are dropped)
        self._next_id = 0

    def __len__(self) -> int:
        return len(self._xyr)

    def circles(self) -> np.ndarray:
        """``(N, 3)`` rows ``x, y, r`` (a copy)."""
        return np.array(self._xyr, dtype=float).reshape(-1, 3)

    def kinds(self) -> tuple[str, ...]:
        return tuple(self._kind)

    # ------------------------------------------------------------------ one scan

    def update(self, origin, angles, ranges) -> MapUpdate:
        """Add one scan: the sensor at `origin` ``(x, y)``, rays at `angles` (rad, ray order,
        evenly spaced over a turn) with `ranges` (m; ``inf`` or NaN where nothing was hit)."""
        cfg = self.config
        angles = np.asarray(angles, dtype=float).reshape(-1)
        ranges = np.asarray(ranges, dtype=float).reshape(-1)
        ox, oy = float(origin[0]), float(origin[1])
        n_rays = len(angles)
        ok = np.isfinite(ranges)
        if not ok.any():
            return MapUpdate()
        idx = np.flatnonzero(ok)
        r = ranges[idx]
        pts = np.column_stack([ox + r * np.cos(angles[idx]), oy + r * np.sin(angles[idx])])
        step = 2.0 * math.pi / max(n_rays, 1)
        scan = _Scan((ox, oy), (pts - (ox, oy)) / r[:, None], r)
        added: set[int] = set()
        updated: set[int] = set()
        dropped = 0
        clusters = _clusters(idx, pts, r, n_rays, step, cfg.gap_m)
        # Largest first: a stray hit split off a pillar's arc then finds the pillar mapped.
        for members in sorted(clusters, key=len, reverse=True):
            c_pts, c_r = pts[members], r[members]
            explained = self._feed_pillars(c_pts, scan, updated)
            rest = ~explained
            if not rest.any():
                continue
            for run in _runs(rest):
                dropped += self._new_geometry(c_pts[run], c_r[run], scan, added)
        self._drop_repeated_pillars()
        updated -= added
        changed = [xyr for xyr, i in zip(self._xyr, self._id) if i in added or i in updated]
        return MapUpdate(
            added=sum(1 for i in self._id if i in added),
            updated=sum(1 for i in self._id if i in updated),
            dropped=dropped,
            changed=np.array(changed, dtype=float).reshape(-1, 3),
        )

    def _feed_pillars(self, pts: np.ndarray, scan: _Scan, updated: set[int]) -> np.ndarray:
        """Add to each pillar the points (hits of `scan`) on its circle; the mask of points so
        explained."""
        explained = np.zeros(len(pts), dtype=bool)
        if not self._xyr:
            return explained
        tol = self.config.match_tol
        # Only pillars whose circle comes within reach of the cluster's bounding circle.
        xyr = self.circles()
        mid = (pts.min(axis=0) + pts.max(axis=0)) / 2.0
        spread = float(np.max(np.hypot(pts[:, 0] - mid[0], pts[:, 1] - mid[1])))
        reach = np.hypot(xyr[:, 0] - mid[0], xyr[:, 1] - mid[1]) - xyr[:, 2]
        near = np.flatnonzero(np.abs(reach) <= spread + tol)
        pillars = [i for i in near.tolist() if self._kind[i] == PILLAR]
        if not pillars:
            return explained
        # every point against every near pillar at once (a refit changes only its own circle)
        circles = xyr[pillars]
        d = np.hypot(pts[:, 0, None] - circles[None, :, 0], pts[:, 1, None] - circles[None, :, 1]) - circles[None, :, 2]
        on = np.abs(d) <= tol
        explained = on.any(axis=1)
        for column in np.flatnonzero(on.sum(axis=0) >= 3).tolist():  # fewer: its points, no refit
            self._refit(pillars[column], pts[on[:, column]], scan, updated)
        return explained

    def _covered(self, pts: np.ndarray) -> np.ndarray:
        if not self._xyr:
            return np.zeros(len(pts), dtype=bool)
        xyr = self.circles()
        d = np.hypot(pts[:, None, 0] - xyr[None, :, 0], pts[:, None, 1] - xyr[None, :, 1]) - xyr[None, :, 2]
        return (d <= self.config.pad).any(axis=1)

    def _new_geometry(self, pts, ranges, scan: _Scan, added: set[int]) -> int:
        """Pillars for the parts of a run that fit a circle, chains for the rest's uncovered
        points; the number of chain circles dropped."""
        dropped = 0
        for piece, circle in _fit_or_split(pts, ranges, scan.origin, self.config):
            if circle is not None:
                same = self._same_pillar(circle)
                if same is not None:  # seen again: update that pillar, never a duplicate
                    self._refit(same, piece, scan, added)
                    continue
                dropped += self._drop_chains_inside(circle)
                fit = _Pillar(piece.mean(axis=0))
                fit.add(piece)
                added.add(self._append(circle, PILLAR, fit))
                continue
            uncovered = ~self._covered(piece)
            for run in _runs(uncovered):
                for link in _chain(piece[run], self.config):
                    added.add(self._append(link, CHAIN, None))
        return dropped

    def _same_pillar(self, circle) -> int | None:
        """Index of a mapped pillar that `circle` repeats (centres and radii within the
        matching tolerance), or None."""
        cx, cy, cr = circle
        tol = self.config.match_tol
        for i, ((x, y, r), kind) in enumerate(zip(self._xyr, self._kind)):
            if kind == PILLAR and _repeats((x, y, r), circle, tol):
                return i
        return None

    def _drop_repeated_pillars(self) -> None:
        """Refits can bring two pillars onto one circle: keep the older, drop the newer (in
        order of age, a pillar repeating an older one that is kept)."""
        tol = self.config.match_tol
        pillars = [k for k, kind in enumerate(self._kind) if kind == PILLAR]
        if len(pillars) < 2:
            return
        xyr = np.array([self._xyr[k] for k in pillars])
        d = np.hypot(xyr[:, None, 0] - xyr[None, :, 0], xyr[:, None, 1] - xyr[None, :, 1])
        d += np.abs(xyr[:, None, 2] - xyr[None, :, 2])
        close = np.triu(d <= tol + 1e-9, 1)  # [i, j]: older i may repeat j (confirmed by _repeats)
        if not close.any():
            return
        keep = [True] * len(self._xyr)
        for j in np.flatnonzero(close.any(axis=0)).tolist():
            for i in np.flatnonzero(close[:, j]).tolist():
                older, newer = pillars[i], pillars[j]
                if keep[older] and _repeats(self._xyr[older], self._xyr[newer], tol):
                    keep[newer] = False
                    break
        if not all(keep):
            for name in ("_xyr", "_kind", "_fit", "_id"):
                setattr(self, name, [v for v, kept in zip(getattr(self, name), keep) if kept])

    def _refit(self, i: int, pts: np.ndarray, scan: _Scan, changed: set[int]) -> None:
        """Add `pts` (hits of `scan`) to pillar `i`'s fit and solve it again; nothing
        changes (circle and fit) when a ray of `scan` passes through the new circle
        (`_seen_through`)."""
        fit = self._fit[i]
        assert fit is not None
        trial = _Pillar(fit.ref, fit.sums.copy())
        trial.add(pts)
        circle = trial.circle()
        if circle is not None and not _seen_through(circle, scan, self.config.match_tol):
            self._fit[i] = trial
            self._xyr[i] = circle
            changed.add(self._id[i])

    def _append(self, circle, kind: str, fit) -> int:
        self._xyr.append((float(circle[0]), float(circle[1]), float(circle[2])))
        self._kind.append(kind)
        self._fit.append(fit)
        self._id.append(self._next_id)
        self._next_id += 1
        return self._next_id - 1

    def _drop_chains_inside(self, circle) -> int:
        cx, cy, cr = circle
        pad = self.config.pad
        keep = [
            not (k == CHAIN and math.hypot(x - cx, y - cy) <= cr + pad) for (x, y, r), k in zip(self._xyr, self._kind)
        ]
        if all(keep):
            return 0
        for name in ("_xyr", "_kind", "_fit", "_id"):
            setattr(self, name, [v for v, kept in zip(getattr(self, name), keep) if kept])
        return keep.count(False)


def _repeats(a, b, tol: float) -> bool:
    """Circles ``(x, y, r)`` `a` and `b` are one: centres and radii within `tol` (metres)."""
    return math.hypot(a[0] - b[0], a[1] - b[1]) + abs(a[2] - b[2]) <= tol


def _clusters(idx: np.ndarray, pts: np.ndarray, ranges: np.ndarray, n_rays: int, step: float, gap: float):
    """Lists of positions (into the hit arrays) of each cluster, in ray order; a cluster may
    wrap past ray 0."""
    if len(idx) == 0:
        return []
    d = np.hypot(np.diff(pts[:, 0]), np.diff(pts[:, 1]))
    limit = np.maximum(gap, 3.0 * step * np.maximum(ranges[:-1], ranges[1:]))
    joined = (np.diff(idx) == 1) & (d <= limit)
    groups = _split_at(np.arange(len(idx)), np.flatnonzero(~joined) + 1)
    if len(groups) > 1 and idx[0] == 0 and idx[-1] == n_rays - 1:
        wrap = math.hypot(*(pts[0] - pts[-1]))
        if wrap <= max(gap, 3.0 * step * max(ranges[0], ranges[-1])):
            groups[0] = np.concatenate([groups.pop(), groups[0]])
    return groups


def _runs(mask: np.ndarray):
    """Index arrays of the maximal runs of True in `mask`."""
    where = np.flatnonzero(mask)
    if len(where) == 0:
        return []
    return _split_at(where, np.flatnonzero(np.diff(where) > 1) + 1)


def _split_at(values: np.ndarray, cuts: np.ndarray) -> list:
    """`values` cut before each index of `cuts` (sorted), as views: ``np.split`` without its
    per-piece overhead."""
    bounds = [0, *cuts.tolist(), len(values)]
    return [values[a:b] for a, b in zip(bounds[:-1], bounds[1:])]


def _seen_through(circle, scan: _Scan, tol: float) -> bool:
    """Whether a ray of `scan` crosses `circle` ``(x, y, r)`` shrunk by `tol` (m) before its
    hit: free space the sensor saw, which a solid pillar cannot hold. The shrinking keeps a
    true pillar's own hits (on its circle, within the noise) from counting; a circle of
    radius at most `tol` is never seen through."""
    cx, cy, cr = circle
    inner = cr - tol
    if inner <= 0.0 or len(scan.ranges) == 0:
        return False
    ox, oy = scan.origin
    along = (cx - ox) * scan.dirs[:, 0] + (cy - oy) * scan.dirs[:, 1]
    across2 = (cx - ox) ** 2 + (cy - oy) ** 2 - along * along
    half = np.sqrt(np.maximum(inner * inner - across2, 0.0))
    crosses = (across2 < inner * inner) & (along + half > 0.0) & (np.maximum(along - half, 0.0) < scan.ranges)
    return bool(crosses.any())


def _accept(pts: np.ndarray, circle, origin, cfg: MapperConfig) -> bool:
    cx, cy, cr = circle
    if not (cfg.min_r_m <= cr <= cfg.max_r_m):
        return False
    resid = np.hypot(pts[:, 0] - cx, pts[:, 1] - cy) - cr
    if math.sqrt(float(np.mean(resid * resid))) > cfg.fit_tol:
        return False
    mean = pts.mean(axis=0)
    if math.hypot(cx - origin[0], cy - origin[1]) <= math.hypot(mean[0] - origin[0], mean[1] - origin[1]):
        return False  # concave towards the sensor: a corner seen from inside, not a pillar
    theta = np.sort(np.arctan2(pts[:, 1] - cy, pts[:, 0] - cx))
    gaps = np.diff(np.concatenate([theta, [theta[0] + 2.0 * math.pi]]))
    return 2.0 * math.pi - float(gaps.max()) >= cfg.min_arc_rad


def _fit_or_split(pts, ranges, origin, cfg: MapperConfig, depth: int = 0):
    """``(points, circle or None)`` pieces covering a run: circles where the points fit one."""
    n = len(pts)
    if n >= cfg.min_points:
        circle = fit_circle(pts)
        if circle is not None and _accept(pts, circle, origin, cfg):
            return [(pts, circle)]
    if n > 2 * cfg.min_points and depth < 4:
        # A concave point: closer points on both sides of it (one valley per pillar).
        left = np.minimum.accumulate(ranges)
        right = np.minimum.accumulate(ranges[::-1])[::-1]
        k = np.arange(cfg.min_points, n - cfg.min_points)
        bump = ranges[k] - np.maximum(left[k - 1], right[k + 1])
        best = int(np.argmax(bump))
        if bump[best] > cfg.fit_tol + 2.0 * cfg.noise_m:
            cut = int(k[best])
            return _fit_or_split(pts[:cut], ranges[:cut], origin, cfg, depth + 1) + _fit_or_split(
                pts[cut:], ranges[cut:], origin, cfg, depth + 1
            )
    return [(pts, None)]


def _chain(pts: np.ndarray, cfg: MapperConfig) -> list[tuple[float, float, float]]:
    """Overlapping circles along ordered points: each covers `chain_step_m` of them (its first
    point is the last one of the circle before), radius = farthest point + pad."""
    circles = []
    start = 0
    n = len(pts)
    while True:
        end = start + 1
        while end < n and math.hypot(*(pts[end] - pts[start])) <= cfg.chain_step_m:
            end += 1
        piece = pts[start:end]
        centre = (piece.min(axis=0) + piece.max(axis=0)) / 2.0
        radius = float(np.max(np.hypot(piece[:, 0] - centre[0], piece[:, 1] - centre[1]))) + cfg.pad
        circles.append((float(centre[0]), float(centre[1]), radius))
        if end >= n:
            return circles
        start = end - 1 if end - 1 > start else end


@dataclass(frozen=True)
class MapError:
    """The map against the true obstacles (physical circles): `circles` mapped, `missed` true
    obstacles that no mapped circle reaches (within `tol_m`), and `uncovered_m`, the largest
    distance (m) from a point on the boundary of a detected true obstacle to the nearest
    mapped circle (0 when every such point is covered; None when nothing was detected)."""

    circles: int
    missed: int
    uncovered_m: float | None
    tol_m: float


def map_error(mapped, truth, tol_m: float = 0.05, samples: int = 72) -> MapError:
    """`MapError` of `mapped` ``(N, 3)`` circles against `truth` ``(M, 3)`` circles."""
    mapped = np.asarray(mapped, dtype=float).reshape(-1, 3)
    truth = np.asarray(truth, dtype=float).reshape(-1, 3)
    if len(truth) == 0:
        return MapError(len(mapped), 0, None, tol_m)
    if len(mapped) == 0:
        return MapError(0, len(truth), None, tol_m)
    gap = (
        np.hypot(truth[:, None, 0] - mapped[None, :, 0], truth[:, None, 1] - mapped[None, :, 1])
        - truth[:, None, 2]
        - mapped[None, :, 2]
    )
    detected = (gap <= tol_m).any(axis=1)
    uncovered = None
    if detected.any():
        t = truth[detected]
        a = 2.0 * math.pi * np.arange(samples) / samples
        px = (t[:, 0:1] + t[:, 2:3] * np.cos(a)[None, :]).reshape(-1)
        py = (t[:, 1:2] + t[:, 2:3] * np.sin(a)[None, :]).reshape(-1)
        d = np.hypot(px[:, None] - mapped[None, :, 0], py[:, None] - mapped[None, :, 1]) - mapped[None, :, 2]
        uncovered = float(max(0.0, d.min(axis=1).max()))
    return MapError(len(mapped), int((~detected).sum()), uncovered, tol_m)
