"""The glTF test tools (tools/gltf, through tests/gltf_tools.py) on real files.

The Khronos glTF-Validator has to pass assimp's valid glTF samples and fail
broken copies of them; three.js (tools/gltf/three_poses.mjs) has to pose
animated files as the viewer does, joint by joint and vertex by vertex, so
that the glTF exporter's tests can trust it as the independent reader.

Tolerances, relative to the size of the posed model (the largest extent of
its joints and vertices over the times): ``TOLERANCE`` = 1e-5 where the
file's rotation keys are unit quaternions.  Both readers sample float32 keys
(three.js into float32 buffers, the viewer into float32 packed joints) and
chain up to ~20 joints: float32 noise of ~6e-8 per step; measured 1e-8 to
9e-7 here, three.js against assimp 5e-7 on Blender GLBs (FIELD-NOTES), the
README's cross-check 6e-6.  simple_skin.gltf stores its keys to 3 digits
(|q|^2 - 1 up to 4.6e-4): three.js composes its matrices from the keys as
they are and the viewer normalises them, so there the bound is the keys' own
error (see test_simple_skin_matches_the_viewer).
"""
from __future__ import annotations

import base64
import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

import gltf_tools
from model_files import model_path, require_models

SIMPLE_SKIN = "glTF2/simple_skin/simple_skin.gltf"
MORPH_CUBE = "glTF2/glTF-Sample-Models/AnimatedMorphCube-glTF/AnimatedMorphCube.gltf"
BOX_GLTF = "glTF2/BoxTextured-glTF/BoxTextured.gltf"            # external .bin and .png
BOX_GLB = "glTF2/BoxTextured-glTF-Binary/BoxTextured.glb"       # PNG in the BIN chunk
MISSING_BIN = "glTF2/MissingBin/BoxTextured.gltf"

TOLERANCE = 1e-5
EXPORT_TIMEOUT = 120.0


# ---- helpers -------------------------------------------------------------------

def load_json(path: str) -> dict:
    with open(path) as handle:
        return json.load(handle)


def data_buffer(gltf: dict, accessor: int) -> tuple[dict, bytearray, int]:
    """The data: buffer behind ``accessor`` of an embedded .gltf: (buffer, its bytes, offset)."""
    acc = gltf["accessors"][accessor]
    view = gltf["bufferViews"][acc["bufferView"]]
    buffer = gltf["buffers"][view["buffer"]]
    data = bytearray(base64.b64decode(buffer["uri"].split(",", 1)[1]))
    return buffer, data, view.get("byteOffset", 0) + acc.get("byteOffset", 0)


def rotation_keys(gltf: dict) -> np.ndarray:
    """simple_skin's rotation keys (its one channel), float64 (K, 4)."""
    sampler = gltf["animations"][0]["samplers"][0]
    _, data, offset = data_buffer(gltf, sampler["output"])
    count = gltf["accessors"][sampler["output"]]["count"]
    return np.frombuffer(bytes(data[offset:offset + 16 * count]), np.float32).reshape(-1, 4).astype(np.float64)


def with_unit_keys(source: str, out) -> str:
    """A copy of simple_skin.gltf whose rotation keys are normalised (float32), min/max kept right."""
    gltf = load_json(source)
    output = gltf["animations"][0]["samplers"][0]["output"]
    buffer, data, offset = data_buffer(gltf, output)
    keys = rotation_keys(gltf)
    unit = (keys / np.linalg.norm(keys, axis=1, keepdims=True)).astype(np.float32)
    data[offset:offset + unit.nbytes] = unit.tobytes()
    buffer["uri"] = "data:application/octet-stream;base64," + base64.b64encode(bytes(data)).decode()
    gltf["accessors"][output]["min"] = unit.min(axis=0).tolist()
    gltf["accessors"][output]["max"] = unit.max(axis=0).tolist()
    path = os.path.join(str(out), "simple_skin_unit_keys.gltf")
    with open(path, "w") as handle:
        json.dump(gltf, handle)
    return path


def assimp_tool() -> str:
    """The ``assimp`` command: the cmeel-assimp wheel's in the venv, else the system's (assimp-utils)."""
    tool = os.path.join(sys.prefix, "bin", "assimp")
    if os.access(tool, os.X_OK):
        return tool
    tool = shutil.which("assimp")
    if tool is None:
        pytest.skip("no `assimp` command (the cmeel-assimp wheel of requirements.txt has one; "
                    "or apt-get install assimp-utils)")
    return tool


