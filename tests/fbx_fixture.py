"""A hand-written animated ASCII FBX with pivots, and an independent reference.

assimp's FBX importer turns a Model node that has pivots, offsets or
pre/post rotations into a chain of helper nodes
``<name>_$AssimpFbx$_<part>`` and puts the animation channels on the
helpers (``_Translation``, ``_Rotation``, ``_Scaling``).  No file of the
assimp test models is both animated and uses such a node, so
:func:`write_pivot_fbx` writes one from scratch (ASCII FBX 7.4) and
:func:`reference_world` computes what each real node's world matrix should
be, straight from the FBX SDK's transform formula, in plain numpy (nothing
from the viewer is used here).

The default scene (:data:`DEFAULT_SCENE`)::

    Arm   (LimbNode)  RotationOffset, RotationPivot, PreRotation,
     |                PostRotation, ScalingOffset, ScalingPivot;
     |                Lcl Translation, Lcl Rotation and (uniform) Lcl Scaling
     |                animated, keys at 0.5, 1.0, 1.5, 2.0 s
    Hand  (LimbNode)  its own RotationOffset, RotationPivot, PreRotation and
     |                a static Lcl Translation; Lcl Rotation animated,
     |                keys at 0.75, 1.25, 1.75 s
    Tip   (Null)      no pivots, a static Lcl Translation; Lcl Rotation
                      animated, keys at 0.6, 1.1, 1.9 s

The animation stack spans LocalStart = 0 s to LocalStop = 2.5 s, so clip time
equals FBX time and the clip covers times before the first and after the last
key (where FBX, assimp and the viewer all hold the end keys).

Rotation keys.  FBX interpolates each Euler angle linearly; assimp converts
each key to a quaternion and players slerp between them.  Both agree at key
times.  Between keys they agree exactly when only ONE Euler axis changes in
a key segment (by less than 180 degrees): with ``R = Rz @ Ry @ Rx`` and, say,
only ``y`` changing, ``R0^-1 R1 = Rx^-1 Ry(dy) Rx`` is a rotation about one
fixed axis, and slerp walks it at a constant rate, which is exactly
``Rz Ry(y0 + u dy) Rx``; the same holds for x and z.  Every segment of the
default scene changes one axis only, so the whole clip is exactly comparable
(up to assimp's float32 storage).  The reference interpolates the Euler
angles per axis, as FBX does, so a scene with several axes changing in one
segment shows the real (second-order) slerp/Euler difference.

Conventions of the reference: column vectors, angles in degrees, Euler order
XYZ (``R = Rz @ Ry @ Rx``; also for Pre/PostRotation, which the FBX SDK
always evaluates in XYZ order),

    L = T @ Roff @ Rp @ Rpre @ R @ inv(Rpost) @ inv(Rp) @ Soff @ Sp @ S @ inv(Sp)

and ``world = parent_world @ L``, the scene root being the identity
(GlobalSettings: Y up, UnitScaleFactor 1).  Every node has
``RotationActive = 1`` (the FBX SDK applies Pre/PostRotation only then;
assimp always does) and ``InheritType = 1`` (RSrs, plain matrix products;
assimp ignores InheritType).  Geometric transforms (GeometricTranslation
etc.) are deliberately absent: for the FBX SDK they affect the node's own
geometry only, while assimp folds them into the node chain above the real
node, so "the node's world matrix" differs by definition.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np

FBX_TICKS_PER_SECOND = 46186158000
# GlobalSettings TimeMode enum value -> frames per second as assimp reads it
TIME_MODES = {6: 30.0, 11: 24.0, 3: 60.0}

ZERO = (0.0, 0.0, 0.0)
ONE = (1.0, 1.0, 1.0)

# FBX key attribute flags: eInterpolationLinear (0x4); the tangent bits do
# not matter for linear keys.
KEY_LINEAR = 0x00000004


@dataclass
class Node:
    """One FBX Model node.  Vectors are (x, y, z); angles in degrees.

    ``anim`` maps "T", "R", "S" (Lcl Translation / Rotation / Scaling) to a
    list of ``(seconds, (x, y, z))`` keys, linear, all three axes keyed at
    the same times.  The static ``translation``/``rotation``/``scaling`` are
    the values without animation (the writer also uses them as the curve
    node defaults).
    """

    name: str
    parent: str | None = None
    kind: str = "LimbNode"            # "LimbNode" or "Null"
    translation: tuple = ZERO
    rotation: tuple = ZERO
    scaling: tuple = ONE
    rotation_offset: tuple = ZERO
    rotation_pivot: tuple = ZERO
    pre_rotation: tuple = ZERO
    post_rotation: tuple = ZERO
    scaling_offset: tuple = ZERO
    scaling_pivot: tuple = ZERO
    anim: dict = field(default_factory=dict)


@dataclass
class Scene:
    nodes: list                       # parents before children
    local_start: float = 0.0          # AnimationStack LocalStart, seconds
    local_stop: float = 2.5           # AnimationStack LocalStop, seconds
    time_mode: int = 6                # 30 fps
    stack_name: str = "Take 001"

    def node(self, name: str) -> Node:
        for n in self.nodes:
            if n.name == name:
                return n
        raise KeyError(name)

    def key_times(self) -> list[float]:
        """Every key time of every curve, sorted, unique."""
        return sorted({t for n in self.nodes for keys in n.anim.values() for t, _ in keys})


DEFAULT_SCENE = Scene(nodes=[
    Node("Arm", None, "LimbNode",
         translation=(1.0, 2.0, 0.5), rotation=(10.0, 20.0, 30.0), scaling=ONE,
         rotation_offset=(0.3, -0.2, 0.1), rotation_pivot=(0.5, 0.25, -0.4),
         pre_rotation=(15.0, -30.0, 45.0), post_rotation=(-20.0, 10.0, 35.0),
         scaling_offset=(0.1, 0.2, -0.3), scaling_pivot=(-0.25, 0.4, 0.2),
         anim={
             "T": [(0.5, (1.0, 2.0, 0.5)), (1.0, (1.5, 2.0, 0.5)),
                   (1.5, (1.5, 2.5, 0.0)), (2.0, (2.0, 2.5, 0.0))],
             # one axis per segment: z, then x, then y
             "R": [(0.5, (10.0, 20.0, 30.0)), (1.0, (10.0, 20.0, 75.0)),
                   (1.5, (50.0, 20.0, 75.0)), (2.0, (50.0, -25.0, 75.0))],
             # uniform (the viewer keeps one scale per joint)
             "S": [(0.5, (1.0, 1.0, 1.0)), (1.0, (1.25, 1.25, 1.25)),
                   (1.5, (1.25, 1.25, 1.25)), (2.0, (0.8, 0.8, 0.8))],
         }),
    Node("Hand", "Arm", "LimbNode",
         translation=(0.0, 3.0, 0.0),
         rotation_offset=(0.2, 0.0, 0.1), rotation_pivot=(0.0, 0.5, 0.0),
         pre_rotation=(0.0, 0.0, -20.0),
         anim={
             # z, then x
             "R": [(0.75, (0.0, 0.0, 0.0)), (1.25, (0.0, 0.0, 60.0)),
                   (1.75, (-40.0, 0.0, 60.0))],
         }),
    # No pivots: assimp keeps Tip a single node and animates it directly.
    Node("Tip", "Hand", "Null", translation=(0.0, 2.0, 0.0),
         anim={
             # y, then x
             "R": [(0.6, (0.0, 0.0, 0.0)), (1.1, (0.0, 45.0, 0.0)),
                   (1.9, (30.0, 45.0, 0.0))],
         }),
])


def default_scene() -> Scene:
    """A fresh copy of :data:`DEFAULT_SCENE` (safe to modify)."""
    return copy.deepcopy(DEFAULT_SCENE)


def static_tip_scene() -> Scene:
    """The default scene with Tip not animated: the last animated node is
    then the helper ``Hand_$AssimpFbx$_Rotation``, and the real nodes Hand
    and Tip hang below it without any channel of their own."""
    scene = default_scene()
    scene.node("Tip").anim = {}
    return scene


# ----------------------------------------------------------------------------
# writer

def _stack_and_layer(scene, stack_id: int, layer_id: int, objects: list, connections: list) -> None:
    """The take (AnimationStack, its start and stop) and its one base layer."""
    objects.append(
        f'\tAnimationStack: {stack_id}, "AnimStack::{scene.stack_name}", "" {{\n'
        f'\t\tProperties70:  {{\n'
        f'\t\t\tP: "LocalStart", "KTime", "Time", "",{_ticks(scene.local_start)}\n'
        f'\t\t\tP: "LocalStop", "KTime", "Time", "",{_ticks(scene.local_stop)}\n'
        f'\t\t\tP: "ReferenceStart", "KTime", "Time", "",{_ticks(scene.local_start)}\n'
        f'\t\t\tP: "ReferenceStop", "KTime", "Time", "",{_ticks(scene.local_stop)}\n'
        f'\t\t}}\n'
        f'\t}}\n')
    objects.append(f'\tAnimationLayer: {layer_id}, "AnimLayer::BaseLayer", "" {{\n\t}}\n')
    connections.append(f'\t;AnimLayer::BaseLayer, AnimStack::{scene.stack_name}\n'
                       f'\tC: "OO",{layer_id},{stack_id}\n')


def _ticks(seconds: float) -> int:
    return int(round(seconds * FBX_TICKS_PER_SECOND))


def _num(x: float) -> str:
    return repr(float(x))


def _vec(v) -> str:
    return ",".join(_num(x) for x in v)


_PROPERTY = {"T": "Lcl Translation", "R": "Lcl Rotation", "S": "Lcl Scaling"}


def write_pivot_fbx(path, scene: Scene | None = None) -> Scene:
    """Write ``scene`` (default :data:`DEFAULT_SCENE`) as ASCII FBX 7.4 to
    ``path`` and return the scene written."""
    scene = scene or default_scene()
    ids = iter(range(1_000_000, 9_000_000, 7))
    model_id = {n.name: next(ids) for n in scene.nodes}
    attr_id = {n.name: next(ids) for n in scene.nodes}
    stack_id, layer_id = next(ids), next(ids)

    objects: list[str] = []
    connections: list[str] = []

    for n in scene.nodes:
        type_flags = "Skeleton" if n.kind == "LimbNode" else "Null"
        objects.append(
            f'\tNodeAttribute: {attr_id[n.name]}, "NodeAttribute::{n.name}", "{n.kind}" {{\n'
            f'\t\tProperties70:  {{\n'
            f'\t\t\tP: "Size", "double", "Number", "",1\n'
            f'\t\t}}\n'
            f'\t\tTypeFlags: "{type_flags}"\n'
            f'\t}}\n')
        props = [
            'P: "RotationActive", "bool", "", "",1',
            'P: "InheritType", "enum", "", "",1',
            'P: "RotationOrder", "enum", "", "",0',
            f'P: "RotationOffset", "Vector3D", "Vector", "",{_vec(n.rotation_offset)}',
            f'P: "RotationPivot", "Vector3D", "Vector", "",{_vec(n.rotation_pivot)}',
            f'P: "ScalingOffset", "Vector3D", "Vector", "",{_vec(n.scaling_offset)}',
            f'P: "ScalingPivot", "Vector3D", "Vector", "",{_vec(n.scaling_pivot)}',
            f'P: "PreRotation", "Vector3D", "Vector", "",{_vec(n.pre_rotation)}',
            f'P: "PostRotation", "Vector3D", "Vector", "",{_vec(n.post_rotation)}',
            f'P: "Lcl Translation", "Lcl Translation", "", "A",{_vec(n.translation)}',
            f'P: "Lcl Rotation", "Lcl Rotation", "", "A",{_vec(n.rotation)}',
            f'P: "Lcl Scaling", "Lcl Scaling", "", "A",{_vec(n.scaling)}',
        ]
        body = "".join(f"\t\t\t{p}\n" for p in props)
        objects.append(
            f'\tModel: {model_id[n.name]}, "Model::{n.name}", "{n.kind}" {{\n'
            f'\t\tVersion: 232\n'
            f'\t\tProperties70:  {{\n{body}\t\t}}\n'
            f'\t\tShading: Y\n'
            f'\t\tCulling: "CullingOff"\n'
            f'\t}}\n')
        parent = model_id[n.parent] if n.parent else 0
        connections.append(f'\t;Model::{n.name}, Model::{n.parent or "RootNode"}\n'
                           f'\tC: "OO",{model_id[n.name]},{parent}\n')
        connections.append(f'\t;NodeAttribute::{n.name}, Model::{n.name}\n'
                           f'\tC: "OO",{attr_id[n.name]},{model_id[n.name]}\n')

    _stack_and_layer(scene, stack_id, layer_id, objects, connections)

    curve_count = 0
    for n in scene.nodes:
        for kind, keys in n.anim.items():
            prop = _PROPERTY[kind]
            default = {"T": n.translation, "R": n.rotation, "S": n.scaling}[kind]
            cn = next(ids)
            objects.append(
                f'\tAnimationCurveNode: {cn}, "AnimCurveNode::{kind}", "" {{\n'
                f'\t\tProperties70:  {{\n'
                f'\t\t\tP: "d|X", "Number", "", "A",{_num(default[0])}\n'
                f'\t\t\tP: "d|Y", "Number", "", "A",{_num(default[1])}\n'
                f'\t\t\tP: "d|Z", "Number", "", "A",{_num(default[2])}\n'
                f'\t\t}}\n'
                f'\t}}\n')
            connections.append(f'\t;AnimCurveNode::{kind}, AnimLayer::BaseLayer\n'
                               f'\tC: "OO",{cn},{layer_id}\n')
            connections.append(f'\t;AnimCurveNode::{kind}, Model::{n.name}\n'
                               f'\tC: "OP",{cn},{model_id[n.name]}, "{prop}"\n')
            times = [_ticks(t) for t, _ in keys]
            for axis, channel in enumerate(("d|X", "d|Y", "d|Z")):
                cid = next(ids)
                curve_count += 1
                values = [v[axis] for _, v in keys]
                k = len(keys)
                objects.append(
                    f'\tAnimationCurve: {cid}, "AnimCurve::", "" {{\n'
                    f'\t\tDefault: {_num(default[axis])}\n'
                    f'\t\tKeyVer: 4009\n'
                    f'\t\tKeyTime: *{k} {{\n\t\t\ta: {",".join(str(t) for t in times)}\n\t\t}}\n'
                    f'\t\tKeyValueFloat: *{k} {{\n\t\t\ta: {",".join(_num(x) for x in values)}\n\t\t}}\n'
                    f'\t\tKeyAttrFlags: *1 {{\n\t\t\ta: {KEY_LINEAR}\n\t\t}}\n'
                    f'\t\tKeyAttrDataFloat: *4 {{\n\t\t\ta: 0,0,0,0\n\t\t}}\n'
                    f'\t\tKeyAttrRefCount: *1 {{\n\t\t\ta: {k}\n\t\t}}\n'
                    f'\t}}\n')
                connections.append(f'\t;AnimCurve::, AnimCurveNode::{kind}\n'
                                   f'\tC: "OP",{cid},{cn}, "{channel}"\n')

    text = _HEADER.format(
        time_mode=scene.time_mode,
        span_start=_ticks(scene.local_start), span_stop=_ticks(scene.local_stop),
        stack=scene.stack_name,
        model_count=len(scene.nodes), attr_count=len(scene.nodes),
        curve_node_count=sum(len(n.anim) for n in scene.nodes), curve_count=curve_count,
        total=1 + 2 * len(scene.nodes) + 2 + sum(len(n.anim) for n in scene.nodes) + curve_count)
    text += "Objects:  {\n" + "".join(objects) + "}\n\n"
    text += "; Object connections\n;" + "-" * 66 + "\n\n"
    text += "Connections:  {\n" + "".join(connections) + "}\n"
    with open(path, "w", encoding="ascii") as handle:
        handle.write(text)
    return scene


_HEADER = """\
; FBX 7.4.0 project file
; Written by tests/fbx_fixture.py (hand-made test scene with pivots)
; ----------------------------------------------------

