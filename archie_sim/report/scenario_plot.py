"""One picture per scenario: obstacles, planning radii, the map's occupancy image (map
scenarios), every planner's path, the optimum (and the map's true optimum when stored),
executed trajectories with the robot's footprint, where a path first enters a planning disk
and where the robot first touched an obstacle, start and goal; the legend gives each planner's
ratio or failure and explains every line and marker. One picture per map shows all of its
queries (`map_picture`, `render_map`).

Drawing is split in two: `scenario_picture` gathers everything a picture shows as plain data
(a `Picture`: numbers, arrays, strings; cheap, in the report's process), and `save_picture`
draws it (matplotlib, Agg backend), so whole pictures can be drawn in worker processes
(`archie_sim.report.drawing`). Every drawn artist that stands for a fact carries a `gid`
(``path:<planner>``, ``entry:<planner>``, ``contact:<planner>``, ``footprint:<planner>``,
``trajectory:<planner>``, ``optimum``, ``true-optimum``, ``map-image``, ``obstacles``,
``disks``) so that the figure can be checked artist by artist.

Units: metres; matplotlib is imported inside the functions, never at module import.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from archie_sim.results import RunResult
from archie_sim.scenario import Scenario
from archie_sim.sim.status import SimStatus
from planner.problem import PlanStatus

OPTIMAL_LABEL = "optimal"
TREE_MAX_NODES = 5000  # the drawn tree is grown to at most this many nodes
DPI = 150
AXES_WIDTH_IN = 5.0  # the map's axes box (inches) before the legend; its height follows the data
MIN_AXES_HEIGHT_IN = 3.2  # flat maps get at least this much height (the box then shows more y)
MAX_AXES_HEIGHT_IN = 6.5
FOOTPRINT_FRACTIONS = (0.25, 0.5, 0.75, 1.0)  # of the executed path's duration: footprints drawn
CONTACT_COLOUR = "#d50000"
OPTIMUM_WIDTH = 7.0
TRUE_OPTIMUM_WIDTH = 10.0
PATH_WIDTHS = (3.4, 1.0)  # first planner's line width, last planner's: thin lines lie on thick ones
PATH_STYLES = (
    "-",
    (0, (6, 2)),
    (0, (4, 1.5, 1, 1.5)),
    (0, (8, 2, 1, 2, 1, 2)),
    (0, (10, 3)),
    (0, (3, 1, 1, 1, 1, 1)),
)
TRAJECTORY_STYLE = (0, (1, 1.5))  # dotted: no planner path uses it
MAP_COLOURS = {0: (1.0, 1.0, 1.0), 1: (0.19, 0.19, 0.19), 2: (0.63, 0.63, 0.63)}  # free, occupied, unknown


def pyplot():
    """matplotlib's pyplot on the non-interactive Agg backend."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def planner_colours(labels: Sequence[str]) -> dict[str, str]:
    """A fixed colour per planner label (in the order given), the same in every picture."""
    palette = [
        "#1f77b4",
        "#ff7f0e",
        "#2ca02c",
        "#d62728",
        "#9467bd",
        "#8c564b",
        "#e377c2",
        "#17becf",
        "#bcbd22",
        "#7f7f7f",
    ]
    return {label: palette[i % len(palette)] for i, label in enumerate(labels)}


def legend_text(row: RunResult) -> str:
    """``bintree: ratio 1.0423`` or ``bintree: aborted``, with collisions and contacts flagged."""
    if row.solved:
        text = f"{row.planner}: ratio {row.ratio:.4f}" if row.ratio is not None else f"{row.planner}: solved"
        if row.collides:
            text += f", COLLIDES ({row.min_clearance_m:+.3f} m)"
    else:
        text = f"{row.planner}: {row.status.upper()}"
    if row.sim_touched:
        text += f", sim contact ({row.sim_contacts})"
    elif row.sim_status not in (SimStatus.SKIPPED, SimStatus.REACHED):
        text += f", sim {row.sim_status}"
    return text


TREE_NOTE = "bintree's tree regrown by the report"


def tree_edges(scenario: Scenario, max_nodes: int = TREE_MAX_NODES) -> tuple[list, bool]:
    """bintree's tree as (parent waypoint, child waypoint) pairs, and whether the `max_nodes`
    cap cut it short. The sweep does not store the tree: this runs bintree's public `grow`
    again (default parameters except `max_nodes`), so it is the tree of bintree's default
    config, whatever parameters the sweep's bintree rows used."""
    from planner.bintree import BintreePlanner

    growth = BintreePlanner(max_nodes=max_nodes).grow(scenario.problem())
    if growth.tree is None:
        return [], False
    nodes = list(growth.tree.nodes())
    where = {node.key: node.waypoint for node in nodes}
    edges = [(where[node.parent], node.waypoint) for node in nodes if node.parent in where]
    return edges, growth.status is PlanStatus.LIMIT


