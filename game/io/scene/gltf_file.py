"""A glTF file (.gltf with embedded or external buffers, or .glb) read
once for the loader's fix-ups of what assimp gives (:mod:`.gltf_order`,
:mod:`.gltf_samplers`): its JSON and its accessors as numpy arrays, the
buffers read (or base64-decoded) on first use and kept."""
from __future__ import annotations

import base64
import json
import os
import struct

import numpy as np

_COMPONENTS = {5121: np.uint8, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
_WIDTHS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}
ERRORS = (OSError, ValueError, KeyError, IndexError, TypeError, struct.error)   # of a malformed file


class GltfFile:
    """``document``: the JSON; :meth:`accessor` an accessor's values."""

    def __init__(self, document: dict, buffers: list):
        self.document = document
        self._buffers = buffers

    def accessor(self, index: int) -> np.ndarray:
        """Accessor ``index``'s values (count, width), or (count,) for
        scalars; ValueError for what this reader does not handle (sparse)."""
        return _accessor(self.document, self._buffers, index)


def read(path: str) -> GltfFile | None:
    """The glTF file at ``path``; None for another format or a file this
    reader cannot parse (the fix-ups then leave assimp's data as it is)."""
    if not path.lower().endswith((".gltf", ".glb")):
        return None
    try:
        return GltfFile(*_parse(path))
    except ERRORS:
        return None


def _parse(path: str) -> tuple[dict, list]:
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
