"""Import a model file through libassimp into plain :class:`game.core.model.Model` data.

The scene is read through ctypes (layouts from :mod:`game.io.assimp_abi`), key
arrays are copied as whole numpy arrays, and the scene is released before
returning.  Which nodes become joints: every node that is a bone of a mesh
or the target of an animation channel, all their ancestors below the scene
root, and end sites (mesh-less leaf nodes under a joint).  The scene root is
a joint only when it is itself a bone or a channel target (BVH); otherwise
its transform, and that of any node above the skeleton, is part of world
space (``Skeleton.root_base``).
"""
from __future__ import annotations

import ctypes
import os
from dataclasses import dataclass

import numpy as np

from game.io import assimp_abi, model_cache

from game.core import vqs
from game.core.errors import ModelError
from game.io.sanitize import sanitize_model
from game.core.model import FBX_HELPER_MARK, Clip, Material, Mesh, Model, Skeleton, TrackSet

DEFAULT_TICKS_PER_SECOND = 25.0
IMPORT_FLAGS = 0x8 | 0x8000 | 0x40   # Triangulate | SortByPType | GenSmoothNormals (if absent)
TRIANGLES = 0x4


@dataclass
class _Nodes:
    """The whole node tree in depth-first order (parents[i] < i)."""

    names: list[str]
    parents: list[int]
    matrices: np.ndarray          # (N, 4, 4) local
    meshes: list[list[int]]
    child_count: list[int]


def load_model(path: str) -> Model:
    """Load ``path`` safely: from the model cache when this content was
    imported before (game/io/model_cache.py), else in the import worker process
    (crash, time and memory limits; see game/io/import_worker.py), then cached.
    Raises :class:`ModelError` naming the file on any problem (never cached)."""
    check_readable(path)
    from game.io import import_worker
    model, pending = model_cache.lookup(path)
    if model is None:
        model = import_worker.load(path)
        model_cache.store(pending, model)
    model.source = os.path.basename(path) or path
    return model


def load_model_in_process(path: str) -> Model:
    """Load ``path`` in this process (a malformed file can crash it: the
    worker and the benchmark's in-process figure use this)."""
    source = os.path.basename(path) or path
    check_readable(path)
    lib = assimp_abi.library()
    scene_ptr = lib.import_file(os.fsencode(path), IMPORT_FLAGS)
    if not scene_ptr:
        raise ModelError(path, f"not a model assimp can read ({lib.error_string().strip()})")
    try:
        model = _read_scene(scene_ptr.contents, lib, source, path)
    finally:
        lib.release_import(scene_ptr)
    return sanitize_model(model)        # keys sorted, finite, unit quaternions, ...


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


def _read_scene(scene, lib, source: str, path: str) -> Model:
    if not scene.mRootNode:
        raise ModelError(path, "the file has no scene graph")
    warnings: list[str] = []
    nodes = _read_nodes(scene.mRootNode)
    node_index = {}
    for i, name in enumerate(nodes.names):
        if name in node_index:
            warnings.append(f"duplicate node name '{name}': channels and bones use the first one")
        else:
            node_index.setdefault(name, i)
    raw_meshes = [_read_mesh(scene.mMeshes[m].contents, lib) for m in range(scene.mNumMeshes)]
    raw_clips = [_read_animation(scene.mAnimations[a].contents, lib, a, node_index, warnings)
                 for a in range(scene.mNumAnimations)]
    marked = set()
    for mesh in raw_meshes:
        for bone_name in mesh["bone_names"]:
            if bone_name in node_index:
                marked.add(node_index[bone_name])
            else:
                warnings.append(f"bone '{bone_name}' names no node; its weights are ignored")
    for clip in raw_clips:
        marked.update(clip["channels"].keys())
    joint_nodes = _select_joints(nodes, marked)
    world = _world_matrices(nodes)                 # every node's rest world transform, once
    skeleton, node_to_joint = _build_skeleton(nodes, joint_nodes, world, warnings)
    clips = [_build_clip(c, node_to_joint, warnings) for c in raw_clips]
    meshes = _build_meshes(raw_meshes, nodes, node_index, node_to_joint, world)
    materials = [_safe_material(scene, k, path) for k in range(scene.mNumMaterials)]
    return Model(source=source, skeleton=skeleton, clips=clips, meshes=meshes, warnings=warnings,
                 materials=materials)


_FLOAT, _STRING = 1, 3            # aiPropertyTypeInfo
_DIFFUSE_TEXTURE = 1              # aiTextureType_DIFFUSE


def _safe_material(scene, index: int, path: str) -> Material:
    """A material, or the default look when its properties cannot be read
    (a material never makes a model fail to load)."""
    try:
        return _read_material(scene.mMaterials[index].contents, path)
    except (ValueError, OSError, UnicodeError):
        return Material()


