"""Playback control system: keys -> playback state of every character.

Model used here: two joints, j0 root at rest [5, 0, 0], j1 child [0, 1, 0].
Clips (translation of j0 along x):

    0 "quarter"  1.0 s, 4 ticks/s  -> frames 0.25 s (0, .25, .5, .75, 1.0); x = 4 t
    1 "odd"      0.9 s, 4 ticks/s  -> frames 0.25 s, last frame 0.75; x = 9
    2 "walk"     2.0 s, 25 ticks/s -> frames 0.04 s; x = t

Clip 3 (``library.clip_count``) is the rest pose.  Frames of 0.25 s are exact
binary fractions, so those times compare with ``==``.
"""
import esper
import numpy as np
import pytest

from components.character.playback import Playback
from components.view.input_state import InputState
from game.anim import frame_grid
from game.anim.frame_grid import frame_number
from game.core.model import Clip
from systems import stages
from systems.control import playback_control
from systems.control.playback_control import PlaybackControlSystem, RestMemory

import builders


def clip(duration, tps, translation, name):
    return Clip(name=name, duration=duration, ticks_per_second=float(tps),
                ticks_per_second_defaulted=False,
                translation=builders.tracks(translation, 3),
                rotation=builders.tracks({}, 4), scale=builders.tracks({}, 1))


def make_model(clips=3):
    skel = builders.skeleton([-1, 0], [[5, 0, 0], [0, 1, 0]])
    all_clips = [
        clip(1.0, 4, {0: ([0.0, 1.0], [[0, 0, 0], [4, 0, 0]])}, "quarter"),
        clip(0.9, 4, {0: ([0.0], [[9, 0, 0]])}, "odd"),
        builders.clip(2.0, name="walk", translation={0: ([0.0, 2.0], [[0, 0, 0], [2, 0, 0]])}),
    ]
    return builders.model(skel, all_clips[:clips])


def spawn(world, model=None, clip=0, seconds=0.0, speed=1.0, loop=True, playing=True):
    entity = world.spawn(model or make_model(), clip=clip, seconds=seconds, speed=speed, loop=loop)
    playback = esper.component_for_entity(entity, Playback)
    playback.playing = playing
    return entity, playback


def press(world, *keys):
    """Run the control system alone on ``keys``; return its input."""
    world.activate()
    state = InputState(pressed=list(keys))
    PlaybackControlSystem(state).process(0.0)
    return state


def with_control(world):
    """Add a control system to the world's systems; return its input."""
    state = InputState()
    world.add_system(PlaybackControlSystem(state))
    return state


def root_x(playback):
    group = playback.slot.group
    return float(group.local_t[playback.slot.row, 0, 0])


# --- frame numbers ---------------------------------------------------------

@pytest.mark.parametrize("seconds, frame_seconds, expected", [
    (0.0, 0.04, 0),
    (0.30000000000000004, 0.1, 3),
    (0.3, 0.1, 3),
    (0.7, 0.1, 7),               # 0.7 / 0.1 = 6.999999999999999
    (0.12, 0.04, 3),
    (0.13, 0.04, 3),             # 3.25: nearest
    (0.15, 0.04, 4),             # 3.75: nearest
    (0.02, 0.04, 1),             # halves round up (not to even)
    (0.06, 0.04, 2),
    (2.0, 0.04, 50),
    (0.75, 0.25, 3),
    (1.0, 0.0, 0),               # no frame interval
])
def test_frame_number(seconds, frame_seconds, expected):
    assert frame_number(seconds, frame_seconds) == expected
    assert type(frame_number(seconds, frame_seconds)) is int


def test_library_frame_seconds_of_the_test_model():
    library = animation_library()
    assert library.frame_seconds[:3].tolist() == [0.25, 0.25, 1 / 25]
    assert library.clip_count == 3


def animation_library():
    from game.anim.clip_library import ClipLibrary
    return ClipLibrary(make_model())


# --- SPACE -----------------------------------------------------------------

def test_space_toggles_playing(world):
    _, playback = spawn(world, seconds=0.5)
    press(world, "SPACE")
    assert playback.playing is False
    press(world, "SPACE")
    assert playback.playing is True


def test_space_pause_stops_time_in_the_same_step(world):
    _, playback = spawn(world, seconds=0.5)
    state = with_control(world)
    state.pressed[:] = ["SPACE"]
    world.step(0.25)
    assert playback.playing is False and playback.seconds == 0.5
    state.pressed[:] = ["SPACE"]
    world.step(0.25)
    assert playback.playing is True and playback.seconds == 0.75


