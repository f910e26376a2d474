"""A character whose clip time is another's (the A/B comparison's B)."""
from __future__ import annotations


class Follows:
    """On a character entity that has no Playback of its own: each step it
    shows its own clip at ``leader``'s clip time (a CharacterSlot of the
    leading character), clamped to its clip's [0, duration].  Playback keys
    and clip switches never reach it (they go to Playback components)."""

    __slots__ = ("leader",)

    def __init__(self, leader):
        self.leader = leader
