"""Posing: the one way to compute world poses of a model at given times.

:func:`pose` runs sampling and propagation on rows of a group (spawning
uses it, so the first frame is already posed); the sampling also writes
the rows' morph target ``weights``.  :func:`pose_at` poses a
model at many clip times at once on a private group, one paused row per
time, without esper: the framing, the motion trail and the pose export all
use it, through the same kernels as the characters on screen (the numpy
twins until the compiled ones are ready: :mod:`game.anim.backend`).
"""
from __future__ import annotations

import numpy as np

from game.anim import backend, propagation, sampling
from game.anim.clip_library import ClipLibrary
from game.anim.pose_store import CharacterGroup
from game.core.model import Model


def pose(group: CharacterGroup, rows: slice = slice(None), reference: bool | None = None) -> None:
    """Write ``local_*``, ``weights`` and ``world`` of ``rows`` from their clip at their time;
    ``reference`` as :mod:`game.anim.backend` reads it (None: the numpy twins
    until the compiled kernels are ready, then the kernels)."""
    kernels = backend.kernels_for(reference)        # one choice for both halves
    sampling.sample(group, kernels is None, rows)
    propagation.update(group, rows, kernels is None)


def pose_at(model: Model, clip: int, seconds, library: ClipLibrary | None = None,
            placement: np.ndarray | None = None, dtype=np.float64,
            group: CharacterGroup | None = None) -> CharacterGroup:
    """A group holding ``model`` posed at each time of ``seconds`` (n,) of ``clip``.

    ``clip`` is an index of the library (``library.clip_count``: the rest
    pose).  Times are used as given: sampling holds the first key before the
    clip and the last after it; callers clamp or wrap.  Row ``i`` is time
    ``i``; ``group.world`` is ``(n, J, 4, 4)`` in ``dtype``, placed by
    ``placement`` (4x4, default identity); ``group.weights`` ``(n, S)`` the
    morph target weights (slots of ``Model.morph_bases``) at those times.
    ``group`` is reused when it is of this model and has ``n`` rows (a trail
    sampled every frame keeps its buffers); the returned group's arrays are
    overwritten by the next call.
    """
    library = library if library is not None else ClipLibrary.for_model(model)
    times = np.atleast_1d(np.asarray(seconds, np.float64))
    if group is None or group.model is not model or group.count != len(times):
        group = CharacterGroup(model, library, dtype)
        group.add_rows(len(times), clip, 0.0, playing=False, loop=False)
    group.clip[:] = clip
    group.seconds[:] = times
    group.placement[:] = np.eye(4) if placement is None else placement
    pose(group)
    return group
