"""The curve view (issue 14) as pure logic: layout, resizing, zoom / pan /
scrub, decimation, the geometry and its cache, pins and legend, weights."""
import os

import numpy as np
import pytest

from game.analysis import diagnostics
from game.anim.clip_library import ClipLibrary
from game.ui import curve_view as cv
from game.ui.curve_view import CurveData, CurveView, Press
from game.ui.timeline import Rect, TimelineLayout

import builders
from builders import axis_angle
from model_files import model_path

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
WALK = os.path.join(ROOT, "assets", "models", "01_01.bvh")
MORPH_CUBE = "glTF2/glTF-Sample-Models/AnimatedMorphCube-glTF/AnimatedMorphCube.gltf"

# An 800 x 600 framebuffer (pixels, origin bottom-left); the timeline's label strip ends at y 72:
#   panel  x 10..790, y 74..254 (0.3 of 600 = 180 px)
#   plot   x 74..784 (710 px: 64 px of labels on the left, 6 px right), y 80..248 (168 px)
W, H = 800, 600
PLOT = Rect(74, 80, 710, 168)


@pytest.fixture(scope="module")
def walk():
    from game.io.load import load_model
    return load_model(WALK)


@pytest.fixture(scope="module")
def walk_data(walk):
    return CurveData(walk, flips=diagnostics.model_flips(walk))


def shown_view():
    view = CurveView()
    view.toggle()
    return view


def layout_of(view, width=W, height=H):
    return view.layout(TimelineLayout(width, height))


def x_at(seconds, window, plot=PLOT):
    return plot.x + (seconds - window[0]) / (window[1] - window[0]) * plot.width


def values_of(points, geometry):
    """Pixel points (k, 2) back to (seconds, values)."""
    plot, (t0, t1), (low, high) = geometry.plot, geometry.window, geometry.y_range
    seconds = t0 + (points[:, 0].astype(np.float64) - plot.x) / plot.width * (t1 - t0)
    return seconds, low + (points[:, 1].astype(np.float64) - plot.y) / plot.height * (high - low)


def two_clips():
    """One joint turning about z: clip 0 10 s (0 -> 90 degrees), clip 1 4 s."""
    turn = {0: ([0.0, 10.0], [axis_angle((0, 0, 1), 0), axis_angle((0, 0, 1), 90)])}
    return builders.model(builders.skeleton([-1], [[0, 0, 0]]),
                          [builders.clip(10.0, rotation=turn), builders.clip(4.0, rotation=turn)])


# --- layout and height ------------------------------------------------------------------------

def test_the_panel_sits_above_the_timeline_while_shown():
    view = CurveView()
    assert not view.shown and layout_of(view) is None
    view.toggle()
    layout = layout_of(view)
    assert layout.panel == Rect(10, 74, 780, 180.0) and layout.plot == PLOT and layout.top == 254
    view.toggle()
    assert layout_of(view) is None


@pytest.mark.parametrize("x, y, what", [
    (400, 254, "edge"), (400, 258, "edge"), (400, 250, "edge"), (400, 259, None),
    (400, 150, "plot"), (74, 80, "plot"), (40, 150, "panel"), (787, 150, "panel"),
    (400, 60, None), (5, 150, None), (400, 400, None),
])
def test_hit(x, y, what):
    assert layout_of(shown_view()).hit(x, y) == what


def test_a_drag_on_the_top_edge_resizes_within_limits():
    view = shown_view()
    layout = layout_of(view)
    assert view.press(layout, 400, 255, 10.0) == Press(None) and view.dragging == "resize"
    assert view.drag(layout, 400, 374, 10.0) is None
    assert view.height_share == pytest.approx(0.5) and layout_of(view).panel.height == 300
    view.drag(layout, 400, 590, 10.0)
    assert view.height_share == cv.MAX_SHARE and layout_of(view).panel.height == pytest.approx(420)
    assert view.release(layout, 400, 80, 10.0) is None and view.dragging is None
    assert view.height_share == cv.MIN_SHARE and layout_of(view).panel.height == cv.MIN_HEIGHT
    # a small window: at least MIN_HEIGHT, never above the window (72 + 2 + 6 px taken)
    assert layout_of(view, 800, 150).panel.height == 60
    assert layout_of(view, 800, 120).panel.height == 40


