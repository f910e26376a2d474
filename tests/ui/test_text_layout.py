"""game/ui/text_layout.py (issue 12, item 7): the text blocks never overlap
and stay inside the window at every size from 640x360 up; joint names are
decluttered (the selected one wins, the skipped ones are counted)."""
import itertools

import numpy as np
import pytest

from game.ui import text_layout
from game.ui.text_layout import Metrics, Rect, declutter, layout_text, overlaps

M = Metrics(8.0, 16.0)
SIZES = [(640, 360), (800, 600), (960, 540), (1280, 720), (1920, 1080)]
HUD = ["01_01.bvh   FPS 60.0",
       "clip [0] Motion     0.000 / 22.925 s   frame 0 of 0-2751   speed +1.00x   loop   playing",
       "camera orbit (C)   crossfade 0.25 s (O)   root moves (Y: in place)",
       "names: 300 shown, 300 hidden (N)", "H: help   F3: profiling"]
PANEL = ["Hips  (joint 0)", "parent    (root)", "children  " + ", ".join(f"Child{k}" for k in range(40))] + \
        [f"world t   {k:10.4f}{k:10.4f}{k:10.4f}" for k in range(9)]
HELP = [f"{'Shift+Ctrl+' + str(k):<20} does thing number {k}" for k in range(40)]
ERROR = "error: /home/user/assimp/models/X/BCN_Epileptic.X: not a model assimp can read (still showing the previous model)"


@pytest.mark.parametrize("size", SIZES)
@pytest.mark.parametrize("help_on", [False, True])
@pytest.mark.parametrize("profile", [[], ["profiling (F3)   ms"] + ["Animation  1.00"] * 6])
def test_blocks_never_overlap_and_stay_inside(size, help_on, profile):
    width, height = size
    placed = layout_text(width, height, M, hud=HUD, panel=PANEL, profile=profile, status=ERROR,
                         help_lines=HELP if help_on else [], status_metrics=Metrics(10.0, 20.0))
    assert "hud" in placed.boxes and "status" in placed.boxes       # always room for these two
    for (a, ra), (b, rb) in itertools.combinations(placed.boxes.items(), 2):
        assert not overlaps(ra, rb), (a, ra, b, rb)
    for name, box in placed.boxes.items():
        assert text_layout.inside(box, width, height), (name, box)
        metrics = Metrics(10.0, 20.0) if name == "status" else M
        widest = max(len(s) for s in placed.lines[name]) * metrics.char_width
        assert widest <= box.width - 2 * text_layout.PAD + 1e-9
        assert len(placed.lines[name]) * metrics.line_height <= box.height - 2 * text_layout.PAD + 1e-9
    assert placed.boxes["hud"].y >= 82                           # above the timeline (its top 72 + 10)


def test_long_lines_end_with_an_ellipsis_and_cut_blocks_say_so():
    placed = layout_text(640, 360, M, hud=HUD, panel=PANEL)
    assert placed.lines["hud"][1].endswith(text_layout.ELLIPSIS)
    assert placed.lines["panel"][-1].startswith("... +")
    assert text_layout.ellipsize("abcdef", 4) == "abc\u2026" and text_layout.ellipsize("abc", 4) == "abc"


def test_wide_window_puts_the_panel_beside_the_hud():
    placed = layout_text(1920, 1080, M, hud=HUD, panel=PANEL[:2] + PANEL[3:])
    hud, panel = placed.boxes["hud"], placed.boxes["panel"]
    assert panel.right == 1910 and panel.top == 1070 and panel.x > hud.right


def test_declutter_selected_wins_and_hidden_are_counted():
    names = ["LeftHip", "RightHip", "EndSite_LeftWrist", "Far"]
    xs = np.array([100.0, 102.0, 101.0, 400.0])
    ys = np.array([100.0, 101.0, 99.0, 300.0])
    placed, hidden = declutter(xs, ys, names, M, 640, 360, first=2)
    assert [k for k, _ in placed] == [2, 3] and hidden == 2
    placed, hidden = declutter(xs, ys, names, M, 640, 360)
    assert [k for k, _ in placed] == [0, 3] and hidden == 2
    for (_, a), (_, b) in itertools.combinations(placed, 2):
        assert not overlaps(a, b)


def test_declutter_keeps_names_off_the_blocks_and_inside():
    names = ["A", "B", "C"]
    placed, hidden = declutter(np.array([10.0, 630.0, np.nan]), np.array([10.0, 10.0, 10.0]), names, M,
                               640, 360, blocked=[Rect(0, 0, 100, 100)])
    assert placed == [] and hidden == 2                            # blocked, off the edge; NaN not counted
