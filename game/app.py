"""The window: a pyglet loop driving a :class:`game.viewer.Viewer`.

Event handlers only record input into the viewer's InputState; the
scheduled update runs the fixed steps; on_draw renders.  Imports pyglet's
window and GL: only ``main.py`` in window mode reaches this module.
"""
from __future__ import annotations

import sys
import time

import pyglet

from game.errors import ModelError
from game.keymap import key_name

WINDOW_SIZE = (1280, 720)


def _config():
    colour = dict(red_size=8, green_size=8, blue_size=8, alpha_size=8)
    for config in (pyglet.gl.Config(double_buffer=True, depth_size=24, samples=4, sample_buffers=1, **colour),
                   pyglet.gl.Config(double_buffer=True, depth_size=24, **colour),
                   pyglet.gl.Config(double_buffer=True, depth_size=16)):
        yield config


def open_window(caption: str, size=WINDOW_SIZE, visible: bool = True) -> pyglet.window.Window:
    """A resizable window with a depth buffer (multisampled where available)."""
    last = None
    for config in _config():
        try:
            return pyglet.window.Window(size[0], size[1], caption=caption, resizable=True,
                                        visible=visible, config=config, file_drops=True)
        except pyglet.window.NoSuchConfigException as exc:
            last = exc
    raise ModelError("window", f"no usable OpenGL configuration ({last})")


class ViewerWindow:
    """Wires window events to the viewer's input state and runs the frame."""

    def __init__(self, window, viewer, renderer):
        self.window, self.viewer, self.renderer = window, viewer, renderer
        window.push_handlers(self)
        self._last = None

    # --- input: record only
    def on_key_press(self, symbol, modifiers):
        name = key_name(symbol)
        if name == "ESCAPE":
            self.window.close()
            return pyglet.event.EVENT_HANDLED
        if name:
            self.viewer.input.press(name)
        return pyglet.event.EVENT_HANDLED

    def on_key_release(self, symbol, modifiers):
        name = key_name(symbol)
        if name:
            self.viewer.input.release(name)

    def on_mouse_press(self, x, y, button, modifiers):
        if button == pyglet.window.mouse.RIGHT:
            self.viewer.input.look_active = True

    def on_mouse_release(self, x, y, button, modifiers):
        if button == pyglet.window.mouse.RIGHT:
            self.viewer.input.look_active = False

    def on_mouse_drag(self, x, y, dx, dy, buttons, modifiers):
        if buttons & pyglet.window.mouse.RIGHT and self.viewer.input.look_active:
            self.viewer.input.look_dx += dx
            self.viewer.input.look_dy += dy

    def on_file_drop(self, x, y, paths):
        self.viewer.input.dropped.extend(paths)

    def on_deactivate(self):
        self.viewer.input.release_all()      # no stuck keys or mouse look after alt-tab

    def on_hide(self):
        self.viewer.input.release_all()

    def on_resize(self, width, height):
        self.viewer.set_viewport(width, height)   # pyglet's own handler still sets the projection

    # --- frame: the fixed steps due, then the picture (pyglet redraws at 60 Hz)
    def on_draw(self):
        now = time.perf_counter()
        self.viewer.tick(0.0 if self._last is None else now - self._last)
        self._last = now
        width, height = self.window.get_framebuffer_size()
        start = time.perf_counter()
        self.renderer.draw(width, height, self.viewer.hud_text(), self.viewer.status)
        self.viewer.render_ms = 1e3 * (time.perf_counter() - start)
        return pyglet.event.EVENT_HANDLED


def run(path: str, clip_key=None, crowd: int = 1) -> int:
    """Open the window on ``path``; return the exit status when it closes."""
    from game.viewer import Viewer
    from systems.render import RenderSystem
    try:
        window = open_window(f"Skeletal animation viewer - {path}")
    except ModelError:
        raise
    except Exception as exc:       # NoSuchDisplayException and friends, raised on import
        raise ModelError("window", f"cannot open a window ({exc}); run it in a desktop "
                         "session (or under Xvfb), or render offscreen with --screenshot") from exc
    viewer = Viewer(path, clip_key, crowd=crowd)
    renderer = RenderSystem(viewer.world.store)
    handlers = ViewerWindow(window, viewer, renderer)   # pyglet holds handlers weakly: keep it
    pyglet.app.run(1 / 60)
    del handlers
    viewer.close()
    if viewer.error:
        print(f"main.py: error: {viewer.error}", file=sys.stderr)
        return 1
    return 0
