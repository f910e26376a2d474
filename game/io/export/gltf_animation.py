"""Clips as glTF animations: per exported joint (see :mod:`.gltf_skeleton`)
and kind, one LINEAR channel (translation, rotation, scale).

Key times (seconds):

* A kind whose value, folded through the joint's helper chain, is still
  an interpolation of one track (the usual case: only the joint itself is
  animated, or its helpers' keys enter linearly) keeps the original key
  times of the tracks it depends on: exact at and between keys.  That is
  rotation and scale with at most one track in the chain, and translation
  when every node above an animated or offset translation is static.
* Otherwise the kind is sampled: at every key time of the clip and
  halfway between consecutive ones (exact there), then refined: wherever
  the channel's interpolation halfway between two of its keys is off the
  viewer's pose by more than 1e-7 of the skeleton size, that midpoint
  becomes a key too (:func:`refine`).

Values come from posing the clip (:func:`game.anim.posing.pose_at`) at
those times and reading each joint's transform relative to its visible
parent, so the exported world poses are the viewer's.  A clip whose keys
end before its duration gets one more key at the duration (its
pose held) on its first channel, so the animation lasts as long.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from game.anim import posing, reduce
from game.anim.clip_library import ClipLibrary
from game.core import vqs
from game.core.model import KINDS, Clip, Model
from game.io.export.gltf_skeleton import JointNodes, local_matrices, trs


@dataclass
class Channel:
    """One exported channel: node position ``joint`` (into JointNodes.joints),
    ``kind``, ``times`` (K,) seconds, ``exact`` (original key times) or sampled."""

    joint: int
    kind: str
    times: np.ndarray
    exact: bool
    values: np.ndarray = field(default=None)


def _track_times(clip: Clip) -> dict[tuple[int, str], np.ndarray]:
    """(skeleton joint, kind) -> that track's key times."""
    out = {}
    for kind in KINDS:
        tracks = clip.tracks(kind)
        for k, joint in enumerate(tracks.joints):
            out[(int(joint), kind)] = tracks.times[tracks.offsets[k]:tracks.offsets[k + 1]]
    return out


def _static_translation(model: Model, joint: int) -> bool:
    return bool(np.allclose(model.skeleton.rest_translation[joint], 0.0))


def plan_channels(model: Model, clip: Clip, nodes: JointNodes) -> list[Channel]:
    """The channels of ``clip`` and their key times (see the module doc).

    A track whose keys all hold one value counts as static here (its value
    still comes through the posing)."""
    keyed = _track_times(clip)
    varying = _varying_tracks(clip)
    channels = []
    for position, chain in enumerate(nodes.chains):
        tracks = {kind: [n for n in chain if (n, kind) in keyed] for kind in KINDS}
        if not any(tracks.values()):
            continue
        moving = {kind: [n for n in tracks[kind] if (n, kind) in varying] for kind in KINDS}
        for kind in KINDS:
            if not _depends(kind, chain, tracks):
                continue
            if _exact(model, kind, chain, tracks, moving):
                own = [keyed[(n, kind)] for n in moving[kind]] or [keyed[(n, kind)][:1] for n in tracks[kind]] \
                    or [np.zeros(1)]
                channels.append(Channel(position, kind, key_grid(np.concatenate(own), clip.duration), True))
            else:
                channels.append(Channel(position, kind, key_grid(reduce.measured_times(clip), clip.duration),
                                        False))
    return channels


def _varying_tracks(clip: Clip) -> set[tuple[int, str]]:
    """(joint, kind) of the tracks whose keys do not all hold one value."""
    out = set()
    for kind in KINDS:
        tracks = clip.tracks(kind)
        for k, joint in enumerate(tracks.joints):
            values = tracks.values[tracks.offsets[k]:tracks.offsets[k + 1]]
            if len(values) > 1 and not np.all(values == values[:1]):
                out.add((int(joint), kind))
    return out


