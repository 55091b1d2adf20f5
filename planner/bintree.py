"""`bintree`: the seed's binary-tree obstacle-avoidance planner, faithful, flaws included.

The seed's steps (section 6.3.2; `docs/algorithm.md` gives the clean reading):

1. The root is ``(S, -, 0, id 1, level 1)``: waypoint, centre of the avoided obstacle,
   incremental path length, id, level.
2. Level by level, for every open leaf X: if no planning disk blocks the segment X -> G
   (distance from its centre below ``R - TOL``), the leaf is *complete*, with total length
   ``length + |G - X|``. Otherwise, among the blocking disks take the one whose centre is
   closest to X, compute its two avoidance waypoints (`planner.avoidance`: ``k = 0`` left,
   ``k = 1`` right, seen from X looking toward G) and add them as children with ids from
   equation (93) (`planner.tree_ids`) and length ``length + |P - X|``. A child whose
   waypoint lies inside any planning disk (``|P - C| < R - TOL``) is deleted [3.4].
3. When every leaf is complete or dead, the complete leaf with the shortest total is read
   back *through its id* (the seed's backtracking steps: the ancestors' ids computed from the
   leaf's id and level, then a walk down from the root taking the left or right child by
   ``k``); if no leaf is complete the planning is `aborted` (step 4.1).

Reproduced flaws (do not fix them here; `bintree-plus` does):

- The new leg X -> waypoint is never checked against the other disks: paths may cross disks
  (`planner.check.polyline_clearance` reports it).
- One waypoint per avoided disk overshoots (the seed's Figure 93 detour).
- Parallel tangents (swept arc exactly 180 degrees): that child is dropped (counted in
  ``stats["parallel"]``), never NaN; beyond 180 degrees the waypoint lands on the far side.
- The tree grows without bound (fig91's branches cycle forever at 0.7 m): `max_nodes` and
  `max_depth` cap it with status `limit`. A leaf inside its chosen disk (no tangent) gets no
  children; nothing raises.

Metres throughout. The whole level is processed at once with numpy (blocking tests, the
choice of disk, waypoints and the inside test are ``(leaves, disks)`` arrays).
"""

from __future__ import annotations

import enum
import math
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from typing import ClassVar

import numpy as np

from planner.avoidance import Avoider
from planner.geometry import segments_enter_disks
from planner.problem import TOL, Plan, PlanStatus, Problem, in_local_frame
from planner.tree_ids import ROOT_ID, ROOT_LEVEL, child_id, ids_from_root, parent_of

_INT64_MAX = 2**63 - 1


class NodeState(enum.IntEnum):
    """What became of a node."""

    OPEN = 0  # not processed: a cap stopped the growth first
    COMPLETE = 1  # nothing blocks its leg to the goal: a finished path
    EXPANDED = 2  # blocked; has at least one child
    FAILED = 3  # blocked; every child was deleted or could not be computed (a dead end)


@dataclass(frozen=True)
class TreeNode:
    """One node of the seed's tree, as the seed stores it.

    `waypoint` (metres), `avoided`: centre of the obstacle this waypoint avoids (None at the
    root), `length`: path length from the start to `waypoint` (metres, summed leg by leg),
    `id` and `level` (the key is ``(id, level)``), `state`, and `total` (``length + |G - P|``
    for a complete node, else None). `parent` (the parent's key) is stored for
    cross-checking only: the planner never follows it.
    """

    waypoint: tuple[float, float]
    avoided: tuple[float, float] | None
    length: float
    id: int
    level: int
    state: NodeState = NodeState.OPEN
    total: float | None = None
    parent: tuple[int, int] | None = field(default=None, compare=False)

    @property
    def key(self) -> tuple[int, int]:
        return (self.id, self.level)


@dataclass(frozen=True, eq=False)
class TreeLevel:
    """All nodes of one level, as arrays in increasing id order (M nodes).

    `waypoints` ``(M, 2)``, `avoided` ``(M,)`` disk index (-1 at the root), `lengths`
    ``(M,)``, `ids` ``(M,)`` (int64, or Python ints in an object array once they outgrow 63
    bits), `sides` ``(M,)`` (k), `states` ``(M,)`` (`NodeState`), `totals` ``(M,)`` (inf
    unless complete), `parents` ``(M,)`` row of the parent in the previous level (-1 at the
    root; for cross-checking only).
    """

    level: int
    waypoints: np.ndarray
    avoided: np.ndarray
    lengths: np.ndarray
    ids: np.ndarray
    sides: np.ndarray
    parents: np.ndarray
    states: np.ndarray
    totals: np.ndarray

    def __len__(self) -> int:
        return int(self.lengths.shape[0])

    def row(self, node_id: int) -> int | None:
        """Row of node `node_id`, or None if this level has no such node."""
        if len(self) == 0:
            return None
        node_id = int(node_id)
        if self.ids.dtype != object and not (0 < node_id <= _INT64_MAX):
            return None
        row = int(np.searchsorted(self.ids, node_id))
        if row < len(self) and int(self.ids[row]) == node_id:
            return row
        return None


