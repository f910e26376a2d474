"""The window: a pyglet loop driving a :class:`game.app.viewer.Viewer`.

Event handlers only record input into the viewer's InputState (keys with
Ctrl as "CTRL+<name>", mouse positions in framebuffer pixels, drag deltas
in window pixels); a left press the viewer's UI claims (``ui_press``) goes
to ``ui_drag`` / ``ui_release`` instead; the quit key (``app.quit`` of
game/ui/bindings.py, Esc) closes the window unless the clip list is open.
on_draw runs the fixed steps due and renders; the title names the open file
(it follows ``viewer.path``: a dropped file that loads renames the window).

No callback's error ends the program: each handler here is ``_guarded``
and the pyglet window (:class:`GuardedWindow`) guards pyglet's own event
handling too; an error is logged with its traceback (game/app/crash_log.py),
shown in the window as one line naming the log, and printed to stderr at
once, and the model keeps playing.  Imports pyglet's window and GL: only
``main.py`` in window mode reaches this module.
"""
from __future__ import annotations

import functools
import sys
import time

import pyglet

from components.view.input_state import key_with_modifiers
from game.anim.crossfade import DEFAULT_SECONDS as CROSSFADE_SECONDS
from game.app import crash_log
from game.app.keymap import key_name
from game.core.errors import DisplayError
from game.ui import bindings

WINDOW_SIZE = (1280, 720)
TITLE = "Skeletal animation viewer"
_BUTTONS = {pyglet.window.mouse.LEFT: "LEFT", pyglet.window.mouse.MIDDLE: "MIDDLE",
            pyglet.window.mouse.RIGHT: "RIGHT"}
QUIT_KEYS = frozenset(bindings.keys_for("app.quit"))
# the buttons whose presses the viewer's UI may claim (timeline, clip name, clip list, curve view)
UI_BUTTONS = frozenset(button for action in ("timeline.jump", "timeline.scrub", "timeline.clip_list",
                                             "curves.scrub", "curves.pan")
                       for button in bindings.keys_for(action))


def _button_name(button):
    return _BUTTONS.get(button)


def caption(path: str) -> str:
    """The window's title for the open file ``path`` (as given)."""
    return f"{TITLE} - {path}"


def _guarded(handler):
    """``handler`` (a ViewerWindow callback) with its exceptions reported
    (``self.report``) instead of ending pyglet's loop; after one, it returns
    EVENT_HANDLED (on_resize: None, so pyglet's own projection still runs)."""
    fallback = None if handler.__name__ == "on_resize" else pyglet.event.EVENT_HANDLED

    @functools.wraps(handler)
    def guarded(self, *args):
        try:
            return handler(self, *args)
        except Exception as exc:
            self.report(handler.__name__, exc)
            return fallback
    return guarded


