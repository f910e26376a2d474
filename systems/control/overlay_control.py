"""Overlay control: key presses recorded by the window flip overlay switches
and walk the joint selection (keys from game/ui/bindings.py).

The weights view (``overlay.weights``, K) shows the selected joint's skin
weights, so it switches on only while a joint is selected
(``Overlays.has_selection``); without one the key leaves it off and puts
:data:`NEEDS_SELECTION` in ``Overlays.notice`` for the HUD.  Switching it
off always works.  Any other key this system applies clears the notice.
"""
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
    "overlay.help": "help", "overlay.profile": "profile",
})
# key -> step of the selection among the visible joints (the renderer wraps it)
SELECT_STEPS = bindings.key_map({"select.previous": -1, "select.next": 1})
NEEDS_SELECTION = (f"{bindings.label('overlay.weights')}: select a joint first (click it, or "
                   f"{bindings.label('select.previous', 'select.next')})")


def toggle(overlays: Overlays, key: str) -> bool:
    """Flip the overlay bound to ``key``, or move the selected joint
    (previous / next: that joint is then selected); False if the key does
    nothing here.  The weights view needs a selection (module docstring)."""
    step = SELECT_STEPS.get(key)
    if step is not None:
        overlays.selected += step
        overlays.has_selection = True
        overlays.notice = ""
        return True
    name = TOGGLES.get(key)
    if name is None:
        return False
    if name == "weights" and not overlays.weights and not overlays.has_selection:
        overlays.notice = NEEDS_SELECTION
        return True
    overlays.notice = ""
    setattr(overlays, name, not getattr(overlays, name))
    return True


class OverlayControlSystem(esper.Processor):
    """Applies ``input.pressed`` to every Overlays component (in key order)."""

    STAGE = stages.CONTROL

    def process(self, dt: float) -> None:
        for _, (overlays, state) in esper.get_components(Overlays, InputState):
            for key in state.pressed:
                toggle(overlays, key)
