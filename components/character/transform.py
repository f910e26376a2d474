"""A joint's local transform and its world transform, as views onto packed rows.

Both read the character's current values from its :class:`CharacterGroup`
(see ``game/anim/pose_store.py``).  ``Transform`` is the local VQS (translation,
rotation w-x-y-z, uniform scale) that the animation system writes;
``WorldTransform`` is written only by the hierarchy system.
"""
from __future__ import annotations

import numpy as np

from game.core import vqs


class _JointRow:
    """Joint ``joint`` of the character in ``slot`` (a row of its group)."""

    __slots__ = ("slot", "joint")

    def __init__(self, slot, joint: int):
        self.slot = slot
        self.joint = joint


class Transform(_JointRow):
    """Local VQS of joint ``joint`` of the character in ``slot``."""

    __slots__ = ()

    @property
    def translation(self) -> np.ndarray:
        return self.slot.group.local_t[self.slot.row, self.joint].copy()

    @translation.setter
    def translation(self, value) -> None:
        self.slot.group.local_t[self.slot.row, self.joint] = value

    @property
    def rotation(self) -> np.ndarray:
        """Unit quaternion, w, x, y, z."""
        return self.slot.group.local_q[self.slot.row, self.joint].copy()

    @rotation.setter
    def rotation(self, value) -> None:
        self.slot.group.local_q[self.slot.row, self.joint] = vqs.quat_normalize(value)

    @property
    def scale(self) -> float:
        return float(self.slot.group.local_s[self.slot.row, self.joint])

    @scale.setter
    def scale(self, value: float) -> None:
        self.slot.group.local_s[self.slot.row, self.joint] = value

    def vqs(self):
        return self.translation, self.rotation, self.scale


class WorldTransform(_JointRow):
    """World transform of a joint (read-only; the hierarchy system writes it)."""

    __slots__ = ()

    @property
    def matrix(self) -> np.ndarray:
        """4x4, column vectors."""
        return self.slot.group.world[self.slot.row, self.joint].copy()

    @property
    def translation(self) -> np.ndarray:
        return self.matrix[:3, 3].copy()

    @property
    def rotation(self) -> np.ndarray:
        """Unit quaternion w, x, y, z (w >= 0) of the closest VQS."""
        return vqs.from_matrix(self.matrix)[1]

    @property
    def scale(self) -> float:
        return float(vqs.from_matrix(self.matrix)[2])
