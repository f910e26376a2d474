"""The inspector's morph section: a bar per target of the meshes the
selected joint deforms, or of every morphed mesh of a model without joints."""
import os

import numpy as np
import pytest

from game.anim.clip_library import ClipLibrary
from game.anim.pose_store import CharacterGroup
from game.core.model import Mesh
from game.io.load import load_model
from game.ui import inspector

import builders
from model_files import model_path

CUBE = "glTF2/glTF-Sample-Models/AnimatedMorphCube-glTF/AnimatedMorphCube.gltf"


def _mesh(name, targets, node_joint=-1, bones=(), names=None):
    vertices = np.zeros((3, 3), np.float32)
    return Mesh(name=name, vertices=vertices, normals=np.zeros((3, 3), np.float32), uvs=None,
                faces=np.array([[0, 1, 2]], np.uint32), material_index=0, node_name=name,
                node_joint=node_joint, node_matrix=np.eye(4),
                bone_joints=np.array(bones, np.int32), offsets=np.tile(np.eye(4), (len(bones), 1, 1)),
                weight_vertex=np.zeros(0, np.uint32), weight_bone=np.zeros(0, np.int32),
                weight_value=np.zeros(0, np.float32),
                morph_names=names or [f"t{k}" for k in range(targets)],
                morph_positions=np.zeros((targets, 3, 3), np.float32),
                morph_normals=np.zeros((targets, 3, 3), np.float32),
                morph_defaults=np.zeros(targets, np.float32))


@pytest.fixture
def rigged():
    """Joints root(0) -> head(1) -> jaw(2); 'face' skinned by head and jaw
    (3 targets), 'hat' rigid on the head (1 target), 'body' on the root (none)."""
    skel = builders.skeleton([-1, 0, 1], np.zeros((3, 3)), names=["root", "head", "jaw"])
    model = builders.model(skel)
    model.meshes = [_mesh("body", 0, node_joint=0), _mesh("face", 3, bones=(1, 2),
                                                              names=["smile", "blink", ""]),
                    _mesh("hat", 1, node_joint=1)]
    return model


def test_which_meshes_a_joint_deforms(rigged):
    assert inspector.morphed_meshes(rigged, -1) == [1, 2]
    assert inspector.morphed_meshes(rigged, 1) == [1, 2]        # skins the face, carries the hat
    assert inspector.morphed_meshes(rigged, 2) == [1]
    assert inspector.morphed_meshes(rigged, 0) == []            # the body has no targets


@pytest.mark.parametrize("weight, bar", [
    (0.0, " " * 12), (0.5, "█" * 6 + " " * 6), (1.0, "█" * 12), (1.7, "█" * 12),
    (-0.25, "█" * 3 + " " * 9), (0.03, "▍" + " " * 11), (float("nan"), " " * 12)])
def test_weight_bars(weight, bar):
    assert inspector.weight_bar(weight) == bar


def test_the_lines_of_the_selected_joint(rigged):
    weights = np.array([0.25, 1.0, -0.5, 0.75])               # face: 3 slots, hat: 1
    lines = inspector.morph_lines(rigged, weights, 2)
    assert lines == ["morphs    face: 3 targets",
                     "  smile            ███            0.250",
                     "  blink            ████████████   1.000",
                     "  target 2         ██████        -0.500"]
    both = inspector.morph_lines(rigged, weights, 1)
    assert both[4:] == ["morphs    hat: 1 targets", "  t0               █████████      0.750"]
    assert inspector.morph_lines(rigged, weights, 0) == []


def test_many_targets_show_the_largest(rigged):
    rigged.meshes = [_mesh("face", 20, bones=(1,))]
    weights = np.zeros(20)
    weights[[3, 17]] = [0.9, -1.0]
    lines = inspector.morph_lines(rigged, weights, 1)
    assert len(lines) == 1 + inspector.MORPHS_SHOWN + 1
    assert lines[-1] == "  ... and 8 more (the largest shown)"
    assert any(line.startswith("  t3 ") for line in lines) and any(line.startswith("  t17 ") for line in lines)


def test_the_panel_of_a_model_without_joints_shows_its_weights():
    model = load_model(model_path(CUBE))
    group = CharacterGroup(model, ClipLibrary.for_model(model))
    group.add(0)
    group.weights[0] = [0.125, 0.5]
    lines = inspector.character_panel(group, 0, -1)
    assert lines[0] == f"{os.path.basename(CUBE)}  (no joints)"
    assert lines[1:] == ["morphs    Cube: 2 targets",
                         "  target 0         █▌             0.125",
                         "  target 1         ██████         0.500"]


def test_the_panel_of_a_joint_lists_its_transform_then_its_morphs(rigged):
    group = CharacterGroup(rigged, ClipLibrary.for_model(rigged))
    group.add(len(rigged.clips))
    for name, value in (("local_t", 0.0), ("local_s", 1.0), ("weights", 0.5)):
        getattr(group, name)[0] = value
    group.local_q[0] = [1, 0, 0, 0]
    group.world[0] = np.eye(4)
    lines = inspector.character_panel(group, 0, 2)
    assert lines[0].startswith("jaw  (joint 2)") and lines[-4] == "morphs    face: 3 targets"
