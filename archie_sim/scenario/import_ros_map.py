"""A ROS map as archie-sim scenarios: the circle model once, one schema-2 scenario per query.

`import_ros_map` reads a ``map_server`` YAML file (`archie_sim.scenario.ros_map`), builds its
circle model (`planner.occupancy_cover.cover_occupancy`: Safe, Tight within the tolerance,
Closed), and writes into the output folder

- ``NAME-qNNN.yaml``: one schema-2 scenario per valid query, naming the map (a path relative
  to the folder) and holding the circle model as its ``obstacles``;
- ``NAME-circles.csv``: the circle model (``x_m, y_m, r_m``);
- ``README.md``: where it came from and the model's figures.

A query is valid when start and goal lie inside the map's extent, each at least the planning
inflation (hip_length / 2 + margin) plus `ENDPOINT_MARGIN` from every occupied cell and the
edge of the extent (exact distances), outside every planning disk of the circle model, at
least `min_distance` apart, and in one connected region of the map's true free space for the
robot's disk (the cells whose centre lies at least the inflation from every occupied cell,
4-connected). Given queries (`queries_given`) that are not valid are reported with the reason
and skipped; `n_queries` more are drawn at random (cell centres of the free space, seeded).
"""

from __future__ import annotations

import math
import os
import re
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from archie_sim.errors import ScenarioError
from archie_sim.scenario.map_ref import MapRef
from archie_sim.scenario.ros_map import UNKNOWN_AS, RosMap, load_ros_map
from archie_sim.scenario.schema import (
    DEFAULT_HIP_LENGTH,
    DEFAULT_MARGIN,
    Scenario,
    save_scenario,
)
from planner.occupancy_cover import (
    DEFAULT_MAX_RADIUS,
    DEFAULT_TOLERANCE,
    boundary_cells,
    cover_occupancy,
    covered_free_area,
    lattice_of,
    within_sq,
)

ENDPOINT_MARGIN = 0.05  # metres beyond the inflation that start and goal keep from the walls
DEFAULT_MIN_DISTANCE = 3.0
NAME_FORMAT = "{map}-q{index:03d}"
ATTEMPTS_PER_QUERY = 200


@dataclass(frozen=True)
class ImportResult:
    """What `import_ros_map` wrote and skipped: scenario files, the circle model file, the
    README, the rejected given queries with their reasons, and the model's figures."""

    scenarios: tuple[Path, ...]
    circles_file: Path
    readme: Path
    rejected: tuple[str, ...]
    n_circles: int
    n_drawn: int
    n_asked: int


def map_name(path: Path) -> str:
    """A scenario-name stem from the map file's name (letters, digits, '-', '_')."""
    name = re.sub(r"[^A-Za-z0-9_-]+", "-", Path(path).stem).strip("-")
    return name or "map"


class FreeSpace:
    """The map's true free space for a robot disk of radius `inflation` (metres): which cell
    centres may hold a start or goal (at least ``inflation + ENDPOINT_MARGIN`` from every
    occupied cell and from outside the extent) and the 4-connected regions of the cells whose
    centre is at least `inflation` from them."""

    def __init__(self, m: RosMap, occupied: np.ndarray, inflation: float):
        self.map = m
        self.occupied = occupied
        self.inflation = inflation
        grid = np.pad(occupied, 1, constant_values=True)  # outside the extent is blocked
        lattice = lattice_of(grid)
        half = 2.0 / m.resolution  # half cells per metre
        centres = (slice(3, -3, 2), slice(3, -3, 2))  # odd nodes of the unpadded cells
        near_robot = within_sq(lattice, (inflation * half) ** 2 * (1 - 1e-12))[centres]
        clear = inflation + ENDPOINT_MARGIN
        near_endpoint = within_sq(lattice, (clear * half) ** 2 * (1 - 1e-12))[centres]
        self.cfree = ~near_robot  # centre at least `inflation` from every blocked point
        self.endpoint = ~near_endpoint
        self.labels = label_regions(self.cfree)
        bnd = boundary_cells(grid) | _edge_touching(grid)
        rows, cols = np.nonzero(bnd)
        h = occupied.shape[0]
        ox, oy = m.origin
        res = m.resolution
        self._x0 = ox + (cols - 1) * res
        self._y0 = oy + (h - rows) * res
        self._res = res

    def clearance(self, x: float, y: float) -> float:
        """Exact distance (metres) from (x, y) to the blocked region (0 inside it)."""
        cell = self.map.cell_at(x, y)
        if cell is None or self.occupied[cell]:
            return 0.0
        dx = np.maximum(np.maximum(self._x0 - x, x - self._x0 - self._res), 0.0)
        dy = np.maximum(np.maximum(self._y0 - y, y - self._y0 - self._res), 0.0)
        return float(np.hypot(dx, dy).min()) if dx.size else math.inf

    def region(self, x: float, y: float) -> int:
        """The free region (label > 0) of the point: that of its cell, or of the nearest
        neighbouring cell in the free space; 0 when none."""
        cell = self.map.cell_at(x, y)
        if cell is None:
            return 0
        row, col = cell
        if self.labels[row, col]:
            return int(self.labels[row, col])
        best, best_d = 0, math.inf
        h, w = self.labels.shape
        for r in range(max(row - 1, 0), min(row + 2, h)):
            for c in range(max(col - 1, 0), min(col + 2, w)):
                if self.labels[r, c]:
                    cx, cy = self.map.cell_center(r, c)
                    d = math.hypot(cx - x, cy - y)
                    if d < best_d:
                        best, best_d = int(self.labels[r, c]), d
        return best


