"""Linear blend skinning data: packed influences, joint palettes and a CPU skinner;
morph targets and one character pose's world-space vertices (the CPU
reference of what the viewer draws, and of ``--export-poses --vertices``).

Plain numpy, no GL.  Conventions (the same as the rest of the project):

* Matrices are 4x4 for column vectors: a point ``p`` is moved as ``M @ p``.
* ``Mesh.vertices`` / ``Mesh.normals`` are in the mesh's *node* space;
  ``Mesh.node_matrix`` is that node's world transform at rest.
* ``Mesh.offsets[b]`` is assimp's ``aiBone::mOffsetMatrix``: it maps a point
  from mesh (node) space into the space of bone ``b`` at bind time.  So at
  bind time ``world_bind[bone_joints[b]] == node_world @ inverse(offsets[b])``.
* Bone indices ``b`` index the mesh's bones (``Mesh.bone_joints``), not the
  skeleton's joints; ``bone_joints[b]`` gives the skeleton joint.

Palette convention (see :func:`joint_palette`): ``palette[b] =
world[bone_joints[b]] @ offsets[b]`` maps mesh-node-space points straight to
WORLD space (the character's placement and the scene above the skeleton
included, because ``CharacterGroup.world`` includes them).  assimp's own
viewer (``SceneAnimator::GetBoneMatrices``) and the learnopengl tutorial
instead use ``inverse(mesh_node_world) @ world[joint] @ offset``, i.e. the
result stays in mesh node space and the renderer then multiplies by the
mesh node's world matrix; the two agree once that node matrix is applied.
Our form needs no node matrix for weighted vertices and is right even when
the mesh's node itself is animated.  It is also DirectX's rule (a skinned
mesh's frame transform is ignored): assimp's X files give offsets relative to
world, so ``BCN_Epileptic.X`` at rest has an identity palette, while the FBX
files bind at ``node_matrix @ inverse(offset)`` (palette == node_matrix).

Morph targets (:func:`morph_vertices`) apply before skinning, in mesh node
space: ``v + sum_t w_t * delta_t`` and ``n + sum_t w_t * dn_t``;
:func:`deform_mesh` then skins (or, without bones, moves by the mesh's node:
:func:`rigid_matrix`) and normalises the normals, all in float64.
"""
from __future__ import annotations

import numpy as np

from game.core.model import Mesh


def pack_weights(mesh: Mesh, max_influences: int = 4):
    """Per-vertex GPU influences of ``mesh``.

    Returns ``(joints, weights, clipped_vertices)``:

    * ``joints`` int32 ``(V, max_influences)``: *mesh bone* indices (into
      ``mesh.bone_joints`` / ``mesh.offsets`` / the palette), largest weight
      first (ties: lower bone index first); unused slots are 0.
    * ``weights`` float32 ``(V, max_influences)``: the kept weights,
      renormalised to sum to 1; unused slots are 0.
    * ``clipped_vertices``: how many vertices had more than
      ``max_influences`` influences (their smallest weights were dropped
      before renormalising).

    Repeated (vertex, bone) pairs are summed; weights <= 0 are no influence.
    A vertex with no weight gets all-zero weights: the shader (and
    :func:`skin_cpu`) must then treat it as rigid with the mesh node, i.e.
    transform it by the node's world matrix instead of the blend (a zero
    blend would collapse it to the origin).

    Vectorised: one lexsort over the packed weights, no per-vertex loop.
    """
    count = len(mesh.vertices)
    bones = max(len(mesh.bone_joints), 1)
    joints = np.zeros((count, max_influences), np.int32)
    weights = np.zeros((count, max_influences), np.float32)
    if len(mesh.weight_vertex) == 0 or count == 0:
        return joints, weights, 0
    # merge duplicate (vertex, bone) pairs
    key = mesh.weight_vertex.astype(np.int64) * bones + mesh.weight_bone.astype(np.int64)
    unique, inverse = np.unique(key, return_inverse=True)
    value = np.bincount(inverse.reshape(-1), weights=mesh.weight_value.astype(np.float64))
    vertex, bone = unique // bones, unique % bones
    keep = value > 0
    vertex, bone, value = vertex[keep], bone[keep], value[keep]
    # per vertex, largest weight first
    order = np.lexsort((bone, -value, vertex))
    vertex, bone, value = vertex[order], bone[order], value[order]
    per_vertex = np.bincount(vertex, minlength=count)
    starts = np.cumsum(per_vertex) - per_vertex
    rank = np.arange(len(vertex)) - starts[vertex]
    kept = rank < max_influences
    dense = np.zeros((count, max_influences), np.float64)
    dense[vertex[kept], rank[kept]] = value[kept]
    joints[vertex[kept], rank[kept]] = bone[kept]
    total = dense.sum(axis=1, keepdims=True)
    np.divide(dense, total, out=dense, where=total > 0)
    weights[:] = dense
    return joints, weights, int(np.count_nonzero(per_vertex > max_influences))


