"""Camera control system: fly every camera from its entity's input.

For each entity with both a ``Camera`` and an ``InputState``:

* held W / A / S / D move forward / left / back / right relative to where the
  camera looks (forward includes pitch: a fly camera; strafing is along the
  horizontal ``right``), Q / E up / down along world Y, at ``move_speed``
  world units per second (times ``fast_factor`` while SHIFT is held); keys
  held together move along the normalised sum, so diagonals are no faster;
* "R" in ``pressed`` returns to the home pose, "F" re-frames the stored
  bounds (``bounds_low/high``; nothing when unset);
* while ``look_active``, ``look_dx`` / ``look_dy`` (pixels, x right, y up)
  turn the view by ``look_radians_per_pixel``: mouse right turns right
  (yaw decreases), mouse up looks up (pitch increases, clamped to ±89°).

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

from components.camera import Camera
from components.input_state import InputState
from game import camera_math

PRIORITY = 30   # esper runs higher priorities first: camera, then animation (20), hierarchy (10)

MOVE_KEYS = {          # key -> (forward, right, up) weights
    "W": (1.0, 0.0, 0.0), "S": (-1.0, 0.0, 0.0),
    "D": (0.0, 1.0, 0.0), "A": (0.0, -1.0, 0.0),
    "Q": (0.0, 0.0, 1.0), "E": (0.0, 0.0, -1.0),
}
FAST_KEY = "SHIFT"
RESET_KEY = "R"
FRAME_KEY = "F"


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


def look(cam: Camera, dx: float, dy: float) -> None:
    """Turn ``cam`` by a mouse motion of (dx, dy) pixels (x right, y up)."""
    if not (math.isfinite(dx) and math.isfinite(dy)):
        return
    rate = cam.look_radians_per_pixel
    cam.yaw = math.remainder(cam.yaw - dx * rate, 2.0 * math.pi)
    cam.pitch = camera_math.clamp_pitch(cam.pitch + dy * rate)


def apply_presses(cam: Camera, pressed, aspect: float) -> None:
    """Act on R (reset to home) and F (frame the stored bounds) in press order."""
    for key in pressed:
        if key == RESET_KEY:
            camera_math.reset(cam)
        elif key == FRAME_KEY and cam.bounds_low is not None and cam.bounds_high is not None:
            camera_math.frame_bounds(cam, cam.bounds_low, cam.bounds_high, aspect)


class CameraControlSystem(esper.Processor):
    """Fly cameras from their InputState (see the module docstring).

    ``aspect`` (width / height) is what F frames for; the window may update
    it on resize (the default, 16:9, frames the same as any aspect >= 1).
    """

    def __init__(self, aspect: float = camera_math.DEFAULT_ASPECT):
        self.aspect = aspect

    def process(self, dt: float) -> None:
        """Apply presses, then mouse look, then ``dt`` seconds of movement."""
        dt = safe_dt(dt)
        for _entity, (cam, state) in esper.get_components(Camera, InputState):
            apply_presses(cam, state.pressed, self.aspect)
            if state.look_active:
                look(cam, float(state.look_dx), float(state.look_dy))
            move(cam, state.held, dt)
