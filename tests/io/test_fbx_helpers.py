"""FBX pivot helper nodes (``<name>_$AssimpFbx$_<part>``) through the real loader.

A hand-written animated ASCII FBX (``tests/fbx_fixture.py``) with rotation
and scaling pivots, offsets and pre/post rotations is imported with
``game.io.load.load_model``; the exported world poses of the real nodes are
compared with the FBX SDK transform formula evaluated in plain numpy.

Tolerances.  assimp stores node matrices and keys as float32, so the
reachable accuracy is ~1e-7 relative.  Every rotation key segment of the
default scene changes one Euler axis only, where slerp between the key
quaternions and FBX's per-axis Euler interpolation are the same path (see
the fixture's docstring; ``test_reference_slerp_equals_euler_for_single_axis_segments``
checks that in double precision), so the same tight tolerance
(1e-5 of the scene size for positions, 1e-5 for rotation-matrix entries)
applies at key times, between keys and outside the keys.  Measured with
libassimp 5.2.5: 3.3e-7 (positions, scene size ~5) and 1.4e-7 (rotation
entries) everywhere.
"""
import numpy as np
import pytest

from game.analysis.pose_export import export_poses
from game.core import vqs
from game.core.model import FBX_HELPER_MARK
from game.io.load import load_model

import fbx_fixture

pytestmark = pytest.mark.usefixtures("each_library")     # with each libassimp (tests/io/conftest.py)

REAL = ["Arm", "Hand", "Tip"]
ARM_PARTS = ["Translation", "RotationOffset", "RotationPivot", "PreRotation", "Rotation",
             "PostRotation", "RotationPivotInverse", "ScalingOffset", "ScalingPivot",
             "Scaling", "ScalingPivotInverse"]
# Hand has no scaling pivot/offset and no post rotation: assimp leaves those out.
HAND_PARTS = ["Translation", "RotationOffset", "RotationPivot", "PreRotation", "Rotation",
              "RotationPivotInverse"]
ROTATION_TOL = 1e-5


def helper(name, part):
    return f"{name}{FBX_HELPER_MARK}{part}"


@pytest.fixture(scope="module")
def scene_and_model(tmp_path_factory):
    path = tmp_path_factory.mktemp("fbx") / "pivots.fbx"
    scene = fbx_fixture.write_pivot_fbx(str(path))
    return scene, load_model(str(path))


def load_scene(tmp_path, scene, name="scene.fbx"):
    path = tmp_path / name
    fbx_fixture.write_pivot_fbx(str(path), scene)
    return load_model(str(path))


def exported(model, scene, times):
    """Exported positions (T, N, 3) and rotation matrices (T, N, 3, 3) in
    ``scene.nodes`` order, and the clamped times."""
    data = export_poses(model, 0, list(times))
    order = [data["joints"].index(n.name) for n in scene.nodes]
    pos = np.array(data["world_positions"])[:, order]
    rot = vqs.quat_to_matrix3(np.array(data["world_rotations"])[:, order])
    return pos, rot, data["times"]


def reference(scene, times, rotation="euler"):
    """Reference positions and pure rotations (uniform scale divided out)."""
    pos, lin = fbx_fixture.reference_poses(scene, times, rotation)
    sv = np.linalg.svd(lin, compute_uv=False)
    assert np.all(sv.max(-1) - sv.min(-1) < 1e-12 * sv.max(-1)), "reference scale is not uniform"
    return pos, lin / sv.mean(-1)[..., None, None]


def position_tolerance(ref_pos):
    return 1e-5 * max(1.0, float(np.abs(ref_pos).max()))


def between_times(scene, count=97):
    keys = set(scene.key_times())
    grid = np.linspace(scene.key_times()[0], scene.key_times()[-1], count)
    return [float(t) for t in grid if not np.any(np.isclose(t, list(keys), atol=1e-9))]


# ---------------------------------------------------------------- import


