"""Drawing of the curve view (pyglet 2.1): the panel, its curves, key
ticks, flip and jump marks, axis labels, legend and playhead.

Pixels as in :mod:`systems.render.ui_draw` (framebuffer, origin bottom
left; the same projection handling, through a :class:`UiDraw`).  The
geometry comes from :meth:`game.ui.curve_view.CurveView.frame`, which
rebuilds it only when its inputs change; the batch here is rebuilt only
when that geometry object changes, so a frame that only moves the playhead
costs one rectangle.
"""
from __future__ import annotations

import numpy as np
import pyglet
from pyglet import gl

from game.ui.curve_view import LEGEND_ROW, CurveFrame, CurveLayout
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
        with self.ui._pixels(width, height):
            self.layer.batch.draw()
            self.dynamic.draw()

    def _build(self, batch, items, layout: CurveLayout, geometry) -> None:
        ui, panel, plot = self.ui, layout.panel, layout.plot
        ui._rects(batch, items, [(panel.x, panel.y, panel.width, panel.height)], PANEL_COLOR, 0)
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
