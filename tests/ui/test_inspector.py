"""Inspector panel data: visible-joint navigation, the joint's local and
world VQS and keys, and the panel text.  (The Euler angles are tested in
tests/core/test_euler.py, the visible tree in tests/core/test_topology.py.)"""
import os

import numpy as np
import pytest

from game.anim import posing
from game.anim.clip_library import ClipLibrary
from game.anim.pose_store import CharacterGroup
from game.core import vqs
from game.core.euler import quat_from_euler_xyz
from game.ui import inspector
from game.ui.inspector import navigate, navigate_selected

import builders
from builders import axis_angle

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BVH = os.path.join(ROOT, "assets", "models", "01_01.bvh")


# --- navigation among visible joints
#
#   0 root ─┬─ 1 a ─┬─ [2 hidden helper] ── 3 b
#           │       └─ 4 c
#           └─ 5 d ──── 6 e
#   7 root2
PARENTS = [-1, 0, 1, 2, 1, 0, 5, -1]


@pytest.fixture
def tree_skeleton():
    skel = builders.skeleton(PARENTS, np.zeros((8, 3)), names=list("rahbcdeR"))
    skel.hidden[2] = True
    return skel


@pytest.mark.parametrize("joint, direction, expected", [
    (0, "parent", 0), (7, "parent", 7),                    # roots stay
    (3, "parent", 1), (4, "parent", 1), (6, "parent", 5),  # 3 skips the hidden helper
    (1, "child", 3), (0, "child", 1), (5, "child", 6),     # 1 -> 3 through the helper
    (3, "child", 3), (4, "child", 4), (7, "child", 7),     # leaves stay
    (3, "next", 4), (4, "next", 3), (3, "previous", 4),    # siblings wrap
    (1, "next", 5), (5, "next", 1), (1, "previous", 5),
    (0, "next", 7), (7, "next", 0),                        # roots are siblings
    (6, "next", 6), (6, "previous", 6),                    # an only child stays
    (2, "parent", 1), (2, "next", 4),                      # a hidden joint acts as its visible joint 3
])
def test_navigate(tree_skeleton, joint, direction, expected):
    assert navigate(tree_skeleton, joint, direction) == expected


def test_navigate_selected_works_on_visible_indices(tree_skeleton):
    tree = inspector.visible_tree(tree_skeleton)
    assert list(tree.visible) == [0, 1, 3, 4, 5, 6, 7]
    assert navigate_selected(tree_skeleton, 1, "child", tree) == 2          # joint 1 -> joint 3
    assert navigate_selected(tree_skeleton, 2, "parent", tree) == 1
    assert navigate_selected(tree_skeleton, 8, "next", tree) == 4           # 8 % 7 = 1: joint 1 -> 5
    assert navigate_selected(tree_skeleton, -1, "parent", tree) == 6        # joint 7, a root: stays


def test_navigate_edge_cases(tree_skeleton):
    with pytest.raises(ValueError, match="up"):
        navigate(tree_skeleton, 0, "up")
    hidden = builders.skeleton([-1], [[0, 0, 0]])
    hidden.hidden[0] = True
    assert navigate(hidden, 0, "child") == -1 and navigate_selected(hidden, 3, "next") == 0
    # a hidden leaf helper with nothing below: its visible ancestor
    skel = builders.skeleton([-1, 0], np.zeros((2, 3)))
    skel.hidden[1] = True
    assert inspector.visible_tree(skel).visible_joint(1) == 0


# --- the inspection of a real joint

def posed(model, clip, seconds):
    """One character at ``seconds``, sampled and propagated (as the systems do)."""
    group = CharacterGroup(model, ClipLibrary.for_model(model))
    group.add(clip, seconds, playing=False, loop=False)
    posing.pose(group)
    return group


