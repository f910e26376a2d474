"""The shape the animation-stage systems share: one step on every character
group of a pose store that has characters, with the kernel choice given once."""
from __future__ import annotations

import esper

from game.anim.pose_store import CharacterGroup, PoseStore


class GroupSystem(esper.Processor):
    """Runs :meth:`step` on every non-empty group of ``store`` each process."""

    def __init__(self, store: PoseStore, reference: bool | None = None):
        """``reference``: None the switch of game/anim/backend.py (numpy
        until the compiled kernels are ready, asked every step), True numpy,
        False the compiled kernels."""
        self.store = store
        self.reference = reference

    def process(self, dt: float) -> None:
        for group in self.store:
            if group.count:
                self.step(group, dt)

    def step(self, group: CharacterGroup, dt: float) -> None:
        raise NotImplementedError