def _edge_touching(grid: np.ndarray) -> np.ndarray:
    """Occupied cells with a free diagonal neighbour (their corner may be the nearest point)."""
    free = np.pad(~grid, 1, constant_values=False)
    h, w = grid.shape
    diag = free[:-2, :-2][:h, :w] | free[:-2, 2:][:h, :w] | free[2:, :-2][:h, :w] | free[2:, 2:][:h, :w]
    return grid & diag


def label_regions(mask: np.ndarray) -> np.ndarray:
    """4-connected regions of the boolean `mask`: int32 labels 1, 2, ... (0 outside), by
    runs along rows joined with a union-find."""
    h, w = mask.shape
    labels = np.zeros((h, w), dtype=np.int32)
    parent: list[int] = [0]

    def find(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    runs_above: list[tuple[int, int, int]] = []
    for row in range(h):
        line = mask[row].astype(np.int8)
        edges = np.diff(np.concatenate(([0], line, [0])))
        starts = np.nonzero(edges == 1)[0]
        ends = np.nonzero(edges == -1)[0]
        runs: list[tuple[int, int, int]] = []
        k = 0
        for a, b in zip(starts.tolist(), ends.tolist()):
            label = len(parent)
            parent.append(label)
            while k < len(runs_above) and runs_above[k][1] <= a:
                k += 1
            j = k
            while j < len(runs_above) and runs_above[j][0] < b:
                ra, rb = find(runs_above[j][2]), find(label)
                if ra != rb:
                    parent[max(ra, rb)] = min(ra, rb)
                j += 1
            runs.append((a, b, label))
        for a, b, label in runs:
            labels[row, a:b] = label
        runs_above = runs
    if len(parent) == 1:
        return labels
    roots = np.array([find(i) for i in range(len(parent))], dtype=np.int32)
    _, dense = np.unique(roots, return_inverse=True)
    return dense.astype(np.int32)[labels]


def _check_pair(
    space: FreeSpace, circles: np.ndarray, inflation: float, min_distance: float, start, goal
) -> str | None:
    """Why the pair is not a valid query, or None."""
    m = space.map
    need = inflation + ENDPOINT_MARGIN
    for what, (x, y) in (("start", start), ("goal", goal)):
        if not m.contains(x, y):
            xmin, ymin, xmax, ymax = m.extent
            return f"{what} ({x:g}, {y:g}) lies outside the map's extent [{xmin:g}, {xmax:g}] x [{ymin:g}, {ymax:g}]"
        clearance = space.clearance(x, y)
        if clearance < need:
            return (
                f"{what} ({x:g}, {y:g}) lies {clearance:.3f} m from an occupied cell or the map's edge "
                f"(at least {need:.3f} m needed)"
            )
        if len(circles):
            gap = np.hypot(circles[:, 0] - x, circles[:, 1] - y) - (circles[:, 2] + inflation)
            k = int(np.argmin(gap))
            if gap[k] < 0:
                return f"{what} ({x:g}, {y:g}) lies inside the planning disk of circle {k} of the circle model"
    distance = math.hypot(goal[0] - start[0], goal[1] - start[1])
    if distance < min_distance:
        return f"start and goal are {distance:.3f} m apart (at least {min_distance:g} m needed)"
    a, b = space.region(*start), space.region(*goal)
    if a == 0 or b == 0 or a != b:
        return "start and goal are not in one connected region of the map's free space for the robot's disk"
    return None


def draw_queries(
    space: FreeSpace, circles: np.ndarray, inflation: float, min_distance: float, n: int, seed: int
) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """Up to `n` valid pairs of cell centres, drawn with ``numpy.random.default_rng(seed)``."""
    rng = np.random.default_rng(seed)
    cells = np.argwhere(space.endpoint & (space.labels > 0))
    pairs: list[tuple[tuple[float, float], tuple[float, float]]] = []
    if n <= 0 or len(cells) == 0:
        return pairs
    for _ in range(n * ATTEMPTS_PER_QUERY):
        if len(pairs) >= n:
            break
        i, j = rng.integers(len(cells), size=2)
        start = space.map.cell_center(*cells[i])
        goal = space.map.cell_center(*cells[j])
        if _check_pair(space, circles, inflation, min_distance, start, goal) is None:
            pairs.append((start, goal))
    return pairs


def _positive(source: str, option: str, value: float, allow_zero: bool = False) -> float:
    if not math.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
        need = "must not be negative" if allow_zero else "must be positive"
        raise ScenarioError(f"{source}: {option}: {need}, got {value!r}")
    return float(value)


def _round_out(circles: np.ndarray) -> list[tuple[float, float, float]]:
    """Circles rounded to micrometres for the files, each radius rounded up far enough that
    the rounded circle still holds the exact one."""
    out = []
    for x, y, r in circles:
        rx, ry = round(float(x), 6), round(float(y), 6)
        shift = math.hypot(rx - x, ry - y)
        rr = math.ceil((float(r) + shift) * 1e6 + 1e-6) / 1e6
        out.append((rx, ry, rr))
    return out


def import_ros_map(
    map_path,
    out,
    n_queries: int = 0,
    seed: int = 0,
    queries_given=(),
    tolerance: float = DEFAULT_TOLERANCE,
    hip_length: float = DEFAULT_HIP_LENGTH,
    margin: float = DEFAULT_MARGIN,
    min_distance: float = DEFAULT_MIN_DISTANCE,
    unknown: str = "occupied",
    max_radius: float = DEFAULT_MAX_RADIUS,
    on_reject=None,
) -> ImportResult:
    """Write the scenarios of one ROS map (see the module); ScenarioError for a bad map or
    option, and when no valid query remains. `on_reject(line)`, when given, is called with
    each rejected given query's line as it is found."""
    map_path = Path(map_path)
    source = str(map_path)
    if unknown not in UNKNOWN_AS:
        raise ScenarioError(f"{source}: --unknown: expected occupied or free, got {unknown!r}")
    tolerance = _positive(source, "--tolerance", tolerance)
    hip_length = _positive(source, "--hip-length", hip_length, allow_zero=True)
    margin = _positive(source, "--margin", margin, allow_zero=True)
    min_distance = _positive(source, "--min-distance", min_distance, allow_zero=True)
    max_radius = _positive(source, "--max-radius", max_radius)
    if n_queries < 0:
        raise ScenarioError(f"{source}: --queries: must not be negative, got {n_queries!r}")
    if map_path.resolve().is_relative_to(Path(out).resolve()):
        raise ScenarioError(
            f"{source}: --out: the map lies inside the output folder {out}, where its YAML "
            "would be read as a scenario: choose another folder"
        )
    m = load_ros_map(map_path)
    occupied = m.occupied(unknown)
    t0 = time.perf_counter()
    try:
        exact = cover_occupancy(occupied, m.resolution, m.origin, tolerance=tolerance, max_radius=max_radius)
    except ValueError as exc:
        raise ScenarioError(f"{source}: --tolerance: {exc}") from None
    cover_s = time.perf_counter() - t0
    obstacles = _round_out(exact)
    circles = np.array(obstacles, dtype=float).reshape(-1, 3)
    inflation = hip_length / 2.0 + margin
    space = FreeSpace(m, occupied, inflation)

    pairs: list[tuple[tuple[float, float], tuple[float, float]]] = []
    rejected: list[str] = []
    for k, (sx, sy, gx, gy) in enumerate(queries_given):
        reason = _check_pair(space, circles, inflation, min_distance, (sx, sy), (gx, gy))
        if reason is None:
            pairs.append(((float(sx), float(sy)), (float(gx), float(gy))))
        else:
            rejected.append(f"{source}: --query {k + 1} ({sx:g},{sy:g},{gx:g},{gy:g}): {reason}")
            if on_reject is not None:
                on_reject(rejected[-1])
    drawn = draw_queries(space, circles, inflation, min_distance, n_queries, seed)
    pairs.extend(drawn)
    if not pairs:
        asked = f"{len(queries_given)} given and {n_queries} drawn" if queries_given else f"{n_queries} drawn"
        raise ScenarioError(
            f"{source}: queries: no valid start/goal pair ({asked}; see the reasons above)"
            if rejected
            else f"{source}: queries: no valid start/goal pair ({asked})"
        )

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    name = map_name(map_path)
    map_file = os.path.relpath(map_path.resolve(), out.resolve())
    ref = MapRef(file=map_file, path=str(map_path), unknown=unknown)
    written = []
    for index, (start, goal) in enumerate(pairs):
        scenario = Scenario(
            name=NAME_FORMAT.format(map=name, index=index),
            start=start,
            goal=goal,
            obstacles=tuple(obstacles),
            description=f"ROS map {map_path.name}, query {index}; circle model within {tolerance:g} m",
            hip_length=hip_length,
            margin=margin,
            map=ref,
        )
        written.append(save_scenario(scenario, out / f"{scenario.name}.yaml"))
    circles_file = out / f"{name}-circles.csv"
    circles_file.write_text("x_m,y_m,r_m\n" + "".join(f"{x!r},{y!r},{r!r}\n" for x, y, r in obstacles))
    free_area = float((~occupied).sum()) * m.resolution**2
    covered = covered_free_area(circles, occupied, m.resolution, m.origin)
    readme = out / "README.md"
    readme.write_text(
        _README.format(
            name=name,
            map_file=map_file,
            map_name=map_path.name,
            unknown=unknown,
            tolerance=tolerance,
            max_radius=max_radius,
            hip=hip_length,
            margin=margin,
            min_distance=min_distance,
            n_queries=n_queries,
            seed=seed,
            given=len(queries_given),
            rejected=len(rejected),
            n=len(pairs),
            circles=len(obstacles),
            covered=covered,
            share=100.0 * covered / free_area if free_area else 0.0,
            free=free_area,
            shape=f"{m.shape[0]} x {m.shape[1]}",
            res=m.resolution,
            cover_s=cover_s,
        )
    )
    return ImportResult(tuple(written), circles_file, readme, tuple(rejected), len(obstacles), len(drawn), n_queries)


_README = """# Scenarios of the ROS map `{map_name}`

Generated by `archie-sim import ros-map` from `{map_file}` (relative to this folder;
{shape} cells of {res:g} m, unknown cells counted as {unknown}); do not edit by hand, but
regenerate. Each `{name}-qNNN.yaml` is a schema-2 scenario naming the map; its `obstacles` are
the circle model, also in `{name}-circles.csv` (x_m, y_m, r_m).

- Circle model: {circles} circles, Tight within {tolerance:g} m (radii up to {max_radius:g} m),
  covering {covered:.3f} m^2 of the {free:.2f} m^2 of free cells ({share:.2f} %); built in
  {cover_s:.2f} s.
- Robot: hip_length {hip:g} m, margin {margin:g} m. Queries: {n} scenarios ({given} given,
  {rejected} of them rejected; up to {n_queries} drawn with seed {seed}, start and goal at least
  {min_distance:g} m apart).

The map's own licence applies to the map and to everything derived from it here; see the
licence note beside the map file.
"""