# --- LEFT / RIGHT ----------------------------------------------------------

@pytest.mark.parametrize("clip, start, keys, expected", [
    (0, 0.0, ["RIGHT"], 0.25),
    (0, 0.25, ["LEFT"], 0.0),
    (0, 0.0, ["RIGHT"] * 4, 1.0),          # the last frame is the duration itself
    (0, 0.0, ["RIGHT"] * 5, 0.0),          # forward from the last frame wraps to 0
    (0, 0.0, ["LEFT"], 1.0),               # back from 0 wraps to the last frame
    (0, 0.0, ["LEFT", "LEFT"], 0.75),
    (0, 0.3, ["RIGHT"], 0.5),              # between frames: to the next grid frame
    (0, 0.3, ["LEFT"], 0.25),              # ... or the previous one
    (1, 0.0, ["LEFT"], 0.75),              # 0.9 s: last frame <= duration is 0.75
    (1, 0.75, ["RIGHT"], 0.0),
    (1, 0.9, ["RIGHT"], 0.0),              # at the (off-grid) duration: wraps
    (1, 0.9, ["LEFT"], 0.75),
])
def test_frame_step_loop_mode_wraps(world, clip, start, keys, expected):
    _, playback = spawn(world, clip=clip, seconds=start, playing=False)
    press(world, *keys)
    assert playback.seconds == expected
    assert playback.playing is False and playback.clip == clip


@pytest.mark.parametrize("clip, start, keys, expected", [
    (0, 0.75, ["RIGHT"], 1.0),
    (0, 1.0, ["RIGHT"], 1.0),              # clamped at the end
    (0, 0.0, ["LEFT"], 0.0),               # and at the start
    (1, 0.75, ["RIGHT"], 0.9),             # beyond the last grid frame: the duration
    (1, 0.75, ["RIGHT", "RIGHT"], 0.9),
    (1, 0.9, ["LEFT"], 0.75),
    (1, 0.25, ["LEFT", "LEFT", "LEFT"], 0.0),
])
def test_frame_step_clamp_mode_clamps(world, clip, start, keys, expected):
    _, playback = spawn(world, clip=clip, seconds=start, loop=False, playing=False)
    press(world, *keys)
    assert playback.seconds == expected


def test_frame_step_uses_the_clip_frame_interval(world):
    _, playback = spawn(world, clip=2, seconds=0.0, playing=False)
    press(world, "RIGHT")
    assert playback.seconds == pytest.approx(0.04, abs=1e-15)
    press(world, "RIGHT", "RIGHT")
    assert playback.seconds == pytest.approx(0.12, abs=1e-15)
    assert frame_number(playback.seconds, 0.04) == 3
    press(world, "HOME", "LEFT")
    assert playback.seconds == 2.0             # 50 * 0.04, never past the duration
    press(world, "LEFT")
    assert playback.seconds == pytest.approx(1.96, abs=1e-12)
    press(world, "RIGHT", "RIGHT")
    assert playback.seconds == 0.0


def test_frame_step_many_frames_stays_on_the_grid(world):
    _, playback = spawn(world, clip=2, seconds=0.0, playing=False)
    press(world, *["RIGHT"] * 37)
    assert frame_number(playback.seconds, 0.04) == 37
    assert playback.seconds == pytest.approx(37 * 0.04, abs=1e-12)
    press(world, *["LEFT"] * 40)               # past 0: wraps to frame 50, then 49, 48
    assert frame_number(playback.seconds, 0.04) == 48


def test_frame_step_ignored_while_playing(world):
    _, playback = spawn(world, seconds=0.5)
    press(world, "RIGHT")
    assert playback.seconds == 0.5
    press(world, "LEFT", "LEFT")
    assert playback.seconds == 0.5
    assert playback.playing is True


def test_frame_step_then_world_step_poses_the_new_frame(world):
    """Control runs before animation: the pose of the step shows the new frame."""
    _, playback = spawn(world, seconds=0.0, playing=False)
    state = with_control(world)
    state.pressed[:] = ["RIGHT"]
    world.step(0.1)
    assert playback.seconds == 0.25
    assert root_x(playback) == pytest.approx(1.0, abs=1e-12)
    state.end_step()
    world.step(0.1)                            # paused: stays
    assert playback.seconds == 0.25