# ---------------------------------------------------------------------------------------------
# What a picture shows, as plain data


@dataclass(frozen=True)
class Line:
    """A polyline ``(K, 2)`` (metres) and its legend text."""

    points: np.ndarray
    label: str


@dataclass(frozen=True)
class PlannerLayer:
    """One planner's part of a scenario picture.

    `points`: its waypoints ``(K, 2)`` (None when it found no path); `width` (points) and
    `style` (a matplotlib dash pattern) and `rank` (drawing order: higher is drawn later, on
    top) keep coinciding paths visible; `entry`: where the path first enters a planning disk
    (`planner.check.first_entry`), or None; `trajectory`: the executed base path ``(T, 2)`` or
    None; `footprints`: base positions ``(F, 2)`` where the footprint circle is drawn;
    `contact`: ``(x, y, t)`` of the base at the simulation's first contact (t in simulated
    seconds), or None."""

    planner: str
    label: str
    colour: str
    width: float
    style: object
    rank: int
    points: np.ndarray | None = None
    entry: tuple[float, float] | None = None
    trajectory: np.ndarray | None = None
    footprints: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    contact: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class MapImage:
    """A map scenario's ROS map: the `path` of its YAML file (read again, once per process,
    by the drawing) and how unknown cells count."""

    path: str
    unknown: str = "occupied"


@dataclass(frozen=True)
class Picture:
    """Everything one scenario picture shows (see the module docstring)."""

    name: str
    title: str
    start: tuple[float, float]
    goal: tuple[float, float]
    obstacles: np.ndarray  # (N, 3): x, y, physical radius r
    inflation: float  # planning radius R = r + inflation
    footprint_radius: float  # the simulated robot's footprint (m)
    planners: tuple[PlannerLayer, ...] = ()
    optimum: Line | None = None  # the optimum on the circles (None: not stored)
    optimum_note: str = ""  # legend text when the optimum has no path (e.g. "optimum: no_path")
    true_optimum: Line | None = None  # the map's own optimum, when stored
    true_optimum_note: str = ""
    map: MapImage | None = None
    tree_of: Scenario | None = None  # regrow bintree's tree on this scenario and draw it


def path_styles(planners: Sequence[str]) -> dict[str, tuple[float, object, int]]:
    """(line width in points, dash pattern, drawing rank) per planner label, in the order
    given: widths fall from the first planner to the last and the later ones are drawn on top,
    so paths that coincide stay visible as thin lines on thick ones."""
    n = len(planners)
    wide, thin = PATH_WIDTHS
    styles: dict[str, tuple[float, object, int]] = {}
    for k, label in enumerate(planners):
        width = wide - (wide - thin) * (k / (n - 1) if n > 1 else 0.0)
        styles[label] = (round(width, 3), PATH_STYLES[k % len(PATH_STYLES)], k)
    return styles


def footprint_points(trajectory: np.ndarray, fractions=FOOTPRINT_FRACTIONS) -> np.ndarray:
    """Base positions ``(F, 2)`` of `trajectory` (rows t, x, y, ...) at the given fractions of
    its duration (the sample at or after each time)."""
    trajectory = np.asarray(trajectory, dtype=float)
    if len(trajectory) == 0:
        return np.zeros((0, 2))
    t = trajectory[:, 0]
    times = t[0] + (t[-1] - t[0]) * np.asarray(fractions, dtype=float)
    rows = np.minimum(np.searchsorted(t, times - 1e-9), len(t) - 1)
    return trajectory[np.unique(rows), 1:3].copy()


def contact_pose(trajectory: np.ndarray, t_contact: float | None) -> tuple[float, float, float] | None:
    """``(x, y, t)`` of the base at simulated time `t_contact`, interpolated in time between
    the samples around it: the stored sample itself when there is one at that time (the sweep
    keeps it, `archie_sim.sweep.folder.write_trajectory`; older trajectories lack it)."""
    if t_contact is None or trajectory is None or len(trajectory) == 0 or not math.isfinite(t_contact):
        return None
    t = trajectory[:, 0]
    x = float(np.interp(t_contact, t, trajectory[:, 1]))
    y = float(np.interp(t_contact, t, trajectory[:, 2]))
    return (x, y, float(t_contact))


