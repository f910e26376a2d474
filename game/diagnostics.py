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

from game.model import Clip, Model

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


def pair_angles(values: np.ndarray):
    """Dot products and shortest-path rotation angles in degrees (0..180)
    of consecutive quaternions ``values (K, 4)`` (w, x, y, z) -> (K-1,) each.

    The angle is ``2 acos(|dot|)``, computed as ``4 atan2(|a - b|, |a + b|)``
    with ``b`` on ``a``'s side of the sphere and both renormalised: accurate
    near 0 (where acos of a dot product that is 1 +- 1e-16 is not), also for
    keys stored as float32.
    """
    q = np.asarray(values, np.float64)
    q = q / np.sqrt(np.einsum("ki,ki->k", q, q))[:, None]
    a, b = q[:-1], q[1:]
    dots = np.einsum("ki,ki->k", a, b)
    b = b * np.where(dots < 0, -1.0, 1.0)[:, None]
    chord, across = np.linalg.norm(a - b, axis=1), np.linalg.norm(a + b, axis=1)
    return dots, np.degrees(4.0 * np.arctan2(chord, across))


def _flagged_pairs(tracks, jump_degrees: float):
    """Pairs ``(k, k + 1)`` of packed keys within one track that are sign
    flips (code 1) or jumps (code 0): (first key k, code, degrees of every pair)."""
    counts = tracks.counts()
    track_of_key = np.repeat(np.arange(len(counts)), counts)
    inside = track_of_key[:-1] == track_of_key[1:]
    dots, degrees = pair_angles(tracks.values)
    sign = np.flatnonzero((dots < 0) & inside)
    jump = np.flatnonzero((degrees > jump_degrees) & inside)
    code = np.repeat(np.array([1, 0], np.int64), [len(sign), len(jump)])
    return np.concatenate([sign, jump]), code, degrees, track_of_key


def rotation_flips(clip: Clip, jump_degrees: float = JUMP_DEGREES) -> FlipTable:
    """Sign flips and jumps over ``jump_degrees`` (strictly greater) between
    consecutive rotation keys of every joint of ``clip``; pairs are never
    formed across two tracks.  One vectorised pass over the packed keys:
    about 35 ms for 2 minutes at 120 Hz with 100 joints (1.4 million keys)."""
    tracks = clip.rotation
    if len(tracks.times) < 2:
        return FlipTable.empty(jump_degrees)
    pairs, code, degrees, track_of_key = _flagged_pairs(tracks, jump_degrees)
    later = pairs + 1
    track = track_of_key[later]
    rank = np.argsort(np.argsort(tracks.joints, kind="stable"))    # track -> place in joint order
    order = np.argsort((rank[track] * len(tracks.times) + later) * 2 + code)   # jump before sign
    pairs, later, track = pairs[order], later[order], track[order]
    return FlipTable(tracks.joints[track].astype(np.int64),
                     (later - tracks.offsets[track]).astype(np.int64),
                     tracks.times[later].astype(np.float64),
                     np.array(["jump", "sign"], dtype="<U4")[code[order]], degrees[pairs],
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
