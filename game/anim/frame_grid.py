"""The frame grid of a clip (frame numbers, one frame forward or back) and
the speed grid of playback (:func:`step_speed`): plain arithmetic, no arrays.

Times are **seconds** of clip time; ``frame_seconds`` is the clip's key
interval (the library's ``frame_seconds``); speeds are multiples of real
time (negative plays backwards).
"""
from __future__ import annotations

import math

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
