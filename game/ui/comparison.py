"""The window's A/B comparison (issue 14): model B shown beside or over the
model A, both at A's clip time, the error strip of the timeline and the
joints of A coloured by their error now.  No GL, no esper: the viewer
(game/app/compare_session.py) spawns B and keeps one :class:`Comparing`;
the renderer and the timeline read it.

**What is measured** is :mod:`game.analysis.compare`'s error: per time and
matched joint, ``|p_a - p_b|`` of the world positions (each model posed
alone, no placement: showing B beside A changes nothing), B aligned onto A
first as ``align`` says (none / root / rigid), in A's units.

**Clips.**  A's clip is the one its first character plays (the rest pose:
-1).  B plays ``clip_key`` (``--clip-b``) when given, else its clip named
like A's, else its first; A switching clips switches B the same way.

**The error strip** holds, per sample time, the largest error over the
matched joints (``Report.per_time_max``): A's frames over the common
span, at most :data:`STRIP_SAMPLES` of them (evenly spread beyond that).
Each pixel column of the timeline's axis shows the largest value of the
samples that fall into it, as a bar in the colour of :func:`error_colors`
whose height is log-scaled like the colours (:func:`strip_heights`: empty
up to :data:`STRIP_FLOOR` of the skeleton size, full from
:data:`ERROR_BAD`), so a good match reads as a flat green line whatever
its largest error, and one bad frame does not flatten the others.

**Colours** (:func:`error_colors`) are by the error relative to A's
skeleton size (the diagonal of the box around its visible joints over the
clip): green up to :data:`ERROR_GOOD` (0.1 %), yellow at
:data:`ERROR_WARN` (1 %), red from :data:`ERROR_BAD` (5 %), log-spaced in
between; joints without a partner are grey.
"""
from __future__ import annotations

import math
import os

import numpy as np

from game.analysis import compare
from game.anim.reduce import skeleton_size
from game.core.model import Model

MODES = ("over", "beside")          # B over A (same place), or beside it (to the right)
ERROR_GOOD = 0.001                  # fractions of A's skeleton size (see the module doc)
ERROR_WARN = 0.01
ERROR_BAD = 0.05
GOOD_COLOR = np.array([0.25, 0.85, 0.35])
WARN_COLOR = np.array([1.0, 0.85, 0.2])
BAD_COLOR = np.array([1.0, 0.2, 0.15])
UNMATCHED_COLOR = np.array([0.45, 0.45, 0.5])
B_COLOR = (0.72, 0.55, 1.0)          # B's tint (RGB 0..1), its mesh and skeleton
B_ALPHA = {"over": 0.5, "beside": 0.85}
STRIP_SAMPLES = 4096                 # error strip samples at most
STRIP_FLOOR = 1e-4                   # relative error of an empty strip column (full: ERROR_BAD)
BESIDE_GAP = 0.25                    # beside: the gap between A and B, of the wider one's width


def error_colors(relative: np.ndarray) -> np.ndarray:
    """(n, 3) RGB 0..1 for errors ``relative`` (n,) to the skeleton size:
    green <= ERROR_GOOD, yellow at ERROR_WARN, red >= ERROR_BAD, each
    mixed linearly in log10 of the error between those; NaN: grey."""
    relative = np.asarray(relative, np.float64)
    out = np.tile(UNMATCHED_COLOR, (len(relative), 1))
    known = np.isfinite(relative)
    level = np.log10(np.maximum(relative[known], 1e-12))
    good, warn, bad = (math.log10(v) for v in (ERROR_GOOD, ERROR_WARN, ERROR_BAD))
    low = np.clip((level - good) / (warn - good), 0.0, 1.0)[:, None]
    high = np.clip((level - warn) / (bad - warn), 0.0, 1.0)[:, None]
    out[known] = np.where(level[:, None] <= warn, GOOD_COLOR + low * (WARN_COLOR - GOOD_COLOR),
                          WARN_COLOR + high * (BAD_COLOR - WARN_COLOR))
    return out


