"""Check the struct layout the viewer reads against the real libassimp.

A version number says which layout a library *should* have; this module
checks the one it *has*.  :func:`layout_problem` writes a tiny glTF file whose
every value is known (:func:`probe_gltf`: two joints, a skinned quad, one clip
with translation, rotation and scale keys), imports it with the viewer's
flags and reads it back through the same structs and array copies the scene
reader uses: node names, transforms and children; mesh vertices, normals,
UVs, faces, bones (names, weights, offset matrices, node pointers); the
clip's ticks and each key kind's times and values.  A wrong stride (keys,
faces, weights) or a shifted field reads values that differ from the known
ones; the first difference is reported in words (``None`` when all agree).

Costs one import of a ~3 kB file, about 2 ms.  Quaternions: w, x, y, z.
"""
from __future__ import annotations

import base64
import ctypes
import json
import math
import os
import tempfile

import numpy as np

from game.io.assimp import abi

POSITIONS = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], np.float32)
NORMALS = np.array([[0, 0, 1]] * 4, np.float32)
UVS = np.array([[0.125, 0.25], [0.5, 0.25], [0.5, 0.75], [0.125, 0.75]], np.float32)
JOINTS = np.array([[0, 0, 0, 0], [0, 0, 0, 0], [0, 1, 0, 0], [1, 0, 0, 0]], np.uint8)
WEIGHTS = np.array([[1, 0, 0, 0], [1, 0, 0, 0], [0.25, 0.75, 0, 0], [1, 0, 0, 0]], np.float32)
FACES = np.array([0, 1, 2, 0, 2, 3], np.uint16)
HIP, ARM = "probe_hip", "probe_arm"
HIP_AT, ARM_AT = (0.0, 1.0, 0.0), (0.0, 2.0, 0.0)          # rest translations (arm under hip)
TIMES = np.array([0.0, 0.5, 1.0], np.float32)               # seconds
HIP_POSITIONS = np.array([[0, 1, 0], [0.25, 1.5, 0], [0.5, 2, 0]], np.float32)
_Q = 1 / math.sqrt(30)
ARM_ROTATIONS_WXYZ = np.array([[1, 0, 0, 0], [4 * _Q, 1 * _Q, 2 * _Q, 3 * _Q],
                               [0.8, 0, 0, 0.6]], np.float32)
SCALE_TIMES = np.array([0.0, 1.0], np.float32)
HIP_SCALES = np.array([[1, 1, 1], [2, 3, 4]], np.float32)
_TOLERANCE = 1e-5


def probe_gltf() -> str:
    """The probe as glTF 2.0 text (one embedded base64 buffer)."""
    chunks, views, accessors = [], [], []

    def add(array: np.ndarray, kind: str, component: int, target: int | None = None) -> int:
        offset = sum(len(c) for c in chunks)
        data = array.tobytes()
        chunks.append(data + b"\0" * (-len(data) % 4))
        view = {"buffer": 0, "byteOffset": offset, "byteLength": len(data)}
        if target:
            view["target"] = target
        views.append(view)
        accessor = {"bufferView": len(views) - 1, "componentType": component,
                    "count": len(array), "type": kind}
        if kind == "VEC3" and array.dtype == np.float32:
            accessor["min"], accessor["max"] = array.min(0).tolist(), array.max(0).tolist()
        if kind == "SCALAR" and array.dtype == np.float32:
            accessor["min"], accessor["max"] = [float(array.min())], [float(array.max())]
        accessors.append(accessor)
        return len(accessors) - 1

    position = add(POSITIONS, "VEC3", 5126, 34962)
    normal = add(NORMALS, "VEC3", 5126, 34962)
    uv = add(UVS, "VEC2", 5126, 34962)
    joints = add(JOINTS, "VEC4", 5121, 34962)
    weights = add(WEIGHTS, "VEC4", 5126, 34962)
    indices = add(FACES, "SCALAR", 5123, 34963)
    inverse_bind = np.stack([_translation(-HIP_AT[1]), _translation(-HIP_AT[1] - ARM_AT[1])])
    bind = add(inverse_bind.transpose(0, 2, 1).reshape(2, 16).astype(np.float32), "MAT4", 5126)
    times = add(TIMES, "SCALAR", 5126)
    scale_times = add(SCALE_TIMES, "SCALAR", 5126)
    hip_positions = add(HIP_POSITIONS, "VEC3", 5126)
    arm_rotations = add(ARM_ROTATIONS_WXYZ[:, [1, 2, 3, 0]].copy(), "VEC4", 5126)   # glTF: x, y, z, w
    hip_scales = add(HIP_SCALES, "VEC3", 5126)
    blob = b"".join(chunks)
    document = {
        "asset": {"version": "2.0", "generator": "skelview layout probe"},
        "scene": 0, "scenes": [{"nodes": [0]}],
        "nodes": [{"name": "probe_root", "children": [1, 3]},
                  {"name": HIP, "translation": list(HIP_AT), "children": [2]},
                  {"name": ARM, "translation": list(ARM_AT)},
                  {"name": "probe_mesh", "mesh": 0, "skin": 0}],
        "meshes": [{"name": "probe_quad", "primitives": [{
            "attributes": {"POSITION": position, "NORMAL": normal, "TEXCOORD_0": uv,
                           "JOINTS_0": joints, "WEIGHTS_0": weights},
            "indices": indices, "mode": 4}]}],
        "skins": [{"joints": [1, 2], "inverseBindMatrices": bind, "skeleton": 1}],
        "animations": [{"name": "probe_clip", "samplers": [
            {"input": times, "output": hip_positions, "interpolation": "LINEAR"},
            {"input": times, "output": arm_rotations, "interpolation": "LINEAR"},
            {"input": scale_times, "output": hip_scales, "interpolation": "LINEAR"}],
            "channels": [{"sampler": 0, "target": {"node": 1, "path": "translation"}},
                         {"sampler": 1, "target": {"node": 2, "path": "rotation"}},
                         {"sampler": 2, "target": {"node": 1, "path": "scale"}}]}],
        "buffers": [{"byteLength": len(blob), "uri": "data:application/octet-stream;base64,"
                     + base64.b64encode(blob).decode("ascii")}],
        "bufferViews": views, "accessors": accessors,
    }
    return json.dumps(document)


