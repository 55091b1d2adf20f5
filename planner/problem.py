"""The values that travel between planners: `Problem` (a `World` and a `Query`) in, `Plan` out.

Conventions used throughout `planner`: lengths in metres, angles in radians, angles measured
counter-clockwise from the +x axis, sweeps positive counter-clockwise. Arrays are float64 and
read-only once inside a value. Disks are the *planning* disks (physical radius already
inflated by the robot footprint and margin).
"""

from __future__ import annotations

import enum
import hashlib
import math
import threading
from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from planner.errors import ProblemError

TOL = 1e-9
"""The one geometric tolerance (metres). A path collides with a disk only where it comes
closer to the centre than ``R - TOL``; "blocked", "inside" and "touching" use the same value."""


class PlanStatus(str, enum.Enum):
    """Outcome of one planning call. The string values are the outward contract."""

    SOLVED = "solved"
    NO_PATH = "no_path"  # a complete planner proved that no path exists
    ABORTED = "aborted"  # the seed's step 4.1: every branch failed
    LIMIT = "limit"  # a node, depth or time cap was reached
    INVALID_START = "invalid_start"
    INVALID_GOAL = "invalid_goal"
    ERROR = "error"  # a bug; the message is kept

    def __str__(self) -> str:
        return self.value


def _point(value, what: str) -> np.ndarray:
    point = np.array(value, dtype=float).reshape(-1)
    if point.shape != (2,):
        raise ProblemError(f"{what} must be a point [x, y], got shape {np.shape(value)}")
    point.setflags(write=False)
    return point


def _disk_arrays(centres, radii) -> tuple[np.ndarray, np.ndarray]:
    centres = np.array(centres, dtype=float).reshape(-1, 2)
    radii = np.array(radii, dtype=float).reshape(-1)
    if centres.shape[0] != radii.shape[0]:
        raise ProblemError(f"{centres.shape[0]} centres but {radii.shape[0]} radii")
    if not (np.all(np.isfinite(centres)) and np.all(np.isfinite(radii))):
        raise ProblemError("disk centres and radii must be finite")
    if np.any(radii < 0):
        raise ProblemError("disk radii must not be negative")
    centres.setflags(write=False)
    radii.setflags(write=False)
    return centres, radii