def strip_heights(relative: np.ndarray) -> np.ndarray:
    """(n,) strip bar heights 0..1 for errors ``relative`` to the skeleton
    size: log10-linear from STRIP_FLOOR (0) to ERROR_BAD (1), clamped; NaN: 0."""
    relative = np.nan_to_num(np.asarray(relative, np.float64), nan=0.0)
    floor, top = math.log10(STRIP_FLOOR), math.log10(ERROR_BAD)
    return np.clip((np.log10(np.maximum(relative, 1e-12)) - floor) / (top - floor), 0.0, 1.0)


def playback_clip(model: Model, clip: int) -> int:
    """A Playback's clip (``len(model.clips)``: the rest pose) as the comparison's (-1: rest)."""
    return clip if 0 <= clip < len(model.clips) else -1


def clip_for_b(model_a: Model, clip_a: int, model_b: Model, clip_key=None) -> int:
    """B's clip (an index, -1 for its rest pose) against A's ``clip_a``
    (-1: rest): ``clip_key`` (name or index; an unknown one raises
    ModelError naming B) when given, else B's clip named like A's, else its first."""
    if clip_key is not None:
        return model_b.find_clip(clip_key, source=model_b.source)
    if clip_a >= 0:
        name = model_a.clips[clip_a].name
        for index, clip in enumerate(model_b.clips):
            if clip.name == name:
                return index
    return 0 if model_b.clips else -1


def beside_offset(bounds_a, bounds_b, right: np.ndarray) -> np.ndarray:
    """(3,) world translation putting B (box ``bounds_b``) to the side
    ``right`` (a horizontal unit vector: the start view's right) of A (box
    ``bounds_a``): their boxes' widths along ``right`` apart plus a gap."""
    def width(bounds):
        low, high = (np.asarray(v, np.float64) for v in bounds)
        return float(np.abs(right) @ np.abs(high - low))
    wa, wb = width(bounds_a), width(bounds_b)
    centre = lambda bounds: (np.asarray(bounds[0], np.float64) + bounds[1]) / 2.0
    along = float(right @ (centre(bounds_a) - centre(bounds_b)))   # B's box centred on A's first
    return right * (along + 0.5 * (wa + wb) + BESIDE_GAP * max(wa, wb, 1e-6))


