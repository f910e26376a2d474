"""Camera maths: pure functions over a :class:`components.view.camera.Camera`.

Conventions (the same as ``components/view/camera.py``):

* world space has Y up; lengths are world units (the model's own: metres,
  centimetres, ...), angles are radians unless a name says degrees;
* ``yaw`` rotates about +Y: 0 looks along -Z, positive turns left (towards
  -X); ``pitch`` positive looks up and is kept within ``±PITCH_LIMIT``;
* matrices are 4x4 numpy float64 for column vectors (OpenGL): a point ``p``
  reaches clip space as ``proj @ view @ [p, 1]``; view space is right-handed
  with the camera at the origin looking along -Z, +Y up;
* window pixels have their origin at the bottom-left (OpenGL window
  coordinates), x to the right, y up;
* in every mode ``yaw`` / ``pitch`` are the view direction; in orbit and
  follow the eye is ``target - distance * forward`` (:func:`eye`).

Mode switches (:func:`set_mode`) never move the view: fly -> orbit keeps
the eye and the direction and puts the target on the view ray, at the depth
of the focus point (the point of the ray nearest to it), or at the framing
distance when the focus is unknown or behind the camera; R then centres the
focus exactly (:func:`reset`).  Orbit -> follow keeps everything and anchors
the offset to the followed point on the next step; back to fly keeps the eye.

Nothing here touches a window or OpenGL.
"""
from __future__ import annotations

import math
import re

import numpy as np

from components.view.camera import MODES, Camera

UP = np.array([0.0, 1.0, 0.0])
PITCH_LIMIT = math.radians(89.0)    # |pitch| never reaches 90°: forward stays off the up axis

DEFAULT_ASPECT = 16.0 / 9.0         # aspect frame_bounds assumes when not told
FRAME_YAW = 0.0                     # Camera.frame_yaw's default: from the +Z side, looking along -Z ...
FRAME_PITCH = math.radians(-20.0)   # ... and a little from above
FRAME_SIDE_YAW = math.radians(-30.0)  # start view: this far round from the model's front (3/4 view)
LOW_FRACTION = 0.25                 # facing from the leaves in the lowest quarter (feet, toes)
FRAME_MARGIN = 1.15                 # the bounding sphere fills at most 1/1.15 of the fov
MIN_SIZE = 1e-3                     # smallest box diagonal framed (a point, an empty clip)
MIN_RELATIVE_SIZE = 1e-6            # ... and at least this times the box centre's distance from 0
CROSSING_SECONDS = 1.5              # framed move_speed crosses the box diagonal in this time
NEAR_PER_SIZE = 1e-3                # near = size / 1000
FAR_PER_SIZE = 100.0                # far = size * 100 + distance
MIN_DISTANCE_PER_NEAR = 4.0         # orbit distance >= 4 near ...
MAX_DISTANCE_PER_FAR = 0.5          # ... and <= far / 2, so the target is always drawn


def forward(cam: Camera) -> np.ndarray:
    """Unit vector (world) the camera looks along, pitch included."""
    cy, sy = math.cos(cam.yaw), math.sin(cam.yaw)
    cp, sp = math.cos(cam.pitch), math.sin(cam.pitch)
    return np.array([-sy * cp, sp, -cy * cp])


def right(cam: Camera) -> np.ndarray:
    """Horizontal unit vector (world) to the camera's right (ignores pitch)."""
    return right_of_yaw(cam.yaw)


def right_of_yaw(yaw: float) -> np.ndarray:
    """Horizontal unit vector (world) to the right of a view at ``yaw`` radians."""
    return np.array([math.cos(yaw), 0.0, -math.sin(yaw)])


def up(cam: Camera | None = None) -> np.ndarray:
    """World up (0, 1, 0): the direction Q/E move along, whatever the camera's pose."""
    return UP.copy()


