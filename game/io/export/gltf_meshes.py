"""Meshes, skins and materials as glTF.

* A skinned mesh (one with bones) is a node at the scene root with no
  transform (glTF ignores a skinned mesh's node transform) and its own
  skin: the joint nodes of its bones, with the bones' offset matrices as
  the inverse bind matrices, so ``world(joint) @ inverseBind`` is the
  viewer's palette.  JOINTS_0 / WEIGHTS_0 are the viewer's four largest
  influences, renormalised (:func:`game.anim.skinning.pack_weights`).
  Vertices with no weight move with the mesh's node, as the viewer draws
  them: they get one influence of an extra joint that follows that node.
* A mesh without bones hangs under the node it moves with (its
  ``node_joint``), offset by ``node_offset``; one on no joint is a root
  node with its rest world matrix.
* Positions, normals (unit; a zero normal becomes +Z) and the first UV set
  (V flipped: glTF's origin is the top left) in the mesh node's space; the
  material's diffuse colour is the base colour (metallic 0, roughness 1),
  its diffuse texture embedded (PNG and JPEG as they are, other formats
  converted to PNG with Pillow; a texture that cannot be read is left out
  with a warning).

* Morph targets: each mesh's targets (position and normal deltas, in the
  mesh node's space) as the primitive's ``targets``, their default weights
  as the mesh's ``weights`` and their names as ``extras.targetNames`` (the
  convention three.js and Blender read); the clips' weight tracks become
  ``weights`` channels of the mesh's node (:mod:`.gltf_animation`).
"""
from __future__ import annotations

import io
import os

import numpy as np

from game.anim import skinning
from game.core.model import Material, Mesh, Model
from game.io.export.gltf_buffer import (
    ARRAY_BUFFER,
    ELEMENT_ARRAY_BUFFER,
    FLOAT,
    UINT8,
    UINT16,
    UINT32,
    BinaryBuffer,
)
from game.io.export.gltf_skeleton import JointNodes