def _translation(y: float) -> np.ndarray:
    m = np.eye(4, dtype=np.float32)
    m[1, 3] = y
    return m


def layout_problem(lib) -> str | None:
    """Import the probe with ``lib`` (a :class:`game.io.assimp.library.Library`
    whose functions are bound) and compare what the viewer's structs read
    with the known values: ``None`` when all agree, else the first
    difference in words."""
    fd, path = tempfile.mkstemp(prefix="skelview-probe-", suffix=".gltf")
    try:
        with os.fdopen(fd, "w") as handle:
            handle.write(probe_gltf())
        scene_ptr = lib.import_file(os.fsencode(path), abi.IMPORT_FLAGS)
        if not scene_ptr:
            return f"it could not import the probe file ({lib.error_string().strip()})"
        try:
            return _scene_problem(scene_ptr.contents, lib)
        except (ValueError, IndexError, KeyError, OverflowError) as exc:
            return f"reading the probe failed ({type(exc).__name__}: {exc})"
        finally:
            lib.release_import(scene_ptr)
    finally:
        os.unlink(path)


def _scene_problem(scene, lib) -> str | None:
    if (scene.mNumMeshes, scene.mNumAnimations) != (1, 1) or not scene.mRootNode:
        return (f"aiScene: read {scene.mNumMeshes} meshes and {scene.mNumAnimations} "
                "animations, expected 1 and 1")
    nodes = _nodes(scene.mRootNode.contents)
    return (_nodes_problem(nodes) or _mesh_problem(scene.mMeshes[0].contents, lib)
            or _clip_problem(scene.mAnimations[0].contents, lib))


def _nodes(root) -> dict:
    """Every node by name: (node, its 4x4 transform, child names)."""
    found, stack = {}, [root]
    while stack and len(found) < 64:
        node = stack.pop()
        children = [node.mChildren[i].contents for i in range(min(node.mNumChildren, 64))
                    if node.mChildren[i]]
        found[abi.ai_string(node.mName)] = (node, abi.matrix4(node.mTransformation),
                                           [abi.ai_string(c.mName) for c in children])
        stack.extend(children)
    return found


def _nodes_problem(nodes: dict) -> str | None:
    if HIP not in nodes or ARM not in nodes:
        return f"aiNode: read the node names {sorted(nodes)[:6]}, expected {HIP} and {ARM}"
    if ARM not in nodes[HIP][2]:
        return f"aiNode: {ARM} is not read as a child of {HIP} (children: {nodes[HIP][2]})"
    for name, at in ((HIP, HIP_AT), (ARM, ARM_AT)):
        got = nodes[name][1][:3, 3]
        if not np.allclose(got, at, atol=_TOLERANCE):
            return f"aiNode.mTransformation of {name}: read translation {got.tolist()}, expected {list(at)}"
    return None


