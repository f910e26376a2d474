"""The window's handlers in game/app/window.py, driven by a fake window and
viewer: what they record into the viewer's InputState; then, on a real
headless window and viewer, what happens when a callback raises (logged,
shown, on stderr, the model keeps playing) and the title after a drop.

Positions are framebuffer pixels, deltas window pixels.  pyglet is imported
headless (EGL), as the offscreen render tests do; the X11 window itself is
tested in tests/app/test_xdnd.py.
"""
import os

import pytest

from components.view.input_state import InputState

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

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
    """Takes left presses below y = 50 framebuffer pixels (and right ones
    there too: the curve view's pan)."""

    def __init__(self):
        super().__init__()
        self.calls = []

    def ui_press(self, x, y, button="LEFT"):
        self.calls.append(("press", x, y) if button == "LEFT" else ("press", x, y, button))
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


# --- errors of the callbacks, the title (a real headless window and viewer) ------------

BOXING = os.path.join(ROOT, "assets", "models", "Boxing_Toes.bvh")


class FakeClock:
    """Seconds advancing 1/60 per reading (the window reads it once a frame)."""

    def __init__(self):
        self.now = 0.0

    def __call__(self):
        self.now += 1.0 / 60.0
        return self.now


@pytest.fixture(scope="module")
def offscreen(app):
    from game.app import screenshot
    win = screenshot.offscreen_window(320, 240)
    win._enable_event_queue = False       # events dispatched at once, as in pyglet.app.run
    yield win
    win.close()


@pytest.fixture
def running(app, offscreen, tmp_path, monkeypatch):
    """(handlers, viewer): the real viewer on Boxing_Toes.bvh in the headless
    window, errors to stderr, the log in ``tmp_path/log``."""
    from game.app.viewer import Viewer
    from systems.render.render import RenderSystem
    monkeypatch.setenv("VIEWER_LOG_DIR", str(tmp_path / "log"))
    viewer = Viewer(BOXING, synchronous=True)
    viewer.on_error = app._to_stderr
    handlers = app.ViewerWindow(offscreen, viewer, RenderSystem(viewer.world.store, offscreen),
                                clock=FakeClock())
    yield handlers, viewer
    offscreen.remove_handlers(handlers)
    viewer.close()


def test_a_handler_that_raises_is_logged_shown_and_the_model_keeps_playing(app, running, tmp_path,
                                                                          capsys):
    import pyglet
    handlers, viewer = running
    handlers.window.dispatch_event("on_draw")
    seconds = viewer.playback().seconds

    def broken(name):
        raise RuntimeError("boom in press")
    viewer.input.press = broken
    handlers.window.dispatch_event("on_key_press", pyglet.window.key.W, 0)     # through pyglet: no raise
    log = tmp_path / "log" / "viewer.log"
    line = f"window: on_key_press: internal error: RuntimeError: boom in press (traceback in {log})"
    assert viewer.status == f"error: {line}"
    assert capsys.readouterr().err == f"main.py: error: {line}\n"           # at once
    text = log.read_text()
    assert "Traceback (most recent call last)" in text and "in on_key_press" in text
    assert "RuntimeError: boom in press" in text
    for _ in range(3):
        handlers.window.dispatch_event("on_draw")
    assert viewer.playback().seconds == pytest.approx(seconds + 3 / 60)      # still playing
    assert viewer.status == f"error: {line}"                               # still shown
    handlers.window.dispatch_event("on_key_press", pyglet.window.key.W, 0)   # the same again:
    assert capsys.readouterr().err == "" and log.read_text() == text         # logged once


def test_a_broken_frame_is_reported_once_and_the_next_frame_runs(app, running, tmp_path, capsys):
    handlers, viewer = running
    draw, calls = handlers.renderer.draw, []

    def once_broken(*args):
        calls.append(len(calls))
        if len(calls) == 1:
            raise ValueError("bad frame")
        return draw(*args)
    handlers.renderer.draw = once_broken
    seconds = viewer.playback().seconds
    handlers.window.dispatch_event("on_draw")
    handlers.window.dispatch_event("on_draw")
    assert calls == [0, 1] and viewer.playback().seconds > seconds
    assert viewer.status.startswith("error: window: on_draw: internal error: ValueError: bad frame")
    assert "ValueError: bad frame" in (tmp_path / "log" / "viewer.log").read_text()


def test_the_title_names_the_file_once_a_drop_loads(app, running, monkeypatch):
    """(The headless window has no title: its set_caption is recorded here;
    the X11 title is read back in tests/app/test_xdnd.py.)"""
    handlers, viewer = running
    titles = []
    monkeypatch.setattr(handlers.window, "set_caption", titles.append)
    other = os.path.join(ROOT, "assets", "models", "01_01.bvh")
    handlers.window.dispatch_event("on_draw")
    assert titles == [app.caption(BOXING)]
    handlers.window.dispatch_event("on_file_drop", 10, 10, [other])
    handlers.window.dispatch_event("on_draw")                    # starts loading it
    assert titles == [app.caption(BOXING)]                      # not open yet
    viewer._future.result(timeout=120)
    handlers.window.dispatch_event("on_draw")
    handlers.window.dispatch_event("on_draw")
    assert viewer.path == other and titles == [app.caption(BOXING), app.caption(other)]
    assert app.caption(other) == "Skeletal animation viewer - " + other


def test_pyglets_own_handlers_are_guarded_once_reported(app):
    """GuardedWindow: an error of a handler pyglet calls (not ours) is
    reported; without ``report`` it propagates as in pyglet."""
    import pyglet
    win = app.GuardedWindow(64, 48, visible=False)
    win._enable_event_queue = False
    try:
        def broken_resize(width, height):
            raise KeyError("pyglet's")
        win.push_handlers(on_resize=broken_resize)
        with pytest.raises(KeyError):
            win.dispatch_event("on_resize", 64, 48)
        reports = []
        win.report = lambda where, exc: reports.append((where, type(exc).__name__))
        win.dispatch_event("on_resize", 64, 48)
        assert reports == [("pyglet on_resize", "KeyError")]
        assert isinstance(win, pyglet.window.Window)
    finally:
        win.close()
