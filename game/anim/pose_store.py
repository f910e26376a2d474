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

from game.anim.clip_library import ClipLibrary
from game.core.model import Model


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
    hierarchy system.  ``weights (n, S)``: each character's morph target
    weights, one per morph slot of the model (``Model.morph_bases``: every
    target of every mesh, meshes in order), written by the animation system
    (the mesh defaults where no clip animates a slot); ``fade_w`` the weights
    shown when the clip switched.  ``placement (n, 4, 4)`` puts each character in the
    world (identity by default).  Each attribute is a view of the first
    ``count`` rows of a buffer that grows by doubling; write into it in place.
    The pose arrays are ``dtype`` (float32 in the viewer and the crowd
    benchmark: half the memory traffic; float64 for exports and tests);
    playback times stay float64 so long sessions do not drift.
    """

    _FIELDS = {"clip": ((), np.int64), "seconds": ((), np.float64), "speed": ((), np.float64),
               "playing": ((), bool), "loop": ((), bool), "placement": ((4, 4), np.float64),
               # the playback clock (see game.anim.clock.advance)
               "origin": ((), np.float64), "ticks": ((), np.int64), "written": ((), np.float64),
               "anchor_speed": ((), np.float64), "anchor_clip": ((), np.int64),
               "anchor_loop": ((), bool),
               # crossfade (game.anim.crossfade): seconds since the switch and its length
               "fade_elapsed": ((), np.float64), "fade_duration": ((), np.float64),
               # root motion in place (game.anim.root_motion): where the motion root is held
               "hold": ((3,), np.float64)}

    def __init__(self, model: Model, library: ClipLibrary, dtype=np.float64):
        self.model = model
        self.dtype = np.dtype(dtype)
        self.library = library
        self.joint_count = j = model.skeleton.count
        self.morph_count = w = model.morph_count
        self.count = 0
        self.slots: list[CharacterSlot] = []
        self._shapes = {name: (shape, dtype) for name, (shape, dtype) in self._FIELDS.items()}
        self._shapes.update({"local_t": ((j, 3), dtype), "local_q": ((j, 4), dtype),
                             "local_s": ((j,), dtype), "world": ((j, 4, 4), dtype),
                             # the pose shown when the clip switched, faded out from
                             "fade_t": ((j, 3), dtype), "fade_q": ((j, 4), dtype),
                             "fade_s": ((j,), dtype),
                             "weights": ((w,), dtype), "fade_w": ((w,), dtype)})
        self._buffers = {name: np.zeros((0,) + shape, dtype) for name, (shape, dtype) in self._shapes.items()}
        # per-group state of the steps, declared here (nothing else is hung on a group)
        self.clock_dt: float | None = None    # game.anim.clock.advance: the dt of the last step
        self.levels = None                    # game.anim.propagation: depth levels (numpy reference)
        self.motion_roots = None              # game.anim.root_motion: the motion root per clip

    def __getattr__(self, name):
        buffers = self.__dict__.get("_buffers")
        if buffers is None or name not in buffers:
            raise AttributeError(name)
        return buffers[name][:self.count]

    def _reserve(self, rows: int) -> None:
        capacity = len(self._buffers["clip"])
        if rows <= capacity:
            return
        capacity = max(rows, 2 * capacity, 4)
        for name, (shape, dtype) in self._shapes.items():
            grown = np.empty((capacity,) + shape, dtype)    # add_rows writes every field of a new row
            grown[:self.count] = self._buffers[name][:self.count]
            self._buffers[name] = grown

    def add(self, clip: int, seconds: float = 0.0, speed: float = 1.0, playing: bool = True,
            loop: bool = True, placement: np.ndarray | None = None) -> CharacterSlot:
        """Append one character; its pose is NaN until the systems run."""
        return self.add_rows(1, clip, seconds, speed, playing, loop, placement)[0]

    def add_rows(self, count: int, clip: int, seconds: float = 0.0, speed: float = 1.0,
                 playing: bool = True, loop: bool = True,
                 placement: np.ndarray | None = None) -> list[CharacterSlot]:
        """Append ``count`` characters alike (as :meth:`add` each, in one
        go: the posing of many times at once); their slots."""
        self._reserve(self.count + count)
        rows = slice(self.count, self.count + count)
        values = {"clip": clip, "seconds": seconds, "speed": speed, "playing": playing,
                  "loop": loop, "placement": np.eye(4) if placement is None else placement,
                  "origin": seconds, "ticks": 0, "written": np.nan, "anchor_speed": np.nan,
                  "anchor_clip": -1, "anchor_loop": loop, "fade_elapsed": 0.0, "fade_duration": 0.0,
                  "hold": np.nan}
        for name, value in values.items():
            self._buffers[name][rows] = value
        for name in ("local_t", "local_q", "local_s", "world", "fade_t", "fade_q", "fade_s",
                     "weights", "fade_w"):
            self._buffers[name][rows] = np.nan
        slots = [CharacterSlot(self, row) for row in range(rows.start, rows.stop)]
        self.slots += slots
        self.count += count
        return slots

    def remove(self, slot: CharacterSlot) -> None:
        """Remove a character: the last row moves into its row."""
        row, last = slot.row, self.count - 1
        for buffer in self._buffers.values():
            buffer[row] = buffer[last]
        moved = self.slots.pop()
        if moved is not slot:
            moved.row = row
            self.slots[row] = moved
        slot.row = -1
        self.count = last


class PoseStore:
    """The character groups of one world, one per model, each with its library;
    poses in ``dtype`` (see :class:`CharacterGroup`); the world-wide
    crossfade length and root-motion switch; the ghosts, kept apart from
    the characters (iterating the store yields the character groups only)."""

    def __init__(self, dtype=np.float64, crossfade: float = 0.0):
        self.dtype = np.dtype(dtype)
        self.crossfade = crossfade      # seconds a clip switch blends over (0: cut)
        self.in_place = False           # root motion removed: characters walk on the spot
        self.groups: dict[int, CharacterGroup] = {}
        # the ghosts (onion skin) of the first character: a game.anim.ghosts.Ghosts, set by
        # the ghost system (systems/animation/ghosts.py); its rows are never among ``groups``
        self.ghosts = None

    def group_for(self, model: Model) -> CharacterGroup:
        key = id(model)
        if key not in self.groups:
            self.groups[key] = CharacterGroup(model, ClipLibrary.for_model(model), self.dtype)
        return self.groups[key]

    def __iter__(self):
        return iter(list(self.groups.values()))
