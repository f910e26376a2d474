"""The curve view's data: one joint's channels over a clip, as plain arrays.

Times are **seconds** of clip time over [0, duration]; translations are the
model's units; angles **degrees**; quaternions **w, x, y, z**; angular
speed **degrees per second**.  Everything is numpy, vectorised over the
samples (no loop over them); nothing here draws.

What is sampled (:func:`sample_times`): the union of the key times of every
kind (translation, rotation, scale) of the joint *and of the hidden FBX
helpers folded into it* (:func:`game.core.topology.folded_joints`, as the
inspector and the timeline do), plus the clip's ends 0 and ``duration``;
then every gap between two of those times longer than the grid step
(:func:`grid_step`: ``duration / GRID_SAMPLES``, but at least ``1 /
GRID_RATE`` seconds) gets evenly spaced extra samples so that no step is
longer than that.  Sparse hand keys thus still draw as the slerped curve
they play as (0.5 s apart: 10 samples between them), while keys at 20 Hz
or denser (mocap, baked FBX at 24-30 frames/s) are sampled exactly at the
keys and nothing more.  The rest pose and clips of zero duration have the
single sample 0.

The values are what the viewer plays: the tracks are sampled by the clip
library's own numpy sampler (:class:`game.anim.clip_library.AnimatedTracks`,
shortest-path slerp, lerp, ends held; single-key and missing tracks hold
the library's constant), restricted to the joint's folded chain, and the
chain is composed parent-first into the transform *relative to the visible
parent* (exactly :func:`game.ui.inspector.folded_local`, vectorised).

Made continuous for drawing:

* **quaternion**: the first sample has ``w >= 0``; every later one is put in
  the hemisphere of the one before (negated where ``dot < 0``), so the
  stored sign flips of the file (see :mod:`game.analysis.diagnostics`) do
  not show as jumps of the components.
* **euler**: Blender's 'XYZ' order of the inspector (:mod:`game.core.euler`,
  ``R = Rz(z) Ry(y) Rx(x)``).  Each rotation has two Euler solutions, ``(x,
  y, z)`` with ``y`` in [-90, 90] and ``(x + 180, 180 - y, z + 180)``.  The
  first sample takes the principal one (the inspector's numbers); between
  two consecutive samples the branch changes when the other solution is
  nearer the previous sample (Euclidean distance of the per-angle
  differences, each wrapped into [-180, 180]).  Which branch is nearer
  depends only on the two principal solutions, so the branch of every
  sample is a running parity (one ``cumsum``).  Then each angle is
  unwrapped: moved by a multiple of 360 to lie within 180 of the previous
  sample (``np.unwrap``), so a spin of 720 degrees reads 0 ... 720.  At the
  gimbal lock (``|cos y| < game.core.euler.GIMBAL_COS``: only ``x - z``
  (y = +90) or ``x + z`` (y = -90) is defined) a sample takes no part in the
  branch choice; it gets the member of its one-parameter family nearest the
  previous unlocked sample (the next one where none comes before), so a
  curve passing through the lock does not spike.  Values may therefore
  differ from the inspector's by multiples of 360 or by the other branch:
  the same rotation, drawn without jumps.
* **speed**: per pair of consecutive samples, the shortest-path angle
  between them (:func:`game.analysis.diagnostics.rotation_degrees`,
  ``2 acos(|dot|)``) over their time step, placed at the pair's midpoint
  (``speed_times``, n - 1 of them).  Sampled at the keys, a pair of
  samples is a pair of keys: the speed is the diagnostics' ``v_k``.

Flip and jump marks are the diagnostics' own (:class:`FlipTable` rows of
the chain's joints, from the table passed in, else
:func:`game.analysis.diagnostics.rotation_flips` of the clip); every mark's
time is a key time, hence a sample (``flip_samples``).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from game.analysis import diagnostics
from game.analysis.diagnostics import FlipTable
from game.anim.clip_library import AnimatedTracks, ClipLibrary
from game.core import euler, topology, vqs
from game.core.model import KINDS, Clip, Model, TrackSet

GRID_SAMPLES = 1024     # the grid step is duration / GRID_SAMPLES ...
GRID_RATE = 20.0        # ... but no finer than 1 / GRID_RATE seconds
SERIES = ("euler", "quaternion", "translation", "scale", "speed")
LABELS = {"euler": ("x", "y", "z"), "quaternion": ("w", "x", "y", "z"),
          "translation": ("x", "y", "z"), "scale": ("s",), "speed": ("speed",)}


# --- sample times --------------------------------------------------------------------------

def grid_step(duration: float) -> float:
    """Seconds: the longest step between samples, ``max(duration /
    GRID_SAMPLES, 1 / GRID_RATE)``."""
    return max(float(duration) / GRID_SAMPLES, 1.0 / GRID_RATE)


def sample_times(key_times, duration: float, step: float | None = None) -> np.ndarray:
    """Sorted unique seconds: ``key_times`` within [0, duration], 0 and
    ``duration``, and evenly spaced fill-ins in every gap longer than
    ``step`` seconds (default :func:`grid_step`; module docstring).
    ``[0.0]`` for a duration of zero (or not finite)."""
    if not (np.isfinite(duration) and duration > 0):
        return np.zeros(1)
    keys = np.asarray(key_times, np.float64)
    times = np.unique(np.concatenate([keys[(keys >= 0) & (keys <= duration)], [0.0, float(duration)]]))
    step = grid_step(duration) if step is None else float(step)
    gaps = np.diff(times)
    parts = np.maximum(np.ceil(gaps / step - 1e-9).astype(np.int64), 1)     # sub-steps per gap
    if np.all(parts == 1):
        return times
    starts = np.repeat(times[:-1], parts)
    heads = np.cumsum(parts) - parts
    within = np.arange(int(parts.sum())) - np.repeat(heads, parts)          # 0 .. parts - 1
    filled = starts + np.repeat(gaps / parts, parts) * within
    return np.append(filled, times[-1])


def _track_times(tracks: TrackSet, joints) -> list[np.ndarray]:
    """Key times of the tracks of ``joints`` in ``tracks``."""
    out = []
    for joint in joints:
        track = tracks.track(int(joint))
        if track is not None:
            out.append(np.asarray(track.times, np.float64))
    return out


def _union(arrays: list[np.ndarray]) -> np.ndarray:
    return np.unique(np.concatenate(arrays)) if arrays else np.zeros(0)


# --- sampling one joint's chain --------------------------------------------------------------

def _sub_tracks(tracks: TrackSet, joints) -> tuple[TrackSet, list[int]]:
    """The tracks of ``joints`` with two or more keys, packed on their own,
    and the positions (in ``joints``) of the joints they animate."""
    counts = tracks.counts()
    rows, where = [], []
    for position, joint in enumerate(joints):
        hits = np.flatnonzero(tracks.joints == joint)
        if len(hits) and counts[hits[0]] > 1:
            rows.append(int(hits[0]))
            where.append(position)
    width = tracks.values.shape[1] if tracks.values.ndim == 2 else 1
    if not rows:
        return TrackSet.empty(width), where
    keys = [np.arange(tracks.offsets[r], tracks.offsets[r + 1]) for r in rows]
    lengths = [len(k) for k in keys]
    keys = np.concatenate(keys)
    sub = TrackSet(tracks.joints[rows].astype(np.int32),
                   np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64),
                   np.asarray(tracks.times[keys], np.float64),
                   np.asarray(tracks.values[keys], np.float64).reshape(len(keys), width))
    return sub, where


def _sample_kind(library: ClipLibrary, clip_index: int, clip: Clip | None, kind: int, chain,
                 times: np.ndarray) -> np.ndarray:
    """(n, len(chain), width) values of one kind (0 t, 1 q, 2 s) of the chain's
    joints at ``times``, as :meth:`ClipLibrary.sample_into` gives them."""
    constant = np.asarray(library.constant[clip_index][kind], np.float64)[list(chain)]
    constant = constant.reshape(len(chain), -1)
    out = np.repeat(constant[None], len(times), axis=0)
    if clip is None:
        return out
    sub, where = _sub_tracks(clip.tracks(KINDS[kind]), chain)
    if not where:
        return out
    tracks = AnimatedTracks.from_tracks(sub)
    i, j, u = tracks.locate(times)
    if kind == 1:
        out[:, where] = tracks.slerp(i, j, u)
    else:
        v0, v1 = np.take(tracks.values, i, 0), np.take(tracks.values, j, 0)
        out[:, where] = v0 + (v1 - v0) * u[..., None]
    return out


def folded_samples(model: Model, library: ClipLibrary, clip_index: int, joint: int, times: np.ndarray):
    """(t (n, 3), q (n, 4) unit, s (n,)): ``joint``'s transform relative to
    its visible parent at ``times`` (the locals of its folded helpers
    composed parent-first with its own, as ``inspector.folded_local``)."""
    skeleton = model.skeleton
    chain = topology.folded_joints(skeleton.parents, skeleton.hidden, joint)
    clip = model.clips[clip_index] if 0 <= clip_index < len(model.clips) else None
    t, q, s = (_sample_kind(library, clip_index, clip, kind, chain, times) for kind in range(3))
    out_t, out_q, out_s = t[:, -1], q[:, -1], s[:, -1, 0]
    for position in range(len(chain) - 2, -1, -1):
        out_t, out_q, out_s = vqs.compose((out_t, out_q, out_s), (t[:, position], q[:, position], s[:, position, 0]))
    return out_t, vqs.quat_normalize(out_q), out_s


# --- continuity ----------------------------------------------------------------------------------

def continuous_quaternions(q: np.ndarray) -> np.ndarray:
    """``q (n, 4)`` with signs made continuous: the first with ``w >= 0``,
    each later one in the hemisphere of the one before."""
    q = vqs.hemisphere_continuous(q)
    if len(q) and q[0, 0] < 0:
        q *= -1.0
    return q


def _wrap(degrees: np.ndarray) -> np.ndarray:
    """Angles into [-180, 180)."""
    return (degrees + 180.0) % 360.0 - 180.0


def _squared(rows: np.ndarray) -> np.ndarray:
    return np.einsum("ki,ki->k", rows, rows)


def _other_solution(angles: np.ndarray) -> np.ndarray:
    """The second XYZ solution ``(x + 180, 180 - y, z + 180)`` of the same rotations."""
    return np.stack([angles[:, 0] + 180.0, 180.0 - angles[:, 1], angles[:, 2] + 180.0], -1)


def continuous_euler(q: np.ndarray) -> np.ndarray:
    """(n, 3) Euler XYZ degrees of unit quaternions ``q (n, 4)`` along time,
    without jumps: branch chosen per sample, angles unwrapped, gimbal-locked
    samples placed next to their neighbours (module docstring)."""
    q = np.asarray(q, np.float64)
    principal = euler.euler_xyz_from_quat(q)
    if len(q) == 0:
        return principal
    w, x, y, z = vqs.quat_normalize(q).T               # cos y = |first column's x, y|, as euler does
    locked = np.hypot(1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + w * z)) < euler.GIMBAL_COS
    free = np.flatnonzero(~locked)
    out = principal.copy()
    if len(free):
        a = principal[free]
        same = _squared(_wrap(a[1:] - a[:-1]))
        other = _squared(_wrap(a[1:] - _other_solution(a)[:-1]))
        parity = np.concatenate([[0], np.cumsum(other < same) % 2])
        chosen = np.where(parity[:, None] == 1, _other_solution(a), a)
        out[free] = np.unwrap(chosen, period=360.0, axis=0)
        if len(free) < len(q):
            _place_locked(out, principal, locked, free)
    return out


def _place_locked(out: np.ndarray, principal: np.ndarray, locked: np.ndarray, free: np.ndarray) -> None:
    """Give each gimbal-locked sample of ``out`` the Euler angles of its
    family (``x - z`` fixed at y = +90, ``x + z`` at y = -90) nearest the
    previous unlocked sample (the first unlocked one before any)."""
    index = np.where(~locked, np.arange(len(out)), -1)
    before = np.maximum.accumulate(index)
    rows = np.flatnonzero(locked)
    ref = out[np.where(before[rows] >= 0, before[rows], free[0])]
    xr, yr, zr = ref[:, 0], ref[:, 1], ref[:, 2]
    up = principal[rows, 1] > 0
    c = principal[rows, 0]                                 # x carries the whole angle (z = 0)
    spread = np.where(up, xr - zr, xr + zr)                # what is defined there, near the reference
    defined = spread + _wrap(c - spread)
    x = np.where(up, (xr + zr + defined) / 2, (defined + xr - zr) / 2)
    z = np.where(up, (xr + zr - defined) / 2, (defined - xr + zr) / 2)
    y = np.where(up, 90.0, -90.0)
    y = y + 360.0 * np.round((yr - y) / 360.0)
    out[rows] = np.stack([x, y, z], -1)


# --- one joint's channels --------------------------------------------------------------------------

@dataclass
class Channels:
    """The channels of one visible joint of one clip (module docstring).

    ``times`` (n,) seconds; ``euler`` (n, 3) degrees x, y, z (continuous);
    ``quaternion`` (n, 4) w, x, y, z (continuous sign); ``translation``
    (n, 3); ``scale`` (n,); ``speed`` (n - 1,) deg/s at ``speed_times``
    (n - 1,) midpoints; ``keys``: per kind the sorted unique key times of
    the chain (``joints``: the joint, then its folded helpers); ``flips``
    the diagnostics' rows of the chain, ``flip_samples`` (F,) the sample
    index of each row's time.  ``clip`` is the library's index
    (``clip_count``: the rest pose).
    """

    joint: int
    name: str
    clip: int
    duration: float
    joints: list[int]
    times: np.ndarray
    euler: np.ndarray
    quaternion: np.ndarray
    translation: np.ndarray
    scale: np.ndarray
    speed_times: np.ndarray
    speed: np.ndarray
    keys: dict[str, np.ndarray]
    flips: FlipTable
    flip_samples: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))

    @classmethod
    def build(cls, model: Model, clip: int, joint: int, library: ClipLibrary | None = None,
              flips: FlipTable | None = None, step: float | None = None) -> "Channels":
        """The channels of skeleton joint ``joint`` in clip ``clip`` (an index;
        ``len(model.clips)`` or more: the rest pose).  ``library``: the
        model's (default :meth:`ClipLibrary.for_model`); ``flips``: the
        clip's :class:`FlipTable` when the caller has it (the viewer keeps
        one per clip), else it is computed; ``step``: the grid step
        (:func:`sample_times`)."""
        library = library if library is not None else ClipLibrary.for_model(model)
        skeleton = model.skeleton
        real = 0 <= clip < len(model.clips)
        clip = int(clip) if real else library.clip_count
        source = model.clips[clip] if real else None
        chain = topology.folded_joints(skeleton.parents, skeleton.hidden, int(joint))
        keys = {kind: _union(_track_times(source.tracks(kind), chain)) if real else np.zeros(0)
                for kind in KINDS}
        duration = float(library.durations[clip])
        times = sample_times(_union(list(keys.values())), duration, step)
        t, q, s = folded_samples(model, library, clip, int(joint), times)
        q = continuous_quaternions(q)
        speed_times, speed = _speeds(times, q)
        if real:
            table = (flips if flips is not None else diagnostics.rotation_flips(source)).of_joints(chain)
        else:
            table = FlipTable.empty()
        marks = np.clip(np.searchsorted(times, table.times), 0, len(times) - 1).astype(np.int64)
        return cls(int(joint), skeleton.names[joint], clip, duration, chain, times, continuous_euler(q), q,
                   t, s, speed_times, speed, keys, table, marks)

    @property
    def key_times(self) -> np.ndarray:
        """Sorted unique key times of every kind."""
        return _union([k for k in self.keys.values() if len(k)])

    def series(self, kind: str) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
        """(times (m,), values (m, c), component labels (c,)) of one of
        :data:`SERIES`; ``speed`` has its midpoints as times."""
        if kind == "speed":
            return self.speed_times, self.speed[:, None], LABELS[kind]
        if kind not in LABELS:
            raise ValueError(f"unknown series {kind!r}: use one of {', '.join(SERIES)}")
        values = getattr(self, kind)
        return self.times, values.reshape(len(self.times), -1), LABELS[kind]

    def series_keys(self, kind: str) -> np.ndarray:
        """The key times whose ticks go with series ``kind`` (rotation keys for
        the rotation series, translation or scale keys for theirs)."""
        return self.keys["translation" if kind == "translation" else "scale" if kind == "scale" else "rotation"]


def _speeds(times: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(midpoints (n - 1,), deg/s (n - 1,)) of consecutive samples."""
    if len(times) < 2:
        return np.zeros(0), np.zeros(0)
    degrees = diagnostics.rotation_degrees(q[:-1], q[1:])
    return (times[:-1] + times[1:]) / 2, degrees / np.maximum(np.diff(times), diagnostics.MIN_STEP)


