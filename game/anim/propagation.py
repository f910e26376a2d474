"""Propagation: local transforms -> world matrices, parents before children.

Joints are stored parent-first (``parents[j] < j``), so one forward pass
over the joints, for all characters of a group at once, is correct.  Roots
are placed by the character's ``placement`` and the transform of the scene
above the skeleton (``Skeleton.root_base``).  Unanimated joints whose rest
matrix is not a VQS (non-uniform scale) use that exact matrix, except while
their character crossfades (:func:`exact_rows`).

:func:`propagate` runs the compiled kernel; :func:`propagate_numpy` is the
plain numpy reference (one vectorised step per depth level), the same
result; :func:`update` runs the one :mod:`game.anim.backend` says.
"""
from __future__ import annotations

import numpy as np

from game.anim import backend
from game.anim.pose_store import CharacterGroup
from game.core import vqs
from game.core.topology import Levels


def exact_rows(group: CharacterGroup) -> np.ndarray:
    """Per character, the row of ``library.exact_by_clip`` to use: its clip's,
    or the all-False row while it crossfades (the blend is of VQS poses, so
    an exact rest matrix must not pop in before the fade ends)."""
    fading = group.fade_elapsed < group.fade_duration
    if not fading.any():
        return group.clip
    return np.where(fading, group.library.no_exact, group.clip)


def update(group: CharacterGroup, rows: slice = slice(None), reference: bool | None = None) -> None:
    """Write ``group.world[rows]``: ``reference`` None the switch of
    :mod:`game.anim.backend` (numpy until the kernels are ready), True
    :func:`propagate_numpy`, False :func:`propagate` (the same result)."""
    if backend.kernels_for(reference) is None:
        propagate_numpy(group, rows)
    else:
        propagate(group, rows)


def propagate(group: CharacterGroup, rows: slice = slice(None)) -> None:
    """Write ``group.world[rows]`` from the local transforms (compiled kernel,
    imported and possibly compiled on first use)."""
    skeleton = group.model.skeleton
    backend.require().propagate(exact_rows(group)[rows], group.local_t[rows], group.local_q[rows],
                                group.local_s[rows], skeleton.parents, skeleton.root_base,
                                group.placement[rows], group.library.exact_by_clip,
                                skeleton.rest_matrix, group.world[rows])


def local_matrices(group: CharacterGroup) -> np.ndarray:
    """(n, J, 4, 4) local matrices; unanimated joints whose rest matrix is
    not a VQS (non-uniform scale) use that matrix."""
    local = vqs.to_matrix((group.local_t, group.local_q, group.local_s))
    exact = group.library.exact_by_clip[exact_rows(group)]          # (n, J)
    if exact.any():
        local[exact] = np.broadcast_to(group.model.skeleton.rest_matrix, local.shape)[exact]
    return local


def propagate_numpy(group: CharacterGroup, rows: slice = slice(None)) -> None:
    """Reference: the same result as :func:`propagate`, level by level in numpy."""
    if group.levels is None:
        group.levels = Levels(group.model.skeleton.parents)
    levels = group.levels
    local = local_matrices(group)[rows]
    world = group.world[rows]
    roots = levels.roots
    base = group.model.skeleton.root_base[roots]
    world[:, roots] = group.placement[rows][:, None] @ base @ local[:, roots]
    for idx, parent in levels.steps:
        world[:, idx] = world[:, parent] @ local[:, idx]
