"""The inspection UI drawn by the real renderer (pyglet + EGL + Mesa, pixels
read back): a Viewer's ``ui`` passed to ``RenderSystem.draw`` shows the
timeline's playhead, the inspector panel, the clip list, the motion trail
and the selected joint's colour; ``main.py --screenshot --select`` too.

Like tests/systems/render/test_render_offscreen.py these fail (not skip) without an OpenGL
context: ./test.sh installs Mesa's EGL and software driver.  Image row 0 is
the bottom of the framebuffer (y = 0, as the layouts count).
"""
import os
import subprocess
import sys

import numpy as np
import pytest

from game.ui import camera_math

from model_files import model_path

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
CMU = os.path.join(ROOT, "assets", "models", "01_01.bvh")
MAN = "MDL/MDL (HL1)/man.mdl"                # in the test models' folder: 6 clips
SIZE = (640, 480)
W, H = SIZE


def open_viewer(path, **kwargs):
    from game.app.viewer import Viewer
    from systems.render.render import RenderSystem
    if not os.path.isfile(path):
        pytest.fail(f"{path} is missing")
    viewer = Viewer(path, synchronous=True, **kwargs)
    viewer.playback().playing = False
    return viewer, RenderSystem(viewer.world.store)


@pytest.fixture
def cmu(window):
    viewer, renderer = open_viewer(CMU)
    yield viewer, renderer
    viewer.close()


def render(window, viewer, renderer, seconds=None, hud=""):
    import pyglet
    if seconds is not None:
        viewer.playback().seconds = seconds
    viewer.step_once(0.0)
    window.switch_to()
    renderer.draw(W, H, hud, "", viewer.ui)
    data = pyglet.image.get_buffer_manager().get_color_buffer().get_image_data().get_data("RGBA", W * 4)
    return np.frombuffer(data, np.uint8).reshape(H, W, 4)[..., :3].astype(int)


def rgb(color):
    """A colour as 0-255 ints: RGBA bytes or 0-1 floats."""
    color = np.asarray(color[:3], np.float64)
    return color if color.max() > 1.0 else color * 255


def near(image, color, tol):
    """Mask of pixels within ``tol`` of ``color`` in every channel."""
    return np.all(np.abs(image - rgb(color)) <= tol, axis=-1)


def on_blend(image, color, background, tol=12.0, least=0.3):
    """Mask of pixels that are ``color`` alpha-blended over ``background``
    with alpha >= ``least``: on the segment between the two colours."""
    c, b = rgb(color), rgb(background)
    d = c - b
    a = np.clip(((image - b) @ d) / (d @ d), 0.0, 1.0)
    return (np.linalg.norm(image - (b + a[..., None] * d), axis=-1) <= tol) & (a >= least)


def blended(color, background):
    a = color[3] / 255
    return rgb(color) * a + rgb(background) * (1 - a)


def view_proj(viewer):
    return camera_math.projection_matrix(viewer.camera, W / H) @ camera_math.view_matrix(viewer.camera)


def joint_pixel(viewer, name):
    group = viewer.playback().slot.group
    joint = viewer.model.skeleton.names.index(name)
    return camera_math.project(view_proj(viewer), group.world[0, joint, :3, 3].astype(np.float64), W, H)


def close_up(viewer, name, distance):
    """An orbit camera ``distance`` from joint ``name``, looking at it (the
    CMU actor is small in the frame that fits its whole path)."""
    viewer.step_once(0.0)
    camera = viewer.camera
    camera_math.set_mode(camera, "orbit")
    joint = viewer.model.skeleton.names.index(name)
    camera.target = viewer.playback().slot.group.world[0, joint, :3, 3].astype(np.float64)
    camera.distance = distance
    camera_math.sync_eye(camera)


# --- timeline -------------------------------------------------------------------------------

