"""The seed's node ids, equations (93)-(94): worked examples, the full tree to level 12,
the level-2 special case, and properties for deep (beyond 64-bit) ids."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from planner.tree_ids import ROOT_ID, ROOT_LEVEL, child_id, ids_from_root, parent_of, path_to_root, sides_from_root


def build(sides):
    """Id of the node reached from the root by taking `sides` (equation (93) forward)."""
    node_id, level = ROOT_ID, ROOT_LEVEL
    for k in sides:
        node_id = node_id * level + k
        level += 1
    return node_id, level


def full_tree(max_level):
    """{level: {id: (parent_id, k)}} for the complete binary tree, built with child_id."""
    tree = {ROOT_LEVEL: {ROOT_ID: None}}
    for level in range(ROOT_LEVEL, max_level):
        tree[level + 1] = {}
        for node_id in tree[level]:
            for k in (0, 1):
                child = child_id(node_id, level, k)
                assert child not in tree[level + 1], "ids must be unique within a level"
                tree[level + 1][child] = (node_id, k)
    return tree


def test_root_children_and_level_three():
    assert [child_id(1, 1, 0), child_id(1, 1, 1)] == [1, 2]
    assert [child_id(p, 2, k) for p in (1, 2) for k in (0, 1)] == [2, 3, 4, 5]
    assert [child_id(p, 3, k) for p in (2, 3, 4, 5) for k in (0, 1)] == [6, 7, 9, 10, 12, 13, 15, 16]


def test_level_two_special_case():
    # Equation (93) from the root (id 1, level 1): x = 1 * 1 + k, so ids 1 (left), 2 (right).
    assert parent_of(1, 2) == (1, 0)
    assert parent_of(2, 2) == (1, 1)
    # The general inverse would be wrong here: floor(x / 1) = x and x mod 1 = 0.
    assert (2 // 1, 2 % 1) != parent_of(2, 2)
    with pytest.raises(ValueError):
        parent_of(3, 2)
    with pytest.raises(ValueError):
        parent_of(0, 2)


def test_the_notes_example_agrees_with_equation_93():
    # Note: (64, 5) -> (16, 4) side 0 -> (5, 3) side 1 -> (2, 2) side 1 -> root side 1.
    assert path_to_root(64, 5) == [(64, 5), (16, 4), (5, 3), (2, 2), (1, 1)]
    assert parent_of(64, 5) == (16, 0)
    assert parent_of(16, 4) == (5, 1)
    assert parent_of(5, 3) == (2, 1)
    assert parent_of(2, 2) == (1, 1)
    # Forward with equation (93): 2 = 1*1 + 1, 5 = 2*2 + 1, 16 = 5*3 + 1, 64 = 16*4 + 0.
    assert build([1, 1, 1, 0]) == (64, 5)
    assert ids_from_root(64, 5) == [1, 2, 5, 16, 64]
    assert sides_from_root(64, 5) == [1, 1, 1, 0]


def test_full_tree_to_level_12_round_trips():
    tree = full_tree(12)
    for level, nodes in tree.items():
        assert len(nodes) == 2 ** (level - 1)
    for level in range(2, 13):
        for node_id, (parent, k) in tree[level].items():
            assert parent_of(node_id, level) == (parent, k)
    for leaf_id in tree[12]:
        keys = path_to_root(leaf_id, 12)
        assert keys[-1] == (ROOT_ID, ROOT_LEVEL) and len(keys) == 12
        for (child, child_level), (parent, parent_level) in zip(keys, keys[1:]):
            assert tree[child_level][child][0] == parent and parent_level == child_level - 1
        assert build(sides_from_root(leaf_id, 12)) == (leaf_id, 12)
        assert ids_from_root(leaf_id, 12) == [node_id for node_id, _ in reversed(keys)]


def test_ids_in_a_level_ascend_with_parent_then_side():
    # The planner relies on this to look nodes up by bisection.
    tree = full_tree(9)
    for level in range(2, 10):
        ordered = sorted(tree[level].items(), key=lambda item: (item[1][0], item[1][1]))
        assert [node_id for node_id, _ in ordered] == sorted(tree[level])


@pytest.mark.parametrize("node_id, level", [(8, 4), (11, 4), (18, 4), (1, 3)])
def test_ids_equation_93_cannot_produce_are_rejected(node_id, level):
    with pytest.raises(ValueError):
        path_to_root(node_id, level)


def test_bad_arguments():
    with pytest.raises(ValueError):
        parent_of(1, 1)  # the root has no parent
    with pytest.raises(ValueError):
        child_id(1, 1, 2)
    with pytest.raises(ValueError):
        child_id(2, 1, 0)  # level 1 holds only the root
    with pytest.raises(ValueError):
        child_id(1, 0, 0)


def test_numpy_integers_are_accepted_and_results_are_python_ints():
    result = child_id(np.int64(16), np.int64(4), np.int8(0))
    assert result == 64 and type(result) is int
    assert parent_of(np.int64(64), 5) == (16, 0)


def test_ids_pass_64_bits_without_overflow():
    leaf_id, level = build([1] * 30)
    assert leaf_id > 2**63 and level == 31
    assert sides_from_root(leaf_id, level) == [1] * 30
    assert ids_from_root(leaf_id, level)[-1] == leaf_id


@given(st.lists(st.integers(0, 1), min_size=1, max_size=45))
def test_round_trip_of_any_path(sides):
    leaf_id, level = build(sides)
    assert sides_from_root(leaf_id, level) == sides
    keys = path_to_root(leaf_id, level)
    assert [lvl for _, lvl in keys] == list(range(level, 0, -1))


@given(st.lists(st.integers(0, 1), min_size=1, max_size=30), st.lists(st.integers(0, 1), min_size=1, max_size=30))
def test_ids_are_unique_per_level(a, b):
    n = min(len(a), len(b))
    a, b = a[:n], b[:n]
    assert (build(a) == build(b)) == (a == b)
