"""Pictures of a closed-loop run (`archie_sim.sim.closed_loop.ClosedLoopOutcome`), top view.

`draw_closed_loop` writes one PNG: the true obstacles (grey; a map scenario's map image, whose
walls are what the sensor saw and the robot walked among), the obstacles known at the start
(green outline), the mapped circles at the end (blue outline), the hits of a few scans
(faint dots), every plan the robot followed (thin, lighter the older) and the executed
trajectory (black), start and goal. `animate_closed_loop` writes an animated GIF of the same
view over time: the map as it grows, the scan of the moment, the plan being followed (it
changes at each replan) and the trajectory so far.

matplotlib is imported inside the functions (Agg backend), never at module import.
Units: metres.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from archie_sim.report.scenario_plot import draw_map, pyplot

TRUE_COLOUR = "#b0b0b0"
KNOWN_COLOUR = "#2ca02c"
MAP_COLOUR = "#1f77b4"
PLAN_COLOUR = "#ff7f0e"
SCAN_COLOUR = "#d62728"


def _extent(scenario, loop) -> tuple[float, float, float, float]:
    xs = [scenario.start[0], scenario.goal[0], *loop.sim.trajectory[:, 1]]
    ys = [scenario.start[1], scenario.goal[1], *loop.sim.trajectory[:, 2]]
    for x, y, r in scenario.obstacles:
        xs += [x - r, x + r]
        ys += [y - r, y + r]
    pad = 0.5
    return min(xs) - pad, max(xs) + pad, min(ys) - pad, max(ys) + pad


def _circles(ax, circles, **style) -> None:
    from matplotlib.patches import Circle

    for x, y, r in np.asarray(circles, dtype=float).reshape(-1, 3):
        ax.add_patch(Circle((x, y), max(r, 1e-3), **style))


def _base(ax, scenario, loop, title: str) -> None:
    x0, x1, y0, y1 = _extent(scenario, loop)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=9)
    if scenario.map is not None:  # the walls, not the circle model
        draw_map(ax, scenario.map.load(), scenario.map.unknown)
    else:
        _circles(ax, scenario.obstacles, facecolor=TRUE_COLOUR, edgecolor="none", alpha=0.6)
    _circles(ax, loop.known, facecolor="none", edgecolor=KNOWN_COLOUR, linewidth=1.0)
    ax.plot(*scenario.start, "o", color="black", markersize=5)
    ax.plot(*scenario.goal, "*", color="black", markersize=9)


def _title(scenario, loop, planner: str) -> str:
    err = loop.map_error
    return (
        f"{scenario.name}, {planner}, closed loop: {loop.sim.status}, {len(loop.replans)} planning calls, "
        f"{err.circles} circles, {err.missed} missed"
    )


def draw_closed_loop(path, scenario, loop, planner: str = "", n_scans: int = 4) -> Path:
    """Write the closed-loop picture of `loop` (a run of `scenario`) to `path` (PNG)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 7), dpi=110)
    _base(ax, scenario, loop, _title(scenario, loop, planner))
    for k, scan in enumerate(_pick(loop.scans, n_scans)):
        hits = scan.hits()
        ax.plot(
            hits[:, 0],
            hits[:, 1],
            ".",
            color=SCAN_COLOUR,
            markersize=1.5,
            alpha=0.25,
            label="scans (a few)" if k == 0 else None,
        )
        ax.plot(scan.x, scan.y, "+", color=SCAN_COLOUR, alpha=0.5)
    _circles(ax, loop.mapped, facecolor="none", edgecolor=MAP_COLOUR, linewidth=0.8)
    n = len(loop.plans)
    for k, (_, points) in enumerate(loop.plans):
        ax.plot(
            points[:, 0],
            points[:, 1],
            "-",
            color=PLAN_COLOUR,
            linewidth=0.8,
            alpha=0.25 + 0.75 * (k + 1) / n,
            label="plans" if k == n - 1 else None,
        )
    trajectory = loop.sim.trajectory
    ax.plot(trajectory[:, 1], trajectory[:, 2], "-", color="black", linewidth=1.4, label="executed")
    ax.plot([], [], "o", markerfacecolor="none", markeredgecolor=MAP_COLOUR, label="mapped circles")
    if scenario.map is None:
        ax.plot([], [], "o", color=TRUE_COLOUR, label="true obstacles")
    ax.legend(loc="best", fontsize=7)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, bbox_inches="tight")
    plt.close(fig)
    return path


