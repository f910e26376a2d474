"""The curve view's data (issue 14): sample times, continuous Euler angles and
quaternions, angular speed, key times and flip marks, weight curves."""
import os

import numpy as np
import pytest

from game.analysis import curves, diagnostics
from game.analysis.curves import Channels
from game.anim.clip_library import ClipLibrary
from game.core import topology, vqs
from game.core.euler import euler_xyz_from_quat, quat_from_euler_xyz
from game.core.model import KINDS
from game.ui import inspector, timeline

import builders
from builders import axis_angle
from model_files import model_path

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
WALK = os.path.join(ROOT, "assets", "models", "01_01.bvh")     # 22.92 s, 2752 keys per track, 120 Hz
MORPH_CUBE = "glTF2/glTF-Sample-Models/AnimatedMorphCube-glTF/AnimatedMorphCube.gltf"


@pytest.fixture(scope="module")
def walk():
    from game.io.load import load_model
    return load_model(WALK)


def one_joint(duration, rotation=None, translation=None, scale=None):
    """A model of one root joint ``j0`` and one clip."""
    clip = builders.clip(duration, rotation=rotation, translation=translation, scale=scale)
    return builders.model(builders.skeleton([-1], [[0, 0, 0]]), [clip])


def same_rotation(a, b, atol=1e-9):
    """Quaternions (n, 4) of the same rotations (either sign)."""
    return np.allclose(np.abs(np.einsum("ki,ki->k", vqs.quat_normalize(a), vqs.quat_normalize(b))), 1.0,
                       atol=atol)


# --- sample times ------------------------------------------------------------------------------

def test_dense_keys_are_sampled_exactly_at_the_keys_and_the_ends():
    keys = np.arange(1, 240) / 120                       # 120 Hz, 2 s, no key at 0 or 2
    assert np.array_equal(curves.sample_times(keys, 2.0), np.concatenate([[0.0], keys, [2.0]]))
    keys = np.arange(1, 300) / 24                        # 24 frames/s: not sparse either
    assert np.array_equal(curves.sample_times(keys, 12.5), np.concatenate([[0.0], keys, [12.5]]))


def test_the_grid_step():
    assert curves.grid_step(10.0) == 1 / curves.GRID_RATE              # 0.05 s
    assert curves.grid_step(1024.0) == 1.0                             # duration / GRID_SAMPLES


def test_sparse_keys_get_an_even_fill_and_keep_every_key():
    keys = np.array([0.0, 0.5, 0.52, 2.0])
    times = curves.sample_times(keys, 2.0, step=0.1)
    assert set(keys) <= set(times) and np.all(np.diff(times) > 0)
    assert np.max(np.diff(times)) <= 0.1 + 1e-12
    # 0 .. 0.5 in 5 even steps, 0.5 .. 0.52 as it is, 0.52 .. 2.0 in 15 even steps
    assert len(times) == 1 + 5 + 1 + 15
    assert np.allclose(np.diff(times[7:]), 1.48 / 15)


def test_sample_times_edges():
    assert np.array_equal(curves.sample_times([0.3], 0.0), [0.0])          # the rest pose, zero duration
    assert np.array_equal(curves.sample_times([], float("nan")), [0.0])
    assert np.array_equal(curves.sample_times([-1.0, 0.5, 3.0], 1.0, 0.5), [0.0, 0.5, 1.0])   # outside dropped
    assert np.array_equal(curves.sample_times([], 1.0, 0.25), [0.0, 0.25, 0.5, 0.75, 1.0])


# --- Euler angles, continuous -----------------------------------------------------------------

