"""Render a simulated run into an animated GIF, headless (PyBullet's TinyRenderer + Pillow).

The run is replayed from its trajectory: for each frame the base is put at the recorded pose
and the scene rendered from a fixed oblique camera that sees start, goal and every obstacle.
The planned polyline (green) and the path walked so far (blue) are drawn over the image by
projecting them with the camera's own matrices. Units: metres, seconds (simulated).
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


def render_gif(
    scene,
    trajectory,
    planned,
    path,
    *,
    width: int = 320,
    height: int = 240,
    fps: float = 10.0,
    max_frames: int = 200,
) -> Path:
    """Write `path` (an animated GIF) showing `trajectory` ``(T, 4)`` (t, x, y, yaw) replayed
    in `scene`, with the `planned` polyline ``(K, 2)``. Frames every 1/fps simulated seconds
    (at most `max_frames`, spread evenly); the GIF plays at `fps`. Leaves the robot at the
    last pose."""
    from PIL import Image, ImageDraw

    pybullet = bullet.pybullet()

    path = Path(path)
    if path.suffix.lower() != ".gif":
        raise SimError(f"{path}: --video: expected a .gif file name")
    trajectory = np.asarray(trajectory, dtype=float).reshape(-1, 4)
    if len(trajectory) == 0:
        raise SimError(f"{path}: nothing to render (empty trajectory)")
    camera = frame_camera(scene.scenario, width, height, walls=getattr(scene, "walls", None))
    view = camera.view().T.reshape(-1).tolist()  # PyBullet wants column-major 16-lists
    projection = camera.projection().T.reshape(-1).tolist()
    planned_px = camera.pixels(np.column_stack([np.asarray(planned).reshape(-1, 2), np.full(len(planned), 0.01)]))
    walked_px = camera.pixels(np.column_stack([trajectory[:, 1:3], np.full(len(trajectory), 0.01)]))
    times = frame_times(float(trajectory[-1, 0]), fps, max_frames)
    rows = np.minimum(np.searchsorted(trajectory[:, 0], times), len(trajectory) - 1)
    frames = []
    for t, row in zip(times, rows):
        _, x, y, yaw = trajectory[row]
        scene.reset_pose(Pose(x, y, yaw))
        image = bullet.camera_image(scene.client, width, height, view, projection, pybullet.ER_TINY_RENDERER)
        frame = Image.fromarray(image.rgb)
        draw = ImageDraw.Draw(frame)
        draw.line([tuple(p) for p in planned_px], fill=(40, 170, 60), width=2)
        if row > 0:
            draw.line([tuple(p) for p in walked_px[: row + 1]], fill=(30, 80, 220), width=2)
        for (px, py), colour in ((planned_px[0], (40, 170, 60)), (planned_px[-1], (220, 40, 40))):
            draw.ellipse((px - 3, py - 3, px + 3, py + 3), outline=colour, width=2)
        draw.text((4, 4), f"{scene.scenario.name}  t = {t:5.1f} s", fill=(0, 0, 0))
        frames.append(frame.convert("P", palette=Image.ADAPTIVE, colors=64))
    path.parent.mkdir(parents=True, exist_ok=True)
    frames[0].save(
        path, save_all=True, append_images=frames[1:], duration=int(round(1000 / fps)), loop=0, optimize=True
    )
    return path
