"""The HUD's text (game/ui/hud.py): a pure function of explicit values, and
``Viewer.hud_text()`` / ``profile_text()`` on a real model.

Issue 12: the HUD names the open file (also after a drop); the root-motion
mode says what it is and what Y does; "playing" only while time moves; the
frame is shown with the clip's frame range counted from 0 (as the
timeline); the per-system milliseconds are in the profiling overlay (F3,
off by default), not the HUD."""
import os
from types import SimpleNamespace

import pytest

from game.ui import bindings, hud

from model_files import model_path

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
MAN = "MDL/MDL (HL1)/man.mdl"                # in the test models' folder: 6 clips
BOXING = os.path.join(ROOT, "assets", "models", "Boxing_Toes.bvh")
TIMINGS = {"control": 0.0001, "animate": 0.00234}                 # seconds
FIRST = "man.mdl   FPS  59.9"
LAST = "H: help   F3: profiling"


def _playback(clip=0, seconds=0.5, duration=2.0, speed=1.0, playing=False, loop=True, rest=False):
    return SimpleNamespace(clip=clip, seconds=seconds, duration=duration, speed=speed,
                           playing=playing, loop=loop, rest=rest)


MODEL = SimpleNamespace(clips=[SimpleNamespace(name="walk"), SimpleNamespace(name="run")])
LIBRARY = SimpleNamespace(frame_seconds=[1 / 30, 0.1, 0.0])       # the rest pose last


def _text(**values):
    given = dict(fps=59.94, file="man.mdl", playback=_playback(), model=MODEL, library=LIBRARY,
                 crowd_size=1, camera_mode="fly", crossfade=0.25, in_place=False, selected=None,
                 weights=False)
    given.update(values)
    return hud.hud_text(**given)


# --- the pure function ------------------------------------------------------------------------

def test_without_a_model_only_the_rate_and_the_keys():
    assert _text(fps=0.0, file=None, playback=None, model=None, library=None) == f"FPS -\n{LAST}"
    assert _text(file=None, playback=None, model=None, library=None) == f"FPS  59.9\n{LAST}"


def test_a_paused_clip_names_the_file_and_no_milliseconds():
    text = _text()
    assert text == (f"{FIRST}\n"
                    "clip [0] walk     0.500 / 2.000 s   frame 15 of 0-60   speed +1.00x   loop   paused\n"
                    "camera fly (C)   crossfade 0.25 s (O)   root moves (Y: in place)\n"
                    f"{LAST}")
    assert " ms" not in text


def test_the_root_motion_mode_says_what_it_is_and_what_y_does():
    assert "root moves (Y: in place)" in _text(in_place=False)
    assert "in place (Y: root moves)" in _text(in_place=True)
    assert "root motion on" not in _text(in_place=False)


def test_the_playback_line():
    line = hud.playback_line(_playback(clip=1, seconds=1.25, speed=-0.5, playing=True, loop=False),
                             MODEL, LIBRARY)
    assert line == "clip [1] run     1.250 / 2.000 s   frame 13 of 0-20   speed -0.50x   clamp   playing"
    rest = hud.playback_line(_playback(clip=2, seconds=0.0, duration=0.0, rest=True), MODEL, LIBRARY)
    assert rest == "bind (rest) pose     0.000 / 0.000 s   frame 0 of 0-0   speed +1.00x   loop   paused"


@pytest.mark.parametrize("values, state", [
    (dict(playing=False), "paused"),
    (dict(playing=True), "playing"),
    (dict(playing=True, speed=0.0), "still (speed 0)"),
    (dict(playing=True, loop=False, seconds=2.0), "stopped at the end"),
    (dict(playing=True, loop=False, seconds=0.0, speed=-1.0), "stopped at the start"),
    (dict(playing=True, loop=False, seconds=0.0, speed=1.0), "playing"),        # runs away from it
    (dict(playing=True, loop=False, seconds=2.0, speed=-1.0), "playing"),
    (dict(playing=True, loop=True, seconds=2.0), "playing"),                    # loops on
    (dict(playing=True, seconds=0.0, duration=0.0, rest=True, clip=2), "still (no animation)"),
    (dict(playing=False, loop=False, seconds=2.0), "paused"),
])
def test_playing_only_while_time_moves(values, state):
    line = hud.playback_line(_playback(**values), MODEL, LIBRARY)
    assert line.endswith(f"   {state}"), line


def test_the_last_frame_is_shown_with_the_range_from_0():
    # 2 s at 30 frames/s: frames 0..60, 61 of them; at the end it is "frame 60 of 0-60"
    assert hud.frame_text(2.0, 2.0, 1 / 30) == "frame 60 of 0-60"
    assert "frame 60 of 0-60" in _text(playback=_playback(seconds=2.0))
    assert hud.frame_text(0.0, 0.0, 0.0) == "frame 0 of 0-0"


def test_a_crowd_in_place_with_the_selected_joint_while_weights_are_shown():
    text = _text(crowd_size=11, camera_mode="orbit", crossfade=0.1, in_place=True, selected="Hips",
                 weights=True)
    assert text.split("\n") == [
        FIRST,
        "clip [0] walk     0.500 / 2.000 s   frame 15 of 0-60   speed +1.00x   loop   paused",
        f"characters 11   ( , / . remove / add {bindings.CROWD_STEP})",
        "camera orbit (C)   crossfade 0.1 s (O)   in place (Y: root moves)",
        "selected joint: Hips",
        LAST]
    assert "selected joint" not in _text(selected="Hips", weights=False)
    assert "selected joint" not in _text(selected=None, weights=True)


