"""The inspection UI's state and input, without GL: timeline (scrub, jump,
clip list), joint selection (click picking, keys walking the tree), the
inspector panel, the motion trail, flip marks, the crossfade length and
the points the orbit and follow cameras turn around.

The timeline shows and scrubs the first character (a crowd's others keep
their own times); clip changes from the list apply to every character,
like the ``[`` / ``]`` keys.  Pixel coordinates are framebuffer pixels,
origin bottom-left (as ``InputState`` and the renderer use).

Keys handled here, before the systems see them (the bindings of
game/ui/bindings.py named in brackets; the defaults): Tab opens / closes the
clip list (``clip.list``; while open it takes its ``list.*`` keys: Up / Down,
PageUp / PageDown, Home / End, Enter, Esc); Ctrl+Up / Ctrl+Down / Ctrl+Left /
Ctrl+Right select the parent / first child / previous / next sibling joint
(``select.*``); I the inspector (``ui.inspector``), T the motion trail
(``ui.trail``); O cycles the crossfade length through
``game.anim.crossfade.CYCLE`` (``clip.crossfade``).

The UI reaches the viewer only through a :class:`UiContext`: the first
character's playback, the model, the overlays, the camera, the pose store
(crossfade length, root motion in place) and "every character plays this
clip".
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from components.character.playback import Playback
from components.view.camera import Camera
from components.view.overlays import Overlays
from game.analysis import diagnostics, trail
from game.anim import crossfade, root_motion
from game.anim.pose_store import PoseStore
from game.core import topology
from game.core.model import Model
from game.ui import bindings, camera_math, inspector, picking, timeline
from game.ui.comparison import Comparing
from game.ui.curve_view import CurveData, CurveView

NAVIGATION = bindings.key_map({"select.parent": "parent", "select.child": "child",
                               "select.previous_sibling": "previous", "select.next_sibling": "next"})
# key -> action, for the other keys the UI takes
ACTIONS = bindings.actions_by_key(("clip.list", "ui.inspector", "ui.trail", "clip.crossfade",
                                   "ui.curves", "curves.mode", "curves.pin"))
FLIP_HIGHLIGHT_SECONDS = 0.1   # a joint is highlighted this close (s) to one of its flips
PANEL_EVERY_FRAMES = 6         # the inspector's text is laid out again at most this often
TRAIL_SPAN = 1.0               # seconds before and after now
TRAIL_SAMPLES = 61             # samples over the trail's two seconds


class ModelUi:
    """Per-model data of the UI, built once (numpy only, thread-safe)."""

    def __init__(self, model, library):
        self.model = model
        self.flips = diagnostics.model_flips(model)          # one FlipTable per clip
        self.rows = timeline.clip_rows(model)
        self.tree = inspector.visible_tree(model.skeleton)
        self.trails = trail.TrailSampler(model, library)
        self.curves = CurveData(model, library, self.flips)      # the curve view's channels


@dataclass(frozen=True)
class UiContext:
    """What the UI may see and do of the viewer (the viewer builds it).

    ``playback()``: the first character's playback (the one the timeline
    shows), None before a model is installed; ``model()``: the model shown,
    or None; ``overlays`` and ``camera``: the view's components;
    ``store``: the pose store (its ``crossfade`` and ``in_place``);
    ``play_clip(clip)``: every character plays ``clip`` from its start.
    """

    playback: Callable[[], Playback | None]
    model: Callable[[], Model | None]
    overlays: Overlays
    camera: Camera
    store: PoseStore
    play_clip: Callable[[int], None]


class ViewerUi:
    """State of the timeline, clip list, selection, inspector and trail."""

    def __init__(self, context: UiContext):
        self.context = context
        self.data: ModelUi | None = None
        self.layout: timeline.TimelineLayout | None = None
        self.list_layout: timeline.ClipListLayout | None = None
        self.clip_list = timeline.ClipListState(0)
        self.scrub = timeline.Scrub()
        self.curve_view = CurveView()
        self.comparing: Comparing | None = None     # the A/B comparison shown (game/ui/comparison.py)
        self.retarget_marks = None      # (retargeted clip, its unmapped joints (skeleton indices)) or None
        self.inspector_shown = False
        self.trail_shown = False
        self.user_selected = False
        self.panel_rect = None          # (x, y, width, height) pixels of the drawn inspector, or None
        self._panel = ([], None, -PANEL_EVERY_FRAMES)
        self._frames = 0
        self._ticks_for = None
        self._ticks = np.zeros(0, np.int64)
        self._size = None

    @property
    def user_selected(self) -> bool:
        """A joint is selected (picked, walked to, restored): it is lit and
        orbit turns around it.  Kept as the overlays' ``has_selection`` (K
        reads it there); selecting clears the overlays' notice."""
        return self.context.overlays.has_selection

    @user_selected.setter
    def user_selected(self, value: bool) -> None:
        overlays = self.context.overlays
        overlays.has_selection = bool(value)
        if value:
            overlays.notice = ""

    def deselect(self) -> None:
        """Nothing selected: the joint is no longer lit, the inspector, the
        trail and the weights view (which show the selected joint) close."""
        self.user_selected = self.inspector_shown = self.trail_shown = False
        self.context.overlays.weights = False

    # --- model and window
    def install(self, data: ModelUi) -> None:
        """A new model: its UI data; the selection starts again at the first joint."""
        self.data = data
        self.retarget_marks = None
        self.context.overlays.selected = 0
        self.user_selected = self.inspector_shown = False
        self.clip_list = timeline.ClipListState(len(data.model.clips))
        self.scrub.cancel()
        shown = self.curve_view.shown
        self.curve_view.install(data.model)
        self.curve_view.shown = shown
        self._ticks_for = None
        self._size = None
        self._panel = ([], None, -PANEL_EVERY_FRAMES)

    def set_comparing(self, comparing: Comparing | None) -> None:
        """Show the A/B comparison ``comparing`` (None: none): the timeline gains its error strip."""
        self.comparing = comparing
        self._size = None

    def set_size(self, width: int, height: int) -> None:
        """The framebuffer is ``width`` x ``height`` pixels."""
        rows = len(self.data.rows) if self.data else 0
        size = (int(width), int(height), rows, self.comparing is not None)
        if size != self._size:
            self._size = size
            self.layout = timeline.TimelineLayout(width, height, strip=self.comparing is not None)
            self.list_layout = timeline.ClipListLayout(self.layout, rows)
            self._ticks_for = None

    # --- what is shown
    def playback(self) -> Playback | None:
        return self.context.playback()

    def selected_joint(self) -> int:
        """Skeleton index of the selected joint (a visible one), -1 without joints."""
        model = self.context.model()
        visible = model.skeleton.visible_indices() if model else []
        if len(visible) == 0:
            return -1
        return int(visible[self.context.overlays.selected % len(visible)])

    def selected_world(self, row: int = 0) -> np.ndarray | None:
        """World position of the selected joint of character ``row``."""
        joint = self.selected_joint()
        group = self.group()
        if joint < 0 or group is None or row >= group.count:
            return None
        return np.asarray(group.world[row, joint, :3, 3], np.float64)

    def group(self):
        """The pose-store group of the first character (None before a model is shown)."""
        playback = self.playback()
        return None if playback is None else playback.slot.group

    # --- input
    def take_keys(self, pressed: list[str]) -> list[str]:
        """Apply the UI's keys; return the presses left for the systems."""
        left = []
        for key in pressed:
            if not self._key(key):
                left.append(key)
        return left

    def _key(self, key: str) -> bool:
        playback = self.playback()
        if playback is None:
            return False
        visible = self.list_layout.visible if self.list_layout else 1
        consumed, picked = self.clip_list.key(key, visible)
        if picked is not None:
            self.choose_clip(picked)
        if consumed:
            return True
        action = ACTIONS.get(key)
        if action == "clip.list":
            self.clip_list.toggle(0 if playback.rest else playback.clip, visible)
        elif key in NAVIGATION:
            overlays = self.context.overlays
            overlays.selected = inspector.navigate_selected(
                self.context.model().skeleton, overlays.selected, NAVIGATION[key], self.data.tree)
            self.user_selected = True
        elif action == "ui.inspector":
            self.inspector_shown = not self.inspector_shown
        elif action == "ui.trail":
            self.trail_shown = not self.trail_shown
        elif action == "ui.curves":
            self.curve_view.toggle()
        elif action == "curves.mode" and self.data is not None:
            self.curve_view.shown = True
            self.curve_view.cycle_mode(self.data.model)
        elif action == "curves.pin" and self.selected_joint() >= 0:
            self.curve_view.shown = True
            self.curve_view.toggle_pin(self.selected_joint())
        elif action == "clip.crossfade":
            store = self.context.store
            later = [c for c in crossfade.CYCLE if c > store.crossfade + 1e-9]
            store.crossfade = later[0] if later else crossfade.CYCLE[0]
        else:
            return False
        return True

    def choose_clip(self, clip: int) -> None:
        """Every character plays ``clip`` from its start (crossfaded)."""
        self.context.play_clip(clip)

    def curve_layout(self):
        """The curve view's layout above the timeline, or None while hidden."""
        return self.curve_view.layout(self.layout)

    def curve_frame(self):
        """(layout, :class:`game.ui.curve_view.CurveFrame`) of this frame, or None."""
        playback, layout = self.playback(), self.curve_layout()
        if playback is None or layout is None or self.data is None:
            return None
        clip = len(self.data.model.clips) if playback.rest else playback.clip
        frame = self.curve_view.frame(self.data.curves, layout, clip, playback.seconds,
                                      self.selected_joint())
        return None if frame is None else (layout, frame)

    def press(self, x: float, y: float, button: str = "LEFT") -> bool:
        """A press: True when the curve view, the timeline or the clip list
        takes it (only the curve view takes other buttons than the left one:
        a drag there pans)."""
        playback = self.playback()
        if self.layout is None or playback is None:
            return False
        taken = self.curve_view.press(self.curve_layout(), x, y, playback.duration,
                                      playback.playing, button)
        if taken is not None:
            if taken.seconds is not None:
                playback.playing = False
                playback.seconds = taken.seconds
            return True
        if button != "LEFT":
            return False
        if self.clip_list.is_open:
            inside = self.list_layout is not None and self.list_layout.panel.contains(x, y)
            picked = self.clip_list.click(self.list_layout, x, y)
            if picked is not None:
                self.choose_clip(picked)
            if inside:
                return True
            if self.layout.hit(x, y) == "clip_name":
                return True             # the press closed the list: do not open it again
        if self.layout.hit(x, y) == "clip_name":
            self.clip_list.toggle(0 if playback.rest else playback.clip, self.list_layout.visible)
            return True
        seconds = self.scrub.press(self.layout, x, y, playback.duration, playback.playing)
        if seconds is None:
            return False
        playback.playing = False
        playback.seconds = seconds
        return True

    def drag(self, x: float, y: float) -> None:
        if self.curve_view.dragging is not None:
            self._curve_to(self.curve_view.drag, x, y)
            return
        self._scrub_to(self.scrub.drag, x)

    def release(self, x: float, y: float) -> None:
        if self.curve_view.dragging is not None:
            self._curve_to(self.curve_view.release, x, y)
            return
        self._scrub_to(self.scrub.release, x)

    def wheel(self, x: float, y: float, notches: float) -> bool:
        """The wheel over (x, y): True when the curve view zoomed (else the camera's)."""
        playback = self.playback()
        return playback is not None and self.curve_view.wheel(self.curve_layout(), x, y, notches,
                                                               playback.duration)

    def _curve_to(self, step, x: float, y: float) -> None:
        playback = self.playback()
        if playback is not None:
            seconds = step(self.curve_layout(), x, y, playback.duration)
            if seconds is not None:
                playback.seconds = seconds

    def _scrub_to(self, step, x: float) -> None:
        """A drag or release of the scrub at framebuffer x: the first character goes there."""
        playback = self.playback()
        if playback is not None and self.layout is not None:
            seconds = step(self.layout, x, playback.duration)
            if seconds is not None:
                playback.seconds = seconds

    def click(self, x: float, y: float) -> bool:
        """A left click in the view: select the joint of the first character
        under it (the inspector, trail and timeline show the first character).
        True when one was picked.  A click on empty space deselects
        (:meth:`deselect`); one on the inspector panel (``panel_rect``, as
        the renderer last drew it) leaves the selection as it is."""
        context, group = self.context, self.group()
        if group is None or self.layout is None or group.count == 0:
            return False
        if self._on_panel(x, y):
            return False
        camera = context.camera
        aspect = self.layout.width / max(self.layout.height, 1)
        view_proj = camera_math.projection_matrix(camera, aspect) @ camera_math.view_matrix(camera)
        visible = context.model().skeleton.visible_indices()
        positions = group.world[0, :, :3, 3]
        joint = picking.pick_joint(view_proj, positions, visible, x, y, self.layout.width,
                                   self.layout.height)
        if joint is None:
            self.deselect()
            return False
        context.overlays.selected = int(np.flatnonzero(visible == joint)[0])
        self.user_selected = True
        self.inspector_shown = True
        return True

    def _on_panel(self, x: float, y: float) -> bool:
        """(x, y) is on the inspector panel while it is shown."""
        if not self.inspector_shown or self.panel_rect is None:
            return False
        left, bottom, width, height = self.panel_rect
        return left <= x < left + width and bottom <= y < bottom + height

    # --- camera points, every step
    def camera_points(self) -> tuple[np.ndarray | None, np.ndarray | None]:
        """(focus, follow): the selected joint once the user chose one, else the
        model's centre; follow: the selected joint or the motion root."""
        group = self.group()
        if group is None or group.count == 0:
            return None, None
        camera = self.context.camera
        centre = None
        if camera.bounds_low is not None:
            centre = (np.asarray(camera.bounds_low) + np.asarray(camera.bounds_high)) / 2
        selected = self.selected_world()
        if self.user_selected and selected is not None:
            return selected, selected
        root = int(root_motion.motion_roots(group)[group.clip[0]])
        follow = np.asarray(group.world[0, root, :3, 3], np.float64) if group.joint_count else None
        return centre, follow

    # --- drawing data (the renderer calls these once per frame)
    def timeline_state(self):
        """Everything ``UiDraw.draw_timeline`` needs, or None."""
        playback, data = self.playback(), self.data
        if playback is None or data is None or self.layout is None:
            return None
        clip = playback.clip
        real = clip < len(data.model.clips)
        library = playback.slot.group.library
        name = f"[{clip}] {data.model.clips[clip].name}" if real else "bind (rest) pose"
        label = timeline.frame_label(playback.seconds, playback.duration, float(library.frame_seconds[clip]))
        joint = self.selected_joint()
        key = (clip, joint, self.layout.width)
        if key != self._ticks_for:
            source = data.model.clips[clip] if real else None
            self._ticks = timeline.joint_ticks(self.layout, source, data.model.skeleton, joint) \
                if joint >= 0 else np.zeros(0, np.int64)
            self._all_flips = timeline.flip_pixels(self.layout, data.flips[clip], playback.duration) \
                if real else None
            skeleton = data.model.skeleton
            self._joint_flips = timeline.flip_pixels(
                self.layout, data.flips[clip], playback.duration,
                topology.folded_joints(skeleton.parents, skeleton.hidden, joint)) if real and joint >= 0 else None
            self._ticks_for = key
        strip = self.comparing.strip_columns(self.layout, playback.duration) \
            if self.comparing is not None and self.layout.error_strip is not None else None
        return (self.layout, playback.seconds, playback.duration, name, label, self._ticks,
                self._all_flips, self._joint_flips, self.scrub.active, strip)

    def error_colors(self, joints: np.ndarray) -> np.ndarray | None:
        """(len(joints), 3) colours of the first character's ``joints``
        (skeleton indices) by their comparison error now, or None when not comparing."""
        playback = self.playback()
        if self.comparing is None or playback is None:
            return None
        return self.comparing.joint_colors(playback.seconds, joints)

    def unmapped_mask(self, joints: np.ndarray) -> np.ndarray | None:
        """(len(joints),) bool: which of the first character's ``joints``
        (skeleton indices) the retarget shown left unmapped, while its clip
        plays; None otherwise."""
        playback = self.playback()
        if self.retarget_marks is None or playback is None or playback.clip != self.retarget_marks[0]:
            return None
        return np.isin(np.asarray(joints), self.retarget_marks[1])

    def compared_group(self):
        """B's pose-store group while the comparison is shown, else None."""
        slot = self.comparing.slot_b if self.comparing is not None else None
        return slot.group if slot is not None and slot.alive else None

    def panel_lines(self) -> list[str]:
        """The inspector's lines (refreshed every PANEL_EVERY_FRAMES frames,
        and at once when the joint or clip changes)."""
        self._frames += 1
        group, joint = self.group(), self.selected_joint()
        if group is None or self.data is None or group.count == 0 or \
                (joint < 0 and not group.morph_count):
            return []
        lines, key, frame = self._panel
        current = (joint, int(group.clip[0]))
        if key != current or self._frames - frame >= PANEL_EVERY_FRAMES:
            lines = inspector.character_panel(group, 0, joint, self.data.tree)
            self._panel = (lines, current, self._frames)
        return lines

    def trail(self):
        """(points (n, 3), alpha (n,)) of the selected joint of the first
        character over the past and next second, or None."""
        playback, joint = self.playback(), self.selected_joint()
        if not self.trail_shown or playback is None or joint < 0 or self.data is None:
            return None
        group = playback.slot.group
        points, alpha, _ = self.data.trails.points(playback.clip, playback.seconds, joint,
                                                   group.placement[playback.slot.row],
                                                   span=TRAIL_SPAN, samples=TRAIL_SAMPLES,
                                                   loop=playback.loop)
        if self.context.store.in_place:
            points = self._in_place(points, playback)
        return points, alpha

    def _in_place(self, points: np.ndarray, playback) -> np.ndarray:
        """The trail as the character is shown in place: at every sample the
        motion root's horizontal travel from where it is held is removed
        (:func:`game.anim.root_motion.held_in_place`)."""
        group = playback.slot.group
        row = playback.slot.row
        root = int(root_motion.motion_roots(group)[playback.clip])
        roots, _, _ = self.data.trails.points(playback.clip, playback.seconds, root,
                                              group.placement[row], span=TRAIL_SPAN,
                                              samples=TRAIL_SAMPLES, loop=playback.loop)
        hold = group.hold[row] if not np.isnan(group.hold[row, 0]) else roots[len(roots) // 2]
        return root_motion.held_in_place(points, roots, hold)

    def trail_style(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(past (n,), keep (n - 1,)) for the trail's samples: which are where
        the joint was (earlier in clip time, later when playing backwards),
        and which segments to draw (not across a loop's wrap)."""
        playback = self.playback()
        if playback is None:
            return None
        times, offsets = trail.sample_times(playback.seconds, playback.duration, TRAIL_SPAN,
                                            TRAIL_SAMPLES, playback.loop)
        past = offsets < 0 if playback.speed >= 0 else offsets > 0
        keep = np.diff(times) >= 0                     # a wrap runs back to the start
        return past, keep

    def flipping_joints(self) -> np.ndarray:
        """Skeleton indices of visible joints of the first character within
        FLIP_HIGHLIGHT_SECONDS of a sign flip or jump of their rotation keys."""
        playback, data = self.playback(), self.data
        if playback is None or data is None or playback.clip >= len(data.model.clips):
            return np.zeros(0, np.int64)
        near = data.flips[playback.clip].joints_near(playback.seconds, FLIP_HIGHLIGHT_SECONDS)
        shown = {data.tree.visible_joint(int(j)) for j in near}
        return np.array(sorted(j for j in shown if j >= 0), np.int64)