def test_file_imports_with_identity_root(scene_and_model):
    scene, model = scene_and_model
    assert model.warnings == []
    # The scene root (assimp's "RootNode") is not a joint; its transform is
    # root_base: Y up and UnitScaleFactor 1 leave it the identity.
    assert np.array_equal(model.skeleton.root_base, np.tile(np.eye(4), (model.skeleton.count, 1, 1)))
    assert len(model.clips) == 1
    clip = model.clips[0]
    assert clip.name == scene.stack_name
    assert clip.ticks_per_second == 30.0                    # TimeMode 6
    assert clip.duration == pytest.approx(scene.local_stop - scene.local_start, abs=1e-9)


def test_helpers_are_hidden_joints(scene_and_model):
    _, model = scene_and_model
    sk = model.skeleton
    assert sk.hidden.any()
    names = list(sk.names)
    for name, parts in (("Arm", ARM_PARTS), ("Hand", HAND_PARTS)):
        chain = [helper(name, p) for p in parts]
        assert [n for n in names if n.startswith(name + FBX_HELPER_MARK)] == chain
        # the chain is linear, in FBX order, and ends in the real node
        idx = [names.index(n) for n in chain] + [names.index(name)]
        assert [int(sk.parents[i]) for i in idx[1:]] == idx[:-1]
    assert [bool(sk.hidden[names.index(n)]) for n in names] == [FBX_HELPER_MARK in n for n in names]
    assert not any(sk.hidden[names.index(n)] for n in REAL)


def test_channels_sit_on_helpers(scene_and_model):
    _, model = scene_and_model
    clip, names = model.clips[0], model.skeleton.names

    def animated(tracks):
        """Joints whose track of this kind really changes (assimp also writes
        constant tracks: one dummy key on helpers, and constant translation /
        scale keys for the simple node Tip)."""
        out = []
        for k, j in enumerate(tracks.joints):
            values = tracks.values[tracks.offsets[k]:tracks.offsets[k + 1]]
            if np.ptp(values, axis=0).max() > 1e-6:
                out.append(names[j])
        return sorted(out)

    assert animated(clip.translation) == [helper("Arm", "Translation")]
    assert animated(clip.rotation) == sorted([helper("Arm", "Rotation"), helper("Hand", "Rotation"), "Tip"])
    assert animated(clip.scale) == [helper("Arm", "Scaling")]
    # no channel at all on the real Arm and Hand nodes (their transform is
    # the identity below the helper chain); Tip has no pivots, so assimp
    # animates the node itself.
    channel_nodes = {names[j] for kind in ("translation", "rotation", "scale")
                     for j in clip.tracks(kind).joints}
    assert "Arm" not in channel_nodes and "Hand" not in channel_nodes
    assert channel_nodes - {"Tip"} == {n for n in channel_nodes if FBX_HELPER_MARK in n}


def test_export_lists_exactly_the_real_nodes(scene_and_model):
    _, model = scene_and_model
    data = export_poses(model, 0, [0.0, 1.0])
    assert data["joints"] == REAL
    assert not any(FBX_HELPER_MARK in n for n in data["joints"])
    assert data["parents"] == [-1, 0, 1]
    assert np.array(data["world_positions"]).shape == (2, 3, 3)
    assert np.array(data["world_rotations"]).shape == (2, 3, 4)


# ---------------------------------------------------------------- poses


def assert_matches(model, scene, times, rotation="euler"):
    pos, rot, clamped = exported(model, scene, times)
    ref_pos, ref_rot = reference(scene, clamped, rotation)
    tol = position_tolerance(ref_pos)
    assert np.abs(pos - ref_pos).max() <= tol, np.abs(pos - ref_pos).max(axis=(0, 2))
    assert np.abs(rot - ref_rot).max() <= ROTATION_TOL, np.abs(rot - ref_rot).max(axis=(0, 2, 3))
    return pos, rot, clamped


def test_world_pose_at_key_times(scene_and_model):
    scene, model = scene_and_model
    assert_matches(model, scene, scene.key_times())


