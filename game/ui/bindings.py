"""Every key and mouse control of the viewer, in one table.

Each :class:`Binding` is one action: its id (what the code asks for:
``keys_for("playback.pause")``), the key names that trigger it, as
:class:`components.view.input_state.InputState` records them ("SPACE",
"CTRL+UP"; see game/app/keymap.py), its section, the mode it applies in
(``when``) and its help text.  Bindings are listed in rows: the actions of
a row are one line of the help overlay (:mod:`game.ui.help`) and of the
README's Controls table (``scripts/controls_table.py``), whose key column
is made from the keys here, so neither can drift from what the code reads.
Numbers in the texts are formatted from where the code keeps them (the
speed step, the crossfade lengths, :data:`CROWD_STEP`), not repeated.

Mouse bindings (``device == "mouse"``) name the button as the input state
records it ("LEFT", "MIDDLE", "RIGHT"; "WHEEL" for the wheel), the gesture
("drag", "click", "turn") and where it happens (``place``: "" for the 3D
view, "timeline", "clip name"); their buttons are the input state's own
(``LOOK_BUTTON`` ...), which records each button's drags.  The file drop
(``device == "drop"``) has no key.

``when`` is the mode the binding applies in: "" always, "fly", "orbit /
follow" (the camera's mode) or "clip list" (while it is open: its keys go
first).  Within one mode a key means one thing (the tests check it).

Consumers turn the table into what they dispatch on: :func:`key_for` (the
one key of an action), :func:`keys_for`, :func:`key_map` (key -> a value
per action, e.g. a movement direction) and :func:`actions_by_key` (key ->
action id).
"""
from __future__ import annotations

from dataclasses import dataclass

from components.view import input_state
from components.view.input_state import CTRL_PREFIX
from game.anim import crossfade, frame_grid, ghosts

SECTIONS = ("camera", "playback", "clips", "selection", "overlays", "file")
DEVICES = ("key", "mouse", "drop")
CROWD_STEP = 10         # characters app.crowd_remove / app.crowd_add take away / add


@dataclass(frozen=True)
class Binding:
    """One action and what triggers it (see the module docstring)."""

    action: str                 # id, "<area>.<name>", e.g. "playback.pause"
    keys: tuple[str, ...]       # key names as recorded (mouse: the button; drop: none)
    section: str                # one of SECTIONS
    help: str                   # the row's line in the help overlay
    doc: str                    # the row's line in the README (the help's when not given)
    row: int                    # bindings with the same row are one line
    when: str = ""              # "", "fly", "orbit / follow", "clip list"
    device: str = "key"         # one of DEVICES
    gesture: str = ""           # mouse: "drag", "click", "turn"
    place: str = ""             # mouse: "" (the 3D view), "timeline", "clip name"


@dataclass(frozen=True)
class Row:
    """One line of the help overlay and of the README's table."""

    label: str                  # the keys, e.g. "Up / Down, + / -"
    help: str
    doc: str
    section: str
    actions: tuple[str, ...]


@dataclass(frozen=True)
class _Control:
    """Not a key: a mouse gesture or the file drop (in the table below)."""

    device: str
    button: str = ""
    gesture: str = ""
    place: str = ""


def _mouse(button: str, gesture: str, place: str = "") -> _Control:
    return _Control("mouse", button, gesture, place)


_DROP = _Control("drop")
_SHIFT_DROP = _Control("drop", "SHIFT")       # a file dropped with Shift held
_CTRL_DROP = _Control("drop", "CTRL")         # ... with Ctrl held

# the crossfade lengths as the help writes them: "0 (cut), 0.1, 0.25, 0.5, 1"
_CROSSFADES = ", ".join(f"{seconds:g}" + (" (cut)" if seconds == 0 else "") for seconds in crossfade.CYCLE)

# the ghosts' steps as the README writes them ("frames 1, 2, 3, ...; seconds 0.01, ..."), and
# the settings they start with ("3+3 every 5 frames"), from game/anim/ghosts.py
_GHOST_STEPS = "; ".join(f"{unit} {', '.join(f'{step:g}' for step in steps)}"
                         for unit, steps in ghosts.STEPS.items())
_GHOSTS_AT_FIRST = ghosts.GhostSettings().text().replace("ghosts ", "")

