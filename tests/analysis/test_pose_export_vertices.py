"""``--export-poses --vertices``: morph weights, morphed and skinned world-space vertices.

The glTF sample AnimatedMorphCube is checked against an independent
implementation: its own JSON and .bin read here with numpy (the POSITION and
NORMAL accessors, the two targets' deltas, the node's TRS, the animation's
weights sampler, interpolated linearly), not through assimp or the viewer.
Skinned files without morphs give exactly what the existing CPU skinning
(``skin_cpu`` with ``joint_palette`` and ``pack_weights``) gives.

libassimp 6 renumbers the cube's vertices (in the order its triangles first
use them; 5.2 keeps the file's order); the triangles keep the file's order,
so the exported ``faces`` match each exported vertex to the file's
(:func:`file_vertex_of`).
"""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from game.analysis import pose_export
from game.anim import posing, skinning
from game.core.errors import ModelError
from game.core.model import Mesh

import builders
from model_files import model_path

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CUBE = "glTF2/glTF-Sample-Models/AnimatedMorphCube-glTF/AnimatedMorphCube.gltf"
FBX = os.path.join(ROOT, "assets", "models", "animation_with_skeleton.fbx")


def run(*args):
    result = subprocess.run([sys.executable, os.path.join(ROOT, "main.py"), *args],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


# ------------------------------------------------ an independent reading of the glTF file

class Gltf:
    """The JSON document and its binary buffer, accessors as numpy arrays."""

    COMPONENTS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}
    TYPES = {5126: np.float32, 5123: np.uint16, 5125: np.uint32}

    def __init__(self, path):
        with open(path) as handle:
            self.doc = json.load(handle)
        with open(os.path.join(os.path.dirname(path), self.doc["buffers"][0]["uri"]), "rb") as handle:
            self.blob = handle.read()

    def accessor(self, index):
        spec = self.doc["accessors"][index]
        view = self.doc["bufferViews"][spec["bufferView"]]
        width, dtype = self.COMPONENTS[spec["type"]], self.TYPES[spec["componentType"]]
        assert view.get("byteStride", width * np.dtype(dtype).itemsize) == width * np.dtype(dtype).itemsize
        offset = view.get("byteOffset", 0) + spec.get("byteOffset", 0)
        data = np.frombuffer(self.blob, dtype, spec["count"] * width, offset)
        return data.reshape(spec["count"], width).astype(np.float64)

    def primitive(self):
        return self.doc["meshes"][0]["primitives"][0]

    def node_matrix(self):
        """T @ R @ S of the mesh's node (rotation x, y, z, w as glTF stores it)."""
        node = self.doc["nodes"][0]
        x, y, z, w = node.get("rotation", [0, 0, 0, 1])
        rotation = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                             [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                             [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
        out = np.eye(4)
        out[:3, :3] = rotation @ np.diag(node.get("scale", [1, 1, 1]))
        out[:3, 3] = node.get("translation", [0, 0, 0])
        return out

    def weights_at(self, seconds):
        """(n, T) weights of the first animation's weights channel, linear between keys."""
        sampler = self.doc["animations"][0]["samplers"][0]
        assert sampler["interpolation"] == "LINEAR"
        times = self.accessor(sampler["input"])[:, 0]
        targets = len(self.primitive()["targets"])
        values = self.accessor(sampler["output"]).reshape(len(times), targets)
        return np.stack([np.interp(seconds, times, values[:, t]) for t in range(targets)], axis=-1)

    def indices(self):
        return self.accessor(self.primitive()["indices"])[:, 0].astype(np.int64).reshape(-1, 3)

    def posed(self, weights):
        """World positions and unit normals for one set of weights: base + sum w * delta."""
        primitive = self.primitive()
        positions = self.accessor(primitive["attributes"]["POSITION"])
        normals = self.accessor(primitive["attributes"]["NORMAL"])
        for w, target in zip(weights, primitive["targets"]):
            positions = positions + w * self.accessor(target["POSITION"])
            normals = normals + w * self.accessor(target["NORMAL"])
        m = self.node_matrix()
        world = positions @ m[:3, :3].T + m[:3, 3]
        turned = normals @ np.linalg.inv(m[:3, :3])            # (inverse transpose) @ n, row-wise
        return world, turned / np.linalg.norm(turned, axis=1, keepdims=True)


def file_vertex_of(faces, gltf):
    """(V,): the file's vertex index of each vertex of ``faces`` (triangle k
    of the import is triangle k of the file, corner by corner)."""
    faces = np.asarray(faces, np.int64)
    file_faces = gltf.indices()
    assert faces.shape == file_faces.shape
    mapping = np.full(faces.max() + 1, -1)
    mapping[faces.ravel()] = file_faces.ravel()
    assert np.array_equal(mapping[faces], file_faces)            # one file vertex per vertex
    assert sorted(mapping.tolist()) == list(range(len(mapping)))  # a permutation
    return mapping


@pytest.fixture(scope="module")
def cube_path():
    return model_path(CUBE)


@pytest.fixture(scope="module")
def gltf(cube_path):
    return Gltf(cube_path)


@pytest.fixture(scope="module")
def cube(cube_path):
    from game.io.load import load_model
    return load_model(cube_path)


def test_the_loader_made_deltas_of_assimps_absolute_targets(gltf, cube):
    mesh, primitive = cube.meshes[0], gltf.primitive()
    assert mesh.morph_count == 2 and cube.morph_count == 2
    order = file_vertex_of(mesh.faces, gltf)
    assert np.allclose(mesh.vertices, gltf.accessor(primitive["attributes"]["POSITION"])[order],
                       rtol=0, atol=1e-9)
    for t, target in enumerate(primitive["targets"]):
        delta = gltf.accessor(target["POSITION"])[order]
        assert np.abs(delta).max() > 0.01                                   # the targets move
        assert np.allclose(mesh.morph_positions[t], delta, rtol=0, atol=1e-8)
        assert np.allclose(mesh.morph_normals[t], gltf.accessor(target["NORMAL"])[order], rtol=0, atol=1e-6)
    assert mesh.morph_defaults.tolist() == gltf.doc["meshes"][0]["weights"]
    assert np.allclose(mesh.node_matrix, gltf.node_matrix(), rtol=0, atol=1e-4)   # scale 100, float32


TIMES = [0.0, 0.4, 1.0, 1.51, 2.1, 3.3, 4.0, 4.2]


@pytest.mark.parametrize("fixture", ["world", "reference_world"])
def test_the_systems_sample_the_cubes_weights(request, fixture, gltf, cube):
    world = request.getfixturevalue(fixture)
    for seconds in TIMES:
        world.spawn(cube, 0, seconds=seconds, speed=0.0)
    group = world.store.group_for(cube)
    group.weights[:] = np.nan
    world.step(0.0)
    expected = gltf.weights_at(np.minimum(TIMES, cube.clips[0].duration))
    assert np.abs(expected).max() > 0.5                          # the weights do move
    assert np.allclose(group.weights, expected, rtol=0, atol=2e-6)
    # and playing: every step, each character at its own time (looping)
    group.speed[:] = np.linspace(0.5, 2.0, len(TIMES))
    for _ in range(40):
        world.step(1 / 30)
        assert np.allclose(group.weights, gltf.weights_at(group.seconds), rtol=0, atol=2e-6)


def test_both_backends_agree_on_the_cube(cube):
    seconds = np.linspace(0.0, cube.clips[0].duration, 211)
    numpy = posing.pose_at(cube, 0, seconds)
    numpy_weights = numpy.weights.copy()
    from game.anim import pose_store
    group = pose_store.CharacterGroup(cube, numpy.library)
    for t in seconds:
        group.add(0, t, playing=False)
    posing.pose(group, reference=False)                           # the compiled kernels
    assert np.allclose(group.weights, numpy_weights, rtol=0, atol=1e-6)


def test_export_vertices_of_the_cube_at_one_second(cube_path, gltf):
    data = run(cube_path, "--export-poses", "-", "--times", "1.0", "--vertices")
    assert data["times"] == [1.0] and data["joints"] == [] and data["world_positions"] == [[]]
    (mesh,) = data["meshes"]
    assert mesh["name"] == "Cube" and mesh["node"] == "AnimatedMorphCube" and mesh["vertex_count"] == 24
    assert mesh["weights_names"] == ["0", "1"]                     # the file names no targets
    weights = gltf.weights_at([1.0])[0]
    assert weights[0] > 0.5                                        # mid-animation, target 0 well on
    assert np.allclose(mesh["weights"], [weights], rtol=0, atol=2e-6)
    order = file_vertex_of(mesh["faces"], gltf)
    positions, normals = gltf.posed(weights)
    assert np.array(mesh["vertices"]).shape == (1, 24, 3)
    assert mesh["world_positions"] == mesh["vertices"]              # issue 15's name for them
    assert np.allclose(mesh["vertices"][0], positions[order], rtol=0, atol=1e-5)
    assert np.allclose(mesh["normals"][0], normals[order], rtol=0, atol=1e-5)
    base, _ = gltf.posed([0.0, 0.0])
    assert np.abs(np.array(mesh["vertices"][0]) - base[order]).max() > 0.5   # the morph shows


def test_export_vertices_of_the_cube_over_the_clip(cube_path, gltf):
    times = [0.0, 0.7, 2.1, 3.95, 9.0]
    data = run(cube_path, "--export-poses", "-", "--times", ",".join(map(str, times)), "--vertices")
    (mesh,) = data["meshes"]
    clamped = np.minimum(times, data["duration"])
    weights = gltf.weights_at(clamped)
    assert np.allclose(mesh["weights"], weights, rtol=0, atol=2e-6)
    order = file_vertex_of(mesh["faces"], gltf)
    for k in range(len(times)):
        positions, normals = gltf.posed(weights[k])
        assert np.allclose(mesh["vertices"][k], positions[order], rtol=0, atol=1e-5)
        assert np.allclose(mesh["normals"][k], normals[order], rtol=0, atol=1e-5)


# ------------------------------------------------ skinned files without morphs

def existing_skinning(model, times):
    """Per mesh, (positions, normals) (T, V, 3) by the existing CPU path:
    skin_cpu with joint_palette and pack_weights, rigid as the renderer's
    instance_matrices places it."""
    world = posing.pose_at(model, 0, times).world
    out = []
    for mesh in model.meshes:
        joints, weights, _ = skinning.pack_weights(mesh)
        posed = []
        for pose in world:
            rigid = pose[mesh.node_joint] @ mesh.node_offset if mesh.node_joint >= 0 else mesh.node_matrix
            posed.append(skinning.skin_cpu(mesh, skinning.joint_palette(pose, mesh), joints, weights, rigid))
        out.append((np.array([p for p, _ in posed]), np.array([n for _, n in posed])))
    return out


@pytest.mark.parametrize("path", [FBX, "X/BCN_Epileptic.X"])
def test_export_vertices_of_a_skinned_model_equal_the_cpu_skinning(path):
    from game.io.load import load_model
    path = path if os.path.isabs(path) else model_path(path)
    times = [0.0, 0.35, 0.8]
    data = run(path, "--export-poses", "-", "--times", ",".join(map(str, times)), "--vertices")
    model = load_model(path)
    expected = existing_skinning(model, data["times"])
    assert len(data["meshes"]) == len(model.meshes)
    for entry, mesh, (positions, normals) in zip(data["meshes"], model.meshes, expected):
        assert entry["name"] == mesh.name and entry["vertex_count"] == len(mesh.vertices)
        assert entry["weights_names"] == [] and entry["weights"] == [[]] * len(times)
        got = np.array(entry["vertices"])
        assert got.shape == (len(times), len(mesh.vertices), 3)
        size = np.abs(positions).max()
        assert np.abs(got - positions).max() < 1e-5 * size            # skin_cpu rounds to float32
        assert np.abs(np.array(entry["normals"]) - normals).max() < 1e-5
        assert np.abs(got[2] - got[0]).max() > 1e-3 * size              # the skin moves


# ------------------------------------------------ in process: format and edges

def two_meshes():
    """A joint sliding +x 0 -> 2 over 1 s, a rigid mesh on it with one target
    ("up", default 0, keyed 0 -> 1), a second mesh on no joint without targets."""
    skel = builders.skeleton([-1], [[0, 0, 0]], names=["root"])
    clip = builders.clip(1.0, name="go", translation={0: ([0, 1], [[0, 0, 0], [2, 0, 0]])})
    clip.weights = builders.tracks({0: ([0, 1], [0.0, 1.0])}, 1)
    model = builders.model(skel, [clip])
    point = np.zeros((1, 3), np.float32)
    common = dict(normals=np.float32([[0, 0, 1]]), uvs=None, faces=np.zeros((0, 3), np.uint32),
                  material_index=0, bone_joints=np.zeros(0, np.int32), offsets=np.zeros((0, 4, 4)),
                  weight_vertex=np.zeros(0, np.uint32), weight_bone=np.zeros(0, np.int32),
                  weight_value=np.zeros(0, np.float32))
    lift = Mesh("lift", point, node_name="root", node_joint=0, node_matrix=np.eye(4),
                morph_names=["up"], morph_positions=np.float32([[[0, 1, 0]]]),
                morph_normals=np.zeros((1, 1, 3), np.float32), morph_defaults=np.zeros(1, np.float32),
                **common)
    still = np.eye(4)
    still[:3, 3] = [0, 0, 5]
    fixed = Mesh("fixed", point, node_name="prop", node_joint=-1, node_matrix=still, **common)
    model.meshes = [lift, fixed]
    return model


def test_export_meshes_format():
    data = pose_export.export_poses(two_meshes(), 0, [-1.0, 0.5, 2.0], vertices=True)
    assert data["times"] == [0.0, 0.5, 1.0]
    lift, fixed = data["meshes"]
    assert lift == {"name": "lift", "node": "root", "vertex_count": 1, "weights_names": ["up"],
                    "weights": [[0.0], [0.5], [1.0]],
                    "vertices": [[[0, 0, 0]], [[1, 0.5, 0]], [[2, 1, 0]]],
                    "world_positions": [[[0, 0, 0]], [[1, 0.5, 0]], [[2, 1, 0]]],
                    "normals": [[[0, 0, 1]]] * 3, "faces": []}
    assert fixed["weights_names"] == [] and fixed["weights"] == [[], [], []]
    assert fixed["vertices"] == [[[0, 0, 5]]] * 3
    assert "meshes" not in pose_export.export_poses(two_meshes(), 0, [0.5])
    json.dumps(data)                                               # plain JSON types


def test_export_meshes_of_the_rest_pose_show_the_default_weights():
    model = two_meshes()
    model.meshes[0].morph_defaults = np.float32([0.25])
    data = pose_export.export_poses(model, -1, [0.3], vertices=True)
    assert data["meshes"][0]["weights"] == [[0.25]]
    assert data["meshes"][0]["vertices"] == [[[0, 0.25, 0]]]


def test_no_joints_is_fine_with_vertices_but_no_meshes_is_not():
    skel = builders.skeleton([-1], [[0, 0, 0]])
    with pytest.raises(ModelError, match="has no meshes: --vertices"):
        pose_export.export_poses(builders.model(skel, [builders.clip(1.0)]), 0, [0.0], vertices=True)
    static = two_meshes()
    static.skeleton = builders.skeleton([], np.zeros((0, 3)))
    static.clips = []
    static.meshes = static.meshes[1:]
    with pytest.raises(ModelError, match="no joints to export"):
        pose_export.export_poses(static, -1, [0.0])
    data = pose_export.export_poses(static, -1, [0.0, 1.0], vertices=True)
    assert data["joints"] == [] and data["world_rotations"] == [[], []]
    assert data["meshes"][0]["vertices"] == [[[0, 0, 5]]] * 2
