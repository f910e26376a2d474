"""Import model files in a separate, limited worker process.

assimp is C++: some malformed files crash it (a segfault would take the
viewer down) or make it run for minutes.  Every import therefore runs in a
warm worker process (started once, reused) with an address-space limit, and
the caller waits at most a time limit.  A crash, a timeout or running out of
memory in the worker becomes one :class:`ModelError` naming the file; the
worker is then replaced for the next import.

The loaded :class:`Model` (plain numpy data) comes back without copying the
big arrays through the pipe: the worker writes pickle's out-of-band buffers
into a file in /dev/shm, the parent maps it and unpickles views onto it.
"""
from __future__ import annotations

import atexit
import ctypes
import mmap
import os
import pickle
import signal
import subprocess
import sys
import tempfile
import threading
import time
from multiprocessing.connection import Connection

from game.core.errors import ModelError

TIME_LIMIT = float(os.environ.get("VIEWER_IMPORT_SECONDS", "15"))
MEMORY_LIMIT = int(float(os.environ.get("VIEWER_IMPORT_GIB", "4")) * 2 ** 30)
START_LIMIT = 120.0          # seconds for a new worker to import its modules
_ALIGN = 64


_PREFIX = "viewer-import-"


def _remove_stale_files() -> None:
    """Delete hand-over files of workers that died before their reader took
    them (a viewer killed mid-import): the name carries the writer's pid."""
    folder = _shared_dir()
    for name in os.listdir(folder):
        if not name.startswith(_PREFIX):
            continue
        path = os.path.join(folder, name)
        pid = name[len(_PREFIX):].split("-")[0]
        try:
            dead = not os.path.exists(f"/proc/{pid}") if pid.isdigit() \
                else time.time() - os.path.getmtime(path) > 600
            if dead:
                os.unlink(path)
        except OSError:
            pass


def _shared_dir() -> str:
    return "/dev/shm" if os.path.isdir("/dev/shm") and os.access("/dev/shm", os.W_OK) else tempfile.gettempdir()


ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _serve(conn, memory_limit: int) -> None:
    """Worker main loop: paths in, (pickle, buffer layout, file) or an error out."""
    import resource
    try:
        resource.setrlimit(resource.RLIMIT_AS, (memory_limit, memory_limit))
    except (ValueError, OSError):
        pass
    from game.io.loader import load_model_in_process
    _remove_stale_files()
    _keep_heap_warm()
    _warm_up(lambda name: _ready_model(load_model_in_process(name)))
    conn.send(("ready", os.getpid()))
    while True:
        try:
            path = conn.recv()
        except EOFError:
            return
        try:
            conn.send(("ok",) + _export(_ready_model(load_model_in_process(path))))
        except ModelError as exc:
            problem = exc.problem
            if "bad_alloc" in problem:
                problem = f"ran out of memory while importing (limit {memory_limit / 2 ** 30:g} GiB)"
            conn.send(("error", exc.source, problem))
        except MemoryError:
            conn.send(("error", path, f"ran out of memory while importing (limit {memory_limit / 2 ** 30:g} GiB)"))
        except Exception as exc:
            conn.send(("error", path, f"the importer failed: {type(exc).__name__}: {exc}"))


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


def _warm_up(load) -> None:
    """Open libassimp and run the whole import path once on a tiny file, so
    the first real import pays no one-off costs."""
    fd, name = tempfile.mkstemp(suffix=".bvh")
    try:
        with os.fdopen(fd, "w") as handle:
            handle.write(_WARM_UP_BVH)
        _import(*_export(load(name)))
    except Exception:
        pass
    finally:
        os.unlink(name)


def _ready_model(model):
    """Pack the clips in the worker too, so the model arrives ready to play."""
    from game.anim.clip_library import ClipLibrary
    ClipLibrary.for_model(model)
    return model


def _export(model) -> tuple:
    """Pickle ``model`` with its array buffers written to a shared file."""
    buffers: list[pickle.PickleBuffer] = []
    data = pickle.dumps(model, protocol=5, buffer_callback=buffers.append)
    layout, pieces, offset = [], [], 0
    for buffer in buffers:
        raw = buffer.raw()
        pad = (-offset) % _ALIGN
        if pad:
            pieces.append(bytes(pad))
        offset += pad
        pieces.append(raw)
        layout.append((offset, raw.nbytes))
        offset += raw.nbytes
    fd, name = tempfile.mkstemp(prefix=f"{_PREFIX}{os.getpid()}-", dir=_shared_dir())
    try:
        written = 0
        while pieces:                      # few system calls: writev of many pieces
            batch, pieces = pieces[:512], pieces[512:]
            written += os.writev(fd, batch)
        if written != offset:
            raise OSError("short write to the shared hand-over file")
    finally:
        os.close(fd)
    return data, layout, name


