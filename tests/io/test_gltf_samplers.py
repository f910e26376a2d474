"""glTF weight samplers as the spec has them, with either libassimp: LINEAR
keeps negative weights (assimp clamps them to 0), STEP holds each value
until the next key, CUBICSPLINE follows the Hermite curve (assimp mis-reads
it for more than one target).  The files are generated here; the expected
weights are computed here from the spec's formulas."""
import base64
import json

import numpy as np
import pytest

from game.anim.clip_library import ClipLibrary
from game.io.load import load_model
from game.io.scene import gltf_file, gltf_samplers

pytestmark = pytest.mark.usefixtures("each_library")     # with each libassimp (tests/io/conftest.py)

TIMES = np.array([0.0, 1.0, 3.0], np.float32)
LINEAR = np.array([[0.0, -0.5], [1.0, 0.25], [0.5, -1.0]], np.float32)       # (K, T)
CUBIC = np.array([                                                        # (K, 3, T): a, v, b
    [[0, 0], [0.0, 1.0], [2.0, -1.0]],
    [[1.0, 0.5], [1.0, 0.0], [-1.0, 0.5]],
    [[0.5, 0], [0.25, 0.5], [0, 0]]], np.float32)


def _gltf(path, interpolation: str, output: np.ndarray) -> str:
    positions = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    deltas = [np.array([[0, 0, 1]] * 3, np.float32), np.array([[1, 0, 0]] * 3, np.float32)]
    parts = [positions, *deltas, TIMES, output.reshape(-1)]
    blob, views, accessors = b"", [], []
    for k, array in enumerate(parts):
        data = array.tobytes()
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(data)})
        kind = "VEC3" if array.ndim == 2 else "SCALAR"
        accessor = {"bufferView": k, "componentType": 5126, "count": len(array), "type": kind}
        if kind == "VEC3":
            accessor.update(min=array.min(0).tolist(), max=array.max(0).tolist())
        if k == 3:
            accessor.update(min=[float(TIMES.min())], max=[float(TIMES.max())])
        accessors.append(accessor)
        blob += data
    document = {
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
        "nodes": [{"name": "morphed", "mesh": 0}],
        "meshes": [{"name": "tri", "weights": [0.0, 0.0], "primitives": [{
            "attributes": {"POSITION": 0}, "targets": [{"POSITION": 1}, {"POSITION": 2}]}]}],
        "animations": [{"name": "w", "samplers": [{"input": 3, "output": 4,
                                                    "interpolation": interpolation}],
                        "channels": [{"sampler": 0, "target": {"node": 0, "path": "weights"}}]}],
        "buffers": [{"byteLength": len(blob),
                     "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}],
        "bufferViews": views, "accessors": accessors}
    path.write_text(json.dumps(document))
    return str(path)


def _weights(path, seconds):
    model = load_model(path)
    assert model.morph_count == 2 and len(model.clips) == 1
    return ClipLibrary.for_model(model).sample_weights(0, np.asarray(seconds, float))


def test_linear_keeps_negative_weights(tmp_path):
    got = _weights(_gltf(tmp_path / "linear.gltf", "LINEAR", LINEAR), [0, 0.5, 1, 2, 3, 4])
    expected = np.array([LINEAR[0], (LINEAR[0] + LINEAR[1]) / 2, LINEAR[1],
                         (LINEAR[1] + LINEAR[2]) / 2, LINEAR[2], LINEAR[2]])
    np.testing.assert_allclose(got, expected, atol=1e-6)


def test_step_holds_each_value_until_the_next_key(tmp_path):
    got = _weights(_gltf(tmp_path / "step.gltf", "STEP", LINEAR), [0, 0.5, 0.999, 1, 2.5, 3, 4])
    expected = LINEAR[[0, 0, 0, 1, 1, 2, 2]]
    np.testing.assert_allclose(got, expected, atol=1e-5)


def _hermite(t):
    k = np.searchsorted(TIMES, t, side="right") - 1
    if k >= len(TIMES) - 1:
        return CUBIC[-1, 1]
    td = float(TIMES[k + 1] - TIMES[k])
    s = (t - float(TIMES[k])) / td
    return ((2 * s**3 - 3 * s**2 + 1) * CUBIC[k, 1] + td * (s**3 - 2 * s**2 + s) * CUBIC[k, 2]
            + (-2 * s**3 + 3 * s**2) * CUBIC[k + 1, 1] + td * (s**3 - s**2) * CUBIC[k + 1, 0])


def test_cubic_spline_follows_the_curve(tmp_path):
    seconds = [0, 0.3, 0.5, 1, 1.7, 2.2, 3, 3.5]
    got = _weights(_gltf(tmp_path / "cubic.gltf", "CUBICSPLINE", CUBIC), seconds)
    expected = np.array([_hermite(t) for t in seconds])
    np.testing.assert_allclose(got, expected, atol=5e-5)          # baked, 240 keys per second
    on_keys = _weights(_gltf(tmp_path / "cubic2.gltf", "CUBICSPLINE", CUBIC), TIMES)
    np.testing.assert_allclose(on_keys, CUBIC[:, 1], atol=1e-6)   # exact on the keys


def test_the_bake_error_is_small(tmp_path):
    """The baked curve against the exact one on a fine grid."""
    seconds = np.linspace(0, 3, 601)
    got = _weights(_gltf(tmp_path / "cubic.gltf", "CUBICSPLINE", CUBIC), seconds)
    expected = np.array([_hermite(t) for t in seconds])
    assert np.abs(got - expected).max() < 5e-5


def test_files_it_cannot_match_keep_assimps_keys(tmp_path):
    assert gltf_samplers.restore(gltf_file.read(str(tmp_path / "a.fbx")), []) == 0
    path = _gltf(tmp_path / "linear.gltf", "LINEAR", LINEAR)
    raw = [{"morphs": [("morphed", np.array([0.0, 5.0, 9.0]), [], [])]}]
    assert gltf_samplers.restore(gltf_file.read(path), raw) == 0 and raw[0]["morphs"][0][1].tolist() == [0, 5, 9]


# --- translation, rotation and scale samplers ------------------------------------------------

def _quat_xyzw(axis, degrees):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    half = np.radians(degrees) / 2
    return np.concatenate([axis * np.sin(half), [np.cos(half)]]).astype(np.float32)


ARM_T = {"LINEAR": np.array([[0, 2, 0], [1, 2, 0], [1, 3, 1]], np.float32),
         "STEP": np.array([[0, 2, 0], [1, 2, 0], [1, 3, 1]], np.float32),
         "CUBICSPLINE": np.array([[[0, 0, 0], [0, 2, 0], [2, 0, 0]],
                                  [[0, 1, 0], [1, 2, 0], [0, 1, 1]],
                                  [[1, 1, 1], [1, 3, 1], [0, 0, 0]]], np.float32)}
ARM_R = {"STEP": np.stack([_quat_xyzw([0, 0, 1], a) for a in (0, 60, 150)]),
         "CUBICSPLINE": np.stack([np.stack([np.zeros(4, np.float32), _quat_xyzw([0, 0, 1], a),
                                            np.zeros(4, np.float32)]) for a in (0, 60, 150)])}
ARM_R["LINEAR"] = ARM_R["STEP"]


def _skeleton_gltf(path, interpolation: str) -> str:
    """hip -> arm, a one-triangle mesh on the hip; the arm's translation and
    rotation animated with ``interpolation`` at TIMES."""
    translation, rotation = ARM_T[interpolation], ARM_R[interpolation]
    parts = [np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32), TIMES,
             translation.reshape(-1, 3), rotation.reshape(-1, 4)]
    blob, views, accessors = b"", [], []
    for k, array in enumerate(parts):
        data = array.tobytes()
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(data)})
        kind = {1: "SCALAR", 3: "VEC3", 4: "VEC4"}[1 if array.ndim == 1 else array.shape[1]]
        accessor = {"bufferView": k, "componentType": 5126, "count": len(array), "type": kind}
        if k in (0, 1):
            accessor.update(min=np.atleast_1d(array.min(0)).tolist(), max=np.atleast_1d(array.max(0)).tolist())
        accessors.append(accessor)
        blob += data
    document = {
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
        "nodes": [{"name": "hip", "mesh": 0, "children": [1]},
                  {"name": "arm", "translation": [0, 2, 0]}],
        "meshes": [{"name": "tri", "primitives": [{"attributes": {"POSITION": 0}}]}],
        "animations": [{"name": "move", "samplers": [
            {"input": 1, "output": 2, "interpolation": interpolation},
            {"input": 1, "output": 3, "interpolation": interpolation}],
            "channels": [{"sampler": 0, "target": {"node": 1, "path": "translation"}},
                         {"sampler": 1, "target": {"node": 1, "path": "rotation"}}]}],
        "buffers": [{"byteLength": len(blob),
                     "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}],
        "bufferViews": views, "accessors": accessors}
    path.write_text(json.dumps(document))
    return str(path)


def _spec(interpolation: str, keys: np.ndarray, t: float, rotation: bool = False):
    """The glTF spec's value of a sampler at ``t`` (rotations: x, y, z, w; LINEAR
    rotations slerp, CUBICSPLINE normalised)."""
    k = int(np.clip(np.searchsorted(TIMES, t, side="right") - 1, 0, len(TIMES) - 1))
    value = keys[:, 1] if interpolation == "CUBICSPLINE" else keys
    if t <= TIMES[0] or k >= len(TIMES) - 1:
        return value[0] if t <= TIMES[0] else value[-1]
    if interpolation == "STEP":
        return value[k]
    td = float(TIMES[k + 1] - TIMES[k])
    s = (t - float(TIMES[k])) / td
    if interpolation == "LINEAR":
        a, b = value[k].astype(float), value[k + 1].astype(float)
        if not rotation:
            return a + s * (b - a)
        angle = np.arccos(np.clip(np.dot(a, b), -1, 1))
        return (np.sin((1 - s) * angle) * a + np.sin(s * angle) * b) / np.sin(angle)
    out = ((2 * s**3 - 3 * s**2 + 1) * keys[k, 1] + td * (s**3 - 2 * s**2 + s) * keys[k, 2]
           + (-2 * s**3 + 3 * s**2) * keys[k + 1, 1] + td * (s**3 - s**2) * keys[k + 1, 0])
    return out / np.linalg.norm(out) if rotation else out


@pytest.mark.parametrize("interpolation, tolerance", [("LINEAR", 1e-6), ("STEP", 1e-5),
                                                      ("CUBICSPLINE", 5e-5)])
def test_joint_samplers_follow_the_spec(tmp_path, interpolation, tolerance):
    model = load_model(_skeleton_gltf(tmp_path / f"{interpolation}.gltf", interpolation))
    arm = model.skeleton.names.index("arm")
    seconds = np.array([0, 0.25, 0.5, 0.999, 1, 1.4, 2, 2.6, 3, 3.5])
    t, q, _ = ClipLibrary.for_model(model).sample(0, seconds)
    for n, time in enumerate(seconds):
        np.testing.assert_allclose(t[n, arm], _spec(interpolation, ARM_T[interpolation], time),
                                   atol=tolerance, err_msg=f"translation at {time}")
        want = _spec(interpolation, ARM_R[interpolation], time, rotation=True)[[3, 0, 1, 2]]
        got = q[n, arm] * np.sign(np.dot(q[n, arm], want))
        np.testing.assert_allclose(got, want, atol=tolerance, err_msg=f"rotation at {time}")
