"""Checks on loaded animation data that ``--info``, the timeline and the view report.

Rotation flips (issue 7) compare each pair of consecutive keys ``(k, k+1)``
of a joint's rotation track (quaternions w, x, y, z, unit):

* **sign**: ``dot(q_k, q_{k+1}) < 0``.  The keys may still be the same (or
  a nearby) rotation: q and -q are one rotation.  Shortest-path slerp (what
  the viewer does) takes the short way anyway; a player that lerps the raw
  components, or an exporter that converts to Euler angles, may not.
* **jump** (issue 12): the pair turns far faster than the joint itself turns
  around it, i.e. an outlier of the joint's own angular speed.  With
  ``a_k`` the shortest-path angle of the pair (``2 acos(|dot|)``, degrees)
  and ``dt_k = t_{k+1} - t_k`` its key step (seconds), its speed is
  ``v_k = a_k / dt_k`` degrees per second, and its typical speed ``m_k`` is
  the median of ``v_j`` over the pairs ``j`` of the same track with
  ``1 <= |j - k| <= JUMP_WINDOW`` (the pair itself left out; fewer pairs at
  the ends of a track, and ``m_k = 0`` for a track of one pair).  The pair
  is a jump when::

      v_k > JUMP_FACTOR * max(m_k, JUMP_FLOOR)

  :data:`JUMP_FACTOR` = 15, :data:`JUMP_FLOOR` = 180 degrees per second
  (half a turn), :data:`JUMP_WINDOW` = 4 pairs on each side.  Being a
  speed, the test does not depend on the key rate: sparse hand keys
  (45 degrees every 0.5 s, 90 degrees per second) are judged like dense
  ones, and steady motion is never a jump however far apart its keys are.
  The floor keeps nearly still joints from flagging noise: a joint at rest
  needs more than 2700 degrees per second to jump (22.5 degrees in one
  120 Hz frame, 90 degrees in one 30 Hz key).  The median ignores the
  pair itself and shrugs off a neighbouring glitch, so one bad key between
  good ones makes two jumps: the pair into it (at its time) and the pair
  out of it (at the next key's time); a step that stays makes one.  Keys
  more than 1/15 s apart can never jump (a pair turns 180 degrees at most),
  so sparse hand keys get no jump marks at all.  On the CMU mocap of the
  Debian test models (120 Hz) what passes is the T-pose first frame, toes
  stepping 24-40 degrees in one frame and a thumb flipping 175 degrees
  between frames: 01_03.bvh has 41 jumps at 11 places (the old fixed rule,
  30 degrees per key, marked 84 all along it), 01_01.bvh 9.  Pairs at
  10-15x (mostly fingers and toes turning 15-20 degrees in a frame) and
  ordinary jitter of a few degrees per frame are not marked.  A zero or
  negative key step (only in unsanitised data) counts as ``MIN_STEP``
  seconds, so any turn over ~3e-6 degrees there is a jump.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from game.core.model import Clip, Model

JUMP_FACTOR = 15.0     # a jump turns faster than this many times the typical speed
JUMP_FLOOR = 180.0     # degrees per second: the typical speed never counts as less
JUMP_WINDOW = 4        # neighbouring pairs on each side whose median speed is typical
MIN_STEP = 1e-9        # seconds: the key step used where times do not increase
KINDS = ("sign", "jump")


@dataclass(frozen=True)
class Flip:
    """One flagged pair of consecutive rotation keys of one joint.

    ``key`` is the index, within the joint's rotation track, of the *later*
    key of the pair (>= 1) and ``time`` its time in seconds (where the pop
    shows); ``kind`` is ``"sign"`` or ``"jump"``; ``degrees`` the
    shortest-path angle between the two keys (0..180).
    """

    joint: int
    key: int
    time: float
    kind: str
    degrees: float


@dataclass
class FlipTable:
    """Every flip of one clip as parallel arrays, sorted by joint, then time,
    then kind ("jump" before "sign").  A key pair that is both a sign flip
    and a jump appears twice, once per kind."""

    joints: np.ndarray    # int64 (F,) skeleton joint index
    keys: np.ndarray      # int64 (F,) index of the later key within its track
    times: np.ndarray     # float64 (F,) seconds of the later key
    kinds: np.ndarray     # str (F,) "sign" | "jump"
    degrees: np.ndarray   # float64 (F,) shortest-path angle between the keys
    jump_factor: float = JUMP_FACTOR   # the jump rule the table was made with
    jump_floor: float = JUMP_FLOOR     # (degrees per second; module docstring)

    @classmethod
    def empty(cls, jump_factor: float = JUMP_FACTOR, jump_floor: float = JUMP_FLOOR) -> "FlipTable":
        return cls(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0),
                   np.zeros(0, "<U4"), np.zeros(0), jump_factor, jump_floor)

    def __len__(self) -> int:
        return len(self.joints)

    def __iter__(self):
        for row in range(len(self)):
            yield Flip(int(self.joints[row]), int(self.keys[row]), float(self.times[row]),
                       str(self.kinds[row]), float(self.degrees[row]))

    def select(self, mask: np.ndarray) -> "FlipTable":
        """The rows where ``mask`` (bool (F,)) is true, order kept."""
        return FlipTable(self.joints[mask], self.keys[mask], self.times[mask], self.kinds[mask],
                         self.degrees[mask], self.jump_factor, self.jump_floor)

    def of_joints(self, joints) -> "FlipTable":
        """The flips of the given joint index or indices."""
        return self.select(np.isin(self.joints, np.atleast_1d(np.asarray(joints, np.int64))))

    def of_kind(self, kind: str) -> "FlipTable":
        return self.select(self.kinds == kind)

    def counts(self, kind: str | None = None) -> dict[int, int]:
        """Per joint with flips (of ``kind``, or of any kind): how many."""
        joints = self.joints if kind is None else self.joints[self.kinds == kind]
        found, counts = np.unique(joints, return_counts=True)
        return {int(j): int(c) for j, c in zip(found, counts)}

    def joints_near(self, seconds: float, within: float) -> np.ndarray:
        """Sorted unique joints with a flip at ``|time - seconds| <= within``
        seconds (for highlighting joints in the view around the playhead)."""
        return np.unique(self.joints[np.abs(self.times - seconds) <= within])


def rotation_degrees(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Shortest-path rotation angles in degrees (0..180) between quaternions
    ``a`` and ``b`` ``(n, 4)`` (w, x, y, z): ``2 acos(|dot|)``, computed as
    ``4 atan2(|a - b|, |a + b|)`` with ``b`` on ``a``'s side of the sphere and
    both renormalised, which stays accurate near 0 (where acos of a dot
    product of 1 +- 1e-16 does not), also for keys stored as float32."""
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    a = a / np.sqrt(np.einsum("ki,ki->k", a, a))[:, None]
    b = b / np.sqrt(np.einsum("ki,ki->k", b, b))[:, None]
    b = b * np.where(np.einsum("ki,ki->k", a, b) < 0, -1.0, 1.0)[:, None]
    chord, across = np.linalg.norm(a - b, axis=1), np.linalg.norm(a + b, axis=1)
    return np.degrees(4.0 * np.arctan2(chord, across))