def key_grid(times: np.ndarray, duration: float) -> np.ndarray:
    """Key times as glTF takes them: within [0, duration] (a key outside
    becomes one at the end it passes: the segment's part inside is the same
    line or slerp, so the values posed there keep it exact) and strictly
    increasing in float32, the written precision (float64 values of those
    float32 times, so they are posed exactly where they are written)."""
    end = max(float(duration), 0.0)
    clamped = np.clip(np.asarray(times, np.float64), 0.0, end) if end > 0 else np.zeros(min(len(times), 1))
    return np.unique(clamped.astype(np.float32)).astype(np.float64)


def _depends(kind: str, chain: list[int], tracks: dict) -> bool:
    """Whether the exported ``kind`` of a chain changes over the clip."""
    if kind != "translation":
        return bool(tracks[kind])
    if tracks["translation"]:
        return True
    # rotation / scale of a node above a node with an offset moves the translation
    moving = [i for i, n in enumerate(chain) if n in tracks["rotation"] or n in tracks["scale"]]
    return bool(moving) and moving[0] < len(chain) - 1


def _exact(model: Model, kind: str, chain: list[int], tracks: dict, moving: dict) -> bool:
    """Whether interpolating the folded ``kind`` between its own keys is the
    viewer's pose: one moving rotation (scale) track in the chain, and for
    translation no moving rotation or scale above an offset (a translation
    track, or a rest translation that is not zero)."""
    if kind in ("rotation", "scale"):
        return len(moving[kind]) <= 1
    for i, n in enumerate(chain):                 # translation = sum of prefix-rotated offsets
        if n in tracks["translation"] or not _static_translation(model, n):
            if any(a in moving["rotation"] or a in moving["scale"] for a in chain[:i]):
                return False
    return True


def sample_channels(model: Model, clip_index: int, channels: list[Channel], nodes: JointNodes,
                    library: ClipLibrary | None = None) -> None:
    """Fill each channel's ``values`` (translation (K, 3); rotation (K, 4)
    x, y, z, w, hemisphere-continuous; scale (K, 3)) from the posed clip;
    sampled channels are then refined (:func:`refine`)."""
    if not channels:
        return
    every = np.unique(np.concatenate([c.times for c in channels]))
    world = posing.pose_at(model, clip_index, every, library).world
    local = local_matrices(nodes, world)                       # (T, N, 4, 4)
    for channel in channels:
        rows = np.searchsorted(every, channel.times)
        channel.values = _component(local[rows, channel.joint], channel.kind)
    sampled = [c for c in channels if not c.exact]
    if sampled:
        points = world[:, nodes.joints, :3, 3].reshape(-1, 3)
        size = float(np.linalg.norm(np.ptp(points, axis=0))) if len(points) else 0.0
        refine(model, clip_index, sampled, nodes, library, max(size, 1e-12))


def _component(matrices: np.ndarray, kind: str) -> np.ndarray:
    t, q, s = trs(matrices)
    return {"translation": t, "rotation": q, "scale": s}[kind]


REFINE_TOLERANCE = 1e-7     # of the skeleton size: what a sampled channel may be off between its keys
REFINE_LEVELS = 12          # bisections at most


