"""The obstacles a range sensor ray-casts: the scene's static obstacles as triangle meshes in a
PyBullet client of their own.

Bullet's ray test against an implicit cylinder (`archie_sim.sim.scene`'s obstacle shapes) runs
a convex cast per ray and per cylinder whose bounding box the ray crosses, and it comes up short
by 2 to 5 mm; against a static triangle mesh it walks the mesh's bounding-volume tree and
intersects triangles exactly, several times faster (`docs/design-notes.md` has the
measurements). A `SensorWorld` therefore holds the same obstacles as the scene, built from the
same data, as the side walls of prisms `OBSTACLE_HEIGHT` tall standing on the ground: a cylinder
of radius r as a regular polygon with as many sides as keep every point of the polygon within
`MESH_TOL_M` of the circle (the polygon's vertices lie a little outside the circle and its
edges' midpoints a little inside, by the same amount), a map's wall box as its four faces. The
world holds nothing else (no robot, no ground), so a ray never sees the robot. It is for rays
only: the physics, contacts and clearance stay in the scene.

Units: metres; the scene's frame.
"""

from __future__ import annotations

import math

import numpy as np

from archie_sim.sim import bullet

MESH_TOL_M = 5e-5
"""Largest distance (m) between a cylinder and the polygon that stands for it."""
MIN_SIDES = 16
MAX_SIDES = 1024
MAX_VERTICES_PER_BODY = 60_000
"""Vertices of one mesh body (PyBullet refuses meshes above 131 072); more make more bodies."""
CULL_MARGIN_M = 1e-4
"""Metres added to the circle around each outline (`SensorWorld.fan_rays`): a ray whose line
passes farther than that from every outline's circle meets nothing."""


def polygon_sides(radius: float, tol: float = MESH_TOL_M) -> int:
    """Sides of the regular polygon within `tol` (m) of a circle of `radius` (m): the polygon
    of circumradius ``R`` deviates from the circle of radius ``R (1 + cos(pi/n)) / 2`` by
    ``R (1 - cos(pi/n)) / 2`` either way.

    >>> polygon_sides(0.5)
    158
    >>> polygon_sides(0.0)
    16
    """
    if radius <= 2 * tol:
        return MIN_SIDES
    n = math.ceil(math.pi / math.acos(1.0 - 2.0 * tol / radius))
    return int(min(MAX_SIDES, max(MIN_SIDES, n)))


def prism_walls(outline: np.ndarray, height: float) -> tuple[np.ndarray, np.ndarray]:
    """The side walls of a prism over a closed `outline` (``(n, 2)``, metres) from the ground to
    `height`: vertices ``(2n, 3)`` (bottom ring, then top ring) and triangles ``(2n, 3)``
    (indices into the vertices)."""
    n = len(outline)
    bottom = np.column_stack([outline, np.zeros(n)])
    top = np.column_stack([outline, np.full(n, float(height))])
    k = np.arange(n)
    k2 = (k + 1) % n
    triangles = np.vstack([np.column_stack([k, k2, n + k]), np.column_stack([k2, n + k2, n + k])])
    return np.vstack([bottom, top]), triangles


def cylinder_outline(x: float, y: float, r: float, tol: float = MESH_TOL_M) -> np.ndarray:
    """The polygon (counter-clockwise, ``(n, 2)``) within `tol` of the circle ``(x, y, r)``."""
    n = polygon_sides(r, tol)
    half = math.pi / n
    circumradius = 2.0 * r / (1.0 + math.cos(half))
    a = 2.0 * half * np.arange(n)
    return np.column_stack([x + circumradius * np.cos(a), y + circumradius * np.sin(a)])


