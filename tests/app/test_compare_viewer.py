"""The A/B comparison in the viewer, without a window (game/app/compare_session.py,
systems/animation/follow.py): B is spawned as a follower at A's clip time
in every step, playback keys reach A only, the keys show / hide B, move it
beside A and change the alignment, F5 keeps it, and a B that fails (no
file, no matching joint) is one error line while A plays on."""
import os

import esper
import numpy as np
import pytest

from components.character.follow import Follows
from components.character.playback import Playback
from game.anim import posing
from game.app.viewer import STEP, Viewer
from game.ui import bindings

from builders import edited_bvh

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CMU = os.path.join(ROOT, "assets", "models", "01_01.bvh")
REDUCED = os.path.join(ROOT, "assets", "models", "01_01_every6.bvh")
FBX = os.path.join(ROOT, "assets", "models", "animation_with_skeleton.fbx")


@pytest.fixture
def viewer():
    view = Viewer(CMU, synchronous=True, compare=REDUCED)
    yield view
    view.close()


def press(view, action):
    view.input.press(bindings.key_for(action))
    view.tick(STEP)


def b_group(view):
    return view.ui.comparing.slot_b.group


def test_b_is_a_follower_without_playback(viewer):
    comparing = viewer.ui.comparing
    assert comparing is not None and viewer.error is None
    entity = viewer.compare.entity
    viewer.world.activate()
    assert esper.has_component(entity, Follows) and not esper.has_component(entity, Playback)
    assert [p.slot.group.model for _, p in esper.get_component(Playback)] == [viewer.model]
    assert len(list(viewer.world.store)) == 2 and viewer.ui.compared_group() is b_group(viewer)
    viewer.ui.set_size(800, 600)
    assert viewer.ui.layout.error_strip is not None     # the timeline gains the error strip


def test_b_is_posed_at_a_s_time_in_every_step_the_wrap_included(viewer):
    """After each step B's world pose is posing.pose_at(B, A's time), even
    in the step A's loop wraps (B's clip ends 0.025 s before A's: B holds its end)."""
    playback = viewer.playback()
    b_model = viewer.ui.comparing.model_b
    b_duration = float(b_model.clips[0].duration)
    playback.seconds = playback.duration - 0.05
    for dt in [STEP] * 8 + [0.013, 0.5, STEP]:
        viewer.step_once(dt)
        group = b_group(viewer)
        expected = min(playback.seconds, b_duration)
        assert group.seconds[0] == pytest.approx(expected, abs=1e-12)
        posed = posing.pose_at(b_model, 0, np.array([expected]))
        assert np.allclose(group.world[0], posed.world[0], atol=1e-3)
    assert playback.seconds < 1.0                       # it wrapped on the way


def test_playback_keys_and_clip_switches_reach_a_only(viewer):
    group = b_group(viewer)
    press(viewer, "playback.pause")
    assert not viewer.playback().playing and not group.playing[0]
    press(viewer, "playback.rest")                     # A at rest: B measured at its first clip
    assert viewer.playback().rest and group.clip[0] == 0
    assert viewer.ui.comparing.clip_a == -1
    press(viewer, "playback.rest")
    assert viewer.ui.comparing.clip_a == 0


def test_the_keys_hide_show_move_and_align_b(viewer):
    comparing = viewer.ui.comparing
    press(viewer, "compare.mode")
    assert comparing.mode == "beside"
    shift = b_group(viewer).placement[0, :3, 3]
    assert np.linalg.norm(shift) > 10.0
    high = viewer.camera.bounds_high                   # the camera frames A and B
    assert np.all(high >= np.asarray(comparing.bounds_b[1]) + shift - 1e-6)
    assert np.all(high >= np.asarray(viewer._prepared.bounds[1]) - 1e-6)
    press(viewer, "compare.align")
    assert comparing.align == "root" and comparing.report.align == "root"
    press(viewer, "compare.toggle")
    assert viewer.ui.comparing is None and viewer.compare.entity is None
    assert all(g.count == 0 for g in viewer.world.store if g.model is comparing.model_b)
    press(viewer, "compare.toggle")                    # shown again, not loaded again
    again = viewer.ui.comparing
    assert again is not None and again.model_b is comparing.model_b
    assert (again.mode, again.align) == ("beside", "root")
    assert not viewer.status.startswith("error")


def test_f5_keeps_b_measured_against_the_new_a(viewer):
    old_b = viewer.ui.comparing.model_b
    viewer.reload()
    viewer._future.result()
    viewer.tick(STEP)
    comparing = viewer.ui.comparing
    assert comparing is not None and comparing.model_b is old_b
    assert comparing.model_a is viewer.model and viewer.compare.entity is not None
    assert sum(g.count for g in viewer.world.store) == 2


