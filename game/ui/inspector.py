"""The inspector panel of the selected joint, as plain data and text (no GL).

Units are the model's own for translations, seconds for times, degrees for
Euler angles.  Quaternions are **w, x, y, z** (see :mod:`game.core.vqs`).

Euler angles are **Blender's 'XYZ' order** (``R = Rz(z) @ Ry(y) @ Rx(x)``;
``x``, ``z`` in (-180, 180], ``y`` in [-90, 90]; z = 0 at the gimbal lock),
from :mod:`game.core.euler`.  The visible joint tree and the helpers folded
into a joint are :mod:`game.core.topology`'s.

Morph target weights (:func:`morph_lines`) are listed, one bar per target,
for the meshes the selected joint deforms, or for every morphed mesh of a
model without joints.

Hidden helper joints (assimp's FBX pivot nodes) are never selected: the
panel shows a visible joint with its visible parent and children, its
local transform *relative to its visible parent* (its own local composed
with the hidden helpers between them, which is where FBX puts the
animated values), and the keys of the joint and those helpers.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from game.core import topology, vqs
from game.core.euler import euler_xyz_from_quat
from game.core.model import KINDS, Model, Skeleton
from game.core.topology import VisibleTree

LINE_WIDTH = 52        # characters of a panel line at most (longer names are cut with "...")


# --- the visible joint tree ------------------------------------------------------------------

def visible_tree(skeleton: Skeleton) -> VisibleTree:
    """The :class:`game.core.topology.VisibleTree` of ``skeleton`` (build it
    once per skeleton and pass it to the functions below)."""
    return VisibleTree(skeleton.parents, skeleton.hidden)


DIRECTIONS = ("parent", "child", "previous", "next")


def navigate(skeleton: Skeleton, joint: int, direction: str, tree: VisibleTree | None = None) -> int:
    """The visible joint reached from skeleton joint ``joint`` by ``direction``:

    ``"parent"``: the nearest visible ancestor; a root stays.
    ``"child"``: the first visible descendant child (skeleton order); a leaf stays.
    ``"previous"`` / ``"next"``: the previous / next sibling, wrapping; an
    only child stays.

    A hidden ``joint`` first becomes its visible joint
    (:meth:`VisibleTree.visible_joint`); -1 when the skeleton has no visible joint.
    """
    tree = tree or visible_tree(skeleton)
    joint = tree.visible_joint(int(joint))
    if joint < 0:
        return -1
    if direction == "parent":
        parent = tree.parent[joint]
        return parent if parent >= 0 else joint
    if direction == "child":
        children = tree.children.get(joint, [])
        return children[0] if children else joint
    if direction in ("previous", "next"):
        siblings = tree.siblings(joint)
        step = 1 if direction == "next" else -1
        return siblings[(siblings.index(joint) + step) % len(siblings)]
    raise ValueError(f"unknown direction {direction!r}: use one of {', '.join(DIRECTIONS)}")


def navigate_selected(skeleton: Skeleton, selected: int, direction: str,
                      tree: VisibleTree | None = None) -> int:
    """Like :func:`navigate` on the viewer's selection, an index among the
    visible joints (taken modulo their count, as the renderer does);
    returns the new index among the visible joints (0 when there are none)."""
    tree = tree or visible_tree(skeleton)
    if not len(tree.visible):
        return 0
    joint = int(tree.visible[selected % len(tree.visible)])
    return tree.position[navigate(skeleton, joint, direction, tree)]


# --- the panel ---------------------------------------------------------------------------------

def folded_local(skeleton: Skeleton, local_t, local_q, local_s, joint: int):
    """``joint``'s transform relative to its visible parent, as VQS
    ``(t (3,), q (4,) w x y z, s)``: the locals of the hidden helpers between
    them composed parent-first with the joint's own.  ``local_*`` are one
    character's arrays ``(J, 3)``, ``(J, 4)``, ``(J,)``."""
    # the joint, then its helpers upwards
    chain = topology.folded_joints(skeleton.parents, skeleton.hidden, joint)
    t, q, s = (np.asarray(a, np.float64) for a in (local_t[chain[-1]], local_q[chain[-1]], local_s[chain[-1]]))
    for j in reversed(chain[:-1]):
        t, q, s = vqs.compose((t, q, s), (np.asarray(local_t[j], np.float64),
                                          np.asarray(local_q[j], np.float64), float(local_s[j])))
    return t, vqs.quat_normalize(q), float(s)


