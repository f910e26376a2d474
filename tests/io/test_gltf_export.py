"""glTF 2.0 export (game/io/export/): every file it writes passes the
Khronos glTF-Validator with no errors, and read back through the viewer's
own loader it gives the source's world poses (at every key time and
halfway between keys, within 1e-5 of the skeleton size) and skinned
vertices, for the shipped models and every animated file of the assimp
test models that loads; three.js reads the same poses from it.

Real files, the real libassimp, the real validator and three.js (Node.js:
./test.sh installs them; without them these tests fail naming what to install).
"""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from game.analysis.pose_export import sample_pose
from game.anim import skinning
from game.core.errors import ModelError, OutputError
from game.io.export.gltf import export_gltf
from game.io.export.gltf_skeleton import node_names
from game.io.load import load_model

import gltf_tools
from model_files import model_path

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ASSETS = os.path.join(ROOT, "assets", "models")
SHIPPED = ["Boxing_Toes.bvh", "animation_with_skeleton.fbx", "01_01.bvh"]
TOLERANCE = 1e-5             # of the skeleton size (the bound)
VERTEX_TIMES = 12            # times at which skinned vertices are compared (each a full deform)

# Every file of assimp-testmodels 5.2.5 that loads with clips (found by loading all of them
# with libassimp 6.0.5; the invalid/ folder left out).
ANIMATED = [
    "3DS/CameraRollAnim.3ds", "3DS/CameraRollAnimWithChildObject.3ds", "3DS/RotatingCube.3DS",
    "3DS/TargetCameraAnim.3ds", "ASE/CameraRollAnim.ase", "ASE/CameraRollAnimWithChildObject.ase",
    "ASE/MotionCaptureROM.ase", "ASE/RotatingCube.ASE", "ASE/TargetCameraAnim.ase", "ASE/anim.ASE",
    "ASE/anim2.ASE", "BVH/01_01.bvh", "BVH/01_03.bvh", "BVH/Boxing_Toes.bvh", "CSM/ThomasFechten.csm",
    "Collada/anims_with_full_rotations_between_keys.DAE", "Collada/box_nested_animation.dae",
    "Collada/library_animation_clips.dae", "FBX/animation_with_skeleton.fbx", "FBX/huesitos.fbx",
    "IRR/multipleAnimators.irr", "LWS/move_x.lws", "LWS/move_x_oldformat_56.lws",
    "LWS/move_x_oldformat_6.lws", "LWS/move_x_post_constant.lws", "LWS/move_x_post_linear.lws",
    "LWS/move_x_post_offset_repeat.lws", "LWS/move_x_post_repeat.lws", "LWS/move_x_post_reset.lws",
    "LWS/move_xz_bezier.lws", "LWS/move_xz_hermite.lws", "LWS/move_xz_linear.lws",
    "LWS/move_xz_spline.lws", "LWS/move_xz_stepped.lws", "LWS/move_y_pre_ofrep_post_osc.lws",
    "MDL/MDL (HL1)/alpha_test.mdl", "MDL/MDL (HL1)/blend_additive.mdl", "MDL/MDL (HL1)/chrome_sphere.mdl",
    "MDL/MDL (HL1)/duplicate_bodyparts.mdl",
    "MDL/MDL (HL1)/duplicate_sequence_groups/duplicate_sequence_groups.mdl",
    "MDL/MDL (HL1)/duplicate_sequences.mdl", "MDL/MDL (HL1)/duplicate_submodels.mdl",
    "MDL/MDL (HL1)/man.mdl", "MDL/MDL (HL1)/sequence_transitions.mdl",
    "MDL/MDL (HL1)/unnamed_bodyparts.mdl", "MDL/MDL (HL1)/unnamed_bones.mdl",
    "MDL/MDL (HL1)/unnamed_sequence_groups/unnamed_sequence_groups.mdl",
    "MDL/MDL (HL1)/unnamed_sequences.mdl", "SMD/WusonSMD.smd", "SMD/holy_grailref.smd", "SMD/triangle.smd",
    "X/BCN_Epileptic.X", "X/Testwuson.X", "X/anim_test.x",
    "glTF2/glTF-Sample-Models/AnimatedMorphCube-glTF/AnimatedMorphCube.gltf",
    "glTF2/simple_skin/simple_skin.gltf",
]


