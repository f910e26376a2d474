"""Characters for the retargeting tests, derived from a loaded model (01_01.bvh), and bone maps.

    import retarget_rigs
    rig = retarget_rigs.derived_rig(bvh_model)          # A-pose, rolls, proportions, cm, Z-up

:func:`derived_rig` edits a copy of a model's skeleton into a different
character with the same joint names and hierarchy and no clips: its rest
pose is designed in world space (positions of the source's rest, then the
arms turned down, the legs apart, limbs rescaled, everything scaled to
other units and turned to another up axis and facing) and every joint gets
an arbitrary local frame (the bone's axis along local +Y, Blender-like,
turned by a random roll; leaves a random frame), so rest rotations, rolls
and axis conventions all differ from the source's while the shape is known.
The local rest VQS (``rest_translation``, ``rest_rotation``, ``rest_scale``
1, ``rest_matrix``) are computed from that world design through
``root_base`` (a rigid 4x4 given by the caller, default identity).

Angles are degrees, lengths model units, quaternions w, x, y, z.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from game.anim import posing
from game.core import vqs
from game.core.model import Model

# 01_01.bvh (CMU) names: the joints whose subtrees are turned and rescaled, with their side
ARMS = {"LeftArm": +1, "RightArm": -1}
LEGS = {"LeftUpLeg": +1, "RightUpLeg": -1}
FEET = ("LeftFoot", "RightFoot")

# BCN_Epileptic.X (a 3ds Max Biped) -> 01_01.bvh, written by hand from both files' names and rests
BCN_PAIRS = {
    "B_Root_Pelvis_L": "Hips",
    "B_Spine1": "LowerBack",
    "B_Spine2": "Spine",
    "B_Spine4": "Spine1",
    "B_Root_Neck_T": "Neck",
    "B_Neck": "Head",
    "B_Clavicle_Left": "LeftShoulder",
    "B_UpperArm_Left": "LeftArm",
    "B_ForeArm_Left": "LeftForeArm",
    "B_Hand_Left": "LeftHand",
    "B_Clavicle_Right": "RightShoulder",
    "B_UpperArm_Right": "RightArm",
    "B_ForeArm_Right": "RightForeArm",
    "B_Hand_Right": "RightHand",
    "B_Hip_Left": "LeftUpLeg",
    "B_Knee_Left": "LeftLeg",
    "B_Ankle_Left": "LeftFoot",
    "B_Toe_Left": "LeftToeBase",
    "B_Hip_Right": "RightUpLeg",
    "B_Knee_Right": "RightLeg",
    "B_Ankle_Right": "RightFoot",
    "B_Toe_Right": "RightToeBase",
}
BCN_FEET = ("B_Ankle_Left", "B_Ankle_Right")

# Boxing_Toes.bvh (assets/models; another mocap naming, hips offsets level) -> 01_01.bvh, by hand
BOXING_PAIRS = {
    "Hips": "Hips", "Ab": "Spine", "Chest": "Spine1", "Neck": "Neck1", "Head": "Head",
    "LeftCollar": "LeftShoulder", "LeftShoulder": "LeftArm", "LeftElbow": "LeftForeArm", "LeftWrist": "LeftHand",
    "RightCollar": "RightShoulder", "RightShoulder": "RightArm", "RightElbow": "RightForeArm",
    "RightWrist": "RightHand",
    "LeftHip": "LeftUpLeg", "LeftKnee": "LeftLeg", "LeftAnkle": "LeftFoot", "LeftToes": "LeftToeBase",
    "RightHip": "RightUpLeg", "RightKnee": "RightLeg", "RightAnkle": "RightFoot", "RightToes": "RightToeBase",
}


def axis_angle(axis, degrees) -> np.ndarray:
    axis = np.asarray(axis, np.float64)
    half = np.radians(degrees) / 2.0
    return np.concatenate([[np.cos(half)], np.sin(half) * axis / np.linalg.norm(axis)])


def between(u, v) -> np.ndarray:
    """Smallest rotation turning direction ``u`` onto ``v`` (not opposite)."""
    u = np.asarray(u, np.float64) / np.linalg.norm(u)
    v = np.asarray(v, np.float64) / np.linalg.norm(v)
    return vqs.quat_normalize(np.concatenate([[1.0 + u @ v], np.cross(u, v)]))


def up_rotation(z_up: bool, yaw: float) -> np.ndarray:
    """World turn of the design: Y-up to Z-up (+90° about X: +Y -> +Z, +Z -> -Y)
    when ``z_up``, then ``yaw`` degrees about the (new) up."""
    turn = axis_angle([1, 0, 0], 90.0) if z_up else np.array([1.0, 0, 0, 0])
    return vqs.quat_multiply(axis_angle([0, 0, 1] if z_up else [0, 1, 0], yaw), turn)


def subtree(parents, joint: int) -> np.ndarray:
    """bool (J,): ``joint`` and its descendants."""
    inside = np.zeros(len(parents), bool)
    inside[joint] = True
    for j in range(joint + 1, len(parents)):
        if parents[j] >= 0 and inside[parents[j]]:
            inside[j] = True
    return inside


def rest_positions(model: Model) -> np.ndarray:
    """(J, 3) world rest positions as the viewer poses them."""
    return posing.pose_at(model, len(model.clips), [0.0]).world[0, :, :3, 3].copy()


def derived_rig(source: Model, arm_down: float = 45.0, legs_apart: float = 6.0,
                arm_scale: float = 0.8, leg_scale: float = 1.2, unit_scale: float = 100.0,
                z_up: bool = True, yaw: float = 0.0, roll_seed: int | None = 7,
                base: np.ndarray | None = None, arms=ARMS, legs=LEGS, source_name: str = "rig.bvh") -> Model:
    """A character (no clips) made from ``source``'s rest (Y-up, facing +Z, left +X, as 01_01.bvh).

    Design in world space, in this order: every arm joint's subtree
    (``arms``: name -> side, +1 left) turned ``arm_down`` degrees down about
    the forward axis (+Z) round that joint, every leg joint's subtree
    (``legs``) ``legs_apart`` degrees outwards; the bones below an arm joint
    scaled by ``arm_scale``, below a leg joint by ``leg_scale`` (the
    positions of those joints themselves stay); everything scaled by
    ``unit_scale`` and turned by :func:`up_rotation` (``z_up``, ``yaw``).
    Local frames: +Y along the bone to its first child, rolled by a random
    angle (``roll_seed``; None: no roll), random for leaves.  ``base`` (4x4
    rigid, default identity) is every joint's ``root_base``.
    """
    skel = source.skeleton
    parents = skel.parents
    names = list(skel.names)
    count = skel.count
    p0 = rest_positions(source)
    edge = p0 - np.where(parents[:, None] >= 0, p0[np.maximum(parents, 0)], 0.0)

    factor = np.ones(count)
    turn = np.tile([1.0, 0, 0, 0], (count, 1))      # the design turn at each joint
    for table, degrees, scale in ((arms, arm_down, arm_scale), (legs, legs_apart, leg_scale)):
        for name, side in table.items():
            j = names.index(name)
            below = subtree(parents, j)
            below[j] = False
            factor[below] = scale
            sign = -1.0 if table is arms else 1.0
            turn[j] = axis_angle([0, 0, 1], sign * side * degrees)
    acc = np.tile([1.0, 0, 0, 0], (count, 1))        # turn applied to the edges of j's children
    pos = np.zeros((count, 3))
    for j, p in enumerate(parents):
        if p < 0:
            acc[j] = turn[j]
            pos[j] = p0[j]
        else:
            acc[j] = vqs.quat_multiply(acc[p], turn[j])
            pos[j] = pos[p] + vqs.quat_rotate(acc[p], factor[j] * edge[j])
    world_turn = up_rotation(z_up, yaw)
    pos = unit_scale * vqs.quat_rotate(world_turn, pos)

    rng = np.random.default_rng(roll_seed if roll_seed is not None else 0)
    frames = np.empty((count, 4))
    for j in range(count):
        kids = [c for c in np.flatnonzero(parents == j) if np.linalg.norm(pos[c] - pos[j]) > 1e-9 * unit_scale]
        if kids:
            roll = rng.uniform(-180.0, 180.0) if roll_seed is not None else 0.0
            frames[j] = vqs.quat_multiply(between([0, 1, 0], pos[kids[0]] - pos[j]), axis_angle([0, 1, 0], roll))
        else:
            frames[j] = vqs.quat_normalize(rng.normal(size=4)) if roll_seed is not None else \
                (frames[parents[j]] if parents[j] >= 0 else np.array([1.0, 0, 0, 0]))

    base = np.eye(4) if base is None else np.asarray(base, np.float64)
    bt, bq, bs, _ = vqs.from_matrix(base)
    t = np.empty((count, 3))
    q = np.empty((count, 4))
    for j, p in enumerate(parents):
        if p < 0:
            t[j], q[j], _ = vqs.compose(vqs.inverse((bt, bq, bs)), (pos[j], frames[j], 1.0))
        else:
            inv = vqs.quat_conjugate(frames[p])
            t[j] = vqs.quat_rotate(inv, pos[j] - pos[p])
            q[j] = vqs.quat_multiply(inv, frames[j])
    q = vqs.quat_normalize(q)
    s = np.ones(count)
    skeleton = dataclasses.replace(
        skel, names=names, parents=parents.copy(), rest_translation=t, rest_rotation=q, rest_scale=s,
        rest_matrix=vqs.to_matrix((t, q, s)), root_base=np.tile(base, (count, 1, 1)),
        hidden=skel.hidden.copy(), end_site=skel.end_site.copy(), rest_nonuniform=np.zeros(count, bool))
    return Model(source=source_name, skeleton=skeleton, clips=[], meshes=[])


def index_pairs(target: Model, source: Model, names: dict[str, str]) -> list[tuple[int, int]]:
    """(target joint, source joint) indices of a {target name: source name} map."""
    t_names, s_names = target.skeleton.names, source.skeleton.names
    return [(t_names.index(t), s_names.index(s)) for t, s in names.items()]


def same_name_pairs(target: Model, source: Model) -> list[tuple[int, int]]:
    """Every visible target joint paired with the visible source joint of the same name."""
    s_index = {n: j for j, n in enumerate(source.skeleton.names) if not source.skeleton.hidden[j]}
    return [(j, s_index[n]) for j, n in enumerate(target.skeleton.names)
            if not target.skeleton.hidden[j] and n in s_index]