def key_counts(model: Model, clip: int, joints) -> dict[str, int]:
    """Keys per kind of ``joints`` (index or indices) in clip ``clip``;
    all zero for the rest pose (``clip`` out of range)."""
    out = {kind: 0 for kind in KINDS}
    if not 0 <= clip < len(model.clips):
        return out
    for kind in KINDS:
        tracks = model.clips[clip].tracks(kind)
        for joint in np.atleast_1d(joints):
            track = tracks.track(int(joint))
            out[kind] += track.count if track is not None else 0
    return out


@dataclass
class Inspection:
    """What the panel shows about one joint (see the module docstring).

    ``local_*``: relative to the visible parent; ``world_*``: the world
    matrix as the closest VQS (``world_nonuniform`` when it is not exactly
    one); ``*_euler``: degrees, Blender 'XYZ'.  ``keys``: per kind in
    ``clip_name`` (None for the rest pose).
    """

    joint: int
    name: str
    parent: str | None
    children: list[str]
    clip_name: str | None
    keys: dict[str, int]
    local_t: np.ndarray
    local_q: np.ndarray
    local_s: float
    world_t: np.ndarray
    world_q: np.ndarray
    world_s: float
    world_nonuniform: bool
    local_euler: np.ndarray = field(init=False)
    world_euler: np.ndarray = field(init=False)

    def __post_init__(self):
        self.local_euler = euler_xyz_from_quat(self.local_q)
        self.world_euler = euler_xyz_from_quat(self.world_q)

    def panel_lines(self) -> list[str]:
        """The panel's text, one string per line, fixed-width columns for a
        monospace font (translations ``%10.4f``, quaternions ``%8.4f``,
        angles ``%8.2f``)."""
        keys = "  ".join(f"{kind[0].upper()} {self.keys[kind]}" for kind in KINDS)
        clip = f"{self.clip_name}: {keys}" if self.clip_name is not None else "rest pose"
        lines = [_cut(f"{self.name}  (joint {self.joint})"),
                 _cut(f"parent    {self.parent if self.parent is not None else '(root)'}"),
                 _cut(f"children  {', '.join(self.children) if self.children else '(none)'}"),
                 _cut(f"keys      {clip}")]
        lines += _vqs_lines("local", self.local_t, self.local_q, self.local_euler, self.local_s)
        scale_note = "  (non-uniform: nearest)" if self.world_nonuniform else ""
        lines += _vqs_lines("world", self.world_t, self.world_q, self.world_euler, self.world_s, scale_note)
        return lines


def _number(value: float, spec: str) -> str:
    return format(round(float(value), 6) + 0.0, spec)      # no "-0.0000"


def _vqs_lines(title: str, t, q, euler, s, scale_note: str = "") -> list[str]:
    return [f"{title:<6}t      " + "".join(_number(v, ">10.4f") for v in t),
            "      q wxyz " + "".join(_number(v, ">8.4f") for v in q),
            "      XYZ deg" + "".join(_number(v, ">8.2f") for v in euler),
            "      s      " + _number(s, ">10.4f") + scale_note]


def _cut(text: str) -> str:
    return text if len(text) <= LINE_WIDTH else text[:LINE_WIDTH - 3] + "..."


def inspect(model: Model, joint: int, local, world: np.ndarray, clip: int,
            tree: VisibleTree | None = None) -> Inspection:
    """The inspection of visible skeleton joint ``joint``.

    ``local``: its ``(t (3,), q (4,) w x y z, s)`` relative to its visible
    parent (:func:`folded_local`; for a joint without hidden helpers above
    it, just its local); ``world``: its world 4x4 matrix (column vectors);
    ``clip``: the clip index (``len(model.clips)`` or more: the rest pose).
    """
    skeleton = model.skeleton
    tree = tree or visible_tree(skeleton)
    names = skeleton.names
    parent = tree.parent.get(joint, skeleton.visible_parent(joint))
    t, q, s = local
    wt, wq, ws, nonuniform = vqs.from_matrix(np.asarray(world, np.float64))
    clip_name = model.clips[clip].name if 0 <= clip < len(model.clips) else None
    keys = key_counts(model, clip, topology.folded_joints(skeleton.parents, skeleton.hidden, joint))
    return Inspection(int(joint), names[joint], names[parent] if parent >= 0 else None,
                      [names[c] for c in tree.children.get(joint, [])], clip_name, keys,
                      np.asarray(t, np.float64), vqs.quat_normalize(q), float(s),
                      wt, wq, float(ws), bool(nonuniform))