# --- morph weights --------------------------------------------------------------------------------

@dataclass
class WeightCurves:
    """Morph target weights of some slots (:meth:`Model.morph_bases`) over a
    clip: ``times`` (n,) seconds (:func:`sample_times` of the slots' key
    times), ``values`` (n, len(slots)) as the viewer plays them
    (:meth:`ClipLibrary.sample_weights`: linear, ends held, defaults where
    not animated), ``names`` ``mesh/target`` per slot, ``keys`` per slot its
    key times (empty where the clip has no track for it)."""

    clip: int
    duration: float
    slots: np.ndarray
    names: list[str]
    times: np.ndarray
    values: np.ndarray
    keys: list[np.ndarray]

    @property
    def key_times(self) -> np.ndarray:
        return _union([k for k in self.keys if len(k)])

    def series(self) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
        return self.times, self.values, tuple(self.names)


def weight_curves(model: Model, clip: int, slots, library: ClipLibrary | None = None,
                  step: float | None = None) -> WeightCurves:
    """The :class:`WeightCurves` of morph ``slots`` (indices) in clip ``clip``
    (``len(model.clips)`` or more: the rest pose, the defaults at 0 s)."""
    library = library if library is not None else ClipLibrary.for_model(model)
    real = 0 <= clip < len(model.clips)
    clip = int(clip) if real else library.clip_count
    slots = np.asarray(slots, np.int64).reshape(-1)
    per_slot = []
    for slot in slots:
        track = model.clips[clip].weights.track(int(slot)) if real else None
        per_slot.append(np.asarray(track.times, np.float64) if track is not None else np.zeros(0))
    duration = float(library.durations[clip])
    times = sample_times(_union([k for k in per_slot if len(k)]), duration, step)
    values = library.sample_weights(clip, times)[:, slots] if library.morph_count else \
        np.zeros((len(times), len(slots)))
    names = model.morph_slot_names()
    return WeightCurves(clip, duration, slots, [names[s] for s in slots], times, values, per_slot)
