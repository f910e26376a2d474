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

Clips (raise ``ModelError``)
  * Each TrackSet must be well formed: ``offsets`` (T + 1,) integers from 0
    to K, never decreasing; ``times`` (K,); ``values`` (K, width) with width
    3 (translation), 4 (rotation) or 1 (scale).  Otherwise no key can be
    assigned to a track.

Clips (repair, warning)
  * ``ticks_per_second`` NaN/inf or <= 0 -> 25, flagged as defaulted (the
    loader already does this for files that say 0; this is a guard).  A
    usable rate is never touched, so a clip the loader flagged
    (``ticks_per_second_defaulted``, 25 used) passes as it is.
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
If anything changed, a cached ``model.library`` (ClipLibrary) is dropped so
it is rebuilt from the repaired data.

All work is whole-array numpy over the packed TrackSets (no Python loop per
key or per track); only the joints named in a warning are formatted one by
one.  Deterministic: the same input gives the same data and the same
warnings.  Idempotent: a warning already present in ``model.warnings`` is
not added again, and repaired data raises no new ones, so running it twice
adds nothing.
"""
from __future__ import annotations

from collections import Counter

import numpy as np

from game.core import vqs
from game.core.errors import ModelError
from game.core.model import KINDS, Clip, Model, Skeleton, TrackSet, key_ranges

WIDTHS = {"translation": 3, "rotation": 4, "scale": 1}
ZERO_QUAT = 1e-8           # quaternion norms below this carry no direction
UNIT_WARN = 1e-3           # |norm - 1| above this is reported when normalising
UNIT_EXACT = 1e-6          # |norm - 1| at or below this is left untouched: unit to the
                           # float32 precision the files store (slerp normalises its result)
LATE_KEY_TOLERANCE = 1e-4  # seconds (plus 1e-6 relative) a key may lie past the duration unreported
DEFAULT_TICKS_PER_SECOND = 25.0   # the loader's default for files that say 0
NAMES_SHOWN = 6            # joints named per warning before "and N more"


def sanitize_model(model: Model) -> Model:
    """Check and repair ``model`` in place (see the module docstring); return it.

    Raises :class:`ModelError` naming ``model.source`` when the model cannot
    be used at all (broken hierarchy or array layout).
    """
    notes = _Notes(model.warnings)
    skeleton = model.skeleton
    changed = _check_skeleton(model.source, skeleton)
    names = _JointNames(skeleton.names)
    changed |= _repair_rest(skeleton, names, notes)
    for clip in model.clips:
        changed |= _sanitize_clip(model.source, clip, names, notes)
    if changed and getattr(model, "library", None) is not None:
        model.library = None          # packed from the old arrays: rebuild on next use
    return model


class _Notes:
    """Appends warnings to a model's list, skipping ones already there."""

    def __init__(self, warnings: list[str]):
        self.warnings = warnings
        self.seen = set(warnings)

    def add(self, text: str) -> None:
        if text not in self.seen:
            self.seen.add(text)
            self.warnings.append(text)


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


class _JointNames:
    """Joint labels for warnings: ``'name'``, with `` #index`` where the name is not unique."""

    def __init__(self, names):
        self.names = list(names)
        counts = Counter(self.names)
        self.repeats = [(name, n) for name, n in counts.items() if n > 1]   # first-seen order
        self.repeated = {name for name, _ in self.repeats}

    def __len__(self) -> int:
        return len(self.names)

    def label(self, j: int) -> str:
        j = int(j)
        if not 0 <= j < len(self.names):
            return f"#{j}"
        name = self.names[j]
        return f"'{name}' #{j}" if name in self.repeated else f"'{name}'"


def _joint_list(names: _JointNames, joints, counts=None) -> str:
    """``joint 'a' (2)`` / ``joints 'a' (2), 'b' (1) and 3 more`` (in the order given)."""
    joints = np.asarray(joints)
    shown = []
    for k, j in enumerate(joints[:NAMES_SHOWN]):
        label = names.label(j)
        shown.append(label if counts is None else f"{label} ({int(counts[k])})")
    text = ", ".join(shown)
    if len(joints) > NAMES_SHOWN:
        text += f" and {len(joints) - NAMES_SHOWN} more"
    return ("joint " if len(joints) == 1 else "joints ") + text


