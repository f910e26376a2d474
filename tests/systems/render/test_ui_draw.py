"""Timeline, inspector and clip list drawn offscreen (pyglet + EGL + Mesa), pixels read back.

Like tests/systems/render/test_render_offscreen.py these fail (not skip) without an OpenGL
context: ./test.sh installs Mesa's EGL and software driver.
"""
import numpy as np
import pytest

from game.ui import timeline
from game.ui.timeline import ClipListLayout, ClipListState, ClipRow, TimelineLayout

SIZE = (640, 360)
W, H = SIZE
BACKGROUND = (0.12, 0.13, 0.16)


@pytest.fixture
def ui(window):
    from systems.render.ui_draw import UiDraw
    window.switch_to()
    draw = UiDraw(window)
    yield draw
    draw.delete()


def clear():
    from pyglet import gl
    gl.glClearColor(*BACKGROUND, 1.0)
    gl.glClear(gl.GL_COLOR_BUFFER_BIT | gl.GL_DEPTH_BUFFER_BIT)


def pixels():
    """(H, W, 3) int; row 0 is the bottom row (y = 0), as the layouts count."""
    import pyglet
    data = pyglet.image.get_buffer_manager().get_color_buffer().get_image_data().get_data("RGBA", W * 4)
    return np.frombuffer(data, np.uint8).reshape(H, W, 4)[..., :3].astype(int)


def blended(color):
    """``color`` (RGBA 0-255) drawn over the background."""
    a = color[3] / 255
    return np.array(color[:3]) * a + np.array(BACKGROUND) * 255 * (1 - a)


def close(pixel, color, tol=3):
    return bool(np.all(np.abs(np.asarray(pixel) - np.asarray(color)) <= tol))


def bright(region):
    """How many pixels are text-like (every channel above 150)."""
    return int(np.count_nonzero(np.all(region > 150, axis=-1)))


def draw_timeline(ui, seconds=1.0, ticks=(), flips=None, joint_flips=None, scrubbing=False):
    layout = TimelineLayout(W, H)
    clear()
    ui.draw_timeline(layout, seconds, 4.0, "Motion", timeline.frame_label(seconds, 4.0, 1 / 30),
                     ticks=ticks, flips=flips, joint_flips=joint_flips, scrubbing=scrubbing)
    return layout, pixels()


def test_timeline_bar_playhead_ticks_and_flips(ui):
    from systems.render import ui_draw
    ticks = np.arange(18, 600, 20)
    layout, image = draw_timeline(ui, 1.0, ticks, flips={"sign": [100, 200], "jump": [300]},
                                  joint_flips={"jump": [450]})
    bar = layout.bar
    mid = int(bar.y + bar.height / 2)
    head = int(np.floor(layout.x_of(1.0, 4.0)))                 # 18 + 0.25 * 604 = 169
    assert head == 169
    for x in (head - 1, head, head + 1):
        assert close(image[mid, x], ui_draw.PLAYHEAD_COLOR[:3], 0)
    assert close(image[mid, head + 3], blended(ui_draw.BAR_COLOR))
    tick_y = int(bar.y + 2 + ui_draw.TICK_HEIGHT / 2)
    assert all(close(image[tick_y, x], ui_draw.TICK_COLOR[:3], 0) for x in ticks if abs(x - head) > 2)
    assert close(image[tick_y, 28], blended(ui_draw.BAR_COLOR))  # between two ticks
    flip_y = int(bar.top - 2 - ui_draw.FLIP_HEIGHT / 2)
    assert close(image[flip_y, 100], ui_draw.SIGN_COLOR[:3], 0) and close(image[flip_y, 200], ui_draw.SIGN_COLOR[:3], 0)
    assert close(image[flip_y, 300], ui_draw.JUMP_COLOR[:3], 0)
    assert close(image[mid, 300], blended(ui_draw.BAR_COLOR))      # any-joint marks stay at the top
    for y in (int(bar.y), mid, int(bar.top) - 1):                  # the selected joint's: full height
        assert close(image[y, 450], ui_draw.JUMP_COLOR[:3], 0) and close(image[y, 451], ui_draw.JUMP_COLOR[:3], 0)
    # nothing left of the bar, below it or above the label strip (away from the text)
    assert close(image[mid, 5], np.array(BACKGROUND) * 255) and close(image[5, 300], np.array(BACKGROUND) * 255)
    assert close(image[int(layout.top) + 5, 300], np.array(BACKGROUND) * 255)


