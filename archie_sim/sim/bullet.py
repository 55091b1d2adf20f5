"""The PyBullet calls archie-sim uses, each wrapped once into small named values.

PyBullet returns positional tuples (a contact point is a 14-tuple); this module is the only
place that knows their indices. Everything else reads named fields. Values read every tick
are `NamedTuple`s (immutable and cheap to build); the others frozen dataclasses. Units are PyBullet's:
metres, radians, seconds, newtons. Every function takes the `BulletClient` explicitly: there
is no global client.

It is also the one module that imports ``pybullet`` (`pybullet()`, `bullet_client_class()`):
lazily, on first use, with the C library's ``pybullet build time: ...`` banner (written to
standard error on import, in every process) silenced. `fd_silenced` silences the C-level
output PyBullet writes elsewhere (``argv[0]=`` on standard output at connect).
"""

from __future__ import annotations

import contextlib
import functools
import os
import sys
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

__all__ = [
    "pybullet",
    "bullet_client_class",
    "connect",
    "fd_silenced",
    "BoundCalls",
    "ContactPoint",
    "JointInfo",
    "Aabb",
    "CameraImage",
    "closest_points",
    "joint_infos",
    "aabb",
    "camera_image",
]


def _flush_c_stdio() -> None:
    """Flush the C library's stdio buffers (text PyBullet printed but C has not written yet),
    so that it goes to the file descriptor in place now."""
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):  # no C library to talk to: nothing buffered we can reach
        pass


@contextlib.contextmanager
def fd_silenced(*fds: int):
    """Send what C code writes to the file descriptors `fds` (1: standard output, 2:
    standard error) to the null device while the block runs. Python's own streams are
    flushed first, C's buffers before the descriptors are restored."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (AttributeError, ValueError, OSError):  # closed or replaced stream
            pass
    saved = []
    try:
        for fd in fds:
            try:
                saved.append((fd, os.dup(fd)))
            except OSError:  # no such descriptor (embedded interpreters): nothing to silence
                continue
        with open(os.devnull, "w") as null:
            for fd, _ in saved:
                os.dup2(null.fileno(), fd)
            try:
                yield
            finally:
                _flush_c_stdio()
    finally:
        for fd, copy in saved:
            os.dup2(copy, fd)
            os.close(copy)


@functools.cache
def pybullet():
    """The ``pybullet`` module, imported once per process without its build-time banner."""
    with fd_silenced(1, 2):
        import pybullet as module
    return module


@functools.cache
def bullet_client_class():
    """``pybullet_utils.bullet_client.BulletClient`` (imported after `pybullet()`)."""
    pybullet()
    from pybullet_utils.bullet_client import BulletClient

    return BulletClient


def connect(gui: bool = False):
    """A new `BulletClient` (DIRECT, or GUI when `gui`), its ``argv[0]=`` line silenced;
    `archie_sim.errors.SimError` with one line when PyBullet refuses it."""
    from archie_sim.errors import SimError

    module = pybullet()
    mode = module.GUI if gui else module.DIRECT
    try:
        with fd_silenced(1):
            client = bullet_client_class()(connection_mode=mode)
    except module.error as exc:
        raise SimError(f"cannot start PyBullet ({'GUI' if gui else 'DIRECT'}): {exc}") from None
    if client._client < 0:  # GUI refused (e.g. one is open already)
        raise SimError(f"cannot start PyBullet ({'GUI' if gui else 'DIRECT'}): connection refused")
    return client


class ContactPoint(NamedTuple):
    """One point of a contact manifold (``getContactPoints``) or a closest-point query
    (``getClosestPoints``) between body A (link `link_a`) and body B (link `link_b`).
    `distance` is negative when the bodies penetrate; link -1 is a body's base."""

    body_a: int
    body_b: int
    link_a: int
    link_b: int
    position_on_a: tuple[float, float, float]
    position_on_b: tuple[float, float, float]
    normal_on_b: tuple[float, float, float]
    distance: float
    normal_force: float

    @classmethod
    def from_tuple(cls, raw) -> ContactPoint:
        return cls(
            raw[1], raw[2], raw[3], raw[4], tuple(raw[5]), tuple(raw[6]), tuple(raw[7]), float(raw[8]), float(raw[9])
        )


@dataclass(frozen=True)
class JointInfo:
    index: int
    name: str
    kind: int  # pybullet.JOINT_REVOLUTE, JOINT_PRISMATIC, JOINT_FIXED, ...
    link_name: str


@dataclass(frozen=True)
class Aabb:
    """World-frame axis-aligned bounding box of one link's collision geometry."""

    lower: tuple[float, float, float]
    upper: tuple[float, float, float]


@dataclass(frozen=True)
class CameraImage:
    """An RGB image, ``(height, width, 3)`` uint8."""

    rgb: np.ndarray


class BoundCalls:
    """A client's PyBullet functions with the client id bound once.

    `BulletClient` builds a new `functools.partial` on every attribute access; the control
    loop calls a handful of functions thousands of times, so it uses this cache instead. The
    functions of this module accept either a `BulletClient` or a `BoundCalls`."""

    def __init__(self, client) -> None:
        self._client = client

    def __getattr__(self, name: str):
        if name == "disconnect":
            raise AttributeError("disconnect through the BulletClient itself")
        function = getattr(self._client, name)
        setattr(self, name, function)
        return function


def closest_points(client, body_a: int, body_b: int, max_distance: float) -> list[ContactPoint]:
    """Closest points between two bodies, computed now; only pairs nearer than `max_distance`.
    (Used by the tests to inspect the model; the checker reads PyBullet's tuples directly.)"""
    raw = client.getClosestPoints(bodyA=body_a, bodyB=body_b, distance=max_distance)
    return [ContactPoint.from_tuple(r) for r in raw or ()]


def joint_infos(client, body: int) -> list[JointInfo]:
    infos = []
    for i in range(client.getNumJoints(body)):
        raw = client.getJointInfo(body, i)
        infos.append(JointInfo(index=raw[0], name=raw[1].decode(), kind=raw[2], link_name=raw[12].decode()))
    return infos


def aabb(client, body: int, link: int = -1) -> Aabb:
    """World-frame bounding box of one link (-1: the base). (Used by the tests of the model.)"""
    lower, upper = client.getAABB(body, link)
    return Aabb(tuple(lower), tuple(upper))


def camera_image(client, width: int, height: int, view, projection, renderer: int) -> CameraImage:
    raw = client.getCameraImage(width, height, viewMatrix=view, projectionMatrix=projection, renderer=renderer)
    w, h, rgba = raw[0], raw[1], raw[2]
    pixels = np.asarray(rgba, dtype=np.uint8).reshape(h, w, 4)
    return CameraImage(rgb=np.ascontiguousarray(pixels[:, :, :3]))