def _reference_line(reference: dict | None, key: str | None, name: str) -> tuple[Line | None, str]:
    """The optimum (``key`` None: the reference record itself) or the true optimum
    (``reference[key]``) as a `Line`, or a legend note when it has no path."""
    if not reference:
        return None, ""
    record = reference if key is None else reference.get(key)
    if not isinstance(record, dict):
        return None, ""
    status = record.get("status", "?")
    points = record.get("waypoints") or []
    length = record.get("length")
    if status == PlanStatus.SOLVED and len(points) >= 2 and isinstance(length, (int, float)):
        text = f"{name}: {length:.3f} m"
        if key is not None:
            bracket = record.get("bracket")
            if record.get("exact") is False and isinstance(bracket, (list, tuple)) and len(bracket) == 2:
                text += f" (bracket {bracket[0]:.4f}-{bracket[1]:.4f} m)"
            elif record.get("exact"):
                text += " (exact)"
        return Line(np.asarray(points, dtype=float).reshape(-1, 2), text), ""
    return None, f"{name}: {status}"


def scenario_picture(
    scenario: Scenario,
    rows: Sequence[RunResult],
    paths: dict[str, list],
    reference: dict | None,
    colours: dict[str, str],
    trajectories: dict[str, np.ndarray] | None = None,
    tree: bool = False,
) -> Picture:
    """The `Picture` of one scenario from a sweep's stored data: its `rows` of results.csv,
    each planner's waypoints (`paths`), the reference record of paths.jsonl (optimum, and
    ``true_optimum`` on map scenarios when stored), the planners' fixed `colours` (their order
    sets widths and drawing order, `path_styles`) and the executed `trajectories` ``(T, 4)``."""
    from archie_sim.sim.robot import physical_footprint_radius
    from planner.check import first_entry

    styles = path_styles(list(dict.fromkeys(list(colours) + [r.planner for r in rows])))
    world = scenario.world()
    layers = []
    for row in rows:
        width, style, rank = styles[row.planner]
        points = paths.get(row.planner) or []
        pts = np.asarray(points, dtype=float).reshape(-1, 2) if len(points) >= 2 else None
        entry = None
        if pts is not None and row.solved:
            found = first_entry(pts, world.centres, world.radii)
            if found is not None and all(math.isfinite(v) for v in found.point):
                entry = found.point
        trajectory = (trajectories or {}).get(row.planner)
        walked, feet, contact = None, np.zeros((0, 2)), None
        if trajectory is not None and len(trajectory):
            trajectory = np.asarray(trajectory, dtype=float).reshape(-1, 4)
            walked = trajectory[:, 1:3].copy()
            feet = footprint_points(trajectory)
            if row.sim_touched:
                contact = contact_pose(trajectory, row.sim_first_contact_s)
        layers.append(
            PlannerLayer(
                planner=row.planner,
                label=legend_text(row),
                colour=colours.get(row.planner, "#333333"),
                width=width,
                style=style,
                rank=rank,
                points=pts,
                entry=entry,
                trajectory=walked,
                footprints=feet,
                contact=contact,
            )
        )
    layers.sort(key=lambda layer: layer.rank)
    optimum, optimum_note = _reference_line(reference, None, "optimum on the circles")
    true_optimum, true_note = _reference_line(reference, "true_optimum", "true optimum (map)")
    map_image = None
    title = f"{scenario.name}: {scenario.n_obstacles} obstacles"
    if scenario.map is not None:
        map_image = MapImage(path=str(scenario.map.path), unknown=scenario.map.unknown)
        title += f" on map {Path(scenario.map.path).stem}"
    draws_tree = tree and any(row.planner.split(":")[0] == "bintree" for row in rows)
    return Picture(
        name=scenario.name,
        title=title,
        start=(float(scenario.start[0]), float(scenario.start[1])),
        goal=(float(scenario.goal[0]), float(scenario.goal[1])),
        obstacles=np.asarray(scenario.obstacles, dtype=float).reshape(-1, 3),
        inflation=scenario.inflation,
        footprint_radius=physical_footprint_radius(scenario.hip_length),
        planners=tuple(layers),
        optimum=optimum,
        optimum_note=optimum_note,
        true_optimum=true_optimum,
        true_optimum_note=true_note,
        map=map_image,
        tree_of=scenario if draws_tree else None,
    )


# ---------------------------------------------------------------------------------------------
# Drawing


def known_extent(grid) -> tuple[float, float, float, float]:
    """(xmin, ymin, xmax, ymax), metres, of the cells of a `RosMap` that are not unknown (the
    whole image when all are unknown): what a map picture frames."""
    known = grid.occupancy != 2
    rows, cols = np.flatnonzero(known.any(axis=1)), np.flatnonzero(known.any(axis=0))
    if not len(rows):
        return grid.extent
    x0, _, _, y1 = grid.cell_square(int(rows[0]), int(cols[0]))
    _, y0, x1, _ = grid.cell_square(int(rows[-1]), int(cols[-1]))
    return (x0, y0, x1, y1)


