"""The text of ``--info``: joint tree, clips, meshes and warnings."""
from __future__ import annotations

import numpy as np

from game import diagnostics
from game.model import KINDS, Model


def describe(model: Model) -> str:
    lines = [f"model: {model.source}"]
    lines += _joint_lines(model)
    lines += _clip_lines(model)
    lines += _mesh_lines(model)
    lines += _warning_lines(model)
    return "\n".join(lines) + "\n"


def _children(model: Model) -> dict[int, list[int]]:
    skeleton = model.skeleton
    children: dict[int, list[int]] = {}
    for j in skeleton.visible_indices():
        children.setdefault(skeleton.visible_parent(int(j)), []).append(int(j))
    return children


def _joint_lines(model: Model) -> list[str]:
    skeleton = model.skeleton
    visible = skeleton.visible_indices()
    hidden = int(skeleton.hidden.sum())
    ends = int(np.count_nonzero(skeleton.end_site & ~skeleton.hidden))
    head = f"joints: {len(visible)} ({ends} end sites"
    head += f", {hidden} hidden FBX helper nodes folded into their joints)" if hidden else ")"
    lines = [head]
    children = _children(model)
    stack = [(j, 1) for j in reversed(children.get(-1, []))]
    while stack:
        joint, depth = stack.pop()
        mark = "  (end site)" if skeleton.end_site[joint] else ""
        lines.append("  " * depth + skeleton.names[joint] + mark)
        stack.extend((c, depth + 1) for c in reversed(children.get(joint, [])))
    return lines


def _clip_lines(model: Model) -> list[str]:
    lines = [f"clips: {len(model.clips)}" + ("" if model.clips else " (no animation: rest pose)")]
    for i, clip in enumerate(model.clips):
        tps = f"{clip.ticks_per_second:g} ticks/s" + (" (file said 0; default used)"
                                                      if clip.ticks_per_second_defaulted else "")
        lines.append(f"  [{i}] {clip.name}: {clip.duration:.4f} s, {tps}, "
                     f"{len(clip.animated_joints())} joints animated")
        for kind in KINDS:
            counts = clip.tracks(kind).counts()
            if len(counts):
                lines.append(f"      {kind} keys: {int(counts.sum())} in {len(counts)} tracks "
                             f"(per track {int(counts.min())}-{int(counts.max())})")
    return lines


def _mesh_lines(model: Model) -> list[str]:
    meshes = model.meshes
    vertices = sum(len(m.vertices) for m in meshes)
    triangles = sum(len(m.faces) for m in meshes)
    lines = [f"meshes: {len(meshes)} ({vertices} vertices, {triangles} triangles)"]
    from game.skinning import pack_weights
    for m in meshes:
        skin = f", skinned by {len(m.bone_joints)} bones" if len(m.bone_joints) else ", rigid"
        if len(m.bone_joints):
            clipped = pack_weights(m)[2]
            if clipped:
                skin += (f" ({clipped} vertices have more than 4 weights: the 4 largest are "
                         "kept and renormalised)")
        lines.append(f"  {m.name or '(unnamed)'}: {len(m.vertices)} vertices, "
                     f"{len(m.faces)} triangles{skin}, node '{m.node_name}'")
    return lines


def _warning_lines(model: Model) -> list[str]:
    skeleton = model.skeleton
    warnings = list(model.warnings)
    for clip in model.clips:
        flips = diagnostics.sign_flips(clip)
        if flips:
            listed = ", ".join(f"{skeleton.names[j]} ({n})" for j, n in sorted(flips.items())[:8])
            more = f" and {len(flips) - 8} more" if len(flips) > 8 else ""
            warnings.append(f"clip '{clip.name}': consecutive rotation keys with opposite signs "
                            f"(shortest-path slerp handles them): {listed}{more}")
    still = diagnostics.unanimated_joints(model)
    if model.clips and still:
        names = [skeleton.names[j] for j in still]
        listed = ", ".join(names[:8]) + (f" and {len(names) - 8} more" if len(names) > 8 else "")
        warnings.append(f"{len(still)} joints have no channel and keep their rest transform: {listed}")
    return [f"warnings: {len(warnings)}"] + [f"  - {w}" for w in warnings]