# --- the time window: zoom, pan, reset ------------------------------------------------------------

def test_the_wheel_zooms_around_the_time_under_the_pointer():
    view = shown_view()
    layout = layout_of(view)
    assert view.window(10.0) == (0.0, 10.0)
    x = x_at(2.5, (0, 10))
    assert view.wheel(layout, x, 150, 1, 10.0)
    assert view.window(10.0) == pytest.approx((0.5, 8.5))                  # 8 s, 2.5 s still under x
    assert layout.seconds_at(x, view.window(10.0)) == pytest.approx(2.5)
    view.wheel(layout, x, 150, 2, 10.0)
    t0, t1 = view.window(10.0)
    assert t1 - t0 == pytest.approx(10 / 1.25 ** 3) and layout.seconds_at(x, (t0, t1)) == pytest.approx(2.5)
    view.wheel(layout, x, 150, 100, 10.0)                                 # the narrowest window
    t0, t1 = view.window(10.0)
    assert t1 - t0 == pytest.approx(cv.MIN_SPAN) and layout.seconds_at(x, (t0, t1)) == pytest.approx(2.5)
    view.wheel(layout, x, 150, -100, 10.0)                                # out: the whole clip again
    assert view.window(10.0) == (0.0, 10.0) and view._window is None
    assert not view.wheel(layout, x, 400, 1, 10.0) and view.window(10.0) == (0.0, 10.0)    # not on the panel


def test_zoom_at_the_ends_and_clamping():
    view = shown_view()
    layout = layout_of(view)
    view.zoom(layout, PLOT.right, 1, 10.0)                     # at the end: the end stays
    assert view.window(10.0) == pytest.approx((2.0, 10.0))
    view.set_window(7.0, 9.0, 10.0)
    view.zoom(layout, PLOT.x, -3, 10.0)                        # out around 7 s: 3.9 s, clamped to the end
    assert view.window(10.0) == pytest.approx((10 - 2 * 1.25 ** 3, 10.0))
    assert view.window(3.0) == (0.0, 3.0)                      # a shorter clip: cut to it
    view.set_window(4.0, 4.01, 10.0)
    assert view.window(10.0) == pytest.approx((4.0, 4.0 + cv.MIN_SPAN))
    view.reset_window()
    assert view.window(10.0) == (0.0, 10.0)
    assert view.window(0.0) == (0.0, 0.0)                      # the rest pose
    view.zoom(layout, 400, 1, 0.0)
    assert view.window(0.0) == (0.0, 0.0)


def test_a_middle_or_right_drag_pans():
    view = shown_view()
    layout = layout_of(view)
    view.set_window(2.0, 6.0, 10.0)
    view.pan(layout, 71.0, 10.0)                               # a tenth of the plot: 0.4 s earlier
    assert view.window(10.0) == pytest.approx((1.6, 5.6))
    for button in ("MIDDLE", "RIGHT"):
        view.set_window(2.0, 6.0, 10.0)
        assert view.press(layout, 400, 150, 10.0, button=button) == Press(None) and view.dragging == "pan"
        assert view.drag(layout, 400 - 142, 150, 10.0) is None
        assert view.window(10.0) == pytest.approx((2.8, 6.8))
        view.release(layout, 400 - 142, 150, 10.0)
    view.pan(layout, -10000, 10.0)
    assert view.window(10.0) == pytest.approx((6.0, 10.0))     # clamped at the end, span kept
    view.pan(layout, 10000, 10.0)
    assert view.window(10.0) == pytest.approx((0.0, 4.0))


