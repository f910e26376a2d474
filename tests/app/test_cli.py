"""The command line, run as a user runs it: a subprocess of main.py."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

import builders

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


# --- --compare (issue 14): A/B comparison report -----------------------------------------------

ASSET_BVH = os.path.join(ROOT, "assets", "models", "01_01.bvh")
FRAME_SECONDS = 0.0083333          # 01_01.bvh's Frame Time


def edited_bvh(path, edit):
    """A copy of 01_01.bvh with ``edit(columns, frames)`` applied to its motion."""
    return builders.edited_bvh(ASSET_BVH, path, edit)


def turned_toe(tmp_path, frame=500, degrees=30.0):
    def edit(columns, frames):
        frames[frame, columns["LeftToeBase"]["Xrotation"]] += degrees
    return edited_bvh(tmp_path / "toe.bvh", edit)


def compare_json(*args):
    result = run(*args)
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""
    return json.loads(result.stdout)


def test_compare_json_finds_the_changed_key(tmp_path):
    """LeftToeBase's Xrotation (innermost of Z Y X) +30 deg at frame 500:
    its end site (offset (0, 0, 1.18966)) moves 2 sin(15 deg) 1.18966 then, nothing else moves."""
    data = compare_json(ASSET_BVH, "--compare", turned_toe(tmp_path), "--json")
    assert (data["a"], data["b"], data["clip_a"], data["clip_b"]) == ("01_01.bvh", "toe.bvh", "Motion", "Motion")
    assert data["align"] == "none" and data["align_root"] is None
    assert len(data["times"]) == 2752 and data["times"][1] == pytest.approx(FRAME_SECONDS)   # every frame
    assert len(data["matched"]) == 38 and data["matched"][0] == ["Hips", "Hips"]
    assert data["unmatched_a"] == [] and data["unmatched_b"] == []
    assert data["max_error"] == pytest.approx(2 * np.sin(np.radians(15)) * 1.18966, abs=1e-4)
    assert data["max_joint"] == "EndSite_LeftToeBase"
    assert data["max_time"] == pytest.approx(500 * FRAME_SECONDS)
    assert data["median_error"] == 0.0 and data["median_error_relative"] == 0.0
    assert 50 < data["skeleton_size"] < 100
    assert data["max_error_relative"] == pytest.approx(data["max_error"] / data["skeleton_size"])
    strip = np.array(data["per_time_max"])
    assert len(strip) == 2752 and np.flatnonzero(strip > 1e-9).tolist() == [500]
    assert len(data["per_joint_max"]) == 38
    assert [j for j, e in data["per_joint_max"].items() if e > 1e-9] == ["EndSite_LeftToeBase"]


def test_compare_json_times_fps_align_and_clips(tmp_path):
    def shift(columns, frames):
        frames[:, [columns["Hips"][c] for c in ("Xposition", "Yposition", "Zposition")]] += [10.0, -5.0, 3.0]

    shifted = edited_bvh(tmp_path / "shifted.bvh", shift)
    by_fps = compare_json(ASSET_BVH, "--compare", shifted, "--json", "--fps", "10")
    assert len(by_fps["times"]) == 230 and by_fps["times"][-1] == pytest.approx(22.9)
    assert by_fps["max_error"] == pytest.approx(np.sqrt(134.0), abs=1e-4)
    assert by_fps["median_error"] == pytest.approx(np.sqrt(134.0), abs=1e-4)
    rooted = compare_json(ASSET_BVH, "--compare", shifted, "--json", "--times", "0,1,-2,99",
                          "--align", "root", "--clip", "0", "--clip-b", "Motion")
    assert rooted["times"] == pytest.approx([0.0, 1.0, 0.0, 22.924909])        # clamped
    assert rooted["align"] == "root" and rooted["align_root"] == ["Hips", "Hips"]
    assert rooted["max_error"] < 1e-5
    rigid = compare_json(ASSET_BVH, "--compare", shifted, "--json", "--times", "3", "--align", "rigid")
    assert rigid["max_error"] < 1e-5


def test_compare_json_matches_mixamo_names(tmp_path):
    with open(ASSET_BVH) as handle:
        text = handle.read()
    renamed = tmp_path / "mixamo.bvh"
    renamed.write_text(text.replace("JOINT ", "JOINT mixamorig:").replace("ROOT ", "ROOT mixamorig:"))
    data = compare_json(ASSET_BVH, "--compare", str(renamed), "--json", "--times", "0,2")
    assert len(data["matched"]) == 38 and data["unmatched_a"] == data["unmatched_b"] == []
    assert ["LeftHand", "mixamorig:LeftHand"] in data["matched"]
    assert data["max_error"] == 0.0


@pytest.mark.parametrize("args, status, message", [
    (["--compare", "{t}/nothere.bvh", "--json"], 1, "nothere.bvh: no such file"),
    (["--compare", "/etc/hostname", "--json"], 1, "/etc/hostname: not a model assimp can read"),
    (["--compare", "{fbx}", "--json"], 1, "01_01.bvh: no joint matches a joint of {fbx}"),
    (["--compare", "{a}", "--json", "--fps", "0"], 2, "--fps must be a positive number"),
    (["--compare", "{a}", "--json", "--fps", "-2"], 2, "--fps must be a positive number"),
    (["--compare", "{a}", "--json", "--fps", "nan"], 2, "--fps must be a positive number"),
    (["--compare", "{a}", "--json", "--fps", "1e6"], 2, "at most 100000"),
    (["--compare", "{a}", "--json", "--fps", "2", "--times", "1"], 2, "give --times or --fps, not both"),
    (["--compare", "{a}", "--json", "--times", "0,x"], 2, "--times: '0,x' is not"),
    (["--compare", "{a}", "--json", "--align", "sideways"], 2, "argument --align: invalid choice"),
    (["--compare", "{a}", "--json", "--clip-b", "Dance"], 1, "{a}: has no clip 'Dance'"),
    (["--compare", "{a}", "--info"], 2, "--compare is not used with --info or --export-poses"),
    (["--compare", "{a}", "--json", "--screenshot", "{t}/x.png"], 2, "use only one of --compare --json"),
    (["--json"], 2, "--json is only used with --compare"),
    (["--fps", "10"], 2, "--fps is only used with --compare"),
    (["--align", "root"], 2, "--align is only used with --compare"),
    (["--clip-b", "0"], 2, "--clip-b is only used with --compare"),
])
def test_compare_errors_are_one_line(tmp_path, args, status, message):
    fbx = os.path.join(ROOT, "assets", "models", "animation_with_skeleton.fbx")
    if "/etc/hostname" in args and not os.path.exists("/etc/hostname"):
        pytest.skip("no /etc/hostname on this machine")

    def fill(text):
        return text.replace("{t}", str(tmp_path)).replace("{a}", ASSET_BVH).replace("{fbx}", fbx)

    result = run(ASSET_BVH, *[fill(a) for a in args])
    assert result.returncode == status, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and fill(message) in lines[0], result.stderr
    assert "Traceback" not in result.stderr and result.stdout == ""


def test_compare_screenshot_shows_b(tmp_path):
    """``--compare B --screenshot``: the picture has B and the error strip (it differs from A alone)."""
    import imageio.v3 as iio
    reduced = os.path.join(ROOT, "assets", "models", "01_01_every6.bvh")
    for name, extra in (("a.png", []), ("ab.png", ["--compare", reduced, "--beside"])):
        result = run(ASSET_BVH, "--screenshot", str(tmp_path / name), "--time", "3", "--size", "320x200",
                     *extra)
        assert result.returncode == 0, result.stderr
    alone, compared = iio.imread(tmp_path / "a.png"), iio.imread(tmp_path / "ab.png")
    assert alone.shape == compared.shape and np.any(alone != compared)


@pytest.mark.parametrize("args, status, message", [
    (["--compare", "/nonexistent/b.bvh", "--align", "rigid"], 1, "/nonexistent/b.bvh: no such file"),
    (["/nonexistent/b.bvh"], 1, "/nonexistent/b.bvh: no such file"),
    (["--compare", "{a}", "--times", "1"], 2, "--times with --compare is for the report: add --json"),
    (["--compare", "{a}", "--fps", "5"], 2, "--fps with --compare is for the report: add --json"),
    (["{a}", "--info"], 2, "a second model is only used by the window"),
    (["{a}", "--compare", "{a}"], 2, "a second model is only used by the window"),
    (["--beside"], 2, "--beside is only used with --compare"),
])
def test_compare_in_the_window_checks_its_arguments_first(args, status, message):
    """The window's comparison: B unreadable, or report-only options, fail before any window opens."""
    args = [a.replace("{a}", ASSET_BVH) for a in args]
    result = subprocess.run([sys.executable, os.path.join(ROOT, "main.py"), ASSET_BVH, *args],
                            capture_output=True, text=True, timeout=60, env={**os.environ, "DISPLAY": ""})
    assert result.returncode == status, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], lines


