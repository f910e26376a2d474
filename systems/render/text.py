"""The text pass (2D, framebuffer pixels, origin bottom-left): joint-name
labels at their joints, the HUD (top left), the profiling overlay (F3:
bottom right, above the timeline), the status text (centre:
loading, errors; wrapped to the window's width) and the help overlay
(centre, two columns of key bindings).

Drawn with pyglet labels in the window's projection (window coordinates =
framebuffer pixels offscreen and without HiDPI).  Labels are laid out again
only when their text changes: the HUD line by line (each frame shows that
frame's HUD), the profiling overlay at most every ``PROFILE_EVERY_FRAMES``.
"""
from __future__ import annotations

import numpy as np
import pyglet

from components.view.overlays import Overlays
from game.ui import camera_math, text_layout, timeline
from game.ui.help import HELP
from systems.render.per_group import PerGroup

PROFILE_EVERY_FRAMES = 8  # the profiling overlay is laid out again this often (~7 Hz at 60 FPS)
MAX_LABELS = 300         # joint-name labels at most (the first character's first joints)


class Hud:
    """The HUD's lines at the top left: one pyglet label per line, each laid
    out again only when its own text changed (the playback line every frame,
    the static lines never), so every frame shows that frame's text.  The
    first line (file and FPS, to 0.1) is laid out again when the smoothed
    FPS figure changes: a short line, ~0.2 ms under llvmpipe."""

    FONT = dict(font_name="monospace", font_size=10, color=(235, 235, 235, 255))

    def __init__(self):
        self.labels: list[pyglet.text.Label] = []
        self.relaid = 0                  # lines laid out again by the last set()

    @property
    def text(self) -> str:
        """The text the labels hold now, lines joined by newlines."""
        return "\n".join(label.text for label in self.labels)

    def set(self, text: str) -> None:
        """Give each line of ``text`` to its label (lay out only the changed
        ones); labels are added or dropped when the number of lines changes."""
        lines = text.split("\n")
        while len(self.labels) < len(lines):
            self.labels.append(pyglet.text.Label("", anchor_y="top", **self.FONT))
        for label in self.labels[len(lines):]:
            label.delete()
        del self.labels[len(lines):]
        self.relaid = 0
        for label, line in zip(self.labels, lines):
            if label.text != line:
                label.text = line
                self.relaid += 1

    def draw_in(self, text: str, box, line_height: float) -> None:
        """``text`` (fitted to ``box`` by the layout) from ``box``'s top left
        corner less PAD, one line every ``line_height`` pixels."""
        self.set(text)
        x, y = box.x + text_layout.PAD, box.top - text_layout.PAD
        for label in self.labels:
            if label.position[:2] != (x, y):
                label.position = (x, y, 0)
            label.draw()
            y -= line_height


STATUS_FONT_SIZE = 16   # points, the status line's font


class StatusLine:
    """The status text (loading, errors), wrapped and cut by the layout
    (:func:`game.ui.text_layout.layout_text`), centred in its box (laid out
    again only when the text or the box's width changes)."""

    def __init__(self):
        self.label = pyglet.text.Label("", font_name="monospace", font_size=STATUS_FONT_SIZE, anchor_x="center",
                                       anchor_y="center", align="center", multiline=True, width=100,
                                       color=(255, 235, 160, 255))
        self._laid_out = None

    def draw_in(self, lines: list[str], box) -> None:
        """``lines`` (wrapped and cut by the layout) centred in ``box``."""
        text = "\n".join(lines)
        if self._laid_out != (text, box.width):
            self.label.width = max(int(box.width), 1)
            self.label.text = text
            self._laid_out = (text, box.width)
        self.label.x, self.label.y = box.x + box.width / 2, box.y + box.height / 2
        self.label.draw()


class HelpOverlay:
    """Every key binding (``HELP``: (keys, what)) in two columns on a dark box."""

    def __init__(self):
        self.box = pyglet.shapes.Rectangle(0, 0, 1, 1, color=(0, 0, 0, 225))
        self.fitted = pyglet.text.Label("", anchor_x="left", anchor_y="top", multiline=True, width=4000,
                                        font_name="monospace", font_size=Hud.FONT["font_size"],
                                        color=(255, 255, 255, 255))

    def draw_in(self, lines: list[str], box) -> None:
        """``lines`` (the layout's columns, fitted) on a dark ``box``."""
        text = "\n".join(lines)
        if self.fitted.text != text:
            self.fitted.text = text
        self.box.x, self.box.y, self.box.width, self.box.height = box.x, box.y, box.width, box.height
        self.box.draw()
        self.fitted.x, self.fitted.y = box.x + text_layout.PAD, box.top - text_layout.PAD
        self.fitted.draw()