class Comparing:
    """One comparison as the window shows it.

    ``model_b`` (its ``source`` set), ``bounds_b`` its clip's box (world
    units, as the viewer frames it); ``clip_key``: ``--clip-b`` or None;
    ``align`` one of ``compare.ALIGNS``, ``mode`` one of :data:`MODES`.
    :meth:`rebuild` (again whenever A's model or clip, or the alignment,
    changes) measures; ``slot_b`` is B's character slot once spawned.
    """

    def __init__(self, model_b: Model, bounds_b, clip_key=None, align: str = "none",
                 mode: str = "over", pairs: dict | None = None):
        if align not in compare.ALIGNS:
            raise ValueError(f"align must be one of {', '.join(compare.ALIGNS)}, not {align!r}")
        if mode not in MODES:
            raise ValueError(f"mode must be one of {', '.join(MODES)}, not {mode!r}")
        self.model_b, self.bounds_b, self.clip_key = model_b, bounds_b, clip_key
        self.pairs = pairs          # A joint name -> B joint name (a retarget's bone map); None: by name
        self.align, self.mode = align, mode
        self.model_a: Model | None = None
        self.clip_a = self.clip_b = -1
        self.report: compare.Report | None = None
        self.comparison: compare.Comparison | None = None
        self.slot_b = None
        self.scale = 1.0                         # B's size relative to its file's (see _scale)
        self._now = (None, None)                 # (seconds, (J_a,) errors)
        self._strip = (None, None)               # (layout key, columns)
        self.measures = 0                        # rebuilds so far (the strip's cache key)

    # --- measuring
    def rebuild(self, model_a: Model, clip_a: int) -> None:
        """Measure against A's ``model_a`` playing ``clip_a`` (-1: rest).
        Raises :class:`~game.core.errors.ModelError` (naming A, and B in the
        problem) when no joint matches."""
        self.model_a, self.clip_a = model_a, clip_a
        self.clip_b = clip_for_b(model_a, clip_a, self.model_b, self.clip_key)
        self.report = self.comparison = None
        matching = compare.match_joints(model_a, self.model_b) if self.pairs is None else \
            compare.matching_from_pairs(model_a, self.model_b, self.pairs)
        self.scale = self._scale(model_a)
        self.comparison = compare.Comparison(model_a, clip_a, self.model_b, self.clip_b, self.align,
                                             matching, self.scale)
        self.report = compare.compare(model_a, clip_a, self.model_b, self.clip_b,
                                      strip_times(model_a, clip_a, self.model_b, self.clip_b),
                                      self.align, matching, self.scale)
        self._now = (None, None)
        self._strip = (None, None)
        self.measures += 1

    def _scale(self, model_a: Model) -> float:
        """B's scale: 1 when matched by name (the same rig's versions); with
        a bone map (a retarget's source, another rig), A's rest size over B's,
        so B is shown and measured at A's size."""
        if self.pairs is None:
            return 1.0
        size_b = rest_size(self.model_b)
        return rest_size(model_a) / size_b if size_b > 0 else 1.0

    def stale(self, model_a: Model, clip_a: int) -> bool:
        """True when the measures are not of ``model_a`` playing ``clip_a``."""
        return self.model_a is not model_a or self.clip_a != clip_a

    def cycle_align(self) -> str:
        """The next alignment (none -> root -> rigid -> none), measured again."""
        self.align = compare.ALIGNS[(compare.ALIGNS.index(self.align) + 1) % len(compare.ALIGNS)]
        if self.model_a is not None:
            self.rebuild(self.model_a, self.clip_a)
        return self.align

    def toggle_mode(self) -> str:
        self.mode = MODES[(MODES.index(self.mode) + 1) % len(MODES)]
        return self.mode

    def placement(self, bounds_a, right: np.ndarray) -> np.ndarray:
        """(4, 4) B's placement for the mode: identity over A, else moved beside it."""
        out = np.diag([self.scale, self.scale, self.scale, 1.0])
        if self.mode == "beside":
            scaled = tuple(np.asarray(v, np.float64) * self.scale for v in self.bounds_b)
            out[:3, 3] = beside_offset(bounds_a, scaled, np.asarray(right, np.float64))
        return out

    @property
    def size(self) -> float:
        """A's skeleton size (A's units; 0 before :meth:`rebuild`)."""
        return self.report.skeleton_size if self.report is not None else 0.0

    def relative(self, errors) -> np.ndarray:
        """``errors`` / the skeleton size (NaN where the size is 0)."""
        errors = np.asarray(errors, np.float64)
        return errors / self.size if self.size > 0 else np.full(errors.shape, np.nan)

    def error_now(self, seconds: float) -> np.ndarray:
        """(J_a,) every joint of A's error at ``seconds`` (posed exactly
        there, clamped to the common span; NaN: unmatched), kept while the
        time stays the same."""
        if self.comparison is None:
            return np.zeros(0)
        kept, errors = self._now
        if kept != seconds:
            errors = self.comparison.error_at(seconds)
            self._now = (seconds, errors)
        return errors

    def joint_colors(self, seconds: float, joints: np.ndarray) -> np.ndarray:
        """(len(joints), 3) the colours of A's ``joints`` (skeleton indices) by their error now."""
        errors = self.error_now(seconds)
        if len(errors) == 0:
            return np.tile(UNMATCHED_COLOR, (len(joints), 1))
        return error_colors(self.relative(errors[np.asarray(joints, np.int64)]))

    # --- the timeline's strip
    def strip_columns(self, layout, duration: float):
        """(x (n,) int pixel columns, height (n,) fractions 0..1 of the
        strip, colors (n, 3)) for the timeline ``layout`` (a
        game.ui.timeline.TimelineLayout) over a clip of ``duration`` s;
        kept while the layout's width and the measures stay."""
        key = (layout.width, duration, self.measures)
        kept, columns = self._strip
        if kept == key:
            return columns
        columns = self._columns(layout, duration)
        self._strip = (key, columns)
        return columns

    def _columns(self, layout, duration: float):
        empty = (np.zeros(0, np.int64), np.zeros(0), np.zeros((0, 3)))
        if self.report is None or len(self.report.times) == 0:
            return empty
        x = np.floor(layout.x_of(self.report.times, duration)).astype(np.int64).reshape(-1)
        values = self.report.per_time_max
        columns, where = np.unique(x, return_inverse=True)
        top = np.zeros(len(columns))
        np.maximum.at(top, where, values)
        relative = self.relative(top)
        return columns, strip_heights(relative), error_colors(relative)

    # --- text
    def summary(self) -> str:
        """One line on what was matched: counts and the first unmatched names."""
        matching = self.comparison.matching if self.comparison is not None else None
        if matching is None:
            return "no joint matched"
        text = f"{matching.count} joints matched"
        for side, unmatched in (("A", matching.unmatched_a), ("B", matching.unmatched_b)):
            if unmatched:
                names = ", ".join(u.name for u in unmatched[:3]) + (", ..." if len(unmatched) > 3 else "")
                text += f"; {len(unmatched)} of {side}'s unmatched ({names})"
        return text

    def hud_lines(self, seconds: float) -> list[str]:
        """Two HUD lines: what is compared and matched
        (``"compare B.bvh (over, align none): 38 joints matched"``), and the
        error now and the clip's largest (A's units and % of its skeleton size)."""
        head = f"compare {os.path.basename(self.model_b.source)} ({self.mode}, align {self.align})"
        if self.report is None:
            return [f"{head}: no joint matched"]
        errors = self.error_now(seconds)
        known = np.where(np.isfinite(errors), errors, -1.0)
        joint = int(np.argmax(known))
        report = self.report
        return [f"{head}: {self.summary()}",
                f"error now {_amount(float(known[joint]), self.size)} at "
                f"{self.model_a.skeleton.names[joint]}; clip max {_amount(report.max_error, self.size)} "
                f"at {report.max_time:.3f} s ({report.max_joint})"]


def _amount(value: float, size: float) -> str:
    """``"0.0123 (0.4%)"``: a length in A's units and relative to the skeleton size."""
    share = f" ({100.0 * value / size:.2g}%)" if size > 0 else ""
    return f"{value:.3g}{share}"


def rest_size(model: Model) -> float:
    """The box diagonal of ``model``'s visible joints in its rest pose (model
    units; :func:`game.anim.reduce.skeleton_size` of the rest pose)."""
    return skeleton_size(model, len(model.clips))


def strip_times(model_a: Model, clip_a: int, model_b: Model, clip_b: int) -> list[float]:
    """The error strip's sample times (seconds): A's frames over the common
    span, or :data:`STRIP_SAMPLES` evenly spread when there are more."""
    return compare.comparison_times(model_a, clip_a, model_b, clip_b,
                                    fps=_strip_fps(model_a, clip_a, model_b, clip_b))


def _strip_fps(model_a: Model, clip_a: int, model_b: Model, clip_b: int) -> float | None:
    span = compare.common_span(model_a, clip_a, model_b, clip_b)
    step = compare.frame_step(model_a, clip_a)
    if span <= 0 or span / step + 1 <= STRIP_SAMPLES:
        return None
    return (STRIP_SAMPLES - 1) / span
