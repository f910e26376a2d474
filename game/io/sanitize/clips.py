"""Sanitising a clip: its rate, its three TrackSets, its duration (seconds).

* ``ticks_per_second`` NaN/inf or <= 0 -> :data:`~game.core.model.DEFAULT_TICKS_PER_SECOND`,
  flagged as defaulted (the loader already does this for files that say 0;
  this is a guard).  A usable rate is never touched, so a clip the loader
  flagged passes as it is.
* The TrackSets: see :mod:`game.io.sanitize.tracks`.
* A duration that is NaN/inf or <= 0 becomes the last key time over all
  tracks, or 0 if that is not positive (warning unless it already was 0: a
  clip whose keys all sit at 0 is a legitimate still pose).
* A duration that ends before the last key (by more than
  ``LATE_KEY_TOLERANCE`` + 1e-6 relative) is kept, with a warning: the keys
  after it are never played (loop mode wraps, clamp mode holds the end).
  Keys before 0 and durations longer than the last key are normal (the
  first/last key is held) and not reported.
"""
from __future__ import annotations

import numpy as np

from game.core.model import DEFAULT_TICKS_PER_SECOND, KINDS, Clip
from game.io.sanitize.notes import JointNames, Notes
from game.io.sanitize.numeric import as_float
from game.io.sanitize.tracks import sanitize_tracks

LATE_KEY_TOLERANCE = 1e-4  # seconds (plus 1e-6 relative) a key may lie past the duration unreported


def sanitize_clip(source: str, clip: Clip, names: JointNames, notes: Notes,
                  slots: JointNames | None = None) -> bool:
    """Repair ``clip`` in place; True if anything of it changed.  ``slots``
    names the model's morph slots (its weight tracks are checked like the
    joints' tracks: a slot outside them is dropped)."""
    label = f"clip '{clip.name}'"
    changed = _fix_rate(clip, label, notes)
    for kind in KINDS:
        changed |= sanitize_tracks(source, label, kind, clip, names, notes)
    changed |= sanitize_tracks(source, label, "weights", clip,
                               slots or JointNames([], "morph target"), notes)
    changed |= _fix_duration(clip, label, notes)
    return changed


def _fix_rate(clip: Clip, label: str, notes: Notes) -> bool:
    tps = as_float(clip.ticks_per_second)
    if np.isfinite(tps) and tps > 0:
        return False
    notes.add(f"{label}: {tps:g} ticks per second is not usable; "
              f"{DEFAULT_TICKS_PER_SECOND:g} used")
    clip.ticks_per_second = DEFAULT_TICKS_PER_SECOND
    clip.ticks_per_second_defaulted = True
    return True


def _fix_duration(clip: Clip, label: str, notes: Notes) -> bool:
    last = max(float(clip.tracks(kind).times.max(initial=0.0)) for kind in KINDS + ("weights",))
    duration = as_float(clip.duration)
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