def _read_material(material, path: str) -> Material:
    """Name, diffuse colour and diffuse texture file of an aiMaterial."""
    out = Material()
    for k in range(material.mNumProperties):
        prop = material.mProperties[k].contents
        key = assimp_abi.ai_string(prop.mKey)
        if not prop.mData or prop.mDataLength == 0:
            continue
        data = ctypes.string_at(prop.mData, prop.mDataLength)
        if key == "?mat.name" and prop.mType == _STRING:
            out.name = _property_string(data)
        elif key == "$clr.diffuse" and prop.mType == _FLOAT and prop.mDataLength >= 12:
            rgb = np.frombuffer(data[:12], dtype=np.float32)
            if np.all(np.isfinite(rgb)):
                out.diffuse = tuple(float(x) for x in np.clip(rgb, 0.0, 1.0))
        elif key == "$tex.file" and prop.mSemantic == _DIFFUSE_TEXTURE and prop.mIndex == 0 \
                and prop.mType == _STRING:
            out.texture = _texture_path(_property_string(data), path)
    return out


def _property_string(data: bytes) -> str:
    """An aiString stored in a material property (uint32 length, then bytes)."""
    length = int.from_bytes(data[:4], "little")
    return data[4:4 + length].decode("utf-8", "replace")


def _texture_path(name: str, model_path: str) -> str | None:
    """The texture file on disk: as given, next to the model, or by file name
    next to the model; None for embedded textures ('*0') or missing files."""
    if not name or name.startswith("*"):
        return None
    folder = os.path.dirname(os.path.abspath(model_path))
    name = name.replace("\\", "/")
    for candidate in (name, os.path.join(folder, name), os.path.join(folder, os.path.basename(name))):
        if os.path.isfile(candidate):
            return os.path.abspath(candidate)
    return None


def _read_nodes(root_ptr) -> _Nodes:
    names, parents, mats, meshes, child_count = [], [], [], [], []
    stack = [(root_ptr, -1)]
    while stack:
        ptr, parent = stack.pop()
        node = ptr.contents
        index = len(names)
        names.append(assimp_abi.ai_string(node.mName))
        parents.append(parent)
        mats.append(assimp_abi.matrix4(node.mTransformation))
        meshes.append([node.mMeshes[k] for k in range(node.mNumMeshes)] if node.mMeshes else [])
        children = [node.mChildren[k] for k in range(node.mNumChildren)] if node.mChildren else []
        children = [child for child in children if child]       # some importers leave NULLs
        child_count.append(len(children))
        for child in reversed(children):
            stack.append((child, index))
    return _Nodes(names, parents, np.array(mats).reshape(-1, 4, 4), meshes, child_count)


def _select_joints(nodes: _Nodes, marked: set[int]) -> list[int]:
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


def _keep_helper_chains(nodes: _Nodes, keep: set[int]) -> None:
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


def _world_matrices(nodes: _Nodes) -> np.ndarray:
    world = np.empty_like(nodes.matrices)
    for i, p in enumerate(nodes.parents):     # load-time, once per node
        world[i] = nodes.matrices[i] if p < 0 else world[p] @ nodes.matrices[i]
    return world


def _build_skeleton(nodes: _Nodes, joint_nodes: list[int], world: np.ndarray, warnings: list[str]):
    node_to_joint = {n: j for j, n in enumerate(joint_nodes)}
    parents, bases = [], []
    for n in joint_nodes:
        p = nodes.parents[n]
        parents.append(node_to_joint.get(p, -1))
        bases.append(world[p] if (p >= 0 and p not in node_to_joint) else np.eye(4))
    names = [nodes.names[n] for n in joint_nodes]
    rest = nodes.matrices[joint_nodes] if joint_nodes else np.zeros((0, 4, 4))
    broken = ~np.all(np.isfinite(rest) & (np.abs(rest) < 1e12), axis=(1, 2))
    if broken.any():                       # SVD cannot decompose them: identity, with a warning
        rest = rest.copy()
        rest[broken] = np.eye(4)
        listed = ", ".join(f"'{nodes.names[joint_nodes[j]]}'" for j in np.flatnonzero(broken)[:6])
        warnings.append(f"rest transform of {int(broken.sum())} joints ({listed}) is not finite "
                        "or absurdly large; identity used")
    t, q, s, nonuniform = vqs.from_matrix(rest) if joint_nodes else (
        np.zeros((0, 3)), np.zeros((0, 4)), np.zeros(0), np.zeros(0, bool))
    for j in np.flatnonzero(nonuniform):
        warnings.append(f"joint '{names[j]}': rest transform has non-uniform scale or shear; "
                        "shown as the closest uniform-scale VQS")
    has_child = np.zeros(len(names), bool)
    for p in parents:
        if p >= 0:
            has_child[p] = True
    skeleton = Skeleton(
        names=names, parents=np.array(parents, dtype=np.int32),
        rest_translation=t, rest_rotation=q, rest_scale=s, rest_matrix=rest,
        root_base=np.array(bases).reshape(-1, 4, 4),
        hidden=np.array([FBX_HELPER_MARK in nm for nm in names], dtype=bool),
        end_site=~has_child, rest_nonuniform=np.asarray(nonuniform, dtype=bool))
    return skeleton, node_to_joint


