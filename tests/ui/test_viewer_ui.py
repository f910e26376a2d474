"""The inspection UI through the viewer, without a window (no GL): timeline
presses / drags / releases, the clip list (mouse and keys), joint selection
(Ctrl+arrows and click picking), the I / T / O / Y keys, the camera's focus
and follow points, the motion trail and the flip highlights.

Every test drives a real ``Viewer(path, synchronous=True)`` the way the
window does: ``viewer.ui.set_size`` first (the renderer does it every
frame), then input recorded into ``viewer.input`` and fixed steps with an
explicit ``dt`` (``tick`` / ``step_once``); no clock, no sleep.
"""
import os

import numpy as np
import pytest

from game.analysis import diagnostics
from game.anim import crossfade, root_motion
from game.app.viewer import STEP, Viewer
from game.ui import camera_math, viewer_ui

from model_files import model_path

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CMU = os.path.join(ROOT, "assets", "models", "01_01.bvh")          # 1 clip, 2752 frames, 38 joints
MAN = "MDL/MDL (HL1)/man.mdl"     # under models_dir(): 6 clips: reference, walk, arms_up x4
W, H = 800, 600


def make(path, **kwargs) -> Viewer:
    viewer = Viewer(path, synchronous=True, **kwargs)
    viewer.ui.set_size(W, H)
    return viewer


@pytest.fixture
def cmu():
    viewer = make(CMU)
    yield viewer
    viewer.close()


@pytest.fixture
def man():
    viewer = make(model_path(MAN), crowd=3)
    yield viewer
    viewer.close()


def press(viewer, *keys, dt=STEP):
    for key in keys:
        viewer.input.press(key)
        viewer.input.release(key)
    viewer.step_once(dt)


def pause_at(viewer, seconds):
    playback = viewer.playback()
    playback.playing = False
    playback.seconds = seconds
    viewer.step_once(0.0)
    return playback


def group_of(viewer):
    return viewer.playback().slot.group


def selected_name(viewer):
    return viewer.model.skeleton.names[viewer.ui.selected_joint()]


def joint_index(viewer, name):
    return viewer.model.skeleton.names.index(name)


def view_proj(viewer):
    return camera_math.projection_matrix(viewer.camera, W / H) @ camera_math.view_matrix(viewer.camera)


def pixel_of(viewer, joint, row=0):
    world = group_of(viewer).world[row, joint, :3, 3].astype(np.float64)
    return camera_math.project(view_proj(viewer), world, W, H)


# --- timeline --------------------------------------------------------------------------------

def test_press_on_the_bar_pauses_and_jumps_to_the_time_under_x(cmu):
    playback = cmu.playback()
    cmu.step_once(STEP)
    assert playback.playing and playback.seconds == pytest.approx(STEP)
    layout = cmu.ui.layout
    y = layout.bar.y + layout.bar.height / 2
    x = layout.x_of(7.5, playback.duration)
    assert cmu.ui_press(x, y) is True
    assert not playback.playing
    assert playback.seconds == pytest.approx(layout.seconds_at(x, playback.duration))
    assert playback.seconds == pytest.approx(7.5, abs=playback.duration / layout.bar.width)
    assert cmu.ui.scrub.active
    for x in (layout.bar.x + 100.0, layout.bar.right - 50.0, 3.0):      # 3: left of the bar, clamps
        cmu.ui_drag(x, y + 300)                     # a drag may leave the bar: only x counts
        assert playback.seconds == pytest.approx(layout.seconds_at(x, playback.duration))
    assert playback.seconds == 0.0
    x_end = layout.bar.x + 333.0
    cmu.ui_release(x_end, y)
    assert not cmu.ui.scrub.active
    final = layout.seconds_at(x_end, playback.duration)
    assert playback.seconds == pytest.approx(final) and final > 0
    cmu.ui_drag(layout.bar.x + 600.0, y)            # no longer scrubbing: nothing moves
    cmu.step_once(STEP)
    assert playback.seconds == pytest.approx(final) and not playback.playing
    state = cmu.ui.timeline_state()
    assert state[1] == pytest.approx(final) and state[2] == pytest.approx(playback.duration)
    assert state[-2] is False                       # not scrubbing: the playhead's normal colour
    assert state[-1] is None                        # no comparison: no error strip


