"""sanitize_model on morph targets: each mesh's deltas and default weights
(game/io/sanitize/morphs.py) and each clip's weight tracks (the "weights"
kind of game/io/sanitize/tracks.py, whose "joints" are the model's morph
slots), on hand-built models.

The model used by most tests: one joint, one triangle mesh ``face`` with
targets ``t0`` and ``t1`` (slots 0 and 1, named ``face/t0`` and ``face/t1``),
every delta (1, 1, 1), normal deltas 0, default weights 0, and one clip
``smile`` of 2 s.
"""
import numpy as np
import pytest

from game.core.errors import ModelError
from game.core.model import Mesh, TrackSet
from game.io.sanitize.model import sanitize_model

import builders

NAN, INF = np.nan, np.inf


def mesh(name="face", vertices=3, names=("t0", "t1"), positions=None, normals=None, defaults=None):
    count = len(names)
    return Mesh(
        name=name, vertices=np.arange(vertices * 3, dtype=np.float32).reshape(vertices, 3),
        normals=np.tile(np.float32([0, 0, 1]), (vertices, 1)), uvs=None,
        faces=np.array([[0, 1, 2]], np.uint32), material_index=0, node_name=name, node_joint=0,
        node_matrix=np.eye(4), bone_joints=np.zeros(0, np.int32), offsets=np.zeros((0, 4, 4)),
        weight_vertex=np.zeros(0, np.uint32), weight_bone=np.zeros(0, np.int32),
        weight_value=np.zeros(0, np.float32), morph_names=list(names),
        morph_positions=np.ones((count, vertices, 3), np.float32) if positions is None else positions,
        morph_normals=np.zeros((count, vertices, 3), np.float32) if normals is None else normals,
        morph_defaults=np.zeros(count, np.float32) if defaults is None else defaults)


def model(*meshes, weights=None, duration=2.0):
    """One joint, ``meshes`` (default: :func:`mesh`), one clip 'smile' whose
    weight tracks are ``weights`` ({slot: (times, values)})."""
    clip = builders.clip(duration, name="smile")
    if weights is not None:
        clip.weights = builders.tracks(weights, 1)
    result = builders.model(builders.skeleton([-1], [[0, 0, 0]]), [clip])
    result.meshes = list(meshes) if meshes else [mesh()]
    return result


def assert_clean_weights(m):
    """What sampling relies on: every track inside the slots, once, with
    finite keys in strictly increasing time."""
    for clip in m.clips:
        w = clip.weights
        counts = w.counts()
        assert w.joints.dtype == np.int32 and w.offsets.dtype == np.int64
        assert w.times.dtype == np.float64 and w.values.dtype == np.float64 and w.values.shape == (len(w.times), 1)
        assert np.all(counts > 0)
        assert np.all((w.joints >= 0) & (w.joints < m.morph_count))
        assert len(np.unique(w.joints)) == len(w.joints)
        assert np.all(np.isfinite(w.times)) and np.all(np.isfinite(w.values))
        same = np.repeat(np.arange(len(counts)), counts)
        assert np.all(np.diff(w.times)[same[1:] == same[:-1]] > 0)
    for mesh_ in m.meshes:
        for name in ("morph_positions", "morph_normals", "morph_defaults"):
            array = getattr(mesh_, name)
            assert array.dtype == np.float32 and np.all(np.isfinite(array)), name


def arrays_of(m):
    """Every morph array of ``m``, by identity (sanitising must not replace clean ones)."""
    out = []
    for mesh_ in m.meshes:
        out += [mesh_.morph_positions, mesh_.morph_normals, mesh_.morph_defaults]
    for clip in m.clips:
        out += [clip.weights.joints, clip.weights.offsets, clip.weights.times, clip.weights.values]
    return out


def assert_idempotent(m):
    """A second pass adds no warning and replaces no array."""
    warnings, arrays = list(m.warnings), arrays_of(m)
    sanitize_model(m)
    assert m.warnings == warnings
    assert all(a is b for a, b in zip(arrays_of(m), arrays))


