"""The automatic bone map of retargeting (game/analysis/bone_map.py).

Real files only: assets/models/01_01.bvh (CMU mocap), Boxing_Toes.bvh,
animation_with_skeleton.fbx, the assimp test models' X/BCN_Epileptic.X
(a character with B_* bones and a face), ASE/MotionCaptureROM.ase (a 3ds
Max Biped with German names) and BVH/01_03.bvh, and copies of 01_01.bvh
whose joints are renamed as other rigs name them (Mixamo, Unreal, Rigify,
meaningless "b0", "b1", ...), written as BVH text into tmp_path.
"""
import json
import os

import numpy as np
import pytest

from game.analysis import bone_map
from game.analysis.bone_map import BoneMap, auto_map, classify, load_map, save_map
from game.core.errors import ModelError, OutputError

import builders
from model_files import model_path

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CMU = os.path.join(ROOT, "assets", "models", "01_01.bvh")
BOXING = os.path.join(ROOT, "assets", "models", "Boxing_Toes.bvh")
FBX = os.path.join(ROOT, "assets", "models", "animation_with_skeleton.fbx")
KEPT_FRAMES = 4                 # the renamed copies keep a few frames (the rest pose is what counts)


def load(path):
    from game.io.load import load_model
    return load_model(path)


@pytest.fixture(scope="module")
def cmu():
    return load(CMU)


@pytest.fixture(scope="module")
def bcn():
    return load(model_path("X/BCN_Epileptic.X"))


# --- renamed copies of 01_01.bvh --------------------------------------------------------------------

def _both(table):
    """``table`` (CMU left-side name -> new name with ``{s}`` / ``{side}``) for both sides."""
    out = {}
    for cmu_left, new in table.items():
        cmu_right = cmu_left.replace("Left", "Right").replace("LHip", "RHip").replace("LFing", "RFing") \
            .replace("LThumb", "RThumb")
        out[cmu_left] = new.format(s="l", S="L", side="Left")
        out[cmu_right] = new.format(s="r", S="R", side="Right")
    return out


LIMBS = ("LHipJoint", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "LeftShoulder", "LeftArm",
         "LeftForeArm", "LeftHand", "LeftFingerBase", "LFingers", "LThumb")

MIXAMO = {"Hips": "mixamorig:Hips", "LowerBack": "mixamorig:Spine", "Spine": "mixamorig:Spine1",
          "Spine1": "mixamorig:Spine2", "Neck": "mixamorig:Neck", "Neck1": "mixamorig:Neck1",
          "Head": "mixamorig:Head",
          **_both(dict(zip(LIMBS, ("mixamorig:{side}HipJoint", "mixamorig:{side}UpLeg", "mixamorig:{side}Leg",
                                   "mixamorig:{side}Foot", "mixamorig:{side}ToeBase",
                                   "mixamorig:{side}Shoulder", "mixamorig:{side}Arm",
                                   "mixamorig:{side}ForeArm", "mixamorig:{side}Hand",
                                   "mixamorig:{side}HandMiddle1", "mixamorig:{side}HandMiddle2",
                                   "mixamorig:{side}HandThumb1"))))}
"""01_01's joints as Mixamo names them: its LowerBack, Spine, Spine1 are
Mixamo's Spine, Spine1, Spine2 (the arms hang from Spine1 / Spine2)."""

UNREAL = {"Hips": "pelvis", "LowerBack": "spine_01", "Spine": "spine_02", "Spine1": "spine_03",
          "Neck": "neck_01", "Neck1": "neck_02", "Head": "head",
          **_both(dict(zip(LIMBS, ("pelvis_{s}", "thigh_{s}", "calf_{s}", "foot_{s}", "ball_{s}",
                                   "clavicle_{s}", "upperarm_{s}", "lowerarm_{s}", "hand_{s}",
                                   "middle_metacarpal_{s}", "middle_01_{s}", "thumb_01_{s}"))))}

