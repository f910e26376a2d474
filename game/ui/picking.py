"""Joint picking: which joint a click at a pixel means.

Pure numpy over :func:`game.ui.camera_math.project` (no window, no OpenGL);
pixels from the bottom-left corner of the framebuffer, as the renderer
projects.
"""
from __future__ import annotations

import numpy as np

from game.ui.camera_math import project

RADIUS_PIXELS = 12.0      # a click this close to a joint's centre picks it
TIE_PIXELS = 1.0          # joints this close to the nearest one: the one nearer the camera wins


def pick_joint(view_proj, positions, candidates, x: float, y: float, width: float, height: float,
               radius_px: float = RADIUS_PIXELS) -> int | None:
    """The joint a click at (x, y) picks, or None.

    ``view_proj``: 4x4 ``proj @ view`` for column vectors; ``positions``:
    (J, 3) world positions (any float dtype; rows with NaN never pick);
    ``candidates``: the joint indices that may be picked (an iterable of
    ints; None means all; out-of-range indices are ignored); the framebuffer
    is ``width`` x ``height`` pixels.  Only joints in front of the camera and
    within the depth range (clip w > 0, NDC depth in [-1, 1]) whose
    projection lies within ``radius_px`` of the click count; of those the
    one nearest the cursor wins, and among joints within TIE_PIXELS (1 px)
    of that distance the one nearest the camera (smallest depth), then the
    lowest index.
    """
    positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    indices = np.arange(len(positions)) if candidates is None else \
        np.unique(np.asarray(list(candidates), dtype=np.int64).reshape(-1))
    indices = indices[(indices >= 0) & (indices < len(positions))]
    indices = indices[np.all(np.isfinite(positions[indices]), axis=1)]
    if len(indices) == 0:
        return None
    px = project(view_proj, positions[indices], width, height)
    distance = np.hypot(px[:, 0] - x, px[:, 1] - y)       # NaN behind the camera
    with np.errstate(invalid="ignore"):
        inside = (distance <= radius_px) & (px[:, 2] >= -1.0) & (px[:, 2] <= 1.0)
    if not np.any(inside):
        return None
    indices, distance, depth = indices[inside], distance[inside], px[inside, 2]
    close = distance <= distance.min() + TIE_PIXELS
    order = np.lexsort((indices[close], depth[close]))     # depth first, then index
    return int(indices[close][order[0]])
