"""Animation system: advance every character's playback by ``dt``, sample
its clip into local transforms and blend crossfades (whole arrays, no loop
over joints; the work is in :mod:`game.anim`)."""
from __future__ import annotations

import esper

from game.anim import clock, crossfade, sampling
from game.anim.pose_store import PoseStore
from systems import stages


class AnimationSystem(esper.Processor):
    """Playback, keyframe sampling and crossfades (``store.crossfade``
    seconds, see :mod:`game.anim.crossfade`) for every character group."""

    STAGE = stages.ANIMATE

    def __init__(self, store: PoseStore, reference: bool | None = None):
        """``reference``: None the switch of game/anim/backend.py (numpy
        until the compiled kernels are ready, asked every step), True numpy,
        False the compiled kernels."""
        self.store = store
        self.reference = reference

    def process(self, dt: float) -> None:
        for group in self.store:
            if group.count:
                crossfade.begin(group, self.store.crossfade)
                clock.advance(group, dt, self.reference)
                sampling.sample(group, self.reference)
                crossfade.apply(group, dt)
