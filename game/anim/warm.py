"""Making the compiled kernels ready without stalling a frame.

``python -m game.anim.warm`` compiles every kernel signature the program
calls (poses float32 and float64; uniform-grid and uneven tracks; one clip
and several) into numba's on-disk cache (``NUMBA_CACHE_DIR``, default
game/anim/__pycache__) and exits 0: tens of seconds with an empty cache,
about a second with a warm one.

:func:`start_background` runs that as a child process (a compile holds the
interpreter lock for seconds at a time: in a process of its own it never
delays a frame), then, in a thread of this process, loads the cached code
for the same signatures (:func:`exercise`, ~0.5 s; no compile) and flips
:mod:`game.anim.backend`: until then everything runs the numpy twins.
:func:`load` does the same in the calling thread without a child (the old
"wait for the kernels" start; tests).
"""
from __future__ import annotations

import gc
import os
import subprocess
import sys
import threading

import numpy as np

from game.anim import backend, clock, posing, propagation, sampling
from game.anim.clip_library import ClipLibrary
from game.anim.pose_store import CharacterGroup
from game.core.model import Clip, Mesh, Model, Skeleton, TrackSet

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
COMMAND = (sys.executable, "-m", "game.anim.warm")
_job = {"thread": None, "process": None, "stopped": False}


def _tracks(joints, times, values) -> TrackSet:
    """A TrackSet: each joint of ``joints`` keyed at ``times`` (seconds) with ``values (K, width)``."""
    times = np.asarray(times, np.float64)
    values = np.asarray(values, np.float64)
    count = len(times)
    return TrackSet(np.asarray(joints, np.int32), np.arange(len(joints) + 1, dtype=np.int64) * count,
                    np.tile(times, len(joints)), np.tile(values, (len(joints), 1)))


def _turns(count: int) -> np.ndarray:
    """``count`` unit quaternions (w, x, y, z) turning about z, 0 to 90 degrees."""
    half = np.linspace(0.0, np.pi / 4, count)
    return np.stack([np.cos(half), 0 * half, 0 * half, np.sin(half)], axis=1)


def _morph_mesh() -> Mesh:
    """One triangle on joint 0 with two morph targets (the weights' samplers)."""
    vertices = np.eye(3, dtype=np.float32)
    deltas = np.stack([vertices, -vertices]).astype(np.float32)
    return Mesh("warm", vertices, vertices.copy(), None, np.array([[0, 1, 2]], np.uint32), 0, "j0", 0,
                np.eye(4), np.zeros(0, np.int32), np.zeros((0, 4, 4)), np.zeros(0, np.uint32),
                np.zeros(0, np.int32), np.zeros(0, np.float32), morph_names=["a", "b"],
                morph_positions=deltas, morph_normals=np.zeros_like(deltas),
                morph_defaults=np.zeros(2, np.float32))


def sample_model() -> Model:
    """Three joints in a chain (the last unanimated: constant fill), a mesh
    with two morph targets, and two clips: uneven keys (the general
    samplers) and one shared uniform grid (the aligned samplers): every
    kernel and argument type the viewer uses."""
    count = 3
    names = [f"j{k}" for k in range(count)]
    eye = np.tile(np.eye(4), (count, 1, 1))
    skeleton = Skeleton(names, np.array([-1, 0, 1], np.int32), np.zeros((count, 3)),
                        np.tile([1.0, 0.0, 0.0, 0.0], (count, 1)), np.ones(count), eye.copy(), eye,
                        np.zeros(count, bool), np.array([False, False, True]), np.zeros(count, bool))
    clips = []
    for name, times in (("uneven", [0.0, 0.1, 0.5, 1.0]), ("grid", np.linspace(0.0, 1.0, 5))):
        keys = len(times)
        clips.append(Clip(name, 1.0, 25.0, False,
                          _tracks([0, 1], times, np.linspace(0.0, 1.0, 3 * keys).reshape(keys, 3)),
                          _tracks([0, 1], times, _turns(keys)),
                          _tracks([0, 1], times, np.linspace(1.0, 2.0, keys)[:, None]),
                          _tracks([0, 1], times, np.linspace(0.0, 1.0, keys)[:, None])))
    return Model("game.anim.warm", skeleton, clips, [_morph_mesh()])


