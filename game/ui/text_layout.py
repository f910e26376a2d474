"""Where every text block goes, as pure logic (no GL): the HUD, the
inspector panel, the profiling overlay, the status line and the help
overlay get rectangles that never overlap and lie inside the window, above
the timeline; joint-name labels are decluttered around them.

Coordinates are **framebuffer pixels, origin bottom-left, y up** (as
:mod:`game.ui.timeline`).  Text is monospace: a block's size is its
longest line's characters x ``Metrics.char_width`` and its lines x
``Metrics.line_height``, plus ``PAD`` on every side.  Lines too long for
the room are cut with an ellipsis (:func:`ellipsize`); blocks with too many
lines for the room keep their first lines and end with "... +N lines";
a block without room for one line is left out (``Layout.hidden``).

Placement, in the area above the timeline less ``MARGIN``: the HUD at the
top left; the profiling overlay at the bottom right; when the HUD and the
right column (panel, profile) fit side by side, the inspector panel at the
top right and the status line and help below the HUD; otherwise everything
is stacked below the HUD (status, then the profile at the bottom right,
then help, then the panel in the room left).  The status line and the help are centred in their room.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from game.ui.timeline import Rect, TimelineLayout

MARGIN = 10        # pixels between the window's edges (and the timeline) and the blocks
PAD = 6            # pixels between a block's backing edge and its text
GAP = 6            # pixels between two blocks
ELLIPSIS = "\u2026"
LABEL_OFFSET = 4   # pixels right of and above its joint, a name label's corner


@dataclass(frozen=True)
class Metrics:
    """A monospace font's advance per character and line height, pixels."""

    char_width: float
    line_height: float


@dataclass
class Layout:
    """The placed blocks: ``boxes[name]`` (backing rectangles, PAD around
    the text) and ``lines[name]`` (the text, cut to fit); ``hidden``: the
    blocks asked for that had no room."""

    boxes: dict[str, Rect] = field(default_factory=dict)
    lines: dict[str, list[str]] = field(default_factory=dict)
    hidden: list[str] = field(default_factory=list)


def overlaps(a: Rect, b: Rect) -> bool:
    """True when the rectangles share interior (touching edges do not)."""
    return a.x < b.right and b.x < a.right and a.y < b.top and b.y < a.top


def inside(box: Rect, width: float, height: float) -> bool:
    """True when ``box`` lies within a ``width`` x ``height`` window."""
    return box.x >= 0 and box.y >= 0 and box.right <= width and box.top <= height


def ellipsize(text: str, chars: int) -> str:
    """``text`` cut to at most ``chars`` characters, ending with an ellipsis
    when cut; "" for ``chars`` < 1."""
    if len(text) <= chars:
        return text
    return text[:chars - 1] + ELLIPSIS if chars >= 1 else ""


def fit_lines(lines: list[str], chars: int, rows: int) -> list[str]:
    """``lines`` cut to ``chars`` each and to ``rows`` lines, the last
    saying how many were dropped ("... +N lines"); [] for ``rows`` < 1."""
    if rows < 1:
        return []
    if len(lines) > rows:
        dropped = len(lines) - rows + 1
        lines = lines[:rows - 1] + [f"... +{dropped} lines"]
    return [ellipsize(line, chars) for line in lines]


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


def help_columns(rows: list[str], chars: int) -> list[str]:
    """The help's ``rows`` in two columns (first half left) when both fit in
    ``chars`` characters, else in one."""
    half = (len(rows) + 1) // 2
    col = max((len(r) for r in rows), default=0) + 3
    if not rows or 2 * col > chars:
        return list(rows)
    right = rows[half:] + [""]
    return [f"{a:<{col}}{b}".rstrip() for a, b in zip(rows[:half], right)]


def _natural(lines: list[str], m: Metrics) -> tuple[float, float]:
    return max(len(s) for s in lines) * m.char_width + 2 * PAD, len(lines) * m.line_height + 2 * PAD


