"""The CPU reference of one pose's vertices: morph targets, then skinning or the node.

Hand-built meshes, every output asserted; a real skinned file against
``skin_cpu`` (the existing path) vertex for vertex.
"""
import os

import numpy as np
import pytest

from game.anim import posing, skinning
from game.core import vqs
from game.core.model import Mesh

import builders

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FBX = os.path.join(ROOT, "assets", "models", "animation_with_skeleton.fbx")


def morph_mesh(bones=0, node_joint=-1, node_matrix=None, node_offset=None):
    """Two vertices, two targets: target 0 moves vertex 0 by +x and turns its
    normal towards +x; target 1 moves both by +y.  With ``bones``, vertex 0
    is weighted to bone 0 (joint 0), vertex 1 half to bone 0, half to bone 1
    (joint 1); offsets identity."""
    vertices = np.array([[0, 0, 0], [0, 0, 2]], np.float32)
    normals = np.array([[0, 0, 1], [0, 0, 1]], np.float32)
    positions = np.array([[[1, 0, 0], [0, 0, 0]], [[0, 1, 0], [0, 1, 0]]], np.float32)
    target_normals = np.array([[[1, 0, -1], [0, 0, 0]], [[0, 0, 0], [0, 0, 0]]], np.float32)
    weighted = bones > 0
    return Mesh("m", vertices, normals, None, np.zeros((0, 3), np.uint32), 0, "node", node_joint,
                np.eye(4) if node_matrix is None else np.asarray(node_matrix, float),
                np.arange(bones, dtype=np.int32), np.tile(np.eye(4), (bones, 1, 1)),
                np.array([0, 1, 1] if weighted else [], np.uint32),
                np.array([0, 0, 1] if weighted else [], np.int32),
                np.array([1.0, 0.5, 0.5] if weighted else [], np.float32),
                node_offset=np.eye(4) if node_offset is None else np.asarray(node_offset, float),
                morph_names=["x", "y"], morph_positions=positions, morph_normals=target_normals,
                morph_defaults=np.array([0.0, 0.5], np.float32))


def matrix(t=(0, 0, 0), q=(1, 0, 0, 0), s=1.0):
    return vqs.to_matrix((np.asarray(t, float), np.asarray(q, float), np.asarray(s, float)))


def test_morph_vertices_adds_the_weighted_deltas():
    mesh = morph_mesh()
    positions, normals = skinning.morph_vertices(mesh, [0.5, 2.0])
    assert positions.dtype == np.float64 and positions.tolist() == [[0.5, 2, 0], [0, 2, 2]]
    assert normals.tolist() == [[0.5, 0, 0.5], [0, 0, 1]]            # not renormalised here
    assert skinning.morph_vertices(mesh, None)[0].tolist() == [[0, 0.5, 0], [0, 0.5, 2]]   # defaults
    assert skinning.morph_vertices(mesh, [0, 0])[0].tolist() == [[0, 0, 0], [0, 0, 2]]
    with pytest.raises(ValueError, match="2 morph weights expected"):
        skinning.morph_vertices(mesh, [1.0])


def test_rigid_mesh_on_no_joint_follows_placement_and_node_matrix():
    node = matrix((10, 0, 0), builders.axis_angle([0, 0, 1], 90), 2.0)
    placement = matrix((0, 0, 5))
    mesh = morph_mesh(node_matrix=node)
    positions, normals = skinning.deform_mesh(mesh, np.zeros((0, 4, 4)), [0.5, 0.0], placement)
    # morphed: v0 (0.5, 0, 0), v1 (0, 0, 2); node: turn 90 about z, scale 2, +x 10; then +z 5
    assert positions == pytest.approx(np.array([[10, 1, 5], [10, 0, 9]]), abs=1e-12)
    # v0's normal (0, 0, 1) + 0.5 (1, 0, -1), turned and renormalised
    s = np.sqrt(0.5)
    assert normals == pytest.approx(np.array([[0, s, s], [0, 0, 1]]), abs=1e-12)


