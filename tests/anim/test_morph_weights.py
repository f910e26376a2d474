"""Morph target weights: packed per clip, sampled for every character with the joints.

The model used here: one joint ``j0`` and two meshes on it, four morph slots::

    mesh "face" (slots 0, 1, 2)      mesh "hat" (slot 3)
      0 "smile"  default 0.25          3 "tall"  default 0.0
      1 "blink"  default 0.0
      2 "frown"  default 0.5

Clip "talk", 2 s: slot 0 keys 0.5 s: 0.0, 1.0 s: 1.0, 1.5 s: 0.5 (holds 0
before 0.5 s and 0.5 after 1.5 s); slot 1 one key 0.75 (constant); slot 2
no track (its default 0.5); slot 3 keys 0 s: 0.25, 2 s: 1.0.
Clip "still", 1 s: only slot 1, keys 0 s: 1.0, 1 s: 0.0 (the others hold their defaults).
Every key value is exact in float32, so the kernels (float32 keys) give the
keys exactly too.
"""
import numpy as np
import pytest

from game.anim import crossfade, posing
from game.anim.clip_library import ClipLibrary
from game.anim.pose_store import CharacterGroup
from game.app.world import World
from game.core.model import Mesh

import builders

BACKENDS = pytest.mark.parametrize("reference", [False, True], ids=["kernel", "numpy"])
DEFAULTS = [0.25, 0.0, 0.5, 0.0]
STEP = 1 / 120


def mesh(name, targets, defaults, node_joint=0):
    """A triangle with ``targets`` morph targets (distinct deltas)."""
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    deltas = np.stack([np.full((3, 3), t + 1.0, np.float32) for t in range(len(targets))])
    return Mesh(name, vertices, np.tile(np.float32([0, 0, 1]), (3, 1)), None,
                np.array([[0, 1, 2]], np.uint32), 0, name, node_joint, np.eye(4),
                np.zeros(0, np.int32), np.zeros((0, 4, 4)), np.zeros(0, np.uint32),
                np.zeros(0, np.int32), np.zeros(0, np.float32), morph_names=list(targets),
                morph_positions=deltas, morph_normals=np.zeros_like(deltas),
                morph_defaults=np.asarray(defaults, np.float32))


def make_model():
    skel = builders.skeleton([-1], [[0, 0, 0]])
    talk = builders.clip(2.0, name="talk", translation={0: ([0.0, 2.0], [[0, 0, 0], [2, 0, 0]])})
    talk.weights = builders.tracks({0: ([0.5, 1.0, 1.5], [0.0, 1.0, 0.5]), 1: ([0.3], [0.75]),
                                    3: ([0.0, 2.0], [0.25, 1.0])}, 1)
    still = builders.clip(1.0, name="still")
    still.weights = builders.tracks({1: ([0.0, 1.0], [1.0, 0.0])}, 1)
    model = builders.model(skel, [talk, still])
    model.meshes = [mesh("face", ["smile", "blink", "frown"], DEFAULTS[:3]), mesh("hat", ["tall"], [0.0])]
    return model


def expected(clip, seconds):
    """(n, 4) weights by direct interpolation of the keys (np.interp holds the ends)."""
    t = np.atleast_1d(np.asarray(seconds, np.float64))
    out = np.tile(DEFAULTS, (len(t), 1))
    if clip == 0:
        out[:, 0] = np.interp(t, [0.5, 1.0, 1.5], [0.0, 1.0, 0.5])
        out[:, 1] = 0.75
        out[:, 3] = np.interp(t, [0.0, 2.0], [0.25, 1.0])
    elif clip == 1:
        out[:, 1] = np.interp(t, [0.0, 1.0], [1.0, 0.0])
    return out


def sample(reference, clip, seconds, dtype=np.float64):
    """Weights of characters posed at ``seconds`` of ``clip``; poisoned first."""
    model = make_model()
    group = CharacterGroup(model, ClipLibrary(model), dtype)
    for t in seconds:
        group.add(clip, t, playing=False)
    group.weights[:] = np.inf                       # a value never written cannot pass
    posing.pose(group, reference=reference)
    return group.weights.copy()


