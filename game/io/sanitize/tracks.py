"""Sanitising one packed TrackSet of a clip (one kind: translation, rotation,
scale, or the morph target weights, whose "joints" are morph slots).

Raise ``ModelError`` unless the TrackSet is well formed: ``offsets`` (T + 1,)
integers from 0 to K, never decreasing; ``times`` (K,); ``values`` (K, width)
with width 3 (translation), 4 (rotation, w, x, y, z) or 1 (scale).

Repair, with a warning, in this order:

* a track of a joint outside the skeleton is dropped, and so is a second
  track of the same joint (``TrackSet.track`` reads the first one);
* keys with a NaN/inf (or huge) time are dropped, then keys with any such
  value, then rotation keys with norm < ``ZERO_QUAT`` (the sampler then
  interpolates between the surrounding good keys, as for a NaN key);
* other rotation keys are normalised (warning only when off by more than
  ``UNIT_WARN``; keys within ``UNIT_EXACT`` of unit length stay bit-for-bit);
* keys out of time order are sorted, stably, per track;
* of each run of keys with equal times only the last (in file order) is
  kept, so every pair of keys has a positive time gap;
* a track left with no keys is removed (the joint keeps its rest value);
* scale keys <= 0 (collapse or mirror) are kept, with one warning.

Whole-array passes over the keys; clean data costs a few passes (finite
sums, one diff, rotation norms) and no per-key index arrays.  Key positions
that need a look are mapped to their tracks by searchsorted on the offsets.
Arrays that change are replaced, never written through; clean arrays stay
the very same objects.  Key arrays become float64, joints int32, offsets int64.
"""
from __future__ import annotations

import numpy as np

from game.core.errors import ModelError
from game.core.model import Clip, TrackSet, key_ranges
from game.io.sanitize.notes import NAMES_SHOWN, JointNames, Notes, joint_list, key_note, plural
from game.io.sanitize.numeric import HUGE, UNIT_EXACT, UNIT_WARN, ZERO_QUAT, nonfinite_rows, unit

WIDTHS = {"translation": 3, "rotation": 4, "scale": 1, "weights": 1}


def sanitize_tracks(source: str, label: str, kind: str, clip: Clip, names: JointNames,
                    notes: Notes) -> bool:
    """Repair the ``kind`` TrackSet of ``clip`` (see the module docstring);
    True if it was replaced."""
    tracks = clip.tracks(kind)
    joints, offsets, times, values = check_layout(source, label, kind, tracks)
    retyped = not (joints is tracks.joints and offsets is tracks.offsets and times is tracks.times
                   and values is tracks.values and joints.dtype == np.int32
                   and offsets.dtype == np.int64 and times.dtype == np.float64
                   and values.dtype == np.float64)
    repair = _TrackRepair(f"{label} {kind}", names, notes, joints, offsets.astype(np.int64, copy=False),
                          times.astype(np.float64, copy=False), values.astype(np.float64, copy=False))
    repair.drop_foreign_tracks()
    repair.drop_bad_keys(rotation=kind == "rotation")
    repair.normalise_rotations()
    repair.order_keys()
    repair.remove_emptied_tracks()
    if kind == "scale":
        repair.note_flat_scales()
    if not (repair.changed or retyped):
        return False
    setattr(clip, kind, repair.result())
    return True


def check_layout(source: str, label: str, kind: str, tracks: TrackSet):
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


