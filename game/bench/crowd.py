"""``python -m game.bench update`` and ``crowd``: animation + propagation per
frame for N characters, each at its own time: the project's kernels, the
plain numpy systems and a naive one-entity-at-a-time esper loop, measured
in the same run (median of the frames).

update  1 and 1000 characters, all three paths.
crowd   one figure for N characters (``--json``: one JSON object);
        ``--table``: N = 1 ... 10000 beside the numpy and naive baselines,
        the targets, memory and numba's start-up.
"""
from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import time

import numpy as np

from game.bench.files import ROOT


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
world = World(reference=False, dtype=np.float32)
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


def print_update(command: str, model, path: str, frames: int) -> int:
    print(f"command: {command}")
    print(f"file: {os.path.basename(path)}; targets: 1 character <= 0.2 ms, "
          f"1000 characters <= 5 ms (>= 6 M joints/s)")
    rows = [update_row(model, n, ("kernels", "numpy", "naive"), frames) for n in (1, 1000)]
    _print_update(rows, model.skeleton.count)
    imported, first = kernel_startup(path)
    print(f"kernel start-up in a fresh process: import numba + kernels {imported * 1e3:.0f} ms, "
          f"first posed character {first * 1e3:.0f} ms (from numba's on-disk cache)")
    return 0


def print_table(command: str, model, path: str, frames: int) -> int:
    print(f"command: {command}")
    rows = []
    for n in (1, 10, 100, 1000, 10000):
        paths = ("kernels", "numpy", "naive") if n <= 1000 else ("kernels", "numpy")
        row = update_row(model, n, paths, max(5, frames // (1 + n // 1000)))
        row.setdefault("naive_ms", float("nan"))
        row.setdefault("naive_mjps", float("nan"))
        rows.append(row)
    _print_update(rows, model.skeleton.count)
    _print_crowd_notes(model, rows, path)
    return 0


def print_crowd(command: str, model, characters: int, frames: int, as_json: bool) -> int:
    row = update_row(model, characters, ("kernels",), frames)
    if as_json:
        print(json.dumps({"characters": characters, "joints": row["joints"],
                          "ms_per_update": row["kernels_ms"],
                          "joints_per_second": row["kernels_mjps"] * 1e6}))
        return 0
    print(f"command: {command}")
    print(f"{characters} characters, {row['joints']} joints: {row['kernels_ms']:.3f} ms per update, "
          f"{row['kernels_mjps']:.2f} M joints/s")
    return 0