@dataclass(frozen=True, eq=False)
class World:
    """N planning disks (centres ``(N, 2)``, radii ``(N,)``, metres) and what planners derive
    from them once (OMPL's space information, without the query).

    Disks may overlap, nest or coincide. `derived` keeps structures built from the disks
    (reductions, spatial indexes, clusters) for every later query on the same world; `World.of`
    returns one shared instance per distinct disk content in a process, so that two problems
    read from two files with the same obstacles share those structures. A world pickles as
    its disks (the derived structures are rebuilt where needed).

    `origin` (metres, default `local_origin` of the disks) is the origin of the world's local
    frame, where planners plan (`local` is the world in that frame, `in_local_frame` the way
    back to the user's).
    """

    centres: np.ndarray
    radii: np.ndarray
    origin: np.ndarray = None  # type: ignore[assignment]  # None: `local_origin` of the disks
    _derived: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        centres, radii = _disk_arrays(self.centres, self.radii)
        object.__setattr__(self, "centres", centres)
        object.__setattr__(self, "radii", radii)
        origin = local_origin(centres, radii) if self.origin is None else _point(self.origin, "origin")
        origin.setflags(write=False)
        object.__setattr__(self, "origin", origin)

    @classmethod
    def of(cls, centres, radii) -> World:
        """The process's shared world with these disks (made on first use; a small bounded
        cache keyed by the disks' bytes)."""
        centres, radii = _disk_arrays(centres, radii)
        data = centres.tobytes() + radii.tobytes()
        key = (len(radii), hashlib.blake2b(data, digest_size=16).digest())
        with _WORLDS_LOCK:
            world = _WORLDS.get(key)
            if world is not None and world.centres.tobytes() + world.radii.tobytes() == data:
                _WORLDS.move_to_end(key)
                return world
            world = cls(centres, radii)
            _WORLDS[key] = world
            while len(_WORLDS) > WORLD_CACHE_SIZE:
                _WORLDS.popitem(last=False)
            return world

    @classmethod
    def from_disks(cls, disks) -> World:
        """`World.of` from an ``(N, 3)`` array-like of ``[x, y, R]`` rows."""
        disks = np.array(disks, dtype=float).reshape(-1, 3)
        return cls.of(disks[:, :2], disks[:, 2])

    def __reduce__(self):
        return (_world, (np.array(self.centres), np.array(self.radii), np.array(self.origin)))

    @property
    def shifted(self) -> bool:
        """The world's local frame differs from the user's (`origin` is not zero)."""
        return bool(np.any(self.origin != 0.0))

    @property
    def local(self) -> World:
        """This world in its local frame: centres minus `origin` (exact subtractions), origin
        zero; the world itself when `origin` is zero. Made once and kept."""
        if not self.shifted:
            return self
        return self.derived("local", lambda w: World(w.centres - w.origin, w.radii, origin=np.zeros(2)))

    @property
    def n_disks(self) -> int:
        return int(self.radii.shape[0])

    @property
    def disks(self) -> np.ndarray:
        """``(N, 3)`` array of ``[x, y, R]`` rows (a copy)."""
        return np.column_stack([self.centres, self.radii]) if self.n_disks else np.zeros((0, 3))

    def derived(self, key, builder):
        """The structure named `key` built from this world: ``builder(world)`` on the first
        call, the same object on every later one. Builders must depend on the disks and on
        `key` only (never on a query), and what they return is shared by every query."""
        try:
            return self._derived[key]
        except KeyError:
            value = builder(self)
            return self._derived.setdefault(key, value)

    def inside(self, point) -> bool:
        """True when `point` is closer to some centre than that disk's radius minus `TOL`
        (touching a boundary is not inside), or not finite."""
        point = np.asarray(point, dtype=float)
        if not np.all(np.isfinite(point)):
            return True
        if self.n_disks == 0:
            return False
        distances = np.hypot(*(self.centres - point).T)
        return bool(np.any(distances < self.radii - TOL))


def _world(centres, radii, origin) -> World:
    world = World.of(centres, radii)
    return world if np.array_equal(world.origin, origin) else World(centres, radii, origin=origin)


def local_origin(centres, radii) -> np.ndarray:
    """The origin of the local frame of disks ``centres (N, 2)``, ``radii (N,)`` (metres): the
    centre of their bounding box snapped to a multiple of ``2^k``, the smallest power of two at
    least 16 times the box's larger side (zero without disks).

    Planners plan in that frame (coordinates of the order of the map's size, whatever the
    user's offset) and report in the user's. The snapping makes every ``centre - origin``
    exact and keeps the origin at zero for a map that already lies near zero (within 8 times
    its size), so such maps are planned in the user's own coordinates."""
    centres = np.asarray(centres, dtype=float).reshape(-1, 2)
    radii = np.asarray(radii, dtype=float).reshape(-1)
    if len(radii) == 0:
        return np.zeros(2)
    lo = (centres - radii[:, None]).min(axis=0)
    hi = (centres + radii[:, None]).max(axis=0)
    extent = float(np.max(hi - lo))
    if not extent < 1e300:
        return np.zeros(2)
    step = math.ldexp(1.0, math.ceil(math.log2(max(extent, 1e-6))) + 4)
    centre = 0.5 * lo + 0.5 * hi
    return np.round(centre / step) * step + 0.0


WORLD_CACHE_SIZE = 16
"""How many distinct worlds a process keeps (least recently used first out)."""
_WORLDS: OrderedDict[tuple, World] = OrderedDict()
_WORLDS_LOCK = threading.Lock()


@dataclass(frozen=True, eq=False)
class Query:
    """A start and a goal (metres): what is asked of a world (OMPL's problem definition).
    Either may be anywhere, also inside a disk or not finite."""

    start: np.ndarray
    goal: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", _point(self.start, "start"))
        object.__setattr__(self, "goal", _point(self.goal, "goal"))