@dataclass(frozen=True, eq=False)
class Tree:
    """The seed's tree: one `TreeLevel` per level (``levels[0]`` is the root's), the goal and
    the disk centres (to report the avoided obstacle's centre)."""

    levels: tuple[TreeLevel, ...]
    goal: np.ndarray
    centres: np.ndarray

    @property
    def n_nodes(self) -> int:
        return sum(len(level) for level in self.levels)

    def _node(self, level: TreeLevel, row: int) -> TreeNode:
        avoided = int(level.avoided[row])
        parent = None
        if level.level > ROOT_LEVEL:
            parent_level = self.levels[level.level - 2]
            parent = (int(parent_level.ids[int(level.parents[row])]), parent_level.level)
        state = NodeState(int(level.states[row]))
        return TreeNode(
            waypoint=(float(level.waypoints[row, 0]), float(level.waypoints[row, 1])),
            avoided=None if avoided < 0 else (float(self.centres[avoided, 0]), float(self.centres[avoided, 1])),
            length=float(level.lengths[row]),
            id=int(level.ids[row]),
            level=level.level,
            state=state,
            total=float(level.totals[row]) if state is NodeState.COMPLETE else None,
            parent=parent,
        )

    def node(self, node_id: int, level: int) -> TreeNode | None:
        """The node with key ``(node_id, level)``, or None."""
        if not 1 <= level <= len(self.levels):
            return None
        tree_level = self.levels[level - 1]
        row = tree_level.row(node_id)
        return None if row is None else self._node(tree_level, row)

    def nodes(self) -> Iterator[TreeNode]:
        """Every node, level by level, in id order."""
        for level in self.levels:
            for row in range(len(level)):
                yield self._node(level, row)

    def best_leaf(self) -> tuple[int, int] | None:
        """Key of the complete leaf with the shortest total, or None when no leaf is complete.
        Totals within `TOL` of the shortest count as ties (so that rounding does not pick
        between mirror-image paths); a tie goes to the lowest level, then the lowest id."""
        shortest = min((float(level.totals.min()) for level in self.levels if len(level)), default=math.inf)
        if not math.isfinite(shortest):
            return None
        for level in self.levels:
            rows = np.flatnonzero(level.totals <= shortest + TOL)
            if rows.size:
                return (int(level.ids[rows[0]]), level.level)
        return None

    def read_path(self, leaf_id: int, leaf_level: int) -> list[TreeNode]:
        """The nodes from the root to leaf ``(leaf_id, leaf_level)``, found through the ids as
        in the seed's backtracking steps: (1-4) the vector of ancestor ids from the leaf's id
        and level; (5) from the root down, the side ``k`` of the next id says whether to go
        to the left or the right child, whose id equation (93) gives. Parent pointers are not
        used."""
        ids = ids_from_root(leaf_id, leaf_level)
        current = self.node(ROOT_ID, ROOT_LEVEL)
        assert current is not None  # a grown tree has its root
        path = [current]
        for index in range(1, leaf_level):
            level = index + 1
            _, k = parent_of(ids[index], level)  # 5.2: left or right?
            next_id = child_id(current.id, current.level, k)  # 5.2.x: go left / right
            current = self.node(next_id, level)
            if current is None or next_id != ids[index]:
                raise RuntimeError(f"tree has no node ({next_id}, {level}) on the way to ({leaf_id}, {leaf_level})")
            path.append(current)
        return path


@dataclass(frozen=True, eq=False)
class Growth:
    """Outcome of growing the tree: `status` is SOLVED (at least one complete leaf and
    nothing left open), ABORTED, LIMIT or an invalid end point; `best` the key of the
    shortest complete leaf when solved."""

    status: PlanStatus
    tree: Tree | None
    best: tuple[int, int] | None
    stats: dict
    message: str = ""


def _freeze(*arrays: np.ndarray) -> None:
    for array in arrays:
        array.setflags(write=False)


def _new_level(level, waypoints, avoided, lengths, ids, sides, parents) -> TreeLevel:
    count = lengths.shape[0]
    return TreeLevel(
        level=level,
        waypoints=waypoints,
        avoided=avoided,
        lengths=lengths,
        ids=ids,
        sides=sides,
        parents=parents,
        states=np.zeros(count, dtype=np.int8),
        totals=np.full(count, np.inf),
    )