class _TrackRepair:
    """One TrackSet under repair: the steps of the module docstring, in order.

    ``joints`` and ``offsets`` stay as given (track ``k`` is always track
    ``k``); ``times``/``values`` are the keys as they stand after each step,
    ``counts`` their number per track and ``bounds`` their offsets;
    ``live`` marks the tracks kept.
    """

    def __init__(self, where: str, names: JointNames, notes: Notes, joints: np.ndarray,
                 offsets: np.ndarray, times: np.ndarray, values: np.ndarray):
        self.where, self.names, self.notes = where, names, notes
        self.joints, self.offsets = joints, offsets
        self.times, self.values = times, values
        self.counts = np.diff(offsets)
        self.bounds = offsets
        self.live = np.ones(len(joints), bool)
        self.squares = None          # rotation keys' squared norms, until normalised
        self.changed = False

    def track_of(self, positions):
        """Track of each key position (in the keys as they stand)."""
        return np.searchsorted(self.bounds, positions, side="right") - 1

    def note_keys(self, positions, what: str, tail: str = "") -> None:
        key_note(self.notes, self.where, self.names, self.joints, self.track_of(positions), what, tail)

    def remove_keys(self, positions: np.ndarray) -> None:
        """Drop the keys at ``positions`` (sorted, in the keys as they stand)."""
        keep = np.ones(len(self.times), bool)
        keep[positions] = False
        self.counts = self.counts - np.bincount(self.track_of(positions), minlength=len(self.joints))
        kept = np.flatnonzero(keep)
        self.times, self.values = self.times[kept], np.take(self.values, kept, axis=0)
        if self.squares is not None:
            self.squares = self.squares[kept]
        self.bounds = np.concatenate([[0], np.cumsum(self.counts)])
        self.changed = True

    # --- the steps ----------------------------------------------------------

    def drop_foreign_tracks(self) -> None:
        """Whole tracks: joint outside the skeleton, or a second track of a joint."""
        joints, names = self.joints, self.names
        outside = (joints < 0) | (joints >= len(names))
        # (argsort rather than np.unique: unique imports numpy.ma, ~7 ms on the cold path)
        order = np.argsort(joints, kind="stable")
        repeated = np.zeros(len(joints), bool)
        repeated[order[1:][joints[order][1:] == joints[order][:-1]]] = True
        repeated &= ~outside
        if outside.any():
            shown = ", ".join(f"#{int(j)}" for j in joints[outside][:NAMES_SHOWN])
            more = " and more" if outside.sum() > NAMES_SHOWN else ""
            noun = names.noun
            whole = "skeleton" if noun == "joint" else "model"
            self.notes.add(f"{self.where}: dropped {plural(int(outside.sum()), 'track')} of {noun} "
                           f"index {shown}{more} (the {whole} has {plural(len(names), noun)})")
        if repeated.any():
            self.notes.add(f"{self.where}: dropped {plural(int(repeated.sum()), 'second track')} of "
                           f"{joint_list(names, np.unique(joints[repeated]))} (the first track is used)")
        self.live = ~(outside | repeated)

    def drop_bad_keys(self, rotation: bool) -> None:
        """Single keys: non-finite time, non-finite value, zero-length quaternion;
        and every key of a track dropped above."""
        drop = None if self.live.all() else np.repeat(~self.live, self.counts)
        for bad, what in self._bad_key_checks(rotation):
            if bad is None:
                continue
            if drop is not None:
                bad &= ~drop
            found = np.flatnonzero(bad)
            if len(found):
                self.note_keys(found, f"dropped {{n}} {what}")
                drop = bad if drop is None else drop | bad
        if drop is not None and drop.any():
            self.remove_keys(np.flatnonzero(drop))

    def _bad_key_checks(self, rotation: bool) -> list:
        """``(mask or None, what)`` per kind of bad key, in the order they are
        reported; for rotations also keeps the keys' squared norms."""
        with np.errstate(all="ignore"):
            if rotation:
                self.squares = np.einsum("ki,ki->k", self.values, self.values)
            # Rotations get normalised, so only NaN/inf matter: a finite sum of
            # squares proves every component finite (the common case, one pass).
            limit = np.finfo(np.float64).max if rotation else HUGE
            bad_values = None if rotation and np.isfinite(self.squares.sum()) \
                else nonfinite_rows(self.values, limit)
            checks = [(nonfinite_rows(self.times), f"with a NaN, infinite or huge (> {HUGE:g}) time"),
                      (bad_values, "with a NaN or infinite value" if rotation
                       else f"with a NaN, infinite or huge (> {HUGE:g}) value")]
            if rotation:
                checks.append((self.squares < ZERO_QUAT ** 2,
                               f"with a zero-length quaternion (norm < {ZERO_QUAT:g})"))
        return checks

    def normalise_rotations(self) -> None:
        """Rotation keys off unit length by more than UNIT_EXACT are divided
        by their norm; the others are left exactly as they are."""
        if self.squares is None:
            return
        norm = np.sqrt(self.squares)
        self.squares = None
        off = np.flatnonzero(np.abs(norm - 1.0) > UNIT_EXACT)
        if not len(off):
            return
        divisor = np.ones(len(self.values))
        divisor[off] = norm[off]
        raw = self.values
        self.values = raw / divisor[:, None]               # x / 1.0 is x: other keys stay exact
        norm_off = norm[off]
        if not np.isfinite(norm_off).all():          # squares overflowed: redo those rows
            self.values[off], norm_off = unit(raw[off], norm_off)
        self.changed = True
        far = np.abs(norm_off - 1.0) > UNIT_WARN
        if far.any():
            self.note_keys(off[far], f"normalised {{n}} of non-unit length (off by up to "
                                     f"{np.abs(norm_off[far] - 1.0).max():.3g})")

    def order_keys(self) -> None:
        """Order inside each track: stable sort, then the last of equal times."""
        if len(self.times) <= 1:
            return
        step, suspect = self._non_increasing_steps()
        unsorted = suspect[step[suspect] < 0]
        if len(unsorted):
            self._sort_tracks(unsorted)
            step, suspect = self._non_increasing_steps()
        equal = suspect[step[suspect] == 0]
        if len(equal):
            self.note_keys(equal, "dropped {n} with the same time as the next key",
                           "; the last key of each run of equal times is kept")
            self.remove_keys(equal)

    def _non_increasing_steps(self):
        """``(step, suspect)``: the time steps of the keys, and the positions
        inside one track where the time does not increase."""
        step = np.diff(self.times)
        suspect = np.flatnonzero(~(step > 0))          # includes every track boundary
        return step, suspect[self.track_of(suspect) == self.track_of(suspect + 1)]

    def _sort_tracks(self, unsorted: np.ndarray) -> None:
        """Sort (stably, by time) the keys of the tracks holding ``unsorted`` positions."""
        tracks_hit = np.unique(self.track_of(unsorted))
        lengths = self.counts[tracks_hit]
        keys = key_ranges(self.bounds[tracks_hit], lengths)      # only the unsorted tracks' keys
        by_time = np.argsort(self.times[keys], kind="stable")
        owner = np.repeat(np.arange(len(tracks_hit)), lengths)
        keys_sorted = keys[by_time[np.argsort(owner[by_time], kind="stable")]]
        self.times, self.values = self.times.copy(), self.values.copy()
        self.times[keys], self.values[keys] = self.times[keys_sorted], self.values[keys_sorted]
        self.notes.add(f"{self.where}: keys of {joint_list(self.names, self.joints[tracks_hit])} "
                       "were not in time order; sorted (stable)")
        self.changed = True

    def remove_emptied_tracks(self) -> None:
        """Tracks left without keys go (ones that had none go silently)."""
        emptied = self.live & (np.diff(self.offsets) > 0) & (self.counts == 0)
        if emptied.any():
            self.notes.add(f"{self.where}: removed {plural(int(emptied.sum()), 'track')} of "
                           f"{joint_list(self.names, self.joints[emptied])} (no usable keys left); "
                           + ("the joint keeps its rest value" if self.names.noun == "joint"
                              else f"the {self.names.noun} keeps its default weight"))
        self.live &= self.counts > 0
        if not self.live.all():
            self.changed = True

    def note_flat_scales(self) -> None:
        """Scale keys <= 0 are kept: one warning."""
        if len(self.values):
            flat = np.flatnonzero(self.values[:, 0] <= 0)
            if len(flat):
                self.note_keys(flat, "kept {n} with a zero or negative scale (the joint "
                                     "collapses or mirrors)")

    def result(self) -> TrackSet:
        """The repaired TrackSet: the live tracks with their keys."""
        live = self.live
        return TrackSet(self.joints[live].astype(np.int32),
                        np.concatenate([[0], np.cumsum(self.counts[live])]).astype(np.int64),
                        self.times, self.values)
