"""Retargeting (game/anim/retarget.py) and its measures (game/analysis/retarget_quality.py).

The motion is CMU's 01_01.bvh (assets/models); the characters are a rig
derived from its skeleton (tests/retarget_rigs.py: A-pose, random bone
rolls and local axes, arms 0.8 and legs 1.2, x100 units, Z-up) and the
assimp test model X/BCN_Epileptic.X (a 3ds Max Biped, hand-written pairs).
"""
import os

import numpy as np
import pytest

from game.analysis import retarget_quality as quality
from game.anim import posing
from game.anim import retarget as rt
from game.anim.clip_library import ClipLibrary
from game.core import vqs
from game.core.model import Model
from game.io.load import load_model

import builders
import retarget_rigs as rigs
from model_files import model_path

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BVH = os.path.join(ROOT, "assets", "models", "01_01.bvh")


@pytest.fixture(scope="module")
def bvh() -> Model:
    model = load_model(BVH)
    model.source = BVH
    return model


@pytest.fixture(scope="module")
def rig(bvh) -> Model:
    return rigs.derived_rig(bvh)


@pytest.fixture(scope="module")
def onto_rig(bvh, rig):
    """(pairs, the rig with the retargeted clip appended as clip 0)."""
    pairs = rigs.same_name_pairs(rig, bvh)
    return pairs, rt.with_clip(rig, rt.retarget_clip(rig, bvh, 0, pairs))


def world(model, clip, seconds):
    return quality.world_pose(model, clip, seconds)


# --- (1) directions, (2) the round trip, (3) timing, (4) the hips ------------------------------

def test_every_mapped_bone_follows_the_source_direction_on_a_different_rig(bvh, onto_rig):
    pairs, result = onto_rig
    errors = quality.bone_direction_errors(result, 0, bvh, 0, pairs)
    assert errors.shape == (len(rt.key_times(bvh.clips[0])), len(pairs))
    measured = ~np.isnan(errors[0])
    assert measured.sum() >= 25                      # every bone with a mapped child of length > 0
    assert np.nanmax(errors) < 2.0
    edges = quality.edge_direction_errors(result, 0, bvh, 0, pairs)
    assert np.nanmax(edges) < 2.0                    # each child of the hips, chest and hands too


def test_the_rig_really_differs_from_the_source(bvh, rig):
    """A-pose arms, legs apart, other rolls, proportions and units, Z-up."""
    src, dst = rigs.rest_positions(bvh), rigs.rest_positions(rig)
    names = bvh.skeleton.names
    arm = dst[names.index("LeftForeArm")] - dst[names.index("LeftArm")]
    assert np.degrees(np.arcsin(-arm[2] / np.linalg.norm(arm))) == pytest.approx(45.0, abs=0.5)
    length = lambda p, a, b: np.linalg.norm(p[names.index(a)] - p[names.index(b)])  # noqa: E731
    assert length(dst, "LeftForeArm", "LeftArm") / length(src, "LeftForeArm", "LeftArm") == pytest.approx(80.0)
    assert length(dst, "LeftLeg", "LeftUpLeg") / length(src, "LeftLeg", "LeftUpLeg") == pytest.approx(120.0)
    angles = rt.quat_angle_degrees(rig.skeleton.rest_rotation, bvh.skeleton.rest_rotation)
    assert np.median(angles) > 30.0                  # 01_01's rest rotations are all identity


def test_round_trip_gives_back_the_joint_rotations(bvh, onto_rig):
    pairs, result = onto_rig
    back = rt.retarget_clip(bvh, result, 0, [(s, t) for t, s in pairs])
    again = rt.with_clip(bvh, back)
    for space in ("world", "local"):
        errors = quality.rotation_round_trip_error(bvh, 0, again, 1, space=space)
        assert errors.max() < 1.0, space
    times = rt.key_times(bvh.clips[0])
    assert np.allclose(world(again, 1, times)[0][:, 0], world(bvh, 0, times)[0][:, 0], atol=1e-6)


def test_keys_are_exactly_the_source_frames(bvh, onto_rig):
    _, result = onto_rig
    source, clip = bvh.clips[0], result.clips[0]
    times = rt.key_times(source)
    assert len(times) == 2752
    assert clip.duration == source.duration and clip.ticks_per_second == source.ticks_per_second
    for tracks in (clip.rotation, clip.translation):
        for k in range(len(tracks.joints)):
            assert np.array_equal(tracks.times[tracks.offsets[k]:tracks.offsets[k + 1]], times)
    assert quality.frame_alignment(source, clip).exact
    assert len(clip.rotation.joints) == bvh.skeleton.count        # every joint of the rig is mapped
    assert list(clip.translation.joints) == [0] and len(clip.scale.joints) == 0
    assert clip.name == "Motion (01_01)"


