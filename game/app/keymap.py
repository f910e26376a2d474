"""pyglet key symbols -> the key names of components/view/input_state.py
(the names game/ui/bindings.py binds)."""
from __future__ import annotations

from pyglet.window import key

_SPECIAL = {
    key.LSHIFT: "SHIFT", key.RSHIFT: "SHIFT", key.SPACE: "SPACE",
    key.LEFT: "LEFT", key.RIGHT: "RIGHT", key.UP: "UP", key.DOWN: "DOWN",
    key.HOME: "HOME", key.END: "END",
    key.PLUS: "PLUS", key.NUM_ADD: "PLUS", key.EQUAL: "PLUS",
    key.MINUS: "MINUS", key.NUM_SUBTRACT: "MINUS",
    key.BRACKETLEFT: "BRACKETLEFT", key.BRACKETRIGHT: "BRACKETRIGHT",
    key.F1: "F1", key.ESCAPE: "ESCAPE", key.PAGEUP: "PAGEUP", key.PAGEDOWN: "PAGEDOWN",
    key.TAB: "TAB", key.F3: "F3", key.F5: "F5", key.COMMA: "COMMA", key.PERIOD: "PERIOD",
    key.RETURN: "RETURN", key.NUM_ENTER: "RETURN", key.BACKSPACE: "BACKSPACE",
}


def key_name(symbol: int) -> str | None:
    """The name of a pyglet key symbol, or None for keys the viewer ignores."""
    if symbol in _SPECIAL:
        return _SPECIAL[symbol]
    name = key.symbol_string(symbol)
    if len(name) == 1 and name.isalpha():
        return name.upper()
    if len(name) == 2 and name[0] == "_" and name[1].isdigit():
        return name[1]
    return None
