"""The skeleton pass: joint cubes and bones of every character.

Per model, a :class:`SkeletonLook` holds what drawing its skeleton needs
(the visible joints, bone pairs, colours, names, the cube size); the
renderer keeps one per character group in a
:class:`~systems.render.per_group.PerGroup` (the joint labels and the
weights view read it too).  Per frame, :func:`skeleton_frame` gathers the
joints of every character (world space) into one :class:`SkeletonFrame`,
and :class:`SkeletonPass` draws its bones (one line draw) and cubes (one
instanced draw), then (:meth:`SkeletonPass.draw_on_top`, after the
translucent passes) the first character's selected joint again on top of
everything (its depth test starts afresh), so its neighbours never hide
it.  GL through :mod:`systems.render.gl_draw`.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from components.view.camera import Camera
from components.view.overlays import Overlays
from game.anim.pose_store import CharacterGroup
from game.core import topology
from game.core.model import Skeleton
from systems.render import gl_draw
from systems.render.per_group import PerGroup

BONE_COLOR = (0.96, 0.86, 0.55, 1.0)     # RGBA 0..1
JOINT_COLOR = (0.55, 0.75, 1.0)          # RGB 0..1 (the cubes' colours; the light shades them)
ROOT_COLOR = (1.0, 0.45, 0.15)
END_COLOR = (0.35, 0.90, 0.45)
SELECTED_COLOR = (1.0, 0.25, 0.9)
FLIP_COLOR = (1.0, 0.15, 0.15)           # joints whose rotation keys flip near now
UNMAPPED_COLOR = (0.42, 0.42, 0.46)      # joints a retarget left unmapped (while its clip plays)
BONE_WIDTH = 2.0                         # framebuffer pixels


class SkeletonLook:
    """Per-model drawing data: visible joints, bone pairs, colours, sizes."""

    def __init__(self, skeleton: Skeleton):
        tree = topology.VisibleTree(skeleton.parents, skeleton.hidden)
        self.visible = tree.visible
        position = tree.position                     # skeleton index -> index among the visible
        pairs = [(position[j], position[p]) for j, p in tree.parent.items() if p >= 0]
        self.child = np.array([c for c, _ in pairs], dtype=np.int64)
        self.parent = np.array([p for _, p in pairs], dtype=np.int64)
        colors = np.tile(JOINT_COLOR, (len(self.visible), 1))
        colors[skeleton.end_site[self.visible]] = END_COLOR
        colors[[position[j] for j in tree.children.get(-1, [])]] = ROOT_COLOR
        self.colors = colors
        self.names = [skeleton.names[j] for j in self.visible]
        self.position = position
        self.cube_size = None

    @classmethod
    def of(cls, group: CharacterGroup) -> "SkeletonLook":
        """The look of ``group``'s skeleton (the per-group cache's ``build``)."""
        return cls(group.model.skeleton)

    def selected_joint(self, overlays: Overlays) -> int:
        """Skeleton index of the selected joint (the selection wraps)."""
        return int(self.visible[overlays.selected % len(self.visible)]) if len(self.visible) else -1

    def size_from(self, centers: np.ndarray, extent: float) -> float:
        """Cube edge (world units) from the skeleton's own size (so centimetre
        and metre models look alike): a quarter of the median bone length,
        kept within [1.5 %, 4 %] of the character's extent in its first drawn
        pose (``centers``, world space; ``extent``, the clip's box, when the
        skeleton is a single point)."""
        if self.cube_size is None:
            lengths = np.linalg.norm(centers[self.child] - centers[self.parent], axis=1) \
                if len(self.child) else np.zeros(0)
            lengths = lengths[lengths > 1e-9]
            body = float(np.linalg.norm(np.ptp(centers, axis=0))) if len(centers) > 1 else 0.0
            body = body if body > 1e-9 else extent
            bone = float(np.median(lengths)) if len(lengths) else body * 0.05
            self.cube_size = float(np.clip(0.25 * bone, 0.015 * body, 0.04 * body))
        return self.cube_size


@dataclass
class SkeletonFrame:
    """This frame's joints of every character, world space."""

    centers: np.ndarray      # (N, 3) joint centres
    sizes: np.ndarray        # (N,) cube edges, world units
    colors: np.ndarray       # (N, 3) RGB 0..1
    bones: np.ndarray        # (2 * bones, 3) segment ends (empty unless bones are shown)
    joints: list             # per group: (world (n, Jv, 4, 4) of its visible joints, cube edge)
    on_top: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    # ^ indices into centers drawn again over everything: the first character's selected joint


def _selecting(overlays: Overlays, ui) -> bool:
    """A joint is being looked at: the weights view, a selection or the inspector."""
    return overlays.weights or (ui is not None and (ui.user_selected or ui.inspector_shown))


