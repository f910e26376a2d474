"""Key reduction (game/anim/reduce.py): the world-space bound, measured here
independently of the module (pose_at, deform_mesh), on real files and on
small hand-built skeletons in the ozz-animation style.

The guarantee is stated at every key time of the clip and halfway between
consecutive ones; the checks at random times in between use a looser bound
(1.25 x the tolerance; the files here stay below 1.0 x).
"""
import dataclasses
import os

import numpy as np
import pytest

from game.anim import backend, reduce, skinning
from game.anim.posing import pose_at
from game.core.model import KINDS
from game.io.load import load_model

from builders import axis_angle, clip, model, skeleton
from model_files import model_path

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FILES = {name: os.path.join(ROOT, "assets", "models", name)
         for name in ("01_01.bvh", "Boxing_Toes.bvh", "animation_with_skeleton.fbx")}
PERCENTS = ("0.01%", "0.1%", "1%")
RANDOM_TIMES_BOUND = 1.25      # x tolerance, at random times between keys (not guaranteed there)


# --------------------------------------------------------------------------- fixtures

@pytest.fixture(scope="module")
def loaded():
    return {name: load_model(path) for name, path in FILES.items()}


@pytest.fixture(scope="module")
def reductions(loaded):
    """(file, percent) -> (tolerance, Reduction), each made once for the module."""
    cache = {}

    def get(name, percent):
        if (name, percent) not in cache:
            m = loaded[name]
            tolerance = reduce.parse_tolerance(percent, reduce.skeleton_size(m, 0))
            cache[name, percent] = tolerance, reduce.reduce_clip(m, 0, tolerance)
        return cache[name, percent]
    return get


# --------------------------------------------------------------------------- an independent measure

def noise(size):
    """Rounding allowance: float64 noise, or the compiled kernels' float32 keys when they are on."""
    return 1e-9 * max(size, 1.0) + (1e-5 * max(size, 1.0) if backend.ready() else 0.0)


def key_times(c):
    return np.unique(np.concatenate([c.tracks(k).times for k in KINDS + ("weights",)]))


def keys_and_midpoints(c):
    keys = key_times(c)
    return np.sort(np.concatenate([keys, 0.5 * (keys[1:] + keys[:-1])]))


def random_between_keys(c, count, seed):
    keys = key_times(c)
    rng = np.random.default_rng(seed)
    gap = rng.integers(0, len(keys) - 1, count)
    return keys[gap] + rng.random(count) * (keys[gap + 1] - keys[gap])


def worlds(m, index, reduced, times):
    """World matrices (n, J, 4, 4) of the original clip and of ``reduced``, by pose_at."""
    original = pose_at(m, index, times).world.copy()
    other = dataclasses.replace(m, clips=[reduced])
    return original, pose_at(other, 0, times).world.copy()


def skin_setup(m, index):
    """(skeleton size, skin distance, per visible joint local skin scale), from the
    definitions in reduce's module doc, written out again here."""
    visible = m.skeleton.visible_indices()
    keys = key_times(m.clips[index])
    at_keys = pose_at(m, index, keys).world[:, visible, :3, 3].reshape(-1, 3)
    size = float(np.linalg.norm(at_keys.max(0) - at_keys.min(0)))
    first = pose_at(m, index, keys[:1]).world[0]
    lengths = [np.linalg.norm(first[j, :3, 3] - first[m.skeleton.visible_parent(int(j)), :3, 3])
               for j in visible if m.skeleton.visible_parent(int(j)) >= 0]
    distance = max(float(np.median(lengths)) if lengths else 0.0, 0.01 * size) or 1.0
    scale = np.cbrt(np.abs(np.linalg.det(first[visible, :3, :3])))
    return size, distance, distance / np.where(scale > 0, scale, 1.0)


