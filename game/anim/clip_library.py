"""Every clip of one model prepared for vectorised sampling.

One :class:`ClipLibrary` is built per model and shared by all characters of
that model: it refers to the clips' packed key arrays (stored once, not
copied).  Clip index ``len(clips)`` is the rest pose.

Per clip and kind (translation, rotation, scale) the joints split in two:
*constant* joints (no track, or a single key) whose value is precomputed in
``constant``, and *animated* joints (two or more keys) sampled each frame.
The key pair around a time is found for all animated tracks at once:
directly by arithmetic for evenly spaced keys (BVH, baked FBX), corrected by
one step either way, and by ``searchsorted`` for uneven tracks.

Morph target weights are one more kind, per clip: ``weight_constant[clip]``
(S,) holds every morph slot's weight where the clip does not animate it (the
mesh default, or a single key's value), and ``weight_tracks[clip]`` the
slots with two or more keys, packed like the joints' tracks (width 1,
linear between keys, the end keys held outside them).  The rest pose
(clip ``len(clips)``) shows the defaults.
"""
from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from game.core import vqs
from game.core.model import KINDS, Model, TrackSet, key_ranges

# A track is "even" when every key is within this fraction of a step of its
# grid position: then the arithmetic index is off by at most one.
_EVEN_TOLERANCE = 0.25
# A track is "uniform" when every key is this close (in steps) to its grid
# position: then the compiled sampler needs no key times.
_UNIFORM_TOLERANCE = 1e-6
UNIFORM, EVEN, UNEVEN = 0, 1, 2        # AnimatedTracks.mode