def test_presses_outside_the_timeline_are_not_taken(cmu):
    playback = cmu.playback()
    layout = cmu.ui.layout
    for x, y in [(W / 2, H / 2), (layout.bar.x - 2, layout.bar.y + 5), (W / 2, layout.bar.y - 2),
                 (layout.frame_label.x + 20, layout.frame_label.y + 5), (W / 2, layout.top + 5)]:
        assert cmu.ui_press(x, y) is False, (x, y)
    assert playback.playing and not cmu.ui.scrub.active and not cmu.ui.clip_list.is_open
    cmu.ui_release(W / 2, H / 2)                    # a release without a press changes nothing
    assert playback.playing


def test_press_on_the_clip_name_opens_and_closes_the_clip_list(man):
    name = man.ui.layout.clip_name
    x, y = name.x + 20, name.y + name.height / 2
    assert man.ui_press(x, y) is True
    assert man.ui.clip_list.is_open and man.ui.clip_list.highlight == man.playback().clip
    assert man.playback().playing                   # the list does not pause
    # pressing the clip name again closes the list (it used to close and re-open it)
    assert man.ui_press(x, y) is True
    assert not man.ui.clip_list.is_open
    assert man.ui_press(x, y) is True and man.ui.clip_list.is_open


def test_a_click_on_a_clip_row_switches_every_character_and_crossfades(man):
    group = group_of(man)
    assert group.count == 3 and list(group.clip) == [0, 0, 0]
    for _ in range(30):
        man.step_once(STEP)
    assert len(set(np.round(group.seconds, 6))) == 3       # the crowd's own phases
    name = man.ui.layout.clip_name
    man.ui_press(name.x + 5, name.y + 5)
    rows = man.ui.list_layout
    assert rows.visible == len(man.model.clips) == 6
    rect = rows.row_rect(1 - man.ui.clip_list.first)       # the row of clip 1 ("walk")
    assert man.ui_press(rect.x + 30, rect.y + rect.height / 2) is True
    assert not man.ui.clip_list.is_open
    assert list(group.clip) == [1, 1, 1] and list(group.seconds) == [0.0, 0.0, 0.0]
    before = group.local_q.copy()
    man.step_once(STEP)
    assert list(group.fade_duration) == [pytest.approx(0.25)] * 3         # the crossfade started
    assert np.all(group.fade_elapsed == pytest.approx(STEP))
    # the pose is a blend, near the old one (one step of 0.25 s), not the new clip's
    fresh_t, fresh_q, fresh_s = (np.empty_like(a[:1]) for a in (group.local_t, group.local_q, group.local_s))
    group.library.sample_into(1, group.seconds[:1].astype(np.float64), fresh_t, fresh_q, fresh_s)
    assert np.abs(group.local_q[0] - before[0]).max() < np.abs(fresh_q[0] - before[0]).max()
    assert man.ui.timeline_state()[3] == "[1] walk"


def test_a_click_beside_the_open_list_closes_it_without_switching(man):
    name = man.ui.layout.clip_name
    man.ui_press(name.x + 5, name.y + 5)
    panel = man.ui.list_layout.panel
    assert man.ui_press(panel.right + 40, panel.y + 10) is False        # the view: not taken
    assert not man.ui.clip_list.is_open and list(group_of(man).clip) == [0, 0, 0]


