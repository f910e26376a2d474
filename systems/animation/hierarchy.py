"""Hierarchy system: compose local transforms into world transforms for
every character group (see :mod:`game.anim.propagation`); esper's
iteration order plays no part."""
from __future__ import annotations

from game.anim import propagation
from game.anim.pose_store import CharacterGroup
from systems import stages
from systems.animation.group_system import GroupSystem


class HierarchySystem(GroupSystem):
    """Local -> world for every character group of a store."""

    STAGE = stages.PROPAGATE

    def step(self, group: CharacterGroup, dt: float) -> None:
        propagation.update(group, reference=self.reference)
