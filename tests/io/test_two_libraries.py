"""libassimp 5.2.x (``VIEWER_ASSIMP=system``, Debian's libassimp5) against 6.0.5
(``VIEWER_ASSIMP=wheel``, cmeel-assimp) on the animated files of assimp-testmodels.

Where both libraries load a file they must give the same model: joint names and
hierarchy, clips (names, durations, ticks per second), meshes (vertex counts),
and world poses at every key time of both and halfway between them (at most
:data:`MAX_TIMES` per clip, evenly chosen).  Where they are known to differ,
a test pins the difference, so that a change in either library is noticed,
with a comment saying which one agrees with an independent reading of the file.

The lists come from a measurement over every file of the models folder with an
extension either library reads (invalid/ skipped; 339 files loaded by both, 54
of them with a clip: the 40 of AGREE and NO_JOINTS, the LightWave scene and
the 13 Half-Life MDL files below: 11 agree once the viewer asks 6.0 for the
documented HL1 axes, 2 differ in their hierarchy, where 6.0.5 is right).  The 39 of AGREE agree to within
1.2e-8 of the skeleton size in joint positions (the two FBX files; exactly 0
elsewhere) and 1.1e-7 in world rotations (6e-6 degrees).

Tolerance: TOLERANCE = 1e-5 of the skeleton size (the bounding-box diagonal
of all sampled joint positions of both libraries; of the rest mesh where all
joints coincide) for positions, and 1e-5 for the ends of the unit world axes
of every joint (rotations, about 6e-4 degrees).  That is ~1000 times what
the two differ by (float32 keys combined in a different order) and well
below what any real change gives: a key one frame off, a flipped axis or a
lost parent moves joints by 1e-3 of the skeleton size or (much) more.

Each file is loaded once per library (module fixture ``loaded``); the module
skips when either library or the test models are absent.
"""
from __future__ import annotations

import os
import struct

import numpy as np
import pytest

from game.analysis.pose_export import sample_world
from game.core.errors import ModelError
from game.core.model import KINDS
from game.io.load import load_model

import assimp_choice
from model_files import require_models

A, B = "system", "wheel"            # 5.2.x, 6.0.5
TOLERANCE = 1e-5
MAX_TIMES = 200
UNTIL = {"BVH/01_01.bvh": 2.0}      # seconds of the clip compared (the rest is more of the same)

# Animated files both libraries load and agree on (every one the measurement found).
AGREE = [
    "3DS/CameraRollAnim.3ds", "3DS/CameraRollAnimWithChildObject.3ds", "3DS/RotatingCube.3DS",
    "3DS/TargetCameraAnim.3ds",
    "ASE/CameraRollAnim.ase", "ASE/CameraRollAnimWithChildObject.ase", "ASE/MotionCaptureROM.ase",
    "ASE/RotatingCube.ASE", "ASE/TargetCameraAnim.ase", "ASE/anim.ASE", "ASE/anim2.ASE",
    "BVH/01_01.bvh", "BVH/01_03.bvh", "BVH/Boxing_Toes.bvh",
    "CSM/ThomasFechten.csm",
    "Collada/anims_with_full_rotations_between_keys.DAE", "Collada/box_nested_animation.dae",
    "FBX/animation_with_skeleton.fbx", "FBX/huesitos.fbx",
    "LWS/move_x.lws", "LWS/move_x_oldformat_56.lws", "LWS/move_x_oldformat_6.lws",
    "LWS/move_x_post_constant.lws", "LWS/move_x_post_linear.lws",
    "LWS/move_x_post_offset_repeat.lws", "LWS/move_x_post_repeat.lws", "LWS/move_x_post_reset.lws",
    "LWS/move_xz_bezier.lws", "LWS/move_xz_hermite.lws", "LWS/move_xz_linear.lws",
    "LWS/move_xz_spline.lws", "LWS/move_xz_stepped.lws",
    "SMD/WusonSMD.smd", "SMD/holy_grailref.smd", "SMD/triangle.smd",
    "X/BCN_Epileptic.X", "X/Testwuson.X", "X/anim_test.x",
    "glTF2/simple_skin/simple_skin.gltf",
]
# A clip that animates no joint (morph weights only): the structure is compared, not poses.
NO_JOINTS = ["glTF2/glTF-Sample-Models/AnimatedMorphCube-glTF/AnimatedMorphCube.gltf"]

LWS_PRE = "LWS/move_y_pre_ofrep_post_osc.lws"
HL1 = "MDL/MDL (HL1)/"
HL1_FILES = [HL1 + name for name in (
    "alpha_test.mdl", "blend_additive.mdl", "chrome_sphere.mdl", "duplicate_bodyparts.mdl",
    "duplicate_sequence_groups/duplicate_sequence_groups.mdl", "duplicate_sequences.mdl",
    "duplicate_submodels.mdl", "man.mdl", "sequence_transitions.mdl", "unnamed_bodyparts.mdl",
    "unnamed_bones.mdl", "unnamed_sequence_groups/unnamed_sequence_groups.mdl",
    "unnamed_sequences.mdl")]
