"""The :class:`~game.core.model.Skeleton` of the nodes chosen as joints.

Each joint's rest transform is its node's local matrix, kept exactly in
``rest_matrix`` and as the closest uniform-scale VQS (rotation w, x, y, z) in
``rest_*``; a root joint's ``root_base`` is the world transform of the node
above the skeleton it hangs from (identity under the scene root).
"""
from __future__ import annotations

import numpy as np

from game.core import topology, vqs
from game.core.model import FBX_HELPER_MARK, Skeleton
from game.io.scene.nodes import Nodes


def build_skeleton(nodes: Nodes, joint_nodes: list[int], world: np.ndarray, warnings: list[str]):
    """``(skeleton, node_to_joint)`` for the joints ``joint_nodes`` (node
    indices, parent-first); ``node_to_joint`` maps node index -> joint."""
    node_to_joint = {n: j for j, n in enumerate(joint_nodes)}
    parents, bases = [], []
    for n in joint_nodes:
        p = nodes.parents[n]
        parents.append(node_to_joint.get(p, -1))
        bases.append(world[p] if (p >= 0 and p not in node_to_joint) else np.eye(4))
    names = [nodes.names[n] for n in joint_nodes]
    rest = _usable_rest(nodes, joint_nodes, warnings)
    t, q, s, nonuniform = vqs.from_matrix(rest) if joint_nodes else (
        np.zeros((0, 3)), np.zeros((0, 4)), np.zeros(0), np.zeros(0, bool))
    for j in np.flatnonzero(nonuniform):
        warnings.append(f"joint '{names[j]}': rest transform has non-uniform scale or shear; "
                        "shown as the closest uniform-scale VQS")
    skeleton = Skeleton(
        names=names, parents=np.array(parents, dtype=np.int32),
        rest_translation=t, rest_rotation=q, rest_scale=s, rest_matrix=rest,
        root_base=np.array(bases).reshape(-1, 4, 4),
        hidden=np.array([FBX_HELPER_MARK in nm for nm in names], dtype=bool),
        end_site=~topology.has_children(np.array(parents, dtype=np.int64)), rest_nonuniform=np.asarray(nonuniform, dtype=bool))
    return skeleton, node_to_joint


def _usable_rest(nodes: Nodes, joint_nodes: list[int], warnings: list[str]) -> np.ndarray:
    """The joints' local node matrices (J, 4, 4); any that is not finite or
    absurdly large (SVD cannot decompose it) becomes identity, with a warning."""
    rest = nodes.matrices[joint_nodes] if joint_nodes else np.zeros((0, 4, 4))
    broken = ~np.all(np.isfinite(rest) & (np.abs(rest) < 1e12), axis=(1, 2))
    if broken.any():
        rest = rest.copy()
        rest[broken] = np.eye(4)
        listed = ", ".join(f"'{nodes.names[joint_nodes[j]]}'" for j in np.flatnonzero(broken)[:6])
        warnings.append(f"rest transform of {int(broken.sum())} joints ({listed}) is not finite "
                        "or absurdly large; identity used")
    return rest
