"""Sampling: every character's clip at its time into its local transforms
(translations, rotations w, x, y, z, uniform scales) and its morph target
weights, whole arrays at once.

The compiled kernels or the plain numpy sampler of
:class:`~game.anim.clip_library.ClipLibrary` do the work (same results),
as :mod:`game.anim.backend` says: ``reference=None`` the switch (numpy until
the kernels are ready), ``True`` numpy, ``False`` the kernels.  Weights are
sampled with the joints, by the same time rules (the clip time as the clock
left it; the end keys held outside a track's keys); a model without morph
targets (``morph_count == 0``) skips them at no cost.
"""
from __future__ import annotations

import functools

import numpy as np

from game.anim import backend
from game.anim.pose_store import CharacterGroup


def sample(group: CharacterGroup, reference: bool | None = None, rows: slice = slice(None)) -> None:
    """Write ``local_t/q/s`` and ``weights`` of the characters in ``rows``
    from their clip at their time.

    ``reference``: None the switch of :mod:`game.anim.backend` (the numpy
    sampler until the compiled kernels are ready), True the numpy sampler,
    False the compiled kernels (same results).
    """
    library = group.library
    kernels = backend.kernels_for(reference)
    sample_into = library.sample_into if kernels is None else functools.partial(kernels.sample_into, library)
    weights_into = None
    if group.morph_count:
        weights_into = library.sample_weights_into if kernels is None else \
            functools.partial(kernels.sample_weights_into, library)
    clip, seconds = group.clip[rows], group.seconds[rows]
    local_t, local_q, local_s = group.local_t[rows], group.local_q[rows], group.local_s[rows]
    first = clip[0] if len(clip) else 0
    if np.all(clip == first):
        sample_into(int(first), seconds, local_t, local_q, local_s)
        if weights_into is not None:
            weights_into(int(first), seconds, group.weights[rows])
        return
    weights = group.weights[rows] if weights_into is not None else None
    for c in np.flatnonzero(np.bincount(clip)):     # one pass per clip in use, not per joint
        picked = np.flatnonzero(clip == c)
        t, q, s = (np.empty((len(picked),) + a.shape[1:], a.dtype) for a in (local_t, local_q, local_s))
        sample_into(int(c), seconds[picked], t, q, s)
        local_t[picked], local_q[picked], local_s[picked] = t, q, s
        if weights_into is not None:
            w = np.empty((len(picked), group.morph_count), weights.dtype)
            weights_into(int(c), seconds[picked], w)
            weights[picked] = w
