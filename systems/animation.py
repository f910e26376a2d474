"""Animation system: advance every character's playback by ``dt`` and sample
its clip into local transforms (whole arrays, no loop over joints)."""
from __future__ import annotations

import functools

import esper
import numpy as np

from game import kernels
from game.pose_store import CharacterGroup, PoseStore

PRIORITY = 20   # esper runs higher priorities first: animation before hierarchy


def advance(group: CharacterGroup, dt: float) -> None:
    """Move ``seconds`` by ``dt * speed`` for playing characters.

    Loop wraps into [0, duration) (exactly ``duration`` becomes 0, negative
    speed wraps from 0 to the end); clamp holds [0, duration].  A clip of
    zero duration (and the rest pose) stays at 0.
    """
    duration = group.library.durations[group.clip]
    seconds = group.seconds + dt * group.speed * group.playing
    safe = np.where(duration > 0, duration, 1.0)
    wrapped = np.mod(seconds, safe)
    wrapped = np.where(wrapped >= safe, 0.0, wrapped)   # mod of a tiny negative is `safe`
    clamped = np.clip(seconds, 0.0, duration)
    group.seconds[:] = np.where(group.loop & (duration > 0), wrapped, clamped)


def sample(group: CharacterGroup, reference: bool = False) -> None:
    """Write ``local_t/q/s`` of every character from its clip at its time.

    The compiled kernels do the work; ``reference=True`` uses the plain
    numpy sampler instead (same results; tests and benchmark baseline).
    """
    library = group.library
    sample_into = library.sample_into if reference else functools.partial(kernels.sample_into, library)
    clips = np.unique(group.clip)
    if len(clips) == 1:
        sample_into(int(clips[0]), group.seconds, group.local_t, group.local_q, group.local_s)
        return
    for clip in clips:                       # one pass per clip in use, not per joint
        rows = np.flatnonzero(group.clip == clip)
        t, q, s = (np.empty((len(rows),) + a.shape[1:]) for a in (group.local_t, group.local_q, group.local_s))
        sample_into(int(clip), group.seconds[rows], t, q, s)
        group.local_t[rows], group.local_q[rows], group.local_s[rows] = t, q, s


class AnimationSystem(esper.Processor):
    """Playback and keyframe sampling for every character group of a store."""

    def __init__(self, store: PoseStore, reference: bool = False):
        self.store = store
        self.reference = reference

    def process(self, dt: float) -> None:
        for group in self.store:
            if group.count:
                advance(group, dt)
                sample(group, self.reference)