class GuardedWindow(pyglet.window.Window):
    """pyglet's window whose event handling never raises once ``report``
    (``report(where, exc)``) is set: pyglet's own handlers of X events
    (``dispatch_platform_event``) and of window events (``dispatch_event``:
    on_draw, on_resize, ...) report their errors instead.  Without ``report``
    errors propagate as in pyglet."""

    report = None

    def _guard(self, where, call, *args):
        if self.report is None:
            return call(*args)
        try:
            return call(*args)
        except Exception as exc:
            self.report(where, exc)
            return None

    def dispatch_event(self, *args):
        return self._guard(f"pyglet {args[0] if args else 'event'}", super().dispatch_event, *args)

    def dispatch_platform_event(self, e):
        return self._guard("pyglet X event", super().dispatch_platform_event, e)

    def dispatch_platform_event_view(self, e):
        return self._guard("pyglet X event", super().dispatch_platform_event_view, e)

    def _event_drag_enter(self, ev) -> None:
        """XdndEnter, for pyglet 2.1.19 (window/xlib/__init__.py), whose own
        handler raises TypeError when the drag source offers three or fewer
        types (it adds a ctypes array to an int, then would XFree the event's
        own memory).  The types are the message's ``l[2..4]`` (0: none) or,
        when bit 0 of ``l[1]`` is set, the source's XdndTypeList property;
        text/uri-list among them makes the drop acceptable.  X11 only."""
        from pyglet.window.xlib import XDND_VERSION
        data = ev.xclient.data.l
        self._xdnd_source = data[0]
        self._xdnd_version = data[1] >> 24
        self._xdnd_format = None
        if self._xdnd_version > XDND_VERSION:
            return
        types = self._xdnd_type_list() if data[1] & 1 else [data[2], data[3], data[4]]
        if self._xdnd_atoms["text/uri-list"] in types:
            self._xdnd_format = self._xdnd_atoms["text/uri-list"]

    def _event_drag_drop(self, ev) -> None:
        """XdndDrop, for pyglet 2.1.19, whose own handler raises TypeError on
        a drop offering no file (no text/uri-list: it puts None into its
        XdndFinished) and on a drop without XdndEnter.  Such a drop is
        refused (XdndFinished: not accepted); a file drop is pyglet's."""
        from pyglet.window.xlib import XDND_VERSION
        version = self._xdnd_version
        if version is None or version > XDND_VERSION:
            return
        if self._xdnd_format or version < 2:
            super()._event_drag_drop(ev)
            return
        from ctypes import POINTER, byref, cast

        from pyglet.libs.x11 import xlib
        finished = xlib.XEvent()
        finished.xclient.type = xlib.ClientMessage
        finished.xclient.message_type = self._xdnd_atoms["XdndFinished"]
        finished.xclient.display = cast(self._x_display, POINTER(xlib.Display))
        finished.xclient.window = self._window
        finished.xclient.format = 32
        finished.xclient.data.l[0] = self._window        # l[1], l[2] = 0: refused, no action
        xlib.XSendEvent(self._x_display, self._xdnd_source, False, xlib.NoEventMask, byref(finished))
        xlib.XFlush(self._x_display)

    def _xdnd_type_list(self) -> list[int]:
        """The atoms of the drag source's XdndTypeList property (X11 only)."""
        from ctypes import POINTER, cast

        from pyglet.libs.x11 import xlib
        from pyglet.window.xlib import XA_ATOM
        data, count, _ = self.get_single_property(self._xdnd_source, self._xdnd_atoms["XdndTypeList"],
                                                  XA_ATOM)
        if not data:
            return []
        try:
            atoms = cast(data, POINTER(xlib.Atom))
            return [atoms[k] for k in range(count)]
        finally:
            xlib.XFree(data)


def _config():
    colour = dict(red_size=8, green_size=8, blue_size=8, alpha_size=8)
    for config in (pyglet.gl.Config(double_buffer=True, depth_size=24, samples=4, sample_buffers=1, **colour),
                   pyglet.gl.Config(double_buffer=True, depth_size=24, **colour),
                   pyglet.gl.Config(double_buffer=True, depth_size=16)):
        yield config


def open_window(caption: str, size=WINDOW_SIZE, visible: bool = True) -> GuardedWindow:
    """A resizable window with a depth buffer (multisampled where available)."""
    last = None
    for config in _config():
        try:
            return GuardedWindow(size[0], size[1], caption=caption, resizable=True,
                                 visible=visible, config=config, file_drops=True)
        except pyglet.window.NoSuchConfigException as exc:
            last = exc
    raise DisplayError("window", f"no usable OpenGL configuration ({last})")


