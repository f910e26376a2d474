"""The viewer without a window: frame order, loading off the main thread,
fixed steps and input handling, the HUD text.  No GL is imported here."""
import os
import sys

import pytest

from game.app.viewer import STEP, Viewer

from model_files import model_path

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BOXING = os.path.join(ROOT, "assets", "models", "Boxing_Toes.bvh")


@pytest.fixture
def viewer():
    v = Viewer(BOXING, synchronous=True)
    yield v
    v.close()


def test_systems_run_in_a_fixed_order(viewer):
    assert viewer.world.system_order() == [
        "UiInputSystem", "CameraControlSystem", "OverlayControlSystem", "PlaybackControlSystem",
        "AnimationSystem", "FollowSystem", "HierarchySystem", "RootMotionSystem", "GhostSystem"]


def test_the_viewer_logic_imports_no_gl():
    import subprocess
    code = ("import sys; sys.path.insert(0, %r); import game.app.viewer;"
            "print([m for m in sys.modules if m.startswith('pyglet')])") % ROOT
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr


def test_loading_happens_in_the_background():
    v = Viewer(BOXING)
    try:
        assert v.status.startswith("loading Boxing_Toes.bvh")
        assert v.character is None
        v._future.result(timeout=60)           # wait for the loading thread (no sleep)
        v.tick(0.0)
        assert v.character is not None and v.status == ""
    finally:
        v.close()


def test_a_failed_load_is_shown_not_raised(tmp_path):
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nnonsense\n")
    v = Viewer(str(bad))
    try:
        v._future.exception(timeout=60)
        v.tick(0.0)
        assert v.status.startswith("error: ") and "bad.bvh" in v.status
        assert v.error
    finally:
        v.close()


def test_frames_run_fixed_steps_and_clear_presses_once(viewer):
    playback = viewer.playback()
    start = playback.seconds
    assert viewer.tick(1 / 60) == 2
    assert playback.seconds == pytest.approx(start + 2 * STEP)
    viewer.input.press("SPACE")
    viewer.tick(1 / 60)                       # SPACE applied once, not once per step
    assert not playback.playing
    assert viewer.input.pressed == []
    viewer.tick(1 / 600)                      # no step due: presses wait for the next step
    viewer.input.press("SPACE")
    assert viewer.tick(1 / 600) == 0
    assert viewer.input.pressed == ["SPACE"]
    viewer.tick(1 / 60)
    assert playback.playing


def test_a_long_frame_does_not_jump(viewer):
    playback = viewer.playback()
    start = playback.seconds
    steps = viewer.tick(4.0)                  # a debugger pause
    assert steps == viewer.stepper.max_steps
    assert playback.seconds == pytest.approx(start + steps * STEP)


def test_held_keys_move_the_camera_every_step(viewer):
    before = viewer.camera.position.copy()
    viewer.input.press("W")
    viewer.tick(1 / 60)
    viewer.tick(1 / 60)
    moved = viewer.camera.position - before
    assert moved @ moved > 0
    viewer.input.release_all()                # focus lost
    after = viewer.camera.position.copy()
    viewer.tick(1 / 60)
    assert (viewer.camera.position == after).all()


def test_hud_text(viewer):
    viewer.tick(1 / 60)
    text = viewer.hud_text()
    assert "clip [0] Motion" in text and "/ 30.680 s" in text
    assert "frame " in text and "speed +1.00x" in text and "loop" in text and "playing" in text
    assert text.startswith("Boxing_Toes.bvh   FPS")
    assert "Animation" not in text                      # the timings: in the profiling overlay (F3)
    viewer.overlays.profile = True
    assert "Animation" in viewer.profile_text() and "Hierarchy" in viewer.profile_text()
    viewer.input.press("P")
    viewer.tick(1 / 60)
    assert "bind (rest) pose" in viewer.hud_text()


def test_camera_starts_framing_the_clip(viewer):
    import numpy as np

    from game.ui import camera_math
    low, high = viewer.camera.bounds_low, viewer.camera.bounds_high
    corners = np.array([[x, y, z] for x in (low[0], high[0]) for y in (low[1], high[1])
                        for z in (low[2], high[2])])
    vp = camera_math.projection_matrix(viewer.camera, 16 / 9) @ camera_math.view_matrix(viewer.camera)
    pixels = camera_math.project(vp, corners, 1600, 900)
    assert np.all((pixels[:, 0] >= 0) & (pixels[:, 0] <= 1600) & (pixels[:, 1] >= 0) & (pixels[:, 1] <= 900))


