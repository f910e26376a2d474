"""Rendering system: draws the world once per frame (after the fixed steps).

3D pass (depth-tested): floor grid and world axes, meshes (one instanced
draw per mesh for every character), bones (a line from each visible joint
to its visible parent), joint cubes (one instanced draw for every joint of
every character; the selected joint and joints near a rotation-key flip
lit), each joint's local axes, the selected joint's motion trail.  2D pass:
joint name labels, HUD, help, the status line (loading, errors), and the
inspection UI (timeline, inspector panel, clip list; systems/render/ui_draw.py).  One
buffer per kind, rebuilt from the packed world matrices each frame.
Imports GL: only the window and the offscreen renderer use this module.
"""
from __future__ import annotations

import esper
import numpy as np
import pyglet
from pyglet import gl

from components.view.camera import Camera
from components.view.overlays import HELP, Overlays
from game.ui import camera_math
from systems.render import gl_draw
from game.anim import skinning
from game.anim.pose_store import CharacterGroup, PoseStore

BACKGROUND = (0.12, 0.13, 0.16, 1.0)
GRID_MINOR = (0.30, 0.32, 0.37, 1.0)
GRID_MAJOR = (0.46, 0.48, 0.55, 1.0)
AXIS_COLORS = np.array([[0.95, 0.25, 0.25, 1.0], [0.30, 0.90, 0.35, 1.0], [0.30, 0.50, 1.0, 1.0]])
BONE_COLOR = (0.96, 0.86, 0.55, 1.0)
JOINT_COLOR = (0.55, 0.75, 1.0)
ROOT_COLOR = (1.0, 0.45, 0.15)
END_COLOR = (0.35, 0.90, 0.45)
LIGHT = np.array([0.4, 0.8, 0.45]) / np.linalg.norm([0.4, 0.8, 0.45])
MAX_LABELS = 300
MESH_COLOR = (0.72, 0.70, 0.66)
SELECTED_COLOR = (1.0, 0.25, 0.9)
HUD_EVERY_FRAMES = 8     # the HUD's text is laid out again this often (~7 Hz at 60 FPS)
FLIP_COLOR = (1.0, 0.15, 0.15)
TRAIL_PAST = (0.95, 0.55, 0.25)
TRAIL_FUTURE = (0.35, 0.85, 1.0)


class _MeshLook:
    """GPU buffers of one model's triangle meshes (static), drawn per character."""

    def __init__(self, program, model):
        self.meshes = []
        self.textures = {}          # material index -> pyglet texture (or None)
        for mesh in model.meshes:
            if len(mesh.faces) == 0 or not np.all(np.isfinite(mesh.vertices)):
                continue
            joints, weights, _ = skinning.pack_weights(mesh)
            normals = mesh.normals if np.all(np.isfinite(mesh.normals)) else np.zeros_like(mesh.vertices)
            uvs = mesh.uvs if mesh.uvs is not None and np.all(np.isfinite(mesh.uvs)) else None
            self.meshes.append((mesh, gl_draw.MeshBuffer(program, mesh.vertices, normals,
                                                         joints, weights, mesh.faces, uvs)))
        for index, material in enumerate(model.materials):
            self.textures[index] = _load_texture(material.texture)
        self.heat_joint = None

    def show_weights_of(self, joint: int) -> None:
        """Upload each vertex's skin weight of skeleton joint ``joint``."""
        if joint == self.heat_joint:
            return
        for mesh, buffer in self.meshes:
            heat = np.zeros(len(mesh.vertices), np.float32)
            bones = np.flatnonzero(mesh.bone_joints == joint)
            picked = np.isin(mesh.weight_bone, bones)
            np.add.at(heat, mesh.weight_vertex[picked], mesh.weight_value[picked])
            buffer.set_heat(np.clip(heat, 0.0, 1.0))
        self.heat_joint = joint

    def texture_for(self, mesh):
        """The mesh's diffuse texture, when its material has one that loaded and it has UVs."""
        texture = self.textures.get(mesh.material_index)
        return texture if texture is not None and mesh.uvs is not None else None

    def delete(self) -> None:
        for _, buffer in self.meshes:
            buffer.delete()
        for texture in self.textures.values():
            if texture is not None:
                texture.delete()
        self.meshes, self.textures = [], {}


