"""``python -m game.bench load``: cold load of a model (fresh process each
run, the import worker started and ready but not yet used) into
ready-to-play data, beside libassimp's bare ``aiImportFile`` of the same
file (also fresh processes), the same load without the worker, and the
whole-process time of ``main.py FILE --info``.  The model cache is off.
"""
from __future__ import annotations

import os
import statistics
import subprocess
import sys
import time

from game.bench.files import ROOT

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


def _environment(cache: bool) -> dict:
    """This process's environment, with the model cache off unless ``cache``
    (the load figures measure the import, not the cache)."""
    return dict(os.environ) if cache else {**os.environ, "VIEWER_NO_CACHE": "1"}


def _fresh_process_seconds(path: str, mode: str, cache: bool = False) -> float:
    code = _COLD_LOAD.format(root=ROOT, path=path, mode=mode)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env=_environment(cache))
    return float(out.stdout.strip().splitlines()[-1])


def bench_load(path: str, runs: int) -> dict:
    bare = [_fresh_process_seconds(path, "bare") for _ in range(runs)]
    ours = [_fresh_process_seconds(path, "worker") for _ in range(runs)]
    inline = [_fresh_process_seconds(path, "in-process") for _ in range(runs)]
    info = []
    for _ in range(runs):
        start = time.perf_counter()
        subprocess.run([sys.executable, os.path.join(ROOT, "main.py"), path, "--info"],
                       capture_output=True, check=True, env=_environment(False))
        info.append(time.perf_counter() - start)
    return {"file": os.path.basename(path), "runs": runs,
            "assimp_import_ms": 1e3 * statistics.median(bare),
            "load_ready_ms": 1e3 * statistics.median(ours),
            "load_in_process_ms": 1e3 * statistics.median(inline),
            "info_process_ms": 1e3 * statistics.median(info)}


def print_load(command: str, path: str, runs: int) -> int:
    r = bench_load(path, runs)
    print(f"command: {command}")
    print(f"file: {r['file']}; median of {r['runs']} fresh processes each")
    print(f"  assimp bare aiImportFile        {r['assimp_import_ms']:8.1f} ms   (baseline)")
    print(f"  load into ready-to-play data    {r['load_ready_ms']:8.1f} ms   (target <= 50 ms; "
          "through the warm import worker, first file it imports)")
    print(f"  the same, inside this process   {r['load_in_process_ms']:8.1f} ms   (no crash isolation)")
    print(f"  whole process: main.py --info   {r['info_process_ms']:8.1f} ms")
    print("  (model cache off: VIEWER_NO_CACHE=1; the cached re-open: python -m game.bench reopen)")
    return 0