HL1_HIERARCHY = {HL1 + "man.mdl": 8.877, HL1 + "unnamed_bones.mdl": 3.0}   # 5.2's worst rest error
ONLY_6 = ["Collada/library_animation_clips.dae"]          # animated; 5.2 fails to parse it

ALL = AGREE + NO_JOINTS + [LWS_PRE] + HL1_FILES + ONLY_6


@pytest.fixture(scope="module")
def loaded():
    """{library: {file: Model or ModelError}}: every file of ALL, once per library."""
    folder = require_models()
    for choice in (A, B):
        assimp_choice.require(choice)
    out = {}
    for choice in (A, B):
        with assimp_choice.using(choice):
            found = out[choice] = {}
            for name in ALL:
                try:
                    found[name] = load_model(os.path.join(folder, name))
                except ModelError as exc:
                    found[name] = exc
    return out


def _pair(loaded, name):
    a, b = loaded[A][name], loaded[B][name]
    for choice, model in ((A, a), (B, b)):
        if isinstance(model, ModelError):
            pytest.fail(f"{choice} libassimp no longer loads {name}: {model}")
    return a, b


def _times(clip_a, clip_b, until=None) -> np.ndarray:
    """Every key time of both clips in [0, duration] and halfway between
    consecutive ones (up to ``until``), at most MAX_TIMES evenly chosen."""
    end = max(clip_a.duration, clip_b.duration)
    keys = np.concatenate([c.tracks(k).times for c in (clip_a, clip_b) for k in KINDS] + [[0.0, end]])
    keys = np.unique(np.clip(keys, 0.0, end))
    times = np.unique(np.concatenate([keys, (keys[:-1] + keys[1:]) / 2]))
    if until is not None:
        times = times[times <= until]
    if len(times) > MAX_TIMES:
        times = times[np.unique(np.round(np.linspace(0, len(times) - 1, MAX_TIMES)).astype(int))]
    return times


def _world(model, clip, times):
    """World matrices (T, J, 4, 4) of the visible joints."""
    world, _ = sample_world(model, clip, list(times))
    return world[:, model.skeleton.visible_indices()]


def _mesh_size(model) -> float:
    points = [m.vertices @ m.node_matrix[:3, :3].T + m.node_matrix[:3, 3] for m in model.meshes
              if len(m.vertices)]
    return float(np.linalg.norm(np.ptp(np.concatenate(points), axis=0))) if points else 0.0


def _size(wa, wb, a, b) -> float:
    """Bounding-box diagonal of the sampled joint positions of both; of the rest
    meshes where all joints coincide; 1 with neither."""
    points = np.concatenate([wa[..., :3, 3].reshape(-1, 3), wb[..., :3, 3].reshape(-1, 3)])
    return (float(np.linalg.norm(np.ptp(points, axis=0)))
            or max(_mesh_size(a), _mesh_size(b)) or 1.0)


def _differences(wa, wb, size):
    """Max |position difference| / size and max difference of the unit world axes."""
    positions = np.linalg.norm(wa[..., :3, 3] - wb[..., :3, 3], axis=-1).max() / size
    ra, rb = wa[..., :3, :3], wb[..., :3, :3]
    axes = (np.linalg.norm(ra - rb, axis=-2) / np.linalg.norm(ra, axis=-2)).max()
    return float(positions), float(axes)


def _structure(model) -> dict:
    skeleton = model.skeleton
    visible = skeleton.visible_indices()
    return {
        "joints": [skeleton.names[j] for j in visible],
        "parents": [skeleton.visible_parent(int(j)) for j in visible],
        "all joints": skeleton.count,
        "clips": [c.name for c in model.clips],
        "ticks per second": [c.ticks_per_second for c in model.clips],
        "defaulted": [c.ticks_per_second_defaulted for c in model.clips],
        "mesh vertices": [len(m.vertices) for m in model.meshes],
        "skinned meshes": [len(m.bone_joints) > 0 for m in model.meshes],
    }


@pytest.mark.parametrize("name", AGREE + NO_JOINTS)
def test_structure_is_the_same(loaded, name):
    a, b = _pair(loaded, name)
    assert _structure(a) == _structure(b)
    assert [c.duration for c in a.clips] == pytest.approx([c.duration for c in b.clips], rel=1e-9, abs=1e-12)
    assert len(a.clips) >= 1
    if a.skeleton.count:
        scale = max(1.0, np.abs(a.skeleton.rest_matrix).max())
        assert np.allclose(a.skeleton.rest_matrix, b.skeleton.rest_matrix, atol=TOLERANCE * scale)
        assert np.allclose(a.skeleton.root_base, b.skeleton.root_base, atol=TOLERANCE * scale)