# --- clean data ------------------------------------------------------------------

def test_clean_morphs_are_left_alone():
    m = model(weights={0: ([0, 1, 2], [0, 1, 0]), 1: ([0.5], [0.25])})
    before = arrays_of(m)
    assert sanitize_model(m) is m
    assert m.warnings == []
    assert all(a is b for a, b in zip(arrays_of(m), before))
    assert_clean_weights(m)


def test_other_dtypes_are_converted_without_a_warning():
    m = model(mesh(positions=np.ones((2, 3, 3)), normals=np.zeros((2, 3, 3)),
                   defaults=np.array([0.5, 1.0])),
              weights={0: (np.array([0, 1], np.float32), np.array([0, 1], np.float32))})
    m.clips[0].weights.joints = m.clips[0].weights.joints.astype(np.int64)
    sanitize_model(m)
    assert m.warnings == []
    face = m.meshes[0]
    assert face.morph_positions.dtype == face.morph_normals.dtype == face.morph_defaults.dtype == np.float32
    assert face.morph_positions.tolist() == np.ones((2, 3, 3)).tolist()
    assert face.morph_defaults.tolist() == [0.5, 1.0]
    assert m.clips[0].weights.joints.dtype == np.int32
    assert_clean_weights(m)
    assert_idempotent(m)


def test_a_mesh_without_targets_needs_no_arrays():
    m = model(mesh(names=(), positions=np.zeros((0, 0, 3), np.float32), normals=np.zeros((0, 0, 3), np.float32),
                   defaults=np.zeros(0, np.float32)))
    sanitize_model(m)
    assert m.warnings == [] and m.morph_count == 0


# --- deltas and defaults ---------------------------------------------------------

def test_nonfinite_and_huge_deltas_become_zero():
    positions = np.ones((2, 3, 3), np.float32)
    positions[0, 1, 2] = NAN
    positions[1, 2, 0] = INF
    positions[1, 0, 1] = 1e13                               # beyond HUGE (1e12)
    normals = np.zeros((2, 3, 3), np.float32)
    normals[0, 0] = [NAN, -INF, NAN]
    m = model(mesh(positions=positions, normals=normals))
    sanitize_model(m)
    assert m.warnings == [
        "mesh 'face': 3 morph position deltas with NaN/inf or huge values set to 0",
        "mesh 'face': 1 morph normal deltas with NaN/inf or huge values set to 0"]
    face = m.meshes[0]
    assert face.morph_positions is not positions                   # replaced, not written through
    assert np.isnan(positions[0, 1, 2])
    fixed = face.morph_positions
    assert fixed[0, 1, 2] == 0 and fixed[1, 2, 0] == 0 and fixed[1, 0, 1] == 0
    assert face.morph_normals[0, 0].tolist() == [0, 0, 0]
    # the vertices without a bad value keep their deltas
    assert fixed[0, [0, 2]].tolist() == [[1, 1, 1]] * 2 and fixed[1, 1].tolist() == [1, 1, 1]
    assert_clean_weights(m)
    assert_idempotent(m)


def test_a_bad_delta_stops_the_whole_vertex():
    positions = np.ones((2, 3, 3), np.float32)
    positions[0, 1, 2] = NAN
    m = model(mesh(positions=positions))
    sanitize_model(m)
    assert m.meshes[0].morph_positions[0, 1].tolist() == [0, 0, 0]


def test_nonfinite_default_weights_become_zero():
    m = model(mesh(defaults=np.array([NAN, 0.5], np.float32)),
              mesh("brow", names=("up", "down", "x"), defaults=np.array([INF, -INF, 2.0], np.float32)))
    sanitize_model(m)
    assert m.warnings == ["mesh 'face': 1 default morph weights with NaN/inf set to 0",
                          "mesh 'brow': 2 default morph weights with NaN/inf set to 0"]
    assert m.meshes[0].morph_defaults.tolist() == [0.0, 0.5]
    assert m.meshes[1].morph_defaults.tolist() == [0.0, 0.0, 2.0]    # finite weights outside 0..1 are kept
    assert m.morph_defaults().tolist() == [0.0, 0.5, 0.0, 0.0, 2.0]
    assert_clean_weights(m)
    assert_idempotent(m)