def test_a_clip_change_shows_the_whole_clip():
    model = two_clips()
    data, view = CurveData(model), shown_view()
    layout = layout_of(view)
    view.frame(data, layout, 0, 0.0, 0)
    view.set_window(2.0, 3.0, 10.0)
    assert view.frame(data, layout, 0, 0.0, 0).geometry.window == (2.0, 3.0)
    assert view.frame(data, layout, 1, 0.0, 0).geometry.window == (0.0, 4.0)


# --- scrubbing, like the timeline -----------------------------------------------------------------

def test_click_and_drag_scrub_the_window():
    view = shown_view()
    layout = layout_of(view)
    view.set_window(2.0, 6.0, 10.0)
    press = view.press(layout, x_at(4.0, (2, 6)), 150, 10.0, playing=True)
    assert press == Press(pytest.approx(4.0)) and view.dragging == "scrub" and view.was_playing
    assert view.drag(layout, x_at(5.0, (2, 6)), 300, 10.0) == pytest.approx(5.0)   # y may leave the panel
    assert view.drag(layout, PLOT.x - 100, 150, 10.0) == 2.0                        # clamped to the window
    assert view.release(layout, PLOT.right + 50, 150, 10.0) == 6.0
    assert view.dragging is None and view.drag(layout, 400, 150, 10.0) is None
    assert view.release(layout, 400, 150, 10.0) is None
    # the whole clip: the same time as the timeline's axis would give at that fraction
    view.reset_window()
    assert view.press(layout, x_at(7.5, (0, 10)), 150, 10.0).seconds == pytest.approx(7.5)
    view.cancel()
    assert view.dragging is None


def test_presses_elsewhere_are_passed_on():
    view = shown_view()
    layout = layout_of(view)
    assert view.press(layout, 400, 400, 10.0) is None                # the 3D view
    assert view.press(layout, 400, 30, 10.0) is None                 # the timeline
    assert view.press(None, 400, 150, 10.0) is None                  # hidden
    assert view.press(layout, 40, 150, 10.0) == Press(None) and view.dragging is None   # the labels
    assert view.drag(layout, 400, 150, 10.0) is None


# --- decimation ------------------------------------------------------------------------------------

def check_decimation(x, y, keep):
    columns = np.floor(x).astype(np.int64)
    assert np.all(np.diff(keep) > 0)                                   # time order, no repeats
    assert np.max(np.bincount(columns[keep] - columns.min())) <= 2
    for c in np.unique(columns):
        mine, kept = y[columns == c], y[keep][columns[keep] == c]
        assert kept.min() == mine.min() and kept.max() == mine.max()


@pytest.mark.parametrize("crowded", [False, True])
def test_decimation_keeps_every_column_extremes(crowded):
    rng = np.random.default_rng(5)
    if crowded:      # one column holds nearly everything (the equality path)
        x = np.concatenate([rng.uniform(0, 1, 5000), np.arange(1, 40) + 0.5])
    else:
        x = rng.uniform(0, 300, 3000)
    x = np.sort(x)
    y = rng.normal(size=len(x))
    spikes = [100, 1500, len(x) - 5]
    y[spikes] = [50.0, -40.0, 30.0]                                    # one sample each, own columns
    keep = cv.decimate(x, y)
    check_decimation(x, y, keep)
    assert set(spikes) <= set(keep.tolist())
    assert len(keep) <= 2 * len(np.unique(np.floor(x)))


def test_decimation_leaves_sparse_polylines_alone():
    x = np.array([0.1, 0.5, 3.0, 3.2, 9.0])
    assert np.array_equal(cv.decimate(x, np.arange(5.0)), np.arange(5))
    assert np.array_equal(cv.decimate(x[:2], np.zeros(2)), [0, 1])
    assert len(cv.decimate(np.zeros(0), np.zeros(0))) == 0
    # equal values in a crowded column: the first of them, once
    assert np.array_equal(cv.decimate(np.array([0.1, 0.2, 0.3, 0.4]), np.zeros(4)), [0])
    several = cv.decimate_columns(np.array([0.1, 0.2, 0.3, 1.5]), np.array([[0, 5], [3, 1], [1, 9], [2, 2.0]]))
    assert [list(k) for k in several] == [[0, 1, 3], [1, 2, 3]]