# --- morph target weights -----------------------------------------------------------------------

BAR_CELLS = 12          # characters of a weight bar (weight 1 fills them)
MORPHS_SHOWN = 12       # target rows at most; beyond, the largest weights are shown
_EIGHTHS = " ▏▎▍▌▋▊▉"


def morphed_meshes(model: Model, joint: int) -> list[int]:
    """Indices of the meshes with morph targets that ``joint`` deforms (a
    bone of theirs, or the joint their node moves with, the hidden helpers
    folded into it included); every mesh with targets when ``joint`` is -1."""
    meshes = [m for m, mesh in enumerate(model.meshes) if mesh.morph_count]
    if joint < 0:
        return meshes
    chain = set(topology.folded_joints(model.skeleton.parents, model.skeleton.hidden, joint))
    return [m for m in meshes if chain & ({int(model.meshes[m].node_joint)} |
                                          set(model.meshes[m].bone_joints.tolist()))]


def weight_bar(weight: float, cells: int = BAR_CELLS) -> str:
    """``|weight|`` (clamped to [0, 1]) as ``cells`` characters of block
    eighths, padded with spaces; NaN is an empty bar."""
    w = float(weight)
    eighths = 0 if not np.isfinite(w) else int(round(min(abs(w), 1.0) * cells * 8))
    full, part = divmod(eighths, 8)
    return ("█" * full + (_EIGHTHS[part] if part else "")).ljust(cells)


def morph_lines(model: Model, weights: np.ndarray, joint: int = -1) -> list[str]:
    """The panel's morph section: per mesh of :func:`morphed_meshes` a title
    line, then one line per target, ``name  bar  weight`` (``weights``: one
    character's (S,) row, slots as :meth:`Model.morph_bases`).  With more
    than :data:`MORPHS_SHOWN` targets the largest weights are listed and the
    rest counted.  No lines when no mesh qualifies."""
    meshes = morphed_meshes(model, joint)
    bases = model.morph_bases()
    lines = []
    for m in meshes:
        mesh = model.meshes[m]
        row = np.asarray(weights, np.float64)[bases[m]:bases[m + 1]]
        shown = np.arange(mesh.morph_count)
        if len(shown) > MORPHS_SHOWN:
            shown = np.sort(np.argsort(-np.abs(np.nan_to_num(row)), kind="stable")[:MORPHS_SHOWN])
        lines.append(_cut(f"morphs    {mesh.name or f'mesh {m}'}: {mesh.morph_count} targets"))
        for t in shown:
            name = mesh.morph_names[t] or f"target {t}"
            name = name if len(name) <= 16 else name[:15] + "~"
            lines.append(f"  {name:<16} {weight_bar(row[t])} {_number(row[t], '>7.3f')}")
        if len(shown) < mesh.morph_count:
            lines.append(f"  ... and {mesh.morph_count - len(shown)} more (the largest shown)")
    return lines


def inspect_character(group, row: int, joint: int, tree: VisibleTree | None = None) -> Inspection:
    """:func:`inspect` of ``joint`` of character ``row`` of a
    :class:`game.anim.pose_store.CharacterGroup` (after animation and hierarchy
    ran: its ``local_*``, ``world`` and ``clip`` are read)."""
    model = group.model
    local = folded_local(model.skeleton, group.local_t[row], group.local_q[row], group.local_s[row], joint)
    return inspect(model, joint, local, group.world[row, joint], int(group.clip[row]), tree)


def character_panel(group, row: int, joint: int, tree: VisibleTree | None = None) -> list[str]:
    """The inspector's lines for character ``row`` of a group: the joint's
    (:func:`inspect_character`; a title line when ``joint`` is -1, a model
    without joints), then its morph weights (:func:`morph_lines`)."""
    lines = inspect_character(group, row, joint, tree).panel_lines() if joint >= 0 else \
        [_cut(f"{group.model.source}  (no joints)")]
    if group.morph_count:
        lines += morph_lines(group.model, group.weights[row], joint)
    return lines
