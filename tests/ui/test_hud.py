"""The HUD's text (game/ui/hud.py): a pure function of explicit values, and
``Viewer.hud_text()`` gives exactly the text the viewer always showed (the
expected strings below were taken from the viewer before the HUD moved out
of it)."""
import os
from types import SimpleNamespace

import pytest

from game.ui import bindings, hud

MAN = "/usr/share/assimp/models/MDL/MDL (HL1)/man.mdl"            # 6 clips
TIMINGS = {"control": 0.0001, "animate": 0.00234}                 # seconds
FIRST = "FPS  59.9   control 0.10  animate 2.34 ms   render 1.25 ms"


def _playback(clip=0, seconds=0.5, duration=2.0, speed=1.0, playing=False, loop=True, rest=False):
    return SimpleNamespace(clip=clip, seconds=seconds, duration=duration, speed=speed,
                           playing=playing, loop=loop, rest=rest)


MODEL = SimpleNamespace(clips=[SimpleNamespace(name="walk"), SimpleNamespace(name="run")])
LIBRARY = SimpleNamespace(frame_seconds=[1 / 30, 0.1, 0.0])       # the rest pose last


def _text(**values):
    given = dict(fps=59.94, frame_timings=TIMINGS, render_ms=1.25, playback=_playback(), model=MODEL,
                 library=LIBRARY, crowd_size=1, camera_mode="fly", crossfade=0.25, in_place=False,
                 selected=None, weights=False)
    given.update(values)
    return hud.hud_text(**given)


# --- the pure function ------------------------------------------------------------------------

def test_without_a_model_only_the_rate_and_the_help_key():
    assert _text(fps=0.0, frame_timings={}, render_ms=0.0, playback=None, model=None,
                 library=None) == "FPS -\nH: help"
    assert _text(playback=None, model=None, library=None) == f"{FIRST}\nH: help"


def test_a_paused_clip():
    assert _text() == (f"{FIRST}\n"
                       "clip [0] walk     0.500 / 2.000 s   frame 15   speed +1.00x   loop   paused\n"
                       "camera fly (C)   crossfade 0.25 s (O)   root motion on (Y)\n"
                       "H: help")


def test_the_playback_line():
    line = hud.playback_line(_playback(clip=1, seconds=1.25, speed=-0.5, playing=True, loop=False),
                             MODEL, LIBRARY)
    assert line == "clip [1] run     1.250 / 2.000 s   frame 13   speed -0.50x   clamp   playing"
    rest = hud.playback_line(_playback(clip=2, seconds=0.0, duration=0.0, rest=True), MODEL, LIBRARY)
    assert rest == "bind (rest) pose     0.000 / 0.000 s   frame 0   speed +1.00x   loop   paused"


def test_a_crowd_in_place_with_the_selected_joint_while_weights_are_shown():
    text = _text(crowd_size=11, camera_mode="orbit", crossfade=0.1, in_place=True, selected="Hips",
                 weights=True, render_ms=0.0)
    assert text.split("\n") == [
        "FPS  59.9   control 0.10  animate 2.34 ms",
        "clip [0] walk     0.500 / 2.000 s   frame 15   speed +1.00x   loop   paused",
        f"characters 11   ( , / . remove / add {bindings.CROWD_STEP})",
        "camera orbit (C)   crossfade 0.1 s (O)   root motion in place (Y)",
        "selected joint: Hips",
        "H: help"]
    assert "selected joint" not in _text(selected="Hips", weights=False)
    assert "selected joint" not in _text(selected=None, weights=True)


# --- the viewer's text is what it always was ----------------------------------------------------

@pytest.fixture
def viewer():
    from game.app.viewer import Viewer
    if not os.path.isfile(MAN):
        pytest.fail(f"{MAN} is missing: install the Debian package assimp-testmodels (./test.sh does)")
    v = Viewer(MAN, synchronous=True)
    v.ui.set_size(800, 600)
    v.fps, v.render_ms, v.frame_timings = 59.94, 1.25, dict(TIMINGS)
    playback = v.playback()
    playback.playing, playback.seconds = False, 0.5
    yield v
    v.close()


def test_the_viewers_text_without_a_model():
    from game.app.viewer import Viewer
    v = Viewer(MAN)                             # loading in the background: nothing shown yet
    try:
        assert v.hud_text() == "FPS -\nH: help"
        v.fps, v.render_ms, v.frame_timings = 59.94, 1.25, dict(TIMINGS)
        assert v.hud_text() == f"{FIRST}\nH: help"
    finally:
        v.close()


def test_the_viewers_text_paused_and_on_the_rest_pose(viewer):
    assert viewer.hud_text() == (
        f"{FIRST}\n"
        "clip [0] reference     0.500 / 2.000 s   frame 15   speed +1.00x   loop   paused\n"
        "camera fly (C)   crossfade 0.25 s (O)   root motion on (Y)\n"
        "H: help")
    playback = viewer.playback()
    playback.playing, playback.speed, playback.loop = True, -1.5, False
    viewer.input.press(bindings.key_for("playback.rest"))
    viewer.step_once(0.0)
    assert viewer.hud_text() == (
        f"{FIRST}\n"
        "bind (rest) pose     0.000 / 0.000 s   frame 0   speed -1.50x   clamp   playing\n"
        "camera fly (C)   crossfade 0.25 s (O)   root motion on (Y)\n"
        "H: help")


def test_the_viewers_text_with_a_crowd_and_the_selected_joints_weights(viewer):
    playback = viewer.playback()
    playback.playing, playback.speed, playback.loop = True, -1.5, False
    viewer.resize_crowd(11)
    viewer.world.store.crossfade, viewer.world.store.in_place = 0.1, True
    common = [FIRST,
              "clip [0] reference     0.500 / 2.000 s   frame 15   speed -1.50x   clamp   playing",
              "characters 11   ( , / . remove / add 10)",
              "camera fly (C)   crossfade 0.1 s (O)   root motion in place (Y)"]
    assert viewer.hud_text() == "\n".join(common + ["H: help"])
    viewer.overlays.selected, viewer.overlays.weights = 3, True
    assert viewer.hud_text() == "\n".join(common + ["selected joint: RightLeg", "H: help"])
    viewer.overlays.weights = False
    assert viewer.hud_text() == "\n".join(common + ["H: help"])
    viewer.render_ms = 0.0
    assert viewer.hud_text() == "\n".join(["FPS  59.9   control 0.10  animate 2.34 ms"] + common[1:]
                                          + ["H: help"])
