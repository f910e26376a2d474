"""The camera's state: plain data (operations live in game/ui/camera_math.py).

World space is the model's (assimp gives Y up).  ``yaw`` is the rotation
about +Y in radians (0 looks along -Z, positive turns left, towards -X);
``pitch`` is up/down in radians (positive looks up), kept short of ±90°.
``yaw`` and ``pitch`` are always the direction the camera looks, in every
mode, so switching modes never turns the view.

Modes (``mode``, cycled by C: fly -> orbit -> follow -> fly):

* ``"fly"``: the eye is ``position``; keys move it, the right drag turns it.
* ``"orbit"``: the eye sits ``distance`` world units from ``target`` (a
  world point), looking at it: ``position = target - distance * forward``
  (the control system keeps ``position`` equal to that eye).
* ``"follow"``: orbit whose target moves with ``follow_point``; the target
  stays ``follow_offset`` away from it (see systems/control/camera_control.py).

Fields the viewer sets (world-space numpy 3-vectors, or None when unknown):
``focus_point`` (what orbit turns around when entered or reset: the centre
of the model's bounds, or the selected joint) and ``follow_point`` (what
follow mode tracks, every step: the selected joint or the root).  NaN
entries count as unknown.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

MODES = ("fly", "orbit", "follow")


@dataclass
class Camera:
    position: np.ndarray = field(default_factory=lambda: np.array([0.0, 1.0, 5.0]))
    yaw: float = 0.0
    pitch: float = 0.0
    fov_y_degrees: float = 50.0
    near: float = 0.01
    far: float = 1000.0
    move_speed: float = 1.0          # world units per second
    fast_factor: float = 4.0         # while SHIFT is held
    look_radians_per_pixel: float = 0.004
    home_position: np.ndarray = field(default_factory=lambda: np.array([0.0, 1.0, 5.0]))
    home_yaw: float = 0.0
    home_pitch: float = 0.0
    bounds_low: np.ndarray | None = None    # what F frames: the animated skeleton's bounds
    frame_yaw: float = 0.0                  # ... and the yaw it frames them from (the model's start view)
    bounds_high: np.ndarray | None = None
    # --- orbit and follow
    mode: str = "fly"                                     # one of MODES
    target: np.ndarray = field(default_factory=lambda: np.array([0.0, 1.0, 0.0]))
    distance: float = 4.0                                 # eye to target, world units
    home_distance: float = 4.0                            # the framing distance (frame_bounds sets it)
    orbit_radians_per_pixel: float = 0.008                # left drag: about 785 px per turn
    orbit_radians_per_second: float = 1.5                 # A / D / Q / E in orbit and follow
    zoom_per_notch: float = 0.85                          # wheel: distance times this per notch up
    zoom_per_second: float = 1.5                          # W / S: distance times e^(-/+1.5) per second
    follow_seconds: float = 0.15                          # follow smoothing time constant; 0 = rigid
    focus_point: np.ndarray | None = None                 # set by the viewer
    follow_point: np.ndarray | None = None                # set by the viewer every step
    follow_offset: np.ndarray | None = None               # target - follow point (follow mode)
