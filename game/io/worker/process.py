"""Import model files in a separate, limited worker process (the viewer's side).

assimp is C++: some malformed files crash it (a segfault would take the
viewer down) or make it run for minutes.  Every import therefore runs in a
warm worker process (:mod:`game.io.worker.child`, started once, reused) with
an address-space limit (:data:`MEMORY_LIMIT`, bytes), and the caller waits
at most a time limit (:data:`TIME_LIMIT`, seconds).  A crash, a timeout or
running out of memory in the worker becomes one :class:`ModelError` naming
the file; the worker is then replaced for the next import.  The model comes
back through :mod:`game.io.worker.transport`, ready to play.  The worker
opens the libassimp that ``VIEWER_ASSIMP`` chooses (:mod:`game.io.assimp.locate`)
and says which when ready (:attr:`ImportWorker.library`); a worker started
under another choice is replaced before it imports.
"""
from __future__ import annotations

import atexit
import os
import signal
import subprocess
import sys
import threading

from game.core.errors import ModelError
from game.io.assimp import locate
from game.io.worker import transport

TIME_LIMIT = float(os.environ.get("VIEWER_IMPORT_SECONDS", "15"))
MEMORY_LIMIT = int(float(os.environ.get("VIEWER_IMPORT_GIB", "4")) * 2 ** 30)
START_LIMIT = 120.0          # seconds for a new worker to import its modules
CHILD = "game.io.worker.child"     # the module the worker runs (python -m)

# The project root (game/io/worker/process.py is four levels below it): the
# worker's working directory and the head of its PYTHONPATH.
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))


class ImportWorker:
    """One warm worker process; ``load(path)`` is safe to call from any one thread at a time."""

    def __init__(self, time_limit: float = TIME_LIMIT, memory_limit: int = MEMORY_LIMIT):
        self.time_limit = time_limit
        self.memory_limit = memory_limit
        self.process = None
        self.conn = None
        self._ready = False
        self._lock = threading.Lock()
        self._choice = None             # VIEWER_ASSIMP when the process started
        self.library = ""               # which libassimp the worker opened (when ready)
        self.library_problem = ""       # or why it could not

    def start(self) -> None:
        """Start the worker process (returns at once; it gets ready in the background).

        A plain ``python -m game.io.worker.child`` child with two pipes (not
        multiprocessing's spawn, which would re-run the caller's main script).
        """
        if self.process is not None and self.process.poll() is None:
            if self._choice == locate.setting():
                return
            self.stop()                           # VIEWER_ASSIMP changed: a new library
        self._choice = locate.setting()
        from_parent, to_child = os.pipe()      # (read end, write end)
        from_child, to_parent = os.pipe()
        env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
        self.process = subprocess.Popen(
            [sys.executable, "-m", CHILD, str(from_parent), str(to_parent),
             str(self.memory_limit)], pass_fds=(from_parent, to_parent), cwd=ROOT, env=env,
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        os.close(from_parent)
        os.close(to_parent)
        self.conn = transport.Duplex.of_fds(from_child, to_child)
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
            ready = self.conn.recv()
        except EOFError:
            self._died(path, "while starting")
        self.library, self.library_problem = ready[2:4]
        self._ready = True

    def load(self, path: str):
        """The Model of ``path`` (its ClipLibrary attached), or ModelError
        (file problems, crash, timeout, memory)."""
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
        return transport.import_model(*reply[1:])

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
    """The Model of ``path`` through the process-wide worker (see :meth:`ImportWorker.load`)."""
    return worker().load(path)
