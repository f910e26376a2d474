"""Euler angles <-> quaternions in Blender's 'XYZ' order (game/core/euler.py):
the order, round trips, the gimbal lock and the ranges."""
import numpy as np
import pytest

from game.core import vqs
from game.core.euler import GIMBAL_COS, euler_xyz_from_quat, quat_from_euler_xyz

from builders import axis_angle


def rx(a):
    c, s = np.cos(np.radians(a)), np.sin(np.radians(a))
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def ry(a):
    c, s = np.cos(np.radians(a)), np.sin(np.radians(a))
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rz(a):
    c, s = np.cos(np.radians(a)), np.sin(np.radians(a))
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def blender_xyz(x, y, z):
    """Blender 'XYZ': X applied first, then Y, then Z (parent axes)."""
    return rz(z) @ ry(y) @ rx(x)


# --- Euler angles

def test_euler_order_is_x_first_then_y_then_z():
    for angles in [(30, 0, 0), (0, 40, 0), (0, 0, 50), (30, 40, 50), (-120, 10, 170)]:
        q = quat_from_euler_xyz(angles)
        assert np.allclose(vqs.quat_to_matrix3(q), blender_xyz(*angles), atol=1e-12)
    assert np.allclose(quat_from_euler_xyz((90, 0, 0)), axis_angle((1, 0, 0), 90), atol=1e-15)


def test_euler_round_trip():
    rng = np.random.default_rng(3)
    angles = np.column_stack([rng.uniform(-179.9, 179.9, 500), rng.uniform(-89.9, 89.9, 500),
                              rng.uniform(-179.9, 179.9, 500)])
    back = euler_xyz_from_quat(quat_from_euler_xyz(angles))
    assert np.allclose(back, angles, atol=1e-9)
    assert np.allclose(euler_xyz_from_quat(-quat_from_euler_xyz(angles)), angles, atol=1e-9)   # q and -q


def test_euler_of_a_matrix_built_rotation():
    q = vqs.quat_from_matrix3(blender_xyz(12.5, -33.0, 140.0))
    assert np.allclose(euler_xyz_from_quat(q), [12.5, -33.0, 140.0], atol=1e-9)


@pytest.mark.parametrize("pitch", [90.0, -90.0])
@pytest.mark.parametrize("x, z", [(0, 0), (30, 0), (0, 30), (25, -70), (170, 120)])
def test_gimbal_lock_reports_z_zero_and_rebuilds_the_same_rotation(pitch, x, z):
    original = blender_xyz(x, pitch, z)
    angles = euler_xyz_from_quat(vqs.quat_from_matrix3(original))
    assert angles[1] == pytest.approx(pitch, abs=1e-6) and angles[2] == 0.0
    assert np.allclose(blender_xyz(*angles), original, atol=1e-9)
    combined = x - z if pitch > 0 else x + z               # the only angle defined there
    assert np.isclose(np.cos(np.radians(angles[0] - combined)), 1.0)


def test_near_gimbal_lock_is_still_accurate():
    for pitch in (89.999, -89.9999):
        original = blender_xyz(40, pitch, -25)
        angles = euler_xyz_from_quat(vqs.quat_from_matrix3(original))
        assert np.allclose(blender_xyz(*angles), original, atol=1e-7)


def test_euler_ranges_and_no_negative_zero():
    assert list(euler_xyz_from_quat(quat_from_euler_xyz((180, 0, -180)))) == pytest.approx([180, 0, 180])
    identity = euler_xyz_from_quat([1.0, 0, 0, 0])
    assert [str(v) for v in identity] == ["0.0", "0.0", "0.0"]


def test_the_gimbal_threshold_is_tiny():
    assert 0 < GIMBAL_COS <= 1e-6
