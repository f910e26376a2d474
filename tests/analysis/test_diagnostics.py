"""Rotation flip diagnostics (issue 7): sign flips and jumps between consecutive keys."""
import os

import numpy as np
import pytest

from game.analysis import diagnostics
from game.core import vqs

import builders
from builders import axis_angle

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ASSETS = os.path.join(ROOT, "assets", "models")
Z = (0, 0, 1)


def z_keys(degrees, signs=None):
    """Rotation keys about z; ``signs`` negates some keys (the same rotation)."""
    signs = np.ones(len(degrees)) if signs is None else np.asarray(signs, float)
    return np.array([s * axis_angle(Z, d) for d, s in zip(degrees, signs)])


def rows(table):
    return [(f.joint, f.key, round(f.time, 9), f.kind, round(f.degrees, 6)) for f in table]


def reference_flips(clip, jump_degrees=diagnostics.JUMP_DEGREES):
    """Track by track: the angle from the relative rotation q0^-1 q1
    (2 atan2(|xyz|, |w|)), independent of the dot-product formula."""
    out = []
    tracks = clip.rotation
    for k, joint in enumerate(tracks.joints):
        q = vqs.quat_normalize(tracks.values[tracks.offsets[k]:tracks.offsets[k + 1]])
        times = tracks.times[tracks.offsets[k]:tracks.offsets[k + 1]]
        rel = vqs.quat_multiply(vqs.quat_conjugate(q[:-1]), q[1:])
        deg = np.degrees(2 * np.arctan2(np.linalg.norm(rel[:, 1:], axis=1), np.abs(rel[:, 0])))
        dots = np.sum(q[:-1] * q[1:], axis=1)
        for kind, hits in (("jump", deg > jump_degrees), ("sign", dots < 0)):
            out += [(int(joint), int(i) + 1, float(times[i + 1]), kind, deg[i]) for i in np.flatnonzero(hits)]
    return sorted(out, key=lambda r: (r[0], r[2], r[3]))


def assert_same(table, expected, atol_degrees=1e-6):
    got = list(table)
    assert [(f.joint, f.key, f.time, f.kind) for f in got] == [r[:4] for r in expected]
    assert np.allclose([f.degrees for f in got], [r[4] for r in expected], atol=atol_degrees)


# joint 1, keys at 0.0 .. 0.5 s, angle about z (degrees) and stored sign:
#   key    0    1    2    3     4     5
#   angle  0   10   20   20    80    85
#   sign   +    +    +    -     -     -
# (2,3): q and -q, no turn  -> sign, 0 deg at 0.3 s (key 3)
# (3,4): 60 deg in one key  -> jump, 60 deg at 0.4 s (key 4)
def test_sign_flip_and_jump_are_found_at_the_later_key():
    keys = z_keys([0, 10, 20, 20, 80, 85], [1, 1, 1, -1, -1, -1])
    clip = builders.clip(0.5, rotation={1: (np.arange(6) * 0.1, keys)})
    table = diagnostics.rotation_flips(clip)
    assert rows(table) == [(1, 3, 0.3, "sign", 0.0), (1, 4, 0.4, "jump", 60.0)]
    flip = next(iter(table))
    assert isinstance(flip, diagnostics.Flip) and flip.kind == "sign"


def test_a_pair_that_is_both_is_listed_once_per_kind_jump_first():
    clip = builders.clip(1.0, rotation={0: ([0.0, 1.0], z_keys([0, 100], [1, -1]))})
    assert rows(diagnostics.rotation_flips(clip)) == [(0, 1, 1.0, "jump", 100.0), (0, 1, 1.0, "sign", 100.0)]


def test_pairs_never_span_two_tracks():
    # joint 0 ends at +q(0), joint 2 starts at -q(90): neither a sign flip nor a jump
    clip = builders.clip(1.0, rotation={0: ([0.0, 1.0], z_keys([0, 0])),
                                        2: ([0.0, 1.0], z_keys([90, 90], [-1, -1]))})
    assert len(diagnostics.rotation_flips(clip)) == 0


def test_single_key_tracks_and_empty_clips_have_no_flips():
    assert len(diagnostics.rotation_flips(builders.clip(1.0))) == 0
    one = builders.clip(1.0, rotation={0: ([0.0], z_keys([0])), 1: ([0.5], z_keys([90], [-1]))})
    table = diagnostics.rotation_flips(one)
    assert len(table) == 0 and table.counts() == {} and diagnostics.sign_flips(one) == {}


def test_threshold_is_per_key_strictly_greater_and_configurable():
    # 29.9 and 30.1 degrees per key; key spacing does not matter (no per-second scaling)
    for spacing in (1 / 120, 10.0):
        clip = builders.clip(2 * spacing, rotation={0: (np.arange(3) * spacing, z_keys([0, 29.9, 60.0]))})
        table = diagnostics.rotation_flips(clip)
        assert [(f.key, f.kind) for f in table] == [(2, "jump")]
        assert np.isclose(table.degrees[0], 30.1)
    loose = diagnostics.rotation_flips(clip, jump_degrees=45.0)
    assert len(loose) == 0 and loose.jump_degrees == 45.0


def test_angle_is_the_shortest_path_whatever_the_stored_sign():
    # +q(0) -> -q(350): the same as 10 degrees the other way; a sign flip, no jump
    clip = builders.clip(1.0, rotation={0: ([0.0, 1.0], z_keys([0, 350]))})
    table = diagnostics.rotation_flips(clip)
    assert [(f.kind, round(f.degrees, 6)) for f in table] == [("sign", 10.0)]