def test_a_720_degree_spin_about_z_is_unwrapped():
    # keys every 10 degrees for two turns (shortest-path slerp between them turns the same way)
    angles = np.arange(73) * 10.0
    model = one_joint(7.2, rotation={0: (angles / 100, [axis_angle((0, 0, 1), a) for a in angles])})
    channels = Channels.build(model, 0, 0)
    z = channels.euler[:, 2]
    assert np.max(np.abs(np.diff(channels.euler, axis=0))) < 180
    assert np.all(np.diff(z) > 0) and z[0] == pytest.approx(0, abs=1e-9) and z[-1] == pytest.approx(720)
    assert np.allclose(z, channels.times * 100, atol=1e-6)             # 100 degrees per second
    assert np.allclose(channels.euler[:, :2], 0, atol=1e-9)
    # the principal angles wrap (what the inspector shows), the curve does not
    principal = euler_xyz_from_quat(channels.quaternion)[:, 2]
    assert np.max(np.abs(np.diff(principal))) > 350


@pytest.mark.parametrize("sign", [1, -1])
def test_a_rotation_through_the_gimbal_lock_stays_continuous(sign):
    # R = Rz(20) Ry(y) Rx(30), y from 0 to +-180 by 1 degree, exactly +-90 among the keys
    # (locked: only x -+ z is defined there).  Past the lock the principal angles are the
    # other solution (x + 180, 180 - y, z + 180): they jump; the curve keeps x = 30, z = 20
    ys = sign * np.arange(181.0)
    angles = np.stack([np.full(181, 30.0), ys, np.full(181, 20.0)], -1)
    model = one_joint(18.0, rotation={0: (np.arange(181) / 10, quat_from_euler_xyz(angles))})
    channels = Channels.build(model, 0, 0)
    assert len(channels.times) == 361                                         # a sample between keys
    at_keys = np.searchsorted(channels.times, np.arange(181) / 10)
    assert np.allclose(channels.euler[at_keys], angles, atol=1e-6)
    assert np.allclose(channels.euler[:, [0, 2]], [30, 20], atol=1e-6)          # between keys too
    assert np.max(np.abs(np.diff(channels.euler, axis=0))) < 0.5 + 1e-6
    principal = euler_xyz_from_quat(channels.quaternion)
    assert principal[at_keys[90], 2] == 0.0                                    # the lock: z = 0 there
    assert np.max(np.abs(np.diff(principal[:, 0]))) > 150                      # the jump drawn otherwise


def test_the_branch_can_change_back_and_forth():
    # y up to 120 and back to 0: the curve goes over the lock and back, x and z constant
    ys = np.concatenate([np.arange(121.0), np.arange(119.0, -1, -1)])
    angles = np.stack([np.full(len(ys), -40.0), ys, np.full(len(ys), 170.0)], -1)
    model = one_joint(len(ys) / 100, rotation={0: (np.arange(len(ys)) / 100, quat_from_euler_xyz(angles))})
    euler = Channels.build(model, 0, 0).euler
    assert np.allclose(euler[:, [0, 2]], [-40, 170], atol=1e-6)
    assert np.allclose(euler[-1], [-40, 0, 170], atol=1e-6)


def test_continuous_euler_rebuilds_the_rotations(walk):
    # every joint of the walk: the continuous angles are the same rotations, with no
    # wrap-around jump (|step| < 180) however the principal angles wrap
    for joint in range(walk.skeleton.count):
        channels = Channels.build(walk, 0, joint)
        assert same_rotation(quat_from_euler_xyz(channels.euler), channels.quaternion)
        assert np.all(np.abs(np.diff(channels.euler, axis=0)) < 180)
        assert np.allclose(channels.euler[0], euler_xyz_from_quat(channels.quaternion[0]), atol=1e-9)


# --- quaternions, continuous sign ---------------------------------------------------------------

