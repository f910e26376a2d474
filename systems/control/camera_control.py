"""Camera control system: drive every camera from its entity's input.

Which keys and mouse buttons do what is the binding table's
(game/ui/bindings.py: ``camera.*``, ``fly.*``, ``orbit.*``; this module reads
its key constants from it); below, the controls are named by their action.

For each entity with both a ``Camera`` and an ``InputState``, first the
step's presses in order: ``camera.mode`` cycles the mode fly -> orbit ->
follow -> fly without moving the view (see game/ui/camera_math.py),
``camera.reset`` resets the current mode (:func:`game.ui.camera_math.reset`),
``camera.frame`` frames the stored bounds in every mode.  Then, by mode:

Fly (as it always was):

* held ``fly.forward`` / ``fly.left`` / ``fly.back`` / ``fly.right`` move
  forward / left / back / right relative to where the camera looks (forward
  includes pitch: a fly camera; strafing is along the horizontal ``right``),
  ``fly.up`` / ``fly.down`` up / down along world Y, at ``move_speed`` world
  units per second (times ``fast_factor`` while ``camera.fast`` is held);
  keys held together move along the normalised sum, so diagonals are no
  faster;
* ``camera.reset`` returns to the home pose, ``camera.frame`` re-frames the
  stored bounds (``bounds_low/high``; nothing when unset);
* while ``look_active`` (the ``camera.look`` drag), ``look_dx`` /
  ``look_dy`` (pixels, x right, y up) turn the view by
  ``look_radians_per_pixel``: mouse right turns right (yaw decreases), mouse
  up looks up (pitch increases, clamped to ±89°);
* the orbit drag, the pan drag and the wheel do nothing.

Orbit (the eye ``distance`` from ``target``, looking at it):

* the ``camera.orbit`` drag (``orbit_dx/dy``; the look drag too) turns the
  eye around the target by ``orbit_radians_per_pixel`` (0.008 rad, about
  785 px a turn) as if grabbing the model: drag right -> the model turns
  right (the eye goes left, yaw decreases), drag up -> the eye goes down
  (pitch increases, clamped to ±89°);
* held ``orbit.left`` / ``orbit.right`` move the eye left / right around the
  target, ``orbit.up`` / ``orbit.down`` up / down
  (``orbit_radians_per_second``, 1.5 rad/s), on the keys that move a fly
  camera;
* the wheel (``camera.zoom``: ``scroll_y`` notches, up = positive) zooms:
  distance times ``zoom_per_notch`` (0.85) per notch up; held
  ``orbit.zoom_in`` / ``orbit.zoom_out`` zoom in / out by
  e^(``zoom_per_second`` x seconds) (1.5/s); the distance stays within
  4 x near .. far / 2;
* the ``camera.pan`` drag (``pan_dx/dy``) moves the target (and the eye) in
  the view plane so the point at the target's depth stays under the cursor
  (world units per pixel from the fov, the distance and ``viewport_height``);
* ``camera.fast`` held multiplies the key rates by ``fast_factor``.

Follow: orbit, and every step the target moves with ``Camera.follow_point``
(set by the viewer; None / NaN: the target stays): it stays ``follow_offset``
away from the point (anchored at the first step with a point after entering
follow, ``camera.frame`` or a pan moves it).  The approach is exponential
with time constant ``follow_seconds`` (0.15 s; 0 = rigid), so a jump of the
point (a looping clip's root wrapping back, another joint selected) is a
quick glide instead of a cut, and steady motion lags by speed x 0.15 s.

The system only reads the input and never clears it: each call applies
whatever ``pressed`` and look deltas the InputState holds at that moment.
The frame loop must therefore call ``input.end_step()`` after the first
simulation step of a frame, so presses and mouse motion are applied once
even when a frame runs several fixed steps (held keys keep moving each step).
"""
from __future__ import annotations

import math

import esper
import numpy as np

from components.view.camera import Camera
from components.view.input_state import InputState
from game.ui import bindings, camera_math
from systems import stages

# the keys, from the binding table (game/ui/bindings.py)
MODE_KEY = bindings.key_for("camera.mode")
ORBIT_KEYS = bindings.key_map({     # key -> (yaw, pitch) weights: the eye moves left / right / up / down
    "orbit.left": (-1.0, 0.0), "orbit.right": (1.0, 0.0), "orbit.up": (0.0, -1.0), "orbit.down": (0.0, 1.0),
})
ZOOM_KEYS = bindings.key_map({"orbit.zoom_in": -1.0, "orbit.zoom_out": 1.0})   # key -> sign of log(distance) change
DEFAULT_VIEWPORT_HEIGHT = 720.0         # pixels, until set_viewport is called