# --- axis labels --------------------------------------------------------------------------------------

def test_round_axis_labels():
    assert cv.nice_step(400, 6) == 100 and cv.nice_step(1.0, 4) == 0.5 and cv.nice_step(10, 5) == 2
    assert cv.nice_step(0.03, 3) == pytest.approx(0.01)
    labels = cv.axis_labels(-201.5, 207.5, PLOT)             # 6 labels fit in 168 px
    assert [a.text for a in labels] == ["-200", "-100", "0", "100", "200"]
    for a in labels:
        assert a.y == pytest.approx(PLOT.y + (a.value + 201.5) / 409 * PLOT.height)
    assert [a.text for a in cv.axis_labels(-0.96, 1.14, PLOT)] == ["-0.5", "0.0", "0.5", "1.0"]
    assert cv.axis_labels(1.0, 1.0, PLOT) == []


# --- the geometry of a real clip ---------------------------------------------------------------------

def test_euler_curves_of_the_walk(walk, walk_data):
    view = shown_view()
    layout = layout_of(view)
    joint = walk.skeleton.names.index("LeftForeArm")
    channels = walk_data.channels(0, joint)
    frame = view.frame(walk_data, layout, 0, 3.0, joint)
    g = frame.geometry
    assert frame.playhead_x == pytest.approx(x_at(3.0, (0, channels.duration)))
    assert g.window == (0.0, channels.duration) and g.mode == "euler" and len(g.curves) == 3
    low, high = g.y_range
    span = channels.euler.max() - channels.euler.min()
    assert low == pytest.approx(channels.euler.min() - 0.08 * span)
    assert high == pytest.approx(channels.euler.max() + 0.08 * span)
    for c, curve in enumerate(g.curves):
        assert (curve.key, curve.name, curve.component) == (joint, "LeftForeArm", "xyz"[c])
        assert curve.colour == cv.COMPONENT_COLOURS["xyz"[c]]
        points = curve.points
        assert points.dtype == np.float32 and len(points) <= 2 * (PLOT.width + 1)
        assert points[:, 0].min() >= PLOT.x and points[:, 0].max() <= PLOT.right + 1e-3
        assert points[:, 1].min() >= PLOT.y and points[:, 1].max() <= PLOT.top
        _, values = values_of(points, g)
        assert values.min() == pytest.approx(channels.euler[:, c].min(), abs=1e-3)     # spikes kept
        assert values.max() == pytest.approx(channels.euler[:, c].max(), abs=1e-3)
        assert values[0] == pytest.approx(channels.euler[0, c], abs=1e-3)
    assert [e.label for e in g.legend] == ["LeftForeArm", "x", "y", "z"]
    assert g.legend[0].colour == cv.SELECTED_COLOUR and g.legend_anchor == (PLOT.right - 6, PLOT.top - 6)