RIGIFY = {"Hips": "DEF-spine", "LowerBack": "DEF-spine.001", "Spine": "DEF-spine.002",
          "Spine1": "DEF-spine.003", "Neck": "DEF-spine.004", "Neck1": "DEF-spine.005",
          "Head": "DEF-spine.006",
          **_both(dict(zip(LIMBS, ("DEF-pelvis.{S}", "DEF-thigh.{S}", "DEF-shin.{S}", "DEF-foot.{S}",
                                   "DEF-toe.{S}", "DEF-shoulder.{S}", "DEF-upper_arm.{S}",
                                   "DEF-forearm.{S}", "DEF-hand.{S}", "DEF-palm.02.{S}",
                                   "DEF-f_middle.01.{S}", "DEF-thumb.01.{S}"))))}


def bvh_copy(tmp_path, name, rename, offset=None):
    """A copy of 01_01.bvh (its first frames) with joints renamed by
    ``rename(old) -> new`` and every OFFSET replaced by ``offset(xyz)``."""
    head, _, frames = builders.read_bvh(CMU)
    out = []
    for line in head:
        words = line.split()
        if words[:1] in (["ROOT"], ["JOINT"]):
            line = line.replace(words[1], rename(words[1]))
        elif words[:1] == ["OFFSET"] and offset is not None:
            x, y, z = offset(np.array([float(w) for w in words[1:4]]))
            line = line[:len(line) - len(line.lstrip())] + f"OFFSET {x:.6f} {y:.6f} {z:.6f}"
        elif words[:1] == ["Frames:"]:
            line = f"Frames: {KEPT_FRAMES}"
        out.append(line)
    return load(builders.write_bvh(tmp_path / name, out, frames[:KEPT_FRAMES]))


def renamed_name(table, name):
    """The copy's name of 01_01's joint ``name`` (end sites follow their joints)."""
    if name.startswith("EndSite_"):
        return "EndSite_" + table[name[len("EndSite_"):]]
    return table[name]


def meaningless(cmu_model):
    """01_01's joint name -> "b<k>", k its place among the named joints."""
    names = [n for n in cmu_model.skeleton.names if not n.startswith("EndSite_")]
    return {n: f"b{k}" for k, n in enumerate(names)}


# --- helpers -------------------------------------------------------------------------------------

def check_one_to_one(result: BoneMap, target, source):
    """Every pair names visible joints, no source twice, the lists add up."""
    visible_t = [target.skeleton.names[j] for j in target.skeleton.visible_indices()]
    visible_s = [source.skeleton.names[j] for j in source.skeleton.visible_indices()]
    assert len(set(result.pairs.values())) == len(result.pairs)
    assert set(result.pairs) <= set(visible_t) and set(result.pairs.values()) <= set(visible_s)
    assert list(result.pairs) == [n for n in visible_t if n in result.pairs]      # target order
    assert result.unmapped_target == [n for n in visible_t if n not in result.pairs]
    assert result.unmapped_source == [n for n in visible_s if n not in result.pairs.values()]
    assert set(result.how) == set(result.pairs)
    assert set(result.how.values()) <= {"name", "synonym", "topology", "file"}


def rest_positions(model):
    from game.anim import posing
    return posing.pose_at(model, len(model.clips), [0.0]).world[0, :, :3, 3]


def check_sides(result, target, source, left_t=(1, 0, 0), left_s=(1, 0, 0)):
    """Each pair's joints lie on the same side (the models' left axes given)
    when both are clearly off the middle (> 5 % of the model's largest extent)."""
    pt, ps = rest_positions(target), rest_positions(source)
    index_t = {n: j for j, n in enumerate(target.skeleton.names)}
    index_s = {n: j for j, n in enumerate(source.skeleton.names)}
    span_t, span_s = np.ptp(pt, axis=0).max(), np.ptp(ps, axis=0).max()
    checked = 0
    for t, s in result.pairs.items():
        xt = float(np.dot(pt[index_t[t]] - pt[0], left_t)) / span_t
        xs = float(np.dot(ps[index_s[s]] - ps[0], left_s)) / span_s
        if abs(xt) > 0.05 and abs(xs) > 0.05:
            assert np.sign(xt) == np.sign(xs), (t, s, xt, xs)
            checked += 1
    assert checked >= 8


# --- 01_01.bvh onto BCN_Epileptic.X ----------------------------------------------------------------

