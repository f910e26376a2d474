"""Drawing of the timeline bar, the inspector panel and the clip list (pyglet 2.1).

Everything is 2D in **framebuffer pixels, origin bottom-left** (the
layouts of :mod:`game.ui.timeline`).  Shapes and text live in pyglet
``Batch``es that are built once and rebuilt only when what they show
changes (layout size, clip, ticks, flip marks, list rows); per frame only
the playhead moves and changed text lines are re-laid out.

Projection: pyglet's window projection (the one ``systems/render/text.py``'s HUD
labels use), an orthographic map of window coordinates.  When a ``window``
is given, each draw call sets it to ``width`` x ``height`` framebuffer
pixels and restores it afterwards, so a HiDPI window (framebuffer twice the
window size) still matches the layouts and the mouse positions of
``InputState``; without one the projection is used as it is (right when the
framebuffer is the window's size, as offscreen).  Depth testing is off
while drawing (and restored).  Needs a current GL context: create a
:class:`UiDraw` after the window.
"""
from __future__ import annotations

import contextlib

import numpy as np
import pyglet
from pyglet.math import Mat4

from game.ui.timeline import ClipListLayout, ClipListState, ClipRow, TimelineLayout
from systems.render import gl_draw

FONT = "monospace"
FONT_SIZE = 10
PAD = 6                      # pixels of padding inside panels

BAR_COLOR = (28, 30, 36, 235)
BUTTON_COLOR = (52, 56, 68, 235)
TICK_COLOR = (120, 130, 150, 255)
SIGN_COLOR = (255, 190, 40, 255)
JUMP_COLOR = (255, 60, 60, 255)
PLAYHEAD_COLOR = (80, 220, 255, 255)
SCRUB_COLOR = (255, 255, 255, 255)
TEXT_COLOR = (235, 235, 235, 255)
PANEL_COLOR = (16, 18, 24, 225)
HIGHLIGHT_COLOR = (60, 92, 150, 255)
CURRENT_MARK = ">"

TICK_HEIGHT = 10             # pixels, at the bottom of the bar
FLIP_HEIGHT = 12             # pixels, flips of any joint, at the top of the bar
PLAYHEAD_WIDTH = 3           # pixels, centred on the playhead's column


class _BlendGroup(pyglet.graphics.Group):
    """Alpha-blended drawing with the shapes shader, in layer ``order``."""

    def __init__(self, program, order: int):
        super().__init__(order=order)
        self.program = program

    def set_state(self) -> None:
        self.program.bind()
        gl_draw.set_blending(True)

    def unset_state(self) -> None:
        gl_draw.set_blending(False)
        self.program.unbind()


def rect_triangles(rects: np.ndarray) -> np.ndarray:
    """Flat float32 (n * 6 * 2,) triangle corners of rectangles ``(n, 4)`` = x, y, w, h."""
    x, y, w, h = (rects[:, k] for k in range(4))
    corners = np.stack([x, y, x + w, y, x + w, y + h, x, y, x + w, y + h, x, y + h], axis=1)
    return corners.astype(np.float32).ravel()


def _column_rects(columns, y: float, height: float, width: float = 1.0) -> np.ndarray:
    columns = np.asarray(columns, np.float64)
    return np.column_stack([columns, np.full(len(columns), y), np.full(len(columns), width),
                            np.full(len(columns), height)])