def test_a_zoomed_window_shows_its_samples_exactly(walk, walk_data):
    view = shown_view()
    layout = layout_of(view)
    joint = walk.skeleton.names.index("LeftForeArm")
    channels = walk_data.channels(0, joint)
    view.frame(walk_data, layout, 0, 0.0, joint)
    view.set_window(5.0, 6.0, channels.duration)
    frame = view.frame(walk_data, layout, 0, 5.5, joint)
    g = frame.geometry
    assert frame.playhead_x == pytest.approx(x_at(5.5, (5, 6)))
    assert view.frame(walk_data, layout, 0, 7.0, joint).playhead_x is None
    inside = (channels.times >= 5.0) & (channels.times <= 6.0)
    for c, curve in enumerate(g.curves):
        seconds, values = values_of(curve.points, g)
        assert len(curve.points) == inside.sum() + 2                   # every sample, and the two ends
        assert seconds[0] == pytest.approx(5.0) and seconds[-1] == pytest.approx(6.0, abs=1e-5)
        assert np.allclose(seconds[1:-1], channels.times[inside], atol=1e-5)
        assert np.allclose(values[1:-1], channels.euler[inside, c], atol=1e-3)
        assert values[0] == pytest.approx(np.interp(5.0, channels.times, channels.euler[:, c]), abs=1e-3)
    # the key ticks: the rotation keys inside, one per pixel column
    keys = channels.keys["rotation"]
    keys = keys[(keys >= 5) & (keys <= 6)]
    assert np.array_equal(g.ticks[0].columns, np.unique(np.floor(x_at(keys, (5, 6))).astype(int)))


def test_flip_marks_sit_on_the_curves(walk, walk_data):
    view = shown_view()
    layout = layout_of(view)
    joint = walk.skeleton.names.index("LeftForeArm")
    channels = walk_data.channels(0, joint)
    window = (0.0, channels.duration)
    g = view.frame(walk_data, layout, 0, 0.0, joint).geometry
    signs = channels.flips.kinds == "sign"
    assert np.array_equal(g.marks["sign"].columns,
                          np.unique(np.floor(x_at(channels.flips.times[signs], window)).astype(int)))
    points = g.marks["sign"].points
    assert len(points) == 3 * signs.sum()
    _, values = values_of(points, g)
    assert np.allclose(np.sort(values), np.sort(channels.euler[channels.flip_samples[signs]].ravel()), atol=1e-3)
    # translation has no rotation marks
    view.set_mode("translation")
    assert all(len(m.columns) == 0 for m in view.frame(walk_data, layout, 0, 0.0, joint).geometry.marks.values())


def test_a_jump_mark_sits_on_its_speed_spike(walk, walk_data):
    # 01_01's LeftToeBase: a jump at 11.13 s, its fastest pair after the first frames
    view = shown_view()
    view.set_mode("speed")
    layout = layout_of(view)
    joint = walk.skeleton.names.index("LeftToeBase")
    view.frame(walk_data, layout, 0, 0.0, joint)
    view.set_window(10.0, 12.0, walk.clips[0].duration)
    g = view.frame(walk_data, layout, 0, 0.0, joint).geometry
    (curve,) = g.curves
    (mark,) = g.marks["jump"].points
    assert mark[1] == pytest.approx(curve.points[:, 1].max())           # the window's highest point
    assert mark[1] == pytest.approx(PLOT.top - 0.08 / 1.16 * PLOT.height, abs=0.01)
    seconds, _ = values_of(g.marks["jump"].points, g)
    channels = walk_data.channels(0, joint)
    at = channels.flip_samples[channels.flips.kinds == "jump"][0]
    assert seconds[0] == pytest.approx((channels.times[at] + channels.times[at - 1]) / 2, abs=1e-5)


def test_modes_of_a_skeleton_and_their_curves(walk, walk_data):
    view = shown_view()
    assert view.modes(walk) == cv.JOINT_MODES
    assert [view.cycle_mode(walk) for _ in range(4)] == ["quaternion", "translation", "speed", "euler"]
    assert view.toggle_rotation() == "quaternion" and view.toggle_rotation() == "euler"
    view.set_mode("speed")
    assert view.toggle_rotation() == "euler"
    with pytest.raises(ValueError, match="weights"):
        view.set_mode("angles")
    layout = layout_of(view)
    joint = walk.skeleton.names.index("Hips")
    for mode, labels in (("quaternion", "wxyz"), ("translation", "xyz"), ("speed", ["speed"])):
        view.set_mode(mode)
        g = view.frame(walk_data, layout, 0, 0.0, joint).geometry
        assert [c.component for c in g.curves] == list(labels)
    view.set_mode("weights")                         # a model without morphs: nothing to draw
    g = view.frame(walk_data, layout, 0, 0.0, joint).geometry
    assert g.curves == [] and g.legend == []


