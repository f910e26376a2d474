"""Fly-camera maths: pure functions over a :class:`components.camera.Camera`.

Conventions (the same as ``components/camera.py``):

* world space has Y up; lengths are world units (the model's own: metres,
  centimetres, ...), angles are radians unless a name says degrees;
* ``yaw`` rotates about +Y: 0 looks along -Z, positive turns left (towards
  -X); ``pitch`` positive looks up and is kept within ``±PITCH_LIMIT``;
* matrices are 4x4 numpy float64 for column vectors (OpenGL): a point ``p``
  reaches clip space as ``proj @ view @ [p, 1]``; view space is right-handed
  with the camera at the origin looking along -Z, +Y up;
* window pixels have their origin at the bottom-left (OpenGL window
  coordinates), x to the right, y up.

Nothing here touches a window or OpenGL.
"""
from __future__ import annotations

import math

import numpy as np

from components.camera import Camera

UP = np.array([0.0, 1.0, 0.0])
PITCH_LIMIT = math.radians(89.0)    # |pitch| never reaches 90°: forward stays off the up axis

DEFAULT_ASPECT = 16.0 / 9.0         # aspect frame_bounds assumes when not told
FRAME_YAW = 0.0                     # frame from the +Z side, looking along -Z ...
FRAME_PITCH = math.radians(-15.0)   # ... and a little from above
FRAME_MARGIN = 1.15                 # the bounding sphere fills at most 1/1.15 of the fov
MIN_SIZE = 1e-3                     # smallest box diagonal framed (a point, an empty clip)
MIN_RELATIVE_SIZE = 1e-6            # ... and at least this times the box centre's distance from 0
CROSSING_SECONDS = 1.5              # framed move_speed crosses the box diagonal in this time
NEAR_PER_SIZE = 1e-3                # near = size / 1000
FAR_PER_SIZE = 100.0                # far = size * 100 + distance


def forward(cam: Camera) -> np.ndarray:
    """Unit vector (world) the camera looks along, pitch included."""
    cy, sy = math.cos(cam.yaw), math.sin(cam.yaw)
    cp, sp = math.cos(cam.pitch), math.sin(cam.pitch)
    return np.array([-sy * cp, sp, -cy * cp])


def right(cam: Camera) -> np.ndarray:
    """Horizontal unit vector (world) to the camera's right (ignores pitch)."""
    return np.array([math.cos(cam.yaw), 0.0, -math.sin(cam.yaw)])


def up(cam: Camera | None = None) -> np.ndarray:
    """World up (0, 1, 0): the direction Q/E move along, whatever the camera's pose."""
    return UP.copy()


def clamp_pitch(pitch: float) -> float:
    """``pitch`` (radians) limited to ±PITCH_LIMIT (89°)."""
    return min(max(pitch, -PITCH_LIMIT), PITCH_LIMIT)


def view_matrix(cam: Camera) -> np.ndarray:
    """World -> view 4x4: the camera position goes to the origin, forward to -Z,
    right to +X (a rigid transform, no scale)."""
    f, r = forward(cam), right(cam)
    u = np.cross(r, f)
    view = np.eye(4)
    view[0, :3], view[1, :3], view[2, :3] = r, u, -f
    view[:3, 3] = -view[:3, :3] @ np.asarray(cam.position, dtype=np.float64)
    return view


def safe_aspect(aspect: float) -> float:
    """``aspect`` (width / height), or 1.0 when it is <= 0 or not finite (a zero-size window)."""
    try:
        aspect = float(aspect)
    except (TypeError, ValueError):
        return 1.0
    return aspect if math.isfinite(aspect) and aspect > 0 else 1.0


def aspect_ratio(width: float, height: float) -> float:
    """``width / height`` of a window in pixels; 1.0 for a zero-size (minimised) window."""
    return safe_aspect(width / height) if height else 1.0


def projection_matrix(cam: Camera, aspect: float) -> np.ndarray:
    """View -> clip 4x4 perspective (as gluPerspective): vertical fov
    ``cam.fov_y_degrees``, ``aspect`` = width / height (see :func:`safe_aspect`),
    depth from ``cam.near`` (NDC -1) to ``cam.far`` (NDC +1)."""
    f = 1.0 / math.tan(math.radians(cam.fov_y_degrees) / 2.0)
    near, far = float(cam.near), float(cam.far)
    proj = np.zeros((4, 4))
    proj[0, 0] = f / safe_aspect(aspect)
    proj[1, 1] = f
    proj[2, 2] = (far + near) / (near - far)
    proj[2, 3] = 2.0 * far * near / (near - far)
    proj[3, 2] = -1.0
    return proj