def _load_texture(path: str | None):
    """A pyglet texture of ``path``, or None if there is none or it cannot be decoded."""
    if not path:
        return None
    try:
        return pyglet.image.load(path).get_texture()
    except Exception:            # an unsupported or broken image: draw the colour only
        return None


class _SkeletonLook:
    """Per-model drawing data: visible joints, bone pairs, colours, sizes."""

    def __init__(self, group: CharacterGroup):
        skeleton = group.model.skeleton
        self.group = group
        self.visible = skeleton.visible_indices()
        position = {int(j): k for k, j in enumerate(self.visible)}
        pairs = [(k, position[p]) for k, j in enumerate(self.visible)
                 if (p := skeleton.visible_parent(int(j))) >= 0]
        self.child = np.array([c for c, _ in pairs], dtype=np.int64)
        self.parent = np.array([p for _, p in pairs], dtype=np.int64)
        colors = np.tile(JOINT_COLOR, (len(self.visible), 1))
        colors[skeleton.end_site[self.visible]] = END_COLOR
        roots = [k for k, j in enumerate(self.visible) if skeleton.visible_parent(int(j)) < 0]
        colors[roots] = ROOT_COLOR
        self.colors = colors
        self.names = [skeleton.names[j] for j in self.visible]
        self.position = position                     # skeleton index -> index among the visible
        self.cube_size = None

    def selected_joint(self, overlays: Overlays) -> int:
        """Skeleton index of the selected joint (the selection wraps)."""
        return int(self.visible[overlays.selected % len(self.visible)]) if len(self.visible) else -1

    def size_from(self, centers: np.ndarray, extent: float) -> float:
        """Cube edge from the skeleton's own size (so centimetre and metre
        models look alike): a quarter of the median bone length, kept within
        [1.5 %, 4 %] of the character's extent in its first drawn pose
        (``extent``, the clip's box, when the skeleton is a single point)."""
        if self.cube_size is None:
            lengths = np.linalg.norm(centers[self.child] - centers[self.parent], axis=1) \
                if len(self.child) else np.zeros(0)
            lengths = lengths[lengths > 1e-9]
            body = float(np.linalg.norm(np.ptp(centers, axis=0))) if len(centers) > 1 else 0.0
            body = body if body > 1e-9 else extent
            bone = float(np.median(lengths)) if len(lengths) else body * 0.05
            self.cube_size = float(np.clip(0.25 * bone, 0.015 * body, 0.04 * body))
        return self.cube_size


def nice_step(length: float) -> float:
    """1, 2 or 5 times a power of ten, near ``length``."""
    power = 10.0 ** np.floor(np.log10(max(length, 1e-12)))
    for factor in (1.0, 2.0, 5.0, 10.0):
        if factor * power >= length:
            return factor * power
    return 10.0 * power


def grid_lines(low: np.ndarray, high: np.ndarray):
    """Floor grid under the box [low, high] (at its lowest y) and world axes at the origin."""
    size = float(max(high[0] - low[0], high[2] - low[2], high[1] - low[1], 1e-3))
    step = nice_step(size / 10.0)
    half = np.ceil(1.2 * size / step) * step
    cx = np.round((low[0] + high[0]) / 2 / step) * step
    cz = np.round((low[2] + high[2]) / 2 / step) * step
    y = float(low[1])
    points, colors = [], []
    for k, offset in enumerate(np.arange(-half, half + step / 2, step)):
        color = GRID_MAJOR if int(round(offset / step)) % 5 == 0 else GRID_MINOR
        points += [[cx + offset, y, cz - half], [cx + offset, y, cz + half],
                   [cx - half, y, cz + offset], [cx + half, y, cz + offset]]
        colors += [color] * 4
    axis_length = 2 * step
    for axis in range(3):
        tip = np.zeros(3)
        tip[axis] = axis_length
        points += [[0, 0, 0], tip.tolist()]
        colors += [AXIS_COLORS[axis]] * 2
    return np.array(points), np.array(colors), step