def _pair_cosines(tracks):
    """(q float64 (K, 4), track of every key (K,), inside (K-1,): the pair
    ``(k, k+1)`` lies within one track, dots (K-1,), |cos(angle / 2)| (K-1,),
    which rounding may put a hair over 1)."""
    q = np.asarray(tracks.values, np.float64)
    counts = tracks.counts()
    track_of_key = np.repeat(np.arange(len(counts)), counts)
    inside = track_of_key[:-1] == track_of_key[1:]
    squared = np.einsum("ki,ki->k", q, q)
    dots = np.einsum("ki,ki->k", q[:-1], q[1:])
    cos_half = np.abs(dots) / np.sqrt(squared[:-1] * squared[1:])
    return q, track_of_key, inside, dots, cos_half


def _typical_speeds(speed_of, track_of_pair: np.ndarray, inside: np.ndarray,
                    pairs: np.ndarray) -> np.ndarray:
    """Per pair in ``pairs``: the median speed (``speed_of(indices)``, deg/s)
    of the pairs of the same track within ``JUMP_WINDOW`` of it, itself
    excluded (fewer at a track's ends); 0 where there is none."""
    offsets = np.concatenate([np.arange(-JUMP_WINDOW, 0), np.arange(1, JUMP_WINDOW + 1)])
    near = pairs[:, None] + offsets
    valid = (near >= 0) & (near < len(inside))
    near = np.clip(near, 0, len(inside) - 1)
    valid &= inside[near] & (track_of_pair[near] == track_of_pair[pairs][:, None])
    ranked = np.sort(np.where(valid, speed_of(near), np.inf), axis=1)
    count = valid.sum(axis=1)
    rows = np.arange(len(pairs))
    low = ranked[rows, np.maximum(count - 1, 0) // 2]
    high = ranked[rows, np.maximum(count, 1) // 2]
    return np.where(count > 0, (low + high) / 2, 0.0)


def _jump_pairs(times, track_of_key, inside, cos_half, factor: float, floor: float) -> np.ndarray:
    """Packed first keys ``k`` of the pairs that are jumps (module docstring).
    Only pairs faster than ``factor * floor`` can be: a whole-array cosine
    test with the clip's shortest key step finds them, and only they (and
    their neighbours) get speeds and a median."""
    steps = np.maximum(np.diff(np.asarray(times, np.float64)), MIN_STEP)
    least = factor * floor * np.min(np.where(inside, steps, np.inf))     # degrees
    fast = np.flatnonzero(inside & (cos_half < np.cos(np.radians(min(least, 180.0)) / 2)))

    def speed_of(pairs):
        return np.degrees(2.0 * np.arccos(np.minimum(cos_half[pairs], 1.0))) / steps[pairs]

    fast = fast[speed_of(fast) > factor * floor]
    typical = _typical_speeds(speed_of, track_of_key[:-1], inside, fast)
    return fast[speed_of(fast) > factor * np.maximum(typical, floor)]


def _flagged_pairs(tracks, factor: float, floor: float):
    """Pairs ``(k, k + 1)`` of packed keys within one track that are sign
    flips (code 1) or jumps (code 0): (first keys k, codes, degrees, track of
    every key).  Only the flagged pairs get the accurate angle."""
    q, track_of_key, inside, dots, cos_half = _pair_cosines(tracks)
    sign = np.flatnonzero((dots < 0) & inside)
    jump = _jump_pairs(tracks.times, track_of_key, inside, cos_half, factor, floor)
    code = np.repeat(np.array([1, 0], np.int64), [len(sign), len(jump)])
    pairs = np.concatenate([sign, jump])
    return pairs, code, rotation_degrees(q[pairs], q[pairs + 1]), track_of_key


def rotation_flips(clip: Clip, jump_factor: float = JUMP_FACTOR,
                   jump_floor: float = JUMP_FLOOR) -> FlipTable:
    """Sign flips and jumps (a pair faster than ``jump_factor`` times the
    joint's typical speed, itself at least ``jump_floor`` deg/s: module
    docstring) between consecutive rotation keys of every joint of ``clip``;
    pairs are never formed across two tracks.  Vectorised over all packed
    keys (a 2-minute 120 Hz clip with 100 joints is 1.4 million keys); only
    flagged pairs get the accurate angle."""
    tracks = clip.rotation
    if len(tracks.times) < 2:
        return FlipTable.empty(jump_factor, jump_floor)
    pairs, code, degrees, track_of_key = _flagged_pairs(tracks, jump_factor, jump_floor)
    later = pairs + 1
    track = track_of_key[later]
    rank = np.argsort(np.argsort(tracks.joints, kind="stable"))    # track -> place in joint order
    order = np.argsort((rank[track] * len(tracks.times) + later) * 2 + code)   # jump before sign
    later, track = later[order], track[order]
    return FlipTable(tracks.joints[track].astype(np.int64),
                     (later - tracks.offsets[track]).astype(np.int64),
                     tracks.times[later].astype(np.float64),
                     np.array(["jump", "sign"], dtype="<U4")[code[order]], degrees[order],
                     jump_factor, jump_floor)


def model_flips(model: Model, jump_factor: float = JUMP_FACTOR,
                jump_floor: float = JUMP_FLOOR) -> list[FlipTable]:
    """:func:`rotation_flips` of every clip of ``model``, in clip order."""
    return [rotation_flips(clip, jump_factor, jump_floor) for clip in model.clips]


def sign_flips(clip: Clip) -> dict[int, int]:
    """Per joint, how many consecutive rotation keys have a negative dot
    product (q and -q: the same rotation, stored with opposite signs)."""
    return rotation_flips(clip).counts("sign")


def unanimated_joints(model: Model) -> list[int]:
    """Visible joints that no clip animates (they keep their rest transform)."""
    animated = set()
    for clip in model.clips:
        animated.update(int(j) for j in clip.animated_joints())
    skeleton = model.skeleton
    return [j for j in skeleton.visible_indices() if j not in animated]