def clamp_pitch(pitch: float) -> float:
    """``pitch`` (radians) limited to ±PITCH_LIMIT (89°)."""
    return min(max(pitch, -PITCH_LIMIT), PITCH_LIMIT)


def view_up(cam: Camera) -> np.ndarray:
    """Unit vector (world) up on the screen: ``right x forward`` (tilts with pitch)."""
    return np.cross(right(cam), forward(cam))


def valid_point(point) -> np.ndarray | None:
    """``point`` as a float64 3-vector, or None when it is None, not a
    3-vector or not finite (what the viewer's focus / follow points allow)."""
    if point is None:
        return None
    try:
        p = np.array(point, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        return None
    return p if p.shape == (3,) and np.all(np.isfinite(p)) else None


def eye(cam: Camera) -> np.ndarray:
    """Where the camera is (world): ``position`` in fly mode, else
    ``target - distance * forward`` (orbit and follow)."""
    if cam.mode == "fly":
        return np.asarray(cam.position, dtype=np.float64)
    return np.asarray(cam.target, dtype=np.float64) - float(cam.distance) * forward(cam)


def sync_eye(cam: Camera) -> None:
    """Orbit / follow: set ``position`` to the eye (nothing in fly mode)."""
    if cam.mode != "fly":
        cam.position = eye(cam)


def distance_limits(cam: Camera) -> tuple[float, float]:
    """(lowest, highest) orbit distance: 4 x near .. far / 2 (world units)."""
    low = MIN_DISTANCE_PER_NEAR * float(cam.near)
    return low, max(MAX_DISTANCE_PER_FAR * float(cam.far), low)


def clamp_distance(cam: Camera, distance: float) -> float:
    """``distance`` within :func:`distance_limits` (the framing distance if not finite)."""
    low, high = distance_limits(cam)
    distance = float(distance) if math.isfinite(distance) else float(cam.home_distance)
    return min(max(distance, low), high)


def pan_scale(cam: Camera, viewport_height: float) -> float:
    """World units per pixel at the target's depth, for a viewport
    ``viewport_height`` pixels high (720 when not positive / finite)."""
    height = viewport_height if math.isfinite(viewport_height) and viewport_height > 0 else 720.0
    return 2.0 * float(cam.distance) * math.tan(math.radians(cam.fov_y_degrees) / 2.0) / height


def bounds_centre(cam: Camera) -> np.ndarray | None:
    """Centre of the framed bounds, or None before anything was framed."""
    if cam.bounds_low is None or cam.bounds_high is None:
        return None
    return valid_point((np.asarray(cam.bounds_low, float) + np.asarray(cam.bounds_high, float)) / 2.0)


def orbit_centre(cam: Camera) -> np.ndarray | None:
    """What orbit turns around: ``focus_point``, else the bounds' centre, else None."""
    focus = valid_point(cam.focus_point)
    return focus if focus is not None else bounds_centre(cam)


def enter_orbit(cam: Camera) -> None:
    """Orbit from the current fly view without moving it: the eye and the
    direction stay, the target goes on the view ray at the depth of the
    focus (:func:`orbit_centre`) if that is in front, else at the framing
    distance."""
    position = np.asarray(cam.position, dtype=np.float64)
    centre, f = orbit_centre(cam), forward(cam)
    depth = float(np.dot(centre - position, f)) if centre is not None else math.nan
    low, _ = distance_limits(cam)
    cam.distance = clamp_distance(cam, depth if depth > low else cam.home_distance)
    cam.target = position + cam.distance * f


def next_mode(mode: str) -> str:
    """The mode C switches to: fly -> orbit -> follow -> fly."""
    return MODES[(MODES.index(mode) + 1) % len(MODES)] if mode in MODES else MODES[0]


def set_mode(cam: Camera, mode: str) -> None:
    """Switch ``cam`` to ``mode`` (one of MODES) keeping the view (see the module docstring)."""
    if mode not in MODES:
        raise ValueError(f"camera mode must be one of {MODES}, got {mode!r}")
    if mode == cam.mode:
        return
    if mode == "fly":
        cam.position = eye(cam)
    elif cam.mode == "fly":
        enter_orbit(cam)
    cam.follow_offset = None          # follow anchors to the followed point on its next step
    cam.mode = mode
    sync_eye(cam)


def view_matrix(cam: Camera) -> np.ndarray:
    """World -> view 4x4: the eye (:func:`eye`, every mode) goes to the
    origin, forward to -Z, right to +X (a rigid transform, no scale)."""
    f, r = forward(cam), right(cam)
    u = np.cross(r, f)
    view = np.eye(4)
    view[0, :3], view[1, :3], view[2, :3] = r, u, -f
    view[:3, 3] = -view[:3, :3] @ eye(cam)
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

    The camera looks at the box centre from ``cam.frame_yaw`` (0: from the
    +Z side; the viewer sets :func:`start_yaw` of the model's facing) and
    20° above (pitch -20°), far enough back that the box's bounding sphere fits the
    vertical and horizontal fov for ``aspect`` (width / height; any aspect
    >= 1 gives the same distance) with a margin.  Also sets near / far and
    ``move_speed`` (box diagonal per CROSSING_SECONDS) from the size, stores
    the pose as the home pose and the box as ``bounds_low/high``.  ``low`` and
    ``high`` may come in either order per axis; a point box frames MIN_SIZE.
    In every mode the orbit state follows: ``target`` = the box centre,
    ``distance`` = ``home_distance`` = the framing distance (follow mode
    re-anchors its offset on its next step).
    """
    a, b = np.asarray(low, dtype=np.float64), np.asarray(high, dtype=np.float64)
    if a.shape != (3,) or b.shape != (3,) or not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise ValueError(f"frame_bounds needs two finite 3-vectors, got {low!r} and {high!r}")
    low, high = np.minimum(a, b), np.maximum(a, b)
    size = box_size(low, high)
    distance = frame_distance(size / 2.0, cam.fov_y_degrees, aspect)
    cam.yaw, cam.pitch = float(cam.frame_yaw), FRAME_PITCH
    cam.position = (low + high) / 2.0 - distance * forward(cam)
    cam.near, cam.far = size * NEAR_PER_SIZE, size * FAR_PER_SIZE + distance
    cam.move_speed = size / CROSSING_SECONDS
    cam.home_position, cam.home_yaw, cam.home_pitch = cam.position.copy(), cam.yaw, cam.pitch
    cam.bounds_low, cam.bounds_high = low, high
    cam.target, cam.distance, cam.home_distance = (low + high) / 2.0, distance, distance
    cam.follow_offset = None


def reset(cam: Camera) -> None:
    """R: put ``cam`` back at the start of its mode.

    Fly: the home pose (position, yaw, pitch).  Orbit: the home yaw / pitch
    at the framing distance (``home_distance``) around :func:`orbit_centre`
    (the current target when that is unknown).  Follow: the same around the
    followed point (zero offset; the orbit centre while it is unknown).
    """
    cam.yaw, cam.pitch = float(cam.home_yaw), clamp_pitch(float(cam.home_pitch))
    if cam.mode == "fly":
        cam.position = np.array(cam.home_position, dtype=np.float64)
        return
    followed = valid_point(cam.follow_point) if cam.mode == "follow" else None
    centre = followed if followed is not None else orbit_centre(cam)
    if centre is not None:
        cam.target = centre
    cam.distance = clamp_distance(cam, cam.home_distance)
    cam.follow_offset = np.zeros(3) if followed is not None else None
    sync_eye(cam)


# --- the start view: from the side the skeleton faces ----------------------------------------

_LEFT = re.compile(r"left|(^|[^a-z])l([^a-z]|$)", re.IGNORECASE)
_RIGHT = re.compile(r"right|(^|[^a-z])r([^a-z]|$)", re.IGNORECASE)
_PREFIX = re.compile(r"^([LR])[A-Z]")               # "LHipJoint", "RThumb"


def joint_side(name: str) -> int:
    """+1 for a left joint ("LeftHip", "LHipJoint", "thigh.L", "Bip01 L Foot"),
    -1 for a right one, 0 when the name says neither (or both)."""
    prefix = _PREFIX.match(name)
    left = bool(_LEFT.search(name)) or (prefix is not None and prefix.group(1) == "L")
    right = bool(_RIGHT.search(name)) or (prefix is not None and prefix.group(1) == "R")
    return int(left) - int(right)


def _horizontal(v) -> np.ndarray | None:
    """``v`` with y = 0, normalised; None when (nearly) vertical or not finite."""
    h = np.array([v[0], 0.0, v[2]], dtype=np.float64)
    length = float(np.linalg.norm(h))
    return h / length if np.isfinite(length) and length > 1e-9 else None


def _facing_from_sides(positions: np.ndarray, names) -> np.ndarray | None:
    """Forward = left x up, left = the mean left joint minus the mean right one."""
    sides = np.array([joint_side(n) for n in names])
    if not (sides > 0).any() or not (sides < 0).any():
        return None
    left = positions[sides > 0].mean(axis=0) - positions[sides < 0].mean(axis=0)
    left = _horizontal(left)
    return None if left is None else _horizontal(np.cross(left, UP))


def _facing_from_shape(positions: np.ndarray, parents) -> np.ndarray:
    """The horizontal axis the skeleton is thinnest along, pointing where its
    lowest leaves (toes, feet) point from their parents; +Z-ward when they
    do not tell."""
    flat = positions[:, [0, 2]] - positions[:, [0, 2]].mean(axis=0)
    _, vectors = np.linalg.eigh(flat.T @ flat)
    axis = np.array([vectors[0, 0], 0.0, vectors[1, 0]])   # the smallest spread
    parents = np.asarray(parents)
    leaves = np.setdiff1d(np.arange(len(positions)), parents[parents >= 0])
    height = positions[:, 1]
    low = height.min() + LOW_FRACTION * (np.ptp(height) if len(height) else 0.0)
    leaves = leaves[(parents[leaves] >= 0) & (height[leaves] <= low)]
    pointing = float(((positions[leaves] - positions[parents[leaves]]) @ axis).sum())
    if abs(pointing) <= 1e-9 * max(float(np.ptp(flat)), 1e-9):
        pointing = axis[2] if abs(axis[2]) > 1e-9 else axis[0]
    return axis if pointing > 0 else -axis


def skeleton_facing(positions, names, parents) -> np.ndarray:
    """The horizontal unit vector (world, y = 0) a skeleton faces, from its
    joints' world ``positions`` (J, 3) in one pose, ``names`` and ``parents``
    (-1 for roots).  From the left / right joints when the names tell them
    (:func:`joint_side`: forward = left x up), else from the shape
    (:func:`_facing_from_shape`); +Z without joints (or only non-finite ones)."""
    positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    finite = np.all(np.isfinite(positions), axis=1)
    if finite.sum() < 2:
        return np.array([0.0, 0.0, 1.0])
    if not finite.all():
        positions = np.where(finite[:, None], positions, positions[finite].mean(axis=0))
    facing = _facing_from_sides(positions, list(names))
    return facing if facing is not None else _facing_from_shape(positions, parents)


def start_yaw(facing) -> float:
    """The start view's yaw (radians, in (-pi, pi]): looking at a model that
    faces the horizontal direction ``facing`` from its front, turned
    FRAME_SIDE_YAW (30°) round it; FRAME_YAW's front (+Z) when ``facing``
    has no horizontal part."""
    front = _horizontal(np.asarray(facing, dtype=np.float64))
    yaw = math.atan2(front[0], front[2]) if front is not None else FRAME_YAW
    return math.remainder(yaw + FRAME_SIDE_YAW, 2.0 * math.pi)
