"""The walls of a map scenario for the physics: the occupied cells of its ROS map as few
axis-aligned boxes (numpy only; `archie_sim.sim.scene` builds them as static PyBullet boxes).

`wall_boxes(occupied, resolution, origin)` takes the blocked-cell array (the scenario's
``unknown`` rule already applied, row 0 at the top of the image), pads it with a closing
border (`border_cells` blocked cells on every side: everything outside the image's extent is
blocked, as the map's reading says) and merges the blocked cells into rectangles: the runs of
blocked cells of each row, a run merged with the runs of the same columns in the rows below
it. A rectangle none of whose cells has a free 4-neighbour (a block deep inside a wall that
nothing can reach) is left out; every blocked cell that has a free 4-neighbour lies in a
rectangle that is kept. So the union of the boxes lies inside the blocked region and holds
every blocked cell that touches free space: the distance from any free point to the boxes is
its distance to the blocked region, exactly (the nearest blocked point of a free point lies
in a cell with a free 4-neighbour).

Boxes are ``(xmin, ymin, xmax, ymax)`` rows in metres, in the map's own frame (shift them
for a local frame). `map_walls(scenario)` gives a map scenario's boxes, computed once per map
and ``unknown`` rule in a process.
"""

from __future__ import annotations

import math
import threading
import weakref

import numpy as np

from planner.occupancy_cover import boundary_cells, closed_grid

__all__ = ["BORDER_M", "border_cells", "box_gaps", "map_walls", "merged_rectangles", "wall_boxes"]

BORDER_M = 0.25
"""Thickness (m, at least one cell) of the closing border built around the image's extent."""

_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # RosMap -> {unknown: boxes}
_LOCK = threading.Lock()


def border_cells(resolution: float) -> int:
    """Cells of the closing border for cells of side `resolution` (m): at least one."""
    return max(1, math.ceil(BORDER_M / resolution - 1e-9))


def _runs(grid: np.ndarray):
    """(row, first column, last column + 1) of every run of True cells, row by row."""
    h = grid.shape[0]
    edged = np.zeros((h, grid.shape[1] + 2), dtype=np.int8)
    edged[:, 1:-1] = grid
    steps = np.diff(edged, axis=1)
    rows, starts = np.nonzero(steps == 1)
    _, ends = np.nonzero(steps == -1)  # row-major order: the k-th end closes the k-th start
    return rows, starts, ends


def merged_rectangles(grid: np.ndarray) -> np.ndarray:
    """Rectangles ``(row0, row1, col0, col1)`` (inclusive rows, half-open columns) covering
    the True cells of `grid` exactly once: row runs, each merged downwards with identical runs
    of the next rows."""
    rows, starts, ends = _runs(grid)
    done: list[tuple[int, int, int, int]] = []
    open_: dict[tuple[int, int], list[int]] = {}  # (col0, col1) -> [row0, last row]
    for r, c0, c1 in zip(rows.tolist(), starts.tolist(), ends.tolist()):
        key = (c0, c1)
        rect = open_.get(key)
        if rect is not None and rect[1] == r - 1:
            rect[1] = r
            continue
        if rect is not None:
            done.append((rect[0], rect[1], c0, c1))
        open_[key] = [r, r]
    done.extend((r0, r1, c0, c1) for (c0, c1), (r0, r1) in open_.items())
    return np.array(sorted(done), dtype=np.int64).reshape(-1, 4)


def wall_boxes(occupied, resolution: float, origin, border: int | None = None) -> np.ndarray:
    """``(K, 4)`` boxes ``xmin, ymin, xmax, ymax`` (metres) of the blocked cells of
    `occupied` (``(H, W)`` bool, row 0 at the top) with cells of side `resolution` and the
    lower-left corner of the lower-left cell at `origin`, plus a closing border of `border`
    cells (default `border_cells`); only the boxes that reach free space (module docstring)."""
    occupied = np.asarray(occupied, dtype=bool)
    h, w = occupied.shape
    k = border_cells(resolution) if border is None else int(border)
    grid = closed_grid(occupied, k)
    rects = merged_rectangles(grid)
    reach = boundary_cells(grid).astype(np.int64)
    sums = np.zeros((grid.shape[0] + 1, grid.shape[1] + 1), dtype=np.int64)
    sums[1:, 1:] = reach.cumsum(axis=0).cumsum(axis=1)
    r0, r1, c0, c1 = rects.T
    inside = sums[r1 + 1, c1] - sums[r0, c1] - sums[r1 + 1, c0] + sums[r0, c0]
    rects = rects[inside > 0]
    r0, r1, c0, c1 = rects.T
    ox, oy = float(origin[0]), float(origin[1])
    res = float(resolution)
    # Padded row r is image row r - k, which spans y in [oy + (h-1-(r-k))*res, oy + (h-(r-k))*res].
    boxes = np.column_stack(
        [ox + (c0 - k) * res, oy + (h - 1 - (r1 - k)) * res, ox + (c1 - k) * res, oy + (h - (r0 - k)) * res]
    ).astype(float)
    return boxes.reshape(-1, 4)


def map_walls(scenario) -> np.ndarray | None:
    """The wall boxes (read-only ``(K, 4)``, metres, the map's frame) of a map scenario
    (`archie_sim.scenario.Scenario` with a ``map``), None without a map; made once per map
    and ``unknown`` rule in a process."""
    ref = scenario.map
    if ref is None:
        return None
    ros_map = ref.load()
    with _LOCK:
        per_map = _CACHE.setdefault(ros_map, {})
        boxes = per_map.get(ref.unknown)
    if boxes is None:
        boxes = wall_boxes(ros_map.occupied(ref.unknown), ros_map.resolution, ros_map.origin)
        boxes.setflags(write=False)
        with _LOCK:
            per_map[ref.unknown] = boxes
    return boxes


def box_gaps(boxes: np.ndarray, x: float, y: float) -> np.ndarray:
    """Planar distance (m) from (x, y) to each box (0 inside)."""
    dx = np.maximum(np.maximum(boxes[:, 0] - x, x - boxes[:, 2]), 0.0)
    dy = np.maximum(np.maximum(boxes[:, 1] - y, y - boxes[:, 3]), 0.0)
    return np.hypot(dx, dy)
