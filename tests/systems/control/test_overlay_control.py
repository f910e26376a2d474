"""Overlay control (systems/control/overlay_control.py): K (the weights view)
needs a selected joint: without one it does nothing but say so in the HUD
(issue 12: it used to colour by joint 0 silently); F3 flips the profiling
overlay, off by default; PageUp / PageDown walk to a joint and select it."""
import os

import esper
import pytest

from components.view.input_state import InputState
from components.view.overlays import Overlays
from game.ui import bindings
from systems.control import overlay_control

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
CMU = os.path.join(ROOT, "assets", "models", "01_01.bvh")
K = bindings.key_for("overlay.weights")
F3 = bindings.key_for("overlay.profile")


def test_k_without_a_selection_leaves_the_weights_off_and_says_why():
    overlays = Overlays()
    assert not overlays.has_selection and overlays.notice == ""
    assert overlay_control.toggle(overlays, K) is True           # taken: it did answer
    assert not overlays.weights and overlays.notice == overlay_control.NEEDS_SELECTION
    assert overlays.notice.startswith("K: select a joint first")
    assert overlays.selected == 0                                 # no joint picked for the user


def test_k_with_a_selection_flips_the_weights_and_switching_off_always_works():
    overlays = Overlays(has_selection=True, notice="old")
    overlay_control.toggle(overlays, K)
    assert overlays.weights and overlays.notice == ""
    overlays.has_selection = False                                # deselected while shown
    overlay_control.toggle(overlays, K)
    assert not overlays.weights and overlays.notice == ""


def test_walking_the_selection_selects_and_clears_the_notice():
    overlays = Overlays(notice=overlay_control.NEEDS_SELECTION)
    overlay_control.toggle(overlays, bindings.key_for("select.next"))
    assert overlays.selected == 1 and overlays.has_selection and overlays.notice == ""
    overlay_control.toggle(overlays, K)
    assert overlays.weights


def test_f3_flips_the_profiling_overlay_off_by_default():
    overlays = Overlays()
    assert not overlays.profile
    overlay_control.toggle(overlays, F3)
    assert overlays.profile
    overlay_control.toggle(overlays, F3)
    assert not overlays.profile


def test_the_system_applies_the_presses_in_order():
    esper.switch_world("overlay_control_test")
    try:
        overlays, state = Overlays(), InputState()
        esper.create_entity(overlays, state)
        esper.add_processor(overlay_control.OverlayControlSystem())
        state.press(K)
        state.press(bindings.key_for("select.next"))
        state.press(K)
        esper.process(0.0)
        assert overlays.weights and overlays.has_selection and overlays.notice == ""
    finally:
        esper.switch_world("default")
        esper.delete_world("overlay_control_test")


@pytest.fixture
def viewer():
    from game.app.viewer import Viewer
    v = Viewer(CMU, synchronous=True)
    v.ui.set_size(800, 600)
    yield v
    v.close()


def test_k_on_the_viewer_without_a_selection_does_nothing_and_the_hud_says_so(viewer):
    viewer.input.press(K)
    viewer.step_once(0.0)
    assert not viewer.overlays.weights and not viewer.ui.user_selected
    assert overlay_control.NEEDS_SELECTION in viewer.hud_text().split("\n")
    viewer.select_joint("Head")                                   # a selection clears the notice
    assert overlay_control.NEEDS_SELECTION not in viewer.hud_text()
    viewer.input.press(K)
    viewer.step_once(0.0)
    assert viewer.overlays.weights and "selected joint: Head" in viewer.hud_text()
