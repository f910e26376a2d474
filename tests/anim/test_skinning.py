"""Skinning: packed influences, joint palettes and CPU linear blend skinning."""
import os

import numpy as np
import pytest

from game.anim import skinning
from game.app.world import World
from game.core import vqs
from game.core.model import Mesh
from game.io.load import load_model

from builders import axis_angle

SKINNED = ["X/BCN_Epileptic.X", "FBX/animation_with_skeleton.fbx", "FBX/huesitos.fbx"]


def make_mesh(vertices, influences, bones, normals=None, node_matrix=None):
    """Mesh with ``influences`` = list per vertex of (bone, weight) pairs."""
    vertices = np.asarray(vertices, np.float32).reshape(-1, 3)
    pairs = [(v, b, w) for v, inf in enumerate(influences) for b, w in inf]
    order = np.random.default_rng(1).permutation(len(pairs))   # file order must not matter
    pairs = [pairs[i] for i in order]
    return Mesh(name="m", vertices=vertices,
                normals=np.zeros_like(vertices) if normals is None else np.asarray(normals, np.float32),
                uvs=None, faces=np.zeros((0, 3), np.uint32), material_index=0, node_name="n",
                node_joint=-1, node_matrix=np.eye(4) if node_matrix is None else np.asarray(node_matrix, float),
                bone_joints=np.arange(bones, dtype=np.int32), offsets=np.tile(np.eye(4), (bones, 1, 1)),
                weight_vertex=np.array([p[0] for p in pairs], np.uint32),
                weight_bone=np.array([p[1] for p in pairs], np.int32),
                weight_value=np.array([p[2] for p in pairs], np.float32))


def load(models, name):
    return load_model(os.path.join(models, name))


def pose(model, clip, seconds):
    """World matrices (J, 4, 4) of one character of ``model`` at ``seconds``."""
    world = World()
    try:
        world.spawn(model, clip, seconds)
        world.step(0)
        return world.store.group_for(model).world[0].copy()
    finally:
        world.close()


def rest_clip(model):
    from game.anim.clip_library import ClipLibrary
    return ClipLibrary.for_model(model).clip_count


# ---------------------------------------------------------------- pack_weights

def test_pack_weights_hand_built():
    influences = [
        [(2, 0.5)],                                              # 1 influence
        [(0, 0.2), (3, 0.5), (5, 0.3)],                          # 3
        [(1, 0.2), (2, 0.4), (3, 0.6), (4, 0.8)],                # 4, sum 2
        [(0, 0.05), (1, 0.1), (2, 0.15), (3, 0.2), (4, 0.25), (5, 0.25)],  # 6
        [],                                                      # none
    ]
    mesh = make_mesh(np.zeros((5, 3)), influences, bones=6)
    joints, weights, clipped = skinning.pack_weights(mesh)
    assert joints.dtype == np.int32 and weights.dtype == np.float32
    assert joints.shape == weights.shape == (5, 4)
    assert clipped == 1
    np.testing.assert_array_equal(joints, [[2, 0, 0, 0], [3, 5, 0, 0], [4, 3, 2, 1],
                                           [4, 5, 3, 2], [0, 0, 0, 0]])
    np.testing.assert_allclose(weights, [[1, 0, 0, 0], [0.5, 0.3, 0.2, 0], [0.4, 0.3, 0.2, 0.1],
                                         np.array([0.25, 0.25, 0.2, 0.15]) / 0.85, [0, 0, 0, 0]],
                               rtol=1e-6, atol=1e-7)


def test_pack_weights_merges_duplicates_and_ignores_zero_weights():
    mesh = make_mesh(np.zeros((1, 3)), [[(1, 0.25), (1, 0.25), (0, 0.5), (2, 0.0)]], bones=3)
    joints, weights, clipped = skinning.pack_weights(mesh, max_influences=2)
    assert clipped == 0
    np.testing.assert_array_equal(joints, [[0, 1]])
    np.testing.assert_allclose(weights, [[0.5, 0.5]])


@pytest.mark.parametrize("name, expected_clipped", [("X/BCN_Epileptic.X", 0),
                                                     ("FBX/animation_with_skeleton.fbx", 2883),
                                                     ("FBX/huesitos.fbx", 0)])
