"""Seeded random scenarios: scattered disks, optionally with walls and U-shaped traps.

Every random choice goes through a numpy `Generator` seeded from ``(seed, index)``, so the
same seed gives the same files, and scenario ``i`` does not depend on how many were asked for.
The field is the square ``[0, W] x [0, W]`` (metres); the start lies near the corner
``(0, 0)`` and the goal near ``(W, W)``, both outside every planning radius
(``R = r + hip_length / 2 + margin``) by at least `ENDPOINT_SLACK`.
"""

from __future__ import annotations

import math

import numpy as np

from archie_sim.errors import ArchieError
from archie_sim.scenario import DEFAULT_HIP_LENGTH, DEFAULT_MARGIN, Scenario

COVERAGE = 0.2
"""Fraction of the field the planning disks would cover without overlap, used to size the
default field: ``W = sqrt(n * mean planning-disk area / COVERAGE)``."""

DEFAULT_RADIUS = (0.2, 0.6)  # range of the physical obstacle radii, metres
MIN_FIELD = 3.0  # metres
CORNER_INSET = 0.06  # start/goal lie this fraction of W in from their corners, before jitter
ENDPOINT_SLACK = 0.05  # metres beyond the planning radius kept free around start and goal
MAX_TRIES = 1000


class GenerateError(ArchieError):
    """Bad arguments to the scenario generator."""


def default_field(
    n_obstacles: int, radius=(0.2, 0.6), inflation: float = DEFAULT_HIP_LENGTH / 2 + DEFAULT_MARGIN
) -> float:
    """Side of the square field (metres) that keeps `n_obstacles` disks passable: grows with
    ``sqrt(n)`` so the density stays near `COVERAGE`."""
    lo, hi = radius
    # E[(r + c)^2] for r uniform on [lo, hi]
    mean_sq = ((hi + inflation) ** 3 - (lo + inflation) ** 3) / (3 * (hi - lo)) if hi > lo else (lo + inflation) ** 2
    return max(MIN_FIELD, math.sqrt(max(n_obstacles, 1) * math.pi * mean_sq / COVERAGE))


def parse_obstacles(text) -> tuple[int, int]:
    """``"40"`` -> (40, 40); ``"5-250"`` -> (5, 250) (drawn per scenario, inclusive)."""
    if isinstance(text, int):
        lo = hi = text
    elif isinstance(text, (tuple, list)):
        lo, hi = (int(v) for v in text)
    else:
        lo_text, sep, hi_text = str(text).strip().partition("-")
        try:
            lo = int(lo_text)
            hi = int(hi_text) if sep else lo
        except ValueError:
            raise GenerateError(f"--obstacles: expected N or MIN-MAX, got {text!r}") from None
    if lo < 0 or hi < lo:
        raise GenerateError(f"--obstacles: expected 0 <= MIN <= MAX, got {lo}-{hi}")
    return lo, hi


def generate_scenarios(
    count: int,
    obstacles,
    *,
    field: float | None = None,
    radius: tuple[float, float] = DEFAULT_RADIUS,
    clusters: int = 0,
    seed: int = 0,
    hip_length: float = DEFAULT_HIP_LENGTH,
    margin: float = DEFAULT_MARGIN,
) -> list[Scenario]:
    """`count` scenarios with `obstacles` physical disks each (an int, or ``(min, max)`` drawn
    uniformly per scenario). Radii are uniform in `radius` (metres). `clusters` of the disks'
    budget are spent on walls/chains and U-shaped traps of overlapping disks; the rest are
    scattered uniformly. `field` is the square's side in metres (default: `default_field`)."""
    lo, hi = parse_obstacles(obstacles)
    r_lo, r_hi = float(radius[0]), float(radius[1])
    if count < 0:
        raise GenerateError(f"--count: must not be negative, got {count}")
    if not (0 < r_lo <= r_hi) or not math.isfinite(r_hi):
        raise GenerateError(f"--radius: expected 0 < MIN <= MAX, got {r_lo} {r_hi}")
    if clusters < 0:
        raise GenerateError(f"--clusters: must not be negative, got {clusters}")
    if field is not None and not (field > 0 and math.isfinite(field)):
        raise GenerateError(f"--field: must be a positive number of metres, got {field}")
    if hip_length < 0 or margin < 0:
        raise GenerateError("hip_length and margin must not be negative")
    inflation = hip_length / 2 + margin
    out = []
    for index in range(count):
        rng = np.random.default_rng([int(seed), index])
        n = int(rng.integers(lo, hi + 1))
        side = float(field) if field is not None else default_field(n, (r_lo, r_hi), inflation)
        out.append(_one(rng, index, n, side, (r_lo, r_hi), clusters, seed, hip_length, margin, inflation))
    return out


