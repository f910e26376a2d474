"""InputState recording (keys with Ctrl, drags, wheel, clicks) and the
window's handlers in game/app/window.py, driven by a fake window and viewer.

Positions are framebuffer pixels, deltas window pixels (see the
components/view/input_state.py docstring).  The handler tests import pyglet
headless (EGL), as the offscreen render tests do; no window is opened.
"""
import math

import pytest

from components.view.input_state import CLICK_SLOP_PIXELS, InputState, bare_key, key_with_modifiers

# --- keys -------------------------------------------------------------------

def test_key_with_modifiers():
    assert key_with_modifiers("UP", False) == "UP"
    assert key_with_modifiers("UP", True) == "CTRL+UP"
    assert key_with_modifiers("SHIFT", True) == "SHIFT"
    assert key_with_modifiers("CTRL+UP", True) == "CTRL+UP"
    assert bare_key("CTRL+UP") == "UP" and bare_key("UP") == "UP"


def test_release_frees_both_names():
    state = InputState()
    state.press("CTRL+UP")
    state.press("W")
    state.release("UP")                 # Ctrl was let go first
    assert state.held == {"W"} and state.pressed == ["CTRL+UP", "W"]
    state.press("UP")
    state.release("CTRL+UP")
    assert state.held == {"W"}


# --- mouse ------------------------------------------------------------------

def test_left_click_within_the_slop_records_the_press_position_and_no_orbit():
    state = InputState()
    state.mouse_press("LEFT", 100.0, 50.0)
    assert state.orbit_active
    state.mouse_drag({"LEFT"}, 102.0, 51.0, 2.0, 1.0)
    state.mouse_drag({"LEFT"}, 101.0, 52.0, -1.0, 1.0)      # 2.24 + 1.41 px travelled
    state.mouse_release("LEFT", 101.0, 52.0)
    assert state.clicks == [(100.0, 50.0)]
    assert (state.orbit_dx, state.orbit_dy, state.orbit_active) == (0.0, 0.0, False)


def test_left_drag_past_the_slop_orbits_by_all_of_it_and_is_no_click():
    state = InputState()
    state.mouse_press("LEFT", 10.0, 10.0)
    state.mouse_drag({"LEFT"}, 13.0, 10.0, 3.0, 0.0)
    assert state.orbit_dx == 0.0                             # held back
    state.mouse_drag({"LEFT"}, 16.0, 12.0, 3.0, 2.0)        # past 4 px: delivered with the held-back part
    assert (state.orbit_dx, state.orbit_dy) == (6.0, 2.0)
    state.mouse_drag({"LEFT"}, 15.0, 12.0, -1.0, 0.0)
    state.mouse_release("LEFT", 15.0, 12.0)
    assert (state.orbit_dx, state.orbit_dy) == (5.0, 2.0)
    assert state.clicks == []
    assert CLICK_SLOP_PIXELS == 4.0


def test_a_drag_that_comes_back_is_still_a_drag():
    state = InputState()
    state.mouse_press("LEFT", 0.0, 0.0)
    state.mouse_drag({"LEFT"}, 5.0, 0.0, 5.0, 0.0)
    state.mouse_drag({"LEFT"}, 0.0, 0.0, -5.0, 0.0)
    state.mouse_release("LEFT", 0.0, 0.0)
    assert state.clicks == [] and state.orbit_dx == 0.0


def test_middle_and_right_drags():
    state = InputState()
    state.mouse_press("MIDDLE", 0, 0)
    state.mouse_press("RIGHT", 0, 0)
    state.mouse_drag({"MIDDLE", "RIGHT"}, 3, 4, 3.0, 4.0)
    state.mouse_drag({"MIDDLE"}, 5, 4, 2.0, 0.0)
    assert (state.pan_dx, state.pan_dy, state.look_dx, state.look_dy) == (5.0, 4.0, 3.0, 4.0)
    state.mouse_release("MIDDLE", 5, 4)
    state.mouse_release("RIGHT", 5, 4)
    assert not (state.pan_active or state.look_active)
    assert state.clicks == [] and state.orbit_dx == 0.0


