"""Key reduction with a guaranteed world-space error bound (the glTF export's ``--reduce TOL``).

Like ozz-animation's ``AnimationOptimizer`` (a Ramer-Douglas-Peucker pass per
track, each joint's tolerance scaled by how far its motion carries), but the
bound is *measured* in world space afterwards and enforced: where it is
exceeded, keys are put back and the clip measured again, until it holds.

Units: times in seconds; lengths (tolerances, errors, the skeleton size,
the skin distance) in the model's own units, in world space (the transform
above the skeleton included); quaternions w, x, y, z.

**Error measure** (:func:`measure_error`, :class:`Probe`).  The original and
the reduced clip are posed (the viewer's sampling: translation and scale
lerp, rotation shortest-path slerp with its small-angle lerp, the first/last
key held outside a track; the float64 numpy twins, so the measure is the
same whether or not the compiled kernels are ready) at every *measured
time*: every key time of the clip (the union over all its tracks,
morph weights included) and the point halfway between consecutive ones.
At each time the distance between original and reduced is taken of

* every visible joint's world position;
* six *skin points* per visible joint: the points at the skin distance
  ``d`` along its local axes +-x, +-y, +-z (rigid with the joint; ``d`` is
  in world units at the clip's first measured time, so a joint whose world
  scale is 2 there carries points ``d / 2`` local units away).  ``d =
  max(median visible bone length, 1% of the skeleton size)`` (bone length:
  the world distance from a visible joint to its visible parent at the
  first measured time; 1 model unit when both are 0).  ozz-animation uses
  a fixed 10 cm; this follows the skeleton's own scale instead;
* the vertices of every mesh with bones (linear blend skinning, the
  viewer's up to 4 influences, morph targets applied: the arithmetic of
  :func:`game.anim.skinning.deform_mesh`) and of every unskinned mesh
  carried by a joint; at most :data:`VERTICES_PER_MESH` vertices per mesh,
  evenly spaced in the mesh's vertex order (all of them when there are
  fewer).

Hidden FBX helper joints are not measured themselves; their keys count
through the visible joints, skin points and vertices they move.  The error
is the largest of these distances over all measured times.  The
guarantee of :func:`reduce_clip` is ``max_error <= tolerance`` in exactly
this measure.  Between measured times the error is not bounded (it is
normally of the same size: the curves are smooth between keys).

**Reduction** (:func:`reduce_clip`).  Each track of the clip (translation,
rotation, scale) is decimated on its own, as ozz does: Ramer-Douglas-Peucker,
keeping the worst key of a segment until interpolating the kept keys (the
viewer's lerp / slerp) reproduces every key within its tolerance.  A key's
error is a world distance: a translation error times the parent's world
scale; a rotation error as the chord ``2 reach sin(angle / 2)``, where the
*reach* of a joint is the farthest measured point its keys move
(descendants' joints and skin points, vertices) over the clip, so a tiny
rotation of a joint at the top of a long chain counts for what it moves at
the chain's end; a scale error times reach / scale.  Each track starts with
the whole tolerance, as in ozz (splitting it along the chains, so that the
first-order sum of a chain stays within it, kept about 2.5 times as many
keys on 01_01.bvh at 0.1%, and errors seldom add up in one direction).

Then the clip is measured, and wherever a measured time is over the
tolerance, keys go back: the tracks on the chains of the points at fault
whose own deviation there (estimated from the local values and the
reaches) is at least :data:`BLAME_SHARE` of the largest get a tighter
tolerance on the dropped keys around that time (by the ratio the error is
over, at least :data:`REPAIR_CAP`), decimation continues from the kept keys
(keys are only ever added), and the times whose keys changed are measured
again; until no time is over.  A round that changes nothing widens the
blame to every deviating track, then keeps the keys at fault outright (as
do rounds from :data:`FORCE_ROUND` on, and every round for a tolerance of
0), so it always ends; at worst with every key (error 0).

Every track keeps its first and last key; a track whose keys all lie
within its tolerance of the first key keeps only that one (but the latest
key time of the clip stays on some track, so the span of the keys never
shrinks); ``Clip.duration`` is unchanged.  Kept keys are original keys,
times and values untouched, in order.  Morph weight tracks pass through
unchanged.
"""
from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np

from game.anim import posing, skinning
from game.anim.clip_library import ClipLibrary
from game.anim.pose_store import CharacterGroup
from game.core import vqs
from game.core.model import KINDS, Clip, Mesh, Model, TrackSet, key_ranges

VERTICES_PER_MESH = 2000     # at most this many vertices of a mesh are measured
CHUNK = 2048                 # times posed at once
VERTEX_BLOCK = 1 << 19       # (times x vertices) skinned at once
REACH_TIMES = 64             # measured times the reaches and parent scales are taken at
FORCE_ROUND = 24             # from this repair round on, keys at fault are kept outright
MAX_ROUNDS = 200             # after this many rounds the original clip is returned
CACHE_FLOATS = 1 << 25       # original vertex positions kept in memory up to this many floats
REPAIR_CAP = 0.9            # a repair round tightens the keys at fault at least this much
REPAIR_AIM = 0.95           # ... or to this fraction of tolerance / error
BLAME_SHARE = 0.5           # tracks deviating this fraction of the worst one's are tightened
RDP_PASSES = 200             # decimation passes before every key still over is kept
AXES = ("x", "y", "z")


# --------------------------------------------------------------------------- tolerance

