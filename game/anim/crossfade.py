"""Crossfades between clips: a step of the animation system.

When a character's clip changes (keys, the clip list, the rest pose) the
pose on screen at that moment is kept, and for the next ``duration``
seconds the new clip's pose is blended in from it with a smoothstep weight
w = 3x² - 2x³ of x = elapsed / duration, so the pose never jumps, not even
when the clip changes again mid-fade (the kept pose is then itself a
blend).  Morph target weights are kept too (``fade_w``) and lerp with the
same weight w.  Translation and scale lerp; rotations nlerp along the shortest
path (as ozz-animation blends), then normalise.  The old clip is not
sampled further: it is held, the new one plays.  Time in a fade follows the
simulation steps (a paused character still fades in).  ``duration`` 0 cuts.
While a character fades, joints whose rest matrix is not a VQS (non-uniform
scale) are shown by their VQS, not the exact matrix (see
``game.anim.propagation.exact_rows``); the exact matrix returns when the fade
ends.
"""
from __future__ import annotations

import numpy as np

from game.anim.pose_store import CharacterGroup

DEFAULT_SECONDS = 0.25     # the viewer's crossfade length unless told (--crossfade, O)
CYCLE = (0.0, 0.1, 0.25, 0.5, 1.0)   # seconds: the lengths clip.crossfade (O) cycles through


def begin(group: CharacterGroup, duration: float) -> np.ndarray:
    """Rows whose clip changed since the last step (before the animation
    system's advance re-anchors them) start a fade from their current
    local pose and morph weights; returns those rows."""
    changed = group.clip != group.anchor_clip
    if not changed.any():                                # the usual step: nothing to do
        return np.zeros(0, np.int64)
    rows = np.flatnonzero(changed & (group.anchor_clip >= 0))
    if duration <= 0:                                    # a cut, also ending a fade under way
        group.fade_duration[rows] = group.fade_elapsed[rows] = 0.0
        return rows[:0]
    if len(rows) == 0:
        return rows
    shown = np.all(np.isfinite(group.local_q[rows]), axis=(1, 2))
    if group.morph_count:
        shown &= np.all(np.isfinite(group.weights[rows]), axis=1)
    rows = rows[shown]                                   # a fresh row has no pose to keep
    group.fade_t[rows] = group.local_t[rows]
    group.fade_q[rows] = group.local_q[rows]
    group.fade_s[rows] = group.local_s[rows]
    if group.morph_count:
        group.fade_w[rows] = group.weights[rows]
    group.fade_elapsed[rows] = 0.0
    group.fade_duration[rows] = duration
    return rows


def weight(elapsed, duration):
    """Smoothstep weight of the new clip in [0, 1]; 1 when ``duration`` <= 0."""
    x = np.clip(np.divide(elapsed, duration, out=np.ones_like(np.asarray(elapsed, float)),
                          where=np.asarray(duration) > 0), 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def apply(group: CharacterGroup, dt: float) -> np.ndarray:
    """Advance every fading row by ``dt`` and blend its freshly sampled
    local pose and morph weights with the kept ones (in place); returns the
    fading rows."""
    fading = group.fade_elapsed < group.fade_duration
    if not fading.any():
        return np.zeros(0, np.int64)
    rows = np.flatnonzero(fading)
    group.fade_elapsed[rows] += max(float(dt), 0.0)
    w = weight(group.fade_elapsed[rows], group.fade_duration[rows]).astype(group.local_t.dtype)
    wv = w[:, None, None]
    group.local_t[rows] = group.fade_t[rows] + (group.local_t[rows] - group.fade_t[rows]) * wv
    group.local_s[rows] = group.fade_s[rows] + (group.local_s[rows] - group.fade_s[rows]) * w[:, None]
    new_q, old_q = group.local_q[rows], group.fade_q[rows]
    old_q = np.where(np.sum(old_q * new_q, axis=-1, keepdims=True) < 0, -old_q, old_q)
    q = old_q + (new_q - old_q) * wv
    group.local_q[rows] = q / np.linalg.norm(q, axis=-1, keepdims=True)
    if group.morph_count:
        old_w = group.fade_w[rows]
        group.weights[rows] = old_w + (group.weights[rows] - old_w) * w[:, None]
    done = rows[group.fade_elapsed[rows] >= group.fade_duration[rows]]
    group.fade_duration[done] = 0.0
    group.fade_elapsed[done] = 0.0
    return rows