# (section, when, help, doc or None, ((action, keys), ...)).  keys: a name, a tuple
# of names (alternatives), or _mouse(...) / _DROP.  The help text gets "<when>: ".
_ROWS = (
    # --- camera
    ("camera", "fly", "move forward / left / back / right",
     "move forward / left / back / right, where the camera looks",
     (("fly.forward", "W"), ("fly.left", "A"), ("fly.back", "S"), ("fly.right", "D"))),
    ("camera", "fly", "move up / down", None, (("fly.up", "Q"), ("fly.down", "E"))),
    ("camera", "", "hold to move, orbit and zoom faster (4x)",
     "held: move, orbit and zoom faster (4x)", (("camera.fast", "SHIFT"),)),
    ("camera", "", "fly: look around; orbit / follow: orbit",
     "fly: look around (pitch stops short of straight up/down); orbit / follow: orbit",
     (("camera.look", _mouse(input_state.LOOK_BUTTON, "drag")),)),
    ("camera", "", "camera mode: fly -> orbit -> follow",
     "camera mode: fly → orbit (around the model, or the selected joint once you picked one) → "
     "follow (keeps the selected joint, or the root, in view as it moves)",
     (("camera.mode", "C"),)),
    ("camera", "orbit / follow", "orbit around the target", None,
     (("camera.orbit", _mouse(input_state.ORBIT_BUTTON, "drag")),)),
    ("camera", "orbit / follow", "pan / zoom", None,
     (("camera.pan", _mouse(input_state.PAN_BUTTON, "drag")),
      ("camera.zoom", _mouse(input_state.WHEEL, "turn")))),
    ("camera", "orbit / follow", "zoom in / out", None,
     (("orbit.zoom_in", "W"), ("orbit.zoom_out", "S"))),
    ("camera", "orbit / follow", "orbit left / right, up / down", None,
     (("orbit.left", "A"), ("orbit.right", "D"), ("orbit.up", "Q"), ("orbit.down", "E"))),
    ("camera", "", "camera back to the start of its mode", None, (("camera.reset", "R"),)),
    ("camera", "", "frame the whole animated skeleton again", None, (("camera.frame", "F"),)),
    # --- playback
    ("playback", "", "pause / play", None, (("playback.pause", "SPACE"),)),
    ("playback", "", "one frame back / forward (while paused)", None,
     (("playback.frame_back", "LEFT"), ("playback.frame_forward", "RIGHT"))),
    ("playback", "", "speed up / down (through zero to reverse)",
     f"speed up / down in steps of {frame_grid.SPEED_STEP:g}x, through zero to reverse",
     (("playback.faster", ("UP", "PLUS")), ("playback.slower", ("DOWN", "MINUS")))),
    ("playback", "", "jump to the start / end of the clip", None,
     (("playback.start", "HOME"), ("playback.end", "END"))),
    ("playback", "", "loop, or clamp at the ends", None, (("playback.loop", "L"),)),
    ("playback", "", "the bind (rest) pose instead of the animation", None, (("playback.rest", "P"),)),
    ("playback", "", "root moves / in place (walks on the spot)",
     "root motion: the root moves through the scene, or stays in place (the character walks on "
     "the spot)", (("playback.in_place", "Y"),)),
    # --- clips
    ("clips", "", "previous / next clip (crossfaded)", None,
     (("clip.previous", "BRACKETLEFT"), ("clip.next", "BRACKETRIGHT"))),
    ("clips", "", f"crossfade length: {_CROSSFADES} s", None, (("clip.crossfade", "O"),)),
    ("clips", "", "the clip list (open / close)", None, (("clip.list", "TAB"),)),
    ("clips", "clip list", "up / down a row", "move the highlight up / down a row",
     (("list.up", "UP"), ("list.down", "DOWN"))),
    ("clips", "clip list", "up / down a page", "move the highlight up / down a page",
     (("list.page_up", "PAGEUP"), ("list.page_down", "PAGEDOWN"))),
    ("clips", "clip list", "the first / last clip", "highlight the first / last clip",
     (("list.first", "HOME"), ("list.last", "END"))),
    ("clips", "clip list", "play the highlighted clip / close", None,
     (("list.pick", "RETURN"), ("list.close", "ESCAPE"))),
    ("clips", "", "jump there (pauses)", None,
     (("timeline.jump", _mouse(input_state.CLICK_BUTTON, "click", "timeline")),)),
    ("clips", "", "scrub (pauses)", None,
     (("timeline.scrub", _mouse(input_state.CLICK_BUTTON, "drag", "timeline")),)),
    ("clips", "", "the clip list; click a clip in it to switch", None,
     (("timeline.clip_list", _mouse(input_state.CLICK_BUTTON, "click", "clip name")),)),
    # --- selection
    ("selection", "", "select the joint under the cursor; empty space: deselect",
     "select the joint under the cursor (and open the inspector); a click on empty space "
     "deselects (and closes the inspector and trail)",
     (("select.pick", _mouse(input_state.CLICK_BUTTON, "click")),)),
    ("selection", "", "select the previous / next joint", None,
     (("select.previous", "PAGEUP"), ("select.next", "PAGEDOWN"))),
    ("selection", "", "select the parent / first child joint", None,
     (("select.parent", "CTRL+UP"), ("select.child", "CTRL+DOWN"))),
    ("selection", "", "select the previous / next sibling joint", None,
     (("select.previous_sibling", "CTRL+LEFT"), ("select.next_sibling", "CTRL+RIGHT"))),
    ("selection", "", "inspector of the selected joint (VQS, Euler)",
     "the inspector panel of the selected joint (VQS, Euler angles)", (("ui.inspector", "I"),)),
    ("selection", "", "motion trail of the selected joint (+-1 s)",
     "the motion trail of the selected joint (the past and the next second)", (("ui.trail", "T"),)),
    ("selection", "", "curve view: the selected joint's channels over the clip",
     "the curve view above the timeline: the selected joint's channels over the clip (Euler "
     "angles unwrapped, quaternion, translation, angular speed, morph weights), key ticks and "
     "flip marks", (("ui.curves", "CTRL+E"),)),
    ("selection", "", "curve view: next channels / pin the joint",
     "curve view: show the next channels (Euler, quaternion, translation, speed, weights) / pin "
     "the selected joint (its curves stay, in their own colour)",
     (("curves.mode", "CTRL+D"), ("curves.pin", "CTRL+P"))),
    ("selection", "", "curve view: zoom time / pan", "curve view: the wheel zooms time, a right "
     "drag pans", (("curves.zoom", _mouse("WHEEL", "turn", "curve view")),
                   ("curves.pan", _mouse("RIGHT", "drag", "curve view")))),
    ("selection", "", "curve view: scrub (pauses); its top edge: resize",
     "curve view: a click or drag scrubs (pauses); dragging its top edge resizes it",
     (("curves.scrub", _mouse(input_state.CLICK_BUTTON, "drag", "curve view")),)),
    # --- overlays
    ("overlays", "", "mesh (skinned on the GPU)", None, (("overlay.mesh", "M"),)),
    ("overlays", "", "mesh wireframe / x-ray skeleton",
     "mesh as wireframe / skeleton drawn through the mesh (x-ray)",
     (("overlay.wireframe", "Z"), ("overlay.xray", "V"))),
    ("overlays", "", "mesh coloured by the selected joint's weights",
     "colour the mesh by the skin weights of the selected joint (blue 0 → green → red 1); "
     "select a joint first",
     (("overlay.weights", "K"),)),
    ("overlays", "", "joints / bones / names / local axes", "joints, bones, joint names, local axes",
     (("overlay.joints", "J"), ("overlay.bones", "B"), ("overlay.names", "N"), ("overlay.axes", "X"))),
    ("overlays", "", "floor grid and world axes / HUD", None,
     (("overlay.grid", "G"), ("overlay.hud", "U"))),
    ("overlays", "", "ghosts (onion skin): poses before / after now",
     f"ghosts (onion skin): the pose at N times before (orange) and after (blue) now, fading "
     f"away from now, skeleton and mesh ({_GHOSTS_AT_FIRST} at first)",
     (("ghosts.toggle", "CTRL+G"),)),
    ("overlays", "", "ghosts: fewer / more each side",
     f"ghosts: fewer / more before and after now (1 to {ghosts.COUNT_LIMIT} each side)",
     (("ghosts.fewer", "CTRL+COMMA"), ("ghosts.more", "CTRL+PERIOD"))),
    ("overlays", "", "ghosts: smaller / larger step between them",
     f"ghosts: a smaller / larger step between them ({_GHOST_STEPS})",
     (("ghosts.step_down", "CTRL+BRACKETLEFT"), ("ghosts.step_up", "CTRL+BRACKETRIGHT"))),
    ("overlays", "", "ghosts: step in frames / seconds",
     "ghosts: the step in frames (of the clip's key interval) or seconds",
     (("ghosts.unit", "CTRL+F"),)),
    ("overlays", "", "this help", "help (this list, in the window)", (("overlay.help", ("H", "F1")),)),
    ("overlays", "", "profiling: milliseconds per system",
     "profiling overlay: the milliseconds of each system's last steps and of the last draw "
     "(off at start)", (("overlay.profile", "F3"),)),
    # --- file and window
    ("file", "", "reload the file (keeps time, clip, selection, camera)",
     "reload the file, keeping what still applies: clip and selected joint (by name), time, "
     "speed, pause, inspector, trail, camera", (("app.reload", "F5"),)),
    ("file", "", f"remove / add {CROWD_STEP} characters (a crowd)", None,
     (("app.crowd_remove", "COMMA"), ("app.crowd_add", "PERIOD"))),
    ("file", "", "open it (the current model stays if it fails)",
     "open it (if it fails, the error shows and the current model stays)", (("app.open", _DROP),)),
    ("file", "", "compare with it: B beside / over this model (A)",
     "compare with it (A/B): the dropped file B plays beside or over the model shown (A) at its "
     "time, its joints matched by name (see `--compare`)", (("compare.open", _SHIFT_DROP),)),
    ("file", "", "retarget it: its motion on this character",
     "retarget it: the dropped motion's clip put onto the character shown as one more clip, its joints "
     "mapped automatically (see `--retarget`)", (("retarget.open", _CTRL_DROP),)),
    ("file", "", "retarget the second file (or --retarget's) onto it",
     "retarget the second file of the command line (`main.py CHARACTER MOTION`), or `--retarget`'s "
     "again, onto the character", (("retarget.second", "CTRL+T"),)),
    ("file", "", "A/B comparison: show / hide B",
     "show / hide the comparison with B (the second file on the command line, `--compare B`, "
     "the last one dropped with Shift, or after a retarget its motion, beside)",
     (("compare.toggle", "CTRL+B"),)),
    ("file", "", "comparison: B over / beside A; align none, root, rigid",
     "comparison: B over A or beside it / the alignment of B onto A before measuring: none, "
     "root (translation of the root joint), rigid (best rotation and translation)",
     (("compare.mode", "CTRL+O"), ("compare.align", "CTRL+A"))),
    ("file", "", "record the clip to an MP4 next to the model",
     "record the clip as the window shows it to an MP4 next to the model, in the background "
     "(`--record` does it from the command line)", (("app.record", "CTRL+S"),)),
    ("file", "", "export the model as glTF (.glb) next to it",
     "export the model (skeleton, skins, meshes, every clip) as glTF 2.0 to a .glb next to it, in "
     "the background (`--export` does it from the command line); the status line says what was "
     "written", (("app.export", "CTRL+X"),)),
    ("file", "", "dismiss the error message", "dismiss the error message (it stays until then, "
     "or until the next message replaces it)", (("app.dismiss", "BACKSPACE"),)),
    ("file", "", "quit (closes the clip list first when open)", None, (("app.quit", "ESCAPE"),)),
)