def _bounds(picture: Picture, grid_extent) -> tuple[float, float, float, float]:
    """(xmin, ymin, xmax, ymax) of what the picture shows, metres: start, goal, paths and
    trajectories, and either the map's known cells (`grid_extent`, map scenarios: circles far
    out in the unknown are cut off) or every planning disk."""
    xs = [picture.start[0], picture.goal[0]]
    ys = [picture.start[1], picture.goal[1]]
    if len(picture.obstacles) and grid_extent is None:
        reach = picture.obstacles[:, 2] + picture.inflation
        xs += [float((picture.obstacles[:, 0] - reach).min()), float((picture.obstacles[:, 0] + reach).max())]
        ys += [float((picture.obstacles[:, 1] - reach).min()), float((picture.obstacles[:, 1] + reach).max())]
    for layer in picture.planners:
        for pts in (layer.points, layer.trajectory):
            if pts is not None and len(pts):
                finite = pts[np.all(np.isfinite(pts), axis=1)]
                if len(finite):
                    xs += [float(finite[:, 0].min()), float(finite[:, 0].max())]
                    ys += [float(finite[:, 1].min()), float(finite[:, 1].max())]
    if grid_extent is not None:
        xs += [grid_extent[0], grid_extent[2]]
        ys += [grid_extent[1], grid_extent[3]]
    xmin, xmax, ymin, ymax = min(xs), max(xs), min(ys), max(ys)
    pad = 0.04 * max(xmax - xmin, ymax - ymin, 1e-6) + picture.footprint_radius
    return xmin - pad, ymin - pad, xmax + pad, ymax + pad


def axes_size(width_m: float, height_m: float) -> tuple[float, float]:
    """The axes box (inches) for data of `width_m` x `height_m`: `AXES_WIDTH_IN` wide and as
    tall as the data's aspect asks, within [`MIN_AXES_HEIGHT_IN`, `MAX_AXES_HEIGHT_IN`] (tall
    data narrow the box instead, down to the minimum). With equal aspect the data limits then
    grow to fill the box, so a flat map is never a thin strip."""
    aspect = height_m / width_m if width_m > 0 else 1.0
    width, height = AXES_WIDTH_IN, AXES_WIDTH_IN * aspect
    if height > MAX_AXES_HEIGHT_IN:
        height = MAX_AXES_HEIGHT_IN
        width = max(MIN_AXES_HEIGHT_IN, MAX_AXES_HEIGHT_IN / aspect)
    return width, max(height, MIN_AXES_HEIGHT_IN)


MARGINS_IN = (0.85, 0.5, 0.35, 0.15)  # left (tick labels), bottom (x label), top (title), right


def _figure(plt, box_w: float, box_h: float):
    """A figure holding one axes box of `box_w` x `box_h` inches and its margins (the
    legend's room is added by `_fit_legend` once the legend exists)."""
    left, bottom, top, right = MARGINS_IN
    fw, fh = left + box_w + right, bottom + box_h + top
    fig = plt.figure(figsize=(fw, fh), dpi=DPI)
    ax = fig.add_axes((left / fw, bottom / fh, box_w / fw, box_h / fh))
    return fig, ax


def _fit_legend(fig, ax, legend, box_w: float, box_h: float) -> None:
    """Widen the figure by the legend's measured width (and heighten it when the legend is
    taller than the box), keeping the axes box's size, so that nothing is cut off without
    ``bbox_inches='tight'`` (which would draw every picture twice)."""
    left, bottom, top, right = MARGINS_IN
    box = legend.get_window_extent(fig.canvas.get_renderer())
    legend_w, legend_h = box.width / fig.dpi, box.height / fig.dpi
    fw = left + box_w + 0.02 * box_w + legend_w + right
    fh = max(bottom + box_h + top, top + legend_h + 0.1)
    fig.set_size_inches(fw, fh)
    ax.set_position((left / fw, (fh - top - box_h) / fh, box_w / fw, box_h / fh))


def fill_box(bounds, box_w: float, box_h: float) -> tuple[float, float, float, float]:
    """`bounds` (xmin, ymin, xmax, ymax) grown about their centre along x or y until their
    aspect is the box's (`box_w` x `box_h`), so equal-aspect data fill the box exactly."""
    xmin, ymin, xmax, ymax = bounds
    w, h = xmax - xmin, ymax - ymin
    if h * box_w < w * box_h:
        grow = (w * box_h / box_w - h) / 2
        ymin, ymax = ymin - grow, ymax + grow
    else:
        grow = (h * box_w / box_h - w) / 2
        xmin, xmax = xmin - grow, xmax + grow
    return xmin, ymin, xmax, ymax


