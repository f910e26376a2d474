"""``--export-poses``: world poses of a clip at given times, as JSON.

Sampled through the real world and systems: one paused character per
requested time, times clamped to [0, duration] (no looping), one step with
``dt = 0``.  Positions are in the model's own units and axes (the transform
above the skeleton included); rotations are unit quaternions w, x, y, z with
w >= 0.  Hidden FBX helper joints are left out; parents refer to the
exported list.
"""
from __future__ import annotations

import json
import os

import numpy as np

from game.core import vqs
from game.core.errors import ModelError
from game.core.model import Model
from game.app.world import World


def sample_world(model: Model, clip: int, times: list[float]) -> tuple[np.ndarray, list[float]]:
    """World matrices (T, J, 4, 4) at ``times`` (clamped) and the clamped times."""
    duration = model.clips[clip].duration if clip >= 0 else 0.0
    clamped = [min(max(float(t), 0.0), duration) for t in times]
    world = World()
    try:
        for seconds in clamped:
            world.spawn(model, clip if clip >= 0 else None, seconds=seconds, loop=False)
        world.step(0.0)
        group = world.store.group_for(model)
        return group.world.copy(), clamped
    finally:
        world.close()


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
        raise ModelError(out, f"cannot write the pose file ({exc.strerror})") from exc