def test_dropping_a_bad_file_keeps_the_model_playing(viewer, tmp_path):
    bad = tmp_path / "broken.fbx"
    bad.write_bytes(b"\x00\x01 definitely not fbx" * 50)
    before = viewer.character
    viewer.input.dropped.append(str(bad))
    viewer.tick(1 / 60)
    assert viewer.status.startswith("loading broken.fbx")
    viewer._future.exception(timeout=60)
    seconds = viewer.playback().seconds
    viewer.tick(1 / 60)
    assert viewer.status.startswith("error: ") and "broken.fbx" in viewer.status
    assert "still showing the previous model" in viewer.status
    assert viewer.character == before
    viewer.tick(1 / 60)
    assert viewer.playback().seconds > seconds             # still playing
    for _ in range(int(9 * 60)):
        viewer.tick(1 / 60)
    assert viewer.status.startswith("error: ")              # it stays until dismissed
    viewer.input.press("BACKSPACE")
    viewer.tick(1 / 60)
    assert viewer.status == ""                              # the message goes away


def test_dropping_a_good_file_replaces_the_model(viewer):
    import esper

    from components.character.joint import Joint
    other = os.path.join(ROOT, "assets", "models", "animation_with_skeleton.fbx")
    viewer.input.dropped.append(other)
    viewer.tick(1 / 60)
    viewer._future.result(timeout=60)
    viewer.tick(1 / 60)
    assert viewer.model.source == "animation_with_skeleton.fbx" and viewer.path == other
    viewer.world.activate()
    assert len(esper.get_component(Joint)) == viewer.model.skeleton.count   # the old joints are gone
    assert viewer.world.store.groups and len(viewer.world.store.groups) == 1


def test_f5_reloads(viewer):
    viewer.input.press("F5")
    viewer.tick(1 / 60)
    assert viewer.status.startswith("loading Boxing_Toes.bvh")
    viewer._future.result(timeout=60)
    viewer.tick(1 / 60)
    assert viewer.status == "" and viewer.character is not None


def test_crowd_grid_phases_and_keys():
    import numpy as np

    from game.app.world import World
    v = Viewer(BOXING, synchronous=True, crowd=7)
    try:
        group = next(iter(v.world.store))
        assert group.count == 7 and len(set(np.round(group.seconds, 6))) == 7
        assert len(set(np.round(group.speed, 6))) > 1
        v.tick(1 / 60)
        # character k has exactly the pose one character has at its time and place
        k = 5
        single = World()
        try:
            single.spawn(v.model, seconds=float(group.seconds[k]), speed=0.0, placement=group.placement[k])
            single.step(0.0)
            alone = next(iter(single.store)).world[0]
        finally:
            single.close()
        v.world.activate()
        assert group.world.dtype == np.float32       # the viewer's poses: float32
        assert np.allclose(group.world[k], alone, atol=1e-5 * np.abs(alone[:, :3, 3]).max())
        v.input.press("PERIOD")
        v.tick(1 / 60)
        assert group.count == 17 and "characters 17" in v.hud_text()
        for _ in range(3):
            v.input.press("COMMA")
        v.tick(1 / 60)
        assert group.count == 1
        assert np.all(np.isfinite(group.world[:group.count]))
    finally:
        v.close()


# --- F5 keeps the working state (issue 12 item 5) ------------------------------------------------

MAN = "MDL/MDL (HL1)/man.mdl"     # under models_dir(): 6 clips: reference, walk, ...


def _reload(viewer):
    viewer.input.press("F5")
    viewer.tick(0.0)
    viewer._future.result(timeout=60)
    viewer.tick(0.0)
    assert viewer.status == "" and viewer._future is None


def _camera_view(camera):
    return (tuple(camera.position), camera.yaw, camera.pitch, camera.mode, tuple(camera.target),
            camera.distance, camera.near, camera.far, camera.fov_y_degrees)