def joint_and_skin_error(m, index, reduced, times):
    """Largest distance of visible joints and their six skin points, over ``times``."""
    _, _, local = skin_setup(m, index)
    visible = m.skeleton.visible_indices()
    a, b = worlds(m, index, reduced, times)
    worst = np.linalg.norm(a[:, visible, :3, 3] - b[:, visible, :3, 3], axis=-1).max()
    for axis in range(3):
        for sign in (1.0, -1.0):
            point = np.zeros((len(visible), 4))             # in each joint's own frame
            point[:, axis], point[:, 3] = sign * local, 1.0
            pa = np.einsum("njik,jk->nji", a[:, visible, :3, :], point)
            pb = np.einsum("njik,jk->nji", b[:, visible, :3, :], point)
            worst = max(worst, np.linalg.norm(pa - pb, axis=-1).max())
    return float(worst)


def measured_vertex_ids(mesh):
    count = len(mesh.vertices)
    if count <= reduce.VERTICES_PER_MESH:
        return np.arange(count)
    return np.unique(np.linspace(0, count - 1, reduce.VERTICES_PER_MESH).round().astype(np.int64))


def vertex_error(m, index, reduced, times):
    """Largest distance of the measured vertices (deform_mesh), over ``times``."""
    a, b = worlds(m, index, reduced, times)
    worst = 0.0
    for mesh in m.meshes:
        if not (len(mesh.bone_joints) or mesh.node_joint >= 0):
            continue
        ids, influences = measured_vertex_ids(mesh), skinning.pack_weights(mesh)[:2]
        for row in range(len(times)):
            pa = skinning.deform_mesh(mesh, a[row], influences=influences)[0][ids]
            pb = skinning.deform_mesh(mesh, b[row], influences=influences)[0][ids]
            worst = max(worst, float(np.linalg.norm(pa - pb, axis=-1).max()))
    return worst


def some_times(times, count, also=()):
    """``count`` evenly spread of ``times`` and the times ``also``."""
    picked = times[np.unique(np.linspace(0, len(times) - 1, min(count, len(times))).round().astype(int))]
    return np.unique(np.concatenate([picked, np.asarray(also, float)]))


def assert_bound(m, index, tolerance, result, vertex_times=24):
    """The guarantee, measured here: joints and skin points at every key time and
    midpoint, vertices at some of them (and where the module saw its maximum)."""
    size = reduce.skeleton_size(m, index)
    times = keys_and_midpoints(m.clips[index])
    assert result.max_error <= tolerance
    assert joint_and_skin_error(m, index, result.clip, times) <= tolerance + noise(size)
    if m.meshes:
        sample = some_times(times, vertex_times, [result.time_of_max])
        assert vertex_error(m, index, result.clip, sample) <= tolerance + noise(size)


# --------------------------------------------------------------------------- the bound on real files

@pytest.mark.parametrize("percent", PERCENTS)
@pytest.mark.parametrize("name", sorted(FILES))
def test_the_bound_holds_at_every_key_time_and_midpoint(loaded, reductions, name, percent):
    tolerance, result = reductions(name, percent)
    m = loaded[name]
    assert_bound(m, 0, tolerance, result)
    error, when, what = reduce.measure_error(m, 0, result.clip)
    assert error == pytest.approx(result.max_error, rel=1e-12, abs=1e-15)
    assert (when, what) == (result.time_of_max, result.worst)
    assert result.keys_after <= result.keys_before
    assert result.tolerance == tolerance and result.seconds > 0


@pytest.mark.parametrize("name", sorted(FILES))
def test_random_times_between_keys_stay_near_the_bound(loaded, reductions, name):
    """Not guaranteed between measured times: a looser bound, honestly."""
    tolerance, result = reductions(name, "1%")
    m = loaded[name]
    times = random_between_keys(m.clips[0], 400, seed=3)
    assert joint_and_skin_error(m, 0, result.clip, times) <= RANDOM_TIMES_BOUND * tolerance


def test_coarser_tolerance_keeps_strictly_fewer_keys(reductions):
    counts = [reductions("01_01.bvh", p)[1].keys_after for p in PERCENTS]
    before = reductions("01_01.bvh", "1%")[1].keys_before
    assert before > counts[0] > counts[1] > counts[2]
    assert reductions("01_01.bvh", "1%")[1].ratio == pytest.approx(before / counts[2])