# time, slot 0, slot 3
TABLE = [
    (-1.0, 0.0, 0.25),        # before every key: hold the first key
    (0.0, 0.0, 0.25),
    (0.25, 0.0, 0.34375),     # before slot 0's first key
    (0.5, 0.0, 0.4375),       # on slot 0's first key
    (0.75, 0.5, 0.53125),     # halfway: the average
    (1.0, 1.0, 0.625),        # on a middle key
    (1.25, 0.75, 0.71875),
    (1.5, 0.5, 0.8125),       # on slot 0's last key
    (1.75, 0.5, 0.90625),     # after it: hold
    (2.0, 0.5, 1.0),          # on slot 3's last key (the clip's end)
    (3.0, 0.5, 1.0),          # past the end: hold
]


@BACKENDS
def test_sampling_table_is_exact_on_keys_and_halfway(reference):
    times = [row[0] for row in TABLE]
    weights = sample(reference, 0, times)
    assert weights[:, 0].tolist() == [row[1] for row in TABLE]
    assert weights[:, 3].tolist() == [row[2] for row in TABLE]
    assert np.all(weights[:, 1] == 0.75)            # a single key is constant
    assert np.all(weights[:, 2] == 0.5)             # no track: the mesh default


@BACKENDS
def test_dense_times_match_direct_interpolation(reference):
    times = np.linspace(-0.5, 2.5, 301)
    tolerance = 1e-12 if reference else 1e-7          # the kernels read float32 keys
    assert np.allclose(sample(reference, 0, times), expected(0, times), rtol=0, atol=tolerance)
    assert np.allclose(sample(reference, 1, times), expected(1, times), rtol=0, atol=tolerance)


def test_both_backends_agree():
    times = np.linspace(-0.5, 2.5, 997)
    for clip in (0, 1, 2):
        for dtype in (np.float32, np.float64):
            a, b = sample(False, clip, times, dtype), sample(True, clip, times, dtype)
            assert np.allclose(a, b, rtol=0, atol=1e-6)


@BACKENDS
def test_the_rest_pose_shows_the_defaults(reference):
    rest = ClipLibrary(make_model()).clip_count
    assert sample(reference, rest, [0.0, 1.0]).tolist() == [DEFAULTS, DEFAULTS]


@BACKENDS
def test_characters_on_different_clips_each_get_their_clip(reference):
    model = make_model()
    group = CharacterGroup(model, ClipLibrary(model))
    rows = [(0, 0.75), (1, 0.25), (2, 0.5), (0, 1.25), (1, 1.0)]
    for clip, t in rows:
        group.add(clip, t, playing=False)
    group.weights[:] = np.nan
    posing.pose(group, reference=reference)
    want = np.array([expected(c, t)[0] for c, t in rows])
    assert np.allclose(group.weights, want, rtol=0, atol=1e-7)


def test_a_model_without_morphs_has_no_weights():
    model = builders.model(builders.skeleton([-1], [[0, 0, 0]]),
                           [builders.clip(1.0, translation={0: ([0, 1], [[0, 0, 0], [1, 0, 0]])})])
    library = ClipLibrary(model)
    assert library.morph_count == 0 and len(library.weight_tracks[0].joints) == 0
    group = posing.pose_at(model, 0, [0.0, 0.5])
    assert group.weights.shape == (2, 0) and group.fade_w.shape == (2, 0)


def test_library_packs_each_clip_once():
    library = ClipLibrary(make_model())
    assert library.morph_count == 4
    assert library.weight_tracks[0].joints.tolist() == [0, 3]        # two or more keys
    assert library.weight_constant[0].tolist() == [0.25, 0.75, 0.5, 0.0]
    assert library.weight_tracks[1].joints.tolist() == [1]
    assert library.weight_constant[2].tolist() == DEFAULTS           # the rest pose
    assert len(library.weight_tracks[2].joints) == 0
    assert library.sample_weights(0, 0.75).tolist() == [[0.5, 0.75, 0.5, 0.53125]]
    assert library.sample_weights(2, [0.0, 9.0]).tolist() == [DEFAULTS, DEFAULTS]


@pytest.fixture(params=[False, True], ids=["kernel", "numpy"])
def reference(request):
    return request.param


