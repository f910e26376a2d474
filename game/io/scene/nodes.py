"""The node tree of an imported scene, and the nodes that become joints.

Joints: every marked node (a bone of a mesh or the target of a channel),
all its ancestors below the scene root, the rest of an FBX helper chain a
kept helper starts, and end sites (mesh-less leaf nodes under a joint).  The
scene root is a joint only when it is itself marked.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from game.core.model import FBX_HELPER_MARK
from game.io.assimp import abi


@dataclass
class Nodes:
    """The whole node tree in depth-first order (parents[i] < i)."""

    names: list[str]
    parents: list[int]
    matrices: np.ndarray          # (N, 4, 4) local
    meshes: list[list[int]]
    child_count: list[int]


def read_nodes(root_ptr) -> Nodes:
    """Copy the tree under ``root_ptr`` (an ``aiNode*``), depth first."""
    names, parents, mats, meshes, child_count = [], [], [], [], []
    stack = [(root_ptr, -1)]
    while stack:
        ptr, parent = stack.pop()
        node = ptr.contents
        index = len(names)
        names.append(abi.ai_string(node.mName))
        parents.append(parent)
        mats.append(abi.matrix4(node.mTransformation))
        meshes.append([node.mMeshes[k] for k in range(node.mNumMeshes)] if node.mMeshes else [])
        children = [node.mChildren[k] for k in range(node.mNumChildren)] if node.mChildren else []
        children = [child for child in children if child]       # some importers leave NULLs
        child_count.append(len(children))
        for child in reversed(children):
            stack.append((child, index))
    return Nodes(names, parents, np.array(mats).reshape(-1, 4, 4), meshes, child_count)


def index_by_name(nodes: Nodes, warnings: list[str]) -> dict[str, int]:
    """Node index by name; of a repeated name the first node (as assimp binds
    channels and bones), with a warning."""
    node_index = {}
    for i, name in enumerate(nodes.names):
        if name in node_index:
            warnings.append(f"duplicate node name '{name}': channels and bones use the first one")
        else:
            node_index.setdefault(name, i)
    return node_index


def select_joints(nodes: Nodes, marked: set[int]) -> list[int]:
    """Node indices that become joints, in node (parent-first) order."""
    keep = set()
    for n in marked:
        while n >= 0 and n not in keep:
            if n == 0 and n not in marked:
                break                          # the scene root stays world space
            keep.add(n)
            n = nodes.parents[n]
    _keep_helper_chains(nodes, keep)
    for n, parent in enumerate(nodes.parents):
        if parent in keep and nodes.child_count[n] == 0 and not nodes.meshes[n]:
            keep.add(n)                        # end site
    return sorted(keep)


def _keep_helper_chains(nodes: Nodes, keep: set[int]) -> None:
    """A kept FBX helper ``X_$AssimpFbx$_part`` brings the rest of its chain
    down to the real node ``X`` (a channel often sits mid-chain)."""
    children: dict[int, list[int]] = {}
    for n, parent in enumerate(nodes.parents):
        children.setdefault(parent, []).append(n)
    stack = [n for n in keep if FBX_HELPER_MARK in nodes.names[n]]
    while stack:
        helper = stack.pop()
        base = nodes.names[helper].split(FBX_HELPER_MARK)[0]
        for child in children.get(helper, []):
            name = nodes.names[child]
            if child not in keep and (name == base or name.startswith(base + FBX_HELPER_MARK)):
                keep.add(child)
                if name != base:
                    stack.append(child)


def world_matrices(nodes: Nodes) -> np.ndarray:
    """Every node's rest world transform (N, 4, 4)."""
    world = np.empty_like(nodes.matrices)
    for i, p in enumerate(nodes.parents):     # load-time, once per node
        world[i] = nodes.matrices[i] if p < 0 else world[p] @ nodes.matrices[i]
    return world
