"""Morph targets (blend shapes) through the real loader, with each libassimp.

glTF: the sample model AnimatedMorphCube (the only glTF among the assimp test
models whose JSON has "targets"; no Collada file there has a <morph> and no
FBX file a BlendShape).  Its targets are read back from the .gltf JSON and the
.bin with numpy, independently of assimp: glTF targets ARE deltas, and so are
the viewer's ``morph_positions`` / ``morph_normals``.

FBX: a hand-written ASCII FBX (``tests/fbx_fixture.py``,
:func:`~fbx_fixture.write_blendshape_fbx`) with two blend shape channels,
written the way Blender writes shape keys (offsets in the Shape geometries,
DeformPercent 0..100 animated by a curve per channel).

What the two libraries give (measured; pinned below):

* glTF, both: 2 anim meshes, absolute (``base + target delta``, not
  normalised), unnamed (the file has no ``extras.targetNames``; its accessor
  names "thin"/"angle" are not target names), ``mWeight`` = the mesh's
  ``weights`` (0, 0); one morph channel named after the node, 127 keys each
  holding both targets; times ``float32(t) * 1000.f`` ms (1000 ticks/s);
  weights clamped at 0 (the file's one negative weight, -1.5e-7, reads 0).
  6.0.5 numbers the vertices in the order the index buffer first uses them
  (glTF2Importer's vertexRemappingTable, targets remapped alike); 5.2 keeps
  the file's order.
* FBX, both: one anim mesh per Shape, absolute (``base + offset`` at every
  polygon vertex of the control point), normals ``normalise(n + offset)``;
  ``mWeight`` 1.0 whatever the channel's DeformPercent (assimp sets
  ``DeformPercent / 100`` only for channels with several shapes); names: 5.2
  the channel's ("Smile"), 6.0.5 "channel.shape" ("Smile.Smile") unless the
  channel name has a dot.  The animation is ONE morph channel named
  ``<node>*<geometry index>`` ("Face*0"), whose keys merge all channels by
  time (each key holds only the channels keyed then), target index = the
  channel's index in its BlendShape, weight = ``float32(percent) / 100.f``,
  times in ticks of the file's frame rate relative to LocalStart.
  A Shape without a Normals element: 6.0.5 reads it (no target normals);
  5.2 drops the shape (its Normals are required) but keeps the channel's
  keys with their indices, which then name the wrong target or none.
"""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from game.analysis.info import describe
from game.io.cache import store as model_cache
from game.io.load import load_model

import fbx_fixture
from model_files import model_path

pytestmark = pytest.mark.usefixtures("each_library")     # with each libassimp (tests/io/conftest.py)

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CUBE = "glTF2/glTF-Sample-Models/AnimatedMorphCube-glTF/AnimatedMorphCube.gltf"
FBX_DEFAULTS_WARNING = ("mesh 'Face': assimp gives its 2 FBX blend shapes the default weight 1 "
                        "(it does not read DeformPercent); 0 used")


# ---------------------------------------------------------------- the glTF file, read with numpy

class Gltf:
    """The .gltf JSON and its .bin, accessors read with numpy (float32, or the index type)."""

    TYPES = {5126: np.float32, 5123: np.uint16, 5125: np.uint32, 5121: np.uint8}
    WIDTHS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}

    def __init__(self, path):
        with open(path) as handle:
            self.json = json.load(handle)
        (buffer,) = self.json["buffers"]
        with open(os.path.join(os.path.dirname(path), buffer["uri"]), "rb") as handle:
            self.blob = handle.read()

    def accessor(self, index):
        a = self.json["accessors"][index]
        view = self.json["bufferViews"][a["bufferView"]]
        dtype, width = self.TYPES[a["componentType"]], self.WIDTHS[a["type"]]
        assert view.get("byteStride", 0) in (0, np.dtype(dtype).itemsize * width)
        start = view.get("byteOffset", 0) + a.get("byteOffset", 0)
        data = np.frombuffer(self.blob, dtype, a["count"] * width, start)
        return data.reshape(a["count"], width) if width > 1 else data


@pytest.fixture(scope="module")
def cube(each_library):
    path = model_path(CUBE)
    return Gltf(path), load_model(path)


