"""Checks on loaded animation data that ``--info`` reports."""
from __future__ import annotations

import numpy as np

from game.model import Clip, Model


def sign_flips(clip: Clip) -> dict[int, int]:
    """Per joint, how many consecutive rotation keys have a negative dot
    product (q and -q: the same rotation, stored with opposite signs)."""
    tracks = clip.rotation
    if len(tracks.times) < 2:
        return {}
    dots = np.einsum("ki,ki->k", tracks.values[:-1], tracks.values[1:])
    inside = np.ones(len(dots), bool)
    inside[tracks.offsets[1:-1] - 1] = False          # pairs across two tracks
    flips = np.flatnonzero((dots < 0) & inside)
    track = np.searchsorted(tracks.offsets, flips, side="right") - 1
    joints, counts = np.unique(tracks.joints[track], return_counts=True)
    return {int(j): int(c) for j, c in zip(joints, counts)}


def unanimated_joints(model: Model) -> list[int]:
    """Visible joints that no clip animates (they keep their rest transform)."""
    animated = set()
    for clip in model.clips:
        animated.update(int(j) for j in clip.animated_joints())
    skeleton = model.skeleton
    return [j for j in skeleton.visible_indices() if j not in animated]
