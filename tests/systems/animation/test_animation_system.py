"""Animation system: playback advance and keyframe sampling.

Skeleton used here (rest offsets in brackets)::

    j0  root [0, 0, 0]
    |
    j1  [1, 0, 0]
    |  \\
    j2  j3     j2 [0, 1, 0], j3 [0, 0, 1] (end sites)

Clip "walk", 2 s: j0 translation x keys (0.5 s: 1, 1.0 s: 3, 2.0 s: 7);
j1 rotation keys about z (0 s: 0 deg, 1 s: +90 deg stored as -q);
j2 scale keys (0 s: 1, 2 s: 3).
"""
import numpy as np
import pytest

from game.anim import clock, kernels
from game.anim.clip_library import ClipLibrary

import builders

Q0 = builders.axis_angle([0, 0, 1], 0)
Q90 = builders.axis_angle([0, 0, 1], 90)


def make_model():
    skel = builders.skeleton([-1, 0, 1, 1], [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    walk = builders.clip(
        2.0, name="walk",
        translation={0: ([0.5, 1.0, 2.0], [[1, 0, 0], [3, 0, 0], [7, 0, 0]])},
        rotation={1: ([0.0, 1.0], [Q0, -Q90])},
        scale={2: ([0.0, 2.0], [[1.0], [3.0]])})
    return builders.model(skel, [walk])


def sample(reference, seconds):
    library = ClipLibrary(make_model())
    n = len(seconds)
    t, q, s = np.full((n, 4, 3), np.nan), np.full((n, 4, 4), np.nan), np.full((n, 4), np.nan)
    seconds = np.asarray(seconds, dtype=np.float64)
    if reference:
        library.sample_into(0, seconds, t, q, s)
    else:
        kernels.sample_into(library, 0, seconds, t, q, s)
    return t, q, s


# time, j0 x, j1 angle about z (degrees), j2 scale
TABLE = [
    (-0.2, 1.0, 0.0, 1.0),       # before every key: hold the first key
    (0.0, 1.0, 0.0, 1.0),
    (1e-9, 1.0, 9e-8, 1.0 + 1e-9),
    (0.5, 1.0, 45.0, 1.5),       # on j0's first key
    (0.75, 2.0, 67.5, 1.75),     # between keys
    (1.0, 3.0, 90.0, 2.0),       # on a key
    (1.5, 5.0, 90.0, 2.5),
    (2.0 - 1e-9, 7.0 - 4e-9, 90.0, 3.0 - 1e-9),   # just before the end
    (2.0, 7.0, 90.0, 3.0),       # at the end
    (2.5, 7.0, 90.0, 3.0),       # past the end: hold the last key
]


@pytest.mark.parametrize("reference", [False, True], ids=["kernel", "numpy"])
def test_sampling_table(reference):
    times = [row[0] for row in TABLE]
    t, q, s = sample(reference, times)
    rotation_tol = 1e-12 if reference else 1e-7      # the kernels read float32 keys
    for k, (_, x, angle, scale) in enumerate(TABLE):
        assert t[k, 0] == pytest.approx([x, 0, 0], abs=1e-12)
        expected = builders.axis_angle([0, 0, 1], angle)
        assert min(np.abs(q[k, 1] - expected).max(), np.abs(q[k, 1] + expected).max()) < rotation_tol
        assert s[k, 2] == pytest.approx(scale, abs=1e-12)
        # untouched joints hold their rest values
        assert t[k, 2] == pytest.approx([0, 1, 0]) and t[k, 3] == pytest.approx([0, 0, 1])
        assert np.allclose(q[k, [0, 2, 3]], Q0)
    assert np.all(np.isfinite(t)) and np.all(np.isfinite(q)) and np.all(np.isfinite(s))


def test_kernel_matches_numpy_on_dense_times():
    times = np.linspace(-1, 3, 401)
    a = sample(False, times)
    b = sample(True, times)
    for x, y in zip(a, b):
        assert np.allclose(x, y, atol=1e-12)


def test_uneven_keys_use_search():
    """Keys at irregular times (one cluster, one gap) are located exactly."""
    skel = builders.skeleton([-1], [[0, 0, 0]])
    times = [0.0, 0.01, 0.02, 0.03, 5.0, 5.5, 10.0]
    values = [[x, 0, 0] for x in range(len(times))]
    m = builders.model(skel, [builders.clip(10.0, translation={0: (times, values)})])
    library = ClipLibrary(m)
    query = np.array([0.015, 0.03, 2.5, 5.25, 7.75, 10.0])
    expected = [1.5, 3.0, 3 + 2.47 / 4.97, 4.5, 5.5, 6.0]   # 2.5 s lies in the 0.03-5.0 gap
    for reference in (False, True):
        t = np.full((6, 1, 3), np.nan)
        q, s = np.full((6, 1, 4), np.nan), np.full((6, 1), np.nan)
        (library.sample_into if reference else
         (lambda *a: kernels.sample_into(library, *a)))(0, query, t, q, s)
        assert t[:, 0, 0] == pytest.approx(expected, abs=1e-12)


def spawn(world, seconds, speed=1.0, loop=True, playing=True):
    character = world.spawn(make_model(), seconds=seconds, speed=speed, loop=loop)
    import esper

    from components.character.playback import Playback
    playback = esper.component_for_entity(character, Playback)
    playback.playing = playing
    return playback


@pytest.mark.parametrize("start, speed, dt, loop, expected", [
    (0.0, 1.0, 0.25, True, 0.25),
    (1.5, 1.0, 0.5, True, 0.0),      # loop wraps at exactly the duration
    (1.5, 1.0, 0.75, True, 0.25),
    (0.5, -1.0, 0.75, True, 1.75),   # negative speed wraps backwards
    (0.0, -1.0, 2.0, True, 0.0),
    (1.5, 1.0, 1.0, False, 2.0),     # clamp holds the end
    (0.5, -1.0, 1.0, False, 0.0),    # and the start
    (0.5, 2.0, 0.25, True, 1.0),     # speed scales dt
    (0.5, 0.0, 0.25, True, 0.5),
])
def test_playback_advance(world, start, speed, dt, loop, expected):
    playback = spawn(world, start, speed, loop)
    world.step(dt)
    assert playback.seconds == pytest.approx(expected, abs=1e-12)


def test_paused_character_does_not_advance(world):
    playback = spawn(world, 0.5, playing=False)
    world.step(0.25)
    assert playback.seconds == 0.5


def test_outputs_poisoned_before_each_step_are_all_written(world):
    spawn(world, 0.3)
    group = next(iter(world.store))
    for dt in (0.0, 0.1, 1.7, 0.5):
        for array in (group.local_t, group.local_q, group.local_s, group.world):
            array[:] = np.nan
        world.step(dt)
        for array in (group.local_t, group.local_q, group.local_s, group.world):
            assert np.all(np.isfinite(array))


def test_sampled_values_through_the_world(world):
    import esper

    from components.character.playback import Character
    from components.character.transform import Transform
    playback = spawn(world, 0.75, playing=False)
    world.step(0.0)
    character = next(e for e, _ in esper.get_component(Character))
    joints = esper.component_for_entity(character, Character).joints
    assert esper.component_for_entity(joints[0], Transform).translation == pytest.approx([2, 0, 0])
    assert esper.component_for_entity(joints[2], Transform).scale == pytest.approx(1.75)
    assert playback.seconds == 0.75


def test_mixed_clips_in_one_group(world):
    """Characters on different clips (and the rest pose) in one group."""
    model = make_model()
    model.clips.append(builders.clip(1.0, name="still", translation={0: ([0.0], [[9, 9, 9]])}))
    world.spawn(model, clip=0, seconds=1.5)
    world.spawn(model, clip=1)
    world.spawn(model, clip=2)                 # the rest pose
    world.step(0.0)
    group = next(iter(world.store))
    assert group.local_t[:, 0] == pytest.approx(np.array([[5, 0, 0], [9, 9, 9], [0, 0, 0]]))


def test_animation_runs_before_hierarchy(world):
    assert world.system_order() == ["AnimationSystem", "HierarchySystem"]


def test_numpy_and_kernel_agree_on_a_real_file_with_uneven_tracks(models):
    """BCN_Epileptic.X mixes uneven and single-key tracks of the same kind."""
    import os

    from game.io.load import load_model
    model = load_model(os.path.join(models, "X/BCN_Epileptic.X"))
    library = ClipLibrary.for_model(model)
    assert any(t.uneven.any() for t in library.animated[0])
    times = np.linspace(-0.5, 3.8, 47)
    n, count = len(times), model.skeleton.count
    outputs = []
    for reference in (True, False):
        t, q, s = np.full((n, count, 3), np.nan), np.full((n, count, 4), np.nan), np.full((n, count), np.nan)
        if reference:
            library.sample_into(0, times, t, q, s)
        else:
            kernels.sample_into(library, 0, times, t, q, s)
        outputs.append((t, q, s))
    for a, b in zip(*outputs):
        assert np.allclose(a, b, atol=1e-12)


def test_compiled_advance_matches_the_numpy_advance():
    """Random speeds (incl. negative and zero), loop and clamp, pauses, seeks
    and clip switches: the kernel's clock is the numpy clock, step for step."""
    from game.anim.pose_store import CharacterGroup
    model = make_model()
    library = ClipLibrary(model)
    rng = np.random.default_rng(5)
    groups = [CharacterGroup(model, library) for _ in range(2)]
    for k in range(64):
        args = dict(clip=int(rng.integers(0, 2)), seconds=float(rng.uniform(0, 2)),
                    speed=float(rng.choice([-2.0, -0.5, 0.0, 1.0, 1.7])),
                    playing=bool(rng.random() < 0.8), loop=bool(rng.random() < 0.6))
        for group in groups:
            group.add(**args)
    for step in range(300):
        dt = 1 / 120 if step < 200 else 1 / 60          # a dt change re-anchors every row
        if step % 17 == 0:                               # the keys: seek, speed, pause, clip
            row = int(rng.integers(0, 64))
            change = {"seconds": float(rng.uniform(0, 2)), "speed": float(rng.uniform(-2, 2)),
                      "playing": not groups[0].playing[row], "clip": 1 - int(groups[0].clip[row])}
            name = list(change)[step % 4]
            for group in groups:
                getattr(group, name)[row] = change[name]
        clock.advance(groups[0], dt, reference=False)
        clock.advance(groups[1], dt, reference=True)
        assert np.array_equal(groups[0].seconds, groups[1].seconds), step
    assert np.all((groups[0].seconds >= 0) & (groups[0].seconds <= 2.0))


def test_aligned_and_per_track_kernels_agree_on_the_cmu_clip():
    """01_01.bvh's tracks share one uniform grid, so the frame-major kernels
    run; the per-track kernels and the numpy sampler give the same poses."""
    import os

    from game.io.load import load_model
    model = load_model(os.path.join(os.path.dirname(__file__), "..", "..", "..", "assets", "models", "01_01.bvh"))
    library = ClipLibrary(model)
    tracks_t, tracks_q, _ = library.animated[0]
    assert tracks_q.frames is not None and tracks_q.packed is None
    seconds = np.linspace(-0.5, model.clips[0].duration + 0.5, 997)
    shape = (len(seconds), model.skeleton.count)
    aligned = np.zeros(shape + (4,))
    kernels.sample_rotations_aligned(seconds, *kernels._aligned_args(tracks_q), aligned)
    per_track = np.zeros(shape + (4,))
    args = kernels._track_args(tracks_q)[:-1] + (tracks_q._records(4),)
    kernels.sample_rotations(seconds, *args, per_track)
    t, q, s = library.sample(0, seconds)
    rows = tracks_q.joints
    assert np.abs(aligned[:, rows] - q[:, rows]).max() < 1e-6
    assert np.abs(per_track[:, rows] - q[:, rows]).max() < 1e-6
    moved = np.zeros(shape + (3,))
    kernels.sample_vectors_aligned(seconds, 3, *kernels._aligned_args(tracks_t), moved)
    assert np.abs(moved[:, tracks_t.joints] - t[:, tracks_t.joints]).max() < 1e-4 * np.abs(t).max()


def test_at_key_times_the_kernels_return_the_keys_as_stored():
    """On a key the aligned kernel gives that key itself, not the negated end
    of the pair before it (same rotation, but the inspector shows the sign)."""
    import os

    from game.io.load import load_model
    model = load_model(os.path.join(os.path.dirname(__file__), "..", "..", "..", "assets", "models", "01_01.bvh"))
    library = ClipLibrary(model)
    tracks = library.animated[0][1]
    seconds = tracks.times[tracks.start[0] + 1:tracks.hi[0] + 1].copy()     # interior keys
    out = np.zeros((len(seconds), model.skeleton.count, 4))
    kernels.sample_rotations_aligned(seconds, *kernels._aligned_args(tracks), out)
    _, q, _ = library.sample(0, seconds)
    assert np.abs(out[:, tracks.joints] - q[:, tracks.joints]).max() < 1e-9
