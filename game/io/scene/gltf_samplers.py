"""glTF animation samplers as the file has them.

assimp reads glTF samplers with losses the viewer cannot undo from what it
is given:

* morph weights (5.2 and 6.0): negative weights are clamped to 0 (the spec
  allows them), the interpolation is dropped (STEP plays as linear), and a
  CUBICSPLINE sampler with more than one target is mis-read (its key stride
  taken as ``3T - 2`` values, tangents read as weights);
* translation, rotation and scale: the interpolation is dropped by 5.2 and
  passed by 6.0 as ``mInterpolation`` on each key, and 6.0 stores a
  CUBICSPLINE key as three keys at the same time (in-tangent, value,
  out-tangent), which a reader of key values takes for a jump.

:func:`restore` reads every sampler from the file itself (:mod:`game.io.scene.gltf_file`) and replaces the keys of each assimp
channel it can match to one (same animation, same key times to the bit and,
but for CUBICSPLINE weights, the same values at the keys): LINEAR keys are
the file's values; STEP keys hold each value until the next key (a key
:data:`STEP_EPSILON` seconds before it); CUBICSPLINE is the spec's Hermite
curve, baked into linear keys :data:`CUBIC_RATE` per second (rotations
normalised, as the spec asks; on a curve whose tangents are of the order of
its change per second, within ~1e-5 of its range).  Rotations are w, x, y, z (glTF stores x, y,
z, w).  Keys it cannot match stay as assimp gave them.
"""
from __future__ import annotations

import ctypes

import numpy as np

from game.io.assimp import abi
from game.io.scene.gltf_file import ERRORS, GltfFile

STEP_EPSILON = 1e-6      # seconds before the next key that a STEP value is held to
CUBIC_RATE = 240.0       # linear keys per second a CUBICSPLINE curve is baked into
CUBIC_MAX_STEPS = 1024   # ... and at most this many per interval
_TICKS = 1000.0          # assimp's glTF ticks per second
_PATHS = ("translation", "rotation", "scale")     # raw channel kinds 0, 1, 2
_WIDTHS = (3, 4, 3)


def restore(gltf: GltfFile | None, raw_clips: list[dict]) -> int:
    """Replace the keys of ``raw_clips`` (:func:`game.io.scene.clips.read_animation`'s,
    one per aiAnimation) by the file's where matched: morph channels in
    place (``"morphs"``), joint channels as ``raw["overrides"][node][kind] =
    (seconds (K,), values (K, width))``.  Returns how many channels were
    replaced (0 for other formats, ``gltf`` None, or when nothing matches)."""
    if gltf is None:
        return 0
    try:
        animations = gltf.document.get("animations", [])
        if len(animations) != len(raw_clips):
            return 0
        replaced = 0
        for animation, raw in zip(animations, raw_clips):
            samplers = {}
            for channel in animation.get("channels", []):
                kind = channel.get("target", {}).get("path")
                sampler = _sampler(gltf, animation, channel, kind)
                if sampler is not None:
                    samplers.setdefault(kind, []).append(sampler)
            replaced += _restore_weights(raw, samplers.get("weights", []))
            replaced += _restore_tracks(raw, samplers)
        return replaced
    except ERRORS:
        return 0


def _sampler(gltf: GltfFile, animation: dict, channel: dict, kind):
    """(interpolation, times (K,) float32 seconds, values (K, n) or, for
    CUBICSPLINE, (K, 3, n): in-tangents, values, out-tangents), None if unusable."""
    if kind not in _PATHS + ("weights",):
        return None
    sampler = animation["samplers"][channel["sampler"]]
    times = gltf.accessor(sampler["input"])
    values = gltf.accessor(sampler["output"])
    if times.dtype != np.float32 or values.dtype != np.float32 or not len(times):
        return None
    interpolation = sampler.get("interpolation", "LINEAR")
    per_key = 3 if interpolation == "CUBICSPLINE" else 1
    values = values.reshape(len(values), -1)
    if len(values) % (len(times) * per_key):
        return None
    width = values.size // (len(times) * per_key)
    shape = (len(times), 3, width) if per_key == 3 else (len(times), width)
    values = values.reshape(shape)
    if kind == "rotation":
        values = values[..., [3, 0, 1, 2]]             # x, y, z, w -> w, x, y, z
    return interpolation, times, values


# --- morph weights ------------------------------------------------------------------------------

def _restore_weights(raw: dict, samplers: list) -> int:
    replaced = 0
    for c, channel in enumerate(raw["morphs"]):
        match = next((s for s in samplers if _weights_match(s, channel)), None)
        if match is not None:
            seconds, values = _keys(match)
            targets = np.arange(values.shape[1], dtype=np.uint32)
            raw["morphs"][c] = (channel[0], seconds * _TICKS, [targets] * len(seconds), list(values))
            replaced += 1
    return replaced


