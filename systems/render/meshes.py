"""The meshes pass: every character's triangle meshes, morphed and skinned on the GPU.

Per model, a :class:`MeshLook` holds the static GPU buffers of its meshes
(vertices in their node's space, normals, four joints and weights per
vertex, UVs, and the position and normal deltas of the mesh's morph
targets in a float texture), its materials' diffuse textures and the
skin-weight "heat" of one joint (the weights view).  The renderer keeps
one per character group in a :class:`~systems.render.per_group.PerGroup`
(built with :meth:`MeshPass.look_for`, freed with :meth:`MeshLook.delete`).

Per frame, :meth:`MeshPass.draw` uploads each mesh's matrices for every
character of its group (the joint palette, mesh node space -> world, and
the rigid transform) into one palette texture, a row per character, and,
for a mesh with morph targets, its characters' nonzero morph weights into
one weights texture (:func:`instance_morphs`), a row per character, and
draws the mesh once, instanced, for all of them: the vertex shader morphs
each vertex (in the mesh's node space), then skins it, as glTF does.  A
mesh without targets, or whose characters' weights are all 0, is drawn by
the program compiled without the morph code (it costs nothing there).
:meth:`MeshPass.draw_ghosts` draws a group of ghosts the same way, one
instanced draw per mesh, with the ``GHOST`` programs: a colour and alpha
per instance instead of the material (the caller sets the blending).
GL through :mod:`systems.render.gl_draw`.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from components.view.overlays import Overlays
from game.anim import ghosts, skinning
from game.anim.pose_store import CharacterGroup
from game.core.model import Mesh, Model
from systems.render import gl_draw
from systems.render.per_group import PerGroup

MESH_COLOR = (0.72, 0.70, 0.66)          # linear RGB, meshes without a material


class MeshLook:
    """GPU buffers of one model's triangle meshes (static), drawn per character.

    ``meshes``: ``(mesh, buffer, first_slot)`` per drawn mesh, ``first_slot``
    its first morph slot in ``CharacterGroup.weights`` (``Model.morph_bases``).
    A mesh whose targets do not fit one texture (:meth:`MorphTargets.fits`)
    is drawn unmorphed.  :meth:`ghost_meshes`: the same meshes as the ghosts
    draw them (welded and, when large, simplified:
    :func:`game.anim.ghosts.ghost_mesh`), made when first asked for.
    """

    def __init__(self, program, model: Model):
        self.meshes: list[tuple[Mesh, gl_draw.MeshBuffer, int]] = []
        self.ghosts: list[tuple[Mesh, gl_draw.MeshBuffer, int, str | None]] | None = None
        self.textures = {}          # material index -> pyglet texture (or None)
        limit = gl_draw.max_texture_size()
        for mesh, first_slot in zip(model.meshes, model.morph_bases()):
            if len(mesh.faces) == 0 or not np.all(np.isfinite(mesh.vertices)):
                continue
            joints, weights, _ = skinning.pack_weights(mesh)
            normals = mesh.normals if np.all(np.isfinite(mesh.normals)) else np.zeros_like(mesh.vertices)
            uvs = mesh.uvs if mesh.uvs is not None and np.all(np.isfinite(mesh.uvs)) else None
            morph = None
            if mesh.morph_count and gl_draw.MorphTargets.fits(mesh.morph_count, len(mesh.vertices), limit):
                morph = gl_draw.MorphTargets(mesh.morph_positions, mesh.morph_normals)
            self.meshes.append((mesh, gl_draw.MeshBuffer(program, mesh.vertices, normals, joints,
                                                         weights, mesh.faces, uvs, morph),
                                int(first_slot)))
        for index, material in enumerate(model.materials):
            self.textures[index] = gl_draw.load_texture(material.texture)
        self.heat_joint = None

    def show_weights_of(self, joint: int) -> None:
        """Upload each vertex's skin weight of skeleton joint ``joint``."""
        if joint == self.heat_joint:
            return
        for mesh, buffer, _ in self.meshes:
            heat = np.zeros(len(mesh.vertices), np.float32)
            bones = np.flatnonzero(mesh.bone_joints == joint)
            picked = np.isin(mesh.weight_bone, bones)
            np.add.at(heat, mesh.weight_vertex[picked], mesh.weight_value[picked])
            buffer.set_heat(np.clip(heat, 0.0, 1.0))
        self.heat_joint = joint

    def ghost_meshes(self, program) -> list[tuple[Mesh, gl_draw.MeshBuffer, int, str | None]]:
        """``(mesh, buffer, first_slot, front)`` per drawn mesh, its buffer
        the ghosts' lighter mesh (:func:`game.anim.ghosts.ghost_mesh`, made
        now the first time: ~50 us a triangle for a large mesh), ``front``
        the way its faces wind ("ccw", "cw"; None: unknown, cull none)."""
        if self.ghosts is None:
            self.ghosts = []
            for mesh, buffer, first_slot in self.meshes:
                joints, weights, _ = skinning.pack_weights(mesh)
                welded = ghosts.ghost_mesh(mesh, joints, weights)
                morph = None
                if buffer.morph is not None:
                    morph = gl_draw.MorphTargets(welded.morph_positions, welded.morph_normals)
                self.ghosts.append((mesh, gl_draw.MeshBuffer(program, welded.vertices, welded.normals,
                                                             welded.joints, welded.weights, welded.faces,
                                                             None, morph), first_slot, welded.front))
        return self.ghosts

    def texture_for(self, mesh: Mesh):
        """The mesh's diffuse texture, when its material has one that loaded and it has UVs."""
        texture = self.textures.get(mesh.material_index)
        return texture if texture is not None and mesh.uvs is not None else None

    def delete(self) -> None:
        """Free the GL buffers and textures (the look draws nothing afterwards)."""
        for _, buffer, _ in self.meshes:
            buffer.delete()
        for _, buffer, _, _ in self.ghosts or []:
            buffer.delete()
        for texture in self.textures.values():
            if texture is not None:
                texture.delete()
        self.meshes, self.textures, self.ghosts = [], {}, []


