"""Drawing of the curve view (pyglet 2.1): the panel, its curves, key
ticks, flip and jump marks, axis labels, legend and playhead.

Pixels as in :mod:`systems.render.ui_draw` (framebuffer, origin bottom
left; the same projection handling, through a :class:`UiDraw`).  The
geometry comes from :meth:`game.ui.curve_view.CurveView.frame`, which
rebuilds it only when its inputs change; the batch here is rebuilt only
when that geometry object changes, and drawn then once into a texture of
the panel's size (the panel is opaque), so a frame that only moves the
playhead costs one textured rectangle and the playhead (on a software
rasteriser, drawing the curves' thousands of segments every frame cost
~1.8 ms).  Without framebuffer objects the batch is drawn every frame.
"""
from __future__ import annotations

import numpy as np
import pyglet
from pyglet import gl
from pyglet.math import Mat4

from game.ui.curve_view import LEGEND_ROW, CurveFrame, CurveLayout
from systems.render.gl_draw import depth_test_suspended as gl_draw_depth_off
from systems.render.ui_draw import (
    JUMP_COLOR,
    PANEL_COLOR,
    PLAYHEAD_COLOR,
    SIGN_COLOR,
    TICK_COLOR,
    UiDraw,
    _column_rects,
    _Layer,
)

GRID_COLOR = (70, 76, 92, 255)
PANEL_OPAQUE = PANEL_COLOR[:3] + (255,)     # the panel, drawn into its texture
MARK_SIZE = 5                 # pixels, the square of a flip or jump mark
TICK_HEIGHT = 6               # pixels, key ticks along the plot's bottom


def rgba(colour) -> tuple:
    """A curve view colour (RGB floats 0..1, as game.ui.curve_view gives them) as RGBA bytes."""
    return tuple(int(round(min(max(float(c), 0.0), 1.0) * 255)) for c in tuple(colour)[:3]) + (255,)


def polyline_segments(points: np.ndarray) -> np.ndarray:
    """(k, 2) points -> flat float32 (2 (k - 1) * 2,) GL_LINES vertices."""
    points = np.asarray(points, np.float32).reshape(-1, 2)
    if len(points) < 2:
        return np.zeros(0, np.float32)
    return np.stack([points[:-1], points[1:]], axis=1).reshape(-1)


class CurveDraw:
    """The curve view's GL objects (drawn with ``ui``'s program and groups)."""

    def __init__(self, ui: UiDraw):
        self.ui = ui
        self.layer = _Layer()
        self.dynamic = pyglet.graphics.Batch()
        self.playhead = pyglet.shapes.Rectangle(0, 0, 2, 1, PLAYHEAD_COLOR, batch=self.dynamic,
                                                group=ui.text_group)
        self.texture = None          # the panel as last drawn (None: draw the batch itself)
        self._texture_key = None
        self.textures_made = 0

    @property
    def builds(self) -> int:
        return self.layer.builds

    def draw(self, layout: CurveLayout, frame: CurveFrame, width: int, height: int) -> None:
        """Draw ``frame`` (``CurveView.frame``) in ``layout`` over a ``width`` x
        ``height`` framebuffer."""
        geometry = frame.geometry
        self.layer.update((id(geometry), layout.panel.x, layout.panel.y, layout.panel.width,
                           layout.panel.height),
                          lambda batch, items: self._build(batch, items, layout, geometry))
        plot = layout.plot
        self.playhead.visible = frame.playhead_x is not None
        if frame.playhead_x is not None:
            self.playhead.position = (float(np.floor(frame.playhead_x)), plot.y)
            self.playhead.height = plot.height
        if self._texture_key != self.layer.key:
            self._render_texture(layout.panel, width, height)
        with self.ui._pixels(width, height):
            if self.texture is not None:
                self.texture.blit(int(layout.panel.x), int(layout.panel.y))
            else:
                self.layer.batch.draw()
            self.dynamic.draw()

    def _render_texture(self, panel, width: int, height: int) -> None:
        """Draw the batch once into a texture of the panel's size (pixels
        mapped as on screen); None where that cannot be done."""
        self._texture_key = self.layer.key
        self._free_texture()
        w, h = max(int(round(panel.width)), 1), max(int(round(panel.height)), 1)
        window = self.ui.window
        if window is None:
            return
        try:
            texture = pyglet.image.Texture.create(w, h)
            framebuffer = pyglet.image.Framebuffer()
            framebuffer.attach_texture(texture)
            if not framebuffer.is_complete:
                raise RuntimeError("framebuffer incomplete")
        except Exception:
            return
        saved = window.projection
        viewport = (gl.GLint * 4)()
        gl.glGetIntegerv(gl.GL_VIEWPORT, viewport)
        framebuffer.bind()
        try:
            gl.glViewport(0, 0, w, h)
            gl.glClearColor(0.0, 0.0, 0.0, 1.0)
            gl.glClear(gl.GL_COLOR_BUFFER_BIT)
            window.projection = Mat4.orthogonal_projection(int(panel.x), int(panel.x) + w, int(panel.y),
                                                           int(panel.y) + h, -8192, 8192)
            with gl_draw_depth_off():
                self.layer.batch.draw()
        finally:
            framebuffer.unbind()
            window.projection = saved
            gl.glViewport(*viewport)
        framebuffer.delete()
        self.texture = texture
        self.textures_made += 1

    def _free_texture(self) -> None:
        if self.texture is not None:
            self.texture.delete()
            self.texture = None

    def _build(self, batch, items, layout: CurveLayout, geometry) -> None:
        ui, panel, plot = self.ui, layout.panel, layout.plot
        ui._rects(batch, items, [(panel.x, panel.y, panel.width, panel.height)], PANEL_OPAQUE, 0)
        for label in geometry.labels:
            self._lines(batch, items, np.array([[plot.x, label.y], [plot.right, label.y]]), GRID_COLOR)
            ui._label(batch, items, label.text, plot.x - 4, label.y, anchor_x="right", anchor_y="center")
        for curve in geometry.curves:
            self._lines(batch, items, curve.points, rgba(curve.colour))
        for ticks in geometry.ticks:
            ui._rects(batch, items, _column_rects(ticks.columns, plot.y, TICK_HEIGHT),
                      rgba(ticks.colour) if ticks.colour else TICK_COLOR, 1)
        for kind, color in (("sign", SIGN_COLOR), ("jump", JUMP_COLOR)):
            marks = geometry.marks.get(kind)
            if marks is not None and len(marks.points):
                corners = np.asarray(marks.points, np.float64).reshape(-1, 2) - MARK_SIZE / 2
                rects = np.column_stack([corners, np.full((len(corners), 2), MARK_SIZE)])
                ui._rects(batch, items, rects, color, 2)
        x, y = geometry.legend_anchor          # top right; rows go down, right-aligned
        for k, entry in enumerate(geometry.legend):
            row = y - (k + 0.5) * LEGEND_ROW
            ui._rects(batch, items, [(x - 10, row - 4, 10, 8)], rgba(entry.colour), 2)
            ui._label(batch, items, entry.label, x - 14, row, anchor_x="right", anchor_y="center")

    def _lines(self, batch, items, points, color) -> None:
        vertices = polyline_segments(points)
        count = len(vertices) // 2
        if count == 0:
            return
        items.append(self.ui.program.vertex_list(
            count, gl.GL_LINES, batch, self.ui.groups[1], position=("f", vertices),
            colors=("Bn", tuple(color) * count), translation=("f", (0.0, 0.0) * count),
            rotation=("f", (0.0,) * count)))

    def delete(self) -> None:
        self.layer.delete()
        self.playhead.delete()
        self._free_texture()