def test_reported_sizes_follow_their_definitions(loaded, reductions):
    for name in FILES:
        size, distance, _ = skin_setup(loaded[name], 0)
        result = reductions(name, "1%")[1]
        assert result.skeleton_size == pytest.approx(size, rel=1e-12)
        assert result.skin_distance == pytest.approx(distance, rel=1e-12)
        assert reduce.skeleton_size(loaded[name], 0) == pytest.approx(size, rel=1e-12)


@pytest.mark.parametrize("percent", PERCENTS)
@pytest.mark.parametrize("name", sorted(FILES))
def test_kept_keys_are_original_keys_in_order_with_both_ends(loaded, reductions, name, percent):
    source, result = loaded[name].clips[0], reductions(name, percent)[1]
    reduced = result.clip
    assert (reduced.name, reduced.duration, reduced.ticks_per_second, reduced.ticks_per_second_defaulted) == \
        (source.name, source.duration, source.ticks_per_second, source.ticks_per_second_defaulted)
    assert reduced.weights is source.weights
    for kind in KINDS:
        a, b = source.tracks(kind), reduced.tracks(kind)
        assert np.array_equal(a.joints, b.joints)
        assert result.kinds_before[kind] == len(a.times) and result.kinds_after[kind] == len(b.times)
        for k in range(len(a.joints)):
            ta, va = a.times[a.offsets[k]:a.offsets[k + 1]], a.values[a.offsets[k]:a.offsets[k + 1]]
            tb, vb = b.times[b.offsets[k]:b.offsets[k + 1]], b.values[b.offsets[k]:b.offsets[k + 1]]
            assert len(tb) >= 1 and np.all(np.diff(tb) > 0)
            where = np.searchsorted(ta, tb)
            assert np.array_equal(ta[where], tb) and np.array_equal(va[where], vb)    # a subset, untouched
            assert where[0] == 0                                                      # first key kept
            assert where[-1] == len(ta) - 1 or len(tb) == 1                           # last, unless collapsed
    latest = max(source.tracks(k).times.max() for k in KINDS if len(source.tracks(k).times))
    assert max(reduced.tracks(k).times.max() for k in KINDS if len(reduced.tracks(k).times)) == latest


def test_tracks_of_identical_keys_collapse_to_their_first_key(loaded, reductions):
    source, reduced = loaded["animation_with_skeleton.fbx"].clips[0], \
        reductions("animation_with_skeleton.fbx", "0.01%")[1].clip
    collapsed = 0
    for kind in KINDS:
        a, b = source.tracks(kind), reduced.tracks(kind)
        for k in range(len(a.joints)):
            values = a.values[a.offsets[k]:a.offsets[k + 1]]
            if len(values) > 1 and np.all(values == values[0]):
                assert b.offsets[k + 1] - b.offsets[k] == 1
                collapsed += 1
    assert collapsed > 0


def test_tolerance_zero_keeps_every_key_that_matters(loaded):
    for name in ("animation_with_skeleton.fbx", "01_01.bvh"):
        m = loaded[name]
        result = reduce.reduce_clip(m, 0, 0.0)
        assert result.max_error == 0.0
        times = keys_and_midpoints(m.clips[0])
        assert joint_and_skin_error(m, 0, result.clip, times) <= noise(reduce.skeleton_size(m, 0))
        assert result.keys_after <= result.keys_before


def test_reducing_is_deterministic(loaded):
    m = loaded["animation_with_skeleton.fbx"]
    one, two = (reduce.reduce_clip(m, 0, 5.0).clip for _ in range(2))
    for kind in KINDS:
        assert np.array_equal(one.tracks(kind).times, two.tracks(kind).times)
        assert np.array_equal(one.tracks(kind).offsets, two.tracks(kind).offsets)


# --------------------------------------------------------------------------- the measure's own parts