def map_rgb(occupancy: np.ndarray, unknown: str = "occupied") -> np.ndarray:
    """``(H, W, 3)`` float image of a `RosMap.occupancy` array: free white, occupied dark
    grey, unknown mid grey (drawn as such even where it counts as occupied; as free with
    ``unknown='free'``)."""
    lut = np.array([MAP_COLOURS[0], MAP_COLOURS[1], MAP_COLOURS[2]], dtype=float)
    if unknown == "free":
        lut[2] = (0.85, 0.85, 0.85)
    return lut[np.minimum(np.asarray(occupancy), 2)]


def load_map(image: MapImage | None):
    """The `RosMap` of `image` (read once per process), or None when there is none or it
    cannot be read any more (the rest of the picture is still drawn)."""
    from archie_sim.errors import ScenarioError
    from archie_sim.scenario.map_ref import cached_map

    if image is None:
        return None
    try:
        return cached_map(image.path)
    except (ScenarioError, OSError):
        return None


def draw_map(ax, grid, unknown: str) -> None:
    """The occupancy image under everything (zorder 0), placed by the map's origin and resolution."""
    xmin, ymin, xmax, ymax = grid.extent
    ax.imshow(
        map_rgb(grid.occupancy, unknown),
        extent=(xmin, xmax, ymin, ymax),
        origin="upper",
        interpolation="nearest",
        zorder=0,
        gid="map-image",
    )


def _circles(ax, obstacles: np.ndarray, inflation: float, *, light: bool = False) -> None:
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle

    if not len(obstacles):
        return
    physical = PatchCollection(
        [Circle((x, y), r) for x, y, r in obstacles],
        facecolor="#9e9e9e",
        edgecolor="#616161",
        linewidths=0.6,
        alpha=0.55 if light else 1.0,
        zorder=1,
    )
    physical.set_gid("obstacles")
    ax.add_collection(physical)
    disks = PatchCollection(
        [Circle((x, y), r + inflation) for x, y, r in obstacles],
        facecolor="none",
        edgecolor="#616161",
        linewidths=0.6,
        linestyle="--",
        zorder=1,
    )
    disks.set_gid("disks")
    ax.add_collection(disks)


