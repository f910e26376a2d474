"""``--export-poses``: world poses of a clip at given times, as JSON.

Posed by :func:`game.anim.posing.pose_at` (the kernels the characters use):
one row per requested time, times clamped to [0, duration] (no looping).  Positions are in the model's own units and axes (the transform
above the skeleton included); rotations are unit quaternions w, x, y, z with
w >= 0.  Hidden FBX helper joints are left out; parents refer to the
exported list.

The object written::

    {"source", "clip", "duration", "times": [time],
     "joints": [joint], "parents": [joint],
     "world_positions": [time][joint][x, y, z],
     "world_rotations": [time][joint][w, x, y, z]}

With ``--vertices`` (``vertices=True``) it also holds ``"meshes"``, one
entry per mesh of the model, in the model's order::

    {"name", "node", "vertex_count",
     "weights_names": [target],          # the morph targets' names (the index where unnamed)
     "weights": [time][target],          # their weights at each time
     "vertices": [time][vertex][x, y, z],
     "world_positions": [time][vertex][x, y, z],   # the same as "vertices", under the joints' key
     "normals": [time][vertex][x, y, z],  # unit length (0, 0, 0 where the file has none)
     "faces": [triangle][a, b, c]}        # indices into "vertices"

Vertices are the mesh's own, in the order the importer gives them (libassimp
6 renumbers an indexed glTF primitive's vertices in the order its triangles
first use them; the triangles keep the file's order, so ``faces`` matches
them to another reader's vertices), morphed (``v + sum_t w_t *
delta_t`` in the mesh's node space), then skinned (linear blend skinning
with the joint palette ``world @ offset``, up to 4 influences per vertex,
the largest, renormalised, as the viewer draws them) or, for a mesh without
bones, moved by its node (the joint it hangs from, or its rest world
matrix): :func:`game.anim.skinning.deform_mesh`, float64.  World space,
the model's units and axes, like ``world_positions``.  Weights follow the
clip's weight tracks (linear between keys, the end keys held outside them;
a target the clip does not animate keeps its default weight).  A model with
meshes but no joints can be exported with ``--vertices`` (its joint lists
are then empty); ``--vertices`` on a model without meshes is an error.
"""
from __future__ import annotations

import json
import os

import numpy as np

from game.anim import posing, skinning
from game.anim.clip_library import ClipLibrary
from game.core import vqs
from game.core.errors import ModelError, OutputError
from game.core.model import Model


def sample_pose(model: Model, clip: int, times: list[float]):
    """World matrices (T, J, 4, 4), morph weights (T, S) (float64) at
    ``times`` (clamped to the clip), and the clamped times."""
    duration = model.clips[clip].duration if clip >= 0 else 0.0
    clamped = [min(max(float(t), 0.0), duration) for t in times]
    library = ClipLibrary.for_model(model)
    index = clip if clip >= 0 else library.clip_count          # no clip: the rest pose
    group = posing.pose_at(model, index, clamped, library)
    return group.world.copy(), group.weights.copy(), clamped


def sample_world(model: Model, clip: int, times: list[float]) -> tuple[np.ndarray, list[float]]:
    """World matrices (T, J, 4, 4) at ``times`` (clamped) and the clamped times."""
    world, _, clamped = sample_pose(model, clip, times)
    return world, clamped


def export_poses(model: Model, clip: int, times: list[float], vertices: bool = False) -> dict:
    """The JSON object of the module doc (``"meshes"`` with ``vertices``)."""
    skeleton = model.skeleton
    visible = skeleton.visible_indices()
    if vertices and not model.meshes:
        raise ModelError(model.source, "has no meshes: --vertices has no vertices to export "
                                       "(leave it out to export the joints)")
    if len(visible) == 0 and not vertices:
        raise ModelError(model.source, "has no joints to export (a static model)")
    world, weights, clamped = sample_pose(model, clip, times)
    shown = world[:, visible]
    rotations = vqs.from_matrix(shown)[1] if len(visible) else np.zeros((len(clamped), 0, 4))
    position_of = {int(j): k for k, j in enumerate(visible)}
    parents = [position_of.get(skeleton.visible_parent(int(j)), -1) for j in visible]
    data = {
        "source": os.path.basename(model.source),
        "clip": model.clips[clip].name if clip >= 0 else None,
        "duration": model.clips[clip].duration if clip >= 0 else 0.0,
        "times": clamped,
        "joints": [skeleton.names[j] for j in visible],
        "parents": parents,
        "world_positions": shown[..., :3, 3].tolist(),
        "world_rotations": rotations.tolist(),
    }
    if vertices:
        data["meshes"] = export_meshes(model, world, weights)
    return data


def export_meshes(model: Model, world: np.ndarray, weights: np.ndarray) -> list[dict]:
    """Per mesh, its entry of ``"meshes"`` (see the module doc) for the poses
    ``world (T, J, 4, 4)`` and morph weights ``weights (T, S)``."""
    bases = model.morph_bases()
    out = []
    for m, mesh in enumerate(model.meshes):
        own = weights[:, bases[m]:bases[m + 1]]
        influences = skinning.pack_weights(mesh)[:2]
        posed = [skinning.deform_mesh(mesh, world[k], own[k], influences=influences)
                 for k in range(len(world))]                     # one pose per time
        out.append({
            "name": mesh.name,
            "node": mesh.node_name,
            "vertex_count": len(mesh.vertices),
            "weights_names": [name or str(t) for t, name in enumerate(mesh.morph_names)],
            "weights": own.tolist(),
            "vertices": [p.tolist() for p, _ in posed],
            "world_positions": [p.tolist() for p, _ in posed],    # the same (the name issue 15 asks for)
            "normals": [n.tolist() for _, n in posed],
            "faces": np.asarray(mesh.faces, np.int64).tolist(),
        })
    return out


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