@pytest.mark.parametrize("breaks, problem", [
    (lambda f: setattr(f, "morph_positions", np.ones((2, 3, 2), np.float32)),
     "mesh 'face': morph_positions must be (2, 3, 3) for its 2 targets, got (2, 3, 2)"),
    (lambda f: setattr(f, "morph_positions", np.ones((3, 3, 3), np.float32)),
     "mesh 'face': morph_positions must be (2, 3, 3) for its 2 targets, got (3, 3, 3)"),
    (lambda f: setattr(f, "morph_positions", np.ones((2, 4, 3), np.float32)),
     "mesh 'face': morph_positions must be (2, 3, 3) for its 2 targets, got (2, 4, 3)"),
    (lambda f: setattr(f, "morph_normals", np.zeros((2, 3), np.float32)),
     "mesh 'face': morph_normals must be (2, 3, 3) for its 2 targets, got (2, 3)"),
    (lambda f: setattr(f, "morph_names", ["t0"]),
     "mesh 'face': morph_positions must be (1, 3, 3) for its 1 targets, got (2, 3, 3)"),
    (lambda f: setattr(f, "morph_names", []),
     "mesh 'face': morph_positions must be (0, 3, 3) for its 0 targets, got (2, 3, 3)"),
    (lambda f: setattr(f, "morph_defaults", np.zeros(3, np.float32)),
     "mesh 'face': morph_defaults must have 2 weights, got (3,)"),
    (lambda f: setattr(f, "morph_defaults", np.zeros((2, 1), np.float32)),
     "mesh 'face': morph_defaults must have 2 weights, got (2, 1)"),
])
def test_wrong_shapes_are_refused(breaks, problem):
    m = model()
    breaks(m.meshes[0])
    with pytest.raises(ModelError) as caught:
        sanitize_model(m)
    assert problem in str(caught.value) and "test" in str(caught.value)    # names the model's source


def test_a_weight_track_layout_that_does_not_fit_is_refused():
    m = model(weights={0: ([0, 1], [0, 1])})
    m.clips[0].weights.values = np.zeros((2, 2))
    with pytest.raises(ModelError, match=r"clip 'smile' weights tracks: 2 key times need values "
                                         r"of shape \(2, 1\), got \(2, 2\)"):
        sanitize_model(m)
    m.clips[0].weights = TrackSet(np.array([0], np.int32), np.array([0, 3]), np.zeros(2), np.zeros((2, 1)))
    with pytest.raises(ModelError, match="clip 'smile' weights tracks: offsets must rise from 0 to the key count 2"):
        sanitize_model(m)


# --- weight tracks -----------------------------------------------------------------

def test_nonfinite_weight_keys_are_dropped():
    m = model(weights={0: ([0, 1, NAN, 1.5], [0, 1, 0.2, 0.3]),
                       1: ([0, 0.5, 1], [0.5, NAN, 0.7]),
                       })
    m.clips[0].weights.values[3, 0] = 1e13                  # a huge weight (> 1e12)
    sanitize_model(m)
    assert m.warnings == [
        "clip 'smile' weights: dropped 1 key with a NaN, infinite or huge (> 1e+12) time on morph "
        "target 'face/t0' (1)",
        "clip 'smile' weights: dropped 2 keys with a NaN, infinite or huge (> 1e+12) value on morph "
        "targets 'face/t0' (1), 'face/t1' (1)"]
    w = m.clips[0].weights
    assert w.track(0).times.tolist() == [0, 1] and w.track(0).values[:, 0].tolist() == [0, 1]
    assert w.track(1).times.tolist() == [0, 1] and w.track(1).values[:, 0].tolist() == [0.5, 0.7]
    assert_clean_weights(m)
    assert_idempotent(m)


