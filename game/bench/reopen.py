"""Re-open benchmark: ``python -m game.bench reopen [FILE] [--runs N]``.

Prints its command, then medians over N fresh processes each, in ms:

- libassimp's bare ``aiImportFile`` of the file (game.bench.load's "bare" mode:
  the library already open, import + release only);
- ``load_model`` with the cache off (``VIEWER_NO_CACHE=1``): the import path;
- the first open through ``load_model`` into an empty temporary cache
  (import + storing the entry);
- the second open, the cache warm (the entry the first open wrote).

The three ``load_model`` figures use game.bench.load's "worker" mode: the import
worker started and ready (the viewer starts it at launch), the timer around
``load_model`` + the model's ClipLibrary, i.e. ready-to-play data.  Each
first open gets its own empty cache folder; its second open reuses it.
"""
from __future__ import annotations

import argparse
import contextlib
import os
import shutil
import statistics
import tempfile

from game.bench.files import DEFAULT_FILE
from game.bench.load import _fresh_process_seconds


@contextlib.contextmanager
def _environment(**values):
    """Set (a value) or unset (None) environment variables for the child processes."""
    saved = {name: os.environ.get(name) for name in values}
    try:
        _set_environment(values)
        yield
    finally:
        _set_environment(saved)


def _set_environment(values: dict) -> None:
    for name, value in values.items():
        if value is None:
            os.environ.pop(name, None)
        else:
            os.environ[name] = value


def _open_twice(path: str) -> tuple[float, float]:
    """Seconds of the first open (empty cache) and the second (warm), each
    in a fresh process, with a cache folder of their own (then deleted)."""
    folder = tempfile.mkdtemp(prefix="skelview-bench-cache-")
    try:
        with _environment(VIEWER_CACHE_DIR=folder, VIEWER_NO_CACHE=None):
            first = _fresh_process_seconds(path, "worker", cache=True)
            if not any(name.endswith(".model") for name in os.listdir(folder)):
                raise RuntimeError(f"the first open of {path} stored no cache entry in {folder}")
            second = _fresh_process_seconds(path, "worker", cache=True)
        return first, second
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def bench_reopen(path: str, runs: int) -> dict:
    """Median milliseconds of the four figures (see the module docstring)."""
    bare = [_fresh_process_seconds(path, "bare") for _ in range(runs)]
    with _environment(VIEWER_NO_CACHE="1"):
        uncached = [_fresh_process_seconds(path, "worker") for _ in range(runs)]
    pairs = [_open_twice(path) for _ in range(runs)]
    ms = lambda values: 1e3 * statistics.median(values)
    return {"file": os.path.basename(path), "runs": runs, "assimp_import_ms": ms(bare),
            "no_cache_ms": ms(uncached), "first_open_ms": ms([p[0] for p in pairs]),
            "second_open_ms": ms([p[1] for p in pairs])}


def main(argv: list[str]) -> int:
    """``argv``: the options after ``reopen``."""
    parser = argparse.ArgumentParser(prog="python -m game.bench reopen")
    parser.add_argument("file", nargs="?", default=DEFAULT_FILE)
    parser.add_argument("--runs", type=int, default=7)
    args = parser.parse_args(argv)
    if args.runs < 1:
        parser.error("--runs must be at least 1")
    print("command: python -m game.bench reopen " + " ".join(argv), flush=True)
    r = bench_reopen(os.path.abspath(args.file), args.runs)
    print(f"file: {r['file']}; median of {r['runs']} fresh processes each, ms")
    print(f"  assimp bare import (aiImport*)         {r['assimp_import_ms']:8.1f}   (baseline)")
    print(f"  load_model, cache off                  {r['no_cache_ms']:8.1f}   (import worker, ready to play)")
    print(f"  load_model, first open (cache empty)   {r['first_open_ms']:8.1f}   (import + store the entry)")
    print(f"  load_model, second open (cache warm)   {r['second_open_ms']:8.1f}   (from the cache, ready to play)")
    ratio = r["assimp_import_ms"] / r["second_open_ms"]
    verdict = "BEATS" if r["second_open_ms"] < r["assimp_import_ms"] else "does NOT beat"
    print(f"re-open {verdict} assimp's import: {r['second_open_ms']:.1f} ms vs "
          f"{r['assimp_import_ms']:.1f} ms ({ratio:.1f}x)")
    return 0

