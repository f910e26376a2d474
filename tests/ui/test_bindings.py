"""The key-binding table (game/ui/bindings.py): its shape, that the keys are
the ones the viewer always had, that every key is one the window records,
that within a mode a key means one thing, that every action is read by the
code (and no code names an action the table lacks), and that every binding
has an effect when it is used on a real viewer."""
import ast
import dataclasses
import pathlib
import re

import numpy as np
import pytest

from components.view import input_state
from components.view.input_state import CTRL_PREFIX
from game.ui import bindings, camera_math
from game.ui.bindings import BINDINGS

from model_files import model_path

ROOT = pathlib.Path(__file__).resolve().parent.parent.parent
MAN = "MDL/MDL (HL1)/man.mdl"                # in the test models' folder: 6 clips
KEYS = [b for b in BINDINGS if b.device == "key"]
MOUSE = [b for b in BINDINGS if b.device == "mouse"]

# Every key of the viewer before the table existed: what the table must keep.
ORIGINAL_KEYS = {
    "fly.forward": ("W",), "fly.left": ("A",), "fly.back": ("S",), "fly.right": ("D",),
    "fly.up": ("Q",), "fly.down": ("E",), "camera.fast": ("SHIFT",), "camera.mode": ("C",),
    "orbit.zoom_in": ("W",), "orbit.zoom_out": ("S",), "orbit.left": ("A",), "orbit.right": ("D",),
    "orbit.up": ("Q",), "orbit.down": ("E",), "camera.reset": ("R",), "camera.frame": ("F",),
    "playback.pause": ("SPACE",), "playback.frame_back": ("LEFT",), "playback.frame_forward": ("RIGHT",),
    "playback.faster": ("UP", "PLUS"), "playback.slower": ("DOWN", "MINUS"),
    "playback.start": ("HOME",), "playback.end": ("END",), "playback.loop": ("L",),
    "playback.rest": ("P",), "playback.in_place": ("Y",),
    "clip.previous": ("BRACKETLEFT",), "clip.next": ("BRACKETRIGHT",), "clip.crossfade": ("O",),
    "clip.list": ("TAB",), "list.up": ("UP",), "list.down": ("DOWN",), "list.page_up": ("PAGEUP",),
    "list.page_down": ("PAGEDOWN",), "list.first": ("HOME",), "list.last": ("END",),
    "list.pick": ("RETURN",), "list.close": ("ESCAPE",),
    "select.previous": ("PAGEUP",), "select.next": ("PAGEDOWN",), "select.parent": ("CTRL+UP",),
    "select.child": ("CTRL+DOWN",), "select.previous_sibling": ("CTRL+LEFT",),
    "select.next_sibling": ("CTRL+RIGHT",), "ui.inspector": ("I",), "ui.trail": ("T",),
    "overlay.mesh": ("M",), "overlay.wireframe": ("Z",), "overlay.xray": ("V",),
    "overlay.weights": ("K",), "overlay.joints": ("J",), "overlay.bones": ("B",),
    "overlay.names": ("N",), "overlay.axes": ("X",), "overlay.grid": ("G",), "overlay.hud": ("U",),
    "overlay.help": ("H", "F1"), "app.reload": ("F5",), "app.crowd_remove": ("COMMA",),
    "app.crowd_add": ("PERIOD",), "app.quit": ("ESCAPE",),
}
# Keys added since (issue 12): the profiling overlay, dismissing an error message; (issue 14)
# the ghosts: on / off, fewer / more, a smaller / larger step, frames / seconds.
ADDED_KEYS = {"overlay.profile": ("F3",), "app.dismiss": ("BACKSPACE",),
              "ghosts.toggle": ("CTRL+G",), "ghosts.fewer": ("CTRL+COMMA",),
              "ghosts.more": ("CTRL+PERIOD",), "ghosts.step_down": ("CTRL+BRACKETLEFT",),
              "ghosts.step_up": ("CTRL+BRACKETRIGHT",), "ghosts.unit": ("CTRL+F",),
              "ui.curves": ("CTRL+E",), "curves.mode": ("CTRL+D",), "curves.pin": ("CTRL+P",),
              "app.record": ("CTRL+S",), "compare.toggle": ("CTRL+B",), "compare.mode": ("CTRL+O",),
              "compare.align": ("CTRL+A",), "app.export": ("CTRL+X",), "retarget.second": ("CTRL+T",)}