def test_the_rest_pose_draws_flat_lines(walk, walk_data):
    view = shown_view()
    layout = layout_of(view)
    joint = walk.skeleton.names.index("LeftArm")
    frame = view.frame(walk_data, layout, len(walk.clips), 0.0, joint)
    g = frame.geometry
    assert g.window == (0.0, 0.0) and frame.playhead_x == PLOT.x
    for curve in g.curves:
        assert curve.points[:, 0].tolist() == [PLOT.x, PLOT.right] and curve.points[0, 1] == curve.points[1, 1]
    view.set_mode("speed")
    assert view.frame(walk_data, layout, len(walk.clips), 0.0, joint).geometry.curves == []


# --- the cache ----------------------------------------------------------------------------------------

def test_the_geometry_is_rebuilt_only_when_its_key_changes():
    model = builders.model(builders.skeleton([-1, 0], [[0, 0, 0], [0, 1, 0]]), two_clips().clips)
    data, view = CurveData(model), shown_view()
    layout = layout_of(view)
    first = view.frame(data, layout, 0, 1.0, 0)
    assert view.builds == 1
    later = view.frame(data, layout, 0, 2.0, 0)                            # playing: only the playhead moves
    assert view.builds == 1 and later.geometry is first.geometry and later.playhead_x != first.playhead_x
    steps = [("mode", lambda: view.set_mode("quaternion")), ("joint", lambda: None),
             ("clip", lambda: None), ("pin", lambda: view.pin(0)),
             ("zoom", lambda: view.zoom(layout, 400, 1, 4.0)), ("rect", lambda: None)]
    builds = 1
    for what, change in steps:
        change()
        joint = 1 if what in ("joint", "clip", "pin", "zoom", "rect") else 0
        clip = 1 if what in ("clip", "pin", "zoom", "rect") else 0
        used = layout_of(view, 900, 600) if what == "rect" else layout
        view.frame(data, used, clip, 1.0, joint)
        builds += 1
        assert view.builds == builds, what
        view.frame(data, used, clip, 1.5, joint)                           # the same again: cached
        assert view.builds == builds, what
    other = CurveData(model)                                               # another model's data
    view.frame(other, layout_of(view, 900, 600), 1, 1.0, 1)
    assert view.builds == builds + 1
    # channels are built once per (clip, joint), however often the geometry is
    assert data.channel_builds == 4


# --- pins, colours, legend ---------------------------------------------------------------------------

def test_pinned_colours_are_stable():
    view = CurveView()
    assert view.pin(5) and view.pin(7) and view.pin(9)
    assert [view.colour_of(j) for j in (5, 7, 9)] == list(cv.PALETTE[:3])
    view.unpin(7)
    assert view.pin(11) and view.colour_of(11) == cv.PALETTE[1]            # the first free colour
    assert view.colour_of(5) == cv.PALETTE[0] and view.colour_of(9) == cv.PALETTE[2]
    assert view.pin(5) and view.colour_of(5) == cv.PALETTE[0]              # already pinned: kept
    assert view.colour_of(3) == cv.SELECTED_COLOUR
    assert view.shown_joints(3) == [3, 5, 9, 11] and view.shown_joints(9) == [9, 5, 11]
    assert view.shown_joints(-1) == [5, 9, 11]
    assert not view.toggle_pin(9) and view.toggle_pin(9) and view.colour_of(9) == cv.PALETTE[2]
    for joint in range(20, 40):
        view.pin(joint)
    assert len(view.pins) == len(cv.PALETTE) and not view.pin(99) and 99 not in view.pins
    assert not view.pin(-1)
    view.clear_pins()
    assert view.pins == {}