def test_frame_step_on_the_rest_pose_stays_at_zero(world):
    model = make_model()
    _, playback = spawn(world, model, clip=3, playing=False)
    press(world, "RIGHT")
    assert playback.seconds == 0.0
    press(world, "LEFT")
    assert playback.seconds == 0.0


# --- speed -----------------------------------------------------------------

@pytest.mark.parametrize("keys, expected", [
    (["UP"], 1.25),
    (["PLUS"], 1.25),
    (["UP", "PLUS", "UP"], 1.75),
    (["DOWN"], 0.75),
    (["MINUS"], 0.75),
    (["DOWN"] * 4, 0.0),
    (["DOWN"] * 5, -0.25),                 # through zero into reverse
    (["MINUS"] * 8, -1.0),
    (["UP"] * 40, 8.0),                    # clamped
    (["DOWN"] * 80, -8.0),
    (["DOWN"] * 80 + ["UP"], -7.75),
    (["UP", "DOWN"] * 50, 1.0),
])
def test_speed_keys(world, keys, expected):
    _, playback = spawn(world)
    press(world, *keys)
    assert playback.speed == expected


def test_speed_has_no_float_drift_or_negative_zero(world):
    _, playback = spawn(world, speed=0.1)
    press(world, "UP")
    assert playback.speed == 0.25          # off-grid speeds snap to multiples of 0.25
    press(world, "DOWN")
    assert playback.speed == 0.0 and str(playback.speed) == "0.0"
    for _ in range(7):
        press(world, "UP", "UP", "UP", "DOWN", "DOWN", "DOWN", "DOWN")
    assert playback.speed == -1.75
    assert playback.speed * 4 == int(playback.speed * 4)


def test_reverse_speed_moves_time_backwards(world):
    _, playback = spawn(world, seconds=0.5)
    state = with_control(world)
    state.pressed[:] = ["DOWN"] * 5
    world.step(0.4)
    assert playback.speed == -0.25
    assert playback.seconds == pytest.approx(0.4, abs=1e-12)
    assert root_x(playback) == pytest.approx(1.6, abs=1e-12)
    state.end_step()
    world.step(2.0)                        # loop: 0.4 - 0.5 wraps to 0.9
    assert playback.seconds == pytest.approx(0.9, abs=1e-12)


# --- HOME / END ------------------------------------------------------------

def test_home_and_end(world):
    _, playback = spawn(world, seconds=0.5, playing=False)
    press(world, "END")
    assert playback.seconds == 1.0 and playback.playing is False
    press(world, "HOME")
    assert playback.seconds == 0.0 and playback.playing is False


def test_end_while_paused_shows_the_last_frame(world):
    _, playback = spawn(world, seconds=0.5, playing=False)
    state = with_control(world)
    state.pressed[:] = ["END"]
    world.step(0.1)
    assert playback.seconds == 1.0
    assert root_x(playback) == pytest.approx(4.0, abs=1e-12)
    state.end_step()
    world.step(0.1)
    assert playback.seconds == 1.0


def test_end_while_playing_keeps_playing(world):
    _, looping = spawn(world, seconds=0.5)
    model = make_model()
    _, clamped = spawn(world, model, seconds=0.5, loop=False)
    state = with_control(world)
    state.pressed[:] = ["END"]
    world.step(0.1)
    assert looping.playing is True and clamped.playing is True
    assert looping.seconds == pytest.approx(0.1, abs=1e-12)   # loop: wraps to the start
    assert clamped.seconds == 1.0                              # clamp: holds the end


def test_home_while_playing(world):
    _, playback = spawn(world, seconds=0.5)
    state = with_control(world)
    state.pressed[:] = ["HOME"]
    world.step(0.25)
    assert playback.seconds == 0.25 and playback.playing is True


# --- clips -----------------------------------------------------------------

def test_clip_switching_wraps_and_resets_time(world):
    _, playback = spawn(world, seconds=0.5)
    press(world, "BRACKETRIGHT")
    assert (playback.clip, playback.seconds) == (1, 0.0)
    playback.seconds = 0.3
    press(world, "BRACKETRIGHT")
    assert (playback.clip, playback.seconds) == (2, 0.0)
    playback.seconds = 1.5
    press(world, "BRACKETRIGHT")               # wraps over the real clips, skipping rest
    assert (playback.clip, playback.seconds) == (0, 0.0)
    playback.seconds = 0.5
    press(world, "BRACKETLEFT")
    assert (playback.clip, playback.seconds) == (2, 0.0)
    press(world, "BRACKETLEFT", "BRACKETLEFT")
    assert (playback.clip, playback.seconds) == (0, 0.0)
    assert playback.playing is True and playback.loop is True and playback.speed == 1.0