def _pick(items, n: int):
    if not items or n <= 0:
        return []
    index = np.unique(np.linspace(0, len(items) - 1, n).round().astype(int))
    return [items[i] for i in index]


class MapReplay:
    """The map of closed-loop run `loop` rebuilt scan by scan, with the run's mapper thresholds
    (the mapper is deterministic; the run mapped in the scene's local frame, this in the
    user's, so the circles agree with the run's to rounding)."""

    def __init__(self, loop) -> None:
        from planner.online_mapper import OnlineMapper

        self.mapper = OnlineMapper(loop.mapper)
        self.known = np.asarray(loop.known, dtype=float).reshape(-1, 3)
        self.scans = list(loop.scans)
        self.fed = 0  # scans added so far

    def until(self, t: float) -> np.ndarray:
        """The mapped circles ``(N, 3)`` after every scan up to time `t` (s)."""
        while self.fed < len(self.scans) and self.scans[self.fed].t <= t + 1e-9:
            scan = self.scans[self.fed]
            self.mapper.update((scan.x, scan.y), scan.angles, _without_known(scan, self.known, self.mapper.config))
            self.fed += 1
        return self.mapper.circles()


def animate_closed_loop(path, scenario, loop, planner: str = "", frames: int = 60, fps: int = 8) -> Path:
    """Write an animated GIF of `loop` to `path`: `frames` moments evenly over the run, the
    map at each rebuilt from the scans up to it (`MapReplay`)."""
    from matplotlib.animation import PillowWriter

    plt = pyplot()
    replay = MapReplay(loop)
    scans = replay.scans
    trajectory = loop.sim.trajectory
    end = float(trajectory[-1, 0])
    times = np.linspace(0.0, end, max(2, frames))
    fig, ax = plt.subplots(figsize=(6, 6), dpi=80)
    writer = PillowWriter(fps=fps)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with writer.saving(fig, str(path), dpi=80):
        for t in times:
            circles = replay.until(t)
            next_scan = replay.fed
            ax.clear()
            plans = [p for p in loop.plans if p[0] <= t + 1e-9]
            calls = sum(1 for r in loop.replans if r.t_s <= t + 1e-9)
            _base(ax, scenario, loop, f"{scenario.name}, {planner}, t = {t:5.1f} s, {calls} planning calls")
            if next_scan:
                hits = scans[next_scan - 1].hits()
                ax.plot(hits[:, 0], hits[:, 1], ".", color=SCAN_COLOUR, markersize=2, alpha=0.5)
            _circles(ax, circles, facecolor="none", edgecolor=MAP_COLOUR, linewidth=0.8)
            if plans:
                points = plans[-1][1]
                ax.plot(points[:, 0], points[:, 1], "-", color=PLAN_COLOUR, linewidth=1.2)
            k = int(np.searchsorted(trajectory[:, 0], t, side="right"))
            ax.plot(trajectory[:k, 1], trajectory[:k, 2], "-", color="black", linewidth=1.4)
            writer.grab_frame()
    plt.close(fig)
    return path


def _without_known(scan, known: np.ndarray, config) -> np.ndarray:
    """The scan's ranges with the hits on known obstacles dropped, as the run dropped them."""
    ranges = scan.ranges
    if not len(known):
        return ranges
    hit = np.isfinite(ranges)
    px = scan.x + ranges[hit] * np.cos(scan.angles[hit])
    py = scan.y + ranges[hit] * np.sin(scan.angles[hit])
    d = np.hypot(px[:, None] - known[None, :, 0], py[:, None] - known[None, :, 1]) - known[None, :, 2]
    on = (d <= config.pad + 2.0 * config.noise_m).any(axis=1)
    ranges = ranges.copy()
    ranges[np.flatnonzero(hit)[on]] = np.inf
    return ranges