def exercise() -> None:
    """Call every kernel once per signature the program uses (compiling
    each, or loading it from numba's cache, on first use)."""
    model = sample_model()
    library = ClipLibrary(model)
    for dtype in (np.float32, np.float64):
        group = CharacterGroup(model, library, dtype)
        for clip in (0, 1, 0):
            group.add(clip, 0.3)
        clock.advance(group, 1.0 / 120.0, reference=False)
        sampling.sample(group, False)                        # several clips
        propagation.update(group, reference=False)
        for row in (0, 1):                                   # one clip each, both kinds of tracks
            posing.pose(group, slice(row, row + 1), reference=False)


def load() -> None:
    """Make the compiled kernels ready in the calling thread (compiling
    with an empty cache: tens of seconds) and flip the switch."""
    if backend.ready():
        return
    exercise()
    backend.mark_ready(backend.require())


def start_background(command=COMMAND) -> bool:
    """Start the background job (once per process; False if it already ran
    or runs, or the kernels are ready): ``command`` compiles into numba's
    cache in a child process, then this process loads them and flips the switch."""
    if not backend.begin():
        return False
    _job["stopped"] = False
    thread = threading.Thread(target=compile_and_load, args=(command,), name="kernels", daemon=True)
    _job["thread"] = thread
    thread.start()
    return True


def compile_and_load(command=COMMAND) -> None:
    """The background job (any thread): run ``command`` (the compile, in a
    child process), then load the cached kernels here and flip the switch;
    on failure the switch stays on numpy and one line goes to stderr."""
    try:
        process = subprocess.Popen(list(command), cwd=ROOT, stdout=subprocess.DEVNULL,
                                   stderr=subprocess.PIPE, text=True)
        _job["process"] = process
        _, err = process.communicate()
        if _job["stopped"]:
            return
        if process.returncode != 0:
            last = (err.strip().splitlines() or ["no message"])[-1]
            raise RuntimeError(f"{' '.join(command[1:])} exited with status {process.returncode}: {last}")
        _without_collection_pauses(exercise)         # from numba's cache now: no compile
        backend.mark_ready(backend.require())
    except Exception as exc:                         # numpy keeps running: say why, once
        backend.fail(f"{type(exc).__name__}: {exc}")
        print(f"main.py: compiled kernels unavailable, staying on numpy: {backend.reason()}",
              file=sys.stderr)


def _without_collection_pauses(work) -> None:
    """Run ``work`` with the cyclic garbage collector off (numba's import and
    cache loading make many objects; a collection in the middle would hold
    the interpreter lock, and so the window's frame).  Not frozen afterwards:
    ``gc.freeze`` would also keep whatever cyclic garbage exists at that moment
    (an old model's arrays and import mapping) alive for good; the price is
    one later full collection of numba's objects (~0.2 s, once)."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        work()
    finally:
        if enabled:
            gc.enable()


def stop() -> None:
    """End the background compile if it still runs (the window closed)."""
    process = _job["process"]
    _job["stopped"] = True
    if process is not None and process.poll() is None:
        process.terminate()


def reset() -> None:
    """Stop a job still running, wait for it, and forget it (tests: each
    starts from no job, and the switch back to IDLE with :func:`backend.reset`)."""
    stop()
    wait()
    _job.update(thread=None, process=None, stopped=False)
    backend.reset()


def wait(timeout: float | None = None) -> bool:
    """Block until the background job ends (``timeout`` seconds at most); True when ready."""
    thread = _job["thread"]
    if thread is not None:
        thread.join(timeout)
    return backend.ready()


def _exit_with_parent() -> None:
    """In the child: end when the process that started us is gone (killed window)."""
    parent = os.getppid()

    def watch():
        while os.getppid() == parent:
            threading.Event().wait(0.5)
        os._exit(0)

    threading.Thread(target=watch, daemon=True).start()


def main(argv: list[str]) -> int:
    """``python -m game.anim.warm``: compile into numba's cache; 0 when done."""
    _exit_with_parent()
    exercise()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
