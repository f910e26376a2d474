"""The skeleton as glTF nodes: one node per visible joint, FBX helper chains
folded into the joint they belong to.

A visible joint's node transform is its transform relative to its nearest
visible ancestor: the product of its folded helpers' and its own local
transforms (:func:`game.core.topology.folded_joints`).  The viewer poses
every joint as a VQS (uniform scale), so that product is a similarity and
its TRS is exact.  A root's node also carries the transform of the scene
above the skeleton (``Skeleton.root_base``) when that is a similarity;
otherwise a static parent node holds it as a matrix.

Times are seconds, quaternions are stored x, y, z, w as glTF wants (the
project's w, x, y, z internally).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from game.core import topology, vqs
from game.core.model import Model

SIMILARITY_TOLERANCE = 1e-9     # relative: a matrix whose VQS reproduces it this closely is a similarity


@dataclass
class JointNodes:
    """The exported joints.

    ``joints`` (N,) skeleton indices of the visible joints, parent-first;
    ``node_of`` skeleton index -> glTF node index (visible joints only);
    ``parent`` (N,) index into ``joints`` of each one's visible parent (-1:
    a root); ``base`` per root position, the 4x4 matrix of a static parent
    node when its ``root_base`` is not a similarity (else None: folded into
    the root); ``chains`` per exported joint, its folded chain top-down
    (helpers first, the joint last).
    """

    joints: np.ndarray
    node_of: dict[int, int]
    parent: np.ndarray
    base: dict[int, np.ndarray]
    chains: list[list[int]]

    @property
    def count(self) -> int:
        return len(self.joints)


def is_similarity(matrix: np.ndarray) -> bool:
    """True when ``matrix`` (4, 4) is translation * rotation * uniform scale."""
    t, q, s, _ = vqs.from_matrix(matrix)
    back = vqs.to_matrix((t, q, s))
    scale = max(float(np.abs(matrix[:3, :3]).max()), 1.0)
    return bool(np.allclose(back, matrix, rtol=0.0, atol=SIMILARITY_TOLERANCE * scale)
                and np.allclose(matrix[3], [0, 0, 0, 1]))


def joint_nodes(model: Model, first_node: int = 0) -> JointNodes:
    """The visible joints as nodes numbered from ``first_node`` (base nodes,
    where needed, take the numbers after the joints)."""
    skeleton = model.skeleton
    joints = skeleton.visible_indices()
    node_of = {int(j): first_node + k for k, j in enumerate(joints)}
    position = {int(j): k for k, j in enumerate(joints)}
    parent = np.array([position.get(skeleton.visible_parent(int(j)), -1) for j in joints], np.int64)
    base = {}
    for k, j in enumerate(joints):
        if parent[k] < 0:
            chain_top = topology.folded_joints(skeleton.parents, skeleton.hidden, int(j))[-1]
            matrix = np.asarray(skeleton.root_base[chain_top], np.float64)
            if not is_similarity(matrix):
                base[k] = matrix
    chains = [topology.folded_joints(skeleton.parents, skeleton.hidden, int(j))[::-1] for j in joints]
    return JointNodes(joints, node_of, parent, base, chains)


def node_names(names: list[str]) -> list[str]:
    """The names the joints' nodes get: their own, except that an unnamed
    joint ``j`` is ``joint<j>`` and a name already used gets ``_<j>``
    appended (readers match nodes by name: each must be one)."""
    out, seen = [], set(names)
    used = set()
    for j, name in enumerate(names):
        given = name if name else f"joint{j}"
        if given in used or (not name and given in seen):
            given = f"{given}_{j}"
        used.add(given)
        out.append(given)
    return out


def local_matrices(nodes: JointNodes, world: np.ndarray) -> np.ndarray:
    """(T, N, 4, 4) each exported joint's node matrix from the posed world
    matrices ``world`` (T, J, 4, 4): relative to its visible parent's world,
    or for a root to its base node (identity when it has none)."""
    world = np.asarray(world, np.float64)
    mine = world[:, nodes.joints]
    above = np.empty_like(mine)
    roots = nodes.parent < 0
    above[:, ~roots] = mine[:, nodes.parent[~roots]]
    above[:, roots] = np.eye(4)
    for k, matrix in nodes.base.items():
        above[:, k] = matrix
    return np.linalg.solve(above, mine)


def trs(matrices: np.ndarray):
    """(translations (..., 3), rotations (..., 4) x, y, z, w, scales (..., 3))
    of similarity matrices; consecutive rotations along the first axis are
    kept in one hemisphere (q and -q are one rotation; a sampler then turns
    the short way, as the viewer does)."""
    t, q, s, _ = vqs.from_matrix(matrices)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    if q.ndim >= 2 and len(q) > 1:
        q = vqs.hemisphere_continuous(q)
    return t, q[..., [1, 2, 3, 0]], np.repeat(np.asarray(s)[..., None], 3, axis=-1)