def box_outline(x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
    """The rectangle ``[x0, x1] x [y0, y1]`` counter-clockwise."""
    return np.array([(x0, y0), (x1, y0), (x1, y1), (x0, y1)], dtype=float)


class SensorWorld:
    """A DIRECT PyBullet client holding `outlines` (closed polygons in the plane, metres) as
    static triangle-mesh prisms `height` tall; `cast` ray-tests in it. Use as a context manager
    or call `close()`."""

    def __init__(self, outlines, height: float) -> None:
        self._client = bullet.connect()
        self.bodies: list[int] = []
        outlines = [np.asarray(outline, dtype=float) for outline in outlines]
        self._around = _circles_around(outlines)
        try:
            self._build(outlines, float(height))
        except BaseException:
            self.close()
            raise
        self._ray_batch = self._client.rayTestBatch

    @classmethod
    def of_scene(cls, scene) -> SensorWorld:
        """The scene's obstacles: its map's wall boxes, or else its scenario's cylinders (their
        physical radii, a zero radius standing for 0.1 mm as in the scene)."""
        from archie_sim.sim.scene import OBSTACLE_HEIGHT

        if scene.walls is not None:
            outlines = [box_outline(*box) for box in np.asarray(scene.walls, dtype=float)]
        else:
            outlines = [cylinder_outline(x, y, max(r, 1e-4)) for x, y, r in scene.scenario.obstacles]
        return cls(outlines, OBSTACLE_HEIGHT)

    def _build(self, outlines: list[np.ndarray], height: float) -> None:
        pb = bullet.pybullet()
        c = self._client
        vertices: list[np.ndarray] = []
        triangles: list[np.ndarray] = []
        count = 0

        def flush() -> None:
            nonlocal vertices, triangles, count
            if not vertices:
                return
            shape = c.createCollisionShape(
                pb.GEOM_MESH,
                vertices=np.vstack(vertices).tolist(),
                indices=np.concatenate(triangles).astype(int).tolist(),
                flags=pb.GEOM_FORCE_CONCAVE_TRIMESH,
            )
            self.bodies.append(c.createMultiBody(0.0, shape, -1, (0.0, 0.0, 0.0)))
            vertices, triangles, count = [], [], 0

        for outline in outlines:
            v, t = prism_walls(np.asarray(outline, dtype=float), height)
            if count + len(v) > MAX_VERTICES_PER_BODY:
                flush()
            vertices.append(v)
            triangles.append((t + count).ravel())
            count += len(v)
        flush()

    def cast(self, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
        """The hit fraction of each ray from ``starts[k]`` to ``ends[k]`` (``(m, 3)`` each):
        where along the ray (0 at its start, 1 at its end) it first meets an obstacle; ``inf``
        where it meets none."""
        out = np.full(len(starts), np.inf)
        if not self.bodies or not len(starts):
            return out
        raw = self._ray_batch(starts.tolist(), ends.tolist(), numThreads=1)
        for k, hit in enumerate(raw):
            if hit[0] >= 0:
                out[k] = hit[2]
        return out

    def fan_rays(self, x: float, y: float, yaw: float, rays: int, reach: float) -> np.ndarray:
        """Indices ``k`` (sorted) of the rays of a fan from ``(x, y)`` at angles ``yaw + 2 pi k /
        rays`` (radians) that can meet an obstacle within `reach` (m): those whose direction
        lies, with one ray to spare on each side, within the angle that the circle around an
        outline (`CULL_MARGIN_M` added) subtends from ``(x, y)``. The others meet nothing, and
        `cast` need not be asked about them."""
        centres, radii = self._around
        every = np.arange(rays)
        if not len(radii) or rays < 1:
            return every[:0]
        d = np.hypot(centres[:, 0] - x, centres[:, 1] - y)
        near = np.flatnonzero(d - radii < reach)
        if not len(near):
            return every[:0]
        d, r = d[near], radii[near]
        if np.any(d <= r):  # inside a circle: any direction may meet it
            return every
        step = 2.0 * math.pi / rays
        bearing = np.arctan2(centres[near, 1] - y, centres[near, 0] - x)
        half = np.arcsin(r / d)
        first = np.floor((bearing - half - yaw) / step).astype(np.int64) - 1
        last = np.ceil((bearing + half - yaw) / step).astype(np.int64) + 1
        if np.any(last - first + 1 >= rays):
            return every
        marks = np.zeros(2 * rays + 1, dtype=np.int64)  # +1 at a window's start, -1 past its end
        start = np.mod(first, rays)
        np.add.at(marks, start, 1)
        np.add.at(marks, start + (last - first + 1), -1)
        inside = np.cumsum(marks[:-1])
        return np.flatnonzero((inside[:rays] + inside[rays:]) > 0)

    def close(self) -> None:
        if self._client is not None:
            try:
                self._client.disconnect()
            except Exception:  # noqa: BLE001 - the server is gone already (interpreter shutdown)
                pass
            self._client = None

    def __enter__(self) -> SensorWorld:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:  # a forgotten close() must not leak the physics server
        self.close()


def _circles_around(outlines: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Per outline a circle holding it: centred on its bounding box, through its farthest
    vertex, `CULL_MARGIN_M` added (``(n, 2)`` centres, ``(n,)`` radii, metres)."""
    if not outlines:
        return np.zeros((0, 2)), np.zeros(0)
    centres = np.array([(outline.min(axis=0) + outline.max(axis=0)) / 2.0 for outline in outlines])
    radii = np.array([np.max(np.hypot(*(outline - centre).T)) for outline, centre in zip(outlines, centres)])
    return centres, radii + CULL_MARGIN_M


__all__ = ["MESH_TOL_M", "SensorWorld", "box_outline", "cylinder_outline", "polygon_sides", "prism_walls"]