def leg_path(model, rest, up_axis):
    """The rest length of the bones from the lowest joint (along ``up_axis``) up to the root joint 0."""
    joint, total = int(np.argmin(rest[:, up_axis])), 0.0
    while joint != 0:
        parent = int(model.skeleton.parents[joint])
        total += float(np.linalg.norm(rest[joint] - rest[parent]))
        joint = parent
    return total


def test_hips_height_scales_by_the_leg_ratio_and_in_place_stays(bvh, rig, onto_rig):
    pairs, result = onto_rig
    times = rt.key_times(bvh.clips[0])
    src_rest, dst_rest = rigs.rest_positions(bvh), rigs.rest_positions(rig)
    ratio = leg_path(rig, dst_rest, 2) / leg_path(bvh, src_rest, 1)                         # Z-up / Y-up
    src_hips = world(bvh, 0, times)[0][:, 0]
    dst_hips = world(result, 0, times)[0][:, 0]
    assert np.allclose(dst_hips[:, 2], ratio * src_hips[:, 1], atol=1e-6 * ratio)
    # G maps the source's +Y up to +Z and its +Z facing to -Y (the rig's design turn)
    assert np.allclose(dst_hips[:, [0, 1]], ratio * np.stack([src_hips[:, 0], -src_hips[:, 2]], 1), atol=1e-4)
    assert np.ptp(dst_hips[:, 1]) > 50 * ratio      # it walks (the source ~67 units)
    still = rt.with_clip(rig, rt.retarget_clip(rig, bvh, 0, pairs, in_place=True))
    kept = world(still, 0, times)[0][:, 0]
    assert np.allclose(kept[:, [0, 1]], dst_rest[0, [0, 1]], atol=1e-6)
    assert np.allclose(kept[:, 2], dst_hips[:, 2])
    # the rotations do not depend on in_place
    assert np.allclose(still.clips[0].rotation.values, result.clips[0].rotation.values)


def test_ground_clip_puts_the_source_floor_on_the_target_floor(bvh, rig):
    pairs = rigs.same_name_pairs(rig, bvh)
    al = rt.align_rigs(rig, bvh, pairs, 0)
    clip = rt.retarget_clip(rig, bvh, 0, pairs, ground="clip", alignment=al)
    times = rt.key_times(bvh.clips[0])
    src = world(bvh, 0, times)[0]
    dst = world(rt.with_clip(rig, clip), 0, times)[0]
    floor_s = src[..., 1].min()
    floor_t = rigs.rest_positions(rig)[:, 2].min()
    assert np.allclose(dst[:, 0, 2] - floor_t, al.scale * (src[:, 0, 1] - floor_s), atol=1e-6 * al.scale)
    with pytest.raises(ValueError):
        rt.retarget_clip(rig, bvh, 0, pairs, ground="floor")


@pytest.mark.parametrize("z_up, yaw", [(False, 0.0), (False, 90.0), (True, 30.0), (False, -135.0)])
def test_world_alignment_finds_up_and_facing(bvh, z_up, yaw):
    rig = rigs.derived_rig(bvh, z_up=z_up, yaw=yaw, unit_scale=1.0)
    al = rt.align_rigs(rig, bvh, rigs.same_name_pairs(rig, bvh), 0)
    expected = rigs.up_rotation(z_up, yaw)
    # exact on the axes; a non-axis yaw is fitted (the A-pose and proportions barely move it)
    assert rt.quat_angle_degrees(al.rotation, expected) < (1e-6 if yaw % 90 == 0 else 0.05)
    if not z_up and yaw == 0.0:
        assert np.array_equal(np.abs(al.rotation), [1.0, 0, 0, 0])     # exactly the identity
    assert np.allclose(al.target_up, [0, 0, 1] if z_up else [0, 1, 0])


# --- (5) onto a real character -------------------------------------------------------------

@pytest.fixture(scope="module")
def bcn():
    return load_model(model_path("X/BCN_Epileptic.X"))


