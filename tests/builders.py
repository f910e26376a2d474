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


# --- BVH text: a real file's motion edited by a test ------------------------------------------

def read_bvh(path):
    """(lines up to 'Frame Time:', {joint: {channel: column}}, frames (F, C) float64) of a BVH file."""
    with open(path) as handle:
        lines = handle.read().splitlines()
    motion = lines.index("MOTION")
    columns, column, joint = {}, 0, None
    for line in lines[:motion]:
        words = line.split()
        if words[:1] and words[0] in ("ROOT", "JOINT"):
            joint = words[1]
        elif words[:1] == ["CHANNELS"]:
            columns[joint] = {name: column + k for k, name in enumerate(words[2:])}
            column += int(words[1])
    frames = np.array([[float(v) for v in line.split()] for line in lines[motion + 3:] if line.strip()])
    return lines[:motion + 3], columns, frames


def write_bvh(path, head, frames) -> str:
    """Write ``head`` (:func:`read_bvh`'s lines) and ``frames`` as a BVH file; its path."""
    body = [" ".join(f"{v:.6f}" for v in row) for row in frames]
    with open(path, "w") as handle:
        handle.write("\n".join(head + body) + "\n")
    return str(path)


def edited_bvh(source, path, edit) -> str:
    """A copy of BVH ``source`` at ``path`` with ``edit(columns, frames)``
    applied to its motion (``columns[joint][channel]``: a channel's column)."""
    head, columns, frames = read_bvh(source)
    edit(columns, frames)
    return write_bvh(path, head, frames)