def test_clip_switching_through_the_world(world):
    _, playback = spawn(world, seconds=0.5)
    state = with_control(world)
    state.pressed[:] = ["BRACKETLEFT"]
    world.step(0.5)
    assert playback.clip == 2 and playback.seconds == 0.5
    assert root_x(playback) == pytest.approx(0.5, abs=1e-12)


def test_clip_switching_needs_two_clips(world):
    _, playback = spawn(world, make_model(clips=1), seconds=0.5)
    press(world, "BRACKETRIGHT")
    assert (playback.clip, playback.seconds) == (0, 0.5)
    press(world, "BRACKETLEFT")
    assert (playback.clip, playback.seconds) == (0, 0.5)


def test_two_clips_alternate(world):
    _, playback = spawn(world, make_model(clips=2))
    press(world, "BRACKETRIGHT")
    assert playback.clip == 1
    press(world, "BRACKETRIGHT")
    assert playback.clip == 0
    press(world, "BRACKETLEFT")
    assert playback.clip == 1


# --- L ---------------------------------------------------------------------

def test_l_toggles_loop(world):
    _, playback = spawn(world, seconds=0.75)
    press(world, "L")
    assert playback.loop is False
    press(world, "L")
    assert playback.loop is True


def test_l_makes_the_following_advance_clamp(world):
    _, playback = spawn(world, seconds=0.75)
    state = with_control(world)
    state.pressed[:] = ["L"]
    world.step(0.5)
    assert playback.loop is False and playback.seconds == 1.0
    state.pressed[:] = ["L", "HOME"]
    world.step(0.25)
    state.end_step()
    world.step(1.0)                             # loop again: 0.25 + 1.0 wraps to 0.25
    assert playback.loop is True and playback.seconds == 0.25


# --- P ---------------------------------------------------------------------

def test_p_toggles_the_rest_pose_and_back(world):
    entity, playback = spawn(world, clip=1, seconds=0.5, playing=False)
    library = playback.slot.group.library
    press(world, "P")
    assert playback.clip == library.clip_count == 3
    assert playback.rest is True and playback.seconds == 0.0
    assert esper.try_component(entity, RestMemory) is not None
    press(world, "P")
    assert playback.clip == 1 and playback.rest is False
    assert playback.seconds == 0.5              # the time is restored too
    assert esper.try_component(entity, RestMemory) is None


def test_p_shows_the_rest_pose_through_the_world(world):
    _, playback = spawn(world, clip=0, seconds=0.5)
    state = with_control(world)
    state.pressed[:] = ["P"]
    world.step(0.1)
    assert playback.rest is True and playback.seconds == 0.0
    assert root_x(playback) == pytest.approx(5.0)   # j0's rest translation
    state.pressed[:] = ["P"]
    world.step(0.25)
    assert playback.clip == 0 and playback.seconds == 0.75
    assert root_x(playback) == pytest.approx(3.0, abs=1e-12)


def test_clip_switch_leaves_the_rest_pose(world):
    entity, playback = spawn(world, clip=1, seconds=0.5)
    press(world, "P", "BRACKETRIGHT")           # next after the remembered clip 1
    assert (playback.clip, playback.seconds) == (2, 0.0)
    assert esper.try_component(entity, RestMemory) is None
    press(world, "P", "BRACKETLEFT")            # previous before the remembered clip 2
    assert (playback.clip, playback.seconds) == (1, 0.0)
    press(world, "P", "P")
    assert playback.clip == 1


def test_p_from_a_character_spawned_on_the_rest_pose(world):
    _, playback = spawn(world, clip=3)
    press(world, "P")
    assert (playback.clip, playback.seconds) == (0, 0.0)
    _, other = spawn(world, clip=3)
    press(world, "BRACKETLEFT")                 # no memory: [ goes to the last clip
    assert other.clip == 2


def test_p_on_a_model_without_clips_stays_at_rest(world):
    skel = builders.skeleton([-1], [[1, 2, 3]])
    _, playback = spawn(world, builders.model(skel, []), clip=None)
    assert playback.rest is True
    press(world, "P", "BRACKETRIGHT", "RIGHT", "END")
    assert playback.clip == 0 and playback.rest is True and playback.seconds == 0.0


