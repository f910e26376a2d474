"""InputState recording (keys with Ctrl, drags, wheel, clicks).

Positions are framebuffer pixels, deltas window pixels (see the
components/view/input_state.py docstring); the window's handlers that feed
it are tested in tests/app/test_window.py.
"""
import math

from components.view.input_state import CLICK_SLOP_PIXELS, InputState, bare_key, key_with_modifiers

# --- keys -------------------------------------------------------------------

def test_key_with_modifiers():
    assert key_with_modifiers("UP", False) == "UP"
    assert key_with_modifiers("UP", True) == "CTRL+UP"
    assert key_with_modifiers("SHIFT", True) == "SHIFT"
    assert key_with_modifiers("CTRL+UP", True) == "CTRL+UP"
    assert bare_key("CTRL+UP") == "UP" and bare_key("UP") == "UP"


def test_release_frees_both_names():
    state = InputState()
    state.press("CTRL+UP")
    state.press("W")
    state.release("UP")                 # Ctrl was let go first
    assert state.held == {"W"} and state.pressed == ["CTRL+UP", "W"]
    state.press("UP")
    state.release("CTRL+UP")
    assert state.held == {"W"}


# --- mouse ------------------------------------------------------------------

def test_left_click_within_the_slop_records_the_press_position_and_no_orbit():
    state = InputState()
    state.mouse_press("LEFT", 100.0, 50.0)
    assert state.orbit_active
    state.mouse_drag({"LEFT"}, 102.0, 51.0, 2.0, 1.0)
    state.mouse_drag({"LEFT"}, 101.0, 52.0, -1.0, 1.0)      # 2.24 + 1.41 px travelled
    state.mouse_release("LEFT", 101.0, 52.0)
    assert state.clicks == [(100.0, 50.0)]
    assert (state.orbit_dx, state.orbit_dy, state.orbit_active) == (0.0, 0.0, False)


def test_left_drag_past_the_slop_orbits_by_all_of_it_and_is_no_click():
    state = InputState()
    state.mouse_press("LEFT", 10.0, 10.0)
    state.mouse_drag({"LEFT"}, 13.0, 10.0, 3.0, 0.0)
    assert state.orbit_dx == 0.0                             # held back
    state.mouse_drag({"LEFT"}, 16.0, 12.0, 3.0, 2.0)        # past 4 px: delivered with the held-back part
    assert (state.orbit_dx, state.orbit_dy) == (6.0, 2.0)
    state.mouse_drag({"LEFT"}, 15.0, 12.0, -1.0, 0.0)
    state.mouse_release("LEFT", 15.0, 12.0)
    assert (state.orbit_dx, state.orbit_dy) == (5.0, 2.0)
    assert state.clicks == []
    assert CLICK_SLOP_PIXELS == 4.0


def test_a_drag_that_comes_back_is_still_a_drag():
    state = InputState()
    state.mouse_press("LEFT", 0.0, 0.0)
    state.mouse_drag({"LEFT"}, 5.0, 0.0, 5.0, 0.0)
    state.mouse_drag({"LEFT"}, 0.0, 0.0, -5.0, 0.0)
    state.mouse_release("LEFT", 0.0, 0.0)
    assert state.clicks == [] and state.orbit_dx == 0.0


def test_middle_and_right_drags():
    state = InputState()
    state.mouse_press("MIDDLE", 0, 0)
    state.mouse_press("RIGHT", 0, 0)
    state.mouse_drag({"MIDDLE", "RIGHT"}, 3, 4, 3.0, 4.0)
    state.mouse_drag({"MIDDLE"}, 5, 4, 2.0, 0.0)
    assert (state.pan_dx, state.pan_dy, state.look_dx, state.look_dy) == (5.0, 4.0, 3.0, 4.0)
    state.mouse_release("MIDDLE", 5, 4)
    state.mouse_release("RIGHT", 5, 4)
    assert not (state.pan_active or state.look_active)
    assert state.clicks == [] and state.orbit_dx == 0.0


def test_drags_without_their_press_are_ignored():
    state = InputState()
    state.mouse_drag({"LEFT", "MIDDLE", "RIGHT"}, 9, 9, 30.0, 30.0)      # e.g. the press went to the UI
    state.mouse_drag({"LEFT"}, 9, 9, math.nan, 1.0)
    assert (state.orbit_dx, state.pan_dx, state.look_dx) == (0.0, 0.0, 0.0)
    assert (state.mouse_x, state.mouse_y) == (9.0, 9.0)


def test_scroll_and_mouse_position():
    state = InputState()
    assert state.mouse_x is None and state.mouse_y is None
    state.scroll(1.0)
    state.scroll(2.5)
    state.scroll(math.inf)
    state.mouse_motion(12, 34)
    assert state.scroll_y == 3.5 and (state.mouse_x, state.mouse_y) == (12.0, 34.0)


def busy_state():
    state = InputState()
    state.press("W")
    state.mouse_press("MIDDLE", 0, 0)
    state.mouse_press("RIGHT", 0, 0)
    state.mouse_drag({"MIDDLE", "RIGHT"}, 1, 1, 1.0, 1.0)
    state.mouse_press("LEFT", 7, 8)
    state.mouse_release("LEFT", 7, 8)                # a click
    state.mouse_press("LEFT", 0, 0)
    state.mouse_drag({"LEFT"}, 9, 0, 9.0, 0.0)
    state.scroll(2.0)
    return state


def test_end_step_clears_the_events_but_not_what_is_held():
    state = busy_state()
    state.end_step()
    assert (state.pressed, state.clicks, state.scroll_y) == ([], [], 0.0)
    assert (state.look_dx, state.look_dy, state.orbit_dx, state.orbit_dy, state.pan_dx, state.pan_dy) == (0,) * 6
    assert state.held == {"W"} and state.orbit_active and state.pan_active and state.look_active
    state.mouse_drag({"LEFT"}, 10, 0, 1.0, 0.0)      # the drag goes on
    assert state.orbit_dx == 1.0


def test_release_all_forgets_buttons_but_keeps_finished_events():
    state = busy_state()
    state.mouse_press("LEFT", 3, 3)                  # pending click candidate
    state.release_all()
    assert state.held == set() and not (state.orbit_active or state.pan_active or state.look_active)
    assert (state.look_dx, state.orbit_dx, state.pan_dx) == (0, 0, 0)
    assert state.clicks == [(7.0, 8.0)] and state.scroll_y == 2.0 and state.pressed == ["W"]
    state.mouse_release("LEFT", 3, 3)               # the release after focus came back: no click
    assert state.clicks == [(7.0, 8.0)]
