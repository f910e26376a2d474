"""The curve view: a panel above the timeline plotting the selected joint's
channels over the clip, as pure logic (no GL): its state, its input, and
the geometry the renderer draws, cached.

Coordinates are **framebuffer pixels, origin bottom-left, y up** (as
:mod:`game.ui.timeline`); times are **seconds** of the clip; values are
the channels' units (:mod:`game.analysis.curves`: degrees, the model's
units, deg/s, weights).

Layout, from the timeline up::

    +-----------------------------------------------------------------+  <- top edge: drag to resize
    | 90 -|                                              LeftArm  ---  |
    |     |     ____/\\____        x                      Head     ---  |  <- legend, top right
    |  0 -|____/   |      \\_____/  y     (plot: curves, key ticks at  |
    |-90 -|       playhead         z      the bottom, flip marks)      |
    +-----------------------------------------------------------------+
    [clip name........]     frame 123 of 0-2751  1.025 s ..             <- the timeline's label strip
    |=================================|playhead|=======================|  <- the timeline's bar

The panel spans the timeline bar's width, :data:`GAP` pixels above its
label strip; its height is ``height_share`` of the window (between
:data:`MIN_SHARE` and :data:`MAX_SHARE`, at least :data:`MIN_HEIGHT`
pixels, never above the window).  The plot leaves :data:`LABEL_WIDTH`
pixels on the left for the y-axis labels and :data:`PAD` pixels elsewhere.

Modes (:data:`MODES`, cycled in that order, skipping what the model lacks:
the joint modes need joints, "weights" needs morph targets):

* ``euler``: local rotation (relative to the visible parent) as Euler
  'XYZ' degrees, continuous (:func:`game.analysis.curves.continuous_euler`);
* ``quaternion``: its w, x, y, z with the sign made continuous
  (:meth:`CurveView.toggle_rotation` switches these two);
* ``translation``: x, y, z;  ``speed``: angular speed, deg/s;
* ``weights``: the morph target weights of the meshes the shown joints
  deform (every morphed mesh for a model without joints).

Mouse (buttons named as :mod:`components.view.input_state` records them):
LEFT on the top edge (within :data:`EDGE_GRAB` pixels) resizes; LEFT on the
plot scrubs like the timeline (press pauses and jumps, drag follows,
release ends; x outside the plot clamps to the window's ends); MIDDLE or
RIGHT drags pan the time window; the wheel over the panel zooms time around
the time under the pointer (:data:`ZOOM_STEP` per notch, away / up zooms
in), clamped to [0, duration] and at least :data:`MIN_SPAN` seconds.
:meth:`CurveView.reset_window` shows the whole clip again (so does a
change of clip).

Several joints can be **pinned** (at most ``len(PALETTE)``): each keeps a
palette colour from pinning to unpinning (the first one free); the
selected joint, unless pinned, is drawn in :data:`SELECTED_COLOUR`.  The
shown joints are the selected one first, then the other pins in pin
order; the legend lists them in that order.  With one joint shown the
curves are coloured per component (:data:`COMPONENT_COLOURS`) and the
legend adds those; with several, every curve takes its joint's colour,
darker per component (:data:`SHADES`), and ends at its label.

Per frame the renderer calls :meth:`CurveView.layout` (None while hidden)
and :meth:`CurveView.frame`, which returns the cached
:class:`CurveGeometry` (rebuilt only when the model data, clip, mode,
shown joints and colours, time window or plot rectangle change;
:attr:`CurveView.builds` counts the rebuilds) and the playhead's x.
"""
from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from game.analysis import curves, diagnostics
from game.anim.clip_library import ClipLibrary
from game.core.model import Model
from game.ui import inspector
from game.ui.timeline import Rect, TimelineLayout

MODES = ("euler", "quaternion", "translation", "speed", "weights")
JOINT_MODES = MODES[:4]
ROTATION_MODES = ("euler", "quaternion", "speed")   # the modes showing flip marks