def _unit(q: np.ndarray, norm: np.ndarray):
    """Finite, non-zero quaternions ``(n, 4)`` scaled to unit length, and their
    norms.  Rows whose squared norm overflowed (``norm`` inf) are divided by
    their largest component first, and get their true norm."""
    big = ~np.isfinite(norm)
    out = q / np.where(big, 1.0, norm)[:, None]
    if big.any():
        norm = norm.copy()
        largest = np.abs(q[big]).max(axis=1)
        scaled = q[big] / largest[:, None]
        inner = np.sqrt(np.einsum("ki,ki->k", scaled, scaled))
        out[big] = scaled / inner[:, None]
        with np.errstate(over="ignore"):
            norm[big] = largest * inner
    return out, norm


# --- skeleton -------------------------------------------------------------

def _check_skeleton(source: str, skeleton: Skeleton) -> bool:
    """Raise unless the skeleton's arrays fit together and are parent-first."""
    count = len(skeleton.names)
    shapes = {"parents": (count,), "rest_translation": (count, 3), "rest_rotation": (count, 4),
              "rest_scale": (count,), "rest_matrix": (count, 4, 4), "root_base": (count, 4, 4),
              "hidden": (count,), "end_site": (count,), "rest_nonuniform": (count,)}
    for attr, shape in shapes.items():
        got = np.shape(getattr(skeleton, attr))
        if got != shape:
            raise ModelError(source, f"skeleton {attr} has shape {got}, expected {shape} "
                                     f"({count} joints)")
    parents = np.asarray(skeleton.parents)
    if count and parents.dtype.kind not in "iu":
        raise ModelError(source, f"skeleton parents must be integers, not {parents.dtype}")
    bad = np.flatnonzero((parents < -1) | (parents >= np.arange(count)))
    if len(bad):
        j = int(bad[0])
        p = int(parents[j])
        why = ("is its own parent" if p == j else
               f"has parent #{p}, which comes after it" if p > j else
               f"has parent #{p}, which is not a joint")
        more = f" ({len(bad)} joints are wrong)" if len(bad) > 1 else ""
        raise ModelError(source, f"joint '{skeleton.names[j]}' (#{j}) {why}: joints must be "
                                 f"stored parent-first, parents[i] in [-1, i){more}")
    if parents.dtype != np.int32:
        skeleton.parents = parents.astype(np.int32)
        return True
    return False


def _repair_rest(skeleton: Skeleton, names: _JointNames, notes: _Notes) -> bool:
    count = len(names)
    repeats = names.repeats
    if repeats:
        listed = ", ".join(f"'{name}' ({n} joints)" for name, n in repeats[:NAMES_SHOWN])
        if len(repeats) > NAMES_SHOWN:
            listed += f" and {len(repeats) - NAMES_SHOWN} more"
        notes.add(f"duplicate joint names {listed}: kept; assimp binds channels and bones "
                  "to the first node of a name")
    if count == 0:
        return False
    with np.errstate(all="ignore"):
        t = np.asarray(skeleton.rest_translation, dtype=np.float64)
        q = np.asarray(skeleton.rest_rotation, dtype=np.float64)
        s = np.asarray(skeleton.rest_scale, dtype=np.float64)
        bad_t = ~np.isfinite(t).all(axis=1)
        finite_q = np.isfinite(q).all(axis=1)
        squares = np.einsum("ji,ji->j", q, q)
        bad_q = ~finite_q | (squares < ZERO_QUAT ** 2)
        norm = np.sqrt(squares)
        off = ~bad_q & (np.abs(norm - 1.0) > UNIT_EXACT)
        bad_s = ~np.isfinite(s) | (s == 0)
        bad_m = ~np.isfinite(np.asarray(skeleton.rest_matrix, dtype=np.float64)).all(axis=(1, 2))
        bad_b = ~np.isfinite(np.asarray(skeleton.root_base, dtype=np.float64)).all(axis=(1, 2))
    replaced = bad_t | bad_q | bad_s
    if bad_t.any():
        t = t.copy()
        t[bad_t] = 0.0
        skeleton.rest_translation = t
        notes.add(f"{_joint_list(names, np.flatnonzero(bad_t))}: rest translation has NaN or "
                  "inf; set to zero")
    if bad_q.any() or off.any():
        q = q.copy()
        q[off], norm[off] = _unit(q[off], norm[off])
        q[bad_q] = vqs.IDENTITY_QUAT
        skeleton.rest_rotation = q
        if bad_q.any():
            notes.add(f"{_joint_list(names, np.flatnonzero(bad_q))}: rest rotation has NaN or "
                      "inf or is zero-length; set to identity")
        far = np.flatnonzero(off & (np.abs(norm - 1.0) > UNIT_WARN))
        if len(far):
            notes.add(f"{_joint_list(names, far)}: rest rotation was not unit length (off by up "
                      f"to {np.abs(norm[far] - 1.0).max():.3g}); normalised")
    if bad_s.any():
        s = s.copy()
        s[bad_s] = 1.0
        skeleton.rest_scale = s
        notes.add(f"{_joint_list(names, np.flatnonzero(bad_s))}: rest scale is zero, NaN or "
                  "inf; set to 1")
    rebuild = replaced | bad_m
    if rebuild.any():
        matrix = np.array(skeleton.rest_matrix, dtype=np.float64)
        matrix[rebuild] = vqs.to_matrix((t[rebuild], q[rebuild], s[rebuild]))
        skeleton.rest_matrix = matrix
        nonuniform = np.array(skeleton.rest_nonuniform, dtype=bool)
        nonuniform[rebuild] = False
        skeleton.rest_nonuniform = nonuniform
        if bad_m.any():
            notes.add(f"{_joint_list(names, np.flatnonzero(bad_m))}: rest matrix has NaN or inf; "
                      "rebuilt from the rest translation, rotation and scale")
    if bad_b.any():
        base = np.array(skeleton.root_base, dtype=np.float64)
        base[bad_b] = np.eye(4)
        skeleton.root_base = base
        notes.add(f"{_joint_list(names, np.flatnonzero(bad_b))}: transform of the scene above "
                  "the skeleton has NaN or inf; set to identity")
    return bool(replaced.any() or off.any() or bad_m.any() or bad_b.any())