def test_crossfade_zero_cuts_when_a_row_is_picked(man):
    press(man, "O", "O", "O")                       # 0.25 -> 0.5 -> 1.0 -> 0 (wraps)
    assert man.world.store.crossfade == 0.0
    press(man, "TAB", "DOWN", "RETURN")
    assert list(group_of(man).clip) == [1, 1, 1]
    man.step_once(STEP)
    assert np.all(group_of(man).fade_duration == 0.0)


def test_tab_opens_the_list_and_its_keys_do_not_reach_playback(man):
    playback = man.playback()
    group = group_of(man)
    press(man, "TAB")
    state = man.ui.clip_list
    assert state.is_open and state.highlight == 0
    press(man, "DOWN", "DOWN", "DOWN", "UP")
    assert state.highlight == 2
    assert playback.speed == 1.0 and playback.clip == 0           # UP / DOWN stayed in the list
    press(man, "END")
    assert state.highlight == 5 and playback.seconds > 0          # END did not jump to the clip's end
    press(man, "HOME", "DOWN")
    assert state.highlight == 1
    press(man, "RETURN")
    assert not state.is_open
    assert list(group.clip) == [1, 1, 1] and playback.speed == 1.0
    press(man, "UP")                                # closed: UP is the speed key again
    assert playback.speed == 1.25
    press(man, "TAB", "ESCAPE")                     # Esc closes the list (and does not quit)
    assert not state.is_open and man.input.pressed == []
    press(man, "TAB")
    assert state.is_open and state.highlight == 1                 # opens on the playing clip
    press(man, "TAB")
    assert not state.is_open


def test_keys_consumed_by_the_ui_never_reach_the_systems(man):
    """The list's keys are taken out of ``input.pressed`` before the systems run."""
    seen = []
    original = man.ui.take_keys

    def spy(pressed):
        left = original(pressed)
        seen.append(list(left))
        return left

    man.ui.take_keys = spy
    press(man, "TAB", "UP", "SPACE")
    assert seen[-1] == ["SPACE"] and not man.playback().playing
    press(man, "CTRL+DOWN", "I", "T", "O", "Y")
    assert seen[-1] == ["Y"]


# --- selection ---------------------------------------------------------------------------

@pytest.mark.parametrize("start, key, expected", [
    ("LeftHand", "CTRL+UP", "LeftForeArm"),
    ("LeftForeArm", "CTRL+DOWN", "LeftHand"),
    ("LeftHand", "CTRL+DOWN", "LeftFingerBase"),                 # first child in skeleton order
    ("LeftFingerBase", "CTRL+RIGHT", "LThumb"),
    ("LThumb", "CTRL+RIGHT", "LeftFingerBase"),                  # wraps
    ("LeftFingerBase", "CTRL+LEFT", "LThumb"),                   # wraps back
    ("LeftShoulder", "CTRL+LEFT", "Neck"),
    ("LeftShoulder", "CTRL+RIGHT", "RightShoulder"),
    ("Hips", "CTRL+UP", "Hips"),                                 # the root stays
    ("Hips", "CTRL+RIGHT", "Hips"),                              # the only root: no siblings
    ("EndSite_Head", "CTRL+DOWN", "EndSite_Head"),               # a leaf stays
])
def test_ctrl_arrows_walk_the_tree(cmu, start, key, expected):
    cmu.select_joint(start)
    assert selected_name(cmu) == start
    speed = cmu.playback().speed
    press(cmu, key)
    assert selected_name(cmu) == expected
    assert cmu.ui.user_selected
    assert cmu.playback().speed == speed            # CTRL+UP / DOWN are not the speed keys


def test_a_walk_from_the_hand_to_the_root_and_back(cmu):
    press(cmu, "CTRL+DOWN")                         # from the default selection (the root)
    assert cmu.ui.user_selected
    cmu.select_joint("LeftHand")
    path = []
    for _ in range(8):
        press(cmu, "CTRL+UP")
        path.append(selected_name(cmu))
    assert path == ["LeftForeArm", "LeftArm", "LeftShoulder", "Spine1", "Spine", "LowerBack",
                    "Hips", "Hips"]
    press(cmu, "CTRL+DOWN", "CTRL+DOWN")
    assert selected_name(cmu) == "LeftUpLeg"        # Hips -> LHipJoint -> LeftUpLeg


