"""The C ABI of the installed libassimp, read through ctypes.

pyassimp finds and opens libassimp and supplies most struct layouts, but
pyassimp 5.2.5's ``Bone`` lacks ``mArmature`` and ``mNode`` (present in
libassimp 5.1+), and its key structs follow 5.2.  This module checks the
library's version, fixes the layouts that differ and exposes key arrays as
zero-copy numpy views.  Nothing here outlives the imported scene: callers copy
what they keep before :func:`release` is called.

Quaternions in assimp memory are stored **w, x, y, z** (the order used in
the whole project).
"""
from __future__ import annotations

import ctypes
import functools
from dataclasses import dataclass

import numpy as np

from game.core.errors import ModelError


@dataclass(frozen=True)
class Layout:
    """Byte layout facts that vary between libassimp versions."""

    version: tuple[int, int, int]
    vector_key_stride: int
    quat_key_stride: int


# Layouts known from the upstream headers.  5.2 is the one tested here
# (Debian 12's libassimp5 5.2.5); 5.3/5.4 add ``mInterpolation`` to the
# keys, which pads ``aiQuatKey`` from 24 to 32 bytes (``aiVectorKey`` stays 24).
_KNOWN_LAYOUTS = {
    (5, 1): (24, 24),
    (5, 2): (24, 24),
    (5, 3): (24, 32),
    (5, 4): (24, 32),
}

_PATCHED = False
_LIB = None


def _patch_bone_struct(structs) -> None:
    """Give pyassimp's Bone the two node pointers libassimp >= 5.1 has."""
    global _PATCHED
    if _PATCHED:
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
    _PATCHED = True


class Library:
    """The opened libassimp: import/release functions and the layout."""

    def __init__(self):
        try:
            from pyassimp import helper, structs
        except Exception as exc:  # pyassimp raises its own error when no .so
            raise ModelError("libassimp", f"cannot load the assimp library ({exc}); "
                             "install the Debian/Ubuntu package libassimp5") from exc
        found = helper.search_library()
        self.import_file = found[0]
        self.release_import = found[4]
        self.dll = found[5]
        self.structs = structs
        _patch_bone_struct(structs)
        self.layout = self._read_layout()
        self.dll.aiGetErrorString.restype = ctypes.c_char_p

    def _read_layout(self) -> Layout:
        version = tuple(int(self._uint_fn(name)) for name in
                        ("aiGetVersionMajor", "aiGetVersionMinor", "aiGetVersionPatch"))
        strides = _KNOWN_LAYOUTS.get(version[:2])
        if strides is None:
            raise ModelError("libassimp", "unknown libassimp version %d.%d.%d: its struct layout "
                             "is not known to this viewer (supported: 5.1-5.4)" % version)
        return Layout(version, *strides)

    def _uint_fn(self, name: str) -> int:
        fn = getattr(self.dll, name, None)
        if fn is None:
            return 0
        fn.restype = ctypes.c_uint
        return fn()

    def error_string(self) -> str:
        msg = self.dll.aiGetErrorString()
        return msg.decode("utf-8", "replace") if msg else "unknown error"


def library() -> Library:
    """The process-wide :class:`Library` (opened on first use)."""
    global _LIB
    if _LIB is None:
        _LIB = Library()
    return _LIB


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