def test_a_second_file_is_known_but_shown_on_the_key():
    view = Viewer(CMU, synchronous=True, second=REDUCED)
    try:
        assert view.ui.comparing is None and view.compare.path == REDUCED
        press(view, "compare.toggle")
        view.compare._future.result()
        view.tick(STEP)
        assert view.ui.comparing is not None
    finally:
        view.close()


def test_no_second_file_says_how_to_give_one():
    view = Viewer(CMU, synchronous=True)
    try:
        press(view, "compare.toggle")
        assert view.ui.comparing is None and "drop a file with Shift held" in view.status
    finally:
        view.close()


@pytest.mark.parametrize("other, message", [
    ("/nonexistent/b.bvh", "/nonexistent/b.bvh: no such file"),
    (FBX, "no joint matches a joint of"),
])
def test_a_failing_b_is_one_error_and_a_plays_on(other, message):
    view = Viewer(CMU, synchronous=True, compare=other)
    try:
        assert message in str(view.error) and view.ui.comparing is None
        assert view.status.startswith("error: ") and view.status.endswith("(not compared)")
        assert "\n" not in view.status and view.playback() is not None
    finally:
        view.close()
    live = Viewer(CMU, synchronous=True)                # the window's way: loaded in the background
    try:
        errors = []
        live.on_error = errors.append
        live.compare.open(other)
        live.compare._future.exception()
        live.tick(STEP)
        assert len(errors) == 1 and message in errors[0] and live.ui.comparing is None
        assert live.error is None and live.playback().playing        # A is not the one that failed
    finally:
        live.close()


def test_the_record_key_records_the_comparison_too(viewer):
    commands = []

    class Finished:
        def __init__(self, command, **kwargs):
            commands.append(command)
            self.returncode = 0

        def poll(self):
            return 0

        def communicate(self):
            return "", ""

    viewer.jobs.runner = Finished
    press(viewer, "compare.mode")
    viewer.record_clip()
    command = commands[0]
    at = command.index("--compare")
    assert command[at + 1] == REDUCED and "--beside" in command
    assert command[command.index("--align") + 1] == "none" and command[command.index("--clip-b") + 1] == "0"


def test_the_hud_has_the_comparison_lines(viewer):
    text = viewer.hud_text()
    assert "compare 01_01_every6.bvh (over, align none): 38 joints matched" in text
    assert "(Ctrl+B off; Ctrl+O over / beside; Ctrl+A align)" in text


def test_a_b_with_unmatched_joints_reports_them(tmp_path):
    text = open(CMU).read().replace("JOINT LeftHand", "JOINT LeftPalm")
    renamed = tmp_path / "renamed.bvh"
    renamed.write_text(text)
    reports = []
    view = Viewer(CMU, synchronous=True)
    try:
        view.on_report = reports.append
        view.compare.path = str(renamed)
        view.compare.wanted = True
        view.compare.load_now()
        assert reports == ["comparing 01_01.bvh with renamed.bvh: 37 joints matched; 1 of A's "
                           "unmatched (LeftHand); 1 of B's unmatched (LeftPalm)"]
    finally:
        view.close()


def test_shifted_b_shows_its_error_now(tmp_path):
    def shift(columns, frames):
        frames[:, columns["Hips"]["Xposition"]] += 10.0
    shifted = edited_bvh(CMU, tmp_path / "shifted.bvh", shift)
    view = Viewer(CMU, synchronous=True, compare=shifted)
    try:
        errors = view.ui.comparing.error_now(view.playback().seconds)
        assert np.allclose(errors[np.isfinite(errors)], 10.0, atol=1e-4)
        view.input.press(bindings.key_for("compare.align"))
        view.tick(STEP)
        assert np.nanmax(view.ui.comparing.error_now(view.playback().seconds)) < 1e-4
    finally:
        view.close()


def test_the_window_s_viewer_loads_b_once_a_is_shown():
    """Not synchronous (the window): A loads, then B in the same background thread."""
    view = Viewer(CMU, compare=REDUCED)
    try:
        view._future.result()
        view.tick(STEP)                                   # A shown: B's load starts
        assert view.playback() is not None and view.compare._future is not None
        view.compare._future.result()
        view.tick(STEP)
        assert view.ui.comparing is not None and view.error is None
    finally:
        view.close()


def test_a_new_a_that_b_does_not_match_leaves_no_stale_comparison():
    """FBX compared with itself, then 01_01.bvh opened as A: B matches none of
    its joints, so the comparison goes (its measures were of the old A)."""
    view = Viewer(FBX, synchronous=True, compare=FBX)
    try:
        assert view.ui.comparing is not None
        view.open(CMU)
        view._future.result()
        view.tick(STEP)
        assert view.model.source.endswith("01_01.bvh") and view.ui.comparing is None
        assert view.ui.error_colors(view.model.skeleton.visible_indices()) is None
        assert "compare" not in view.hud_text()
    finally:
        view.close()
