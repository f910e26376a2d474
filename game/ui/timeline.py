"""The timeline bar at the bottom of the window, as pure logic (no GL).

Coordinates are **framebuffer pixels, origin bottom-left, y up** (the
renderer's ``width`` x ``height`` and ``InputState``'s mouse positions);
times are **seconds** of the clip, over [0, duration].

Layout, from the bottom of the window::

    +--------------------------------------------------------------+
    | ...3D view...                                                 |
    | +-clip list (when open, rows of 20 px, growing upwards)--+    |
    | [clip name........]     frame 123 of 0-2751  1.025 s ..     |  <- label strip, 20 px
    | |  ..||.|||...|.. error strip (A/B comparison only)  ...|    |  <- 16 px, when shown
    | |<-8->|=======================|playhead|=============|<-8->|  |  <- bar, 40 px
    +--------------------------------------------------------------+
      10 px margin left, right and below

The time axis runs from ``axis_left`` (0 s) to ``axis_right`` (duration),
8 px inside the bar so the playhead at either end stays inside it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from game.core import topology
from game.core.model import KINDS, Clip, Model, Skeleton
from game.ui import bindings, hud

MARGIN = 10          # pixels around the bar (left, right, below)
BAR_HEIGHT = 40      # pixels
AXIS_INSET = 8       # pixels between the bar's ends and the time axis
LABEL_HEIGHT = 20    # pixels of the strip above the bar (clip name, frame)
LABEL_GAP = 2        # pixels between the bar and the strip
ERROR_STRIP_HEIGHT = 16   # pixels of the A/B comparison's error strip, between the bar and the labels
NAME_WIDTH = 280     # pixels of the clip-name button at most (half the bar at most)
ROW_HEIGHT = 20      # pixels per clip-list row
LIST_WIDTH = 420     # pixels of the clip list at most
LIST_SHARE = 0.5     # the clip list reaches at most this far up the window (fraction of its height)
LIST_MIN_ROWS = 8    # ... or this many rows, where the window has room for them


@dataclass(frozen=True)
class Rect:
    """An axis-aligned rectangle in pixels: left ``x``, bottom ``y``."""

    x: float
    y: float
    width: float
    height: float

    @property
    def right(self) -> float:
        return self.x + self.width

    @property
    def top(self) -> float:
        return self.y + self.height

    def contains(self, px: float, py: float) -> bool:
        """Left and bottom edges inside, right and top edges outside."""
        return self.x <= px < self.right and self.y <= py < self.top


class TimelineLayout:
    """Where the timeline's parts are in a ``width`` x ``height`` pixel
    framebuffer.  Windows narrower than the margins keep a bar 1 pixel wide.
    ``error_strip``: the comparison's strip above the bar (its time axis is
    the bar's), a Rect when ``strip`` is asked for, else None."""

    def __init__(self, width: int, height: int, strip: bool = False):
        self.width, self.height = int(width), int(height)
        self.bar = Rect(MARGIN, MARGIN, max(self.width - 2 * MARGIN, 1), BAR_HEIGHT)
        self.error_strip = Rect(self.bar.x, self.bar.top + LABEL_GAP, self.bar.width,
                                ERROR_STRIP_HEIGHT) if strip else None
        strip_y = (self.error_strip or self.bar).top + LABEL_GAP
        name_width = min(NAME_WIDTH, self.bar.width / 2)
        self.clip_name = Rect(self.bar.x, strip_y, name_width, LABEL_HEIGHT)
        self.frame_label = Rect(self.clip_name.right, strip_y, self.bar.right - self.clip_name.right,
                                LABEL_HEIGHT)
        self.axis_left = self.bar.x + AXIS_INSET
        self.axis_right = max(self.bar.right - AXIS_INSET, self.axis_left + 1)

    @property
    def top(self) -> float:
        """The highest pixel row the timeline uses (the label strip's top)."""
        return self.clip_name.top

    def x_of(self, seconds, duration: float):
        """Pixel x of ``seconds`` (a number or an array), clamped to
        [0, duration]; a clip of zero (or invalid) duration maps to ``axis_left``."""
        seconds = np.asarray(seconds, np.float64)
        if not duration > 0:
            x = np.full(seconds.shape, float(self.axis_left))
        else:
            u = np.clip(seconds / duration, 0.0, 1.0)
            x = self.axis_left + u * (self.axis_right - self.axis_left)
        return float(x) if x.ndim == 0 else x

    def seconds_at(self, x: float, duration: float) -> float:
        """The time under pixel ``x``, clamped to [0, duration]; 0 for a
        clip of zero (or invalid) duration."""
        if not duration > 0:
            return 0.0
        u = (x - self.axis_left) / (self.axis_right - self.axis_left)
        return float(min(max(u, 0.0), 1.0) * duration)

    def hit(self, x: float, y: float) -> str | None:
        """What a mouse press at (x, y) is on: ``"bar"`` (the error strip too),
        ``"clip_name"`` or None."""
        if self.bar.contains(x, y) or (self.error_strip is not None and self.error_strip.contains(x, y)):
            return "bar"
        if self.clip_name.contains(x, y):
            return "clip_name"
        return None

    def pixels(self, seconds: np.ndarray, duration: float) -> np.ndarray:
        """Sorted unique pixel columns (int, ``floor(x_of)``) of ``seconds``:
        at most one per pixel however many times fall into it."""
        seconds = np.asarray(seconds, np.float64)
        if len(seconds) == 0:
            return np.zeros(0, np.int64)
        return np.unique(np.floor(self.x_of(seconds, duration)).astype(np.int64))