ORIGINAL_MOUSE = {      # action -> (button, gesture, place)
    "camera.look": ("RIGHT", "drag", ""), "camera.orbit": ("LEFT", "drag", ""),
    "camera.pan": ("MIDDLE", "drag", ""), "camera.zoom": ("WHEEL", "turn", ""),
    "timeline.jump": ("LEFT", "click", "timeline"), "timeline.scrub": ("LEFT", "drag", "timeline"),
    "timeline.clip_list": ("LEFT", "click", "clip name"), "select.pick": ("LEFT", "click", ""),
}
ADDED_MOUSE = {         # (issue 14) the curve view
    "curves.zoom": ("WHEEL", "turn", "curve view"), "curves.pan": ("RIGHT", "drag", "curve view"),
    "curves.scrub": ("LEFT", "drag", "curve view"),
}


# --- the table's shape -------------------------------------------------------------------------

def test_the_keys_are_the_ones_the_viewer_always_had():
    assert {b.action: b.keys for b in KEYS} == {**ORIGINAL_KEYS, **ADDED_KEYS}
    assert {b.action: (b.keys[0], b.gesture, b.place) for b in MOUSE} == {**ORIGINAL_MOUSE, **ADDED_MOUSE}
    assert [(b.action, b.keys) for b in BINDINGS if b.device == "drop"] == [
        ("app.open", ()), ("compare.open", ("SHIFT",)),         # (issue 14) dropped with Shift: B
        ("retarget.open", ("CTRL",))]                           # (issue 16) with Ctrl: a motion


def test_every_binding_is_well_formed():
    ids = [b.action for b in BINDINGS]
    assert len(ids) == len(set(ids))
    for b in BINDINGS:
        assert re.fullmatch(r"[a-z]+\.[a-z_]+", b.action), b.action
        assert b.section in bindings.SECTIONS and b.device in bindings.DEVICES
        assert b.when in ("", "fly", "orbit / follow", "clip list")
        assert b.help and b.doc
        if b.device == "mouse":
            assert len(b.keys) == 1
        else:                          # a drop's key is the modifier held while dropping
            assert set(b.keys) <= {"SHIFT", "CTRL"} if b.device == "drop" else b.keys
    for row in {b.row for b in BINDINGS}:
        members = [b for b in BINDINGS if b.row == row]
        assert len({(b.section, b.when, b.help, b.doc, b.device, b.place) for b in members}) == 1, members
    sections = [b.section for b in BINDINGS]
    assert sections == sorted(sections, key=bindings.SECTIONS.index)      # grouped, in SECTIONS order


def test_every_key_is_one_the_window_records():
    """game/app/keymap.py names pyglet's keys (read with ast: no pyglet here)."""
    tree = ast.parse((ROOT / "game" / "app" / "keymap.py").read_text())
    named = {node.value for node in ast.walk(tree) if isinstance(node, ast.Constant)
             and isinstance(node.value, str) and node.value.isupper()}
    for b in KEYS:
        for key in b.keys:
            bare = key[len(CTRL_PREFIX):] if key.startswith(CTRL_PREFIX) else key
            assert bare in named or re.fullmatch(r"[A-Z0-9]", bare), (b.action, key)


def test_mouse_buttons_are_the_ones_the_input_state_records():
    assert bindings.keys_for("camera.look") == (input_state.LOOK_BUTTON,)
    assert bindings.keys_for("camera.orbit") == (input_state.ORBIT_BUTTON,)
    assert bindings.keys_for("camera.pan") == (input_state.PAN_BUTTON,)
    assert bindings.keys_for("select.pick") == (input_state.CLICK_BUTTON,)


@pytest.mark.parametrize("mode", ["fly", "orbit / follow"])
def test_within_a_mode_a_key_means_one_thing(mode):
    """Keys of a mode and of every mode ("") never clash; the clip list's keys
    go first while it is open, so they only must not clash among themselves."""
    seen = {}
    for b in BINDINGS:
        if b.when in ("", mode):
            for key in b.keys:
                name = (b.device, key, b.gesture, b.place)
                assert name not in seen, f"{key} is {seen.get(name)} and {b.action} in {mode!r}"
                seen[name] = b.action
    listed = [key for b in BINDINGS if b.when == "clip list" for key in b.keys]
    assert len(listed) == len(set(listed))