def project(view_proj: np.ndarray, points, width: float, height: float) -> np.ndarray:
    """Window coordinates of world ``points`` ((3,) or (N, 3)) under ``proj @ view``.

    Returns ``[x_pixel, y_pixel, depth_ndc]`` ((3,), unpackable as a tuple, or
    (N, 3)): pixels from the bottom-left corner of a ``width`` x ``height``
    window, depth -1 at the near plane and +1 at the far one.  Only points in
    front of the camera have a projection; points on or behind its plane
    (clip w <= 0) give NaN.
    """
    points = np.asarray(points, dtype=np.float64)
    homogeneous = np.concatenate([points, np.ones(points.shape[:-1] + (1,))], axis=-1)
    clip = homogeneous @ np.asarray(view_proj, dtype=np.float64).T
    w = clip[..., 3:]
    with np.errstate(divide="ignore", invalid="ignore"):
        ndc = np.where(w > 0, clip[..., :3] / w, np.nan)
    size = np.array([width, height], dtype=np.float64)
    return np.concatenate([(ndc[..., :2] + 1.0) * 0.5 * size, ndc[..., 2:]], axis=-1)


def frame_distance(radius: float, fov_y_degrees: float, aspect: float) -> float:
    """Distance at which a sphere of ``radius`` fits both fovs with FRAME_MARGIN."""
    half_y = math.radians(fov_y_degrees) / 2.0
    half_x = math.atan(safe_aspect(aspect) * math.tan(half_y))
    return FRAME_MARGIN * radius / math.sin(min(half_x, half_y))


def box_size(low: np.ndarray, high: np.ndarray) -> float:
    """Diagonal of the box [low, high], at least MIN_SIZE (and MIN_RELATIVE_SIZE
    times the centre's distance from the origin, so float precision holds)."""
    centre = (low + high) / 2.0
    floor = max(MIN_SIZE, MIN_RELATIVE_SIZE * float(np.linalg.norm(centre)))
    return max(float(np.linalg.norm(high - low)), floor)


def frame_bounds(cam: Camera, low, high, aspect: float = DEFAULT_ASPECT) -> None:
    """Pose ``cam`` so the axis-aligned box [low, high] (world units) is fully in view.

    The camera looks at the box centre from the +Z side (yaw 0) and 15° above
    (pitch -15°), far enough back that the box's bounding sphere fits the
    vertical and horizontal fov for ``aspect`` (width / height; any aspect
    >= 1 gives the same distance) with a margin.  Also sets near / far and
    ``move_speed`` (box diagonal per CROSSING_SECONDS) from the size, stores
    the pose as the home pose and the box as ``bounds_low/high``.  ``low`` and
    ``high`` may come in either order per axis; a point box frames MIN_SIZE.
    """
    a, b = np.asarray(low, dtype=np.float64), np.asarray(high, dtype=np.float64)
    if a.shape != (3,) or b.shape != (3,) or not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise ValueError(f"frame_bounds needs two finite 3-vectors, got {low!r} and {high!r}")
    low, high = np.minimum(a, b), np.maximum(a, b)
    size = box_size(low, high)
    distance = frame_distance(size / 2.0, cam.fov_y_degrees, aspect)
    cam.yaw, cam.pitch = FRAME_YAW, FRAME_PITCH
    cam.position = (low + high) / 2.0 - distance * forward(cam)
    cam.near, cam.far = size * NEAR_PER_SIZE, size * FAR_PER_SIZE + distance
    cam.move_speed = size / CROSSING_SECONDS
    cam.home_position, cam.home_yaw, cam.home_pitch = cam.position.copy(), cam.yaw, cam.pitch
    cam.bounds_low, cam.bounds_high = low, high


def reset(cam: Camera) -> None:
    """Put ``cam`` back at its home pose (position, yaw, pitch)."""
    cam.position = np.array(cam.home_position, dtype=np.float64)
    cam.yaw, cam.pitch = float(cam.home_yaw), clamp_pitch(float(cam.home_pitch))