# --- clips ----------------------------------------------------------------

def _sanitize_clip(source: str, clip: Clip, names: _JointNames, notes: _Notes) -> bool:
    label = f"clip '{clip.name}'"
    changed = False
    tps = _as_float(clip.ticks_per_second)
    if not (np.isfinite(tps) and tps > 0):
        notes.add(f"{label}: {tps:g} ticks per second is not usable; "
                  f"{DEFAULT_TICKS_PER_SECOND:g} used")
        clip.ticks_per_second = DEFAULT_TICKS_PER_SECOND
        clip.ticks_per_second_defaulted = True
        changed = True
    for kind in KINDS:
        changed |= _sanitize_tracks(source, label, kind, clip, names, notes)
    changed |= _fix_duration(clip, label, notes)
    return changed


def _check_layout(source: str, label: str, kind: str, tracks: TrackSet):
    """The TrackSet's arrays as numpy arrays, or ModelError if they do not fit together."""
    width = WIDTHS[kind]
    joints, offsets = np.asarray(tracks.joints), np.asarray(tracks.offsets)
    times, values = np.asarray(tracks.times), np.asarray(tracks.values)
    where = f"{label} {kind} tracks"
    if joints.ndim != 1 or (len(joints) and joints.dtype.kind not in "iu"):
        raise ModelError(source, f"{where}: joints must be a 1-D integer array, got "
                                 f"{joints.dtype} {joints.shape}")
    if offsets.shape != (len(joints) + 1,) or offsets.dtype.kind not in "iu":
        raise ModelError(source, f"{where}: offsets must be {len(joints) + 1} integers "
                                 f"(one more than tracks), got {offsets.dtype} {offsets.shape}")
    if times.ndim != 1 or values.shape != (len(times), width):
        raise ModelError(source, f"{where}: {len(times)} key times need values of shape "
                                 f"({len(times)}, {width}), got {values.shape}")
    if offsets[0] != 0 or offsets[-1] != len(times) or np.any(np.diff(offsets) < 0):
        raise ModelError(source, f"{where}: offsets must rise from 0 to the key count "
                                 f"{len(times)}, got {offsets[0]} .. {offsets[-1]}")
    return joints, offsets, times, values