def test_measured_vertices_are_deform_mesh_vertices(loaded):
    m = loaded["animation_with_skeleton.fbx"]
    probe = reduce.Probe(m, 0)
    rows = np.array([0, len(probe.times) // 2, len(probe.times) - 1])
    world, morph = probe.source.world(probe.times[rows], weights=True)
    (sample,) = probe.meshes
    assert len(sample.ids) == reduce.VERTICES_PER_MESH < len(sample.mesh.vertices)
    skinned = sample.skin(world, morph)
    for row in range(len(rows)):
        expected = skinning.deform_mesh(sample.mesh, world[row])[0][sample.ids]
        assert np.allclose(skinned[row], expected, rtol=0, atol=1e-9 * probe.size)


def test_cached_original_points_equal_a_recomputation_bit_for_bit(loaded):
    """The reduction re-measures only the times whose keys changed: the cache must
    match what measuring those times alone gives."""
    for name in ("animation_with_skeleton.fbx", "01_01.bvh"):
        probe = reduce.Probe(loaded[name], 0)
        rows = np.array([0, 5, 6, 7, len(probe.times) - 1])
        fresh, cached = probe.features(probe.source, rows), probe.original(rows)
        assert np.array_equal(fresh.origins, cached.origins) and np.array_equal(fresh.axes, cached.axes)
        assert all(np.array_equal(a, b) for a, b in zip(fresh.vertices, cached.vertices))


def test_measure_error_of_a_known_error():
    """Two joints; the root's translation goes 0 -> 1 -> 0 along x.  Every other
    key dropped: at t = 1 every point is 1 unit off (ties: the first time and point)."""
    skel = skeleton([-1, 0], [[0, 0, 0], [1, 0, 0]])
    c = clip(2.0, translation={0: ([0.0, 1.0, 2.0], [[0, 0, 0], [1, 0, 0], [0, 0, 0]])})
    m = model(skel, [c])
    dropped = reduce.uniform_decimation(m, 0, 2)
    assert list(dropped.translation.times) == [0.0, 2.0]
    error, when, what = reduce.measure_error(m, 0, dropped)
    assert (error, when, what) == (pytest.approx(1.0, abs=1e-15), 1.0, "joint 'j0' position")
    assert reduce.measure_error(m, 0, c)[0] == 0.0


def test_uniform_decimation_keeps_every_step_and_the_last(loaded):
    source = loaded["01_01.bvh"].clips[0]
    decimated = reduce.uniform_decimation(loaded["01_01.bvh"], 0, 5)
    a, b = source.rotation, decimated.rotation
    for k in range(len(a.joints)):
        count = a.offsets[k + 1] - a.offsets[k]
        expected = sorted(set(range(0, count, 5)) | {count - 1})
        assert np.array_equal(b.times[b.offsets[k]:b.offsets[k + 1]], a.times[a.offsets[k] + np.array(expected)])
    with pytest.raises(ValueError, match="step"):
        reduce.uniform_decimation(loaded["01_01.bvh"], 0, 0)


def test_uniform_matching_finds_the_largest_step_within_the_error():
    skel = skeleton([-1, 0, 1], [[0, 0, 0], [1, 0, 0], [1, 0, 0]])
    times = np.linspace(0.0, 4.0, 161)
    rotation = {0: (times, [axis_angle([0, 0, 1], 30 * np.sin(t)) for t in times]),
                1: (times, [axis_angle([0, 1, 0], 20 * np.sin(2 * t)) for t in times])}
    m = model(skel, [clip(4.0, rotation=rotation)])
    c, step = reduce.uniform_matching(m, 0, 0.01)
    assert step > 1
    assert reduce.measure_error(m, 0, c)[0] <= 0.01
    assert reduce.measure_error(m, 0, reduce.uniform_decimation(m, 0, step + 1))[0] > 0.01
    ours = reduce.reduce_clip(m, 0, 0.01)
    assert ours.keys_after <= reduce._key_count(c)


# --------------------------------------------------------------------------- parse_tolerance

@pytest.mark.parametrize("text, size, expected", [
    ("0.5", 80.0, 0.5), (" 2 ", 0.0, 2.0), ("0", 80.0, 0.0), ("1e-3", 1.0, 1e-3),
    ("0.1%", 80.0, 0.08), ("1 %", 200.0, 2.0), ("0%", 5.0, 0.0), ("250%", 2.0, 5.0),
])
def test_parse_tolerance(text, size, expected):
    assert reduce.parse_tolerance(text, size) == pytest.approx(expected, rel=1e-15)


@pytest.mark.parametrize("text, size, message", [
    ("", 1.0, "not a number"), ("abc", 1.0, "not a number"), ("%", 1.0, "not a number"),
    ("1%%", 1.0, "not a number"), ("0.1 cm", 1.0, "not a number"),
    ("-1", 1.0, "negative"), ("-0.5%", 1.0, "negative"),
    ("nan", 1.0, "finite"), ("inf", 1.0, "finite"), ("NaN%", 1.0, "finite"),
    ("0.1%", 0.0, "skeleton size"), ("1%", float("nan"), "skeleton size"),
])
def test_parse_tolerance_errors_say_what_to_write(text, size, message):
    with pytest.raises(ValueError, match=message):
        reduce.parse_tolerance(text, size)


@pytest.mark.parametrize("bad", [-0.1, float("nan"), float("inf")])
def test_reduce_clip_rejects_bad_tolerances(loaded, bad):
    with pytest.raises(ValueError, match="tolerance"):
        reduce.reduce_clip(loaded["animation_with_skeleton.fbx"], 0, bad)


# --------------------------------------------------------------------------- edge cases, hand-built
#
#   chain:  j0 --1--> j1 --1--> j2 ... (each joint 1 unit along x from its parent)

def chain(count, **kwargs):
    return skeleton([-1] + list(range(count - 1)), [[0, 0, 0]] + [[1, 0, 0]] * (count - 1), **kwargs)


def counts(result, kind):
    return list(result.clip.tracks(kind).counts())


def reduced(m, tolerance):
    result = reduce.reduce_clip(m, 0, tolerance)
    assert_bound(m, 0, tolerance, result)
    return result


def test_a_single_key_track_stays_one_key():
    m = model(chain(3), [clip(1.0, rotation={1: ([0.5], [axis_angle([0, 0, 1], 40)])},
                              translation={0: ([0.0, 1.0], [[0, 0, 0], [0, 1, 0]])})])
    result = reduced(m, 0.001)
    assert counts(result, "rotation") == [1] and counts(result, "translation") == [2]
    assert np.array_equal(result.clip.rotation.values, m.clips[0].rotation.values)


def test_two_keys_stay_two_unless_equal():
    q = axis_angle([0, 0, 1], 40)
    moving = model(chain(3), [clip(1.0, rotation={1: ([0.0, 1.0], [[1, 0, 0, 0], q])})])
    assert counts(reduced(moving, 0.001), "rotation") == [2]
    still = model(chain(3), [clip(1.0, rotation={1: ([0.0, 1.0], [q, q])},
                                  translation={0: ([0.0, 1.0], [[0, 0, 0], [0, 0, 1]])})])
    result = reduced(still, 0.001)
    assert counts(result, "rotation") == [1]            # the clip's span is kept by the translation
    assert counts(result, "translation") == [2]


def test_identical_keys_collapse_but_the_span_of_the_keys_stays():
    times = np.linspace(0.0, 2.0, 21)
    q = axis_angle([1, 0, 0], 25)
    m = model(chain(3), [clip(2.0, rotation={1: (times, [q] * 21)}, translation={0: (times, [[0, 1, 0]] * 21)},
                              scale={2: (times, [[2.0]] * 21)})])
    result = reduced(m, 0.001)
    kept = [c for kind in KINDS for c in counts(result, kind)]
    assert sorted(kept) == [1, 1, 2]                   # one track keeps its last key: the span
    assert max(result.clip.tracks(k).times.max() for k in KINDS) == 2.0
    assert result.max_error <= 1e-12 and result.collapsed_tracks == 2


def test_quaternion_sign_flips_between_keys_are_no_error():
    """q and -q are the same rotation: a smooth turn whose keys alternate in sign
    reduces exactly like the same turn without the flips."""
    times = np.linspace(0.0, 1.0, 41)
    turn = np.array([axis_angle([0, 0, 1], 60 * t) for t in times])
    flipped = turn * np.where(np.arange(41) % 2, -1.0, 1.0)[:, None]
    plain = reduced(model(chain(3), [clip(1.0, rotation={1: (times, turn)})]), 0.001)
    signs = reduced(model(chain(3), [clip(1.0, rotation={1: (times, flipped)})]), 0.001)
    assert counts(plain, "rotation") == counts(signs, "rotation") == [2]      # a slerp: 2 keys do
    assert signs.max_error <= 1e-9
    still = axis_angle([0, 0, 1], 33)[None, :] * np.where(np.arange(41) % 2, -1.0, 1.0)[:, None]
    span = {0: (times[[0, -1]], [[0, 0, 0], [0, 0, 1]])}          # holds the clip's span
    constant = reduced(model(chain(3), [clip(1.0, rotation={1: (times, still)}, translation=span)]), 1e-9)
    assert counts(constant, "rotation") == [1] and constant.max_error <= 1e-12


def test_a_tiny_rotation_at_the_top_of_a_long_chain_moves_its_end_far():
    """30 joints, 1 unit apart: the root wobbles by 0.01 degree, which moves the
    chain's end by about 30 * 1.7e-4 = 5e-3.  At a tolerance of 1e-3 the wobble
    must keep its keys (its angle alone looks like nothing); at 0.1 it may go."""
    times = np.linspace(0.0, 2.0, 81)
    wobble = [axis_angle([0, 0, 1], 0.01 * np.sin(7 * t)) for t in times]
    m = model(chain(30), [clip(2.0, rotation={0: (times, wobble)})])
    tight, loose = reduced(m, 1e-3), reduced(m, 0.1)
    assert counts(tight, "rotation")[0] > 10
    assert counts(loose, "rotation") == [2]             # the first, and the last for the clip's span
    assert "j29" in tight.worst or "j28" in tight.worst                      # the far end is what moves


def test_a_hidden_helper_joint_counts_through_its_visible_children():
    """j1 is a hidden FBX helper: never measured itself, its rotation still moves j2 and j3."""
    skel = chain(4)
    skel.hidden[1] = True
    times = np.linspace(0.0, 1.0, 41)
    m = model(skel, [clip(1.0, rotation={1: (times, [axis_angle([0, 1, 0], 20 * np.sin(6 * t)) for t in times])})])
    result = reduced(m, 1e-3)
    assert counts(result, "rotation")[0] > 2
    assert "j1'" not in result.worst


def test_translation_under_a_scaled_parent_and_uneven_tracks():
    """The root scales its children by 10: a child's translation error counts 10 times.
    The tracks start and end at different times."""
    skel = chain(3, scales=[10.0, 1.0, 1.0])
    t1 = np.linspace(0.2, 0.9, 30)
    t2 = np.linspace(0.0, 1.0, 17)
    m = model(skel, [clip(1.0, translation={1: (t1, [[1, 0.01 * np.sin(9 * t), 0] for t in t1])},
                          rotation={2: (t2, [axis_angle([1, 0, 0], 45 * t * t) for t in t2])})])
    result = reduced(m, 0.01)
    assert counts(result, "translation")[0] > 2                     # 0.01 locally is 0.1 in the world
    assert reduced(m, 0.5).clip.translation.counts()[0] <= 2


def test_a_clip_without_tracks_reduces_to_itself():
    m = model(chain(2), [clip(1.0)])
    result = reduce.reduce_clip(m, 0, 0.1)
    assert result.keys_before == result.keys_after == 0 and result.ratio == 1.0 and result.max_error == 0.0


# --------------------------------------------------------------------------- the assimp test models

@pytest.mark.parametrize("name", ["X/BCN_Epileptic.X", "FBX/huesitos.fbx"])
def test_the_bound_holds_on_assimp_test_models(name):
    m = load_model(model_path(name))
    size = reduce.skeleton_size(m, 0)
    for percent in ("0.1%", "1%"):
        tolerance = reduce.parse_tolerance(percent, size)
        result = reduce.reduce_clip(m, 0, tolerance)
        assert_bound(m, 0, tolerance, result, vertex_times=8)
        assert result.keys_after < result.keys_before
