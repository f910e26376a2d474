"""Overlay control: key presses recorded by the window flip overlay switches."""
from __future__ import annotations

import esper

from components.view.input_state import InputState
from components.view.overlays import Overlays, toggle

PRIORITY = 28   # with the other input-driven systems, before animation


class OverlayControlSystem(esper.Processor):
    """Applies ``input.pressed`` to every Overlays component (in key order)."""

    def process(self, dt: float) -> None:
        for _, (overlays, state) in esper.get_components(Overlays, InputState):
            for key in state.pressed:
                toggle(overlays, key)