class ProfileOverlay:
    """The profiling overlay (F3): its lines at the bottom right, just above
    the timeline, on a dark box; laid out again at most every
    ``PROFILE_EVERY_FRAMES`` frames (pyglet: ~2 ms a time)."""

    WIDTH = 240          # pixels of the text column
    PAD = 6              # pixels between the box's edge and the text

    def __init__(self):
        self.label = pyglet.text.Label("", anchor_x="left", anchor_y="bottom", multiline=True,
                                       width=self.WIDTH, font_name="monospace", font_size=10,
                                       color=(235, 235, 235, 255))
        self.box = pyglet.shapes.Rectangle(0, 0, 1, 1, color=(0, 0, 0, 170))
        self._frames = 0

    def set(self, text: str) -> None:
        """Lay the text out again at most every PROFILE_EVERY_FRAMES frames
        (its milliseconds change every frame), at once when its number of
        lines changes."""
        self._frames += 1
        old = self.label.text
        if text == old:
            return
        if old.count("\n") != text.count("\n") or self._frames >= PROFILE_EVERY_FRAMES:
            self.label.text = text
            self._frames = 0

    def draw_in(self, text: str, box) -> None:
        """``text`` (fitted by the layout) on a dark ``box``."""
        self.set(text)
        self.box.x, self.box.y, self.box.width, self.box.height = box.x, box.y, box.width, box.height
        self.label.x, self.label.y = box.x + self.PAD, box.y + self.PAD
        self.box.draw()
        self.label.draw()


NAMES_RESERVED = f"names: {MAX_LABELS} shown, {MAX_LABELS} hidden (N)"   # the HUD line's room
BACKING = (0, 0, 0, 160)     # RGBA of the boxes behind the HUD, status and help


def metrics(font_size: float, font_name: str = "monospace") -> text_layout.Metrics:
    """The pixel advance per character and line height of a monospace font."""
    probe = pyglet.text.Label("M" * 20, font_name=font_name, font_size=font_size)
    result = text_layout.Metrics(probe.content_width / 20, probe.content_height)
    probe.delete()
    return result


class JointLabels:
    """The first character's joint names next to their joints (one batch),
    decluttered (:func:`game.ui.text_layout.declutter`): no two overlap nor
    cover a text block, the selected joint's first; ``boxes`` and
    ``hidden`` (names skipped) of the last draw."""

    FONT = dict(font_name="monospace", font_size=9, color=(255, 255, 210, 255))

    def __init__(self):
        self.batch = pyglet.graphics.Batch()
        self.labels: list[pyglet.text.Label] = []
        self.metrics = metrics(self.FONT["font_size"])
        self.boxes: list[timeline.Rect] = []
        self.hidden = 0

    def draw(self, group, look, view_proj: np.ndarray, width: int, height: int, blocked=(),
             selected: int = -1) -> None:
        """``group``'s first character, named by ``look`` (its SkeletonLook),
        projected by ``view_proj`` (world -> clip) into ``width`` x ``height``
        pixels; joints outside the depth range are not named; ``blocked``:
        rectangles to keep clear; ``selected``: the selected joint (-1: none)."""
        names = look.names[:MAX_LABELS]
        joints = np.asarray(look.visible[:len(names)])
        x, y, depth = camera_math.project(view_proj, group.world[0, joints, :3, 3], width, height).T
        x = np.where((depth >= -1.0) & (depth <= 1.0), x, np.nan)
        first = int(np.flatnonzero(joints == selected)[0]) if selected in joints else -1
        placed, self.hidden = text_layout.declutter(x, y, names, self.metrics, width, height, blocked, first)
        while len(self.labels) < len(placed):
            self.labels.append(pyglet.text.Label("", batch=self.batch, **self.FONT))
        for label in self.labels[len(placed):]:
            label.visible = False
        for label, (k, box) in zip(self.labels, placed):
            label.visible = True
            if label.text != names[k]:
                label.text = names[k]
            label.position = (box.x, box.y + self.metrics.line_height * 0.25, 0)
        self.boxes = [box for _, box in placed]
        self.batch.draw()


