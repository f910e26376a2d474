"""glTF morph weight animation as the file has it.

assimp (5.2 and 6.0 alike) reads a glTF weights sampler into morph keys
with three losses: negative weights are clamped to 0 (the spec allows
them), the sampler's interpolation is dropped (STEP plays as linear), and
a CUBICSPLINE sampler with more than one target is mis-read (its key
stride is taken as ``3T - 2`` values, tangents read as weights).
:func:`restore` reads the samplers from the file itself (the accessors of
:mod:`game.io.scene.gltf_order`) and replaces the keys of every assimp morph
channel it can match to one (same animation, same key times to the bit,
and, for LINEAR and STEP, the same clamped values): LINEAR keys are the
file's values; STEP keys hold each value until the next key (a key
:data:`STEP_EPSILON` seconds before it); CUBICSPLINE is the spec's Hermite
curve, baked into :data:`CUBIC_STEPS` linear keys per interval (a
difference from the curve below 1e-4 of the weights' range for curves whose
tangents are of the order of the weights' change).  Keys stay in ticks
(assimp's 1000 per second for glTF).
"""
from __future__ import annotations

import numpy as np

from game.io.scene import gltf_order

STEP_EPSILON = 1e-6      # seconds before the next key that a STEP value is held to
CUBIC_STEPS = 32         # linear keys per CUBICSPLINE interval
_TICKS = 1000.0          # assimp's glTF ticks per second


def restore(path: str, raw_clips: list[dict]) -> int:
    """Replace the morph keys of ``raw_clips`` (:func:`game.io.scene.clips.read_animation`'s,
    one per aiAnimation, ``"morphs"``) by the file's where matched; returns
    how many channels were replaced (0 for other formats or no match)."""
    if not path.lower().endswith((".gltf", ".glb")):
        return 0
    try:
        document, buffers = gltf_order._read(path)
        animations = document.get("animations", [])
        if len(animations) != len(raw_clips):
            return 0
        replaced = 0
        for animation, raw in zip(animations, raw_clips):
            samplers = [_sampler(document, buffers, animation, channel)
                        for channel in animation.get("channels", [])
                        if channel.get("target", {}).get("path") == "weights"]
            for c, channel in enumerate(raw["morphs"]):
                match = next((s for s in samplers if s is not None and _matches(s, channel)), None)
                if match is not None:
                    raw["morphs"][c] = (channel[0],) + _keys(match)
                    replaced += 1
        return replaced
    except (OSError, ValueError, KeyError, IndexError, TypeError):
        return 0


def _sampler(document: dict, buffers: list, animation: dict, channel: dict):
    """(interpolation, times (K,) float32 seconds, values (K, T) or for
    CUBICSPLINE (K, 3, T): in-tangents, values, out-tangents)."""
    sampler = animation["samplers"][channel["sampler"]]
    times = gltf_order._accessor(document, buffers, sampler["input"])
    values = gltf_order._accessor(document, buffers, sampler["output"])
    if times.dtype != np.float32 or values.dtype != np.float32 or not len(times):
        return None
    interpolation = sampler.get("interpolation", "LINEAR")
    per_key = 3 if interpolation == "CUBICSPLINE" else 1
    if len(values) % (len(times) * per_key):
        return None
    targets = len(values) // (len(times) * per_key)
    shape = (len(times), 3, targets) if per_key == 3 else (len(times), targets)
    return interpolation, times, values.reshape(shape)


def _matches(sampler, channel) -> bool:
    """Whether assimp's channel ``(name, ticks, indices, weights)`` was read from ``sampler``."""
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


def _keys(sampler) -> tuple[np.ndarray, list, list]:
    """(ticks (K',), per key the target indices and the weights), float64."""
    interpolation, times, values = sampler
    seconds = times.astype(np.float64)
    if interpolation == "STEP":
        seconds, values = _held(seconds, values.astype(np.float64))
    elif interpolation == "CUBICSPLINE":
        seconds, values = _baked(seconds, values.astype(np.float64))
    else:
        values = values.astype(np.float64)
    targets = np.arange(values.shape[1], dtype=np.uint32)
    return seconds * _TICKS, [targets] * len(seconds), list(values)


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
    """The glTF CUBICSPLINE curve (keys (K, 3, T): in-tangent, value,
    out-tangent) at CUBIC_STEPS points per interval, plus the last key."""
    if len(seconds) == 1:
        return seconds, keys[:, 1]
    s = np.arange(CUBIC_STEPS) / CUBIC_STEPS                       # (n,)
    h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
    h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
    span = np.diff(seconds)[:, None, None]                          # (K-1, 1, 1)
    v0, b0 = keys[:-1, 1][:, None], keys[:-1, 2][:, None]           # (K-1, 1, T)
    v1, a1 = keys[1:, 1][:, None], keys[1:, 0][:, None]
    curve = (h00[:, None] * v0 + span * h10[:, None] * b0 +
             h01[:, None] * v1 + span * h11[:, None] * a1)          # (K-1, n, T)
    times = seconds[:-1, None] + span[:, :, 0] * s                  # (K-1, n)
    return (np.concatenate([times.reshape(-1), seconds[-1:]]),
            np.concatenate([curve.reshape(-1, keys.shape[2]), keys[-1:, 1]]))
