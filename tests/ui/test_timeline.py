"""Timeline logic: layout, pixels <-> seconds, hit tests, key ticks, flip marks,
the clip list and scrubbing.  No GL."""
import os

import numpy as np
import pytest

from game.analysis import diagnostics
from game.core import topology
from game.ui import timeline
from game.ui.timeline import ClipListLayout, ClipListState, Rect, Scrub, TimelineLayout

import builders
from builders import axis_angle

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BVH = os.path.join(ROOT, "assets", "models", "01_01.bvh")

# An 800 x 600 framebuffer (pixels, origin bottom-left):
#   bar         x 10..790, y 10..50      time axis x 18 (0 s) .. 782 (duration)
#   clip name   x 10..290, y 52..72      frame label x 290..790, y 52..72
W, H = 800, 600


@pytest.fixture
def layout():
    return TimelineLayout(W, H)


def test_layout_rectangles(layout):
    assert layout.bar == Rect(10, 10, 780, 40)
    assert layout.clip_name == Rect(10, 52, 280, 20)
    assert layout.frame_label == Rect(290, 52, 500, 20)
    assert (layout.axis_left, layout.axis_right, layout.top) == (18, 782, 72)


def test_narrow_window_keeps_a_usable_bar():
    tiny = TimelineLayout(12, 30)
    assert tiny.bar.width == 1 and tiny.axis_right == tiny.axis_left + 1
    assert tiny.clip_name.width == 0.5
    assert tiny.seconds_at(1000, 2.0) == 2.0 and tiny.x_of(2.0, 2.0) == tiny.axis_right


def test_x_of_maps_zero_and_duration_to_the_axis_ends_and_clamps(layout):
    assert layout.x_of(0.0, 4.0) == 18 and layout.x_of(4.0, 4.0) == 782
    assert layout.x_of(2.0, 4.0) == 400
    assert layout.x_of(-1.0, 4.0) == 18 and layout.x_of(9.0, 4.0) == 782
    assert np.array_equal(layout.x_of(np.array([0.0, 1.0, 5.0]), 4.0), [18, 209, 782])
    for bad in (0.0, -1.0, float("nan")):
        assert layout.x_of(3.0, bad) == 18


def test_seconds_at_inverts_x_of_and_clamps(layout):
    for seconds in np.linspace(0, 4.0, 17):
        assert layout.seconds_at(layout.x_of(seconds, 4.0), 4.0) == pytest.approx(seconds, abs=1e-12)
    assert layout.seconds_at(0, 4.0) == 0.0 and layout.seconds_at(5000, 4.0) == 4.0
    assert layout.seconds_at(400, 0.0) == 0.0 and layout.seconds_at(400, float("nan")) == 0.0


@pytest.mark.parametrize("x, y, what", [
    (10, 10, "bar"), (789.9, 49.9, "bar"), (400, 30, "bar"), (790, 30, None), (400, 50, None),
    (9, 30, None), (10, 52, "clip_name"), (289, 71, "clip_name"), (290, 60, None), (400, 60, None),
    (100, 300, None)])
def test_hit(layout, x, y, what):
    assert layout.hit(x, y) == what


def test_frame_label():
    # 0.1 * 3 is 0.30000000000000004: still frame 3
    assert timeline.frame_label(0.1 * 3, 2.0, 0.1) == "frame 3 of 0-20   0.300 / 2.000 s"
    assert timeline.frame_label(0.0, 0.0, 1 / 30) == "frame 0 of 0-0   0.000 / 0.000 s"


def test_the_last_frame_reads_as_the_end_of_a_range_counted_from_0():
    # 2 s at 10 frames/s: 21 frames, 0..20; at the end the label says frame 20 of 0-20
    # (not "20 / 20", which reads as the 20th of 20 frames), as the HUD does
    from game.ui import hud
    assert timeline.frame_label(2.0, 2.0, 0.1) == "frame 20 of 0-20   2.000 / 2.000 s"
    assert timeline.frame_label(2.0, 2.0, 0.1).startswith(hud.frame_text(2.0, 2.0, 0.1))


def test_frame_label_of_a_real_clip():
    from game.anim.clip_library import ClipLibrary
    from game.io.load import load_model
    model = load_model(BVH)
    library = ClipLibrary.for_model(model)
    text = timeline.frame_label(1.0, float(library.durations[0]), float(library.frame_seconds[0]))
    assert text == "frame 120 of 0-2751   1.000 / 22.925 s"


# --- key ticks

def tick_clip():
    # joint 1: translation at 0, 0.5, 1; rotation at 0, 0.25, 0.5; scale once at 1.0
    # joint 2: rotation at 0.75 only
    q = [axis_angle((0, 0, 1), d) for d in (0, 10, 20)]
    return builders.clip(1.0, translation={1: ([0.0, 0.5, 1.0], np.zeros((3, 3)))},
                         rotation={1: ([0.0, 0.25, 0.5], q), 2: ([0.75], q[:1])},
                         scale={1: ([1.0], [1.0])})


