"""``--export OUT.glb|OUT.gltf``: the model as the viewer shows it, as glTF 2.0.

The scene: one node per visible joint (:mod:`.gltf_skeleton`), the meshes
with their skins and materials (:mod:`.gltf_meshes`), and one animation
per clip exported (:mod:`.gltf_animation`).  Units and axes are the
source's (nothing is converted), so the exported scene's world joint
positions are what ``--export-poses`` prints for the source.  A model with
no clip is written as its static scene.  ``.glb`` is the binary container;
``.gltf`` one JSON file with the buffer (images included) as a data URI.
Written atomically (:func:`.gltf_buffer.write_atomically`).
"""
from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field

import numpy as np

from game.anim import posing
from game.anim.clip_library import ClipLibrary
from game.core.errors import ModelError, OutputError
from game.core.model import Model
from game.io.export import gltf_animation
from game.io.export.gltf_buffer import FLOAT, BinaryBuffer, glb_bytes, gltf_bytes, write_atomically
from game.io.export.gltf_meshes import MeshWriter, column_major
from game.io.export.gltf_skeleton import joint_nodes, local_matrices, node_names, trs

EXTENSIONS = (".glb", ".gltf")
GENERATOR = "skelview (skeletal animation viewer) glTF exporter"


@dataclass
class ClipExport:
    """What one clip became: ``channels``, ``keys`` (exported key count over
    every channel), how many channels kept the original key times (``exact``)."""

    name: str
    channels: int
    keys: int
    exact: int
    reduction: object = None          # game.anim.reduce.Reduction with --reduce, else None


@dataclass
class Export:
    """The result of :func:`export_gltf`: the file, its size in bytes, the clips, warnings."""

    out: str
    size: int
    clips: list[ClipExport] = field(default_factory=list)
    nodes: int = 0
    meshes: int = 0
    warnings: list[str] = field(default_factory=list)

    def summary(self) -> str:
        """One line: ``"wrote boxing.glb (412 kB): 22 joint nodes, 1 mesh, 1 clip (6300 keys)"``."""
        keys = sum(c.keys for c in self.clips)
        clips = f"{len(self.clips)} clip{'s' * (len(self.clips) != 1)} ({keys} keys)" if self.clips \
            else "no animation"
        return (f"wrote {self.out} ({self.size / 1024:.0f} kB): {self.nodes} joint nodes, "
                f"{self.meshes} mesh{'es' * (self.meshes != 1)}, {clips}")

    def report_lines(self) -> list[str]:
        """The summary, then per reduced clip its keys before and after, the
        ratio and the largest error found, then the warnings."""
        lines = [self.summary()]
        lines += [reduction_line(clip.name, clip.reduction) for clip in self.clips if clip.reduction]
        return lines + [f"warning: {w}" for w in self.warnings]


def reduction_line(name: str, r) -> str:
    """``"clip 'Motion': 88125 -> 20307 keys (23.0% kept, 4.34x fewer), max error 0.0805 at 3.2 s
    (tolerance 0.0805, 0.1% of the skeleton size 80.5) in 2.30 s"``."""
    share = f", {100 * r.tolerance / r.skeleton_size:.3g}% of the skeleton size {r.skeleton_size:.3g}" \
        if r.skeleton_size > 0 else ""
    return (f"clip '{name}': {r.keys_before} -> {r.keys_after} keys ({r.keys_after / max(r.keys_before, 1):.1%} "
            f"kept, {r.ratio:.3g}x fewer), max error {r.max_error:.3g} at {r.time_of_max:.3f} s "
            f"(tolerance {r.tolerance:.3g}{share}) in {r.seconds:.2f} s")


def reduction_lines(model: Model, tolerance: str) -> list[str]:
    """``--info --reduce TOL``: each clip's :func:`reduction_line`, nothing written."""
    _, reductions = reduced(model, list(range(len(model.clips))), tolerance)
    return [reduction_line(model.clips[k].name, r) for k, r in sorted(reductions.items())]


def check_output(out: str) -> None:
    """OutputError unless ``out`` ends in .glb or .gltf and its folder exists."""
    if not out.lower().endswith(EXTENSIONS):
        raise OutputError(out, "cannot export: the file name must end in .glb or .gltf")
    folder = os.path.dirname(os.path.abspath(out))
    if not os.path.isdir(folder):
        raise OutputError(out, f"cannot export: the folder {folder} does not exist")


def clip_indices(model: Model, key) -> list[int]:
    """The clips to export: ``key`` None or "all": every clip; else the one
    :meth:`Model.find_clip` names (ModelError listing the clips when unknown)."""
    if key is None or str(key).lower() == "all":
        return list(range(len(model.clips)))
    return [model.find_clip(key)]


def reduced(model: Model, clips: list[int], tolerance: str):
    """(a model whose clips ``clips`` are reduced to ``tolerance`` (text: a
    length in model units, or "0.1%" of the skeleton size; see
    :func:`game.anim.reduce.parse_tolerance`), the Reduction per clip index).
    Raises ValueError for a bad tolerance."""
    from game.anim import reduce as reducing
    out, reductions = list(model.clips), {}
    for index in clips:
        size = reducing.skeleton_size(model, index)
        result = reducing.reduce_clip(model, index, reducing.parse_tolerance(tolerance, size))
        out[index], reductions[index] = result.clip, result
    return dataclasses.replace(model, clips=out), reductions


