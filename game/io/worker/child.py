"""The import worker process itself: ``python -m game.io.worker.child READ_FD WRITE_FD MEMORY_LIMIT``.

Started by :class:`game.io.worker.process.ImportWorker`, never by hand.  It
limits its own address space to MEMORY_LIMIT bytes, warms up (heap pages;
libassimp opened and its layout checked on a generated file,
:mod:`game.io.assimp.library`; one tiny import), says ready with the library
it uses (or why it has none), then serves paths one at a time:
each file is read (:func:`game.io.scene.read.read_file`), sanitised
(:func:`game.io.sanitize.model.sanitize_model`) and its clips packed (a
ClipLibrary), so the model arrives ready to play; the reply is the model
handed over by :mod:`game.io.worker.transport`, or an error (source,
problem).  A crash here kills only this process.
"""
from __future__ import annotations

import ctypes
import os
import sys
import tempfile

from game.anim.clip_library import ClipLibrary
from game.core.errors import ModelError
from game.io.assimp.library import library
from game.io.sanitize.model import sanitize_model
from game.io.scene.read import read_file
from game.io.worker import transport

_WARM_UP_BVH = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  End Site
  {
    OFFSET 0 1 0
  }
}
MOTION
Frames: 2
Frame Time: 0.5
0 0 0 0 0 0
1 0 0 0 90 0
"""


def serve(conn, memory_limit: int) -> None:
    """Worker main loop: paths in, ("ok", pickle, buffer layout, file) or
    ("error", source, problem) out, until the viewer closes the pipe."""
    _limit_memory(memory_limit)
    transport.remove_stale_files()
    _keep_heap_warm()
    conn.send(("ready", os.getpid()) + _warm_up())
    while True:
        try:
            path = conn.recv()
        except EOFError:
            return
        conn.send(_reply(path, memory_limit))


def load_ready(path: str):
    """The sanitised Model of ``path`` with its ClipLibrary packed (attached to it)."""
    model = sanitize_model(read_file(path))
    ClipLibrary.for_model(model)
    return model


def _reply(path: str, memory_limit: int) -> tuple:
    """The message answering a request for ``path``; every failure is one error."""
    out_of_memory = f"ran out of memory while importing (limit {memory_limit / 2 ** 30:g} GiB)"
    try:
        return ("ok",) + transport.export_model(load_ready(path))
    except ModelError as exc:
        return ("error", exc.source, out_of_memory if "bad_alloc" in exc.problem else exc.problem)
    except MemoryError:
        return ("error", path, out_of_memory)
    except Exception as exc:
        return ("error", path, f"the importer failed: {type(exc).__name__}: {exc}")


def _limit_memory(memory_limit: int) -> None:
    import resource
    try:
        resource.setrlimit(resource.RLIMIT_AS, (memory_limit, memory_limit))
    except (ValueError, OSError):
        pass


def _keep_heap_warm(megabytes: int = 48) -> None:
    """Fault in heap pages once and keep them: glibc's malloc then serves the
    imports' allocations (assimp's and numpy's) from memory already mapped,
    instead of new pages from the kernel on every file."""
    try:
        libc = ctypes.CDLL(None)
        libc.mallopt(-1, 1 << 30)          # M_TRIM_THRESHOLD: never give the heap back
        libc.mallopt(-3, 32 << 20)         # M_MMAP_THRESHOLD: allocations < 32 MB from the heap
        import numpy as np
        blocks = [np.ones(4 << 20, dtype=np.uint8) for _ in range(megabytes // 4)]
        del blocks
    except (OSError, AttributeError):
        pass


def _warm_up() -> tuple[str, str]:
    """Open libassimp (checking its layout) and run the whole import path
    once on a tiny file, so the first real import pays no one-off costs.
    Returns (the library's description, "") or ("", the problem): a
    library that cannot be opened or checked fails every load the same way."""
    try:
        described = library().describe()
    except ModelError as exc:
        return "", str(exc)
    fd, name = tempfile.mkstemp(suffix=".bvh")
    try:
        with os.fdopen(fd, "w") as handle:
            handle.write(_WARM_UP_BVH)
        transport.import_model(*transport.export_model(load_ready(name)))
    except Exception:
        pass
    finally:
        os.unlink(name)
    return described, ""


if __name__ == "__main__":
    try:
        serve(transport.Duplex.of_fds(int(sys.argv[1]), int(sys.argv[2])), int(sys.argv[3]))
    except (BrokenPipeError, EOFError, ConnectionError):
        pass                       # the viewer went away: nothing to report to
