"""The command line, run as a user runs it: a subprocess of main.py."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def run(*args, stdin=None):
    return subprocess.run([sys.executable, os.path.join(ROOT, "main.py"), *args],
                          capture_output=True, text=True, timeout=120, input=stdin)


def test_info_on_mocap(models):
    result = run(os.path.join(models, "BVH/01_01.bvh"), "--info")
    assert result.returncode == 0, result.stderr
    out = result.stdout
    assert "joints: 38 (7 end sites)" in out
    assert "\n  Hips\n    LHipJoint\n      LeftUpLeg\n" in out
    assert "[0] Motion: 22.9249 s, 120 ticks/s" in out
    assert "rotation keys: 85312 in 31 tracks" in out
    assert "opposite signs" in out and "LeftForeArm (12)" in out
    assert "7 joints have no channel" in out
    assert result.stderr == ""


def test_info_lists_rotation_flips_per_clip_and_joint(models):
    result = run(os.path.join(models, "BVH/01_01.bvh"), "--info")
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    rule = "keys turning > 15x the joint's nearby median speed and > 2700 deg/s"
    head = lines.index(f"      rotation flips: 14 sign (consecutive keys q, -q), 9 jumps ({rule}) in 10 joints")
    assert lines[head - 1].startswith("      scale keys:")          # under its clip
    listed = [line.split() for line in lines[head + 1:head + 12]]
    # the jumps: the T-pose first frame (0.0083 s) and one toe stepping 24 deg in a frame
    assert [(w[0], w[1], w[2]) for w in listed] == [
        ("Hips", "sign", "2"), ("LeftToeBase", "jump", "1"), ("RightLeg", "jump", "1"),
        ("Neck1", "jump", "1"), ("LeftArm", "jump", "1"), ("LeftForeArm", "sign", "12"),
        ("LeftForeArm", "jump", "1"), ("LeftFingerBase", "jump", "1"), ("RightArm", "jump", "1"),
        ("RightFingerBase", "jump", "1"), ("RThumb", "jump", "1")]
    assert lines[head + 1].strip().startswith("Hips") and "at 9.2916, 16.6666 s" in lines[head + 1]
    assert "at 11.1333 s (largest 23.8 deg)" in lines[head + 2]
    assert "at 0.0083, 0.5500, 6.0250, 6.3250, 10.2500, ... s" in lines[head + 6]   # first 5 times
    assert "(largest 136.2 deg)" in lines[head + 7]
    assert lines[head + 12].startswith("meshes:")
    assert (f"rotation jumps ({rule}): LeftToeBase (1), RightLeg (1), Neck1 (1), LeftArm (1), "
            "LeftForeArm (1), LeftFingerBase (1), RightArm (1), RightFingerBase (1) and 1 more") in result.stdout


def test_info_lists_no_flips_for_a_clean_clip():
    result = run(os.path.join(ROOT, "assets", "models", "animation_with_skeleton.fbx"), "--info")
    assert result.returncode == 0, result.stderr
    assert "rotation keys:" in result.stdout
    assert "flips" not in result.stdout and "opposite signs" not in result.stdout
    assert "jumps" not in result.stdout


def test_info_imports_no_gl_and_no_kernels(models):
    code = ("import sys; sys.argv=['main.py', %r, '--info']; sys.path.insert(0, %r);"
            "from game.app.cli import main; main();"
            "bad=[m for m in sys.modules if m.startswith(('pyglet','numba','OpenGL'))];"
            "print('IMPORTED', bad)") % (os.path.join(models, "FBX/huesitos.fbx"), ROOT)
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert "IMPORTED []" in result.stdout, result.stdout + result.stderr


def test_info_on_static_model_and_nonuniform_warning(models):
    result = run(os.path.join(models, "Collada/human.zae"), "--info")
    assert result.returncode == 0, result.stderr
    assert "joints: 0" in result.stdout and "clips: 0 (no animation: rest pose)" in result.stdout
    assert "meshes: 2" in result.stdout


def test_info_reports_nonuniform_scale(tmp_path):
    bvh = tmp_path / "s.dae"
    # A Collada node with a non-uniform scale above an animated joint.
    bvh.write_text(NONUNIFORM_DAE)
    result = run(str(bvh), "--info")
    assert result.returncode == 0, result.stderr
    assert "non-uniform scale" in result.stdout


def test_export_poses_to_file_and_stdout(models, tmp_path):
    model = os.path.join(models, "BVH/01_01.bvh")
    out = tmp_path / "poses.json"
    result = run(model, "--export-poses", str(out), "--times", "0,0.5,1.25,-3,99")
    assert result.returncode == 0, result.stderr
    data = json.loads(out.read_text())
    assert data["source"] == "01_01.bvh" and data["clip"] == "Motion"
    assert data["times"] == pytest.approx([0, 0.5, 1.25, 0, 22.924910])
    assert len(data["joints"]) == 38 and data["joints"][0] == "Hips" and data["parents"][0] == -1
    positions = np.array(data["world_positions"])
    rotations = np.array(data["world_rotations"])
    assert positions.shape == (5, 38, 3) and rotations.shape == (5, 38, 4)
    assert positions[0] == pytest.approx(positions[3])              # -3 clamps to 0
    assert np.abs(positions[1] - positions[0]).max() > 1.0          # it moves
    # Hips at frame 0 is the first position key of the file.
    assert positions[0, 0] == pytest.approx([9.3722, 17.8693, -17.3198], abs=1e-4)
    stdout = run(model, "--export-poses", "-", "--times", "0.5")
    assert stdout.returncode == 0
    assert np.array(json.loads(stdout.stdout)["world_positions"][0]) == pytest.approx(positions[1])


def test_export_by_clip_name_and_index(models):
    model = os.path.join(models, "X/Testwuson.X")
    by_name = json.loads(run(model, "--export-poses", "-", "--times", "0.3", "--clip", "Wuson_Walk").stdout)
    by_index = json.loads(run(model, "--export-poses", "-", "--times", "0.3", "--clip", "1").stdout)
    assert by_name["clip"] == by_index["clip"] == "Wuson_Walk"
    assert by_name["world_positions"] == by_index["world_positions"]


def test_export_vertices_of_a_static_model(models):
    """No joints, no clip: --vertices still exports the meshes at rest
    (the morph and skinned cases: tests/analysis/test_pose_export_vertices.py)."""
    result = run(os.path.join(models, "Collada/human.zae"), "--export-poses", "-", "--times", "0,1",
                 "--vertices")
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert data["clip"] is None and data["times"] == [0.0, 0.0] and data["joints"] == []
    assert len(data["meshes"]) == 2
    for mesh in data["meshes"]:
        vertices = np.array(mesh["vertices"])
        assert vertices.shape == (2, mesh["vertex_count"], 3) and np.isfinite(vertices).all()
        assert np.array_equal(vertices[0], vertices[1])
        normals = np.linalg.norm(np.array(mesh["normals"]), axis=-1)
        assert np.allclose(normals[normals > 0], 1.0)
        assert np.array(mesh["faces"]).max() < mesh["vertex_count"]


@pytest.mark.parametrize("args, status, message", [
    (["{m}/nothere.bvh", "--info"], 1, "nothere.bvh: no such file"),
    (["{m}", "--info"], 1, "is a directory"),
    (["/etc/hostname", "--info"], 1, "not a model assimp can read"),
    (["{m}/Collada/human.zae", "--export-poses", "-", "--times", "0"], 1, "no joints to export"),
    (["{m}/BVH/01_01.bvh", "--export-poses", "-", "--times", "0", "--clip", "Dance"], 1,
     "has no clip 'Dance' (clips: [0] Motion)"),
    (["{m}/BVH/01_01.bvh", "--export-poses", "-", "--times", "0", "--clip", "7"], 1, "has no clip '7'"),
    (["{m}/BVH/01_01.bvh", "--export-poses", "-", "--times", "0,x"], 2, "--times: '0,x' is not"),
    (["{m}/BVH/01_01.bvh", "--export-poses", "-", "--times", "nan"], 2, "not a finite number"),
    (["{m}/BVH/01_01.bvh", "--export-poses", "-"], 2, "needs --times"),
    (["{m}/BVH/01_01.bvh", "--times", "1"], 2, "only used with --export-poses"),
    (["{m}/BVH/01_01.bvh", "--vertices"], 2, "--vertices is only used with --export-poses"),
    (["{m}/BVH/01_01.bvh", "--bogus"], 2, "unrecognized arguments: --bogus"),
    (["{m}/BVH/01_01.bvh", "--export-poses", "/nonexistent/dir/x.json", "--times", "0"], 1,
     "cannot write the pose file"),
])
def test_errors_are_one_line(models, args, status, message):
    if not os.path.exists("/etc/hostname"):
        pytest.skip("no /etc/hostname on this machine")
    result = run(*[a.replace("{m}", models) for a in args])
    assert result.returncode == status
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], result.stderr
    assert "Traceback" not in result.stderr


def test_unreadable_file(tmp_path, models):
    if os.geteuid() == 0:
        pytest.skip("root reads every file")
    path = tmp_path / "locked.bvh"
    path.write_text("x")
    path.chmod(0)
    result = run(str(path), "--info")
    assert result.returncode == 1 and "permission denied" in result.stderr


NONUNIFORM_DAE = """<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="meter" meter="1"/><up_axis>Y_UP</up_axis></asset>
  <library_animations>
    <animation id="spin">
      <source id="t"><float_array id="t-a" count="2">0 1</float_array>
        <technique_common><accessor source="#t-a" count="2" stride="1"><param name="TIME" type="float"/></accessor></technique_common></source>
      <source id="v"><float_array id="v-a" count="2">0 90</float_array>
        <technique_common><accessor source="#v-a" count="2" stride="1"><param name="ANGLE" type="float"/></accessor></technique_common></source>
      <source id="i"><Name_array id="i-a" count="2">LINEAR LINEAR</Name_array>
        <technique_common><accessor source="#i-a" count="2" stride="1"><param name="INTERPOLATION" type="name"/></accessor></technique_common></source>
      <sampler id="s"><input semantic="INPUT" source="#t"/><input semantic="OUTPUT" source="#v"/><input semantic="INTERPOLATION" source="#i"/></sampler>
      <channel source="#s" target="arm/rz.ANGLE"/>
    </animation>
  </library_animations>
  <library_visual_scenes>
    <visual_scene id="scene">
      <node id="body" name="body">
        <scale>1 2 3</scale>
        <node id="arm" name="arm">
          <translate>1 0 0</translate>
          <rotate sid="rz">0 0 1 0</rotate>
          <scale>1 1 2</scale>
        </node>
      </node>
    </visual_scene>
  </library_visual_scenes>
  <scene><instance_visual_scene url="#scene"/></scene>
