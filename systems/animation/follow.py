"""Follow system: characters with a :class:`~components.character.follow.Follows`
(the A/B comparison's B) show their clip at their leader's clip time.

It runs in the animate stage after the animation system, so the leader's
clock has already advanced this step: the follower's time is set to the
leader's (seconds of clip time, clamped to the follower's clip [0,
duration]; a shorter B holds its last frame while A plays on, a longer
one is cut at A's wrap), its own clock is held (paused), and its row is
sampled again when the time changed.  The hierarchy system then
propagates it with everyone else, so A and B are posed at the same time
in every step, the loop's wrap included.
"""
from __future__ import annotations

import esper

from components.character.follow import Follows
from components.character.playback import Character
from game.anim import sampling
from systems import stages


class FollowSystem(esper.Processor):
    """Puts every follower at its leader's clip time (see the module doc)."""

    STAGE = stages.ANIMATE

    def __init__(self, reference: bool | None = None):
        """``reference`` as for the animation systems (the kernel choice)."""
        self.reference = reference

    def process(self, dt: float) -> None:
        for _, (follows, character) in esper.get_components(Follows, Character):
            leader, slot = follows.leader, character.slot
            if not (leader.alive and slot.alive):
                continue
            group, row = slot.group, slot.row
            duration = float(group.library.durations[group.clip[row]])
            seconds = min(max(float(leader.group.seconds[leader.row]), 0.0), duration)
            group.playing[row] = False
            if group.seconds[row] != seconds:          # the animation system sampled the old time
                group.seconds[row] = seconds
                sampling.sample(group, self.reference, slice(row, row + 1))