def test_onto_bcn_epileptic_bones_follow_the_source(bvh, bcn):
    pairs = rigs.index_pairs(bcn, bvh, rigs.BCN_PAIRS)
    al = rt.align_rigs(bcn, bvh, pairs, 0)
    assert np.array_equal(np.abs(al.rotation), [1.0, 0, 0, 0])     # both Y-up, facing +Z
    assert bcn.skeleton.names[al.target_joints[al.root]] == "B_Root_Pelvis_L"
    clip = rt.retarget_clip(bcn, bvh, 0, pairs, alignment=al)
    result = rt.with_clip(bcn, clip)
    errors = quality.bone_direction_errors(result, len(bcn.clips), bvh, 0, pairs, alignment=al)
    names = [bcn.skeleton.names[t] for t, _ in pairs]
    # bones whose mapped children are mapped on both sides (not through a zero-length BVH
    # bone) in corresponding directions: what the rests' alignment leaves is below 2 degrees
    corresponding = np.flatnonzero(quality.rest_direction_mismatch(al) < 2.0)
    assert {"B_Root_Pelvis_L", "B_Spine1", "B_Spine2", "B_Root_Neck_T", "B_Clavicle_Left", "B_UpperArm_Left",
            "B_ForeArm_Right", "B_Hip_Left", "B_Knee_Right", "B_Ankle_Left"} <= {names[p] for p in corresponding}
    assert np.all(np.isnan(errors[:, ~al.has_direction]))       # hands, toes, head: no mapped child
    assert errors[:, corresponding].max() < 2.0
    assert quality.frame_alignment(bvh.clips[0], clip).exact
    # the leg ratio: BCN's bones from its lowest toe up to the pelvis against 01_01's up to the hips
    assert al.scale == pytest.approx(al.target_leg / al.source_leg)
    assert 1.1 < al.target_leg < 1.25 and 19 < al.source_leg < 20.5


def test_a_hips_with_other_child_layout_is_fitted_and_turns_as_the_source(bvh):
    """Boxing_Toes.bvh's hips have level thigh offsets and the spine up (the mean
    child direction points up), 01_01's slope down (it points down): the hips take
    the best fit of all three children and then the source's rotation change."""
    box = load_model(os.path.join(ROOT, "assets", "models", "Boxing_Toes.bvh"))
    pairs = rigs.index_pairs(box, bvh, rigs.BOXING_PAIRS)
    al = rt.align_rigs(box, bvh, pairs, 0)
    hips = [t for t, _ in pairs].index(0)
    assert al.has_direction[hips] and not al.follows[hips]
    rows = np.flatnonzero(al.edge_pair == hips)
    t_rest = rt.unit(al.target_rest[0][al.edge_target[rows]] - al.target_rest[0][0])
    s_rest = rt.unit(al.source_rest[0][al.edge_source[rows]] - al.source_rest[0][0])
    left = np.degrees(np.arccos(np.clip(np.einsum("ei,ei->e", vqs.quat_rotate(al.bone_align[hips], t_rest),
                                                  vqs.quat_rotate(al.rotation, s_rest)), -1, 1)))
    assert left.max() < 60.0                      # the mean-direction swing would leave 135 degrees
    result = rt.with_clip(box, rt.retarget_clip(box, bvh, 0, pairs, alignment=al))
    times = rt.key_times(bvh.clips[0])[::50]
    _, t_rot = world(result, len(box.clips), times)
    _, s_rot = world(bvh, 0, times)
    change = vqs.quat_multiply(s_rot[:, 0], vqs.quat_conjugate(al.source_rest[1][0]))
    g = al.rotation
    expected = vqs.quat_multiply(vqs.quat_multiply(vqs.quat_multiply(g, change), vqs.quat_conjugate(g)),
                                 vqs.quat_multiply(al.bone_align[hips], al.target_rest[1][0]))
    assert rt.quat_angle_degrees(t_rot[:, 0], expected).max() < 1e-4
    errors = quality.bone_direction_errors(result, len(box.clips), bvh, 0, pairs, times, al)
    assert np.nanmax(errors[:, al.follows]) < 2.0  # every bone with one mapped child follows


# --- (6) edges ------------------------------------------------------------------------------

def test_bad_pairs_raise(bvh, rig):
    with pytest.raises(ValueError):
        rt.retarget_clip(rig, bvh, 0, [])
    with pytest.raises(ValueError):
        rt.retarget_clip(rig, bvh, 0, [(0, 0), (0, 1)])            # a target joint twice
    with pytest.raises(ValueError):
        rt.retarget_clip(rig, bvh, 0, [(0, 99)])                   # out of range
    with pytest.raises(ValueError):
        rt.retarget_clip(rig, bvh, 1, [(0, 0)])                    # no such clip
    with pytest.raises(ValueError):
        rt.retarget_clip(bvh, rig, 0, [(0, 0)])                    # the rig has no clip


