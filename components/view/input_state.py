"""What the user is doing, as recorded by the window's event handlers.

Handlers only write here; systems read it during a fixed simulation step.
Key names are plain strings independent of pyglet: letters "A".."Z",
digits "0".."9", and "SHIFT", "SPACE", "LEFT", "RIGHT", "UP", "DOWN",
"HOME", "END", "PLUS", "MINUS", "BRACKETLEFT", "BRACKETRIGHT", "F1", "F5",
"PAGEUP", "PAGEDOWN", "TAB", "RETURN" (Return and keypad Enter), "COMMA",
"PERIOD", "ESCAPE".

A key pressed while Ctrl is held is recorded as "CTRL+<name>" (for example
"CTRL+UP"), not as the bare name; SHIFT stays "SHIFT" (see
:func:`key_with_modifiers`).  Releasing a key releases both its names, so
letting go of Ctrl first leaves nothing held.

Mouse buttons are "LEFT", "MIDDLE" and "RIGHT"; what each one's drag
records is named below (``LOOK_BUTTON`` ...: the key-binding table,
game/ui/bindings.py, lists them from here).  Two kinds of pixels:
positions (``mouse_x/y``, ``clicks``) are framebuffer pixels (what the
renderer and picking project into; on a HiDPI screen twice the window's
coordinates), origin bottom-left; drag deltas (``look_*``, ``orbit_*``,
``pan_*``) are window pixels as the window reports them, so the
sensitivities do not change with the screen's pixel density.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

CTRL_PREFIX = "CTRL+"
MODIFIER_KEYS = frozenset({"SHIFT", "CTRL"})   # never prefixed
CLICK_SLOP_PIXELS = 4.0     # a left press travelling further (window pixels) is a drag, not a click

# which button's drag goes where (the window passes button names through)
LOOK_BUTTON = "RIGHT"       # look_dx/dy
ORBIT_BUTTON = "LEFT"       # orbit_dx/dy (after the click slop)
PAN_BUTTON = "MIDDLE"       # pan_dx/dy
CLICK_BUTTON = ORBIT_BUTTON  # a press of it released within the slop is a click
WHEEL = "WHEEL"             # not a button: the wheel (scroll_y), named for the binding table


def key_with_modifiers(name: str, ctrl: bool) -> str:
    """``name`` as recorded: "CTRL+" + name while Ctrl is held (not for SHIFT / CTRL)."""
    if not ctrl or name in MODIFIER_KEYS or name.startswith(CTRL_PREFIX):
        return name
    return CTRL_PREFIX + name


def bare_key(name: str) -> str:
    """``name`` without a "CTRL+" prefix."""
    return name[len(CTRL_PREFIX):] if name.startswith(CTRL_PREFIX) else name


@dataclass
class InputState:
    """Held keys, key presses since the last step, mouse drags, wheel and clicks.

    ``held``: keys currently down.  ``pressed``: keys pressed since the
    last simulation step, in order (a key pressed and released between two
    steps still appears).  ``dropped``: files dropped on the window, not yet
    opened; ``compare_dropped``: those dropped with Shift held (to compare
    against); ``retarget_dropped``: with Ctrl held (motions to retarget).

    Mouse (deltas accumulate since the last step; x to the right, y up):
    ``look_dx/dy`` while the right button is held (``look_active``);
    ``orbit_dx/dy`` while the left button is held (``orbit_active``) and
    has travelled more than CLICK_SLOP_PIXELS (4) since its press (the first
    4 pixels are held back, then delivered at once, so a click never turns
    the camera); ``pan_dx/dy`` while the middle button is held
    (``pan_active``); ``scroll_y``: wheel notches, up / away positive;
    ``mouse_x/y``: the last pointer position (None until it moved);
    ``clicks``: left presses released within the slop, as the press's
    ``(x, y)``.

    :meth:`end_step` clears ``pressed``, the deltas, ``scroll_y`` and
    ``clicks``; :meth:`release_all` (focus lost) forgets held keys and
    buttons and their deltas but keeps finished events (presses, wheel,
    clicks, drops) for the next step.
    """

    held: set[str] = field(default_factory=set)
    pressed: list[str] = field(default_factory=list)
    look_dx: float = 0.0
    look_dy: float = 0.0
    look_active: bool = False
    dropped: list[str] = field(default_factory=list)   # files dropped on the window
    compare_dropped: list[str] = field(default_factory=list)   # ... with Shift held: B to compare
    retarget_dropped: list[str] = field(default_factory=list)  # ... with Ctrl held: a motion to retarget
    orbit_dx: float = 0.0
    orbit_dy: float = 0.0
    orbit_active: bool = False
    pan_dx: float = 0.0
    pan_dy: float = 0.0
    pan_active: bool = False
    scroll_y: float = 0.0
    mouse_x: float | None = None
    mouse_y: float | None = None
    clicks: list[tuple[float, float]] = field(default_factory=list)
    click_start: tuple[float, float] | None = None     # a left press that may still be a click
    click_travel: float = 0.0                          # window pixels since that press
    held_back_dx: float = 0.0                          # left drag within the slop, not yet orbit
    held_back_dy: float = 0.0

    # --- keys
    def press(self, key: str) -> None:
        self.held.add(key)
        self.pressed.append(key)

    def release(self, key: str) -> None:
        """Release ``key`` with and without the "CTRL+" prefix."""
        bare = bare_key(key)
        self.held.discard(bare)
        self.held.discard(CTRL_PREFIX + bare)

    # --- mouse
    def mouse_motion(self, x: float, y: float) -> None:
        """The pointer is at (x, y) framebuffer pixels."""
        self.mouse_x, self.mouse_y = float(x), float(y)

    def mouse_press(self, button: str, x: float, y: float) -> None:
        """``button`` went down at (x, y) framebuffer pixels (a left press the
        UI took must not be recorded)."""
        self.mouse_motion(x, y)
        if button == ORBIT_BUTTON:
            self.orbit_active = True
            self.click_start, self.click_travel = (float(x), float(y)), 0.0
            self.held_back_dx = self.held_back_dy = 0.0
        elif button == PAN_BUTTON:
            self.pan_active = True
        elif button == LOOK_BUTTON:
            self.look_active = True

    def mouse_release(self, button: str, x: float, y: float) -> None:
        """``button`` went up at (x, y): a left press still within the slop is a click."""
        self.mouse_motion(x, y)
        if button == CLICK_BUTTON:
            if self.orbit_active and self.click_start is not None:
                self.clicks.append(self.click_start)
            self.orbit_active = False
            self._forget_click()
        elif button == PAN_BUTTON:
            self.pan_active = False
        elif button == LOOK_BUTTON:
            self.look_active = False

    def mouse_drag(self, buttons, x: float, y: float, dx: float, dy: float) -> None:
        """The pointer moved by (dx, dy) window pixels to (x, y) framebuffer
        pixels with ``buttons`` (names) held."""
        self.mouse_motion(x, y)
        if not (math.isfinite(dx) and math.isfinite(dy)):
            return
        if ORBIT_BUTTON in buttons and self.orbit_active:
            self._left_drag(dx, dy)
        if PAN_BUTTON in buttons and self.pan_active:
            self.pan_dx += dx
            self.pan_dy += dy
        if LOOK_BUTTON in buttons and self.look_active:
            self.look_dx += dx
            self.look_dy += dy

    def scroll(self, notches: float) -> None:
        """The wheel turned ``notches`` (up / away positive)."""
        if math.isfinite(notches):
            self.scroll_y += notches

    def _left_drag(self, dx: float, dy: float) -> None:
        if self.click_start is not None:
            self.click_travel += math.hypot(dx, dy)
            if self.click_travel <= CLICK_SLOP_PIXELS:
                self.held_back_dx += dx
                self.held_back_dy += dy
                return
            dx, dy = dx + self.held_back_dx, dy + self.held_back_dy
            self._forget_click()
        self.orbit_dx += dx
        self.orbit_dy += dy

    def _forget_click(self) -> None:
        self.click_start, self.click_travel = None, 0.0
        self.held_back_dx = self.held_back_dy = 0.0

    # --- lifecycle
    def release_all(self) -> None:
        """Forget held keys and mouse buttons (the window lost focus)."""
        self.held.clear()
        self.look_active = self.orbit_active = self.pan_active = False
        self._clear_deltas()
        self._forget_click()

    def end_step(self) -> None:
        """Called after a simulation step has seen the events: clear them."""
        self.pressed.clear()
        self.clicks.clear()
        self.scroll_y = 0.0
        self._clear_deltas()

    def _clear_deltas(self) -> None:
        self.look_dx = self.look_dy = 0.0
        self.orbit_dx = self.orbit_dy = 0.0
        self.pan_dx = self.pan_dy = 0.0