def _colors(group: CharacterGroup, look: SkeletonLook, overlays: Overlays, ui) -> np.ndarray:
    """(n * Jv, 3): each joint's colour; the selected joint lit when a
    joint is being looked at, the first character's flipping joints red,
    its joints a retarget left unmapped grey (while that clip plays);
    while comparing, the first character's joints by their error now
    (game.ui.comparison.error_colors; the selection and flips still win)."""
    tinted = look.colors.copy()
    first = ui is not None and group is ui.group()
    errors = ui.error_colors(look.visible) if first else None
    unmapped = ui.unmapped_mask(look.visible) if first else None
    if unmapped is not None:
        tinted[unmapped] = UNMAPPED_COLOR
    selecting = _selecting(overlays, ui)
    if selecting and len(look.visible):             # the selected joint
        tinted[overlays.selected % len(look.visible)] = SELECTED_COLOR
    tiled = np.tile(tinted, (group.count, 1))
    if errors is not None:
        tiled[:len(look.visible)] = errors
        if selecting and len(look.visible):
            tiled[overlays.selected % len(look.visible)] = SELECTED_COLOR
    if ui is not None and group is ui.group():      # the first character's flipping joints
        flipping = [look.position[j] for j in ui.flipping_joints() if j in look.position]
        tiled[flipping] = FLIP_COLOR
    return tiled


def framed_extent(camera: Camera) -> float:
    """The diagonal of the camera's framing box (world units; 1 before one is set)."""
    if camera.bounds_low is None:
        return 1.0
    return float(np.linalg.norm(np.asarray(camera.bounds_high) - camera.bounds_low)) or 1.0


def skeleton_frame(groups, looks: PerGroup[SkeletonLook], camera: Camera, overlays: Overlays,
                   ui=None) -> SkeletonFrame:
    """Joint centres/sizes/colours, bone segments and joint frames of every
    character of ``groups``; ``ui`` (a ViewerUi, or None) picks the lit joints."""
    extent = framed_extent(camera)
    centers, sizes, colors, bones, joints = [], [], [], [], []
    first = ui.group() if ui is not None else next((g for g in groups if g.count), None)
    on_top, offset = [], 0
    for group in groups:
        if group.count == 0:
            continue
        look = looks.get(group)
        if group is first and _selecting(overlays, ui) and len(look.visible):
            on_top.append(offset + overlays.selected % len(look.visible))
        offset += group.count * len(look.visible)
        world = group.world[:, look.visible]                    # (n, Jv, 4, 4)
        c = world[..., :3, 3]
        size = look.size_from(c[0], extent)
        centers.append(c.reshape(-1, 3))
        sizes.append(np.full(c.shape[0] * c.shape[1], size))
        colors.append(_colors(group, look, overlays, ui))
        if overlays.bones and len(look.child):
            bones.append(np.stack([c[:, look.child], c[:, look.parent]], axis=2).reshape(-1, 3))
        joints.append((world, size))
    join = lambda parts, width: np.concatenate(parts) if parts else np.zeros((0, width))
    return SkeletonFrame(join(centers, 3), join(sizes, 1).reshape(-1), join(colors, 3),
                         join(bones, 3), joints, np.array(on_top, np.int64))


class SkeletonPass:
    """Bones as one line draw, joints as one instanced cube draw."""

    def __init__(self, lines_program):
        """``lines_program``: the coloured-lines program (shared with the lines pass)."""
        self.lines_program = lines_program
        self.cubes_program = gl_draw.load_program("cubes")
        self.bones = gl_draw.LineBuffer(lines_program)
        self.cubes = gl_draw.CubeInstances(self.cubes_program)
        self.top = gl_draw.CubeInstances(self.cubes_program)      # the selected joint, on top

    def draw_bones(self, view_proj: np.ndarray, frame: SkeletonFrame) -> None:
        """A line (BONE_WIDTH pixels) from each visible joint to its visible parent."""
        with gl_draw.using(self.lines_program, view_proj):
            self.bones.set(frame.bones, BONE_COLOR)
            self.bones.draw(BONE_WIDTH)

    def draw_joints(self, view_proj: np.ndarray, frame: SkeletonFrame) -> None:
        """A lit cube at every joint of every character."""
        with gl_draw.using(self.cubes_program, view_proj, lit=True):
            self.cubes.set(frame.centers, frame.sizes, frame.colors)
            self.cubes.draw()

    def draw_on_top(self, view_proj: np.ndarray, frame: SkeletonFrame) -> None:
        """The depths drawn so far are forgotten and the ``frame.on_top``
        cubes (the selected joint) drawn again, so nothing in front of it
        hides it.  Call it last among the depth-tested passes."""
        if not len(frame.on_top):
            return
        with gl_draw.using(self.cubes_program, view_proj, lit=True):
            gl_draw.clear_depth()                    # its own faces still hide each other
            top = frame.on_top
            self.top.set(frame.centers[top], frame.sizes[top], frame.colors[top])
            self.top.draw()