def _sanitize_tracks(source: str, label: str, kind: str, clip: Clip, names: _JointNames,
                     notes: _Notes) -> bool:
    """Repair one packed TrackSet of ``clip``.

    Whole-array passes over its keys; clean data costs a few passes (finite
    sums, one diff, rotation norms) and no per-key index arrays.  Key
    positions that need a look are mapped to their tracks by searchsorted
    on ``offsets``.
    """
    tracks = clip.tracks(kind)
    joints, offsets, times, values = _check_layout(source, label, kind, tracks)
    retyped = not (joints is tracks.joints and offsets is tracks.offsets and times is tracks.times
                   and values is tracks.values and joints.dtype == np.int32
                   and offsets.dtype == np.int64 and times.dtype == np.float64
                   and values.dtype == np.float64)
    times = times.astype(np.float64, copy=False)
    values = values.astype(np.float64, copy=False)
    offsets = offsets.astype(np.int64, copy=False)
    where = f"{label} {kind}"
    count = len(joints)
    counts = np.diff(offsets)
    changed = False

    def track_of(positions, bounds):
        """Track of each key position, for keys packed by ``bounds`` (offsets)."""
        return np.searchsorted(bounds, positions, side="right") - 1

    def note_keys(positions, bounds, what, tail=""):
        _key_note(notes, where, names, joints, track_of(positions, bounds), what, tail)

    # Whole tracks: joint outside the skeleton, or a second track of a joint.
    outside = (joints < 0) | (joints >= len(names))
    # (argsort rather than np.unique: unique imports numpy.ma, ~7 ms on the cold path)
    order = np.argsort(joints, kind="stable")
    repeated = np.zeros(count, bool)
    repeated[order[1:][joints[order][1:] == joints[order][:-1]]] = True
    repeated &= ~outside
    if outside.any():
        shown = ", ".join(f"#{int(j)}" for j in joints[outside][:NAMES_SHOWN])
        more = " and more" if outside.sum() > NAMES_SHOWN else ""
        notes.add(f"{where}: dropped {_plural(int(outside.sum()), 'track')} of joint index "
                  f"{shown}{more} (the skeleton has {len(names)} joints)")
    if repeated.any():
        notes.add(f"{where}: dropped {_plural(int(repeated.sum()), 'second track')} of "
                  f"{_joint_list(names, np.unique(joints[repeated]))} (the first track is used)")
    live_track = ~(outside | repeated)

    # Single keys: non-finite time, non-finite value, zero-length quaternion.
    drop = None if live_track.all() else np.repeat(~live_track, counts)
    squares = None
    with np.errstate(all="ignore"):
        if kind == "rotation":
            squares = np.einsum("ki,ki->k", values, values)   # NaN/inf rows are dropped first
        # Rotations get normalised, so only NaN/inf matter: a finite sum of
        # squares proves every component finite (the common case, one pass).
        limit = np.finfo(np.float64).max if kind == "rotation" else HUGE
        bad_values = None if squares is not None and np.isfinite(squares.sum()) \
            else _nonfinite_rows(values, limit)
        checks = [(_nonfinite_rows(times), f"with a NaN, infinite or huge (> {HUGE:g}) time"),
                  (bad_values, "with a NaN or infinite value" if kind == "rotation"
                   else f"with a NaN, infinite or huge (> {HUGE:g}) value")]
        if squares is not None:
            checks.append((squares < ZERO_QUAT ** 2,
                           f"with a zero-length quaternion (norm < {ZERO_QUAT:g})"))
    for bad, what in checks:
        if bad is None:
            continue
        if drop is not None:
            bad &= ~drop
        found = np.flatnonzero(bad)
        if len(found):
            note_keys(found, offsets, f"dropped {{n}} {what}")
            drop = bad if drop is None else drop | bad
    if drop is not None and drop.any():
        keep = ~drop
        counts = counts - np.bincount(track_of(np.flatnonzero(drop), offsets), minlength=count)
        kept = np.flatnonzero(keep)
        times, values = times[kept], np.take(values, kept, axis=0)
        squares = squares[kept] if squares is not None else None
        changed = True
    bounds = np.concatenate([[0], np.cumsum(counts)]) if changed else offsets

    if squares is not None:
        norm = np.sqrt(squares)
        off = np.flatnonzero(np.abs(norm - 1.0) > UNIT_EXACT)
        if len(off):
            divisor = np.ones(len(values))
            divisor[off] = norm[off]
            raw = values
            values = raw / divisor[:, None]               # x / 1.0 is x: other keys stay exact
            norm_off = norm[off]
            if not np.isfinite(norm_off).all():          # squares overflowed: redo those rows
                values[off], norm_off = _unit(raw[off], norm_off)
            changed = True
            far = np.abs(norm_off - 1.0) > UNIT_WARN
            if far.any():
                note_keys(off[far], bounds, f"normalised {{n}} of non-unit length (off by up to "
                                            f"{np.abs(norm_off[far] - 1.0).max():.3g})")

    # Order inside each track: stable sort, then the last of equal times.
    if len(times) > 1:
        step = np.diff(times)
        suspect = np.flatnonzero(~(step > 0))          # includes every track boundary
        suspect = suspect[track_of(suspect, bounds) == track_of(suspect + 1, bounds)]
        unsorted = suspect[step[suspect] < 0]
        if len(unsorted):
            tracks_hit = np.unique(track_of(unsorted, bounds))
            lengths = counts[tracks_hit]
            keys = key_ranges(bounds[tracks_hit], lengths)      # only the unsorted tracks' keys
            by_time = np.argsort(times[keys], kind="stable")
            owner = np.repeat(np.arange(len(tracks_hit)), lengths)
            keys_sorted = keys[by_time[np.argsort(owner[by_time], kind="stable")]]
            times, values = times.copy(), values.copy()
            times[keys], values[keys] = times[keys_sorted], values[keys_sorted]
            notes.add(f"{where}: keys of {_joint_list(names, joints[tracks_hit])} were not in "
                      "time order; sorted (stable)")
            step = np.diff(times)
            suspect = np.flatnonzero(~(step > 0))
            suspect = suspect[track_of(suspect, bounds) == track_of(suspect + 1, bounds)]
            changed = True
        equal = suspect[step[suspect] == 0]
        if len(equal):
            note_keys(equal, bounds, "dropped {n} with the same time as the next key",
                      "; the last key of each run of equal times is kept")
            keep = np.ones(len(times), bool)
            keep[equal] = False
            counts = counts - np.bincount(track_of(equal, bounds), minlength=count)
            kept = np.flatnonzero(keep)
            times, values = times[kept], np.take(values, kept, axis=0)
            bounds = np.concatenate([[0], np.cumsum(counts)])
            changed = True

    # Tracks left without keys.
    emptied = live_track & (np.diff(offsets) > 0) & (counts == 0)
    if emptied.any():
        notes.add(f"{where}: removed {_plural(int(emptied.sum()), 'track')} of "
                  f"{_joint_list(names, joints[emptied])} (no usable keys left); "
                  "the joint keeps its rest value")
    live_track &= counts > 0
    if not live_track.all():
        changed = True

    if kind == "scale" and len(values):
        flat = np.flatnonzero(values[:, 0] <= 0)
        if len(flat):
            note_keys(flat, bounds,
                      "kept {n} with a zero or negative scale (the joint collapses or mirrors)")

    if not (changed or retyped):
        return False
    setattr(clip, kind, TrackSet(joints[live_track].astype(np.int32),
                                 np.concatenate([[0], np.cumsum(counts[live_track])]).astype(np.int64),
                                 times, values))
    return True


