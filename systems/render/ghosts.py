"""The ghosts pass: the first character's ghosts (onion skin,
:mod:`game.anim.ghosts`), mesh and skeleton, translucent and tinted by time.

Each ghost is a row of the ghosts' own group (``store.ghosts.group``),
drawn through the crowd's instancing: one instanced draw per mesh for all
ghosts (the characters' GPU meshes, the ``GHOST`` skinning programs, a
colour and alpha per instance), one line draw for all their bones and one
instanced cube draw for all their joints (smaller cubes than the
characters', :data:`CUBE_SCALE`).  Past ghosts are the motion
trail's past colour, future ones its future colour
(:data:`systems.render.lines.TRAIL_PAST` / ``TRAIL_FUTURE``: one
definition), each with its alpha (fading away from now).  Drawn after the
opaque passes with depth testing but no depth writes (what is in front of a
ghost hides it; a ghost hides nothing drawn later, the other ghosts
included), alpha blended (both sides of a mesh: files do not agree on
which way their faces wind).  Mesh, bones and joints follow the same
overlay switches as the characters'.  GL through :mod:`systems.render.gl_draw`.
"""
from __future__ import annotations

import numpy as np

from components.view.camera import Camera
from components.view.overlays import Overlays
from game.anim.pose_store import CharacterGroup
from systems.render import gl_draw
from systems.render.lines import TRAIL_FUTURE, TRAIL_PAST
from systems.render.meshes import MeshLook, MeshPass
from systems.render.per_group import PerGroup
from systems.render.skeleton import BONE_WIDTH, SkeletonLook, framed_extent

CUBE_SCALE = 0.6         # a ghost's joint cubes, relative to the character's (less to blend)


def ghost_tints(past: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """(m, 4) RGBA per ghost: the trail's past or future colour, ``alpha``."""
    tints = np.empty((len(past), 4))
    tints[:, :3] = np.where(np.asarray(past, bool)[:, None], TRAIL_PAST, TRAIL_FUTURE)
    tints[:, 3] = alpha
    return tints


def ghost_skeleton(group: CharacterGroup, look: SkeletonLook, tints: np.ndarray):
    """``(centers (m * Jv, 3), colors (m * Jv, 4), bones (2 * m * B, 3),
    bone_colors (2 * m * B, 4))``: every ghost's visible joints and bone
    segments (world space), each in its ghost's tint."""
    world = group.world[:, look.visible]                         # (m, Jv, 4, 4)
    centers = world[..., :3, 3]
    colors = np.repeat(tints, centers.shape[1], axis=0)
    bones = np.stack([centers[:, look.child], centers[:, look.parent]], axis=2)   # (m, B, 2, 3)
    bone_colors = np.repeat(tints, 2 * len(look.child), axis=0)
    return centers.reshape(-1, 3), colors, bones.reshape(-1, 3), bone_colors


class GhostPass:
    """Draws ``store.ghosts`` (see the module docstring)."""

    def __init__(self, lines_program, cubes_program, meshes: MeshPass):
        """The programs and mesh pass of the characters' passes (shared)."""
        self.lines_program = lines_program
        self.cubes_program = cubes_program
        self.meshes = meshes
        self.bones = gl_draw.LineBuffer(lines_program)
        self.cubes = gl_draw.CubeInstances(cubes_program)

    def draw(self, view_proj: np.ndarray, camera: Camera, overlays: Overlays, store,
             mesh_looks: PerGroup[MeshLook], skeleton_looks: PerGroup[SkeletonLook]) -> None:
        """The ghosts of ``store`` (a PoseStore), when shown and posed, with
        the GPU meshes and skeleton look of the character group of their model."""
        ghosts = store.ghosts
        if ghosts is None or not ghosts.settings.shown or ghosts.count == 0:
            return
        group = ghosts.group
        source = next((g for g in store if g.model is group.model and g.count), None)
        if source is None:
            return                                   # the model is being replaced
        self.draw_tinted(view_proj, camera, overlays, group, source, ghost_tints(ghosts.past, ghosts.alpha),
                         mesh_looks, skeleton_looks, CUBE_SCALE)

    def draw_tinted(self, view_proj: np.ndarray, camera: Camera, overlays: Overlays,
                    group: CharacterGroup, source: CharacterGroup, tints: np.ndarray,
                    mesh_looks: PerGroup[MeshLook], skeleton_looks: PerGroup[SkeletonLook],
                    cube_scale: float = 1.0) -> None:
        """Every row of ``group`` in its colour ``tints`` (n, 4) RGBA,
        translucent as the module doc says, with the GPU meshes and skeleton
        look of ``source`` (a character group of the same model: ``group``
        itself for characters drawn tinted, such as the comparison's B);
        joint cubes ``cube_scale`` times the characters'."""
        look = skeleton_looks.get(source)
        with gl_draw.translucent():
            if overlays.mesh:
                self.meshes.draw_ghosts(view_proj, overlays, group, mesh_looks.get(source), tints)
            if not (overlays.bones or overlays.joints) or not len(look.visible):
                return
            centers, colors, bones, bone_colors = ghost_skeleton(group, look, tints)
            size = look.size_from(source.world[0, look.visible, :3, 3], framed_extent(camera))
            if overlays.bones and len(bones):
                with gl_draw.using(self.lines_program, view_proj):
                    self.bones.set(bones, bone_colors)
                    self.bones.draw(BONE_WIDTH)
            if overlays.joints:
                with gl_draw.using(self.cubes_program, view_proj, lit=True), \
                        gl_draw.back_faces_culled("ccw"):
                    self.cubes.set(centers, cube_scale * size, colors)
                    self.cubes.draw()
