"""Rendering system: draws the world once per frame (after the fixed steps).

The passes, in order, each in its own module:

* 3D, depth-tested, world space (``view_proj`` maps it to clip space):
  floor grid and world axes (:mod:`.lines`); meshes, one instanced draw
  per mesh for every character (:mod:`.meshes`); with x-ray the depths are
  dropped so the skeleton shows through; bones, a line from each visible
  joint to its visible parent (:mod:`.skeleton`); each joint's local axes
  (:mod:`.lines`); joint cubes, one instanced draw for every joint of
  every character, the selected joint and joints near a rotation-key flip
  lit (:mod:`.skeleton`); the first character's ghosts (onion skin), mesh
  and skeleton, translucent, tinted by time (:mod:`.ghosts`); the A/B
  comparison's B, tinted the same way in its own colour (A's joints
  coloured by their error now, :mod:`.skeleton`); the selected
  joint's motion trail (:mod:`.lines`); last, the selected joint again
  over everything (:mod:`.skeleton`).
* 2D, framebuffer pixels: joint name labels, HUD, status line (loading,
  errors), help (:mod:`.text`); the inspection UI: timeline, inspector
  panel, clip list (:mod:`.ui_draw`), the curve view (:mod:`.curves_draw`).

One buffer per kind, rebuilt from the packed world matrices each frame.
What is kept per character group lives in this system's
:class:`~systems.render.per_group.PerGroup` caches, declared together in
:meth:`RenderSystem.__init__`; nothing is written onto the groups.
Raw GL only in :mod:`.gl_draw`.  Imports GL: only the window and the
offscreen renderer use this module.
"""
from __future__ import annotations

import esper
import numpy as np

from components.view.camera import Camera
from components.view.overlays import Overlays
from game.anim.pose_store import PoseStore
from game.ui import camera_math, comparison, text_layout
from systems import stages
from systems.render import gl_draw
from systems.render.curves_draw import CurveDraw
from systems.render.ghosts import GhostPass
from systems.render.lines import LinesPass
from systems.render.meshes import MeshLook, MeshPass
from systems.render.per_group import PerGroup
from systems.render.skeleton import SkeletonLook, SkeletonPass, skeleton_frame
from systems.render.text import TextPass
from systems.render.ui_draw import UiDraw

BACKGROUND = (0.12, 0.13, 0.16, 1.0)     # RGBA 0..1, the cleared framebuffer


