"""Overlay control: key presses recorded by the window flip overlay switches
and walk the joint selection (keys from game/ui/bindings.py)."""
from __future__ import annotations

import esper

from components.view.input_state import InputState
from components.view.overlays import Overlays
from game.ui import bindings
from systems import stages

# key -> the Overlays field it flips
TOGGLES = bindings.key_map({
    "overlay.wireframe": "wireframe", "overlay.xray": "xray", "overlay.weights": "weights",
    "overlay.mesh": "mesh", "overlay.joints": "joints", "overlay.bones": "bones",
    "overlay.names": "names", "overlay.axes": "axes", "overlay.grid": "grid", "overlay.hud": "hud",
    "overlay.help": "help",
})
# key -> step of the selection among the visible joints (the renderer wraps it)
SELECT_STEPS = bindings.key_map({"select.previous": -1, "select.next": 1})


def toggle(overlays: Overlays, key: str) -> bool:
    """Flip the overlay bound to ``key``, or move the selected joint
    (previous / next); False if the key does nothing here."""
    step = SELECT_STEPS.get(key)
    if step is not None:
        overlays.selected += step
        return True
    name = TOGGLES.get(key)
    if name is None:
        return False
    setattr(overlays, name, not getattr(overlays, name))
    return True


class OverlayControlSystem(esper.Processor):
    """Applies ``input.pressed`` to every Overlays component (in key order)."""

    STAGE = stages.CONTROL

    def process(self, dt: float) -> None:
        for _, (overlays, state) in esper.get_components(Overlays, InputState):
            for key in state.pressed:
                toggle(overlays, key)
