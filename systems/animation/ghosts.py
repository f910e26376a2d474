"""Ghost system: the first character's ghosts (onion skin), see
:mod:`game.anim.ghosts`.  Reads the ghost keys of the step's presses (the
``ghosts.*`` bindings of game/ui/bindings.py: on / off, fewer / more, a
smaller / larger step, frames / seconds; changing the count or the step
shows the ghosts), then has them posed at the first character's time,
through the same sampling and propagation as the characters (when first
read after the step: once a frame, however many steps it ran).  It runs after the
root-motion system, so in place the ghosts are held where the character
is.  The ghosts live in ``store.ghosts``, apart from the character groups.
"""
from __future__ import annotations

from typing import Callable

import esper

from components.view.input_state import InputState
from game.anim.ghosts import Ghosts
from game.anim.pose_store import CharacterSlot, PoseStore
from game.ui import bindings
from systems import stages

# key -> action, for the keys this system applies
ACTIONS = bindings.actions_by_key(("ghosts.toggle", "ghosts.fewer", "ghosts.more",
                                   "ghosts.step_down", "ghosts.step_up", "ghosts.unit"))


class GhostSystem(esper.Processor):
    """Applies the ghost keys to ``store.ghosts`` and poses the ghosts of the
    character ``source()`` names (its slot; None: no character, no ghosts)."""

    STAGE = stages.AFTER_PROPAGATION

    def __init__(self, store: PoseStore, input_state: InputState | None = None,
                 source: Callable[[], CharacterSlot | None] | None = None,
                 reference: bool | None = None):
        """``reference`` as for the animation systems (the kernel choice)."""
        self.store = store
        if store.ghosts is None:
            store.ghosts = Ghosts()
        self.input = input_state
        self.source = source if source is not None else (lambda: None)
        self.reference = reference

    @property
    def ghosts(self) -> Ghosts:
        return self.store.ghosts

    def process(self, dt: float) -> None:
        slot = self.source()
        if self.input is not None:
            for key in self.input.pressed:
                if key in ACTIONS:
                    self.apply(ACTIONS[key], slot)
        if not self.ghosts.settings.shown or slot is None or not slot.alive:
            self.ghosts.hide()
            return
        self.ghosts.request(slot.group, slot.row, self.store.in_place, self.reference)

    def apply(self, action: str, slot: CharacterSlot | None = None) -> None:
        """One ghost key's action on the settings (``slot``: the character
        whose clip's frame interval converts frames and seconds)."""
        ghosts = self.ghosts
        settings = ghosts.settings
        if action == "ghosts.toggle":
            settings = settings.toggled()
        elif action in ("ghosts.fewer", "ghosts.more"):
            settings = settings.counted(1 if action == "ghosts.more" else -1)
        elif action in ("ghosts.step_down", "ghosts.step_up"):
            settings = settings.stepped(1 if action == "ghosts.step_up" else -1)
        elif action == "ghosts.unit":
            frame_seconds = 1.0 / 30.0
            if slot is not None and slot.alive:
                frame_seconds = float(slot.group.library.frame_seconds[slot.group.clip[slot.row]])
            settings = settings.switched(frame_seconds)
        ghosts.settings = settings