def joint_palette(world: np.ndarray, mesh: Mesh) -> np.ndarray:
    """Skinning matrices ``(n, B, 4, 4)`` of ``mesh`` for ``world (n, J, 4, 4)``.

    ``palette[i, b] = world[i, bone_joints[b]] @ offsets[b]``: it maps a point
    in mesh node space to WORLD space (not to mesh node space as assimp's
    viewer does; it does *not* include ``inverse(node_matrix)``).  In the bind
    pose (``world[bone_joints[b]] == node_matrix @ inverse(offsets[b])``)
    every palette entry equals ``mesh.node_matrix``.  A single pose
    ``(J, 4, 4)`` gives ``(B, 4, 4)``.
    """
    world = np.asarray(world, dtype=np.float64)
    return world[..., mesh.bone_joints, :, :] @ np.asarray(mesh.offsets, dtype=np.float64)


def skin_cpu(mesh: Mesh, palette: np.ndarray, joints: np.ndarray, weights: np.ndarray,
             rigid: np.ndarray | None = None):
    """Linear blend skinning of ``mesh`` with one palette ``(B, 4, 4)``.

    Per vertex the blended matrix is ``M = sum_k weights[v, k] *
    palette[joints[v, k]]`` (weights as given, not renormalised); positions
    are ``M @ (v, 1)`` and normals ``inverse(M3)^T @ n`` normalised, with
    ``M3`` the upper 3x3 (computed via the cofactor matrix, so a singular
    blend gives a zero normal instead of an error).  Vertices whose weights
    sum to 0 are rigid: moved by ``rigid`` (default ``mesh.node_matrix``;
    pass the node's current world matrix when the node is animated).  With
    the palette of :func:`joint_palette` the results are in world space.

    Returns ``positions (V, 3)`` and ``normals (V, 3)``, float32 (computed in
    float64).  Zero input normals stay zero.
    """
    palette = np.asarray(palette, dtype=np.float64)
    w = np.asarray(weights, dtype=np.float64)
    count = len(mesh.vertices)
    if palette.shape[0] == 0:
        blend = np.zeros((count, 4, 4))
    else:
        blend = np.einsum("vk,vkij->vij", w, palette[np.asarray(joints)])
    rigid = np.asarray(mesh.node_matrix if rigid is None else rigid, dtype=np.float64)
    loose = w.sum(axis=1) == 0
    blend[loose] = rigid
    a = blend[:, :3, :3]
    positions = np.einsum("vij,vj->vi", a, mesh.vertices.astype(np.float64)) + blend[:, :3, 3]
    # cofactor matrix C = det(A) * inverse(A)^T; its columns are the cross
    # products of A's columns: C @ n = n0 (a1 x a2) + n1 (a2 x a0) + n2 (a0 x a1)
    c0, c1, c2 = a[:, :, 0], a[:, :, 1], a[:, :, 2]
    n = mesh.normals.astype(np.float64)
    cof = (n[:, 0:1] * np.cross(c1, c2) + n[:, 1:2] * np.cross(c2, c0)
           + n[:, 2:3] * np.cross(c0, c1))
    det = np.einsum("vi,vi->v", c0, np.cross(c1, c2))
    cof *= np.where(det < 0, -1.0, 1.0)[:, None]
    length = np.linalg.norm(cof, axis=1, keepdims=True)
    normals = np.divide(cof, length, out=np.zeros_like(cof), where=length > 0)
    return positions.astype(np.float32), normals.astype(np.float32)


# ------------------------------------------------ morph targets and one pose's vertices
#
# The CPU reference of what the viewer draws (and ``--export-poses
# --vertices`` prints): morph in the mesh's node space, then skin, all in
# float64.  The functions above are unchanged; :func:`skin_points` is
# :func:`skin_cpu`'s arithmetic on given vertices and normals, kept in float64.


def morph_vertices(mesh: Mesh, weights=None):
    """Mesh-node-space positions and normals of ``mesh`` with its morph targets applied.

    ``positions = vertices + sum_t weights[t] * morph_positions[t]`` and
    ``normals = normals + sum_t weights[t] * morph_normals[t]`` (relative
    morphing, as glTF; the normals are not renormalised here: skinning
    does, after).  ``weights`` (T,) are the mesh's own target weights (its
    slots ``Model.morph_bases()[m]:[m + 1]`` of ``CharacterGroup.weights``);
    None gives ``mesh.morph_defaults``.  A mesh without targets returns its
    vertices and normals.  Returns ``positions (V, 3)`` and ``normals (V, 3)``
    float64.  ValueError when ``weights`` is not (T,).
    """
    positions = np.asarray(mesh.vertices, dtype=np.float64).copy()
    normals = np.asarray(mesh.normals, dtype=np.float64).copy()
    count = mesh.morph_count
    w = np.asarray(mesh.morph_defaults if weights is None else weights, dtype=np.float64)
    if w.shape != (count,):
        raise ValueError(f"mesh '{mesh.name}': {count} morph weights expected, got shape {w.shape}")
    active = np.flatnonzero(w != 0)
    if len(active):
        w = w[active]
        positions += np.einsum("t,tvi->vi", w, np.asarray(mesh.morph_positions[active], np.float64))
        normals += np.einsum("t,tvi->vi", w, np.asarray(mesh.morph_normals[active], np.float64))
    return positions, normals


