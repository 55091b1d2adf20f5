"""The seed's node ids for its binary tree, equations (93)-(94).

A node is keyed by ``(id, level)``: ids are unique within a level, not across levels. The root
is ``(1, 1)``. A child of ``(x, l)`` on side ``k`` (``k = 0`` left, ``k = 1`` right) is::

    (x * l + k, l + 1)                                   # equation (93)

Going back up: for a node at level ``>= 3`` the parent level ``l = level - 1 >= 2``, so
``parent = x // l`` and ``k = x % l`` (``k`` is 0 or 1, which is smaller than ``l``, hence
unique). The root's children (level 2, ids 1 and 2) are the special case: the parent level is
1, where ``x // 1`` and ``x % 1`` carry no information, so ``k = x - 1`` and the parent is the
root. Example from the note: ``(64, 5) -> (16, 4)`` side 0, ``-> (5, 3)`` side 1,
``-> (2, 2)`` side 1, ``-> (1, 1)`` side 1; equation (93) confirms it:
``2 = 1*1 + 1``, ``5 = 2*2 + 1``, ``16 = 5*3 + 1``, ``64 = 16*4 + 0``.

Ids grow like ``(level - 1)!`` (they pass 32 bits at level 14 and 63 bits at level 22), so
every function here works on Python integers, which never overflow; numpy integers passed in
are converted first.
"""

from __future__ import annotations

__all__ = [
    "ROOT_ID",
    "ROOT_LEVEL",
    "LEFT",
    "RIGHT",
    "child_id",
    "parent_of",
    "path_to_root",
    "ids_from_root",
    "sides_from_root",
]

ROOT_ID = 1
ROOT_LEVEL = 1
LEFT = 0
RIGHT = 1


def _check_node(node_id, level) -> tuple[int, int]:
    node_id, level = int(node_id), int(level)
    if level < ROOT_LEVEL:
        raise ValueError(f"level must be >= 1, got {level}")
    if node_id < 1:
        raise ValueError(f"node ids are >= 1, got {node_id}")
    return node_id, level


def child_id(parent_id: int, parent_level: int, k: int) -> int:
    """Id of the child on side `k` (0 left, 1 right) of node ``(parent_id, parent_level)``;
    the child is at level ``parent_level + 1``. Equation (93)."""
    parent_id, parent_level = _check_node(parent_id, parent_level)
    k = int(k)
    if k not in (LEFT, RIGHT):
        raise ValueError(f"side k must be 0 (left) or 1 (right), got {k}")
    if parent_level == ROOT_LEVEL and parent_id != ROOT_ID:
        raise ValueError(f"level 1 holds only the root (id 1), got id {parent_id}")
    return parent_id * parent_level + k


def parent_of(node_id: int, level: int) -> tuple[int, int]:
    """``(parent_id, k)`` of node ``(node_id, level)``, its parent being at ``level - 1``
    and `k` the side it hangs on (0 left, 1 right). Raises ValueError for the root or for an
    id whose last step equation (93) cannot produce (`path_to_root` checks every step)."""
    node_id, level = _check_node(node_id, level)
    if level == ROOT_LEVEL:
        raise ValueError("the root (level 1) has no parent")
    parent_level = level - 1
    if parent_level == ROOT_LEVEL:  # the special case: x // 1 and x % 1 say nothing
        k = node_id - 1
        parent_id = ROOT_ID
    else:
        parent_id, k = divmod(node_id, parent_level)
    if k not in (LEFT, RIGHT) or parent_id < 1:
        raise ValueError(f"id {node_id} does not exist at level {level}")
    return parent_id, k


def path_to_root(leaf_id: int, leaf_level: int) -> list[tuple[int, int]]:
    """Keys ``(id, level)`` from the node up to the root, both included."""
    node_id, level = _check_node(leaf_id, leaf_level)
    keys = [(node_id, level)]
    while level > ROOT_LEVEL:
        node_id, _ = parent_of(node_id, level)
        level -= 1
        keys.append((node_id, level))
    return keys


def ids_from_root(leaf_id: int, leaf_level: int) -> list[int]:
    """The seed's backtracking vector (steps 1-4): one id per level, ``ids[0]`` the root's
    (1) and ``ids[-1]`` the leaf's; the node at level ``i + 1`` has id ``ids[i]``."""
    return [node_id for node_id, _ in reversed(path_to_root(leaf_id, leaf_level))]


def sides_from_root(leaf_id: int, leaf_level: int) -> list[int]:
    """The sides (0 left, 1 right) taken from the root down to the leaf: ``leaf_level - 1``
    entries, entry ``i`` being the side of the node at level ``i + 2``."""
    keys = list(reversed(path_to_root(leaf_id, leaf_level)))
    return [parent_of(node_id, level)[1] for node_id, level in keys[1:]]
