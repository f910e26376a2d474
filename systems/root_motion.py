"""Root-motion system: with ``store.in_place`` on, characters walk on the spot.

After the hierarchy system, each character is moved back horizontally
(world x and z; y is up) so that its motion root stays over its placement's
origin: every joint's world translation loses the horizontal offset of the
motion root from the placement.  Vertical motion (jumps, crouches) and all
rotations are kept.  The motion root of a clip is its shallowest joint with
an animated translation (for a BVH the hips), else the skeleton's first
root.  The key ``Y`` toggles it (read from the step's key presses).
"""
from __future__ import annotations

import esper
import numpy as np

from components.input_state import InputState
from game.pose_store import CharacterGroup, PoseStore

PRIORITY = 9            # after hierarchy (10), before anything reads world poses
KEY = "Y"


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
        moving = tracks_t.joints
        roots.append(int(moving[np.argmin(depth[moving])]) if len(moving) else fallback)
    group.__dict__["motion_roots"] = cached = np.array(roots, np.int64)
    return cached


def hold_in_place(group: CharacterGroup) -> None:
    """Subtract each character's horizontal motion-root offset from its world poses."""
    n = group.count
    if n == 0 or group.joint_count == 0:
        return
    roots = motion_roots(group)[group.clip]
    offset = group.world[np.arange(n), roots, :3, 3] - group.placement[:, :3, 3]
    offset[:, 1] = 0.0
    group.world[:, :, :3, 3] -= offset[:, None, :].astype(group.world.dtype)


class RootMotionSystem(esper.Processor):
    """Toggles ``store.in_place`` on ``Y`` and applies it to every group."""

    def __init__(self, store: PoseStore, input_state: InputState | None = None):
        self.store = store
        self.input = input_state

    def process(self, dt: float) -> None:
        if self.input is not None and self.input.pressed.count(KEY) % 2:
            self.store.in_place = not self.store.in_place
        if self.store.in_place:
            for group in self.store:
                hold_in_place(group)