def export_gltf(model: Model, out: str, clip_key=None, reduce: str | None = None) -> Export:
    """Write ``model`` (clips ``clip_key``: see :func:`clip_indices`) to
    ``out``; ``reduce``: a tolerance to reduce the keys to first (:func:`reduced`)."""
    check_output(out)
    clips = clip_indices(model, clip_key)
    reductions = {}
    if reduce is not None:
        try:
            model, reductions = reduced(model, clips, reduce)
        except ValueError as exc:
            raise ModelError(model.source, f"--reduce {reduce}: {exc}") from None
    document, buffer, result = _document(), BinaryBuffer(), Export(out, 0)
    library = ClipLibrary.for_model(model)
    nodes = joint_nodes(model)
    rest_world = posing.pose_at(model, library.clip_count, [0.0], library).world[0]
    _joint_entries(document, nodes, model, rest_world)
    roots = _roots(document, nodes)
    meshes = MeshWriter(model, nodes, buffer, document, rest_world, result.warnings)
    roots += meshes.add_all()
    name = os.path.splitext(os.path.basename(model.source))[0] or "scene"
    document["scenes"] = [{"name": name, "nodes": common_root(document, roots, f"{name}_root")}]
    for index in clips:
        exported = _animation(document, buffer, model, index, nodes, library, meshes.morph_nodes)
        if exported is not None:
            exported.reduction = reductions.get(index)
            result.clips.append(exported)
    if not document["nodes"]:
        raise ModelError(model.source, "has nothing to export (no joints, no meshes)")
    if buffer.length:                       # glTF's top-level arrays may not be empty
        document["buffers"] = [{"byteLength": buffer.length}]
        document["bufferViews"], document["accessors"] = buffer.views, buffer.accessors
    binary = buffer.data()
    data = glb_bytes(document, binary) if out.lower().endswith(".glb") else gltf_bytes(document, binary)
    write_atomically(out, data)
    result.size, result.nodes = len(data), nodes.count
    result.meshes = len(document.get("meshes", []))
    return result


def common_root(document: dict, roots: list[int], name: str) -> list[int]:
    """The scene's root nodes, with one more above them when a skin's joints
    hang from different roots (glTF wants a common root: a skeleton of
    several roots, or a skin with an anchor): then an identity node named
    ``name`` holds every root but the skinned mesh nodes."""
    nodes = document["nodes"]
    parent = {child: k for k, node in enumerate(nodes) for child in node.get("children", [])}

    def top(k):
        while k in parent:
            k = parent[k]
        return k
    if all(len({top(j) for j in skin["joints"]}) <= 1 for skin in document.get("skins", [])):
        return roots
    skinned = [k for k in roots if "skin" in nodes[k]]
    nodes.append({"name": name, "children": [k for k in roots if k not in skinned]})
    return [len(nodes) - 1] + skinned


def _document() -> dict:
    return {"asset": {"version": "2.0", "generator": GENERATOR}, "scene": 0, "nodes": []}


def _joint_entries(document: dict, nodes, model: Model, rest_world: np.ndarray) -> None:
    """A node per exported joint, in their order, with its rest TRS."""
    local = local_matrices(nodes, rest_world[None])[0]
    t, q, s = trs(local)
    names = node_names(model.skeleton.names)
    for k, joint in enumerate(nodes.joints):
        entry = {"name": names[joint]}
        if not np.allclose(t[k], 0.0):
            entry["translation"] = [float(v) for v in t[k]]
        if not np.allclose(q[k], [0.0, 0.0, 0.0, 1.0]):
            entry["rotation"] = [float(v) for v in q[k]]
        if not np.allclose(s[k], 1.0):
            entry["scale"] = [float(v) for v in s[k]]
        document["nodes"].append(entry)
    for k, parent in enumerate(nodes.parent):
        if parent >= 0:
            document["nodes"][parent].setdefault("children", []).append(k)


def _roots(document: dict, nodes) -> list[int]:
    """The joint roots, each under its base node where it has one."""
    roots = []
    for k in np.flatnonzero(nodes.parent < 0):
        k = int(k)
        if k in nodes.base:
            document["nodes"].append({"name": document["nodes"][k]["name"] + "_base",
                                      "matrix": column_major(nodes.base[k]), "children": [k]})
            roots.append(len(document["nodes"]) - 1)
        else:
            roots.append(k)
    return roots


def _animation(document: dict, buffer: BinaryBuffer, model: Model, index: int, nodes,
               library: ClipLibrary, morph_nodes: dict[int, int]) -> ClipExport | None:
    """Clip ``index`` as one glTF animation (None when nothing in it moves)."""
    clip = model.clips[index]
    channels = gltf_animation.plan_channels(model, clip, nodes)
    gltf_animation.sample_channels(model, index, channels, nodes, library)
    gltf_animation.hold_to_duration(channels, float(clip.duration))
    weights = gltf_animation.weight_channels(model, index, morph_nodes, library)
    if not channels and not weights:
        return None
    inputs: dict[bytes, int] = {}
    samplers, targets = [], []

    def add(node: int, path: str, times, values) -> None:
        times = np.asarray(times, np.float32)
        key = times.tobytes()
        if key not in inputs:
            inputs[key] = buffer.accessor(times, FLOAT, bounds=True)
        output = buffer.accessor(np.asarray(values, np.float32), FLOAT)
        samplers.append({"input": inputs[key], "output": output, "interpolation": "LINEAR"})
        targets.append({"sampler": len(samplers) - 1, "target": {"node": int(node), "path": path}})
    for channel in channels:
        add(channel.joint, channel.kind, channel.times, channel.values)
    for node, times, values in weights:
        add(node, "weights", times, values.reshape(-1))
    document.setdefault("animations", []).append({"name": clip.name or f"clip{index}",
                                                  "channels": targets, "samplers": samplers})
    keys = sum(len(c.times) for c in channels) + sum(len(t) for _, t, _ in weights)
    return ClipExport(clip.name, len(targets), int(keys), int(sum(c.exact for c in channels)) + len(weights))