def frame_label(seconds: float, duration: float, frame_seconds: float) -> str:
    """``"frame 123 of 0-2751   1.025 / 22.925 s"``: the frame shown at
    ``seconds`` and the clip's frame range, as the HUD writes them
    (:func:`game.ui.hud.frame_text`; the library's ``frame_seconds[clip]``),
    then the times in seconds."""
    return f"{hud.frame_text(seconds, duration, frame_seconds)}   {seconds:.3f} / {duration:.3f} s"


# --- key ticks and flip marks -------------------------------------------------------------

def key_times(clip: Clip | None, joints) -> np.ndarray:
    """Sorted unique seconds of every key of the translation, rotation and
    scale tracks of ``joints`` (an index or indices) in ``clip``; empty for
    None (the rest pose) or joints without tracks."""
    if clip is None:
        return np.zeros(0)
    found = []
    for kind in KINDS:
        tracks = clip.tracks(kind)
        for joint in np.atleast_1d(joints):
            track = tracks.track(int(joint))
            if track is not None:
                found.append(track.times)
    return np.unique(np.concatenate(found)) if found else np.zeros(0)


def joint_ticks(layout: TimelineLayout, clip: Clip | None, skeleton: Skeleton, joint: int) -> np.ndarray:
    """Pixel columns of the key ticks of ``joint`` (with its folded helper
    joints) in ``clip``: sorted, unique, at most one per pixel."""
    if clip is None:
        return np.zeros(0, np.int64)
    return layout.pixels(key_times(clip, topology.folded_joints(skeleton.parents, skeleton.hidden, joint)),
                         clip.duration)


def flip_pixels(layout: TimelineLayout, table, duration: float, joints=None) -> dict[str, np.ndarray]:
    """Pixel columns of the flips of a :class:`game.analysis.diagnostics.FlipTable`
    per kind (``"sign"``, ``"jump"``): of ``joints`` (index or indices), or
    of every joint when None; sorted, unique, at most one per pixel."""
    if joints is not None:
        table = table.of_joints(joints)
    return {kind: layout.pixels(table.times[table.kinds == kind], duration) for kind in ("sign", "jump")}


# --- clip list ----------------------------------------------------------------------------

@dataclass(frozen=True)
class ClipRow:
    """One row of the clip list: clip ``index``, name, seconds, keys of all kinds."""

    index: int
    name: str
    duration: float
    keys: int

    def text(self) -> str:
        return f"[{self.index}] {self.name}  {self.duration:.2f} s  {self.keys} keys"


def clip_rows(model: Model) -> list[ClipRow]:
    """The clip list's rows, in clip order (no row for the rest pose)."""
    return [ClipRow(i, clip.name, float(clip.duration), sum(len(clip.tracks(k).times) for k in KINDS))
            for i, clip in enumerate(model.clips)]