def test_world_pose_between_keys(scene_and_model):
    scene, model = scene_and_model
    times = between_times(scene)
    assert len(times) > 80
    assert_matches(model, scene, times)


def test_world_pose_held_before_first_and_after_last_key(scene_and_model):
    scene, model = scene_and_model
    keys = scene.key_times()
    before = [0.0, 0.25, keys[0] - 0.01]
    after = [keys[-1] + 0.01, 2.3, scene.local_stop, scene.local_stop + 3.0]  # last one clamps
    pos, rot, clamped = assert_matches(model, scene, before + after)
    assert clamped[-1] == pytest.approx(scene.local_stop)
    # held really means constant: equal to the pose at the first / last key
    first, _, _ = exported(model, scene, [keys[0]])
    last, _, _ = exported(model, scene, [keys[-1]])
    tol = position_tolerance(pos)
    assert np.abs(pos[:len(before)] - first).max() <= tol
    assert np.abs(pos[len(before):] - last).max() <= tol


def test_reference_slerp_equals_euler_for_single_axis_segments(scene_and_model):
    """The premise of the tight between-key tolerance, in double precision."""
    scene, _ = scene_and_model
    times = np.linspace(0.0, scene.local_stop, 101)
    euler = fbx_fixture.reference_poses(scene, times, "euler")
    slerp = fbx_fixture.reference_poses(scene, times, "slerp")
    assert np.abs(euler[0] - slerp[0]).max() < 1e-12
    assert np.abs(euler[1] - slerp[1]).max() < 1e-12


def test_reference_changes_over_the_clip(scene_and_model):
    """Guard against a vacuous comparison: every node really moves."""
    scene, _ = scene_and_model
    pos, rot = reference(scene, [0.0, 1.0, 1.5, 2.5])
    assert np.all(np.abs(np.diff(pos, axis=0)).max(axis=(0, 2)) > 0.1)
    assert np.all(np.abs(np.diff(rot, axis=0)).max(axis=(0, 2, 3)) > 0.1)


def test_two_axis_segment_follows_slerp_of_the_keys(tmp_path):
    """Hand turns about x and z at once (20 and 30 degrees, then more).

    At Hand's key times the file's Euler keys are met exactly.  Between them
    assimp's keys (quaternions) are slerped, which is not FBX's per-axis
    Euler path: the export then matches the slerp reference to float
    precision and differs from the Euler reference by the real amount
    (~1.4 degrees, ~0.036 units at Tip with these keys).
    """
    scene = fbx_fixture.default_scene()
    hand = scene.node("Hand")
    hand.anim["R"] = [(0.75, (0.0, 0.0, 0.0)), (1.25, (20.0, 0.0, 30.0)),
                      (1.75, (-10.0, 15.0, 45.0))]
    model = load_scene(tmp_path, scene)
    assert_matches(model, scene, [t for t, _ in hand.anim["R"]], "euler")
    times = between_times(scene)
    assert_matches(model, scene, times, "slerp")
    pos, _, clamped = exported(model, scene, times)
    euler_pos, _ = reference(scene, clamped, "euler")
    slerp_pos, _ = reference(scene, clamped, "slerp")
    gap = np.abs(euler_pos - slerp_pos).max()
    assert 0.01 < gap < 0.1
    assert np.abs(pos - euler_pos).max() <= gap + position_tolerance(euler_pos)


# A channel mid-chain (Hand_$AssimpFbx$_Rotation) must still bring the rest of
# the chain, the real node Hand and its unanimated child Tip into the skeleton.


def test_real_nodes_below_the_last_animated_helper_are_exported(tmp_path):
    scene = fbx_fixture.static_tip_scene()
    model = load_scene(tmp_path, scene)
    data = export_poses(model, 0, [1.0])
    assert data["joints"] == REAL
    assert data["parents"] == [-1, 0, 1]
    assert_matches(model, scene, [0.5, 1.0, 1.6, 2.5])
