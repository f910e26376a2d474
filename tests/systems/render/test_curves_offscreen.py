"""The curve view drawn offscreen: the panel above the timeline, a selected
joint's curves in their colours, the playhead; the batch is rebuilt only
when the geometry changes."""
import os

import numpy as np
import pytest

SIZE = (640, 360)
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
BVH = os.path.join(ROOT, "assets", "models", "01_01.bvh")


@pytest.fixture(scope="module")
def scene(window):
    from game.io.load import load_model
    from game.ui.curve_view import CurveData, CurveView
    model = load_model(BVH)
    view = CurveView()
    view.install(model)
    view.toggle()
    return model, CurveData(model), view


def _draw(window, draw, layout, frame):
    import pyglet
    from pyglet import gl
    window.switch_to()
    gl.glClearColor(0, 0, 0, 1)
    gl.glClear(gl.GL_COLOR_BUFFER_BIT)
    draw.draw(layout, frame, *SIZE)
    data = pyglet.image.get_buffer_manager().get_color_buffer().get_image_data().get_data("RGBA", SIZE[0] * 4)
    return np.frombuffer(data, np.uint8).reshape(SIZE[1], SIZE[0], 4)[..., :3].astype(int)


def test_curves_are_drawn_in_the_panel_and_cached(window, scene):
    from game.ui.timeline import TimelineLayout
    from systems.render.curves_draw import CurveDraw, rgba
    from systems.render.ui_draw import UiDraw
    model, data, view = scene
    joint = model.skeleton.names.index("LeftUpLeg")
    layout = view.layout(TimelineLayout(*SIZE))
    draw = CurveDraw(UiDraw(window))
    frame = view.frame(data, layout, 0, 5.0, joint)
    image = _draw(window, draw, layout, frame)
    panel = layout.panel
    # rows of the read-back image are bottom-up, as GL's
    inside = image[int(panel.y) + 2:int(panel.top) - 2, int(panel.x) + 2:int(panel.right) - 2]
    outside = image[int(panel.top) + 4:]
    assert inside.sum() > 0 and outside.sum() == 0                  # drawn only in the panel
    for curve in frame.geometry.curves[:3]:
        colour = np.asarray(rgba(curve.colour)[:3], float)
        assert (np.abs(inside - colour).sum(axis=2) < 40).sum() > 50, curve.name   # each curve visible
    builds = draw.builds
    later = view.frame(data, layout, 0, 6.0, joint)                # only the playhead moves
    _draw(window, draw, layout, later)
    assert later.geometry is frame.geometry and draw.builds == builds
    assert draw.texture is not None and draw.textures_made == builds   # drawn once, then a texture
    other = view.frame(data, layout, 0, 6.0, model.skeleton.names.index("Head"))
    _draw(window, draw, layout, other)
    assert draw.builds == builds + 1 and draw.textures_made == builds + 1
    draw.delete()


def test_the_viewer_draws_the_curve_view_above_the_timeline(window):
    """Ctrl+E in the real viewer and renderer: the panel appears above the
    timeline with the selected joint's curves, and the HUD stays clear of it."""
    import pyglet

    from game.app.viewer import Viewer
    from systems.render.render import RenderSystem
    viewer = Viewer(BVH, synchronous=True)
    try:
        renderer = RenderSystem(viewer.world.store, window)
        viewer.playback().playing = False

        def frame():
            viewer.step_once(0.0)
            window.switch_to()
            renderer.draw(*SIZE, viewer.hud_text(), "", viewer.ui)
            data = pyglet.image.get_buffer_manager().get_color_buffer().get_image_data().get_data(
                "RGBA", SIZE[0] * 4)
            return np.frombuffer(data, np.uint8).reshape(SIZE[1], SIZE[0], 4)[..., :3].astype(int)

        without = frame()
        viewer.input.press("CTRL+E")
        viewer.step_once(0.0)
        viewer.input.release("CTRL+E")
        assert viewer.ui.curve_view.shown
        with_curves = frame()
        layout = viewer.ui.curve_layout()
        band = slice(int(layout.panel.y) + 2, int(layout.panel.top) - 2)
        changed = np.abs(with_curves[band] - without[band]).sum(axis=2) > 30
        assert changed.mean() > 0.5                                   # the panel covers its band
        curve = viewer.ui.curve_frame()[1].geometry.curves[0]
        from systems.render.curves_draw import rgba
        colour = np.asarray(rgba(curve.colour)[:3], float)
        assert (np.abs(with_curves[band] - colour).sum(axis=2) < 40).sum() > 30
    finally:
        viewer.close()