FBXHeaderExtension:  {{
	FBXHeaderVersion: 1003
	FBXVersion: 7400
	Creator: "tests/fbx_fixture.py"
}}
GlobalSettings:  {{
	Version: 1000
	Properties70:  {{
		P: "UpAxis", "int", "Integer", "",1
		P: "UpAxisSign", "int", "Integer", "",1
		P: "FrontAxis", "int", "Integer", "",2
		P: "FrontAxisSign", "int", "Integer", "",1
		P: "CoordAxis", "int", "Integer", "",0
		P: "CoordAxisSign", "int", "Integer", "",1
		P: "OriginalUpAxis", "int", "Integer", "",1
		P: "OriginalUpAxisSign", "int", "Integer", "",1
		P: "UnitScaleFactor", "double", "Number", "",1
		P: "OriginalUnitScaleFactor", "double", "Number", "",1
		P: "TimeMode", "enum", "", "",{time_mode}
		P: "TimeSpanStart", "KTime", "Time", "",{span_start}
		P: "TimeSpanStop", "KTime", "Time", "",{span_stop}
		P: "CustomFrameRate", "double", "Number", "",-1
	}}
}}

Documents:  {{
	Count: 1
	Document: 900, "", "Scene" {{
		Properties70:  {{
			P: "SourceObject", "object", "", ""
			P: "ActiveAnimStackName", "KString", "", "", "{stack}"
		}}
		RootNode: 0
	}}
}}

