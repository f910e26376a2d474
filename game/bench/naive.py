"""The naive baseline the benchmark compares against: one esper entity per
joint with its own plain Python components, sampled and composed one joint
at a time in pure Python (bisect, math).  Written for comparison only."""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

import esper
import numpy as np

from game.core.model import KINDS, Model


@dataclass
class NaiveJoint:
    character: int
    parent: int | None          # entity
    rest: tuple                 # (t, q, s) Python tuples
    tracks: dict                # kind -> (times list, values list)
    local: tuple = None
    world: tuple = None


@dataclass
class NaivePlayback:
    seconds: float
    duration: float
    joints: list = field(default_factory=list)   # entities, parent-first


_SHARED: dict = {}


def _joint_tracks(model: Model, clip: int, joint: int) -> dict:
    """Python lists of a joint's keys, made once per model and shared."""
    key = (id(model), clip, joint)
    if key not in _SHARED:
        tracks = {}
        for kind in KINDS:
            track = model.clips[clip].tracks(kind).track(joint)
            if track is not None:
                tracks[kind] = (track.times.tolist(), track.values.tolist())
        _SHARED[key] = tracks
    return _SHARED[key]


def spawn(model: Model, clip: int, seconds: float) -> int:
    skeleton = model.skeleton
    character = esper.create_entity()
    playback = NaivePlayback(seconds, model.clips[clip].duration)
    for j in range(skeleton.count):
        tracks = _joint_tracks(model, clip, j)
        parent = int(skeleton.parents[j])
        rest = (tuple(skeleton.rest_translation[j]), tuple(skeleton.rest_rotation[j]),
                float(skeleton.rest_scale[j]))
        playback.joints.append(esper.create_entity(NaiveJoint(
            character, playback.joints[parent] if parent >= 0 else None, rest, tracks)))
    esper.add_component(character, playback)
    return character


def _sample(track, seconds, kind):
    times, values = track
    k = bisect.bisect_right(times, seconds) - 1
    if k < 0:
        return values[0]
    if k >= len(times) - 1:
        return values[-1]
    u = (seconds - times[k]) / (times[k + 1] - times[k])
    a, b = values[k], values[k + 1]
    if kind != "rotation":
        return [x + (y - x) * u for x, y in zip(a, b)]
    dot = sum(x * y for x, y in zip(a, b))
    if dot < 0:
        b, dot = [-y for y in b], -dot
    if dot > 0.9999999:
        out = [x + (y - x) * u for x, y in zip(a, b)]
    else:
        theta = math.acos(dot)
        w0, w1 = math.sin((1 - u) * theta), math.sin(u * theta)
        out = [w0 * x + w1 * y for x, y in zip(a, b)]
    norm = math.sqrt(sum(x * x for x in out))
    return [x / norm for x in out]


def _rotate(q, v):
    w, x, y, z = q
    uv = (y * v[2] - z * v[1], z * v[0] - x * v[2], x * v[1] - y * v[0])
    uuv = (y * uv[2] - z * uv[1], z * uv[0] - x * uv[2], x * uv[1] - y * uv[0])
    return [v[i] + 2 * (w * uv[i] + uuv[i]) for i in range(3)]


def _qmul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


class NaiveAnimation(esper.Processor):
    def process(self, dt):
        for _, playback in esper.get_component(NaivePlayback):
            playback.seconds = (playback.seconds + dt) % playback.duration
        for _, joint in esper.get_component(NaiveJoint):
            seconds = esper.component_for_entity(joint.character, NaivePlayback).seconds
            t, q, s = joint.rest
            if "translation" in joint.tracks:
                t = _sample(joint.tracks["translation"], seconds, "translation")
            if "rotation" in joint.tracks:
                q = _sample(joint.tracks["rotation"], seconds, "rotation")
            if "scale" in joint.tracks:
                s = _sample(joint.tracks["scale"], seconds, "scale")[0]
            joint.local = (t, q, s)


class NaiveHierarchy(esper.Processor):
    """Parent-first per character through the Parent links (esper's own
    order is undefined, so it walks each character's joint list)."""

    def process(self, dt):
        for _, playback in esper.get_component(NaivePlayback):
            for entity in playback.joints:
                joint = esper.component_for_entity(entity, NaiveJoint)
                if joint.parent is None:
                    joint.world = joint.local
                    continue
                pt, pq, ps = esper.component_for_entity(joint.parent, NaiveJoint).world
                t, q, s = joint.local
                moved = _rotate(pq, t)
                joint.world = ([pt[i] + ps * moved[i] for i in range(3)], _qmul(pq, q), ps * s)


def world_positions(character: int) -> np.ndarray:
    playback = esper.component_for_entity(character, NaivePlayback)
    return np.array([esper.component_for_entity(e, NaiveJoint).world[0] for e in playback.joints])