def test_a_crowd_each_at_its_time(reference):
    """Six characters at their own phases and speeds, stepped by the real
    systems: each row has its own clip time's weights, every step."""
    world = World(reference=reference)
    try:
        model = make_model()
        starts, speeds = [0.0, 0.4, 0.75, 1.1, 1.6, 1.9], [1.0, 0.5, 2.0, -1.0, 1.0, 0.25]
        for t, v in zip(starts, speeds):
            world.spawn(model, 0, seconds=t, speed=v)
        group = world.store.group_for(model)
        assert np.allclose(group.weights, expected(0, starts), atol=1e-7)   # posed at spawn
        for _ in range(50):
            group.weights[:] = np.nan
            world.step(STEP)
            assert np.allclose(group.weights, expected(0, group.seconds), rtol=0, atol=1e-7)
        assert len(np.unique(group.weights[:, 3])) == 6
    finally:
        world.close()


def test_loop_wraps_the_weights(reference):
    world = World(reference=reference)
    try:
        model = make_model()
        world.spawn(model, 0, seconds=1.75, loop=True)
        group = world.store.group_for(model)
        world.step(0.5)                                # 1.75 + 0.5 wraps to 0.25
        assert group.seconds[0] == pytest.approx(0.25)
        assert group.weights[0].tolist() == pytest.approx([0.0, 0.75, 0.5, 0.34375], abs=1e-7)
        world.spawn(model, 0, seconds=1.75, loop=False)  # clamp mode holds the end
        world.step(0.5)
        assert group.weights[1].tolist() == pytest.approx([0.5, 0.75, 0.5, 1.0], abs=1e-7)
    finally:
        world.close()


def test_crossfade_blends_the_weights_with_the_joints_factor(reference):
    fade = 0.25
    world = World(reference=reference, crossfade=fade)
    try:
        model = make_model()
        entity = world.spawn(model, 0, seconds=1.0, speed=0.0)        # paused at slot 0 = 1.0
        group = world.store.group_for(model)
        world.step(STEP)
        shown = group.weights[0].copy()
        assert shown.tolist() == pytest.approx(expected(0, 1.0)[0].tolist())
        import esper

        from components.character.playback import Playback
        playback = esper.component_for_entity(entity, Playback)
        playback.clip, playback.seconds = 1, 0.5                      # switch: "still" at 0.5 s
        target = expected(1, 0.5)[0]
        for k in range(1, int(fade / STEP) + 3):
            world.step(STEP)
            assert np.array_equal(group.fade_w[0], shown)              # the weights shown at the switch
            w = crossfade.weight(min(k * STEP, fade), fade)
            assert np.allclose(group.weights[0], shown + (target - shown) * w, rtol=0, atol=1e-7)
            # the joints blend with the same factor: x runs 1.0 -> 0 (still has no track)
            assert group.local_t[0, 0, 0] == pytest.approx(1.0 * (1 - w), abs=1e-9)
        assert group.fade_duration[0] == 0.0
        assert np.allclose(group.weights[0], target, rtol=0, atol=1e-7)
    finally:
        world.close()


def test_the_rest_pose_key_fades_to_the_defaults(reference):
    world = World(reference=reference, crossfade=0.1)
    try:
        model = make_model()
        entity = world.spawn(model, 0, seconds=1.0, speed=0.0)
        group = world.store.group_for(model)
        import esper

        from components.character.playback import Playback
        esper.component_for_entity(entity, Playback).clip = group.library.clip_count
        for _ in range(int(0.1 / STEP) + 2):
            world.step(STEP)
        assert group.weights[0].tolist() == pytest.approx(DEFAULTS)
    finally:
        world.close()


def test_the_warm_up_covers_the_weight_kernels():
    """After warm.load, stepping morph characters (float32, several clips,
    the rest pose) compiles no new kernel signature (no stall on a frame)."""
    from game.anim import backend, warm
    try:
        warm.load()
        kernels = backend.require()
        names = ("sample_vectors", "sample_vectors_aligned", "fill_constant", "advance", "propagate")
        before = {name: len(getattr(kernels, name).signatures) for name in names}
        world = World(dtype=np.float32)
        try:
            model = make_model()
            for clip in (0, 1, 2, 0):
                world.spawn(model, clip, seconds=0.3)
            world.step(STEP)
        finally:
            world.close()
        assert {name: len(getattr(kernels, name).signatures) for name in names} == before
    finally:
        warm.reset()