MOVE_KEYS = bindings.key_map({      # key -> (forward, right, up) weights
    "fly.forward": (1.0, 0.0, 0.0), "fly.back": (-1.0, 0.0, 0.0),
    "fly.right": (0.0, 1.0, 0.0), "fly.left": (0.0, -1.0, 0.0),
    "fly.up": (0.0, 0.0, 1.0), "fly.down": (0.0, 0.0, -1.0),
})
FAST_KEY = bindings.key_for("camera.fast")
RESET_KEY = bindings.key_for("camera.reset")
FRAME_KEY = bindings.key_for("camera.frame")


def safe_dt(dt) -> float:
    """``dt`` in seconds, or 0 when it is negative, NaN, infinite or not a number."""
    try:
        dt = float(dt)
    except (TypeError, ValueError):
        return 0.0
    return dt if math.isfinite(dt) and dt > 0 else 0.0


def move_direction(cam: Camera, held) -> np.ndarray:
    """Unit world direction of the held movement keys (zeros when none or they cancel)."""
    weights = np.zeros(3)
    for key in held:
        weights += MOVE_KEYS.get(key, (0.0, 0.0, 0.0))
    direction = weights @ np.array([camera_math.forward(cam), camera_math.right(cam), camera_math.up()])
    length = float(np.linalg.norm(direction))
    return direction / length if length > 1e-12 else np.zeros(3)


def move(cam: Camera, held, dt: float) -> None:
    """Fly ``cam`` for ``dt`` seconds along the held keys' direction."""
    speed = cam.move_speed * (cam.fast_factor if FAST_KEY in held else 1.0)
    step = move_direction(cam, held) * (speed * dt)
    if dt > 0 and np.all(np.isfinite(step)) and np.any(step):
        cam.position = np.asarray(cam.position, dtype=np.float64) + step


def _turn(cam: Camera, dx: float, dy: float, rate: float) -> None:
    """Yaw and pitch ``cam`` by (dx, dy) pixels at ``rate`` radians per pixel
    (x right, y up; pitch clamped; non-finite motion ignored)."""
    if not (math.isfinite(dx) and math.isfinite(dy)):
        return
    cam.yaw = math.remainder(cam.yaw - dx * rate, 2.0 * math.pi)
    cam.pitch = camera_math.clamp_pitch(cam.pitch + dy * rate)


def look(cam: Camera, dx: float, dy: float) -> None:
    """Turn ``cam`` by a mouse motion of (dx, dy) pixels (x right, y up)."""
    _turn(cam, dx, dy, cam.look_radians_per_pixel)


def apply_presses(cam: Camera, pressed, aspect: float) -> None:
    """Act on ``camera.mode`` (next mode), ``camera.reset`` (reset the mode)
    and ``camera.frame`` (frame the stored bounds) in press order."""
    for key in pressed:
        if key == MODE_KEY:
            camera_math.set_mode(cam, camera_math.next_mode(cam.mode))
        elif key == RESET_KEY:
            camera_math.reset(cam)
        elif key == FRAME_KEY and cam.bounds_low is not None and cam.bounds_high is not None:
            camera_math.frame_bounds(cam, cam.bounds_low, cam.bounds_high, aspect)


def orbit(cam: Camera, dx: float, dy: float) -> None:
    """Turn the eye around the target by a drag of (dx, dy) pixels (x right, y up)."""
    _turn(cam, dx, dy, cam.orbit_radians_per_pixel)


def orbit_keys(cam: Camera, held, dt: float) -> None:
    """Held ``orbit.*`` keys: move the eye around the target for ``dt`` seconds."""
    yaw = sum(ORBIT_KEYS.get(key, (0.0, 0.0))[0] for key in held)
    pitch = sum(ORBIT_KEYS.get(key, (0.0, 0.0))[1] for key in held)
    if dt <= 0 or not (yaw or pitch):
        return
    angle = cam.orbit_radians_per_second * (cam.fast_factor if FAST_KEY in held else 1.0) * dt
    cam.yaw = math.remainder(cam.yaw + yaw * angle, 2.0 * math.pi)
    cam.pitch = camera_math.clamp_pitch(cam.pitch + pitch * angle)