class MeshWriter:
    """Adds the model's meshes to ``document`` (the glTF JSON being built).

    ``rest_world`` (J, 4, 4): every joint's world matrix in the rest pose
    (what the viewer draws with no clip), for the offsets of meshes and
    anchors that hang from FBX helpers.
    """

    def __init__(self, model: Model, nodes: JointNodes, buffer: BinaryBuffer, document: dict,
                 rest_world: np.ndarray, warnings: list[str]):
        self.model, self.nodes, self.buffer, self.document = model, nodes, buffer, document
        self.rest_world = np.asarray(rest_world, np.float64)
        self.warnings = warnings
        self._materials: dict[tuple[int, bool], int] = {}     # (material, textured) -> glTF material
        self._textures: dict[str, int | None] = {}     # image file -> glTF texture
        self._extra_roots: list[int] = []             # static nodes made for anchors: scene roots
        self.morph_nodes: dict[int, int] = {}          # model mesh index -> its node (weights channels)

    def add_all(self) -> list[int]:
        """Every mesh; returns the node indices to put at the scene root (the
        mesh nodes there, then the static nodes made for anchors)."""
        roots = []
        for index, mesh in enumerate(self.model.meshes):
            if len(mesh.faces) == 0 or len(mesh.vertices) == 0:
                self.warnings.append(f"mesh '{mesh.name}' has no triangles: not exported")
                continue
            primitive = self._primitive(mesh)
            entry = {"name": mesh.name or f"mesh{index}", "primitives": [primitive]}
            if mesh.morph_count:
                primitive["targets"] = self._targets(mesh)
                entry["weights"] = [float(w) for w in mesh.morph_defaults]
                entry["extras"] = {"targetNames": [name or str(t) for t, name in enumerate(mesh.morph_names)]}
            node = {"name": mesh.node_name or mesh.name or f"mesh{index}",
                    "mesh": self._append("meshes", entry)}
            if len(mesh.bone_joints):
                node["skin"] = self._skin(mesh, primitive)
                roots.append(self._append("nodes", node))
            else:
                roots += self._rigid(mesh, node)
            if mesh.morph_count:
                self.morph_nodes[index] = len(self.document["nodes"]) - 1
        return roots + self._extra_roots

    def _targets(self, mesh: Mesh) -> list[dict]:
        """One glTF morph target per target of ``mesh``: its POSITION deltas
        (with min / max, as glTF wants) and, where the file gave any, its NORMAL deltas."""
        targets = []
        for t in range(mesh.morph_count):
            target = {"POSITION": self.buffer.accessor(np.asarray(mesh.morph_positions[t], np.float32), FLOAT,
                                                       ARRAY_BUFFER, bounds=True)}
            normals = np.asarray(mesh.morph_normals[t], np.float32)
            if normals.shape == np.shape(mesh.vertices) and np.any(normals):
                target["NORMAL"] = self.buffer.accessor(normals, FLOAT, ARRAY_BUFFER)
            targets.append(target)
        return targets

    # --- geometry
    def _primitive(self, mesh: Mesh) -> dict:
        buffer = self.buffer
        positions = self._finite(mesh, "vertex positions", mesh.vertices).astype(np.float32)
        attributes = {"POSITION": buffer.accessor(positions, FLOAT, ARRAY_BUFFER, bounds=True)}
        normals = np.asarray(mesh.normals, np.float64)
        if normals.shape == positions.shape and np.any(normals):
            attributes["NORMAL"] = buffer.accessor(unit_normals(normals), FLOAT, ARRAY_BUFFER)
        if mesh.uvs is not None and len(mesh.uvs) == len(positions):
            uv = self._finite(mesh, "UVs", mesh.uvs)
            attributes["TEXCOORD_0"] = buffer.accessor(np.column_stack([uv[:, 0], 1.0 - uv[:, 1]]),
                                                       FLOAT, ARRAY_BUFFER)
        faces = np.asarray(mesh.faces, np.int64).reshape(-1)
        kind = UINT16 if len(positions) < 65535 else UINT32
        primitive = {"attributes": attributes, "mode": 4,
                     "indices": buffer.accessor(faces, kind, ELEMENT_ARRAY_BUFFER)}
        material = self._material(mesh.material_index, "TEXCOORD_0" in attributes)
        if material is not None:
            primitive["material"] = material
        return primitive

    # --- skins
    def _skin(self, mesh: Mesh, primitive: dict) -> int:
        joints, weights, _ = skinning.pack_weights(mesh)
        targets, inverse_binds = [], []

        def add(node: int, bind: np.ndarray) -> None:
            """glTF's skin joints are unique: a node already among them gets
            a child (no transform: the node's world) to stand in for it."""
            if node in targets:
                name = self.document["nodes"][node].get("name", "joint")
                child = self._append("nodes", {"name": f"{name}_bind{len(targets)}"})
                self.document["nodes"][node].setdefault("children", []).append(child)
                node = child
            targets.append(node)
            inverse_binds.append(bind)
        for bone, joint in enumerate(mesh.bone_joints):
            node, above = self._node_for(int(joint))
            add(node, above @ np.asarray(mesh.offsets[bone], np.float64))
        loose = np.asarray(weights, np.float64).sum(axis=1) == 0
        if loose.any():                                 # unweighted: rigid with the mesh's node
            add(self._anchor(mesh), self._anchor_bind(mesh))
            joints = joints.copy()
            weights = weights.copy()
            joints[loose, 0] = len(targets) - 1
            weights[loose, 0] = 1.0
        weights = exact_weights(weights)
        kind = UINT8 if len(targets) <= 256 else UINT16
        primitive["attributes"]["JOINTS_0"] = self.buffer.accessor(joints, kind, ARRAY_BUFFER)
        primitive["attributes"]["WEIGHTS_0"] = self.buffer.accessor(weights, FLOAT, ARRAY_BUFFER)
        binds = affine(np.array(inverse_binds))
        skin = {"joints": targets, "inverseBindMatrices": self.buffer.accessor(binds, FLOAT)}
        if mesh.name:
            skin["name"] = mesh.name
        return self._append("skins", skin)

    def _node_for(self, joint: int) -> tuple[int, np.ndarray]:
        """(node, matrix): the exported node standing for skeleton ``joint``
        and ``joint``'s rest transform relative to it (identity for a
        visible joint; a hidden helper maps to its nearest visible ancestor)."""
        if joint in self.nodes.node_of:
            return self.nodes.node_of[joint], np.eye(4)
        above = self.model.skeleton.visible_parent(joint)
        if above < 0:
            return self._static_node(f"{self.model.skeleton.names[joint]}_rest",
                                     self.rest_world[joint]), np.eye(4)
        relative = np.linalg.solve(self.rest_world[above], self.rest_world[joint])
        return self.nodes.node_of[above], relative

    def _anchor(self, mesh: Mesh) -> int:
        if mesh.node_joint >= 0:
            return self._node_for(mesh.node_joint)[0]
        return self._static_node(f"{mesh.node_name or mesh.name}_anchor", np.eye(4))

    def _anchor_bind(self, mesh: Mesh) -> np.ndarray:
        """The anchor's "inverse bind": its world times this is the mesh node's world."""
        if mesh.node_joint >= 0:
            return self._node_for(mesh.node_joint)[1] @ np.asarray(mesh.node_offset, np.float64)
        return np.asarray(mesh.node_matrix, np.float64)

    def _static_node(self, name: str, matrix: np.ndarray) -> int:
        node = {"name": name}
        if not np.allclose(matrix, np.eye(4)):
            node["matrix"] = column_major(matrix)
        index = self._append("nodes", node)
        self._extra_roots.append(index)
        return index

    # --- rigid meshes
    def _rigid(self, mesh: Mesh, node: dict) -> list[int]:
        if mesh.node_joint >= 0:
            parent, above = self._node_for(mesh.node_joint)
            matrix = above @ np.asarray(mesh.node_offset, np.float64)
        else:
            parent, matrix = None, np.asarray(mesh.node_matrix, np.float64)
        if not np.allclose(matrix, np.eye(4)):
            node["matrix"] = column_major(matrix)
        index = self._append("nodes", node)
        if parent is None:
            return [index]
        self.document["nodes"][parent].setdefault("children", []).append(index)
        return []

    def _finite(self, mesh: Mesh, what: str, values) -> np.ndarray:
        """``values`` as float64 with every value that is not finite made 0 (glTF's JSON
        bounds cannot hold them), with a warning naming the mesh."""
        values = np.asarray(values, np.float64)
        bad = ~np.isfinite(values)
        if bad.any():
            self.warnings.append(f"mesh '{mesh.name}': {int(bad.any(axis=-1).sum())} {what} were not "
                                 f"finite numbers; written as 0")
            values = np.where(bad, 0.0, values)
        return values

    # --- materials
    def _material(self, index: int, with_uvs: bool = True) -> int | None:
        """The glTF material of model material ``index``; for a mesh without
        UVs (``with_uvs`` False) one without its texture (glTF needs the UVs)."""
        materials = self.model.materials
        if not 0 <= index < len(materials):
            return None
        textured = with_uvs and bool(materials[index].texture)
        key = (index, textured)
        if key not in self._materials:
            self._materials[key] = self._append("materials", self._material_entry(materials[index], textured))
        return self._materials[key]

    def _material_entry(self, material: Material, textured: bool = True) -> dict:
        pbr = {"baseColorFactor": [float(c) for c in material.diffuse] + [1.0],
               "metallicFactor": 0.0, "roughnessFactor": 1.0}
        texture = self._texture(material.texture) if material.texture and textured else None
        if texture is not None:
            pbr["baseColorTexture"] = {"index": texture}
        entry = {"pbrMetallicRoughness": pbr}
        if material.name:
            entry["name"] = material.name
        return entry

    def _texture(self, path: str) -> int | None:
        """The glTF texture of the image file ``path`` (each file embedded once)."""
        if path in self._textures:
            return self._textures[path]
        self._textures[path] = texture = self._embed(path)
        return texture

    def _embed(self, path: str) -> int | None:
        try:
            data, mime = image_bytes(path)
        except (OSError, ValueError) as exc:
            self.warnings.append(f"texture {os.path.basename(path)} not exported: {exc}")
            return None
        image = self._append("images", {"bufferView": self.buffer.view(data), "mimeType": mime,
                                        "name": os.path.basename(path)})
        if not self.document.get("samplers"):
            self.document["samplers"] = [{"magFilter": 9729, "minFilter": 9987}]
        return self._append("textures", {"source": image, "sampler": 0})

    def _append(self, key: str, entry: dict) -> int:
        items = self.document.setdefault(key, [])
        items.append(entry)
        return len(items) - 1


