"""glTF vertices come back in the file's order with either libassimp (6.0
renumbers indexed primitives by first use; 5.2 does not): vertices, normals,
UVs, morph targets, faces and bone weights, checked against the file's own
accessors read here."""
import numpy as np
import pytest

from game.io.load import load_model
from game.io.scene import gltf_file, gltf_order

from model_files import model_path

pytestmark = pytest.mark.usefixtures("each_library")     # with each libassimp (tests/io/conftest.py)

FILES = ["glTF2/glTF-Sample-Models/AnimatedMorphCube-glTF/AnimatedMorphCube.gltf",
         "glTF2/simple_skin/simple_skin.gltf",
         "glTF2/BoxTextured-glTF-Binary/BoxTextured.glb",
         "glTF2/BoxTextured-glTF-Embedded/BoxTextured.gltf",
         "glTF2/textureTransform/TextureTransformTest.gltf"]


def _file(path):
    gltf = gltf_file.read(path)
    return gltf, gltf.document, [p for mesh in gltf.document["meshes"] for p in mesh["primitives"]]


@pytest.mark.parametrize("name", FILES)
def test_vertices_and_triangles_are_the_files(name):
    path = model_path(name)
    model = load_model(path)
    gltf, document, primitives = _file(path)
    assert len(primitives) == len(model.meshes)
    for primitive, mesh in zip(primitives, model.meshes):
        positions = gltf.accessor(primitive["attributes"]["POSITION"])
        assert np.array_equal(mesh.vertices, positions)
        if "NORMAL" in primitive["attributes"]:
            normals = gltf.accessor(primitive["attributes"]["NORMAL"])
            np.testing.assert_array_equal(mesh.normals, normals)
        if "TEXCOORD_0" in primitive["attributes"]:
            uvs = gltf.accessor(primitive["attributes"]["TEXCOORD_0"])
            np.testing.assert_allclose(mesh.uvs[:, 0], uvs[:, 0], atol=1e-7)   # (assimp flips v)
        indices = gltf.accessor(primitive["indices"]).reshape(-1, 3)
        assert mesh.faces.tolist() == indices.tolist()


def test_morph_targets_follow_the_vertices():
    path = model_path(FILES[0])
    mesh = load_model(path).meshes[0]
    gltf, document, (primitive,) = _file(path)
    for t, target in enumerate(primitive["targets"]):
        delta = gltf.accessor(target["POSITION"])
        np.testing.assert_allclose(mesh.morph_positions[t], delta, atol=1e-7)
        normal = gltf.accessor(target["NORMAL"])
        np.testing.assert_allclose(mesh.morph_normals[t], normal, atol=1e-6)


def test_bone_weights_follow_the_vertices():
    """Each vertex keeps its own weights (sorted, the file's JOINTS_0 nodes
    being unnamed here, so compared as values)."""
    path = model_path(FILES[1])
    mesh = load_model(path).meshes[0]
    gltf, document, (primitive,) = _file(path)
    weights = gltf.accessor(primitive["attributes"]["WEIGHTS_0"])
    dense = np.zeros((len(mesh.vertices), len(mesh.bone_joints)))
    dense[mesh.weight_vertex, mesh.weight_bone] = mesh.weight_value
    got = np.sort(dense, axis=1)[:, ::-1][:, :4]
    want = np.sort(weights, axis=1)[:, ::-1]
    np.testing.assert_allclose(got[:, :want.shape[1]], want[:, :got.shape[1]], atol=1e-6)
    assert len(np.unique(weights.round(4), axis=0)) > 1          # the test can tell vertices apart


def test_what_cannot_be_proven_is_left_alone(tmp_path):
    """An index out of range (assimp drops the vertex): no reorder, no error."""
    model = load_model(model_path("glTF2/IndexOutOfRange/IndexOutOfRange.gltf"))
    assert len(model.meshes) == 1 and len(model.meshes[0].faces)
    assert gltf_file.read(str(tmp_path / "model.fbx")) is None and gltf_order.restore(None, []) == 0
    broken = tmp_path / "broken.gltf"
    broken.write_text('{"asset": {"version": "2.0"}, "meshes": [{"primitives": [{"indices": 0}]}]}')
    assert gltf_order.restore(gltf_file.read(str(broken)), [{"vertices": np.zeros((1, 3), np.float32)}]) == 0