def test_unsorted_weight_keys_are_sorted_stably_and_duplicates_keep_the_last():
    m = model(weights={0: ([1, 0, 2, 0], [0.1, 0.2, 0.3, 0.4]),
                       1: ([0, 1, 1, 1, 2], [0.0, 0.5, 0.6, 0.7, 1.0])})
    sanitize_model(m)
    assert m.warnings == [
        "clip 'smile' weights: keys of morph target 'face/t0' were not in time order; sorted (stable)",
        "clip 'smile' weights: dropped 3 keys with the same time as the next key on morph targets "
        "'face/t0' (1), 'face/t1' (2); the last key of each run of equal times is kept"]
    w = m.clips[0].weights
    # stable: (0, 0.2), (0, 0.4), (1, 0.1), (2, 0.3); then the last of the two at 0 s
    assert w.track(0).times.tolist() == [0, 1, 2] and w.track(0).values[:, 0].tolist() == [0.4, 0.1, 0.3]
    assert w.track(1).times.tolist() == [0, 1, 2] and w.track(1).values[:, 0].tolist() == [0.0, 0.7, 1.0]
    assert_clean_weights(m)
    assert_idempotent(m)


def test_weight_tracks_outside_the_slots_are_dropped():
    m = model(weights={-1: ([0], [1.0]), 0: ([0, 1], [0, 1]), 2: ([0, 1], [1, 0]), 7: ([0], [0.5])})
    sanitize_model(m)
    w = m.clips[0].weights
    assert w.joints.tolist() == [0] and w.times.tolist() == [0, 1]
    (warning,) = m.warnings
    assert warning == ("clip 'smile' weights: dropped 3 tracks of morph target index #-1, #2, #7 "
                       "(the model has 2 morph targets)")
    assert_clean_weights(m)
    assert_idempotent(m)


def test_weight_tracks_of_a_model_without_targets_are_dropped():
    m = model(mesh(names=(), positions=np.zeros((0, 3, 3), np.float32), normals=np.zeros((0, 3, 3), np.float32),
                   defaults=np.zeros(0, np.float32)), weights={0: ([0, 1], [0, 1])})
    sanitize_model(m)
    assert len(m.clips[0].weights.joints) == 0 and len(m.clips[0].weights.times) == 0
    (warning,) = m.warnings
    assert warning.startswith("clip 'smile' weights: dropped 1 track of ") and "#0" in warning
    assert_idempotent(m)


def test_a_weight_track_left_without_keys_is_removed():
    m = model(weights={0: ([0, 1], [0, 1]), 1: ([NAN, INF], [1.0, 0.0])})
    sanitize_model(m)
    assert m.clips[0].weights.joints.tolist() == [0]
    assert m.warnings[0] == ("clip 'smile' weights: dropped 2 keys with a NaN, infinite or huge "
                             "(> 1e+12) time on morph target 'face/t1' (2)")
    assert m.warnings[1].startswith("clip 'smile' weights: removed 1 track of morph target 'face/t1' "
                                    "(no usable keys left)")
    assert len(m.warnings) == 2
    assert_clean_weights(m)
    assert_idempotent(m)


def test_weight_track_warnings_speak_of_morph_targets():
    m = model(weights={1: ([NAN], [1.0]), 7: ([0], [0.5])})
    sanitize_model(m)
    assert len(m.warnings) == 3
    for warning in m.warnings:
        assert "joint" not in warning and "skeleton" not in warning, warning