def test_a_click_on_a_joint_selects_it_and_shows_the_inspector(cmu):
    pause_at(cmu, 5.0)
    visible = cmu.model.skeleton.visible_indices()
    joint = joint_index(cmu, "LeftForeArm")
    pixels = camera_math.project(view_proj(cmu), group_of(cmu).world[0, visible, :3, 3].astype(float), W, H)
    target = pixels[list(visible).index(joint), :2]
    others = np.hypot(*(pixels[:, :2] - target).T)
    assert np.sort(others)[1] > 5                   # no other joint within a few pixels of it
    assert not cmu.ui.inspector_shown and not cmu.ui.user_selected
    cmu.input.clicks.append((float(target[0]) + 2.0, float(target[1]) - 1.5))
    cmu.step_once(0.0)
    assert cmu.ui.selected_joint() == joint and selected_name(cmu) == "LeftForeArm"
    assert cmu.overlays.selected == list(visible).index(joint)
    assert cmu.ui.inspector_shown and cmu.ui.user_selected
    assert cmu.input.clicks == []
    lines = cmu.ui.panel_lines()
    assert lines[0].startswith("LeftForeArm") and "LeftArm" in lines[1] and "LeftHand" in lines[2]


def _empty_pixel(viewer):
    """A pixel far (> 100 px) from every joint of the first character."""
    visible = viewer.model.skeleton.visible_indices()
    pixels = camera_math.project(view_proj(viewer), group_of(viewer).world[0, visible, :3, 3].astype(float),
                                 W, H)
    x, y = 40.0, H - 40.0
    assert np.hypot(pixels[:, 0] - x, pixels[:, 1] - y).min() > 100
    return x, y


def test_a_click_on_empty_space_deselects(cmu):
    pause_at(cmu, 5.0)
    cmu.select_joint("Head")                        # selected, inspector and trail shown
    cmu.overlays.weights = True
    assert cmu.ui.user_selected and cmu.overlays.has_selection
    x, y = _empty_pixel(cmu)
    cmu.input.clicks.append((x, y))
    cmu.step_once(0.0)
    assert not cmu.ui.user_selected and not cmu.overlays.has_selection
    assert not cmu.ui.inspector_shown and not cmu.ui.trail_shown and not cmu.overlays.weights
    assert cmu.ui.trail() is None
    assert cmu.ui.click(x, y) is False
    # nothing selected: orbit turns around the model again, not the head
    focus, _ = cmu.ui.camera_points()
    centre = (cmu.camera.bounds_low + cmu.camera.bounds_high) / 2
    assert focus == pytest.approx(centre)


def test_a_click_on_the_inspector_panel_keeps_the_selection(cmu):
    pause_at(cmu, 5.0)
    cmu.select_joint("Head")
    x, y = _empty_pixel(cmu)
    cmu.ui.panel_rect = (x - 10, y - 10, 200, 100)  # where the renderer drew the panel
    cmu.input.clicks.append((x, y))
    cmu.step_once(0.0)
    assert cmu.ui.user_selected and cmu.ui.inspector_shown and selected_name(cmu) == "Head"
    cmu.ui.inspector_shown = False                  # no panel shown: the same click deselects
    cmu.input.clicks.append((x, y))
    cmu.step_once(0.0)
    assert not cmu.ui.user_selected


def test_a_click_picks_with_the_camera_of_that_step(cmu):
    """The click is resolved before the step's camera move, with the view the user saw."""
    pause_at(cmu, 5.0)
    joint = joint_index(cmu, "Head")
    x, y, _ = pixel_of(cmu, joint)
    cmu.input.clicks.append((x, y))
    cmu.input.held.add("A")                         # the camera strafes during this step
    cmu.step_once(0.5)
    cmu.input.held.clear()
    assert selected_name(cmu) == "Head"