def test_pack_weights_real_files(models, name, expected_clipped):
    model = load(models, name)
    clipped = 0
    for mesh in model.meshes:
        joints, weights, c = skinning.pack_weights(mesh)
        clipped += c
        weighted = np.zeros(len(mesh.vertices), bool)
        weighted[mesh.weight_vertex[mesh.weight_value > 0]] = True
        np.testing.assert_allclose(weights[weighted].sum(axis=1), 1.0, atol=1e-5)
        assert np.all(weights[~weighted] == 0)
        assert np.all((joints >= 0) & (joints < len(mesh.bone_joints)))
        assert np.all(np.diff(weights, axis=1) <= 0)             # largest first
    print(name, "clipped vertices:", clipped)
    assert clipped == expected_clipped


# ---------------------------------------------------------------- palette

def test_joint_palette_vectorised_over_characters():
    mesh = make_mesh(np.zeros((1, 3)), [[(0, 1.0)]], bones=2)
    mesh.bone_joints = np.array([2, 0], np.int32)
    mesh.offsets = np.stack([vqs.to_matrix((np.array([[1.0, 2, 3]]), np.array([[1.0, 0, 0, 0]]),
                                            np.ones(1)))[0], np.diag([2.0, 2, 2, 1])])
    rng = np.random.default_rng(0)
    world = rng.normal(size=(3, 4, 4, 4))
    palette = skinning.joint_palette(world, mesh)
    assert palette.shape == (3, 2, 4, 4)
    for i in range(3):
        for b in range(2):
            np.testing.assert_allclose(palette[i, b], world[i, mesh.bone_joints[b]] @ mesh.offsets[b])
    assert skinning.joint_palette(world[0], mesh).shape == (2, 4, 4)


@pytest.mark.parametrize("name", SKINNED)
def test_bind_pose_gives_mesh_at_node_matrix(models, name):
    """world[joint_b] = node_matrix @ inverse(offset_b)  =>  skin == node_matrix @ mesh."""
    model = load(models, name)
    base = pose(model, rest_clip(model), 0.0)
    assert model.meshes
    for mesh in model.meshes:
        world = base.copy()
        world[mesh.bone_joints] = mesh.node_matrix @ np.linalg.inv(mesh.offsets)
        palette = skinning.joint_palette(world[None], mesh)[0]
        np.testing.assert_allclose(palette, np.broadcast_to(mesh.node_matrix, palette.shape),
                                   atol=1e-6 * np.abs(mesh.node_matrix).max())
        joints, weights, _ = skinning.pack_weights(mesh)
        positions, normals = skinning.skin_cpu(mesh, palette, joints, weights)
        v = mesh.vertices.astype(np.float64)
        expected = v @ mesh.node_matrix[:3, :3].T + mesh.node_matrix[:3, 3]
        scale = np.abs(expected).max()
        np.testing.assert_allclose(positions, expected, atol=1e-5 * scale)
        n = mesh.normals.astype(np.float64) @ np.linalg.inv(mesh.node_matrix[:3, :3])
        length = np.linalg.norm(n, axis=1, keepdims=True)
        n = np.divide(n, length, out=np.zeros_like(n), where=length > 0)
        np.testing.assert_allclose(normals, n, atol=1e-4)


def test_rest_pose_convention_of_real_files(models):
    """What the files' rest hierarchies say about the offsets (documents the palette
    convention; world[j] @ offset is the same in both cases, only the bind differs):
    the FBX files bind at node_matrix @ inverse(offset) (offset relative to the mesh
    node), the DirectX file at inverse(offset) (offset relative to world: DirectX
    ignores the skinned mesh's frame), so its rest palette is the identity."""
    huesitos = load(models, "FBX/huesitos.fbx")
    world = pose(huesitos, rest_clip(huesitos), 0.0)
    mesh = huesitos.meshes[0]
    palette = skinning.joint_palette(world, mesh)
    assert not np.allclose(mesh.node_matrix, np.eye(4))
    np.testing.assert_allclose(palette, np.broadcast_to(mesh.node_matrix, palette.shape), atol=1e-3)

    bcn = load(models, "X/BCN_Epileptic.X")
    world = pose(bcn, rest_clip(bcn), 0.0)
    for mesh in bcn.meshes:
        palette = skinning.joint_palette(world, mesh)
        np.testing.assert_allclose(palette, np.broadcast_to(np.eye(4), palette.shape), atol=1e-5)