</COLLADA>
"""


def test_window_without_a_display_is_one_clear_line():
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    result = subprocess.run([sys.executable, os.path.join(ROOT, "main.py")], capture_output=True,
                            text=True, timeout=60, env=env)
    assert result.returncode == 1
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "cannot open a window: no display" in lines[0] and "--screenshot" in lines[0]


def test_control_bytes_from_a_broken_file_are_escaped():
    from game.core.errors import ModelError
    assert str(ModelError("x.bvh", "unexpected token '\x1e' at\nline 3")) == \
        "x.bvh: unexpected token '\\x1e' at\\x0aline 3"


def test_screenshot_with_an_unknown_joint_is_one_error_line(tmp_path):
    out = tmp_path / "shot.png"
    result = run(os.path.join(os.path.dirname(__file__), "..", "..", "assets", "models", "01_01.bvh"),
                 "--screenshot", str(out), "--select", "NoSuchJoint")
    assert result.returncode == 1 and not out.exists()
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "01_01.bvh" in lines[0] and "NoSuchJoint" in lines[0], result.stderr


def test_crossfade_must_be_a_sane_number():
    result = run(os.path.join(os.path.dirname(__file__), "..", "..", "assets", "models", "01_01.bvh"),
                 "--crossfade", "-1", "--info")
    assert result.returncode == 2 and "--crossfade" in result.stderr
