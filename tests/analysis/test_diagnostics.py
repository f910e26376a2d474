"""Rotation flip diagnostics (issue 7): sign flips, and jumps as outliers of
the joint's own angular speed (issue 12 item 9)."""
import dataclasses
import os

import numpy as np
import pytest
from numpy.lib.stride_tricks import sliding_window_view

from game.analysis import diagnostics
from game.core import vqs

import builders
from builders import axis_angle
from model_files import model_path

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ASSETS = os.path.join(ROOT, "assets", "models")
SIMPLE_SKIN = "glTF2/simple_skin/simple_skin.gltf"      # in the test models' folder
Z = (0, 0, 1)
X = (1, 0, 0)
RULE = (diagnostics.JUMP_FACTOR, diagnostics.JUMP_FLOOR)


def z_keys(degrees, signs=None):
    """Rotation keys about z; ``signs`` negates some keys (the same rotation)."""
    signs = np.ones(len(degrees)) if signs is None else np.asarray(signs, float)
    return np.array([s * axis_angle(Z, d) for d, s in zip(degrees, signs)])


def rows(table):
    return [(f.joint, f.key, round(f.time, 9), f.kind, round(f.degrees, 6)) for f in table]


def typical_speeds(speed, window=diagnostics.JUMP_WINDOW):
    """Median of the other speeds within ``window`` pairs (NaN-padded windows)."""
    if len(speed) < 2:
        return np.zeros(len(speed))
    windows = sliding_window_view(np.pad(speed, window, constant_values=np.nan), 2 * window + 1).copy()
    windows[:, window] = np.nan
    return np.nanmedian(windows, axis=1)


def reference_flips(clip, factor=diagnostics.JUMP_FACTOR, floor=diagnostics.JUMP_FLOOR):
    """Track by track: the angle from the relative rotation q0^-1 q1
    (2 atan2(|xyz|, |w|)), independent of the dot-product formula; a jump is
    a speed over ``factor * max(median of the neighbours' speeds, floor)``."""
    out = []
    tracks = clip.rotation
    for k, joint in enumerate(tracks.joints):
        q = vqs.quat_normalize(tracks.values[tracks.offsets[k]:tracks.offsets[k + 1]])
        times = tracks.times[tracks.offsets[k]:tracks.offsets[k + 1]]
        rel = vqs.quat_multiply(vqs.quat_conjugate(q[:-1]), q[1:])
        deg = np.degrees(2 * np.arctan2(np.linalg.norm(rel[:, 1:], axis=1), np.abs(rel[:, 0])))
        speed = deg / np.diff(times)
        jumps = speed > factor * np.maximum(typical_speeds(speed), floor)
        dots = np.sum(q[:-1] * q[1:], axis=1)
        for kind, hits in (("jump", jumps), ("sign", dots < 0)):
            out += [(int(joint), int(i) + 1, float(times[i + 1]), kind, deg[i]) for i in np.flatnonzero(hits)]
    return sorted(out, key=lambda r: (r[0], r[2], r[3]))


def assert_same(table, expected, atol_degrees=1e-6):
    got = list(table)
    assert [(f.joint, f.key, f.time, f.kind) for f in got] == [r[:4] for r in expected]
    assert np.allclose([f.degrees for f in got], [r[4] for r in expected], atol=atol_degrees)


def planted(clip, joint, key, degrees, axis=X):
    """A copy of ``clip`` whose rotation key ``key`` (index in ``joint``'s
    track) is turned ``degrees`` further about ``axis`` (the joint's frame)."""
    tracks = clip.rotation
    values = np.array(tracks.values, np.float64)
    at = tracks.offsets[list(tracks.joints).index(joint)] + key
    values[at] = vqs.quat_multiply(values[at], axis_angle(axis, degrees))
    return dataclasses.replace(clip, rotation=dataclasses.replace(tracks, values=values))


# joint 1, angle about z (degrees) and stored sign; one short key step (0.01 s):
#   key    0    1    2    3     4     5
#   time  0.0  0.1  0.2  0.3  0.31  0.41
#   angle  0   10   20   20    80    85
#   sign   +    +    +    -     -     -
# (2,3): q and -q, no turn              -> sign, 0 deg at 0.3 s (key 3)
# (3,4): 60 deg in 0.01 s = 6000 deg/s  -> jump, 60 deg at 0.31 s (key 4); its
#        neighbours turn 0-100 deg/s, so the floor of 180 deg/s applies: 15 x 180 < 6000
TIMES6 = [0.0, 0.1, 0.2, 0.3, 0.31, 0.41]
KEYS6 = dict(degrees=[0, 10, 20, 20, 80, 85], signs=[1, 1, 1, -1, -1, -1])