@pytest.mark.parametrize("name", SKINNED)
def test_animated_skin_is_plausible_and_moves(models, name):
    model = load(models, name)
    assert model.clips
    duration = model.clips[0].duration
    times = [0.0, duration * 0.3, duration * 0.6]
    results = []
    for t in times:
        world = pose(model, 0, t)
        assert np.all(np.isfinite(world))
        joints_pos = world[:, :3, 3]
        jlo, jhi = joints_pos.min(axis=0), joints_pos.max(axis=0)
        points = []
        for mesh in model.meshes:
            joints, weights, _ = skinning.pack_weights(mesh)
            positions, normals = skinning.skin_cpu(mesh, skinning.joint_palette(world, mesh),
                                                   joints, weights)
            assert np.all(np.isfinite(positions)) and np.all(np.isfinite(normals))
            points.append(positions)
        points = np.concatenate(points)
        lo, hi = points.min(axis=0), points.max(axis=0)
        assert np.all(lo <= jhi) and np.all(jlo <= hi), "skin box misses the skeleton box"
        size = np.linalg.norm(hi - lo)
        jsize = np.linalg.norm(jhi - jlo)
        assert 0.01 * jsize < size < 100 * jsize
        results.append(points)
    moved = [np.abs(results[i + 1] - results[i]).max() for i in range(len(results) - 1)]
    assert max(moved) > 1e-3 * np.linalg.norm(results[0].max(0) - results[0].min(0))


# ---------------------------------------------------------------- skin_cpu by hand

def test_two_bones_half_and_half():
    """Bone 0 fixed, bone 1 rotated 90 degrees about z: (1, 0, 0) at 0.5/0.5 goes to
    0.5 (1, 0, 0) + 0.5 (0, 1, 0); its normal (1, 0, 0) turns by 45 degrees."""
    mesh = make_mesh([[1, 0, 0]], [[(0, 0.5), (1, 0.5)]], bones=2, normals=[[1, 0, 0]])
    q = axis_angle([0, 0, 1], 90)
    world = np.stack([np.eye(4), vqs.to_matrix((np.zeros((1, 3)), q[None], np.ones(1)))[0]])
    palette = skinning.joint_palette(world, mesh)
    joints, weights, _ = skinning.pack_weights(mesh)
    positions, normals = skinning.skin_cpu(mesh, palette, joints, weights)
    np.testing.assert_allclose(positions, [[0.5, 0.5, 0]], atol=1e-6)
    np.testing.assert_allclose(normals, [[np.sqrt(0.5), np.sqrt(0.5), 0]], atol=1e-6)


def test_normals_use_inverse_transpose_and_unweighted_vertices_are_rigid():
    node = np.eye(4)
    node[:3, 3] = [10, 20, 30]
    mesh = make_mesh([[1, 1, 0], [1, 2, 3]], [[(0, 1.0)], []], bones=1,
                     normals=[[1, 1, 0], [0, 0, 1]], node_matrix=node)
    palette = np.diag([2.0, 1, 1, 1])[None]                      # stretch x by 2
    joints, weights, _ = skinning.pack_weights(mesh)
    positions, normals = skinning.skin_cpu(mesh, palette, joints, weights)
    np.testing.assert_allclose(positions, [[2, 1, 0], [11, 22, 33]], atol=1e-6)
    np.testing.assert_allclose(normals, [np.array([0.5, 1, 0]) / np.sqrt(1.25), [0, 0, 1]], atol=1e-6)
    # a mirroring blend keeps normals pointing out (inverse-transpose, not the cofactor)
    positions, normals = skinning.skin_cpu(mesh, np.diag([-1.0, 1, 1, 1])[None], joints, weights)
    np.testing.assert_allclose(normals[0], np.array([-1, 1, 0]) / np.sqrt(2), atol=1e-6)
