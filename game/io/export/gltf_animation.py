"""Clips as glTF animations: per exported joint (see :mod:`.gltf_skeleton`)
and kind, one LINEAR channel (translation, rotation, scale).

Key times (seconds):

* A kind whose value, folded through the joint's helper chain, is still
  an interpolation of one track (the usual case: only the joint itself is
  animated, or its helpers' keys enter linearly) keeps the original key
  times of the tracks it depends on: exact at and between keys.  That is
  rotation and scale with at most one track in the chain, and translation
  when every node above an animated or offset translation is static.
* Otherwise the kind is sampled: at the union of the key times of every
  track of the chain and halfway between consecutive ones (exact there,
  a close interpolation in between).

Values come from posing the clip (:func:`game.anim.posing.pose_at`) at
those times and reading each joint's transform relative to its visible
parent, so the exported world poses are the viewer's.  A clip whose keys
end before its duration gets one more key at the duration (its
pose held) on its first channel, so the animation lasts as long.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from game.anim import posing
from game.anim.clip_library import ClipLibrary
from game.core.model import KINDS, Clip, Model
from game.io.export.gltf_skeleton import JointNodes, local_matrices, trs

PATHS = {"translation": "translation", "rotation": "rotation", "scale": "scale"}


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
    """The channels of ``clip`` and their key times (see the module doc)."""
    keyed = _track_times(clip)
    channels = []
    for position, chain in enumerate(nodes.chains):
        tracks = {kind: [n for n in chain if (n, kind) in keyed] for kind in KINDS}
        if not any(tracks.values()):
            continue
        every = np.unique(np.concatenate([keyed[(n, kind)] for kind in KINDS for n in tracks[kind]]))
        for kind in KINDS:
            if not _depends(kind, chain, tracks):
                continue
            if _exact(model, kind, chain, tracks):
                times = np.concatenate([keyed[(n, kind)] for n in tracks[kind]])
                channels.append(Channel(position, kind, key_grid(times, clip.duration), True))
            else:
                channels.append(Channel(position, kind, key_grid(_with_midpoints(every), clip.duration),
                                        False))
    return channels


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


def _exact(model: Model, kind: str, chain: list[int], tracks: dict) -> bool:
    if kind in ("rotation", "scale"):
        return len(tracks[kind]) <= 1
    for i, n in enumerate(chain):                 # translation = sum of prefix-rotated offsets
        if n in tracks["translation"] or not _static_translation(model, n):
            above = chain[:i]
            if any(a in tracks["rotation"] or a in tracks["scale"] for a in above):
                return False
    return True


def _with_midpoints(times: np.ndarray) -> np.ndarray:
    if len(times) < 2:
        return times
    return np.unique(np.concatenate([times, (times[:-1] + times[1:]) / 2.0]))


def sample_channels(model: Model, clip_index: int, channels: list[Channel], nodes: JointNodes,
                    library: ClipLibrary | None = None) -> None:
    """Fill each channel's ``values`` (translation (K, 3); rotation (K, 4)
    x, y, z, w, hemisphere-continuous; scale (K, 3)) from the posed clip."""
    if not channels:
        return
    every = np.unique(np.concatenate([c.times for c in channels]))
    world = posing.pose_at(model, clip_index, every, library).world
    local = local_matrices(nodes, world)                       # (T, N, 4, 4)
    for channel in channels:
        rows = np.searchsorted(every, channel.times)
        t, q, s = trs(local[rows, channel.joint])
        channel.values = {"translation": t, "rotation": q, "scale": s}[channel.kind]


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
