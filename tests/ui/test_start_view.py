"""The start view (issue 12 item 10; game/ui/camera_math.py ``skeleton_facing``
and ``start_yaw``, used by the viewer's framing): every shipped model is
framed from a little above, from the side its skeleton faces and not edge-on,
so the skeleton on screen is never a thin line.  The shipped FBX used to
open as a line seen from floor level (its projected box was 0.002 as high
as wide); Boxing_Toes.bvh was seen from behind."""
import math
import os

import numpy as np
import pytest

from game.ui import camera_math as cm

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ASSETS = os.path.join(ROOT, "assets", "models")
SHIPPED = sorted(name for name in os.listdir(ASSETS) if name.lower().endswith((".bvh", ".fbx")))
MAX_ANGLE = 60.0           # degrees between the view (towards the eye) and the facing
MIN_ASPECT = 0.1           # the projected skeleton's box: short side / long side, at every time
W, H = 1600, 900


def _horizontal(v):
    v = np.array([v[0], 0.0, v[2]], float)
    return v / np.linalg.norm(v)


# --- facing from a pose -----------------------------------------------------------------------

@pytest.mark.parametrize("name, side", [
    ("LeftHip", 1), ("RightHip", -1), ("LHipJoint", 1), ("RThumb", -1), ("thigh.L", 1),
    ("upperarm_r", -1), ("Bip01 L Foot", 1), ("mixamorig:RightArm", -1), ("Hips", 0),
    ("LowerBack", 0), ("Bone.013_end", 0), ("Head", 0)])
def test_joint_side_from_names(name, side):
    assert cm.joint_side(name) == side


def _figure(forward):
    """A stick figure facing horizontal ``forward``: hips, two legs with toes
    pointing forward, a head; names optional."""
    f = _horizontal(forward)
    left = np.cross(cm.UP, f)                               # up x forward = left
    positions = np.array([[0, 1.0, 0], left * 0.15 + [0, 0.95, 0], left * 0.15 + [0, 0.05, 0],
                          left * 0.15 + f * 0.15 + [0, 0.0, 0], -left * 0.15 + [0, 0.95, 0],
                          -left * 0.15 + [0, 0.05, 0], -left * 0.15 + f * 0.15, [0, 1.7, 0]])
    parents = [-1, 0, 1, 2, 0, 4, 5, 0]
    names = ["Hips", "LeftHip", "LeftAnkle", "LeftToe", "RightHip", "RightAnkle", "RightToe", "Head"]
    return positions, parents, names


@pytest.mark.parametrize("yaw_degrees", [0, 90, 180, -135, 33])
def test_the_facing_of_a_figure_with_and_without_side_names(yaw_degrees):
    forward = [math.sin(math.radians(yaw_degrees)), 0.0, math.cos(math.radians(yaw_degrees))]
    positions, parents, names = _figure(forward)
    by_names = cm.skeleton_facing(positions, names, parents)
    by_shape = cm.skeleton_facing(positions, [f"j{k}" for k in range(len(names))], parents)
    assert by_names == pytest.approx(_horizontal(forward), abs=1e-9)
    assert by_shape == pytest.approx(_horizontal(forward), abs=1e-9)     # from where the toes point


def test_the_facing_without_joints_is_plus_z():
    assert list(cm.skeleton_facing(np.zeros((0, 3)), [], [])) == [0.0, 0.0, 1.0]
    assert list(cm.skeleton_facing(np.full((3, 3), np.nan), ["a", "b", "c"], [-1, 0, 1])) == [0, 0, 1]


def test_start_yaw_looks_at_the_front_from_a_little_round():
    for facing in ([0, 0, 1], [1, 0, 0], [0, 0, -1], [-0.6, 0, 0.8]):
        cam = cm.Camera()
        cam.yaw, cam.pitch = cm.start_yaw(facing), 0.0
        towards_eye = -cm.forward(cam)
        assert math.degrees(math.acos(towards_eye @ _horizontal(facing))) == \
            pytest.approx(abs(math.degrees(cm.FRAME_SIDE_YAW)))
    assert cm.start_yaw([0, 1, 0]) == pytest.approx(cm.FRAME_YAW + cm.FRAME_SIDE_YAW)   # no horizontal part