def _read_animation(anim, lib, index: int, node_index: dict, warnings: list[str]) -> dict:
    name = assimp_abi.ai_string(anim.mName) or f"clip{index}"
    tps = float(anim.mTicksPerSecond)
    defaulted = not (np.isfinite(tps) and tps > 0)
    if defaulted:
        tps = DEFAULT_TICKS_PER_SECOND
    layout = lib.layout
    channels = {}
    for c in range(anim.mNumChannels):
        ch = anim.mChannels[c].contents
        target = assimp_abi.ai_string(ch.mNodeName)
        node = node_index.get(target)
        if node is None:
            warnings.append(f"clip '{name}': channel names no node '{target}'; ignored")
            continue
        channels[node] = (     # (pointer, count, stride) per kind; copied by _pack_kind
            (ch.mPositionKeys, ch.mNumPositionKeys, layout.vector_key_stride),
            (ch.mRotationKeys, ch.mNumRotationKeys, layout.quat_key_stride),
            (ch.mScalingKeys, ch.mNumScalingKeys, layout.vector_key_stride),
        )
    return {"name": name, "duration_ticks": float(anim.mDuration), "tps": tps,
            "defaulted": defaulted, "channels": channels}


def _pack_kind(raw_channels: dict, kind: int, width: int, tps: float) -> TrackSet:
    """Copy one kind of keys of every channel (joint order) straight into a TrackSet.

    Times become seconds (ticks / tps); values float64 (rotations w, x, y, z).
    """
    present = [(joint, keys[kind]) for joint, keys in sorted(raw_channels.items()) if keys[kind][1]]
    if not present:
        return TrackSet.empty(1 if kind == 2 else width)
    counts = np.array([keys[1] for _, keys in present], dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(counts)])
    stride = present[0][1][2]
    times, values = assimp_abi.gather_keys(
        [(ctypes.cast(pointer, ctypes.c_void_p).value, count) for _, (pointer, count, _) in present],
        stride, width)
    times /= tps
    return TrackSet(joints=np.array([j for j, _ in present], dtype=np.int32), offsets=offsets,
                    times=times, values=values)


def _uniform_scale(tracks: TrackSet, label: str, warnings: list[str]) -> TrackSet:
    """Scale keys (K, 3) -> (K, 1): the mean of x, y, z, warning when they differ."""
    v = tracks.values
    if v.shape[1] == 3:
        spread = v.max(axis=1) - v.min(axis=1)
        bad = spread > 1e-4 * np.maximum(np.abs(v).max(axis=1), 1e-12)
        if np.any(bad):
            joints = np.unique(tracks.joints[np.searchsorted(tracks.offsets, np.flatnonzero(bad), "right") - 1])
            warnings.append(f"{label}: non-uniform scale keys on joints {joints.tolist()}; "
                            "the mean of x, y, z is used")
        tracks.values = v.mean(axis=1, keepdims=True)
    return tracks


def _build_clip(raw: dict, node_to_joint: dict, warnings: list[str]) -> Clip:
    tps = raw["tps"]
    label = f"clip '{raw['name']}'"
    by_joint = {node_to_joint[node]: keys for node, keys in raw["channels"].items()}
    sets = [_pack_kind(by_joint, kind, width, tps) for kind, width in enumerate((3, 4, 3))]
    sets[2] = _uniform_scale(sets[2], label, warnings)
    return Clip(name=raw["name"], duration=raw["duration_ticks"] / tps, ticks_per_second=tps,
                ticks_per_second_defaulted=raw["defaulted"],
                translation=sets[0], rotation=sets[1], scale=sets[2])


