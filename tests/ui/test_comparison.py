"""The window's A/B comparison logic (game/ui/comparison.py), without a
window: colours, strip heights and columns, B's clip, the beside offset,
and the measures against the report of game/analysis/compare.py."""
import os

import numpy as np
import pytest

from game.analysis import compare
from game.io.load import load_model
from game.ui import comparison
from game.ui.comparison import Comparing, beside_offset, clip_for_b, error_colors, strip_heights
from game.ui.timeline import TimelineLayout

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CMU = os.path.join(ROOT, "assets", "models", "01_01.bvh")
REDUCED = os.path.join(ROOT, "assets", "models", "01_01_every6.bvh")


def _model(path):
    model = load_model(path)
    model.source = path
    return model


@pytest.fixture(scope="module")
def cmu():
    return _model(CMU)


@pytest.fixture(scope="module")
def reduced():
    return _model(REDUCED)


def test_error_colors_run_green_yellow_red_by_relative_error():
    colors = error_colors(np.array([0.0, 1e-4, comparison.ERROR_GOOD, comparison.ERROR_WARN,
                                    comparison.ERROR_BAD, 0.5, np.nan]))
    assert np.allclose(colors[:3], comparison.GOOD_COLOR)
    assert np.allclose(colors[3], comparison.WARN_COLOR)
    assert np.allclose(colors[4:6], comparison.BAD_COLOR)
    assert np.allclose(colors[6], comparison.UNMATCHED_COLOR)
    between = error_colors(np.array([np.sqrt(comparison.ERROR_GOOD * comparison.ERROR_WARN)]))[0]
    assert np.allclose(between, (comparison.GOOD_COLOR + comparison.WARN_COLOR) / 2)   # log-midway


def test_strip_heights_are_log_scaled_from_the_floor_to_bad():
    h = strip_heights(np.array([0.0, comparison.STRIP_FLOOR, comparison.ERROR_BAD, 1.0, np.nan,
                                np.sqrt(comparison.STRIP_FLOOR * comparison.ERROR_BAD)]))
    assert h.tolist() == pytest.approx([0.0, 0.0, 1.0, 1.0, 0.0, 0.5])


def test_b_plays_the_given_clip_else_the_same_name_else_its_first(cmu, reduced):
    man = _model(os.path.join(ROOT, "assets", "models", "animation_with_skeleton.fbx"))
    assert clip_for_b(cmu, 0, reduced) == 0                     # "Motion" in both
    assert clip_for_b(cmu, -1, reduced) == 0                    # A at rest: B's first
    assert clip_for_b(cmu, 0, reduced, "0") == 0
    with pytest.raises(Exception, match="has no clip 'Dance'"):
        clip_for_b(cmu, 0, reduced, "Dance")
    assert clip_for_b(man, 0, cmu) == 0
    rest = _model(CMU)
    rest.clips = []
    assert clip_for_b(cmu, 0, rest) == -1


def test_beside_puts_the_boxes_apart_along_the_view_right():
    a = (np.array([-1.0, 0.0, -1.0]), np.array([1.0, 2.0, 1.0]))       # 2 wide
    b = (np.array([5.0, 0.0, 0.0]), np.array([9.0, 2.0, 1.0]))         # 4 wide, elsewhere
    right = np.array([1.0, 0.0, 0.0])
    shift = beside_offset(a, b, right)
    low_b, high_b = b[0] + shift, b[1] + shift
    assert shift[1] == 0.0 and shift[2] == 0.0
    assert low_b[0] == pytest.approx(a[1][0] + comparison.BESIDE_GAP * 4.0)   # the gap: of the wider
    assert (low_b[0] + high_b[0]) / 2 == pytest.approx(0.0 + 1.0 + 2.0 + 1.0)
    turned = beside_offset(a, a, np.array([0.0, 0.0, -1.0]))            # another view: along it
    assert turned[0] == 0.0 and turned[2] < -2.0


def test_the_measures_are_the_reports(cmu, reduced):
    """The strip is compare.compare's per-time maximum at A's frames, the
    error now compare.Comparison.error_at, for both alignments asked for."""
    comparing = Comparing(reduced, ((0, 0, 0), (1, 1, 1)))
    comparing.rebuild(cmu, 0)
    report = compare.compare(cmu, 0, reduced, 0)
    assert len(comparing.report.times) == 2748 <= comparison.STRIP_SAMPLES      # B ends 0.025 s sooner
    assert np.allclose(comparing.report.per_time_max, report.per_time_max)
    assert comparing.size == pytest.approx(report.skeleton_size)
    exact = compare.Comparison(cmu, 0, reduced, 0).error_at(8.03)
    assert np.allclose(comparing.error_now(8.03), exact, equal_nan=True)
    on_key = comparing.error_now(8.0)                     # frame 960 = B's key 160: the same pose
    assert np.nanmax(on_key) < 1e-3 < np.nanmax(exact)
    assert comparing.cycle_align() == "root" and comparing.report.align == "root"
    rooted = compare.compare(cmu, 0, reduced, 0, align="root")
    assert np.allclose(comparing.report.per_time_max, rooted.per_time_max)
    assert comparing.cycle_align() == "rigid" and comparing.cycle_align() == "none"


