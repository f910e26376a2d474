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

    def __init__(self, store: PoseStore, reference: bool | None = None):
        """``reference``: None the switch of game/anim/backend.py (numpy
        until the compiled kernels are ready, asked every step), True numpy,
        False the compiled kernel."""
        self.store = store
        self.reference = reference

    def process(self, dt: float) -> None:
        for group in self.store:
            if group.count:
                propagation.update(group, reference=self.reference)