def test_sign_flip_and_jump_are_found_at_the_later_key():
    clip = builders.clip(0.41, rotation={1: (TIMES6, z_keys(**KEYS6))})
    table = diagnostics.rotation_flips(clip)
    assert rows(table) == [(1, 3, 0.3, "sign", 0.0), (1, 4, 0.31, "jump", 60.0)]
    flip = next(iter(table))
    assert isinstance(flip, diagnostics.Flip) and flip.kind == "sign"
    assert (table.jump_factor, table.jump_floor) == RULE


def test_the_same_turns_with_even_key_steps_are_no_jump():
    # 60 deg in 0.1 s is 600 deg/s: fast, but no outlier (issue 12: the 30 deg rule flagged it)
    clip = builders.clip(0.5, rotation={1: (np.arange(6) * 0.1, z_keys(**KEYS6))})
    assert rows(diagnostics.rotation_flips(clip)) == [(1, 3, 0.3, "sign", 0.0)]


def test_a_pair_that_is_both_is_listed_once_per_kind_jump_first():
    clip = builders.clip(1.0, rotation={0: ([0.0, 0.01], z_keys([0, 100], [1, -1]))})
    assert rows(diagnostics.rotation_flips(clip)) == [(0, 1, 0.01, "jump", 100.0), (0, 1, 0.01, "sign", 100.0)]


def test_pairs_never_span_two_tracks():
    # joint 0 ends at +q(0), joint 2 starts at -q(90) a millisecond later: neither a sign flip nor a jump
    clip = builders.clip(1.0, rotation={0: ([0.0, 1.0], z_keys([0, 0])),
                                        2: ([1.001, 2.0], z_keys([90, 90], [-1, -1]))})
    assert len(diagnostics.rotation_flips(clip)) == 0


def test_single_key_tracks_and_empty_clips_have_no_flips():
    assert len(diagnostics.rotation_flips(builders.clip(1.0))) == 0
    one = builders.clip(1.0, rotation={0: ([0.0], z_keys([0])), 1: ([0.5], z_keys([90], [-1]))})
    table = diagnostics.rotation_flips(one)
    assert len(table) == 0 and table.counts() == {} and diagnostics.sign_flips(one) == {}


def test_a_track_of_one_pair_is_judged_by_the_floor():
    # no neighbours: a jump is over 15 x 180 = 2700 deg/s
    for step, expected in ((1.0, []), (0.05, []), (0.01, [(0, 1, "jump")])):   # 100, 2000, 10000 deg/s
        clip = builders.clip(1.0, rotation={0: ([0.0, step], z_keys([0, 100]))})
        assert [(f.joint, f.key, f.kind) for f in diagnostics.rotation_flips(clip)] == expected


def test_the_floor_on_a_still_joint_at_120_hz():
    # a still joint with 0.5 deg of jitter per frame (60 deg/s): one key popped by 20 deg
    # (2400 deg/s) is under the floor's 2700 deg/s, by 30 deg (3600 deg/s) it is a jump,
    # into the key and out of it
    rng = np.random.default_rng(3)
    angles = np.cumsum(rng.choice([-0.5, 0.5], 240))
    times = np.arange(240) / 120
    still = builders.clip(2.0, rotation={0: (times, z_keys(angles))})
    assert len(diagnostics.rotation_flips(still)) == 0
    for pop, expected in ((20, []), (30, [100, 101])):
        popped = angles.copy()
        popped[100] += pop
        clip = builders.clip(2.0, rotation={0: (times, z_keys(popped))})
        assert list(diagnostics.rotation_flips(clip).of_kind("jump").keys) == expected


def test_steady_fast_motion_is_never_a_jump_whatever_the_key_step():
    # 170 deg per key is 20400 deg/s at 120 Hz, yet every pair turns as fast as its neighbours
    for step in (1 / 120, 0.5):
        clip = builders.clip(20 * step, rotation={0: (np.arange(21) * step, z_keys(np.arange(21) * 170.0))})
        q = clip.rotation.values
        assert np.allclose(diagnostics.rotation_degrees(q[:-1], q[1:]), 170.0)
        assert len(diagnostics.rotation_flips(clip)) == 0


def test_the_median_shrugs_off_nearby_glitches():
    # steady 60 deg/s at 120 Hz; bad keys (+40 deg) at 50 and 53, 3 keys apart: their pairs
    # sit in each other's windows, and all four are still found
    angles = np.arange(120) * 0.5
    angles[[50, 53]] += 40
    clip = builders.clip(1.0, rotation={0: (np.arange(120) / 120, z_keys(angles))})
    table = diagnostics.rotation_flips(clip)
    assert list(table.of_kind("jump").keys) == [50, 51, 53, 54]
    assert np.allclose(table.degrees, [40.5, 39.5, 40.5, 39.5])


