"""Retargeting from the command line and in the viewer (game/app/retargeting.py):
the retargeted clip joins the character's clips and is the one played,
printed, exported and posed; the bone map can be saved and given back;
bad motions and bad maps are one line; the window's keys and drops.

The quality of the retarget itself is tests/anim/test_retarget.py's; the
bone map's tests/analysis/test_bone_map.py's.
"""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from game.app.retargeting import Request, retarget
from game.app.viewer import STEP, Viewer
from game.io.load import load_model

import gltf_tools
from model_files import model_path

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CMU = os.path.join(ROOT, "assets", "models", "01_01.bvh")
FBX = os.path.join(ROOT, "assets", "models", "animation_with_skeleton.fbx")


@pytest.fixture(scope="module")
def bcn():
    return model_path("X/BCN_Epileptic.X")


def run_main(*args):
    return subprocess.run([sys.executable, os.path.join(ROOT, "main.py"), *args], capture_output=True,
                          text=True, timeout=600)


def test_the_walk_joins_the_character_s_clips(bcn):
    character = load_model(bcn)
    character.source = bcn
    done = retarget(character, CMU)
    assert len(done.model.clips) == len(character.clips) + 1 and done.clip == len(character.clips)
    clip = done.model.clips[done.clip]
    motion = load_model(CMU)
    assert clip.duration == pytest.approx(motion.clips[0].duration)        # timing exact
    assert "01_01" in clip.name
    names = done.model.skeleton.names
    assert {"B_Hip_Left", "B_ForeArm_Right", "B_Neck", "B_Root_Pelvis_L"} <= set(done.bone_map.pairs)
    assert all(t in names for t in done.bone_map.pairs)
    assert done.lines()[0].startswith(f"retargeted: clip [{done.clip}] ")


def test_info_export_and_poses_use_the_retargeted_clip(bcn, tmp_path):
    info = run_main(bcn, "--retarget", CMU, "--info")
    assert info.returncode == 0, info.stderr
    assert "retargeted: clip [" in info.stdout and "bone map:" in info.stdout
    out = tmp_path / "walk.glb"
    export = run_main(bcn, "--retarget", CMU, "--export", str(out))
    assert export.returncode == 0, export.stderr
    assert gltf_tools.validate(str(out))["errors"] == 0
    back = load_model(str(out))
    assert any("01_01" in c.name for c in back.clips)
    poses = run_main(bcn, "--retarget", CMU, "--export-poses", "-", "--times", "0,1.5")
    assert poses.returncode == 0, poses.stderr
    data = json.loads(poses.stdout)
    assert "01_01" in data["clip"] and data["duration"] == pytest.approx(22.925, abs=0.01)
    moved = np.array(data["world_positions"])
    assert np.abs(moved[1] - moved[0]).max() > 0.2             # it walks (BCN is ~1.8 units tall)


def test_the_bone_map_can_be_saved_edited_and_given_back(bcn, tmp_path):
    saved = tmp_path / "map.json"
    result = run_main(bcn, "--retarget", CMU, "--save-bone-map", str(saved))
    assert result.returncode == 0, result.stderr
    mapping = json.loads(saved.read_text())
    assert isinstance(mapping, dict) and len(mapping) >= 15
    again = run_main(bcn, "--retarget", CMU, "--bone-map", str(saved), "--info")
    assert again.returncode == 0, again.stderr and "retargeted" in again.stdout
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"B_Hip_Leftt": "LeftUpLeg", "B_Neck": "Hed"}))
    broken = run_main(bcn, "--retarget", CMU, "--bone-map", str(bad), "--info")
    lines = broken.stderr.strip().splitlines()
    assert broken.returncode == 1 and len(lines) == 1
    assert "B_Hip_Leftt" in lines[0] and "Hed" in lines[0]


@pytest.mark.parametrize("motion, message", [
    ("{box}", "has no animation to retarget"),
    ("{t}/nothere.bvh", "no such file"),
])
def test_bad_motions_are_one_line(bcn, tmp_path, motion, message):
    box = model_path("glTF2/BoxTextured-glTF/BoxTextured.gltf")
    motion = motion.replace("{box}", box).replace("{t}", str(tmp_path))
    result = run_main(bcn, "--retarget", motion, "--info")
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 1 and len(lines) == 1 and message in lines[0], result.stderr


def test_retarget_options_need_retarget():
    result = run_main(CMU, "--bone-map", "x.json")
    assert result.returncode == 2 and "--bone-map is only used with --retarget" in result.stderr


def test_the_viewer_plays_the_retargeted_clip_and_keeps_it_on_f5(bcn):
    reports = []
    view = Viewer(bcn, synchronous=True, retarget=Request(CMU))
    try:
        view.on_report = reports.append
        playback = view.playback()
        assert playback.clip == len(view.model.clips) - 1 and "01_01" in view.model.clips[playback.clip].name
        assert view.error is None
        view.reload()
        view._future.result()
        view.tick(STEP)
        assert "01_01" in view.model.clips[view.playback().clip].name
        assert reports and reports[0].startswith("retargeted: clip [")
    finally:
        view.close()


