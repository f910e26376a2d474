"""The triangle meshes of an imported scene, with their bones and weights.

Vertices, normals and UVs stay float32 as assimp stores them; faces are
uint32 (F, 3).  A mesh moves with the joint of its node (the node itself or
its nearest ancestor joint); only triangle meshes are kept.
"""
from __future__ import annotations

import ctypes

import numpy as np

from game.core.model import Mesh
from game.io.assimp import abi
from game.io.scene import morphs
from game.io.scene.nodes import Nodes

TRIANGLES = 0x4                   # aiPrimitiveType_TRIANGLE


def read_mesh(mesh, lib) -> dict:
    """Copy the arrays of an ``aiMesh`` (and its bones' weights) into a dict."""
    nv = mesh.mNumVertices
    bones = []
    for b in range(mesh.mNumBones):
        bone = ctypes.cast(mesh.mBones[b], ctypes.POINTER(lib.structs.FixedBone)).contents
        weights = abi.float_array(bone.mWeights, bone.mNumWeights, 2, dtype=np.uint32)
        bones.append((abi.ai_string(bone.mName), abi.matrix4(bone.mOffsetMatrix),
                      weights[:, 0], weights[:, 1].view(np.float32)))
    uv = mesh.mTextureCoords[0]
    vertices = abi.float_array(mesh.mVertices, nv, 3)
    normals = abi.float_array(mesh.mNormals, nv, 3) if mesh.mNormals else np.zeros((nv, 3), np.float32)
    return {
        "name": abi.ai_string(mesh.mName),
        "triangles": (mesh.mPrimitiveTypes & 0xF) == TRIANGLES,
        "vertices": vertices,
        "normals": normals,
        "targets": morphs.read_targets(mesh, vertices, normals, bool(mesh.mNormals)),
        "uvs": abi.float_array(uv, nv, 3)[:, :2] if uv else None,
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


def build_meshes(raw_meshes, nodes: Nodes, node_index: dict, node_to_joint: dict,
                 world: np.ndarray, warnings: list[str]) -> list[Mesh]:
    """The Mesh of every triangle mesh of :func:`read_mesh` that has faces,
    placed at its (first) node, with its morph targets; bones naming no node
    are left out."""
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
        targets = raw["targets"]
        for t, count in targets["skipped"]:
            warnings.append(f"mesh '{raw['name']}': morph target {t} has {count} vertices, the "
                            f"mesh {len(raw['vertices'])}; left at zero")
        out.append(Mesh(
            name=raw["name"], vertices=raw["vertices"], normals=raw["normals"], uvs=raw["uvs"],
            faces=raw["faces"], material_index=raw["material"], node_name=nodes.names[node],
            node_joint=joint, node_matrix=world[node], node_offset=offset,
            bone_joints=bone_joints,
            offsets=np.array([b[1] for b in bones]).reshape(-1, 4, 4),
            weight_vertex=np.concatenate([b[2] for b in bones]) if bones else np.zeros(0, np.uint32),
            weight_bone=np.repeat(np.arange(len(bones), dtype=np.int32), counts),
            weight_value=np.concatenate([b[3] for b in bones]) if bones else np.zeros(0, np.float32),
            morph_names=targets["names"], morph_positions=targets["positions"],
            morph_normals=targets["normals"], morph_defaults=targets["defaults"]))
    return out


def _nearest_joint(node: int, nodes: Nodes, node_to_joint: dict, world: np.ndarray):
    """The joint a mesh's node moves with (itself or its nearest ancestor
    joint, else -1) and the node's rest transform relative to that joint."""
    n = node
    while n >= 0 and n not in node_to_joint:
        n = nodes.parents[n]
    if n < 0:
        return -1, np.eye(4)
    return node_to_joint[n], np.linalg.inv(world[n]) @ world[node]