def export_glb(relative: str, out) -> str:
    """``relative`` (a test model) exported to a GLB by assimp's own exporter."""
    source = model_path(relative)
    target = os.path.join(str(out), os.path.splitext(os.path.basename(relative))[0] + ".glb")
    done = subprocess.run([assimp_tool(), "export", source, target, "-fglb2"], capture_output=True,
                          text=True, timeout=EXPORT_TIMEOUT, check=False)
    assert done.returncode == 0 and os.path.isfile(target), done.stdout + done.stderr
    return target


def viewer_poses(path: str, clip: int, times: list[float]) -> dict:
    from game.analysis.pose_export import export_poses
    from game.io.load import load_model
    return export_poses(load_model(path), clip, times, vertices=True)


def compare(path: str, times: list[float]) -> dict:
    """three.js against the viewer on every clip of ``path``: the largest
    differences, absolute and relative to the model's size."""
    three = gltf_tools.three_poses(path, times)
    assert three["clips"], f"{path}: three.js found no animation"
    worst = {"joint": 0.0, "rotation": 0.0, "vertex": 0.0, "size": 0.0, "joints": 0, "vertices": 0}
    for key, clip in three["clips"].items():
        mine = viewer_poses(path, clip["index"], times)
        if not key.startswith("animations["):
            assert mine["clip"] == key
        names = mine["joints"]
        assert set(names) <= set(clip["joints"]), f"joints three.js does not list: {set(names) - set(clip['joints'])}"
        points = [np.asarray(mine["world_positions"]).reshape(-1, 3)]
        if names:
            theirs = np.array([clip["joints"][n] for n in names]).transpose(1, 0, 2)
            ours = np.asarray(mine["world_positions"])
            worst["joint"] = max(worst["joint"], float(np.abs(theirs - ours).max()))
            theirs_q = np.array([clip["rotations"][n] for n in names]).transpose(1, 0, 2)
            ours_q = np.asarray(mine["world_rotations"])
            apart = np.minimum(np.abs(theirs_q - ours_q).max(-1), np.abs(theirs_q + ours_q).max(-1))
            worst["rotation"] = max(worst["rotation"], float(apart.max()))
        for mesh in mine["meshes"]:
            assert mesh["name"] in clip["skinned"], f"mesh {mesh['name']} not in {list(clip['skinned'])}"
            theirs = np.asarray(clip["skinned"][mesh["name"]])
            ours = np.asarray(mesh["vertices"])
            assert theirs.shape == ours.shape, (mesh["name"], theirs.shape, ours.shape)
            worst["vertex"] = max(worst["vertex"], float(np.abs(theirs - ours).max()))
            points.append(ours.reshape(-1, 3))
        worst["joints"] = max(worst["joints"], len(names))
        worst["vertices"] = max(worst["vertices"], sum(m["vertex_count"] for m in mine["meshes"]))
        every = np.concatenate([p for p in points if len(p)])
        worst["size"] = max(worst["size"], float(np.ptp(every, axis=0).max()))
    worst["joint_rel"] = worst["joint"] / worst["size"]
    worst["vertex_rel"] = worst["vertex"] / worst["size"]
    print(f"{os.path.basename(path)} at {times}: {worst}")
    return worst


def broken_copy(tmp_path) -> str:
    """simple_skin.gltf with its POSITION accessor reaching past its bufferView and buffer."""
    gltf = load_json(model_path(SIMPLE_SKIN))
    position = gltf["meshes"][0]["primitives"][0]["attributes"]["POSITION"]
    gltf["accessors"][position]["count"] += 100
    path = tmp_path / "broken.gltf"
    path.write_text(json.dumps(gltf))
    return str(path)


# ---- the validator -------------------------------------------------------------

@pytest.mark.parametrize("relative", [SIMPLE_SKIN, MORPH_CUBE, BOX_GLTF, BOX_GLB])
def test_valid_samples_have_no_errors(relative):
    report = gltf_tools.validate(model_path(relative))
    assert report["errors"] == 0, report["messages"]
    assert report["file"] == model_path(relative)
    assert {"warnings", "infos", "hints", "messages"} <= set(report)
    for message in report["messages"]:
        assert set(message) == {"code", "message", "pointer", "severity"}
        assert message["severity"] in (1, 2, 3)


