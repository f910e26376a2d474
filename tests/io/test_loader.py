"""The loader on real files (assimp-testmodels) and on a BVH checked on paper,
with each libassimp the machine has (tests/assimp_choice.py)."""
import os

import numpy as np
import pytest

from game.analysis.pose_export import export_poses
from game.core.errors import ModelError
from game.core.model import DEFAULT_TICKS_PER_SECOND
from game.io.load import load_model
from game.io.worker import process as import_worker

# every test here runs once with the wheel's libassimp and once with the system's
pytestmark = pytest.mark.usefixtures("each_library")

PAPER_BVH = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Chest
  {
    OFFSET 0 10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 5 0
    }
  }
}
MOTION
Frames: 4
Frame Time: 0.5
0 0 0 0 0 0 0 0 0
10 0 0 0 0 0 90 0 0
20 0 0 0 0 0 170 0 0
20 0 0 0 0 0 190 0 0
"""

# Hips moves +10 x per frame for two frames; Chest turns about z: 0, 90,
# 170, 190 degrees at 0, 0.5, 1.0, 1.5 s.  End site = chest + Rz(a) (0, 5, 0).
S45 = 5 * np.sqrt(0.5)
PAPER_EXPECTED = {
    0.0: [[0, 0, 0], [0, 10, 0], [0, 15, 0]],
    0.25: [[5, 0, 0], [5, 10, 0], [5 - S45, 10 + S45, 0]],     # 45 degrees
    0.5: [[10, 0, 0], [10, 10, 0], [5, 10, 0]],                 # 90 degrees
    1.25: [[20, 0, 0], [20, 10, 0], [20, 5, 0]],                # 180: 170 -> 190 the short way
    9.0: [[20, 0, 0], [20, 10, 0], [20 + 5 * np.sin(np.radians(10)), 10 - 5 * np.cos(np.radians(10)), 0]],
}


def test_the_worker_opens_the_chosen_library(each_library):
    worker = import_worker.worker()
    worker.wait_ready()
    kind = {"wheel": "cmeel-assimp wheel", "system": "system library"}[each_library]
    assert worker.library.startswith("libassimp ") and f"({kind}: " in worker.library
    assert worker.library_problem == ""


def test_paper_bvh_through_loader_and_systems(tmp_path):
    path = tmp_path / "paper.bvh"
    path.write_text(PAPER_BVH)
    model = load_model(str(path))
    assert model.skeleton.names == ["Hips", "Chest", "EndSite_Chest"]
    assert list(model.skeleton.parents) == [-1, 0, 1]
    clip = model.clips[0]
    assert clip.duration == pytest.approx(1.5) and clip.ticks_per_second == pytest.approx(2.0)
    times = list(PAPER_EXPECTED)
    data = export_poses(model, 0, times)
    assert data["times"] == [0.0, 0.25, 0.5, 1.25, 1.5]       # clamped to the duration
    got = np.array(data["world_positions"])
    for k, t in enumerate(times):
        assert got[k] == pytest.approx(np.array(PAPER_EXPECTED[t], float), abs=1e-4), t
    chest = np.array(data["world_rotations"])[3, 1]           # 180 degrees about z at 1.25 s
    assert np.abs(chest) == pytest.approx([0, 0, 0, 1], abs=1e-6)


ANIMATED = [
    # file, joints, first clip duration (s), animated joints
    ("BVH/01_01.bvh", 38, 22.925, 31),
    ("BVH/01_03.bvh", 38, 37.583, 31),
    ("BVH/Boxing_Toes.bvh", 26, 30.68, 21),
    ("FBX/animation_with_skeleton.fbx", 17, 0.8333, 15),
    ("FBX/huesitos.fbx", 12, 1.56, 10),
    ("X/BCN_Epileptic.X", 57, 3.3, 57),
    ("X/anim_test.x", 4, 1.0, 4),
    ("X/Testwuson.X", 39, 0.967, 39),
    ("glTF2/simple_skin/simple_skin.gltf", 2, 5.5, 1),
    ("Collada/box_nested_animation.dae", 2, 1.667, 1),
    ("Collada/anims_with_full_rotations_between_keys.DAE", 64, 11.967, 64),
    ("CSM/ThomasFechten.csm", 44, 20.325, 43),
    ("SMD/WusonSMD.smd", 1, 0.0, 1),
    ("ASE/MotionCaptureROM.ase", 28, 45.167, 23),
    ("MDL/MDL (HL1)/man.mdl", 9, 2.0, 8),          # its first clip, "reference", is still
]
CLIP = {"MDL/MDL (HL1)/man.mdl": 1}


@pytest.mark.parametrize("name, joints, duration, animated", ANIMATED, ids=[a[0] for a in ANIMATED])
def test_animated_files_load_and_animate(models, name, joints, duration, animated):
    model = load_model(os.path.join(models, name))
    skeleton = model.skeleton
    assert skeleton.count == joints
    assert np.all(skeleton.parents < np.arange(joints))          # parent-first
    assert model.clips[0].duration == pytest.approx(duration, abs=1e-3)
    clip_index = CLIP.get(name, 0)
    clip = model.clips[clip_index]
    duration = clip.duration
    assert len(clip.animated_joints()) == animated
    for kind in ("translation", "rotation", "scale"):
        tracks = clip.tracks(kind)
        assert np.all(np.isfinite(tracks.times)) and np.all(np.isfinite(tracks.values))
    assert np.allclose(np.linalg.norm(clip.rotation.values, axis=1), 1.0)
    last_key = max(clip.tracks(k).times.max(initial=0.0) for k in ("translation", "rotation", "scale"))
    times = np.linspace(0, min(duration, last_key), 5).tolist()   # man.mdl's keys end long before its duration
    data = export_poses(model, clip_index, times)
    positions = np.array(data["world_positions"])
    assert np.all(np.isfinite(positions))
    assert np.allclose(np.linalg.norm(np.array(data["world_rotations"]), axis=2), 1.0)
    if duration > 0:
        size = max(np.ptp(positions.reshape(-1, 3), axis=0).max(), 1e-9)
        rotations = np.array(data["world_rotations"])
        turned = 1 - np.abs(np.einsum("tji,ji->tj", rotations, rotations[0])).min()
        moved = np.abs(positions - positions[:1]).max() / size
        assert moved > 1e-4 or turned > 1e-6, "the pose never changes"


def test_sign_flips_in_real_mocap_take_the_short_way(models):
    """01_01.bvh has consecutive rotation keys with opposite signs; halfway
    between them the joint is halfway in angle, not spun the long way."""
    from game.analysis import diagnostics
    from game.anim.clip_library import ClipLibrary
    model = load_model(os.path.join(models, "BVH/01_01.bvh"))
    clip = model.clips[0]
    flips = diagnostics.sign_flips(clip)
    assert flips, "expected sign flips in this file"
    joint = next(iter(flips))
    track = clip.rotation.track(joint)
    k = int(np.flatnonzero(np.einsum("ki,ki->k", track.values[:-1], track.values[1:]) < 0)[0])
    q0, q1 = (v / np.linalg.norm(v) for v in track.values[k:k + 2])   # stored unit to float32 precision
    mid_time = (track.times[k] + track.times[k + 1]) / 2
    _, rotations, _ = ClipLibrary(model).sample(0, np.array([mid_time]))
    mid = rotations[0, joint]
    angle = lambda a, b: 2 * np.arccos(min(1.0, abs(float(np.dot(a, b)))))
    assert angle(q0, mid) == pytest.approx(angle(q0, q1) / 2, abs=1e-9)
    assert angle(q0, mid) < 0.2


def test_skinned_mesh_data(models):
    model = load_model(os.path.join(models, "X/BCN_Epileptic.X"))
    assert len(model.meshes) == 3
    total = sum(len(m.vertices) for m in model.meshes)
    assert total == 15378
    for mesh in model.meshes:
        assert mesh.faces.shape[1] == 3 and mesh.faces.max() < len(mesh.vertices)
        assert mesh.offsets.shape == (len(mesh.bone_joints), 4, 4)
        sums = np.bincount(mesh.weight_vertex, weights=mesh.weight_value, minlength=len(mesh.vertices))
        assert np.allclose(sums, 1.0, atol=1e-3)
        assert np.all(mesh.bone_joints >= 0) and np.all(mesh.bone_joints < model.skeleton.count)


@pytest.mark.parametrize("name", ["FBX/huesitos.fbx", "BVH/01_01.bvh", "CSM/ThomasFechten.csm"])
def test_rest_pose_matches_offset_matrices(models, name):
    """Where a file's rest pose is its bind pose (these three; in many files
    it is not), world(bone) @ offset(bone) is the mesh node's transform: an
    independent check of the rest transforms and the scene above the skeleton."""
    model = load_model(os.path.join(models, name))
    from game.app.world import World
    w = World()
    try:
        w.spawn(model, clip=len(model.clips))          # the rest pose
        world = next(iter(w.store)).world[0]
    finally:
        w.close()
    mesh = model.meshes[0]
    assert len(mesh.bone_joints) > 0
    for b, joint in enumerate(mesh.bone_joints):
        # offsets are float32 in the file, bones sit ~3600 units from the origin
        scale = max(np.abs(mesh.node_matrix).max(), np.abs(world[:, :3, 3]).max())
        assert world[joint] @ mesh.offsets[b] == pytest.approx(mesh.node_matrix, abs=1e-5 * scale)


def test_static_model_has_no_joints_but_meshes(models):
    model = load_model(os.path.join(models, "Collada/human.zae"))
    assert model.skeleton.count == 0 and not model.clips
    assert sum(len(m.vertices) for m in model.meshes) > 50000


@pytest.mark.parametrize("content, problem", [
    (None, "no such file"),
    (b"", "is empty"),
    (b"this is not a model at all\n" * 10, "not a model assimp can read"),
])
def test_bad_files(tmp_path, content, problem):
    path = tmp_path / "bad.fbx"
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(ModelError, match=problem) as info:
        load_model(str(path))
    assert str(path) in str(info.value)


def test_zero_ticks_per_second_means_25(models):
    model = load_model(os.path.join(models, "3DS/RotatingCube.3DS"))
    clip = model.clips[0]
    assert clip.ticks_per_second_defaulted and clip.ticks_per_second == DEFAULT_TICKS_PER_SECOND == 25.0
    assert clip.duration == pytest.approx(7.24)
    from game.analysis.info import describe
    assert "25 ticks/s (file said 0; default used)" in describe(model)


def test_materials_give_the_diffuse_colour(models):
    model = load_model(os.path.join(models, "FBX/huesitos.fbx"))
    mesh = model.meshes[0]
    assert model.materials[mesh.material_index].diffuse == pytest.approx((0.41, 0.48, 0.71), abs=0.01)
    human = load_model(os.path.join(models, "Collada/human.zae"))
    assert [m.name for m in human.materials][:2] == ["DefaultSkin", "Eye_brown"]


def test_info_counts_vertices_with_more_than_four_weights(models):
    from game.analysis.info import describe
    text = describe(load_model(os.path.join(models, "FBX/animation_with_skeleton.fbx")))
    assert "2883 vertices have more than 4 weights" in text


def test_null_child_pointers_are_skipped(models):
    """assimp's RAW importer leaves NULL entries in a node's children."""
    model = load_model(os.path.join(models, "RAW/WithColor.raw"))
    assert model.meshes and model.skeleton.count == 0
