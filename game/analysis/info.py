"""The text of ``--info``: joint tree, clips, meshes and warnings."""
from __future__ import annotations

import numpy as np

from game.analysis import diagnostics
from game.core import topology
from game.core.model import KINDS, Model

FIRST_TIMES = 5      # flip times listed per joint and kind
NAME_WIDTH = 24      # joint-name column of the flip listing (longer names overflow it)


def describe(model: Model) -> str:
    flips = diagnostics.model_flips(model)
    lines = [f"model: {model.source}"]
    if model.importer:
        lines.append(f"importer: {model.importer}")
    lines += _joint_lines(model)
    lines += _clip_lines(model, flips)
    lines += _mesh_lines(model)
    lines += _warning_lines(model, flips)
    return "\n".join(lines) + "\n"


def _count(n: int, noun: str) -> str:
    """``"1 end site"``, ``"2 end sites"``, ``"0 end sites"``."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def _joint_lines(model: Model) -> list[str]:
    skeleton = model.skeleton
    visible = skeleton.visible_indices()
    hidden = int(skeleton.hidden.sum())
    ends = int(np.count_nonzero(skeleton.end_site & ~skeleton.hidden))
    head = f"joints: {len(visible)} ({_count(ends, 'end site')}"
    head += f", {_count(hidden, 'hidden FBX helper node')} folded into their joints)" if hidden else ")"
    lines = [head]
    children = topology.VisibleTree(skeleton.parents, skeleton.hidden).children
    stack = [(j, 1) for j in reversed(children.get(-1, []))]
    while stack:
        joint, depth = stack.pop()
        mark = "  (end site)" if skeleton.end_site[joint] else ""
        lines.append("  " * depth + skeleton.names[joint] + mark)
        stack.extend((c, depth + 1) for c in reversed(children.get(joint, [])))
    return lines


def _clip_lines(model: Model, flips: list[diagnostics.FlipTable]) -> list[str]:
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
        lines += _weight_lines(model, clip)
        lines += flip_lines(model, flips[i])
    return lines


def _weight_lines(model: Model, clip) -> list[str]:
    """The clip's morph weight tracks: key counts and the targets they drive."""
    weights = clip.weights
    counts = weights.counts()
    if not len(counts):
        return []
    names = model.morph_slot_names()
    driven = ", ".join(names[s] for s in weights.joints[:8]) + \
        (f" and {len(counts) - 8} more" if len(counts) > 8 else "")
    return [f"      morph weight keys: {int(counts.sum())} in {len(counts)} tracks "
            f"(per track {int(counts.min())}-{int(counts.max())}): {driven}"]


def flip_lines(model: Model, table: diagnostics.FlipTable) -> list[str]:
    """The flips of one clip: a summary line, then one line per joint and
    kind (count, the first few times in seconds, the largest angle); no
    lines at all when the clip has none."""
    if not len(table):
        return []
    sign, jump = table.of_kind("sign"), table.of_kind("jump")
    joints = len(np.unique(table.joints))
    lines = [f"      rotation flips: {len(sign)} sign (consecutive keys q, -q), {len(jump)} jumps "
             f"({_jump_rule(table)}) in {joints} joints"]
    names = model.skeleton.names
    width = min(max(len(names[j]) for j in table.joints), NAME_WIDTH)
    for joint in np.unique(table.joints):
        for kind, rows in (("sign", sign), ("jump", jump)):
            mine = rows.of_joints(joint)
            if len(mine):
                lines.append(f"        {names[joint]:<{width}} {kind} {len(mine):>6} at "
                             f"{_times(mine.times)} s (largest {mine.degrees.max():.1f} deg)")
    return lines


def _jump_rule(table: diagnostics.FlipTable) -> str:
    """What counts as a jump, in words (the rule of game.analysis.diagnostics)."""
    return (f"keys turning > {table.jump_factor:g}x the joint's nearby median speed "
            f"and > {table.jump_factor * table.jump_floor:g} deg/s")


def _times(seconds: np.ndarray) -> str:
    shown = ", ".join(f"{t:.4f}" for t in seconds[:FIRST_TIMES])
    return shown + (", ..." if len(seconds) > FIRST_TIMES else "")


def _mesh_lines(model: Model) -> list[str]:
    meshes = model.meshes
    vertices = sum(len(m.vertices) for m in meshes)
    triangles = sum(len(m.faces) for m in meshes)
    lines = [f"meshes: {len(meshes)} ({vertices} vertices, {triangles} triangles)"]
    from game.anim.skinning import pack_weights
    for m in meshes:
        skin = f", skinned by {len(m.bone_joints)} bones" if len(m.bone_joints) else ", rigid"
        if len(m.bone_joints):
            clipped = pack_weights(m)[2]
            if clipped:
                skin += (f" ({clipped} vertices have more than 4 weights: the 4 largest are "
                         "kept and renormalised)")
        lines.append(f"  {m.name or '(unnamed)'}: {len(m.vertices)} vertices, "
                     f"{len(m.faces)} triangles{skin}, node '{m.node_name}'")
        if m.morph_count:
            targets = ", ".join(f"{name or t} (default {float(w):g})" for t, (name, w) in
                                enumerate(zip(m.morph_names, m.morph_defaults)))
            lines.append(f"    morph targets: {m.morph_count}: {targets}")
    return lines


def _counted(names: list[str], counts: dict[int, int]) -> str:
    """``name (count)`` for the first 8 joints, then how many more."""
    listed = ", ".join(f"{names[j]} ({n})" for j, n in sorted(counts.items())[:8])
    return listed + (f" and {len(counts) - 8} more" if len(counts) > 8 else "")


def _warning_lines(model: Model, flips: list[diagnostics.FlipTable]) -> list[str]:
    skeleton = model.skeleton
    warnings = list(model.warnings)
    for clip, table in zip(model.clips, flips):
        sign, jump = table.counts("sign"), table.counts("jump")
        if sign:
            warnings.append(f"clip '{clip.name}': consecutive rotation keys with opposite signs "
                            f"(shortest-path slerp handles them): {_counted(skeleton.names, sign)}")
        if jump:
            warnings.append(f"clip '{clip.name}': rotation jumps ({_jump_rule(table)}): "
                            f"{_counted(skeleton.names, jump)}")
    still = diagnostics.unanimated_joints(model)
    if model.clips and still:
        names = [skeleton.names[j] for j in still]
        listed = ", ".join(names[:8]) + (f" and {len(names) - 8} more" if len(names) > 8 else "")
        warnings.append(f"{len(still)} joints have no channel and keep their rest transform: {listed}")
    return [f"warnings: {len(warnings)}"] + [f"  - {w}" for w in warnings]
