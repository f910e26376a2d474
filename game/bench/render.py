"""``python -m game.bench render``: frame time of a crowd under this
machine's OpenGL (Mesa's llvmpipe software renderer here), offscreen.

Each frame is what the window does: one 1/60 s tick of the viewer (the
animation, hierarchy, camera and control systems) and the renderer's draw
(grid, meshes skinned on the GPU in one instanced draw per mesh, all cubes
in one instanced draw, all bones in one line draw, HUD), then ``glFinish``
so the GPU's (here: the CPU rasteriser's) work is inside the time.  The
window's buffer swap is not included.
"""
from __future__ import annotations

import statistics
import time

FRAME_BUDGET_MS = 1000.0 / 30.0


def frame_times(path: str, characters: int, frames: int, size: tuple[int, int]) -> dict:
    """Median update, draw and whole-frame milliseconds for ``characters``."""
    from pyglet import gl

    from game.app.screenshot import offscreen_window
    window = offscreen_window(*size)
    from game.app.viewer import Viewer
    from systems.render.render import RenderSystem
    viewer = Viewer(path, synchronous=True, crowd=characters)
    try:
        renderer = RenderSystem(viewer.world.store)
        window.switch_to()
        update, draw = [], []
        for frame in range(frames + 2):                # two warm-up frames
            start = time.perf_counter()
            viewer.tick(1 / 60)
            middle = time.perf_counter()
            renderer.draw(*window.get_framebuffer_size(), viewer.hud_text(), viewer.status, viewer.ui)
            gl.glFinish()
            end = time.perf_counter()
            if frame >= 2:
                update.append(middle - start)
                draw.append(end - middle)
        total = [u + d for u, d in zip(update, draw)]
        return {"characters": characters, "renderer": gl.gl_info.get_renderer(),
                "update_ms": 1e3 * statistics.median(update),
                "draw_ms": 1e3 * statistics.median(draw), "frame_ms": 1e3 * statistics.median(total)}
    finally:
        viewer.close()
        window.close()


def holds_30_fps(row: dict) -> bool:
    return row["frame_ms"] <= FRAME_BUDGET_MS


def largest_at_30_fps(path: str, rows: list[dict], frames: int, size) -> tuple[int, list[dict]]:
    """Bisect between the largest measured count within the 30 FPS budget
    and the smallest over it; returns that count and the extra rows."""
    ok = [r["characters"] for r in rows if holds_30_fps(r)]
    over = [r["characters"] for r in rows if not holds_30_fps(r)]
    if not ok:
        return 0, []
    low = max(ok)
    high = min([n for n in over if n > low], default=None)
    extra = []
    while high is not None and high - low > max(1, low // 10):
        middle = (low + high) // 2
        row = frame_times(path, middle, frames, size)
        extra.append(row)
        low, high = (middle, high) if holds_30_fps(row) else (low, middle)
    return low, extra


def print_table(command: str, path: str, counts: list[int], frames: int, size) -> int:
    import os
    rows = [frame_times(path, n, frames, size) for n in counts]
    best, extra = largest_at_30_fps(path, rows, frames, size)
    print(f"command: {command}")
    window_note = f"{size[0]}x{size[1]} offscreen"
    print(f"file: {os.path.basename(path)}; {window_note}; median of {frames} frames; renderer: "
          f"{rows[0]['renderer']}")
    print(f"{'characters':>10} | {'update ms':>9} | {'draw ms':>8} | {'frame ms':>8} | 30 FPS")
    for r in sorted(rows + extra, key=lambda r: r["characters"]):
        print(f"{r['characters']:>10} | {r['update_ms']:>9.2f} | {r['draw_ms']:>8.2f} | "
              f"{r['frame_ms']:>8.2f} | {'yes' if holds_30_fps(r) else 'no'}")
    print(f"holds 30 FPS (frame <= {FRAME_BUDGET_MS:.1f} ms) up to about {best} characters on this machine")
    return 0