def parse_tolerance(text: str, skeleton_size: float) -> float:
    """The tolerance ``text`` names, in the model's length units.

    ``"0.5"`` is a length in the model's units; ``"0.1%"`` a percentage of
    ``skeleton_size`` (see :func:`skeleton_size`).  Whitespace around the
    number and before ``%`` is allowed.  ValueError, saying what to write
    instead, for text that is no number, NaN or infinite, a negative value,
    or a percentage when ``skeleton_size`` is 0 (or not a positive number).
    """
    raw = str(text).strip()
    percent = raw.endswith("%")
    number = raw[:-1].strip() if percent else raw
    try:
        value = float(number)
    except ValueError:
        raise ValueError(f"tolerance {text!r} is not a number: give a length in the model's units "
                         f"(e.g. 0.5) or a percentage of the skeleton size (e.g. 0.1%)") from None
    if not math.isfinite(value):
        raise ValueError(f"tolerance {text!r} must be a finite number (e.g. 0.5 or 0.1%)")
    if value < 0:
        raise ValueError(f"tolerance {text!r} is negative: give 0 or more (e.g. 0.5 or 0.1%)")
    if not percent:
        return abs(value)
    if not (skeleton_size > 0 and math.isfinite(skeleton_size)):
        raise ValueError(f"tolerance {text!r} is a percentage of the skeleton size, which is "
                         f"{skeleton_size!r} here (the skeleton does not extend): give a length instead")
    return abs(value) / 100.0 * float(skeleton_size)


def key_times(clip: Clip) -> np.ndarray:
    """Sorted distinct key times (seconds) of all the clip's tracks (morph
    weights included); ``[0.0]`` when the clip has no keys."""
    times = np.unique(np.concatenate([clip.tracks(k).times for k in KINDS + ("weights",)]))
    return times if len(times) else np.zeros(1)


def measured_times(clip: Clip) -> np.ndarray:
    """The times the error is measured at (seconds, ascending): every key
    time of :func:`key_times` and the midpoint of each consecutive pair
    (even indices are the key times)."""
    keys = key_times(clip)
    out = np.empty(2 * len(keys) - 1)
    out[0::2] = keys
    out[1::2] = 0.5 * (keys[:-1] + keys[1:])
    return out


def skeleton_size(model: Model, clip: int) -> float:
    """Diagonal (model units) of the axis-aligned box around every visible
    joint's world position at every key time of clip ``clip`` (index; the
    rest pose when ``clip == len(model.clips)``); 0 when there is no
    visible joint or they never leave one point."""
    times = key_times(model.clips[clip]) if clip < len(model.clips) else np.zeros(1)
    return _box_diagonal(model, clip, times)


def _box_diagonal(model: Model, clip: int, times: np.ndarray) -> float:
    visible = model.skeleton.visible_indices()
    library = ClipLibrary.for_model(model)
    parts = [world_poses(model, library, clip, times[part])[:, visible][..., :3, 3] for part in _chunks(len(times))]
    return _extent(np.concatenate(parts))


def _extent(points: np.ndarray) -> float:
    """Diagonal of the axis-aligned box around ``points (..., 3)``; 0 when there are none."""
    flat = points.reshape(-1, 3)
    return float(np.linalg.norm(flat.max(0) - flat.min(0))) if len(flat) else 0.0


# --------------------------------------------------------------------------- posing

def _chunks(count: int, size: int = CHUNK):
    for start in range(0, count, size):
        yield slice(start, min(start + size, count))


def world_poses(model: Model, library: ClipLibrary, clip: int, seconds: np.ndarray,
                weights: bool = False):
    """(n, J, 4, 4) float64 world matrices of ``model`` playing ``clip`` at
    ``seconds (n,)`` (as :func:`game.anim.posing.pose_at`, always with the
    float64 numpy twins); with ``weights`` also the (n, S) morph weights."""
    group = CharacterGroup(model, library, np.float64)
    group.add_rows(len(seconds), clip, 0.0, playing=False, loop=False)
    group.seconds[:] = seconds
    posing.pose(group, reference=True)
    return (group.world, group.weights) if weights else group.world


# --------------------------------------------------------------------------- measured points

def _ancestry(parents: np.ndarray) -> np.ndarray:
    """(J, J) bool: ``out[c, a]`` when ``a`` is ``c`` or one of its ancestors."""
    count = len(parents)
    out = np.eye(count, dtype=bool)
    for joint, parent in enumerate(parents):
        if parent >= 0:
            out[joint] |= out[parent]
    return out