def render(picture: Picture):
    """The matplotlib figure of `picture` (the caller closes it: `save_picture` does)."""
    plt = pyplot()
    from matplotlib.collections import LineCollection, PatchCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, Patch

    grid = load_map(picture.map)
    grid_extent = known_extent(grid) if grid is not None else None
    handles: list = []
    fig = None
    try:
        xmin, ymin, xmax, ymax = _bounds(picture, grid_extent)
        box_w, box_h = axes_size(xmax - xmin, ymax - ymin)
        xmin, ymin, xmax, ymax = fill_box((xmin, ymin, xmax, ymax), box_w, box_h)
        fig, ax = _figure(plt, box_w, box_h)
        if grid is not None and picture.map is not None:
            draw_map(ax, grid, picture.map.unknown)
            handles += [
                Patch(facecolor=MAP_COLOURS[1], label="occupied (map)"),
                Patch(facecolor=MAP_COLOURS[2], label="unknown (map)"),
            ]
        _circles(ax, picture.obstacles, picture.inflation, light=picture.map is not None)
        if len(picture.obstacles):
            handles += [
                Patch(facecolor="#9e9e9e", edgecolor="#616161", label="obstacle (physical radius r)"),
                Patch(
                    facecolor="none",
                    edgecolor="#616161",
                    ls="--",
                    label=f"planning disk (r + hip/2 + margin = r + {picture.inflation:.3g} m)",
                ),
            ]
        if picture.tree_of is not None:
            edges, cut = tree_edges(picture.tree_of)
            if edges:
                ax.add_collection(LineCollection(edges, colors="#c8c8c8", linewidths=0.6, zorder=2, gid="tree"))
                ends = np.array([b for _, b in edges])
                (dots,) = ax.plot(
                    ends[:, 0],
                    ends[:, 1],
                    ".",
                    color="#b0b0b0",
                    ms=3,
                    zorder=2,
                    label=f"{TREE_NOTE} ({len(edges) + 1} nodes{', cut at the cap' if cut else ''})",
                )
                handles.append(dots)
        bands = (  # the optima as wide translucent bands under the paths (or a legend note)
            (picture.true_optimum, picture.true_optimum_note, "#ffb300", TRUE_OPTIMUM_WIDTH, 0.5, 2.8, "true-optimum"),
            (picture.optimum, picture.optimum_note, "black", OPTIMUM_WIDTH, 0.22, 3, "optimum"),
        )
        for band, note, colour, width, alpha, zorder, gid in bands:
            style = dict(color=colour, lw=width, alpha=alpha)
            if band is not None:
                pts = band.points
                (line,) = ax.plot(
                    pts[:, 0],
                    pts[:, 1],
                    **style,
                    solid_capstyle="round",
                    zorder=zorder,
                    gid=gid,
                    label=band.label + (" (wide grey)" if gid == "optimum" else ""),
                )
                handles.append(line)
            elif note:
                handles.append(Line2D([], [], **style, label=note))
        entries = contacts = footprints = walked = False
        for layer in picture.planners:
            z = 4 + 0.01 * layer.rank
            if layer.points is not None:
                pts = layer.points
                (line,) = ax.plot(
                    pts[:, 0],
                    pts[:, 1],
                    color=layer.colour,
                    lw=layer.width,
                    ls=layer.style,
                    zorder=z,
                    gid=f"path:{layer.planner}",
                    label=layer.label,
                )
                if len(pts) > 2:
                    ax.plot(pts[1:-1, 0], pts[1:-1, 1], "o", color=layer.colour, ms=2.5, zorder=z)
                handles.append(line)
            else:
                handles.append(Line2D([], [], ls="none", marker="x", color=layer.colour, label=layer.label))
            if layer.trajectory is not None:
                ax.plot(
                    layer.trajectory[:, 0],
                    layer.trajectory[:, 1],
                    color=layer.colour,
                    lw=1.0,
                    ls=TRAJECTORY_STYLE,
                    zorder=6,
                    gid=f"trajectory:{layer.planner}",
                )
                walked = True
            if len(layer.footprints):
                feet = PatchCollection(
                    [Circle((x, y), picture.footprint_radius) for x, y in layer.footprints],
                    facecolor="none",
                    edgecolor=layer.colour,
                    linewidths=0.8,
                    alpha=0.8,
                    zorder=6,
                )
                feet.set_gid(f"footprint:{layer.planner}")
                ax.add_collection(feet)
                footprints = True
            if layer.contact is not None:
                x, y, _ = layer.contact
                ax.add_patch(
                    Circle(
                        (x, y),
                        picture.footprint_radius,
                        facecolor=CONTACT_COLOUR,
                        alpha=0.35,
                        edgecolor=CONTACT_COLOUR,
                        lw=1.8,
                        zorder=9,
                        gid=f"contact:{layer.planner}",
                    )
                )
                ax.plot([x], [y], "+", color=CONTACT_COLOUR, ms=8, mew=1.6, zorder=9)
                contacts = True
            if layer.entry is not None:
                ax.plot(
                    [layer.entry[0]],
                    [layer.entry[1]],
                    "X",
                    color=layer.colour,
                    mec="black",
                    mew=0.8,
                    ms=9,
                    zorder=9.5,
                    gid=f"entry:{layer.planner}",
                )
                entries = True
        if walked:
            handles.append(
                Line2D([], [], color="#333333", lw=1.0, ls=TRAJECTORY_STYLE, label="executed trajectory (sim), dotted")
            )
        if footprints:
            handles.append(
                Line2D(
                    [],
                    [],
                    ls="none",
                    marker="o",
                    mfc="none",
                    mec="#333333",
                    ms=8,
                    label=f"robot footprint (radius {picture.footprint_radius:.3g} m) along it",
                )
            )
        if contacts:
            handles.append(
                Line2D(
                    [],
                    [],
                    ls="none",
                    marker="o",
                    mfc=CONTACT_COLOUR,
                    mec=CONTACT_COLOUR,
                    alpha=0.6,
                    ms=9,
                    label="robot at its first contact (sim)",
                )
            )
        if entries:
            handles.append(
                Line2D(
                    [],
                    [],
                    ls="none",
                    marker="X",
                    mfc="#bdbdbd",
                    mec="black",
                    ms=9,
                    label="path first enters a planning disk",
                )
            )
        handles.append(ax.plot(*picture.start, "o", color="#2e7d32", ms=9, zorder=10, label="start")[0])
        handles.append(ax.plot(*picture.goal, "*", color="#c62828", ms=13, zorder=10, label="goal")[0])
        ax.set_xlim(xmin, xmax)
        ax.set_ylim(ymin, ymax)
        ax.set_aspect("equal", adjustable="box")
        ax.grid(True, lw=0.3, alpha=0.5)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_title(picture.title, fontsize=9)
        legend = ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7, frameon=False)
        _fit_legend(fig, ax, legend, box_w, box_h)
        return fig
    except BaseException:
        if fig is not None:
            plt.close(fig)
        raise


