"""The clips of an imported scene: channels read, keys packed per kind.

Times become seconds (ticks / ticks per second; a file that says 0 gets
:data:`~game.core.model.DEFAULT_TICKS_PER_SECOND`, flagged as defaulted),
values float64: translations (K, 3), rotations (K, 4) w, x, y, z, scales
(K, 1) uniform.  Channels are bound to the first node of their name.
"""
from __future__ import annotations

import ctypes

import numpy as np

from game.core.model import DEFAULT_TICKS_PER_SECOND, Clip, TrackSet
from game.io.assimp import abi
from game.io.scene import morphs


def read_animation(anim, lib, index: int, node_index: dict, warnings: list[str]) -> dict:
    """Name, duration (ticks), rate and the channels of an ``aiAnimation``,
    by node index: per channel ``(pointer, count, stride)`` of its position,
    rotation and scaling keys, still in assimp's memory (see :func:`build_clip`)."""
    name = abi.ai_string(anim.mName) or f"clip{index}"
    tps = float(anim.mTicksPerSecond)
    defaulted = not (np.isfinite(tps) and tps > 0)
    if defaulted:
        tps = DEFAULT_TICKS_PER_SECOND
    layout = lib.layout
    channels = {}
    for c in range(anim.mNumChannels):
        ch = anim.mChannels[c].contents
        target = abi.ai_string(ch.mNodeName)
        node = node_index.get(target)
        if node is None:
            warnings.append(f"clip '{name}': channel names no node '{target}'; ignored")
            continue
        channels[node] = (     # (pointer, count, stride) per kind; copied by _pack_kind
            (ch.mPositionKeys, ch.mNumPositionKeys, layout.vector_key_stride),
            (ch.mRotationKeys, ch.mNumRotationKeys, layout.quat_key_stride),
            (ch.mScalingKeys, ch.mNumScalingKeys, layout.vector_key_stride),
        )
    return {"name": name, "duration_ticks": float(anim.mDuration), "tps": tps,
            "defaulted": defaulted, "channels": channels, "morphs": morphs.read_channels(anim)}


def build_clip(raw: dict, node_to_joint: dict, meshes: list, warnings: list[str]) -> Clip:
    """The Clip of :func:`read_animation`'s ``raw``, its keys copied (the scene
    must still be alive); duration in seconds; morph weights for ``meshes``
    (the model's, built)."""
    tps = raw["tps"]
    label = f"clip '{raw['name']}'"
    by_joint = {node_to_joint[node]: keys for node, keys in raw["channels"].items()}
    overrides = {node_to_joint[node]: kinds for node, kinds in raw.get("overrides", {}).items()}
    sets = [_pack_kind(by_joint, kind, width, tps, overrides) for kind, width in enumerate((3, 4, 3))]
    sets[2] = _uniform_scale(sets[2], label, warnings)
    return Clip(name=raw["name"], duration=raw["duration_ticks"] / tps, ticks_per_second=tps,
                ticks_per_second_defaulted=raw["defaulted"],
                translation=sets[0], rotation=sets[1], scale=sets[2],
                weights=morphs.build_weights(raw["morphs"], meshes, tps, label, warnings))


def _pack_kind(raw_channels: dict, kind: int, width: int, tps: float,
               overrides: dict | None = None) -> TrackSet:
    """Copy one kind of keys of every channel (joint order) straight into a TrackSet.

    Times become seconds (ticks / tps); values float64 (rotations w, x, y, z).
    ``overrides[joint][kind]``: (seconds, values) that replace a channel's
    keys (the file's own samplers, :mod:`game.io.scene.gltf_samplers`).
    """
    present = [(joint, keys[kind]) for joint, keys in sorted(raw_channels.items()) if keys[kind][1]]
    if not present:
        return TrackSet.empty(1 if kind == 2 else width)
    if any(kind in (overrides or {}).get(joint, {}) for joint, _ in present):
        return _pack_overridden(present, kind, width, tps, overrides)
    counts = np.array([keys[1] for _, keys in present], dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(counts)])
    stride = present[0][1][2]
    times, values = abi.gather_keys(
        [(ctypes.cast(pointer, ctypes.c_void_p).value, count) for _, (pointer, count, _) in present],
        stride, width)
    times /= tps
    return TrackSet(joints=np.array([j for j, _ in present], dtype=np.int32), offsets=offsets,
                    times=times, values=values)


def _pack_overridden(present: list, kind: int, width: int, tps: float, overrides: dict) -> TrackSet:
    """:func:`_pack_kind` channel by channel, some keys replaced."""
    times, values = [], []
    for joint, (pointer, count, stride) in present:
        replaced = overrides.get(joint, {}).get(kind)
        if replaced is None:
            t, v = abi.gather_keys([(ctypes.cast(pointer, ctypes.c_void_p).value, count)], stride, width)
            replaced = (t / tps, v)
        times.append(np.asarray(replaced[0], np.float64))
        values.append(np.asarray(replaced[1], np.float64).reshape(len(replaced[0]), width))
    counts = np.array([len(t) for t in times], np.int64)
    return TrackSet(joints=np.array([j for j, _ in present], dtype=np.int32),
                    offsets=np.concatenate([[0], np.cumsum(counts)]).astype(np.int64),
                    times=np.concatenate(times), values=np.concatenate(values))


def _uniform_scale(tracks: TrackSet, label: str, warnings: list[str]) -> TrackSet:
    """Scale keys (K, 3) -> (K, 1): the mean of x, y, z, warning when they differ."""
    v = tracks.values
    if v.shape[1] == 3:
        spread = v.max(axis=1) - v.min(axis=1)
        bad = spread > 1e-4 * np.maximum(np.abs(v).max(axis=1), 1e-12)
        if np.any(bad):
            joints = np.unique(tracks.joints[np.searchsorted(tracks.offsets, np.flatnonzero(bad), "right") - 1])
            warnings.append(f"{label}: non-uniform scale keys on joints {joints.tolist()}; "
                            "the mean of x, y, z is used")
        tracks.values = v.mean(axis=1, keepdims=True)
    return tracks