def _weights_match(sampler, channel) -> bool:
    """Whether assimp's morph channel ``(name, ticks, indices, weights)`` was read from ``sampler``."""
    interpolation, times, values = sampler
    _, ticks, indices, weights = channel
    if len(ticks) != len(times) or not np.array_equal(ticks, times * np.float32(_TICKS)):
        return False
    if interpolation == "CUBICSPLINE":
        return True                 # assimp's values are not the file's: the times decide
    targets = values.shape[1]
    return all(len(w) == targets and np.array_equal(i, np.arange(targets)) and
               np.array_equal(w, np.maximum(values[k], 0).astype(np.float64))
               for k, (i, w) in enumerate(zip(indices, weights)))


# --- translation, rotation, scale ---------------------------------------------------------------

def _restore_tracks(raw: dict, samplers: dict) -> int:
    replaced = 0
    for node, keys in raw["channels"].items():
        for kind, (pointer, count, stride) in enumerate(keys):
            candidates = samplers.get(_PATHS[kind], [])
            if not count or not candidates:
                continue
            address = ctypes.cast(pointer, ctypes.c_void_p).value
            ticks, values = abi.gather_keys([(address, count)], stride, _WIDTHS[kind])
            match = next((s for s in candidates if _track_match(s, ticks, values)), None)
            if match is not None:
                raw.setdefault("overrides", {}).setdefault(node, {})[kind] = _keys(match, kind == 1)
                replaced += 1
    return replaced


def _track_match(sampler, ticks: np.ndarray, values: np.ndarray) -> bool:
    """Whether assimp's keys (ticks, values as float64 of its float32) are
    ``sampler``'s: one key per file key (5.2, and 6.0 but for CUBICSPLINE)
    or, for 6.0's CUBICSPLINE, three per file key (tangent, value, tangent)."""
    interpolation, times, file_values = sampler
    expected = (times * np.float32(_TICKS)).astype(np.float64)
    cubic = interpolation == "CUBICSPLINE"
    if cubic and len(ticks) == 3 * len(times):
        return np.array_equal(ticks, np.repeat(expected, 3)) and \
            np.array_equal(values.reshape(len(times), 3, -1), file_values.astype(np.float64))
    middle = file_values[:, 1] if cubic else file_values
    return len(ticks) == len(times) and np.array_equal(ticks, expected) and \
        middle.shape[1] == values.shape[1] and np.array_equal(values, middle.astype(np.float64))


# --- keys -----------------------------------------------------------------------------------------

def _keys(sampler, rotation: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """(seconds (K',), values (K', n)) float64 of a sampler, STEP held and
    CUBICSPLINE baked (rotations normalised)."""
    interpolation, times, values = sampler
    seconds = times.astype(np.float64)
    values = values.astype(np.float64)
    if interpolation == "STEP":
        return _held(seconds, values)
    if interpolation == "CUBICSPLINE":
        seconds, values = _baked(seconds, values)
        if rotation:
            values = values / np.maximum(np.linalg.norm(values, axis=1, keepdims=True), 1e-30)
    return seconds, values


def _held(seconds: np.ndarray, values: np.ndarray):
    """STEP as linear keys: each value again just before the next key."""
    gaps = np.diff(seconds)
    before = seconds[1:] - np.minimum(STEP_EPSILON, gaps / 2)
    times = np.empty(2 * len(seconds) - 1)
    times[0::2], times[1::2] = seconds, before
    out = np.empty((len(times), values.shape[1]))
    out[0::2], out[1::2] = values, values[:-1]
    return times, out


def _baked(seconds: np.ndarray, keys: np.ndarray):
    """The glTF CUBICSPLINE curve (keys (K, 3, n): in-tangent, value,
    out-tangent) as linear keys: each interval at ``ceil(gap * CUBIC_RATE)``
    points (at least 1, at most CUBIC_MAX_STEPS), plus the last key."""
    if len(seconds) == 1:
        return seconds, keys[:, 1]
    gaps = np.diff(seconds)
    steps = np.clip(np.ceil(gaps * CUBIC_RATE), 1, CUBIC_MAX_STEPS).astype(np.int64)
    interval = np.repeat(np.arange(len(gaps)), steps)                      # (m,)
    s = (np.arange(len(interval)) - np.repeat(np.cumsum(steps) - steps, steps)) / steps[interval]
    h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
    h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
    span = gaps[interval][:, None]
    curve = (h00[:, None] * keys[interval, 1] + span * h10[:, None] * keys[interval, 2] +
             h01[:, None] * keys[interval + 1, 1] + span * h11[:, None] * keys[interval + 1, 0])
    times = seconds[interval] + gaps[interval] * s
    return np.concatenate([times, seconds[-1:]]), np.concatenate([curve, keys[-1:, 1]])