def write_png(fig, path: Path) -> None:
    """Draw `fig` (its own size, `DPI`) and write it as an RGB PNG with the dpi recorded; the
    figure is opaque, so the alpha channel is dropped, and the quick zlib level keeps the
    encoding a small part of the picture's cost (the files are a few per cent larger)."""
    from PIL import Image

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.canvas.draw()
    rgba = np.asarray(fig.canvas.buffer_rgba())
    Image.fromarray(np.ascontiguousarray(rgba[..., :3])).save(path, format="png", compress_level=1, dpi=(DPI, DPI))


def save_picture(picture: Picture, path: Path) -> Path:
    """Draw `picture` into the PNG `path` (`DPI` dots per inch) and return `path`."""
    plt = pyplot()
    fig = render(picture)
    try:
        write_png(fig, path)
    finally:
        plt.close(fig)
    return path


def draw_scenario(
    path: Path,
    scenario: Scenario,
    rows: Sequence[RunResult],
    paths: dict[str, list],
    reference: dict | None,
    colours: dict[str, str],
    trajectories: dict[str, np.ndarray] | None = None,
    tree: bool = False,
) -> Path:
    """Write the scenario's PNG to `path` and return it (`scenario_picture` then `save_picture`)."""
    return save_picture(scenario_picture(scenario, rows, paths, reference, colours, trajectories, tree), path)


# ---------------------------------------------------------------------------------------------
# One picture per map: all of its queries

MAP_LEGEND_QUERIES = 20  # up to this many queries are named one by one in the legend
QUERY_COLOURS = (
    "#1f77b4",
    "#ff7f0e",
    "#2ca02c",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#17becf",
    "#bcbd22",
    "#7f7f7f",
    "#393b79",
)


@dataclass(frozen=True)
class QueryLayer:
    """One query of a map: start and goal (metres), its reference path ``(K, 2)`` (the map's
    true optimum when stored, else the optimum on the circles; None when neither has one) and
    which of the two it is, and `trouble`: some planner failed, collided, touched or did not
    reach the goal on it (`needs_attention`), said in `verdict`."""

    name: str
    start: tuple[float, float]
    goal: tuple[float, float]
    path: np.ndarray | None
    path_kind: str
    trouble: bool
    verdict: str


@dataclass(frozen=True)
class MapPicture:
    """Everything a map-wide picture shows: the map (`MapImage`), its circle model (the first
    query's obstacles ``(N, 3)``, metres, and the planning inflation) and every query."""

    name: str
    map: MapImage
    obstacles: np.ndarray
    inflation: float
    queries: tuple[QueryLayer, ...] = ()


def query_layer(scenario: Scenario, rows: Sequence[RunResult], reference: dict | None) -> QueryLayer:
    """The `QueryLayer` of one map scenario from its rows and stored reference record."""
    true_line, _ = _reference_line(reference, "true_optimum", "true optimum")
    line, _ = _reference_line(reference, None, "optimum")
    chosen, kind = (true_line, "true optimum") if true_line is not None else (line, "optimum on the circles")
    trouble = needs_attention(rows)
    clean = sum(1 for r in rows if r.solved and not r.collides and not r.sim_touched)
    verdict = f"{clean}/{len(rows)} planners solved it cleanly"
    return QueryLayer(
        name=scenario.name,
        start=(float(scenario.start[0]), float(scenario.start[1])),
        goal=(float(scenario.goal[0]), float(scenario.goal[1])),
        path=chosen.points if chosen is not None else None,
        path_kind=kind if chosen is not None else "no path",
        trouble=trouble,
        verdict=verdict,
    )