def test_pinned_joints_overlay_their_curves_with_a_legend(walk, walk_data):
    names = walk.skeleton.names
    view = shown_view()
    layout = layout_of(view)
    head, hips, arm = (names.index(n) for n in ("Head", "Hips", "LeftArm"))
    view.pin(head)
    view.pin(hips)
    g = view.frame(walk_data, layout, 0, 0.0, arm).geometry
    assert [(e.label, e.colour) for e in g.legend] == [("LeftArm", cv.SELECTED_COLOUR), ("Head", cv.PALETTE[0]),
                                                      ("Hips", cv.PALETTE[1])]
    assert [c.name for c in g.curves] == ["LeftArm"] * 3 + ["Head"] * 3 + ["Hips"] * 3
    shades = [tuple(np.float64(cv.PALETTE[1]) * f) for f in cv.SHADES[:3]]
    assert [c.colour for c in g.curves[6:]] == [pytest.approx(s) for s in shades]
    assert [t.key for t in g.ticks] == [arm, head, hips]
    # one y range for all: it holds every joint's values
    low, high = g.y_range
    for joint in (arm, head, hips):
        euler = walk_data.channels(0, joint).euler
        assert low < euler.min() and euler.max() < high
    # the selected joint pinned: its pin colour, first in the legend
    g = view.frame(walk_data, layout, 0, 0.0, hips).geometry
    assert [(e.label, e.colour) for e in g.legend] == [("Hips", cv.PALETTE[1]), ("Head", cv.PALETTE[0])]
    view.unpin(head)
    g = view.frame(walk_data, layout, 0, 0.0, hips).geometry
    assert [e.label for e in g.legend] == ["Hips", "x", "y", "z"] and g.legend[0].colour == cv.PALETTE[1]


# --- morph weights --------------------------------------------------------------------------------------

def test_the_weights_mode_on_the_animated_morph_cube():
    from game.io.load import load_model
    model = load_model(model_path(MORPH_CUBE))          # no joints, one mesh of two targets
    data, view = CurveData(model), shown_view()
    assert view.modes(model) == ("weights",) and view.cycle_mode(model) == "weights"
    layout = layout_of(view)
    frame = view.frame(data, layout, 0, 1.0, -1)
    g = frame.geometry
    clip = model.clips[0]
    assert [c.name for c in g.curves] == model.morph_slot_names() and [c.key for c in g.curves] == [0, 1]
    assert [(e.label, e.colour) for e in g.legend] == list(zip(model.morph_slot_names(), cv.PALETTE[:2]))
    library = ClipLibrary.for_model(model)
    for slot, curve in enumerate(g.curves):
        seconds, values = values_of(curve.points, g)
        assert np.allclose(values, library.sample_weights(0, seconds)[:, slot], atol=2e-3)
        keys = clip.weights.track(slot).times
        assert np.array_equal(g.ticks[slot].columns, np.unique(np.floor(x_at(keys, (0, clip.duration))).astype(int)))
    weights = library.sample_weights(0, data.weights(0, [0, 1]).times)
    low, high = g.y_range
    assert low < weights.min() and weights.max() < high
    assert frame.playhead_x == pytest.approx(x_at(1.0, (0, clip.duration)))
    assert list(data.slots_for([-1])) == [0, 1] and list(data.slots_for([])) == [0, 1]
    assert view.frame(data, layout, 0, 2.0, -1).geometry is g


def test_installing_a_model_keeps_only_what_still_applies(walk):
    from game.io.load import load_model
    cube = load_model(model_path(MORPH_CUBE))
    view = shown_view()
    view.set_mode("quaternion")
    view.pin(3)
    view.set_window(1.0, 2.0, 10.0)
    view.install(walk)
    assert view.mode == "quaternion" and view.pins == {} and view.window(10.0) == (0.0, 10.0)
    view.install(cube)
    assert view.mode == "weights" and view.shown
    view.install(walk)
    assert view.mode == "euler"