def _load(path):
    model = load_model(path)
    model.source = path
    return model


def check_times(clip):
    """Every key time of ``clip`` within [0, duration] and halfway between consecutive ones."""
    keys = np.unique(np.concatenate([clip.tracks(k).times for k in ("translation", "rotation", "scale")]
                                    + [clip.weights.times]))
    keys = keys[(keys >= 0) & (keys <= clip.duration)]
    if len(keys) == 0:
        return np.array([0.0])
    return np.unique(np.concatenate([keys, (keys[:-1] + keys[1:]) / 2.0]))


def matched_clip(source, clip_index, back):
    """The read-back clip of the source's ``clip_index``: the same index when
    every clip came back (they keep their order; names can repeat), else by name."""
    if len(back.clips) == len(source.clips):
        return clip_index
    names = [c.name for c in back.clips]
    name = source.clips[clip_index].name
    return names.index(name) if name in names else clip_index


def joint_errors(source, back, clip_index, times):
    """(largest distance between the source's and the read-back file's world
    joint positions over ``times``, over the source's skeleton size; joints compared)."""
    a, _, _ = sample_pose(source, clip_index, list(times))
    b, _, _ = sample_pose(back, matched_clip(source, clip_index, back), list(times))
    names_b = {n: j for j, n in enumerate(back.skeleton.names)}
    shown = [int(j) for j in source.skeleton.visible_indices()]
    written = node_names(source.skeleton.names)                 # unnamed: joint<j>; repeats: _<j>
    missing = [j for j in shown if written[j] not in names_b]
    # a static root may become the read-back scene's root node (not a joint): its children say where it is
    assert all(static_root(source, j) for j in missing), [written[j] for j in missing]
    shown = [j for j in shown if j not in missing]
    pa = a[:, shown, :3, 3]
    pb = b[:, [names_b[written[j]] for j in shown], :3, 3]
    return float(np.linalg.norm(pa - pb, axis=-1).max()) if len(shown) else 0.0, model_size(source, a)


def model_size(model, world):
    """The box diagonal of the visible joints over the posed ``world`` (T, J, 4, 4),
    or, when they do not spread (one joint turning in place), of the rest vertices too."""
    points = [world[:, model.skeleton.visible_indices()][..., :3, 3].reshape(-1, 3)]
    points += [skinning.deform_mesh(mesh, world[0])[0] for mesh in model.meshes if len(mesh.vertices)]
    joints = points[0]
    size = float(np.linalg.norm(np.ptp(joints, axis=0))) if len(joints) else 0.0
    if size > 0 or len(points) == 1:
        return size
    every = np.concatenate(points)
    return float(np.linalg.norm(np.ptp(every, axis=0)))


def static_root(model, joint):
    """A joint that nothing moves: no clip animates it or a joint above it
    (so a reader can take it for scene structure, not a joint: the root of a
    one-root glTF scene, a leaf beside the skeleton)."""
    animated = {int(j) for clip in model.clips for k in ("translation", "rotation", "scale")
                for j in clip.tracks(k).joints}
    parents = model.skeleton.parents
    while joint >= 0:
        if joint in animated:
            return False
        joint = int(parents[joint])
    return True