def test_timeline_text_is_drawn(ui):
    layout, image = draw_timeline(ui)
    name, frame = layout.clip_name, layout.frame_label
    assert bright(image[int(name.y):int(name.top), int(name.x):int(name.right)]) > 30
    assert bright(image[int(frame.y):int(frame.top), int(frame.x):int(frame.right)]) > 60
    # the frame text is right-aligned: its right end is near the bar's right end
    columns = np.flatnonzero(np.any(np.all(image[int(frame.y):int(frame.top)] > 150, axis=-1), axis=0))
    assert frame.right - 40 < columns.max() < frame.right


def test_moving_the_playhead_does_not_rebuild(ui):
    from systems.render import ui_draw
    layout, _ = draw_timeline(ui, 1.0, ticks=[50, 60])
    builds = ui.timeline.builds
    _, image = draw_timeline(ui, 3.0, ticks=[50, 60])
    mid = int(layout.bar.y + layout.bar.height / 2)
    assert ui.timeline.builds == builds
    assert close(image[mid, int(layout.x_of(3.0, 4.0))], ui_draw.PLAYHEAD_COLOR[:3], 0)
    assert close(image[mid, 169], blended(ui_draw.BAR_COLOR))      # the old place is bar again
    draw_timeline(ui, 3.0, ticks=[50, 70])
    assert ui.timeline.builds == builds + 1                      # new ticks: rebuilt


def test_scrubbing_playhead_is_white(ui):
    from systems.render import ui_draw
    layout, image = draw_timeline(ui, 2.0, scrubbing=True)
    assert close(image[30, int(layout.x_of(2.0, 4.0))], ui_draw.SCRUB_COLOR[:3], 0)


def test_draws_through_depth_test_and_restores_state(ui, window):
    from pyglet import gl

    from systems.render import ui_draw
    gl.glEnable(gl.GL_DEPTH_TEST)
    gl.glDepthFunc(gl.GL_LESS)
    gl.glClearDepth(0.0)                       # every fragment would fail the depth test
    projection = window.projection
    try:
        layout, image = draw_timeline(ui, 1.0)
        assert gl.glIsEnabled(gl.GL_DEPTH_TEST)
        assert window.projection == projection
        assert close(image[30, 169], ui_draw.PLAYHEAD_COLOR[:3], 0)
    finally:
        gl.glClearDepth(1.0)
        gl.glDisable(gl.GL_DEPTH_TEST)


def test_layout_pixels_are_framebuffer_pixels_whatever_the_window_projection(ui, window):
    # a HiDPI window: pyglet's projection covers the window size, half the framebuffer
    from pyglet.math import Mat4

    from systems.render import ui_draw
    saved = window.projection
    window.projection = Mat4.orthogonal_projection(0, W / 2, 0, H / 2, -8192, 8192)
    try:
        layout, image = draw_timeline(ui, 1.0)
        assert close(image[30, 169], ui_draw.PLAYHEAD_COLOR[:3], 0)
        assert close(image[30, 5], np.array(BACKGROUND) * 255)
    finally:
        window.projection = saved


LINES = ["LeftForeArm  (joint 22)", "parent    LeftArm", "children  LeftHand",
         "local t          4.9830    0.0000    0.0000"]