# --- keys ---------------------------------------------------------------------------------

def test_i_and_t_toggle_the_inspector_and_the_trail(cmu):
    assert not cmu.ui.inspector_shown and not cmu.ui.trail_shown
    press(cmu, "I")
    assert cmu.ui.inspector_shown and not cmu.ui.trail_shown
    press(cmu, "T")
    assert cmu.ui.trail_shown and cmu.ui.trail() is not None
    press(cmu, "I", "T")
    assert not cmu.ui.inspector_shown and not cmu.ui.trail_shown and cmu.ui.trail() is None
    press(cmu, "I", "I")                            # twice in one step: back off
    assert not cmu.ui.inspector_shown


def test_o_cycles_the_crossfade_lengths_and_wraps(cmu):
    store = cmu.world.store
    assert store.crossfade == 0.25 == crossfade.CYCLE[2]
    seen = []
    for _ in range(len(crossfade.CYCLE)):
        press(cmu, "O")
        seen.append(store.crossfade)
    assert seen == [0.5, 1.0, 0.0, 0.1, 0.25]
    store.crossfade = 0.3                           # --crossfade 0.3: the next longer one
    press(cmu, "O")
    assert store.crossfade == 0.5
    store.crossfade = 7.0                           # longer than all: wraps to 0
    press(cmu, "O")
    assert store.crossfade == 0.0


def test_y_holds_the_root_where_it_was(cmu):
    """Y: nothing moves at the switch; then the hips stay where they were
    (their height follows the clip) and the body moves with them; Y again
    shows the root where the clip has it."""
    group = group_of(cmu)
    playback = cmu.playback()
    hips = int(root_motion.motion_roots(group)[0])
    assert cmu.model.skeleton.names[hips] == "Hips"
    pause_at(cmu, 10.0)
    free = group.world[0].copy()
    playback.playing = True
    press(cmu, "Y", dt=0.0)
    assert cmu.world.store.in_place
    assert np.allclose(group.world[0], free, atol=1e-4)                 # no jump
    held = free[hips, :3, 3]
    for _ in range(60):
        cmu.tick(STEP)
        root = group.world[0, hips, :3, 3]
        assert root[0] == pytest.approx(held[0], abs=1e-3) and root[2] == pytest.approx(held[2], abs=1e-3)
    playback.playing = False
    cmu.step_once(0.0)
    shown = group.world[0].copy()
    press(cmu, "Y", dt=0.0)
    assert not cmu.world.store.in_place
    travel = group.world[0, hips, :3, 3] - shown[hips, :3, 3]
    assert abs(travel[1]) < 1e-4 and np.hypot(travel[0], travel[2]) > 0.1   # it had walked on
    assert np.allclose(group.world[0, :, :3, 3] - travel, shown[:, :3, 3], atol=1e-3)


def test_y_holds_every_character_of_a_crowd_where_it_was():
    viewer = make(CMU, crowd=4)
    try:
        group = group_of(viewer)
        hips = int(root_motion.motion_roots(group)[0])
        press(viewer, "Y", dt=0.0)
        start = group.world[:, hips, :3, 3].copy()
        for _ in range(20):
            viewer.tick(STEP)
        assert np.abs(group.world[:, hips][:, [0, 2], 3] - start[:, [0, 2]]).max() < 1e-3
        assert len(set(np.round(group.placement[:, 0, 3], 3))) > 1        # different places
    finally:
        viewer.close()


# --- camera points ------------------------------------------------------------------------