def _block(lines, m: Metrics, x0, x1, floor, top, align: str, from_bottom: bool = False):
    """A block of ``lines`` in the room [x0, x1] x [floor, top]: (Rect,
    fitted lines) or None without room for one line."""
    width = min(_natural(lines, m)[0], x1 - x0)
    chars = int((width - 2 * PAD) // m.char_width)
    rows = int((top - floor - 2 * PAD) // m.line_height)
    fitted = fit_lines(lines, chars, rows)
    if not fitted or chars < 1:
        return None
    width, height = _natural(fitted, m)
    x = {"left": x0, "right": x1 - width, "center": (x0 + x1 - width) / 2}[align]
    y = floor if from_bottom else top - height
    if align == "center" and not from_bottom:
        y = (floor + top - height) / 2
    return Rect(float(x), float(y), float(width), float(height)), fitted


def layout_text(width: int, height: int, m: Metrics, hud=(), panel=(), profile=(), status=(),
                help_lines=(), status_metrics: Metrics | None = None, floor: float | None = None) -> Layout:
    """The blocks' rectangles in a ``width`` x ``height`` framebuffer.
    Each block is a list of lines (empty: not shown); ``status`` is a
    string, wrapped to its room (:func:`wrap_lines`), in ``status_metrics``
    (default ``m``); ``help_lines``: the help's rows, in two columns when
    they fit (:func:`help_columns`).  ``floor``: the lowest pixel row text may use (default:
    MARGIN above the timeline's top)."""
    out = Layout()
    floor = TimelineLayout(width, height).top + MARGIN if floor is None else float(floor)
    left, right, top = MARGIN, width - MARGIN, height - MARGIN

    def place(name, lines, metrics, x0, x1, low, high, align, from_bottom=False):
        if not lines:
            return None
        if name == "status":
            room = max(x1 - x0 - 2 * PAD, metrics.char_width)
            lines = wrap_lines(lines, room, lambda s: len(s) * metrics.char_width)
        elif name == "help":
            lines = help_columns(list(lines), int((x1 - x0 - 2 * PAD) // metrics.char_width))
        placed = _block(list(lines), metrics, x0, x1, low, high, align, from_bottom)
        if placed is None:
            out.hidden.append(name)
            return None
        out.boxes[name], out.lines[name] = placed
        return placed[0]

    hud_box = place("hud", hud, m, left, right, floor, top, "left")
    below = hud_box.y - GAP if hud_box else top
    right_w = max([_natural(list(b), m)[0] for b in (panel, profile) if b] or [0])
    hud_w = _natural(list(hud), m)[0] if hud else 0
    two_columns = hud_w + GAP + right_w <= right - left
    if two_columns:
        prof = place("profile", profile, m, right - right_w, right, floor, top, "right", from_bottom=True)
        place("panel", panel, m, right - right_w, right, prof.top + GAP if prof else floor, top, "right")
        col_right = right - right_w - GAP if (panel or profile) else right
        s = place("status", status, status_metrics or m, left, col_right, floor, below, "center")
        place("help", help_lines, m, left, col_right, floor, s.y - GAP if s else below, "center")
        return out
    s = place("status", status, status_metrics or m, left, right, floor, below, "left")
    below = s.y - GAP if s else below
    prof = place("profile", profile, m, left, right, floor, below, "right", from_bottom=True)
    low = prof.top + GAP if prof else floor
    h = place("help", help_lines, m, left, right, low, below, "left")
    place("panel", panel, m, left, right, low, h.y - GAP if h else below, "right")
    return out


# --- joint names ----------------------------------------------------------------------------

def declutter(xs, ys, names: list[str], m: Metrics, width: int, height: int, blocked=(),
              first: int = -1) -> tuple[list[tuple[int, Rect]], int]:
    """Joint-name labels that overlap nothing: each name's box starts
    LABEL_OFFSET right of and above its joint (``xs``, ``ys``: pixels);
    candidates are taken with ``first`` (the selected joint's index, -1:
    none) first, then in index order, and a box that leaves the window or
    overlaps a ``blocked`` rectangle (the text blocks) or a label placed
    already is skipped.  NaN positions (behind the camera) are not
    candidates.  Returns ([(index, Rect)], the number of candidates skipped)."""
    order = [first] if 0 <= first < len(names) else []
    order += [k for k in range(len(names)) if k != first]
    boxes = np.array([(b.x, b.y, b.right, b.top) for b in blocked], np.float64).reshape(-1, 4)
    taken = np.zeros((len(order) + len(boxes), 4))
    taken[:len(boxes)] = boxes
    count, placed, skipped = len(boxes), [], 0
    for k in order:
        if not (np.isfinite(xs[k]) and np.isfinite(ys[k])):
            continue
        x, y = float(xs[k]) + LABEL_OFFSET, float(ys[k]) + LABEL_OFFSET
        r = (x, y, x + len(names[k]) * m.char_width, y + m.line_height)
        t = taken[:count]
        hit = ((t[:, 0] < r[2]) & (r[0] < t[:, 2]) & (t[:, 1] < r[3]) & (r[1] < t[:, 3])).any()
        if hit or r[0] < 0 or r[1] < 0 or r[2] > width or r[3] > height:
            skipped += 1
            continue
        taken[count] = r
        count += 1
        placed.append((k, Rect(r[0], r[1], r[2] - r[0], r[3] - r[1])))
    return placed, skipped