def _one(rng, index, n, side, radius, clusters, seed, hip_length, margin, inflation) -> Scenario:
    inset = CORNER_INSET * side
    jitter = 0.5 * inset
    start = np.round(np.array([inset, inset]) + rng.uniform(-jitter, jitter, 2), 4)
    goal = np.round(np.array([side - inset, side - inset]) + rng.uniform(-jitter, jitter, 2), 4)
    keep_out = np.array([start, goal])

    def free(x, y, r) -> bool:
        return bool(np.all(np.hypot(keep_out[:, 0] - x, keep_out[:, 1] - y) > r + inflation + ENDPOINT_SLACK))

    disks: list[tuple[float, float, float]] = []
    budget = n
    for _ in range(clusters):
        if budget <= 0:
            break
        shape = _cluster(rng, side, radius, budget, inflation)
        shape = [d for d in (_rounded(d) for d in shape) if free(*d)]
        disks.extend(shape[:budget])
        budget = n - len(disks)
    while len(disks) < n:
        for _ in range(MAX_TRIES):
            disk = _rounded((*rng.uniform(0.0, side, 2), rng.uniform(*radius)))
            if free(*disk):
                disks.append(disk)
                break
        else:  # pragma: no cover - only with a field far too small for its disks
            raise GenerateError(f"--field: {side:g} m is too small to keep start and goal free")
    kinds = f", {clusters} clusters" if clusters else ""
    return Scenario(
        name=f"gen-s{seed}-n{n}-{index:04d}",
        start=(float(start[0]), float(start[1])),
        goal=(float(goal[0]), float(goal[1])),
        obstacles=tuple(disks),
        description=f"generated: seed {seed}, index {index}, {n} disks{kinds}, field {side:.2f} m",
        hip_length=hip_length,
        margin=margin,
    )


def _rounded(disk) -> tuple[float, float, float]:
    """Four decimals (0.1 mm) keep files short; checks are made on the rounded values."""
    return tuple(round(float(v), 4) for v in disk)


def _cluster(rng, side, radius, budget, inflation) -> list[tuple[float, float, float]]:
    """One wall (straight or bending chain) or U-shaped trap of overlapping disks."""
    r = float(rng.uniform(*radius))
    step = 1.2 * r  # centre spacing below 2r: neighbours overlap
    cx, cy = rng.uniform(0.2 * side, 0.8 * side, 2)
    if rng.random() < 0.5:  # wall / chain
        k = int(min(budget, rng.integers(3, 9)))
        heading = rng.uniform(0, 2 * math.pi)
        bend = rng.uniform(-0.3, 0.3) if rng.random() < 0.5 else 0.0
        points = []
        x, y = cx, cy
        for _ in range(k):
            points.append((x, y))
            x += step * math.cos(heading)
            y += step * math.sin(heading)
            heading += bend
    else:  # U-shaped trap opening towards the start corner (0, 0) (plus some spread)
        k = int(min(budget, rng.integers(7, 14)))
        opening = math.atan2(-cy, -cx) + rng.uniform(-0.5, 0.5)
        # k disks spaced `step` along a 3/4 circle of radius rho, the gap facing `opening`
        span = 1.5 * math.pi
        rho = max(step * (k - 1) / span, 2.5 * r + inflation)  # a pocket the robot fits in
        points = [
            (
                cx + rho * math.cos(opening + math.pi - span / 2 + span * i / max(k - 1, 1)),
                cy + rho * math.sin(opening + math.pi - span / 2 + span * i / max(k - 1, 1)),
            )
            for i in range(k)
        ]
    return [(float(x), float(y), r) for x, y in points]