@dataclass
class MeshSample:
    """The measured vertices of one mesh: ``ids`` into ``mesh.vertices``,
    their influences (mesh bone indices, renormalised weights, as
    :func:`game.anim.skinning.pack_weights`), rigid when ``loose``."""

    index: int
    mesh: Mesh
    ids: np.ndarray
    joints: np.ndarray       # (V, 4) mesh bone indices
    weights: np.ndarray      # (V, 4) float64
    loose: np.ndarray        # (V,) bool: moved by the mesh's rigid matrix
    slots: slice             # the mesh's morph slots in CharacterGroup.weights
    _by_bone: list | None = None

    @classmethod
    def of(cls, model: Model, index: int) -> "MeshSample":
        mesh = model.meshes[index]
        count = len(mesh.vertices)
        ids = np.arange(count) if count <= VERTICES_PER_MESH else \
            np.unique(np.linspace(0, count - 1, VERTICES_PER_MESH).round().astype(np.int64))
        bases = model.morph_bases()
        joints, weights, _ = skinning.pack_weights(mesh)
        weights = weights[ids].astype(np.float64)
        if len(mesh.bone_joints) == 0:
            weights[:] = 0.0
        return cls(index, mesh, ids, joints[ids], weights, weights.sum(1) == 0,
                   slice(int(bases[index]), int(bases[index + 1])))

    def carriers(self, ancestry: np.ndarray) -> np.ndarray:
        """(V, J) bool: the joints whose keys move each vertex."""
        bones = np.asarray(self.mesh.bone_joints, np.int64)
        out = np.zeros((len(self.ids), ancestry.shape[0]), bool)
        if len(bones):
            chains = ancestry[bones[self.joints]] & (self.weights > 0)[..., None]
            out |= chains.any(1)
        if self.mesh.node_joint >= 0:
            out[self.loose] |= ancestry[self.mesh.node_joint]
        return out

    def positions(self, morph: np.ndarray) -> np.ndarray:
        """Mesh-node-space positions, homogeneous: (V, 4), or (n, V, 4) when
        the mesh has morph targets (weights ``morph (n, S)``)."""
        base = np.asarray(self.mesh.vertices, np.float64)[self.ids]
        if self.mesh.morph_count:
            weights = morph[:, self.slots]
            base = np.repeat(base[None], len(morph), axis=0)
            for target in range(self.mesh.morph_count):     # in order: the same sums at any n
                delta = np.asarray(self.mesh.morph_positions[target], np.float64)[self.ids]
                base += weights[:, target, None, None] * delta
        return np.concatenate([base, np.ones(base.shape[:-1] + (1,))], axis=-1)

    def skin(self, world: np.ndarray, morph: np.ndarray) -> np.ndarray:
        """World positions (n, V, 3) for world matrices ``(n, J, 4, 4)``:
        ``sum_k w_k palette[b_k] @ v`` (vertices with no weight: the rigid matrix)."""
        points = self.positions(morph)
        out = np.zeros((len(self.ids), len(world), 3))          # vertex-major: rows add fast
        bones = np.asarray(self.mesh.bone_joints, np.int64)
        if len(bones):
            palette = world[:, bones, :3, :] @ np.asarray(self.mesh.offsets, np.float64)
            for bone, vertices, weights in self.by_bone():
                out[vertices] += weights[:, None, None] * _transform(palette[:, bone], points, vertices)
        if self.loose.any():
            out[self.loose] = _transform(self._rigid(world)[:, :3, :], points, self.loose)
        return out.transpose(1, 0, 2)

    def by_bone(self) -> list:
        """``[(bone, vertices, weights)]``: each mesh bone's influenced vertices (cached)."""
        if self._by_bone is None:
            vertex, slot = np.nonzero(self.weights > 0)
            bone = self.joints[vertex, slot]
            order = np.argsort(bone, kind="stable")
            vertex, slot, bone = vertex[order], slot[order], bone[order]
            cuts = np.flatnonzero(np.diff(bone)) + 1
            self._by_bone = [(int(b[0]), v, self.weights[v, k]) for b, v, k in
                             zip(np.split(bone, cuts), np.split(vertex, cuts), np.split(slot, cuts))
                             if len(b)]
        return self._by_bone

    def _rigid(self, world: np.ndarray) -> np.ndarray:
        """(n, 4, 4): :func:`game.anim.skinning.rigid_matrix` per pose."""
        if self.mesh.node_joint >= 0:
            return world[:, self.mesh.node_joint] @ np.asarray(self.mesh.node_offset, np.float64)
        return np.broadcast_to(np.asarray(self.mesh.node_matrix, np.float64), (len(world), 4, 4))


def _transform(matrices: np.ndarray, points: np.ndarray, select) -> np.ndarray:
    """``matrices (n, 3, 4) @ points[select]`` -> (V, n, 3); points (V, 4) or
    (n, V, 4).  Written out term by term, not as a matrix product: each
    result is then the same whatever the number of times (a BLAS product's
    rounding depends on the shapes, and the original clip's cached points
    must match a re-computation bit for bit)."""
    chosen = points[..., select, :]
    chosen = chosen[:, None, :] if chosen.ndim == 2 else np.swapaxes(chosen, 0, 1)   # (V, 1 or n, 4)
    columns = np.moveaxis(matrices, 2, 0)                                            # (4, n, 3)
    out = chosen[..., 0, None] * columns[0]
    out += chosen[..., 1, None] * columns[1]
    out += chosen[..., 2, None] * columns[2]
    out += columns[3]
    return out


def _norm(vectors: np.ndarray) -> np.ndarray:
    """Euclidean length over the last axis."""
    return np.sqrt(np.einsum("...i,...i->...", vectors, vectors))


def _skin_distance(skeleton, origins: np.ndarray, size: float) -> float:
    """``max(median visible bone length, 1% of size)`` for the visible
    joints' world positions ``origins (Jv, 3)``; 1.0 when both are 0 (see
    the module doc)."""
    visible = skeleton.visible_indices()
    slot = {int(j): k for k, j in enumerate(visible)}
    pairs = [(slot[int(j)], slot[p]) for j in visible if (p := skeleton.visible_parent(int(j))) >= 0]
    lengths = [float(np.linalg.norm(origins[c] - origins[p])) for c, p in pairs]
    distance = max(float(np.median(lengths)) if lengths else 0.0, 0.01 * size)
    return distance if distance > 0 else 1.0


def _index(rows: np.ndarray):
    """``rows`` as a slice when they are consecutive (a view, not a copy)."""
    if len(rows) and rows[-1] - rows[0] == len(rows) - 1:
        return slice(int(rows[0]), int(rows[-1]) + 1)
    return rows


@dataclass
class Features:
    """Measured points at n times: visible joints' world ``origins (n, Jv,
    3)`` and world ``axes (n, Jv, 3, 3)`` (the 3x3 of their world matrices;
    the skin points are ``origin +- axis column * skin_scale``),
    ``vertices`` [(n, V_m, 3)] (None: not computed)."""

    origins: np.ndarray
    axes: np.ndarray
    vertices: list | None

    def rows(self, rows) -> "Features":
        rows = _index(rows)
        vertices = None if self.vertices is None else [v[rows] for v in self.vertices]
        return Features(self.origins[rows], self.axes[rows], vertices)

    def minus(self, other: "Features") -> "Features":
        return Features(self.origins - other.origins, self.axes - other.axes,
                        [a - b for a, b in zip(self.vertices, other.vertices)])

    def skin_points(self, skin_scale: np.ndarray) -> np.ndarray:
        """(n, Jv, 6, 3): each joint's skin points (+x, -x, +y, -y, +z, -z)."""
        columns = np.swapaxes(self.axes, 2, 3) * skin_scale[None, :, None, None]    # (n, Jv, axis, 3)
        signed = columns[:, :, :, None, :] * np.array([1.0, -1.0])[:, None]
        return (self.origins[:, :, None, None, :] + signed).reshape(len(self.origins), -1, 6, 3)

    def points(self, skin_scale: np.ndarray) -> np.ndarray:
        """(n, P, 3) every point, in :class:`Probe`'s order."""
        skin = self.skin_points(skin_scale).reshape(len(self.origins), -1, 3)
        return np.concatenate([self.origins, skin] + list(self.vertices), axis=1)

    def lengths(self, skin_scale: np.ndarray) -> np.ndarray:
        """(n, P) the length of every point's vector (of a difference of Features: the distances)."""
        skin = _norm(self.skin_points(skin_scale)).reshape(len(self.origins), -1)
        return np.concatenate([_norm(self.origins), skin] + [_norm(v) for v in self.vertices], axis=1)


