"""Checks on loaded animation data that ``--info``, the timeline and the view report.

Rotation flips (issue 7) compare each pair of consecutive keys of a joint's
rotation track (quaternions w, x, y, z, unit):

* **sign**: ``dot(q_k, q_{k+1}) < 0``.  The keys may still be the same (or
  a nearby) rotation: q and -q are one rotation.  Shortest-path slerp (what
  the viewer does) takes the short way anyway; a player that lerps the raw
  components, or an exporter that converts to Euler angles, may not.
* **jump**: the shortest-path angle between the two keys,
  ``2 * acos(|dot|)`` in degrees, is greater than ``jump_degrees``.  Measured
  per consecutive key pair, *not* per second: it is about what one key
  step does, whatever the key rate.

The default threshold, :data:`JUMP_DEGREES` = 30 degrees per key, is well
above anything captured motion does between frames (at 60-120 Hz, 30
degrees in one frame is 1800-3600 degrees per second: in practice a marker
swap, a gimbal/Euler-conversion artefact or a T-pose first frame), while a
fast hand-keyed swing at 24-30 keys per second stays below it.  Sparse key
sets (one key every half second) legitimately exceed it: there the mark
means "large change between keys", which is still worth a look because
slerp can only ever take the shorter way (< 180 degrees) between two keys.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from game.core.model import Clip, Model

JUMP_DEGREES = 30.0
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
    jump_degrees: float = JUMP_DEGREES

    @classmethod
    def empty(cls, jump_degrees: float = JUMP_DEGREES) -> "FlipTable":
        return cls(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0),
                   np.zeros(0, "<U4"), np.zeros(0), jump_degrees)

    def __len__(self) -> int:
        return len(self.joints)

    def __iter__(self):
        for row in range(len(self)):
            yield Flip(int(self.joints[row]), int(self.keys[row]), float(self.times[row]),
                       str(self.kinds[row]), float(self.degrees[row]))

    def select(self, mask: np.ndarray) -> "FlipTable":
        """The rows where ``mask`` (bool (F,)) is true, order kept."""
        return FlipTable(self.joints[mask], self.keys[mask], self.times[mask], self.kinds[mask],
                         self.degrees[mask], self.jump_degrees)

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


def _flagged_pairs(tracks, jump_degrees: float):
    """Pairs ``(k, k + 1)`` of packed keys within one track that are sign
    flips (code 1) or jumps (code 0): (first keys k, codes, degrees, track of
    every key).  Only the flagged pairs get the accurate angle; the jump test
    is ``|cos(angle / 2)| < cos(jump_degrees / 2)`` on all pairs."""
    q = np.asarray(tracks.values, np.float64)
    counts = tracks.counts()
    track_of_key = np.repeat(np.arange(len(counts)), counts)
    inside = track_of_key[:-1] == track_of_key[1:]
    squared = np.einsum("ki,ki->k", q, q)
    dots = np.einsum("ki,ki->k", q[:-1], q[1:])
    cos_half = np.abs(dots) / np.sqrt(squared[:-1] * squared[1:])
    sign = np.flatnonzero((dots < 0) & inside)
    jump = np.flatnonzero((cos_half < np.cos(np.radians(jump_degrees) / 2)) & inside)
    code = np.repeat(np.array([1, 0], np.int64), [len(sign), len(jump)])
    pairs = np.concatenate([sign, jump])
    return pairs, code, rotation_degrees(q[pairs], q[pairs + 1]), track_of_key


def rotation_flips(clip: Clip, jump_degrees: float = JUMP_DEGREES) -> FlipTable:
    """Sign flips and jumps over ``jump_degrees`` (strictly greater) between
    consecutive rotation keys of every joint of ``clip``; pairs are never
    formed across two tracks.  Vectorised over all packed keys (a 2-minute
    120 Hz clip with 100 joints is 1.4 million keys); only flagged pairs get
    the accurate angle."""
    tracks = clip.rotation
    if len(tracks.times) < 2:
        return FlipTable.empty(jump_degrees)
    pairs, code, degrees, track_of_key = _flagged_pairs(tracks, jump_degrees)
    later = pairs + 1
    track = track_of_key[later]
    rank = np.argsort(np.argsort(tracks.joints, kind="stable"))    # track -> place in joint order
    order = np.argsort((rank[track] * len(tracks.times) + later) * 2 + code)   # jump before sign
    later, track = later[order], track[order]
    return FlipTable(tracks.joints[track].astype(np.int64),
                     (later - tracks.offsets[track]).astype(np.int64),
                     tracks.times[later].astype(np.float64),
                     np.array(["jump", "sign"], dtype="<U4")[code[order]], degrees[order],
                     jump_degrees)


def model_flips(model: Model, jump_degrees: float = JUMP_DEGREES) -> list[FlipTable]:
    """:func:`rotation_flips` of every clip of ``model``, in clip order."""
    return [rotation_flips(clip, jump_degrees) for clip in model.clips]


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
