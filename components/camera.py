"""The fly camera's state: plain data (operations live in game/camera_math.py).

World space is the model's (assimp gives Y up).  ``yaw`` is the rotation
about +Y in radians (0 looks along -Z, positive turns left, towards -X);
``pitch`` is up/down in radians (positive looks up), kept short of ±90°.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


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
    bounds_high: np.ndarray | None = None