def test_key_times_are_the_union_over_kinds():
    clip = tick_clip()
    assert list(timeline.key_times(clip, 1)) == [0.0, 0.25, 0.5, 1.0]
    assert list(timeline.key_times(clip, [1, 2])) == [0.0, 0.25, 0.5, 0.75, 1.0]
    assert len(timeline.key_times(clip, 0)) == 0 and len(timeline.key_times(None, 1)) == 0


def test_joint_ticks_are_pixels(layout):
    skel = builders.skeleton([-1, 0, 1], np.zeros((3, 3)))
    ticks = timeline.joint_ticks(layout, tick_clip(), skel, 1)
    assert list(ticks) == [18, 209, 400, 782]          # 0, 0.25, 0.5, 1.0 of 764 px
    assert ticks.dtype == np.int64
    assert len(timeline.joint_ticks(layout, None, skel, 1)) == 0


def test_ticks_include_the_hidden_helpers_folded_into_the_joint(layout):
    #   j0 root -- j1 (hidden helper, rotation keys) -- j2 (translation keys)
    skel = builders.skeleton([-1, 0, 1], np.zeros((3, 3)))
    skel.hidden[1] = True
    clip = builders.clip(1.0, translation={2: ([0.0, 1.0], np.zeros((2, 3)))},
                         rotation={1: ([0.5], [[1.0, 0, 0, 0]]), 0: ([0.25], [[1.0, 0, 0, 0]])})
    assert topology.folded_joints(skel.parents, skel.hidden, 2) == [2, 1]     # what is folded in
    assert list(timeline.joint_ticks(layout, clip, skel, 2)) == [18, 400, 782]


def test_dense_keys_give_at_most_one_tick_per_pixel():
    layout = TimelineLayout(116, 100)           # axis 18 .. 98: 80 pixels
    times = np.linspace(0, 10.0, 10_001)
    clip = builders.clip(10.0, rotation={0: (times, np.tile([1.0, 0, 0, 0], (len(times), 1)))})
    ticks = timeline.joint_ticks(layout, clip, builders.skeleton([-1], [[0, 0, 0]]), 0)
    assert list(ticks) == list(range(18, 99))   # every column of the axis, once
    assert np.all(np.diff(ticks) > 0)


def test_ticks_of_a_real_joint(layout):
    from game.io.load import load_model
    model = load_model(BVH)
    clip = model.clips[0]
    hips = model.skeleton.names.index("Hips")
    ticks = timeline.joint_ticks(layout, clip, model.skeleton, hips)
    times = np.unique(np.concatenate([clip.tracks(k).track(hips).times for k in ("translation", "rotation")]))
    expected = sorted({int(np.floor(layout.x_of(t, clip.duration))) for t in times})
    assert list(ticks) == expected and ticks[0] == 18 and len(ticks) <= 782 - 18 + 1


# --- flip marks

def test_flip_pixels_per_kind_and_joint(layout):
    # joint 1: sign flip at 0.25 s and a jump (60 deg in 0.01 s) at 0.5 s; joint 3: sign flip at 1.0 s
    z = (0, 0, 1)
    clip = builders.clip(1.0, rotation={
        1: ([0.0, 0.25, 0.49, 0.5], [axis_angle(z, 0), -axis_angle(z, 0), -axis_angle(z, 0),
                                     -axis_angle(z, 60)]),
        3: ([0.0, 1.0], [axis_angle(z, 0), -axis_angle(z, 1)])})
    table = diagnostics.rotation_flips(clip)
    everything = timeline.flip_pixels(layout, table, 1.0)
    assert list(everything["sign"]) == [209, 782] and list(everything["jump"]) == [400]
    one = timeline.flip_pixels(layout, table, 1.0, joints=3)
    assert list(one["sign"]) == [782] and len(one["jump"]) == 0
    none = timeline.flip_pixels(layout, diagnostics.FlipTable.empty(), 1.0)
    assert len(none["sign"]) == len(none["jump"]) == 0


# --- clip list

def clips_model(count):
    skel = builders.skeleton([-1], [[0, 0, 0]])
    clips = [builders.clip(1.0 + i, name=f"c{i}", rotation={0: ([0.0, 1.0], [[1.0, 0, 0, 0]] * 2)},
                           translation={0: ([0.0], [[0, 0, 0]])}) for i in range(count)]
    return builders.model(skel, clips)


def test_clip_rows():
    rows = timeline.clip_rows(clips_model(3))
    assert [(r.index, r.name, r.duration, r.keys) for r in rows] == [
        (0, "c0", 1.0, 3), (1, "c1", 2.0, 3), (2, "c2", 3.0, 3)]
    assert rows[1].text() == "[1] c1  2.00 s  3 keys"
    assert timeline.clip_rows(clips_model(0)) == []