def vertex_errors(source, back, clip_index, times):
    """Largest distance between the source's and the read-back skinned (and
    morphed) world vertices, mesh by mesh in order, and the vertices' box diagonal."""
    a, wa, _ = sample_pose(source, clip_index, list(times))
    b, wb, _ = sample_pose(back, matched_clip(source, clip_index, back), list(times))
    worst, extent = 0.0, []
    exported = [m for m in source.meshes if len(m.faces) and len(m.vertices)]
    assert len(back.meshes) == len(exported)
    bases_a, bases_b = source.morph_bases(), back.morph_bases()
    for mine, theirs in zip(exported, paired(source, exported, back.meshes)):
        ia = next(k for k, mesh in enumerate(source.meshes) if mesh is mine)
        m = next(k for k, mesh in enumerate(back.meshes) if mesh is theirs)
        for k in range(len(times)):
            va, _ = skinning.deform_mesh(mine, a[k], wa[k, bases_a[ia]:bases_a[ia + 1]])
            vb, _ = skinning.deform_mesh(theirs, b[k], wb[k, bases_b[m]:bases_b[m + 1]])
            worst = max(worst, float(np.linalg.norm(va - vb, axis=1).max()))
            extent.append(va)
    points = np.concatenate(extent) if extent else np.zeros((0, 3))
    size = float(np.linalg.norm(points.max(axis=0) - points.min(axis=0))) if len(points) else 0.0
    return worst, size


def paired(source, mine, theirs):
    """``theirs`` in the order of ``mine`` (the importer may order meshes
    differently): each takes the first one left with its written name
    (its own, or ``mesh<index>``) and vertex count."""
    left = list(theirs)
    out = []
    for mesh in mine:
        index = next(k for k, m in enumerate(source.meshes) if m is mesh)
        key = (mesh.name or f"mesh{index}", len(mesh.vertices))
        match = next(m for m in left if (m.name, len(m.vertices)) == key)
        left.remove(match)
        out.append(match)
    return out


def round_trip(path, tmp_path, suffix=".glb"):
    source = _load(path)
    out = str(tmp_path / (os.path.basename(path).replace(" ", "_") + suffix))
    result = export_gltf(source, out)
    return source, _load(out), out, result


def assert_same_motion(source, back):
    for index, clip in enumerate(source.clips):
        times = check_times(clip)
        error, size = joint_errors(source, back, index, times)
        assert error <= TOLERANCE * max(size, 1e-9) + 1e-12, (clip.name, error, size)
        picked = times[np.linspace(0, len(times) - 1, min(VERTEX_TIMES, len(times))).astype(int)]
        error, size = vertex_errors(source, back, index, picked)
        assert error <= TOLERANCE * max(size, 1e-9) + 1e-12, (clip.name, "vertices", error, size)


@pytest.fixture(scope="module")
def validated(tmp_path_factory):
    """Every file of ANIMATED and SHIPPED exported, and the validator's reports (one node run)."""
    folder = tmp_path_factory.mktemp("exports")
    done = {}
    for name in ANIMATED:
        done[name] = round_trip(model_path(name), folder)
    for name in SHIPPED:
        done["assets/" + name] = round_trip(os.path.join(ASSETS, name), folder)
    gltf_tools.require_node()
    run = gltf_tools.run_tool("validate.mjs", [entry[2] for entry in done.values()], timeout=600)
    reports = {json.loads(line)["file"]: json.loads(line) for line in run.stdout.splitlines()}
    return done, reports


@pytest.mark.parametrize("name", ANIMATED + ["assets/" + n for n in SHIPPED])
def test_every_export_is_valid_and_reads_back_with_the_same_motion(validated, name):
    done, reports = validated
    source, back, out, result = done[name]
    report = reports[out]
    assert report["errors"] == 0, report["messages"][:5]
    assert report["warnings"] == 0, report["messages"][:5]
    assert len(back.clips) == len(result.clips) >= 1
    assert_same_motion(source, back)


def test_the_shipped_fbx_keeps_its_keys_skin_and_material(tmp_path):
    """The FBX keeps its own key times (no resampling), one skin whose
    inverse binds are the bones' offsets, the viewer's four influences, and
    its material's colour."""
    source, back, out, result = round_trip(os.path.join(ASSETS, "animation_with_skeleton.fbx"), tmp_path)
    clip = result.clips[0]
    keys = 0                                   # a track holding one value becomes one key
    for kind in ("translation", "rotation", "scale"):
        tracks = source.clips[0].tracks(kind)
        for k in range(len(tracks.joints)):
            values = tracks.values[tracks.offsets[k]:tracks.offsets[k + 1]]
            keys += len(values) if np.any(values != values[:1]) else 1
    assert clip.exact == clip.channels == 45 and clip.keys == keys < 126    # 15 joints, 3 kinds
    document = glb_json(out)
    assert len(document["skins"]) == 1 and len(document["skins"][0]["joints"]) == 14
    material = document["materials"][0]["pbrMetallicRoughness"]
    assert material["baseColorFactor"] == pytest.approx([0.8, 0.8, 0.8, 1.0])
    mesh = back.meshes[0]
    assert len(mesh.bone_joints) == 14 and np.allclose(np.sort(np.abs(mesh.offsets.ravel())),
                                                       np.sort(np.abs(source.meshes[0].offsets.ravel())),
                                                       atol=1e-6)


