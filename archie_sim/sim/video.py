"""Render a simulated run into an animated GIF, headless (PyBullet's TinyRenderer + Pillow).

The run is replayed from its trajectory: for each frame the base is put at the recorded pose
and the scene rendered from a fixed oblique camera that sees start, goal and every obstacle.
The planned polyline (green) and the path walked so far (blue) are drawn over the image by
projecting them with the camera's own matrices, with a legend; from the first contact on, a red
ring of the footprint radius marks where the robot touched. Size and frame rate are options
(``archie-sim run --video-size WxH --video-fps N``). Units: metres, seconds (simulated).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from archie_sim.errors import SimError
from archie_sim.sim import bullet
from archie_sim.sim.scene import Pose


@dataclass(frozen=True)
class Camera:
    """A look-at camera: eye and target (m), vertical field of view (degrees), image size (px)."""

    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    fov_deg: float
    width: int
    height: int
    near: float = 0.05
    far: float = 100.0

    def view(self) -> np.ndarray:
        """4x4 world-to-camera matrix (OpenGL convention, camera looks along -z)."""
        eye, target = np.array(self.eye), np.array(self.target)
        forward = target - eye
        forward /= np.linalg.norm(forward)
        right = np.cross(forward, (0.0, 0.0, 1.0))
        right /= np.linalg.norm(right)
        up = np.cross(right, forward)
        m = np.eye(4)
        m[0, :3], m[1, :3], m[2, :3] = right, up, -forward
        m[:3, 3] = -m[:3, :3] @ eye
        return m

    def projection(self) -> np.ndarray:
        """4x4 perspective projection (OpenGL convention)."""
        f = 1.0 / math.tan(math.radians(self.fov_deg) / 2.0)
        aspect = self.width / self.height
        n, fa = self.near, self.far
        m = np.zeros((4, 4))
        m[0, 0], m[1, 1] = f / aspect, f
        m[2, 2], m[2, 3] = (fa + n) / (n - fa), 2 * fa * n / (n - fa)
        m[3, 2] = -1.0
        return m

    def pixels(self, points_xyz) -> np.ndarray:
        """Image coordinates ``(N, 2)`` (px, origin top-left) of world points ``(N, 3)``."""
        pts = np.asarray(points_xyz, dtype=float).reshape(-1, 3)
        homo = np.column_stack([pts, np.ones(len(pts))])
        clip = homo @ (self.projection() @ self.view()).T
        ndc = clip[:, :2] / clip[:, 3:4]
        return np.column_stack([(ndc[:, 0] + 1) / 2 * self.width, (1 - ndc[:, 1]) / 2 * self.height])


def frame_camera(scenario, width: int, height: int, fov_deg: float = 50.0, walls=None) -> Camera:
    """An oblique camera from the south (looking north, 65 degrees down) that fits the
    scenario's start, goal and obstacles, or, for a map scenario without obstacles (circles),
    its map's `walls` (``(K, 4)`` boxes)."""
    xs = [scenario.start[0], scenario.goal[0]]
    ys = [scenario.start[1], scenario.goal[1]]
    if walls is not None and len(walls) and not scenario.obstacles:
        xs += [float(walls[:, 0].min()), float(walls[:, 2].max())]
        ys += [float(walls[:, 1].min()), float(walls[:, 3].max())]
    else:
        for x, y, r in scenario.obstacles:
            xs += [x - r, x + r]
            ys += [y - r, y + r]
    cx, cy = (min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2
    half = max(max(xs) - min(xs), (max(ys) - min(ys)) * width / height, 2.0) / 2 + 0.6
    distance = half / math.tan(math.radians(fov_deg) * (width / height) / 2) * 1.3
    pitch = math.radians(65.0)
    eye = (cx, cy - distance * math.cos(pitch), distance * math.sin(pitch))
    return Camera(eye=eye, target=(cx, cy, 0.0), fov_deg=fov_deg, width=width, height=height)


def frame_times(duration_s: float, fps: float, max_frames: int) -> np.ndarray:
    """Simulated times of the frames: every 1/fps s, spread wider to stay within max_frames."""
    if duration_s <= 0:
        return np.zeros(1)
    count = min(max_frames, int(duration_s * fps) + 1)
    return np.linspace(0.0, duration_s, max(count, 2))


PLANNED_COLOUR = (40, 170, 60)
WALKED_COLOUR = (30, 80, 220)
GOAL_COLOUR = (220, 40, 40)
CONTACT_COLOUR = (230, 0, 200)  # magenta: the obstacles render red
DEFAULT_SIZE = (640, 480)
DEFAULT_FPS = 10.0


@dataclass(frozen=True)
class Shape:
    """One thing drawn over a frame: ``line`` (`points` a polyline), ``ring`` (`points` a
    closed outline), ``dot`` (`points` one centre, `size` its radius) or ``text`` (`points` its
    top-left corner, `text`), in image pixels, with an RGB `colour` and a `width` (px)."""

    kind: str
    points: tuple
    colour: tuple[int, int, int]
    width: int = 1
    size: float = 0.0
    text: str = ""


def _ring(camera: Camera, x: float, y: float, radius: float, sides: int = 28) -> tuple:
    angles = np.linspace(0.0, 2 * math.pi, sides + 1)
    circle = np.column_stack([x + radius * np.cos(angles), y + radius * np.sin(angles), np.full(sides + 1, 0.01)])
    return tuple(map(tuple, camera.pixels(circle)))


def frame_shapes(
    camera: Camera,
    name: str,
    t: float,
    planned_px: np.ndarray,
    walked_px: np.ndarray,
    contact: tuple[float, float, float] | None,
    footprint_radius: float,
) -> list[Shape]:
    """What is drawn over the frame at simulated time `t` (s): the planned polyline, the path
    walked so far (`walked_px`, image pixels), start and goal, from the first contact on
    (`contact` = x, y, t of the base, metres and seconds) a red ring of the footprint radius
    where the robot first touched, the title line and a legend of every line and mark."""
    scale = max(1, round(camera.height / 240))
    shapes = [Shape("line", tuple(map(tuple, planned_px)), PLANNED_COLOUR, 2 * scale)]
    if len(walked_px) > 1:
        shapes.append(Shape("line", tuple(map(tuple, walked_px)), WALKED_COLOUR, 2 * scale))
    shapes.append(Shape("dot", (tuple(planned_px[0]),), PLANNED_COLOUR, 2 * scale, 3 * scale))
    shapes.append(Shape("dot", (tuple(planned_px[-1]),), GOAL_COLOUR, 2 * scale, 3 * scale))
    title = f"{name}  t = {t:5.1f} s"
    if contact is not None and t >= contact[2] - 1e-9:
        shapes.append(Shape("ring", _ring(camera, contact[0], contact[1], footprint_radius), CONTACT_COLOUR, 2 * scale))
        title += f"   CONTACT at t = {contact[2]:.2f} s"
    shapes.append(Shape("text", (4 * scale, 4 * scale), (0, 0, 0), text=title, size=11 * scale))
    legend = [
        ("line", PLANNED_COLOUR, "planned path"),
        ("line", WALKED_COLOUR, "walked so far"),
        ("dot", PLANNED_COLOUR, "start"),
        ("dot", GOAL_COLOUR, "goal"),
    ]
    if contact is not None:
        legend.append(("ring", CONTACT_COLOUR, "first contact (footprint)"))
    row_h = 13 * scale
    top = camera.height - row_h * len(legend) - 4 * scale
    for k, (kind, colour, text) in enumerate(legend):
        x0, y0 = 6 * scale, top + k * row_h + row_h // 2
        if kind == "line":
            shapes.append(Shape("line", ((x0, y0), (x0 + 14 * scale, y0)), colour, 2 * scale))
        elif kind == "dot":
            shapes.append(Shape("dot", ((x0 + 7 * scale, y0),), colour, 2 * scale, 3 * scale))
        else:
            r = 5 * scale
            ring = tuple(
                (x0 + 7 * scale + r * math.cos(a), y0 + r * math.sin(a)) for a in np.linspace(0, 2 * math.pi, 17)
            )
            shapes.append(Shape("ring", ring, colour, scale))
        shapes.append(Shape("text", (x0 + 20 * scale, y0 - 6 * scale), (0, 0, 0), text=text, size=10 * scale))
    return shapes


def _font(size: float):
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1: one bitmap size
        return ImageFont.load_default()


def _draw(draw, shapes: list[Shape]) -> None:
    for shape in shapes:
        if shape.kind == "line":
            draw.line(list(shape.points), fill=shape.colour, width=shape.width)
        elif shape.kind == "ring":
            draw.line(list(shape.points), fill=shape.colour, width=shape.width, joint="curve")
        elif shape.kind == "dot":
            (x, y), r = shape.points[0], shape.size
            draw.ellipse((x - r, y - r, x + r, y + r), outline=shape.colour, width=shape.width)
        elif shape.kind == "text":
            draw.text(shape.points, shape.text, fill=shape.colour, font=_font(shape.size))


def render_gif(
    scene,
    trajectory,
    planned,
    path,
    *,
    width: int = DEFAULT_SIZE[0],
    height: int = DEFAULT_SIZE[1],
    fps: float = DEFAULT_FPS,
    max_frames: int = 200,
    contact_s: float | None = None,
) -> Path:
    """Write `path` (an animated GIF of `width` x `height` px) showing `trajectory` ``(T, 4)``
    (t, x, y, yaw) replayed in `scene`, with the `planned` polyline ``(K, 2)`` and, from the
    simulated time `contact_s` of the first contact on, a red ring where the robot touched
    (`frame_shapes`). Frames every 1/fps simulated seconds (at most `max_frames`, spread
    evenly); the GIF plays at `fps`. Leaves the robot at the last pose."""
    from PIL import Image, ImageDraw

    pybullet = bullet.pybullet()

    path = Path(path)
    if path.suffix.lower() != ".gif":
        raise SimError(f"{path}: --video: expected a .gif file name")
    if not (isinstance(width, int) and isinstance(height, int) and 16 <= width <= 4096 and 16 <= height <= 4096):
        raise SimError(f"{path}: --video-size: expected WIDTHxHEIGHT of 16 to 4096 pixels each, got {width}x{height}")
    if not (isinstance(fps, (int, float)) and 0 < fps <= 100):
        raise SimError(f"{path}: --video-fps: expected a frame rate in (0, 100], got {fps!r}")
    trajectory = np.asarray(trajectory, dtype=float).reshape(-1, 4)
    if len(trajectory) == 0:
        raise SimError(f"{path}: nothing to render (empty trajectory)")
    camera = frame_camera(scene.scenario, width, height, walls=scene.walls)
    view = camera.view().T.reshape(-1).tolist()  # PyBullet wants column-major 16-lists
    projection = camera.projection().T.reshape(-1).tolist()
    planned_px = camera.pixels(np.column_stack([np.asarray(planned).reshape(-1, 2), np.full(len(planned), 0.01)]))
    walked_px = camera.pixels(np.column_stack([trajectory[:, 1:3], np.full(len(trajectory), 0.01)]))
    contact = None
    if contact_s is not None:
        k = min(int(np.searchsorted(trajectory[:, 0], contact_s - 1e-9)), len(trajectory) - 1)
        contact = (float(trajectory[k, 1]), float(trajectory[k, 2]), float(contact_s))
    footprint = scene.footprint_radius
    times = frame_times(float(trajectory[-1, 0]), fps, max_frames)
    if contact is not None:  # the contact's own tick is one of the frames
        times = np.union1d(times, [min(contact[2], float(trajectory[-1, 0]))])
    rows = np.minimum(np.searchsorted(trajectory[:, 0], times), len(trajectory) - 1)
    frames = []
    for t, row in zip(times, rows):
        _, x, y, yaw = trajectory[row]
        scene.reset_pose(Pose(x, y, yaw))
        image = bullet.camera_image(scene.client, width, height, view, projection, pybullet.ER_TINY_RENDERER)
        frame = Image.fromarray(image.rgb)
        shapes = frame_shapes(
            camera, scene.scenario.name, float(t), planned_px, walked_px[: row + 1], contact, footprint
        )
        _draw(ImageDraw.Draw(frame), shapes)
        frames.append(frame.convert("P", palette=Image.ADAPTIVE, colors=64))
    path.parent.mkdir(parents=True, exist_ok=True)
    frames[0].save(
        path, save_all=True, append_images=frames[1:], duration=int(round(1000 / fps)), loop=0, optimize=True
    )
    return path