def chained_world(model, group, joint):
    """World VQS of ``joint`` by composing locals up the parents in numpy."""
    skeleton = model.skeleton
    chain = [joint]
    while skeleton.parents[chain[-1]] >= 0:
        chain.append(int(skeleton.parents[chain[-1]]))
    root = chain[-1]
    t, q, s, _ = vqs.from_matrix(group.placement[0] @ skeleton.root_base[root])
    for j in reversed(chain):
        t, q, s = vqs.compose((t, q, s), (group.local_t[0, j], group.local_q[0, j], group.local_s[0, j]))
    return t, q, s


@pytest.fixture(scope="module")
def mocap():
    from game.io.load import load_model
    return load_model(BVH)


def test_inspection_of_a_bvh_joint(mocap):
    group = posed(mocap, 0, 1.0)
    names = mocap.skeleton.names
    joint = names.index("LeftForeArm")
    info = inspector.inspect_character(group, 0, joint)
    assert (info.name, info.parent, info.children) == ("LeftForeArm", "LeftArm", ["LeftHand"])
    clip = mocap.clips[0]
    assert info.clip_name == "Motion"
    assert info.keys == {k: clip.tracks(k).track(joint).count for k in ("translation", "rotation", "scale")}
    assert info.keys["rotation"] == 2752
    size = float(np.ptp(group.world[0, :, :3, 3], axis=0).max())
    tol = dict(rtol=1e-5, atol=1e-4 * size)
    assert np.allclose(info.world_t, group.world[0, joint, :3, 3], **tol)
    t, q, s = chained_world(mocap, group, joint)
    assert np.allclose(info.world_t, t, **tol)
    assert min(np.abs(info.world_q - q).max(), np.abs(info.world_q + q).max()) < 1e-4
    assert info.world_s == pytest.approx(float(s), rel=1e-5) and not info.world_nonuniform
    assert np.allclose(info.local_t, group.local_t[0, joint], **tol)
    assert np.allclose(np.abs(info.local_q @ group.local_q[0, joint]), 1.0, atol=1e-6)
    assert np.allclose(vqs.quat_to_matrix3(quat_from_euler_xyz(info.local_euler)),
                       vqs.quat_to_matrix3(info.local_q), atol=1e-6)


def test_inspection_of_the_root_and_a_leaf(mocap):
    group = posed(mocap, 0, 2.5)
    names = mocap.skeleton.names
    root = inspector.inspect_character(group, 0, names.index("Hips"))
    assert root.parent is None and root.children == ["LHipJoint", "RHipJoint", "LowerBack"]
    leaf = inspector.inspect_character(group, 0, names.index("EndSite_Head"))
    assert leaf.parent == "Head" and leaf.children == [] and sum(leaf.keys.values()) == 0


def test_rest_pose_has_no_keys(mocap):
    group = posed(mocap, len(mocap.clips), 0.0)
    info = inspector.inspect_character(group, 0, 0)
    assert info.clip_name is None and info.keys == {"translation": 0, "rotation": 0, "scale": 0}
    assert "keys      rest pose" in info.panel_lines()


def test_panel_lines_are_fixed_width_columns(mocap):
    group = posed(mocap, 0, 1.0)
    joint = mocap.skeleton.names.index("LeftForeArm")
    info = inspector.inspect_character(group, 0, joint)
    lines = info.panel_lines()
    assert lines[0] == f"LeftForeArm  (joint {joint})"
    assert lines[1] == "parent    LeftArm" and lines[2] == "children  LeftHand"
    assert lines[3] == "keys      Motion: T 1  R 2752  S 1"
    local_t, world_t = lines[4], lines[8]
    assert local_t.startswith("local t      ") and world_t.startswith("world t      ")
    assert [float(v) for v in world_t.split()[2:]] == pytest.approx(info.world_t, abs=6e-5)
    assert [float(v) for v in lines[10].split()[2:]] == pytest.approx(info.world_euler, abs=6e-3)
    # columns line up: every number ends at the same character in every t / q / euler line
    for a, b in ((4, 8), (5, 9), (6, 10), (7, 11)):
        assert len(lines[a]) == len(lines[b]) or lines[b].endswith(")")
    assert len(lines[4]) == 13 + 30 and len(lines[5]) == 13 + 32 and len(lines[6]) == 13 + 24
    assert "-0.0000" not in "\n".join(lines) and "-0.00 " not in "\n".join(lines)


