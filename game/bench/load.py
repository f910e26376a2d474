"""``python -m game.bench load``: cold load of a model (fresh process each
run, the import worker started and ready but not yet used) into
ready-to-play data, beside libassimp's bare ``aiImportFile`` of the same
file (also fresh processes), the same load without the worker, and the
whole-process time of ``main.py FILE --info``.  The model cache is off.
Each libassimp present (the cmeel-assimp wheel's, the system's:
``VIEWER_ASSIMP``) is measured in turn, its figures beside its own bare import.
"""
from __future__ import annotations

import os
import statistics
import subprocess
import sys
import time

from game.bench.files import ROOT
from game.io.assimp import locate

LIBRARIES = ("wheel", "system")

_COLD_LOAD = """
import sys, time
sys.path.insert(0, {root!r})
from game.io.assimp.library import library
mode = {mode!r}
if mode == "bare":
    from game.io.scene.read import IMPORT_FLAGS
    lib = library()
    start = time.perf_counter()
    scene = lib.import_file({path!r}.encode(), IMPORT_FLAGS)
    lib.release_import(scene)
elif mode == "in-process":
    library()
    from game.io.load import load_model_in_process
    from game.anim.clip_library import ClipLibrary
    start = time.perf_counter()
    ClipLibrary.for_model(load_model_in_process({path!r}))
else:
    from game.io.worker import process as import_worker
    from game.io.load import load_model
    from game.anim.clip_library import ClipLibrary
    import_worker.worker().wait_ready()
    start = time.perf_counter()
    ClipLibrary.for_model(load_model({path!r}))
print(time.perf_counter() - start)
"""


def _environment(cache: bool, library: str | None = None) -> dict:
    """This process's environment, with the model cache off unless ``cache``
    (the load figures measure the import, not the cache), and
    ``VIEWER_ASSIMP=library`` when given."""
    env = dict(os.environ) if cache else {**os.environ, "VIEWER_NO_CACHE": "1"}
    if library is not None:
        env[locate.ENV] = library
    return env


def _fresh_process_seconds(path: str, mode: str, cache: bool = False,
                           library: str | None = None) -> float:
    code = _COLD_LOAD.format(root=ROOT, path=path, mode=mode)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env=_environment(cache, library))
    return float(out.stdout.strip().splitlines()[-1])


def _library_version(library: str | None) -> str:
    """What the library reports of itself, opened in a fresh process."""
    code = ("import sys; sys.path.insert(0, %r); from game.io.assimp.library import library; "
            "print(library().describe())" % ROOT)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env=_environment(False, library))
    return out.stdout.strip().splitlines()[-1]


def bench_load(path: str, runs: int, library: str | None = None) -> dict:
    """Median figures (ms) of ``runs`` fresh processes each, with the
    libassimp ``library`` chooses (None: this process's VIEWER_ASSIMP)."""
    bare = [_fresh_process_seconds(path, "bare", library=library) for _ in range(runs)]
    ours = [_fresh_process_seconds(path, "worker", library=library) for _ in range(runs)]
    inline = [_fresh_process_seconds(path, "in-process", library=library) for _ in range(runs)]
    info = []
    for _ in range(runs):
        start = time.perf_counter()
        subprocess.run([sys.executable, os.path.join(ROOT, "main.py"), path, "--info"],
                       capture_output=True, check=True, env=_environment(False, library))
        info.append(time.perf_counter() - start)
    return {"file": os.path.basename(path), "runs": runs, "library": _library_version(library),
            "assimp_import_ms": 1e3 * statistics.median(bare),
            "load_ready_ms": 1e3 * statistics.median(ours),
            "load_in_process_ms": 1e3 * statistics.median(inline),
            "info_process_ms": 1e3 * statistics.median(info)}


def print_load(command: str, path: str, runs: int) -> int:
    """The figures for each libassimp present (one block each), or only for
    the one ``VIEWER_ASSIMP`` names when it is set."""
    print(f"command: {command}")
    libraries = ([locate.setting()] if locate.setting() else
                 [choice for choice in LIBRARIES if locate.present(choice)] or [None])
    for i, library in enumerate(libraries):
        if i:
            print()
        _print_block(bench_load(path, runs, library))
    print("  (model cache off: VIEWER_NO_CACHE=1; the cached re-open: python -m game.bench reopen)")
    return 0


def _print_block(r: dict) -> None:
    print(f"{r['library']}")
    print(f"file: {r['file']}; median of {r['runs']} fresh processes each")
    print(f"  assimp bare import (aiImport*)  {r['assimp_import_ms']:8.1f} ms   (baseline)")
    print(f"  load into ready-to-play data    {r['load_ready_ms']:8.1f} ms   (target <= 50 ms; "
          "through the warm import worker, first file it imports)")
    print(f"  the same, inside this process   {r['load_in_process_ms']:8.1f} ms   (no crash isolation)")
    print(f"  whole process: main.py --info   {r['info_process_ms']:8.1f} ms")
