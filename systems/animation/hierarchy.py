"""Hierarchy system: compose local transforms into world transforms for
every character group (see :mod:`game.anim.propagation`); esper's
iteration order plays no part."""
from __future__ import annotations

import esper

from game.anim import propagation
from game.anim.pose_store import PoseStore
from systems import stages


class HierarchySystem(esper.Processor):
    """Local -> world for every character group of a store."""

    STAGE = stages.PROPAGATE

    def __init__(self, store: PoseStore, reference: bool = False):
        self.store = store
        self.run = propagation.propagate_numpy if reference else propagation.propagate

    def process(self, dt: float) -> None:
        for group in self.store:
            if group.count:
                self.run(group)