GAP = 2              # pixels between the timeline's label strip and the panel
PAD = 6              # pixels inside the panel around the plot (not on the left)
LABEL_WIDTH = 64     # pixels of the y-axis labels' column, left of the plot
EDGE_GRAB = 4        # pixels either side of the panel's top edge that grab it
MIN_HEIGHT = 60      # pixels of the panel at least (when the window has them)
HEIGHT_SHARE = 0.3   # the panel's height at start, a fraction of the window's
MIN_SHARE, MAX_SHARE = 0.1, 0.7
MIN_SPAN = 0.05      # seconds: the narrowest time window (the clip's duration if shorter)
ZOOM_STEP = 1.25     # the window narrows by this factor per wheel notch
Y_PADDING = 0.08     # of the value range, added above and below it
MIN_Y_SPAN = {"euler": 2.0, "quaternion": 0.02, "translation": 1e-3, "speed": 10.0, "weights": 0.1}
LABEL_SPACING = 28   # pixels between y-axis labels at least
LEGEND_ROW = 16      # pixels per legend row (rows go down from the plot's top right)
PAN_BUTTONS = ("MIDDLE", "RIGHT")
CHANNEL_CACHE = 32   # channels (clip, joint) kept per model

# Okabe-Ito's colour-blind-safe colours (RGB, 0..1), then a grey
PALETTE = ((0.90, 0.62, 0.00), (0.34, 0.71, 0.91), (0.00, 0.62, 0.45), (0.94, 0.89, 0.26),
           (0.00, 0.45, 0.70), (0.84, 0.37, 0.00), (0.80, 0.47, 0.65), (0.60, 0.60, 0.60))
SELECTED_COLOUR = (0.95, 0.95, 0.95)
COMPONENT_COLOURS = {"x": (0.93, 0.33, 0.33), "y": (0.38, 0.82, 0.38), "z": (0.38, 0.58, 0.98),
                     "w": (0.85, 0.85, 0.85), "speed": (0.95, 0.95, 0.95)}
SHADES = (1.0, 0.78, 0.58, 0.42)      # per component, with several joints


# --- geometry --------------------------------------------------------------------------------

@dataclass(frozen=True)
class Series:
    """What one owner (a joint, or a morph slot) contributes to the plot:
    ``times`` (m,) seconds, ``values`` (m, c), a label and a colour per
    component, ``key_times`` for its ticks, ``marks`` per flip kind the
    indices into ``times`` of its flips."""

    key: int
    name: str
    colour: tuple
    times: np.ndarray
    values: np.ndarray
    labels: tuple
    colours: tuple
    key_times: np.ndarray
    marks: dict


@dataclass(frozen=True)
class Curve:
    """One polyline: ``points`` (k, 2) float32 pixels, left to right."""

    key: int
    name: str
    component: str
    colour: tuple
    points: np.ndarray


@dataclass(frozen=True)
class Ticks:
    """Key ticks of one owner: sorted unique pixel columns (int)."""

    key: int
    colour: tuple
    columns: np.ndarray


@dataclass(frozen=True)
class Marks:
    """Flip marks of one kind ("sign", "jump"): sorted unique pixel columns
    and (k, 2) float32 points on every rotation curve at those flips."""

    kind: str
    columns: np.ndarray
    points: np.ndarray


@dataclass(frozen=True)
class AxisLabel:
    """A y-axis label: pixel row ``y``, the ``value`` and its ``text``."""

    y: float
    value: float
    text: str


@dataclass(frozen=True)
class LegendEntry:
    """One legend row: the joint (or slot) name, or a component, in its colour."""

    label: str
    colour: tuple
    key: int
    component: str | None = None


@dataclass
class CurveGeometry:
    """Everything the renderer draws in the plot, in pixels (see the
    module docstring); ``legend_anchor`` is the top-right corner the legend
    rows hang from (:data:`LEGEND_ROW` pixels each, right-aligned)."""

    plot: Rect
    mode: str
    window: tuple
    y_range: tuple
    curves: list
    ticks: list
    marks: dict
    labels: list
    legend: list
    legend_anchor: tuple


@dataclass(frozen=True)
class CurveFrame:
    """One frame of the view: the (cached) geometry and the playhead's pixel
    x (None when the time is outside the window)."""

    geometry: CurveGeometry
    playhead_x: float | None


