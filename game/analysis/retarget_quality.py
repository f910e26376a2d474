"""How good a retarget is (:mod:`game.anim.retarget`): bone directions, round trips,
foot skate, timing.

Units: times **seconds**, lengths the models' own **model units**, angles
**degrees**, speeds model units per second; quaternions w, x, y, z.  Poses
come from :func:`game.anim.posing.pose_at` (the viewer's own sampling and
propagation), world rotations are the polar rotations of its world matrices.
Every function takes clip indices of the models it is given; ``len(clips)``
is the rest pose.  ``seconds`` defaults to the clip's key times
(:func:`game.anim.retarget.key_times`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from game.anim import posing, retarget
from game.anim.clip_library import ClipLibrary
from game.core import vqs
from game.core.model import Clip, Model

CONTACT_FRACTION = 0.02     # a foot is in contact within this fraction of the leg length of its lowest
FLOOR_PERCENTILE = 5.0      # a foot's "lowest height": this percentile of its heights (robust to outliers)


def _times(model: Model, clip: int, seconds) -> np.ndarray:
    if seconds is not None:
        return np.atleast_1d(np.asarray(seconds, np.float64))
    if clip >= len(model.clips):
        return np.zeros(1)
    return retarget.key_times(model.clips[clip])


def world_pose(model: Model, clip: int, seconds):
    """``(positions (n, J, 3), rotations (n, J, 4))`` of ``model`` at ``seconds`` of
    ``clip`` as the viewer poses it (world matrices' translations and polar rotations)."""
    world = posing.pose_at(model, clip, np.atleast_1d(np.asarray(seconds, np.float64))).world
    _, q, _, _ = vqs.from_matrix(world)
    return world[..., :3, 3].copy(), q


def _directions(target, target_clip, source, source_clip, pairs, seconds, alignment):
    al = alignment if alignment is not None else retarget.align_rigs(
        target, source, pairs, source_clip if source_clip < len(source.clips) else None)
    times = _times(source, source_clip, seconds)
    t_pos, _ = world_pose(target, target_clip, times)
    s_pos, _ = world_pose(source, source_clip, times)
    return al, t_pos, s_pos


def _angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    dot = np.clip(np.einsum("...i,...i->...", a, b), -1.0, 1.0)
    return np.degrees(np.arccos(dot))


def bone_direction_errors(target: Model, target_clip: int, source: Model, source_clip: int, pairs,
                          seconds=None, alignment: retarget.Alignment | None = None) -> np.ndarray:
    """(T, P) degrees: per time and pair, the angle between the target bone's world
    direction and the source's mapped through G (both the mean of the unit
    vectors to the bone's mapped children, as the retarget aligns them:
    :class:`game.anim.retarget.Alignment`).  NaN for pairs without a mapped
    child.  ``target`` plays ``target_clip`` (e.g. the retargeted clip), the
    source ``source_clip``, at the same ``seconds`` (default: the source
    clip's key times)."""
    al, t_pos, s_pos = _directions(target, target_clip, source, source_clip, pairs, seconds, alignment)
    t_dir, s_dir = al.directions(t_pos, s_pos)
    errors = _angle(t_dir, s_dir)
    errors[:, ~al.has_direction] = np.nan
    return errors


def rest_direction_mismatch(alignment: retarget.Alignment) -> np.ndarray:
    """(P,) degrees: per pair, the angle left in the rests after the alignment between
    the target bone's direction turned by its A_b and the source's mapped
    through G (NaN without a direction).  Zero for bones with one mapped
    child; for bones with several (hips, chest, hands) how differently the two
    rigs lay their children out -- what :func:`bone_direction_errors` shows
    for them at every frame as well."""
    t_dir, s_dir = alignment.directions(alignment.target_rest[0], alignment.source_rest[0])
    out = _angle(vqs.quat_rotate(alignment.bone_align, t_dir), s_dir)
    out[~alignment.has_direction] = np.nan
    return out


def edge_direction_errors(target: Model, target_clip: int, source: Model, source_clip: int, pairs,
                          seconds=None, alignment: retarget.Alignment | None = None) -> np.ndarray:
    """(T, E) degrees per bone edge (``alignment.edge_pair[e]``'s joint to its mapped
    child ``edge_target[e]`` / ``edge_source[e]``): the angle between the
    target edge's world direction and the source's mapped through G.  For a
    bone with one mapped child this is :func:`bone_direction_errors`; with
    several it tells how well each child follows.  NaN for the edges that skip a
    zero-length bone (``edge_direct`` False: they only set the rests' alignment)."""
    al, t_pos, s_pos = _directions(target, target_clip, source, source_clip, pairs, seconds, alignment)
    tj, sj = al.target_joints[al.edge_pair], al.source_joints[al.edge_pair]
    t_vec = t_pos[:, al.edge_target] - t_pos[:, tj]
    s_vec = vqs.quat_rotate(al.rotation, s_pos[:, al.edge_source] - s_pos[:, sj])
    errors = _angle(retarget.unit(t_vec), retarget.unit(s_vec))
    errors[:, ~al.edge_direct] = np.nan
    return errors


def rotation_round_trip_error(original: Model, original_clip: int, round_trip: Model, round_trip_clip: int,
                              joints=None, seconds=None, space: str = "world") -> np.ndarray:
    """(T, J') degrees between ``original``'s joint rotations playing ``original_clip``
    and ``round_trip``'s (the same skeleton, e.g. A -> B -> A appended to A)
    playing ``round_trip_clip``, at ``seconds`` (default: the original clip's
    key times), for ``joints`` (default: every visible joint).  ``space``
    "world" compares world rotations, "local" the local (parent-space) ones
    the clips sample.  0 to 180; q and -q are the same rotation."""
    if space not in ("world", "local"):
        raise ValueError(f"space must be 'world' or 'local', got {space!r}")
    times = _times(original, original_clip, seconds)
    joints = original.skeleton.visible_indices() if joints is None else np.asarray(joints, np.int64)
    if space == "world":
        _, a = world_pose(original, original_clip, times)
        _, b = world_pose(round_trip, round_trip_clip, times)
    else:
        a = ClipLibrary.for_model(original).sample(original_clip, times)[1]
        b = ClipLibrary.for_model(round_trip).sample(round_trip_clip, times)[1]
    return retarget.quat_angle_degrees(a[:, joints], b[:, joints])


def model_up(model: Model) -> np.ndarray:
    """A model's up (unit world vector) from its rest: :func:`game.anim.retarget.body_up`
    of every visible joint below the root with the most visible descendants
    (+Y, the viewer's up, when they do not tell)."""
    skel = model.skeleton
    positions = retarget.rest_world(skel)[0]
    visible = skel.visible_indices()
    below = np.zeros(skel.count, np.int64)
    for j in range(skel.count - 1, -1, -1):
        if skel.parents[j] >= 0:
            below[skel.parents[j]] += below[j] + (0 if skel.hidden[j] else 1)
    roots = [int(j) for j in visible if skel.visible_parent(int(j)) < 0]
    root = max(roots, key=lambda j: (below[j], -j)) if roots else 0
    up = retarget.body_up(positions, skel.parents, visible, root)
    return retarget.WORLD_UP.copy() if up is None else up


def leg_length(model: Model, foot_joints, up: np.ndarray | None = None) -> float:
    """Rest height (model units, along ``up``: default :func:`model_up`) of the feet's
    nearest common ancestor (the hips or pelvis; for one foot its skeleton root)
    above the lowest foot; 0 when no foot is below it."""
    skel = model.skeleton
    feet = [int(f) for f in foot_joints]
    up = model_up(model) if up is None else np.asarray(up, np.float64)
    chains = []
    for f in feet:
        chain, j = [], f
        while j >= 0:
            chain.append(j)
            j = int(skel.parents[j])
        chains.append(chain)
    common = [j for j in chains[0] if all(j in c for c in chains[1:])]
    top = common[0] if len(feet) > 1 and common else chains[0][-1]
    positions = retarget.rest_world(skel)[0]
    return retarget.leg_length(positions, feet, top, up)


@dataclass
class FootSkate:
    """Per foot: the mean horizontal speed (model units / s) over its contact
    intervals and how many intervals were in contact; ``mean`` over the feet
    with contact; ``threshold`` the contact height band (model units)."""

    speeds: np.ndarray
    contacts: np.ndarray
    mean: float
    threshold: float
    leg: float


def foot_skate_details(model: Model, clip: int, foot_joints, seconds=None, up=None,
                       leg: float | None = None, fraction: float = CONTACT_FRACTION,
                       floor_percentile: float = FLOOR_PERCENTILE) -> FootSkate:
    """Foot skate as in the motion-generation literature (the horizontal speed of
    feet that should be planted), exactly: a foot's height is its world
    position along ``up`` (default :func:`model_up`); its *lowest height* is
    the ``floor_percentile`` (5th; 0: the minimum) percentile of its heights
    over the samples (so a few outlier frames, such as a mocap's first frame,
    do not set it); it is in contact on the interval between consecutive
    samples ``i, i+1`` when its height at both ends is at most its lowest +
    ``fraction`` (2%) of the leg length (:func:`leg_length` unless given); its
    skate is the mean over those intervals of the horizontal distance
    travelled (across ``up``) / the interval's seconds.  The result averages
    the feet that have contact (0 when none has; fewer than two samples: 0)."""
    times = _times(model, clip, seconds)
    feet = np.asarray(list(foot_joints), np.int64)
    up = model_up(model) if up is None else np.asarray(up, np.float64) / np.linalg.norm(up)
    leg = leg_length(model, feet, up) if leg is None else float(leg)
    threshold = fraction * leg
    speeds, contacts = np.zeros(len(feet)), np.zeros(len(feet), np.int64)
    if len(times) >= 2 and len(feet):
        positions, _ = world_pose(model, clip, times)
        p = positions[:, feet]                                        # (n, F, 3)
        height = p @ up
        flat = p - height[..., None] * up
        low = height <= np.percentile(height, floor_percentile, axis=0) + threshold
        contact = low[1:] & low[:-1]
        dt = np.diff(times)[:, None]
        speed = np.linalg.norm(np.diff(flat, axis=0), axis=-1) / np.where(dt > 0, dt, np.inf)
        contacts = contact.sum(axis=0)
        speeds = np.where(contacts > 0, (speed * contact).sum(axis=0) / np.maximum(contacts, 1), 0.0)
    with_contact = contacts > 0
    mean = float(speeds[with_contact].mean()) if with_contact.any() else 0.0
    return FootSkate(speeds, contacts, mean, threshold, leg)


def foot_skate(model: Model, clip: int, foot_joints, seconds=None, up=None,
               leg: float | None = None, fraction: float = CONTACT_FRACTION,
               floor_percentile: float = FLOOR_PERCENTILE) -> float:
    """The mean horizontal foot speed in contact (model units / s), averaged over the
    feet: :func:`foot_skate_details`'s ``mean``."""
    return foot_skate_details(model, clip, foot_joints, seconds, up, leg, fraction, floor_percentile).mean


@dataclass
class FrameAlignment:
    """Timing of a result clip against its source: key counts (the union of each
    clip's key times), the largest key time difference (seconds; inf when the
    counts differ) and the durations' difference (seconds)."""

    source_keys: int
    result_keys: int
    max_time_difference: float
    duration_difference: float

    @property
    def exact(self) -> bool:
        return (self.source_keys == self.result_keys and self.max_time_difference == 0.0
                and self.duration_difference == 0.0)


def frame_alignment(source_clip: Clip, result_clip: Clip) -> FrameAlignment:
    """Whether ``result_clip`` has exactly ``source_clip``'s key times and duration."""
    a, b = retarget.key_times(source_clip), retarget.key_times(result_clip)
    gap = float(np.abs(a - b).max()) if len(a) == len(b) else float("inf")
    return FrameAlignment(len(a), len(b), gap, abs(float(result_clip.duration) - float(source_clip.duration)))