def _read_mesh(mesh, lib) -> dict:
    nv = mesh.mNumVertices
    bones = []
    for b in range(mesh.mNumBones):
        bone = ctypes.cast(mesh.mBones[b], ctypes.POINTER(lib.structs.FixedBone)).contents
        weights = assimp_abi.float_array(bone.mWeights, bone.mNumWeights, 2, dtype=np.uint32)
        bones.append((assimp_abi.ai_string(bone.mName), assimp_abi.matrix4(bone.mOffsetMatrix),
                      weights[:, 0], weights[:, 1].view(np.float32)))
    uv = mesh.mTextureCoords[0]
    return {
        "name": assimp_abi.ai_string(mesh.mName),
        "triangles": (mesh.mPrimitiveTypes & 0xF) == TRIANGLES,
        "vertices": assimp_abi.float_array(mesh.mVertices, nv, 3),
        "normals": assimp_abi.float_array(mesh.mNormals, nv, 3) if mesh.mNormals else np.zeros((nv, 3), np.float32),
        "uvs": assimp_abi.float_array(uv, nv, 3)[:, :2] if uv else None,
        "faces": _read_faces(mesh.mFaces, mesh.mNumFaces) if (mesh.mPrimitiveTypes & 0xF) == TRIANGLES else np.zeros((0, 3), np.uint32),
        "material": int(mesh.mMaterialIndex),
        "bone_names": [b[0] for b in bones],
        "bones": bones,
    }


def _read_faces(faces_ptr, count: int) -> np.ndarray:
    """Triangle indices (F, 3) uint32 of an aiFace array (each face owns a pointer)."""
    if count == 0:
        return np.zeros((0, 3), np.uint32)
    face_dtype = np.dtype([("n", np.uint32), ("pad", np.uint32), ("ptr", np.uint64)])
    faces = np.frombuffer((ctypes.c_char * (16 * count)).from_address(
        ctypes.cast(faces_ptr, ctypes.c_void_p).value), dtype=face_dtype)
    pointers = faces["ptr"]
    low, high = int(pointers.min()), int(pointers.max()) + 12
    if count > 2048 and (high - low) < 64 * 12 * count + 4096 and _inside_one_mapping(low, high):
        blob = np.frombuffer((ctypes.c_char * (high - low)).from_address(low), dtype=np.uint8)
        offsets = (pointers - low).astype(np.int64)[:, None] + np.arange(12, step=4)
        return blob.view(np.uint8)[(offsets[..., None] + np.arange(4)).reshape(-1)] \
            .view(np.uint32).reshape(count, 3).copy()
    out = np.empty((count, 3), np.uint32)
    for f in range(count):                     # few faces, or scattered allocations
        ctypes.memmove(out[f].ctypes.data, int(pointers[f]), 12)
    return out


def _inside_one_mapping(low: int, high: int) -> bool:
    """Whether [low, high) lies inside one readable mapping of this process."""
    try:
        with open("/proc/self/maps") as maps:
            for line in maps:
                span, perms = line.split()[:2]
                start, end = (int(x, 16) for x in span.split("-"))
                if start <= low and high <= end:
                    return perms.startswith("r")
    except OSError:
        pass
    return False


def _nearest_joint(node: int, nodes: _Nodes, node_to_joint: dict, world: np.ndarray):
    """The joint a mesh's node moves with (itself or its nearest ancestor
    joint, else -1) and the node's rest transform relative to that joint."""
    n = node
    while n >= 0 and n not in node_to_joint:
        n = nodes.parents[n]
    if n < 0:
        return -1, np.eye(4)
    return node_to_joint[n], np.linalg.inv(world[n]) @ world[node]


def _build_meshes(raw_meshes, nodes: _Nodes, node_index: dict, node_to_joint: dict,
                  world: np.ndarray) -> list[Mesh]:
    owner = {}
    for n, mesh_ids in enumerate(nodes.meshes):
        for m in mesh_ids:
            owner.setdefault(m, n)
    out = []
    for m, raw in enumerate(raw_meshes):
        if not raw["triangles"] or len(raw["faces"]) == 0:
            continue
        node = owner.get(m, 0)
        joint, offset = _nearest_joint(node, nodes, node_to_joint, world)
        bones = [b for b in raw["bones"] if b[0] in node_index]
        bone_joints = np.array([node_to_joint[node_index[b[0]]] for b in bones], dtype=np.int32)
        counts = [len(b[2]) for b in bones]
        out.append(Mesh(
            name=raw["name"], vertices=raw["vertices"], normals=raw["normals"], uvs=raw["uvs"],
            faces=raw["faces"], material_index=raw["material"], node_name=nodes.names[node],
            node_joint=joint, node_matrix=world[node], node_offset=offset,
            bone_joints=bone_joints,
            offsets=np.array([b[1] for b in bones]).reshape(-1, 4, 4),
            weight_vertex=np.concatenate([b[2] for b in bones]) if bones else np.zeros(0, np.uint32),
            weight_bone=np.repeat(np.arange(len(bones), dtype=np.int32), counts),
            weight_value=np.concatenate([b[3] for b in bones]) if bones else np.zeros(0, np.float32)))
    return out
