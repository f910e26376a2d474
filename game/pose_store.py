"""Packed per-character joint data of one world (structure of arrays).

Every character of one model lives in that model's :class:`CharacterGroup`:
row ``r`` of each array is one character, and joint ``j`` within a row
follows the skeleton's parent-first order.  Components are handles onto
rows (a :class:`CharacterSlot` and a joint index), so systems work on whole
arrays while a joint's components still read as its current values.
Removing a character moves the last row into its place and updates that
character's slot.
"""
from __future__ import annotations

import numpy as np

from game.clip_library import ClipLibrary
from game.model import Model


class CharacterSlot:
    """Where one character's data lives: ``group`` and its current ``row``."""

    def __init__(self, group: "CharacterGroup", row: int):
        self.group = group
        self.row = row

    @property
    def alive(self) -> bool:
        return self.row >= 0


class CharacterGroup:
    """All characters of one model in a world.

    Playback arrays ``(n,)``: ``clip`` (int; ``library.clip_count`` is the
    rest pose), ``seconds``, ``speed`` (negative plays backwards),
    ``playing`` and ``loop`` (bool; loop wraps, clamp holds the ends).
    Pose arrays: ``local_t (n, J, 3)``, ``local_q (n, J, 4)`` (w, x, y, z),
    ``local_s (n, J)``, and ``world (n, J, 4, 4)`` written only by the
    hierarchy system.  ``placement (n, 4, 4)`` puts each character in the
    world (identity by default).
    """

    _FIELDS = {"clip": ((), np.int64), "seconds": ((), np.float64), "speed": ((), np.float64),
               "playing": ((), bool), "loop": ((), bool), "placement": ((4, 4), np.float64)}

    def __init__(self, model: Model, library: ClipLibrary):
        self.model = model
        self.library = library
        self.joint_count = model.skeleton.count
        self.count = 0
        self.slots: list[CharacterSlot] = []
        j = self.joint_count
        self._pose_shapes = {"local_t": (j, 3), "local_q": (j, 4), "local_s": (j,),
                             "world": (j, 4, 4)}
        for name, (shape, dtype) in self._FIELDS.items():
            setattr(self, name, np.zeros((0,) + shape, dtype))
        for name, shape in self._pose_shapes.items():
            setattr(self, name, np.zeros((0,) + shape))

    def add(self, clip: int, seconds: float = 0.0, speed: float = 1.0, playing: bool = True,
            loop: bool = True, placement: np.ndarray | None = None) -> CharacterSlot:
        """Append one character; its pose is NaN until the systems run."""
        values = {"clip": clip, "seconds": seconds, "speed": speed, "playing": playing,
                  "loop": loop, "placement": np.eye(4) if placement is None else placement}
        for name, value in values.items():
            setattr(self, name, np.concatenate([getattr(self, name), np.asarray(value)[None]]))
        for name, shape in self._pose_shapes.items():
            setattr(self, name, np.concatenate([getattr(self, name), np.full((1,) + shape, np.nan)]))
        slot = CharacterSlot(self, self.count)
        self.slots.append(slot)
        self.count += 1
        return slot

    def remove(self, slot: CharacterSlot) -> None:
        """Remove a character: the last row moves into its row."""
        row, last = slot.row, self.count - 1
        for name in list(self._FIELDS) + list(self._pose_shapes):
            array = getattr(self, name)
            array[row] = array[last]
            setattr(self, name, array[:last].copy())
        moved = self.slots.pop()
        if moved is not slot:
            moved.row = row
            self.slots[row] = moved
        slot.row = -1
        self.count = last


class PoseStore:
    """The character groups of one world, one per model, each with its library."""

    def __init__(self):
        self.groups: dict[int, CharacterGroup] = {}

    def group_for(self, model: Model) -> CharacterGroup:
        key = id(model)
        if key not in self.groups:
            self.groups[key] = CharacterGroup(model, ClipLibrary(model))
        return self.groups[key]

    def __iter__(self):
        return iter(list(self.groups.values()))