def test_rigid_mesh_on_a_joint_follows_the_joint_and_its_offset():
    world = np.stack([np.eye(4), matrix((0, 3, 0), builders.axis_angle([1, 0, 0], 90))])
    mesh = morph_mesh(node_joint=1, node_offset=matrix((0, 0, 1)), node_matrix=matrix((99, 0, 0)))
    positions, _ = skinning.deform_mesh(mesh, world, [0.0, 0.0])
    # offset +z 1, then turn 90 about x (z -> -y), then +y 3
    assert positions == pytest.approx(np.array([[0, 2, 0], [0, 0, 0]]), abs=1e-12)


def test_morph_applies_before_skinning():
    """Bone 1 turns 90 degrees about z: vertex 1 (half on each bone) blends
    the morphed point, not the skinned base plus a delta."""
    mesh = morph_mesh(bones=2)
    world = np.stack([np.eye(4), matrix(q=builders.axis_angle([0, 0, 1], 90))])
    positions, normals = skinning.deform_mesh(mesh, world, [1.0, 1.0])
    # vertex 0 on bone 0 (identity): (1, 1, 0); vertex 1: morphed (0, 1, 2),
    # blend 0.5 I + 0.5 Rz90 maps (0, 1) to (-0.5, 0.5)
    assert positions == pytest.approx(np.array([[1, 1, 0], [-0.5, 0.5, 2]]), abs=1e-12)
    assert normals[0] == pytest.approx([1, 0, 0])                       # (0, 0, 1) + (1, 0, -1)
    assert np.linalg.norm(normals, axis=1) == pytest.approx([1, 1])
    # the same as skin_cpu on a mesh holding the morphed vertices
    morphed = skinning.morph_vertices(mesh, [1.0, 1.0])
    import dataclasses
    flat = dataclasses.replace(mesh, vertices=morphed[0].astype(np.float32),
                               normals=morphed[1].astype(np.float32))
    joints, weights, _ = skinning.pack_weights(flat)
    cpu = skinning.skin_cpu(flat, skinning.joint_palette(world, flat), joints, weights)
    assert positions == pytest.approx(cpu[0], abs=1e-6) and normals == pytest.approx(cpu[1], abs=1e-6)


def test_skin_points_is_skin_cpu_in_float64():
    mesh = morph_mesh(bones=2)
    world = np.stack([matrix((1, 2, 3), builders.axis_angle([1, 1, 0], 30), 1.5),
                      matrix((0, 1, 0), builders.axis_angle([0, 1, 0], -60))])
    joints, weights, _ = skinning.pack_weights(mesh)
    palette = skinning.joint_palette(world, mesh)
    positions, normals = skinning.skin_points(mesh.vertices, mesh.normals, palette, joints, weights,
                                              mesh.node_matrix)
    assert positions.dtype == np.float64 and normals.dtype == np.float64
    expected = skinning.skin_cpu(mesh, palette, joints, weights)
    assert np.array_equal(positions.astype(np.float32), expected[0])
    assert np.array_equal(normals.astype(np.float32), expected[1])


@pytest.mark.parametrize("seconds", [0.0, 0.3, 0.8])
def test_a_real_skinned_file_equals_skin_cpu(seconds):
    from game.io.load import load_model
    model = load_model(FBX)
    world = posing.pose_at(model, 0, [seconds]).world[0]
    for mesh in model.meshes:
        joints, weights, _ = skinning.pack_weights(mesh)
        expected = skinning.skin_cpu(mesh, skinning.joint_palette(world, mesh), joints, weights,
                                     skinning.rigid_matrix(mesh, world))
        positions, normals = skinning.deform_mesh(mesh, world, None)
        assert np.abs(positions - expected[0]).max() < 1e-5 * max(1.0, np.abs(expected[0]).max())
        assert np.abs(normals - expected[1]).max() < 1e-5
