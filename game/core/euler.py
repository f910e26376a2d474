"""Euler angles <-> quaternions, in degrees, **Blender's 'XYZ' order**.

``R = Rz(z) @ Ry(y) @ Rx(x)`` for column vectors: rotate about the parent's
X axis first, then its Y, then its Z (extrinsic X, Y, Z; the same as
intrinsic Z, Y', X'').  Quaternions are **w, x, y, z**.  Angles come out as
``(x, y, z)`` with ``x`` and ``z`` in (-180, 180] and ``y`` in [-90, 90].  At
the gimbal lock (``|y| = 90``, where only ``x - z`` (y = +90) or ``x + z``
(y = -90) is defined) ``z`` is reported as 0 and ``x`` carries the whole
angle; the rotation rebuilt from the three angles is still the original one.
"""
from __future__ import annotations

import numpy as np

from game.core import vqs

GIMBAL_COS = 1e-6      # |cos(y)| below this is the gimbal lock


def quat_from_euler_xyz(degrees) -> np.ndarray:
    """Unit quaternions (w, x, y, z) of Euler angles ``(..., 3)`` = (x, y, z)
    degrees in Blender's 'XYZ' order: ``q = qz * qy * qx`` (x applied first)."""
    half = np.radians(np.asarray(degrees, np.float64)) / 2
    c, s = np.cos(half), np.sin(half)
    zeros = np.zeros_like(c[..., 0])
    qx = np.stack([c[..., 0], s[..., 0], zeros, zeros], -1)
    qy = np.stack([c[..., 1], zeros, s[..., 1], zeros], -1)
    qz = np.stack([c[..., 2], zeros, zeros, s[..., 2]], -1)
    return vqs.quat_multiply(qz, vqs.quat_multiply(qy, qx))


def euler_xyz_from_quat(q) -> np.ndarray:
    """Euler angles (x, y, z) in degrees, Blender's 'XYZ' order, of unit
    quaternions ``(..., 4)`` (w, x, y, z); see the module docstring for the
    ranges and the gimbal lock (z = 0 there)."""
    r = vqs.quat_to_matrix3(vqs.quat_normalize(q))
    sin_y = np.clip(-r[..., 2, 0], -1.0, 1.0)
    cos_y = np.hypot(r[..., 0, 0], r[..., 1, 0])
    locked = cos_y < GIMBAL_COS
    x = np.where(locked, np.arctan2(-r[..., 1, 2], r[..., 1, 1]), np.arctan2(r[..., 2, 1], r[..., 2, 2]))
    y = np.arctan2(sin_y, cos_y)
    z = np.where(locked, 0.0, np.arctan2(r[..., 1, 0], r[..., 0, 0]))
    out = np.degrees(np.stack([x, y, z], -1))
    return np.where(out <= -180.0, out + 360.0, out) + 0.0      # (-180, 180], no -0.0