@pytest.mark.parametrize("name", AGREE)
def test_world_poses_agree(loaded, name):
    a, b = _pair(loaded, name)
    for clip in range(len(a.clips)):
        times = _times(a.clips[clip], b.clips[clip], UNTIL.get(name))
        wa, wb = _world(a, clip, times), _world(b, clip, times)
        positions, axes = _differences(wa, wb, _size(wa, wb, a, b))
        assert positions <= TOLERANCE, f"clip {clip}: joint positions differ by {positions:.3g} of the size"
        assert axes <= TOLERANCE, f"clip {clip}: world rotations differ (axes by {axes:.3g})"


# --- LightWave scene: the pre-behaviour "offset repeat" --------------------------------------
# The file's Y position envelope has keys 0 at 0 s, 0 at 1 s and 0.98910 at 1.7 s (TCB), pre-
# behaviour offset repeat, post-behaviour oscillate.  LightWave's own envelope rules (the LW SDK's
# evalEnvelope, evaluated independently from the file's text) give y = 0 at 0 s, -0.0727 at
# 0.5 s, 0 at 1 s.  assimp bakes the pre-behaviour into copies of the keys before the first one
# (LWO::AnimResolver::UpdateAnimRangeSetup, "doesn't work yet" in its own comment, its loop
# rewritten between 5.2 and 6.0 for CVE-2025-3158, assimp PR #6222); both versions' copies
# reach into the clip: 5.2 leaves a Y key of 2 x 0.98910 = 1.97820 at 0 s, 6.0.5 one of 0.5790.
# Neither agrees with LightWave before 1 s; 6.0.5 is the closer (off by 0.579 at 0 s, 5.2 by
# 1.978).  From 1 s on they agree (linear between the keys, and both hold 0.98910 after 1.7 s
# where LightWave would oscillate).

def test_lws_pre_behaviour_keys_differ_before_1s(loaded):
    a, b = _pair(loaded, LWS_PRE)
    times = [0.0, 0.5]
    ya = _world(a, 0, times)[:, 0, 1, 3]
    yb = _world(b, 0, times)[:, 0, 1, 3]
    assert ya == pytest.approx([1.97820, 0.98910], abs=1e-4)        # 5.2
    assert yb == pytest.approx([0.57898, 0.28949], abs=1e-4)        # 6.0.5
    assert len(a.clips[0].translation.times) == 6 and len(b.clips[0].translation.times) == 8


def test_lws_pre_behaviour_agrees_from_1s(loaded):
    a, b = _pair(loaded, LWS_PRE)
    assert _structure(a) == _structure(b)
    assert a.clips[0].duration == pytest.approx(b.clips[0].duration, rel=1e-12)
    times = _times(a.clips[0], b.clips[0])
    times = times[times >= 1.0]
    wa, wb = _world(a, 0, times), _world(b, 0, times)
    assert _differences(wa, wb, 1.978197) == pytest.approx((0.0, 0.0), abs=TOLERANCE)
    assert wa[0, 0, 1, 3] == pytest.approx(0.0, abs=1e-9) and wa[-1, 0, 1, 3] == pytest.approx(0.98910, abs=1e-4)


# --- Half-Life 1 MDL ---------------------------------------------------------------------------
# 1. The transform above the skeleton (the scene root's).  5.2 applies the HL1-specific rotation
#    (the file's +X forward -> -Z, +Y left -> -X, +Z up -> +Y), chosen against the Half-Life map
#    editor in assimp PR #3842 and documented as the default (AI_CONFIG_IMPORT_MDL_HL1_
#    TRANSFORM_COORD_SYSTEM, "default value is true").  6.0.5 left alone applies the generic
#    Quake MDL one (+X -> +X, +Y -> -Z, +Z -> +Y): assimp PR #5687 made the HL1 rotation optional
#    but reads the setting with GetPropertyBool(name), whose default is false.  The viewer sets
#    the property on every import (game.io.assimp.library.IMPORT_PROPERTIES), so both turn HL1
#    models the documented way, and the files without the hierarchy difference agree entirely.
HL1_ROOT = [[0, -1, 0], [0, 0, 1], [-1, 0, 0]]