def vertex_order(gltf, library):
    """Which file vertex each loaded vertex is: the file's own order with both
    libraries (6.0.5 renumbers the vertices by first use, which the loader
    undoes: game/io/scene/gltf_order.py)."""
    prim = gltf.json["meshes"][0]["primitives"][0]
    return np.arange(gltf.json["accessors"][prim["attributes"]["POSITION"]]["count"])


# ---------------------------------------------------------------- glTF

def test_gltf_cube_has_two_unnamed_targets_on_mesh_cube(cube):
    gltf, model = cube
    assert model.warnings == []
    assert [m.name for m in model.meshes] == ["Cube"]
    mesh = model.meshes[0]
    assert mesh.node_name == gltf.json["nodes"][0]["name"] == "AnimatedMorphCube"
    assert len(gltf.json["meshes"][0]["primitives"][0]["targets"]) == 2
    assert "targetNames" not in gltf.json["meshes"][0].get("extras", {})
    assert mesh.morph_names == ["", ""]
    assert model.morph_count == 2 and model.morph_bases().tolist() == [0, 2]
    assert model.morph_slot_names() == ["Cube/0", "Cube/1"]
    # default weights: the mesh's "weights"
    assert gltf.json["meshes"][0]["weights"] == [0.0, 0.0]
    assert mesh.morph_defaults.dtype == np.float32 and mesh.morph_defaults.tolist() == [0.0, 0.0]
    assert model.morph_defaults().tolist() == [0.0, 0.0]


def test_gltf_deltas_are_the_files_target_accessors(cube, each_library):
    gltf, model = cube
    mesh = model.meshes[0]
    prim = gltf.json["meshes"][0]["primitives"][0]
    order = vertex_order(gltf, each_library)
    base = gltf.accessor(prim["attributes"]["POSITION"])
    assert np.array_equal(mesh.vertices, base[order])
    assert np.array_equal(mesh.normals, gltf.accessor(prim["attributes"]["NORMAL"])[order])
    assert mesh.morph_positions.shape == mesh.morph_normals.shape == (2, len(base), 3)
    assert mesh.morph_positions.dtype == mesh.morph_normals.dtype == np.float32
    for t, target in enumerate(prim["targets"]):
        positions = gltf.accessor(target["POSITION"])[order]
        normals = gltf.accessor(target["NORMAL"])[order]
        assert np.abs(positions).max() > 0.018                 # not a vacuous comparison
        # assimp stores base + delta (float32); the viewer subtracts the base again
        np.testing.assert_allclose(mesh.morph_positions[t], positions, rtol=0, atol=1e-8)
        np.testing.assert_allclose(mesh.morph_normals[t], normals, rtol=0, atol=1e-7)
    # the "thin" target moves no normal, the "angle" target turns some
    assert np.abs(mesh.morph_normals[0]).max() == 0.0 and np.abs(mesh.morph_normals[1]).max() > 0.7


def test_gltf_clip_has_the_samplers_weight_keys(cube):
    gltf, model = cube
    (animation,) = gltf.json["animations"]
    (sampler,) = animation["samplers"]
    assert sampler["interpolation"] == "LINEAR"
    times = gltf.accessor(sampler["input"])
    weights = gltf.accessor(sampler["output"]).reshape(len(times), 2)
    assert len(times) == 127
    assert len(model.clips) == 1
    clip = model.clips[0]
    assert clip.name == animation["name"] == "Square"
    assert clip.ticks_per_second == 1000.0
    # assimp's key times are float32(seconds) * 1000.f in float32, as ticks
    ticks = (times * np.float32(1000.0)).astype(np.float64)
    assert clip.duration == ticks.max() / 1000.0 == 4.19999755859375
    for kind in ("translation", "rotation", "scale"):
        assert len(clip.tracks(kind).joints) == 0
    w = clip.weights
    assert w.joints.tolist() == [0, 1] and w.counts().tolist() == [127, 127]
    assert w.values.shape == (254, 1)
    # assimp clamps negative weights to 0 (the file has one, -1.5e-7) and gives times as
    # float32(t) * 1000: the loader takes the sampler's keys from the file itself
    # (game/io/scene/gltf_samplers.py), so both are the file's
    assert (weights < 0).sum() == 1
    for slot in (0, 1):
        track = w.track(slot)
        np.testing.assert_allclose(track.times, times.astype(np.float64), rtol=1e-15, atol=0)
        assert np.array_equal(track.values[:, 0], weights[:, slot].astype(np.float64))
    assert w.values.max() == 1.0 and w.values.min() < 0          # they move, 0 to 1 (and one -1.5e-7)


