"""What F5 keeps: the viewer's working state, taken before a reload and put
back on the reloaded file as far as it still applies.

Kept: the first character's clip (by name: the same index when its name is
still there, else the first clip of that name; the rest pose stays the rest
pose), its time (clamped to the clip's duration), speed, loop / clamp and
playing / paused; the clip to return to from the rest pose (by name); the
selected joint (by name, among the visible joints), the inspector and the
trail; the camera (pose, mode, orbit state, lens; the framed bounds and the
home pose are the reloaded file's, so F and R fit it).  The crowd size, the
overlays and the pose store's crossfade, root-motion and ghost settings live
on the viewer and are not touched by a reload (the ghosts are no
characters: nothing of them is captured; they follow the reloaded first
character).  A clip or joint whose name is
gone falls back to the file's default (the first clip from its start, the
first joint, nothing selected).
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, fields

import esper

from components.character.playback import Playback
from components.view.camera import Camera
from systems.control.playback_control import RestMemory

# camera fields a reload does not restore: the new file's framing, and points set every step
FRAMING_FIELDS = frozenset({"bounds_low", "bounds_high", "frame_yaw", "home_position", "home_yaw",
                            "home_pitch", "home_distance", "focus_point", "follow_point"})


@dataclass
class WorkingState:
    """One snapshot (see the module docstring); names, not indices."""

    clip_name: str | None          # None: the rest pose
    clip_index: int
    seconds: float
    speed: float
    loop: bool
    playing: bool
    rest_clip: tuple[str, int, float] | None   # RestMemory as (name, index, seconds)
    joint: str | None
    has_selection: bool
    inspector_shown: bool
    trail_shown: bool
    camera: Camera

    @classmethod
    def capture(cls, viewer) -> "WorkingState":
        """The state of ``viewer`` (with a model shown) now."""
        playback, model, ui = viewer.playback(), viewer.model, viewer.ui
        memory = esper.try_component(viewer.character, RestMemory)
        rest_clip = None if memory is None else (model.clips[memory.clip].name, memory.clip,
                                                 memory.seconds)
        joint = ui.selected_joint()
        return cls(None if playback.rest else model.clips[playback.clip].name, playback.clip,
                   playback.seconds, playback.speed, playback.loop, playback.playing, rest_clip,
                   model.skeleton.names[joint] if joint >= 0 else None, ui.user_selected,
                   ui.inspector_shown, ui.trail_shown, copy.deepcopy(viewer.camera))

    def spawn_args(self, model, library, default_clip: int) -> tuple[int, float]:
        """(clip, seconds) for the first character of the reloaded ``model``:
        the kept clip and time (clamped), the rest pose, or ``default_clip``
        from 0 when the clip's name is gone."""
        if self.clip_name is None:
            return library.clip_count, 0.0
        clip = find_clip(model, self.clip_name, self.clip_index)
        if clip is None:
            return default_clip, 0.0
        return clip, min(max(self.seconds, 0.0), float(library.durations[clip]))

    def restore(self, viewer, characters: list[int]) -> None:
        """Put the rest back on ``viewer`` after the reload: ``characters``
        (every one) get the speed, loop and playing state (the first one's
        time came with :meth:`spawn_args`), then the rest-pose memory, the
        selection, inspector, trail and camera."""
        model = viewer.model
        viewer.world.activate()
        for entity in characters:
            playback = esper.component_for_entity(entity, Playback)
            playback.loop, playback.playing = self.loop, self.playing
            if entity == characters[0]:
                playback.speed = self.speed
            self._restore_rest_memory(model, entity, playback)
        self._restore_selection(viewer)
        restore_camera(viewer.camera, self.camera)

    def _restore_rest_memory(self, model, entity: int, playback) -> None:
        if self.rest_clip is None or not playback.rest:
            return
        name, index, seconds = self.rest_clip
        clip = find_clip(model, name, index)
        if clip is not None:
            duration = float(playback.slot.group.library.durations[clip])
            esper.add_component(entity, RestMemory(clip, min(max(seconds, 0.0), duration)))

    def _restore_selection(self, viewer) -> None:
        ui, skeleton = viewer.ui, viewer.model.skeleton
        visible = [skeleton.names[j] for j in skeleton.visible_indices()]
        if self.joint in visible:
            viewer.overlays.selected = visible.index(self.joint)
            ui.user_selected = self.has_selection
        ui.inspector_shown, ui.trail_shown = self.inspector_shown, self.trail_shown


def find_clip(model, name: str, index: int) -> int | None:
    """The index of the clip called ``name`` in ``model``: ``index`` when
    that clip still has the name, else the first of that name; None when
    no clip has it."""
    names = [clip.name for clip in model.clips]
    if 0 <= index < len(names) and names[index] == name:
        return index
    return names.index(name) if name in names else None


def restore_camera(camera: Camera, kept: Camera) -> None:
    """Copy ``kept``'s view onto ``camera`` (the same object stays: the UI
    and the systems hold it), all but FRAMING_FIELDS."""
    for item in fields(Camera):
        if item.name not in FRAMING_FIELDS:
            setattr(camera, item.name, copy.deepcopy(getattr(kept, item.name)))
