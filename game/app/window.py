"""The window: a pyglet loop driving a :class:`game.app.viewer.Viewer`.

Event handlers only record input into the viewer's InputState (keys with
Ctrl as "CTRL+<name>", mouse positions in framebuffer pixels, drag deltas
in window pixels); a left press the viewer's UI claims (``ui_press``) goes
to ``ui_drag`` / ``ui_release`` instead; the quit key (``app.quit`` of
game/ui/bindings.py, Esc) closes the window unless the clip list is open.
The scheduled update runs the fixed steps; on_draw renders.  Imports pyglet's
window and GL: only ``main.py`` in window mode reaches this module.
"""
from __future__ import annotations

import sys
import time

import pyglet

from components.view.input_state import key_with_modifiers
from game.anim.crossfade import DEFAULT_SECONDS as CROSSFADE_SECONDS
from game.app.keymap import key_name
from game.core.errors import DisplayError
from game.ui import bindings

WINDOW_SIZE = (1280, 720)
_BUTTONS = {pyglet.window.mouse.LEFT: "LEFT", pyglet.window.mouse.MIDDLE: "MIDDLE",
            pyglet.window.mouse.RIGHT: "RIGHT"}
QUIT_KEYS = frozenset(bindings.keys_for("app.quit"))
# the button whose presses the viewer's UI may claim (timeline, clip name, clip list)
UI_BUTTONS = frozenset(button for action in ("timeline.jump", "timeline.scrub", "timeline.clip_list")
                       for button in bindings.keys_for(action))


def _button_name(button):
    return _BUTTONS.get(button)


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
    raise DisplayError("window", f"no usable OpenGL configuration ({last})")


class ViewerWindow:
    """Wires window events to the viewer's input state and runs the frame."""

    def __init__(self, window, viewer, renderer):
        self.window, self.viewer, self.renderer = window, viewer, renderer
        self._last = None
        self._ui_captured = False       # a left press the viewer's UI took, until its release
        window.push_handlers(self)

    # --- input: record only
    def _framebuffer(self, x, y):
        """Window coordinates -> framebuffer pixels (HiDPI: the framebuffer is larger)."""
        width, height = self.window.get_framebuffer_size()
        sx = width / self.window.width if self.window.width else 1.0
        sy = height / self.window.height if self.window.height else 1.0
        return x * sx, y * sy

    def on_key_press(self, symbol, modifiers):
        name = key_name(symbol)
        ui = getattr(self.viewer, "ui", None)
        if name in QUIT_KEYS and not (ui is not None and ui.clip_list.is_open):   # Esc closes the list first
            self.window.close()
            return pyglet.event.EVENT_HANDLED
        if name:
            self.viewer.input.press(key_with_modifiers(name, bool(modifiers & pyglet.window.key.MOD_CTRL)))
        return pyglet.event.EVENT_HANDLED

    def on_key_release(self, symbol, modifiers):
        name = key_name(symbol)
        if name:
            self.viewer.input.release(name)      # with and without CTRL+

    def _ui(self, name):
        return getattr(self.viewer, name, None)

    def on_mouse_press(self, x, y, button, modifiers):
        fx, fy = self._framebuffer(x, y)
        if _button_name(button) in UI_BUTTONS:
            ui_press = self._ui("ui_press")
            if ui_press is not None and ui_press(fx, fy):
                self._ui_captured = True            # the timeline has it: no camera, no click
                self.viewer.input.mouse_motion(fx, fy)
                return pyglet.event.EVENT_HANDLED
        name = _button_name(button)
        if name:
            self.viewer.input.mouse_press(name, fx, fy)

    def on_mouse_release(self, x, y, button, modifiers):
        fx, fy = self._framebuffer(x, y)
        if _button_name(button) in UI_BUTTONS and self._ui_captured:
            self._end_ui(fx, fy)
            return pyglet.event.EVENT_HANDLED
        name = _button_name(button)
        if name:
            self.viewer.input.mouse_release(name, fx, fy)

    def on_mouse_drag(self, x, y, dx, dy, buttons, modifiers):
        fx, fy = self._framebuffer(x, y)
        names = {name for button, name in _BUTTONS.items() if buttons & button}
        if self._ui_captured and names & UI_BUTTONS:
            names -= UI_BUTTONS
            ui_drag = self._ui("ui_drag")
            if ui_drag is not None:
                ui_drag(fx, fy)
        self.viewer.input.mouse_drag(names, fx, fy, dx, dy)

    def on_mouse_motion(self, x, y, dx, dy):
        self.viewer.input.mouse_motion(*self._framebuffer(x, y))

    def on_mouse_scroll(self, x, y, scroll_x, scroll_y):
        self.viewer.input.scroll(scroll_y)

    def _end_ui(self, fx, fy):
        self._ui_captured = False
        ui_release = self._ui("ui_release")
        if ui_release is not None:
            ui_release(fx, fy)

    def _lost_focus(self):
        """No stuck keys, buttons or UI drag after alt-tab."""
        if self._ui_captured:
            state = self.viewer.input
            self._end_ui(state.mouse_x or 0.0, state.mouse_y or 0.0)
        self.viewer.input.release_all()

    def on_file_drop(self, x, y, paths):
        self.viewer.input.dropped.extend(paths)

    def on_deactivate(self):
        self._lost_focus()

    def on_hide(self):
        self._lost_focus()

    def on_resize(self, width, height):
        self.viewer.set_viewport(width, height)   # pyglet's own handler still sets the projection

    # --- frame: the fixed steps due, then the picture (pyglet redraws at 60 Hz)
    def on_draw(self):
        now = time.perf_counter()
        self.viewer.tick(0.0 if self._last is None else now - self._last)
        self._last = now
        width, height = self.window.get_framebuffer_size()
        start = time.perf_counter()
        self.renderer.draw(width, height, self.viewer.hud_text(), self.viewer.status, self.viewer.ui)
        self.viewer.render_ms = 1e3 * (time.perf_counter() - start)
        return pyglet.event.EVENT_HANDLED


def run(path: str, clip_key=None, crowd: int = 1, crossfade: float = CROSSFADE_SECONDS,
        select=None) -> int:
    """Open the window on ``path``; return the exit status when it closes."""
    from game.app.viewer import Viewer
    from systems.render.render import RenderSystem
    try:
        window = open_window(f"Skeletal animation viewer - {path}")
    except DisplayError:
        raise
    except Exception as exc:       # NoSuchDisplayException and friends, raised on import
        raise DisplayError("window", f"cannot open a window ({exc}); run it in a desktop "
                         "session (or under Xvfb), or render offscreen with --screenshot") from exc
    viewer = Viewer(path, clip_key, crowd=crowd, crossfade=crossfade, select=select)
    renderer = RenderSystem(viewer.world.store, window)
    handlers = ViewerWindow(window, viewer, renderer)   # pyglet holds handlers weakly: keep it
    pyglet.app.run(1 / 60)
    del handlers
    viewer.close()
    if viewer.error:
        print(f"main.py: error: {viewer.error}", file=sys.stderr)
        return 1
    return 0
