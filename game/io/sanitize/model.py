"""Check and repair a loaded :class:`~game.core.model.Model` once, when it enters.

After :func:`sanitize_model` the per-frame path (``ClipLibrary``, the
kernels, the animation and hierarchy systems) can trust the data: every key
time and value is finite, the keys of each track are strictly increasing in
time, rotations are unit quaternions, durations are finite and >= 0, and
the skeleton is parent-first.  Each problem found adds one readable line to
``model.warnings`` (clip, kind, joints by name with key counts, what was
done; at most ``NAMES_SHOWN`` joints are named, then "and N more"; a joint
whose name is not unique also gets its index, ``'arm' #7``); a model that
cannot be used at all raises :class:`~game.core.errors.ModelError`.

Rules, in the order they are applied:

Skeleton (raise ``ModelError``)
  * ``names``, ``parents`` and every per-joint array must have one entry
    per joint with the documented shape, and ``parents`` must be integers.
  * ``parents[i]`` must lie in ``[-1, i)``: parents come first.  The loader
    always builds this order; the check guards hand-made or future data,
    since the hierarchy pass is one forward sweep and would read unwritten
    (NaN) parents otherwise.

Skeleton (repair, warning)
  * Duplicate joint names are kept; one warning lists them (assimp binds
    channels and bones to the first node of a name).
  * Rest translation with NaN/inf -> zero.  Rest rotation with NaN/inf or a
    norm below ``ZERO_QUAT`` -> identity; other rest rotations are
    normalised (warning only when the norm was off by more than
    ``UNIT_WARN``).  Rest scale NaN/inf or 0 -> 1 (a negative rest scale is a
    mirror and is kept).  A joint whose rest VQS was replaced, or whose
    ``rest_matrix`` has NaN/inf, gets ``rest_matrix`` rebuilt from its
    (repaired) VQS and ``rest_nonuniform = False``, so the two agree.
    ``root_base`` with NaN/inf -> identity.

Morph targets (raise ``ModelError``)
  * A mesh's ``morph_positions`` and ``morph_normals`` must be (T, V, 3) and
    ``morph_defaults`` (T,) for its T ``morph_names`` and V vertices.

Morph targets (repair, warning)
  * NaN/inf (or huge) deltas -> 0; NaN/inf default weights -> 0.
  * Weight tracks are checked as the joints' tracks below (a track of a slot
    outside the model's morph targets is dropped; bad keys dropped, keys
    sorted, equal times collapsed).

Clips (raise ``ModelError``)
  * Each TrackSet must be well formed: ``offsets`` (T + 1,) integers from 0
    to K, never decreasing; ``times`` (K,); ``values`` (K, width) with width
    3 (translation), 4 (rotation) or 1 (scale).  Otherwise no key can be
    assigned to a track.

Clips (repair, warning)
  * ``ticks_per_second`` NaN/inf or <= 0 -> ``DEFAULT_TICKS_PER_SECOND``
    (25, :mod:`game.core.model`), flagged as defaulted (the loader already
    does this for files that say 0; this is a guard).  A usable rate is
    never touched, so a clip the loader flagged
    (``ticks_per_second_defaulted``, the default used) passes as it is.
  * A track of a joint outside the skeleton is dropped.  A second track of
    the same joint and kind is dropped (``TrackSet.track`` and the
    keyframe components read the first one).
  * Keys with a NaN/inf time are dropped; then keys with any NaN/inf value.
  * Rotation keys with norm < ``ZERO_QUAT`` are dropped, not replaced by a
    neighbour: the sampler then interpolates between the surrounding good
    keys, exactly as for a NaN key, instead of holding a copied value.
    Other rotation keys are normalised (warning only when off by more than
    ``UNIT_WARN``; keys within ``UNIT_EXACT`` of unit length are left
    bit-for-bit untouched, so clean data is not rewritten).
  * Keys out of time order are sorted, stably, per track.
  * Of each run of keys with equal times only the last is kept.  The
    sampler computes ``u = (t - t_i) / (t_{i+1} - t_i)``: a zero gap is a
    division by zero (NaN before the numpy path's ``nan_to_num``, a special
    case in the kernel), an even track's span can become 0, and the key
    found for ``t`` depends on the search path.  With strictly increasing
    times every pair has a positive gap.  The last key (in file order: the
    sort is stable) wins because equal times mean a jump, and from that
    instant on the later value holds.
  * A track left with no keys is removed; the joint keeps its rest value
    (tracks that had no keys to begin with are removed silently).
  * Scale keys <= 0 (collapse or mirror) are kept; one warning per clip.
  * A duration that is NaN/inf or <= 0 becomes the last key time over all
    tracks, or 0 if that is not positive (warning unless it already was 0:
    a clip whose keys all sit at 0 is a legitimate still pose).
  * A duration that ends before the last key (by more than
    ``LATE_KEY_TOLERANCE`` + 1e-6 relative) is kept, with a warning: the keys after it are
    never played (loop mode wraps, clamp mode holds the end).  Keys before 0
    and durations longer than the last key are normal (the first/last key
    is held) and not reported.

Arrays that change are replaced by new arrays (inputs are never written
through, they may be shared or mapped); arrays of clean data are left as the
very same objects.  Key arrays become float64, joints int32, offsets int64.
If anything changed, the ClipLibrary packed for the model (attached to it
by the import worker or the cache, see :func:`game.anim.clip_library.attached`)
is forgotten, so it is rebuilt from the repaired data.

All work is whole-array numpy over the packed TrackSets (no Python loop per
key or per track); only the joints named in a warning are formatted one by
one.  Deterministic: the same input gives the same data and the same
warnings.  Idempotent: a warning already present in ``model.warnings`` is
not added again, and repaired data raises no new ones, so running it twice
adds nothing.

Where each part lives: the skeleton in :mod:`game.io.sanitize.skeleton`, a
clip's rate and duration in :mod:`game.io.sanitize.clips`, its TrackSets in
:mod:`game.io.sanitize.tracks`, the warnings' wording in
:mod:`game.io.sanitize.notes` and the limits in :mod:`game.io.sanitize.numeric`.
"""
from __future__ import annotations

from game.anim.clip_library import forget
from game.core.model import Model
from game.io.sanitize.clips import sanitize_clip
from game.io.sanitize.morphs import repair_targets
from game.io.sanitize.notes import JointNames, Notes
from game.io.sanitize.skeleton import check_skeleton, repair_rest


def sanitize_model(model: Model) -> Model:
    """Check and repair ``model`` in place (see the module docstring); return it.

    Raises :class:`ModelError` naming ``model.source`` when the model cannot
    be used at all (broken hierarchy or array layout).
    """
    notes = Notes(model.warnings)
    skeleton = model.skeleton
    changed = check_skeleton(model.source, skeleton)
    names = JointNames(skeleton.names)
    changed |= repair_rest(skeleton, names, notes)
    changed |= repair_targets(model, notes)
    slots = JointNames(model.morph_slot_names(), "morph target")
    for clip in model.clips:
        changed |= sanitize_clip(model.source, clip, names, notes, slots)
    if changed:
        forget(model)          # packed from the old arrays: rebuilt on next use
    return model