class ViewerWindow:
    """Wires window events to the viewer's input state and runs the frame.

    ``clock()``: seconds, read once a frame (the tests pass a fake one).
    Errors of the handlers (and, on a :class:`GuardedWindow`, of pyglet's)
    go to :meth:`report`.
    """

    def __init__(self, window, viewer, renderer, clock=time.perf_counter):
        self.window, self.viewer, self.renderer = window, viewer, renderer
        self.clock = clock
        self._last = None
        self._ui_captured = None        # the button of a press the viewer's UI took, until its release
        self._titled = None             # the path the title names
        self._reported = set()          # (where, type, message) already logged
        window.report = self.report
        window.push_handlers(self)

    def report(self, where: str, exc: Exception) -> None:
        """A callback raised ``exc``: log its traceback, show one line naming
        the log (the viewer prints it to stderr).  The same error again (a
        broken on_draw, every frame) is logged and shown once."""
        key = (where, type(exc).__name__, str(exc))
        if key in self._reported:
            return
        self._reported.add(key)
        line = crash_log.record(f"window: {where}", exc)
        try:
            self.viewer.show_error(line)
        except Exception:               # not even that: stderr still gets it
            _to_stderr(line)

    # --- input: record only
    def _framebuffer(self, x, y):
        """Window coordinates -> framebuffer pixels (HiDPI: the framebuffer is larger)."""
        width, height = self.window.get_framebuffer_size()
        sx = width / self.window.width if self.window.width else 1.0
        sy = height / self.window.height if self.window.height else 1.0
        return x * sx, y * sy

    @_guarded
    def on_key_press(self, symbol, modifiers):
        name = key_name(symbol)
        ui = getattr(self.viewer, "ui", None)
        if name in QUIT_KEYS and not (ui is not None and ui.clip_list.is_open):   # Esc closes the list first
            self.window.close()
            return pyglet.event.EVENT_HANDLED
        if name:
            self.viewer.input.press(key_with_modifiers(name, bool(modifiers & pyglet.window.key.MOD_CTRL)))
        return pyglet.event.EVENT_HANDLED

    @_guarded
    def on_key_release(self, symbol, modifiers):
        name = key_name(symbol)
        if name:
            self.viewer.input.release(name)      # with and without CTRL+

    def _ui(self, name):
        return getattr(self.viewer, name, None)

    @_guarded
    def on_mouse_press(self, x, y, button, modifiers):
        fx, fy = self._framebuffer(x, y)
        if _button_name(button) in UI_BUTTONS and self._ui_captured is None:
            ui_press = self._ui("ui_press")
            if ui_press is not None and ui_press(fx, fy, _button_name(button)):
                self._ui_captured = _button_name(button)   # the UI has it: no camera, no click
                self.viewer.input.mouse_motion(fx, fy)
                return pyglet.event.EVENT_HANDLED
        name = _button_name(button)
        if name:
            self.viewer.input.mouse_press(name, fx, fy)

    @_guarded
    def on_mouse_release(self, x, y, button, modifiers):
        fx, fy = self._framebuffer(x, y)
        if self._ui_captured is not None and _button_name(button) == self._ui_captured:
            self._end_ui(fx, fy)
            return pyglet.event.EVENT_HANDLED
        name = _button_name(button)
        if name:
            self.viewer.input.mouse_release(name, fx, fy)

    @_guarded
    def on_mouse_drag(self, x, y, dx, dy, buttons, modifiers):
        fx, fy = self._framebuffer(x, y)
        names = {name for button, name in _BUTTONS.items() if buttons & button}
        if self._ui_captured in names:
            names -= {self._ui_captured}
            ui_drag = self._ui("ui_drag")
            if ui_drag is not None:
                ui_drag(fx, fy)
        self.viewer.input.mouse_drag(names, fx, fy, dx, dy)

    @_guarded
    def on_mouse_motion(self, x, y, dx, dy):
        self.viewer.input.mouse_motion(*self._framebuffer(x, y))

    @_guarded
    def on_mouse_scroll(self, x, y, scroll_x, scroll_y):
        ui_wheel = self._ui("ui_wheel")
        if ui_wheel is not None and ui_wheel(*self._framebuffer(x, y), scroll_y):
            return pyglet.event.EVENT_HANDLED        # the curve view zoomed
        self.viewer.input.scroll(scroll_y)

    def _end_ui(self, fx, fy):
        self._ui_captured = None
        ui_release = self._ui("ui_release")
        if ui_release is not None:
            ui_release(fx, fy)

    def _lost_focus(self):
        """No stuck keys, buttons or UI drag after alt-tab."""
        if self._ui_captured is not None:
            state = self.viewer.input
            self._end_ui(state.mouse_x or 0.0, state.mouse_y or 0.0)
        self.viewer.input.release_all()

    @_guarded
    def on_file_drop(self, x, y, paths):
        """A drop opens the file; with Shift held (``compare.open``) it is B of
        the comparison, with Ctrl held (``retarget.open``) a motion to retarget."""
        state = self.viewer.input
        shift, ctrl = self._modifiers_held()
        if shift:
            state.compare_dropped.extend(paths)
        elif ctrl:
            state.retarget_dropped.extend(paths)
        else:
            state.dropped.extend(paths)

    def _modifiers_held(self) -> tuple[bool, bool]:
        """(Shift, Ctrl) down now: as the window's key events say or, on X11
        (where the drag source has the keyboard during a drop), as the
        pointer's modifier mask says."""
        held = self.viewer.input.held
        shift, ctrl = "SHIFT" in held, any(k.startswith("CTRL") for k in held)
        display, window = getattr(self, "_x_display", None), getattr(self, "_window", None)
        if shift or ctrl or display is None or window is None:
            return shift, ctrl
        from ctypes import byref, c_int, c_uint, c_ulong

        from pyglet.libs.x11 import xlib
        root, child, mask = c_ulong(), c_ulong(), c_uint()
        numbers = [c_int() for _ in range(4)]
        found = xlib.XQueryPointer(display, window, byref(root), byref(child),
                                   *(byref(n) for n in numbers), byref(mask))
        if not found:
            return False, False
        return bool(mask.value & xlib.ShiftMask), bool(mask.value & xlib.ControlMask)

    @_guarded
    def on_deactivate(self):
        self._lost_focus()

    @_guarded
    def on_hide(self):
        self._lost_focus()

    @_guarded
    def on_resize(self, width, height):
        self.viewer.set_viewport(width, height)   # pyglet's own handler still sets the projection

    # --- frame: the fixed steps due, then the picture (pyglet redraws at 60 Hz)
    @_guarded
    def on_draw(self):
        now = self.clock()
        elapsed, self._last = 0.0 if self._last is None else now - self._last, now
        self.viewer.tick(elapsed)
        self._retitle()
        width, height = self.window.get_framebuffer_size()
        start = time.perf_counter()
        self.renderer.draw(width, height, self.viewer.hud_text(), self.viewer.status, self.viewer.ui,
                           self.viewer.profile_text())
        self.viewer.render_ms = 1e3 * (time.perf_counter() - start)
        drawn = self._ui("frame_drawn")          # the start-up trace (game/app/startup_trace.py)
        if drawn is not None:
            drawn()
        return pyglet.event.EVENT_HANDLED

    def _retitle(self) -> None:
        """The title names the open file (``viewer.path``: changes once a dropped file loads)."""
        path = self.viewer.path
        if path != self._titled:
            self.window.set_caption(caption(path))
            self._titled = path