def test_lookups():
    assert bindings.key_for("playback.pause") == "SPACE"
    assert bindings.keys_for("overlay.help") == ("H", "F1")
    with pytest.raises(ValueError):
        bindings.key_for("overlay.help")
    with pytest.raises(KeyError, match="playback.pause"):
        bindings.keys_for("playback.pasue")
    assert bindings.key_map({"playback.faster": 1, "playback.slower": -1}) == \
        {"UP": 1, "PLUS": 1, "DOWN": -1, "MINUS": -1}
    with pytest.raises(ValueError, match="UP"):
        bindings.key_map({"playback.faster": 1, "list.up": 2})           # two modes: ambiguous together
    assert bindings.actions_by_key(["clip.previous"]) == {"BRACKETLEFT": "clip.previous"}


def test_labels():
    assert bindings.label("playback.faster", "playback.slower") == "Up / Down, + / -"
    assert bindings.label("select.previous_sibling", "select.next_sibling") == "Ctrl+Left / Right"
    assert bindings.label("clip.previous", "clip.next") == "[ / ]"
    assert bindings.label("camera.pan", "camera.zoom") == "middle drag / wheel"
    assert bindings.label("app.open") == "drop a file"
    assert bindings.first_key_label("overlay.help") == "H"
    assert bindings.key_label("CTRL+PAGEUP") == "Ctrl+PageUp"


# --- every action is read by the code -------------------------------------------------------------

ACTION_ID = re.compile(r"(%s)\.[a-z_]+" % "|".join(sorted({b.action.split(".")[0] for b in BINDINGS})))


def _string_constants():
    """Every string constant of the product's modules but the table and its texts."""
    skip = {ROOT / "game" / "ui" / "bindings.py", ROOT / "game" / "ui" / "help.py"}
    found = {}
    for top in ("game", "systems", "components"):
        for path in sorted((ROOT / top).rglob("*.py")):
            if path in skip:
                continue
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.Constant) and isinstance(node.value, str):
                    found.setdefault(node.value, set()).add(str(path.relative_to(ROOT)))
    return found


def test_every_key_binding_is_read_by_some_module():
    """A key in the table that nothing reads would be a key that does nothing."""
    used = _string_constants()
    unread = [b.action for b in BINDINGS if b.device == "key" and b.action not in used]
    assert unread == []


def test_the_code_names_no_action_the_table_lacks():
    """A typo in ``action == "playback.pasue"`` would silently never match."""
    known = {b.action for b in BINDINGS}
    named = {text: where for text, where in _string_constants().items() if ACTION_ID.fullmatch(text)}
    assert {text: where for text, where in named.items() if text not in known} == {}


def test_the_dispatch_tables_are_the_tables_keys():
    from game.ui import timeline, viewer_ui
    from systems.control import camera_control, overlay_control, playback_control
    assert set(camera_control.MOVE_KEYS) == {"W", "A", "S", "D", "Q", "E"}
    assert camera_control.MOVE_KEYS["W"] == (1.0, 0.0, 0.0) and camera_control.ORBIT_KEYS["Q"] == (0.0, -1.0)
    assert camera_control.ZOOM_KEYS == {"W": -1.0, "S": 1.0}
    assert (camera_control.MODE_KEY, camera_control.RESET_KEY, camera_control.FRAME_KEY,
            camera_control.FAST_KEY) == ("C", "R", "F", "SHIFT")
    assert overlay_control.TOGGLES == {"Z": "wireframe", "V": "xray", "K": "weights", "M": "mesh",
                                       "J": "joints", "B": "bones", "N": "names", "X": "axes",
                                       "G": "grid", "U": "hud", "H": "help", "F1": "help",
                                       "F3": "profile"}
    assert overlay_control.SELECT_STEPS == {"PAGEUP": -1, "PAGEDOWN": 1}
    assert set(playback_control.ACTIONS) == {"SPACE", "LEFT", "RIGHT", "UP", "PLUS", "DOWN", "MINUS",
                                             "HOME", "END", "BRACKETLEFT", "BRACKETRIGHT", "L", "P"}
    assert set(timeline.ClipListState.ACTIONS) == {"UP", "DOWN", "PAGEUP", "PAGEDOWN", "HOME", "END",
                                           "RETURN", "ESCAPE"}
    assert viewer_ui.NAVIGATION == {"CTRL+UP": "parent", "CTRL+DOWN": "child", "CTRL+LEFT": "previous",
                                    "CTRL+RIGHT": "next"}
    assert set(viewer_ui.ACTIONS) == {"TAB", "I", "T", "O", "CTRL+E", "CTRL+D", "CTRL+P"}
    from systems.animation import ghosts
    assert ghosts.ACTIONS == {"CTRL+G": "ghosts.toggle", "CTRL+COMMA": "ghosts.fewer",
                              "CTRL+PERIOD": "ghosts.more", "CTRL+BRACKETLEFT": "ghosts.step_down",
                              "CTRL+BRACKETRIGHT": "ghosts.step_up", "CTRL+F": "ghosts.unit"}