def test_frame_bounds_and_f_use_the_cameras_frame_yaw():
    cam = cm.Camera()
    cam.frame_yaw = 2.0
    cm.frame_bounds(cam, [-1, 0, -1], [1, 2, 1])
    assert cam.yaw == pytest.approx(2.0) and cam.home_yaw == pytest.approx(2.0)


# --- every shipped model ----------------------------------------------------------------------

def _expected_facing(model, positions):
    """What the model faces, found another way than the viewer does: the way
    its toes point (their end sites from the toe joints), else (a rig
    without toes, the shipped tentacle-like FBX) the normal of the plane
    its joints move in, either sign (None for the sign)."""
    names = model.skeleton.names
    toes = [j for j, n in enumerate(names) if "toe" in n.lower() and n.startswith("EndSite")]
    if toes:
        d = sum(positions[0, j] - positions[0, model.skeleton.parents[j]] for j in toes)
        return _horizontal(d), True
    flat = positions.reshape(-1, 3) - positions.reshape(-1, 3).mean(axis=0)
    normal = np.linalg.svd(flat, full_matrices=False)[2][-1]
    return _horizontal(normal), False


@pytest.fixture(params=SHIPPED)
def shipped(request):
    from game.analysis.framing import sample_positions
    from game.app.viewer import Viewer
    viewer = Viewer(os.path.join(ASSETS, request.param), synchronous=True)
    visible = viewer.model.skeleton.visible_indices()
    positions = sample_positions(viewer.model, viewer.library, viewer.playback().clip, 16)
    yield viewer, positions, visible
    viewer.close()


def test_the_shipped_models_are_there():
    assert {"Boxing_Toes.bvh", "01_01.bvh", "animation_with_skeleton.fbx"} <= set(SHIPPED)


def test_the_start_view_is_from_a_little_above_the_centre(shipped):
    viewer, _, _ = shipped
    cam = viewer.camera
    centre = (cam.bounds_low + cam.bounds_high) / 2
    assert cm.eye(cam)[1] > centre[1]
    assert -35.0 < math.degrees(cam.pitch) < -5.0


def test_the_start_view_is_from_the_side_the_skeleton_faces(shipped):
    viewer, positions, _ = shipped
    facing, signed = _expected_facing(viewer.model, positions)
    towards_eye = -cm.forward(viewer.camera)
    cosine = towards_eye @ facing if signed else abs(towards_eye @ facing)
    assert math.degrees(math.acos(min(cosine, 1.0))) < MAX_ANGLE


def test_the_skeleton_on_screen_is_never_a_thin_line(shipped):
    viewer, positions, visible = shipped
    cam = viewer.camera
    view_proj = cm.projection_matrix(cam, W / H) @ cm.view_matrix(cam)
    for pose in positions[:, visible]:
        pixels = cm.project(view_proj, pose, W, H)
        width, height = np.ptp(pixels[:, 0]), np.ptp(pixels[:, 1])
        assert min(width, height) / max(width, height) > MIN_ASPECT
        assert np.all((pixels[:, :2] >= 0) & (pixels[:, :2] <= [W, H]))     # and all of it in view


def test_f_frames_from_the_start_view_again(shipped):
    from game.ui import bindings
    viewer, _, _ = shipped
    start = (viewer.camera.yaw, viewer.camera.pitch, *viewer.camera.position)
    viewer.camera.yaw += 1.0
    viewer.camera.position = viewer.camera.position + 5.0
    viewer.input.press(bindings.key_for("camera.frame"))
    viewer.step_once(0.0)
    assert (viewer.camera.yaw, viewer.camera.pitch, *viewer.camera.position) == pytest.approx(start)
