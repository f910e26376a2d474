"""Hierarchy system: compose local transforms into world transforms.

Parents come before children by construction (joints are stored
parent-first, ``parents[j] < j``), so one forward pass over the joints, for
all characters of a group at once, is correct; esper's iteration order plays
no part.  Roots are placed by the character's ``placement`` and the
transform of the scene above the skeleton (``Skeleton.root_base``).

``propagate`` runs the compiled kernel; ``propagate_numpy`` is the plain
numpy reference (one vectorised step per depth level) used by the tests and
the benchmark.
"""
from __future__ import annotations

import esper
import numpy as np

from game.anim import kernels

from game.core import vqs
from game.anim.pose_store import CharacterGroup, PoseStore

PRIORITY = 10


class Levels:
    """Joint indices per depth with their parents, and the roots."""

    def __init__(self, parents: np.ndarray):
        depth = np.zeros(len(parents), dtype=np.int64)
        for i, p in enumerate(parents):        # once per skeleton
            if p >= 0:
                depth[i] = depth[p] + 1
        self.roots = np.flatnonzero(parents < 0)
        self.steps = []
        for d in range(1, int(depth.max(initial=0)) + 1):
            idx = np.flatnonzero(depth == d)
            self.steps.append((idx, parents[idx]))


def exact_rows(group: CharacterGroup) -> np.ndarray:
    """Per character, the row of ``library.exact_by_clip`` to use: its clip's,
    or the all-False row while it crossfades (the blend is of VQS poses, so
    an exact rest matrix must not pop in before the fade ends)."""
    fading = group.fade_elapsed < group.fade_duration
    if not fading.any():
        return group.clip
    return np.where(fading, group.library.no_exact, group.clip)


def propagate(group: CharacterGroup, rows: slice = slice(None)) -> None:
    """Write ``group.world[rows]`` from the local transforms (compiled kernel)."""
    skeleton = group.model.skeleton
    kernels.propagate(exact_rows(group)[rows], group.local_t[rows], group.local_q[rows],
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
    levels = group.__dict__.get("levels")
    if levels is None:
        levels = group.levels = Levels(group.model.skeleton.parents)
    local = local_matrices(group)[rows]
    world = group.world[rows]
    roots = levels.roots
    base = group.model.skeleton.root_base[roots]
    world[:, roots] = group.placement[rows][:, None] @ base @ local[:, roots]
    for idx, parent in levels.steps:
        world[:, idx] = world[:, parent] @ local[:, idx]


class HierarchySystem(esper.Processor):
    """Local -> world for every character group of a store."""

    def __init__(self, store: PoseStore, reference: bool = False):
        self.store = store
        self.run = propagate_numpy if reference else propagate

    def process(self, dt: float) -> None:
        for group in self.store:
            if group.count:
                self.run(group)
