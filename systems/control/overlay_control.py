"""Overlay control: key presses recorded by the window flip overlay switches."""
from __future__ import annotations

import esper

from components.view.input_state import InputState
from components.view.overlays import Overlays, toggle
from systems import stages


class OverlayControlSystem(esper.Processor):
    """Applies ``input.pressed`` to every Overlays component (in key order)."""

    STAGE = stages.CONTROL

    def process(self, dt: float) -> None:
        for _, (overlays, state) in esper.get_components(Overlays, InputState):
            for key in state.pressed:
                toggle(overlays, key)
