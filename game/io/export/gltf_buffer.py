"""The binary side of a glTF 2.0 file: one buffer, its views and accessors,
and writing the result as GLB or as .gltf with the buffer embedded.

Arrays go in little-endian as glTF wants (float32, uint32, uint16, uint8),
each view 4-byte aligned.  Writing is atomic: the file is written under a
temporary name in the output's folder, then renamed over ``out`` (nothing
half-written is left behind on failure).
"""
from __future__ import annotations

import base64
import json
import os
import struct

import numpy as np

from game.core.errors import OutputError
from game.io.aligned_io import replace_atomically

FLOAT, UINT32, UINT16, UINT8 = 5126, 5125, 5123, 5121
COMPONENTS = {FLOAT: np.dtype("<f4"), UINT32: np.dtype("<u4"), UINT16: np.dtype("<u2"), UINT8: np.dtype("u1")}
TYPES = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4", 16: "MAT4"}
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963
GLB_MAGIC, GLB_VERSION = 0x46546C67, 2
JSON_CHUNK, BIN_CHUNK = 0x4E4F534A, 0x004E4942


class BinaryBuffer:
    """The glTF ``buffers[0]`` being built, with its ``bufferViews`` and ``accessors``."""

    def __init__(self):
        self._parts: list[bytes] = []
        self.length = 0
        self.views: list[dict] = []
        self.accessors: list[dict] = []

    def view(self, data: bytes, target: int | None = None) -> int:
        """A buffer view holding ``data`` (padded to 4 bytes); its index."""
        view = {"buffer": 0, "byteOffset": self.length, "byteLength": len(data)}
        if target is not None:
            view["target"] = target
        pad = (-len(data)) % 4
        self._parts.append(bytes(data) + b"\0" * pad)
        self.length += len(data) + pad
        self.views.append(view)
        return len(self.views) - 1

    def accessor(self, values, component: int, target: int | None = None, bounds: bool = False,
                 normalized: bool = False) -> int:
        """An accessor over ``values`` (n,) or (n, k) in ``component``'s type
        (k = 1, 2, 3, 4 or 16: a MAT4 given as (n, 4, 4) row-major matrices
        is stored column-major); ``bounds`` adds ``min``/``max`` (POSITION and
        animation inputs need them).  Its index."""
        array = np.asarray(values)
        if array.ndim == 3:                                      # (n, 4, 4) -> column-major
            array = np.swapaxes(array, 1, 2).reshape(len(array), 16)
        width = 1 if array.ndim == 1 else array.shape[1]
        data = np.ascontiguousarray(array, dtype=COMPONENTS[component])
        accessor = {"bufferView": self.view(data.tobytes(), target), "componentType": component,
                    "count": int(len(array)), "type": TYPES[width]}
        if normalized:
            accessor["normalized"] = True
        if bounds and len(array):
            flat = data.reshape(len(array), width)
            cast = float if component == FLOAT else int
            accessor["min"] = [cast(v) for v in flat.min(axis=0)]
            accessor["max"] = [cast(v) for v in flat.max(axis=0)]
        self.accessors.append(accessor)
        return len(self.accessors) - 1

    def data(self) -> bytes:
        return b"".join(self._parts)


def glb_bytes(document: dict, binary: bytes) -> bytes:
    """A GLB container: the JSON chunk (padded with spaces) and, when there is
    one, the BIN chunk (padded with zeros), each 4-byte aligned."""
    text = json.dumps(document, separators=(",", ":")).encode("utf-8")
    text += b" " * ((-len(text)) % 4)
    chunks = struct.pack("<II", len(text), JSON_CHUNK) + text
    if binary:
        binary = binary + b"\0" * ((-len(binary)) % 4)
        chunks += struct.pack("<II", len(binary), BIN_CHUNK) + binary
    return struct.pack("<III", GLB_MAGIC, GLB_VERSION, 12 + len(chunks)) + chunks


def gltf_bytes(document: dict, binary: bytes) -> bytes:
    """A .gltf JSON file with the buffer embedded as a base64 data URI."""
    if binary and document.get("buffers"):
        document["buffers"][0]["uri"] = ("data:application/octet-stream;base64,"
                                         + base64.b64encode(binary).decode("ascii"))
    return json.dumps(document, indent=1).encode("utf-8")


def write_atomically(out: str, data: bytes) -> None:
    """Write ``data`` to ``out`` through a temporary file in its folder and a
    rename; OutputError naming ``out`` when that is not possible."""
    folder = os.path.dirname(os.path.abspath(out))
    if not os.path.isdir(folder):
        raise OutputError(out, f"cannot write the export: the folder {folder} does not exist")
    if os.path.isdir(out):
        raise OutputError(out, "cannot write the export: it is a folder")
    try:
        replace_atomically(out, [data], ".export-", mode=0o644)
    except OSError as exc:
        raise OutputError(out, f"cannot write the export ({exc.strerror or exc})") from exc
