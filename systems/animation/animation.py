"""Animation system: advance every character's playback by ``dt``, sample
its clip into local transforms and morph target weights (``group.weights``,
every character, every step) and blend crossfades (whole arrays, no loop
over joints or characters; the work is in :mod:`game.anim`)."""
from __future__ import annotations

from game.anim import clock, crossfade, sampling
from game.anim.pose_store import CharacterGroup
from systems import stages
from systems.animation.group_system import GroupSystem


class AnimationSystem(GroupSystem):
    """Playback, keyframe and morph weight sampling and crossfades
    (``store.crossfade`` seconds, see :mod:`game.anim.crossfade`) for every
    character group."""

    STAGE = stages.ANIMATE

    def step(self, group: CharacterGroup, dt: float) -> None:
        crossfade.begin(group, self.store.crossfade)
        clock.advance(group, dt, self.reference)
        sampling.sample(group, self.reference)
        crossfade.apply(group, dt)