@dataclass(frozen=True, eq=False, init=False)
class Problem:
    """One query on one world: what a planner is given.

    ``Problem(start, goal, centres, radii)`` (the world made or found with `World.of`) or
    ``Problem(world=..., query=...)``. The read-only views `start`, `goal`, `centres`, `radii`
    are the query's and the world's arrays. Start and goal may be anywhere (also inside a disk
    or non-finite): planners report that through `endpoint_status`, never by raising.
    """

    world: World
    query: Query

    def __init__(self, start=None, goal=None, centres=None, radii=None, *, world=None, query=None) -> None:
        if query is None:
            query = Query(start, goal)
        elif start is not None or goal is not None:
            raise ProblemError("give either start and goal or a query, not both")
        if world is None:
            world = World.of(np.zeros((0, 2)) if centres is None else centres, np.zeros(0) if radii is None else radii)
        elif centres is not None or radii is not None:
            raise ProblemError("give either centres and radii or a world, not both")
        object.__setattr__(self, "world", world)
        object.__setattr__(self, "query", query)

    @classmethod
    def from_disks(cls, start, goal, disks) -> Problem:
        """Build from an ``(N, 3)`` array-like of ``[x, y, R]`` rows."""
        query = Query(start, goal)
        return cls(world=World.from_disks(disks), query=query)

    def __reduce__(self):
        return (_problem, (self.world, self.query))

    @property
    def start(self) -> np.ndarray:
        return self.query.start

    @property
    def goal(self) -> np.ndarray:
        return self.query.goal

    @property
    def centres(self) -> np.ndarray:
        return self.world.centres

    @property
    def radii(self) -> np.ndarray:
        return self.world.radii

    @property
    def n_disks(self) -> int:
        return self.world.n_disks

    @property
    def disks(self) -> np.ndarray:
        """``(N, 3)`` array of ``[x, y, R]`` rows (a copy)."""
        return self.world.disks

    @property
    def origin(self) -> np.ndarray:
        """The origin of the world's local frame in the user's (metres)."""
        return self.world.origin

    def local(self) -> Problem:
        """The problem in the world's local frame (start, goal and centres minus `origin`);
        the problem itself when the origin is zero."""
        if not self.world.shifted:
            return self
        origin = self.world.origin
        return Problem(world=self.world.local, query=Query(self.start - origin, self.goal - origin))

    def inside(self, point) -> bool:
        """True when `point` is closer to some centre than that disk's radius minus `TOL`
        (touching a boundary is not inside), or not finite."""
        return self.world.inside(point)

    def endpoint_status(self) -> PlanStatus | None:
        """`INVALID_START` / `INVALID_GOAL` when an end point is inside a disk or not finite,
        else None. Every planner calls this first."""
        if self.inside(self.start):
            return PlanStatus.INVALID_START
        if self.inside(self.goal):
            return PlanStatus.INVALID_GOAL
        return None


def _problem(world: World, query: Query) -> Problem:
    return Problem(world=world, query=query)


def in_local_frame(problem: Problem, solve) -> Plan:
    """``solve(problem)`` planned in the world's local frame and reported in the user's:
    waypoints and pieces moved back by the origin, the end points exactly the user's start and
    goal, lengths and stats as planned (lengths do not depend on the frame)."""
    if not problem.world.shifted:
        return solve(problem)
    local = problem.local()
    plan = solve(local)
    return plan.moved(problem.world.origin, ends=(local.start, local.goal, problem.start, problem.goal))


@dataclass(frozen=True, eq=False)
class Segment:
    """A straight piece of a path from `a` to `b` (metres)."""

    a: np.ndarray
    b: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "a", _point(self.a, "segment start"))
        object.__setattr__(self, "b", _point(self.b, "segment end"))

    @property
    def length(self) -> float:
        return float(math.hypot(*(self.b - self.a)))


@dataclass(frozen=True, eq=False)
class Arc:
    """A piece of a path along a circle: centre, radius (metres), start angle and signed sweep
    (radians; positive is counter-clockwise). Sweeps may exceed pi."""

    centre: np.ndarray
    radius: float
    start_angle: float
    sweep: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre", _point(self.centre, "arc centre"))

    @property
    def length(self) -> float:
        return float(self.radius * abs(self.sweep))

    def point_at(self, angle: float) -> np.ndarray:
        return self.centre + self.radius * np.array([math.cos(angle), math.sin(angle)])

    @property
    def a(self) -> np.ndarray:
        return self.point_at(self.start_angle)

    @property
    def b(self) -> np.ndarray:
        return self.point_at(self.start_angle + self.sweep)


