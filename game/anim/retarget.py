"""Retargeting: one skeleton's clip (the *source*) put onto another skeleton (the *target*).

Units: times are **seconds**, lengths the rigs' own **model units** (the
target's in the result), angles **degrees** where a number is shown;
quaternions are **w, x, y, z** (unit, Hamilton), rotations act on column
vectors, "world" is each model's world space (after ``root_base``).

The joints are paired by the caller: ``pairs`` is a list of ``(target
joint index, source joint index)`` of visible joints (a bone map; see
:func:`game.analysis.bone_map.auto_map` for one made from the names).

The method (:func:`align_rigs` computes everything that depends on the rest
poses only, :func:`retarget_pose` the poses, :func:`retarget_clip` the clip):

1. **Rest poses in world space.**  Both skeletons' rest poses are composed
   from their rest VQS and ``root_base``: world rotations ``W_rest`` and
   positions of every joint.

2. **Bone edges.**  A mapped joint's *mapped children* are the mapped joints
   whose nearest mapped ancestor in the target is it, provided their source
   joint also descends from its source joint.  An edge whose rest length is
   (nearly) zero on either side -- shorter than ``ZERO_BONE`` times the
   rig's size, the diagonal of its mapped joints' box (BVH's LowerBack at the
   Hips, the shoulders and neck at the chest) -- is replaced by the edges to
   that child's own mapped children, recursively; such edges are *skipping*,
   the others *direct*.  A bone's **direction** is the mean of the unit
   vectors of its direct edges (joint -> mapped child; the edge itself for
   one child); a bone with only skipping edges (CMU's Spine1, the chest) has
   none.

3. **G, the world alignment** (source world -> target world), from the
   rests: first the rotation that best turns every source edge's unit vector
   onto its target edge (Wahba's problem, solved by SVD; none when there are
   fewer than two non-parallel edges); then each rig's **up** is estimated
   (:func:`body_up`: from the centroid of the root's other mapped subtrees
   -- the legs -- towards its biggest's -- spine, arms and head; snapped to
   the nearest of +-X, +-Y, +-Z within ``SNAP_UP_DEGREES``; from every
   visible joint when the mapped ones do not tell, +Y when nothing does) and
   G is turned by the smallest rotation that maps the source's up exactly
   onto the target's (when they are within ``ALIGN_UP_DEGREES`` of each
   other, or there was no fit; otherwise the target's up is taken as G *
   source up); finally, when both ups are axes and G is within
   ``SNAP_FRAME_DEGREES`` of an axis permutation (one of the 24 rotations
   that map axes onto axes) that keeps the ups matched, G becomes it.  So a
   Z-up and a Y-up rig, or rigs facing different ways, line up (a facing
   off an axis by more than ``SNAP_FRAME_DEGREES`` is kept as fitted); G is
   exactly the identity when the rigs share their conventions.

4. **A_b, the rest alignment of a bone**, from its direct edges (its
   skipping ones when it has none): for one edge (or parallel ones) the
   smallest rotation that turns the target bone's rest direction onto the
   source's (mapped through G); for two or more edges that are not parallel
   (hips: spine and thighs; chest; hand: fingers) the rotation that best
   turns the target's edges onto the source's (Wahba again: the mean of
   children that point every way, such as the hips', is no direction to
   align -- when the two layouts agree up to a rotation every edge matches,
   otherwise the fit shares the difference).  A T-pose and an A-pose,
   different bone rolls and local axis conventions thus give the same bone
   directions.  A mapped bone without mapped children (hands,
   toes, the head when its end is not mapped) takes its nearest mapped
   ancestor's A (identity without one): it stays rigid with its parent's
   correction and keeps its own source rotation change.

5. **Rotations.**  For a mapped bone b with source joint s, at time t:
   ``dW_s(t) = W_s(t) * W_s_rest^-1`` (the source's world rotation change from
   its rest) and ``W_t(t) = C_b(t) * G * dW_s(t) * G^-1 * A_b * W_t_rest``,
   where ``C_b(t)`` (bones with exactly one direct edge only, else identity:
   the hips follow the source's hips, not a bending lower back) is the
   smallest rotation from ``G * dW_s(t) * d_s`` (where the source's rest
   direction ``d_s`` is carried by the joint's own rotation change) to
   ``G * d_s(t)`` (where the source bone really points): the identity when
   the source's joints between a bone and its mapped children are rigid, and
   otherwise the bend of unmapped source joints in between (CMU's Neck1
   between a mapped Neck and Head).  Then local rotations ``W_parent(t)^-1 *
   W_t(t)`` parent-first.  Unmapped joints keep their rest local rotation
   (their world follows their parent); no joint's translation or scale
   changes except the root's translation.  Every target bone with one mapped
   child thus points exactly along ``G`` times the source's at every time
   (for source bones that do not stretch); one with several keeps its rest
   fit to the source's children and turns as the source joint does.

6. **The root** is the mapped pair highest in the target (no mapped
   ancestor; the least depth; ties: the one whose source joint travels
   farthest over the clip, then the first pair).  Its world position is
   ``P_t_rest + k * G * (P_s(t) - P_s_rest)`` with ``k = leg_t / leg_s``; a
   rig's **leg length** is the summed rest length of the bones from its
   lowest mapped joint (along its up: the toes or feet in a humanoid map)
   up to the root (the planted feet then slide least: a rest height would
   shrink with a leg spread or bent at rest); when either is zero the ratio
   of the mapped bones' summed rest lengths, else 1.
   ``in_place=True`` drops the horizontal part (across the source's up) of
   ``P_s(t) - P_s_rest``: the root stays over its rest position and only
   moves up and down.  ``ground="clip"`` measures heights from floors
   instead of from the rests: target height = target rest floor (its lowest
   mapped joint) + ``k`` * (source root height above the source clip's floor,
   the lowest any mapped source joint gets at the key times); this is for
   sources whose rest pose floats (BVH: the rest's hips at the origin, the
   motion's feet at 0).  The position is written in the root's parent space
   (``root_base`` for a skeleton root).

7. **Keys.**  The result has keys at exactly the source clip's key times
   (the union of all its tracks' key times inside [0, duration]; [0] when it
   has none), the source's duration and ticks per second: a rotation track
   per mapped target joint and a translation track for the root.  Between
   keys it plays as any clip (slerp, shortest path); quaternion signs are
   made continuous from key to key.

Edges: an empty pair list, indices out of range, hidden joints or a target
joint paired twice raise ValueError; a source clip index out of range
raises ValueError.  Mirrored (negative scale) parents are not supported.
"""
from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass

