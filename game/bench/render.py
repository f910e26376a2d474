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

"ghosts ms": every frame is measured twice, alternately, in the same viewer:
without ghosts (the figures before) and with the first character's ghosts
(``GHOSTS`` before and after now, ``GHOST_STEP_SECONDS`` apart: 20 distinct
poses, skeleton and mesh, on the shipped clips), and "x" is the ratio of the
two frame medians (target: within 2x for 20 skinned ghosts of the shipped FBX).
"""
from __future__ import annotations

import statistics
import time

FRAME_BUDGET_MS = 1000.0 / 30.0


GHOSTS = 10                    # ghosts before and after now in the "ghosts ms" column
GHOST_STEP_SECONDS = 0.02      # the step between them (on game.anim.ghosts.STEPS)
GHOSTS_BUDGET = 2.0            # target: the frame with them at most this many times the one without


def frame_times(path: str, characters: int, frames: int, size: tuple[int, int],
                ghosts: int = GHOSTS) -> dict:
    """Median update, draw and whole-frame milliseconds for ``characters``;
    with ``ghosts`` (a side), also ``ghost_*`` medians of the same frames
    with the ghosts on, measured alternately with the ones without."""
    from pyglet import gl

    from game.app.screenshot import offscreen_window
    window = offscreen_window(*size)
    from game.anim.ghosts import GhostSettings
    from game.app.viewer import Viewer
    from systems.render.render import RenderSystem
    viewer = Viewer(path, synchronous=True, crowd=characters)
    store = viewer.world.store
    try:
        renderer = RenderSystem(store)
        window.switch_to()
        update, draw, texts = {False: [], True: []}, {False: [], True: []}, []
        shown = {False: GhostSettings(), True: GhostSettings(True, ghosts, GHOST_STEP_SECONDS, "seconds")}
        drawn = []
        for frame in range(frames + 2):                # two warm-up frames
            for with_ghosts in (False, True) if ghosts else (False,):
                store.ghosts.settings = shown[with_ghosts]
                start = time.perf_counter()
                viewer.tick(1 / 60)
                middle = time.perf_counter()
                text = viewer.hud_text()
                renderer.draw(*window.get_framebuffer_size(), text, viewer.status, viewer.ui)
                gl.glFinish()
                end = time.perf_counter()
                if not with_ghosts:
                    texts.append(text)
                else:
                    drawn.append(store.ghosts.count)
                if frame >= 2:
                    update[with_ghosts].append(middle - start)
                    draw[with_ghosts].append(end - middle)
        text_ms, whole_ms = hud_text_ms(texts[1:], size)
        row = {"characters": characters, "renderer": gl.gl_info.get_renderer(), "text_ms": text_ms,
               "whole_hud_ms": whole_ms}
        for with_ghosts, prefix in ((False, ""), (True, "ghost_")):
            if update[with_ghosts]:
                row.update(_medians(prefix, update[with_ghosts], draw[with_ghosts]))
        if ghosts:
            row["ghosts"] = min(drawn)
        return row
    finally:
        viewer.close()
        window.close()


def _medians(prefix: str, update: list[float], draw: list[float]) -> dict:
    """``{prefix + "update_ms", ... "draw_ms", ... "frame_ms"}``: medians in milliseconds."""
    total = [u + d for u, d in zip(update, draw)]
    return {prefix + "update_ms": 1e3 * statistics.median(update),
            prefix + "draw_ms": 1e3 * statistics.median(draw),
            prefix + "frame_ms": 1e3 * statistics.median(total)}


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


CURVES_FILE = "01_01.bvh"      # 2,752 keys per channel: the curve view's target case
CURVES_BUDGET_MS = 2.0


def curve_view_ms(size: tuple[int, int], frames: int = 60) -> dict:
    """Median milliseconds of the curve view of 01_01.bvh's LeftUpLeg (Euler
    mode, the whole clip) in a ``size`` framebuffer: a frame that only
    moves the playhead (the cached geometry) and a frame whose geometry is
    rebuilt (a new zoom, alternately), each the view's frame plus its drawing,
    GL finished."""
    import os

    from game.app.screenshot import offscreen_window
    window = offscreen_window(*size)             # before anything imports pyglet.gl (headless)
    from pyglet import gl

    from game.bench.files import ROOT
    from game.io.load import load_model
    from game.ui.curve_view import CurveData, CurveView
    from game.ui.timeline import TimelineLayout
    from systems.render.curves_draw import CurveDraw
    from systems.render.ui_draw import UiDraw
    model = load_model(os.path.join(ROOT, "assets", "models", CURVES_FILE))
    view, data = CurveView(), CurveData(model)
    view.install(model)
    view.toggle()
    joint = model.skeleton.names.index("LeftUpLeg")
    layout = view.layout(TimelineLayout(*size))
    draw = CurveDraw(UiDraw(window))
    duration = data.duration(0)
    cached, rebuilt = [], []
    for k in range(frames + 1):                # the playhead moves, the geometry stays
        start = time.perf_counter()
        draw.draw(layout, view.frame(data, layout, 0, (k * 0.1) % duration, joint), *size)
        gl.glFinish()
        if k:
            cached.append(time.perf_counter() - start)
    for k in range(frames + 1):                # a new zoom each frame: geometry rebuilt
        view.set_window(0.0, duration * (0.5 + 0.5 * (k % 2)), duration)
        start = time.perf_counter()
        draw.draw(layout, view.frame(data, layout, 0, 1.0, joint), *size)
        gl.glFinish()
        if k:
            rebuilt.append(time.perf_counter() - start)
    draw.delete()
    window.close()
    return {"cached_ms": 1e3 * statistics.median(cached), "rebuilt_ms": 1e3 * statistics.median(rebuilt),
            "keys": int(data.channels(0, joint).times.size)}


def print_table(command: str, path: str, counts: list[int], frames: int, size) -> int:
    import os
    rows = [frame_times(path, n, frames, size) for n in counts]
    best, extra = largest_at_30_fps(path, rows, frames, size)
    print(f"command: {command}")
    window_note = f"{size[0]}x{size[1]} offscreen"
    print(f"file: {os.path.basename(path)}; {window_note}; median of {frames} frames; renderer: "
          f"{rows[0]['renderer']}")
    print(f"{'characters':>10} | {'update ms':>9} | {'draw ms':>8} | {'frame ms':>8} | 30 FPS | "
          f"{'ghosts ms':>9} | {'x':>4} | {'text ms':>7} | {'whole-HUD ms':>12}")
    for r in sorted(rows + extra, key=lambda r: r["characters"]):
        print(f"{r['characters']:>10} | {r['update_ms']:>9.2f} | {r['draw_ms']:>8.2f} | "
              f"{r['frame_ms']:>8.2f} | {'yes' if holds_30_fps(r) else 'no':>6} | "
              f"{r['ghost_frame_ms']:>9.2f} | {ghost_ratio(r):>4.2f} | "
              f"{r['text_ms']:>7.2f} | {r['whole_hud_ms']:>12.2f}")
    print("text ms: the text pass with the HUD alone (lay-out, backing, changed lines) per frame; "
          "whole-HUD ms: the same texts laid out as one label (the old pass did that every 8th frame)")
    first = rows[0]
    print(f"ghosts ms: the frame with the first character's {first['ghosts']} ghosts ({GHOSTS} before "
          f"and {GHOSTS} after now, {GHOST_STEP_SECONDS:g} s apart; skeleton and mesh, blended), "
          f"measured alternately with the frame without them; x: ghosts ms / frame ms")
    verdict = "met" if ghost_ratio(first) <= GHOSTS_BUDGET else "NOT met"
    print(f"target: {first['ghosts']} ghosts within {GHOSTS_BUDGET:g}x of none at {first['characters']} "
          f"character(s): {ghost_ratio(first):.2f}x ({verdict})")
    print(f"holds 30 FPS (frame <= {FRAME_BUDGET_MS:.1f} ms) up to about {best} characters on this machine")
    curves = curve_view_ms(size)
    verdict = "met" if curves["cached_ms"] <= CURVES_BUDGET_MS else "NOT met"
    print(f"curve view ({CURVES_FILE}, LeftUpLeg, {curves['keys']} samples per channel): "
          f"{curves['cached_ms']:.2f} ms a frame (cached geometry, playhead moving), "
          f"{curves['rebuilt_ms']:.2f} ms when the zoom changes; target <= {CURVES_BUDGET_MS:g} ms "
          f"a frame: {verdict}")
    return 0


def ghost_ratio(row: dict) -> float:
    """The frame with the ghosts over the frame without (``frame_times`` rows)."""
    return row["ghost_frame_ms"] / row["frame_ms"]