# --- every binding does something on a real viewer ------------------------------------------------

def _viewer():
    from game.app.viewer import Viewer
    viewer = Viewer(model_path(MAN), synchronous=True)
    viewer.ui.set_size(800, 600)
    playback = viewer.playback()
    playback.playing = False            # nothing moves by itself
    playback.seconds = 0.5
    viewer.step_once(0.0)
    return viewer


def _state(viewer):
    """Everything a binding may change, as comparable values."""
    cam, playback, ui, store = viewer.camera, viewer.playback(), viewer.ui, viewer.world.store
    return (tuple(np.round(cam.position, 9)), round(cam.yaw, 9), round(cam.pitch, 9),
            round(cam.distance, 9), cam.mode, tuple(np.round(cam.target, 9)),
            dataclasses.astuple(viewer.overlays),
            (playback.clip, round(playback.seconds, 9), playback.speed, playback.playing, playback.loop),
            (store.crossfade, store.in_place), store.ghosts.settings, viewer.crowd_size,
            viewer._loading_path, viewer.status,
            (ui.clip_list.is_open, ui.clip_list.highlight, ui.inspector_shown, ui.trail_shown),
            (ui.curve_view.shown, ui.curve_view.mode, tuple(sorted(ui.curve_view.pins.items())),
             ui.curve_view.window(playback.duration), ui.curve_view.height_share),
            _comparison_state(viewer))


def _comparison_state(viewer):
    comparing = viewer.ui.comparing
    if comparing is None:
        return None
    group = comparing.slot_b.group
    return comparing.mode, comparing.align, tuple(np.round(group.placement[0, :3, 3], 9))


def _select_joint_with(viewer, test):
    tree = viewer.ui.data.tree
    joint = next(int(j) for j in tree.visible if test(tree, int(j)))
    viewer.overlays.selected = tree.position[joint]


def _setup(viewer, action):
    cam = viewer.camera
    if action.startswith("orbit."):
        camera_math.set_mode(cam, "orbit")
    if action in ("camera.reset", "camera.frame"):
        cam.position = np.asarray(cam.position) + 1.0            # away from where they put it
        cam.yaw += 0.3
    if action.startswith("list."):
        ui = viewer.ui
        ui.clip_list.open(2, ui.list_layout.visible)              # room to move either way
    if action == "app.crowd_remove":
        viewer.resize_crowd(11)
    if action == "overlay.weights":
        viewer.ui.user_selected = True             # K shows the selected joint's weights
    if action == "app.dismiss":
        viewer.show_error("an error to dismiss")
    if action in ("app.record", "app.export"):    # no real job here (tests/app/test_viewer.py)
        viewer.jobs.runner = _FinishedProcess
    if action == "retarget.second":                # the motion: the shipped BVH
        viewer.second = str(ROOT / "assets" / "models" / "01_01.bvh")
    if action.startswith("compare."):              # B: the same file (its own model)
        viewer.compare.path = model_path(MAN)
        if action != "compare.toggle":
            viewer.compare.wanted = True
            viewer.compare.load_now()
    if action == "select.parent":
        _select_joint_with(viewer, lambda tree, j: tree.parent[j] >= 0)
    if action == "select.child":
        _select_joint_with(viewer, lambda tree, j: tree.children.get(j))
    if action.endswith("_sibling"):
        _select_joint_with(viewer, lambda tree, j: len(tree.siblings(j)) > 1)


