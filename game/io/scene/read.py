"""Read a model file through libassimp into plain :class:`game.core.model.Model` data.

The scene is read through ctypes (the library and its checked layout from :mod:`game.io.assimp`), key
arrays are copied as whole numpy arrays, and the scene is released before
returning.  Which nodes become joints: every node that is a bone of a mesh
or the target of an animation channel, all their ancestors below the scene
root, and end sites (mesh-less leaf nodes under a joint).  The scene root is
a joint only when it is itself a bone or a channel target (BVH); otherwise
its transform, and that of any node above the skeleton, is part of world
space (``Skeleton.root_base``).

The steps, each in its own module of this package: the node tree and the
joints chosen from it (:mod:`.nodes`), the skeleton (:mod:`.skeleton`), the
clips (:mod:`.clips`), the meshes (:mod:`.meshes`) and the materials
(:mod:`.materials`).  The Model returned here is as the file has it: the
caller sanitises it (:func:`game.io.sanitize.model.sanitize_model`).
"""
from __future__ import annotations

import os

from game.core.errors import ModelError
from game.core.model import Model
from game.io.assimp.abi import IMPORT_FLAGS
from game.io.assimp.library import library
from game.io.scene import (
    clips,
    gltf_file,
    gltf_order,
    gltf_samplers,
    materials,
    meshes,
    morphs,
    nodes,
    skeleton,
)


def check_readable(path: str) -> None:
    """Raise ModelError unless ``path`` is a readable, non-empty file."""
    if not os.path.exists(path):
        raise ModelError(path, "no such file")
    if os.path.isdir(path):
        raise ModelError(path, "is a directory, not a model file")
    if not os.access(path, os.R_OK):
        raise ModelError(path, "cannot be read (permission denied)")
    if os.path.getsize(path) == 0:
        raise ModelError(path, "is empty")


def read_file(path: str) -> Model:
    """The Model of the file ``path``, not yet sanitised, read in this process
    (a malformed file can crash it).  ``Model.source`` is the file's name.
    Raises ModelError naming ``path`` when the file cannot be read or assimp
    refuses it."""
    source = os.path.basename(path) or path
    check_readable(path)
    lib = library()
    scene_ptr = lib.import_file(os.fsencode(path), IMPORT_FLAGS)
    if not scene_ptr:
        raise ModelError(path, f"not a model assimp can read ({lib.error_string().strip()})")
    try:
        return read_scene(scene_ptr.contents, lib, source, path)
    finally:
        lib.release_import(scene_ptr)


def read_scene(scene, lib, source: str, path: str) -> Model:
    """Copy everything the viewer uses out of an imported ``aiScene``."""
    if not scene.mRootNode:
        raise ModelError(path, "the file has no scene graph")
    warnings: list[str] = []
    tree = nodes.read_nodes(scene.mRootNode)
    node_index = nodes.index_by_name(tree, warnings)
    raw_meshes = [meshes.read_mesh(scene.mMeshes[m].contents, lib) for m in range(scene.mNumMeshes)]
    gltf = gltf_file.read(path)                        # None unless glTF: read once for both fix-ups
    gltf_order.restore(gltf, raw_meshes)               # 6.0 renumbers glTF vertices: the file's order
    raw_clips = [clips.read_animation(scene.mAnimations[a].contents, lib, a, node_index, warnings)
                 for a in range(scene.mNumAnimations)]
    gltf_samplers.restore(gltf, raw_clips)             # the file's keys: negatives, STEP, cubic
    marked = _marked_nodes(raw_meshes, raw_clips, node_index, warnings)
    joint_nodes = nodes.select_joints(tree, marked)
    world = nodes.world_matrices(tree)                 # every node's rest world transform, once
    bones, node_to_joint = skeleton.build_skeleton(tree, joint_nodes, world, warnings)
    built = meshes.build_meshes(raw_meshes, tree, node_index, node_to_joint, world, warnings)
    morphs.fbx_defaults(built, path, warnings)
    return Model(
        source=source, skeleton=bones,
        clips=[clips.build_clip(c, node_to_joint, built, warnings) for c in raw_clips],
        meshes=built,
        warnings=warnings,
        materials=[materials.safe_material(scene, k, path) for k in range(scene.mNumMaterials)],
        importer=lib.describe())


def _marked_nodes(raw_meshes: list[dict], raw_clips: list[dict], node_index: dict,
                  warnings: list[str]) -> set[int]:
    """The nodes that must be joints: bones of a mesh and channel targets."""
    marked = set()
    for mesh in raw_meshes:
        for bone_name in mesh["bone_names"]:
            if bone_name in node_index:
                marked.add(node_index[bone_name])
            else:
                warnings.append(f"bone '{bone_name}' names no node; its weights are ignored")
    for clip in raw_clips:
        marked.update(clip["channels"].keys())
    return marked