def test_f5_keeps_the_working_state():
    from game.ui import bindings, camera_math
    v = Viewer(model_path(MAN), synchronous=True, crowd=3)
    try:
        v.ui.set_size(800, 600)
        v.ui.choose_clip(1)                                   # "walk"
        v.step_once(0.0)
        playback = v.playback()
        playback.seconds, playback.playing, playback.speed, playback.loop = 0.7, False, -1.5, False
        v.select_joint("RightLeg")
        v.ui.trail_shown = False
        v.overlays.weights, v.overlays.bones, v.overlays.profile = True, False, True
        v.world.store.crossfade, v.world.store.in_place = 0.5, True
        camera_math.set_mode(v.camera, "orbit")
        v.camera.yaw, v.camera.distance = 1.25, 42.0
        camera_math.sync_eye(v.camera)
        view, old_group = _camera_view(v.camera), playback.slot.group
        _reload(v)
        playback = v.playback()
        assert playback.slot.group is not old_group                      # really a new model
        assert v.model.clips[playback.clip].name == "walk" and playback.clip == 1
        assert playback.seconds == pytest.approx(0.7)
        assert (playback.playing, playback.speed, playback.loop) == (False, -1.5, False)
        assert v.model.skeleton.names[v.ui.selected_joint()] == "RightLeg"
        assert v.ui.user_selected and v.ui.inspector_shown and not v.ui.trail_shown
        assert (v.overlays.weights, v.overlays.bones, v.overlays.profile) == (True, False, True)
        assert (v.world.store.crossfade, v.world.store.in_place) == (0.5, True)
        assert _camera_view(v.camera) == view
        assert v.crowd_size == 3 and len(v.crowd) == 2
        group = playback.slot.group
        assert list(group.clip[:group.count]) == [1, 1, 1]                 # the crowd plays it too
        v.step_once(1 / 60)                                                 # and the reloaded state runs
        assert playback.seconds == pytest.approx(0.7) and "RightLeg" in v.hud_text()
        v.input.press(bindings.key_for("playback.pause"))
        v.step_once(0.1)
        assert playback.seconds == pytest.approx(0.7 - 0.15)
    finally:
        v.close()


def _bvh_with(path, frames=None, rename=None):
    """Boxing_Toes.bvh written to ``path``: its first ``frames`` frames, a joint renamed."""
    lines = open(BOXING).read().split("\n")
    start = lines.index("MOTION") + 3
    if frames is not None:
        lines = lines[:start] + lines[start:start + frames] + [""]
        lines[start - 2] = f"Frames:    {frames}"
    text = "\n".join(lines)
    if rename is not None:
        text = text.replace(f"JOINT {rename[0]}\n", f"JOINT {rename[1]}\n")
    path.write_text(text)


def test_f5_clamps_the_time_and_forgets_what_the_new_file_lacks(tmp_path):
    path = tmp_path / "boxing.bvh"
    _bvh_with(path)
    v = Viewer(str(path), synchronous=True)
    try:
        playback = v.playback()
        playback.seconds, playback.playing = 20.0, False
        v.select_joint("Head")
        v.camera.yaw = 0.4
        _bvh_with(path, frames=101, rename=("Head", "Skull"))           # 1 s long, no "Head"
        _reload(v)
        playback = v.playback()
        assert playback.duration == pytest.approx(1.0)
        assert playback.seconds == pytest.approx(1.0) and not playback.playing     # clamped, still paused
        assert v.model.clips[playback.clip].name == "Motion"
        assert "Head" not in v.model.skeleton.names and not v.ui.user_selected     # nothing selected
        assert v.camera.yaw == 0.4
    finally:
        v.close()


def test_a_dropped_file_starts_fresh(viewer):
    playback = viewer.playback()
    playback.seconds, playback.playing = 12.0, False
    viewer.select_joint("Head")
    viewer.input.press("F5")
    viewer.tick(0.0)                                   # a reload under way ...
    viewer.input.dropped.append(BOXING)                # ... replaced by a drop: nothing is kept
    viewer.tick(0.0)
    viewer._future.result(timeout=60)
    viewer.tick(0.0)
    playback = viewer.playback()
    assert playback.seconds < 1.0 and playback.playing and not viewer.ui.user_selected


CUBE = "glTF2/glTF-Sample-Models/AnimatedMorphCube-glTF/AnimatedMorphCube.gltf"


