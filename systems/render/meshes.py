"""The meshes pass: every character's triangle meshes, skinned on the GPU.

Per model, a :class:`MeshLook` holds the static GPU buffers of its meshes
(vertices in their node's space, normals, four joints and weights per
vertex, UVs), its materials' diffuse textures and the skin-weight "heat"
of one joint (the weights view).  The renderer keeps one per character
group in a :class:`~systems.render.per_group.PerGroup` (built with
:meth:`MeshPass.look_for`, freed with :meth:`MeshLook.delete`).

Per frame, :meth:`MeshPass.draw` uploads each mesh's matrices for every
character of its group (the joint palette, mesh node space -> world, and
the rigid transform) into one palette texture, a row per character, and
draws the mesh once, instanced, for all of them.  GL through
:mod:`systems.render.gl_draw`.
"""
from __future__ import annotations

import numpy as np

from components.view.overlays import Overlays
from game.anim import skinning
from game.anim.pose_store import CharacterGroup
from game.core.model import Mesh, Model
from systems.render import gl_draw
from systems.render.per_group import PerGroup

MESH_COLOR = (0.72, 0.70, 0.66)          # linear RGB, meshes without a material


class MeshLook:
    """GPU buffers of one model's triangle meshes (static), drawn per character."""

    def __init__(self, program, model: Model):
        self.meshes: list[tuple[Mesh, gl_draw.MeshBuffer]] = []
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
            self.textures[index] = gl_draw.load_texture(material.texture)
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

    def texture_for(self, mesh: Mesh):
        """The mesh's diffuse texture, when its material has one that loaded and it has UVs."""
        texture = self.textures.get(mesh.material_index)
        return texture if texture is not None and mesh.uvs is not None else None

    def delete(self) -> None:
        """Free the GL buffers and textures (the look draws nothing afterwards)."""
        for _, buffer in self.meshes:
            buffer.delete()
        for texture in self.textures.values():
            if texture is not None:
                texture.delete()
        self.meshes, self.textures = [], {}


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


class MeshPass:
    """Draws every group's meshes with the skinning program and one palette texture."""

    def __init__(self):
        self.program = gl_draw.load_program("skinned")
        self.palette = gl_draw.PaletteTexture()

    def look_for(self, group: CharacterGroup) -> MeshLook:
        """A new :class:`MeshLook` of ``group``'s model (the per-group cache's ``build``)."""
        return MeshLook(self.program, group.model)

    def draw(self, view_proj: np.ndarray, overlays: Overlays, groups, looks: PerGroup[MeshLook],
             skeletons: PerGroup) -> None:
        """Every character's meshes: skinned by its joint palette, or rigid
        with its node's transform (animated when the node is a joint).
        ``view_proj``: world -> clip; ``looks``: the per-group mesh buffers;
        ``skeletons``: the per-group skeleton looks (the selected joint,
        whose weights the weights view shows)."""
        program = self.program
        with gl_draw.using(program, view_proj, lit=True):
            program["color"] = MESH_COLOR
            program["palette"] = 0
            program["diffuse_map"] = 1
            program["show_weights"] = int(overlays.weights)
            with gl_draw.wireframe(overlays.wireframe):
                for group in groups:
                    if group.count == 0:
                        continue
                    look = looks.get(group)
                    if overlays.weights:
                        look.show_weights_of(skeletons.get(group).selected_joint(overlays))
                    for mesh, buffer in look.meshes:
                        self._draw_mesh(group, mesh, buffer, look)

    def _draw_mesh(self, group: CharacterGroup, mesh: Mesh, buffer: gl_draw.MeshBuffer,
                   look: MeshLook) -> None:
        """One mesh for all of ``group``'s characters: its colour or texture,
        its matrices, one instanced draw (per ``max_size`` characters)."""
        program = self.program
        materials = group.model.materials
        # a palette row holds 4 texels per matrix: past the texture size, draw rigid
        skinned = 0 < len(mesh.bone_joints) < self.palette.max_size // 4
        program["color"] = materials[mesh.material_index].diffuse \
            if 0 <= mesh.material_index < len(materials) else MESH_COLOR
        texture = look.texture_for(mesh)
        program["textured"] = int(texture is not None)
        if texture is not None:
            gl_draw.bind_texture(texture, 1)
        matrices = instance_matrices(group, mesh, skinned)
        program["skinned"] = int(skinned)
        program["rigid_index"] = matrices.shape[1] - 1
        chunk = self.palette.max_size
        for start in range(0, group.count, chunk):   # one draw per mesh (per 16k characters)
            part = matrices[start:start + chunk]
            self.palette.upload(part)
            self.palette.bind(0)
            buffer.draw(len(part))