def instance_matrices(group: CharacterGroup, mesh: Mesh, skinned: bool) -> np.ndarray:
    """(n, B + 1, 4, 4) float32 per character: the mesh's joint palette (when
    skinned; mesh node space -> world) and, last, its rigid transform (its
    node's world matrix)."""
    if mesh.node_joint >= 0:
        rigid = group.world[:, mesh.node_joint] @ mesh.node_offset.astype(group.world.dtype)
    else:
        rigid = group.placement @ mesh.node_matrix
    rigid = rigid[:, None].astype(np.float32)
    if not skinned:
        return rigid
    return np.concatenate([skinning.joint_palette(group.world, mesh).astype(np.float32), rigid], axis=1)


def instance_morphs(group: CharacterGroup, mesh: Mesh, first_slot: int) -> np.ndarray:
    """(n, K, 2) float32 per character: (target index, weight) of each of
    ``mesh``'s targets whose weight is not 0, in target order, then (0, 0)
    up to K, the most any character has (K = 0: no character is morphed).
    The weights are the mesh's slots ``first_slot:first_slot + T`` of
    ``group.weights``; one that is not finite (NaN: not written yet) is the
    mesh's default (``mesh.morph_defaults``)."""
    count = mesh.morph_count
    weights = group.weights[:, first_slot:first_slot + count]
    weights = np.where(np.isfinite(weights), weights, mesh.morph_defaults).astype(np.float32)
    active = weights != 0
    most = int(active.sum(axis=1).max(initial=0))
    entries = np.zeros((len(weights), most, 2), np.float32)
    if most:
        order = np.argsort(~active, axis=1, kind="stable")[:, :most]   # nonzero first, in order
        entries[..., 1] = np.take_along_axis(weights, order, axis=1)
        entries[..., 0] = np.where(entries[..., 1] != 0, order, 0)
    return entries


class _Job(NamedTuple):
    """One mesh of one group to draw this frame (``morphs``: its
    :func:`instance_morphs`, None when it is drawn unmorphed; ``front``: a
    ghost mesh's winding, whose back faces are culled)."""
    group: CharacterGroup
    mesh: Mesh
    buffer: gl_draw.MeshBuffer
    look: MeshLook
    morphs: np.ndarray | None
    front: str | None = None


