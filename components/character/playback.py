"""Playback state of a character, as a view onto its row in the group."""
from __future__ import annotations


class Playback:
    """Clip, time in seconds, speed, playing/paused, loop/clamp of one character.

    ``clip`` is an index into the model's clips, or the library's
    ``clip_count`` for the rest pose (``rest`` tells which).  ``seconds``
    runs over [0, duration].
    """

    __slots__ = ("slot",)

    def __init__(self, slot):
        self.slot = slot

    def _get(self, name):
        return getattr(self.slot.group, name)[self.slot.row]

    def _set(self, name, value) -> None:
        getattr(self.slot.group, name)[self.slot.row] = value

    clip = property(lambda self: int(self._get("clip")), lambda self, v: self._set("clip", v))
    seconds = property(lambda self: float(self._get("seconds")), lambda self, v: self._set("seconds", v))
    speed = property(lambda self: float(self._get("speed")), lambda self, v: self._set("speed", v))
    playing = property(lambda self: bool(self._get("playing")), lambda self, v: self._set("playing", v))
    loop = property(lambda self: bool(self._get("loop")), lambda self, v: self._set("loop", v))

    @property
    def duration(self) -> float:
        return float(self.slot.group.library.durations[self.clip])

    @property
    def rest(self) -> bool:
        return self.clip == self.slot.group.library.clip_count


class Character:
    """Marks a character entity: its slot and its joint entities (parent-first)."""

    __slots__ = ("slot", "joints")

    def __init__(self, slot, joints: list[int]):
        self.slot = slot
        self.joints = joints