References:  {{
}}

Definitions:  {{
	Version: 100
	Count: {total}
	ObjectType: "GlobalSettings" {{
		Count: 1
	}}
	ObjectType: "AnimationStack" {{
		Count: 1
	}}
	ObjectType: "AnimationLayer" {{
		Count: 1
	}}
	ObjectType: "NodeAttribute" {{
		Count: {attr_count}
	}}
	ObjectType: "Model" {{
		Count: {model_count}
	}}
	ObjectType: "AnimationCurveNode" {{
		Count: {curve_node_count}
	}}
	ObjectType: "AnimationCurve" {{
		Count: {curve_count}
	}}
}}

"""


# ----------------------------------------------------------------------------
# reference (plain numpy, the FBX SDK formula)

def translation_matrix(v) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = v
    return m


def scaling_matrix(v) -> np.ndarray:
    return np.diag([float(v[0]), float(v[1]), float(v[2]), 1.0])


def euler_xyz_matrix(degrees) -> np.ndarray:
    """FBX eEulerXYZ: rotate about x, then y, then z (R = Rz @ Ry @ Rx)."""
    x, y, z = np.radians(np.asarray(degrees, dtype=np.float64))
    cx, sx, cy, sy, cz, sz = np.cos(x), np.sin(x), np.cos(y), np.sin(y), np.cos(z), np.sin(z)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    m = np.eye(4)
    m[:3, :3] = rz @ ry @ rx
    return m


def sample_keys(keys, seconds: float, static) -> np.ndarray:
    """FBX linear curve evaluation, per axis; constant before/after the keys."""
    if not keys:
        return np.asarray(static, dtype=np.float64)
    times = np.array([t for t, _ in keys], dtype=np.float64)
    values = np.array([v for _, v in keys], dtype=np.float64)
    return np.array([np.interp(seconds, times, values[:, a]) for a in range(3)])


def _quat_of(m3: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd)."""
    tr = np.trace(m3)
    cand = [tr, m3[0, 0], m3[1, 1], m3[2, 2]]
    k = int(np.argmax(cand))
    if k == 0:
        w = np.sqrt(1.0 + tr) / 2
        q = [w, (m3[2, 1] - m3[1, 2]) / (4 * w), (m3[0, 2] - m3[2, 0]) / (4 * w),
             (m3[1, 0] - m3[0, 1]) / (4 * w)]
    else:
        i, j, l = [(0, 1, 2), (1, 2, 0), (2, 0, 1)][k - 1]
        v = np.sqrt(1.0 + m3[i, i] - m3[j, j] - m3[l, l]) / 2
        q = np.zeros(4)
        q[1 + i] = v
        q[1 + j] = (m3[j, i] + m3[i, j]) / (4 * v)
        q[1 + l] = (m3[l, i] + m3[i, l]) / (4 * v)
        q[0] = (m3[l, j] - m3[j, l]) / (4 * v)
    q = np.asarray(q, dtype=np.float64)
    return q / np.linalg.norm(q)


