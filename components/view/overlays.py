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
    ("W A S D", "fly: move forward / left / back / right"),
    ("Q / E", "fly: move up / down"),
    ("Left Shift", "hold to move (orbit, zoom) faster"),
    ("right mouse drag", "fly: look around; orbit / follow: orbit"),
    ("C", "camera mode: fly -> orbit -> follow"),
    ("left drag", "orbit / follow: orbit around the target"),
    ("middle drag, wheel", "orbit / follow: pan, zoom"),
    ("W S, A D, Q E", "orbit / follow: zoom; orbit left-right, up-down"),
    ("R", "camera back to the start of its mode"),
    ("F", "frame the whole animated skeleton"),
    ("Y", "root motion in place (walk on the spot)"),
    ("Space", "pause / play"),
    ("Left / Right", "one frame back / forward (while paused)"),
    ("Up / Down, + / -", "speed up / down (through zero to reverse)"),
    ("Home / End", "jump to start / end"),
    ("[ / ]", "previous / next clip (crossfaded)"),
    ("Tab", "clip list (Up/Down, Enter picks, Esc closes)"),
    ("O", "crossfade length: 0, 0.1, 0.25, 0.5, 1 s"),
    ("timeline", "click: jump; drag: scrub; clip name: clip list"),
    ("L", "loop / clamp at the ends"),
    ("P", "bind (rest) pose instead of the animation"),
    ("left click", "select the joint under the cursor"),
    ("PageUp / PageDown", "select the previous / next joint"),
    ("Ctrl+Up / Ctrl+Down", "select the parent / first child joint"),
    ("Ctrl+Left / Right", "select the previous / next sibling joint"),
    ("I", "inspector of the selected joint (VQS, Euler)"),
    ("T", "motion trail of the selected joint (+-1 s)"),
    ("M", "mesh (skinned on the GPU)"),
    ("Z / V", "mesh wireframe / x-ray skeleton"),
    ("K", "mesh coloured by the selected joint's weights"),
    ("J / B / N / X", "joints / bones / names / local axes"),
    ("G / U", "floor grid and world axes / HUD"),
    ("H / F1", "this help"),
    ("F5", "reload the file"),
    (", / .", "remove / add 10 characters (a crowd)"),
    ("drop a file", "open it (the current model stays if it fails)"),
    ("Esc", "quit"),
]
# Red cubes and red / amber timeline marks: joints whose rotation keys flip
# sign or jump more than 30 degrees between keys near the current time.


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