def test_external_files_are_read_next_to_the_gltf(tmp_path):
    # BoxTextured.gltf names BoxTextured0.bin and CesiumLogoFlat.png beside it
    report = gltf_tools.validate(model_path(BOX_GLTF))
    assert not [m for m in report["messages"] if m["code"] == "IO_ERROR"], report["messages"]
    # its twin without the .bin: the validator says so
    missing = gltf_tools.validate(model_path(MISSING_BIN))
    assert missing["errors"] > 0
    assert "IO_ERROR" in {m["code"] for m in missing["messages"]}
    # a copy elsewhere with its files follows them (cwd of the tool is tools/gltf)
    folder = os.path.dirname(model_path(BOX_GLTF))
    for name in os.listdir(folder):
        shutil.copy(os.path.join(folder, name), tmp_path / name)
    assert gltf_tools.validate(str(tmp_path / "BoxTextured.gltf"))["errors"] == 0
    os.remove(tmp_path / "BoxTextured0.bin")
    assert gltf_tools.validate(str(tmp_path / "BoxTextured.gltf"))["errors"] > 0


def test_broken_copy_has_errors(tmp_path):
    report = gltf_tools.validate(broken_copy(tmp_path))
    assert report["errors"] > 0
    errors = [m for m in report["messages"] if m["severity"] == 0]
    assert errors and report["messages"][0]["severity"] == 0      # errors come first
    assert "ACCESSOR_TOO_LONG" in {m["code"] for m in errors}, errors
    assert any(m["pointer"].startswith("/accessors/1") for m in errors if m["pointer"]), errors


def test_exit_status(tmp_path):
    valid = model_path(SIMPLE_SKIN)
    broken = broken_copy(tmp_path)
    run = lambda *files: gltf_tools.run_tool(gltf_tools.VALIDATE, list(files), 120.0)  # noqa: E731
    done = run(valid)
    assert done.returncode == 0, done.stderr
    assert len(done.stdout.splitlines()) == 1
    done = run(broken)
    assert done.returncode == 1
    done = run(valid, broken, valid)
    assert done.returncode == 1
    lines = [json.loads(line) for line in done.stdout.splitlines()]
    assert [line["errors"] > 0 for line in lines] == [False, True, False]
    assert [line["file"] for line in lines] == [valid, broken, valid]
    done = run(str(tmp_path / "nothing.glb"))
    assert done.returncode == 2 and "cannot read" in done.stderr
    done = run(valid, str(tmp_path / "nothing.glb"), broken)         # unreadable beats invalid
    assert done.returncode == 2 and len(done.stdout.splitlines()) == 3
    done = run()
    assert done.returncode == 2 and "usage" in done.stderr
    not_gltf = tmp_path / "not.gltf"
    not_gltf.write_text("hello")
    done = run(str(not_gltf))
    assert done.returncode == 1 and json.loads(done.stdout)["errors"] > 0


def test_missing_node_is_named(monkeypatch):
    monkeypatch.setenv(gltf_tools.ENV, "/nonexistent/node")
    with pytest.raises(gltf_tools.GltfToolsMissing, match="apt-get install nodejs npm"):
        gltf_tools.validate(model_path(SIMPLE_SKIN))


# ---- three.js against the viewer ------------------------------------------------

def test_simple_skin_matches_the_viewer(tmp_path):
    """The skinned vertices of simple_skin.gltf (its two joints stay at (0, 1, 0)).

    As stored, its keys are up to 4.6e-4 off unit length; three.js composes
    the joint matrix from such a q = s u, whose entries 1 - 2 s^2 (y^2 + z^2)
    ... are off those of the unit rotation by at most 2 |s^2 - 1|: a vertex
    at distance r from the joint moves at most 2 |s^2 - 1| r.  With unit keys
    the two agree to float32 noise."""
    path = model_path(SIMPLE_SKIN)
    times = [0.0, 0.25, 1.0, 2.75, 4.1, 5.5, 7.0]       # on and between keys, past the end
    keys = rotation_keys(load_json(path))
    key_error = float(np.abs((keys ** 2).sum(axis=1) - 1.0).max())
    stored = compare(path, times)
    assert stored["joint"] == 0.0
    assert stored["vertex_rel"] <= 2 * key_error, stored
    unit = compare(with_unit_keys(path, tmp_path), times)
    assert gltf_tools.validate(with_unit_keys(path, tmp_path))["errors"] == 0
    assert unit["vertex_rel"] <= TOLERANCE, unit
    assert unit["rotation"] <= TOLERANCE, unit


