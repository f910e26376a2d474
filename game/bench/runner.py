"""Benchmarks.  ``python -m game.bench {load,update,crowd}``; each prints its
command and its figures beside the baselines, measured in the same run.

load    cold load of a model (fresh process each run, the import worker
        started and ready but not yet used) into ready-to-play data, beside
        libassimp's bare ``aiImportFile`` of the same file (also fresh
        processes), the same load without the worker, and the whole-process
        time of ``main.py FILE --info``.
update  animation + propagation per frame for 1 and 1000 characters: the
        project's kernels, the plain numpy systems, and a naive per-entity
        esper loop.
crowd   one figure for N characters (``--json`` for one JSON object);
        ``--table``: N = 1 ... 10000 beside the numpy and naive baselines.
render  frame time of a crowd under this machine's OpenGL, offscreen
        (see game/bench/render.py), and the count that holds 30 FPS.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DEFAULT_FILE = os.path.join(ROOT, "assets", "models", "01_01.bvh")

_COLD_LOAD = """
import sys, time
sys.path.insert(0, {root!r})
from game.io import assimp_abi
mode = {mode!r}
if mode == "bare":
    lib = assimp_abi.library()
    start = time.perf_counter()
    scene = lib.import_file({path!r}.encode(), 0x8 | 0x8000 | 0x40)
    lib.release_import(scene)
elif mode == "in-process":
    assimp_abi.library()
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


def _timed_frames(step, frames: int) -> float:
    step()                                     # warm-up (compiles kernels on first run)
    samples = []
    for _ in range(frames):
        start = time.perf_counter()
        step()
        samples.append(time.perf_counter() - start)
    return statistics.median(samples)


def _world_update(model, characters: int, reference: bool, frames: int) -> float:
    from game.app.world import World
    world = World(reference=reference, dtype=np.float32)
    try:
        duration = model.clips[0].duration
        for k in range(characters):
            world.spawn(model, seconds=(k * 0.37) % duration, speed=1.0 + 0.01 * (k % 7))
        return _timed_frames(lambda: world.step(1 / 60), frames)
    finally:
        world.close()


def _naive_update(model, characters: int, frames: int) -> float:
    import esper
    from game.bench import naive as bench_naive
    name = f"naive-{time.monotonic_ns()}"
    esper.switch_world(name)
    try:
        esper.add_processor(bench_naive.NaiveAnimation(), priority=2)
        esper.add_processor(bench_naive.NaiveHierarchy(), priority=1)
        duration = model.clips[0].duration
        for k in range(characters):
            bench_naive.spawn(model, 0, (k * 0.37) % duration)
        return _timed_frames(lambda: esper.process(1 / 60), frames)
    finally:
        esper.switch_world("default")
        esper.delete_world(name)


_KERNEL_STARTUP = """
import sys, time
sys.path.insert(0, {root!r})
from game.io.load import load_model
model = load_model({path!r})
start = time.perf_counter()
import game.anim.kernels
imported = time.perf_counter()
import numpy as np
from game.app.world import World
world = World(dtype=np.float32)
world.spawn(model)
print(imported - start, time.perf_counter() - imported)
"""


def kernel_startup(path: str) -> tuple[float, float]:
    """Seconds to import numba + the kernels, and for the first posed spawn
    (loads compiled code from numba's cache, compiling only the first time)."""
    code = _KERNEL_STARTUP.format(root=ROOT, path=path)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    first, second = out.stdout.split()[-2:]
    return float(first), float(second)