def render_map(picture: MapPicture):
    """The matplotlib figure of a `MapPicture` (the caller closes it: `save_map_picture` does)."""
    plt = pyplot()
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    grid = load_map(picture.map)
    fig = None
    try:
        xs, ys = [], []
        for q in picture.queries:
            xs += [q.start[0], q.goal[0]]
            ys += [q.start[1], q.goal[1]]
        if grid is not None:
            known = known_extent(grid)
            xs += [known[0], known[2]]
            ys += [known[1], known[3]]
        elif len(picture.obstacles):
            reach = picture.obstacles[:, 2] + picture.inflation
            xs += [float((picture.obstacles[:, 0] - reach).min()), float((picture.obstacles[:, 0] + reach).max())]
            ys += [float((picture.obstacles[:, 1] - reach).min()), float((picture.obstacles[:, 1] + reach).max())]
        if not xs:
            xs, ys = [0.0, 1.0], [0.0, 1.0]
        pad = 0.03 * max(max(xs) - min(xs), max(ys) - min(ys), 1e-6)
        bounds = (min(xs) - pad, min(ys) - pad, max(xs) + pad, max(ys) + pad)
        box_w, box_h = axes_size(bounds[2] - bounds[0], bounds[3] - bounds[1])
        xmin, ymin, xmax, ymax = fill_box(bounds, box_w, box_h)
        fig, ax = _figure(plt, box_w, box_h)
        handles: list = []
        if grid is not None and picture.map is not None:
            draw_map(ax, grid, picture.map.unknown)
            handles += [
                Patch(facecolor=MAP_COLOURS[1], label="occupied (map)"),
                Patch(facecolor=MAP_COLOURS[2], label="unknown (map)"),
            ]
        _circles(ax, picture.obstacles, picture.inflation, light=True)
        if len(picture.obstacles):
            handles += [
                Patch(facecolor="#9e9e9e", edgecolor="#616161", alpha=0.55, label="circle model (physical)"),
                Patch(
                    facecolor="none",
                    edgecolor="#616161",
                    ls="--",
                    label=f"planning disk (r + {picture.inflation:.3g} m)",
                ),
            ]
        named = len(picture.queries) <= MAP_LEGEND_QUERIES
        for k, q in enumerate(picture.queries):
            colour = QUERY_COLOURS[k % len(QUERY_COLOURS)]
            label = f"{k + 1}: {q.name} ({q.verdict})" if named else None
            if q.path is not None:
                (line,) = ax.plot(q.path[:, 0], q.path[:, 1], color=colour, lw=1.4, zorder=4, gid=f"query:{q.name}")
            else:
                (line,) = ax.plot([], [], color=colour, lw=1.4, gid=f"query:{q.name}")
            if label:
                line.set_label(label)
                handles.append(line)
            edge = CONTACT_COLOUR if q.trouble else "black"
            ax.plot(*q.start, "o", color=colour, mec=edge, mew=1.4 if q.trouble else 0.6, ms=6, zorder=6)
            ax.plot(*q.goal, "*", color=colour, mec=edge, mew=1.2 if q.trouble else 0.5, ms=10, zorder=6)
            ax.annotate(str(k + 1), q.start, xytext=(4, 4), textcoords="offset points", fontsize=7, color=colour)
        kinds = sorted({q.path_kind for q in picture.queries if q.path is not None})
        if kinds:
            explained = f"each query's {' or '.join(kinds)}" + ("" if named else ", one colour per query")
            handles.append(Line2D([], [], color="#555555", lw=1.4, label=explained))
        handles += [
            Line2D([], [], ls="none", marker="o", color="#777777", mec="black", ms=6, label="start (numbered)"),
            Line2D([], [], ls="none", marker="*", color="#777777", mec="black", ms=10, label="goal"),
            Line2D(
                [],
                [],
                ls="none",
                marker="o",
                color="#777777",
                mec=CONTACT_COLOUR,
                mew=1.4,
                ms=6,
                label="red edge: a planner failed, collided or touched",
            ),
        ]
        ax.set_xlim(xmin, xmax)
        ax.set_ylim(ymin, ymax)
        ax.set_aspect("equal", adjustable="box")
        ax.grid(True, lw=0.3, alpha=0.4)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        troubled = sum(1 for q in picture.queries if q.trouble)
        ax.set_title(
            f"map {picture.name}: {len(picture.queries)} queries, {troubled} with a failure, collision or contact",
            fontsize=9,
        )
        legend = ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7, frameon=False)
        _fit_legend(fig, ax, legend, box_w, box_h)
        return fig
    except BaseException:
        if fig is not None:
            plt.close(fig)
        raise


def save_map_picture(picture: MapPicture, path: Path) -> Path:
    """Draw a `MapPicture` into the PNG `path` (`DPI`) and return `path`."""
    plt = pyplot()
    fig = render_map(picture)
    try:
        write_png(fig, path)
    finally:
        plt.close(fig)
    return path


def needs_attention(rows: Sequence[RunResult]) -> bool:
    """A scenario worth a picture under ``--plots failures``: some planner did not solve it,
    collided, touched in simulation or did not reach the goal."""
    return any(
        (not r.solved and r.status is not PlanStatus.NO_PATH)
        or r.collides
        or r.sim_touched
        or r.sim_status not in (SimStatus.SKIPPED, SimStatus.REACHED)
        for r in rows
    )