@pytest.mark.parametrize("name", HL1_FILES)
def test_hl1_models_are_turned_the_documented_way_by_both(loaded, name):
    a, b = _pair(loaded, name)
    for model in (a, b):
        assert model.skeleton.names[0] == "<MDL_bones>"
        assert model.skeleton.root_base[0][:3, :3] == pytest.approx(np.array(HL1_ROOT, float), abs=1e-6)
    assert [c.name for c in a.clips] == [c.name for c in b.clips]
    assert [c.duration for c in a.clips] == pytest.approx([c.duration for c in b.clips], rel=1e-9)
    assert a.skeleton.names == b.skeleton.names
    if name in HL1_HIERARCHY:
        return                                  # the hierarchy differs (below)
    for clip in range(len(a.clips)):
        times = _times(a.clips[clip], b.clips[clip])
        wa, wb = _world(a, clip, times), _world(b, clip, times)
        assert _differences(wa, wb, _size(wa, wb, a, b)) == pytest.approx((0.0, 0.0), abs=TOLERANCE)


# 2. The bone hierarchy.  5.2 hangs every bone directly under <MDL_bones> (assimp fixed this in
#    5.3.0: "Fix HL1MDLLoader flattened bone hierarchy", 4b4cb55f2); 6.0.5 follows each bone's
#    parent index.  Read independently here from the file (the Half-Life SDK's studiohdr_t and
#    mstudiobone_t), composed with the SDK's Euler convention (R = Rz Ry Rx, radians), the rest
#    pose agrees with 6.0.5 to 7e-8 of the skeleton size; 5.2's is off by up to 8.877 units
#    (man.mdl, 1.08 of its size) and 3.0 (unnamed_bones.mdl).

def _hl1_bones(path):
    """[(name, parent, rest world 4x4 in the file's axes)] from the file's bone table."""
    with open(path, "rb") as handle:
        data = handle.read()
    assert data[:4] == b"IDST"
    count, offset = struct.unpack_from("<ii", data, 140)
    bones = []
    for i in range(count):
        at = offset + 112 * i
        name = data[at:at + 32].split(b"\0", 1)[0].decode("latin-1")
        parent, = struct.unpack_from("<i", data, at + 32)
        x, y, z, roll, pitch, yaw = struct.unpack_from("<6f", data, at + 64)
        c, s = np.cos([roll, pitch, yaw]), np.sin([roll, pitch, yaw])
        rx = np.array([[1, 0, 0], [0, c[0], -s[0]], [0, s[0], c[0]]])
        ry = np.array([[c[1], 0, s[1]], [0, 1, 0], [-s[1], 0, c[1]]])
        rz = np.array([[c[2], -s[2], 0], [s[2], c[2], 0], [0, 0, 1]])
        local = np.eye(4)
        local[:3, :3], local[:3, 3] = rz @ ry @ rx, (x, y, z)
        bones.append((name, parent, local if parent < 0 else bones[parent][2] @ local))
    return bones


@pytest.mark.parametrize("name", sorted(HL1_HIERARCHY))
def test_hl1_bone_hierarchy_differs(loaded, name):
    bones = _hl1_bones(os.path.join(require_models(), name))
    assert any(parent >= 0 for _, parent, _ in bones)
    reference = np.array([world[:3, 3] for _, _, world in bones])
    size = float(np.linalg.norm(np.ptp(reference, axis=0)))
    a, b = _pair(loaded, name)
    errors = {}
    for choice, model in ((A, a), (B, b)):
        skeleton = model.skeleton
        # bones follow <MDL_bones> in file order (unnamed ones get names made by assimp)
        index = [skeleton.names.index(n) if n else 1 + i for i, (n, _, _) in enumerate(bones)]
        parents = [int(skeleton.parents[j]) for j in index]
        if choice == A:
            assert parents == [0] * len(bones)                               # flattened
        else:
            assert parents == [index[p] if p >= 0 else 0 for _, p, _ in bones]   # as in the file
        rest = np.linalg.inv(skeleton.root_base[0]) @ _world(model, -1, [0.0])[0]      # the rest pose
        errors[choice] = float(np.linalg.norm(rest[index, :3, 3] - reference, axis=1).max())
    assert errors[B] <= TOLERANCE * size                                 # 6.0.5 agrees with the file
    assert errors[A] == pytest.approx(HL1_HIERARCHY[name], rel=1e-3)     # 5.2 does not


# --- read by one library only -------------------------------------------------------------------
# 5.2 fails on it ("Cannot parse string ..." in its Collada parser); 6.0.5 reads both
# <animation_clip>s ("bend", "turn") as clips named combinedAnim_0 / combinedAnim_1.  Composed
# straight from the file's XML (matrix keys through the node hierarchy) at its key times, 6.0.5's
# poses agree with the file to 1.8e-7 of the skeleton size (checked outside this test).

@pytest.mark.parametrize("name", ONLY_6)
def test_read_by_6_only(loaded, name):
    assert isinstance(loaded[A][name], ModelError)
    model = loaded[B][name]
    assert not isinstance(model, ModelError), model
    assert [c.name for c in model.clips] == ["combinedAnim_0", "combinedAnim_1"]
    assert [c.duration for c in model.clips] == pytest.approx([0.58333, 0.83333], abs=1e-4)
