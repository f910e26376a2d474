"""The window's handlers in game/app/window.py, driven by a fake window and
viewer: what they record into the viewer's InputState.

Positions are framebuffer pixels, deltas window pixels.  pyglet is imported
headless (EGL), as the offscreen render tests do; no window is opened.
"""
import pytest

from components.view.input_state import InputState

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