def _build() -> tuple[Binding, ...]:
    out = []
    for row, (section, when, help_text, doc, actions) in enumerate(_ROWS):
        places = {keys.place for _, keys in actions if isinstance(keys, _Control)}
        prefix = ", ".join(filter(None, [when, *places]))          # "fly", "timeline", ...
        shown = f"{prefix}: {help_text}" if prefix else help_text
        documented = f"{prefix}: {doc}" if prefix and doc else (doc or shown)
        for action, keys in actions:
            if isinstance(keys, _Control):
                device, gesture, place = keys.device, keys.gesture, keys.place
                keys = (keys.button,) if keys.button else ()
            else:
                device, gesture, place = "key", "", ""
                keys = (keys,) if isinstance(keys, str) else tuple(keys)
            out.append(Binding(action, keys, section, shown, documented, row, when, device,
                               gesture, place))
    return tuple(out)


BINDINGS: tuple[Binding, ...] = _build()
_BY_ACTION = {binding.action: binding for binding in BINDINGS}


def binding(action: str) -> Binding:
    """The binding of ``action`` (KeyError naming the known ids when there is none)."""
    try:
        return _BY_ACTION[action]
    except KeyError:
        raise KeyError(f"no binding {action!r} (known: {', '.join(_BY_ACTION)})") from None


