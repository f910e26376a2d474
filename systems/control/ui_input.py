"""UI input system: the inspection UI's share of a step's input, first.

In the input stage, before the control systems read the step's key
presses: the UI (game/ui/viewer_ui.py) takes its keys out of
``InputState.pressed`` (clip list, selection walking, inspector, trail,
crossfade length; the rest stay for the systems) and the view's left
clicks (joint picking), and sets where the orbit camera turns and what the
follow camera keeps in view (world units).  Keys and clicks are only taken
while a model is shown; the camera points are set every step.
"""
from __future__ import annotations

import esper

from components.view.camera import Camera
from components.view.input_state import InputState
from game.ui.viewer_ui import ViewerUi
from systems import stages


class UiInputSystem(esper.Processor):
    """Hands the step's input to a :class:`ViewerUi` before the other systems."""

    STAGE = stages.INPUT

    def __init__(self, ui: ViewerUi, input_state: InputState, camera: Camera):
        self.ui = ui
        self.input = input_state
        self.camera = camera

    def process(self, dt: float) -> None:
        if self.ui.playback() is not None:
            self.input.pressed[:] = self.ui.take_keys(self.input.pressed)
            for x, y in self.input.clicks:
                self.ui.click(x, y)
            self.input.clicks.clear()
        self.camera.focus_point, self.camera.follow_point = self.ui.camera_points()