def decimate(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Sorted indices of the points of a polyline worth drawing (``x``
    pixels, non-decreasing; ``y`` finite): per pixel column (``floor(x)``)
    its lowest and its highest point (the first of equals), in time order,
    so at most two per column and every spike kept; when no column holds
    more than two points, all of them."""
    return decimate_columns(x, np.asarray(y, np.float64)[:, None])[0]


def decimate_columns(x: np.ndarray, values: np.ndarray) -> list[np.ndarray]:
    """:func:`decimate` of every column of ``values`` (n, c) over the same
    ``x`` (n,): one index array per column.  The columns' points are laid
    out in a (c, columns, most per column) grid padded with -+inf, whose
    argmin / argmax are the extremes; a grid much larger than the points
    (a few very crowded columns) finds them by equality with the
    per-column extremes instead."""
    count, width = len(x), values.shape[1]
    column = np.floor(x).astype(np.int64)
    starts = np.flatnonzero(np.concatenate([[True], column[1:] != column[:-1]])) if count else column
    sizes = np.diff(np.append(starts, count))
    if count <= 2 or sizes.max() <= 2:
        return [np.arange(count)] * width
    segment = np.repeat(np.arange(len(starts)), sizes)
    rows = np.ascontiguousarray(values.T)
    most = int(sizes.max())
    if len(starts) * most <= 4 * count:
        within = np.arange(count) - starts[segment]
        grid = np.full((width, len(starts), most), np.inf)
        grid[:, segment, within] = rows
        low = grid.argmin(axis=2)
        grid[np.isinf(grid)] = -np.inf
        firsts = (starts + low, starts + grid.argmax(axis=2))
    else:
        firsts = ([], [])
        for c in range(width):
            for found, extreme in zip(firsts, (np.minimum.reduceat(rows[c], starts),
                                               np.maximum.reduceat(rows[c], starts))):
                hits = np.flatnonzero(rows[c] == extreme[segment])      # every segment has one
                found.append(hits[np.searchsorted(hits, starts)])
        firsts = (np.array(firsts[0]), np.array(firsts[1]))
    pairs = np.stack([np.minimum(*firsts), np.maximum(*firsts)], -1).reshape(width, -1)
    keep = np.concatenate([np.ones((width, 1), bool), pairs[:, 1:] != pairs[:, :-1]], axis=1)
    return [pairs[c][keep[c]] for c in range(width)]


def distinct(sorted_values: np.ndarray) -> np.ndarray:
    """The distinct values of a sorted array (``np.unique`` without its hashing)."""
    if len(sorted_values) < 2:
        return sorted_values
    return sorted_values[np.concatenate([[True], sorted_values[1:] != sorted_values[:-1]])]


def nice_step(span: float, count: int) -> float:
    """The round step (1, 2 or 5 times a power of ten) that splits ``span``
    into at most ``count`` intervals."""
    raw = span / max(int(count), 1)
    power = 10.0 ** np.floor(np.log10(raw))
    for factor in (1.0, 2.0, 5.0, 10.0):
        if factor * power >= raw * (1 - 1e-9):
            return float(factor * power)
    return float(10.0 * power)


def axis_labels(low: float, high: float, plot: Rect) -> list[AxisLabel]:
    """Labels at multiples of a round step inside [low, high], at least
    :data:`LABEL_SPACING` pixels apart (two at least)."""
    if not high > low:
        return []
    count = max(int(plot.height // LABEL_SPACING), 2)
    step = nice_step(high - low, count)
    values = np.arange(np.ceil(low / step - 1e-9), np.floor(high / step + 1e-9) + 1) * step
    decimals = max(0, int(-np.floor(np.log10(step) + 1e-9)))
    out = []
    for value in values:
        value = float(round(value, decimals)) + 0.0           # no "-0"
        out.append(AxisLabel(float(plot.y + (value - low) / (high - low) * plot.height), value,
                             f"{value:.{decimals}f}"))
    return out


def windowed(series: Series, window: tuple) -> tuple[np.ndarray, np.ndarray]:
    """(times (k,), values (k, c)) of ``series`` over ``window`` (t0, t1):
    its samples inside, with the values at t0 and t1 (linear between
    samples, the end samples held beyond them) added at the ends; a window
    of no span gives its first sample twice."""
    t0, t1 = window
    times, values = series.times, series.values
    if not t1 > t0:
        return np.array([t0, t0]), values[[0, 0]]
    a, b = np.searchsorted(times, t0, "left"), np.searchsorted(times, t1, "right")
    edges = np.array([[np.interp(t, times, values[:, c]) for c in range(values.shape[1])] for t in (t0, t1)])
    return np.concatenate([[t0], times[a:b], [t1]]), np.concatenate([edges[:1], values[a:b], edges[1:]])


def value_range(parts: list[np.ndarray], mode: str) -> tuple[float, float]:
    """(low, high) over the windowed values ``parts`` (:func:`windowed`),
    padded by :data:`Y_PADDING`; a flat range is widened to
    :data:`MIN_Y_SPAN` of the mode (or 10 % of its value); (-1, 1) without values."""
    parts = [p for p in parts if p.size]
    if not parts:
        return -1.0, 1.0
    low, high = float(min(p.min() for p in parts)), float(max(p.max() for p in parts))
    least = max(MIN_Y_SPAN.get(mode, 1e-3), abs(low + high) / 2 * 0.1)
    if high - low < least:
        middle = (low + high) / 2
        low, high = middle - least / 2, middle + least / 2
    pad = (high - low) * Y_PADDING
    return low - pad, high + pad


def build_geometry(plot: Rect, series: list[Series], window: tuple, mode: str,
                   legend: list[LegendEntry]) -> CurveGeometry:
    """The plot's :class:`CurveGeometry` for ``series`` over ``window``
    (t0, t1) seconds: curves clipped to the window (:func:`windowed`) and
    decimated (:func:`decimate`), key ticks and flip marks inside the
    window, y labels; one y range for all (:func:`value_range`).  A window
    of no span (the rest pose) draws each value as a flat line across the plot."""
    t0, t1 = (float(window[0]), float(window[1]))
    series = [s for s in series if len(s.times)]          # (the speed of a single sample: none)
    clipped = [windowed(s, (t0, t1)) for s in series]
    low, high = value_range([values for _, values in clipped], mode)
    span = t1 - t0
    scale_x = plot.width / span if span > 0 else 0.0
    scale_y = plot.height / (high - low)

    def px(t):
        return plot.x + (np.asarray(t, np.float64) - t0) * scale_x

    def py(v):
        return plot.y + (np.asarray(v, np.float64) - low) * scale_y

    out_curves, ticks = [], []
    mark_columns, mark_points = {k: [] for k in diagnostics.KINDS}, {k: [] for k in diagnostics.KINDS}
    for s, (times, values) in zip(series, clipped):
        x = px(times) if span > 0 else np.array([plot.x, plot.right])
        y = py(values)
        for c, keep in enumerate(decimate_columns(x - plot.x, y)):
            out_curves.append(Curve(s.key, s.name, s.labels[c], s.colours[c],
                                    np.stack([x[keep], y[keep, c]], -1).astype(np.float32)))
        keys = s.key_times[(s.key_times >= t0) & (s.key_times <= t1)]
        ticks.append(Ticks(s.key, s.colour, distinct(np.floor(px(keys)).astype(np.int64))))
        for kind, indices in s.marks.items():
            indices = indices[(s.times[indices] >= t0) & (s.times[indices] <= t1)]
            if len(indices):
                mark_x = px(s.times[indices]) if span > 0 else np.full(len(indices), float(plot.x))
                mark_columns[kind].append(np.floor(mark_x).astype(np.int64))
                mark_points[kind].append(np.stack([np.tile(mark_x, s.values.shape[1]),
                                                   py(s.values[indices].T).ravel()], -1))
    marks = {kind: Marks(kind, distinct(np.sort(np.concatenate(mark_columns[kind]))) if mark_columns[kind]
                         else np.zeros(0, np.int64),
                         np.concatenate(mark_points[kind]).astype(np.float32) if mark_points[kind]
                         else np.zeros((0, 2), np.float32)) for kind in diagnostics.KINDS}
    return CurveGeometry(plot, mode, (t0, t1), (low, high), out_curves, ticks, marks,
                         axis_labels(low, high, plot), legend, (plot.right - PAD, plot.top - PAD))


# --- layout ------------------------------------------------------------------------------------

class CurveLayout:
    """Where the panel and its plot are, ``panel_height`` pixels tall above
    a :class:`TimelineLayout` (see the module docstring)."""

    def __init__(self, timeline: TimelineLayout, panel_height: float):
        self.timeline = timeline
        self.panel = Rect(timeline.bar.x, timeline.top + GAP, timeline.bar.width, float(panel_height))
        self.plot = Rect(self.panel.x + LABEL_WIDTH, self.panel.y + PAD,
                         max(self.panel.width - LABEL_WIDTH - PAD, 1.0), max(self.panel.height - 2 * PAD, 1.0))

    @property
    def top(self) -> float:
        """The highest pixel row the panel uses."""
        return self.panel.top

    def hit(self, x: float, y: float) -> str | None:
        """What a press at (x, y) is on: ``"edge"`` (the top edge, for
        resizing), ``"plot"``, ``"panel"`` (the labels' column, the padding) or None."""
        if self.panel.x <= x < self.panel.right and abs(y - self.panel.top) <= EDGE_GRAB:
            return "edge"
        if self.plot.contains(x, y):
            return "plot"
        if self.panel.contains(x, y):
            return "panel"
        return None

    def x_of(self, seconds, window):
        """Pixel x of ``seconds`` (number or array) in ``window`` (t0, t1), not
        clamped; a window of no span maps everything to the plot's left."""
        t0, t1 = window
        seconds = np.asarray(seconds, np.float64)
        x = self.plot.x + ((seconds - t0) / (t1 - t0) * self.plot.width if t1 > t0 else 0.0 * seconds)
        return float(x) if np.ndim(x) == 0 else x

    def seconds_at(self, x: float, window) -> float:
        """The time under pixel ``x``, clamped to ``window``."""
        t0, t1 = window
        if not t1 > t0:
            return float(t0)
        u = min(max((x - self.plot.x) / self.plot.width, 0.0), 1.0)
        return float(t0 + u * (t1 - t0))


# --- per-model data ---------------------------------------------------------------------------

class CurveData:
    """The curve view's data of one model, built on demand and kept:
    :class:`game.analysis.curves.Channels` per (clip, joint) (the last
    :data:`CHANNEL_CACHE`; :attr:`channel_builds` counts them) and weight
    curves per (clip, slots).  ``flips``: the model's FlipTable per clip
    when the caller has them (``ModelUi.flips``), else made per clip on
    first use."""

    def __init__(self, model: Model, library: ClipLibrary | None = None, flips: list | None = None):
        self.model = model
        self.library = library if library is not None else ClipLibrary.for_model(model)
        self.flips = list(flips) if flips is not None else [None] * len(model.clips)
        self.channel_builds = 0
        self._channels: OrderedDict = OrderedDict()
        self._weights: OrderedDict = OrderedDict()

    def duration(self, clip: int) -> float:
        """Seconds of clip ``clip`` (0 for the rest pose)."""
        clip = clip if 0 <= clip < len(self.model.clips) else self.library.clip_count
        return float(self.library.durations[clip])

    def flip_table(self, clip: int):
        if not 0 <= clip < len(self.model.clips):
            return None
        if self.flips[clip] is None:
            self.flips[clip] = diagnostics.rotation_flips(self.model.clips[clip])
        return self.flips[clip]

    def channels(self, clip: int, joint: int) -> curves.Channels:
        key = (int(clip), int(joint))
        if key in self._channels:
            self._channels.move_to_end(key)
            return self._channels[key]
        found = curves.Channels.build(self.model, clip, joint, self.library, self.flip_table(clip))
        self.channel_builds += 1
        return _remember(self._channels, key, found)

    def slots_for(self, joints) -> np.ndarray:
        """Sorted morph slots of the meshes any of ``joints`` deforms
        (:func:`game.ui.inspector.morphed_meshes`); every morphed mesh's
        when ``joints`` holds none (a model without joints)."""
        joints = [int(j) for j in joints if j >= 0] or [-1]
        bases = self.model.morph_bases()
        meshes = sorted({m for j in joints for m in inspector.morphed_meshes(self.model, j)})
        slots = [np.arange(bases[m], bases[m + 1]) for m in meshes]
        return np.concatenate(slots).astype(np.int64) if slots else np.zeros(0, np.int64)

    def weights(self, clip: int, slots) -> curves.WeightCurves:
        key = (int(clip), tuple(int(s) for s in slots))
        if key in self._weights:
            self._weights.move_to_end(key)
            return self._weights[key]
        return _remember(self._weights, key, curves.weight_curves(self.model, clip, key[1], self.library))


def _remember(cache: OrderedDict, key, value):
    cache[key] = value
    while len(cache) > CHANNEL_CACHE:
        cache.popitem(last=False)
    return value


# --- the view's state ----------------------------------------------------------------------------

@dataclass(frozen=True)
class Press:
    """A press the view took: ``seconds`` is the time to jump to (a scrub
    started: pause playback and go there), None for a resize or a pan."""

    seconds: float | None


class CurveView:
    """Shown or not, mode, height, time window, pins, the drag in progress
    and the cached geometry (see the module docstring)."""

    def __init__(self):
        self.shown = False
        self.mode = MODES[0]
        self.height_share = HEIGHT_SHARE
        self.pins: dict[int, int] = {}          # joint -> palette index, in pin order
        self.dragging: str | None = None        # "scrub" | "pan" | "resize" | None
        self.was_playing = False
        self.builds = 0                         # geometry rebuilds so far
        self._window: tuple | None = None       # (t0, t1) seconds, None: the whole clip
        self._window_clip = None
        self._last_x = 0.0
        self._key = None
        self._geometry: CurveGeometry | None = None

    def install(self, model: Model | None) -> None:
        """A new model: no pins (they were its joints), no drag, the whole
        clip, and a mode it has data for (the first of :meth:`modes` when
        the current one is not)."""
        self.clear_pins()
        self.cancel()
        self._window, self._window_clip = None, None
        available = self.modes(model)
        if available and self.mode not in available:
            self.mode = available[0]

    # --- shown, mode, height
    def toggle(self) -> None:
        self.shown = not self.shown
        if not self.shown:
            self.cancel()

    @staticmethod
    def modes(model: Model | None) -> tuple[str, ...]:
        """The modes ``model`` has data for, in :data:`MODES` order."""
        if model is None:
            return MODES
        found = JOINT_MODES if model.skeleton.count else ()
        return found + (("weights",) if model.morph_count else ())

    def cycle_mode(self, model: Model | None = None) -> str:
        """The next mode of :meth:`modes` (wrapping); the new mode."""
        available = self.modes(model) or MODES
        at = available.index(self.mode) if self.mode in available else -1
        self.mode = available[(at + 1) % len(available)]
        return self.mode

    def toggle_rotation(self) -> str:
        """Euler angles <-> quaternion components (from another mode: Euler)."""
        self.mode = "quaternion" if self.mode == "euler" else "euler"
        return self.mode

    def set_mode(self, mode: str) -> None:
        if mode not in MODES:
            raise ValueError(f"unknown curve view mode {mode!r}: use one of {', '.join(MODES)}")
        self.mode = mode

    def panel_height(self, timeline: TimelineLayout) -> float:
        """Pixels of the panel in ``timeline``'s window: ``height_share`` of
        it, clamped (module docstring)."""
        room = max(timeline.height - timeline.top - GAP - PAD, 1.0)
        share = min(max(self.height_share, MIN_SHARE), MAX_SHARE)
        return float(min(max(share * timeline.height, MIN_HEIGHT), room))

    def layout(self, timeline: TimelineLayout | None) -> CurveLayout | None:
        """The panel's layout above ``timeline``, or None while hidden."""
        if not self.shown or timeline is None:
            return None
        return CurveLayout(timeline, self.panel_height(timeline))

    def resize_to(self, layout: CurveLayout, y: float) -> None:
        """Put the panel's top edge at pixel row ``y`` (clamped)."""
        height = layout.timeline.height
        self.height_share = min(max((y - layout.panel.y) / max(height, 1), MIN_SHARE), MAX_SHARE)

    # --- the time window
    def window(self, duration: float) -> tuple[float, float]:
        """(t0, t1) seconds shown: the zoomed window clamped into [0, duration],
        or the whole clip."""
        duration = float(duration) if duration > 0 else 0.0
        if self._window is None:
            return 0.0, duration
        t0, t1 = self._window
        return _clamped(t0, t1 - t0, duration)

    def reset_window(self) -> None:
        self._window = None

    def set_window(self, t0: float, t1: float, duration: float) -> None:
        """Show [t0, t1] seconds (at least :data:`MIN_SPAN`, moved into [0, duration])."""
        self._set(float(t0), max(float(t1) - float(t0), min(MIN_SPAN, duration)), duration)

    def zoom(self, layout: CurveLayout, x: float, notches: float, duration: float) -> None:
        """Zoom by ``ZOOM_STEP ** notches`` (positive: in) around the time
        under pixel ``x``, which stays under it (unless a clamp moves it)."""
        t0, t1 = self.window(duration)
        if not duration > 0:
            return
        at = layout.seconds_at(x, (t0, t1))
        factor = ZOOM_STEP ** -float(notches)
        span = min(max((t1 - t0) * factor, min(MIN_SPAN, duration)), duration)
        u = (at - t0) / (t1 - t0) if t1 > t0 else 0.0
        self._set(at - u * span, span, duration)

    def pan(self, layout: CurveLayout, dx: float, duration: float) -> None:
        """Move the window by ``dx`` pixels of drag (right: earlier times come in)."""
        t0, t1 = self.window(duration)
        if not (duration > 0 and t1 > t0):
            return
        self._set(t0 - dx * (t1 - t0) / layout.plot.width, t1 - t0, duration)

    def _set(self, t0: float, span: float, duration: float) -> None:
        t0, t1 = _clamped(t0, span, duration)
        self._window = None if (t0 <= 0.0 and t1 >= duration) else (t0, t1)

    # --- pins
    def pin(self, joint: int) -> bool:
        """Pin ``joint`` (the first free palette colour); False when every
        colour is taken (nothing changes); pinning a pinned joint keeps it."""
        joint = int(joint)
        if joint < 0:
            return False
        if joint in self.pins:
            return True
        free = sorted(set(range(len(PALETTE))) - set(self.pins.values()))
        if not free:
            return False
        self.pins[joint] = free[0]
        return True

    def unpin(self, joint: int) -> None:
        self.pins.pop(int(joint), None)

    def toggle_pin(self, joint: int) -> bool:
        """Pin or unpin ``joint``; True when it is pinned afterwards."""
        if int(joint) in self.pins:
            self.unpin(joint)
            return False
        return self.pin(joint)

    def clear_pins(self) -> None:
        self.pins.clear()

    def shown_joints(self, selected: int) -> list[int]:
        """The selected joint (when >= 0) first, then the other pins in pin order."""
        first = [int(selected)] if selected >= 0 else []
        return first + [j for j in self.pins if j != selected]

    def colour_of(self, joint: int) -> tuple:
        """A pinned joint's palette colour, else :data:`SELECTED_COLOUR`."""
        at = self.pins.get(int(joint))
        return PALETTE[at] if at is not None else SELECTED_COLOUR

    # --- input
    def press(self, layout: CurveLayout | None, x: float, y: float, duration: float,
              playing: bool = False, button: str = "LEFT") -> Press | None:
        """A press at (x, y): a :class:`Press` when the panel takes it (see
        the module docstring), None when it is elsewhere (pass it on)."""
        where = layout.hit(x, y) if layout is not None else None
        if where is None:
            return None
        if button == "LEFT" and where == "edge":
            self.dragging = "resize"
            return Press(None)
        if button == "LEFT" and where == "plot":
            self.dragging, self.was_playing = "scrub", bool(playing)
            return Press(layout.seconds_at(x, self.window(duration)))
        if button in PAN_BUTTONS:
            self.dragging, self._last_x = "pan", float(x)
            return Press(None)
        return Press(None)                      # on the labels' column: taken, nothing to do

    def drag(self, layout: CurveLayout | None, x: float, y: float, duration: float) -> float | None:
        """The pointer moved to (x, y) with the button held: the time to
        show while scrubbing, else None (a pan or resize updates the view)."""
        if layout is None or self.dragging is None:
            return None
        if self.dragging == "scrub":
            return layout.seconds_at(x, self.window(duration))
        if self.dragging == "pan":
            self.pan(layout, x - self._last_x, duration)
            self._last_x = float(x)
        elif self.dragging == "resize":
            self.resize_to(layout, y)
        return None

    def release(self, layout: CurveLayout | None, x: float, y: float, duration: float) -> float | None:
        """The button went up: the final time of a scrub, else None; the drag ends."""
        seconds = self.drag(layout, x, y, duration)
        self.dragging = None
        return seconds

    def cancel(self) -> None:
        """End any drag without a final time (focus lost, model replaced)."""
        self.dragging = None

    def wheel(self, layout: CurveLayout | None, x: float, y: float, notches: float, duration: float) -> bool:
        """The wheel turned ``notches`` over (x, y): zoom when over the panel; True then."""
        if layout is None or layout.hit(x, y) not in ("plot", "panel"):
            return False
        self.zoom(layout, x, notches, duration)
        return True

    # --- drawing data (once per frame)
    def frame(self, data: CurveData | None, layout: CurveLayout | None, clip: int, seconds: float,
              selected: int) -> CurveFrame | None:
        """This frame's :class:`CurveFrame` for clip ``clip`` at ``seconds``
        with skeleton joint ``selected`` (-1: none) selected, or None while
        hidden.  A clip other than the last frame's shows its whole length."""
        if not self.shown or layout is None or data is None:
            return None
        if clip != self._window_clip:
            if self._window_clip is not None:
                self._window = None
            self._window_clip = clip
        window = self.window(data.duration(clip))
        geometry = self.geometry(data, layout.plot, clip, selected, window)
        inside = window[0] <= seconds <= window[1]
        return CurveFrame(geometry, layout.x_of(seconds, window) if inside else None)

    def geometry(self, data: CurveData, plot: Rect, clip: int, selected: int, window: tuple) -> CurveGeometry:
        """The :class:`CurveGeometry`, rebuilt only when its key changes."""
        joints = self.shown_joints(selected) if data.model.skeleton.count else []
        owners = tuple((j, self.colour_of(j)) for j in joints)
        key = (data, int(clip), self.mode, owners, tuple(map(float, window)),
               (plot.x, plot.y, plot.width, plot.height))
        if key != self._key or self._geometry is None:
            series, legend = self._series(data, clip, joints)
            self._geometry = build_geometry(plot, series, window, self.mode, legend)
            self._key = key
            self.builds += 1
        return self._geometry

    def _series(self, data: CurveData, clip: int, joints: list[int]):
        if self.mode == "weights":
            return _weight_series(data, clip, joints)
        series, legend = [], []
        several = len(joints) > 1
        for joint in joints:
            channels = data.channels(clip, joint)
            times, values, labels = channels.series(self.mode)
            colour = self.colour_of(joint)
            colours = tuple(_shade(colour, c) for c in range(len(labels))) if several else \
                tuple(COMPONENT_COLOURS.get(label, colour) for label in labels)
            marks = {}
            if self.mode in ROTATION_MODES:
                for kind in diagnostics.KINDS:
                    at = channels.flip_samples[channels.flips.kinds == kind]
                    marks[kind] = np.maximum(at - 1, 0) if self.mode == "speed" else at
            series.append(Series(joint, channels.name, colour, times, values, labels, colours,
                                 channels.series_keys(self.mode), marks))
            legend.append(LegendEntry(channels.name, colour, joint))
        if len(series) == 1:
            legend += [LegendEntry(label, colour, series[0].key, label)
                       for label, colour in zip(series[0].labels, series[0].colours)]
        return series, legend


def _weight_series(data: CurveData, clip: int, joints: list[int]):
    """One series per morph slot of the shown joints' meshes, palette colours in slot order."""
    slots = data.slots_for(joints)
    if not len(slots):
        return [], []
    found = data.weights(clip, slots)
    series, legend = [], []
    for k, slot in enumerate(found.slots):
        colour = PALETTE[k % len(PALETTE)]
        series.append(Series(int(slot), found.names[k], colour, found.times, found.values[:, k:k + 1],
                             (found.names[k],), (colour,), found.keys[k], {}))
        legend.append(LegendEntry(found.names[k], colour, int(slot)))
    return series, legend


def _shade(colour: tuple, component: int) -> tuple:
    factor = SHADES[min(component, len(SHADES) - 1)]
    return tuple(float(c * factor) for c in colour)


def _clamped(t0: float, span: float, duration: float) -> tuple[float, float]:
    """(t0, t0 + span) moved into [0, duration], the span cut to the duration."""
    span = min(max(span, 0.0), duration)
    t0 = min(max(t0, 0.0), duration - span)
    return float(t0), float(t0 + span)
