"""Which debug overlays are shown, and the table of every key the viewer knows
(the help overlay and the README list it)."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Overlays:
    """Overlay switches.  Joints, bones, grid and HUD are on by default."""

    mesh: bool = True       # the model's meshes, skinned by the skeleton
    joints: bool = True     # a cube at every joint
    bones: bool = True      # a line from each joint to its parent
    names: bool = False     # joint names as labels at the joints
    axes: bool = False      # each joint's local x/y/z axes
    grid: bool = True       # floor grid and world axes
    hud: bool = True        # FPS, ms per system, clip, time, frame, speed
    help: bool = False      # this key list
    wireframe: bool = False  # meshes as wireframe
    xray: bool = False      # skeleton drawn through the mesh
    weights: bool = False   # colour meshes by the selected joint's skin weights
    selected: int = 0       # selected joint (index among the visible joints)


# key -> overlay field it toggles
TOGGLES = {"Z": "wireframe", "V": "xray", "K": "weights", "M": "mesh", "J": "joints", "B": "bones", "N": "names", "X": "axes", "G": "grid", "U": "hud",
           "H": "help", "F1": "help"}

# Every key, for the help overlay: (keys, what they do)
HELP = [
    ("W A S D", "move forward / left / back / right (where the camera looks)"),
    ("Q / E", "move up / down"),
    ("Left Shift", "hold to move faster"),
    ("right mouse drag", "look around"),
    ("R", "camera back to the start"),
    ("F", "frame the whole animated skeleton"),
    ("Space", "pause / play"),
    ("Left / Right", "one frame back / forward (while paused)"),
    ("Up / Down, + / -", "speed up / down (through zero to reverse)"),
    ("Home / End", "jump to start / end"),
    ("[ / ]", "previous / next clip"),
    ("L", "loop / clamp at the ends"),
    ("P", "bind (rest) pose instead of the animation"),
    ("M", "mesh (skinned on the GPU)"),
    ("Z / V", "mesh wireframe / skeleton through the mesh (x-ray)"),
    ("K", "colour the mesh by the selected joint's skin weights"),
    ("PageUp / PageDown", "select the previous / next joint"),
    ("J", "joints"),
    ("B", "bones"),
    ("N", "joint names"),
    ("X", "local axes of each joint"),
    ("G", "floor grid and world axes"),
    ("U", "HUD"),
    ("H / F1", "this help"),
    ("F5", "reload the file"),
    (", / .", "remove / add 10 characters (a crowd)"),
    ("drop a file", "open it (the current model stays if it fails)"),
    ("Esc", "quit"),
]


def toggle(overlays: Overlays, key: str) -> bool:
    """Flip the overlay bound to ``key`` (PageUp/PageDown move the selected
    joint; the renderer wraps it); False if the key does nothing here."""
    if key in ("PAGEUP", "PAGEDOWN"):
        overlays.selected += 1 if key == "PAGEDOWN" else -1
        return True
    name = TOGGLES.get(key)
    if name is None:
        return False
    setattr(overlays, name, not getattr(overlays, name))
    return True