@pytest.mark.parametrize("args, message", [
    (["--from", "1"], "--from is only used with --record"),
    (["--to", "2"], "--to is only used with --record"),
    (["--record", "x.mp4", "--fps", "0"], "--fps"),
    (["--record", "x.mp4", "--from", "3", "--to", "1"], "--from"),
    (["--record", "x.mp4", "--screenshot", "y.png"], "use only one of"),
    (["--record", "x.mp4", "--compare", "b.bvh", "--json"], "use only one of --compare --json"),
])
def test_record_usage_errors(args, message):
    result = subprocess.run([sys.executable, os.path.join(ROOT, "main.py"), ASSET_BVH, *args],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], lines


def test_record_from_the_command_line(tmp_path):
    """Five PNG frames at 10 fps of 0.4 s, through main.py (offscreen)."""
    out = tmp_path / "frame_%03d.png"
    result = subprocess.run([sys.executable, os.path.join(ROOT, "main.py"), ASSET_BVH, "--record",
                             str(out), "--fps", "10", "--from", "1", "--to", "1.4", "--size", "160x90"],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"frame_{k:03d}.png" for k in range(5)]


def test_compare_json_imports_no_gl():
    code = ("import sys; sys.argv=['main.py', %r, '--compare', %r, '--json', '--times', '0'];"
            "sys.path.insert(0, %r); from game.app.cli import main; main();"
            "bad=[m for m in sys.modules if m.startswith(('pyglet','OpenGL'))];"
            "print('IMPORTED', bad)") % (ASSET_BVH, ASSET_BVH, ROOT)
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert "IMPORTED []" in result.stdout, result.stdout + result.stderr


def test_the_align_choices_are_the_comparisons():
    from game.analysis import compare
    from game.app import cli
    assert cli.COMPARE_ALIGNS == compare.ALIGNS


def test_ghosts_and_curves_from_the_command_line(tmp_path):
    """--ghosts and --curves show them from the start (here in a screenshot)."""
    out = tmp_path / "shot.png"
    plain = tmp_path / "plain.png"
    for path, extra in ((out, ["--ghosts", "--curves"]), (plain, [])):
        result = subprocess.run([sys.executable, os.path.join(ROOT, "main.py"), ASSET_BVH,
                                 "--screenshot", str(path), "--time", "3", "--size", "320x180",
                                 *extra], capture_output=True, text=True, timeout=120)
        assert result.returncode == 0, result.stderr
    assert out.read_bytes() != plain.read_bytes()