def test_inspector_shows_the_morph_weights_of_a_model_without_joints():
    """``--inspector``: the panel is shown once loaded; for the morph cube it is
    its weights, which follow the clip as it plays (fixed steps, no clock)."""
    v = Viewer(model_path(CUBE), synchronous=True, inspector=True)
    try:
        assert v.ui.inspector_shown and v.ui.selected_joint() == -1
        playback = v.playback()
        playback.playing, playback.seconds = False, 3.0
        v.step_once(0.0)
        lines = v.ui.panel_lines()
        assert lines[0] == "AnimatedMorphCube.gltf  (no joints)" and lines[1] == "morphs    Cube: 2 targets"
        weights = [float(line.split()[-1]) for line in lines[2:]]
        group = playback.slot.group
        assert weights == pytest.approx(group.weights[0].tolist(), abs=5e-4)
        assert weights[1] > 0.8 > 0.2 > weights[0]             # at 3 s the second shape leads
    finally:
        v.close()


def test_the_hud_names_the_ghosts_while_they_are_on(viewer):
    """After the modes' line, before a notice and the keys' line; not at all while off."""
    assert not any(line.startswith("ghosts") for line in viewer.hud_text().split("\n"))
    viewer.input.press("CTRL+G")
    viewer.step_once(0.0)
    viewer.overlays.notice = "a notice"
    lines = viewer.hud_text().split("\n")
    at = next(k for k, line in enumerate(lines) if line.startswith("ghosts 3+3 every 5 frames"))
    assert lines[at - 1].startswith("camera ") and lines[at + 1:] == ["a notice", "H: help   F3: profiling"]
    assert "Ctrl+G off" in lines[at]


def test_the_viewer_can_start_with_the_ghosts_on():
    v = Viewer(BOXING, synchronous=True, ghosts=True)
    try:
        v.step_once(0.0)
        assert v.world.store.ghosts.settings.shown and v.world.store.ghosts.count == 6
    finally:
        v.close()


TINY_BVH = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  End Site
  {
    OFFSET 0 1 0
  }
}
MOTION
Frames: 3
Frame Time: 0.1
0 0 0 0 0 0
1 0 0 0 45 0
2 0 0 0 90 0
"""


def test_the_record_key_records_the_clip_next_to_the_model(tmp_path):
    """Ctrl+S: main.py --record runs in the background with what the window
    shows; the status says where the file went when it is done."""
    model = tmp_path / "tiny.bvh"
    model.write_text(TINY_BVH)
    v = Viewer(str(model), synchronous=True)
    try:
        v.set_viewport(161, 91)                         # odd sizes become even for MP4
        v.ui.curve_view.shown = True
        out = v.record_clip()
        assert out == str(tmp_path / "tiny_Motion.mp4")
        process = v.jobs.running["recording"].process
        assert "--record" in process.args and "160x90" in process.args and "--curves" in process.args
        assert v.status == "recording tiny_Motion.mp4 in the background ..."
        assert v.record_clip() is None                  # one at a time
        process.wait(timeout=120)
        v._poll_jobs()
        assert v.status == f"recorded {out}" and os.path.getsize(out) > 0
    finally:
        v.close()


def test_a_failed_recording_shows_its_error(tmp_path):
    model = tmp_path / "tiny.bvh"
    model.write_text(TINY_BVH)
    v = Viewer(str(model), synchronous=True)
    try:
        v.set_viewport(160, 90)
        import subprocess as sp
        v.jobs.runner = lambda command, **kw: sp.Popen(
            [sys.executable, "-c", "import sys; sys.exit('main.py: error: out.mp4: no encoder')"], **kw)
        v.record_clip()
        v.jobs.running["recording"].process.wait(timeout=60)
        v._poll_jobs()
        assert v.status == "error: out.mp4: no encoder"
    finally:
        v.close()


def test_the_export_key_writes_a_glb_next_to_the_model(tmp_path):
    """Ctrl+X: main.py --export runs in the background; the status then
    shows what it wrote, and the file is there."""
    model = tmp_path / "tiny.bvh"
    model.write_text(TINY_BVH)
    v = Viewer(str(model), synchronous=True)
    try:
        v.input.press("CTRL+X")
        v.tick(1 / 60)
        out = str(tmp_path / "tiny.glb")
        assert v.status == "exporting tiny.glb in the background ..."
        assert v.export_model() is None                 # one at a time
        v.jobs.running["export"].process.wait(timeout=120)
        v._poll_jobs()
        assert v.status.startswith(f"wrote {out} (") and "1 clip" in v.status
        with open(out, "rb") as handle:
            assert handle.read(4) == b"glTF"
        assert v.export_model() == str(tmp_path / "tiny_2.glb")    # never over an earlier one
    finally:
        v.close()