def _mesh_problem(mesh, lib) -> str | None:
    n = mesh.mNumVertices
    if n != len(POSITIONS) or mesh.mNumFaces != len(FACES) // 3:
        return f"aiMesh: read {n} vertices and {mesh.mNumFaces} faces, expected 4 and 2"
    for label, pointer, want in (("mVertices", mesh.mVertices, POSITIONS),
                                 ("mNormals", mesh.mNormals, NORMALS)):
        got = abi.float_array(pointer, n, 3)
        if not np.allclose(got, want, atol=_TOLERANCE):
            return f"aiMesh.{label}: read {got.tolist()}, expected {want.tolist()}"
    uv = abi.float_array(mesh.mTextureCoords[0], n, 3)[:, :2]
    if not (np.allclose(uv[:, 0], UVS[:, 0], atol=_TOLERANCE) and
            (np.allclose(uv[:, 1], UVS[:, 1], atol=_TOLERANCE) or
             np.allclose(uv[:, 1], 1 - UVS[:, 1], atol=_TOLERANCE))):
        return f"aiMesh.mTextureCoords[0]: read {uv.tolist()}, expected {UVS.tolist()}"
    faces = [[mesh.mFaces[f].mIndices[k] for k in range(min(mesh.mFaces[f].mNumIndices, 4))]
             for f in range(mesh.mNumFaces)]
    if faces != FACES.reshape(-1, 3).tolist():
        return f"aiFace: read the faces {faces}, expected {FACES.reshape(-1, 3).tolist()}"
    return _bones_problem(mesh, lib)


def _bones_problem(mesh, lib) -> str | None:
    expected = {HIP: ({0: 1.0, 1: 1.0, 2: 0.25}, -HIP_AT[1]),
                ARM: ({2: 0.75, 3: 1.0}, -HIP_AT[1] - ARM_AT[1])}
    bones = {}
    for b in range(min(mesh.mNumBones, 8)):
        bone = ctypes.cast(mesh.mBones[b], ctypes.POINTER(lib.structs.FixedBone)).contents
        bones[abi.ai_string(bone.mName)] = bone
    if sorted(bones) != sorted(expected):
        return f"aiBone.mName: read the bones {sorted(bones)}, expected {sorted(expected)}"
    for name, (want_weights, offset_y) in expected.items():
        bone = bones[name]
        pairs = abi.float_array(bone.mWeights, bone.mNumWeights, 2, dtype=np.uint32)
        got = {int(v): float(w) for v, w in zip(pairs[:, 0], pairs[:, 1].view(np.float32))
               if w != 0}
        if got.keys() != want_weights.keys() or not np.allclose(
                [got[k] for k in want_weights], list(want_weights.values()), atol=_TOLERANCE):
            return f"aiBone.mWeights of {name}: read {got}, expected {want_weights}"
        offset = abi.matrix4(bone.mOffsetMatrix)
        if not np.allclose(offset, _translation(offset_y), atol=_TOLERANCE):
            return f"aiBone.mOffsetMatrix of {name}: read {offset.round(4).tolist()}"
        if bone.mNode and abi.ai_string(bone.mNode.contents.mName) != name:
            return f"aiBone.mNode of {name} points at a node named " \
                   f"{abi.ai_string(bone.mNode.contents.mName)!r}"
    return None


def _clip_problem(anim, lib) -> str | None:
    tps = anim.mTicksPerSecond or 25.0
    channels = {}
    for c in range(min(anim.mNumChannels, 8)):
        channel = anim.mChannels[c].contents
        channels[abi.ai_string(channel.mNodeName)] = channel
    if HIP not in channels or ARM not in channels:
        return f"aiNodeAnim.mNodeName: read the channels {sorted(channels)}, expected {HIP} and {ARM}"
    layout = lib.layout
    checks = (
        ("aiVectorKey (position) of " + HIP, channels[HIP].mPositionKeys,
         channels[HIP].mNumPositionKeys, layout.vector_key_stride, 3, TIMES, HIP_POSITIONS),
        ("aiQuatKey (rotation) of " + ARM, channels[ARM].mRotationKeys,
         channels[ARM].mNumRotationKeys, layout.quat_key_stride, 4, TIMES, ARM_ROTATIONS_WXYZ),
        ("aiVectorKey (scaling) of " + HIP, channels[HIP].mScalingKeys,
         channels[HIP].mNumScalingKeys, layout.vector_key_stride, 3, SCALE_TIMES, HIP_SCALES))
    for label, pointer, count, stride, width, want_times, want_values in checks:
        if count != len(want_times):
            return f"{label}: read {count} keys, expected {len(want_times)}"
        address = ctypes.cast(pointer, ctypes.c_void_p).value
        times, values = abi.gather_keys([(address, count)], stride, width)
        if np.allclose(times / tps, want_times, atol=_TOLERANCE) and \
                np.allclose(values, want_values, atol=_TOLERANCE):
            continue
        actual = _key_stride(address, tps * float(want_times[1]))
        apart = f"the keys are {actual} bytes apart" if actual else "the keys do not match"
        return (f"{label}: {apart}, the viewer reads {stride} (times read "
                f"{(times / tps).round(4).tolist()} s, expected {want_times.tolist()})")
    return None


def _key_stride(address: int, second_time: float) -> int | None:
    """The byte distance at which the second key's ``double mTime`` is found."""
    for stride in (16, 24, 32, 40, 48):
        value = ctypes.c_double.from_address(address + stride).value
        if math.isclose(value, second_time, rel_tol=1e-9, abs_tol=1e-9):
            return stride
    return None
