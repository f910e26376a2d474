"""The file format of a model cache entry: a prelude, a JSON header, aligned arrays.

::

    prelude  32 bytes: magic, format version (u32), header length (u32),
             payload length (u64), CRC-32 of header + payload (u32), 0 (u32)
    header   JSON: whatever the writer puts in it, plus "arrays", one
             [dtype, shape, offset, nbytes] row per array of the payload
    payload  the arrays' raw bytes, each at a 64-byte aligned offset
             (from the start of the payload, itself 64-byte aligned)

No pickle: reading a tampered file runs no code.  Only plain numeric and
bool arrays are held (:data:`ARRAY_KINDS`, no structured dtypes).  A
truncated, padded, corrupt or foreign buffer raises :class:`CacheError`.
"""
from __future__ import annotations

import functools
import json
import math
import struct
import zlib

import numpy as np

from game.io.aligned_io import aligned, lay_out

FORMAT_VERSION = 1          # of this container
ARRAY_KINDS = "biufc"       # plain numeric and bool dtypes only

_MAGIC = b"SKVMODL\x00"
_PRELUDE = struct.Struct("<8sIIQII")          # 32 bytes


class CacheError(Exception):
    """An entry that cannot be used (missing pieces, bad checksum, wrong version...)."""


def pack(header: dict, arrays: list[np.ndarray]) -> list:
    """The byte pieces of a container holding ``header`` and the C-contiguous
    ``arrays`` (not copied): prelude, header, padding, payload."""
    data = [memoryview(array.reshape(-1).view(np.uint8)) for array in arrays]
    pieces, offsets, length = lay_out(data)
    table = [[array.dtype.str, list(array.shape), offset, array.nbytes]
             for array, offset in zip(arrays, offsets)]
    text = json.dumps(dict(header, arrays=table), separators=(",", ":")).encode()
    header_pad = bytes(aligned(_PRELUDE.size + len(text)) - _PRELUDE.size - len(text))
    body = [text, header_pad] + pieces
    crc = functools.reduce(lambda c, piece: zlib.crc32(piece, c), body, 0)
    return [_PRELUDE.pack(_MAGIC, FORMAT_VERSION, len(text), length, crc, 0)] + body


def unpack(buffer: np.ndarray) -> tuple[dict, list[np.ndarray]]:
    """Header (without "arrays") and the arrays (views of ``buffer``, a
    uint8 array holding a whole container), or CacheError."""
    if len(buffer) < _PRELUDE.size:
        raise CacheError("truncated prelude")
    magic, version, header_len, payload_len, crc, _ = _PRELUDE.unpack_from(buffer, 0)
    if magic != _MAGIC or version != FORMAT_VERSION:
        raise CacheError(f"not a version {FORMAT_VERSION} entry")
    payload_at = aligned(_PRELUDE.size + header_len)
    if payload_at + payload_len != len(buffer):
        raise CacheError("length does not match (truncated or padded)")
    if zlib.crc32(buffer[_PRELUDE.size:]) != crc:
        raise CacheError("checksum mismatch")
    header = json.loads(buffer[_PRELUDE.size:_PRELUDE.size + header_len].tobytes())
    if not isinstance(header, dict) or not isinstance(header.get("arrays"), list):
        raise CacheError("malformed header")
    return header, _arrays(header.pop("arrays"), buffer[payload_at:])


def _arrays(table: list, payload: np.ndarray) -> list[np.ndarray]:
    """Views of the payload described by ``[dtype, shape, offset, nbytes]`` rows."""
    out = []
    for dtype_str, shape, offset, nbytes in table:
        dtype = np.dtype(dtype_str)
        if dtype.kind not in ARRAY_KINDS or dtype.fields is not None or dtype.subdtype is not None:
            raise CacheError(f"array type {dtype_str} not allowed")
        count = math.prod(int(n) for n in shape)
        if count < 0 or count * dtype.itemsize != nbytes or offset < 0 or offset + nbytes > len(payload):
            raise CacheError("array outside the payload")
        out.append(payload[offset:offset + nbytes].view(dtype).reshape(shape))
    return out