def test_the_strip_columns_hold_the_largest_error_in_each_pixel(cmu, reduced):
    comparing = Comparing(reduced, ((0, 0, 0), (1, 1, 1)))
    comparing.rebuild(cmu, 0)
    layout = TimelineLayout(500, 300, strip=True)
    duration = float(cmu.clips[0].duration)
    columns, heights, colors = comparing.strip_columns(layout, duration)
    x = np.floor(layout.x_of(comparing.report.times, duration)).astype(int)
    values = comparing.report.per_time_max
    assert columns.tolist() == sorted(set(x.tolist()))
    for k in (0, 100, len(columns) - 1):
        top = values[x == columns[k]].max()
        assert heights[k] == pytest.approx(strip_heights(np.array([top / comparing.size]))[0])
        assert np.allclose(colors[k], error_colors(np.array([top / comparing.size]))[0])
    assert heights[0] == 1.0 and np.allclose(colors[0], comparison.BAD_COLOR)   # the T-pose frame 0
    assert comparing.strip_columns(layout, duration) is comparing.strip_columns(layout, duration)


def test_long_clips_are_sampled_at_most_strip_samples_times(cmu, reduced, monkeypatch):
    """More frames than STRIP_SAMPLES: that many times, evenly over the span, its ends included."""
    assert comparison.strip_times(cmu, 0, reduced, 0) == compare.comparison_times(cmu, 0, reduced, 0)
    monkeypatch.setattr(comparison, "STRIP_SAMPLES", 1000)
    times = comparison.strip_times(cmu, 0, reduced, 0)
    span = compare.common_span(cmu, 0, reduced, 0)
    assert len(times) == 1000 and times[0] == 0.0 and times[-1] == pytest.approx(span)
    assert np.allclose(np.diff(times), span / 999)
    comparing = Comparing(reduced, ((0, 0, 0), (1, 1, 1)))
    comparing.rebuild(cmu, 0)
    assert len(comparing.report.times) == 1000


def test_no_joint_matching_is_one_model_error(cmu):
    other = _model(os.path.join(ROOT, "assets", "models", "animation_with_skeleton.fbx"))
    comparing = Comparing(other, ((0, 0, 0), (1, 1, 1)))
    with pytest.raises(Exception, match="no joint matches a joint of"):
        comparing.rebuild(cmu, 0)
    assert comparing.report is None and comparing.comparison is None


def test_the_hud_lines_name_b_the_matching_and_the_errors(cmu, reduced):
    comparing = Comparing(reduced, ((0, 0, 0), (1, 1, 1)), mode="beside")
    comparing.rebuild(cmu, 0)
    head, errors = comparing.hud_lines(8.03)
    assert head == "compare 01_01_every6.bvh (beside, align none): 38 joints matched"
    assert errors.startswith("error now ") and "clip max 10.7 (13%) at 0.008 s (EndSite_RFingers)" in errors
    with pytest.raises(ValueError, match="mode"):
        Comparing(reduced, None, mode="sideways")
    with pytest.raises(ValueError, match="align"):
        Comparing(reduced, None, align="sideways")


def test_the_shipped_b_is_the_reducer_s_output(tmp_path):
    """assets/models/01_01_every6.bvh is scripts/reduce_bvh.py's output for
    01_01.bvh: frames 0, 6, 12, ... and a frame time 6 times as long."""
    import importlib.util
    spec = importlib.util.spec_from_file_location("reduce_bvh", os.path.join(ROOT, "scripts", "reduce_bvh.py"))
    reducer = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(reducer)
    out = tmp_path / "b.bvh"
    assert reducer.reduce_bvh(CMU, 6, str(out)) == 459              # ceil(2752 / 6)
    assert out.read_text() == open(REDUCED).read()
    lines = out.read_text().splitlines()
    motion = lines.index("MOTION")
    assert lines[motion + 1:motion + 3] == ["Frames: 459", "Frame Time: 0.0499998"]
    source = open(CMU).read().splitlines()
    assert lines[motion + 3 + 2] == source[motion + 3 + 12]          # the third kept frame: frame 12