def skin_points(vertices: np.ndarray, normals: np.ndarray, palette: np.ndarray, joints: np.ndarray,
                weights: np.ndarray, rigid: np.ndarray):
    """:func:`skin_cpu`'s linear blend skinning of given ``vertices (V, 3)``
    and ``normals (V, 3)`` (e.g. morphed ones), in float64 throughout.

    ``palette (B, 4, 4)`` (B may be 0), ``joints``/``weights (V, k)`` as
    :func:`pack_weights` gives them; vertices whose weights sum to 0 are
    moved by ``rigid (4, 4)``.  Normals are ``inverse(M3)^T @ n``, normalised
    (zero stays zero).  Returns ``positions (V, 3)``, ``normals (V, 3)`` float64.
    """
    palette = np.asarray(palette, dtype=np.float64)
    w = np.asarray(weights, dtype=np.float64)
    count = len(vertices)
    if palette.shape[0] == 0:
        blend = np.zeros((count, 4, 4))
    else:
        blend = np.einsum("vk,vkij->vij", w, palette[np.asarray(joints)])
    loose = w.sum(axis=1) == 0
    blend[loose] = np.asarray(rigid, dtype=np.float64)
    a = blend[:, :3, :3]
    positions = np.einsum("vij,vj->vi", a, np.asarray(vertices, np.float64)) + blend[:, :3, 3]
    c0, c1, c2 = a[:, :, 0], a[:, :, 1], a[:, :, 2]
    n = np.asarray(normals, np.float64)
    cof = (n[:, 0:1] * np.cross(c1, c2) + n[:, 1:2] * np.cross(c2, c0)
           + n[:, 2:3] * np.cross(c0, c1))
    det = np.einsum("vi,vi->v", c0, np.cross(c1, c2))
    cof *= np.where(det < 0, -1.0, 1.0)[:, None]
    length = np.linalg.norm(cof, axis=1, keepdims=True)
    return positions, np.divide(cof, length, out=np.zeros_like(cof), where=length > 0)


def rigid_matrix(mesh: Mesh, world: np.ndarray, placement: np.ndarray | None = None) -> np.ndarray:
    """(4, 4) float64: where ``mesh``'s node is for one character, as the
    renderer places unskinned meshes and unweighted vertices
    (``systems/render/meshes.py`` ``instance_matrices``): the world matrix of
    its ``node_joint`` (``world (J, 4, 4)``, the character's placement
    included) @ ``node_offset``; with no joint (-1), ``placement`` (default
    identity) @ ``node_matrix``."""
    if mesh.node_joint >= 0:
        return np.asarray(world[mesh.node_joint], np.float64) @ np.asarray(mesh.node_offset, np.float64)
    place = np.eye(4) if placement is None else np.asarray(placement, np.float64)
    return place @ np.asarray(mesh.node_matrix, np.float64)


def deform_mesh(mesh: Mesh, world: np.ndarray, weights=None, placement: np.ndarray | None = None,
                influences: tuple | None = None, skinned: bool | None = None):
    """World-space vertices and normals of ``mesh`` for one character pose.

    ``world (J, 4, 4)``: the character's joint world matrices
    (``CharacterGroup.world[row]``); ``weights (T,)``: the mesh's morph
    weights (None: its defaults); ``placement (4, 4)``: the character's
    placement (used only for a mesh on no joint; default identity).
    Order, as the viewer draws: morph in mesh node space
    (:func:`morph_vertices`), then linear blend skinning with the palette
    ``world[bone_joints[b]] @ offsets[b]`` (:func:`joint_palette`) and the
    influences of :func:`pack_weights` (up to 4 per vertex, the largest,
    renormalised; pass ``influences = (joints, weights)`` to reuse them),
    or, for a mesh without bones (``skinned`` False; default: it has bones)
    and for vertices with no weight, :func:`rigid_matrix`.  Normals are
    transformed by the inverse transpose and normalised (zero stays zero).

    Returns ``positions (V, 3)`` and ``normals (V, 3)``, float64, in world
    space (the model's units and axes).
    """
    positions, normals = morph_vertices(mesh, weights)
    rigid = rigid_matrix(mesh, world, placement)
    if skinned is None:
        skinned = len(mesh.bone_joints) > 0
    if not skinned:
        loose = np.zeros((len(positions), 1))
        return skin_points(positions, normals, np.zeros((0, 4, 4)), loose.astype(np.int32), loose, rigid)
    joints, influence = influences if influences is not None else pack_weights(mesh)[:2]
    return skin_points(positions, normals, joint_palette(world, mesh), joints, influence, rigid)
