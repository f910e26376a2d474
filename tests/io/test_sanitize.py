"""sanitize_model: each rule on hand-built data, then the repaired model
played by the real systems.

Skeleton used by most tests (rest offsets in brackets)::

    j0  "root"  [0, 0, 0]
    |
    j1  "spine" [1, 0, 0]
    |  \\
    j2  j3      "head" [0, 1, 0], "tip" [0, 0, 1] (end sites)

``play`` spawns characters on every clip and on the rest pose (forwards,
backwards, looping and clamped) in a real World, compiled kernels and numpy
reference alike, and steps it with dt = 0, small steps and steps far past
the end, poisoning every output with NaN before each step: nothing may come
out NaN or infinite.  ``assert_clean`` checks what the per-frame path
relies on.
"""
import os

import numpy as np
import pytest

from game.anim.clip_library import ClipLibrary, attach, attached, forget
from game.app.world import World
from game.core import vqs
from game.core.errors import ModelError
from game.core.model import DEFAULT_TICKS_PER_SECOND, KINDS, Clip, TrackSet
from game.io.sanitize.model import sanitize_model

import builders

NAN, INF = np.nan, np.inf
NAMES = ["root", "spine", "head", "tip"]
Q0 = builders.axis_angle([0, 0, 1], 0)
Q90 = builders.axis_angle([0, 0, 1], 90)
Q45 = builders.axis_angle([0, 0, 1], 45)

SPAWNS = [(0.0, 1.0, True), (0.3, -1.0, True), (0.1, 2.5, False), (0.2, -0.7, False)]
STEPS = [0.0, 0.1, 0.37, 0.0, 3.0, 1e-9, 10.0, 0.0, 0.45]


def skeleton(**kw):
    return builders.skeleton([-1, 0, 1, 1], [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]],
                             names=kw.pop("names", list(NAMES)), **kw)


def model_of(*clips, skel=None):
    return builders.model(skel if skel is not None else skeleton(), clips)


@pytest.fixture(params=[False, True], ids=["kernel", "numpy"])
def any_world(request):
    w = World(reference=request.param)
    yield w
    w.close()


OUTPUTS = ("local_t", "local_q", "local_s", "world")


def assert_finite(group, stepped=True):
    for name in OUTPUTS + ("seconds",):
        assert np.all(np.isfinite(getattr(group, name))), name
    assert np.allclose(np.linalg.norm(group.local_q, axis=-1), 1.0)
    if stepped:                                  # spawning does not clamp the start time
        durations = group.library.durations[group.clip]
        assert np.all((group.seconds >= 0) & (group.seconds <= durations))


def play(world, model, spawns=SPAWNS, steps=STEPS):
    """Run ``model`` through the world as described in the module docstring."""
    for clip in range(len(model.clips) + 1):
        for seconds, speed, loop in spawns:
            world.spawn(model, clip=clip, seconds=seconds, speed=speed, loop=loop)
    group = next(iter(world.store))
    assert_finite(group, stepped=False)
    for dt in steps:
        for name in OUTPUTS:
            getattr(group, name)[:] = np.nan
        world.step(dt)
        assert_finite(group)
    return group


def assert_clean(model):
    """The invariants sampling relies on, checked on the packed arrays."""
    skel = model.skeleton
    assert np.all(skel.parents < np.arange(skel.count)) and np.all(skel.parents >= -1)
    for array in (skel.rest_translation, skel.rest_rotation, skel.rest_scale, skel.rest_matrix,
                  skel.root_base):
        assert np.all(np.isfinite(array))
    assert np.all(skel.rest_scale != 0)
    assert np.allclose(np.linalg.norm(skel.rest_rotation, axis=1), 1.0)
    for clip in model.clips:
        assert np.isfinite(clip.duration) and clip.duration >= 0
        assert np.isfinite(clip.ticks_per_second) and clip.ticks_per_second > 0
        for kind in KINDS:
            tracks = clip.tracks(kind)
            counts = tracks.counts()
            assert np.all(counts > 0)
            assert np.all((tracks.joints >= 0) & (tracks.joints < skel.count))
            assert len(np.unique(tracks.joints)) == len(tracks.joints)
            assert np.all(np.isfinite(tracks.times)) and np.all(np.isfinite(tracks.values))
            same = np.repeat(np.arange(len(counts)), counts)
            inner = same[1:] == same[:-1]
            assert np.all(np.diff(tracks.times)[inner] > 0)
            if kind == "rotation":
                assert np.allclose(np.linalg.norm(tracks.values, axis=1), 1.0, atol=1e-12)


