"""The playback clock: advancing characters' clip time by fixed steps (the
frame and speed grids are in :mod:`game.anim.frame_grid`).

Times are **seconds** of clip time (float64, so long sessions do not
drift).  :func:`advance` has a compiled twin
(:func:`game.anim.kernels.advance`) that gives the same results bit for bit;
:mod:`game.anim.backend` says which one runs.
"""
from __future__ import annotations

import numpy as np

from game.anim import backend
from game.anim.pose_store import CharacterGroup


def advance(group: CharacterGroup, dt: float, reference: bool | None = None) -> None:
    """Move ``seconds`` by ``dt * speed`` for playing characters.

    Playing in loop mode wraps into [0, duration) (exactly ``duration``
    becomes 0, negative speed wraps from 0 to the end); clamp mode, and any
    paused character, holds [0, duration] (so a paused character can show
    the last frame).  A clip of zero duration (and the rest pose) stays at 0.

    No drift: the time is ``origin + ticks * (dt * speed)`` from the number of
    steps since an anchor, never a running sum.  A row is re-anchored at its
    current time when anything but this function changed it since the last
    step (seconds, speed, clip, loop mode: keys, spawn) or it is paused, and
    every row when ``dt`` changes.

    ``reference``: None the switch of :mod:`game.anim.backend` (numpy until
    the compiled kernel is ready), True numpy, False the compiled kernel
    (row by row; the same results bit for bit).
    """
    rebase_all = group.clock_dt != dt
    group.clock_dt = dt
    kernels = backend.kernels_for(reference)
    if kernels is not None:
        kernels.advance(group.library.durations, dt, rebase_all, group.clip, group.seconds,
                        group.speed, group.playing, group.loop, group.origin, group.ticks,
                        group.written, group.anchor_speed, group.anchor_clip, group.anchor_loop)
        return
    duration = group.library.durations[group.clip]
    playing = group.playing
    rebase = ((group.seconds != group.written) | (group.speed != group.anchor_speed)
              | (group.clip != group.anchor_clip) | (group.loop != group.anchor_loop) | ~playing)
    if rebase_all:
        rebase[:] = True
    if rebase.any():
        group.origin[rebase] = group.seconds[rebase]
        group.ticks[rebase] = 0
        group.anchor_speed[rebase] = group.speed[rebase]
        group.anchor_clip[rebase] = group.clip[rebase]
        group.anchor_loop[rebase] = group.loop[rebase]
    group.ticks[:] += playing
    seconds = group.origin + group.ticks * (dt * group.speed)
    safe = np.where(duration > 0, duration, 1.0)
    wrapped = np.mod(seconds, safe)
    wrapped = np.where(wrapped >= safe, 0.0, wrapped)   # mod of a tiny negative is `safe`
    clamped = np.clip(seconds, 0.0, duration)
    group.seconds[:] = np.where(group.loop & playing & (duration > 0), wrapped, clamped)
    group.written[:] = group.seconds


def clip_times(raw: np.ndarray, duration: float, loop: bool) -> np.ndarray:
    """Clip times of the moments ``raw`` (seconds, possibly outside the
    clip) around a character at time now: wrapped into [0, duration) when
    ``loop`` (times already inside [0, duration] stay as they are, the end
    included), else clamped to [0, duration].  ``duration`` > 0.  Shared by
    the motion trail and the ghosts."""
    raw = np.asarray(raw, np.float64)
    if not loop:
        return np.clip(raw, 0.0, duration)
    wrapped = np.mod(raw, duration)
    wrapped = np.where(wrapped >= duration, 0.0, wrapped)     # mod of a tiny negative
    return np.where((raw >= 0.0) & (raw <= duration), raw, wrapped)