def update_row(model, characters: int, path: str, frames: int) -> dict:
    joints = model.skeleton.count * characters
    seconds = {path_name: fn() for path_name, fn in {
        "kernels": lambda: _world_update(model, characters, False, frames),
        "numpy": lambda: _world_update(model, characters, True, frames),
        "naive": lambda: _naive_update(model, characters, max(3, frames // 10)),
    }.items() if path_name in path}
    return {"characters": characters, "joints": joints,
            **{f"{k}_ms": 1e3 * v for k, v in seconds.items()},
            **{f"{k}_mjps": joints / v / 1e6 for k, v in seconds.items()}}


def _print_update(rows: list[dict], joints_per: int) -> None:
    print(f"animation + propagation per frame, median; {joints_per} joints per character")
    print(f"{'characters':>10} {'joints':>8} | {'kernels ms':>10} {'M j/s':>7} | "
          f"{'numpy ms':>9} {'M j/s':>7} | {'naive esper ms':>14} {'M j/s':>7}")
    for r in rows:
        print(f"{r['characters']:>10} {r['joints']:>8} | {r['kernels_ms']:>10.3f} {r['kernels_mjps']:>7.2f} | "
              f"{r['numpy_ms']:>9.3f} {r['numpy_mjps']:>7.2f} | {r['naive_ms']:>14.2f} {r['naive_mjps']:>7.3f}")


def _bytes_per_character(model) -> int:
    """Bytes of one character's rows in its group (pose, world matrices, playback)."""
    from game.app.world import World
    world = World(dtype=np.float32)
    try:
        world.spawn(model)
        group = next(iter(world.store))
        return int(sum(b[0].nbytes for b in group._buffers.values()))
    finally:
        world.close()


def _clip_bytes(model) -> int:
    """Bytes of the float32 key records the kernels read (all clips, stored once)."""
    from game.anim.clip_library import ClipLibrary
    total = 0
    for kinds in ClipLibrary.for_model(model).animated:
        for tracks in kinds:
            for array in (tracks.frames, tracks.packed):
                total += 0 if array is None else array.nbytes
    return total


def _print_crowd_notes(model, rows: list[dict], path: str) -> None:
    by_n = {r["characters"]: r for r in rows}
    from game.anim.clip_library import ClipLibrary
    animated = len(np.unique(np.concatenate([t.joints for t in ClipLibrary.for_model(model).animated[0]])))
    print(f"joints: every posed joint counts ({model.skeleton.count} = {animated} animated "
          f"+ {model.skeleton.count - animated} end sites)")
    if 1000 in by_n:
        r = by_n[1000]
        verdict = "met" if r["kernels_mjps"] >= 50 else "NOT met"
        print(f"target >= 50 M joints/s at N = 1000 on one core: {r['kernels_mjps']:.1f} M/s ({verdict}); "
              f"counting only the {animated} animated joints "
              f"{r['kernels_mjps'] * animated / model.skeleton.count:.1f} M/s; "
              f"ozz-animation (C++) measured 44 M/s on this machine type (FIELD-NOTES)")
    if 10000 in by_n:
        r = by_n[10000]
        verdict = "met" if r["kernels_ms"] <= 16 else "NOT met"
        print(f"target <= 16 ms for 10000 characters: {r['kernels_ms']:.2f} ms ({verdict})")
    print(f"memory: clip data stored once, {_clip_bytes(model)} bytes float32; per character "
          f"{_bytes_per_character(model)} bytes of float32 pose and float64 playback state")
    imported, first = kernel_startup(path)
    print(f"numba start-up in a fresh process: import numba + kernels {imported * 1e3:.0f} ms, "
          f"first posed character {first * 1e3:.0f} ms (compiled code from numba's on-disk cache)")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m game.bench")
    sub = parser.add_subparsers(dest="what", required=True)
    load = sub.add_parser("load")
    load.add_argument("file", nargs="?", default=DEFAULT_FILE)
    load.add_argument("--runs", type=int, default=7)
    update = sub.add_parser("update")
    update.add_argument("file", nargs="?", default=DEFAULT_FILE)
    update.add_argument("--frames", type=int, default=50)
    crowd = sub.add_parser("crowd")
    crowd.add_argument("file", nargs="?", default=DEFAULT_FILE)
    crowd.add_argument("--characters", type=int, default=1000)
    crowd.add_argument("--frames", type=int, default=50)
    crowd.add_argument("--json", action="store_true")
    crowd.add_argument("--table", action="store_true",
                       help="N = 1, 10, 100, 1000, 10000 beside the numpy and naive baselines")
    render = sub.add_parser("render")
    render.add_argument("file", nargs="?", default=DEFAULT_FILE)
    render.add_argument("--characters", type=int, nargs="+", default=[1, 10, 100, 300, 1000, 3000])
    render.add_argument("--frames", type=int, default=15)
    render.add_argument("--size", default="1280x720")
    args = parser.parse_args(argv)
    command = "python -m game.bench " + " ".join(argv if argv is not None else sys.argv[1:])
    if args.what == "load":
        r = bench_load(args.file, args.runs)
        print(f"command: {command}")
        print(f"file: {r['file']}; median of {r['runs']} fresh processes each")
        print(f"  assimp bare aiImportFile        {r['assimp_import_ms']:8.1f} ms   (baseline)")
        print(f"  load into ready-to-play data    {r['load_ready_ms']:8.1f} ms   (target <= 50 ms; "
              "through the warm import worker, first file it imports)")
        print(f"  the same, inside this process   {r['load_in_process_ms']:8.1f} ms   (no crash isolation)")
        print(f"  whole process: main.py --info   {r['info_process_ms']:8.1f} ms")
        print("  (model cache off: VIEWER_NO_CACHE=1; the cached re-open: python -m game.bench reopen)")
        return 0
    if args.what == "render":
        from game.bench import render as bench_render
        width, height = (int(v) for v in args.size.lower().split("x"))
        return bench_render.print_table(command, args.file, args.characters, args.frames, (width, height))
    from game.io.load import load_model
    model = load_model(args.file)
    if args.what == "update":
        print(f"command: {command}")
        print(f"file: {os.path.basename(args.file)}; targets: 1 character <= 0.2 ms, "
              f"1000 characters <= 5 ms (>= 6 M joints/s)")
        rows = [update_row(model, n, ("kernels", "numpy", "naive"), args.frames) for n in (1, 1000)]
        _print_update(rows, model.skeleton.count)
        imported, first = kernel_startup(args.file)
        print(f"kernel start-up in a fresh process: import numba + kernels {imported * 1e3:.0f} ms, "
              f"first posed character {first * 1e3:.0f} ms (from numba's on-disk cache)")
        return 0
    if args.table:
        print(f"command: {command}")
        rows = []
        for n in (1, 10, 100, 1000, 10000):
            paths = ("kernels", "numpy", "naive") if n <= 1000 else ("kernels", "numpy")
            row = update_row(model, n, paths, max(5, args.frames // (1 + n // 1000)))
            row.setdefault("naive_ms", float("nan"))
            row.setdefault("naive_mjps", float("nan"))
            rows.append(row)
        _print_update(rows, model.skeleton.count)
        _print_crowd_notes(model, rows, args.file)
        return 0
    row = update_row(model, args.characters, ("kernels",), args.frames)
    result = {"characters": args.characters, "joints": row["joints"],
              "ms_per_update": row["kernels_ms"], "joints_per_second": row["kernels_mjps"] * 1e6}
    if args.json:
        print(json.dumps(result))
    else:
        print(f"command: {command}")
        print(f"{args.characters} characters, {row['joints']} joints: {row['kernels_ms']:.3f} ms per update, "
              f"{row['kernels_mjps']:.2f} M joints/s")
    return 0

