"""Motion trail of one joint: its world positions over a window of clip time.

Computed without esper by :func:`game.anim.posing.pose_at`: a private group
with one row per sample time, run through the same sampling and
propagation kernels as the characters.

Times are **seconds** of clip time; positions are world units of the model
(after the character's ``placement``).  The window is ``[now - span, now +
span]`` with ``now`` clamped to [0, duration].  Samples inside the clip are
used as they are; samples outside it are wrapped into [0, duration) in loop
mode (``mod duration``, as :func:`game.anim.clock.advance` does when
playing) or clamped to [0, duration] in clamp mode (the ends hold).  A
clip of zero duration (and the rest pose) samples 0 everywhere.
"""
from __future__ import annotations

import numpy as np

from game.anim import clock, posing
from game.anim.clip_library import ClipLibrary
from game.core.model import Model


def sample_times(seconds: float, duration: float, span: float, samples: int, loop: bool):
    """(times (n,), offsets (n,)) seconds for a trail around ``seconds``.

    ``samples`` is rounded up to an odd number (at least 1) so the middle
    sample is exactly ``now``; ``offsets`` run evenly over [-span, span].
    """
    count = max(int(samples), 1) | 1
    offsets = np.linspace(-span, span, count) if count > 1 else np.zeros(1)
    if not duration > 0:
        return np.zeros(count), offsets
    now = min(max(float(seconds), 0.0), duration)
    raw = now + offsets
    times = clock.clip_times(raw, duration, loop)
    return times, offsets


def fade(offsets: np.ndarray, span: float) -> np.ndarray:
    """Alpha (0..1) per sample: 1 at now, falling linearly to 0 at +-span
    (all 1 for a zero span)."""
    if not span > 0:
        return np.ones(len(offsets))
    return np.clip(1.0 - np.abs(offsets) / span, 0.0, 1.0)


class TrailSampler:
    """Reusable trail sampling for one model: keeps its private group and
    the last sampling, every joint's positions (recomputed only when an input
    but the joint changes, so trails of several joints at one time, such as
    a joint and the root for root motion in place, sample once; ``seconds``
    is compared rounded to ``1e-6`` s)."""

    def __init__(self, model: Model, library: ClipLibrary | None = None):
        self.model = model
        self.library = library if library is not None else ClipLibrary.for_model(model)
        self.group = None            # the posed rows, reused while the sample count stays
        self._key = None
        self._result = None
        self._joints: dict = {}      # joint -> its (points, alpha, future) of ``_result``

    def points(self, clip: int, seconds: float, joint: int, placement=None, span: float = 1.0,
               samples: int = 61, loop: bool = True):
        """(points (n, 3) world positions, alpha (n,), future (n,) bool): the
        trail of ``joint`` around ``seconds`` of ``clip`` (see the module
        docstring).  ``future`` marks samples later in clip time than now
        (before wrapping); for a character playing backwards the caller may
        swap the two sides.  ``placement`` is the character's 4x4 (None:
        identity).  The arrays are shared with the cache: do not modify them."""
        placement = np.eye(4) if placement is None else np.asarray(placement, np.float64)
        key = (int(clip), round(float(seconds), 6), float(span), int(samples), bool(loop),
               placement.tobytes())
        if key != self._key:
            self._result = self._compute(int(clip), float(seconds), placement, span, samples, loop)
            self._key, self._joints = key, {}
        joint = int(joint)
        if joint not in self._joints:
            positions, alpha, future = self._result
            self._joints[joint] = (positions[:, joint], alpha, future)
        return self._joints[joint]

    def _compute(self, clip, seconds, placement, span, samples, loop):
        """(positions (n, J, 3) of every joint, alpha, future) at the trail's times."""
        duration = float(self.library.durations[clip])
        times, offsets = sample_times(seconds, duration, span, samples, loop)
        self.group = posing.pose_at(self.model, clip, times, self.library, placement, group=self.group)
        positions = self.group.world[:, :, :3, 3].astype(np.float64)
        return positions, fade(offsets, span), offsets > 0


def trail_points(model: Model, library: ClipLibrary, clip: int, seconds: float, joint: int,
                 placement=None, span: float = 1.0, samples: int = 61, loop: bool = True):
    """One-off :meth:`TrailSampler.points` (the viewer should keep a
    :class:`TrailSampler` per model to reuse its buffers and cache)."""
    return TrailSampler(model, library).points(clip, seconds, joint, placement, span, samples, loop)