class TextPass:
    """The labels (after the 3D pass) and the HUD, status line and help (on
    top), each in its rectangle of :func:`game.ui.text_layout.layout_text`
    (:meth:`layout`, every frame before the labels) on a dark backing.
    ``boxes``: (name, Rect) of every text block and name label of the last
    frame, none overlapping another."""

    def __init__(self):
        self.labels = JointLabels()
        self.hud = Hud()
        self.status = StatusLine()
        self.help = HelpOverlay()
        self.profile = ProfileOverlay()
        self.metrics = metrics(Hud.FONT["font_size"])
        self.status_metrics = metrics(STATUS_FONT_SIZE)
        self.placed = text_layout.Layout()
        self.backing = pyglet.graphics.Batch()
        self._rects: list = []
        self._frame = None

    def layout(self, overlays: Overlays | None, width: int, height: int, hud_text: str, status: str,
               profile: str = "", panel=(), floor: float | None = None) -> text_layout.Layout:
        """Place this frame's blocks: the HUD (with a line for the names'
        count while N is on), ``profile``, ``status``, the help and the
        inspector ``panel`` lines (drawn by ui_draw in ``placed.boxes["panel"]``),
        above ``floor`` (framebuffer pixel row; None: above the timeline)."""
        on = overlays is not None
        hud = hud_text.split("\n") if on and overlays.hud and hud_text else []
        if hud and overlays.names:
            hud = hud[:-1] + [NAMES_RESERVED] + hud[-1:]
        self.placed = text_layout.layout_text(
            width, height, self.metrics, hud=hud, panel=list(panel),
            profile=profile.split("\n") if on and overlays.profile and profile else [],
            status=status, help_lines=[f"{k:<20} {w}" for k, w in HELP] if on and overlays.help else [],
            status_metrics=self.status_metrics, floor=floor)
        self._frame = (width, height, hud_text, status, profile)
        return self.placed

    @property
    def boxes(self) -> list[tuple[str, timeline.Rect]]:
        return list(self.placed.boxes.items()) + [("name", b) for b in self.labels.boxes]

    def draw_labels(self, overlays: Overlays, groups, skeletons: PerGroup, view_proj: np.ndarray,
                    width: int, height: int, selected: int = -1) -> None:
        """Joint names (N) of the first group with characters in ``groups``
        clear of the laid-out blocks; ``skeletons``: the per-group skeleton
        looks; ``selected``: the selected joint's index (-1: none)."""
        self.labels.boxes, self.labels.hidden = [], 0
        if not overlays.names:
            return
        group = next((g for g in groups if g.count), None)
        if group is None:
            return
        self.labels.draw(group, skeletons.get(group), view_proj, width, height,
                         list(self.placed.boxes.values()), selected)

    def draw(self, overlays: Overlays | None, width: int, height: int, hud_text: str, status: str,
             profile: str = "") -> None:
        """HUD (U), profiling overlay (F3, when ``profile``), status line (when
        ``status``), help (H) over a ``width`` x ``height`` framebuffer, in
        the rectangles of :meth:`layout` (laid out here when it was not this
        frame); without ``overlays`` (no camera) only the status."""
        if self._frame != (width, height, hud_text, status, profile):
            self.layout(overlays, width, height, hud_text, status, profile)
        self._frame = None
        boxes, lines = self.placed.boxes, self.placed.lines
        self._draw_backing([boxes[k] for k in ("hud", "status") if k in boxes])
        if "hud" in boxes:
            hud = [self._names_line(line) if line.startswith("names: ") else line for line in lines["hud"]]
            self.hud.draw_in("\n".join(hud), boxes["hud"], self.metrics.line_height)
        if "profile" in boxes:
            self.profile.draw_in("\n".join(lines["profile"]), boxes["profile"])
        if "status" in boxes:
            self.status.draw_in(lines["status"], boxes["status"])
        if "help" in boxes:
            self.help.draw_in(lines["help"], boxes["help"])

    def _names_line(self, reserved: str) -> str:
        shown, hidden = len(self.labels.boxes), self.labels.hidden
        return text_layout.ellipsize(f"names: {shown} shown, {hidden} hidden (N)", len(reserved))

    def _draw_backing(self, rects) -> None:
        for rect in self._rects:
            rect.delete()
        self._rects = [pyglet.shapes.Rectangle(r.x, r.y, r.width, r.height, color=BACKING, batch=self.backing)
                       for r in rects]
        self.backing.draw()