def glb_json(path):
    with open(path, "rb") as handle:
        data = handle.read()
    length = int.from_bytes(data[12:16], "little")
    return json.loads(data[20:20 + length])


def test_three_js_reads_the_source_s_poses(tmp_path):
    """An independent reader: three.js's GLTFLoader and AnimationMixer on the
    exported files give the source's world joint positions and skinned
    vertices (within 1e-5 of the skeleton size)."""
    for path in (os.path.join(ASSETS, "Boxing_Toes.bvh"), os.path.join(ASSETS, "animation_with_skeleton.fbx"),
                 model_path("X/BCN_Epileptic.X")):
        source, _, out, _ = round_trip(path, tmp_path)
        clip = source.clips[0]
        times = [0.0, clip.duration * 0.31, clip.duration * 0.5, clip.duration]
        three = gltf_tools.three_poses(out, times)["clips"][clip.name]
        world, weights, _ = sample_pose(source, 0, times)
        shown = [int(j) for j in source.skeleton.visible_indices()]
        ours = world[:, shown][..., :3, 3]                           # (T, J, 3)
        theirs = np.array([three["joints"][source.skeleton.names[j]] for j in shown])
        theirs = theirs.swapaxes(0, 1) if theirs.shape[:2] == (len(shown), len(times)) else theirs
        size = float(np.linalg.norm(np.ptp(ours.reshape(-1, 3), axis=0)))
        assert np.linalg.norm(ours - theirs, axis=-1).max() <= TOLERANCE * size, path
        for index, mesh in enumerate(source.meshes):
            skinned = np.array(three["skinned"][mesh.name or f"mesh{index}"])     # as written
            for k in range(len(times)):
                vertices, _ = skinning.deform_mesh(mesh, world[k])
                assert np.linalg.norm(vertices - skinned[k], axis=1).max() <= TOLERANCE * size, (path, k)


def test_a_gltf_file_holds_the_same_as_the_glb(tmp_path):
    source, back, out, _ = round_trip(os.path.join(ASSETS, "animation_with_skeleton.fbx"), tmp_path, ".gltf")
    assert gltf_tools.validate(out)["errors"] == 0
    with open(out) as handle:
        assert json.load(handle)["buffers"][0]["uri"].startswith("data:application/octet-stream;base64,")
    assert_same_motion(source, back)


def test_one_clip_or_all(tmp_path):
    path = model_path("Collada/library_animation_clips.dae")
    source = _load(path)
    assert len(source.clips) == 2
    every = export_gltf(source, str(tmp_path / "all.glb"))
    one = export_gltf(source, str(tmp_path / "one.glb"), source.clips[1].name)
    by_index = export_gltf(source, str(tmp_path / "index.glb"), "0")
    assert [c.name for c in every.clips] == [c.name for c in source.clips]
    assert [c.name for c in one.clips] == [source.clips[1].name]
    assert [c.name for c in by_index.clips] == [source.clips[0].name]
    with pytest.raises(ModelError, match="has no clip 'Dance'"):
        export_gltf(source, str(tmp_path / "x.glb"), "Dance")
    assert not (tmp_path / "x.glb").exists()


def test_a_model_without_animation_is_its_static_scene(tmp_path):
    path = model_path("glTF2/BoxTextured-glTF/BoxTextured.gltf")
    source = _load(path)
    assert not source.clips
    result = export_gltf(source, str(tmp_path / "box.glb"))
    assert result.clips == [] and "no animation" in result.summary()
    report = gltf_tools.validate(str(tmp_path / "box.glb"))
    assert report["errors"] == 0
    document = glb_json(str(tmp_path / "box.glb"))
    assert "animations" not in document and len(document["images"]) == 1      # the texture, embedded