@pytest.mark.parametrize("name, flips", [("Hips", 2), ("LeftForeArm", 12)])
def test_quaternion_signs_are_continuous_where_the_file_flips(walk, name, flips):
    # tests/analysis/test_diagnostics.py: 01_01's sign flips are Hips 2, LeftForeArm 12
    joint = walk.skeleton.names.index(name)
    clip = walk.clips[0]
    track = clip.rotation.track(joint)
    table = diagnostics.rotation_flips(clip).of_joints(joint).of_kind("sign")
    assert len(table) == flips
    assert np.all(np.einsum("ki,ki->k", track.values[table.keys - 1], track.values[table.keys]) < 0)
    channels = Channels.build(walk, 0, joint)
    q = channels.quaternion
    assert np.array_equal(channels.times, np.unique(np.concatenate([[0], track.times, [clip.duration]])))
    assert np.all(np.einsum("ki,ki->k", q[1:], q[:-1]) > 0) and q[0, 0] >= 0
    at_keys = np.searchsorted(channels.times, track.times)
    assert same_rotation(q[at_keys], track.values)
    assert np.allclose(np.abs(q[at_keys]), np.abs(vqs.quat_normalize(track.values)), atol=1e-12)
    # the components do not jump at the file's flips (but where the joint itself turns far:
    # the first frame of CMU mocap, a jump too)
    for key, degrees in zip(table.keys, table.degrees):
        at = at_keys[key]
        assert np.max(np.abs(q[at] - q[at - 1])) <= 2 * np.sin(np.radians(degrees) / 4) + 1e-12
    assert np.min(table.degrees) < 3


def test_continuous_quaternions_pick_the_previous_hemisphere():
    q = np.array([[-1.0, 0, 0, 0], [0.9, 0.1, 0, 0], [-0.8, -0.2, 0, 0], [0.8, 0.2, 0, 0]])
    out = curves.continuous_quaternions(q)
    assert np.array_equal(out, [[1, 0, 0, 0], [0.9, 0.1, 0, 0], [0.8, 0.2, 0, 0], [0.8, 0.2, 0, 0]])
    assert curves.continuous_quaternions(np.zeros((0, 4))).shape == (0, 4)


# --- the values are what the viewer plays ---------------------------------------------------------

def test_channels_match_the_library_sampler(walk):
    library = ClipLibrary.for_model(walk)
    for name in ("Hips", "LeftForeArm", "RThumb"):
        joint = walk.skeleton.names.index(name)
        channels = Channels.build(walk, 0, joint, library)
        t, q, s = library.sample(0, channels.times)
        assert np.allclose(channels.translation, t[:, joint], atol=1e-12)
        assert same_rotation(channels.quaternion, q[:, joint], atol=1e-12)
        assert np.allclose(channels.scale, s[:, joint])
        assert channels.name == name and channels.joints == [joint] and channels.duration == walk.clips[0].duration


def helper_model():
    """root 0 -> [1 hidden helper, rotation keys at 0, 0.25, 0.5, 1] -> 2 the joint
    (translation keys at 0, 0.5, 1; scale keys at 0.25, 0.75).  The helper's key at
    0.5 s is stored negated: a sign flip of the helper, shown on the joint."""
    skeleton = builders.skeleton([-1, 0, 1], [[0, 0, 0], [1, 0, 0], [0, 2, 0]],
                                 names=["root", "arm_$AssimpFbx$_Rotation", "arm"])
    skeleton.hidden[1] = True
    helper = [axis_angle((1, 0, 0), a) for a in (0, 30, 60, 90)]
    helper[2] = -helper[2]
    clip = builders.clip(1.0, rotation={1: ([0, 0.25, 0.5, 1.0], helper),
                                        2: ([0.0, 1.0], [axis_angle((0, 0, 1), 0), axis_angle((0, 0, 1), 40)])},
                         translation={2: ([0, 0.5, 1.0], [[0, 2, 0], [0, 3, 0], [1, 3, 0]])},
                         scale={2: ([0.25, 0.75], [[1.0], [2.0]])})
    return builders.model(skeleton, [clip])


def test_folded_helpers_key_and_move_the_joint_as_the_inspector_shows():
    model = helper_model()
    clip = model.clips[0]
    channels = Channels.build(model, 0, 2, step=1 / 8)
    assert channels.joints == [2, 1]
    assert channels.keys == {"translation": pytest.approx([0, 0.5, 1]), "rotation": pytest.approx([0, 0.25, 0.5, 1]),
                             "scale": pytest.approx([0.25, 0.75])}
    assert np.array_equal(channels.key_times, timeline.key_times(clip, [2, 1]))
    assert np.allclose(channels.times, np.arange(9) / 8)           # keys on the grid, nothing more
    t, q, s = ClipLibrary.for_model(model).sample(0, channels.times)
    for k in range(len(channels.times)):
        ft, fq, fs = inspector.folded_local(model.skeleton, t[k], q[k], s[k], 2)
        assert np.allclose(channels.translation[k], ft) and np.isclose(channels.scale[k], fs)
        assert same_rotation(channels.quaternion[k:k + 1], fq[None])
    # the helper's stored flip is the joint's mark, at a sample
    assert [(f.joint, f.key, f.kind) for f in channels.flips] == [(1, 2, "sign"), (1, 3, "sign")]
    assert np.array_equal(channels.times[channels.flip_samples], [0.5, 1.0])


