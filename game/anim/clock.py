"""The playback clock: advancing characters' clip time by fixed steps, the
frame grid of a clip (frame numbers, one frame forward or back) and the
speed grid (:func:`step_speed`).

Times are **seconds** of clip time (float64, so long sessions do not
drift); ``frame_seconds`` is the clip's key interval (the library's
``frame_seconds``).  :func:`advance` has a compiled twin
(:func:`game.anim.kernels.advance`) that gives the same results bit for bit.
"""
from __future__ import annotations

import math

import numpy as np

from game.anim import kernels
from game.anim.pose_store import CharacterGroup

# Fraction of a frame within which a time counts as being on a frame.
_GRID_TOLERANCE = 1e-6

SPEED_STEP = 0.25       # playback speed changes by this much per press (x real time)
SPEED_LIMIT = 8.0       # and stays within [-SPEED_LIMIT, SPEED_LIMIT]


def frame_number(seconds: float, frame_seconds: float) -> int:
    """The frame shown at ``seconds``: ``seconds / frame_seconds`` rounded
    to the nearest integer (halves round up), robust to float error such as
    ``0.30000000000000004 / 0.1``.  0 for a non-positive frame interval."""
    if not frame_seconds > 0:
        return 0
    return math.floor(seconds / frame_seconds + 0.5 + _GRID_TOLERANCE)


def step_frame(seconds: float, frame_seconds: float, duration: float, loop: bool,
               direction: int) -> float:
    """The time one frame forward (``direction`` +1) or back (-1) from ``seconds``.

    Lands on ``k * frame_seconds``; loop mode wraps over the frames
    ``0 .. last`` (the last grid frame ``<= duration``), clamp mode clamps
    to [0, duration].  A zero-length clip (the rest pose) stays at 0.
    """
    if not duration > 0:
        return 0.0
    if not frame_seconds > 0:
        return min(max(seconds, 0.0), duration)
    q = seconds / frame_seconds
    nearest = round(q)
    if abs(q - nearest) <= _GRID_TOLERANCE:
        target = nearest + direction
    else:
        target = math.floor(q) + (1 if direction > 0 else 0)
    last = math.floor(duration / frame_seconds + _GRID_TOLERANCE)
    if loop:
        if target > last:
            target = 0
        elif target < 0:
            target = last
    elif target > last:
        return duration
    elif target < 0:
        return 0.0
    return min(target * frame_seconds, duration)


def step_speed(speed: float, delta: float) -> float:
    """``speed + delta`` kept a multiple of SPEED_STEP (0.25, so no float
    drift; an off-grid speed snaps to the grid) and within
    [-SPEED_LIMIT, SPEED_LIMIT] ([-8, 8]); never -0.0."""
    speed = round((speed + delta) / SPEED_STEP) * SPEED_STEP
    return float(min(max(speed, -SPEED_LIMIT), SPEED_LIMIT)) + 0.0   # + 0.0: no -0.0


def advance(group: CharacterGroup, dt: float, reference: bool = False) -> None:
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

    The compiled kernel does this row by row; ``reference=True`` runs the
    numpy version (same results, tests).
    """
    rebase_all = group.clock_dt != dt
    group.clock_dt = dt
    if not reference:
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