def test_inspector_panel_top_right_with_text(ui):
    from systems.render import ui_draw
    clear()
    ui.draw_inspector(LINES, W, H)
    image = pixels()
    x, y, w, h = (int(v) for v in ui.inspector_rect)
    assert x + w == W - ui_draw.PAD and y + h == H - ui_draw.PAD    # top-right corner
    assert w > 300 and h > 4 * 10
    panel = image[y:y + h, x:x + w]
    assert bright(panel) > 200                                    # text drawn
    assert close(image[y + 2, x + 2], blended(ui_draw.PANEL_COLOR))
    assert close(image[y + h // 2, x - 10], np.array(BACKGROUND) * 255)   # nothing left of it
    assert close(image[H // 2, W // 2], np.array(BACKGROUND) * 255)
    clear()
    ui.draw_inspector(LINES, W, H, top=200)                       # below a HUD, say
    assert ui.inspector_rect[1] + ui.inspector_rect[3] == 200
    image = pixels()
    assert close(image[H - 10, W - 20], np.array(BACKGROUND) * 255) and bright(image[100:200]) > 200


def test_inspector_changes_text_without_rebuilding(ui):
    clear()
    ui.draw_inspector(LINES, W, H)
    before = pixels()
    builds = ui.inspector.builds
    changed = LINES[:3] + ["local t          7.1111    2.0000   -1.5000"]
    clear()
    ui.draw_inspector(changed, W, H)
    after = pixels()
    assert ui.inspector.builds == builds
    x, y, w, h = (int(v) for v in ui.inspector_rect)
    assert np.any(before[y:y + h, x:x + w] != after[y:y + h, x:x + w])
    clear()
    ui.draw_inspector(changed + ["world t"], W, H)
    assert ui.inspector.builds == builds + 1


def test_clip_list_open_and_closed(ui):
    from systems.render import ui_draw
    layout = TimelineLayout(W, H)
    rows = [ClipRow(i, f"clip{i}", 1.0 + i, 10 * i) for i in range(8)]
    state = ClipListState(len(rows))
    list_layout = ClipListLayout(layout, len(rows))
    clear()
    ui.draw_clip_list(list_layout, rows, state, 0, W, H)         # closed: nothing
    panel = list_layout.panel
    region = (slice(int(panel.y), int(panel.top)), slice(int(panel.x), int(panel.right)))
    assert np.all(np.abs(pixels()[region] - np.array(BACKGROUND) * 255) <= 1)
    state.open(2, list_layout.visible)
    clear()
    ui.draw_clip_list(list_layout, rows, state, 0, W, H)
    image = pixels()
    lit = list_layout.row_rect(2)
    assert close(image[int(lit.y) + 1, int(lit.right) - 3], ui_draw.HIGHLIGHT_COLOR[:3], 0)
    other = list_layout.row_rect(4)
    assert close(image[int(other.y) + 1, int(other.right) - 3], blended(ui_draw.PANEL_COLOR))
    for slot in range(len(rows)):
        rect = list_layout.row_rect(slot)
        assert bright(image[int(rect.y):int(rect.top), int(rect.x):int(rect.right)]) > 20
    # the ">" of the playing clip 0 sits at the left of row 0 only
    left = slice(int(panel.x) + ui_draw.PAD, int(panel.x) + ui_draw.PAD + 8)
    first, fourth = list_layout.row_rect(0), list_layout.row_rect(3)
    assert bright(image[int(first.y):int(first.top), left]) > 3
    assert bright(image[int(fourth.y):int(fourth.top), left]) == 0


def test_clip_list_scrolled_shows_the_rows_from_first(ui):
    from systems.render import ui_draw
    layout = TimelineLayout(W, 160)                               # (160 - 72 - 10) // 20 = 3 rows
    rows = [ClipRow(i, f"clip{i}", 1.0, 1) for i in range(8)]
    list_layout = ClipListLayout(layout, len(rows))
    state = ClipListState(len(rows))
    state.open(6, list_layout.visible)
    assert (list_layout.visible, state.first) == (3, 4)
    clear()
    ui.draw_clip_list(list_layout, rows, state, 0, W, H)
    image = pixels()
    lit = list_layout.row_rect(state.highlight - state.first)    # row 6 is the third slot
    assert close(image[int(lit.y) + 1, int(lit.right) - 3], ui_draw.HIGHLIGHT_COLOR[:3], 0)