@pytest.mark.parametrize("seconds", [3.0, 12.5, 22.0])
def test_the_playhead_is_drawn_at_the_time_of_the_first_character(window, cmu, seconds):
    from systems.render import ui_draw
    viewer, renderer = cmu
    image = render(window, viewer, renderer, seconds)
    layout = viewer.ui.layout
    bar = layout.bar
    column = int(np.floor(layout.x_of(seconds, viewer.playback().duration)))
    rows = slice(int(bar.y) + 1, int(bar.top) - 1)
    strip = near(image[rows], ui_draw.PLAYHEAD_COLOR, 2)            # (bar rows, W)
    columns = np.flatnonzero(strip.sum(axis=0) >= bar.height - 4)  # the full-height playhead
    assert len(columns) and np.abs(columns - column).max() <= ui_draw.PLAYHEAD_WIDTH // 2 + 1, columns
    assert not strip[:, :int(bar.x)].any() and not near(image[int(bar.top) + 30:], ui_draw.PLAYHEAD_COLOR, 2).any()
    assert near(image[int(bar.y) + 20, int(bar.x) + 3], blended(ui_draw.BAR_COLOR, _background()), 4)


def test_scrubbing_draws_the_playhead_white_where_the_mouse_is(window, cmu):
    from systems.render import ui_draw
    viewer, renderer = cmu
    viewer.ui.set_size(W, H)
    layout = viewer.ui.layout
    x = layout.bar.x + 400.0
    assert viewer.ui_press(x, layout.bar.y + 20)
    image = render(window, viewer, renderer)
    rows = slice(int(layout.bar.y) + 1, int(layout.bar.top) - 1)
    white = np.flatnonzero(near(image[rows], ui_draw.SCRUB_COLOR, 2).sum(axis=0) >= layout.bar.height - 4)
    assert len(white) and abs(white.mean() - x) <= 2
    viewer.ui_release(x, layout.bar.y + 20)
    image = render(window, viewer, renderer)
    lit = np.flatnonzero(near(image[rows], ui_draw.PLAYHEAD_COLOR, 2).sum(axis=0) >= layout.bar.height - 4)
    assert len(lit) and abs(lit.mean() - x) <= 2


def _background():
    from systems.render.render import BACKGROUND
    return BACKGROUND


# --- inspector --------------------------------------------------------------------------------