HUGE = 1e12   # keys beyond this (times in seconds, values in model units) are garbage


def _nonfinite_rows(a: np.ndarray, limit: float = HUGE):
    """Mask of rows of ``a`` with a NaN, an inf or a value beyond ``limit``
    (it would overflow in interpolation), or None when there is none.
    One max decides for clean data."""
    if a.size == 0:
        return None
    with np.errstate(all="ignore"):
        if np.abs(a).max() <= limit:         # False for NaN too
            return None
        bad = ~(np.abs(a) <= limit)
    return bad.any(axis=1) if bad.ndim > 1 else bad


def _key_note(notes: _Notes, where: str, names: _JointNames, joints: np.ndarray,
              tracks_of_keys: np.ndarray, what: str, tail: str = "") -> None:
    """One warning for keys of several tracks: the total, then the joints with their counts."""
    per_track = np.bincount(tracks_of_keys, minlength=len(joints))
    found = np.flatnonzero(per_track)
    per_track = per_track[found]
    text = what.format(n=_plural(int(per_track.sum()), "key"))
    notes.add(f"{where}: {text} on {_joint_list(names, joints[found], per_track)}{tail}")


def _as_float(x) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):
        return float("nan")


def _fix_duration(clip: Clip, label: str, notes: _Notes) -> bool:
    last = max(float(clip.tracks(kind).times.max(initial=0.0)) for kind in KINDS)
    duration = _as_float(clip.duration)
    if not (np.isfinite(duration) and duration > 0):
        fixed = last if last > 0 else 0.0
        if not duration == fixed:
            source = "the last key time" if last > 0 else "no key lies after 0"
            notes.add(f"{label}: duration {duration:g} s is not usable; set to {fixed:g} s "
                      f"({source})")
        changed = not (duration == fixed and type(clip.duration) is float)
        clip.duration = fixed
        return changed
    if last > duration + LATE_KEY_TOLERANCE + 1e-6 * duration:
        notes.add(f"{label}: the duration {duration:g} s ends before the last key "
                  f"({last:g} s); keys after {duration:g} s are never played (kept)")
    return False