def test_gltf_info_lists_the_targets_and_weight_tracks(cube):
    _, model = cube
    lines = describe(model).splitlines()
    assert "  Cube: 24 vertices, 12 triangles, rigid, node 'AnimatedMorphCube'" in lines
    assert "    morph targets: 2: 0 (default 0), 1 (default 0)" in lines
    assert "  [0] Square: 4.2000 s, 1000 ticks/s, 0 joints animated" in lines
    assert "      morph weight keys: 254 in 2 tracks (per track 127-127): Cube/0, Cube/1" in lines


# ---------------------------------------------------------------- FBX: what assimp itself gives

_RAW = r"""
import json, os, sys
from game.io.assimp import abi
from game.io.assimp.library import library
from game.io.scene import morphs
lib = library()
scene = lib.import_file(os.fsencode(sys.argv[1]), abi.IMPORT_FLAGS)
if not scene:
    sys.exit("import failed: " + lib.error_string())
s = scene.contents
out = {"meshes": [], "clips": []}
for m in range(s.mNumMeshes):
    mesh = s.mMeshes[m].contents
    out["meshes"].append([{"name": abi.ai_string(a.mName), "weight": a.mWeight, "normals": bool(a.mNormals),
                           "vertices": a.mNumVertices}
                          for a in (mesh.mAnimMeshes[t].contents for t in range(mesh.mNumAnimMeshes))])
for a in range(s.mNumAnimations):
    anim = s.mAnimations[a].contents
    out["clips"].append({"tps": anim.mTicksPerSecond, "duration": anim.mDuration, "channels": [
        [name, times.tolist(), [i.tolist() for i in indices], [w.tolist() for w in weights]]
        for name, times, indices, weights in morphs.read_channels(anim)]})
lib.release_import(scene)
print(json.dumps(out))
"""


