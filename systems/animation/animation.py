"""Animation system: advance every character's playback by ``dt`` and sample
its clip into local transforms (whole arrays, no loop over joints)."""
from __future__ import annotations

import functools

import esper
import numpy as np

from game.anim import crossfade, kernels
from game.anim.pose_store import CharacterGroup, PoseStore

PRIORITY = 20   # esper runs higher priorities first: animation before hierarchy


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
    rebase_all = group.__dict__.get("anchor_dt") != dt
    group.__dict__["anchor_dt"] = dt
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


def sample(group: CharacterGroup, reference: bool = False, rows: slice = slice(None)) -> None:
    """Write ``local_t/q/s`` of the characters in ``rows`` from their clip at their time.

    The compiled kernels do the work; ``reference=True`` uses the plain
    numpy sampler instead (same results; tests and benchmark baseline).
    """
    library = group.library
    sample_into = library.sample_into if reference else functools.partial(kernels.sample_into, library)
    clip, seconds = group.clip[rows], group.seconds[rows]
    local_t, local_q, local_s = group.local_t[rows], group.local_q[rows], group.local_s[rows]
    first = clip[0] if len(clip) else 0
    if np.all(clip == first):
        sample_into(int(first), seconds, local_t, local_q, local_s)
        return
    for c in np.flatnonzero(np.bincount(clip)):     # one pass per clip in use, not per joint
        picked = np.flatnonzero(clip == c)
        t, q, s = (np.empty((len(picked),) + a.shape[1:], a.dtype) for a in (local_t, local_q, local_s))
        sample_into(int(c), seconds[picked], t, q, s)
        local_t[picked], local_q[picked], local_s[picked] = t, q, s


class AnimationSystem(esper.Processor):
    """Playback, keyframe sampling and crossfades (``store.crossfade``
    seconds, see :mod:`game.anim.crossfade`) for every character group."""

    def __init__(self, store: PoseStore, reference: bool = False):
        self.store = store
        self.reference = reference

    def process(self, dt: float) -> None:
        for group in self.store:
            if group.count:
                crossfade.begin(group, self.store.crossfade)
                advance(group, dt, self.reference)
                sample(group, self.reference)
                crossfade.apply(group, dt)
