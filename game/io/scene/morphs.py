"""Morph targets (blend shapes) of an imported scene and the clips' weight keys.

A mesh's targets are assimp's anim meshes (``aiMesh.mAnimMeshes``): absolute
replacement positions and normals, which become deltas from the mesh's own
(``target - base``: relative morphing, ``v + sum_t w_t * delta_t``, the same
for glTF, FBX and Collada's normalised targets), their names and default
weights (``aiAnimMesh.mWeight``).  A clip's weights are its morph channels
(``aiAnimation.mMorphMeshChannels``): each names a node and holds keys of
(time in ticks, target indices, weights), which drive the targets of every
mesh on that node.  assimp keeps no interpolation per morph key: weights
are linear between keys.
"""
from __future__ import annotations

import ctypes

import numpy as np

from game.core.model import Mesh, TrackSet
from game.io.assimp import abi


def read_targets(mesh, vertices: np.ndarray, normals: np.ndarray, has_normals: bool) -> dict:
    """The anim meshes of an ``aiMesh`` as names, deltas (T, V, 3) float32 and
    default weights (T,); a target whose vertex count differs from the
    mesh's is left out (its index is kept, as zero deltas, so channel
    indices still match) and reported in ``skipped``."""
    count, nv = int(mesh.mNumAnimMeshes), len(vertices)
    positions = np.zeros((count, nv, 3), np.float32)
    target_normals = np.zeros((count, nv, 3), np.float32)
    names, defaults, skipped = [], np.zeros(count, np.float32), []
    for t in range(count):
        target = mesh.mAnimMeshes[t].contents
        names.append(abi.ai_string(target.mName))
        defaults[t] = float(target.mWeight)
        if int(target.mNumVertices) != nv:
            skipped.append((t, int(target.mNumVertices)))
            continue
        if target.mVertices:
            positions[t] = abi.float_array(target.mVertices, nv, 3) - vertices
        if target.mNormals and has_normals:
            target_normals[t] = abi.float_array(target.mNormals, nv, 3) - normals
    return {"names": names, "positions": positions, "normals": target_normals,
            "defaults": defaults, "skipped": skipped}


def read_channels(anim) -> list[tuple[str, np.ndarray, list[np.ndarray], list[np.ndarray]]]:
    """The morph channels of an ``aiAnimation``: per channel (node name,
    key times in ticks (K,), per key the target indices and the weights)."""
    channels = []
    for c in range(int(anim.mNumMorphMeshChannels)):
        channel = anim.mMorphMeshChannels[c].contents
        keys = channel.mKeys
        times = np.empty(int(channel.mNumKeys))
        indices, weights = [], []
        for k in range(len(times)):
            key = keys[k]
            n = int(key.mNumValuesAndWeights)
            times[k] = key.mTime
            indices.append(_array(key.mValues, n, np.uint32))
            weights.append(_array(key.mWeights, n, np.float64))
        channels.append((abi.ai_string(channel.mName), times, indices, weights))
    return channels


def _array(pointer, count: int, dtype) -> np.ndarray:
    if count == 0 or not pointer:
        return np.zeros(0, dtype)
    size = count * np.dtype(dtype).itemsize
    address = ctypes.cast(pointer, ctypes.c_void_p).value
    return np.frombuffer((ctypes.c_char * size).from_address(address), dtype=dtype).copy()


def _morphed_meshes(meshes: list[Mesh], channel: str) -> list[int]:
    """The meshes with targets a morph channel drives: those of its node
    (glTF), or of node ``N`` for assimp's FBX name ``N*<geometry index>``
    (every mesh of that node: the geometry's material parts share its shapes)."""
    found = [m for m, mesh in enumerate(meshes) if mesh.node_name == channel and mesh.morph_count]
    head, star, index = channel.rpartition("*")
    if not found and star and index.isdigit():
        found = [m for m, mesh in enumerate(meshes) if mesh.node_name == head and mesh.morph_count]
    return found


def fbx_defaults(meshes: list[Mesh], path: str, warnings: list[str]) -> None:
    """assimp (5.2 and 6.0) gives every FBX blend shape a default weight of
    1 (it reads DeformPercent only for channels with in-between shapes), so
    an FBX face would show every shape fully applied at rest: when all of a
    mesh's defaults are exactly 1, they become 0 (what Blender and Maya
    files nearly always hold), with a warning."""
    if not path.lower().endswith(".fbx"):
        return
    for mesh in meshes:
        if mesh.morph_count and np.all(mesh.morph_defaults == 1.0):
            mesh.morph_defaults = np.zeros(mesh.morph_count, np.float32)
            warnings.append(f"mesh '{mesh.name}': assimp gives its {mesh.morph_count} FBX blend "
                            "shapes the default weight 1 (it does not read DeformPercent); 0 used")


def build_weights(channels: list, meshes: list[Mesh], tps: float, label: str,
                  warnings: list[str]) -> TrackSet:
    """The weight tracks of a clip: one track per morph slot a channel drives
    (slot = the model's ``morph_bases()[mesh] + target``), keys in seconds,
    values (K, 1).  A channel naming no morphed mesh's node, and target
    indices beyond a mesh's targets, are left out with a warning."""
    bases = np.concatenate([[0], np.cumsum([m.morph_count for m in meshes])])
    tracks: dict[int, tuple[list, list]] = {}
    for node, times, indices, weights in channels:
        targets = _morphed_meshes(meshes, node)
        if not targets:
            warnings.append(f"{label}: morph channel names '{node}', which holds no mesh with "
                            "morph targets; ignored")
            continue
        beyond = set()
        for m in targets:
            for time, index, weight in zip(times, indices, weights):
                inside = index < meshes[m].morph_count
                beyond.update(index[~inside].tolist())
                for t, w in zip(index[inside], weight[inside]):
                    keys = tracks.setdefault(int(bases[m] + t), ([], []))
                    keys[0].append(time / tps)
                    keys[1].append(w)
        if beyond:
            warnings.append(f"{label}: morph channel '{node}' names targets "
                            f"{sorted(beyond)[:5]} beyond its mesh's targets; ignored")
    if not tracks:
        return TrackSet.empty(1)
    slots = sorted(tracks)
    counts = np.array([len(tracks[s][0]) for s in slots], np.int64)
    return TrackSet(joints=np.array(slots, np.int32),
                    offsets=np.concatenate([[0], np.cumsum(counts)]).astype(np.int64),
                    times=np.concatenate([np.asarray(tracks[s][0], np.float64) for s in slots]),
                    values=np.concatenate([np.asarray(tracks[s][1], np.float64) for s in slots])[:, None])