def keys_for(action: str) -> tuple[str, ...]:
    """The key names (mouse: the button) that trigger ``action``."""
    return binding(action).keys


def key_for(action: str) -> str:
    """The one key of ``action`` (ValueError when it has several or none)."""
    keys = keys_for(action)
    if len(keys) != 1:
        raise ValueError(f"{action!r} has {len(keys)} keys: {keys}")
    return keys[0]


def key_map(values: dict) -> dict:
    """``{action: value}`` -> ``{key: value}`` for every key of each action
    (ValueError when two of the actions share a key: that would be ambiguous)."""
    out = {}
    for action, value in values.items():
        for key in keys_for(action):
            if key in out:
                raise ValueError(f"key {key!r} is bound to more than one of {list(values)}")
            out[key] = value
    return out


def actions_by_key(actions) -> dict[str, str]:
    """``{key: action}`` for the given action ids (see :func:`key_map`)."""
    return key_map({action: action for action in actions})


# --- labels ---------------------------------------------------------------------------------

KEY_LABELS = {
    "SHIFT": "Shift", "SPACE": "Space", "LEFT": "Left", "RIGHT": "Right", "UP": "Up",
    "DOWN": "Down", "HOME": "Home", "END": "End", "PLUS": "+", "MINUS": "-",
    "BRACKETLEFT": "[", "BRACKETRIGHT": "]", "PAGEUP": "PageUp", "PAGEDOWN": "PageDown",
    "TAB": "Tab", "RETURN": "Enter", "ESCAPE": "Esc", "COMMA": ",", "PERIOD": ".",
    "BACKSPACE": "Backspace",
}
BUTTON_LABELS = {"LEFT": "left", "MIDDLE": "middle", "RIGHT": "right", input_state.WHEEL: "wheel"}