def test_before_a_selection_orbit_turns_around_the_bounds_centre(cmu):
    pause_at(cmu, 4.0)
    cmu.step_once(0.0)
    centre = (cmu.camera.bounds_low + cmu.camera.bounds_high) / 2
    assert np.allclose(cmu.camera.focus_point, centre)
    hips = joint_index(cmu, "Hips")
    assert np.allclose(cmu.camera.follow_point, group_of(cmu).world[0, hips, :3, 3], atol=1e-5)
    assert not np.allclose(cmu.camera.focus_point, cmu.camera.follow_point, atol=1.0)


def test_a_selected_joint_is_the_focus_and_the_follow_point(cmu):
    pause_at(cmu, 4.0)
    press(cmu, "CTRL+DOWN", "CTRL+DOWN", "CTRL+DOWN", dt=0.0)      # Hips -> LHipJoint -> LeftUpLeg -> LeftLeg
    assert selected_name(cmu) == "LeftLeg"
    cmu.step_once(0.0)
    where = group_of(cmu).world[0, joint_index(cmu, "LeftLeg"), :3, 3].astype(np.float64)
    assert np.allclose(cmu.camera.focus_point, where, atol=1e-6)
    assert np.allclose(cmu.camera.follow_point, where, atol=1e-6)
    # playing: the points are taken before each step (the pose the camera sees that step)
    cmu.playback().playing = True
    before = group_of(cmu).world[0, joint_index(cmu, "LeftLeg"), :3, 3].astype(np.float64)
    cmu.step_once(0.1)
    after = group_of(cmu).world[0, joint_index(cmu, "LeftLeg"), :3, 3].astype(np.float64)
    assert np.allclose(cmu.camera.follow_point, before, atol=1e-6)
    assert not np.allclose(before, after, atol=1e-3)
    # orbit, entered now, keeps the view with its target at the joint's depth;
    # R then centres the joint
    press(cmu, "C", dt=0.0)
    camera = cmu.camera
    assert camera.mode == "orbit"
    assert camera.distance == pytest.approx(np.dot(after - camera.position, camera_math.forward(camera)))
    press(cmu, "R", dt=0.0)
    assert np.allclose(camera.target, after, atol=1e-5)
    x, y, _ = pixel_of(cmu, joint_index(cmu, "LeftLeg"))
    assert (x, y) == (pytest.approx(W / 2, abs=0.01), pytest.approx(H / 2, abs=0.01))


def _track_pixels(viewer, joint, steps):
    out = []
    for _ in range(steps):
        assert viewer.tick(STEP) == 1
        x, y, _ = pixel_of(viewer, joint)
        out.append((x, y))
    return np.array(out)


def _moving_camera(mode_presses, name, steps, follow_seconds=None):
    viewer = make(CMU)
    try:
        if follow_seconds is not None:
            viewer.camera.follow_seconds = follow_seconds
        viewer.playback().seconds = 3.0
        viewer.select_joint(name)
        for _ in range(mode_presses):
            press(viewer, "C")
        viewer.tick(STEP)
        mode = viewer.camera.mode
        pixels = _track_pixels(viewer, joint_index(viewer, name), steps)
        return mode, np.hypot(*(pixels - pixels[0]).T).max()
    finally:
        viewer.close()


@pytest.mark.parametrize("name", ["Hips", "LeftHand"])
def test_follow_keeps_the_selected_joint_still_on_screen(name):
    """Two seconds of the clip (jumps forward): in fly mode the joint moves
    tens of pixels; a rigid follow camera (no smoothing) keeps it within a
    few pixels (the one-step lag: the points are taken before each step)."""
    mode, fly = _moving_camera(0, name, 240)
    assert mode == "fly" and fly > 20
    mode, follow = _moving_camera(2, name, 240, follow_seconds=0.0)
    assert mode == "follow" and follow < 4, follow


def test_smoothed_follow_stays_near_the_joint_while_fly_loses_it():
    mode, fly = _moving_camera(0, "Hips", 1200)
    assert mode == "fly" and fly > 50
    mode, follow = _moving_camera(2, "Hips", 1200)            # default 0.15 s smoothing
    assert mode == "follow" and follow < 0.4 * fly, (follow, fly)