def test_the_rest_pose_is_one_sample_without_keys_or_marks(walk):
    joint = walk.skeleton.names.index("LeftArm")
    rest = Channels.build(walk, len(walk.clips), joint)
    skeleton = walk.skeleton
    assert np.array_equal(rest.times, [0.0]) and rest.duration == 0.0 and rest.clip == len(walk.clips)
    assert np.allclose(rest.translation[0], skeleton.rest_translation[joint])
    assert same_rotation(rest.quaternion, skeleton.rest_rotation[joint][None])
    assert len(rest.speed) == 0 and len(rest.flips) == 0 and all(len(k) == 0 for k in rest.keys.values())
    times, values, labels = rest.series("speed")
    assert values.shape == (0, 1) and labels == ("speed",)


def test_series_shapes_and_labels(walk):
    channels = Channels.build(walk, 0, 0)
    n = len(channels.times)
    for kind, width in (("euler", 3), ("quaternion", 4), ("translation", 3), ("scale", 1)):
        times, values, labels = channels.series(kind)
        assert times is channels.times and values.shape == (n, width) and len(labels) == width
    assert channels.series("speed")[1].shape == (n - 1, 1)
    assert np.array_equal(channels.series_keys("translation"), channels.keys["translation"])
    assert np.array_equal(channels.series_keys("speed"), channels.keys["rotation"])
    with pytest.raises(ValueError, match="euler"):
        channels.series("rotation")


# --- angular speed -------------------------------------------------------------------------------

def test_angular_speed_of_a_constant_rate_spin_is_the_rate():
    # 90 deg/s about a tilted axis, keys at 30 Hz over 3 s (270 degrees)
    axis = (1.0, 2.0, 2.0)
    times = np.arange(91) / 30
    model = one_joint(3.0, rotation={0: (times, [axis_angle(axis, 90 * t) for t in times])})
    channels = Channels.build(model, 0, 0)
    assert np.allclose(channels.speed, 90.0, atol=1e-6)
    assert np.allclose(channels.speed_times, (channels.times[1:] + channels.times[:-1]) / 2)


def test_sparse_keys_are_drawn_as_they_play():
    # two keys 2 s apart, 0 -> 90 degrees about x: the grid in between follows the slerp
    model = one_joint(2.0, rotation={0: ([0.0, 2.0], [axis_angle((1, 0, 0), 0), axis_angle((1, 0, 0), 90)])})
    channels = Channels.build(model, 0, 0)
    assert len(channels.times) == 41 and np.allclose(np.diff(channels.times), curves.GRID_RATE ** -1)
    assert np.allclose(channels.euler[:, 0], 45 * channels.times, atol=1e-9)
    assert np.allclose(channels.speed, 45.0)


def test_speed_at_a_jump_is_the_diagnostics_speed(walk):
    # 01_01's LeftToeBase steps 23.8 degrees in one frame at 11.13 s (key 1336)
    joint = walk.skeleton.names.index("LeftToeBase")
    table = diagnostics.model_flips(walk)[0]
    channels = Channels.build(walk, 0, joint, flips=table)
    jump = channels.flips.of_kind("jump")
    assert list(jump.keys) == [1336]
    sample = channels.flip_samples[channels.flips.kinds == "jump"][0]
    step = channels.times[sample] - channels.times[sample - 1]
    assert channels.speed[sample - 1] == pytest.approx(jump.degrees[0] / step, rel=1e-9)
    assert channels.speed[sample - 1] == pytest.approx(np.max(channels.speed[100:]))