def zoom(cam: Camera, notches: float, held, dt: float) -> None:
    """Wheel ``notches`` (up positive: closer) and held ``orbit.zoom_in`` /
    ``orbit.zoom_out`` for ``dt`` seconds."""
    log_change = 0.0
    if math.isfinite(notches) and notches:
        log_change += notches * math.log(cam.zoom_per_notch)
    keys = sum(ZOOM_KEYS.get(key, 0.0) for key in held)
    if dt > 0 and keys:
        log_change += keys * cam.zoom_per_second * (cam.fast_factor if FAST_KEY in held else 1.0) * dt
    if log_change:           # past e^±100 the clamp decides anyway (and exp would overflow)
        cam.distance = camera_math.clamp_distance(cam, cam.distance * math.exp(min(max(log_change, -100.0), 100.0)))


def pan(cam: Camera, dx: float, dy: float, viewport_height: float) -> None:
    """Move the target by a drag of (dx, dy) pixels: the scene follows the cursor."""
    if not (math.isfinite(dx) and math.isfinite(dy)) or not (dx or dy):
        return
    scale = camera_math.pan_scale(cam, viewport_height)
    shift = -(dx * camera_math.right(cam) + dy * camera_math.view_up(cam)) * scale
    cam.target = np.asarray(cam.target, dtype=np.float64) + shift
    if cam.follow_offset is not None:
        cam.follow_offset = np.asarray(cam.follow_offset, dtype=np.float64) + shift


def follow(cam: Camera, dt: float) -> None:
    """Move the target towards ``follow_point + follow_offset`` for ``dt`` seconds."""
    point = camera_math.valid_point(cam.follow_point)
    if point is None:
        return
    target = np.asarray(cam.target, dtype=np.float64)
    if cam.follow_offset is None:
        cam.follow_offset = target - point
        return
    goal = point + np.asarray(cam.follow_offset, dtype=np.float64)
    tau = float(cam.follow_seconds)
    if not (math.isfinite(tau) and tau > 0):
        cam.target = goal
    elif dt > 0:
        cam.target = target + (goal - target) * -math.expm1(-dt / tau)


def steer_orbit(cam: Camera, state: InputState, dt: float, viewport_height: float) -> None:
    """One step of an orbit or follow camera (see the module docstring)."""
    # the deltas only grow during drags: apply them even when the button was
    # released before this step (a quick flick)
    orbit(cam, float(state.orbit_dx) + float(state.look_dx), float(state.orbit_dy) + float(state.look_dy))
    orbit_keys(cam, state.held, dt)
    zoom(cam, float(state.scroll_y), state.held, dt)
    pan(cam, float(state.pan_dx), float(state.pan_dy), viewport_height)
    if cam.mode == "follow":
        follow(cam, dt)
    camera_math.sync_eye(cam)


class CameraControlSystem(esper.Processor):
    """Cameras from their InputState (see the module docstring).

    ``aspect`` (width / height) is what ``camera.frame`` frames for; the
    window may update it on resize (the default, 16:9, frames the same as
    any aspect >= 1).  ``viewport_height`` (pixels, the unit of the drag
    deltas) scales the ``camera.pan`` drag.  :meth:`set_viewport` sets both.
    """

    STAGE = stages.CONTROL

    def __init__(self, aspect: float = camera_math.DEFAULT_ASPECT,
                 viewport_height: float = DEFAULT_VIEWPORT_HEIGHT):
        self.aspect = aspect
        self.viewport_height = viewport_height

    def set_viewport(self, width: float, height: float) -> None:
        """The window is ``width`` x ``height`` pixels (the drag deltas' pixels)."""
        self.aspect = camera_math.aspect_ratio(width, height)
        self.viewport_height = float(height) if height and height > 0 else DEFAULT_VIEWPORT_HEIGHT

    def process(self, dt: float) -> None:
        """Apply presses, then (fly) mouse look and ``dt`` seconds of movement,
        or (orbit, follow) drags, keys, zoom, pan and following."""
        dt = safe_dt(dt)
        for _entity, (cam, state) in esper.get_components(Camera, InputState):
            apply_presses(cam, state.pressed, self.aspect)
            if cam.mode != "fly":
                steer_orbit(cam, state, dt, self.viewport_height)
                continue
            if state.look_active:
                look(cam, float(state.look_dx), float(state.look_dy))
            move(cam, state.held, dt)
