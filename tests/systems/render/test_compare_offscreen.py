"""The A/B comparison drawn offscreen through the real pyglet + EGL + Mesa,
read back by pixels: B in its tint where its joints project (beside A, or
over it where it differs), A's joints in their error colours, and the
timeline's error strip with one bar per column in the error colours.

If no OpenGL context can be made these tests fail with the reason (they are
not skipped): ./test.sh installs Mesa's EGL and software driver.
"""
import os

import numpy as np
import pytest

from game.ui import bindings, comparison

from builders import edited_bvh

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
CMU = os.path.join(ROOT, "assets", "models", "01_01.bvh")
SIZE = (480, 300)


@pytest.fixture(scope="module")
def shifted(tmp_path_factory):
    """01_01.bvh with the hips 15 units to the side: every joint 15 away (19 % of the skeleton)."""
    def shift(columns, frames):
        frames[:, columns["Hips"]["Xposition"]] += 15.0
    return edited_bvh(CMU, tmp_path_factory.mktemp("b") / "shifted.bvh", shift)


def _scene(other, beside=False, seconds=8.0):
    from game.app.viewer import Viewer
    from systems.render.render import RenderSystem
    viewer = Viewer(CMU, synchronous=True, compare=other, beside=beside)
    assert viewer.error is None
    playback = viewer.playback()
    playback.playing = False
    playback.seconds = seconds
    viewer.overlays.grid = False
    viewer.overlays.hud = False
    return viewer, RenderSystem(viewer.world.store)


def render(window, viewer, renderer):
    """The frame (rows bottom-up, RGB ints)."""
    import pyglet
    viewer.step_once(0.0)
    window.switch_to()
    renderer.draw(*SIZE, "", "", viewer.ui)
    data = pyglet.image.get_buffer_manager().get_color_buffer().get_image_data().get_data("RGBA", SIZE[0] * 4)
    return np.frombuffer(data, np.uint8).reshape(SIZE[1], SIZE[0], 4).astype(int)[..., :3]


def joint_pixels(viewer, group):
    from game.ui import camera_math
    view_proj = camera_math.projection_matrix(viewer.camera, SIZE[0] / SIZE[1]) @ \
        camera_math.view_matrix(viewer.camera)
    visible = group.model.skeleton.visible_indices()
    pixels = camera_math.project(view_proj, group.world[0, visible, :3, 3], *SIZE)[:, :2]
    inside = (pixels[:, 0] > 3) & (pixels[:, 0] < SIZE[0] - 4) & (pixels[:, 1] > 3) & (pixels[:, 1] < SIZE[1] - 4)
    return np.round(pixels[inside]).astype(int)


def purple(image):
    """Pixels in B's tint (lavender: blue and red over green), lit or not."""
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return (b > g + 25) & (r > g + 5)


def hued(image, color, tolerance=0.2):
    """Pixels of ``color``'s hue (RGB 0..1), however the light shades it."""
    at = image.astype(float)
    brightest = at / np.maximum(at.max(axis=-1, keepdims=True), 1)
    lit = at.max(axis=-1) > 80
    return lit & (np.abs(brightest - np.asarray(color) / np.max(color)) < tolerance).all(axis=-1)


def near(mask, pixels, radius=3):
    return np.array([mask[y - radius:y + radius + 1, x - radius:x + radius + 1].any() for x, y in pixels])


def test_b_beside_a_is_drawn_in_its_tint_where_its_joints_are(window, shifted):
    viewer, renderer = _scene(shifted, beside=True)
    try:
        image = render(window, viewer, renderer)
        b_pixels = joint_pixels(viewer, viewer.ui.compared_group())
        a_pixels = joint_pixels(viewer, viewer.ui.group())
        mask = purple(image)
        assert len(b_pixels) > 20 and near(mask, b_pixels).mean() > 0.9
        assert near(mask, a_pixels).mean() < 0.1               # A is not tinted
        viewer.input.press(bindings.key_for("compare.toggle"))  # hidden: no tint anywhere
        viewer.tick(1 / 120)
        assert viewer.ui.comparing is None
        assert purple(render(window, viewer, renderer)).sum() == 0
    finally:
        viewer.close()


def test_a_s_joints_are_coloured_by_their_error_now(window, shifted):
    """Against the shifted B every joint is 19 % off: red; against A's own
    file, 0: green.  Without the comparison: neither."""
    for other, color in ((shifted, comparison.BAD_COLOR), (CMU, comparison.GOOD_COLOR)):
        viewer, renderer = _scene(other, beside=True)
        try:
            viewer.overlays.bones = viewer.overlays.mesh = False
            image = render(window, viewer, renderer)
            pixels = joint_pixels(viewer, viewer.ui.group())
            assert near(hued(image, color), pixels, 2).mean() > 0.8, other
            other_color = comparison.GOOD_COLOR if color is comparison.BAD_COLOR else comparison.BAD_COLOR
            assert near(hued(image, other_color), pixels, 2).mean() < 0.1, other
        finally:
            viewer.close()


def test_over_a_b_shows_where_it_differs(window, shifted):
    viewer, renderer = _scene(shifted)
    try:
        image = render(window, viewer, renderer)
        b_pixels = joint_pixels(viewer, viewer.ui.compared_group())
        assert near(purple(image), b_pixels).mean() > 0.9
    finally:
        viewer.close()


def test_the_error_strip_shows_each_column_in_its_colour(window):
    """B = 01_01.bvh with every 6th frame: its start (a T-pose frame then
    the motion) is red and tall, the rest low and green to yellow."""
    reduced = os.path.join(ROOT, "assets", "models", "01_01_every6.bvh")
    viewer, renderer = _scene(reduced)
    try:
        image = render(window, viewer, renderer)
        strip = viewer.ui.layout.error_strip
        columns, heights, colors = viewer.ui.comparing.strip_columns(viewer.ui.layout, viewer.playback().duration)
        assert len(columns) > 400
        for k in (0, len(columns) // 3, len(columns) // 2):
            x = int(columns[k])
            y = int(strip.y) + 1                                    # the bars' bottom row
            expected = np.round(colors[k] * 255)
            assert np.abs(image[y, x] - expected).max() <= 2, (k, image[y, x], expected)
            top = int(strip.y + 1 + max(heights[k] * (strip.height - 2), 1)) - 1
            assert np.abs(image[top, x] - expected).max() <= 2
            assert np.abs(image[top + 2, x] - expected).max() > 20 or top + 2 >= strip.top
        assert heights[0] == 1.0 and np.allclose(colors[0], comparison.BAD_COLOR)
        assert np.median(heights) < 0.6
    finally:
        viewer.close()