def _quat_matrix(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q
    m = np.eye(4)
    m[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                 [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                 [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]
    return m


def slerp_rotation_keys(keys, seconds: float, static) -> np.ndarray:
    """What assimp + a quaternion player do with Euler keys: each key becomes
    a quaternion, and the two around ``seconds`` are slerped along the
    shortest path (held before the first and after the last key)."""
    if not keys:
        return euler_xyz_matrix(static)
    times = [t for t, _ in keys]
    if seconds <= times[0]:
        return euler_xyz_matrix(keys[0][1])
    if seconds >= times[-1]:
        return euler_xyz_matrix(keys[-1][1])
    k = int(np.searchsorted(times, seconds, side="right")) - 1
    u = (seconds - times[k]) / (times[k + 1] - times[k])
    q0 = _quat_of(euler_xyz_matrix(keys[k][1])[:3, :3])
    q1 = _quat_of(euler_xyz_matrix(keys[k + 1][1])[:3, :3])
    if q0 @ q1 < 0:
        q1 = -q1
    theta = np.arccos(min(1.0, float(q0 @ q1)))
    if theta < 1e-12:
        return _quat_matrix(q0)
    q = (np.sin((1 - u) * theta) * q0 + np.sin(u * theta) * q1) / np.sin(theta)
    return _quat_matrix(q / np.linalg.norm(q))


def local_matrix(node: Node, seconds: float, rotation: str = "euler") -> np.ndarray:
    """L = T Roff Rp Rpre R Rpost^-1 Rp^-1 Soff Sp S Sp^-1 at ``seconds``.

    ``rotation="euler"`` interpolates the Euler angles per axis (FBX);
    ``"slerp"`` slerps the key quaternions (assimp's keys played back).
    """
    t = sample_keys(node.anim.get("T"), seconds, node.translation)
    if rotation == "euler":
        r = euler_xyz_matrix(sample_keys(node.anim.get("R"), seconds, node.rotation))
    else:
        r = slerp_rotation_keys(node.anim.get("R"), seconds, node.rotation)
    s = sample_keys(node.anim.get("S"), seconds, node.scaling)
    rp = np.asarray(node.rotation_pivot, dtype=np.float64)
    sp = np.asarray(node.scaling_pivot, dtype=np.float64)
    return (translation_matrix(t) @ translation_matrix(node.rotation_offset)
            @ translation_matrix(rp) @ euler_xyz_matrix(node.pre_rotation)
            @ r @ np.linalg.inv(euler_xyz_matrix(node.post_rotation))
            @ translation_matrix(-rp) @ translation_matrix(node.scaling_offset)
            @ translation_matrix(sp) @ scaling_matrix(s) @ translation_matrix(-sp))


def reference_world(scene: Scene, seconds: float, rotation: str = "euler") -> dict:
    """World matrix (4x4) of every real node at FBX time ``seconds``."""
    world: dict[str, np.ndarray] = {}
    for node in scene.nodes:
        parent = world[node.parent] if node.parent else np.eye(4)
        world[node.name] = parent @ local_matrix(node, seconds, rotation)
    return world


def reference_poses(scene: Scene, times, rotation: str = "euler") -> tuple[np.ndarray, np.ndarray]:
    """(T, N, 3) world positions and (T, N, 3, 3) world rotation-scale parts
    of the scene's nodes (in ``scene.nodes`` order) at clip ``times``
    (clip time 0 is LocalStart)."""
    names = [n.name for n in scene.nodes]
    pos = np.empty((len(times), len(names), 3))
    lin = np.empty((len(times), len(names), 3, 3))
    for i, t in enumerate(times):
        w = reference_world(scene, scene.local_start + float(t), rotation)
        for j, name in enumerate(names):
            pos[i, j] = w[name][:3, 3]
            lin[i, j] = w[name][:3, :3]
    return pos, lin


# ----------------------------------------------------------------------------
# blend shapes (morph targets)
#
# :func:`write_blendshape_fbx` writes a small mesh with blend shapes the way
# Blender's FBX exporter writes shape keys: the mesh's Geometry ("Mesh") has a
# "BlendShape" Deformer; each shape key is one "BlendShapeChannel" sub-deformer
# (its DeformPercent, 0..100, is the key's value) holding one "Shape" Geometry
# whose ``Vertices`` are position OFFSETS of the control points listed in
# ``Indexes`` (and ``Normals`` offsets of their normals: Blender writes zeros);
# the animation is an AnimationCurveNode "DeformPercent" on the channel with
# one curve "d|DeformPercent" (values in percent).  Optionally (``skin``) a
# LimbNode skins every control point with weight 1.
#
# The default scene (:data:`DEFAULT_MORPH_SCENE`): two unit quads side by
# side in the xy plane sharing an edge (control points 1 and 4 belong to both
# polygons, so each is two of FBX's per-polygon-vertex output vertices),
# every normal +z, and two channels:
#
#   Smile  moves points 1 and 4; normal offsets that turn +z into the unit
#          normal (0, 0.6, 0.8); DeformPercent 0; keys 0 % at 0 s, 100 % at
#          0.5 s, 37.5 % at 1 s, 0 % at 1.5 s
#   Raise  moves points 2, 5 and 3; zero normal offsets (as Blender writes);
#          DeformPercent 25 (a static value); keys 0 % at 0.25 s, 80 % at 1.25 s
#
# The two channels' keys fall at different times.


@dataclass
class BlendShape:
    """One BlendShapeChannel with one Shape: ``deltas[i]`` (and ``normals[i]``)
    offset control point ``indices[i]``; ``normals=None`` writes no Normals
    element.  ``percent`` is the channel's DeformPercent (0..100) and
    ``keys`` its animation, ``(seconds, percent)`` pairs, linear."""

    name: str
    indices: list
    deltas: list
    normals: list | None = None
    percent: float = 0.0
    keys: list = field(default_factory=list)


@dataclass
class MorphScene:
    """A mesh Model with blend shapes: control ``points``, ``polygons`` (lists
    of control point indices), one ``normal`` for every polygon vertex (a
    flat mesh), the ``shapes``; the mesh node's Lcl Translation; with
    ``skin`` a LimbNode ``Bone`` (at the origin) skinning every point with
    weight 1."""

    mesh: str = "Face"
    points: list = field(default_factory=list)
    polygons: list = field(default_factory=list)
    normal: tuple = (0.0, 0.0, 1.0)
    shapes: list = field(default_factory=list)
    translation: tuple = ZERO
    skin: bool = False
    local_start: float = 0.0
    local_stop: float = 2.0
    time_mode: int = 6                # 30 fps
    stack_name: str = "Take 001"

    def shape(self, name: str) -> BlendShape:
        for s in self.shapes:
            if s.name == name:
                return s
        raise KeyError(name)

    def polygon_vertices(self) -> list[int]:
        """The control point of every polygon vertex, in file order."""
        return [p for polygon in self.polygons for p in polygon]

    def point_deltas(self) -> tuple[np.ndarray, np.ndarray]:
        """Position and normal offsets per shape and control point, (S, P, 3)
        each (zero where a shape does not move a point or has no normals)."""
        positions = np.zeros((len(self.shapes), len(self.points), 3))
        normals = np.zeros_like(positions)
        for s, shape in enumerate(self.shapes):
            positions[s, shape.indices] = shape.deltas
            if shape.normals is not None:
                normals[s, shape.indices] = shape.normals
        return positions, normals


DEFAULT_MORPH_SCENE = MorphScene(
    points=[(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (2.0, 0.0, 0.0),
            (0.0, 1.0, 0.0), (1.0, 1.0, 0.0), (2.0, 1.0, 0.0)],
    polygons=[[0, 1, 4, 3], [1, 2, 5, 4]],
    shapes=[
        BlendShape("Smile", [1, 4], [(0.0, 0.5, 0.25), (0.125, -0.5, 0.0)],
                   normals=[(0.0, 0.6, -0.2), (0.0, 0.6, -0.2)], percent=0.0,
                   keys=[(0.0, 0.0), (0.5, 100.0), (1.0, 37.5), (1.5, 0.0)]),
        BlendShape("Raise", [2, 5, 3], [(0.0, 0.0, 1.0), (0.0, 0.0, 1.0), (0.0, 0.0, -0.5)],
                   normals=[ZERO, ZERO, ZERO], percent=25.0,
                   keys=[(0.25, 0.0), (1.25, 80.0)]),
    ])


def default_morph_scene() -> MorphScene:
    """A fresh copy of :data:`DEFAULT_MORPH_SCENE` (safe to modify)."""
    return copy.deepcopy(DEFAULT_MORPH_SCENE)


def _array(name: str, values, indent: str = "\t\t") -> str:
    values = list(values)
    text = ",".join(v if isinstance(v, str) else _num(v) if isinstance(v, float) else str(v)
                    for v in values)
    return f'{indent}{name}: *{len(values)} {{\n{indent}\ta: {text}\n{indent}}}\n'


def _flat(vectors) -> list[float]:
    return [float(x) for v in vectors for x in v]


def write_blendshape_fbx(path, scene: MorphScene | None = None) -> MorphScene:
    """Write ``scene`` (default :data:`DEFAULT_MORPH_SCENE`) as ASCII FBX 7.4
    to ``path`` and return the scene written."""
    scene = scene or default_morph_scene()
    ids = iter(range(2_000_000, 9_000_000, 7))
    model, geometry, blend = next(ids), next(ids), next(ids)
    stack_id, layer_id = next(ids), next(ids)
    objects: list[str] = []
    connections: list[str] = []
    counts = {"Model": 1, "Geometry": 1 + len(scene.shapes), "Deformer": 1 + len(scene.shapes),
              "AnimationCurveNode": 0, "AnimationCurve": 0, "NodeAttribute": 0}

    polygon_index = [p if i < len(poly) - 1 else -p - 1 for poly in scene.polygons
                     for i, p in enumerate(poly)]
    normals = [scene.normal] * len(polygon_index)
    objects.append(
        f'\tGeometry: {geometry}, "Geometry::{scene.mesh}", "Mesh" {{\n'
        + _array("Vertices", _flat(scene.points))
        + _array("PolygonVertexIndex", polygon_index)
        + '\t\tGeometryVersion: 124\n'
        '\t\tLayerElementNormal: 0 {\n'
        '\t\t\tVersion: 102\n'
        '\t\t\tName: ""\n'
        '\t\t\tMappingInformationType: "ByPolygonVertex"\n'
        '\t\t\tReferenceInformationType: "Direct"\n'
        + _array("Normals", _flat(normals), "\t\t\t")
        + '\t\t}\n'
        '\t\tLayer: 0 {\n'
        '\t\t\tVersion: 100\n'
        '\t\t\tLayerElement:  {\n'
        '\t\t\t\tType: "LayerElementNormal"\n'
        '\t\t\t\tTypedIndex: 0\n'
        '\t\t\t}\n'
        '\t\t}\n'
        '\t}\n')
    objects.append(
        f'\tModel: {model}, "Model::{scene.mesh}", "Mesh" {{\n'
        f'\t\tVersion: 232\n'
        f'\t\tProperties70:  {{\n'
        f'\t\t\tP: "Lcl Translation", "Lcl Translation", "", "A",{_vec(scene.translation)}\n'
        f'\t\t}}\n'
        f'\t\tShading: T\n'
        f'\t\tCulling: "CullingOff"\n'
        f'\t}}\n')
    connections.append(f'\t;Model::{scene.mesh}, Model::RootNode\n\tC: "OO",{model},0\n')
    connections.append(f'\t;Geometry::{scene.mesh}, Model::{scene.mesh}\n\tC: "OO",{geometry},{model}\n')
    objects.append(f'\tDeformer: {blend}, "Deformer::{scene.mesh}", "BlendShape" {{\n'
                   f'\t\tVersion: 100\n\t}}\n')
    connections.append(f'\t;Deformer::{scene.mesh}, Geometry::{scene.mesh}\n'
                       f'\tC: "OO",{blend},{geometry}\n')

    channel_ids = []
    for shape in scene.shapes:
        shape_id, channel = next(ids), next(ids)
        channel_ids.append(channel)
        body = _array("Indexes", [int(i) for i in shape.indices]) + _array("Vertices", _flat(shape.deltas))
        if shape.normals is not None:
            body += _array("Normals", _flat(shape.normals))
        objects.append(f'\tGeometry: {shape_id}, "Geometry::{shape.name}", "Shape" {{\n'
                       f'\t\tVersion: 100\n{body}\t}}\n')
        objects.append(f'\tDeformer: {channel}, "SubDeformer::{shape.name}", "BlendShapeChannel" {{\n'
                       f'\t\tVersion: 100\n'
                       f'\t\tDeformPercent: {_num(shape.percent)}\n'
                       + _array("FullWeights", [100.0])
                       + '\t}\n')
        connections.append(f'\t;SubDeformer::{shape.name}, Deformer::{scene.mesh}\n'
                           f'\tC: "OO",{channel},{blend}\n')
        connections.append(f'\t;Geometry::{shape.name}, SubDeformer::{shape.name}\n'
                           f'\tC: "OO",{shape_id},{channel}\n')

    if scene.skin:
        bone, attribute, skin, cluster = next(ids), next(ids), next(ids), next(ids)
        counts["Model"] += 1
        counts["NodeAttribute"] += 1
        counts["Deformer"] += 2
        identity = _flat(np.eye(4))
        objects.append(
            f'\tNodeAttribute: {attribute}, "NodeAttribute::Bone", "LimbNode" {{\n'
            f'\t\tTypeFlags: "Skeleton"\n\t}}\n')
        objects.append(
            f'\tModel: {bone}, "Model::Bone", "LimbNode" {{\n'
            f'\t\tVersion: 232\n'
            f'\t\tProperties70:  {{\n'
            f'\t\t\tP: "Lcl Translation", "Lcl Translation", "", "A",0.0,0.0,0.0\n'
            f'\t\t}}\n'
            f'\t\tShading: Y\n'
            f'\t\tCulling: "CullingOff"\n'
            f'\t}}\n')
        objects.append(f'\tDeformer: {skin}, "Deformer::Skin", "Skin" {{\n'
                       f'\t\tVersion: 101\n\t\tLink_DeformAcuracy: 50\n\t}}\n')
        objects.append(
            f'\tDeformer: {cluster}, "SubDeformer::Bone", "Cluster" {{\n'
            f'\t\tVersion: 100\n'
            f'\t\tUserData: "", ""\n'
            + _array("Indexes", list(range(len(scene.points))))
            + _array("Weights", [1.0] * len(scene.points))
            + _array("Transform", identity)
            + _array("TransformLink", identity)
            + '\t}\n')
        connections.append(f'\t;Model::Bone, Model::RootNode\n\tC: "OO",{bone},0\n')
        connections.append(f'\t;NodeAttribute::Bone, Model::Bone\n\tC: "OO",{attribute},{bone}\n')
        connections.append(f'\t;Deformer::Skin, Geometry::{scene.mesh}\n\tC: "OO",{skin},{geometry}\n')
        connections.append(f'\t;SubDeformer::Bone, Deformer::Skin\n\tC: "OO",{cluster},{skin}\n')
        connections.append(f'\t;Model::Bone, SubDeformer::Bone\n\tC: "OO",{bone},{cluster}\n')

    _stack_and_layer(scene, stack_id, layer_id, objects, connections)
    for shape, channel in zip(scene.shapes, channel_ids):
        if not shape.keys:
            continue
        node, curve = next(ids), next(ids)
        counts["AnimationCurveNode"] += 1
        counts["AnimationCurve"] += 1
        objects.append(
            f'\tAnimationCurveNode: {node}, "AnimCurveNode::DeformPercent", "" {{\n'
            f'\t\tProperties70:  {{\n'
            f'\t\t\tP: "d|DeformPercent", "Number", "", "A",{_num(shape.percent)}\n'
            f'\t\t}}\n'
            f'\t}}\n')
        k = len(shape.keys)
        objects.append(
            f'\tAnimationCurve: {curve}, "AnimCurve::", "" {{\n'
            f'\t\tDefault: {_num(shape.percent)}\n'
            f'\t\tKeyVer: 4009\n'
            + _array("KeyTime", [_ticks(t) for t, _ in shape.keys])
            + _array("KeyValueFloat", [float(v) for _, v in shape.keys])
            + _array("KeyAttrFlags", [KEY_LINEAR])
            + _array("KeyAttrDataFloat", [0, 0, 0, 0])
            + _array("KeyAttrRefCount", [k])
            + '\t}\n')
        connections.append(f'\t;AnimCurveNode::DeformPercent, AnimLayer::BaseLayer\n'
                           f'\tC: "OO",{node},{layer_id}\n')
        connections.append(f'\t;AnimCurveNode::DeformPercent, SubDeformer::{shape.name}\n'
                           f'\tC: "OP",{node},{channel}, "DeformPercent"\n')
        connections.append(f'\t;AnimCurve::, AnimCurveNode::DeformPercent\n'
                           f'\tC: "OP",{curve},{node}, "d|DeformPercent"\n')

    preamble = _HEADER.split("Definitions:")[0].replace(
        "hand-made test scene with pivots", "hand-made test scene with blend shapes")
    text = preamble.format(time_mode=scene.time_mode, span_start=_ticks(scene.local_start),
                           span_stop=_ticks(scene.local_stop), stack=scene.stack_name)
    counts = {"GlobalSettings": 1, "AnimationStack": 1, "AnimationLayer": 1,
              **{kind: n for kind, n in counts.items() if n}}
    text += (f"Definitions:  {{\n\tVersion: 100\n\tCount: {sum(counts.values())}\n"
             + "".join(f'\tObjectType: "{kind}" {{\n\t\tCount: {n}\n\t}}\n' for kind, n in counts.items())
             + "}\n\n")
    text += "Objects:  {\n" + "".join(objects) + "}\n\n"
    text += "; Object connections\n;" + "-" * 66 + "\n\n"
    text += "Connections:  {\n" + "".join(connections) + "}\n"
    with open(path, "w", encoding="ascii") as handle:
        handle.write(text)
    return scene