def refine(model: Model, clip_index: int, channels: list[Channel], nodes: JointNodes,
           library: ClipLibrary | None, size: float) -> None:
    """Add keys to sampled ``channels`` where interpolating their keys is not
    the viewer's pose: each interval's midpoint is posed, and where the
    channel's own interpolation there is off by more than REFINE_TOLERANCE
    of the skeleton ``size`` (translation: the distance; rotation: the angle
    times ``size``; scale: the difference times ``size``), the midpoint
    becomes a key and its two halves are checked at the next level."""
    limit = REFINE_TOLERANCE * size
    pending = {id(c): np.ones(len(c.times) - 1, bool) for c in channels}
    for _ in range(REFINE_LEVELS):
        mids = {}
        for c in channels:
            m = np.float32((c.times[:-1] + c.times[1:]) / 2.0).astype(np.float64)
            inside = pending[id(c)] & (m > c.times[:-1]) & (m < c.times[1:])
            if inside.any():
                mids[id(c)] = (np.flatnonzero(inside), m[inside])
        if not mids:
            return
        every = np.unique(np.concatenate([m for _, m in mids.values()]))
        local = local_matrices(nodes, posing.pose_at(model, clip_index, every, library).world)
        for c in channels:
            if id(c) not in mids:
                pending[id(c)] = np.zeros(len(c.times) - 1, bool)
                continue
            intervals, m = mids[id(c)]
            true = _component(local[np.searchsorted(every, m), c.joint], c.kind)
            error = _midpoint_error(c.kind, c.values[intervals], c.values[intervals + 1], true, size)
            pending[id(c)] = _insert(c, m[error > limit], true[error > limit])


def _midpoint_error(kind: str, a: np.ndarray, b: np.ndarray, true: np.ndarray, size: float) -> np.ndarray:
    """World-length error of the channel's interpolation halfway from ``a`` to ``b`` against ``true``."""
    if kind != "rotation":
        scale = size if kind == "scale" else 1.0
        return np.linalg.norm((a + b) / 2.0 - true, axis=-1) * scale
    sign = np.where(np.einsum("ki,ki->k", a, b) < 0, -1.0, 1.0)[:, None]
    half = a + b * sign
    half /= np.linalg.norm(half, axis=-1, keepdims=True)          # slerp at u = 1/2
    dot = np.clip(np.abs(np.einsum("ki,ki->k", half, true)), 0.0, 1.0)
    return 2.0 * np.arccos(dot) * size


def _insert(channel: Channel, times: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Put the keys (``times``, ``values``) into ``channel``; return which of
    its new intervals touch an inserted key (the next level checks those)."""
    if len(times) == 0:
        return np.zeros(len(channel.times) - 1, bool)
    all_times = np.concatenate([channel.times, times])
    order = np.argsort(all_times, kind="stable")
    added = np.zeros(len(all_times), bool)
    added[len(channel.times):] = True
    channel.times = all_times[order]
    merged = np.concatenate([channel.values, values])[order]
    channel.values = vqs.hemisphere_continuous(merged) if channel.kind == "rotation" else merged
    added = added[order]
    return added[:-1] | added[1:]


def hold_to_duration(channels: list[Channel], duration: float) -> None:
    """When every channel ends before ``duration`` (seconds), the first one
    gets a key there repeating its last value (the animation keeps its length)."""
    end = np.float32(duration)                      # compared as written
    if not channels or duration <= 0 or max(np.float32(c.times[-1]) for c in channels) >= end:
        return
    first = channels[0]
    first.times = np.append(first.times, duration)
    first.values = np.concatenate([first.values, first.values[-1:]])


def weight_channels(model: Model, clip_index: int, morph_nodes: dict[int, int],
                    library: ClipLibrary | None = None) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """``[(node, times (K,), weights (K, T))]``: per mesh with animated morph
    weights in the clip, its node and its targets' weights at the union of
    those tracks' key times (each track is linear: exact there and between)."""
    clip = model.clips[clip_index]
    tracks = clip.weights
    bases = model.morph_bases()
    out = []
    for mesh, node in sorted(morph_nodes.items()):
        slots = range(int(bases[mesh]), int(bases[mesh + 1]))
        mine = [k for k, slot in enumerate(tracks.joints) if int(slot) in slots]
        if not mine:
            continue
        times = key_grid(np.concatenate([tracks.times[tracks.offsets[k]:tracks.offsets[k + 1]]
                                         for k in mine]), clip.duration)
        weights = posing.pose_at(model, clip_index, times, library).weights[:, slots.start:slots.stop]
        out.append((node, times, np.array(weights, np.float64)))
    return out
