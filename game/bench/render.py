"""``python -m game.bench render``: frame time of a crowd under this
machine's OpenGL (Mesa's llvmpipe software renderer here), offscreen.

Each frame is what the window does: one 1/60 s tick of the viewer (the
animation, hierarchy, camera and control systems) and the renderer's draw
(grid, meshes skinned on the GPU in one instanced draw per mesh, all cubes
in one instanced draw, all bones in one line draw, HUD), then ``glFinish``
so the GPU's (here: the CPU rasteriser's) work is inside the time.  The
window's buffer swap is not included.

"text ms": the HUD pass alone (lay out + draw + ``glFinish``) per frame,
replayed over the same frames' HUD texts after the run: line by line as the
renderer does it (systems/render/text.py ``Hud``: only changed lines laid out
again); "whole-HUD ms": the old way's cost on a frame it laid out, the whole
HUD as one multi-line label laid out again (the old pass did that every 8th
frame and showed stale text in between).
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
        update, draw, texts = [], [], []
        for frame in range(frames + 2):                # two warm-up frames
            start = time.perf_counter()
            viewer.tick(1 / 60)
            middle = time.perf_counter()
            texts.append(viewer.hud_text())
            renderer.draw(*window.get_framebuffer_size(), texts[-1], viewer.status, viewer.ui)
            gl.glFinish()
            end = time.perf_counter()
            if frame >= 2:
                update.append(middle - start)
                draw.append(end - middle)
        total = [u + d for u, d in zip(update, draw)]
        text_ms, whole_ms = hud_text_ms(texts[1:], size)
        return {"characters": characters, "renderer": gl.gl_info.get_renderer(),
                "update_ms": 1e3 * statistics.median(update),
                "draw_ms": 1e3 * statistics.median(draw), "frame_ms": 1e3 * statistics.median(total),
                "text_ms": text_ms, "whole_hud_ms": whole_ms}
    finally:
        viewer.close()
        window.close()


OLD_HUD_WIDTH = 900    # pixels: the old pass's one multi-line label wrapped at this width


def hud_text_ms(texts: list[str], size: tuple[int, int]) -> tuple[float, float]:
    """Median milliseconds per frame of the HUD text over ``texts`` (one HUD
    text a frame, the first one a warm-up) in a ``size`` framebuffer: the
    renderer's text pass (layout, backing, changed lines only) with nothing
    but the HUD on, and the whole HUD as one multi-line label laid out again
    (the old pass, on its layout frames)."""
    import pyglet
    from pyglet import gl

    from components.view.overlays import Overlays
    from game.ui.text_layout import MARGIN
    from systems.render.text import Hud, TextPass
    width, height = size
    overlays = Overlays()
    text_pass = TextPass()
    whole = pyglet.text.Label("", x=MARGIN, y=height - MARGIN, anchor_y="top", multiline=True,
                              width=OLD_HUD_WIDTH, **Hud.FONT)
    lines, wholes = [], []
    for k, text in enumerate(texts):
        start = time.perf_counter()
        text_pass.draw(overlays, width, height, text, "")
        gl.glFinish()
        middle = time.perf_counter()
        whole.text = text
        whole.draw()
        gl.glFinish()
        if k:
            lines.append(middle - start)
            wholes.append(time.perf_counter() - middle)
    whole.delete()
    return 1e3 * statistics.median(lines), 1e3 * statistics.median(wholes)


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
    print(f"{'characters':>10} | {'update ms':>9} | {'draw ms':>8} | {'frame ms':>8} | 30 FPS | "
          f"{'text ms':>7} | {'whole-HUD ms':>12}")
    for r in sorted(rows + extra, key=lambda r: r["characters"]):
        print(f"{r['characters']:>10} | {r['update_ms']:>9.2f} | {r['draw_ms']:>8.2f} | "
              f"{r['frame_ms']:>8.2f} | {'yes' if holds_30_fps(r) else 'no':>6} | "
              f"{r['text_ms']:>7.2f} | {r['whole_hud_ms']:>12.2f}")
    print("text ms: the text pass with the HUD alone (lay-out, backing, changed lines) per frame; "
          "whole-HUD ms: the same texts laid out as one label (the old pass did that every 8th frame)")
    print(f"holds 30 FPS (frame <= {FRAME_BUDGET_MS:.1f} ms) up to about {best} characters on this machine")
    return 0
