"""Root-motion system: with ``store.in_place`` on, characters walk on the
spot (see :mod:`game.anim.root_motion`).  The key ``Y`` toggles it (read from
the step's key presses); it runs after propagation, before anything reads
world poses."""
from __future__ import annotations

import esper
import numpy as np

from components.view.input_state import InputState
from game.anim import root_motion
from game.anim.pose_store import PoseStore
from game.ui.bindings import IN_PLACE_KEY as KEY  # "playback.in_place" of the binding table
from systems import stages


class RootMotionSystem(esper.Processor):
    """Toggles ``store.in_place`` on ``Y`` and applies it to every group."""

    STAGE = stages.AFTER_PROPAGATION

    def __init__(self, store: PoseStore, input_state: InputState | None = None):
        self.store = store
        self.input = input_state

    def process(self, dt: float) -> None:
        if self.input is not None and self.input.pressed.count(KEY) % 2:
            self.store.in_place = not self.store.in_place
        for group in self.store:
            if self.store.in_place:
                root_motion.hold_in_place(group)
            elif not np.isnan(group.hold[:, 0]).all():
                root_motion.release(group)