def test_output_is_sorted_by_joint_even_when_tracks_are_not():
    per = {3: ([0.0, 1.0], z_keys([0, 50])), 1: ([0.0, 0.5, 1.0], z_keys([0, 0, 0], [1, -1, 1]))}
    tracks = builders.tracks(per, 4)
    order = [1, 0]                                      # pack joint 3 first
    counts = tracks.counts()[order]
    starts = tracks.offsets[:-1][order]
    keys = np.concatenate([np.arange(s, s + n) for s, n in zip(starts, counts)])
    tracks.joints = tracks.joints[order]
    tracks.offsets = np.concatenate([[0], np.cumsum(counts)])
    tracks.times, tracks.values = tracks.times[keys], tracks.values[keys]
    clip = builders.clip(1.0)
    clip.rotation = tracks
    assert rows(diagnostics.rotation_flips(clip)) == [(1, 1, 0.5, "sign", 0.0), (1, 2, 1.0, "sign", 0.0),
                                                      (3, 1, 1.0, "jump", 50.0)]


def test_float32_keys_give_the_same_flips():
    keys = z_keys([0, 10, 20, 20, 80, 85], [1, 1, 1, -1, -1, -1])
    clip = builders.clip(0.5, rotation={1: (np.arange(6) * 0.1, keys)})
    clip.rotation.values = clip.rotation.values.astype(np.float32)
    table = diagnostics.rotation_flips(clip)
    assert [(f.key, f.kind) for f in table] == [(3, "sign"), (4, "jump")]
    assert np.allclose(table.degrees, [0.0, 60.0], atol=0.05)


def test_table_queries():
    keys = z_keys([0, 10, 20, 20, 80, 85], [1, 1, 1, -1, -1, -1])
    clip = builders.clip(0.625, rotation={1: (np.arange(6) / 8, keys),        # sign 0.375, jump 0.5
                                          4: ([0.0, 0.625], z_keys([0, 0], [1, -1]))})
    table = diagnostics.rotation_flips(clip)
    assert table.counts() == {1: 2, 4: 1}
    assert table.counts("sign") == {1: 1, 4: 1} and table.counts("jump") == {1: 1}
    assert list(table.of_joints(4).keys) == [1]
    assert list(table.of_joints([1, 4]).joints) == [1, 1, 4]
    assert list(table.of_kind("jump").times) == [0.5]
    assert list(table.joints_near(0.5625, 0.0625)) == [1, 4]       # edges included
    assert list(table.joints_near(0.5625, 0.03)) == []
    assert list(table.joints_near(0.375, 0.0)) == [1]


def test_long_clip_matches_the_reference():
    # 2 minutes at 120 Hz, 100 joints: a slow random walk with sign noise and rare spikes
    rng = np.random.default_rng(7)
    frames, joints = 120 * 120, 100
    times = np.arange(frames) / 120
    per = {}
    for j in range(joints):
        steps = rng.normal(scale=0.02, size=(frames, 4))
        steps[rng.random(frames) < 0.0005] *= 40
        q = vqs.quat_normalize(np.cumsum(steps, axis=0) + [1.0, 0, 0, 0])
        q[rng.random(frames) < 0.001] *= -1
        per[j] = (times, q)
    clip = builders.clip(times[-1], rotation=per)
    table = diagnostics.rotation_flips(clip)
    small = builders.clip(times[-1], rotation={j: per[j] for j in range(0, joints, 17)})
    assert_same(table.of_joints(list(range(0, joints, 17))), reference_flips(small))
    assert len(table.of_kind("sign")) > 100 and len(table.of_kind("jump")) > 10


@pytest.fixture(scope="module")
def mocap():
    from game.io.load import load_model
    return {name: load_model(path) for name, path in [
        ("01_01", os.path.join(ASSETS, "01_01.bvh")),
        ("Boxing_Toes", os.path.join(ASSETS, "Boxing_Toes.bvh")),
        ("01_03", "/usr/share/assimp/models/BVH/01_03.bvh")]}


@pytest.mark.parametrize("name", ["01_01", "Boxing_Toes", "01_03"])
def test_real_mocap_matches_the_reference(mocap, name, models):
    clip = mocap[name].clips[0]
    assert_same(diagnostics.rotation_flips(clip), reference_flips(clip), atol_degrees=1e-4)


def test_01_01_known_flips(mocap):
    model = mocap["01_01"]
    names = model.skeleton.names
    table = diagnostics.model_flips(model)[0]
    sign = {names[j]: n for j, n in table.counts("sign").items()}
    assert sign == {"Hips": 2, "LeftForeArm": 12}
    assert diagnostics.sign_flips(model.clips[0]) == table.counts("sign")
    jumps = table.of_kind("jump")
    # the T-pose first frame of CMU mocap: every jump is between frames 0 and 1
    assert {names[j] for j in jumps.joints} == {"LeftArm", "LeftForeArm", "LeftFingerBase", "RightArm", "RThumb"}
    assert np.all(jumps.keys == 1) and np.allclose(jumps.times, 1 / 120, atol=1e-5)
    hips = table.of_joints(names.index("Hips"))
    assert np.allclose(hips.times, [9.2917, 16.6667], atol=2e-4) and np.all(hips.degrees < 3)


def test_01_03_has_real_jumps(mocap):
    model = mocap["01_03"]
    names = model.skeleton.names
    table = diagnostics.rotation_flips(model.clips[0])
    jumps = {names[j]: n for j, n in table.counts("jump").items()}
    assert jumps["LeftToeBase"] == 19 and jumps["RThumb"] == 37 and sum(jumps.values()) == 84
    assert table.of_kind("jump").degrees.max() > 170