class MeshPass:
    """Draws every group's meshes with the skinning programs, one palette
    texture and one morph weights texture.

    Two programs of ``assets/shaders/skinned.vert``: ``program`` (no morph
    code: meshes without targets, or whose characters' weights are all 0
    this frame) and ``morph_program`` (``MORPH_TARGETS``: the others); each
    frame draws the first kind, then the second, each in one sweep.
    """

    def __init__(self):
        self.program = gl_draw.load_program("skinned")
        self.morph_program = gl_draw.load_program("skinned", ("MORPH_TARGETS",))
        self.palette = gl_draw.PaletteTexture()
        self.morph_weights = gl_draw.MorphWeights()
        self._ghosts = None         # the GHOST programs (plain, morphed), made when first drawn
        self.tints: gl_draw.TintTexture | None = None      # the ghosts' colours, likewise

    def look_for(self, group: CharacterGroup) -> MeshLook:
        """A new :class:`MeshLook` of ``group``'s model (the per-group cache's ``build``)."""
        return MeshLook(self.program, group.model)

    def draw(self, view_proj: np.ndarray, overlays: Overlays, groups, looks: PerGroup[MeshLook],
             skeletons: PerGroup) -> None:
        """Every character's meshes: morphed by its weights, then skinned by
        its joint palette, or rigid with its node's transform (animated when
        the node is a joint).  ``view_proj``: world -> clip; ``looks``: the
        per-group mesh buffers; ``skeletons``: the per-group skeleton looks
        (the selected joint, whose weights the weights view shows)."""
        jobs = []
        for group in groups:
            if group.count == 0:
                continue
            look = looks.get(group)
            if overlays.weights:
                look.show_weights_of(skeletons.get(group).selected_joint(overlays))
            jobs += _jobs(group, look)
        self._sweep(view_proj, overlays, jobs, (self.program, self.morph_program))

    def draw_ghosts(self, view_proj: np.ndarray, overlays: Overlays, group: CharacterGroup,
                    look: MeshLook, tints: np.ndarray) -> None:
        """The ghosts of ``group`` (rows posed like characters) with the
        meshes of ``look`` (their model's, the characters' buffers), each
        row in its colour ``tints`` (n, 4) RGBA 0..1, shaded; one instanced
        draw per mesh, its back faces culled where its winding is known.
        The caller sets blending and depth writes."""
        if group.count == 0:
            return
        if self._ghosts is None:
            self._ghosts = (gl_draw.load_program("skinned", ("GHOST",)),
                            gl_draw.load_program("skinned", ("GHOST", "MORPH_TARGETS")))
            self.tints = gl_draw.TintTexture()
        jobs = _jobs(group, look, look.ghost_meshes(self._ghosts[0]))
        self._sweep(view_proj, overlays, jobs, self._ghosts, np.asarray(tints, np.float32))

    def _sweep(self, view_proj, overlays: Overlays, jobs: list, programs, tints=None) -> None:
        """Draw ``jobs``: the unmorphed ones with ``programs[0]``, then the
        morphed ones with ``programs[1]``; ``tints``: the ghosts' colours
        (the GHOST programs), None for characters."""
        for program, morphed in zip(programs, (False, True)):
            todo = [job for job in jobs if (job.morphs is not None) == morphed]
            if not todo:
                continue
            with gl_draw.using(program, view_proj, lit=True):
                program["palette"] = 0
                if tints is None:
                    program["diffuse_map"] = 1
                    program["show_weights"] = int(overlays.weights)
                else:
                    program["tints"] = gl_draw.TintTexture.UNIT
                if morphed:
                    program["morph_deltas"] = gl_draw.MorphTargets.UNIT
                    program["morph_weights"] = gl_draw.MorphWeights.UNIT
                with gl_draw.wireframe(overlays.wireframe):
                    for job in todo:
                        with gl_draw.back_faces_culled(job.front):
                            self._draw_mesh(program, job, tints)

    def _draw_mesh(self, program, job: _Job, tints=None) -> None:
        """One mesh for all of its group's characters: its colour or texture
        (or each row's tint: ``tints``), its matrices (and morph weights),
        one instanced draw (per ``max_size`` characters)."""
        group, mesh, buffer = job.group, job.mesh, job.buffer
        # a palette row holds 4 texels per matrix: past the texture size, draw rigid
        skinned = 0 < len(mesh.bone_joints) < self.palette.max_size // 4
        if tints is None:
            materials = group.model.materials
            program["color"] = materials[mesh.material_index].diffuse \
                if 0 <= mesh.material_index < len(materials) else MESH_COLOR
            texture = job.look.texture_for(mesh)
            program["textured"] = int(texture is not None)
            if texture is not None:
                gl_draw.bind_texture(texture, 1)
        matrices = instance_matrices(group, mesh, skinned)
        program["skinned"] = int(skinned)
        program["rigid_index"] = matrices.shape[1] - 1
        if job.morphs is not None:
            set_morphs(program, buffer.morph, job.morphs)
        chunk = self.palette.max_size
        for start in range(0, group.count, chunk):   # one draw per mesh (per 16k characters)
            part = matrices[start:start + chunk]
            self.palette.upload(part)
            self.palette.bind(0)
            if job.morphs is not None:
                self.morph_weights.upload(job.morphs[start:start + chunk])
            if tints is not None:
                self.tints.upload(tints[start:start + chunk])
            buffer.draw(len(part))


def _jobs(group: CharacterGroup, look: MeshLook, meshes=None) -> list[_Job]:
    """The meshes of ``look`` (or ``meshes``: its :meth:`MeshLook.ghost_meshes`)
    to draw for every row of ``group`` (with their morph weights when any
    row is morphed)."""
    jobs = []
    for mesh, buffer, first_slot, *front in look.meshes if meshes is None else meshes:
        morphs = instance_morphs(group, mesh, first_slot) if buffer.morph is not None else None
        jobs.append(_Job(group, mesh, buffer, look,
                         morphs if morphs is not None and morphs.shape[1] else None, *front))
    return jobs


def set_morphs(program, morph: gl_draw.MorphTargets, morphs: np.ndarray) -> None:
    """The morph program's uniforms for one mesh's ``morph`` deltas (bound
    to their unit) and its characters' ``morphs`` (:func:`instance_morphs`,
    K > 0 entries a row)."""
    program["morph_count"] = morphs.shape[1]
    program["morph_targets"] = morph.count
    program["morph_width"] = morph.width
    program["morph_rows"] = morph.rows
    morph.bind()
