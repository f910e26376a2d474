"""``python -m game.bench record [FILE] [--size WxH] [--fps N] [--to T] [--formats ...]``:
how fast ``--record`` is against real time, offscreen (Mesa's llvmpipe
here), for the default model (``./run.sh``'s, assets/models/Boxing_Toes.bvh)
at 1280x720 and 30 FPS over the whole clip unless told otherwise.

Per format (PNG sequence, MP4, GIF): the whole :func:`game.app.record.record`
call (window, model load, every frame drawn, read back and encoded, the
encoder finished), its frames, seconds, frames per second and the ratio to
real time (the recorded clip's length over the seconds it took; 1.0 is real
time, more is faster).  Then where the time of a frame goes, measured
one stage at a time on the same frames: setting the time + the systems +
the draw (``glFinish`` included: llvmpipe rasterises on the CPU), the read
of the colour buffer into numpy, and the PNG encoding on its own (it runs in
the encoder thread, overlapping the next frame's drawing).
"""
from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time

from game.bench.files import ROOT

RECORD_FILE = os.path.join(ROOT, "assets", "models", "Boxing_Toes.bvh")      # ./run.sh's default
OUTPUTS = {"png": "frame_%05d.png", "mp4": "recording.mp4", "gif": "recording.gif"}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m game.bench record")
    parser.add_argument("file", nargs="?", default=RECORD_FILE)
    parser.add_argument("--size", default="1280x720")
    parser.add_argument("--fps", type=float, default=30.0)
    parser.add_argument("--to", type=float, default=None, help="seconds of the clip (default: all of it)")
    parser.add_argument("--formats", nargs="+", default=["png", "mp4"], choices=sorted(OUTPUTS))
    parser.add_argument("--stage-frames", type=int, default=60,
                        help="frames timed stage by stage (default 60)")
    return parser


def measure(path: str, kind: str, folder: str, size, fps: float, end) -> dict:
    """One whole recording into ``folder``: frames, seconds, FPS, x real time."""
    from game.app.record import record
    out = os.path.join(folder, OUTPUTS[kind])
    start = time.perf_counter()
    frames = record(path, out, fps=fps, end=end, size=size)
    seconds = time.perf_counter() - start
    return {"format": kind, "out": out, "frames": frames, "seconds": seconds, "fps": frames / seconds,
            "x_real_time": frames / fps / seconds}


def stages(path: str, size, fps: float, count: int) -> dict:
    """Median milliseconds per frame of each stage over ``count`` frames (after two warm-up frames)."""
    from pyglet import gl

    from game.app.record import Frames, encode_png
    from game.app.screenshot import offscreen_window
    window = offscreen_window(*size)
    from game.app.viewer import Viewer
    from systems.render.render import RenderSystem
    viewer = Viewer(path, synchronous=True)
    try:
        frames = Frames(viewer, RenderSystem(viewer.world.store, window), window)
        draw, read, png = [], [], []
        for k in range(count + 2):
            a = time.perf_counter()
            frames.render(k / fps)                 # set + step + draw + read
            gl.glFinish()
            b = time.perf_counter()
            frame = frames.read()
            c = time.perf_counter()
            encode_png(frame)
            d = time.perf_counter()
            if k >= 2:
                draw.append((b - a) - (c - b))     # the read inside render taken off
                read.append(c - b)
                png.append(d - c)
        return {"renderer": gl.gl_info.get_renderer(), "draw_ms": 1e3 * statistics.median(draw),
                "read_ms": 1e3 * statistics.median(read), "png_ms": 1e3 * statistics.median(png)}
    finally:
        viewer.close()
        window.close()


def main(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    width, height = (int(v) for v in args.size.lower().split("x"))
    size = (width, height)
    print(f"command: python -m game.bench record {' '.join(argv)}".rstrip())
    rows = []
    with tempfile.TemporaryDirectory(prefix="record-bench-") as folder:
        for kind in args.formats:
            rows.append(measure(args.file, kind, folder, size, args.fps, args.to))
            rows[-1]["bytes"] = sum(os.path.getsize(os.path.join(folder, name))
                                    for name in os.listdir(folder)
                                    if name.endswith("." + kind))
    parts = stages(args.file, size, args.fps, args.stage_frames)
    clip = rows[0]["frames"] / args.fps if rows else 0.0
    print(f"file: {os.path.basename(args.file)}; {width}x{height} offscreen at {args.fps:g} FPS, "
          f"{clip:.2f} s of video; renderer: {parts['renderer']}")
    print(f"{'format':>6} | {'frames':>6} | {'seconds':>7} | {'FPS':>6} | {'x real time':>11} | {'MB':>7}")
    for r in rows:
        print(f"{r['format']:>6} | {r['frames']:>6} | {r['seconds']:>7.2f} | {r['fps']:>6.1f} | "
              f"{r['x_real_time']:>11.2f} | {r['bytes'] / 1e6:>7.2f}")
    print("seconds: the whole record() call (window, model load, frames drawn, read and encoded, "
          "encoder finished); x real time: video seconds (frames / FPS) / seconds (>= 1: at least real time)")
    print(f"per frame, median of {args.stage_frames}: time + systems + draw (glFinish) "
          f"{parts['draw_ms']:.2f} ms, read into numpy {parts['read_ms']:.2f} ms, PNG encode "
          f"{parts['png_ms']:.2f} ms (in the encoder thread, beside the next draw)")
    return 0
