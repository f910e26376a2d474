"""The viewer's start: its kernel modes (numpy at once, kernels in the
background, the HUD saying so; the old "wait"), VIEWER_KERNELS, and the
start-up trace (game/app/startup_trace.py) that the benchmark reads.
The kernels' ready state is driven directly; trace clocks are given."""
import io
import os
from types import SimpleNamespace

import numpy as np
import pytest

from game.anim import backend, warm
from game.app import startup_trace
from game.app.viewer import Viewer, window_kernels
from game.core.errors import ViewerError

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BOXING = os.path.join(ROOT, "assets", "models", "Boxing_Toes.bvh")


@pytest.fixture
def switch():
    """The switch off (numpy) and no background job, at the start and the end."""
    warm.reset()
    yield backend
    warm.reset()


def test_the_window_animates_with_numpy_and_says_the_kernels_compile(switch):
    switch.begin()                           # a background job "runs": the viewer starts none
    viewer = Viewer(BOXING, synchronous=True, kernels="background")
    try:
        assert viewer.character is not None and viewer.world.reference is None
        assert backend.COMPILING_NOTE in viewer.hud_text().splitlines()
        viewer.tick(1 / 60)
        numpy_pose = next(iter(viewer.world.store)).world.copy()
        assert np.all(np.isfinite(numpy_pose)) and viewer.playback().seconds > 0
        warm.load()                          # the job is done: the same world runs the kernels
        assert backend.COMPILING_NOTE not in viewer.hud_text()
        assert backend.kernels_for(viewer.world.reference) is backend.require()
    finally:
        viewer.close()


def test_the_hud_says_when_the_kernels_failed(switch):
    switch.begin()
    switch.fail("RuntimeError: no compiler")
    viewer = Viewer(BOXING, synchronous=True, kernels="background")
    try:
        assert backend.FAILED_NOTE in viewer.hud_text().splitlines()
    finally:
        viewer.close()


def test_wait_shows_the_model_with_the_kernels_ready(switch):
    viewer = Viewer(BOXING, synchronous=True, kernels="wait")
    try:
        assert switch.ready() and viewer.character is not None
        assert backend.COMPILING_NOTE not in viewer.hud_text()
    finally:
        viewer.close()


def test_the_default_viewer_keeps_the_compiled_kernels(switch):
    viewer = Viewer(BOXING, synchronous=True)
    try:
        assert viewer.world.reference is False and switch.status() == backend.IDLE
    finally:
        viewer.close()


def test_viewer_kernels_comes_from_the_environment():
    assert window_kernels({}) == "background"
    assert window_kernels({"VIEWER_KERNELS": "wait"}) == "wait"
    with pytest.raises(ViewerError, match=r"^VIEWER_KERNELS: 'soon' is not one of: background, wait$"):
        window_kernels({"VIEWER_KERNELS": "soon"})
    with pytest.raises(ValueError, match="kernels"):
        Viewer(BOXING, synchronous=True, kernels="soon")


def test_the_trace_prints_each_event_once_in_order():
    now = [100.0]
    out = io.StringIO()
    trace = startup_trace.StartupTrace(out, clock=lambda: now[0], wall=lambda: 1000.0 + now[0])
    playback = SimpleNamespace(seconds=0.0)

    def frame(seconds, ready, later=0.05):
        now[0] += later
        if playback is not None:
            playback.seconds = seconds
        trace.frame(playback, ready)

    trace.frame(None, False)                              # loading: the window is up
    frame(0.0, False)                                     # the model, not moved yet
    frame(0.02, False, later=0.25)                        # first animated frame
    frame(0.04, False, later=0.30)                        # a long frame on numpy
    frame(0.06, True)                                     # the switch
    for k in range(int(startup_trace.AFTER_SWITCH / 0.05) + 1):
        frame(0.08 + 0.02 * k, True)
    lines = out.getvalue().splitlines()
    assert lines == ["startup-trace: window shown 1100.000000",
                     "startup-trace: first animated frame 1100.300000",
                     "startup-trace: kernels ready 1100.650000",
                     "startup-trace: longest frame interval 300.0 median 50.0"]
    assert startup_trace.enabled({"VIEWER_STARTUP_TRACE": "1"}) and not startup_trace.enabled({})
