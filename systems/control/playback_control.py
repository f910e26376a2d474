"""Playback control system: keyboard commands for every character's playback.

Reads the key presses of an :class:`~components.view.input_state.InputState`
(``pressed``, in order; the input is not cleared here, the app calls
``end_step``) and applies each one to every character that has a
:class:`~components.character.playback.Playback` component.  Which keys
trigger what is the binding table's (game/ui/bindings.py, read into
``ACTIONS``); by action:

``playback.pause``
    toggle playing / paused.
``playback.frame_back`` / ``playback.frame_forward``
    only while paused: one frame (``library.frame_seconds[clip]``) back /
    forward, landing on the frame grid ``k * frame_seconds`` (from a time
    between two frames, the previous / next grid frame).  The last frame is
    the last grid frame ``<= duration``.  Loop mode wraps: forward from the
    last frame goes to 0, back from 0 goes to the last frame.  Clamp mode
    clamps to [0, duration] (forward from the last grid frame reaches
    ``duration`` itself when that is not on the grid).  **While playing
    these do nothing** (time is moving anyway; pause first).
``playback.faster`` / ``playback.slower``
    speed +/- ``SPEED_STEP`` (0.25x), kept a multiple of it and clamped to
    [-``SPEED_LIMIT``, ``SPEED_LIMIT``] ([-8, 8]) by
    :func:`game.anim.frame_grid.step_speed`, where both constants live (no float
    drift; an off-grid speed snaps to the grid on the first press).  Going
    through 0 to negative speeds plays backwards.
``playback.start`` / ``playback.end``
    seconds = 0 / seconds = duration; the playing state is kept.  Paused,
    the end shows the last frame (the animation system holds [0, duration]
    for paused characters); playing in loop mode, the next advance wraps
    ``duration`` to the start (``duration + dt*speed`` -> ``dt*speed``).
``clip.previous`` / ``clip.next``
    previous / next clip, wrapping over the model's real clips
    ``0 .. clip_count - 1`` (never the rest pose), seconds reset to 0.
    Nothing when the model has fewer than 2 clips.  From the rest pose
    (``playback.rest``) it leaves rest-pose mode, counting from the
    remembered clip.
``playback.loop``
    toggle loop / clamp.
``playback.rest``
    toggle the rest (bind) pose: the clip becomes ``library.clip_count``
    (seconds 0) and the previous clip and time are remembered in a
    :class:`RestMemory` component on the character; the action again
    restores them.  A character already on the rest pose without a memory
    (spawned so) goes to clip 0; a model without clips stays at rest.

Other keys are ignored.  Runs in the control stage (after camera control),
before the animate stage, so the changes are seen by this step's advance
and sampling.
"""
from __future__ import annotations

import esper

from components.character.playback import Playback
from components.view.input_state import InputState
from game.anim.frame_grid import SPEED_STEP, step_frame, step_speed
from game.ui import bindings
from systems import stages

FRAME_STEPS = {"playback.frame_back": -1, "playback.frame_forward": 1}      # action -> frames
SPEED_STEPS = {"playback.faster": SPEED_STEP, "playback.slower": -SPEED_STEP}
CLIP_STEPS = {"clip.previous": -1, "clip.next": 1}
# key -> action, for every action this system applies (keys from game/ui/bindings.py)
ACTIONS = bindings.actions_by_key(("playback.pause", *FRAME_STEPS, *SPEED_STEPS, "playback.start",
                                   "playback.end", *CLIP_STEPS, "playback.loop", "playback.rest"))


class RestMemory:
    """On a character showing the rest pose via ``playback.rest``: what to go back to."""

    __slots__ = ("clip", "seconds")

    def __init__(self, clip: int, seconds: float):
        self.clip = clip
        self.seconds = seconds


class PlaybackControlSystem(esper.Processor):
    """Applies the step's key presses to every character's playback."""

    STAGE = stages.CONTROL

    def __init__(self, input_state: InputState):
        self.input = input_state

    def process(self, dt: float) -> None:
        keys = list(self.input.pressed)
        if not keys:
            return
        characters = list(esper.get_component(Playback))   # RestMemory changes the cache
        for key in keys:
            for entity, playback in characters:
                self.apply(entity, playback, key)

    def apply(self, entity: int, playback: Playback, key: str) -> None:
        """Apply one key to one character."""
        action = ACTIONS.get(key)
        if action == "playback.pause":
            playback.playing = not playback.playing
        elif action in FRAME_STEPS:
            if not playback.playing:
                clip = playback.clip
                frame = float(playback.slot.group.library.frame_seconds[clip])
                playback.seconds = step_frame(playback.seconds, frame, playback.duration,
                                              playback.loop, FRAME_STEPS[action])
        elif action in SPEED_STEPS:
            playback.speed = step_speed(playback.speed, SPEED_STEPS[action])
        elif action == "playback.start":
            playback.seconds = 0.0
        elif action == "playback.end":
            playback.seconds = playback.duration
        elif action in CLIP_STEPS:
            self._switch_clip(entity, playback, CLIP_STEPS[action])
        elif action == "playback.loop":
            playback.loop = not playback.loop
        elif action == "playback.rest":
            self._toggle_rest(entity, playback)

    def _switch_clip(self, entity: int, playback: Playback, direction: int) -> None:
        count = playback.slot.group.library.clip_count
        if count < 2:
            return
        clip = playback.clip
        if clip >= count:                      # rest pose: count from the remembered clip
            memory = esper.try_component(entity, RestMemory)
            if memory is not None:
                esper.remove_component(entity, RestMemory)
                clip = memory.clip
            else:
                clip = -1 if direction > 0 else count   # -> 0 forward, count - 1 back
        playback.clip = (clip + direction) % count
        playback.seconds = 0.0

    def _toggle_rest(self, entity: int, playback: Playback) -> None:
        count = playback.slot.group.library.clip_count
        memory = esper.try_component(entity, RestMemory)
        if playback.rest:
            if memory is not None:
                esper.remove_component(entity, RestMemory)
                playback.clip = memory.clip
                playback.seconds = memory.seconds
            elif count:
                playback.clip = 0
                playback.seconds = 0.0
            return
        esper.add_component(entity, RestMemory(playback.clip, playback.seconds))
        playback.clip = count
        playback.seconds = 0.0


def play_clip(clip: int, world: str | None = None) -> None:
    """Every character (of esper world ``world``, else the current one) plays
    ``clip`` from its start (the clip list's pick; the animation crossfades)."""
    if world is not None:
        esper.switch_world(world)
    for _, playback in esper.get_component(Playback):
        playback.clip = clip
        playback.seconds = 0.0
