"""``--screenshot OUT.png``: render one frame offscreen (pyglet headless,
EGL, no display needed) and write it as PNG."""
from __future__ import annotations

from game.core.errors import DisplayError, OutputError


def _headless_pyglet():
    import pyglet
    pyglet.options["headless"] = True
    pyglet.options["shadow_window"] = False
    import pyglet.window  # noqa: F401  (after the options)
    return pyglet


def offscreen_window(width: int, height: int):
    """A hidden headless window with a depth buffer, or DisplayError with the reason."""
    pyglet = _headless_pyglet()
    try:
        config = pyglet.gl.Config(double_buffer=True, depth_size=24, red_size=8, green_size=8,
                                  blue_size=8, alpha_size=8)
        return pyglet.window.Window(width, height, visible=False, config=config)
    except Exception as exc:
        raise DisplayError("OpenGL", f"cannot create an offscreen OpenGL context through EGL ({exc}); "
                         "install Mesa's EGL and software driver: apt-get install libegl1 "
                         "libegl-mesa0 libgl1-mesa-dri") from exc


def save_color_buffer(out: str) -> None:
    import pyglet
    try:
        pyglet.image.get_buffer_manager().get_color_buffer().get_image_data().save(out)
    except OSError as exc:
        raise OutputError(out, f"cannot write the screenshot ({exc.strerror})") from exc


def screenshot(path: str, out: str, seconds: float, size: tuple[int, int], clip_key=None,
               crowd: int = 1, select: str | None = None, inspector: bool = False,
               **options) -> None:
    """Render ``path`` at ``seconds`` of its clip (paused, clamped) into
    ``out``, with the timeline (and, for ``select``, that joint's inspector
    and motion trail; for ``inspector``, the inspector panel; ``options``
    such as ``ghosts`` and ``curves`` go to the Viewer)."""
    window = offscreen_window(*size)
    from game.app.viewer import Viewer
    from systems.render.render import RenderSystem
    viewer = Viewer(path, clip_key, synchronous=True, crowd=crowd, select=select, inspector=inspector,
                    **options)
    try:
        if viewer.error:
            raise viewer.error
        renderer = RenderSystem(viewer.world.store, window)
        playback = viewer.playback()
        playback.playing = False
        playback.seconds = min(max(seconds, 0.0), playback.duration)
        viewer.step_once(0.0)
        viewer.fps = None                 # the HUD says "offscreen", not "FPS -"
        window.switch_to()
        renderer.draw(*window.get_framebuffer_size(), viewer.hud_text(), viewer.status, viewer.ui,
                      viewer.profile_text())
        save_color_buffer(out)
    finally:
        viewer.close()
        window.close()