class RenderSystem:
    """Draws the store's characters as seen by the first Camera entity."""

    STAGE = stages.RENDER          # once per drawn frame, after the steps

    def __init__(self, store: PoseStore, window=None):
        """``window``: the pyglet window whose projection the 2D UI sets to
        framebuffer pixels (HiDPI); None offscreen (window = framebuffer).
        Needs a current GL context."""
        self.store = store
        self.window = window
        self.ui_draw: UiDraw | None = None      # made at the first frame with a ViewerUi
        self.curve_draw: CurveDraw | None = None    # ... and at the first with the curve view shown
        self.lines = LinesPass()
        self.skeleton = SkeletonPass(self.lines.program)
        self.meshes = MeshPass()
        self.ghosts = GhostPass(self.lines.program, self.skeleton.cubes_program, self.meshes)
        self.text = TextPass()
        # everything kept per character group: built for each group object on
        # first sight (again for a new group under a reused id), dropped (GL
        # buffers freed) once the group leaves the store
        self.skeleton_looks: PerGroup[SkeletonLook] = PerGroup(SkeletonLook.of)
        self.mesh_looks: PerGroup[MeshLook] = PerGroup(self.meshes.look_for, release=MeshLook.delete)
        self.per_group = (self.skeleton_looks, self.mesh_looks)

    def _view(self):
        for _, (camera, overlays) in esper.get_components(Camera, Overlays):
            return camera, overlays
        return None, None

    def draw(self, width: int, height: int, hud_text: str = "", status: str = "", ui=None,
             profile: str = "") -> None:
        """Draw one frame into the current framebuffer of ``width`` x ``height``
        pixels; ``ui`` (a game.ui.viewer_ui.ViewerUi) adds the inspection UI
        (and picks the lit joints and the trail); ``profile``: the profiling
        overlay's text (drawn while the overlays' ``profile`` is on)."""
        if width <= 0 or height <= 0:
            return                                  # minimised or zero-size window
        if ui is not None:
            ui.set_size(width, height)
        gl_draw.begin_frame(width, height, BACKGROUND)
        camera, overlays = self._view()
        for cache in self.per_group:                # forget groups of a replaced model
            cache.prune(self.store)
        shown = ui is not None and overlays is not None and ui.inspector_shown
        panel = ui.panel_lines() if shown else []
        placed = self.text.layout(overlays, width, height, hud_text, status, profile, panel,
                                  _text_floor(ui))
        if camera is not None:
            view_proj = camera_math.projection_matrix(camera, width / height) @ camera_math.view_matrix(camera)
            characters = self._characters(ui)
            self._draw_3d(camera, overlays, view_proj, ui, characters)
            selected = ui.selected_joint() if ui is not None else -1
            self.text.draw_labels(overlays, characters, self.skeleton_looks, view_proj, width,
                                  height, selected)
        self.text.draw(overlays, width, height, hud_text, status, profile)
        if ui is not None and overlays is not None:
            if self.ui_draw is None:
                self.ui_draw = UiDraw(self.window)
            self.ui_draw.draw_viewer_ui(ui, width, height, placed.boxes.get("panel"), placed.lines.get("panel", []))
            curves = ui.curve_frame()
            if curves is not None:
                if self.curve_draw is None:
                    self.curve_draw = CurveDraw(self.ui_draw)
                self.curve_draw.draw(*curves, width, height)

    def _characters(self, ui) -> list:
        """The store's groups drawn as characters: all but the comparison's B (drawn tinted)."""
        compared = ui.compared_group() if ui is not None else None
        return [group for group in self.store if group is not compared]

    def _draw_compared(self, view_proj: np.ndarray, camera: Camera, overlays: Overlays, ui) -> None:
        """The comparison's B (when shown) in its tint, over or beside A."""
        group = ui.compared_group() if ui is not None else None
        if group is None or group.count == 0:
            return
        tints = np.tile([*comparison.B_COLOR, comparison.B_ALPHA[ui.comparing.mode]], (group.count, 1))
        self.ghosts.draw_tinted(view_proj, camera, overlays, group, group, tints, self.mesh_looks,
                                self.skeleton_looks)

    def _draw_3d(self, camera: Camera, overlays: Overlays, view_proj: np.ndarray, ui,
                 characters: list) -> None:
        """The depth-tested passes, in their order (``view_proj``: world -> clip;
        ``characters``: the groups drawn as characters, :meth:`_characters`)."""
        with gl_draw.depth_tested():
            self.lines.update_grid(camera)
            if overlays.grid:
                self.lines.draw_grid(view_proj)
            if overlays.mesh:
                self.meshes.draw(view_proj, overlays, characters, self.mesh_looks, self.skeleton_looks)
                if overlays.xray:
                    gl_draw.clear_depth()           # the skeleton shows through
            frame = skeleton_frame(characters, self.skeleton_looks, camera, overlays, ui)
            if overlays.bones:
                self.skeleton.draw_bones(view_proj, frame)
            if overlays.axes:
                self.lines.draw_joint_axes(view_proj, frame.joints)
            if overlays.joints:
                self.skeleton.draw_joints(view_proj, frame)
            self.ghosts.draw(view_proj, camera, overlays, self.store, self.mesh_looks, self.skeleton_looks)
            self._draw_compared(view_proj, camera, overlays, ui)
            self.lines.draw_trail(view_proj, ui)
            if overlays.joints:
                self.skeleton.draw_on_top(view_proj, frame)


def _text_floor(ui) -> float | None:
    """The lowest pixel row the text blocks may use: above the open clip
    list and the curve view (plus the layout's margin), else None (above
    the timeline)."""
    if ui is None:
        return None
    tops = []
    if ui.clip_list.is_open and ui.list_layout is not None:
        tops.append(ui.list_layout.panel.top)
    curves = ui.curve_layout() if ui.layout is not None else None
    if curves is not None:
        tops.append(curves.top)
    return max(tops) + text_layout.MARGIN if tops else None