def test_the_inspector_panel_appears_top_right_after_selecting(window, cmu):
    from systems.render import ui_draw
    viewer, renderer = cmu
    viewer.overlays.grid = False
    region = (slice(H - 200, H - 10), slice(W - 300, W - 10))        # inside the panel, whatever its size
    before = render(window, viewer, renderer, 3.0)[region]
    panel = blended(ui_draw.PANEL_COLOR, _background())
    assert near(before, panel, 3).sum() == 0
    assert np.count_nonzero(np.all(before > 150, axis=-1)) == 0
    viewer.select_joint("LeftHand")
    viewer.ui.trail_shown = False
    image = render(window, viewer, renderer, 3.0)
    x, y, w, h = (int(v) for v in renderer.ui_draw.inspector_rect)
    assert x + w == W - 10 and y + h <= H - 10                          # right edge; below the HUD (item 7)
    region = (slice(y + 10, y + h - 10), slice(x + 10, x + w - 10))
    after = image[region]
    assert near(after, panel, 3).sum() > 0.5 * after.shape[0] * after.shape[1]
    text = after[np.all(after > 150, axis=-1)]
    assert len(text) > 300
    assert len(np.unique(after // 8, axis=0)) > 8                     # anti-aliased glyphs: many shades
    # the text changes with the joint
    viewer.select_joint("RightFoot")
    other = render(window, viewer, renderer, 3.0)[region]
    assert np.abs(other - after).sum() > 0
    # and goes away with I
    viewer.input.press("I")
    hidden = render(window, viewer, renderer, 3.0)[region]
    assert near(hidden, panel, 3).sum() == 0


# --- clip list ---------------------------------------------------------------------------------

def test_the_open_clip_list_draws_its_rows_above_the_timeline(window):
    from systems.render import ui_draw
    viewer, renderer = open_viewer(model_path(MAN))
    try:
        viewer.overlays.grid = False
        viewer.ui.set_size(W, H)
        closed = render(window, viewer, renderer)
        viewer.input.press("TAB")
        viewer.input.press("DOWN")
        viewer.input.press("DOWN")
        image = render(window, viewer, renderer)
        state, rows = viewer.ui.clip_list, viewer.ui.list_layout
        assert state.is_open and state.highlight == 2 and rows.visible == 6
        assert rows.panel.y > viewer.ui.layout.top                    # above the timeline
        lit = rows.row_rect(state.highlight - state.first)
        band = image[int(lit.y) + 1:int(lit.top) - 1, int(lit.x) + 1:int(lit.right) - 1]
        assert near(band, ui_draw.HIGHLIGHT_COLOR, 2).mean() > 0.5
        assert not near(closed, ui_draw.HIGHLIGHT_COLOR, 2).any()
        for slot in range(rows.visible):
            rect = rows.row_rect(slot)
            cells = image[int(rect.y):int(rect.top), int(rect.x):int(rect.right)]
            assert np.count_nonzero(np.all(cells > 150, axis=-1)) > 20, slot      # its text
            before = closed[int(rect.y):int(rect.top), int(rect.x):int(rect.right)]
            assert np.abs(cells - before).sum() > 0
        other = rows.row_rect(4)
        assert near(image[int(other.y) + 2, int(other.right) - 3], blended(ui_draw.PANEL_COLOR, _background()), 3)
        # nothing of the list above its top row
        top = int(rows.panel.top) + 2
        assert np.array_equal(image[top:top + 5, :int(rows.panel.right)], closed[top:top + 5, :int(rows.panel.right)])
        viewer.input.press("ESCAPE")
        assert np.array_equal(render(window, viewer, renderer), closed)
    finally:
        viewer.close()


# --- the 3D part: trail and selected cube ------------------------------------------------------

def test_the_trail_is_drawn_through_the_selected_joint(window, cmu):
    from systems.render.lines import TRAIL_FUTURE, TRAIL_PAST
    from systems.render.render import BACKGROUND
    viewer, renderer = cmu
    overlays = viewer.overlays
    overlays.joints = overlays.bones = overlays.grid = overlays.mesh = False
    viewer.playback().seconds = 6.5
    viewer.select_joint("LeftHand")
    viewer.ui.inspector_shown = False
    close_up(viewer, "LeftHand", 60.0)
    image = render(window, viewer, renderer)
    view = _above_timeline(viewer)                   # the playhead is nearly TRAIL_FUTURE
    past, future = on_blend(image, TRAIL_PAST, BACKGROUND) & view, on_blend(image, TRAIL_FUTURE, BACKGROUND) & view
    x, y, _ = joint_pixel(viewer, "LeftHand")
    assert abs(x - W / 2) < 1 and abs(y - H / 2) < 1
    box = (slice(int(y) - 6, int(y) + 7), slice(int(x) - 6, int(x) + 7))
    assert past[box].any() and future[box].any()                      # both halves meet at now
    assert past.sum() > 30 and future.sum() > 30
    # every trail pixel lies near the projected trail
    points, _ = viewer.ui.trail()
    projected = camera_math.project(view_proj(viewer), points, W, H)
    ys, xs = np.nonzero(past | future)
    from_path = _distance_to_polyline(np.column_stack([xs, ys]).astype(float), projected[:, :2])
    assert from_path.max() < 4, from_path.max()
    # the past half is drawn along the first half of the samples, the future along the second
    middle = len(points) // 2
    ys, xs = np.nonzero(past)
    assert np.median(_distance_to_polyline(np.column_stack([xs, ys]).astype(float), projected[:middle + 1, :2])) < 2
    ys, xs = np.nonzero(future)
    assert np.median(_distance_to_polyline(np.column_stack([xs, ys]).astype(float), projected[middle:, :2])) < 2
    # bright near now, faint towards the ends (alpha fades)
    a = _blend_alpha(image[past], TRAIL_PAST, BACKGROUND)
    assert a.max() > 0.8 and a.min() < 0.5
    # T hides it
    viewer.input.press("T")
    hidden = render(window, viewer, renderer)
    assert not ((on_blend(hidden, TRAIL_PAST, BACKGROUND) | on_blend(hidden, TRAIL_FUTURE, BACKGROUND)) & view).any()


def _above_timeline(viewer):
    """Mask of the 3D view's pixels: the rows above the timeline's label strip."""
    mask = np.zeros((H, W), bool)
    mask[int(viewer.ui.layout.top) + 2:] = True
    return mask


def _blend_alpha(pixels, color, background):
    c, b = rgb(color), rgb(background)
    d = c - b
    return np.clip(((pixels - b) @ d) / (d @ d), 0.0, 1.0)


def _distance_to_polyline(pixels, line):
    """(n,) distance of each pixel centre to the nearest segment of ``line`` (m, 2)."""
    a, b = line[:-1], line[1:]
    d = b - a
    length = np.maximum((d * d).sum(axis=1), 1e-12)
    u = np.clip(((pixels[:, None, :] - a[None]) * d[None]).sum(axis=2) / length, 0.0, 1.0)
    closest = a[None] + u[..., None] * d[None]
    return np.min(np.linalg.norm(pixels[:, None, :] - closest, axis=2), axis=1)


def test_the_selected_joint_cube_is_lit(window, cmu):
    from systems.render.skeleton import SELECTED_COLOR
    viewer, renderer = cmu
    overlays = viewer.overlays
    overlays.bones = overlays.grid = overlays.mesh = False
    viewer.playback().seconds = 4.0
    close_up(viewer, "Head", 40.0)
    x, y, _ = joint_pixel(viewer, "Head")
    box = (slice(int(y) - 8, int(y) + 9), slice(int(x) - 8, int(x) + 9))

    def magenta(image):
        """Shaded SELECTED_COLOR: a fraction of (1, 0.25, 0.9) (the light scales all channels)."""
        r, g, b = (image[..., k].astype(float) for k in range(3))
        ratio = np.asarray(SELECTED_COLOR) / SELECTED_COLOR[0]
        return (r > 60) & (np.abs(g - ratio[1] * r) < 0.08 * r + 6) & (np.abs(b - ratio[2] * r) < 0.08 * r + 6)

    plain = render(window, viewer, renderer)
    assert not magenta(plain).any()                 # nothing selected yet: no magenta anywhere
    assert (np.abs(plain[box] - rgb(_background())).sum(axis=-1) > 30).sum() > 10   # the head's cube is there
    viewer.select_joint("Head")
    viewer.ui.inspector_shown = viewer.ui.trail_shown = False
    lit = render(window, viewer, renderer)
    assert magenta(lit[box]).sum() > 10
    ys, xs = np.nonzero(magenta(lit))
    assert np.hypot(xs - x, ys - y).max() < 12      # only the selected cube
    viewer.input.press("CTRL+DOWN")                 # Head -> EndSite_Head: the colour moves
    moved = render(window, viewer, renderer)
    ex, ey, _ = joint_pixel(viewer, "EndSite_Head")
    ys, xs = np.nonzero(magenta(moved))
    assert len(xs) > 10 and np.hypot(xs - ex, ys - ey).max() < 12


# --- main.py --screenshot --select -----------------------------------------------------------

def _read_png(path):
    """(H, W, 3) int of a PNG, row 0 the bottom (pyglet's pure-python decoder)."""
    import pyglet
    from pyglet.image.codecs.png import PNGImageDecoder
    image = pyglet.image.load(str(path), decoder=PNGImageDecoder())
    data = image.get_image_data().get_data("RGBA", image.width * 4)
    return np.frombuffer(data, np.uint8).reshape(image.height, image.width, 4)[..., :3].astype(int)


def _screenshot(tmp_path, name, *extra):
    out = tmp_path / name
    result = subprocess.run([sys.executable, os.path.join(ROOT, "main.py"), CMU, "--screenshot", str(out),
                             "--time", "3", "--size", "640x480", *extra],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    return _read_png(out)


def test_screenshot_with_select_shows_the_inspector(window, tmp_path):
    from systems.render import ui_draw
    plain = _screenshot(tmp_path, "plain.png")
    selected = _screenshot(tmp_path, "selected.png", "--select", "LeftHand")
    assert plain.shape == selected.shape == (H, W, 3)
    # the timeline is at the bottom of both (row 0 is the bottom): the PNG is the right way up
    bar = (slice(12, 48), slice(12, W - 12))
    for image in (plain, selected):
        assert near(image[bar], ui_draw.PLAYHEAD_COLOR, 2).sum() > 30
    corner = (slice(H - 330, H - 200), slice(W - 250, W - 10))       # below the HUD (item 7)
    assert np.abs(selected[corner] - plain[corner]).sum(axis=-1).astype(bool).mean() > 0.5
    panel = blended(ui_draw.PANEL_COLOR, _background())
    assert near(selected[corner], panel, 3).mean() > 0.4 and near(plain[corner], panel, 3).mean() < 0.01
    assert np.count_nonzero(np.all(selected[corner] > 150, axis=-1)) > 200


def test_the_selected_joint_is_drawn_over_the_joint_in_front_of_it(window, cmu):
    """Issue 12: the selected joint could hide behind its neighbours.  The
    camera looks along the forearm from beyond the hand, so the hand's cube
    covers the forearm's; selected, the forearm's magenta cube shows."""
    from systems.render.skeleton import SELECTED_COLOR
    viewer, renderer = cmu
    overlays = viewer.overlays
    overlays.bones = overlays.grid = overlays.mesh = False
    viewer.playback().seconds = 4.0
    viewer.step_once(0.0)
    group, names = viewer.playback().slot.group, viewer.model.skeleton.names
    back = group.world[0, names.index("LeftForeArm"), :3, 3].astype(np.float64)
    front = group.world[0, names.index("LeftHand"), :3, 3].astype(np.float64)
    along = (back - front) / np.linalg.norm(back - front)        # the view: through the hand
    camera = viewer.camera
    camera_math.set_mode(camera, "orbit")
    camera.target, camera.distance = back, 4.0 * float(np.linalg.norm(back - front))
    camera.pitch, camera.yaw = float(np.arcsin(along[1])), float(np.arctan2(-along[0], -along[2]))
    camera_math.sync_eye(camera)
    assert camera_math.forward(camera) == pytest.approx(along)
    x, y, _ = joint_pixel(viewer, "LeftForeArm")
    hx, hy, _ = joint_pixel(viewer, "LeftHand")
    assert np.hypot(x - hx, y - hy) < 1.0                        # one behind the other
    box = (slice(int(y) - 2, int(y) + 3), slice(int(x) - 2, int(x) + 3))

    def magenta(image):
        r, g, b = (image[..., k].astype(float) for k in range(3))
        ratio = np.asarray(SELECTED_COLOR) / SELECTED_COLOR[0]
        return (r > 60) & (np.abs(g - ratio[1] * r) < 0.08 * r + 6) & (np.abs(b - ratio[2] * r) < 0.08 * r + 6)

    plain = render(window, viewer, renderer)
    assert (np.abs(plain[box] - rgb(_background())).sum(axis=-1) > 30).all()   # the hand's cube is there
    assert not magenta(plain[box]).any()
    viewer.select_joint("LeftForeArm")
    viewer.ui.inspector_shown = viewer.ui.trail_shown = False
    lit = render(window, viewer, renderer)
    assert magenta(lit[box]).all()                               # the forearm shows through the hand
    viewer.select_joint("LeftHand")                              # the front one: lit as before
    viewer.ui.inspector_shown = viewer.ui.trail_shown = False
    assert magenta(render(window, viewer, renderer)[box]).all()


def test_the_profiling_overlay_is_drawn_bottom_right_only_while_on(window, cmu):
    """F3's overlay (off by default): a box of text at the bottom right, above the timeline."""
    from game.ui import timeline
    viewer, renderer = cmu
    viewer.overlays.grid = viewer.overlays.mesh = viewer.overlays.joints = viewer.overlays.bones = False
    viewer.step_once(0.0)
    viewer.frame_timings, viewer.render_ms = {"Animation": 0.001, "Hierarchy": 0.002}, 1.5

    def draw():
        import pyglet
        window.switch_to()
        renderer.draw(W, H, "", "", viewer.ui, viewer.profile_text())
        data = pyglet.image.get_buffer_manager().get_color_buffer().get_image_data().get_data("RGBA", W * 4)
        return np.frombuffer(data, np.uint8).reshape(H, W, 4)[..., :3].astype(int)

    top = int(timeline.TimelineLayout(W, H).top)
    corner = (slice(top + 12, top + 120), slice(W - 250, W - 12))
    off = draw()
    assert viewer.profile_text() == ""
    assert (np.abs(off[corner] - rgb(_background())).sum(axis=-1) < 10).all()
    viewer.overlays.profile = True
    on = draw()
    text = on[corner].max(axis=-1) > 180                       # light text on the dark box
    assert text.sum() > 200
    assert (np.abs(on[:, : W // 2] - off[:, : W // 2]).sum(axis=-1) > 0).sum() == 0   # nothing else moved
