"""glTF vertices back in the file's order.

libassimp 6.0's glTF importer renumbers the vertices of every indexed
primitive in the order its triangles first use them (and drops vertices no
triangle uses); 5.2 keeps the file's order, as three.js and the glTF spec
do.  A viewer whose per-vertex output (``--export-poses --vertices``) is
compared with other readers has to give the file's order whichever library
read it.  :func:`restore` reads the file's own index and POSITION accessors
(:mod:`.gltf_file`) and, for each primitive
whose assimp mesh is exactly the file's vertices renumbered by first use
(checked value for value), puts every per-vertex array back in file order
and renumbers the faces and weights to match.  Anything it cannot prove
(sparse or quantised accessors, a primitive count that differs from the
meshes', unused vertices, values that differ) is left as assimp gave it.
"""
from __future__ import annotations

import numpy as np

from game.io.scene.gltf_file import ERRORS, GltfFile


def restore(gltf: GltfFile | None, raw_meshes: list[dict]) -> int:
    """Put the vertices of ``raw_meshes`` (:func:`game.io.scene.meshes.read_mesh`'s,
    one per aiMesh) back in the order of ``gltf`` (the file they were read
    from; None for other formats) where assimp renumbered them; returns how
    many meshes were reordered."""
    if gltf is None:
        return 0
    try:
        primitives = [p for mesh in gltf.document.get("meshes", []) for p in mesh.get("primitives", [])]
        if len(primitives) != len(raw_meshes):
            return 0
        reordered = 0
        for primitive, raw in zip(primitives, raw_meshes):
            order = _first_use_order(gltf, primitive, raw)
            if order is not None:
                _permute(raw, order)
                reordered += 1
        return reordered
    except ERRORS:
        return 0


def _first_use_order(gltf: GltfFile, primitive: dict, raw: dict):
    """For an indexed primitive that assimp renumbered by first use: the file
    index of each assimp vertex (a permutation); None when the mesh already
    is in file order, or the renumbering cannot be proven."""
    if "indices" not in primitive or primitive.get("extensions"):
        return None
    positions = gltf.accessor(primitive["attributes"]["POSITION"])
    if positions.dtype != np.float32 or len(positions) != len(raw["vertices"]):
        return None                                   # quantised, or vertices dropped
    if np.array_equal(positions, raw["vertices"]):
        return None                                   # already the file's order (5.2)
    indices = gltf.accessor(primitive["indices"]).astype(np.int64)
    if len(indices) == 0 or indices.max() >= len(positions):
        return None
    first, seen = np.unique(indices, return_index=True)
    order = first[np.argsort(seen, kind="stable")]    # file indices by first use
    if len(order) != len(positions) or not np.array_equal(positions[order], raw["vertices"]):
        return None
    return order


def _permute(raw: dict, order: np.ndarray) -> None:
    """Move assimp vertex ``k`` to file index ``order[k]`` in every per-vertex
    array of ``raw``; faces and bone weights follow."""
    def back(array):
        out = np.empty_like(array)
        out[order] = array
        return out

    for name in ("vertices", "normals"):
        raw[name] = back(raw[name])
    if raw["uvs"] is not None:
        raw["uvs"] = back(raw["uvs"])
    raw["faces"] = order[raw["faces"]].astype(np.uint32)
    raw["bones"] = [(name, offset, order[ids].astype(np.uint32), weights)
                    for name, offset, ids, weights in raw["bones"]]
    targets = raw["targets"]
    for name in ("positions", "normals"):
        targets[name] = targets[name][:, np.argsort(order)]