def unit_normals(normals: np.ndarray) -> np.ndarray:
    """``normals`` (V, 3) normalised; zero (or non-finite) ones become +Z."""
    normals = np.asarray(normals, np.float64)
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    good = np.isfinite(length[:, 0]) & (length[:, 0] > 1e-12)
    out = np.tile([0.0, 0.0, 1.0], (len(normals), 1))
    out[good] = normals[good] / length[good]
    return out


def exact_weights(weights: np.ndarray) -> np.ndarray:
    """float32 (V, 4) weights whose sum is 1 in float32 (the largest takes the rest)."""
    w = np.asarray(weights, np.float32).copy()
    w[:, 0] = np.float32(1.0) - w[:, 1:].sum(axis=1, dtype=np.float32)
    return w


def affine(matrices: np.ndarray) -> np.ndarray:
    """``matrices`` (..., 4, 4) with their last row exactly 0, 0, 0, 1 (glTF
    requires it of inverse bind and node matrices; files carry float noise there)."""
    out = np.array(matrices, np.float64)
    out[..., 3, :] = (0.0, 0.0, 0.0, 1.0)
    return out


def column_major(matrix: np.ndarray) -> list[float]:
    """A node's ``matrix``: column-major, its last row exactly 0, 0, 0, 1."""
    return [float(v) for v in affine(matrix).T.reshape(16)]