def _cut(text: str, pixels: float) -> str:
    """``text`` shortened with "..." to about ``pixels`` wide (monospace estimate)."""
    fits = max(int(pixels // (FONT_SIZE * 0.8)), 4)
    return text if len(text) <= fits else text[:fits - 3] + "..."


class _Layer:
    """A batch rebuilt when its key changes; ``items`` keeps its GL objects alive."""

    def __init__(self):
        self.key = None
        self.batch = pyglet.graphics.Batch()
        self.items: list = []
        self.builds = 0

    def update(self, key, build) -> None:
        if key == self.key:
            return
        self.delete()
        self.batch = pyglet.graphics.Batch()
        build(self.batch, self.items)
        self.key = key
        self.builds += 1

    def delete(self) -> None:
        for item in self.items:
            item.delete()
        self.items = []
        self.key = None


class UiDraw:
    """Draws the timeline, inspector and clip list; keeps their GL objects.

    Call :meth:`draw_viewer_ui` (or the ``draw_*`` methods, in any order)
    after the 3D pass, every frame; :meth:`delete` frees the GL objects.
    """

    def __init__(self, window=None):
        self.window = window
        self.program = pyglet.shapes.get_default_shader()
        self.groups = [_BlendGroup(self.program, order) for order in range(3)]
        self.text_group = pyglet.graphics.Group(order=3)
        self.timeline = _Layer()
        self.inspector = _Layer()
        self.clip_list = _Layer()
        self.strip = _Layer()
        self._strip_shown = None            # the strip tuple drawn (held: its id is the layer's key)
        self.dynamic = pyglet.graphics.Batch()
        self.playhead = pyglet.shapes.Rectangle(0, 0, PLAYHEAD_WIDTH, 1, PLAYHEAD_COLOR,
                                                batch=self.dynamic, group=self.text_group)
        self.frame_text = pyglet.text.Label("", font_name=FONT, font_size=FONT_SIZE, color=TEXT_COLOR,
                                            anchor_x="right", anchor_y="center", batch=self.dynamic,
                                            group=self.text_group)
        self.lines: list[pyglet.text.Label] = []
        self.inspector_rect = None          # (x, y, width, height) pixels of the last panel

    def draw_viewer_ui(self, ui, width: int, height: int, panel_box=None, panel_lines=()) -> None:
        """What ``ui`` (a :class:`game.ui.viewer_ui.ViewerUi`) shows over a
        ``width`` x ``height`` framebuffer: the timeline (always), the
        inspector panel (I, or after picking; in ``panel_box``, a Rect of
        :func:`game.ui.text_layout.layout_text`, with its fitted
        ``panel_lines``; not drawn when the layout had no room), the clip list (Tab)."""
        state = ui.timeline_state()
        if state is not None:
            self.draw_timeline(*state)
        self.inspector_rect = None
        if ui.inspector_shown and panel_box is not None:
            self.draw_inspector(list(panel_lines), width, height, box=panel_box)
        ui.panel_rect = self.inspector_rect if ui.inspector_shown else None   # clicks on it keep the selection
        playback = ui.playback()
        if ui.clip_list.is_open and playback is not None:
            self.draw_clip_list(ui.list_layout, ui.data.rows, ui.clip_list, playback.clip, width, height)

    # --- GL state

    @contextlib.contextmanager
    def _pixels(self, width: int, height: int):
        """Depth testing off and (with a window) its projection set to
        ``width`` x ``height`` framebuffer pixels; both restored afterwards."""
        with gl_draw.depth_test_suspended():
            saved = None
            if self.window is not None:
                saved = self.window.projection
                self.window.projection = Mat4.orthogonal_projection(0, max(width, 1), 0, max(height, 1),
                                                                    -8192, 8192)
            try:
                yield
            finally:
                if saved is not None:
                    self.window.projection = saved

    def _rects(self, batch, items, rects, color, layer: int) -> None:
        """One vertex list of opaque or translucent rectangles ``(n, 4)``."""
        rects = np.asarray(rects, np.float64).reshape(-1, 4)
        if len(rects) == 0:
            return
        count = 6 * len(rects)
        items.append(self.program.vertex_list(
            count, gl_draw.TRIANGLES, batch, self.groups[layer],
            position=("f", rect_triangles(rects)), colors=("Bn", tuple(color) * count),
            translation=("f", (0.0, 0.0) * count), rotation=("f", (0.0,) * count)))

    def _label(self, batch, items, text, x, y, **kw) -> pyglet.text.Label:
        label = pyglet.text.Label(text, x=x, y=y, font_name=FONT, font_size=FONT_SIZE, color=TEXT_COLOR,
                                  batch=batch, group=self.text_group, **kw)
        items.append(label)
        return label

    # --- timeline

    def draw_timeline(self, layout: TimelineLayout, seconds: float, duration: float, clip_name: str,
                      frame_text: str, ticks=(), flips: dict | None = None,
                      joint_flips: dict | None = None, scrubbing: bool = False, strip=None) -> None:
        """The bar, key ticks, flip marks, playhead, clip-name button and frame text.

        ``seconds`` / ``duration``: the playhead's time and the clip's length
        (seconds).  ``ticks``: key-tick pixel columns
        (:func:`game.ui.timeline.joint_ticks`); ``flips``: ``{"sign": columns,
        "jump": columns}`` of every joint, short marks at the top of the bar;
        ``joint_flips``: the same for the selected joint, full bar height
        (:func:`game.ui.timeline.flip_pixels`).  ``frame_text``:
        :func:`game.ui.timeline.frame_label`.  ``scrubbing`` draws the playhead white.
        ``strip``: the comparison's error strip in ``layout.error_strip``,
        ``(columns, heights 0..1, colours (n, 3))``
        (:meth:`game.ui.comparison.Comparing.strip_columns`), built again
        when that tuple changes.
        """
        ticks = np.asarray(ticks, np.int64)
        key = (layout.width, layout.height, layout.error_strip, clip_name, _flip_key(flips),
               _flip_key(joint_flips), ticks.tobytes())
        self.timeline.update(key, lambda batch, items: self._build_timeline(
            batch, items, layout, clip_name, ticks, flips or {}, joint_flips or {}))
        bar = layout.bar
        x = np.floor(layout.x_of(seconds, duration)) - PLAYHEAD_WIDTH // 2
        self.playhead.position = (float(x), bar.y)
        self.playhead.height = bar.height
        self.playhead.color = SCRUB_COLOR if scrubbing else PLAYHEAD_COLOR
        if self.frame_text.text != frame_text:
            self.frame_text.text = frame_text
        where = (layout.frame_label.right - PAD, layout.frame_label.y + layout.frame_label.height / 2, 0)
        if self.frame_text.position != where:
            self.frame_text.position = where
        if strip is not None and layout.error_strip is not None:
            self._strip_shown = strip
            self.strip.update((id(strip), layout.width, layout.height), lambda batch, items: self._build_strip(
                batch, items, layout.error_strip, *strip))
        with self._pixels(layout.width, layout.height):
            self.timeline.batch.draw()
            if strip is not None and layout.error_strip is not None:
                self.strip.batch.draw()
            self.dynamic.draw()

    def _build_strip(self, batch, items, rect, columns, heights, colors) -> None:
        """The error strip: its background, then one bar per column from the
        bottom, ``heights`` of the strip (at least 1 pixel), each in its colour."""
        self._rects(batch, items, [(rect.x, rect.y, rect.width, rect.height)], BAR_COLOR, 0)
        if not len(columns):
            return
        tall = np.maximum(np.asarray(heights, np.float64) * (rect.height - 2), 1.0)
        rects = np.column_stack([np.asarray(columns, np.float64), np.full(len(columns), rect.y + 1.0),
                                 np.ones(len(columns)), tall])
        rgba = np.column_stack([np.asarray(colors) * 255.0, np.full(len(columns), 255.0)])
        count = 6 * len(rects)
        items.append(self.program.vertex_list(
            count, gl_draw.TRIANGLES, batch, self.groups[1],
            position=("f", rect_triangles(rects)),
            colors=("Bn", np.repeat(np.round(rgba).astype(np.uint8), 6, axis=0).reshape(-1).tolist()),
            translation=("f", (0.0, 0.0) * count), rotation=("f", (0.0,) * count)))

    def _build_timeline(self, batch, items, layout, clip_name, ticks, flips, joint_flips) -> None:
        bar, name = layout.bar, layout.clip_name
        self._rects(batch, items, [(bar.x, bar.y, bar.width, bar.height)], BAR_COLOR, 0)
        self._rects(batch, items, [(name.x, name.y, name.width, name.height)], BUTTON_COLOR, 0)
        self._rects(batch, items, _column_rects(ticks, bar.y + 2, TICK_HEIGHT), TICK_COLOR, 1)
        for kind, color in (("sign", SIGN_COLOR), ("jump", JUMP_COLOR)):
            top = bar.top - FLIP_HEIGHT - 2
            self._rects(batch, items, _column_rects(flips.get(kind, ()), top, FLIP_HEIGHT), color, 1)
            self._rects(batch, items, _column_rects(joint_flips.get(kind, ()), bar.y, bar.height, 2.0), color, 2)
        self._label(batch, items, _cut(f"clip: {clip_name}", name.width - 2 * PAD), name.x + PAD,
                    name.y + name.height / 2, anchor_y="center")

    # --- inspector

    def draw_inspector(self, lines: list[str], width: int, height: int, top: float | None = None,
                       box=None) -> None:
        """The inspector panel (``game.ui.inspector.Inspection.panel_lines()``)
        at the right edge of a ``width`` x ``height`` framebuffer, its top at
        pixel row ``top`` (default: PAD below the window's top).
        Only changed lines are re-laid out; the panel is rebuilt when the
        number of lines, the longest line's length or the size changes.
        Re-laying out a line costs pyglet about 0.25 ms, so a playing clip
        (8 number lines change) costs about 2 ms a frame; nothing when
        ``lines`` is empty.  ``box`` (a Rect): the panel's rectangle, the
        lines fitted to it (then ``top`` is not used)."""
        if not lines:
            return
        top = height - PAD if top is None else float(top)
        key = (width, height, top, len(lines), max((len(s) for s in lines), default=0), box)
        self.inspector.update(key, lambda batch, items: self._build_inspector(batch, items, lines, width, top, box))
        for label, text in zip(self.lines, lines):
            if label.text != text:
                label.text = text
        with self._pixels(width, height):
            self.inspector.batch.draw()

    def _build_inspector(self, batch, items, lines, width, top, box=None) -> None:
        longest = max(lines, key=len, default="")
        probe = pyglet.text.Label(longest or " ", font_name=FONT, font_size=FONT_SIZE)
        line_height, panel_width = probe.content_height, probe.content_width + 2 * PAD
        probe.delete()
        panel_height = line_height * len(lines) + 2 * PAD
        x = width - PAD - panel_width
        if box is not None:
            x, top, panel_width, panel_height = box.x, box.top, box.width, box.height
            line_height = (box.height - 2 * PAD) / len(lines)
        self._rects(batch, items, [(x, top - panel_height, panel_width, panel_height)], PANEL_COLOR, 0)
        self.lines = [self._label(batch, items, text, x + PAD, top - PAD - k * line_height, anchor_y="top")
                      for k, text in enumerate(lines)]
        self.inspector_rect = (x, top - panel_height, panel_width, panel_height)

    # --- clip list

    def draw_clip_list(self, list_layout: ClipListLayout, rows: list[ClipRow], state: ClipListState,
                       current: int, width: int, height: int) -> None:
        """The open clip list (nothing when ``state`` is closed): rows
        ``state.first ..`` in ``list_layout``'s slots, the highlighted row
        lit, the playing clip ``current`` marked with ">"."""
        if not state.is_open or list_layout.visible == 0:
            return
        shown = rows[state.first:state.first + list_layout.visible]
        key = (width, height, list_layout.panel, state.first, state.highlight, current,
               tuple(row.text() for row in shown))
        self.clip_list.update(key, lambda batch, items: self._build_clip_list(
            batch, items, list_layout, shown, state, current))
        with self._pixels(width, height):
            self.clip_list.batch.draw()

    def _build_clip_list(self, batch, items, list_layout, shown, state, current) -> None:
        panel = list_layout.panel
        self._rects(batch, items, [(panel.x, panel.y, panel.width, panel.height)], PANEL_COLOR, 0)
        for slot, row in enumerate(shown):
            rect = list_layout.row_rect(slot)
            if row.index == state.highlight:
                self._rects(batch, items, [(rect.x, rect.y, rect.width, rect.height)], HIGHLIGHT_COLOR, 1)
            mark = CURRENT_MARK if row.index == current else " "
            self._label(batch, items, _cut(f"{mark} {row.text()}", rect.width - 2 * PAD), rect.x + PAD,
                        rect.y + rect.height / 2, anchor_y="center")

    def delete(self) -> None:
        """Free every GL object."""
        for layer in (self.timeline, self.inspector, self.clip_list, self.strip):
            layer.delete()
        self.playhead.delete()
        self.frame_text.delete()
        self.lines = []


def _flip_key(flips: dict | None):
    if not flips:
        return None
    return tuple((kind, np.asarray(flips[kind], np.int64).tobytes()) for kind in sorted(flips))