import numpy as np

from game.anim.clip_library import ClipLibrary
from game.core import topology, vqs
from game.core.model import KINDS, Clip, Model, Skeleton, TrackSet

ZERO_BONE = 1e-3            # an edge shorter than this times the rig's size has no direction
SNAP_UP_DEGREES = 30.0      # an estimated up this close to an axis becomes the axis
ALIGN_UP_DEGREES = 45.0     # G is corrected to match the ups when they are this close
SNAP_FRAME_DEGREES = 15.0   # G this close to an axis permutation becomes it
GROUNDS = ("rest", "clip")

_AXES = np.array([[1.0, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]])
WORLD_UP = np.array([0.0, 1.0, 0.0])   # the viewer's up: the default when a rig does not tell


# --- quaternion helpers --------------------------------------------------------------------

def quat_between(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The smallest rotation (w, x, y, z) turning direction ``u`` onto ``v`` (3-vectors,
    any length > 0); half a turn about an axis across ``u`` when they are opposite."""
    u = np.asarray(u, np.float64) / np.linalg.norm(u)
    v = np.asarray(v, np.float64) / np.linalg.norm(v)
    dot = float(u @ v)
    if dot < -1.0 + 1e-12:
        across = np.cross(u, [1.0, 0.0, 0.0])
        if np.linalg.norm(across) < 1e-6:
            across = np.cross(u, [0.0, 1.0, 0.0])
        return np.concatenate([[0.0], across / np.linalg.norm(across)])
    return vqs.quat_normalize(np.concatenate([[1.0 + dot], np.cross(u, v)]))


def quat_between_many(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """:func:`quat_between` of unit vectors ``(..., 3)``, vectorised; the identity where
    either is zero."""
    dot = np.einsum("...i,...i->...", u, v)
    q = np.concatenate([(1.0 + dot)[..., None], np.cross(u, v)], axis=-1)
    zero = (np.linalg.norm(u, axis=-1) < 0.5) | (np.linalg.norm(v, axis=-1) < 0.5)
    q[zero] = vqs.IDENTITY_QUAT
    opposite = ~zero & (dot < -1.0 + 1e-12)
    if np.any(opposite):
        w = u[opposite]
        across = np.cross(w, [1.0, 0.0, 0.0])
        weak = np.linalg.norm(across, axis=-1) < 1e-6
        across[weak] = np.cross(w[weak], [0.0, 1.0, 0.0])
        q[opposite] = np.concatenate([np.zeros((len(w), 1)), unit(across)], axis=-1)
    return vqs.quat_normalize(q)


def quat_angle_degrees(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle in degrees (0..180) of the rotation between unit quaternions ``a`` and ``b``
    (``...``-shaped; q and -q are the same rotation)."""
    dot = np.abs(np.einsum("...i,...i->...", a, b))
    return np.degrees(2.0 * np.arccos(np.clip(dot, 0.0, 1.0)))


def _wahba(target_dirs: np.ndarray, source_dirs: np.ndarray) -> np.ndarray | None:
    """The rotation (quaternion) best turning ``source_dirs`` (E, 3) onto
    ``target_dirs``; None when they do not fix one (fewer than two non-parallel)."""
    if len(target_dirs) < 2:
        return None
    b = target_dirs.T @ source_dirs
    u, s, vt = np.linalg.svd(b)
    if s[1] <= 1e-6 * max(s[0], 1e-300):
        return None
    d = np.sign(np.linalg.det(u @ vt)) or 1.0
    return vqs.quat_from_matrix3(u @ np.diag([1.0, 1.0, d]) @ vt)


def _axis_rotations() -> np.ndarray:
    """The 24 rotations mapping coordinate axes onto coordinate axes, as (24, 3, 3)."""
    out = []
    for perm in ([0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]):
        for signs in np.ndindex(2, 2, 2):
            m = np.zeros((3, 3))
            m[np.arange(3), perm] = np.where(np.array(signs) == 1, -1.0, 1.0)
            if np.linalg.det(m) > 0:
                out.append(m)
    return np.array(out)


_AXIS_ROTATIONS = _axis_rotations()


def _snap_axis(v: np.ndarray, degrees: float) -> np.ndarray:
    """The coordinate axis (+-X, +-Y, +-Z) nearest unit ``v`` if within ``degrees``, else ``v``."""
    dots = _AXES @ v
    best = int(np.argmax(dots))
    return _AXES[best].copy() if dots[best] >= np.cos(np.radians(degrees)) else v


def _is_axis(v: np.ndarray) -> bool:
    return bool(np.max(np.abs(_AXES @ v)) > 1.0 - 1e-12)


# --- world poses ---------------------------------------------------------------------------

def propagate(skeleton: Skeleton, t: np.ndarray, q: np.ndarray, s: np.ndarray):
    """World VQS ``(t (..., J, 3), q (..., J, 4), s (..., J))`` of local VQS of the
    same shapes, parent-first, roots placed by their ``root_base`` (its closest VQS)."""
    base_t, base_q, base_s, _ = vqs.from_matrix(skeleton.root_base)
    wt, wq, ws = np.empty_like(t, dtype=np.float64), np.empty_like(q, dtype=np.float64), \
        np.empty_like(s, dtype=np.float64)
    for j, p in enumerate(skeleton.parents):
        parent = (base_t[j], base_q[j], base_s[j]) if p < 0 else (wt[..., p, :], wq[..., p, :], ws[..., p])
        wt[..., j, :], wq[..., j, :], ws[..., j] = vqs.compose(parent, (t[..., j, :], q[..., j, :], s[..., j]))
    return wt, wq, ws


def rest_world(skeleton: Skeleton):
    """World VQS of the rest pose: ``(t (J, 3), q (J, 4), s (J,))``."""
    return propagate(skeleton, skeleton.rest_translation, skeleton.rest_rotation, skeleton.rest_scale)


def clip_world(model: Model, clip: int, seconds):
    """World VQS of ``model`` playing ``clip`` at ``seconds (n,)`` (the viewer's
    sampling: held end keys, lerp / shortest-path slerp): ``(t (n, J, 3), q (n, J, 4), s (n, J))``.
    ``clip == len(model.clips)`` is the rest pose."""
    seconds = np.atleast_1d(np.asarray(seconds, np.float64))
    t, q, s = ClipLibrary.for_model(model).sample(clip, seconds)
    return propagate(model.skeleton, t, q, s)


def key_times(clip: Clip) -> np.ndarray:
    """Sorted unique key times (seconds) of all the clip's joint tracks (translation,
    rotation, scale; not morph weights) within [0, duration]; ``[0.0]`` when there
    are none."""
    times = np.unique(np.concatenate([clip.tracks(kind).times for kind in KINDS]))
    times = times[(times >= 0.0) & (times <= clip.duration)]
    return times if len(times) else np.zeros(1)


def with_clip(model: Model, clip: Clip) -> Model:
    """A new Model sharing ``model``'s skeleton, meshes and materials, with ``clip``
    appended to its clips (its index: ``len(model.clips)``)."""
    return dataclasses.replace(model, clips=list(model.clips) + [clip])


# --- the rests' alignment ------------------------------------------------------------------

@dataclass
class Alignment:
    """Everything of a retarget that depends on the two rest poses (see the module docstring).

    ``rotation`` is G (w, x, y, z: source world -> target world);
    ``bone_align`` (P, 4) the A_b of each pair; edges ``e``: pair
    ``edge_pair[e]``'s joints to the far joints ``edge_target[e]`` /
    ``edge_source[e]`` (``edge_direct[e]``: not skipping a zero-length bone);
    ``has_direction`` (P,) whether a pair has direct edges, ``follows`` whether
    exactly one (its direction is then followed at every frame: C_b);
    ``root`` the root pair's index; ``scale`` k (target / source leg length,
    model units per model unit); ups are unit world vectors."""

    pairs: np.ndarray            # (P, 2) int64: target joint, source joint
    rotation: np.ndarray         # (4,) G
    source_up: np.ndarray        # (3,)
    target_up: np.ndarray        # (3,)
    bone_align: np.ndarray       # (P, 4)
    edge_pair: np.ndarray        # (E,) int64
    edge_target: np.ndarray      # (E,) int64 target joint at the edge's far end
    edge_source: np.ndarray      # (E,) int64 source joint at the edge's far end
    edge_direct: np.ndarray      # (E,) bool: the far end is the mapped child itself (no zero bone skipped)
    has_direction: np.ndarray    # (P,) bool: the pair has direct edges (a direction)
    follows: np.ndarray          # (P,) bool: exactly one direct edge: its direction is followed every frame
    root: int                    # index into pairs
    source_leg: float            # model units of the source
    target_leg: float            # model units of the target
    scale: float                 # k
    source_rest: tuple           # world VQS of the source's rest (t, q, s)
    target_rest: tuple           # world VQS of the target's rest

    @property
    def target_joints(self) -> np.ndarray:
        return self.pairs[:, 0]

    @property
    def source_joints(self) -> np.ndarray:
        return self.pairs[:, 1]

    def directions(self, target_positions: np.ndarray | None, source_positions: np.ndarray | None):
        """Bone directions of world positions ``(..., J, 3)`` of both rigs (either may
        be None): ``(target (..., P, 3), source mapped through G (..., P, 3))``,
        unit, each the mean of the unit vectors of the bone's direct edges (to
        its mapped children themselves); zero for pairs without (``has_direction``)."""
        direct = np.flatnonzero(self.edge_direct)
        pair = self.edge_pair[direct]

        def mean(positions, far, near, turn):
            if positions is None:
                return None
            vec = unit(positions[..., far[direct], :] - positions[..., near[pair], :])
            if turn is not None:
                vec = vqs.quat_rotate(turn, vec)
            out = np.zeros(positions.shape[:-2] + (len(self.pairs), 3))
            for k, p in enumerate(pair):                  # few edges: one vectorised add each
                out[..., p, :] += vec[..., k, :]
            return unit(out)

        return (mean(target_positions, self.edge_target, self.target_joints, None),
                mean(source_positions, self.edge_source, self.source_joints, self.rotation))


def unit(v: np.ndarray) -> np.ndarray:
    """Unit vectors along the last axis; zero vectors stay zero."""
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.where(norm > 1e-300, v / np.where(norm > 1e-300, norm, 1.0), 0.0)


def check_pairs(target: Model, source: Model, pairs) -> np.ndarray:
    """``pairs`` as a (P, 2) int64 array, checked: ValueError when it is empty, not
    pairs, out of range, names a hidden joint, or pairs a target joint twice."""
    array = np.asarray(list(pairs), dtype=np.int64)
    if array.size == 0:
        raise ValueError("retarget: no joint pairs (the bone map is empty)")
    if array.ndim != 2 or array.shape[1] != 2:
        raise ValueError(f"retarget: pairs must be (target joint, source joint) tuples, got shape {array.shape}")
    for column, model, side in ((0, target, "target"), (1, source, "source")):
        joints = array[:, column]
        count = model.skeleton.count
        bad = joints[(joints < 0) | (joints >= count)]
        if len(bad):
            raise ValueError(f"retarget: {side} joint {int(bad[0])} out of range (the {side} has {count} joints)")
        hidden = joints[model.skeleton.hidden[joints]]
        if len(hidden):
            raise ValueError(f"retarget: {side} joint {int(hidden[0])} "
                             f"'{model.skeleton.names[int(hidden[0])]}' is a hidden helper")
    unique, counts = np.unique(array[:, 0], return_counts=True)
    if np.any(counts > 1):
        twice = int(unique[counts > 1][0])
        raise ValueError(f"retarget: target joint {twice} '{target.skeleton.names[twice]}' is paired twice")
    return array


def _is_ancestor(parents: np.ndarray, ancestor: int, joint: int) -> bool:
    """Whether ``ancestor`` is a strict ancestor of ``joint``."""
    j = int(parents[joint])
    while j >= 0:
        if j == ancestor:
            return True
        j = int(parents[j])
    return False


def body_up(positions: np.ndarray, parents: np.ndarray, joints, root: int) -> np.ndarray | None:
    """A rig's up (unit world vector) from the rest ``positions (J, 3)`` of its mapped
    ``joints`` below ``root``.

    The mapped joints are grouped by the child of ``root`` they hang from.
    With one biggest group (the spine, arms and head of a humanoid): from the
    centroid of the other groups (the legs; ``root`` itself when there are
    none) towards the biggest's.  When the biggest is tied (two legs only):
    from the centroid of all of them towards ``root``.  Snapped to the nearest
    axis within ``SNAP_UP_DEGREES``; None when nothing tells (no joint below
    ``root``, or they balance out).
    """
    groups: dict[int, list[int]] = {}
    for j in np.unique(np.asarray(joints, np.int64)):
        if j == root:
            continue
        k = int(j)
        while parents[k] >= 0 and parents[k] != root:
            k = int(parents[k])
        if parents[k] == root:
            groups.setdefault(k, []).append(int(j))
    if not groups:
        return None
    members = sorted(groups.values(), key=len, reverse=True)
    if len(members) > 1 and len(members[0]) == len(members[1]):
        every = [j for group in members for j in group]
        up = positions[root] - positions[every].mean(axis=0)
    else:
        others = [j for group in members[1:] for j in group]
        below = positions[others].mean(axis=0) if others else positions[root]
        up = positions[members[0]].mean(axis=0) - below
    length = float(np.linalg.norm(up))
    if not np.isfinite(length) or length <= 1e-12 * max(float(np.ptp(positions)), 1e-300):
        return None
    return _snap_axis(up / length, SNAP_UP_DEGREES)


def _rig_up(positions: np.ndarray, skeleton: Skeleton, joints, root: int) -> np.ndarray:
    """:func:`body_up` of the mapped ``joints``; when they do not tell, of every visible
    joint; when those do not either, ``WORLD_UP``."""
    up = body_up(positions, skeleton.parents, joints, root)
    if up is None:
        up = body_up(positions, skeleton.parents, skeleton.visible_indices(), root)
    return WORLD_UP.copy() if up is None else up


def leg_length(positions: np.ndarray, joints, root: int, up: np.ndarray,
               parents: np.ndarray | None = None) -> float:
    """The leg's rest length (model units): with ``parents``, the summed
    lengths of the bones on the path from the lowest of ``joints`` (along
    unit ``up``, in ``positions (J, 3)``) up to ``root`` (0 when it does not
    hang from ``root``); without, the rest height of ``root`` above that
    lowest joint (0 when none is below it)."""
    joints = np.asarray(joints, np.int64)
    if not len(joints):
        return 0.0
    heights = positions[joints] @ up
    low = int(joints[np.argmin(heights)])
    if parents is None:
        return max(float(positions[root] @ up - heights.min()), 0.0)
    total, joint = 0.0, low
    while joint != root:
        parent = int(parents[joint])
        if parent < 0:
            return 0.0
        total += float(np.linalg.norm(positions[joint] - positions[parent]))
        joint = parent
    return total


def _rig_size(positions: np.ndarray) -> float:
    return float(np.linalg.norm(np.ptp(positions, axis=0))) if len(positions) else 0.0


def _travel(source: Model, clip: int | None, joints: np.ndarray) -> np.ndarray:
    """Per joint of ``joints``: the largest distance (model units) of its world position
    from its first key time's over the clip's key times (zeros without a clip)."""
    if clip is None or not len(joints):
        return np.zeros(len(joints))
    wt, _, _ = clip_world(source, clip, key_times(source.clips[clip]))
    moved = wt[:, joints] - wt[:1, joints]
    return np.linalg.norm(moved, axis=-1).max(axis=0)


def align_rigs(target: Model, source: Model, pairs, source_clip: int | None = None) -> Alignment:
    """The rests' :class:`Alignment` of ``pairs`` ((target joint, source joint)
    indices); ``source_clip`` only breaks ties between root candidates (the
    one whose source joint travels farthest).  ValueError as :func:`check_pairs`."""
    pairs = check_pairs(target, source, pairs)
    count = len(pairs)
    t_skel, s_skel = target.skeleton, source.skeleton
    t_rest, s_rest = rest_world(t_skel), rest_world(s_skel)
    pt, ps = t_rest[0], s_rest[0]
    tj, sj = pairs[:, 0], pairs[:, 1]
    eps_t, eps_s = ZERO_BONE * _rig_size(pt[tj]), ZERO_BONE * _rig_size(ps[sj])

    # nearest mapped strict ancestor (a pair index) of every target joint
    mapped = np.full(t_skel.count, -1, np.int64)
    mapped[tj] = np.arange(count)
    above = np.full(t_skel.count, -1, np.int64)
    for j, p in enumerate(t_skel.parents):
        if p >= 0:
            above[j] = mapped[p] if mapped[p] >= 0 else above[p]
    children: list[list[int]] = [[] for _ in range(count)]
    for q in range(count):
        a = int(above[tj[q]])
        if a >= 0 and _is_ancestor(s_skel.parents, int(sj[a]), int(sj[q])):
            children[a].append(q)

    def far_ends(p: int, q: int, direct: bool, out: list) -> None:
        vt, vs = pt[tj[q]] - pt[tj[p]], ps[sj[q]] - ps[sj[p]]
        if np.linalg.norm(vt) > eps_t and np.linalg.norm(vs) > eps_s:
            out.append((int(tj[q]), int(sj[q]), direct))
        else:
            for r in children[q]:
                far_ends(p, r, False, out)

    ends: list = []
    for p in range(count):
        for q in children[p]:
            found: list = []
            far_ends(p, q, True, found)
            ends += [(p,) + end for end in found]
    edge_pair = np.array([e[0] for e in ends], np.int64)
    edge_target = np.array([e[1] for e in ends], np.int64)
    edge_source = np.array([e[2] for e in ends], np.int64)
    edge_direct = np.array([e[3] for e in ends], bool)
    t_edges = unit(pt[edge_target] - pt[tj[edge_pair]]) if len(edge_pair) else np.zeros((0, 3))
    s_edges = unit(ps[edge_source] - ps[sj[edge_pair]]) if len(edge_pair) else np.zeros((0, 3))

    # the root pair: no mapped ancestor, least depth, farthest source travel, first
    depth = topology.depths(t_skel.parents)
    candidates = np.flatnonzero(above[tj] < 0)
    candidates = candidates[depth[tj[candidates]] == depth[tj[candidates]].min()]
    travel = _travel(source, source_clip, sj[candidates]) if len(candidates) > 1 else np.zeros(1)
    root = int(candidates[np.lexsort((candidates, -np.round(travel, 9)))[0]])

    # G: Wahba over the edges, then the ups matched, then snapped to an axis permutation
    g = _wahba(t_edges, s_edges)
    fitted = g is not None
    g = vqs.IDENTITY_QUAT.copy() if g is None else g
    s_up = _rig_up(ps, s_skel, sj, int(sj[root]))
    t_up = _rig_up(pt, t_skel, tj, int(tj[root]))
    mapped_up = vqs.quat_rotate(g, s_up)
    if not fitted or float(mapped_up @ t_up) >= np.cos(np.radians(ALIGN_UP_DEGREES)):
        g = vqs.quat_normalize(vqs.quat_multiply(quat_between(mapped_up, t_up), g))
    else:
        t_up = mapped_up / np.linalg.norm(mapped_up)
    if _is_axis(s_up) and _is_axis(t_up):
        keep = _AXIS_ROTATIONS[np.abs(_AXIS_ROTATIONS @ s_up - t_up).max(axis=1) < 1e-9]
        options = vqs.quat_from_matrix3(keep)
        angles = quat_angle_degrees(options, g)
        if len(angles) and angles.min() <= SNAP_FRAME_DEGREES:
            g = options[int(np.argmin(angles))]
    g = vqs.quat_normalize(g)

    # A_b per pair, parent-first (target joint order): swing of the mean direction, then twist
    align = np.tile(vqs.IDENTITY_QUAT, (count, 1))
    has_direction = np.zeros(count, bool)
    mapped_s_edges = vqs.quat_rotate(g, s_edges) if len(s_edges) else s_edges
    for p in np.argsort(tj, kind="stable"):
        rows = np.flatnonzero(edge_pair == p)
        if edge_direct[rows].any():
            rows = rows[edge_direct[rows]]
        inherited = align[above[tj[p]]] if above[tj[p]] >= 0 else vqs.IDENTITY_QUAT
        if not len(rows):
            align[p] = inherited
            continue
        a = _bone_alignment(t_edges[rows], mapped_s_edges[rows])
        if a is None:
            align[p] = inherited
            continue
        align[p] = a
        has_direction[p] = bool(edge_direct[rows].any())
    follows = has_direction & (np.bincount(edge_pair[edge_direct], minlength=count) == 1)

    # leg lengths and their ratio
    t_leg = leg_length(pt, tj, int(tj[root]), t_up, t_skel.parents)
    s_leg = leg_length(ps, sj, int(sj[root]), s_up, s_skel.parents)
    if t_leg > 1e-9 * max(_rig_size(pt[tj]), 1e-300) and s_leg > 1e-9 * max(_rig_size(ps[sj]), 1e-300):
        scale = t_leg / s_leg
    else:
        t_sum = float(np.linalg.norm(pt[edge_target] - pt[tj[edge_pair]], axis=-1).sum()) if len(edge_pair) else 0.0
        s_sum = float(np.linalg.norm(ps[edge_source] - ps[sj[edge_pair]], axis=-1).sum()) if len(edge_pair) else 0.0
        scale = t_sum / s_sum if t_sum > 0 and s_sum > 0 else 1.0
    return Alignment(pairs, g, s_up, t_up, align, edge_pair, edge_target, edge_source, edge_direct,
                     has_direction, follows, root, s_leg, t_leg, float(scale), s_rest, t_rest)


def _bone_alignment(t_edges: np.ndarray, s_edges: np.ndarray) -> np.ndarray | None:
    """A_b of one bone from its edges' unit vectors (target rest, source rest in the
    target's world): Wahba's rotation of the edges when they are two or more and
    not parallel, else the swing of the mean direction; None when nothing fixes one."""
    fitted = _wahba(s_edges, t_edges)
    if fitted is not None:
        return fitted
    d_t, d_s = t_edges.mean(axis=0), s_edges.mean(axis=0)
    if np.linalg.norm(d_t) < 1e-9 or np.linalg.norm(d_s) < 1e-9:
        return None
    return quat_between(d_t, d_s)


# --- poses and clips -----------------------------------------------------------------------

@dataclass
class RetargetPose:
    """The target posed by a retarget at ``seconds (n,)``: ``local_rotation`` (n, J, 4)
    and ``world_rotation`` (n, J, 4) for every target joint (w, x, y, z);
    ``root_joint`` and its local translation ``root_translation`` (n, 3) (target
    model units, in its parent's space) and world position ``root_position`` (n, 3)."""

    seconds: np.ndarray
    local_rotation: np.ndarray
    world_rotation: np.ndarray
    root_joint: int
    root_translation: np.ndarray
    root_position: np.ndarray
    alignment: Alignment


def retarget_pose(target: Model, source: Model, source_clip: int, pairs, seconds,
                  in_place: bool = False, ground: str = "rest",
                  alignment: Alignment | None = None) -> RetargetPose:
    """The target's pose copied from ``source`` playing ``source_clip`` at
    ``seconds (n,)`` (the viewer's sampling: end keys held outside the
    clip), vectorised over the times; the method is the module docstring's.
    ``alignment`` (from :func:`align_rigs` of the same arguments) skips
    recomputing the rests' part."""
    if not 0 <= int(source_clip) < len(source.clips):
        raise ValueError(f"retarget: the source has no clip {source_clip} (it has {len(source.clips)})")
    if ground not in GROUNDS:
        raise ValueError(f"retarget: ground must be one of {GROUNDS}, got {ground!r}")
    al = alignment if alignment is not None else align_rigs(target, source, pairs, source_clip)
    seconds = np.atleast_1d(np.asarray(seconds, np.float64))
    n = len(seconds)
    skel = target.skeleton
    s_t, s_q, _ = clip_world(source, source_clip, seconds)
    tj, sj = al.target_joints, al.source_joints
    g, g_inv = al.rotation, vqs.quat_conjugate(al.rotation)

    # G * dW_s(t) * G^-1 * A_b * W_t_rest = G * W_s(t) * (W_s_rest^-1 * G^-1 * A_b * W_t_rest)
    after = vqs.quat_multiply(vqs.quat_conjugate(al.source_rest[1][sj]),
                              vqs.quat_multiply(g_inv, vqs.quat_multiply(al.bone_align, al.target_rest[1][tj])))
    mapped_world = vqs.quat_multiply(g, vqs.quat_multiply(s_q[:, sj], after))   # (n, P, 4)
    if al.follows.any():
        # C_b: the swing from where the bone points after its rotation change to where
        # the source bone points: identity for rigid source chains, the bend of unmapped
        # source joints between a bone and its mapped child otherwise (CMU's Neck1)
        f = np.flatnonzero(al.follows)
        _, now = al.directions(None, s_t)                                    # (n, P, 3)
        _, rest = al.directions(None, al.source_rest[0])                     # (P, 3), through G
        change = vqs.quat_multiply(s_q[:, sj[f]], vqs.quat_conjugate(al.source_rest[1][sj[f]]))
        predicted = vqs.quat_rotate(g, vqs.quat_rotate(change, vqs.quat_rotate(g_inv, rest[f])))
        mapped_world[:, f] = vqs.quat_multiply(quat_between_many(predicted, now[:, f]), mapped_world[:, f])
    mapped_world = vqs.quat_normalize(mapped_world)

    pair_of = np.full(skel.count, -1, np.int64)
    pair_of[tj] = np.arange(len(tj))
    _, base_q, _, _ = vqs.from_matrix(skel.root_base)
    world = np.empty((n, skel.count, 4))
    local = np.empty((n, skel.count, 4))
    for j, parent in enumerate(skel.parents):
        above = np.broadcast_to(base_q[j], (n, 4)) if parent < 0 else world[:, parent]
        p = pair_of[j]
        if p >= 0:
            world[:, j] = mapped_world[:, p]
            local[:, j] = vqs.quat_normalize(vqs.quat_multiply(vqs.quat_conjugate(above), world[:, j]))
        else:
            local[:, j] = skel.rest_rotation[j]
            world[:, j] = vqs.quat_multiply(above, local[:, j])

    # the root's translation
    root = al.root
    root_t, root_s = int(tj[root]), int(sj[root])
    moved = s_t[:, root_s] - al.source_rest[0][root_s]
    if in_place:
        moved = (moved @ al.source_up)[:, None] * al.source_up
    position = al.target_rest[0][root_t] + al.scale * vqs.quat_rotate(g, moved)
    if ground == "clip":
        # target height = target floor + k * (source height - source clip floor); the
        # rest formula gives target rest height + k * (source height - source rest height)
        times = key_times(source.clips[source_clip])
        floor_t = s_t if np.array_equal(times, seconds) else clip_world(source, source_clip, times)[0]
        s_floor = float((floor_t[:, sj] @ al.source_up).min())
        t_floor = float((al.target_rest[0][tj] @ al.target_up).min())
        offset = (t_floor - float(al.target_rest[0][root_t] @ al.target_up)
                  + al.scale * (float(al.source_rest[0][root_s] @ al.source_up) - s_floor))
        position = position + offset * al.target_up
    parent = int(skel.parents[root_t])
    if parent < 0:
        bt, bq, bs, _ = vqs.from_matrix(skel.root_base[root_t])
        frame = (bt, bq, bs)
    else:
        frame = tuple(a[parent] for a in al.target_rest)
    # the root's parent chain is unmapped (the root has no mapped ancestor): it holds its rest
    translation = vqs.apply(vqs.inverse(frame), position)
    return RetargetPose(seconds, local, world, root_t, translation, position, al)


def default_name(source: Model, source_clip: int) -> str:
    """``"<source clip name> (<source file stem>)"``; the clip's name alone when the
    source has no file name."""
    stem = os.path.splitext(os.path.basename(source.source or ""))[0]
    name = source.clips[source_clip].name or f"clip {source_clip}"
    return f"{name} ({stem})" if stem else name


def retarget_clip(target: Model, source: Model, source_clip: int, pairs,
                  name: str | None = None, in_place: bool = False, ground: str = "rest",
                  alignment: Alignment | None = None) -> Clip:
    """A new Clip for the TARGET's skeleton: ``source``'s clip ``source_clip`` retargeted
    through ``pairs`` ((target joint, source joint) indices of visible joints).

    Keys at exactly the source clip's key times (:func:`key_times`), its
    duration (seconds) and ticks per second; a rotation track (w, x, y, z)
    for every mapped target joint, a translation track (target model units,
    parent space) for the root; unmapped joints have no track (they keep
    their rest).  ``name`` defaults to :func:`default_name`.  ``in_place``
    keeps the root over its rest position (no horizontal travel);
    ``ground`` "rest" (default: heights relative to the rests) or "clip"
    (relative to the floors); see the module docstring for the method.
    ValueError: empty or invalid pairs, no such source clip, unknown ground.
    """
    if not 0 <= int(source_clip) < len(source.clips):
        raise ValueError(f"retarget: the source has no clip {source_clip} (it has {len(source.clips)})")
    clip = source.clips[source_clip]
    times = key_times(clip)
    posed = retarget_pose(target, source, source_clip, pairs, times, in_place, ground, alignment)
    joints = np.sort(posed.alignment.target_joints).astype(np.int32)
    count = len(times)
    rotations = vqs.hemisphere_continuous(posed.local_rotation[:, joints], axis=0)          # (K, P, 4)
    rotation = TrackSet(joints, np.arange(len(joints) + 1, dtype=np.int64) * count,
                        np.tile(times, len(joints)), rotations.transpose(1, 0, 2).reshape(-1, 4))
    translation = TrackSet(np.array([posed.root_joint], np.int32), np.array([0, count], np.int64),
                           times.copy(), posed.root_translation.copy())
    return Clip(name=name if name is not None else default_name(source, source_clip),
                duration=float(clip.duration), ticks_per_second=clip.ticks_per_second,
                ticks_per_second_defaulted=clip.ticks_per_second_defaulted,
                translation=translation, rotation=rotation, scale=TrackSet.empty(1))