# --- trail --------------------------------------------------------------------------------

def test_the_trail_passes_through_the_joint_now_and_fades_to_its_ends(cmu):
    cmu.select_joint("LeftHand")
    assert cmu.ui.trail_shown
    pause_at(cmu, 6.5)
    points, alpha = cmu.ui.trail()
    n = len(points)
    middle = n // 2
    assert n % 2 == 1 and points.shape == (n, 3) and alpha.shape == (n,)
    assert np.allclose(points[middle], cmu.ui.selected_world(), atol=1e-4)
    assert alpha[middle] == 1.0 and alpha[0] == pytest.approx(0.0) and alpha[-1] == pytest.approx(0.0)
    assert np.all(np.diff(alpha[:middle + 1]) > 0) and np.all(np.diff(alpha[middle:]) < 0)
    assert np.ptp(points, axis=0).max() > 1.0       # a real path, not one point repeated
    # one second later the trail's middle is where the joint then is, and its past
    # half covers the old now
    pause_at(cmu, 7.5)
    later, _ = cmu.ui.trail()
    assert np.allclose(later[middle], cmu.ui.selected_world(), atol=1e-4)
    assert np.allclose(later[0], points[middle], atol=1e-4)


def test_the_trail_follows_the_playing_character(cmu):
    cmu.select_joint("RightFoot")
    for _ in range(37):
        cmu.tick(STEP)
    points, _ = cmu.ui.trail()
    assert np.allclose(points[len(points) // 2], cmu.ui.selected_world(), atol=1e-4)


def test_in_place_trail_is_relative_to_the_root(cmu):
    cmu.select_joint("LeftHand")
    pause_at(cmu, 8.0)
    free, _ = cmu.ui.trail()
    free = free.copy()
    press(cmu, "Y", dt=0.0)
    assert cmu.world.store.in_place
    points, _ = cmu.ui.trail()
    middle = len(points) // 2
    assert np.allclose(points[middle], cmu.ui.selected_world(), atol=1e-4)   # the in-place pose
    assert np.allclose(points[middle], free[middle], atol=1e-3)    # switching on moves nothing...
    assert not np.allclose(points[0], free[0], atol=1.0)            # ...but the path is relative
    assert np.allclose(points[:, 1], free[:, 1])    # only horizontal motion is removed
    press(cmu, "CTRL+UP", "CTRL+UP", "CTRL+UP", "CTRL+UP", "CTRL+UP", "CTRL+UP", "CTRL+UP", dt=0.0)
    assert selected_name(cmu) == "Hips"
    roots, _ = cmu.ui.trail()                       # the root's own trail: on the spot
    assert np.ptp(roots[:, [0, 2]], axis=0).max() < 1e-5
    assert np.ptp(roots[:, 1]) > 0.1                # it still jumps up and down


# --- flips --------------------------------------------------------------------------------

def test_flipping_joints_near_a_flip_and_none_far_from_every_flip(cmu):
    table = diagnostics.model_flips(cmu.model)[0]
    joint = joint_index(cmu, "LeftForeArm")
    times = table.times[(table.joints == joint) & (table.times > 1.0)]
    assert len(times)
    flip = float(times[0])
    pause_at(cmu, flip + 0.04)
    assert joint in cmu.ui.flipping_joints()
    pause_at(cmu, flip - 0.04)
    assert joint in cmu.ui.flipping_joints()
    own = table.times[table.joints == joint]
    away = flip - 0.25
    assert np.abs(own - away).min() > viewer_ui.FLIP_HIGHLIGHT_SECONDS + 0.05
    pause_at(cmu, away)
    assert joint not in cmu.ui.flipping_joints()
    # far from any flip of any joint: nothing lit
    quiet = 3.0
    assert np.abs(table.times - quiet).min() > 1.0
    pause_at(cmu, quiet)
    assert cmu.ui.flipping_joints().size == 0
    press(cmu, "P", dt=0.0)                         # the rest pose has no flips
    assert cmu.playback().rest and cmu.ui.flipping_joints().size == 0


# --- select_joint --------------------------------------------------------------------------

def test_selecting_an_unknown_joint_reports_it_and_keeps_running(cmu):
    cmu.select_joint("Head")
    cmu.select_joint("NoSuchJoint")
    assert cmu.status.startswith("error") and "'NoSuchJoint'" in cmu.status
    assert selected_name(cmu) == "Head"             # the selection is kept
    playback = cmu.playback()
    start = playback.seconds
    for _ in range(10):
        assert cmu.tick(STEP) == 1
    assert playback.playing and playback.seconds == pytest.approx(start + 10 * STEP)
    assert "NoSuchJoint" in cmu.status              # still shown (until dismissed)


def test_select_at_start_shows_the_joint_with_inspector_and_trail():
    viewer = make(CMU, select="LeftHand")
    try:
        assert selected_name(viewer) == "LeftHand"
        assert viewer.ui.inspector_shown and viewer.ui.trail_shown and viewer.ui.user_selected
        viewer.step_once(0.0)
        assert np.allclose(viewer.camera.focus_point, viewer.ui.selected_world())
    finally:
        viewer.close()


def test_an_unknown_joint_given_at_start_is_reported():
    viewer = Viewer(CMU, select="NoSuchJoint")             # as the window starts it (background load)
    try:
        viewer._future.result(timeout=60)
        viewer.tick(0.0)
        assert viewer.character is not None
        assert "NoSuchJoint" in viewer.status and "NoSuchJoint" in str(viewer.error)
        assert "previous model" not in viewer.status
    finally:
        viewer.close()


def test_the_trail_is_not_drawn_across_the_loop_wrap(cmu):
    """Near the end of a looping clip the trail's samples wrap to the start:
    that segment is left out, so no streak crosses the scene."""
    cmu.select_joint("Hips")
    playback = cmu.playback()
    playback.playing = False
    playback.seconds = playback.duration - 0.3
    cmu.step_once(0.0)
    points, _ = cmu.ui.trail()
    past, keep = cmu.ui.trail_style()
    lengths = np.linalg.norm(np.diff(points, axis=0), axis=1)
    assert keep.sum() == len(keep) - 1                      # exactly the wrap is left out
    assert lengths[~keep].max() > 10 * lengths[keep].max()  # and it was the streak
    assert past[:len(past) // 2].all() and not past[len(past) // 2 + 1:].any()
    playback.speed = -1.0                          # backwards: where it was is later clip time
    assert cmu.ui.trail_style()[0][-1] and not cmu.ui.trail_style()[0][0]


def test_select_applies_to_the_first_model_only():
    viewer = Viewer(CMU, synchronous=True, select="LeftHand")
    try:
        assert viewer.ui.user_selected and viewer.error is None
        viewer.open(os.path.join(ROOT, "assets", "models", "Boxing_Toes.bvh"))
        viewer._future.result(timeout=60)
        viewer.tick(0.0)
        assert viewer.error is None and "error" not in viewer.status
        assert not viewer.ui.user_selected and viewer.overlays.selected == 0
    finally:
        viewer.close()


def test_characters_added_later_play_the_clip_shown():
    viewer = Viewer(model_path(MAN), synchronous=True)
    try:
        viewer.ui.set_size(800, 600)
        viewer.ui.choose_clip(1)
        viewer.step_once(1 / 120)
        viewer.input.press("PERIOD")
        viewer.tick(1 / 60)
        group = next(iter(viewer.world.store))
        assert group.count == 11 and np.all(group.clip == 1)
    finally:
        viewer.close()