class ClipListLayout:
    """The open clip list: up to ``rows`` rows of ROW_HEIGHT pixels stacked
    upwards from just above the timeline's label strip: as many as fit below
    the middle of the window, or LIST_MIN_ROWS where the window has room for
    them (at least one; the list scrolls), so the HUD and panels above keep
    their room (the text layout starts above the open list).  Row slot 0 is
    the top row."""

    def __init__(self, timeline: TimelineLayout, rows: int):
        below_top = max(int((timeline.height - timeline.top - MARGIN) // ROW_HEIGHT), 1)
        below_middle = int((timeline.height * LIST_SHARE - timeline.top - LABEL_GAP) // ROW_HEIGHT)
        room = min(max(below_middle, LIST_MIN_ROWS), below_top)
        self.visible = max(min(int(rows), room), 0)
        width = min(LIST_WIDTH, timeline.bar.width)
        self.panel = Rect(timeline.bar.x, timeline.top + LABEL_GAP, width, self.visible * ROW_HEIGHT)

    def row_rect(self, slot: int) -> Rect:
        """The rectangle of visible row ``slot`` (0 = top)."""
        return Rect(self.panel.x, self.panel.top - (slot + 1) * ROW_HEIGHT, self.panel.width, ROW_HEIGHT)

    def slot_at(self, x: float, y: float) -> int | None:
        """The visible row slot under (x, y), or None outside the list."""
        if not self.panel.contains(x, y):
            return None
        return self.visible - 1 - int((y - self.panel.y) // ROW_HEIGHT)   # as row_rect(slot).contains

    def row_at(self, x: float, y: float, first: int = 0) -> int | None:
        """The clip index under (x, y) when the list shows rows from ``first``."""
        slot = self.slot_at(x, y)
        return None if slot is None else first + slot


class ClipListState:
    """Whether the clip list is open, the highlighted row and the first row shown.

    Keys while open (the ``list.*`` bindings of game/ui/bindings.py: Up /
    Down, PageUp / PageDown, Home / End, Enter, Esc): ``list.up`` /
    ``list.down`` move the highlight by one, ``list.page_up`` /
    ``list.page_down`` by a page, ``list.first`` / ``list.last`` to the
    first / last clip (all clamped, no wrap); ``list.pick`` picks the
    highlighted clip and closes; ``list.close`` closes.  The highlight is
    kept on screen by scrolling ``first``.
    """

    ACTIONS = bindings.actions_by_key(("list.up", "list.down", "list.page_up", "list.page_down",
                                       "list.first", "list.last", "list.pick", "list.close"))

    def __init__(self, count: int):
        self.count = int(count)
        self.is_open = False
        self.highlight = 0
        self.first = 0

    def open(self, current: int, visible: int) -> None:
        """Open with the playing clip ``current`` highlighted (clamped)."""
        if self.count:
            self.is_open = True
            self.highlight = min(max(int(current), 0), self.count - 1)
            self._scroll(visible)

    def close(self) -> None:
        self.is_open = False

    def toggle(self, current: int, visible: int) -> None:
        if self.is_open:
            self.close()
        else:
            self.open(current, visible)

    def move(self, delta: int, visible: int) -> None:
        """Highlight ``delta`` rows down (negative: up), clamped to the clips."""
        self.highlight = min(max(self.highlight + int(delta), 0), max(self.count - 1, 0))
        self._scroll(visible)

    def _scroll(self, visible: int) -> None:
        visible = max(int(visible), 1)
        if self.highlight < self.first:
            self.first = self.highlight
        elif self.highlight >= self.first + visible:
            self.first = self.highlight - visible + 1
        self.first = min(max(self.first, 0), max(self.count - visible, 0))

    def key(self, name: str, visible: int) -> tuple[bool, int | None]:
        """Apply a key: (consumed, picked clip index or None).  Nothing is
        consumed while closed, nor keys other than those of :attr:`ACTIONS`."""
        action = self.ACTIONS.get(name)
        if not self.is_open or action is None:
            return False, None
        page = max(int(visible), 1)
        steps = {"list.up": -1, "list.down": 1, "list.page_up": -page, "list.page_down": page,
                 "list.first": -self.count, "list.last": self.count}
        if action in steps:
            self.move(steps[action], visible)
            return True, None
        self.close()
        return True, (self.highlight if action == "list.pick" else None)

    def click(self, layout: ClipListLayout, x: float, y: float) -> int | None:
        """A click while open: on a row, pick that clip (and close); anywhere
        else, close.  Returns the picked clip index or None."""
        if not self.is_open:
            return None
        row = layout.row_at(x, y, self.first)
        self.close()
        if row is None or row >= self.count:
            return None
        self.highlight = row
        return row


# --- scrubbing ----------------------------------------------------------------------------

class Scrub:
    """Dragging the playhead: press on the bar starts, drag moves, release stops.

    Each method returns the time (seconds) the caller should show, or None
    when there is nothing to do.  On a press that returns a time the caller
    pauses playback (``was_playing`` remembers whether it was playing, so it
    may resume on release) and sets the time; a click (press and release
    without a drag) is a jump to the clicked time.  While scrubbing, the
    pointer may leave the bar: x still sets the time, clamped to the clip.
    """

    def __init__(self):
        self.active = False
        self.was_playing = False

    def press(self, layout: TimelineLayout, x: float, y: float, duration: float,
              playing: bool = False) -> float | None:
        """A left press at (x, y): on the bar, start scrubbing."""
        if layout.hit(x, y) != "bar":
            return None
        self.active, self.was_playing = True, bool(playing)
        return layout.seconds_at(x, duration)

    def drag(self, layout: TimelineLayout, x: float, duration: float) -> float | None:
        """The pointer moved to x with the button held."""
        return layout.seconds_at(x, duration) if self.active else None

    def release(self, layout: TimelineLayout, x: float, duration: float) -> float | None:
        """The button went up at x: the final time; scrubbing stops."""
        if not self.active:
            return None
        self.active = False
        return layout.seconds_at(x, duration)

    def cancel(self) -> None:
        """Stop without a final time (focus lost, model replaced)."""
        self.active = False