def _skin_blocks(sample: MeshSample, world: np.ndarray, morph: np.ndarray) -> np.ndarray:
    """:meth:`MeshSample.skin` over ``world (n, J, 4, 4)`` in blocks of times (bounded memory)."""
    step = max(1, VERTEX_BLOCK // max(len(sample.ids), 1))
    return np.concatenate([sample.skin(world[part], morph[part]) for part in _chunks(len(world), step)])


@dataclass
class Posable:
    """A model, its clip library and a clip index: what is posed."""

    model: Model
    library: ClipLibrary
    clip: int

    @classmethod
    def of(cls, model: Model, clip: Clip) -> "Posable":
        """A private copy of ``model`` whose only clip is ``clip`` (its own
        library, not the per-model cache's)."""
        single = dataclasses.replace(model, clips=[clip])
        return cls(single, ClipLibrary(single), 0)

    def world(self, seconds: np.ndarray, weights: bool = False):
        return world_poses(self.model, self.library, self.clip, seconds, weights)


class Probe:
    """The original clip measured once, to measure reduced clips against it.

    Points, in order: the visible joints' positions (Jv), their six skin
    points each (joint-major: +x, -x, +y, -y, +z, -z), then the measured
    vertices mesh by mesh.  ``chains (P, J)`` says which joints' keys move
    each point.  ``times`` are the measured times (:func:`measured_times`);
    ``size`` the skeleton size (:func:`skeleton_size`), ``skin_distance``
    the skin points' distance (module doc).  Build one per model and clip
    and pass it to :func:`measure_error` to measure several candidates (the
    benchmark's uniform steps) without posing the original again.
    """

    def __init__(self, model: Model, clip: int):
        self.model, self.clip = model, clip
        self.source = Posable(model, ClipLibrary.for_model(model), clip)
        skeleton = model.skeleton
        self.times = measured_times(model.clips[clip])
        self.visible = skeleton.visible_indices()
        self.meshes = [MeshSample.of(model, m) for m, mesh in enumerate(model.meshes)
                       if len(mesh.bone_joints) or mesh.node_joint >= 0]
        self.ancestry = _ancestry(skeleton.parents)
        self.chains = self._chains()
        vertex_floats = 3 * len(self.times) * sum(len(m.ids) for m in self.meshes)
        self._cache = self.features(self.source, np.arange(len(self.times)),
                                    with_vertices=vertex_floats <= CACHE_FLOATS)
        self.size = _extent(self._cache.origins[0::2])          # even rows: the key times
        self.skin_distance = _skin_distance(skeleton, self._cache.origins[0], self.size)
        scale = np.cbrt(np.abs(np.linalg.det(self._cache.axes[0]))) if len(self.visible) else np.ones(0)
        self.skin_scale = self.skin_distance / np.where(scale > 0, scale, 1.0)

    def _chains(self) -> np.ndarray:
        joints = self.ancestry[self.visible]
        parts = [joints, np.repeat(joints, 6, axis=0)] + [m.carriers(self.ancestry) for m in self.meshes]
        return np.concatenate(parts)

    def features(self, posable: Posable, rows: np.ndarray, with_vertices: bool = True) -> Features:
        """The measured points of ``posable`` at ``times[rows]``."""
        origins, axes, vertices = [], [], [[] for _ in self.meshes]
        for part in _chunks(len(rows)):
            world, morph = posable.world(self.times[rows[part]], weights=True)
            joints = world[:, self.visible]
            origins.append(joints[..., :3, 3])
            axes.append(joints[..., :3, :3])
            for slot, sample in enumerate(self.meshes if with_vertices else ()):
                vertices[slot].append(_skin_blocks(sample, world, morph))
        vertices = [np.concatenate(v) for v in vertices] if with_vertices else None
        return Features(np.concatenate(origins), np.concatenate(axes), vertices)

    def original(self, rows: np.ndarray) -> Features:
        """The original clip's points at ``times[rows]`` (cached)."""
        out = self._cache.rows(rows)
        if out.vertices is None:
            out.vertices = self.features(self.source, rows).vertices
        return out

    def distances(self, posable: Posable, rows: np.ndarray) -> np.ndarray:
        """(n, P) world distances of every point, original vs ``posable``, at ``times[rows]``."""
        return self.features(posable, rows).minus(self.original(rows)).lengths(self.skin_scale)

    def evaluate(self, posable: Posable, rows: np.ndarray, tolerance: float):
        """At ``times[rows]``: the largest distance (n,), its point (n,), and
        ``(n, J)`` bool, the joints on the chains of the points farther than
        ``tolerance``."""
        largest, worst = np.zeros(len(rows)), np.zeros(len(rows), np.int64)
        hits = np.zeros((len(rows), self.model.skeleton.count), bool)
        chains = self.chains.astype(np.float32)
        for part in _chunks(len(rows), max(1, min(CHUNK, (1 << 21) // max(len(self.chains), 1)))):
            distance = self.distances(posable, rows[part])
            worst[part] = np.argmax(distance, axis=1)
            largest[part] = np.take_along_axis(distance, worst[part, None], 1)[:, 0]
            over = np.flatnonzero(largest[part] > tolerance)
            if len(over):
                hits[part][over] = ((distance[over] > tolerance).astype(np.float32) @ chains) > 0
        return largest, worst, hits

    def describe(self, point: int) -> str:
        """What point ``point`` is, in words."""
        names, jv = self.model.skeleton.names, len(self.visible)
        if point < jv:
            return f"joint '{names[self.visible[point]]}' position"
        if point < 7 * jv:
            joint, rest = divmod(point - jv, 6)
            axis, sign = divmod(rest, 2)
            return (f"joint '{names[self.visible[joint]]}' skin point {'+-'[sign]}{AXES[axis]} "
                    f"({self.skin_distance:.6g} away)")
        point -= 7 * jv
        for sample in self.meshes:
            if point < len(sample.ids):
                return f"mesh '{sample.mesh.name or sample.index}' vertex {int(sample.ids[point])}"
            point -= len(sample.ids)
        raise IndexError(point)

    def reach(self) -> tuple[np.ndarray, np.ndarray]:
        """Per joint (J,): the farthest measured point its keys move, from
        the joint (world units), and its parent's world scale (the scene
        above a root for a root), both the largest over up to
        :data:`REACH_TIMES` measured times of the original clip."""
        rows = np.unique(np.linspace(0, len(self.times) - 1, min(REACH_TIMES, len(self.times))).round()
                         .astype(np.int64))
        world = self.source.world(self.times[rows])
        points = self.original(rows).points(self.skin_scale)
        joints = world[:, :, :3, 3]
        reach = np.zeros(self.model.skeleton.count)
        for joint in range(len(reach)):
            carried = np.flatnonzero(self.chains[:, joint])
            if len(carried):
                reach[joint] = np.linalg.norm(points[:, carried] - joints[:, joint, None], axis=-1).max()
        return reach, self._parent_scales(world)

    def _parent_scales(self, world: np.ndarray) -> np.ndarray:
        skeleton = self.model.skeleton
        frames = np.where((skeleton.parents >= 0)[None, :, None, None],
                          world[:, np.maximum(skeleton.parents, 0)], skeleton.root_base[None])
        return np.linalg.norm(frames[..., :3, :3], axis=-2).max(axis=(0, 2))


# --------------------------------------------------------------------------- one kind's tracks

def local_distance(kind: str, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N,) distance between values ``a`` and ``b`` (N, width) of one kind.

    Translation and scale: ``|a - b|``.  Rotation (w, x, y, z): the chord
    ``2 sin(angle / 2)`` of the rotation angle between them (a point at
    distance 1 from the joint moves this far), so ``q`` and ``-q`` are 0
    apart; from ``c = |a' - b'|`` of the normalised quaternions on the same
    hemisphere (``c = 2 sin(angle / 4)``, so the chord is ``c sqrt(4 - c^2)``:
    exactly 0 for equal keys, accurate near 0).  Plus ``| |a|^2 - |b|^2 |``:
    a quaternion that is not quite unit (a file's float32 keys) scales the
    joint's matrix by its squared length, and the viewer shows a single key
    as it is but normalises interpolated ones.
    """
    if kind != "rotation":
        return _norm(a - b)
    na, nb = np.einsum("...i,...i->...", a, a), np.einsum("...i,...i->...", b, b)
    ua, ub = a / np.sqrt(np.maximum(na, 1e-300))[..., None], b / np.sqrt(np.maximum(nb, 1e-300))[..., None]
    sign = np.where(np.einsum("...i,...i->...", ua, ub) < 0, -1.0, 1.0)
    c = _norm(ua - sign[..., None] * ub)
    return c * np.sqrt(np.maximum(4.0 - c * c, 0.0)) + np.abs(na - nb)


def interpolate(kind: str, a: np.ndarray, b: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The viewer's interpolation between keys: lerp, or for rotations the
    shortest-path slerp (its small-angle lerp included)."""
    return vqs.slerp(a, b, u) if kind == "rotation" else vqs.lerp(a, b, u)


@dataclass
class KindState:
    """The decimation of one kind's tracks: per key ``owner`` (track),
    ``weight`` (world distance per unit of :func:`local_distance`), ``tol``
    (world tolerance; -inf: keep) and ``kept``; per track ``first`` /
    ``end`` (key range) and ``collapsed`` (only the first key kept)."""

    kind: str
    tracks: TrackSet
    owner: np.ndarray
    first: np.ndarray
    end: np.ndarray
    weight: np.ndarray
    tol: np.ndarray
    kept: np.ndarray
    collapsed: np.ndarray
    shown: np.ndarray                   # (K, width) each key as the viewer shows it at its time
    dirty: np.ndarray | None = None     # keys whose tolerance changed since the last decimation

    @classmethod
    def of(cls, kind: str, tracks: TrackSet) -> "KindState":
        counts = tracks.counts()
        count = len(tracks.times)
        kept = np.zeros(count, bool)
        kept[tracks.offsets[:-1][counts > 0]] = True
        kept[tracks.offsets[1:][counts > 0] - 1] = True
        owner = np.repeat(np.arange(len(counts)), counts)
        shown = tracks.values
        if kind == "rotation" and count:            # interpolated keys come out normalised
            shown = np.where((counts[owner] > 1)[:, None], vqs.quat_normalize(shown), shown)
        return cls(kind, tracks, owner, tracks.offsets[:-1].copy(), tracks.offsets[1:].copy(),
                   np.ones(count), np.zeros(count), kept, np.zeros(len(counts), bool), shown)

    @property
    def joints(self) -> np.ndarray:
        return self.tracks.joints

    def constant_errors(self) -> np.ndarray:
        """(K,) world error of holding each track's first key (as it is) instead of each key."""
        first = self.tracks.values[self.first[self.owner]]
        return self.weight * local_distance(self.kind, first, self.shown)

    def collapse(self) -> None:
        """Keep only the first key of every track whose keys all lie within
        their tolerance of it."""
        over = np.bincount(self.owner, weights=self.constant_errors() > self.tol, minlength=len(self.first))
        self.collapsed = (over == 0) & (self.end > self.first)
        self.kept[(self.end - 1)[self.collapsed]] = False
        self.kept[self.first[self.collapsed]] = True

    def uncollapse(self, tracks: np.ndarray) -> None:
        self.collapsed[tracks] = False
        self.kept[self.end[tracks] - 1] = True
        if self.dirty is not None:
            self.dirty[key_ranges(self.first[tracks], self.end[tracks] - self.first[tracks])] = True

    def recheck(self) -> None:
        """Collapsed tracks whose tolerance has tightened past one of their keys keep their last key again."""
        over = np.bincount(self.owner, weights=self.constant_errors() > self.tol, minlength=len(self.first))
        self.uncollapse(np.flatnonzero(self.collapsed & (over > 0)))

    def neighbours(self, kept: np.ndarray | None = None):
        """(K,) the nearest kept key at or before, and at or after, each key
        (``len(times)`` when none after)."""
        kept = self.kept if kept is None else kept
        index = np.arange(len(kept))
        left = np.maximum.accumulate(np.where(kept, index, -1))
        right = np.minimum.accumulate(np.where(kept, index, len(kept))[::-1])[::-1]
        return left, right

    def key_errors(self, keys: np.ndarray, left: np.ndarray, right: np.ndarray) -> np.ndarray:
        """World error at ``keys`` of interpolating kept keys ``left``/``right`` instead."""
        times, values = self.tracks.times, self.tracks.values
        span = times[right] - times[left]
        u = np.divide(times[keys] - times[left], span, out=np.zeros(len(keys)), where=span > 0)
        guess = interpolate(self.kind, values[left], values[right], u)
        return self.weight[keys] * local_distance(self.kind, guess, self.shown[keys])

    def decimate(self, dirty: np.ndarray | None = None) -> None:
        """Ramer-Douglas-Peucker from the kept keys, all tracks at once: in
        every segment between kept keys with a key over its tolerance, keep
        the worst key (of equals, the one nearest the segment's middle);
        repeat on the segments split, until none is over.  After
        :data:`RDP_PASSES` passes every key still over is kept at once (a
        guard against degenerate splits).  ``dirty`` (K,) bool: only the
        segments holding these keys can be over (default: every segment)."""
        active = ~self.kept & ~self.collapsed[self.owner]
        if dirty is not None:
            active &= dirty
        for done in range(len(self.kept) + 1):
            candidates = np.flatnonzero(active & ~self.kept)
            if len(candidates) == 0:
                return
            left, right = (n[candidates] for n in self.neighbours())
            errors = self.key_errors(candidates, left, right)
            over = errors > self.tol[candidates]
            if not over.any():
                return
            if done >= RDP_PASSES:
                self.kept[candidates[over]] = True
                continue
            self.kept[_worst_per_segment(candidates[over], errors[over], left[over], right[over])] = True
            active = _mark_ranges(len(self.kept), left[over] + 1, right[over])

    def tighten(self, seconds: np.ndarray, hits: np.ndarray, factor: np.ndarray, floor: float) -> int:
        """Scale the tolerance of the dropped keys around each time
        ``seconds[i]`` by ``factor[i]``, in every track of a joint marked in
        ``hits[i] (J,)``; where it falls to ``floor`` or below (or ``factor``
        is 0), the keys are kept outright (tolerance -inf).  Returns how
        many keys' tolerance changed."""
        changed = 0
        for track in np.flatnonzero(hits[:, self.joints].any(0)):
            rows = np.flatnonzero(hits[:, self.joints[track]])
            inside, left, right = self._windows(track, seconds[rows])
            if len(left) == 0:
                continue
            starts, inverse = np.unique(left, return_inverse=True)
            scale = np.full(len(starts), np.inf)
            np.minimum.at(scale, inverse, factor[rows[inside]])
            stops = np.zeros(len(starts), np.int64)
            stops[inverse] = right
            keys = key_ranges(starts, stops - starts)
            scales = np.repeat(scale, stops - starts)
            live = np.isfinite(self.tol[keys])              # -inf: kept outright already
            keys = keys[live]
            self.tol[keys] *= scales[live]
            self.tol[keys[self.tol[keys] <= floor]] = -np.inf
            self.dirty[keys] = True
            changed += len(keys)
        return changed

    def _windows(self, track: int, seconds: np.ndarray):
        """The times (indices into ``seconds``) inside a dropped stretch of
        ``track``, and each one's stretch as a key range [left, right) (a
        collapsed track: all its keys, at every time)."""
        a, b = int(self.first[track]), int(self.end[track])
        if self.collapsed[track]:                  # its one key shows at every time
            every = np.arange(len(seconds))
            return every, np.full(len(every), a), np.full(len(every), b)
        kept = a + np.flatnonzero(self.kept[a:b])
        kept_times = self.tracks.times[kept]
        pos = np.searchsorted(kept_times, seconds, side="right")
        inside = (pos > 0) & (kept_times[np.maximum(pos - 1, 0)] != seconds)
        left = kept[np.maximum(pos - 1, 0)] + 1
        right = np.where(pos < len(kept), kept[np.minimum(pos, len(kept) - 1)], b)
        inside = np.flatnonzero(inside & (right > left))
        return inside, left[inside], right[inside]

    def changed_spans(self, before: np.ndarray):
        """(start, stop) seconds of the stretches whose reduced curve changed
        since the kept mask ``before`` (open intervals; stop inf: held to the end)."""
        new = np.flatnonzero(self.kept & ~before)
        left, right = (n[new] for n in self.neighbours(before))
        times = self.tracks.times
        held = right >= self.end[self.owner[new]]
        stop = np.where(held, np.inf, times[np.minimum(right, len(times) - 1)])
        return times[left], stop

    def result(self) -> TrackSet:
        """The kept keys as a TrackSet (same tracks, same order)."""
        counts = np.bincount(self.owner[self.kept], minlength=len(self.first))
        offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        return TrackSet(self.tracks.joints.copy(), offsets, self.tracks.times[self.kept].copy(),
                        self.tracks.values[self.kept].copy())


def _worst_per_segment(keys, errors, left, right) -> np.ndarray:
    """Per segment (named by its kept key ``left``): the key of largest error,
    of equal errors the one nearest the segment's middle (balanced splits)."""
    order = np.lexsort((np.abs(2 * keys - left - right), -errors, left))
    firsts = np.flatnonzero(np.r_[True, left[order][1:] != left[order][:-1]])
    return keys[order][firsts]


def _mark_ranges(count: int, starts: np.ndarray, stops: np.ndarray) -> np.ndarray:
    """(count,) bool: True inside every [start, stop)."""
    edges = np.zeros(count + 1, np.int64)
    np.add.at(edges, starts, 1)
    np.add.at(edges, stops, -1)
    return np.cumsum(edges[:-1]) > 0


# --------------------------------------------------------------------------- the reduction

@dataclass
class Reduction:
    """What :func:`reduce_clip` made.  ``keys_*`` count translation,
    rotation and scale keys (``kinds_*`` per kind; morph weights pass through
    and are not counted); ``ratio`` is keys_before / keys_after (1 when
    there are none).  ``max_error`` (model units, <= ``tolerance``) is the
    measured error (see the module doc), largest at ``time_of_max``
    (seconds) on the point ``worst``.  ``seconds`` is the time the reduction
    took; ``rounds`` how many times keys were put back after measuring."""

    clip: Clip
    tolerance: float
    keys_before: int
    keys_after: int
    max_error: float
    time_of_max: float
    worst: str
    seconds: float
    kinds_before: dict = field(default_factory=dict)
    kinds_after: dict = field(default_factory=dict)
    collapsed_tracks: int = 0
    rounds: int = 0
    skeleton_size: float = 0.0
    skin_distance: float = 0.0

    @property
    def ratio(self) -> float:
        return self.keys_before / self.keys_after if self.keys_after else 1.0


def _check_tolerance(tolerance: float) -> float:
    value = float(tolerance)
    if not (math.isfinite(value) and value >= 0):
        raise ValueError(f"tolerance {tolerance!r} must be a finite length >= 0 (model units)")
    return value


def _set_budgets(states: list[KindState], probe: Probe, tolerance: float) -> np.ndarray:
    """Each key's world weight and tolerance (see the module doc); returns
    the per-joint weights (J, 3): translation, rotation, and scale (to
    divide by the scale)."""
    reach, parent_scale = probe.reach()
    for state in states:
        joint = state.joints[state.owner]
        if state.kind == "translation":
            state.weight = parent_scale[joint]
        elif state.kind == "rotation":
            state.weight = reach[joint]
        else:
            state.weight = reach[joint] / np.maximum(np.abs(state.tracks.values[:, 0]), 1e-12)
        state.tol = np.full(len(joint), tolerance)
    return np.stack([parent_scale, reach, reach], axis=1)


def _keep_span(states: list[KindState], clip: Clip) -> None:
    """When collapsing left no kept key at the clip's latest key time, the
    first track that ends there keeps its last key again."""
    latest = key_times(clip)[-1]
    if np.any(clip.weights.times == latest):
        return
    if any(np.any(s.tracks.times[s.kept] == latest) for s in states):
        return
    for state in states:
        ending = np.flatnonzero(state.collapsed)
        ending = ending[state.tracks.times[state.end[ending] - 1] == latest]
        if len(ending):
            state.uncollapse(ending[:1])
            return


def _reduced_clip(clip: Clip, states: list[KindState]) -> Clip:
    return dataclasses.replace(clip, **{s.kind: s.result() for s in states})


def _changed_rows(times: np.ndarray, states: list[KindState], before: list[np.ndarray]) -> np.ndarray:
    """Indices of the measured ``times`` inside a stretch whose keys changed."""
    spans = [s.changed_spans(b) for s, b in zip(states, before)]
    starts = np.concatenate([a for a, _ in spans])
    stops = np.concatenate([b for _, b in spans])
    lo = np.searchsorted(times, starts, side="right")
    hi = np.searchsorted(times, stops, side="left")
    return np.flatnonzero(_mark_ranges(len(times), lo, hi))


class _Repair:
    """Measure, put keys back where the error is over the tolerance, measure again."""

    def __init__(self, probe: Probe, clip: Clip, states: list[KindState], tolerance: float,
                 weights: np.ndarray):
        self.probe, self.clip, self.states, self.tolerance = probe, clip, states, tolerance
        self.weights = weights
        self.rounds = 0
        self.stalled = 0            # rounds in a row that kept no new key
        self.posable = Posable.of(probe.model, _reduced_clip(clip, states))
        self.largest, self.worst, self.hits = probe.evaluate(
            self.posable, np.arange(len(probe.times)), tolerance)

    def run(self) -> Clip:
        """The reduced clip within the tolerance (the original, every key, if it never gets there)."""
        for _ in range(MAX_ROUNDS):
            bad = np.flatnonzero(self.largest > self.tolerance)
            if len(bad) == 0:
                return self.posable.model.clips[0]
            self._put_back(bad)
            self.rounds += 1
        for state in self.states:
            state.kept[:] = True
            state.collapsed[:] = False
        self.posable = Posable.of(self.probe.model, _reduced_clip(self.clip, self.states))
        self.measure(np.arange(len(self.probe.times)))
        return self.posable.model.clips[0]

    def _put_back(self, bad: np.ndarray) -> None:
        """One round: tighten and decimate again around the times ``bad``.

        Normally only the tracks most to blame are tightened, by the ratio
        the error is over; after a round that changed nothing (no key, no
        tolerance), every track that deviates there; after two, every track
        on the chains at fault keeps its keys there outright (as from round
        :data:`FORCE_ROUND` on, and always for a tolerance of 0)."""
        forced = self.rounds >= FORCE_ROUND or self.tolerance == 0 or self.stalled >= 2
        factor = np.zeros(len(bad)) if forced else \
            np.minimum(REPAIR_CAP, REPAIR_AIM * self.tolerance / self.largest[bad])
        blame = np.repeat(self.hits[bad][..., None], 3, axis=2) if forced else \
            self._blame(bad, BLAME_SHARE if self.stalled == 0 else 0.0)
        before = [s.kept.copy() for s in self.states]
        tightened = 0
        for kind, state in enumerate(self.states):
            state.dirty = np.zeros(len(state.kept), bool)
            tightened += state.tighten(self.probe.times[bad], blame[..., kind], factor, self.tolerance * 1e-6)
            state.recheck()
            state.decimate(state.dirty)
            state.dirty = None
        changed = any(np.any(s.kept != b) for s, b in zip(self.states, before))
        self.stalled = 0 if changed or tightened else self.stalled + 1
        if changed:
            self.posable = Posable.of(self.probe.model, _reduced_clip(self.clip, self.states))
            self.measure(_changed_rows(self.probe.times, self.states, before))

    def _blame(self, bad: np.ndarray, share: float) -> np.ndarray:
        """(n, J, 3) bool: at the measured times ``bad``, the tracks (joint,
        kind) on the chains at fault that deviate there (world distance
        estimated from the local values, see :func:`_set_budgets`) by more
        than 0 and by at least ``share`` of the largest one's."""
        seconds = self.probe.times[bad]
        original = self.probe.source.library.sample(self.probe.clip, seconds)
        reduced = self.posable.library.sample(0, seconds)
        deviation = np.stack([local_distance(kind, a, b) for kind, a, b in
                              zip(KINDS, original[:2], reduced[:2])]
                             + [np.abs(original[2] - reduced[2]) / np.maximum(np.abs(original[2]), 1e-12)],
                             axis=-1) * self.weights
        deviation *= self.hits[bad][..., None]
        return (deviation > 0) & (deviation >= share * deviation.max(axis=(1, 2), keepdims=True))

    def measure(self, rows: np.ndarray) -> None:
        if len(rows):
            self.largest[rows], self.worst[rows], self.hits[rows] = \
                self.probe.evaluate(self.posable, rows, self.tolerance)


def reduce_clip(model: Model, clip: int, tolerance: float) -> Reduction:
    """Clip ``clip`` (index) of ``model`` with fewer keys, within
    ``tolerance`` (model units, >= 0) in the world-space measure of the
    module doc: ``result.max_error <= tolerance`` always (at worst every
    key is kept).  Same name, duration and ticks; morph weights unchanged
    (the same TrackSet); a clip without keys comes back as it is.
    ValueError for a negative or non-finite tolerance; IndexError for a
    clip index the model does not have."""
    started = time.perf_counter()
    tolerance = _check_tolerance(tolerance)
    source = model.clips[clip]
    probe = Probe(model, clip)
    states = [KindState.of(kind, source.tracks(kind)) for kind in KINDS]
    weights = _set_budgets(states, probe, tolerance)
    for state in states:
        state.collapse()
    _keep_span(states, source)
    for state in states:
        state.decimate()
    repair = _Repair(probe, source, states, tolerance, weights)
    reduced = repair.run()
    worst = int(np.argmax(repair.largest))
    return Reduction(
        clip=reduced, tolerance=tolerance,
        keys_before=_key_count(source), keys_after=_key_count(reduced),
        max_error=float(repair.largest[worst]), time_of_max=float(probe.times[worst]),
        worst=probe.describe(int(repair.worst[worst])), seconds=time.perf_counter() - started,
        kinds_before={k: len(source.tracks(k).times) for k in KINDS},
        kinds_after={k: len(reduced.tracks(k).times) for k in KINDS},
        collapsed_tracks=int(sum(np.sum(s.collapsed & (s.end - s.first > 1)) for s in states)),
        rounds=repair.rounds, skeleton_size=probe.size, skin_distance=probe.skin_distance)


def _key_count(clip: Clip) -> int:
    return int(sum(len(clip.tracks(k).times) for k in KINDS))


# --------------------------------------------------------------------------- measuring, uniform steps

def measure_error(model: Model, clip_index: int, reduced_clip: Clip, probe: Probe | None = None):
    """``(max_error, time_of_max, what)``: the largest world distance (model
    units) between clip ``clip_index`` of ``model`` and ``reduced_clip``
    over the measured points and times of the module doc, the time
    (seconds) and a description of the point where it is largest (ties: the
    earliest time, then the first point).  ``probe``: a :class:`Probe` of
    the same model and clip to reuse."""
    probe = probe if probe is not None else Probe(model, clip_index)
    largest, worst, _ = probe.evaluate(Posable.of(model, reduced_clip), np.arange(len(probe.times)), np.inf)
    row = int(np.argmax(largest))
    return float(largest[row]), float(probe.times[row]), probe.describe(int(worst[row]))


def _every_step(tracks: TrackSet, step: int) -> TrackSet:
    """Keys 0, step, 2 step, ... and the last of every track."""
    counts = tracks.counts()
    local = np.arange(len(tracks.times)) - np.repeat(tracks.offsets[:-1], counts)
    keep = (local % step == 0) | (local == np.repeat(counts - 1, counts))
    offsets = np.concatenate([[0], np.cumsum(np.bincount(np.repeat(np.arange(len(counts)), counts)[keep],
                                                         minlength=len(counts)))]).astype(np.int64)
    return TrackSet(tracks.joints.copy(), offsets, tracks.times[keep].copy(), tracks.values[keep].copy())


def uniform_decimation(model: Model, clip: int, step: int) -> Clip:
    """Clip ``clip`` (index) keeping every ``step``-th key of each
    translation, rotation and scale track (from its first) plus its last;
    morph weights unchanged.  ValueError for a step below 1."""
    if int(step) != step or step < 1:
        raise ValueError(f"step {step!r} must be a whole number >= 1")
    source = model.clips[clip]
    return dataclasses.replace(source, **{k: _every_step(source.tracks(k), int(step)) for k in KINDS})


def uniform_matching(model: Model, clip: int, max_error: float):
    """``(clip, step)``: :func:`uniform_decimation` with the largest step
    whose measured error (:func:`measure_error`) is <= ``max_error``.  The
    step is found by doubling then bisecting, which takes the error to
    grow with the step (it nearly always does); the returned step's error
    is measured, never assumed.  Step 1 keeps every key (error 0)."""
    max_error = _check_tolerance(max_error)
    probe = Probe(model, clip)
    counts = np.concatenate([model.clips[clip].tracks(k).counts() for k in KINDS])
    largest = max(int(counts.max(initial=2)) - 1, 1)

    def fits(step: int) -> bool:
        return measure_error(model, clip, uniform_decimation(model, clip, step), probe)[0] <= max_error

    good, bad = 1, None
    while bad is None and good < largest:
        trial = min(2 * good, largest)
        good, bad = (trial, None) if fits(trial) else (good, trial)
    while bad is not None and bad - good > 1:
        middle = (good + bad) // 2
        good, bad = (middle, bad) if fits(middle) else (good, middle)
    return uniform_decimation(model, clip, good), good