# --- key times and flip marks are the timeline's and the diagnostics' -------------------------------

def test_key_times_and_flip_marks_match_the_diagnostics(walk):
    table = diagnostics.model_flips(walk)[0]
    skeleton = walk.skeleton
    for name in ("Hips", "LeftForeArm", "LeftToeBase", "RThumb", "Head"):
        joint = skeleton.names.index(name)
        channels = Channels.build(walk, 0, joint, flips=table)
        chain = topology.folded_joints(skeleton.parents, skeleton.hidden, joint)
        assert np.array_equal(channels.key_times, timeline.key_times(walk.clips[0], chain))
        for kind in KINDS:
            track = walk.clips[0].tracks(kind).track(joint)
            assert np.array_equal(channels.keys[kind], track.times if track is not None else [])
        mine = table.of_joints(joint)
        assert [(f.joint, f.key, f.time, f.kind, f.degrees) for f in channels.flips] == \
               [(f.joint, f.key, f.time, f.kind, f.degrees) for f in mine]
        assert np.array_equal(channels.times[channels.flip_samples], mine.times)
    # the table passed in is used (not recomputed differently), else the diagnostics' own
    joint = skeleton.names.index("LeftForeArm")
    fewer = table.select(table.kinds == "jump")
    assert set(Channels.build(walk, 0, joint, flips=fewer).flips.kinds) == {"jump"}
    assert len(Channels.build(walk, 0, joint).flips) == len(table.of_joints(joint))


# --- morph weights ---------------------------------------------------------------------------------

def test_weight_curves_of_the_animated_morph_cube():
    from game.io.load import load_model
    model = load_model(model_path(MORPH_CUBE))
    library = ClipLibrary.for_model(model)
    clip = model.clips[0]
    found = curves.weight_curves(model, 0, [0, 1], library)
    assert list(found.slots) == [0, 1] and found.names == model.morph_slot_names()
    for k in range(2):
        assert np.array_equal(found.keys[k], clip.weights.track(k).times)
    assert set(clip.weights.times) <= set(found.times) and found.times[-1] == clip.duration
    assert np.allclose(found.values, library.sample_weights(0, found.times))
    at_keys = np.searchsorted(found.times, clip.weights.track(1).times)
    assert np.allclose(found.values[at_keys, 1], clip.weights.track(1).values[:, 0], atol=1e-6)
    times, values, labels = found.series()
    assert times is found.times and values.shape == (len(times), 2) and labels == tuple(found.names)
    one = curves.weight_curves(model, 0, [1], library)
    assert np.allclose(one.values[:, 0], library.sample_weights(0, one.times)[:, 1])
    rest = curves.weight_curves(model, len(model.clips), [0, 1], library)
    assert np.array_equal(rest.times, [0.0]) and np.allclose(rest.values, [model.morph_defaults()])


def test_fbx_pivot_helpers_through_the_real_loader(tmp_path):
    # assimp's FBX helpers between Arm and Hand: the channels are the hand relative to the
    # arm as the posed skeleton has it, at every sample; its keys are the helpers' and its own
    from game.anim import posing
    from game.io.load import load_model

    import fbx_fixture
    path = tmp_path / "pivots.fbx"
    fbx_fixture.write_pivot_fbx(str(path))
    model = load_model(str(path))
    skeleton = model.skeleton
    arm, hand = skeleton.names.index("Arm"), skeleton.names.index("Hand")
    channels = Channels.build(model, 0, hand)
    chain = topology.folded_joints(skeleton.parents, skeleton.hidden, hand)
    assert len(chain) > 1 and channels.joints == chain
    assert np.array_equal(channels.key_times, timeline.key_times(model.clips[0], chain))
    group = posing.pose_at(model, 0, channels.times)
    relative = np.linalg.inv(group.world[:, arm]) @ group.world[:, hand]
    mine = vqs.to_matrix((channels.translation, channels.quaternion, channels.scale))
    assert np.allclose(mine, relative, atol=1e-6)