class _FinishedProcess:
    """A recording process that has already succeeded."""

    def __init__(self, command, **kwargs):
        self.command, self.returncode = command, 0

    def poll(self):
        return 0

    def communicate(self):
        return "", ""


WINDOW_ONLY = {"app.quit"}      # the window closes itself (game/app/window.py: QUIT_KEYS)


@pytest.mark.parametrize("action", [b.action for b in KEYS if b.action not in WINDOW_ONLY])
def test_every_key_binding_has_an_effect(action):
    viewer = _viewer()
    try:
        _setup(viewer, action)
        before = _state(viewer)
        keys = bindings.keys_for(action)
        for key in keys:                       # held for one step, then released
            if action == "camera.fast":
                viewer.input.press(bindings.key_for("fly.forward"))
            viewer.input.press(key)
            if action.startswith(("app.", "compare.", "retarget.")):
                viewer.tick(1 / 60)            # the viewer's own keys are read per frame
            else:
                viewer.step_once(1 / 60)
            viewer.input.release_all()
            after = _state(viewer)
            if action == "camera.fast":        # faster than without it
                plain = _viewer()
                plain.input.press(bindings.key_for("fly.forward"))
                plain.step_once(1 / 60)
                moved = np.linalg.norm(np.subtract(after[0], before[0]))
                assert moved > 3 * np.linalg.norm(plain.camera.position - np.array(before[0]))
                plain.close()
            assert after != before, (action, key)
            before = after
    finally:
        viewer.close()


class _FakeWindow:
    """What ViewerWindow uses of a pyglet window (no window is opened)."""

    width, height = 800, 600

    def __init__(self):
        self.closes = 0

    def push_handlers(self, handler):
        pass

    def get_framebuffer_size(self):
        return self.width, self.height

    def close(self):
        self.closes += 1


def _symbols(names):
    """pyglet key symbols whose name (game/app/keymap.py) is one of ``names``."""
    from pyglet.window import key

    from game.app import keymap
    values = {getattr(key, attr) for attr in dir(key) if isinstance(getattr(key, attr), int)}
    return sorted(symbol for symbol in values if keymap.key_name(symbol) in names)


def test_the_quit_key_is_the_windows():
    """The window closes on ``app.quit`` (Esc), except while the clip list is
    open: then the key goes to the list (``list.close``), which it closes."""
    from game.app import screenshot
    screenshot._headless_pyglet()
    from game.app.window import ViewerWindow
    quit_keys = bindings.keys_for("app.quit")
    symbols = _symbols(quit_keys)
    assert symbols
    viewer = _viewer()
    try:
        window = _FakeWindow()
        handlers = ViewerWindow(window, viewer, renderer=None)
        ui = viewer.ui
        for symbol in symbols:
            ui.clip_list.open(0, ui.list_layout.visible)
            handlers.on_key_press(symbol, 0)
            assert window.closes == 0 and viewer.input.pressed == list(quit_keys)
            viewer.step_once(0.0)
            assert not ui.clip_list.is_open and window.closes == 0
        for count, symbol in enumerate(symbols, 1):
            handlers.on_key_press(symbol, 0)
            assert window.closes == count and viewer.input.pressed == []
    finally:
        viewer.close()


def _drag(viewer, button, dx, dy):
    viewer.input.mouse_press(button, 400.0, 300.0)
    viewer.input.mouse_drag({button}, 400.0 + dx, 300.0 + dy, dx, dy)
    viewer.step_once(1 / 60)
    viewer.input.mouse_release(button, 400.0 + dx, 300.0 + dy)


def _lonely_joint(viewer):
    """(x, y, position among the visible joints) of a visible joint of the
    first character, on screen and more than two pick radii from every other
    visible joint (so a click there can only mean it); not the selected one."""
    from game.ui import picking
    layout, cam = viewer.ui.layout, viewer.camera
    view_proj = camera_math.projection_matrix(cam, layout.width / layout.height) @ camera_math.view_matrix(cam)
    visible = viewer.model.skeleton.visible_indices()
    pixels = camera_math.project(view_proj, viewer.ui.group().world[0, visible, :3, 3], layout.width,
                                 layout.height)[:, :2]
    for k in range(1, len(visible)):
        x, y = pixels[k]
        others = np.delete(pixels, k, axis=0)
        if 0 < x < layout.width and 0 < y < layout.height and \
                np.hypot(*(others - pixels[k]).T).min() > 2 * picking.RADIUS_PIXELS:
            return float(x), float(y), k
    pytest.fail("no joint stands alone on screen")