COLOUR_CHUNKS = (b"gAMA", b"cHRM", b"iCCP", b"sBIT", b"pHYs", b"acTL")   # what glTF readers may not honour


def plain_png(data: bytes) -> bool:
    """A PNG every glTF reader takes as it is: 8 bits per channel, not
    interlaced, no colour-space, pixel-shape or animation chunks (others are
    converted; the validator warns about them)."""
    if not (len(data) > 28 and data[12:16] == b"IHDR" and data[24] == 8 and data[28] == 0):
        return False
    at = 8
    while at + 8 <= len(data):
        length, kind = int.from_bytes(data[at:at + 4], "big"), data[at + 4:at + 8]
        if kind in COLOUR_CHUNKS:
            return False
        if kind == b"IDAT":
            return True
        at += 12 + length
    return True


def image_bytes(path: str) -> tuple[bytes, str]:
    """(bytes, MIME type) of an image file as glTF takes it: PNG (8 bits, not
    interlaced) or JPEG unchanged, anything else converted to PNG (Pillow)."""
    with open(path, "rb") as handle:
        data = handle.read()
    if data.startswith(b"\x89PNG\r\n\x1a\n") and plain_png(data):
        return data, "image/png"
    if data.startswith(b"\xff\xd8\xff"):
        return data, "image/jpeg"
    from PIL import Image, UnidentifiedImageError
    try:
        with Image.open(io.BytesIO(data)) as picture:
            out = io.BytesIO()
            converted = picture.convert("RGBA")
            converted.info = {}                 # no ICC profile, gamma or pixel size carried over
            converted.save(out, "PNG")
    except (UnidentifiedImageError, OSError) as exc:
        raise ValueError(f"not an image Pillow can read ({exc})") from None
    return out.getvalue(), "image/png"