def _import(data: bytes, layout: list, name: str):
    """Parent side of :func:`_export`: map the file, unpickle onto views, unlink it."""
    try:
        if not layout:
            return pickle.loads(data)
        with open(name, "r+b") as handle:
            mapped = mmap.mmap(handle.fileno(), 0)
        view = memoryview(mapped)
        return pickle.loads(data, buffers=[view[o:o + n] for o, n in layout])
    finally:
        try:
            os.unlink(name)
        except OSError:
            pass


class ImportWorker:
    """One warm worker process; ``load(path)`` is safe to call from any one thread at a time."""

    def __init__(self, time_limit: float = TIME_LIMIT, memory_limit: int = MEMORY_LIMIT):
        self.time_limit = time_limit
        self.memory_limit = memory_limit
        self.process = None
        self.conn = None
        self._ready = False
        self._lock = threading.Lock()

    def start(self) -> None:
        """Start the worker process (returns at once; it gets ready in the background).

        A plain ``python -m game.io.import_worker`` child with two pipes (not
        multiprocessing's spawn, which would re-run the caller's main script).
        """
        if self.process is not None and self.process.poll() is None:
            return
        from_parent, to_child = os.pipe()      # (read end, write end)
        from_child, to_parent = os.pipe()
        env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
        self.process = subprocess.Popen(
            [sys.executable, "-m", "game.io.import_worker", str(from_parent), str(to_parent),
             str(self.memory_limit)], pass_fds=(from_parent, to_parent), cwd=ROOT, env=env,
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        os.close(from_parent)
        os.close(to_parent)
        self.conn = _Duplex(Connection(from_child, writable=False), Connection(to_child, readable=False))
        self._ready = False

    def wait_ready(self) -> None:
        """Block until the worker has started and imported its modules."""
        with self._lock:
            self.start()
            self._wait_ready("import worker")

    def _wait_ready(self, path: str) -> None:
        if self._ready:
            return
        if not self.conn.poll(START_LIMIT):
            self.stop()
            raise ModelError(path, f"the import worker did not start within {START_LIMIT:g} s")
        try:
            self.conn.recv()
        except EOFError:
            self._died(path, "while starting")
        self._ready = True

    def load(self, path: str):
        """The Model of ``path``, or ModelError (file problems, crash, timeout, memory)."""
        with self._lock:
            self.request(path)
            return self.result(path)

    def request(self, path: str) -> None:
        """Send ``path`` to the worker (the first half of :meth:`load`)."""
        self.start()
        self._wait_ready(path)
        try:
            self.conn.send(os.path.abspath(path))
        except OSError:                       # the worker is gone
            self._died(path, "before importing it")

    def result(self, path: str):
        """Wait (at most the time limit) for the reply to :meth:`request`."""
        if not self.conn.poll(self.time_limit):
            self.stop()
            raise ModelError(path, f"importing took longer than {self.time_limit:g} s; stopped "
                                   "(the file is malformed or too large)")
        try:
            reply = self.conn.recv()
        except (EOFError, OSError):
            self._died(path, "while importing it")
        if reply[0] == "error":
            raise ModelError(reply[1] if reply[1] != os.path.abspath(path) else path, reply[2])
        return _import(*reply[1:])

    def _died(self, path: str, when: str):
        try:
            code = self.process.wait(5)
        except subprocess.TimeoutExpired:
            self.process.kill()
            code = self.process.wait()
        self.process = None
        self._ready = False
        if code is not None and code < 0:
            name = signal.Signals(-code).name
            what = ("was killed (out of memory?)" if name == "SIGKILL"
                    else f"crashed ({name})")
            raise ModelError(path, f"the importer (assimp) {what} {when}; the file is malformed")
        raise ModelError(path, f"the importer stopped (exit status {code}) {when}")

    def stop(self) -> None:
        """Kill the worker (a new one starts on the next load)."""
        if self.process is not None:
            self.process.kill()
            self.process.wait()
            self.conn.close()
        self.process = None
        self._ready = False


class _Duplex:
    """A read end and a write end used as one connection."""

    def __init__(self, reader: Connection, writer: Connection):
        self.reader, self.writer = reader, writer

    def send(self, obj) -> None:
        self.writer.send(obj)

    def recv(self):
        return self.reader.recv()

    def poll(self, timeout: float) -> bool:
        return self.reader.poll(timeout)

    def close(self) -> None:
        self.reader.close()
        self.writer.close()


_WORKER: ImportWorker | None = None


def worker() -> ImportWorker:
    """The process-wide worker (created on first use, stopped at exit)."""
    global _WORKER
    if _WORKER is None:
        _WORKER = ImportWorker()
        atexit.register(_WORKER.stop)
    return _WORKER


def prestart() -> None:
    """Start the worker now so its start-up overlaps with the caller's."""
    worker().start()


def load(path: str):
    return worker().load(path)


if __name__ == "__main__":
    try:
        _serve(_Duplex(Connection(int(sys.argv[1]), writable=False),
                       Connection(int(sys.argv[2]), readable=False)), int(sys.argv[3]))
    except (BrokenPipeError, EOFError, ConnectionError):
        pass                       # the viewer went away: nothing to report to
