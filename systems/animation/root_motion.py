"""Root-motion system: with ``store.in_place`` on, characters walk on the spot.

After the hierarchy system, each character is moved horizontally (world x
and z; y is up) so that its motion root stays where it was when in-place
began for it (``CharacterGroup.hold``, set at the first in-place step: the
toggle, or the spawn of a character while it is on): every joint's world
translation loses the motion root's horizontal travel since then.  So
turning it on never moves anything, and neither a loop wrap nor a clip
change moves the character; vertical motion (jumps, crouches) and all
rotations are kept.  Turning it off shows the root where the clip has it.

The motion root of a clip is its shallowest joint whose translation keys
really vary (a constant baked track, such as Blender's ``Armature`` node,
does not count), else the skeleton's first root.  The key ``Y`` toggles it
(read from the step's key presses).
"""
from __future__ import annotations

import esper
import numpy as np

from components.view.input_state import InputState
from game.anim.pose_store import CharacterGroup, PoseStore

PRIORITY = 9            # after hierarchy (10), before anything reads world poses
KEY = "Y"
STILL = 1e-6            # a track moving less than this (relative to its size) is constant


def motion_roots(group: CharacterGroup) -> np.ndarray:
    """(clips + 1,) motion-root joint per clip index of the group's library (cached)."""
    cached = group.__dict__.get("motion_roots")
    if cached is not None:
        return cached
    parents = group.model.skeleton.parents
    depth = np.zeros(len(parents), np.int64)
    for j, p in enumerate(parents):              # parents come first
        depth[j] = depth[p] + 1 if p >= 0 else 0
    fallback = int(np.flatnonzero(parents < 0)[0]) if len(parents) else 0
    roots = []
    for tracks_t, _, _ in group.library.animated:
        moving = [int(tracks_t.joints[k]) for k in range(len(tracks_t.joints)) if _moves(tracks_t, k)]
        roots.append(min(moving, key=lambda j: depth[j]) if moving else fallback)
    group.__dict__["motion_roots"] = cached = np.array(roots, np.int64)
    return cached


def _moves(tracks, k: int) -> bool:
    """Whether translation track k's keys differ by more than STILL of their size."""
    values = tracks.values[tracks.start[k]:tracks.hi[k] + 2]
    return bool(np.ptp(values, axis=0).max() > STILL * (1.0 + np.abs(values).max()))


def hold_in_place(group: CharacterGroup) -> None:
    """Hold every character's motion root over ``group.hold`` (set where still NaN)."""
    n = group.count
    if n == 0 or group.joint_count == 0:
        return
    roots = motion_roots(group)[group.clip]
    position = group.world[np.arange(n), roots, :3, 3].astype(np.float64)
    fresh = np.isnan(group.hold[:, 0])
    group.hold[fresh] = position[fresh]
    offset = position - group.hold
    offset[:, 1] = 0.0
    group.world[:, :, :3, 3] -= offset[:, None, :].astype(group.world.dtype)


def release(group: CharacterGroup) -> None:
    """Forget where the characters are held (in place turned off)."""
    group.hold[:] = np.nan


class RootMotionSystem(esper.Processor):
    """Toggles ``store.in_place`` on ``Y`` and applies it to every group."""

    def __init__(self, store: PoseStore, input_state: InputState | None = None):
        self.store = store
        self.input = input_state

    def process(self, dt: float) -> None:
        if self.input is not None and self.input.pressed.count(KEY) % 2:
            self.store.in_place = not self.store.in_place
        for group in self.store:
            if self.store.in_place:
                hold_in_place(group)
            elif not np.isnan(group.hold[:, 0]).all():
                release(group)
