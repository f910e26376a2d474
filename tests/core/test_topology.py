"""Skeleton topology from a parent array (game/core/topology.py): depths,
levels, visible parents, the helpers folded into a joint, the visible tree;
and Skeleton.visible_parent, which is topology's."""
import numpy as np
import pytest

from game.core import topology

import builders

#   0 root ─┬─ 1 a ─┬─ [2 hidden helper] ── 3 b
#           │       └─ 4 c
#           └─ 5 d ──── 6 e
#   7 root2
PARENTS = np.array([-1, 0, 1, 2, 1, 0, 5, -1])
HIDDEN = np.array([False, False, True, False, False, False, False, False])


def test_depths_and_levels():
    assert list(topology.depths(PARENTS)) == [0, 1, 2, 3, 2, 1, 2, 0]
    levels = topology.Levels(PARENTS)
    assert list(levels.roots) == [0, 7]
    assert [(list(j), list(p)) for j, p in levels.steps] == [([1, 5], [0, 0]), ([2, 4, 6], [1, 1, 5]),
                                                              ([3], [2])]


def test_visible_parent_skips_hidden_helpers():
    assert [topology.visible_parent(PARENTS, HIDDEN, j) for j in range(8)] == [-1, 0, 1, 1, 1, 0, 5, -1]


def test_skeleton_visible_parent_is_topologys():
    skel = builders.skeleton(list(PARENTS), np.zeros((8, 3)))
    skel.hidden[:] = HIDDEN
    assert [skel.visible_parent(j) for j in range(8)] == \
        [topology.visible_parent(PARENTS, HIDDEN, j) for j in range(8)]


def test_folded_joints_are_the_joint_and_its_hidden_ancestors():
    #   j0 root -- j1 (hidden helper) -- j2
    parents, hidden = np.array([-1, 0, 1]), np.array([False, True, False])
    assert topology.folded_joints(parents, hidden, 2) == [2, 1]
    assert topology.folded_joints(parents, hidden, 0) == [0]
    chain = np.array([False, True, True, False])             # two helpers in a row
    assert topology.folded_joints(np.array([-1, 0, 1, 2]), chain, 3) == [3, 2, 1]


def test_visible_tree():
    tree = topology.VisibleTree(PARENTS, HIDDEN)
    assert list(tree.visible) == [0, 1, 3, 4, 5, 6, 7]
    assert tree.parent == {0: -1, 1: 0, 3: 1, 4: 1, 5: 0, 6: 5, 7: -1}
    assert tree.children == {-1: [0, 7], 0: [1, 5], 1: [3, 4], 5: [6]}
    assert tree.siblings(3) == [3, 4] and tree.siblings(7) == [0, 7]
    assert tree.position[3] == 2
    assert tree.visible_joint(2) == 3 and tree.visible_joint(4) == 4      # a helper: its visible joint


@pytest.mark.parametrize("parents, hidden, joint, expected", [
    ([-1, 0], [False, True], 1, 0),        # a hidden leaf helper with nothing below: its visible ancestor
    ([-1], [True], 0, -1),                 # nothing visible at all
])
def test_visible_joint_edge_cases(parents, hidden, joint, expected):
    assert topology.VisibleTree(np.array(parents), np.array(hidden)).visible_joint(joint) == expected