@dataclass
class AnimatedTracks:
    """The animated tracks of one kind in one clip (views onto its TrackSet)."""

    joints: np.ndarray    # (a,) joint index per track
    first: np.ndarray     # (a,) seconds of the first key
    last: np.ndarray      # (a,) seconds of the last key
    inv_step: np.ndarray  # (a,) 1 / mean key spacing
    start: np.ndarray     # (a,) index of the first key in times/values
    hi: np.ndarray        # (a,) index of the last key that can start a pair
    times: np.ndarray     # (K,) the clip's key times for this kind
    values: np.ndarray    # (K, width)
    uneven: np.ndarray    # (a,) bool: needs searchsorted
    shifted: np.ndarray | None = None   # times + track * stride, for searchsorted
    stride: float = 0.0
    slerp_terms: tuple | None = None    # cache of ``pairs`` (computed by the numpy reference only)
    packed: np.ndarray | None = None    # (K, 4 or 8) float32 records: what the kernels read
    mode: np.ndarray | None = None      # (a,) int8 UNIFORM / EVEN / UNEVEN
    frames: np.ndarray | None = None    # (F, record, a) float32 when every track shares one uniform grid

    @classmethod
    def from_tracks(cls, tracks: TrackSet) -> "AnimatedTracks":
        counts = tracks.counts()
        keep = np.flatnonzero(counts > 1)
        start = tracks.offsets[keep]
        end = tracks.offsets[keep + 1]
        first, last = tracks.times[start], tracks.times[end - 1]
        span = last - first
        inv = np.where(span > 0, (counts[keep] - 1) / np.where(span > 0, span, 1.0), 0.0)
        out = cls(tracks.joints[keep], first, last, inv, start, end - 2,
                  tracks.times, tracks.values, np.zeros(len(keep), bool))
        out._find_uneven(counts[keep])
        out._pack()
        return out

    @property
    def pairs(self) -> tuple | None:
        """Rotation only: (angle, 1 / sin angle, sign) of every key pair (k, k+1)
        (see :func:`_slerp_pairs`), computed on first use."""
        if self.slerp_terms is None and self.values.shape[1] == 4:
            self.slerp_terms = _slerp_pairs(self.values)
        return self.slerp_terms

    def _pack(self) -> None:
        """The float32 key records the kernels read, stored once per clip:
        ``frames`` when the tracks are aligned, else ``packed``.

        Vectors: x, y, z, 0 (16 bytes) or the scale alone.  Rotations
        (32 bytes): w, x, y, z, then the pair (k, k+1)'s angle (0 below
        ``vqs.NLERP_ANGLE``: lerp weights) and sign, then padding.
        """
        width = self.values.shape[1]
        if self._aligned():
            self.frames = self._frame_records(width)
        else:
            self.packed = self._records(width)

    def _frame_records(self, width: int) -> np.ndarray:
        """(F, 6 or width, a) float32: per key time, every track's record side by side."""
        count = int(self.hi[0] - self.start[0] + 2)
        rows = self.start[None, :] + np.arange(count)[:, None]          # (F, a) key indices
        if np.array_equal(self.start, self.start[0] + count * np.arange(len(self.start))):
            block = slice(int(self.start[0]), int(self.start[0]) + count * len(self.start))
            values = self.values[block].reshape(len(self.start), count, width).transpose(1, 2, 0)
            take = lambda a: a[block].reshape(len(self.start), count).T       # noqa: E731
        else:                                                                  # tracks apart
            values = self.values[rows].transpose(0, 2, 1)
            take = lambda a: a[rows]                                           # noqa: E731
        frames = np.empty((count, 6 if width == 4 else width, len(self.start)), np.float32)
        frames[:, :width] = values
        if width == 4:
            theta, sign, _ = _pair_angles(self.values)
            frames[:, 4] = take(theta)
            frames[:, 5] = take(sign)
        return frames

    def _aligned(self) -> bool:
        """Every track uniform on the same key times (BVH, baked FBX): then
        the kernels read frame-major records, all tracks of one key time
        side by side (contiguous, vectorisable)."""
        if len(self.joints) == 0 or np.any(self.mode != UNIFORM):
            return False
        counts = self.hi - self.start + 2
        if np.any(counts != counts[0]) or np.any(self.first != self.first[0]) \
                or np.any(self.last != self.last[0]):
            return False
        grid = self.times[self.start[None, :] + np.arange(counts[0])[:, None]]
        return bool(np.all(grid == grid[:, :1]))

    def _records(self, width: int) -> np.ndarray:
        """Per key, float32: the value, and for rotations the pair's angle and sign."""
        if width == 4:
            theta, sign, _ = _pair_angles(self.values)
            packed = np.zeros((len(self.values), 8), np.float32)
            packed[:, :4] = self.values
            packed[:, 4] = theta
            packed[:, 5] = sign
            return packed
        packed = np.zeros((len(self.values), 4 if width == 3 else width), np.float32)
        packed[:, :width] = self.values
        return packed

    def slerp(self, i: np.ndarray, j: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Shortest-path slerp between keys i and j = i + 1 with the
        precomputed pair terms (same result as :func:`game.core.vqs.slerp`)."""
        theta, inv_sin, sign = (np.take(a, i) for a in self.pairs)
        w0 = np.sin((1.0 - u) * theta) * inv_sin
        w1 = np.sin(u * theta) * inv_sin * sign
        out = w0[..., None] * np.take(self.values, i, 0) + w1[..., None] * np.take(self.values, j, 0)
        out /= np.sqrt(np.einsum("...i,...i->...", out, out))[..., None]
        return out

    def _find_uneven(self, counts: np.ndarray) -> None:
        self.mode = np.full(len(counts), UNIFORM, np.int8)
        if len(counts) == 0:
            return
        track = np.repeat(np.arange(len(counts)), counts)
        if int(counts.sum()) == len(self.times):        # every track animated: keys in order
            keys = np.arange(len(self.times))
            key_times = self.times
        else:
            keys = key_ranges(self.start, counts)
            key_times = self.times[keys]
        grid = (key_times - np.repeat(self.first, counts)) * np.repeat(self.inv_step, counts)
        deviation = np.abs(grid - (keys - np.repeat(self.start, counts)))
        # keys are grouped by track (counts > 1 each): the worst key of each track
        track_deviation = np.maximum.reduceat(deviation, np.cumsum(counts) - counts)
        self.mode[track_deviation > _UNIFORM_TOLERANCE] = EVEN
        self.mode[track_deviation > _EVEN_TOLERANCE] = UNEVEN
        off = deviation > _EVEN_TOLERANCE
        if not off.any():
            return
        self.uneven = np.bincount(track[off], minlength=len(counts)) > 0
        self.stride = float(key_times.max() - key_times.min()) + 1.0
        shifted = np.full(len(self.times), -np.inf)
        shifted[keys] = key_times + track * self.stride
        # keys of single-key tracks (not searched) carry the previous value, so
        # the array stays sorted for searchsorted
        self.shifted = np.maximum.accumulate(shifted)

    def locate(self, seconds: np.ndarray):
        """Key pair ``(i, j)`` and fraction ``u`` for times ``seconds (n,)`` -> (n, a) each."""
        tc = np.clip(seconds[:, None], self.first, self.last)
        i = self.start + ((tc - self.first) * self.inv_step).astype(np.int64)
        np.clip(i, self.start, self.hi, out=i)
        if self.shifted is not None:
            self._search_uneven(tc, i)
        i += (self.times[i + 1] <= tc) & (i < self.hi)
        i -= (self.times[i] > tc) & (i > self.start)
        j = i + 1
        t0 = self.times[i]
        u = (tc - t0) / (self.times[j] - t0)
        return i, j, np.nan_to_num(u, nan=0.0, posinf=0.0, neginf=0.0)

    def _search_uneven(self, tc: np.ndarray, i: np.ndarray) -> None:
        cols = np.flatnonzero(self.uneven)
        query = tc[:, cols] + cols * self.stride
        found = np.searchsorted(self.shifted, query, side="right") - 1
        i[:, cols] = np.clip(found, self.start[cols], self.hi[cols])


def _pair_angles(values: np.ndarray):
    """Angle (radians, float32, 0 below ``vqs.NLERP_ANGLE``), sign (+-1, int8)
    and |cos| of every consecutive key pair (k, k+1); the last key's pair is
    (0, +1, 1).  The sign is -1 where dot < 0 (the second key is negated:
    shortest path)."""
    dot = np.einsum("ki,ki->k", values[:-1], values[1:])
    sign = np.append(np.where(dot < 0, -1, 1).astype(np.int8), np.int8(1))
    cos = np.append(np.minimum(np.abs(dot), 1.0), 1.0)
    # arccos loses digits near 0, but there the slerp weights barely depend
    # on the angle (error ~ angle * its error, below 1e-12).
    theta = np.arccos(cos)
    theta[theta < vqs.NLERP_ANGLE] = 0.0
    return theta, sign, cos


def _slerp_pairs(values: np.ndarray):
    """Angle, 1/sin(angle) and sign of every consecutive key pair (k, k+1),
    for the numpy reference slerp.  Below ``vqs.NLERP_ANGLE`` the angle is set
    to a tiny value so the slerp weights become exactly the lerp weights
    (1 - u, u): nlerp."""
    theta, sign, cos = _pair_angles(values)
    tiny = theta < vqs.NLERP_ANGLE
    theta[tiny] = 1e-200
    # 1/sin(theta) = 1/sqrt(1 - cos^2); both weights share it, and the result
    # is normalised, so its rounding cancels
    with np.errstate(divide="ignore"):
        inv_sin = 1.0 / np.sqrt(1.0 - cos * cos)
    inv_sin[tiny] = 1e200
    return theta, inv_sin, sign


# Packed clips are derived data: kept here, per model object, not on the model.
# Weak keys: a model's library goes when the model does.
_LIBRARIES: "weakref.WeakKeyDictionary[Model, ClipLibrary]" = weakref.WeakKeyDictionary()


def attach(model: Model, library: "ClipLibrary") -> None:
    """Use ``library`` (packed elsewhere: the import worker, the cache) for ``model``."""
    _LIBRARIES[model] = library


def attached(model: Model) -> "ClipLibrary | None":
    """The library packed for ``model`` so far, or None (nothing built yet)."""
    return _LIBRARIES.get(model)


def forget(model: Model) -> None:
    """Drop ``model``'s library (its arrays changed: it is rebuilt on next use)."""
    _LIBRARIES.pop(model, None)


class ClipLibrary:
    """A model's clips (plus the rest pose) ready to sample."""

    @classmethod
    def for_model(cls, model: Model) -> "ClipLibrary":
        """The model's library: the one attached to it (by the import worker
        or the model cache), else built on first use and kept for it."""
        library = _LIBRARIES.get(model)
        if library is None:
            library = _LIBRARIES[model] = cls(model)
        return library

    def __init__(self, model: Model):
        skeleton = model.skeleton
        self.joint_count = skeleton.count
        self.clip_count = len(model.clips)           # the rest pose is clip_count
        self.durations = np.array([c.duration for c in model.clips] + [0.0])
        rest = (skeleton.rest_translation, skeleton.rest_rotation, skeleton.rest_scale[:, None])
        self.constant = []   # per clip: (t (J,3), q (J,4), s (J,))
        self.animated = []   # per clip: [AnimatedTracks] * 3
        self.constant_joints = []   # per clip: joints without an animated track, per kind
        self._constant_cache: dict = {}
        for clip in list(model.clips) + [None]:
            const = [r.copy() for r in rest]
            animated = []
            for kind in range(3):
                tracks = clip.tracks(KINDS[kind]) if clip is not None else TrackSet.empty(const[kind].shape[1])
                single = tracks.counts() == 1
                const[kind][tracks.joints[single]] = tracks.values[tracks.offsets[:-1][single]]
                animated.append(AnimatedTracks.from_tracks(tracks))
            self.constant.append((const[0], const[1], const[2][:, 0]))
            self.animated.append(animated)
            self.constant_joints.append(tuple(_other_joints(self.joint_count, a.joints) for a in animated))
        self._pack_weights(model)
        self.frame_seconds = np.array([_frame_seconds(clip, animated + [weights]) for clip, animated, weights
                                       in zip(list(model.clips) + [None], self.animated, self.weight_tracks)])
        self.static_inexact = self._static_inexact(model)
        # one row per clip and the rest pose, and an all-False row (crossfades)
        self.no_exact = self.clip_count + 1
        self.exact_by_clip = np.zeros((self.clip_count + 2, self.joint_count), bool)
        for clip, joints in enumerate(self.static_inexact):
            self.exact_by_clip[clip, joints] = True

    def _pack_weights(self, model: Model) -> None:
        """Per clip (and the rest pose): ``weight_constant`` (S,) float64, the
        defaults with single-key slots set to their key, and ``weight_tracks``,
        the slots with two or more keys (:class:`AnimatedTracks`, width 1)."""
        self.morph_count = model.morph_count
        defaults = model.morph_defaults()
        self.weight_constant = []
        self.weight_tracks = []
        for clip in list(model.clips) + [None]:
            tracks = clip.weights if clip is not None else TrackSet.empty(1)
            constant = defaults.copy()
            single = tracks.counts() == 1
            constant[tracks.joints[single]] = tracks.values[tracks.offsets[:-1][single], 0]
            self.weight_constant.append(constant)
            self.weight_tracks.append(AnimatedTracks.from_tracks(tracks))

    def _static_inexact(self, model: Model) -> list[np.ndarray]:
        """Per clip (and rest): joints without any track whose rest matrix is
        not exactly a VQS (non-uniform scale); their matrix is used as is."""
        nonuniform = model.skeleton.rest_nonuniform
        out = []
        for clip in list(model.clips) + [None]:
            mask = nonuniform.copy()
            if clip is not None:
                mask[clip.animated_joints()] = False
            out.append(np.flatnonzero(mask))
        return out

    def constant_as(self, clip: int, dtype):
        """The clip's constant (t, q, s) in ``dtype``, contiguous (cached)."""
        key = (clip, np.dtype(dtype).str)
        cached = self._constant_cache.get(key)
        if cached is None:
            cached = self._constant_cache[key] = tuple(
                np.ascontiguousarray(a, dtype=dtype) for a in self.constant[clip])
        return cached

    def fill_constant(self, clip: int, t: np.ndarray, q: np.ndarray, s: np.ndarray):
        """Write the clip's constant values into every row; return its
        animated tracks (translation, rotation, scale) still to sample."""
        const_t, const_q, const_s = self.constant[clip]
        t[:] = const_t
        q[:] = const_q
        s[:] = const_s
        return self.animated[clip]

    def sample_into(self, clip: int, seconds: np.ndarray, t: np.ndarray, q: np.ndarray,
                    s: np.ndarray) -> None:
        """Write the local VQS of characters playing ``clip`` at ``seconds (n,)``.

        ``t (n, J, 3)``, ``q (n, J, 4)`` (w, x, y, z), ``s (n, J)`` are
        written whole (they may be views of selected rows).  Times outside a
        track's keys hold its first/last key; translation and scale lerp,
        rotation slerps along the shortest path.
        """
        tracks_t, tracks_q, tracks_s = self.fill_constant(clip, t, q, s)
        if len(tracks_t.joints):
            i, j, u = tracks_t.locate(seconds)
            t[:, tracks_t.joints] = vqs.lerp(np.take(tracks_t.values, i, 0), np.take(tracks_t.values, j, 0), u)
        if len(tracks_q.joints):
            i, j, u = tracks_q.locate(seconds)
            q[:, tracks_q.joints] = tracks_q.slerp(i, j, u)
        if len(tracks_s.joints):
            i, j, u = tracks_s.locate(seconds)
            v0, v1 = tracks_s.values[i, 0], tracks_s.values[j, 0]
            s[:, tracks_s.joints] = v0 + (v1 - v0) * u

    def sample_weights_into(self, clip: int, seconds: np.ndarray, weights: np.ndarray) -> None:
        """Write the morph weights ``weights (n, S)`` of characters playing
        ``clip`` at ``seconds (n,)`` (written whole; it may be a view of
        selected rows).  Slots the clip does not animate hold their default
        (or single key); times outside a track's keys hold its first/last
        key; between keys the weight is ``w0 (1 - u) + w1 u`` (exactly the
        key on a key, at either end of a pair)."""
        weights[...] = self.weight_constant[clip]
        tracks = self.weight_tracks[clip]
        if len(tracks.joints):
            i, j, u = tracks.locate(seconds)
            weights[:, tracks.joints] = tracks.values[i, 0] * (1.0 - u) + tracks.values[j, 0] * u

    def sample_weights(self, clip: int, seconds) -> np.ndarray:
        """Like :meth:`sample_weights_into`, returning a new ``(n, S)`` float64 array."""
        seconds = np.atleast_1d(np.asarray(seconds, dtype=np.float64))
        weights = np.empty((len(seconds), self.morph_count))
        self.sample_weights_into(clip, seconds, weights)
        return weights

    def sample(self, clip: int, seconds: np.ndarray):
        """Like :meth:`sample_into`, returning new ``(t, q, s)`` arrays."""
        n, count = len(seconds), self.joint_count
        t, q, s = np.empty((n, count, 3)), np.empty((n, count, 4)), np.empty((n, count))
        self.sample_into(clip, np.asarray(seconds, dtype=np.float64), t, q, s)
        return t, q, s


def _other_joints(count: int, joints: np.ndarray) -> np.ndarray:
    """int32 indices in [0, count) not in ``joints``."""
    mask = np.ones(count, bool)
    mask[joints] = False
    return np.flatnonzero(mask).astype(np.int32)


def _frame_seconds(clip, animated: list[AnimatedTracks]) -> float:
    """A clip's frame interval in seconds, for frame numbers and single-frame steps.

    1 / ticks-per-second when the file gives a frame-like rate (<= 240/s:
    BVH, FBX); otherwise the finest per-track median key spacing (X files
    count 4800 ticks/s, glTF and Collada 1000); 1/30 s when nothing moves.
    """
    if clip is not None and not clip.ticks_per_second_defaulted and clip.ticks_per_second <= 240:
        return 1.0 / clip.ticks_per_second
    spacings = []
    for tracks in animated:
        for k in range(len(tracks.joints)):            # once per track, at load
            gaps = np.diff(tracks.times[tracks.start[k]:tracks.hi[k] + 2])
            gaps = gaps[gaps > 1e-9]
            if len(gaps):
                spacings.append(float(np.median(gaps)))
    return min(spacings) if spacings else 1.0 / 30.0
