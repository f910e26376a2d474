"""Byte buffers laid out back to back at aligned offsets, written with few system calls.

The model cache's entries (:mod:`game.io.cache.container`) and the import
worker's hand-over files (:mod:`game.io.worker.transport`) both hold many
arrays, each starting at a multiple of :data:`ALIGN` bytes (so a reader's
views onto them are aligned), and write them with ``os.writev`` without
copying the arrays.  :func:`replace_atomically` writes a whole file through
a temporary one and a rename (the cache's entries, the glTF export).
"""
from __future__ import annotations

import os

ALIGN = 64                 # bytes
_BATCH = 512               # pieces per writev (it takes at most IOV_MAX, 1024)


def aligned(n: int) -> int:
    """``n`` rounded up to a multiple of :data:`ALIGN`."""
    return n + (-n) % ALIGN


def lay_out(buffers) -> tuple[list, list[int], int]:
    """``(pieces, offsets, length)`` for writing ``buffers`` (bytes-like) one
    after the other: the pieces are zero padding where needed and the
    buffers themselves (not copied); ``offsets[i]`` is where buffer ``i``
    starts (a multiple of ALIGN), ``length`` the total in bytes."""
    pieces, offsets, offset = [], [], 0
    for buffer in buffers:
        pad = (-offset) % ALIGN
        if pad:
            pieces.append(bytes(pad))
        offset += pad
        offsets.append(offset)
        pieces.append(buffer)
        offset += memoryview(buffer).nbytes
    return pieces, offsets, offset


def write_all(fd: int, pieces: list, problem: str = "short write") -> None:
    """Write ``pieces`` to the file descriptor ``fd`` in order, by batches of
    ``os.writev``; OSError(``problem``) when fewer bytes than theirs went out."""
    expected = sum(memoryview(p).nbytes for p in pieces)
    written = 0
    for start in range(0, len(pieces), _BATCH):
        written += os.writev(fd, pieces[start:start + _BATCH])
    if written != expected:
        raise OSError(problem)


def replace_atomically(path: str, pieces: list, prefix: str, mode: int | None = None) -> None:
    """Write ``pieces`` (:func:`write_all`) to a new temporary file named
    ``prefix...`` beside ``path``, then rename it over ``path``: readers see
    the old file or the whole new one, never part of it.  On any failure
    the temporary file is removed and the error raised (OSError for the
    file system's).  ``mode``: the permission bits the file gets (None:
    mkstemp's owner-only 0600)."""
    import tempfile  # only when writing
    fd, temp = tempfile.mkstemp(prefix=prefix, dir=os.path.dirname(os.path.abspath(path)))
    try:
        try:
            write_all(fd, pieces)
        finally:
            os.close(fd)
        if mode is not None:
            os.chmod(temp, mode)
        os.replace(temp, path)
    except BaseException:
        try:
            os.unlink(temp)
        except OSError:
            pass
        raise