BCN_FROM_CMU = {
    "B_Root_Pelvis_L": "Hips",                  # the joint both legs and the spine hang from
    "B_Hip_Left": "LeftUpLeg", "B_Knee_Left": "LeftLeg", "B_Ankle_Left": "LeftFoot",
    "B_Toe_Left": "LeftToeBase",
    "B_Hip_Right": "RightUpLeg", "B_Knee_Right": "RightLeg", "B_Ankle_Right": "RightFoot",
    "B_Toe_Right": "RightToeBase",
    "B_Root_Pelvis_T": "LowerBack", "B_Spine3": "Spine",     # the spine by relative length
    "B_Spine4": "Spine1",                       # the arms hang from it
    "B_Root_Neck_T": "Neck", "B_Root_Neck_H": "Neck1",
    "B_Neck": "Head",                           # BCN's face hangs from B_Neck
    "B_Clavicle_Left": "LeftShoulder", "B_UpperArm_Left": "LeftArm", "B_ForeArm_Left": "LeftForeArm",
    "B_Hand_Left": "LeftHand", "B_Thumb1_Left": "LThumb",
    "B_Finger1_Left": "LeftFingerBase", "B_Finger2_Left": "LFingers",
    "B_Clavicle_Right": "RightShoulder", "B_UpperArm_Right": "RightArm",
    "B_ForeArm_Right": "RightForeArm", "B_Hand_Right": "RightHand", "B_Thumb1_Right": "RThumb",
    "B_Finger1_Right": "RightFingerBase", "B_Finger2_Right": "RFingers",
}


def test_cmu_onto_bcn_maps_every_shared_bone(cmu, bcn):
    result = auto_map(bcn, cmu)
    check_one_to_one(result, bcn, cmu)
    assert result.pairs == BCN_FROM_CMU
    # CMU's extra hip joints have no counterpart (BCN's legs hang from one B_LowerPelvis),
    # nor do its end sites; BCN's face, ponytail, third finger bones and mesh nodes stay too
    assert result.unmapped_source == ["LHipJoint", "EndSite_LeftToeBase", "RHipJoint", "EndSite_RightToeBase",
                                      "EndSite_Head", "EndSite_LFingers", "EndSite_LThumb",
                                      "EndSite_RFingers", "EndSite_RThumb"]
    for name in ("Torso", "Head", "Legs", "B_LowerPelvis", "B_Jaw", "B_PTail1", "B_Finger3_Left"):
        assert name in result.unmapped_target
    assert result.how["B_Hip_Left"] == "synonym" and result.how["B_Neck"] == "topology"
    check_sides(result, bcn, cmu)


def test_bcn_onto_cmu_is_the_same_map_turned_round(cmu, bcn):
    result = auto_map(cmu, bcn)
    check_one_to_one(result, cmu, bcn)
    assert result.pairs == {s: t for t, s in BCN_FROM_CMU.items()}