def pose(model, clip, seconds, cross_check=True):
    """(t, q, s) of ``clip`` at ``seconds`` from the kernel and numpy samplers
    (which must agree when ``cross_check``); returns both."""
    from game.anim import kernels
    library = ClipLibrary(model)
    seconds = np.asarray(seconds, dtype=np.float64)
    out = []
    for reference in (False, True):
        n, j = len(seconds), model.skeleton.count
        t, q, s = np.full((n, j, 3), NAN), np.full((n, j, 4), NAN), np.full((n, j), NAN)
        if reference:
            library.sample_into(clip, seconds, t, q, s)
        else:
            kernels.sample_into(library, clip, seconds, t, q, s)
        out.append((t, q, s))
    if cross_check:
        for a, b in zip(*out):
            assert np.allclose(a, b, atol=1e-7)       # the kernels read float32 keys
    return out[0] if cross_check else out


def same_angle(q, expected):
    return min(np.abs(q - expected).max(), np.abs(q + expected).max()) < 1e-7   # float32 keys


# --- clean data ------------------------------------------------------------

def walk():
    return builders.clip(2.0, name="walk",
                         translation={0: ([0.5, 1.0, 2.0], [[1, 0, 0], [3, 0, 0], [7, 0, 0]])},
                         rotation={1: ([0.0, 1.0], [Q0, -Q90])},
                         scale={2: ([0.0, 2.0], [[1.0], [3.0]])})


def test_clean_model_is_left_alone(any_world):
    model = model_of(walk())
    skel, clip = model.skeleton, model.clips[0]
    before = [getattr(skel, a) for a in ("parents", "rest_translation", "rest_rotation",
                                         "rest_scale", "rest_matrix", "root_base")]
    sets = [clip.tracks(k) for k in KINDS]
    arrays = [(s.joints, s.offsets, s.times, s.values) for s in sets]
    library = object()
    attach(model, library)
    assert sanitize_model(model) is model
    assert model.warnings == []
    assert attached(model) is library                # nothing changed: the cache stays
    assert all(a is b for a, b in zip(before, [getattr(skel, a) for a in (
        "parents", "rest_translation", "rest_rotation", "rest_scale", "rest_matrix", "root_base")]))
    for kind, tracks, (j, o, t, v) in zip(KINDS, sets, arrays):
        now = clip.tracks(kind)
        assert now is tracks and now.joints is j and now.offsets is o and now.times is t \
            and now.values is v
    assert clip.duration == 2.0
    forget(model)
    play(any_world, model)


# --- key times and values ----------------------------------------------------

def test_nonfinite_key_times_are_dropped(any_world):
    model = model_of(builders.clip(2.0, name="walk", translation={
        0: ([0, NAN, 1, INF, 2, -INF], [[0, 0, 0], [50, 0, 0], [1, 0, 0], [60, 0, 0], [2, 0, 0],
                                        [70, 0, 0]])}))
    sanitize_model(model)
    track = model.clips[0].translation.track(0)
    assert track.times.tolist() == [0, 1, 2]
    assert track.values[:, 0].tolist() == [0, 1, 2]
    assert model.warnings == [
        "clip 'walk' translation: dropped 3 keys with a NaN, infinite or huge (> 1e+12) time on joint 'root' (3)"]
    t, _, _ = pose(model, 0, [0.5, 1.5])
    assert t[:, 0, 0].tolist() == [0.5, 1.5]
    assert_clean(model)
    play(any_world, model)


def test_nonfinite_key_values_are_dropped(any_world):
    model = model_of(builders.clip(1.0, name="walk",
                                   translation={0: ([0, 0.5, 1], [[0, 0, 0], [1, -INF, 0], [2, 0, 0]])},
                                   rotation={1: ([0, 0.5, 1], [Q0, [NAN, 0, 0, 1], Q90])},
                                   scale={2: ([0, 0.5, 1], [[1.0], [INF], [3.0]])}))
    sanitize_model(model)
    clip = model.clips[0]
    assert clip.translation.track(0).times.tolist() == [0, 1]
    assert clip.rotation.track(1).times.tolist() == [0, 1]
    assert clip.scale.track(2).values[:, 0].tolist() == [1, 3]
    assert model.warnings == [
        "clip 'walk' translation: dropped 1 key with a NaN, infinite or huge (> 1e+12) value on joint 'root' (1)",
        "clip 'walk' rotation: dropped 1 key with a NaN or infinite value on joint 'spine' (1)",
        "clip 'walk' scale: dropped 1 key with a NaN, infinite or huge (> 1e+12) value on joint 'head' (1)"]
    t, q, s = pose(model, 0, [0.5])
    assert t[0, 0].tolist() == [1, 0, 0] and s[0, 2] == 2.0
    assert same_angle(q[0, 1], Q45)
    assert_clean(model)
    play(any_world, model)