def test_the_source_shows_beside_on_the_compare_key(bcn):
    view = Viewer(bcn, synchronous=True, retarget=Request(CMU))
    try:
        view.input.press("CTRL+B")
        view.tick(STEP)
        view.compare._future.result()
        view.tick(STEP)
        comparing = view.ui.comparing
        assert comparing is not None and comparing.mode == "beside"
        assert comparing.comparison.matching.count >= 15                    # matched by the bone map
    finally:
        view.close()


def test_a_motion_dropped_with_ctrl_is_retargeted(bcn):
    view = Viewer(bcn, synchronous=True)
    try:
        clips = len(view.model.clips)
        view.input.retarget_dropped.append(CMU)
        view.tick(STEP)
        assert view.status.startswith("loading BCN_Epileptic.X and retargeting 01_01.bvh onto it")
        view._future.result()
        view.tick(STEP)
        assert len(view.model.clips) == clips + 1 and view.playback().clip == clips
    finally:
        view.close()


def test_a_failed_retarget_shows_the_character_and_one_error(bcn):
    box = model_path("glTF2/BoxTextured-glTF/BoxTextured.gltf")
    view = Viewer(bcn, synchronous=True, retarget=Request(box))
    try:
        assert view.playback() is not None and "has no animation to retarget" in str(view.error)
        assert view.status.startswith("error: ") and view.status.endswith("(not retargeted)")
    finally:
        view.close()


def test_the_source_beside_is_shown_and_measured_at_the_character_s_size(bcn):
    """--retarget M --compare M: B is the motion, matched by the bone map and
    scaled to the character's rest size (BCN is ~1.8 units, CMU ~16)."""
    from game.ui.comparison import rest_size
    view = Viewer(bcn, synchronous=True, retarget=Request(CMU), compare=CMU, beside=True, align="root")
    try:
        comparing = view.ui.comparing
        assert comparing is not None and comparing.pairs and comparing.mode == "beside"
        assert comparing.scale == pytest.approx(rest_size(view.model) / rest_size(comparing.model_b))
        placement = comparing.slot_b.group.placement[0]
        assert np.allclose(np.diag(placement)[:3], comparing.scale)
        assert comparing.report.max_error < 0.2 * comparing.size       # same motion, other proportions
    finally:
        view.close()


def test_unmapped_joints_are_marked_while_the_retargeted_clip_plays(bcn):
    view = Viewer(bcn, synchronous=True, retarget=Request(CMU))
    try:
        names = view.model.skeleton.names
        joints = np.array([names.index("B_LowerPelvis"), names.index("B_Hip_Left")])
        assert view.ui.unmapped_mask(joints).tolist() == [True, False]
        view.playback().clip = 0                       # the character's own clip: no marks
        assert view.ui.unmapped_mask(joints) is None
    finally:
        view.close()


def test_after_a_retarget_other_files_are_themselves(bcn):
    """A B dropped with Shift is matched by name, not by the retarget's bone
    map; a file dropped plainly opens without the retarget; the retarget key
    repeats the request with its clip and bone map."""
    reduced = os.path.join(ROOT, "assets", "models", "01_01_every6.bvh")
    view = Viewer(CMU, synchronous=True, retarget=Request(CMU, 0, None))
    try:
        view.input.compare_dropped.append(reduced)
        view.tick(STEP)
        view.compare._future.result()
        view.tick(STEP)
        assert view.ui.comparing.pairs is None and view.ui.comparing.comparison.matching.count == 38
        before = view.retarget
        view.retarget_motion(None)
        assert view.retarget is before
        view._future.result()
        view.tick(STEP)
        view.input.dropped.append(FBX)
        view.tick(STEP)
        view._future.result()
        view.tick(STEP)
        assert view.retarget is None and [c.name for c in view.model.clips] == ["Armature|ArmatureAction"]
    finally:
        view.close()


def test_duplicate_names_retarget_the_joint_the_map_names(tmp_path):
    """A character with two joints named LeftArm: the bone map means the first
    visible one, and the retarget moves that one."""
    import dataclasses

    from game.app.retargeting import first_visible
    character = load_model(CMU)
    names = list(character.skeleton.names)
    names[names.index("RightArm")] = "LeftArm"
    character = dataclasses.replace(character, skeleton=dataclasses.replace(character.skeleton, names=names),
                                    clips=[])
    character.source = "renamed.bvh"
    assert first_visible(character.skeleton)["LeftArm"] == names.index("LeftArm")
    done = retarget(character, CMU)
    joint = names.index("LeftArm")
    rotation = done.model.clips[done.clip].rotation
    assert joint in rotation.joints.tolist()
