"""Root motion in place, as pure functions of a character group.

With ``store.in_place`` on, characters walk on the spot: after
propagation, each character is moved horizontally (world x
and z; y is up) so that its motion root stays where it was when in-place
began for it (``CharacterGroup.hold``, set at the first in-place step: the
toggle, or the spawn of a character while it is on): every joint's world
translation loses the motion root's horizontal travel since then.  So
turning it on never moves anything, and neither a loop wrap nor a clip
change moves the character; vertical motion (jumps, crouches) and all
rotations are kept.  Turning it off shows the root where the clip has it.

The motion root of a clip is its shallowest joint whose translation keys
really vary (a constant baked track, such as Blender's ``Armature`` node,
does not count), else the skeleton's first root.  The root-motion system
(:mod:`systems.animation.root_motion`) applies it after propagation.
"""
from __future__ import annotations

import numpy as np

from game.anim.pose_store import CharacterGroup
from game.core.topology import depths

STILL = 1e-6            # a track moving less than this (relative to its size) is constant


def motion_roots(group: CharacterGroup) -> np.ndarray:
    """(clips + 1,) motion-root joint per clip index of the group's library (cached)."""
    if group.motion_roots is not None:
        return group.motion_roots
    parents = group.model.skeleton.parents
    depth = depths(parents)
    fallback = int(np.flatnonzero(parents < 0)[0]) if len(parents) else 0
    roots = []
    for tracks_t, _, _ in group.library.animated:
        moving = [int(tracks_t.joints[k]) for k in range(len(tracks_t.joints)) if _moves(tracks_t, k)]
        roots.append(min(moving, key=lambda j: depth[j]) if moving else fallback)
    group.motion_roots = np.array(roots, np.int64)
    return group.motion_roots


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


def held_in_place(points: np.ndarray, root_points: np.ndarray, hold: np.ndarray) -> np.ndarray:
    """Points as they are shown in place (e.g. a joint's motion trail).

    ``points`` (n, 3): world positions (world units, y up) of a joint at n
    moments; ``root_points`` (n, 3): the motion root's world positions at the
    same moments; ``hold`` (3,): where the root is held (``group.hold`` of
    the row, or the root's position now before in-place began for it).
    Returns a new (n, 3) array: each point minus the root's travel from
    ``hold`` at its moment, in x and z only (y, vertical motion, is kept),
    as :func:`hold_in_place` moves the posed joints.
    """
    offset = np.asarray(root_points) - np.asarray(hold)
    offset[..., 1] = 0.0
    return np.asarray(points) - offset


def release(group: CharacterGroup) -> None:
    """Forget where the characters are held (in place turned off)."""
    group.hold[:] = np.nan