def test_classify_names_the_bones_of_both_rigs(cmu, bcn):
    labels = classify(bcn)
    assert labels["B_Root_Pelvis_L"] == "hips" and labels["B_Spine4"] == "chest"
    assert [n for n, b in labels.items() if b == "spine"] == ["B_Root_Pelvis_T", "B_Spine1", "B_Spine2",
                                                              "B_Spine3"]
    assert labels["B_Neck"] == "head" and "Head" not in labels          # the mesh node is not the head
    assert labels["B_Knee_Right"] == "r_shin" and labels["B_Thumb2_Left"] == "l_thumb2"
    labels = classify(cmu)
    assert [labels[n] for n in ("LHipJoint", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase")
            if n in labels] == ["l_thigh", "l_shin", "l_foot", "l_toe"]
    assert "LHipJoint" not in labels
    assert labels["Spine1"] == "chest" and labels["Neck1"] == "neck" and labels["LThumb"] == "l_thumb1"
    assert set(labels.values()) <= set(bone_map.CANONICAL)


# --- renamed copies: every joint ---------------------------------------------------------------------

@pytest.mark.parametrize("rig, table", [("mixamo", MIXAMO), ("unreal", UNREAL), ("rigify", RIGIFY)])
def test_renamed_copies_map_every_joint(tmp_path, cmu, rig, table):
    copy = bvh_copy(tmp_path, f"{rig}.bvh", table.__getitem__)
    expected = {n: renamed_name(table, n) for n in cmu.skeleton.names}
    for target, source, pairs in ((cmu, copy, expected), (copy, cmu, {v: k for k, v in expected.items()})):
        result = auto_map(target, source)
        check_one_to_one(result, target, source)
        assert result.pairs == pairs
        assert result.unmapped_target == [] and result.unmapped_source == []


def test_mixamo_names_shift_the_spine(tmp_path, cmu):
    """CMU's Spine is not Mixamo's Spine: the spine goes by structure, not by name."""
    copy = bvh_copy(tmp_path, "mixamo.bvh", MIXAMO.__getitem__)
    result = auto_map(cmu, copy)
    assert result.pairs["LowerBack"] == "mixamorig:Spine" and result.pairs["Spine"] == "mixamorig:Spine1"
    assert result.how["Spine1"] == "topology" and result.how["LeftArm"] == "name"
    assert result.how["LThumb"] == "synonym"


def test_meaningless_names_map_by_topology(tmp_path, cmu):
    table = meaningless(cmu)
    copy = bvh_copy(tmp_path, "b.bvh", table.__getitem__)
    result = auto_map(cmu, copy)
    check_one_to_one(result, cmu, copy)
    expected = {n: renamed_name(table, n) for n in cmu.skeleton.names}
    assert result.pairs == expected                       # even the fingers: they point apart
    assert set(result.how.values()) == {"topology"}
    check_sides(result, cmu, copy)
    labels = classify(copy)
    assert labels[table["LeftUpLeg"]] == "l_thigh" and labels[table["RightHand"]] == "r_hand"
    assert labels[table["Head"]] == "head" and labels[table["Spine1"]] == "chest"


def test_sides_follow_the_facing_when_names_say_nothing(tmp_path, cmu):
    """A meaningless copy turned to face -Z (x and z of every offset negated):
    its left leg is at -x, and still maps to LeftUpLeg."""
    table = meaningless(cmu)
    turned = bvh_copy(tmp_path, "turned.bvh", table.__getitem__, offset=lambda o: o * (-1, 1, -1))
    result = auto_map(cmu, turned)
    check_one_to_one(result, cmu, turned)
    for name in ("LeftUpLeg", "LeftFoot", "LeftToeBase", "LeftShoulder", "LeftHand", "RightArm", "RightLeg",
                 "Hips", "LowerBack", "Spine", "Spine1", "Neck", "Head"):
        assert result.pairs[name] == table[name], name
    check_sides(result, cmu, turned, left_s=(-1, 0, 0))


# --- other rigs -------------------------------------------------------------------------------------

def test_boxing_shoulder_is_the_upper_arm(cmu):
    """Boxing_Toes.bvh's LeftShoulder sits below a LeftCollar: it is the upper arm there."""
    boxing = load(BOXING)
    result = auto_map(boxing, cmu)
    check_one_to_one(result, boxing, cmu)
    expected = {"Hips": "Hips", "Chest": "Spine1", "Head": "Head", "LeftCollar": "LeftShoulder",
                "LeftShoulder": "LeftArm", "LeftElbow": "LeftForeArm", "LeftWrist": "LeftHand",
                "RightCollar": "RightShoulder", "RightShoulder": "RightArm", "RightElbow": "RightForeArm",
                "RightWrist": "RightHand", "LeftHip": "LeftUpLeg", "LeftKnee": "LeftLeg",
                "LeftAnkle": "LeftFoot", "LeftToes": "LeftToeBase", "RightHip": "RightUpLeg",
                "RightKnee": "RightLeg", "RightAnkle": "RightFoot", "RightToes": "RightToeBase"}
    assert expected.items() <= result.pairs.items()
    check_sides(result, boxing, cmu)


def test_german_biped_maps_its_limbs_and_head(cmu):
    biped = load(model_path("ASE/MotionCaptureROM.ase"))
    result = auto_map(biped, cmu)
    check_one_to_one(result, biped, cmu)
    expected = {"Bip01 Wirbels_ule": "Hips", "Bip01 Hals": "Spine1", "Bip01 Kopf": "Head",
                "Bip01 L Schl_sselbein": "LeftShoulder", "Bip01 L Oberarm": "LeftArm",
                "Bip01 L Unterarm": "LeftForeArm", "Bip01 L Hand": "LeftHand",
                "Bip01 R Oberschenkel": "RightUpLeg", "Bip01 R Unterschenkel": "RightLeg",
                "Bip01 R Fu_": "RightFoot", "Bip01 R Zeh0": "RightToeBase"}
    assert expected.items() <= result.pairs.items()
    assert result.how["Bip01 Kopf"] == "synonym"
    check_sides(result, biped, cmu)


def test_same_skeleton_in_another_file_maps_by_name(cmu):
    other = load(model_path("BVH/01_03.bvh"))
    result = auto_map(cmu, other)
    assert result.pairs == {n: n for n in cmu.skeleton.names}
    assert set(result.how.values()) == {"name"}


@pytest.mark.parametrize("path", [CMU, BOXING, FBX, "X/BCN_Epileptic.X", "ASE/MotionCaptureROM.ase"])
def test_a_model_onto_itself_is_the_identity(path):
    model = load(path if os.path.isabs(path) else model_path(path))
    result = auto_map(model, model)
    names = [model.skeleton.names[j] for j in model.skeleton.visible_indices()]
    assert result.pairs == {n: n for n in names}
    assert set(result.how.values()) == {"name"}
    assert result.unmapped_target == result.unmapped_source == []


def test_no_humanoid_maps_nothing_it_cannot_tell(cmu):
    """animation_with_skeleton.fbx (two chains of "Bone.NNN") has no body: nothing matches CMU's."""
    fbx = load(FBX)
    result = auto_map(fbx, cmu)
    check_one_to_one(result, fbx, cmu)
    assert result.pairs == {}
    assert classify(fbx) == {}


# --- names ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("name, side, key", [
    ("LeftUpLeg", "l", "upleg"), ("RHipJoint", "r", "hipjoint"), ("LThumb", "l", "thumb"),
    ("mixamorig:RightHandIndex1", "r", "handindex1"), ("thigh_l", "l", "thigh"),
    ("DEF-upper_arm.L", "l", "upperarm"),
    ("Bip01 R Thigh", "r", "thigh"), ("B_Hip_Left", "l", "hip"), ("LowerBack", None, "lowerback"),
    ("Hips", None, "hips"), ("B_Neck", None, "neck"), ("DEF-f_middle.01.R", "r", "fmiddle01"),
])
def test_name_side(name, side, key):
    assert bone_map.name_side(name) == (side, key)


