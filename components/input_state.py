"""What the user is doing, as recorded by the window's event handlers.

Handlers only write here; systems read it during a fixed simulation step.
Key names are plain strings independent of pyglet: letters "A".."Z",
digits "0".."9", and "SHIFT", "SPACE", "LEFT", "RIGHT", "UP", "DOWN",
"HOME", "END", "PLUS", "MINUS", "BRACKETLEFT", "BRACKETRIGHT", "F1",
"ESCAPE".
"""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class InputState:
    """Held keys, key presses since the last step, and mouse look.

    ``held``: keys currently down.  ``pressed``: keys pressed since the
    last simulation step, in order (a key pressed and released between two
    steps still appears).  ``dropped``: files dropped on the window, not yet
    opened.  ``look_dx``/``look_dy``: mouse motion in pixels
    while the right button is held (x to the right, y up), accumulated
    since the last step.  ``look_active``: the right button is held.
    """

    held: set[str] = field(default_factory=set)
    pressed: list[str] = field(default_factory=list)
    look_dx: float = 0.0
    look_dy: float = 0.0
    look_active: bool = False
    dropped: list[str] = field(default_factory=list)   # files dropped on the window

    def press(self, key: str) -> None:
        self.held.add(key)
        self.pressed.append(key)

    def release(self, key: str) -> None:
        self.held.discard(key)

    def release_all(self) -> None:
        """Forget held keys and the mouse button (the window lost focus)."""
        self.held.clear()
        self.look_active = False
        self.look_dx = self.look_dy = 0.0

    def end_step(self) -> None:
        """Called after a simulation step has seen the events: clear them."""
        self.pressed.clear()
        self.look_dx = self.look_dy = 0.0