def test_slots_are_named_across_meshes():
    m = model(mesh("face", names=("smile",)), mesh("brow", names=("", "up")),
              weights={0: ([1, 0], [1, 0]), 1: ([0, NAN], [0, 1]), 2: ([0, 0], [0.5, 0.25])})
    sanitize_model(m)
    assert m.morph_slot_names() == ["face/smile", "brow/0", "brow/up"]
    assert m.warnings == [
        "clip 'smile' weights: dropped 1 key with a NaN, infinite or huge (> 1e+12) time on morph "
        "target 'brow/0' (1)",
        "clip 'smile' weights: keys of morph target 'face/smile' were not in time order; sorted (stable)",
        "clip 'smile' weights: dropped 1 key with the same time as the next key on morph target "
        "'brow/up' (1); the last key of each run of equal times is kept"]
    w = m.clips[0].weights
    assert w.track(2).values[:, 0].tolist() == [0.25]
    assert_clean_weights(m)
    assert_idempotent(m)


def test_duplicate_slot_names_get_their_index():
    m = model(mesh("face", names=("t", "t")), weights={0: ([1, 0], [1, 0]), 1: ([0, 1], [0, 1])})
    sanitize_model(m)
    assert m.warnings == ["clip 'smile' weights: keys of morph target 'face/t' #0 were not in time "
                          "order; sorted (stable)"]
    assert_idempotent(m)


def test_weight_keys_count_for_the_duration():
    m = model(weights={1: ([0, 3], [1.0, 0.0])}, duration=NAN)
    sanitize_model(m)
    assert m.clips[0].duration == 3.0
    assert m.warnings == ["clip 'smile': duration nan s is not usable; set to 3 s (the last key time)"]
    assert_idempotent(m)
    m = model(weights={1: ([0, 3], [1.0, 0.0])}, duration=1.0)
    sanitize_model(m)
    assert m.clips[0].duration == 1.0
    assert m.warnings == ["clip 'smile': the duration 1 s ends before the last key (3 s); keys "
                          "after 1 s are never played (kept)"]
    assert_idempotent(m)


def test_everything_at_once_is_repaired_once():
    positions = np.ones((2, 3, 3))                          # float64: converted
    positions[1, 1] = NAN
    m = model(mesh(positions=positions, defaults=np.array([NAN, 1.0])),
              weights={0: ([2, NAN, 1, 1], [1, 0, 0.5, 0.75]), 1: ([0], [INF]), 4: ([0], [1])})
    sanitize_model(m)
    assert m.warnings[:2] == [
        "mesh 'face': 1 morph position deltas with NaN/inf or huge values set to 0",
        "mesh 'face': 1 default morph weights with NaN/inf set to 0"]
    assert m.warnings[2].startswith("clip 'smile' weights: dropped 1 track of ") and "#4" in m.warnings[2]
    assert m.warnings[3:7] == [
        "clip 'smile' weights: dropped 1 key with a NaN, infinite or huge (> 1e+12) time on morph "
        "target 'face/t0' (1)",
        "clip 'smile' weights: dropped 1 key with a NaN, infinite or huge (> 1e+12) value on morph "
        "target 'face/t1' (1)",
        "clip 'smile' weights: keys of morph target 'face/t0' were not in time order; sorted (stable)",
        "clip 'smile' weights: dropped 1 key with the same time as the next key on morph target "
        "'face/t0' (1); the last key of each run of equal times is kept"]
    assert m.warnings[7].startswith("clip 'smile' weights: removed 1 track of morph target 'face/t1' "
                                    "(no usable keys left)")
    assert len(m.warnings) == 8
    assert m.meshes[0].morph_positions[1, 1].tolist() == [0, 0, 0]
    assert m.meshes[0].morph_defaults.tolist() == [0.0, 1.0]
    assert_clean_weights(m)
    w = m.clips[0].weights
    assert w.joints.tolist() == [0]
    assert w.track(0).times.tolist() == [1, 2] and w.track(0).values[:, 0].tolist() == [0.75, 1]
    assert_idempotent(m)
    # a fresh copy of the same mess gives the same warnings
    again = model(mesh(positions=positions, defaults=np.array([NAN, 1.0])),
                  weights={0: ([2, NAN, 1, 1], [1, 0, 0.5, 0.75]), 1: ([0], [INF]), 4: ([0], [1])})
    sanitize_model(again)
    assert again.warnings == m.warnings