def test_drags_without_their_press_are_ignored():
    state = InputState()
    state.mouse_drag({"LEFT", "MIDDLE", "RIGHT"}, 9, 9, 30.0, 30.0)      # e.g. the press went to the UI
    state.mouse_drag({"LEFT"}, 9, 9, math.nan, 1.0)
    assert (state.orbit_dx, state.pan_dx, state.look_dx) == (0.0, 0.0, 0.0)
    assert (state.mouse_x, state.mouse_y) == (9.0, 9.0)


def test_scroll_and_mouse_position():
    state = InputState()
    assert state.mouse_x is None and state.mouse_y is None
    state.scroll(1.0)
    state.scroll(2.5)
    state.scroll(math.inf)
    state.mouse_motion(12, 34)
    assert state.scroll_y == 3.5 and (state.mouse_x, state.mouse_y) == (12.0, 34.0)


def busy_state():
    state = InputState()
    state.press("W")
    state.mouse_press("MIDDLE", 0, 0)
    state.mouse_press("RIGHT", 0, 0)
    state.mouse_drag({"MIDDLE", "RIGHT"}, 1, 1, 1.0, 1.0)
    state.mouse_press("LEFT", 7, 8)
    state.mouse_release("LEFT", 7, 8)                # a click
    state.mouse_press("LEFT", 0, 0)
    state.mouse_drag({"LEFT"}, 9, 0, 9.0, 0.0)
    state.scroll(2.0)
    return state


def test_end_step_clears_the_events_but_not_what_is_held():
    state = busy_state()
    state.end_step()
    assert (state.pressed, state.clicks, state.scroll_y) == ([], [], 0.0)
    assert (state.look_dx, state.look_dy, state.orbit_dx, state.orbit_dy, state.pan_dx, state.pan_dy) == (0,) * 6
    assert state.held == {"W"} and state.orbit_active and state.pan_active and state.look_active
    state.mouse_drag({"LEFT"}, 10, 0, 1.0, 0.0)      # the drag goes on
    assert state.orbit_dx == 1.0


def test_release_all_forgets_buttons_but_keeps_finished_events():
    state = busy_state()
    state.mouse_press("LEFT", 3, 3)                  # pending click candidate
    state.release_all()
    assert state.held == set() and not (state.orbit_active or state.pan_active or state.look_active)
    assert (state.look_dx, state.orbit_dx, state.pan_dx) == (0, 0, 0)
    assert state.clicks == [(7.0, 8.0)] and state.scroll_y == 2.0 and state.pressed == ["W"]
    state.mouse_release("LEFT", 3, 3)               # the release after focus came back: no click
    assert state.clicks == [(7.0, 8.0)]


# --- the window's handlers --------------------------------------------------

@pytest.fixture(scope="module")
def app():
    from game.app import screenshot
    screenshot._headless_pyglet()
    from game.app import window as module
    return module


class FakeWindow:
    def __init__(self, size=(640, 360), framebuffer=(1280, 720)):
        self.width, self.height = size
        self.framebuffer = framebuffer
        self.handlers = []
        self.closed = False

    def push_handlers(self, handler):
        self.handlers.append(handler)

    def get_framebuffer_size(self):
        return self.framebuffer

    def close(self):
        self.closed = True


class FakeViewer:
    def __init__(self):
        self.input = InputState()


class TimelineViewer(FakeViewer):
    """Takes left presses below y = 50 framebuffer pixels."""

    def __init__(self):
        super().__init__()
        self.calls = []

    def ui_press(self, x, y):
        self.calls.append(("press", x, y))
        return y < 50

    def ui_drag(self, x, y):
        self.calls.append(("drag", x, y))

    def ui_release(self, x, y):
        self.calls.append(("release", x, y))


def window_for(app, viewer, **window):
    win = FakeWindow(**window)
    return app.ViewerWindow(win, viewer, renderer=None), win