def test_unsanitised_nan_keys_do_reach_the_outputs(world):
    """Control: the checks in ``play`` do catch NaN keys when nothing removes them."""
    model = model_of(builders.clip(1.0, translation={0: ([0, 0.5, 1], [[0, 0, 0], [NAN, 0, 0], [1, 0, 0]])}))
    world.spawn(model, seconds=0.4)
    group = next(iter(world.store))
    assert np.isnan(group.local_t).any() and np.isnan(group.world).any()


def test_track_left_without_keys_is_removed(any_world):
    model = model_of(builders.clip(1.0, name="walk",
                                   translation={0: ([0, 1], [[0, 0, 0], [4, 0, 0]]),
                                                2: ([NAN, INF], [[5, 5, 5], [6, 6, 6]])},
                                   rotation={1: ([0, 1], [[NAN] * 4, [INF, 0, 0, 0]])}))
    sanitize_model(model)
    clip = model.clips[0]
    assert clip.translation.joints.tolist() == [0] and clip.translation.offsets.tolist() == [0, 2]
    assert clip.rotation.joints.tolist() == [] and clip.rotation.offsets.tolist() == [0]
    assert model.warnings == [
        "clip 'walk' translation: dropped 2 keys with a NaN, infinite or huge (> 1e+12) time on joint 'head' (2)",
        "clip 'walk' translation: removed 1 track of joint 'head' (no usable keys left); "
        "the joint keeps its rest value",
        "clip 'walk' rotation: dropped 2 keys with a NaN or infinite value on joint 'spine' (2)",
        "clip 'walk' rotation: removed 1 track of joint 'spine' (no usable keys left); "
        "the joint keeps its rest value"]
    t, q, _ = pose(model, 0, [0.5])
    assert t[0].tolist() == [[2, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]   # head at rest
    assert q[0, 1].tolist() == [1, 0, 0, 0]                                # spine at rest
    assert_clean(model)
    play(any_world, model)


def test_tracks_without_any_keys_are_removed_silently(any_world):
    tracks = TrackSet(np.array([0, 1, 2], np.int32), np.array([0, 0, 2, 2]), np.array([0, 1.0]),
                      np.array([[0, 0, 0], [1, 0, 0.0]]))
    model = model_of(Clip("walk", 1.0, 25.0, False, tracks, TrackSet.empty(4), TrackSet.empty(1)))
    sanitize_model(model)
    assert model.clips[0].translation.joints.tolist() == [1]
    assert model.clips[0].translation.offsets.tolist() == [0, 2]
    assert model.warnings == []
    assert_clean(model)
    play(any_world, model)


def test_zero_length_quaternions_are_dropped(any_world):
    model = model_of(builders.clip(3.0, name="walk", rotation={
        1: ([0, 1, 2, 3], [Q0, [0, 0, 0, 0], 1e-9 * Q90, Q90])}))
    sanitize_model(model)
    track = model.clips[0].rotation.track(1)
    assert track.times.tolist() == [0, 3]
    assert model.warnings == ["clip 'walk' rotation: dropped 2 keys with a zero-length "
                              "quaternion (norm < 1e-08) on joint 'spine' (2)"]
    _, q, _ = pose(model, 0, [1.5])
    assert same_angle(q[0, 1], Q45)
    assert_clean(model)
    play(any_world, model)


def test_unnormalised_quaternions_are_normalised(any_world):
    nearly = Q45 * (1 + 1e-13)                       # within 1e-12: left bit for bit
    model = model_of(builders.clip(2.0, name="walk", rotation={
        1: ([0, 1, 2], [2 * Q0, nearly, Q90 * (1 + 1e-4)]),
        2: ([0, 1], [[0, 0, 0, -1e200], [1e-7, 0, 0, 0]])}))     # no overflow
    sanitize_model(model)
    values = model.clips[0].rotation.track(1).values
    assert values[0].tolist() == [1, 0, 0, 0]
    assert values[1].tolist() == nearly.tolist()
    assert np.linalg.norm(values[2]) == pytest.approx(1, abs=1e-15)
    assert model.clips[0].rotation.track(2).values.tolist() == [[0, 0, 0, -1], [1, 0, 0, 0]]
    # only keys off by more than 1e-3 are reported: 2 * Q0 and both keys of 'head'
    assert model.warnings == ["clip 'walk' rotation: normalised 3 keys of non-unit length "
                              "(off by up to 1e+200) on joints 'spine' (1), 'head' (2)"]
    assert_clean(model)
    play(any_world, model)


# --- key order ---------------------------------------------------------------

def test_unsorted_keys_are_sorted_stably_then_deduplicated(any_world):
    model = model_of(builders.clip(2.0, name="walk", translation={
        0: ([1, 0, 2, 0], [[10, 0, 0], [20, 0, 0], [30, 0, 0], [40, 0, 0]]),
        1: ([0, 1], [[1, 0, 0], [1, 1, 0]])}))
    sanitize_model(model)
    root = model.clips[0].translation.track(0)
    # stable: (0, 20), (0, 40), (1, 10), (2, 30); then the last of the two at 0 s
    assert root.times.tolist() == [0, 1, 2]
    assert root.values[:, 0].tolist() == [40, 10, 30]
    assert model.clips[0].translation.track(1).values.tolist() == [[1, 0, 0], [1, 1, 0]]
    assert model.warnings == [
        "clip 'walk' translation: keys of joint 'root' were not in time order; sorted (stable)",
        "clip 'walk' translation: dropped 1 key with the same time as the next key on joint "
        "'root' (1); the last key of each run of equal times is kept"]
    assert_clean(model)
    play(any_world, model)


def test_duplicate_times_keep_the_last_key(any_world):
    model = model_of(builders.clip(2.0, name="walk",
                                   translation={0: ([0, 1, 1, 1, 2], [[0, 0, 0], [5, 0, 0], [6, 0, 0],
                                                                      [7, 0, 0], [9, 0, 0]]),
                                                3: ([0.5, 0.5], [[1, 0, 0], [2, 0, 0]])},
                                   rotation={1: ([0, 0, 2], [Q90, Q0, Q90])}))
    sanitize_model(model)
    clip = model.clips[0]
    root = clip.translation.track(0)
    assert root.times.tolist() == [0, 1, 2] and root.values[:, 0].tolist() == [0, 7, 9]
    assert clip.translation.track(3).values.tolist() == [[2, 0, 0]]   # one key left: constant
    assert clip.rotation.track(1).values.tolist() == [Q0.tolist(), Q90.tolist()]
    assert model.warnings == [
        "clip 'walk' translation: dropped 3 keys with the same time as the next key on joints "
        "'root' (2), 'tip' (1); the last key of each run of equal times is kept",
        "clip 'walk' rotation: dropped 1 key with the same time as the next key on joint "
        "'spine' (1); the last key of each run of equal times is kept"]
    t, q, _ = pose(model, 0, [0.5, 1.0, 1.5])
    assert t[:, 0, 0].tolist() == [3.5, 7, 8]
    assert t[:, 3].tolist() == [[2, 0, 0]] * 3
    assert same_angle(q[1, 1], Q45)
    assert_clean(model)
    play(any_world, model)


# --- durations and rates -----------------------------------------------------

KEYS_TO_2 = {0: ([0, 2], [[0, 0, 0], [1, 0, 0]])}


@pytest.mark.parametrize("duration, translation, expected, warning", [
    (0.0, KEYS_TO_2, 2.0, "duration 0 s is not usable; set to 2 s (the last key time)"),
    (-1.0, KEYS_TO_2, 2.0, "duration -1 s is not usable; set to 2 s (the last key time)"),
    (NAN, KEYS_TO_2, 2.0, "duration nan s is not usable; set to 2 s (the last key time)"),
    (INF, KEYS_TO_2, 2.0, "duration inf s is not usable; set to 2 s (the last key time)"),
    (-INF, KEYS_TO_2, 2.0, "duration -inf s is not usable; set to 2 s (the last key time)"),
    (NAN, None, 0.0, "duration nan s is not usable; set to 0 s (no key lies after 0)"),
    (-3.0, {0: ([-1.0, 0.0], [[0, 0, 0], [1, 0, 0]])}, 0.0,
     "duration -3 s is not usable; set to 0 s (no key lies after 0)"),
    (0.0, None, 0.0, None),                                      # a still clip: fine
    (0.0, {0: ([0.0], [[1, 2, 3]])}, 0.0, None),
    (1.0, KEYS_TO_2, 1.0, "the duration 1 s ends before the last key (2 s); keys after 1 s "
                          "are never played (kept)"),
    (2.0 - 1e-5, KEYS_TO_2, 2.0 - 1e-5, None),                   # rounding: not reported
    (5.0, KEYS_TO_2, 5.0, None),                                 # the last key is held
], ids=["zero", "negative", "nan", "inf", "-inf", "nan-no-keys", "negative-keys",
        "still", "still-key", "short", "rounding", "long"])
def test_durations(any_world, duration, translation, expected, warning):
    model = model_of(builders.clip(duration, name="walk", translation=translation))
    sanitize_model(model)
    assert model.clips[0].duration == expected
    assert model.warnings == ([f"clip 'walk': {warning}"] if warning else [])
    assert_clean(model)
    group = play(any_world, model)
    assert np.all(group.seconds[group.clip == 0] <= expected)


def test_defaulted_ticks_per_second_pass_untouched():
    clip = Clip(name="spin", duration=7.24, ticks_per_second=DEFAULT_TICKS_PER_SECOND,
                ticks_per_second_defaulted=True,
                translation=builders.tracks({0: ([0, 7.24], [[0, 0, 0], [1, 0, 0]])}, 3),
                rotation=TrackSet.empty(4), scale=TrackSet.empty(1))
    model = model_of(clip)
    sanitize_model(model)
    assert model.warnings == []
    assert (clip.ticks_per_second, clip.ticks_per_second_defaulted, clip.duration) == \
        (DEFAULT_TICKS_PER_SECOND, True, 7.24)


@pytest.mark.parametrize("tps", [0.0, -30.0, NAN, INF])
def test_unusable_ticks_per_second_become_the_default(any_world, tps):
    clip = builders.clip(1.0, name="walk", translation={0: ([0, 1], [[0, 0, 0], [1, 0, 0]])})
    clip.ticks_per_second = tps
    model = model_of(clip)
    sanitize_model(model)
    assert (clip.ticks_per_second, clip.ticks_per_second_defaulted) == (DEFAULT_TICKS_PER_SECOND, True)
    assert model.warnings == [f"clip 'walk': {tps:g} ticks per second is not usable; 25 used"]
    assert ClipLibrary(model).frame_seconds[0] == 1.0     # from the key spacing, not 1 / tps
    play(any_world, model)


# --- rest transforms ---------------------------------------------------------

def test_rest_transforms_are_repaired(any_world):
    skel = skeleton(rotations=[Q0, Q0, Q0, Q0], scales=[1.0, 1.0, 1.0, -1.0])   # tip: a mirror, kept
    skel.rest_translation[1] = [NAN, 1, 0]
    skel.rest_rotation[2] = [INF, 0, 0, 0]
    skel.rest_rotation[3] = [0, 0, 0, 0]
    skel.rest_rotation[0] = [0, 0, 0, 3]         # 180 degrees about z, not unit
    skel.rest_scale[1] = 0.0
    skel.rest_scale[2] = NAN
    skel.rest_matrix[0, 0, 0] = NAN
    skel.rest_nonuniform[0] = True
    skel.root_base[0, 1, 3] = INF
    model = model_of(skel=skel)
    sanitize_model(model)
    assert skel.rest_translation.tolist() == [[0, 0, 0], [0, 0, 0], [0, 1, 0], [0, 0, 1]]
    assert skel.rest_rotation.tolist() == [[0, 0, 0, 1], [1, 0, 0, 0], [1, 0, 0, 0], [1, 0, 0, 0]]
    assert skel.rest_scale.tolist() == [1, 1, 1, -1]
    assert np.array_equal(skel.rest_matrix, vqs.to_matrix((skel.rest_translation, skel.rest_rotation,
                                                           skel.rest_scale)))
    assert not skel.rest_nonuniform.any()
    assert np.array_equal(skel.root_base, np.tile(np.eye(4), (4, 1, 1)))
    assert model.warnings == [
        "joint 'spine': rest translation has NaN or inf; set to zero",
        "joints 'head', 'tip': rest rotation has NaN or inf or is zero-length; set to identity",
        "joint 'root': rest rotation was not unit length (off by up to 2); normalised",
        "joints 'spine', 'head': rest scale is zero, NaN or inf; set to 1",
        "joint 'root': rest matrix has NaN or inf; rebuilt from the rest translation, rotation and scale",
        "joint 'root': transform of the scene above the skeleton has NaN or inf; set to identity"]
    assert_clean(model)
    group = play(any_world, model)
    # root turned 180 degrees about z; spine at its origin; head and tip offset from it
    world = group.world[-1]                                        # a rest-pose character
    assert np.array_equal(np.round(world[:, :3, 3], 12) + 0.0, [[0, 0, 0], [0, 0, 0], [0, -1, 0], [0, 0, 1]])


# --- skeleton structure ------------------------------------------------------

@pytest.mark.parametrize("parents, problem", [
    ([-1, 1, 1, 1], "joint 'spine' (#1) is its own parent"),
    ([0, 0, 1, 1], "joint 'root' (#0) is its own parent"),
    ([-1, 0, 3, 1], "joint 'head' (#2) has parent #3, which comes after it"),
    ([-1, -2, 1, 1], "joint 'spine' (#1) has parent #-2, which is not a joint"),
    ([-1, 2, 3, 1], "joint 'spine' (#1) has parent #2, which comes after it"),
])
def test_parents_must_come_first(parents, problem):
    skel = skeleton()
    skel.parents = np.array(parents, dtype=np.int32)
    with pytest.raises(ModelError) as info:
        sanitize_model(model_of(skel=skel))
    assert info.value.source == "test"
    assert problem in str(info.value) and "parent-first" in str(info.value)


def test_parents_in_another_integer_type_are_accepted(any_world):
    skel = skeleton()
    skel.parents = skel.parents.astype(np.int64)
    model = model_of(walk(), skel=skel)
    sanitize_model(model)
    assert skel.parents.dtype == np.int32 and model.warnings == []
    play(any_world, model)


@pytest.mark.parametrize("breaks, problem", [
    (lambda m: setattr(m.skeleton, "rest_scale", np.ones(3)), "skeleton rest_scale has shape (3,)"),
    (lambda m: setattr(m.skeleton, "parents", np.zeros(4)), "parents must be integers"),
    (lambda m: setattr(m.clips[0].translation, "offsets", np.array([0, 2])),
     "clip 'walk' translation tracks: offsets must rise from 0 to the key count 3"),
    (lambda m: setattr(m.clips[0].rotation, "offsets", np.array([0, 1, 2])),
     "clip 'walk' rotation tracks: offsets must be 2 integers"),
    (lambda m: setattr(m.clips[0].scale, "values", np.ones((2, 3))),
     "clip 'walk' scale tracks: 2 key times need values of shape (2, 1)"),
])
def test_broken_layout_is_refused(breaks, problem):
    model = model_of(walk())
    breaks(model)
    with pytest.raises(ModelError, match=problem.replace("(", r"\(").replace(")", r"\)")):
        sanitize_model(model)


def test_duplicate_joint_names_are_kept_with_a_warning(any_world):
    model = model_of(walk(), skel=skeleton(names=["root", "arm", "arm", "root"]))
    sanitize_model(model)
    assert model.skeleton.names == ["root", "arm", "arm", "root"]
    assert model.warnings == ["duplicate joint names 'root' (2 joints), 'arm' (2 joints): kept; "
                              "assimp binds channels and bones to the first node of a name"]
    sanitize_model(model)
    assert len(model.warnings) == 1
    play(any_world, model)


def test_tracks_of_missing_joints_are_dropped(any_world):
    model = model_of(builders.clip(1.0, name="walk", translation={
        -1: ([0], [[1, 1, 1]]), 0: ([0, 1], [[0, 0, 0], [1, 0, 0]]), 7: ([0, 1], [[2, 0, 0], [3, 0, 0]])}))
    sanitize_model(model)
    assert model.clips[0].translation.joints.tolist() == [0]
    assert model.clips[0].translation.times.tolist() == [0, 1]
    assert model.warnings == ["clip 'walk' translation: dropped 2 tracks of joint index #-1, #7 "
                              "(the skeleton has 4 joints)"]
    assert_clean(model)
    play(any_world, model)


def test_second_track_of_a_joint_is_dropped(any_world):
    tracks = TrackSet(np.array([1, 0, 1], np.int32), np.array([0, 2, 3, 5]),
                      np.array([0, 1, 0, 0, 1.0]), np.array([Q0, Q90, Q90, Q90, Q0]))
    model = model_of(Clip("walk", 1.0, 25.0, False, TrackSet.empty(3), tracks, TrackSet.empty(1)))
    sanitize_model(model)
    assert model.clips[0].rotation.joints.tolist() == [1, 0]
    assert model.clips[0].rotation.offsets.tolist() == [0, 2, 3]
    assert model.warnings == ["clip 'walk' rotation: dropped 1 second track of joint 'spine' "
                              "(the first track is used)"]
    assert_clean(model)
    play(any_world, model)


def test_zero_and_negative_scale_keys_are_kept_with_one_warning_per_clip(any_world):
    scale = {1: ([0, 1], [[1.0], [0.0]]), 2: ([0, 0.5, 1], [[-1.0], [2.0], [-2.0]])}
    model = model_of(builders.clip(1.0, name="walk", scale=scale),
                     builders.clip(1.0, name="run", scale={3: ([0], [[0.0]])}))
    sanitize_model(model)
    assert model.clips[0].scale.values[:, 0].tolist() == [1, 0, -1, 2, -2]
    assert model.warnings == [
        "clip 'walk' scale: kept 3 keys with a zero or negative scale (the joint collapses or "
        "mirrors) on joints 'spine' (1), 'head' (2)",
        "clip 'run' scale: kept 1 key with a zero or negative scale (the joint collapses or "
        "mirrors) on joint 'tip' (1)"]
    group = play(any_world, model)
    assert np.all(np.isfinite(group.world))


# --- idempotence, determinism, the cached library ------------------------------

def messy_model():
    skel = skeleton(names=["root", "spine", "spine", "tip"])
    skel.rest_translation[3] = INF
    skel.rest_scale[2] = 0.0
    clips = [
        builders.clip(NAN, name="walk",
                      translation={0: ([2, NAN, 0, 1, 1], [[2, 0, 0], [0, 0, 0], [0, 0, 0], [1, 0, 0],
                                                           [1.5, 0, 0]]), 9: ([0], [[0, 0, 0]])},
                      rotation={1: ([0, 1, 2], [2 * Q0, [0, 0, 0, 0], [NAN, 1, 0, 0]])},
                      scale={2: ([0, 3], [[0.0], [1.0]])}),
        builders.clip(0.5, name="run", rotation={3: ([0, 1], [Q0, Q90])}),
    ]
    return builders.model(skel, clips)


def snapshot(model):
    skel = model.skeleton
    out = [skel.parents, skel.rest_translation, skel.rest_rotation, skel.rest_scale, skel.rest_matrix,
           skel.root_base, skel.rest_nonuniform]
    for clip in model.clips:
        for kind in KINDS:
            tracks = clip.tracks(kind)
            out += [tracks.joints, tracks.offsets, tracks.times, tracks.values]
    return out


def test_idempotent_and_deterministic(any_world):
    model = messy_model()
    attach(model, object())
    sanitize_model(model)
    assert attached(model) is None                   # packed from the old data: dropped
    warnings = list(model.warnings)
    assert len(warnings) == 13
    assert "joint 'spine' #2: rest scale is zero, NaN or inf; set to 1" in warnings
    first = snapshot(model)
    timing = [(c.duration, c.ticks_per_second, c.ticks_per_second_defaulted) for c in model.clips]
    assert timing == [(3.0, 25.0, False), (0.5, 25.0, False)]
    library = object()
    attach(model, library)
    sanitize_model(model)
    assert model.warnings == warnings                # nothing new the second time
    assert [(c.duration, c.ticks_per_second, c.ticks_per_second_defaulted) for c in model.clips] == timing
    assert attached(model) is library                # nothing changed either
    assert all(a is b for a, b in zip(first, snapshot(model)))
    again = sanitize_model(messy_model())
    assert again.warnings == warnings
    assert all(np.array_equal(a, b, equal_nan=True) and a.dtype == b.dtype
               for a, b in zip(first, snapshot(again)))
    assert_clean(model)
    forget(model)
    play(any_world, model)


# --- real files ----------------------------------------------------------------

@pytest.mark.parametrize("name", ["BVH/01_01.bvh", "FBX/animation_with_skeleton.fbx", "X/BCN_Epileptic.X"])
def test_real_files_are_unchanged(models, name):
    from game.io.load import load_model
    model = load_model(os.path.join(models, name))
    loader_warnings = list(model.warnings)
    before = [a.copy() for a in snapshot(model)]
    timing = [(c.duration, c.ticks_per_second, c.ticks_per_second_defaulted) for c in model.clips]
    library = attached(model)
    clip_times = [np.linspace(-0.5, c.duration + 0.5, 23) for c in model.clips]
    # no cross-check: the numpy reference sampler disagrees with the kernel
    # on BCN_Epileptic.X (uneven rotation tracks beside single-key ones)
    poses = [pose(model, k, times, cross_check=False) for k, times in enumerate(clip_times)]
    sanitize_model(model)
    assert model.warnings == loader_warnings
    if library is not None:
        assert attached(model) is library
    after = snapshot(model)
    assert all(np.array_equal(a, b) and a.dtype == b.dtype for a, b in zip(before, after))
    assert [(c.duration, c.ticks_per_second, c.ticks_per_second_defaulted) for c in model.clips] == timing
    for k, times in enumerate(clip_times):
        for before_sampler, after_sampler in zip(poses[k], pose(model, k, times, cross_check=False)):
            for a, b in zip(before_sampler, after_sampler):
                assert np.array_equal(a, b)
    assert_clean(model)


# --- large inputs ----------------------------------------------------------------

def big_model(parents, keys=12, seed=7):
    """Random rest offsets, two clips with translation and rotation tracks on
    every joint and scale tracks on every tenth, with a few broken keys."""
    rng = np.random.default_rng(seed)
    count = len(parents)
    skel = builders.skeleton(parents, rng.normal(size=(count, 3)),
                             rotations=rng.normal(size=(count, 4)))
    clips = []
    for c in range(2):
        times = np.tile(np.arange(keys) / 10.0, count)
        offsets = np.arange(count + 1, dtype=np.int64) * keys
        joints = np.arange(count, dtype=np.int32)
        t = TrackSet(joints, offsets, times.copy(), rng.normal(size=(count * keys, 3)))
        q = TrackSet(joints, offsets, times.copy(), rng.normal(size=(count * keys, 4)))
        few = joints[::10]
        s = TrackSet(few, np.arange(len(few) + 1, dtype=np.int64) * 2,
                     np.tile([0.0, 1.0], len(few)), rng.uniform(0.5, 2, size=(2 * len(few), 1)))
        broken = rng.choice(count * keys, size=50, replace=False)
        t.times[broken[:10]] = NAN
        t.values[broken[10:20], 1] = INF
        t.times[broken[20:30]] = 0.35                     # out of time order
        q.values[broken[30:40]] = 0.0
        q.times[broken[40:50]] = q.times[np.minimum(broken[40:50] + 1, count * keys - 1)]   # equal
        clips.append(Clip(f"clip{c}", 1.1, 10.0, False, t, q, s))
    return builders.model(skel, clips, source="big")


def random_tree(count, seed=3):
    rng = np.random.default_rng(seed)
    parents = np.floor(rng.random(count) * np.arange(count)).astype(np.int32)
    parents[rng.random(count) < 0.01] = -1
    parents[0] = -1
    return parents


@pytest.mark.parametrize("shape", ["flat", "random"])
def test_ten_thousand_joints(any_world, shape):
    count = 10_000
    parents = np.zeros(count, np.int32) if shape == "flat" else random_tree(count)
    parents[0] = -1
    model = big_model(parents)
    sanitize_model(model)
    assert_clean(model)
    # aggregated: a handful of warnings, each of bounded length, not one per key
    assert 6 <= len(model.warnings) <= 2 * 3 * 8
    assert all(len(w) < 400 for w in model.warnings)
    assert sum("and " in w and " more" in w for w in model.warnings) >= 1
    play(any_world, model, spawns=[(0.0, 1.0, True), (0.5, -1.5, False)],
         steps=[0.0, 0.3, 5.0, 0.0])


def chain_model(depth):
    """A straight chain: root at the origin, then ``depth`` joints each one
    unit along x from its parent.  The root moves 0 -> 10 along x over 1 s;
    every other joint has a rotation track of identity keys (one is NaN)."""
    count = depth + 1
    offsets = np.zeros((count, 3))
    offsets[1:, 0] = 1.0
    skel = builders.skeleton(np.arange(-1, depth, dtype=np.int32), offsets)
    rotation = {j: ([0.0, 0.5, 1.0], [Q0, Q0, Q0]) for j in range(1, count)}
    rotation[depth // 2] = ([0.0, 0.5, 1.0], [Q0, [NAN] * 4, Q0])
    clip = builders.clip(1.0, name="slide", translation={0: ([0, 1], [[0, 0, 0], [10, 0, 0]])},
                         rotation=rotation)
    return builders.model(skel, [clip], source="chain")


def test_thousand_deep_chain_propagates_exactly(any_world):
    depth = 1000
    model = chain_model(depth)
    sanitize_model(model)
    assert model.warnings == [f"clip 'slide' rotation: dropped 1 key with a NaN or infinite value "
                              f"on joint 'j{depth // 2}' (1)"]
    assert_clean(model)
    any_world.spawn(model, clip=1)                                     # rest pose
    any_world.spawn(model, clip=0, seconds=0.5, speed=0.0)
    group = next(iter(any_world.store))
    for dt in (0.0, 0.25):
        group.world[:] = np.nan
        any_world.step(dt)
        assert group.world[0, depth, :3, 3].tolist() == [1000, 0, 0]
        assert group.world[1, depth, :3, 3].tolist() == [1005, 0, 0]
        assert group.world[1, :, 0, 3].tolist() == [5 + j for j in range(depth + 1)]
    play(any_world, model, spawns=[(0.0, -1.0, True)], steps=[0.0, 0.6, 2.0])
