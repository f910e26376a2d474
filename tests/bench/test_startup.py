"""``python -m game.bench startup``: its reading of the trace, and one real
start of the window (main.py under Xvfb, as the benchmark does it, on the
caches as they are): the trace comes in order.  No timing is asserted."""
import os

import pytest

from game.bench import startup

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BOXING = os.path.join(ROOT, "assets", "models", "Boxing_Toes.bvh")


def test_trace_lines_are_read():
    assert startup.parse("startup-trace: window shown 1797436977.420585\n") == {
        "window shown": 1797436977.420585}
    assert startup.parse("startup-trace: first animated frame 12.5") == {"first animated frame": 12.5}
    assert startup.parse("startup-trace: longest frame interval 139.9 median 33.7\n") == {
        "longest frame interval": 139.9, "median frame interval": 33.7}
    assert startup.parse("main.py: error: something") == {}


@pytest.mark.parametrize("mode", startup.MODES)
def test_the_real_window_starts_and_reports(mode):
    display, server = startup.start_display()
    try:
        env = dict(os.environ, DISPLAY=display, VIEWER_STARTUP_TRACE="1")
        found = startup.run_once(BOXING, mode, env, timeout=240)
    finally:
        startup.stop_display(server)
    assert 0 < found["window shown"] <= found["first animated frame"] <= found["kernels ready"]
    assert found["median frame interval"] <= found["longest frame interval"]