def test_rest_memory_is_per_character(world):
    model = make_model()
    _, a = spawn(world, model, clip=0, seconds=0.25)
    _, b = spawn(world, model, clip=2, seconds=1.0)
    press(world, "P")
    assert a.clip == 3 and b.clip == 3
    press(world, "P")
    assert (a.clip, a.seconds) == (0, 0.25)
    assert (b.clip, b.seconds) == (2, 1.0)


# --- all characters, order, input ------------------------------------------

def test_every_character_responds(world):
    model = make_model()
    _, a = spawn(world, model, clip=0, seconds=0.5)
    _, b = spawn(world, model, clip=2, seconds=1.5, speed=2.0)
    _, c = spawn(world, make_model(clips=2), clip=1, seconds=0.25)
    press(world, "SPACE", "UP", "END", "L")
    assert [p.playing for p in (a, b, c)] == [False, False, False]
    assert [p.speed for p in (a, b, c)] == [1.25, 2.25, 1.25]
    assert [p.seconds for p in (a, b, c)] == [1.0, 2.0, 0.9]
    assert [p.loop for p in (a, b, c)] == [False, False, False]
    press(world, "BRACKETRIGHT")
    assert [p.clip for p in (a, b, c)] == [1, 0, 0]


@pytest.mark.parametrize("keys, playing, seconds", [
    (["SPACE", "SPACE"], True, 0.5),
    (["SPACE", "RIGHT"], False, 0.75),          # paused first: the step applies
    (["RIGHT", "SPACE"], False, 0.5),           # still playing at RIGHT: ignored
    (["HOME", "END"], True, 1.0),
    (["END", "HOME"], True, 0.0),
    (["SPACE", "END", "LEFT", "LEFT"], False, 0.5),
])
def test_keys_apply_in_order(world, keys, playing, seconds):
    _, playback = spawn(world, seconds=0.5)
    press(world, *keys)
    assert playback.playing is playing and playback.seconds == seconds


def test_input_is_not_cleared_and_unknown_keys_are_ignored(world):
    _, playback = spawn(world, seconds=0.5)
    state = press(world, "A", "F1", "ESCAPE", "SHIFT")
    assert state.pressed == ["A", "F1", "ESCAPE", "SHIFT"]
    assert (playback.clip, playback.seconds, playback.speed, playback.playing, playback.loop) == \
        (0, 0.5, 1.0, True, True)


def test_no_keys_no_change(world):
    _, playback = spawn(world, seconds=0.5)
    state = with_control(world)
    world.step(0.25)
    assert state.pressed == [] and playback.seconds == 0.75 and playback.playing is True


def test_same_presses_each_step_until_the_app_clears_them(world):
    """The system never clears the input: the app calls end_step()."""
    _, playback = spawn(world, seconds=0.5)
    state = with_control(world)
    state.press("UP")
    world.step(0.0)
    world.step(0.0)
    assert playback.speed == 1.5
    state.end_step()
    world.step(0.0)
    assert playback.speed == 1.5


def test_runs_in_the_control_stage_before_animation(world):
    assert PlaybackControlSystem.STAGE == stages.CONTROL
    with_control(world)
    assert world.system_order() == ["PlaybackControlSystem", "AnimationSystem", "HierarchySystem"]


def test_module_does_not_import_pyglet_or_gl():
    source = open(playback_control.__file__).read()
    assert "import pyglet" not in source and "OpenGL" not in source


def test_pure_helpers():
    step = frame_grid.step_frame
    assert step(0.5, 0.25, 1.0, True, +1) == 0.75
    assert step(0.0, 0.25, 0.0, True, +1) == 0.0          # zero-length clip
    assert step(0.0, 0.25, 1.0, False, -1) == 0.0
    assert frame_grid.step_speed(7.9, 0.25) == 8.0
    assert frame_grid.step_speed(-0.25, 0.25) == 0.0
    assert frame_grid.step_speed(0.3, 0.0) == 0.25                 # off the grid: snaps
    assert frame_grid.step_speed(-8.0, -0.25) == -8.0              # clamped
    assert (frame_grid.SPEED_STEP, frame_grid.SPEED_LIMIT) == (0.25, 8.0)
    assert playback_control.SPEED_STEPS == {"playback.faster": 0.25, "playback.slower": -0.25}
    assert np.isclose(step(1.0, 1 / 30, 1.0, True, -1), 29 / 30)