def raw_morphs(path):
    """assimp's own anim meshes and morph channels of ``path`` (read in a
    child process with the library ``VIEWER_ASSIMP`` chooses, through the
    viewer's ctypes readers): per mesh a list of ``{name, weight, normals,
    vertices}``, per animation ``{tps, duration, channels: [[node name,
    times (ticks), indices per key, weights per key], ...]}``."""
    env = dict(os.environ, PYTHONPATH=ROOT)
    done = subprocess.run([sys.executable, "-c", _RAW, str(path)], env=env, capture_output=True,
                          text=True, timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def percent(value):
    """What assimp makes of a DeformPercent key: ``float32(value) / 100.f``."""
    return float(np.float32(value) / np.float32(100.0))


def merged_keys(scene, fps):
    """The morph channel assimp should write for ``scene``: keys merged by
    time, each with the channels keyed then (channel order), in ticks."""
    by_time = {}
    for index, shape in enumerate(scene.shapes):
        for seconds, value in shape.keys:
            by_time.setdefault(fbx_fixture._ticks(seconds), []).append((index, percent(value)))
    start = scene.local_start * fps
    return [((tick / fbx_fixture.FBX_TICKS_PER_SECOND) * fps - start, [i for i, _ in keys],
             [w for _, w in keys]) for tick, keys in sorted(by_time.items())]


def assert_channel(channel, scene, fps, name="Face*0"):
    assert channel[0] == name
    expected = merged_keys(scene, fps)
    assert len(channel[1]) == len(expected)
    for time, indices, weights, (t, i, w) in zip(channel[1], channel[2], channel[3], expected):
        assert time == pytest.approx(t, abs=1e-9)
        assert indices == i and weights == w


@pytest.mark.parametrize("start", [0.0, 1 / 30], ids=["take-at-0", "take-at-frame-1"])
def test_fbx_assimp_gives_one_merged_channel_of_fractions(tmp_path, start):
    scene = fbx_fixture.default_morph_scene()
    scene.local_start = start
    path = tmp_path / "shapes.fbx"
    fbx_fixture.write_blendshape_fbx(str(path), scene)
    raw = raw_morphs(path)
    (targets,) = raw["meshes"]
    assert [t["vertices"] for t in targets] == [8, 8] and all(t["normals"] for t in targets)
    # mWeight 1.0 for both, although the file's DeformPercent are 0 and 25 (assimp
    # uses DeformPercent / 100 only for channels with more than one shape): wrong
    assert [s.percent for s in scene.shapes] == [0.0, 25.0]
    assert [t["weight"] for t in targets] == [1.0, 1.0]
    (clip,) = raw["clips"]
    assert clip["tps"] == 30.0                                   # TimeMode 6
    assert clip["duration"] == pytest.approx((scene.local_stop - start) * 30.0, abs=1e-9)
    (channel,) = clip["channels"]
    # not the node's name "Face": "<node>*<geometry index>"; the two channels'
    # keys merged by time; percentages divided by 100 (in float32: 80 -> 0.800000011920929);
    # times relative to LocalStart like the node channels' (a key at -1 tick for a take
    # starting at frame 1)
    assert_channel(channel, scene, 30.0)
    assert channel[1][0] == pytest.approx(-start * 30.0, abs=1e-9)
    assert channel[3][4] == [0.800000011920929]


def test_fbx_shape_without_normals(tmp_path, each_library):
    scene = fbx_fixture.default_morph_scene()
    scene.shape("Smile").normals = None
    path = tmp_path / "no-normals.fbx"
    fbx_fixture.write_blendshape_fbx(str(path), scene)
    raw = raw_morphs(path)
    (targets,) = raw["meshes"]
    (channel,) = raw["clips"][0]["channels"]
    assert_channel(channel, scene, 30.0)          # the keys are there either way
    model = load_model(str(path))
    mesh = model.meshes[0]
    if each_library == "wheel":
        assert [(t["name"], t["normals"]) for t in targets] == [("Smile.Smile", False), ("Raise.Raise", True)]
        assert mesh.morph_names == ["Smile.Smile", "Raise.Raise"]
        assert not mesh.morph_normals[0].any()
    else:
        # 5.2 refuses the Shape (its Normals element is required) and drops it
        # silently; the channel's keys still say target 0 for Smile, which is
        # now Raise's index, and 1 for Raise, which is no target: wrong
        assert [(t["name"], t["normals"]) for t in targets] == [("Raise", True)]
        assert mesh.morph_names == ["Raise"]
        positions, _ = scene.point_deltas()
        pv = scene.polygon_vertices()
        np.testing.assert_allclose(mesh.morph_positions[0], positions[1][pv], rtol=0, atol=1e-7)


# ---------------------------------------------------------------- FBX through the viewer

@pytest.fixture(scope="module")
def fbx(each_library, tmp_path_factory):
    path = tmp_path_factory.mktemp("morph-fbx") / "shapes.fbx"
    scene = fbx_fixture.write_blendshape_fbx(str(path))
    return scene, load_model(str(path))


def names_of(each_library):
    return ["Smile.Smile", "Raise.Raise"] if each_library == "wheel" else ["Smile", "Raise"]


def expected_normal_deltas(scene):
    """(S, P, 3): what assimp makes of the Shapes' normal offsets per control
    point: ``normalise(n + offset) - n``."""
    _, offsets = scene.point_deltas()
    n = np.asarray(scene.normal, np.float64)
    target = n + offsets
    return target / np.linalg.norm(target, axis=2, keepdims=True) - n


def assert_targets(model, scene, each_library):
    (mesh,) = model.meshes
    assert mesh.name == mesh.node_name == scene.mesh
    pv = scene.polygon_vertices()
    # one output vertex per polygon vertex, in file order (control points 1 and 4 twice)
    assert np.array_equal(mesh.vertices, np.asarray(scene.points, np.float32)[pv])
    assert mesh.morph_names == names_of(each_library)
    positions, _ = scene.point_deltas()
    assert mesh.morph_positions.shape == (2, len(pv), 3)
    np.testing.assert_allclose(mesh.morph_positions, positions[:, pv], rtol=0, atol=1e-7)
    np.testing.assert_allclose(mesh.morph_normals, expected_normal_deltas(scene)[:, pv], rtol=0, atol=1e-6)
    # DeformPercent 0 and 25 in the file; assimp says 1.0 for both (see above), which the
    # viewer replaces by 0 (game.io.scene.morphs.fbx_defaults), with a warning
    assert mesh.morph_defaults.tolist() == [0.0, 0.0]
    assert FBX_DEFAULTS_WARNING in model.warnings
    return mesh


def test_fbx_targets_are_the_shapes_offsets(fbx, each_library):
    scene, model = fbx
    mesh = assert_targets(model, scene, each_library)
    # the default scene's normal offsets keep the normal unit length: the
    # deltas are the file's own offsets
    _, offsets = scene.point_deltas()
    np.testing.assert_allclose(mesh.morph_normals, offsets[:, scene.polygon_vertices()], rtol=0, atol=1e-6)
    assert model.skeleton.count == 0 and len(mesh.bone_joints) == 0


def test_fbx_normal_offsets_are_renormalised(tmp_path, each_library):
    scene = fbx_fixture.default_morph_scene()
    scene.shape("Smile").normals = [(0.0, 1.0, 0.0), (0.0, 1.0, 0.0)]     # +z + y: not unit
    path = tmp_path / "normals.fbx"
    fbx_fixture.write_blendshape_fbx(str(path), scene)
    mesh = assert_targets(load_model(str(path)), scene, each_library)
    turned = mesh.morph_normals[0][1]                       # polygon vertex 1 = control point 1
    np.testing.assert_allclose(turned, [0.0, np.sqrt(0.5), np.sqrt(0.5) - 1.0], atol=1e-6)


def test_fbx_skinned_mesh_keeps_its_targets(tmp_path, each_library):
    scene = fbx_fixture.default_morph_scene()
    scene.skin = True
    path = tmp_path / "skinned.fbx"
    fbx_fixture.write_blendshape_fbx(str(path), scene)
    model = load_model(str(path))
    mesh = assert_targets(model, scene, each_library)
    assert model.skeleton.names == ["Bone"]
    assert mesh.bone_joints.tolist() == [0]
    assert np.array_equal(np.sort(mesh.weight_vertex), np.arange(8))
    assert np.all(mesh.weight_value == 1.0)


def test_fbx_info_lists_the_targets(fbx, each_library):
    _, model = fbx
    lines = describe(model).splitlines()
    smile, raise_ = names_of(each_library)
    assert f"    morph targets: 2: {smile} (default 0), {raise_} (default 0)" in lines


def test_fbx_clip_has_each_channels_weight_keys(fbx, each_library):
    scene, model = fbx
    assert model.warnings == [FBX_DEFAULTS_WARNING]
    (clip,) = model.clips
    assert clip.name == scene.stack_name and clip.ticks_per_second == 30.0
    assert clip.duration == pytest.approx(scene.local_stop - scene.local_start, abs=1e-9)
    w = clip.weights
    assert w.joints.tolist() == [0, 1]
    for slot, shape in enumerate(scene.shapes):
        track = w.track(slot)
        np.testing.assert_allclose(track.times, [t for t, _ in shape.keys], rtol=0, atol=1e-9)
        assert track.values[:, 0].tolist() == [percent(v) for _, v in shape.keys]
    smile, raise_ = names_of(each_library)
    assert (f"      morph weight keys: 6 in 2 tracks (per track 2-4): Face/{smile}, Face/{raise_}"
            in describe(model).splitlines())


# ---------------------------------------------------------------- the model cache

def assert_same_array(a, b, where):
    assert (a.dtype, a.shape) == (b.dtype, b.shape), where
    assert np.ascontiguousarray(a).tobytes() == np.ascontiguousarray(b).tobytes(), where


@pytest.mark.parametrize("which", ["gltf", "fbx"])
def test_cache_round_trip_keeps_the_morph_arrays(which, cache_dir, imports, tmp_path):
    if which == "gltf":
        path = model_path(CUBE)
    else:
        path = str(tmp_path / "shapes.fbx")
        fbx_fixture.write_blendshape_fbx(path)
    assert model_cache.cache_folder() == str(cache_dir)
    first = load_model(path)
    second = load_model(path)
    assert len(imports) == 1, "the second open went to the importer"
    assert second is not first
    assert first.morph_count == second.morph_count == 2
    for m, (a, b) in enumerate(zip(first.meshes, second.meshes)):
        assert a.morph_names == b.morph_names
        for name in ("morph_positions", "morph_normals", "morph_defaults"):
            assert_same_array(getattr(a, name), getattr(b, name), f"mesh {m} {name}")
    for c, (a, b) in enumerate(zip(first.clips, second.clips)):
        for name in ("joints", "offsets", "times", "values"):
            assert_same_array(getattr(a.weights, name), getattr(b.weights, name), f"clip {c} weights.{name}")
    if which == "gltf":
        assert second.clips[0].weights.counts().tolist() == [127, 127]
    assert second.warnings == first.warnings