def key_label(name: str) -> str:
    """How a key name is written for people: "CTRL+UP" -> "Ctrl+Up", "BRACKETLEFT" -> "["."""
    if name.startswith(CTRL_PREFIX):
        return "Ctrl+" + key_label(name[len(CTRL_PREFIX):])
    return KEY_LABELS.get(name, name)


def _control_label(item: Binding) -> str:
    if item.device == "drop":
        return f"{key_label(item.keys[0]).title()}+drop a file" if item.keys else "drop a file"
    if item.device == "mouse":
        button = BUTTON_LABELS[item.keys[0]]
        return button if item.gesture == "turn" else f"{button} {item.gesture}"   # the place: in the text
    raise ValueError(item.action)


def label(*actions: str) -> str:
    """The keys of ``actions`` as one label: the actions' keys joined by
    " / ", their alternatives by ", " ("Up / Down, + / -" for the speed); a
    Ctrl all of them share is written once ("Ctrl+Left / Right")."""
    items = [binding(action) for action in actions]
    if any(item.device != "key" for item in items):
        return " / ".join(_control_label(item) for item in items)
    keys = [item.keys for item in items]
    prefix = ""
    if all(key.startswith(CTRL_PREFIX) for group in keys for key in group):
        prefix = "Ctrl+"
        keys = [tuple(key[len(CTRL_PREFIX):] for key in group) for group in keys]
    columns = max(len(group) for group in keys)
    return prefix + ", ".join(" / ".join(key_label(group[k]) for group in keys if k < len(group))
                              for k in range(columns))


def first_key_label(action: str) -> str:
    """The label of the first key of ``action`` only (short texts such as the HUD's)."""
    return key_label(keys_for(action)[0])


def rows() -> list[Row]:
    """The lines of the help and the README's table, in table order."""
    out: list[Row] = []
    for row in sorted({item.row for item in BINDINGS}):
        items = [item for item in BINDINGS if item.row == row]
        actions = tuple(item.action for item in items)
        out.append(Row(label(*actions), items[0].help, items[0].doc, items[0].section, actions))
    return out


# constants for modules that take a single name from the table
IN_PLACE_KEY = key_for("playback.in_place")
