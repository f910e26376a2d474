"""``--export-poses``: world poses of a clip at given times, as JSON.

Posed by :func:`game.anim.posing.pose_at` (the kernels the characters use):
one row per requested time, times clamped to [0, duration] (no looping).  Positions are in the model's own units and axes (the transform
above the skeleton included); rotations are unit quaternions w, x, y, z with
w >= 0.  Hidden FBX helper joints are left out; parents refer to the
exported list.
"""
from __future__ import annotations

import json
import os

import numpy as np

from game.anim import posing
from game.anim.clip_library import ClipLibrary
from game.core import vqs
from game.core.errors import ModelError, OutputError
from game.core.model import Model


def sample_world(model: Model, clip: int, times: list[float]) -> tuple[np.ndarray, list[float]]:
    """World matrices (T, J, 4, 4) at ``times`` (clamped) and the clamped times."""
    duration = model.clips[clip].duration if clip >= 0 else 0.0
    clamped = [min(max(float(t), 0.0), duration) for t in times]
    library = ClipLibrary.for_model(model)
    index = clip if clip >= 0 else library.clip_count          # no clip: the rest pose
    return posing.pose_at(model, index, clamped, library).world.copy(), clamped


def export_poses(model: Model, clip: int, times: list[float]) -> dict:
    skeleton = model.skeleton
    visible = skeleton.visible_indices()
    if len(visible) == 0:
        raise ModelError(model.source, "has no joints to export (a static model)")
    world, clamped = sample_world(model, clip, times)
    world = world[:, visible]
    _, rotations, _, _ = vqs.from_matrix(world)
    position_of = {int(j): k for k, j in enumerate(visible)}
    parents = [position_of.get(skeleton.visible_parent(int(j)), -1) for j in visible]
    return {
        "source": os.path.basename(model.source),
        "clip": model.clips[clip].name if clip >= 0 else None,
        "duration": model.clips[clip].duration if clip >= 0 else 0.0,
        "times": clamped,
        "joints": [skeleton.names[j] for j in visible],
        "parents": parents,
        "world_positions": world[..., :3, 3].tolist(),
        "world_rotations": rotations.tolist(),
    }


def write_json(data: dict, out: str) -> None:
    text = json.dumps(data)
    if out == "-":
        print(text)
        return
    try:
        with open(out, "w") as handle:
            handle.write(text + "\n")
    except OSError as exc:
        raise OutputError(out, f"cannot write the pose file ({exc.strerror})") from exc
