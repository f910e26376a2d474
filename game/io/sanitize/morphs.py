"""Sanitising the morph targets of a model's meshes (their clips' weight
tracks are checked with the other tracks, :mod:`game.io.sanitize.tracks`).

Raise ``ModelError`` unless each mesh's ``morph_positions`` and
``morph_normals`` are (T, V, 3) and ``morph_defaults`` (T,) for its T
``morph_names`` and V vertices.  Repair, with a warning: NaN/inf or huge
deltas become 0 (that vertex does not move with that target), NaN/inf
default weights become 0.  Arrays that change are replaced; clean arrays
stay the very same objects (float32).
"""
from __future__ import annotations

import numpy as np

from game.core.errors import ModelError
from game.core.model import Model
from game.io.sanitize.notes import Notes
from game.io.sanitize.numeric import HUGE


def repair_targets(model: Model, notes: Notes) -> bool:
    """Check and repair every mesh's morph targets in place; True if any changed."""
    changed = False
    for m, mesh in enumerate(model.meshes):
        label = f"mesh '{mesh.name or m}'"
        count, vertices = len(mesh.morph_names), len(mesh.vertices)
        for name in ("morph_positions", "morph_normals"):
            array = np.asarray(getattr(mesh, name))
            if count == 0 and array.size == 0:
                continue
            if array.shape != (count, vertices, 3):
                raise ModelError(model.source, f"{label}: {name} must be ({count}, {vertices}, 3) "
                                               f"for its {count} targets, got {array.shape}")
            wide = array.astype(np.float64, copy=False)
            bad = (~np.isfinite(wide) | (np.abs(wide) > HUGE)).any(axis=-1, keepdims=True)
            if array.dtype != np.float32 or bad.any():
                fixed = np.where(bad, 0.0, array).astype(np.float32)
                setattr(mesh, name, fixed)
                changed = True
                if bad.any():
                    what = "position" if name == "morph_positions" else "normal"
                    notes.add(f"{label}: {int(bad.sum())} morph {what} deltas with "
                              "NaN/inf or huge values set to 0")
        defaults = np.asarray(mesh.morph_defaults)
        if defaults.shape != (count,):
            raise ModelError(model.source, f"{label}: morph_defaults must have {count} weights, "
                                           f"got {defaults.shape}")
        if count and (defaults.dtype != np.float32 or not np.isfinite(defaults).all()):
            if not np.isfinite(defaults).all():
                notes.add(f"{label}: {int((~np.isfinite(defaults)).sum())} default morph weights "
                          "with NaN/inf set to 0")
            mesh.morph_defaults = np.nan_to_num(defaults, nan=0.0, posinf=0.0,
                                                neginf=0.0).astype(np.float32)
            changed = True
    return changed