def test_long_names_are_cut():
    skel = builders.skeleton([-1, 0], np.zeros((2, 3)), names=["r" * 80, "child"])
    model = builders.model(skel)
    info = inspector.inspect(model, 1, (np.zeros(3), [1.0, 0, 0, 0], 1.0), np.eye(4), 0)
    assert info.clip_name is None
    assert all(len(line) <= inspector.LINE_WIDTH for line in info.panel_lines()[:4])
    assert info.panel_lines()[1].endswith("...")


def test_world_decomposition_with_scale_and_non_uniform_warning():
    skel = builders.skeleton([-1], [[0, 0, 0]])
    model = builders.model(skel)
    q = axis_angle((0, 1, 0), 30)
    world = vqs.to_matrix((np.array([1.0, 2, 3]), q, 2.0))
    info = inspector.inspect(model, 0, (np.zeros(3), q, 1.0), world, 0)
    assert np.allclose(info.world_t, [1, 2, 3]) and info.world_s == pytest.approx(2.0)
    assert np.allclose(info.world_euler, [0, 30, 0], atol=1e-9) and not info.world_nonuniform
    squashed = world @ np.diag([1.0, 1.0, 0.5, 1.0])
    info = inspector.inspect(model, 0, (np.zeros(3), q, 1.0), squashed, 0)
    assert info.world_nonuniform and info.panel_lines()[-1].endswith("(non-uniform: nearest)")


# --- FBX pivot helpers (hidden joints) through the real loader

@pytest.fixture(scope="module")
def pivots(tmp_path_factory):
    from game.io.load import load_model

    import fbx_fixture
    path = tmp_path_factory.mktemp("fbx") / "pivots.fbx"
    fbx_fixture.write_pivot_fbx(str(path))
    return load_model(str(path))


def test_hidden_helpers_are_folded_into_the_visible_joint(pivots):
    skeleton = pivots.skeleton
    names = skeleton.names
    arm, hand = names.index("Arm"), names.index("Hand")
    assert skeleton.hidden[:hand].any()
    group = posed(pivots, 0, 1.3)
    info = inspector.inspect_character(group, 0, hand)
    assert info.parent == "Arm" and info.children == ["Tip"]
    assert navigate(skeleton, hand, "parent") == arm and navigate(skeleton, arm, "child") == hand
    relative = np.linalg.inv(group.world[0, arm]) @ group.world[0, hand]
    local = vqs.to_matrix((info.local_t, info.local_q, info.local_s))
    assert np.allclose(local, relative, atol=1e-6)
    helpers = [j for j in range(arm + 1, hand) if skeleton.hidden[j]]
    expected = {k: sum(t.count for j in helpers + [hand] if (t := pivots.clips[0].tracks(k).track(j)))
                for k in ("translation", "rotation", "scale")}
    assert info.keys == expected and info.keys["rotation"] == 3


def test_float32_poses_as_in_the_viewer(mocap):
    library = ClipLibrary.for_model(mocap)
    joint = mocap.skeleton.names.index("LeftForeArm")
    exact = inspector.inspect_character(posed(mocap, 0, 1.0), 0, joint)
    group = CharacterGroup(mocap, library, np.float32)
    group.add(0, 1.0, playing=False, loop=False)
    posing.pose(group)
    info = inspector.inspect_character(group, 0, joint)
    assert info.world_t.dtype == np.float64 and info.local_q.dtype == np.float64
    assert np.allclose(info.world_t, exact.world_t, rtol=1e-5, atol=1e-4 * 40)
    assert np.allclose(np.abs(info.world_q @ exact.world_q), 1.0, atol=1e-5)
    assert np.allclose(info.local_euler, exact.local_euler, atol=1e-2)
    assert len(info.panel_lines()) == len(exact.panel_lines())