def test_clip_list_layout_rows_and_hits(layout):
    #   rows stack upwards from y = 74 (timeline top + 2): slot 0 on top
    #   slot 0: y 114..134, slot 1: y 94..114, slot 2: y 74..94
    rows = ClipListLayout(layout, 3)
    assert rows.visible == 3 and rows.panel == Rect(10, 74, 420, 60)
    assert rows.row_rect(0) == Rect(10, 114, 420, 20) and rows.row_rect(2) == Rect(10, 74, 420, 20)
    assert rows.row_at(20, 133) == 0 and rows.row_at(20, 114) == 0 and rows.row_at(20, 113.9) == 1
    assert rows.row_at(20, 74) == 2 and rows.row_at(20, 73.9) is None
    assert rows.row_at(430, 100) is None and rows.row_at(20, 134) is None
    assert rows.row_at(20, 120, first=5) == 5
    for y in np.arange(60, 150, 0.5):                   # the same rows as row_rect draws
        inside = [slot for slot in range(3) if rows.row_rect(slot).contains(20, y)]
        assert rows.row_at(20, y) == (inside[0] if inside else None)


def test_clip_list_fits_the_window():
    short = ClipListLayout(TimelineLayout(800, 200), 50)    # (200 - 72 - 10) // 20 = 5 rows
    assert short.visible == 5
    assert ClipListLayout(TimelineLayout(800, 80), 50).visible == 1
    assert ClipListLayout(TimelineLayout(800, 600), 0).visible == 0


def test_clip_list_keyboard():
    state = ClipListState(10)
    assert state.key("DOWN", 4) == (False, None)        # closed: nothing consumed
    state.open(current=2, visible=4)
    assert state.is_open and state.highlight == 2 and state.first == 0
    assert state.key("DOWN", 4) == (True, None) and state.highlight == 3 and state.first == 0
    state.key("DOWN", 4)
    assert state.highlight == 4 and state.first == 1    # scrolled to keep it shown
    state.key("PAGEDOWN", 4)
    assert state.highlight == 8 and state.first == 5
    state.key("END", 4)
    assert state.highlight == 9 and state.first == 6
    state.key("DOWN", 4)
    assert state.highlight == 9                         # clamped, no wrap
    state.key("HOME", 4)
    assert state.highlight == 0 and state.first == 0
    state.key("UP", 4)
    assert state.highlight == 0
    assert state.key("SPACE", 4) == (False, None)       # not a list key: left to the viewer
    state.move(3, 4)
    assert state.key("RETURN", 4) == (True, 3) and not state.is_open
    state.open(7, 4)
    assert state.key("ESCAPE", 4) == (True, None) and not state.is_open


def test_clip_list_open_clamps_and_toggles():
    state = ClipListState(3)
    state.open(99, 2)
    assert state.highlight == 2 and state.first == 1
    state.toggle(0, 2)
    assert not state.is_open
    state.toggle(0, 2)
    assert state.is_open and state.highlight == 0
    empty = ClipListState(0)
    empty.open(0, 5)
    assert not empty.is_open


def test_clip_list_click(layout):
    state = ClipListState(10)
    rows = ClipListLayout(layout, 10)
    assert state.click(rows, 20, rows.row_rect(1).y + 5) is None     # closed: nothing
    state.open(0, rows.visible)
    state.first = 2
    assert state.click(rows, 20, rows.row_rect(1).y + 5) == 3 and not state.is_open
    state.open(0, rows.visible)
    assert state.click(rows, 600, 300) is None and not state.is_open  # outside: closes


# --- scrubbing

def test_scrub_press_drag_release(layout):
    scrub = Scrub()
    assert scrub.press(layout, 400, 300, 4.0) is None and not scrub.active   # not on the bar
    assert scrub.drag(layout, 400, 4.0) is None
    assert scrub.press(layout, 400, 30, 4.0, playing=True) == 2.0
    assert scrub.active and scrub.was_playing
    assert scrub.drag(layout, 209, 4.0) == 1.0
    assert scrub.drag(layout, -50, 4.0) == 0.0                  # off the bar: clamped
    assert scrub.drag(layout, 5000, 4.0) == 4.0
    assert scrub.release(layout, 782, 4.0) == 4.0 and not scrub.active
    assert scrub.drag(layout, 400, 4.0) is None and scrub.release(layout, 400, 4.0) is None


def test_click_on_the_bar_is_a_jump(layout):
    scrub = Scrub()
    x = layout.x_of(3.0, 4.0)
    assert scrub.press(layout, x, 20, 4.0) == pytest.approx(3.0)
    assert scrub.release(layout, x, 4.0) == pytest.approx(3.0)
    assert not scrub.was_playing and not scrub.active


def test_scrub_cancel_and_zero_length_clip(layout):
    scrub = Scrub()
    assert scrub.press(layout, 600, 20, 0.0) == 0.0
    scrub.cancel()
    assert not scrub.active and scrub.release(layout, 600, 0.0) is None
