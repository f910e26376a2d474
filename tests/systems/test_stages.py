"""Named stages: every system declares one; a step runs them in stage order."""
import esper
import pytest

from components.view.input_state import InputState
from systems import stages
from systems.animation.animation import AnimationSystem
from systems.animation.hierarchy import HierarchySystem
from systems.animation.root_motion import RootMotionSystem
from systems.control.camera_control import CameraControlSystem
from systems.control.overlay_control import OverlayControlSystem
from systems.control.playback_control import PlaybackControlSystem
from systems.control.ui_input import UiInputSystem


def test_every_system_declares_a_known_stage():
    for system in (UiInputSystem, CameraControlSystem, OverlayControlSystem, PlaybackControlSystem,
                   AnimationSystem, HierarchySystem, RootMotionSystem):
        assert system.STAGE in stages.STEP_ORDER, system


def test_the_render_stage_is_not_part_of_a_step(world):
    from types import SimpleNamespace
    with pytest.raises(ValueError, match="unknown stage 'render'"):
        world.add_system(SimpleNamespace(STAGE=stages.RENDER, process=lambda dt: None))


def test_a_step_runs_stage_by_stage_whatever_the_order_added(world):
    world.add_system(RootMotionSystem(world.store, InputState()))      # added before control
    world.add_system(PlaybackControlSystem(InputState()))
    world.add_system(CameraControlSystem())
    assert world.system_order() == ["PlaybackControlSystem", "CameraControlSystem", "AnimationSystem",
                                    "HierarchySystem", "RootMotionSystem"]   # control in the order added


def test_an_unknown_stage_is_refused(world):
    class Stray(esper.Processor):
        STAGE = "sometime"

        def process(self, dt):
            pass
    with pytest.raises(ValueError, match="Stray: unknown stage 'sometime'"):
        world.add_system(Stray())


def test_a_timed_step_records_every_system_by_name(world):
    ran = []

    class Probe(esper.Processor):
        STAGE = stages.AFTER_PROPAGATION

        def process(self, dt):
            ran.append(dt)
    world.add_system(Probe())
    timings = {}
    world.step(0.5, timings)
    world.step(0.5, timings)
    assert ran == [0.5, 0.5]
    assert set(timings) == {"Animation", "Hierarchy", "Probe"}
    assert all(seconds >= 0.0 for seconds in timings.values())
    world.step(0.25)                          # untimed: nothing recorded
    assert ran[-1] == 0.25 and len(timings) == 3
