"""The render tests' offscreen window (pyglet headless through EGL + Mesa)."""
import pytest


@pytest.fixture(scope="module")
def window(request):
    """One hidden offscreen window per test module, ``SIZE`` (width, height)
    of that module; DisplayError with the reason (a test error, not a skip)
    where no GL context can be made."""
    from game.app import screenshot
    win = screenshot.offscreen_window(*request.module.SIZE)
    yield win
    win.close()