def _to_stderr(line: str) -> None:
    print(f"main.py: error: {line}", file=sys.stderr, flush=True)


def start(path: str, clip_key=None, crowd: int = 1, crossfade: float = CROSSFADE_SECONDS,
          select=None, clock=time.perf_counter, visible: bool = True,
          inspector: bool = False, **options) -> ViewerWindow:
    """Open the window on ``path`` (loading in the background); errors go to
    stderr as they are shown.  Drive it with pyglet's loop (:func:`run`)."""
    from game.app.viewer import Viewer, window_kernels
    from systems.render.render import RenderSystem
    kernels = window_kernels()            # VIEWER_KERNELS: checked before the window opens
    try:
        window = open_window(caption(path), visible=visible)
    except DisplayError:
        raise
    except Exception as exc:       # NoSuchDisplayException and friends, raised on import
        raise DisplayError("window", f"cannot open a window ({exc}); run it in a desktop "
                         "session (or under Xvfb), or render offscreen with --screenshot") from exc
    viewer = Viewer(path, clip_key, crowd=crowd, crossfade=crossfade, select=select, kernels=kernels,
                    inspector=inspector, **options)
    viewer.on_error = _to_stderr
    viewer.on_report = print              # the comparison's matched / unmatched joints: stdout
    renderer = RenderSystem(viewer.world.store, window)
    return ViewerWindow(window, viewer, renderer, clock=clock)


def finish(handlers: ViewerWindow) -> int:
    """Close the viewer (and the window if still open); the exit status: 1
    when the last load failed (its line is already on stderr), else 0."""
    viewer = handlers.viewer
    handlers.window.close()               # closed already after pyglet's loop: nothing happens
    viewer.close()
    _kernels_settled()
    return 1 if viewer.error else 0


KERNELS_EXIT_SECONDS = 10.0     # how long the exit waits for the background kernel job


def _kernels_settled() -> None:
    """Let the background kernel job (game/anim/warm.py, stopped by
    viewer.close) end before the interpreter does: a daemon thread frozen at
    exit in the middle of an import keeps the import lock, and pyglet's GL
    objects, deleted at exit, import in their ``__del__``: the process hung."""
    from game.anim import warm
    warm.wait(KERNELS_EXIT_SECONDS)


def run(path: str, clip_key=None, crowd: int = 1, crossfade: float = CROSSFADE_SECONDS,
        select=None, inspector: bool = False, **options) -> int:
    """Open the window on ``path``; return the exit status when it closes.
    ``options`` (``ghosts``, ``curves``) go to the Viewer."""
    handlers = start(path, clip_key, crowd, crossfade, select, inspector=inspector,
                     **options)   # pyglet holds handlers weakly
    pyglet.app.run(1 / 60)
    return finish(handlers)
