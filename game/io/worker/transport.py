"""How a loaded Model crosses from the import worker to the viewer process.

Requests and replies go over two pipes (:class:`Duplex`).  The Model
(plain numpy data) and the ClipLibrary packed for it in the worker
(:func:`game.anim.clip_library.attached`) come back without copying the big
arrays through the pipe: :func:`export_model` pickles them with pickle's
out-of-band buffers written into a file in /dev/shm (each at a 64-byte
aligned offset), and :func:`import_model` maps that file, unpickles views
onto it, attaches the library to the model and unlinks the file.  A file
left by a worker that died before its reader took it is removed by the next
worker (:func:`remove_stale_files`).
"""
from __future__ import annotations

import mmap
import os
import pickle
import tempfile
import time
from multiprocessing.connection import Connection

from game.anim.clip_library import attach, attached
from game.io.aligned_io import lay_out, write_all

PREFIX = "viewer-import-"     # hand-over files: viewer-import-<writer pid>-<random>


class Duplex:
    """A read end and a write end used as one connection."""

    def __init__(self, reader: Connection, writer: Connection):
        self.reader, self.writer = reader, writer

    @classmethod
    def of_fds(cls, read_fd: int, write_fd: int) -> "Duplex":
        return cls(Connection(read_fd, writable=False), Connection(write_fd, readable=False))

    def send(self, obj) -> None:
        self.writer.send(obj)

    def recv(self):
        return self.reader.recv()

    def poll(self, timeout: float) -> bool:
        return self.reader.poll(timeout)

    def close(self) -> None:
        self.reader.close()
        self.writer.close()


def shared_dir() -> str:
    """Where hand-over files go: /dev/shm (memory) when writable, else the temporary folder."""
    return "/dev/shm" if os.path.isdir("/dev/shm") and os.access("/dev/shm", os.W_OK) else tempfile.gettempdir()


def export_model(model) -> tuple:
    """Worker side: ``(pickle bytes, buffer layout, file name)`` for ``model``
    and its attached ClipLibrary, the arrays' buffers written to a shared file."""
    buffers: list[pickle.PickleBuffer] = []
    data = pickle.dumps((model, attached(model)), protocol=5, buffer_callback=buffers.append)
    raws = [buffer.raw() for buffer in buffers]
    pieces, offsets, _ = lay_out(raws)
    layout = [(offset, raw.nbytes) for offset, raw in zip(offsets, raws)]
    fd, name = tempfile.mkstemp(prefix=f"{PREFIX}{os.getpid()}-", dir=shared_dir())
    try:
        write_all(fd, pieces, "short write to the shared hand-over file")
    finally:
        os.close(fd)
    return data, layout, name


def import_model(data: bytes, layout: list, name: str):
    """Viewer side of :func:`export_model`: map the file, unpickle onto
    views, unlink it; the model, with its ClipLibrary attached."""
    try:
        if not layout:
            model, library = pickle.loads(data)
        else:
            with open(name, "r+b") as handle:
                mapped = mmap.mmap(handle.fileno(), 0)
            view = memoryview(mapped)
            model, library = pickle.loads(data, buffers=[view[o:o + n] for o, n in layout])
    finally:
        try:
            os.unlink(name)
        except OSError:
            pass
    if library is not None:
        attach(model, library)
    return model


def remove_stale_files() -> None:
    """Delete hand-over files of workers that died before their reader took
    them (a viewer killed mid-import): the name carries the writer's pid."""
    folder = shared_dir()
    for name in os.listdir(folder):
        if not name.startswith(PREFIX):
            continue
        path = os.path.join(folder, name)
        pid = name[len(PREFIX):].split("-")[0]
        try:
            dead = not os.path.exists(f"/proc/{pid}") if pid.isdigit() \
                else time.time() - os.path.getmtime(path) > 600
            if dead:
                os.unlink(path)
        except OSError:
            pass