def test_factor_and_floor_are_configurable():
    # steady 100 deg/s (1 deg per 0.01 s), one pair of 30 deg in 0.01 s: 3000 deg/s = 30 x 100
    angles = np.concatenate([np.arange(10.0), 9 + 30 + np.arange(10.0)])
    clip = builders.clip(0.19, rotation={0: (np.arange(20) * 0.01, z_keys(angles))})
    assert list(diagnostics.rotation_flips(clip).of_kind("jump").keys) == [10]       # > 15 x 180
    assert len(diagnostics.rotation_flips(clip, jump_factor=16.7)) == 0            # 16.7 x 180 > 3000
    assert list(diagnostics.rotation_flips(clip, 29.0, 1.0).keys) == [10]           # > 29 x 100
    loose = diagnostics.rotation_flips(clip, 31.0, 1.0)
    assert len(loose) == 0 and (loose.jump_factor, loose.jump_floor) == (31.0, 1.0)
    assert [len(t) for t in diagnostics.model_flips(builders.model(builders.skeleton([-1], [[0, 0, 0]]),
                                                                  [clip, clip]), 31.0)] == [0, 0]


def test_non_increasing_key_times_count_as_a_tiny_step():
    # unsanitised data: two keys at the same time that differ are a jump, equal ones are not
    clip = builders.clip(1.0, rotation={0: ([0.0, 0.5, 0.5, 1.0], z_keys([0, 5, 15, 20])),
                                        1: ([0.0, 0.5, 0.5, 1.0], z_keys([0, 5, 5, 10]))})
    assert [(f.joint, f.key, f.kind) for f in diagnostics.rotation_flips(clip)] == [(0, 2, "jump")]


def test_angle_is_the_shortest_path_whatever_the_stored_sign():
    # +q(0) -> -q(350): the same as 10 degrees the other way; a sign flip, no jump
    clip = builders.clip(1.0, rotation={0: ([0.0, 1.0], z_keys([0, 350]))})
    table = diagnostics.rotation_flips(clip)
    assert [(f.kind, round(f.degrees, 6)) for f in table] == [("sign", 10.0)]


def test_output_is_sorted_by_joint_even_when_tracks_are_not():
    per = {3: ([0.0, 0.01], z_keys([0, 50])), 1: ([0.0, 0.5, 1.0], z_keys([0, 0, 0], [1, -1, 1]))}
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
                                                      (3, 1, 0.01, "jump", 50.0)]


def test_float32_keys_give_the_same_flips():
    clip = builders.clip(0.41, rotation={1: (TIMES6, z_keys(**KEYS6))})
    clip.rotation.values = clip.rotation.values.astype(np.float32)
    table = diagnostics.rotation_flips(clip)
    assert [(f.key, f.kind) for f in table] == [(3, "sign"), (4, "jump")]
    assert np.allclose(table.degrees, [0.0, 60.0], atol=0.05)