def test_end_names():
    for name in ("EndSite_LeftToeBase", "HeadTop_End", "Bone.006_end", "Bip01 L Zeh0Nub"):
        assert bone_map.is_end_name(name), name
    for name in ("LeftHand", "Legend", "B_Spine4", "Bip01 L Finger0"):
        assert not bone_map.is_end_name(name), name


# --- the table and the JSON file ------------------------------------------------------------------------

def test_table_lists_pairs_then_unmapped(cmu, bcn):
    lines = auto_map(bcn, cmu).table()
    assert lines[0] == "bone map BCN_Epileptic.X <- 01_01.bvh: 29 joints mapped"
    assert lines[1].split() == ["target", "source", "how"]
    assert lines[2].split() == ["B_Root_Pelvis_L", "Hips", "topology"]
    assert lines[-2].startswith("unmapped in the target (28): Torso, B_LowerPelvis, ")
    assert lines[-1].startswith("unmapped in the source (9): LHipJoint, EndSite_LeftToeBase, ")
    assert len(lines) == 2 + 29 + 2


def test_save_and_load_round_trip(tmp_path, cmu, bcn):
    found = auto_map(bcn, cmu)
    path = str(tmp_path / "map.json")
    save_map(found, path)
    with open(path, encoding="utf-8") as handle:
        text = handle.read()
    data = json.loads(text)
    assert [k for k in data if not k.startswith("//")] == list(found.pairs)   # the target's order
    assert data["B_Hip_Left"] == "LeftUpLeg" and "\n  " in text               # indented
    assert data["// unmapped source"].startswith("LHipJoint, ")
    loaded = load_map(path, bcn, cmu)
    assert loaded.pairs == found.pairs and list(loaded.pairs) == list(found.pairs)
    assert set(loaded.how.values()) == {"file"}
    assert loaded.unmapped_target == found.unmapped_target
    assert loaded.unmapped_source == found.unmapped_source