def run_main(*args):
    return subprocess.run([sys.executable, os.path.join(ROOT, "main.py"), *args], capture_output=True,
                          text=True, timeout=300)


def test_the_command_line_writes_and_says_what(tmp_path):
    out = tmp_path / "boxing.glb"
    result = run_main(os.path.join(ASSETS, "Boxing_Toes.bvh"), "--export", str(out))
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith(f"wrote {out} (") and "26 joint nodes" in result.stdout
    assert out.stat().st_size > 100_000 and os.listdir(tmp_path) == ["boxing.glb"]


@pytest.mark.parametrize("args, status, message", [
    (["--export", "{t}/out.fbx"], 1, "the file name must end in .glb or .gltf"),
    (["--export", "{t}/nowhere/out.glb"], 1, "does not exist"),
    (["--export", "{t}/out.glb", "--clip", "Dance"], 1, "has no clip 'Dance'"),
    (["--export", "{t}/out.glb", "--reduce", "lots"], 2, "--reduce"),
    (["--reduce", "1%"], 2, "--reduce is only used with --export"),
    (["--export", "{t}/out.glb", "--screenshot", "{t}/x.png"], 2, "use only one of"),
])
def test_bad_exports_are_one_line_and_write_nothing(tmp_path, args, status, message):
    args = [a.replace("{t}", str(tmp_path)) for a in args]
    result = run_main(os.path.join(ASSETS, "Boxing_Toes.bvh"), *args)
    assert result.returncode == status, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in result.stderr
    assert os.listdir(tmp_path) == []                  # nothing half-written


def test_an_unwritable_folder_is_one_error_and_leaves_nothing(tmp_path):
    if os.geteuid() == 0:
        folder = "/proc/1"                              # root writes anywhere else
    else:
        folder = str(tmp_path / "locked")
        os.mkdir(folder, 0o500)
    source = _load(os.path.join(ASSETS, "animation_with_skeleton.fbx"))
    with pytest.raises(OutputError, match="cannot write the export"):
        export_gltf(source, os.path.join(folder, "out.glb"))
    assert not any(n.startswith(".export-") for n in os.listdir(folder))


@pytest.mark.parametrize("name, tolerance", [("01_01.bvh", "0.1%"), ("animation_with_skeleton.fbx", "1%")])
def test_a_reduced_export_stays_within_its_tolerance(tmp_path, name, tolerance):
    """--reduce: fewer keys in the file, it validates, and read back its world
    joint positions stay within the tolerance of the source's at every
    original key time and halfway (plus float32 noise)."""
    from game.anim.reduce import parse_tolerance, skeleton_size
    source = _load(os.path.join(ASSETS, name))
    out = str(tmp_path / "reduced.glb")
    result = export_gltf(source, out, reduce=tolerance)
    reduction = result.clips[0].reduction
    limit = parse_tolerance(tolerance, skeleton_size(source, 0))
    assert reduction.keys_after < reduction.keys_before and reduction.max_error <= limit
    assert result.clips[0].keys <= reduction.keys_after + 1          # + the key holding to the end
    assert gltf_tools.validate(out)["errors"] == 0
    error, size = joint_errors(source, _load(out), 0, check_times(source.clips[0]))
    assert error <= limit + TOLERANCE * size, (error, limit)
    line = result.report_lines()[1]
    assert line.startswith(f"clip '{source.clips[0].name}': {reduction.keys_before} -> {reduction.keys_after} keys")


def test_info_reports_the_reduction_without_writing(tmp_path):
    result = run_main(os.path.join(ASSETS, "animation_with_skeleton.fbx"), "--info", "--reduce", "1%")
    assert result.returncode == 0, result.stderr
    last = result.stdout.strip().splitlines()[-1]
    assert last.startswith("clip 'Armature|ArmatureAction': 126 -> ") and "of the skeleton size" in last