def test_a_notice_is_the_line_before_the_keys():
    lines = _text(notice="K: select a joint first").split("\n")
    assert lines[-2:] == ["K: select a joint first", LAST]
    assert len(_text(notice="").split("\n")) == len(lines) - 1


def test_the_profiling_text():
    assert hud.profile_text(TIMINGS, 1.25).split("\n") == [
        "profiling (F3)        ms",
        "control                0.10",
        "animate                2.34",
        "steps total            2.44",
        "render                 1.25"]
    assert hud.profile_text({}, 0.0).split("\n") == ["profiling (F3)        ms", "no steps timed yet"]


# --- the viewer's text ------------------------------------------------------------------------

@pytest.fixture
def viewer():
    from game.app.viewer import Viewer
    v = Viewer(model_path(MAN), synchronous=True)
    v.ui.set_size(800, 600)
    v.fps, v.render_ms, v.frame_timings = 59.94, 1.25, dict(TIMINGS)
    playback = v.playback()
    playback.playing, playback.seconds = False, 0.5
    yield v
    v.close()


def test_the_viewers_text_without_a_model():
    from game.app.viewer import Viewer
    v = Viewer(model_path(MAN))                 # loading in the background: nothing shown yet
    try:
        assert v.hud_text() == f"FPS -\n{LAST}"
        v.fps, v.render_ms, v.frame_timings = 59.94, 1.25, dict(TIMINGS)
        assert v.hud_text() == f"FPS  59.9\n{LAST}"
    finally:
        v.close()


def test_the_viewers_text_paused_and_on_the_rest_pose(viewer):
    assert viewer.hud_text() == (
        f"{FIRST}\n"
        "clip [0] reference     0.500 / 2.000 s   frame 15 of 0-60   speed +1.00x   loop   paused\n"
        "camera fly (C)   crossfade 0.25 s (O)   root moves (Y: in place)\n"
        f"{LAST}")
    playback = viewer.playback()
    playback.playing, playback.speed, playback.loop = True, -1.5, False
    viewer.input.press(bindings.key_for("playback.rest"))
    viewer.step_once(0.0)
    assert viewer.hud_text() == (
        f"{FIRST}\n"
        "bind (rest) pose     0.000 / 0.000 s   frame 0 of 0-0   speed -1.50x   clamp   "
        "still (no animation)\n"
        "camera fly (C)   crossfade 0.25 s (O)   root moves (Y: in place)\n"
        f"{LAST}")


def test_the_viewers_text_with_a_crowd_and_the_selected_joints_weights(viewer):
    playback = viewer.playback()
    playback.playing, playback.speed, playback.loop = True, -1.5, False
    viewer.resize_crowd(11)
    viewer.world.store.crossfade, viewer.world.store.in_place = 0.1, True
    common = [FIRST,
              "clip [0] reference     0.500 / 2.000 s   frame 15 of 0-60   speed -1.50x   clamp   playing",
              "characters 11   ( , / . remove / add 10)",
              "camera fly (C)   crossfade 0.1 s (O)   in place (Y: root moves)"]
    assert viewer.hud_text() == "\n".join(common + [LAST])
    viewer.overlays.selected, viewer.overlays.weights = 3, True
    assert viewer.hud_text() == "\n".join(common + ["selected joint: RightLeg", LAST])
    viewer.overlays.weights = False
    assert viewer.hud_text() == "\n".join(common + [LAST])


def test_the_viewer_at_the_end_of_a_clamped_clip_is_stopped_not_playing(viewer):
    playback = viewer.playback()
    playback.playing, playback.loop = True, False
    viewer.input.press(bindings.key_for("playback.end"))
    viewer.step_once(1 / 60)
    assert playback.seconds == playback.duration
    assert viewer.hud_text().split("\n")[1].endswith("clamp   stopped at the end")


def test_the_hud_names_the_file_dropped_once_it_is_shown(viewer):
    assert viewer.hud_text().split("\n")[0] == FIRST
    viewer.input.dropped.append(BOXING)
    viewer.tick(0.0)
    assert viewer.hud_text().split("\n")[0].startswith("man.mdl   ")      # still the one shown
    viewer._future.result(timeout=60)
    viewer.tick(0.0)
    assert viewer.hud_text().split("\n")[0].startswith("Boxing_Toes.bvh   FPS")


def test_the_milliseconds_are_in_the_profiling_overlay_off_by_default(viewer):
    assert viewer.profile_text() == "" and not viewer.overlays.profile
    assert "ms" not in viewer.hud_text() and "animate" not in viewer.hud_text()
    viewer.input.press(bindings.key_for("overlay.profile"))
    viewer.tick(1 / 60)                                   # real steps: their timings
    text = viewer.profile_text()
    assert text.startswith("profiling (F3)") and "render" in text.split("\n")[-1]
    assert all(name in text for name in ("Animation", "Hierarchy", "steps total"))
    assert "Animation" not in viewer.hud_text()
    viewer.input.press(bindings.key_for("overlay.profile"))
    viewer.tick(1 / 60)
    assert viewer.profile_text() == ""
