"""glTF vertices back in the file's order.

libassimp 6.0's glTF importer renumbers the vertices of every indexed
primitive in the order its triangles first use them (and drops vertices no
triangle uses); 5.2 keeps the file's order, as three.js and the glTF spec
do.  A viewer whose per-vertex output (``--export-poses --vertices``) is
compared with other readers has to give the file's order whichever library
read it.  :func:`restore` reads the file's own index and POSITION accessors
(.gltf with embedded or external buffers, or .glb) and, for each primitive
whose assimp mesh is exactly the file's vertices renumbered by first use
(checked value for value), puts every per-vertex array back in file order
and renumbers the faces and weights to match.  Anything it cannot prove
(sparse or quantised accessors, a primitive count that differs from the
meshes', unused vertices, values that differ) is left as assimp gave it.
"""
from __future__ import annotations

import base64
import json
import os
import struct

import numpy as np

_COMPONENTS = {5121: np.uint8, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
_WIDTHS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}


def restore(path: str, raw_meshes: list[dict]) -> int:
    """Put the vertices of ``raw_meshes`` (:func:`game.io.scene.meshes.read_mesh`'s,
    one per aiMesh) back in the file's order where assimp renumbered them;
    returns how many meshes were reordered (0 for other formats)."""
    if not path.lower().endswith((".gltf", ".glb")):
        return 0
    try:
        document, buffers = _read(path)
        primitives = [p for mesh in document.get("meshes", []) for p in mesh.get("primitives", [])]
        if len(primitives) != len(raw_meshes):
            return 0
        reordered = 0
        for primitive, raw in zip(primitives, raw_meshes):
            order = _first_use_order(document, buffers, primitive, raw)
            if order is not None:
                _permute(raw, order)
                reordered += 1
        return reordered
    except (OSError, ValueError, KeyError, IndexError, TypeError, struct.error):
        return 0


def _read(path: str) -> tuple[dict, list]:
    """The glTF JSON and its buffers as lazily read bytes (a callable per buffer)."""
    with open(path, "rb") as handle:
        data = handle.read()
    folder = os.path.dirname(path)
    binary = None
    if data[:4] == b"glTF":
        length = struct.unpack_from("<I", data, 12)[0]
        document = json.loads(data[20:20 + length])
        offset = 20 + length
        if offset + 8 <= len(data):
            size, kind = struct.unpack_from("<II", data, offset)
            if kind == 0x004E4942:                     # "BIN\0"
                binary = data[offset + 8:offset + 8 + size]
    else:
        document = json.loads(data)
    buffers = []
    for buffer in document.get("buffers", []):
        uri = buffer.get("uri")
        buffers.append(_lazy(binary if uri is None else uri, folder))
    return document, buffers


def _lazy(source, folder: str):
    cache = []

    def get() -> bytes:
        if not cache:
            if isinstance(source, (bytes, bytearray)):
                cache.append(bytes(source))
            elif source.startswith("data:"):
                cache.append(base64.b64decode(source.split(",", 1)[1]))
            else:
                from urllib.parse import unquote
                with open(os.path.join(folder, unquote(source)), "rb") as handle:
                    cache.append(handle.read())
        return cache[0]
    return get


def _accessor(document: dict, buffers: list, index: int) -> np.ndarray:
    """An accessor's values (count, width) (or (count,) for scalars); ValueError
    for what this reader does not handle (sparse, normalised integers as floats)."""
    accessor = document["accessors"][index]
    if "sparse" in accessor or "bufferView" not in accessor:
        raise ValueError("sparse or bufferless accessor")
    view = document["bufferViews"][accessor["bufferView"]]
    dtype = np.dtype(_COMPONENTS[accessor["componentType"]])
    width, count = _WIDTHS[accessor["type"]], accessor["count"]
    start = view.get("byteOffset", 0) + accessor.get("byteOffset", 0)
    stride = view.get("byteStride", 0) or width * dtype.itemsize
    blob = buffers[view["buffer"]]()
    if count and start + stride * (count - 1) + width * dtype.itemsize > len(blob):
        raise ValueError("accessor beyond its buffer")
    values = np.ndarray((count, width), dtype, blob, start, (stride, dtype.itemsize))
    return values[:, 0].copy() if width == 1 else values.copy()


def _first_use_order(document: dict, buffers: list, primitive: dict, raw: dict):
    """For an indexed primitive that assimp renumbered by first use: the file
    index of each assimp vertex (a permutation); None when the mesh already
    is in file order, or the renumbering cannot be proven."""
    if "indices" not in primitive or primitive.get("extensions"):
        return None
    positions = _accessor(document, buffers, primitive["attributes"]["POSITION"])
    if positions.dtype != np.float32 or len(positions) != len(raw["vertices"]):
        return None                                   # quantised, or vertices dropped
    if np.array_equal(positions, raw["vertices"]):
        return None                                   # already the file's order (5.2)
    indices = _accessor(document, buffers, primitive["indices"]).astype(np.int64)
    if len(indices) == 0 or indices.max() >= len(positions):
        return None
    first, seen = np.unique(indices, return_index=True)
    order = first[np.argsort(seen, kind="stable")]    # file indices by first use
    if len(order) != len(positions) or not np.array_equal(positions[order], raw["vertices"]):
        return None
    return order


def _permute(raw: dict, order: np.ndarray) -> None:
    """Move assimp vertex ``k`` to file index ``order[k]`` in every per-vertex
    array of ``raw``; faces and bone weights follow."""
    def back(array):
        out = np.empty_like(array)
        out[order] = array
        return out

    for name in ("vertices", "normals"):
        raw[name] = back(raw[name])
    if raw["uvs"] is not None:
        raw["uvs"] = back(raw["uvs"])
    raw["faces"] = order[raw["faces"]].astype(np.uint32)
    raw["bones"] = [(name, offset, order[ids].astype(np.uint32), weights)
                    for name, offset, ids, weights in raw["bones"]]
    targets = raw["targets"]
    for name in ("positions", "normals"):
        targets[name] = targets[name][:, np.argsort(order)]