def test_fbx_helper_chains_fold_into_their_joints(tmp_path):
    """tests/fbx_fixture.py's FBX with pivots, offsets and pre/post rotations:
    assimp gives 17 helper nodes; the export has the 3 real joints, their
    rotation and scale keys where they are (exact), the translation that
    the animated pivots move sampled and refined; the poses read back (and in
    three.js) match at the keys, halfway and anywhere between."""
    import fbx_fixture
    path = str(tmp_path / "pivot.fbx")
    fbx_fixture.write_pivot_fbx(path)
    source, back, out, result = round_trip(path, tmp_path)
    assert int(source.skeleton.hidden.sum()) == 17 and back.skeleton.names == ["Arm", "Hand", "Tip"]
    clip = result.clips[0]
    assert clip.channels == 9 and clip.exact == 7                  # Arm's and Hand's translation sampled
    assert gltf_tools.validate(out)["errors"] == 0
    for times in (check_times(source.clips[0]), np.linspace(0.0, source.clips[0].duration, 1001)):
        error, size = joint_errors(source, back, 0, times)
        assert error <= TOLERANCE * size, error / size
    times = [0.0, 0.6, 1.234, 2.5]
    three = gltf_tools.three_poses(out, times)["clips"][source.clips[0].name]
    world, _, _ = sample_pose(source, 0, times)
    for name in ("Arm", "Hand", "Tip"):
        ours = world[:, source.skeleton.names.index(name), :3, 3]
        assert np.linalg.norm(ours - np.array(three["joints"][name]), axis=-1).max() <= TOLERANCE * size


@pytest.mark.parametrize("name, check", [
    ("Collada/kwxport_test_vcolors.dae", "no UVs: its material goes without the texture"),
    ("LWO/LWO2/uvtest.lwo", "a PNG with an ICC profile, gamma and pixel size: converted, embedded once"),
    ("glTF2/BoxWithInfinites-glTF-Binary/BoxWithInfinites.glb", "infinite vertex positions: 0, a warning"),
])
def test_awkward_static_files_still_export_valid(tmp_path, name, check):
    """Found by exporting every file of the test models that loads (343 files: all valid)."""
    source = _load(model_path(name))
    out = str(tmp_path / "out.glb")
    result = export_gltf(source, out)
    report = gltf_tools.validate(out)
    assert report["errors"] == 0 and report["warnings"] == 0, (check, report["messages"][:3])
    document = glb_json(out)
    if name.endswith(".lwo"):
        assert len(document["images"]) == 1
    if "Infinites" in name:
        assert any("not finite" in w for w in result.warnings)


def test_edge_scenes_are_valid_glTF(tmp_path):
    """A skeleton with no clip and no mesh (no buffer at all); a skinned mesh
    whose unweighted vertices move with one of its own bones (a skin joint
    is never listed twice)."""
    import dataclasses
    bare = dataclasses.replace(_load(os.path.join(ASSETS, "01_01.bvh")), clips=[], meshes=[])
    for suffix in (".glb", ".gltf"):
        out = str(tmp_path / ("bare" + suffix))
        export_gltf(bare, out)
        assert gltf_tools.validate(out)["errors"] == 0
    fbx = _load(os.path.join(ASSETS, "animation_with_skeleton.fbx"))
    mesh = fbx.meshes[0]
    keep = mesh.weight_vertex >= 10                          # vertices 0-9 lose their weights
    loose = dataclasses.replace(mesh, weight_vertex=mesh.weight_vertex[keep], weight_bone=mesh.weight_bone[keep],
                                weight_value=mesh.weight_value[keep], node_joint=int(mesh.bone_joints[0]),
                                node_offset=np.linalg.inv(fbx.skeleton.rest_matrix[mesh.bone_joints[0]]))
    model = dataclasses.replace(fbx, meshes=[loose])
    out = str(tmp_path / "loose.glb")
    export_gltf(model, out)
    report = gltf_tools.validate(out)
    assert report["errors"] == 0, report["messages"][:3]
    joints = glb_json(out)["skins"][0]["joints"]
    assert len(joints) == len(set(joints)) == len(mesh.bone_joints) + 1
