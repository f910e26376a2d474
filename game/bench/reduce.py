"""``python -m game.bench reduce [FILE ...] [--tolerances 0.01% 0.1% 1%]``:
key reduction (``--export --reduce``) against keeping every key and
against plain uniform decimation tuned to the same error.

Per file (default: BVH 01_01.bvh and the shipped FBX) and tolerance (a
percentage of the skeleton size, :func:`game.anim.reduce.parse_tolerance`):
the keys kept, the GLB's size, the largest world-space error measured at
every original key time and halfway between keys
(:func:`game.anim.reduce.measure_error`), and the seconds the reduction
took; then uniform decimation (every n-th key of each track and its last),
with the largest n whose error stays within the reduction's measured error
(:func:`game.anim.reduce.uniform_matching`): its keys, size and error.
Keeping every key is the first row.  First clip of each file.
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import tempfile
import time

from game.bench.files import ROOT

FILES = [os.path.join(ROOT, "assets", "models", "01_01.bvh"),
         os.path.join(ROOT, "assets", "models", "animation_with_skeleton.fbx")]
TOLERANCES = ["0.01%", "0.1%", "1%"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m game.bench reduce")
    parser.add_argument("files", nargs="*", default=FILES)
    parser.add_argument("--tolerances", nargs="+", default=TOLERANCES)
    return parser


def glb_size(model, clip, folder: str) -> int:
    """Bytes of the GLB of ``model`` with its first clip replaced by ``clip``."""
    from game.io.export.gltf import export_gltf
    changed = dataclasses.replace(model, clips=[clip] + list(model.clips[1:]))
    return export_gltf(changed, os.path.join(folder, "bench.glb"), "0").size


def key_count(clip) -> int:
    return int(sum(len(clip.tracks(kind).times) for kind in ("translation", "rotation", "scale")))


def rows_for(path: str, tolerances: list[str], folder: str) -> tuple[list[dict], float]:
    from game.anim import reduce as reducing
    from game.io.load import load_model
    model = load_model(path)
    model.source = path
    clip = model.clips[0]
    size = reducing.skeleton_size(model, 0)
    rows = [{"method": "every key", "tolerance": "-", "keys": key_count(clip),
             "bytes": glb_size(model, clip, folder), "error": 0.0, "seconds": 0.0}]
    for text in tolerances:
        tolerance = reducing.parse_tolerance(text, size)
        start = time.perf_counter()
        result = reducing.reduce_clip(model, 0, tolerance)
        seconds = time.perf_counter() - start
        rows.append({"method": "reduce", "tolerance": text, "keys": result.keys_after,
                     "bytes": glb_size(model, result.clip, folder), "error": result.max_error,
                     "seconds": seconds})
        start = time.perf_counter()
        uniform, step = reducing.uniform_matching(model, 0, result.max_error)
        seconds = time.perf_counter() - start
        error = reducing.measure_error(model, 0, uniform)[0]
        rows.append({"method": f"uniform, every {step}", "tolerance": text, "keys": key_count(uniform),
                     "bytes": glb_size(model, uniform, folder), "error": error, "seconds": seconds})
    return rows, size


def main(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    print("command: python -m game.bench reduce " + " ".join(argv))
    with tempfile.TemporaryDirectory() as folder:
        for path in args.files:
            rows, size = rows_for(path, args.tolerances, folder)
            print(f"\n{os.path.basename(path)} (first clip; skeleton size {size:.4g} model units)")
            print(f"{'method':<20} {'tolerance':>9} {'keys':>8} {'kept':>7} {'GLB kB':>8} "
                  f"{'max error':>10} {'% of size':>9} {'seconds':>8}")
            every = rows[0]["keys"]
            for row in rows:
                print(f"{row['method']:<20} {row['tolerance']:>9} {row['keys']:>8} "
                      f"{row['keys'] / every:>7.1%} {row['bytes'] / 1024:>8.0f} {row['error']:>10.4g} "
                      f"{100 * row['error'] / size:>8.4f}% {row['seconds']:>8.2f}")
    return 0