def test_morph_cube_matches_the_viewer():
    """AnimatedMorphCube.gltf: morph weights animated, no skin."""
    worst = compare(model_path(MORPH_CUBE), [0.0, 0.5, 1.3, 2.0, 3.0, 5.0, 11.0])
    assert worst["vertex_rel"] <= TOLERANCE, worst


@pytest.mark.parametrize("relative, times", [
    # 26 nodes, 100 keys per second; assimp's GLB of it validates with 0 errors
    ("BVH/Boxing_Toes.bvh", [0.0, 0.013, 1.005, 3.3, 6.5]),
    # 57 nodes, three skinned meshes (3014 vertices)
    ("X/BCN_Epileptic.X", [0.0, 0.5, 1.0, 1.37, 2.0]),
])
def test_real_skeletons_match_the_viewer(relative, times, tmp_path):
    """Real models turned into GLB files by assimp's own glTF exporter: the two
    readers of the same file agree on every joint, rotation and vertex."""
    require_models()
    worst = compare(export_glb(relative, tmp_path), times)
    assert worst["joints"] >= 20
    assert worst["joint_rel"] <= TOLERANCE, worst
    assert worst["rotation"] <= TOLERANCE, worst
    assert worst["vertex_rel"] <= TOLERANCE, worst


# ---- three_poses itself -----------------------------------------------------------

def test_three_poses_holds_the_ends_and_is_deterministic():
    path = model_path(SIMPLE_SKIN)
    # a time after the end, then earlier ones: each time is posed on its own
    times = [5.5, 1.0, 7.0, 1.0, -1.0, 0.0, 4.9]
    first = gltf_tools.three_poses(path, times)
    assert first == gltf_tools.three_poses(path, times)
    clip = first["clips"]["animations[0]"]
    assert clip["times"] == times and clip["duration"] == 5.5 and clip["index"] == 0
    rotations = clip["rotations"]["nodes[2]"]
    assert rotations[0] == rotations[2]                       # 7.0 holds the end (5.5)
    assert rotations[1] == rotations[3] != rotations[0]       # 1.0 again after the end
    assert rotations[4] == rotations[5]                       # -1.0 holds the start
    vertices = clip["skinned"]["meshes[0]"]
    assert vertices[0] == vertices[2] and vertices[1] == vertices[3] and vertices[4] == vertices[5]
    assert first["nodes"] == {"nodes[1]": 1, "nodes[2]": 2}
    assert first["rest"]["skinned"]["meshes[0]"] == vertices[5]
    quiet = gltf_tools.three_poses(path, [1.0], clip="animations[0]", vertices=False)
    assert "skinned" not in quiet["clips"]["animations[0]"]
    assert quiet["clips"]["animations[0]"]["rotations"] == {k: [v[1]] for k, v in clip["rotations"].items()}


@pytest.mark.parametrize("relative", [BOX_GLTF, BOX_GLB])
def test_three_poses_reads_textured_files(relative):
    """Textures cannot load in Node: three_poses.mjs leaves them out, the geometry stays."""
    poses = gltf_tools.three_poses(model_path(relative), [0.0])
    assert poses["clips"] == {}
    (vertices,) = poses["rest"]["skinned"].values()
    assert len(vertices) == 24
    assert np.allclose(np.ptp(np.asarray(vertices), axis=0), 1.0)


def test_three_poses_usage_errors(tmp_path):
    path = model_path(SIMPLE_SKIN)
    run = lambda *args: gltf_tools.run_tool(gltf_tools.THREE_POSES, list(args), 120.0)  # noqa: E731
    assert run(path).returncode == 2                           # no --times
    assert run(path, "--times", "1,x").returncode == 2
    assert run(str(tmp_path / "nothing.glb"), "--times", "0").returncode == 2
    done = run(path, "--times", "0", "--clip", "nope")
    assert done.returncode == 2 and "animations[0]" in done.stderr
