"""Hand-built models for tests: small skeletons and clips without files."""
from __future__ import annotations

import numpy as np

from game.core import vqs
from game.core.model import Clip, Model, Skeleton, TrackSet


def skeleton(parents, translations, rotations=None, scales=None, names=None, root_base=None):
    """A Skeleton from per-joint rest VQS (rotations w, x, y, z)."""
    count = len(parents)
    t = np.asarray(translations, dtype=np.float64).reshape(count, 3)
    q = np.tile([1.0, 0, 0, 0], (count, 1)) if rotations is None else vqs.quat_normalize(rotations)
    s = np.ones(count) if scales is None else np.asarray(scales, dtype=np.float64)
    base = np.tile(np.eye(4), (count, 1, 1))
    if root_base is not None:
        base[:] = root_base
    parents = np.asarray(parents, dtype=np.int32)
    has_child = np.zeros(count, bool)
    has_child[parents[parents >= 0]] = True
    return Skeleton(names=names or [f"j{i}" for i in range(count)], parents=parents,
                    rest_translation=t, rest_rotation=q, rest_scale=s,
                    rest_matrix=vqs.to_matrix((t, q, s)), root_base=base,
                    hidden=np.zeros(count, bool), end_site=~has_child,
                    rest_nonuniform=np.zeros(count, bool))


def tracks(per_joint: dict, width: int) -> TrackSet:
    """TrackSet from {joint: (times, values)}."""
    if not per_joint:
        return TrackSet.empty(width)
    joints = sorted(per_joint)
    times = [np.asarray(per_joint[j][0], dtype=np.float64) for j in joints]
    values = [np.asarray(per_joint[j][1], dtype=np.float64).reshape(len(times[k]), width)
              for k, j in enumerate(joints)]
    counts = [len(t) for t in times]
    return TrackSet(np.array(joints, dtype=np.int32),
                    np.concatenate([[0], np.cumsum(counts)]).astype(np.int64),
                    np.concatenate(times), np.concatenate(values))


def clip(duration, translation=None, rotation=None, scale=None, name="clip"):
    return Clip(name=name, duration=duration, ticks_per_second=25.0,
                ticks_per_second_defaulted=False,
                translation=tracks(translation or {}, 3),
                rotation=tracks(rotation or {}, 4),
                scale=tracks(scale or {}, 1))


def model(skel, clips=(), source="test"):
    return Model(source=source, skeleton=skel, clips=list(clips), meshes=[])


def axis_angle(axis, degrees):
    """Quaternion (w, x, y, z) rotating ``degrees`` about ``axis``."""
    axis = np.asarray(axis, dtype=np.float64)
    axis = axis / np.linalg.norm(axis)
    half = np.radians(degrees) / 2
    return np.concatenate([[np.cos(half)], np.sin(half) * axis])
