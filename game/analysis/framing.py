"""How big a model is: the box the visible skeleton sweeps over a clip.

Computed without esper (so it can run in the loading thread), posed by
:func:`game.anim.posing.pose_at` through the same kernels as the characters.
"""
from __future__ import annotations

import numpy as np

from game.anim import posing
from game.anim.clip_library import ClipLibrary
from game.core.model import Model

MIN_SIZE = 1e-3


def _mesh_points(model: Model) -> np.ndarray:
    points = []
    for mesh in model.meshes:                  # non-finite vertices are dropped by the caller
        v = mesh.vertices.astype(np.float64)
        with np.errstate(all="ignore"):
            points.append(v @ mesh.node_matrix[:3, :3].T + mesh.node_matrix[:3, 3])
    return np.concatenate(points) if points else np.zeros((0, 3))


def sample_positions(model: Model, library: ClipLibrary, clip: int, samples: int = 64) -> np.ndarray:
    """World positions (samples, J, 3) of every joint at evenly spaced times of ``clip``."""
    duration = library.durations[clip]
    times = np.linspace(0.0, duration, samples if duration > 0 else 1)
    return posing.pose_at(model, clip, times, library).world[:, :, :3, 3].copy()


def skeleton_bounds(model: Model, library: ClipLibrary, clip: int,
                    positions: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) corners of the box around the visible joints over the
    clip (the rest pose when ``clip`` is the rest index) and the meshes as
    stored (so a skeleton whose joints all sit at one point still frames its
    mesh); a unit box around the origin when there is neither.
    ``positions``: the clip's :func:`sample_positions`, when the caller has them."""
    visible = model.skeleton.visible_indices()
    points = _mesh_points(model)
    if len(visible):
        if positions is None:
            positions = sample_positions(model, library, clip)
        points = np.concatenate([positions[:, visible].reshape(-1, 3), points])
    points = points[np.all(np.isfinite(points), axis=1)]
    if len(points) == 0:
        return np.full(3, -0.5), np.full(3, 0.5)
    low, high = points.min(axis=0), points.max(axis=0)
    pad = np.maximum(MIN_SIZE - (high - low), 0.0) / 2
    return low - pad, high + pad