def test_a_source_with_one_joint(rig):
    turn = [builders.axis_angle([0, 1, 0], a) for a in (0.0, 40.0, 90.0)]
    clip = builders.clip(2.0, translation={0: ([0.0, 1.0, 2.0], [[0, 5, 0], [1, 5, 0], [2, 6, 1]])},
                         rotation={0: ([0.0, 1.0, 2.0], turn)}, name="spin")
    source = builders.model(builders.skeleton([-1], [[0, 5, 0]], names=["Root"]), [clip], source="one.bvh")
    result = rt.with_clip(rig, rt.retarget_clip(rig, source, 0, [(0, 0)]))
    assert result.clips[0].name == "spin (one)"
    assert np.array_equal(rt.key_times(result.clips[0]), [0.0, 1.0, 2.0])
    pos, rot = world(result, 0, [0.0, 1.0, 2.0])
    rest_pos, rest_rot = world(rig, 0, [0.0])
    g = rigs.up_rotation(True, 0.0)          # the ups alone: +Y -> +Z, nothing else to align
    for k, q in enumerate(turn):
        expected = vqs.quat_multiply(vqs.quat_multiply(g, q), vqs.quat_multiply(vqs.quat_conjugate(g), rest_rot[0, 0]))
        assert rt.quat_angle_degrees(rot[k, 0], expected) < 1e-5
    # no leg: the ratio is 1; the hips move by G (displacement from the source rest)
    moved = vqs.quat_rotate(g, np.array([[0, 0, 0], [1, 0, 0], [2, 1, 1]], float))
    assert np.allclose(pos[:, 0], rest_pos[0, 0] + moved, atol=1e-9)
    # every other joint keeps its rest (relative to the hips)
    local = posing.pose_at(result, 0, [2.0]).world[0]
    rel = np.linalg.inv(local[0]) @ local
    rest = posing.pose_at(rig, 0, [0.0]).world[0]
    assert np.allclose(rel, np.linalg.inv(rest[0]) @ rest, atol=1e-6 * 100)


def test_unmapped_joints_keep_their_rest_and_a_bone_without_mapped_child_keeps_its_change(bvh, rig):
    names = rig.skeleton.names
    skipped = {"LeftHand", "LeftFingerBase", "LFingers", "EndSite_LFingers", "LThumb", "EndSite_LThumb",
               "Neck1"}
    pairs = [(t, s) for t, s in rigs.same_name_pairs(rig, bvh) if names[t] not in skipped]
    clip = rt.retarget_clip(rig, bvh, 0, pairs)
    assert not {names[j] for j in clip.rotation.joints} & skipped
    times = rt.key_times(bvh.clips[0])[::97]
    result = rt.with_clip(rig, clip)
    q = ClipLibrary.for_model(result).sample(0, times)[1]
    for name in skipped:
        j = names.index(name)
        assert rt.quat_angle_degrees(q[:, j], rig.skeleton.rest_rotation[j]).max() < 1e-9
    # the left forearm's mapped child (the hand) is not mapped: its world rotation changes as the source's
    al = rt.align_rigs(rig, bvh, pairs, 0)
    j = names.index("LeftForeArm")
    assert not al.has_direction[[t for t, _ in pairs].index(j)]
    _, t_rot = world(result, 0, times)
    _, s_rot = world(bvh, 0, times)
    t_change = vqs.quat_multiply(t_rot[1:, j], vqs.quat_conjugate(t_rot[:1, j]))
    s_change = vqs.quat_multiply(s_rot[1:, j], vqs.quat_conjugate(s_rot[:1, j]))
    g = al.rotation
    mapped = vqs.quat_multiply(vqs.quat_multiply(g, s_change), vqs.quat_conjugate(g))
    assert rt.quat_angle_degrees(t_change, mapped).max() < 1e-4
    # and the neck, whose unmapped Neck1 bends it, still points at the head
    errors = quality.bone_direction_errors(result, 0, bvh, 0, pairs, seconds=times, alignment=al)
    assert np.nanmax(errors) < 2.0


def test_foot_skate_of_source_and_result(bvh, onto_rig):
    _, result = onto_rig
    feet = [bvh.skeleton.names.index(n) for n in rigs.FEET]
    times = rt.key_times(bvh.clips[0])
    src = quality.foot_skate_details(bvh, 0, feet, times)
    dst = quality.foot_skate_details(result, 0, feet, times)
    assert np.allclose(src.leg, 15.6, atol=0.3) and src.threshold == pytest.approx(0.02 * src.leg)
    assert (src.contacts > 50).all() and (dst.contacts > 50).all()
    # a walk: the planted feet move far slower than the hips (~67 units in ~23 s)
    assert 0 < src.mean < 2.0
    # the result's skate in leg lengths per second is close to the source's
    assert dst.mean / dst.leg == pytest.approx(src.mean / src.leg, rel=0.5)
    assert quality.foot_skate(bvh, 0, feet, times) == src.mean
