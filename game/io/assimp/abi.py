"""The C ABI of libassimp as the viewer reads it through ctypes.

pyassimp's struct definitions supply most layouts, but pyassimp 5.2.5's
``Bone`` lacks ``mArmature`` and ``mNode`` (present in libassimp 5.1+), and
its key structs follow 5.2.  This module holds the layout facts that vary
between versions (checked against the real library by
:mod:`game.io.assimp.probe`), the fixed ``Bone`` and the copies of C arrays
into numpy.  Nothing here outlives the imported scene: callers copy what they
keep before the scene is released.

Quaternions in assimp memory are stored **w, x, y, z** (the order used in
the whole project).
"""
from __future__ import annotations

import ctypes
import functools
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Layout:
    """Byte layout facts that vary between libassimp versions."""

    version: tuple[int, int, int]
    vector_key_stride: int
    quat_key_stride: int


# Layouts known from the upstream headers (byte offsets compared with
# offsetof on the 5.2.5 and 6.0.5 headers), each checked on the real library
# at start (game.io.assimp.probe).  Tested here: 5.2 (Debian 12's libassimp5,
# which reports 5.2.4) and 6.0 (the cmeel-assimp wheel's 6.0.5).  Upstream
# commit da281b7f (first in v5.4.3) adds ``mInterpolation`` to the keys, which
# pads ``aiQuatKey`` from 24 to 32 bytes (``aiVectorKey`` stays 24: the field
# fills its padding).  Every other struct the viewer reads is laid out the same
# in 5.2.5 and 6.0.5.
IMPORT_FLAGS = 0x8 | 0x8000 | 0x40   # Triangulate | SortByPType | GenSmoothNormals (if absent)

_VECTOR_KEY_STRIDE = 24
_QUAT_KEY_WITH_INTERPOLATION = (5, 4, 3)     # the first release with 32-byte aiQuatKey
_SUPPORTED = ((5, 1), (5, 2), (5, 3), (5, 4), (6, 0))


def layout_for(version: tuple[int, int, int]) -> Layout | None:
    """The layout this viewer knows for a libassimp ``version`` (major,
    minor, patch), or None for a version it does not know."""
    version = tuple(version)
    if tuple(version[:2]) not in _SUPPORTED:
        return None
    quat = 32 if version >= _QUAT_KEY_WITH_INTERPOLATION else 24
    return Layout(version, _VECTOR_KEY_STRIDE, quat)


def supported_versions() -> str:
    """"5.1-5.4, 6.0": the major.minor versions :func:`layout_for` knows."""
    return "5.1-5.4, 6.0"


def fix_bone_struct(structs) -> None:
    """Give pyassimp's Bone the two node pointers libassimp >= 5.1 has, as
    ``structs.FixedBone`` (pyassimp 5.2.5's ``Bone`` lacks them)."""
    if hasattr(structs, "FixedBone"):
        return

    class Bone(ctypes.Structure):
        _fields_ = [
            ("mName", structs.String),
            ("mNumWeights", ctypes.c_uint),
            ("mArmature", ctypes.POINTER(structs.Node)),
            ("mNode", ctypes.POINTER(structs.Node)),
            ("mWeights", ctypes.POINTER(structs.VertexWeight)),
            ("mOffsetMatrix", structs.Matrix4x4),
        ]

    structs.FixedBone = Bone


def ai_string(s) -> str:
    """Decode an ``aiString`` (length-prefixed, UTF-8)."""
    length = min(int(s.length), 1023)
    return ctypes.string_at(ctypes.addressof(s) + 4, length).decode("utf-8", "replace")


def matrix4(m) -> np.ndarray:
    """An ``aiMatrix4x4`` (row-major floats, column vectors) as a (4, 4) float64 array."""
    return np.frombuffer(ctypes.string_at(ctypes.addressof(m), 64), dtype=np.float32) \
        .reshape(4, 4).astype(np.float64)


@functools.lru_cache(maxsize=None)
def _key_dtype(stride: int, width: int) -> np.dtype:
    """A key as numpy sees it: ``double mTime`` then ``width`` floats, ``stride`` bytes."""
    return np.dtype({"names": ["t", "v"], "formats": ["<f8", ("<f4", (width,))],
                     "offsets": [0, 8], "itemsize": stride})


def gather_keys(arrays: list[tuple], stride: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    """Concatenate C key arrays ``[(pointer, count), ...]`` of one kind.

    One ``memmove`` per array into a packed buffer, then one conversion:
    returns times ``(K,)`` float64 (ticks) and values ``(K, width)`` float64.
    A key is ``double mTime`` followed by ``width`` floats (3 for vectors, 4
    for quaternions in w, x, y, z order), padded to ``stride`` bytes.
    """
    total = sum(count for _, count in arrays)
    keys = np.empty(total, dtype=_key_dtype(stride, width))
    base, offset = keys.ctypes.data, 0
    for pointer, count in arrays:
        ctypes.memmove(base + offset * stride, pointer, count * stride)
        offset += count
    return keys["t"].astype(np.float64), keys["v"].astype(np.float64)


def float_array(pointer, count: int, width: int, dtype=np.float32) -> np.ndarray:
    """Copy ``count`` rows of ``width`` values from a C array."""
    if count == 0 or not pointer:
        return np.zeros((0, width), dtype=dtype)
    address = ctypes.cast(pointer, ctypes.c_void_p).value
    size = count * width * np.dtype(dtype).itemsize
    buf = (ctypes.c_char * size).from_address(address)
    return np.frombuffer(buf, dtype=dtype).reshape(count, width).copy()
