"""What the renderer keeps per character group, and when it is built again.

A :class:`PerGroup` maps each :class:`~game.anim.pose_store.CharacterGroup`
of the store to a value built from it (GPU meshes, the skeleton's drawing
data).  It is keyed by ``id(group)`` but remembers the group itself (a weak
reference: the cache never keeps a group alive), so a new group that reuses
the id of a freed one gets a value of its own instead of the old model's.
Values of groups that left the store are dropped (and released: GL buffers
freed) by :meth:`PerGroup.prune`.  Nothing is written onto the groups.

No GL here: the values' ``release`` does the freeing.
"""
from __future__ import annotations

import weakref
from typing import Callable, Generic, Iterable, TypeVar

Value = TypeVar("Value")


class _Entry(Generic[Value]):
    """One cached value and the group it was built for (weakly held)."""

    __slots__ = ("group", "value")

    def __init__(self, group, value: Value):
        self.group = weakref.ref(group)
        self.value = value

    def belongs_to(self, group) -> bool:
        return self.group() is group


class PerGroup(Generic[Value]):
    """``build(group)`` once per group object; ``release(value)`` when it goes.

    :meth:`get` rebuilds when the cached value was built for another group
    (``cached.group is not group``: the id was reused); :meth:`prune`
    forgets every group that is no longer among the given ones.
    """

    def __init__(self, build: Callable[[object], Value], release: Callable[[Value], None] | None = None):
        self.build = build
        self.release = release
        self._entries: dict[int, _Entry[Value]] = {}
        self.builds = 0                  # values built so far (tests, diagnostics)

    def get(self, group) -> Value:
        """The value for ``group``, built now if it has none (or a stale one)."""
        key = id(group)
        entry = self._entries.get(key)
        if entry is not None and entry.belongs_to(group):
            return entry.value
        if entry is not None:
            self._drop(key)              # another group's value under a reused id
        value = self.build(group)
        self.builds += 1
        self._entries[key] = _Entry(group, value)
        return value

    def prune(self, groups: Iterable) -> None:
        """Drop (and release) the values of groups not in ``groups`` (the store)."""
        alive = {id(group): group for group in groups}
        for key, entry in list(self._entries.items()):
            if key not in alive or not entry.belongs_to(alive[key]):
                self._drop(key)

    def clear(self) -> None:
        """Drop (and release) every value."""
        for key in list(self._entries):
            self._drop(key)

    def __len__(self) -> int:
        return len(self._entries)

    def _drop(self, key: int) -> None:
        entry = self._entries.pop(key)
        if self.release is not None:
            self.release(entry.value)