def _child_ids(parent_ids: np.ndarray, parent_level: int, sides: np.ndarray) -> np.ndarray:
    """Equation (93) over an array, in int64 while the result fits, else Python ints."""
    # The largest id at level L is m(L) = m(L-1) (L-1) + 1: m(19) ~ 1.7e16 fits easily, so only
    # children at level 20 and beyond need the overflow check.
    if parent_level >= 19 and parent_ids.dtype != object and int(parent_ids.max()) > (_INT64_MAX - 1) // parent_level:
        parent_ids = parent_ids.astype(object)
    if parent_ids.dtype == object:
        return parent_ids * parent_level + sides.astype(object)
    return parent_ids * parent_level + sides


@dataclass(frozen=True)
class BintreePlanner:
    """The seed's binary-tree planner (see the module docstring).

    - `max_nodes`: cap on the nodes stored in the tree (root included); reaching it gives
      status `limit`.
    - `max_depth`: cap on the number of levels (None: no cap); reaching it gives `limit`.
      The default, 100, stops a cycling tree early: ids at level L have about
      ``L log2(L / e)`` bits (equation (93) multiplies by the level), so the ids of a deep
      tree take gigabytes (`docs/design-notes.md` has the figures).

    ``stats``: ``nodes`` (stored), ``leaves_complete``, ``leaves_failed`` (dead ends),
    ``depth`` (levels), ``deleted`` (waypoints deleted as inside a disk), ``parallel``
    (children dropped for parallel tangents), ``no_tangent`` (leaves inside their chosen
    disk), ``open`` (leaves left unprocessed by a cap).
    """

    max_nodes: int = 100_000
    max_depth: int | None = 100

    name: ClassVar[str] = "bintree"

    def __post_init__(self) -> None:
        if isinstance(self.max_nodes, bool) or not isinstance(self.max_nodes, int) or self.max_nodes < 1:
            raise ValueError(f"max_nodes must be an integer >= 1, got {self.max_nodes!r}")
        if self.max_depth is not None and (
            isinstance(self.max_depth, bool) or not isinstance(self.max_depth, int) or self.max_depth < 1
        ):
            raise ValueError(f"max_depth must be None or an integer >= 1, got {self.max_depth!r}")

    def grow(self, problem: Problem) -> Growth:
        """Grow the seed's tree for `problem` (never raises for a bad problem), in the world's
        local frame; the tree's waypoints, goal and centres are given in the user's."""
        if not problem.world.shifted or problem.endpoint_status() is not None:
            return self._grow(problem)  # (an invalid end point is reported in the user's frame)
        growth = self._grow(problem.local())
        if growth.tree is None:
            return growth
        origin = problem.world.origin
        levels = []
        for level in growth.tree.levels:
            waypoints = level.waypoints + origin
            if level.level == ROOT_LEVEL:
                waypoints[0] = problem.start
            waypoints.setflags(write=False)
            levels.append(replace(level, waypoints=waypoints))
        tree = Tree(levels=tuple(levels), goal=problem.goal, centres=problem.centres)
        return replace(growth, tree=tree)

    def _grow(self, problem: Problem) -> Growth:
        """`grow` in the frame `problem` is given in."""
        stats = dict(nodes=0, leaves_complete=0, leaves_failed=0, depth=0, deleted=0, parallel=0, no_tangent=0, open=0)
        endpoint = problem.endpoint_status()
        if endpoint is not None:
            where = "start" if endpoint is PlanStatus.INVALID_START else "goal"
            point = problem.start if where == "start" else problem.goal
            message = f"{where} ({point[0]:g}, {point[1]:g}) is inside a planning disk or not finite"
            return Growth(endpoint, None, None, stats, message)

        goal = np.asarray(problem.goal, dtype=float)
        gx, gy = float(goal[0]), float(goal[1])
        centres = np.asarray(problem.centres, dtype=float)
        cx, cy = centres[:, 0], centres[:, 1]
        radii = np.asarray(problem.radii, dtype=float)
        limit_radii = radii - TOL
        n_disks = radii.shape[0]
        avoider = Avoider.build(goal, centres, radii)

        root = _new_level(
            ROOT_LEVEL,
            waypoints=np.array(problem.start, dtype=float).reshape(1, 2),
            avoided=np.array([-1], dtype=np.intp),
            lengths=np.zeros(1),
            ids=np.array([ROOT_ID], dtype=np.int64),
            sides=np.zeros(1, dtype=np.int8),
            parents=np.array([-1], dtype=np.intp),
        )
        levels = [root]
        n_nodes = 1
        status, message = PlanStatus.SOLVED, ""
        while True:
            current = levels[-1]
            hx, hy = current.waypoints[:, 0], current.waypoints[:, 1]
            dx, dy = gx - hx, gy - hy  # leg X -> G
            to_goal = np.hypot(dx, dy)
            if n_disks:
                # 3.1: equations (89)-(92): the leg X -> G comes closer to a centre than R - TOL.
                blocked = segments_enter_disks(current.waypoints, goal[None, :], centres, limit_radii)
                is_open = blocked.any(axis=1)
            else:
                is_open = np.zeros(len(current), dtype=bool)
            done = ~is_open
            current.totals[done] = current.lengths[done] + to_goal[done]
            current.states[done] = NodeState.COMPLETE
            rows = np.flatnonzero(is_open)
            if rows.size == 0:
                break

            # 3.1-3.2: among the disks blocking X -> G, the one whose centre is closest to X.
            xs = current.waypoints[rows]
            centre_distance = np.where(blocked[rows], np.hypot(cx - xs[:, :1], cy - xs[:, 1:]), np.inf)
            chosen = np.argmin(centre_distance, axis=1)
            # 3.3: the two avoidance waypoints.
            found = avoider.waypoints(xs, chosen)
            candidates = found.points  # (M, 2, 2)
            # 3.4: delete a waypoint inside any planning disk.
            gaps = np.hypot(candidates[:, :, 0, None] - cx, candidates[:, :, 1, None] - cy)
            inside = (gaps < limit_radii).any(axis=2) & found.valid
            keep = found.valid & ~inside
            parent_index, sides = np.nonzero(keep)  # row-major: parent order, then k: ids ascending
            n_new = int(parent_index.size)
            next_level = current.level + 1

            if n_new and n_nodes + n_new > self.max_nodes:
                status = PlanStatus.LIMIT
                message = (
                    f"node cap max_nodes={self.max_nodes} reached: level {next_level} would add "
                    f"{n_new} nodes to {n_nodes}"
                )
                stats["open"] = int(rows.size)
                break
            if n_new and self.max_depth is not None and next_level > self.max_depth:
                status = PlanStatus.LIMIT
                message = f"depth cap max_depth={self.max_depth} reached with {rows.size} leaves still open"
                stats["open"] = int(rows.size)
                break

            stats["deleted"] += int(inside.sum())
            stats["parallel"] += int(found.parallel.sum())
            stats["no_tangent"] += int(found.no_tangent.sum())
            dead = ~keep.any(axis=1)
            current.states[rows] = NodeState.EXPANDED
            current.states[rows[dead]] = NodeState.FAILED
            stats["leaves_failed"] += int(dead.sum())
            if n_new == 0:
                break

            parent_rows = rows[parent_index]
            waypoints = candidates[parent_index, sides]
            legs = np.hypot(waypoints[:, 0] - xs[parent_index, 0], waypoints[:, 1] - xs[parent_index, 1])
            levels.append(
                _new_level(
                    next_level,
                    waypoints=waypoints,
                    avoided=chosen[parent_index],
                    lengths=current.lengths[parent_rows] + legs,
                    ids=_child_ids(current.ids[parent_rows], current.level, sides),
                    sides=sides.astype(np.int8),
                    parents=parent_rows,
                )
            )
            n_nodes += n_new

        for level in levels:
            _freeze(
                level.waypoints,
                level.avoided,
                level.lengths,
                level.ids,
                level.sides,
                level.parents,
                level.states,
                level.totals,
            )
        tree = Tree(levels=tuple(levels), goal=goal, centres=centres)
        stats["nodes"] = n_nodes
        stats["depth"] = len(levels)
        stats["leaves_complete"] = int(
            sum(int(np.count_nonzero(level.states == NodeState.COMPLETE)) for level in levels)
        )
        best = None
        if status is PlanStatus.SOLVED:
            best = tree.best_leaf()
            if best is None:
                status = PlanStatus.ABORTED
                message = f"every branch failed (step 4.1): {stats['leaves_failed']} dead ends"
        return Growth(status, tree, best, stats, message)

    def plan(self, problem: Problem) -> Plan:
        """Plan with the seed's algorithm; the path is read back through the ids. Planned in
        the world's local frame, reported in the user's (`planner.problem.in_local_frame`)."""
        if problem.endpoint_status() is not None:
            return self._plan(problem)  # the message names the end point in the user's frame
        return in_local_frame(problem, self._plan)

    def _plan(self, problem: Problem) -> Plan:
        try:
            growth = self._grow(problem)
            if growth.status is not PlanStatus.SOLVED:
                return Plan(status=growth.status, message=growth.message, stats=growth.stats)
            assert growth.tree is not None and growth.best is not None  # a solved growth has both
            path = growth.tree.read_path(*growth.best)
            leaf = path[-1]
            waypoints = np.array([node.waypoint for node in path] + [tuple(growth.tree.goal)], dtype=float)
            return Plan(status=PlanStatus.SOLVED, waypoints=waypoints, length=leaf.total, stats=growth.stats)
        except Exception as exc:  # noqa: BLE001 - a bug: keep the message, never raise
            return Plan(status=PlanStatus.ERROR, message=f"{type(exc).__name__}: {exc}")