class RenderSystem:
    """Draws the store's characters as seen by the first Camera entity."""

    def __init__(self, store: PoseStore, window=None):
        """``window``: the pyglet window whose projection the 2D UI sets to
        framebuffer pixels (HiDPI); None offscreen (window = framebuffer)."""
        self.store = store
        self.window = window
        self.ui = None
        self.ui_draw = None
        self._hud_frames = 0
        self.lines_program = gl_draw.load_program("lines")
        self.cubes_program = gl_draw.load_program("cubes")
        self.grid = gl_draw.LineBuffer(self.lines_program)
        self.bones = gl_draw.LineBuffer(self.lines_program)
        self.axes = gl_draw.LineBuffer(self.lines_program)
        self.cubes = gl_draw.CubeInstances(self.cubes_program)
        self.trail = gl_draw.LineBuffer(self.lines_program)
        self.skinned_program = gl_draw.load_program("skinned")
        self.palette = gl_draw.PaletteTexture()
        self.mesh_looks: dict[int, _MeshLook] = {}
        self.looks: dict[int, _SkeletonLook] = {}
        self._grid_for = None
        self.grid_step = 1.0
        self.text_batch = pyglet.graphics.Batch()
        self.labels: list[pyglet.text.Label] = []
        self.hud = pyglet.text.Label("", x=10, y=10, anchor_y="top", multiline=True, width=900,
                                     font_name="monospace", font_size=10, color=(235, 235, 235, 255))
        self.status = pyglet.text.Label("", font_size=16, anchor_x="center", anchor_y="center",
                                        color=(255, 235, 160, 255))
        half = (len(HELP) + 1) // 2                  # two columns: fits a 720-pixel window
        self.help = [pyglet.text.Label("\n".join(f"{keys:<20} {what}" for keys, what in column),
                                       anchor_x="left", anchor_y="top", multiline=True, width=630,
                                       font_name="monospace", font_size=9, color=(255, 255, 255, 255))
                     for column in (HELP[:half], HELP[half:])]
        self.help_box = pyglet.shapes.Rectangle(0, 0, 1260, 17 * half + 26, color=(0, 0, 0, 225))

    def _view(self):
        for _, (camera, overlays) in esper.get_components(Camera, Overlays):
            return camera, overlays
        return None, None

    def draw(self, width: int, height: int, hud_text: str = "", status: str = "", ui=None) -> None:
        """Draw one frame into the current framebuffer of ``width`` x ``height``
        pixels; ``ui`` (a game.ui.viewer_ui.ViewerUi) adds the inspection UI."""
        if width <= 0 or height <= 0:
            return                                  # minimised or zero-size window
        self.ui = ui
        if ui is not None:
            ui.set_size(width, height)
        gl.glViewport(0, 0, width, height)
        gl.glClearColor(*BACKGROUND)
        gl.glClear(gl.GL_COLOR_BUFFER_BIT | gl.GL_DEPTH_BUFFER_BIT)
        camera, overlays = self._view()
        self._prune_looks()
        if camera is not None:
            view_proj = camera_math.projection_matrix(camera, width / height) @ camera_math.view_matrix(camera)
            self._draw_3d(camera, overlays, view_proj)
            self._draw_labels(overlays, view_proj, width, height)
        self._draw_text(overlays, width, height, hud_text, status)
        if ui is not None and overlays is not None:
            self._draw_ui(ui, overlays, width, height)

    def _set_hud(self, text: str) -> None:
        """Lay the HUD out again (pyglet: ~2 ms a time) at most every
        HUD_EVERY_FRAMES frames (its numbers change every frame; the timeline
        shows the exact time), at once when its number of lines changes."""
        self._hud_frames += 1
        old = self.hud.text
        if text == old:
            return
        if old.count("\n") != text.count("\n") or self._hud_frames >= HUD_EVERY_FRAMES:
            self.hud.text = text
            self._hud_frames = 0

    def _draw_ui(self, ui, overlays: Overlays, width: int, height: int) -> None:
        """Timeline (always), inspector panel (I, or after picking), clip list (Tab)."""
        if self.ui_draw is None:
            from systems.render.ui_draw import UiDraw
            self.ui_draw = UiDraw(self.window)
        state = ui.timeline_state()
        if state is not None:
            self.ui_draw.draw_timeline(*state)
        if ui.inspector_shown:
            self.ui_draw.draw_inspector(ui.panel_lines(), width, height)
        playback = ui.playback()
        if ui.clip_list.is_open and playback is not None:
            self.ui_draw.draw_clip_list(ui.list_layout, ui.data.rows, ui.clip_list, playback.clip,
                                        width, height)

    def _draw_3d(self, camera: Camera, overlays: Overlays, view_proj: np.ndarray) -> None:
        gl.glEnable(gl.GL_DEPTH_TEST)
        gl.glDepthFunc(gl.GL_LEQUAL)
        self._update_grid(camera)
        if overlays.grid:
            self.lines_program.use()
            gl_draw.set_matrix(self.lines_program, "view_proj", view_proj)
            self.grid.draw()
            self.lines_program.stop()
        if overlays.mesh:
            self._draw_meshes(view_proj, overlays)
            if overlays.xray:
                gl.glClear(gl.GL_DEPTH_BUFFER_BIT)          # the skeleton shows through
        centers, sizes, colors, bone_points, axis_points = self._skeleton_geometry(camera, overlays)
        self.lines_program.use()
        gl_draw.set_matrix(self.lines_program, "view_proj", view_proj)
        if overlays.bones:
            self.bones.set(bone_points, BONE_COLOR)
            self.bones.draw(2.0)
        if overlays.axes and len(axis_points):
            self.axes.set(axis_points, np.tile(np.repeat(AXIS_COLORS, 2, axis=0), (len(axis_points) // 6, 1)))
            self.axes.draw(2.0)
        self.lines_program.stop()
        self._draw_trail(view_proj)
        if overlays.joints:
            self.cubes_program.use()
            gl_draw.set_matrix(self.cubes_program, "view_proj", view_proj)
            self.cubes_program["light_dir"] = tuple(LIGHT)
            self.cubes.set(centers, sizes, colors)
            self.cubes.draw()
            self.cubes_program.stop()
        gl.glDisable(gl.GL_DEPTH_TEST)

    def _draw_trail(self, view_proj: np.ndarray) -> None:
        """The selected joint's path over the past (orange: where it was) and
        next (blue) second, fading out away from now (alpha blended), broken
        where a looping clip wraps."""
        trail = self.ui.trail() if self.ui is not None else None
        if trail is None:
            return
        points, alpha = trail
        past, keep = self.ui.trail_style()
        colors = np.empty((len(points), 4))
        colors[:] = (*TRAIL_FUTURE, 1.0)
        colors[past] = (*TRAIL_PAST, 1.0)
        colors[:, 3] = alpha
        starts = np.flatnonzero(keep)                  # no segment across a loop's wrap
        segments = np.stack([starts, starts + 1], axis=1).reshape(-1)
        gl.glEnable(gl.GL_BLEND)
        gl.glBlendFunc(gl.GL_SRC_ALPHA, gl.GL_ONE_MINUS_SRC_ALPHA)
        self.lines_program.use()
        gl_draw.set_matrix(self.lines_program, "view_proj", view_proj)
        self.trail.set(points[segments], colors[segments])
        self.trail.draw(3.0)
        self.lines_program.stop()
        gl.glDisable(gl.GL_BLEND)

    def _draw_meshes(self, view_proj: np.ndarray, overlays: Overlays) -> None:
        """Every character's meshes: skinned by its joint palette, or rigid
        with its node's transform (animated when the node is a joint)."""
        program = self.skinned_program
        program.use()
        gl_draw.set_matrix(program, "view_proj", view_proj)
        program["light_dir"] = tuple(LIGHT)
        program["color"] = MESH_COLOR
        program["palette"] = 0
        program["diffuse_map"] = 1
        program["show_weights"] = int(overlays.weights)
        if overlays.wireframe:
            gl.glPolygonMode(gl.GL_FRONT_AND_BACK, gl.GL_LINE)
        for group in self.store:
            if group.count == 0:
                continue
            key = id(group)
            look = self.mesh_looks.get(key)
            if look is None:
                look = self.mesh_looks[key] = _MeshLook(program, group.model)
            if overlays.weights:
                look.show_weights_of(self._look(group).selected_joint(overlays))
            materials = group.model.materials
            for mesh, buffer in look.meshes:
                # a palette row holds 4 texels per matrix: past the texture size, draw rigid
                skinned = 0 < len(mesh.bone_joints) < self.palette.max_size // 4
                program["color"] = materials[mesh.material_index].diffuse \
                    if 0 <= mesh.material_index < len(materials) else MESH_COLOR
                texture = look.texture_for(mesh)
                program["textured"] = int(texture is not None)
                if texture is not None:
                    gl.glActiveTexture(gl.GL_TEXTURE1)
                    gl.glBindTexture(texture.target, texture.id)
                matrices = self._instance_matrices(group, mesh, skinned)
                program["skinned"] = int(skinned)
                program["rigid_index"] = matrices.shape[1] - 1
                chunk = self.palette.max_size
                for start in range(0, group.count, chunk):   # one draw per mesh (per 16k characters)
                    part = matrices[start:start + chunk]
                    self.palette.upload(part)
                    self.palette.bind(0)
                    buffer.draw(len(part))
        gl.glPolygonMode(gl.GL_FRONT_AND_BACK, gl.GL_FILL)
        program.stop()

    @staticmethod
    def _instance_matrices(group: CharacterGroup, mesh, skinned: bool) -> np.ndarray:
        """(n, B + 1, 4, 4) per character: the mesh's joint palette (when
        skinned) and, last, its rigid transform (its node's world matrix)."""
        if mesh.node_joint >= 0:
            rigid = group.world[:, mesh.node_joint] @ mesh.node_offset.astype(group.world.dtype)
        else:
            rigid = group.placement @ mesh.node_matrix
        rigid = rigid[:, None].astype(np.float32)
        if not skinned:
            return rigid
        return np.concatenate([skinning.joint_palette(group.world, mesh).astype(np.float32), rigid], axis=1)

    def _update_grid(self, camera: Camera) -> None:
        if camera.bounds_low is None:
            return
        key = (tuple(camera.bounds_low), tuple(camera.bounds_high))
        if key != self._grid_for:
            points, colors, self.grid_step = grid_lines(camera.bounds_low, camera.bounds_high)
            self.grid.set(points, colors)
            self._grid_for = key

    def _look(self, group: CharacterGroup) -> _SkeletonLook:
        key = id(group)
        look = self.looks.get(key)
        if look is None or look.group is not group:
            look = self.looks[key] = _SkeletonLook(group)
        return look

    def _prune_looks(self) -> None:
        """Forget drawing data of groups no longer in the store (a model was replaced)."""
        alive = {id(group) for group in self.store}
        for key in [k for k in self.looks if k not in alive]:
            del self.looks[key]
        for key in [k for k in self.mesh_looks if k not in alive]:
            self.mesh_looks.pop(key).delete()          # free the model's GL buffers

    def _skeleton_geometry(self, camera: Camera, overlays: Overlays):
        """Joint centres/sizes/colours, bone segments and axis segments of every character."""
        extent = 1.0
        if camera.bounds_low is not None:
            extent = float(np.linalg.norm(camera.bounds_high - camera.bounds_low)) or 1.0
        centers, sizes, colors, bones, axes = [], [], [], [], []
        for group in self.store:
            if group.count == 0:
                continue
            look = self._look(group)
            world = group.world[:, look.visible]                    # (n, Jv, 4, 4)
            c = world[..., :3, 3]
            size = look.size_from(c[0], extent)
            centers.append(c.reshape(-1, 3))
            sizes.append(np.full(c.shape[0] * c.shape[1], size))
            tinted = look.colors.copy()
            ui = self.ui
            selecting = overlays.weights or (ui is not None and (ui.user_selected or ui.inspector_shown))
            if selecting and len(look.visible):             # the selected joint
                tinted[overlays.selected % len(look.visible)] = SELECTED_COLOR
            tiled = np.tile(tinted, (group.count, 1))
            if ui is not None and group is ui._group():      # the first character's flipping joints
                flipping = [look.position[j] for j in ui.flipping_joints() if j in look.position]
                tiled[flipping] = FLIP_COLOR
            colors.append(tiled)
            if overlays.bones and len(look.child):
                bones.append(np.stack([c[:, look.child], c[:, look.parent]], axis=2).reshape(-1, 3))
            if overlays.axes:
                axes.append(self._axis_segments(world, c, 3 * size))
        join = lambda parts, width: np.concatenate(parts) if parts else np.zeros((0, width))
        return join(centers, 3), join(sizes, 1).reshape(-1), join(colors, 3), join(bones, 3), join(axes, 3)

    @staticmethod
    def _axis_segments(world: np.ndarray, centers: np.ndarray, length: float) -> np.ndarray:
        """(n * Jv * 6, 3): for each joint, segments along its local x, y, z."""
        basis = world[..., :3, :3]
        basis = basis / np.maximum(np.linalg.norm(basis, axis=-2, keepdims=True), 1e-12)
        tips = centers[..., None, :] + length * np.swapaxes(basis, -1, -2)     # (n, Jv, 3 axes, 3)
        starts = np.broadcast_to(centers[..., None, :], tips.shape)
        return np.stack([starts, tips], axis=-2).reshape(-1, 3)

    def _draw_labels(self, overlays: Overlays, view_proj: np.ndarray, width: int, height: int) -> None:
        if not overlays.names:
            return
        group = next((g for g in self.store if g.count), None)
        if group is None:
            return
        look = self._look(group)
        names = look.names[:MAX_LABELS]
        while len(self.labels) < len(names):
            self.labels.append(pyglet.text.Label("", font_size=9, color=(255, 255, 210, 255),
                                                 batch=self.text_batch))
        centers = group.world[0, look.visible[:len(names)], :3, 3]
        x, y, depth = camera_math.project(view_proj, centers, width, height).T
        for k, label in enumerate(self.labels):
            shown = k < len(names) and bool(-1.0 <= depth[k] <= 1.0)
            label.visible = bool(shown)
            if shown:
                label.text = names[k]
                label.x, label.y = float(x[k]) + 4, float(y[k]) + 4
        self.text_batch.draw()

    def _draw_text(self, overlays, width: int, height: int, hud_text: str, status: str) -> None:
        if overlays is not None and overlays.hud and hud_text:
            self._set_hud(hud_text)
            self.hud.x, self.hud.y = 10, height - 10
            self.hud.draw()
        if status:
            if self.status.text != status:
                self.status.text = status
            self.status.x, self.status.y = width // 2, height // 2
            self.status.draw()
        if overlays is not None and overlays.help:
            box = self.help_box
            box.x, box.y = width // 2 - box.width // 2, height // 2 - box.height // 2
            box.draw()
            for k, column in enumerate(self.help):
                column.x, column.y = box.x + 12 + k * (box.width // 2), box.y + box.height - 12
                column.draw()