def test_table_queries():
    keys = z_keys([0, 10, 20, 20, 20, 80], [1, 1, 1, -1, -1, -1])         # 60 deg in 0.01 s at 0.5
    clip = builders.clip(0.625, rotation={1: ([0, 0.125, 0.25, 0.375, 0.49, 0.5], keys),  # sign 0.375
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


MOCAP_ASSETS = {"01_01": os.path.join(ASSETS, "01_01.bvh"),
                "Boxing_Toes": os.path.join(ASSETS, "Boxing_Toes.bvh")}
MOCAP_MODELS = {"01_03": "BVH/01_03.bvh", "simple_skin": SIMPLE_SKIN}     # in the test models' folder


class _Mocap(dict):
    """Each model loaded on its first use (then kept); one of the test models' folder
    skips the test that asks for it when that folder is absent."""

    def __missing__(self, name):
        from game.io.load import load_model
        path = MOCAP_ASSETS[name] if name in MOCAP_ASSETS else model_path(MOCAP_MODELS[name])
        self[name] = model = load_model(path)
        return model


@pytest.fixture(scope="module")
def mocap():
    return _Mocap()


@pytest.mark.parametrize("name", ["01_01", "Boxing_Toes", "01_03"])
def test_real_mocap_matches_the_reference(mocap, name):
    clip = mocap[name].clips[0]
    assert_same(diagnostics.rotation_flips(clip), reference_flips(clip), atol_degrees=1e-4)


def test_01_01_known_flips(mocap):
    model = mocap["01_01"]
    names = model.skeleton.names
    table = diagnostics.model_flips(model)[0]
    sign = {names[j]: n for j, n in table.counts("sign").items()}
    assert sign == {"Hips": 2, "LeftForeArm": 12}                 # as before issue 12
    assert diagnostics.sign_flips(model.clips[0]) == table.counts("sign")
    hips = table.of_joints(names.index("Hips"))
    assert np.allclose(hips.times, [9.2917, 16.6667], atol=2e-4) and np.all(hips.degrees < 3)
    # no jump in the walk itself; the T-pose first frame of CMU mocap (8 joints turning
    # 26-136 deg between frames 0 and 1), and a toe stepping 23.8 deg in one frame
    # (then 0.2 deg: it stays there), 16x its nearby speed
    jumps = table.of_kind("jump")
    first = jumps.select(jumps.keys == 1)
    assert {names[j] for j in first.joints} == {"RightLeg", "Neck1", "LeftArm", "LeftForeArm",
                                               "LeftFingerBase", "RightArm", "RightFingerBase", "RThumb"}
    assert np.allclose(first.times, 1 / 120, atol=1e-5) and first.degrees.min() > 26
    rest = jumps.select(jumps.keys != 1)
    assert [names[j] for j in rest.joints] == ["LeftToeBase"] and list(rest.keys) == [1336]
    assert np.isclose(rest.times[0], 11.1333, atol=1e-4) and np.isclose(rest.degrees[0], 23.8, atol=0.05)


@pytest.mark.parametrize("name, joint, key", [("01_01", "LeftUpLeg", 1200), ("01_01", "RightForeArm", 2000),
                                              ("01_01", "Head", 600), ("Boxing_Toes", "RightElbow", 1500),
                                              ("01_03", "Spine", 2000)])
def test_a_glitch_planted_in_mocap_is_flagged_exactly_there(mocap, name, joint, key):
    # one key turned 40 deg away from its neighbours (4000-4800 deg/s at 100-120 Hz): the
    # pair into it and the pair out of it are jumps, and nothing else changes
    model = mocap[name]
    j = model.skeleton.names.index(joint)
    clip = model.clips[0]
    before = diagnostics.rotation_flips(clip)
    after = diagnostics.rotation_flips(planted(clip, j, key, 40.0))
    mine = after.of_joints(j).of_kind("jump")
    track = clip.rotation.track(j)
    assert list(mine.keys) == [key, key + 1]
    assert np.allclose(mine.times, track.times[[key, key + 1]]) and np.all(np.abs(mine.degrees - 40) < 5)
    unplanted = before.of_joints(j).of_kind("jump")
    assert not np.any(np.abs(unplanted.times - track.times[key]) < 0.1)        # a quiet place before
    others = after.select((after.joints != j) | (after.kinds == "sign"))
    assert rows(others) == rows(before.select((before.joints != j) | (before.kinds == "sign")))


def test_sparse_hand_keys_have_no_jumps(mocap):
    # simple_skin.gltf: 45 deg every 0.5 s (90 deg/s); the 30 deg rule flagged all 8 of them
    clip = mocap["simple_skin"].clips[0]
    assert np.allclose(np.diff(clip.rotation.times), 0.5)
    assert len(diagnostics.rotation_flips(clip)) == 0
    # the same keys ten times denser (900 deg/s, steady) are no jump either
    denser = dataclasses.replace(clip.rotation, times=clip.rotation.times / 10)
    dense = dataclasses.replace(clip, rotation=denser)
    assert len(diagnostics.rotation_flips(dense)) == 0


def test_01_03_jumps_sit_at_a_handful_of_places(mocap):
    # the 30 deg rule found 84 jumps all along the clip; what is left is the T-pose first
    # frame, toes stepping 30-40 deg in one frame and the right thumb flipping 175 deg
    # back and forth between frames in a few bursts
    model = mocap["01_03"]
    names = model.skeleton.names
    table = diagnostics.rotation_flips(model.clips[0])
    jumps = table.of_kind("jump")
    times = np.sort(jumps.times)
    places = 1 + np.count_nonzero(np.diff(times) > 0.1)
    assert len(jumps) <= 45 and places <= 12
    later = jumps.select(jumps.keys > 1)
    thumb = later.joints == names.index("RThumb")
    assert np.count_nonzero(thumb) >= len(later) // 2 and later.degrees[thumb].min() > 30
    assert later.degrees.min() > 25            # > 3000 deg/s at 120 Hz
    assert len(table.of_kind("sign")) == 9     # sign flips as before issue 12
