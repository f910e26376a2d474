"""Which debug overlays are shown (plain data).  The keys that flip them are
in game/ui/bindings.py; systems/control/overlay_control.py applies them."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Overlays:
    """Overlay switches.  Joints, bones, grid and HUD are on by default.

    ``selected`` always names a joint (0 at start), but nothing counts as
    selected until ``has_selection``: the weights view (K) needs it, and
    orbit turns around the model (not the joint) without it.
    """

    mesh: bool = True       # the model's meshes, skinned by the skeleton
    joints: bool = True     # a cube at every joint
    bones: bool = True      # a line from each joint to its parent
    names: bool = False     # joint names as labels at the joints
    axes: bool = False      # each joint's local x/y/z axes
    grid: bool = True       # floor grid and world axes
    hud: bool = True        # file, FPS, clip, time, frame, speed, modes
    profile: bool = False   # the profiling overlay: ms per system and of the draw
    help: bool = False      # the key list (game/ui/help.py)
    wireframe: bool = False  # meshes as wireframe
    xray: bool = False      # skeleton drawn through the mesh
    weights: bool = False   # colour meshes by the selected joint's skin weights
    selected: int = 0       # selected joint (index among the visible joints) ...
    has_selection: bool = False   # ... when True: a joint was picked, walked to or restored
    notice: str = ""        # a one-line hint for the HUD ("" none), e.g. why a key did nothing