def test_a_hand_written_map_in_any_order(tmp_path, cmu, bcn):
    path = tmp_path / "hand.json"
    path.write_text('{"B_Hand_Left": "LeftHand", "// note": "mine", "B_Root_Pelvis_L": "Hips"}')
    loaded = load_map(str(path), bcn, cmu)
    assert list(loaded.pairs.items()) == [("B_Root_Pelvis_L", "Hips"), ("B_Hand_Left", "LeftHand")]
    assert "LeftHand" not in loaded.unmapped_source and "Hips" not in loaded.unmapped_source


def _problem(tmp_path, text, target, source) -> str:
    path = tmp_path / "bad.json"
    path.write_bytes(text.encode("utf-8") if isinstance(text, str) else text)
    with pytest.raises(ModelError) as caught:
        load_map(str(path), target, source)
    message = str(caught.value)
    assert "\n" not in message and caught.value.source == str(path)
    return caught.value.problem


def test_bad_entries_are_all_named_in_one_line(tmp_path, cmu, bcn):
    problem = _problem(tmp_path, json.dumps({
        "B_Hand_Leftt": "LeftHand", "B_Hip_Left": "Foo", "B_Knee_Left": 3,
        "B_Toe_Left": "LeftToeBase", "B_Toe_Right": "LeftToeBase"}), bcn, cmu)
    assert problem == ("bone map: 'B_Hand_Leftt' is not a joint of BCN_Epileptic.X "
                       "(did you mean 'B_Hand_Left'?); "
                       "'Foo' is not a joint of 01_01.bvh; "
                       "'B_Knee_Left' maps to a number, not to a joint name; "
                       "'LeftToeBase' is the source of 'B_Toe_Left' and 'B_Toe_Right'")


def test_misspelt_source_gets_a_suggestion(tmp_path, cmu, bcn):
    problem = _problem(tmp_path, '{"B_Hand_Left": "LeftHandd", "B_Neck": "head"}', bcn, cmu)
    assert problem == ("bone map: 'LeftHandd' is not a joint of 01_01.bvh (did you mean 'LeftHand'?); "
                       "'head' is not a joint of 01_01.bvh (did you mean 'Head'?)")


def test_a_target_given_twice(tmp_path, cmu, bcn):
    problem = _problem(tmp_path, '{"B_Neck": "Head", "B_Neck": "Neck"}', bcn, cmu)
    assert problem == "bone map: 'B_Neck' is given twice"


@pytest.mark.parametrize("text, start", [
    ('{"B_Neck": "Head",}', "bone map: not JSON (Expecting property name enclosed in double quotes "
                            "at line 1"),
    ('["B_Neck", "Head"]', 'bone map: expected one JSON object {"target joint": "source joint", ...}, '
                           "not a list"),
    ("", "bone map: not JSON (Expecting value at line 1 column 1)"),
    (b'{"B_Neck": "\xff"}', "bone map: not UTF-8 text"),
])
def test_unreadable_json(tmp_path, cmu, bcn, text, start):
    assert _problem(tmp_path, text, bcn, cmu).startswith(start)


def test_missing_file(tmp_path, cmu, bcn):
    with pytest.raises(ModelError, match=r"bone map: cannot read it \(No such file"):
        load_map(str(tmp_path / "none.json"), bcn, cmu)


def test_save_into_a_missing_folder(tmp_path, cmu, bcn):
    with pytest.raises(OutputError, match="cannot write the bone map"):
        save_map(auto_map(bcn, cmu), str(tmp_path / "no" / "map.json"))
