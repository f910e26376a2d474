"""Skeleton topology from a parent array, written once: depths, levels,
visible parents, the hidden helpers folded into a joint, visible children.

Joints are in parent-first order (``parents[j] < j``; roots have -1), as
every skeleton of the viewer is.  ``hidden`` marks assimp's FBX helper
nodes (``<name>_$AssimpFbx$_<part>``): they take part in the hierarchy but
are never shown; a visible joint's visible parent is its nearest visible
ancestor.  Pure numpy, no model classes: the arrays are the input.
"""
from __future__ import annotations

import numpy as np


def depths(parents: np.ndarray) -> np.ndarray:
    """(J,) int64 depth of every joint: 0 for roots, parent's + 1 below."""
    depth = np.zeros(len(parents), np.int64)
    for joint, parent in enumerate(parents):        # parents come first: one pass
        if parent >= 0:
            depth[joint] = depth[parent] + 1
    return depth


class Levels:
    """The joints per depth with their parents, and the roots: one
    vectorised step per depth level composes a whole skeleton."""

    def __init__(self, parents: np.ndarray):
        parents = np.asarray(parents)
        depth = depths(parents)
        self.roots = np.flatnonzero(parents < 0)
        self.steps: list[tuple[np.ndarray, np.ndarray]] = []
        for level in range(1, int(depth.max(initial=0)) + 1):
            joints = np.flatnonzero(depth == level)
            self.steps.append((joints, parents[joints]))


def has_children(parents: np.ndarray) -> np.ndarray:
    """(J,) bool: whether each joint is some joint's parent (False: a leaf)."""
    parents = np.asarray(parents, np.int64)
    found = np.zeros(len(parents), bool)
    found[parents[parents >= 0]] = True
    return found


def visible_parent(parents: np.ndarray, hidden: np.ndarray, joint: int) -> int:
    """Nearest ancestor of ``joint`` that is not hidden, or -1."""
    parent = int(parents[joint])
    while parent >= 0 and hidden[parent]:
        parent = int(parents[parent])
    return parent


def folded_joints(parents: np.ndarray, hidden: np.ndarray, joint: int) -> list[int]:
    """``joint`` and the hidden helpers folded into it (its hidden ancestors
    up to its nearest visible one, nearest first): their keys move it too."""
    out = [int(joint)]
    parent = int(parents[joint])
    while parent >= 0 and hidden[parent]:
        out.append(parent)
        parent = int(parents[parent])
    return out


class VisibleTree:
    """Parent, children and siblings among the visible joints (hidden
    helpers skipped: a joint's parent is its nearest visible ancestor, its
    children the nearest visible descendants).  Roots (no visible parent)
    are each other's siblings: ``children[-1]``.  Built once per skeleton."""

    def __init__(self, parents: np.ndarray, hidden: np.ndarray):
        self.parents = np.asarray(parents)
        self.hidden = np.asarray(hidden, bool)
        self.visible = np.flatnonzero(~self.hidden)
        self.parent = {int(j): visible_parent(self.parents, self.hidden, int(j)) for j in self.visible}
        self.children: dict[int, list[int]] = {}
        for joint in self.visible:                      # skeleton (parent-first) order
            self.children.setdefault(self.parent[int(joint)], []).append(int(joint))
        self.position = {int(j): k for k, j in enumerate(self.visible)}

    def siblings(self, joint: int) -> list[int]:
        """The visible children of ``joint``'s visible parent (roots: the
        visible roots), ``joint`` included, in skeleton order."""
        return self.children[self.parent[joint]]

    def visible_joint(self, joint: int) -> int:
        """``joint`` itself when visible; for a hidden helper the visible
        joint it is folded into (its first visible descendant), else its
        nearest visible ancestor; -1 when nothing is visible."""
        if joint in self.parent:
            return joint
        for candidate in range(joint + 1, len(self.parents)):
            ancestor = int(self.parents[candidate])
            while ancestor > joint:
                ancestor = int(self.parents[ancestor])
            if ancestor == joint and candidate in self.parent:
                return candidate
        ancestor = visible_parent(self.parents, self.hidden, joint)
        return ancestor if ancestor >= 0 else (int(self.visible[0]) if len(self.visible) else -1)
