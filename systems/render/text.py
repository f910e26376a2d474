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
from game.ui import camera_math, timeline
from game.ui.help import HELP
from systems.render.per_group import PerGroup

PROFILE_EVERY_FRAMES = 8  # the profiling overlay is laid out again this often (~7 Hz at 60 FPS)
MAX_LABELS = 300         # joint-name labels at most (the first character's first joints)
MARGIN = 10              # pixels from the window's edges to the HUD
LABEL_OFFSET = 4         # pixels right of and above its joint, a label's origin


class Hud:
    """The HUD's lines at the top left: one pyglet label per line, each laid
    out again only when its own text changed (the playback line every frame,
    the static lines never), so every frame shows that frame's text.  The
    first line (file and FPS, to 0.1) is laid out again when the smoothed
    FPS figure changes: a short line, ~0.2 ms under llvmpipe."""

    FONT = dict(font_name="monospace", font_size=10, color=(235, 235, 235, 255))
    WIDTH = 900          # pixels: a longer line wraps below itself, as one label did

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
            self.labels.append(pyglet.text.Label("", x=MARGIN, y=MARGIN, anchor_y="top", multiline=True,
                                                 width=self.WIDTH, **self.FONT))
        for label in self.labels[len(lines):]:
            label.delete()
        del self.labels[len(lines):]
        self.relaid = 0
        for label, line in zip(self.labels, lines):
            if label.text != line:
                label.text = line
                self.relaid += 1

    def draw(self, text: str, height: int) -> None:
        """``text`` below the top-left corner of a ``height``-pixel framebuffer
        (each line below the previous one's laid-out height)."""
        self.set(text)
        y = height - MARGIN
        for label in self.labels:
            if label.position[:2] != (MARGIN, y):
                label.position = (MARGIN, y, 0)
            label.draw()
            y -= label.content_height


STATUS_FONT_SIZE = 16   # points, the status line's font
STATUS_MARGIN = 20      # pixels kept free left and right of the status text


def wrap_lines(text: str, width: float, measure) -> list[str]:
    """``text`` as lines no wider than ``width`` pixels, ``measure(str)``
    giving a string's width in pixels: broken at spaces; a word wider than a
    line (a long path) is broken after its last "/" that fits, else after
    the last character that fits (at least one character a line).  Empty
    ``text``: ``[""]``."""
    lines: list[str] = []
    for paragraph in text.split("\n"):
        line = ""
        for word in paragraph.split():
            candidate = f"{line} {word}" if line else word
            if measure(candidate) <= width:
                line = candidate
                continue
            if line:
                lines.append(line)
            while measure(word) > width and len(word) > 1:
                head = _fitting_head(word, width, measure)
                lines.append(head)
                word = word[len(head):]
            line = word
        lines.append(line)
    return lines


def _fitting_head(word: str, width: float, measure) -> str:
    """The longest start of ``word`` (>= 1 character) within ``width``,
    cut after a "/" when one is in it."""
    low, high = 1, len(word) - 1                 # measure(word[:low]) fits or low == 1
    while low < high:
        mid = (low + high + 1) // 2
        if measure(word[:mid]) <= width:
            low = mid
        else:
            high = mid - 1
    slash = word.rfind("/", 0, low)
    return word[:slash + 1] if slash > 0 else word[:low]


class StatusLine:
    """The status text (loading, errors) centred in the framebuffer, wrapped
    to its width less ``STATUS_MARGIN`` on each side (laid out again only when
    the text or the width changes)."""

    def __init__(self):
        self.label = pyglet.text.Label("", font_size=STATUS_FONT_SIZE, anchor_x="center",
                                       anchor_y="center", align="center", multiline=True, width=100,
                                       color=(255, 235, 160, 255))
        self._font = pyglet.font.load(None, STATUS_FONT_SIZE)
        self._laid_out = None

    def measure(self, text: str) -> float:
        """``text``'s width in pixels in the status font."""
        glyphs, offsets = self._font.get_glyphs(text)
        return float(sum(glyph.advance + offset.x_advance for glyph, offset in zip(glyphs, offsets)))

    def draw(self, status: str, width: int, height: int) -> None:
        """``status`` wrapped and centred in a ``width`` x ``height`` framebuffer (pixels)."""
        room = max(width - 2 * STATUS_MARGIN, 1)
        if self._laid_out != (status, room):
            self.label.width = room
            self.label.text = "\n".join(wrap_lines(status, room, self.measure))
            self._laid_out = (status, room)
        self.label.x, self.label.y = width // 2, height // 2
        self.label.draw()