Piece = Segment | Arc


def _moved_piece(piece: Piece, offset: np.ndarray) -> Piece:
    if isinstance(piece, Segment):
        return Segment(piece.a + offset, piece.b + offset)
    return Arc(piece.centre + offset, piece.radius, piece.start_angle, piece.sweep)


def polyline_length(points) -> float:
    """Total length of a polyline given as a ``(K, 2)`` array (metres). `leg_length` is its
    plain-Python form."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(points) < 2:
        return 0.0
    return float(np.sum(np.hypot(*np.diff(points, axis=0).T)))


def leg_length(x, points) -> float:
    """`polyline_length` of the polyline from `x` ``(2,)`` through `points` ``(K, 2)``
    (metres), in plain Python for the few points of a search step, where numpy's per-call
    overhead dominates. Summed leg after leg, so it may differ from `polyline_length` (which
    sums pairwise) in the last bits."""
    px, py = float(x[0]), float(x[1])
    total = 0.0
    rows = points.tolist() if isinstance(points, np.ndarray) else np.asarray(points, dtype=float).tolist()
    for qx, qy in rows:
        total += math.hypot(qx - px, qy - py)
        px, py = qx, qy
    return total


EMPTY_WAYPOINTS = np.zeros((0, 2))
EMPTY_WAYPOINTS.setflags(write=False)


@dataclass(frozen=True, eq=False)
class Plan:
    """What a planner returns.

    - `waypoints`: ``(K, 2)`` polyline to follow, from start to goal (empty unless solved).
      For planners whose exact path has arcs, this is a polyline whose segments stay outside
      every disk (arcs replaced by circumscribed polygon pieces).
    - `length`: exact length of the planner's path in metres (of `pieces` when given, else of
      `waypoints`); None unless solved.
    - `pieces`: the exact path as `Segment` and `Arc` values, where the planner has one.
    - `stats`: planner-specific counts (nodes expanded, ...), JSON-serialisable.
    - `message`: why it failed, for `ERROR`, `LIMIT` and friends.
    """

    status: PlanStatus
    waypoints: np.ndarray = field(default_factory=lambda: EMPTY_WAYPOINTS)
    length: float | None = None
    pieces: tuple[Piece, ...] = ()
    stats: Mapping[str, object] = field(default_factory=dict)
    message: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "status", PlanStatus(self.status))
        waypoints = np.array(self.waypoints, dtype=float).reshape(-1, 2)
        waypoints.setflags(write=False)
        object.__setattr__(self, "waypoints", waypoints)
        object.__setattr__(self, "pieces", tuple(self.pieces))
        object.__setattr__(self, "stats", dict(self.stats))
        if self.status is PlanStatus.SOLVED:
            if len(waypoints) < 2:
                raise ProblemError("a solved plan needs at least two waypoints")
            if self.length is None:
                length = sum(p.length for p in self.pieces) if self.pieces else polyline_length(waypoints)
                object.__setattr__(self, "length", float(length))
        else:
            object.__setattr__(self, "length", None)

    @property
    def solved(self) -> bool:
        return self.status is PlanStatus.SOLVED

    def moved(self, offset, ends=None) -> Plan:
        """The plan translated by `offset` ``(2,)`` (metres): waypoints and pieces moved, length
        and stats kept. `ends` ``(a, b, a2, b2)``: a first waypoint equal to `a` becomes `a2`
        exactly, a last one equal to `b` becomes `b2` (the start and goal in both frames)."""
        offset = np.asarray(offset, dtype=float).reshape(2)
        waypoints = self.waypoints + offset
        if ends is not None and len(waypoints):
            a, b, a2, b2 = ends
            if np.array_equal(self.waypoints[0], a):
                waypoints[0] = a2
            if np.array_equal(self.waypoints[-1], b):
                waypoints[-1] = b2
        pieces = tuple(_moved_piece(piece, offset) for piece in self.pieces)
        return Plan(self.status, waypoints, self.length, pieces, self.stats, self.message)

    @classmethod
    def failed(cls, status: PlanStatus, message: str = "", **stats) -> Plan:
        return cls(status=status, message=message, stats=stats)