def _mouse_effect(viewer, action):
    """(what the binding should change, after using it) on ``viewer``."""
    cam, ui = viewer.camera, viewer.ui
    button = bindings.keys_for(action)[0]
    layout = ui.layout
    if action == "camera.look":
        before = cam.yaw
        _drag(viewer, button, 40.0, 0.0)
        return before, cam.yaw
    if action in ("camera.orbit", "camera.pan", "camera.zoom"):
        camera_math.set_mode(cam, "orbit")
        before = (cam.yaw, tuple(cam.target), cam.distance)
        if action == "camera.zoom":
            viewer.input.scroll(1.0)
            viewer.step_once(1 / 60)
        else:
            _drag(viewer, button, 40.0, 10.0)
        return before, (cam.yaw, tuple(cam.target), cam.distance)
    if action == "select.pick":
        x, y, picked = _lonely_joint(viewer)
        before = (viewer.overlays.selected, ui.user_selected, ui.inspector_shown)
        assert before == (0, False, False) and picked != 0
        viewer.input.mouse_press(button, x, y)
        viewer.input.mouse_release(button, x, y)
        viewer.step_once(0.0)
        after = (viewer.overlays.selected, ui.user_selected, ui.inspector_shown)
        assert after == (picked, True, True)
        return before, after
    playback = viewer.playback()
    if action.startswith("curves."):
        return _curve_effect(viewer, action)
    before = (playback.seconds, ui.clip_list.is_open)
    if action == "timeline.jump":
        x, y = layout.axis_left + 0.75 * (layout.axis_right - layout.axis_left), layout.bar.y + 5
        assert viewer.ui_press(x, y)
        viewer.ui_release(x, y)
    elif action == "timeline.scrub":
        x, y = layout.axis_left + 1, layout.bar.y + 5
        assert viewer.ui_press(x, y)
        viewer.ui_drag(x + 200, y)
        viewer.ui_release(x + 200, y)
    elif action == "timeline.clip_list":
        assert viewer.ui_press(layout.clip_name.x + 5, layout.clip_name.y + 5)
    return before, (playback.seconds, ui.clip_list.is_open)


def _curve_effect(viewer, action):
    """The curve view's mouse bindings: the wheel zooms its time window, a
    right drag pans it (zoomed in first), a left drag on it scrubs."""
    ui, playback = viewer.ui, viewer.playback()
    ui.curve_view.shown = True
    layout = ui.curve_layout()
    plot = layout.plot
    x, y = plot.x + plot.width / 2, plot.y + plot.height / 2
    if action == "curves.pan":
        assert viewer.ui_wheel(x, y, 3.0)
    before = (ui.curve_view.window(playback.duration), round(playback.seconds, 9))
    if action == "curves.zoom":
        assert viewer.ui_wheel(x, y, 2.0)
    else:
        button = "RIGHT" if action == "curves.pan" else "LEFT"
        assert viewer.ui_press(x, y, button)
        viewer.ui_drag(x - 120, y)
        viewer.ui_release(x - 120, y)
    return before, (ui.curve_view.window(playback.duration), round(playback.seconds, 9))


@pytest.mark.parametrize("action", [b.action for b in MOUSE])
def test_every_mouse_binding_has_an_effect(action):
    viewer = _viewer()
    try:
        before, after = _mouse_effect(viewer, action)
        assert before != after, action
    finally:
        viewer.close()


def test_dropping_a_file_with_shift_compares_with_it():
    viewer = _viewer()
    try:
        other = str(ROOT / "assets" / "models" / "01_01.bvh")
        viewer.input.compare_dropped.append(other)
        viewer.tick(1 / 60)
        assert viewer.compare.path == other and viewer._loading_path is None
        assert viewer.status.startswith("loading 01_01.bvh to compare")
    finally:
        viewer.close()


def test_dropping_a_file_opens_it():
    viewer = _viewer()
    try:
        viewer.input.dropped.append(str(ROOT / "assets" / "models" / "01_01.bvh"))
        viewer.tick(1 / 60)
        assert viewer._loading_path.endswith("01_01.bvh")
    finally:
        viewer.close()