class HelpOverlay:
    """Every key binding (``HELP``: (keys, what)) in two columns on a dark box."""

    def __init__(self):
        half = (len(HELP) + 1) // 2                  # two columns: fits a 720-pixel window
        self.columns = [pyglet.text.Label("\n".join(f"{keys:<20} {what}" for keys, what in column),
                                          anchor_x="left", anchor_y="top", multiline=True, width=630,
                                          font_name="monospace", font_size=9, color=(255, 255, 255, 255))
                        for column in (HELP[:half], HELP[half:])]
        self.box = pyglet.shapes.Rectangle(0, 0, 1260, 17 * half + 26, color=(0, 0, 0, 225))

    def draw(self, width: int, height: int) -> None:
        """Centred in a ``width`` x ``height`` framebuffer (pixels)."""
        box = self.box
        box.x, box.y = width // 2 - box.width // 2, height // 2 - box.height // 2
        box.draw()
        for k, column in enumerate(self.columns):
            column.x, column.y = box.x + 12 + k * (box.width // 2), box.y + box.height - 12
            column.draw()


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

    def draw(self, text: str, width: int, height: int) -> None:
        """``text`` (game/ui/hud.py ``profile_text``) in a ``width`` x ``height`` framebuffer."""
        self.set(text)
        box = self.box
        box.width, box.height = self.WIDTH + 2 * self.PAD, self.label.content_height + 2 * self.PAD
        box.x = width - MARGIN - box.width
        box.y = timeline.TimelineLayout(width, height).top + MARGIN
        self.label.x, self.label.y = box.x + self.PAD, box.y + self.PAD
        box.draw()
        self.label.draw()


class JointLabels:
    """The first character's joint names next to their joints (one batch)."""

    def __init__(self):
        self.batch = pyglet.graphics.Batch()
        self.labels: list[pyglet.text.Label] = []

    def draw(self, group, look, view_proj: np.ndarray, width: int, height: int) -> None:
        """``group``'s first character, named by ``look`` (its SkeletonLook),
        projected by ``view_proj`` (world -> clip) into ``width`` x ``height``
        pixels; labels of joints outside the depth range are hidden."""
        names = look.names[:MAX_LABELS]
        while len(self.labels) < len(names):
            self.labels.append(pyglet.text.Label("", font_size=9, color=(255, 255, 210, 255),
                                                 batch=self.batch))
        centers = group.world[0, look.visible[:len(names)], :3, 3]
        x, y, depth = camera_math.project(view_proj, centers, width, height).T
        for k, label in enumerate(self.labels):
            shown = k < len(names) and bool(-1.0 <= depth[k] <= 1.0)
            label.visible = bool(shown)
            if shown:
                label.text = names[k]
                label.x, label.y = float(x[k]) + LABEL_OFFSET, float(y[k]) + LABEL_OFFSET
        self.batch.draw()


class TextPass:
    """The labels (after the 3D pass) and the HUD, status line and help (on top)."""

    def __init__(self):
        self.labels = JointLabels()
        self.hud = Hud()
        self.status = StatusLine()
        self.help = HelpOverlay()
        self.profile = ProfileOverlay()

    def draw_labels(self, overlays: Overlays, groups, skeletons: PerGroup, view_proj: np.ndarray,
                    width: int, height: int) -> None:
        """Joint names (N) of the first group with characters in ``groups``;
        ``skeletons``: the per-group skeleton looks."""
        if not overlays.names:
            return
        group = next((g for g in groups if g.count), None)
        if group is None:
            return
        self.labels.draw(group, skeletons.get(group), view_proj, width, height)

    def draw(self, overlays: Overlays | None, width: int, height: int, hud_text: str, status: str,
             profile: str = "") -> None:
        """HUD (U), profiling overlay (F3, when ``profile``), status line (when
        ``status``), help (H) over a ``width`` x ``height`` framebuffer;
        without ``overlays`` (no camera) only the status."""
        if overlays is not None and overlays.hud and hud_text:
            self.hud.draw(hud_text, height)
        if overlays is not None and overlays.profile and profile:
            self.profile.draw(profile, width, height)
        if status:
            self.status.draw(status, width, height)
        if overlays is not None and overlays.help:
            self.help.draw(width, height)