def test_hidpi_click_is_in_framebuffer_pixels(app):
    import pyglet
    viewer = FakeViewer()
    handlers, win = window_for(app, viewer)
    assert win.handlers == [handlers]
    left = pyglet.window.mouse.LEFT
    handlers.on_mouse_press(100, 50, left, 0)
    handlers.on_mouse_drag(101, 50, 1, 0, left, 0)
    handlers.on_mouse_release(101, 50, left, 0)
    assert viewer.input.clicks == [(200.0, 100.0)]
    assert (viewer.input.mouse_x, viewer.input.mouse_y) == (202.0, 100.0)
    handlers.on_mouse_motion(10, 20, 1, 1)
    assert (viewer.input.mouse_x, viewer.input.mouse_y) == (20.0, 40.0)


def test_drags_scroll_and_buttons(app):
    import pyglet
    mouse = pyglet.window.mouse
    viewer = FakeViewer()
    handlers, _ = window_for(app, viewer, framebuffer=(640, 360))
    handlers.on_mouse_press(10, 10, mouse.MIDDLE, 0)
    handlers.on_mouse_press(10, 10, mouse.RIGHT, 0)
    handlers.on_mouse_press(10, 10, mouse.LEFT, 0)
    handlers.on_mouse_drag(20, 15, 10, 5, mouse.LEFT | mouse.MIDDLE | mouse.RIGHT, 0)
    handlers.on_mouse_scroll(20, 15, 0, -2)
    state = viewer.input
    assert (state.orbit_dx, state.pan_dx, state.look_dx, state.scroll_y) == (10, 10, 10, -2)
    handlers.on_deactivate()
    assert not (state.orbit_active or state.pan_active or state.look_active)


def test_a_press_the_ui_takes_goes_to_the_ui_only(app):
    import pyglet
    left = pyglet.window.mouse.LEFT
    viewer = TimelineViewer()
    handlers, _ = window_for(app, viewer)
    handlers.on_mouse_press(100, 10, left, 0)          # framebuffer y 20: the timeline
    handlers.on_mouse_drag(140, 12, 40, 2, left, 0)
    handlers.on_mouse_release(140, 12, left, 0)
    assert viewer.calls == [("press", 200.0, 20.0), ("drag", 280.0, 24.0), ("release", 280.0, 24.0)]
    state = viewer.input
    assert state.clicks == [] and state.orbit_dx == 0.0 and not state.orbit_active
    handlers.on_mouse_press(100, 100, left, 0)         # above the timeline: the camera's
    handlers.on_mouse_release(100, 100, left, 0)
    assert viewer.calls[-1] == ("press", 200.0, 200.0) and state.clicks == [(200.0, 200.0)]


def test_losing_focus_ends_a_ui_drag(app):
    import pyglet
    viewer = TimelineViewer()
    handlers, _ = window_for(app, viewer)
    handlers.on_mouse_press(10, 10, pyglet.window.mouse.LEFT, 0)
    handlers.on_deactivate()
    assert viewer.calls[-1] == ("release", 20.0, 20.0)
    handlers.on_mouse_release(10, 10, pyglet.window.mouse.LEFT, 0)     # nothing is stuck
    assert viewer.calls[-1] == ("release", 20.0, 20.0) and viewer.input.clicks == []


def test_keys_with_ctrl_and_the_extra_names(app):
    import pyglet
    key = pyglet.window.key
    viewer = FakeViewer()
    handlers, win = window_for(app, viewer)
    handlers.on_key_press(key.UP, key.MOD_CTRL)
    handlers.on_key_press(key.W, 0)
    handlers.on_key_press(key.LSHIFT, key.MOD_CTRL)
    for symbol in (key.TAB, key.RETURN, key.NUM_ENTER, key.C, key.I, key.T, key.Y, key.O):
        handlers.on_key_press(symbol, 0)
    assert viewer.input.pressed == ["CTRL+UP", "W", "SHIFT", "TAB", "RETURN", "RETURN", "C", "I", "T", "Y", "O"]
    handlers.on_key_release(key.UP, 0)                 # Ctrl already up
    assert "CTRL+UP" not in viewer.input.held
    handlers.on_key_press(key.ESCAPE, key.MOD_CTRL)
    assert win.closed
