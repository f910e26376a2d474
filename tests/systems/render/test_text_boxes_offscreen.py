"""The text pass through the real renderer (pyglet + EGL + Mesa, offscreen;
fails, not skips, without a GL context), issue 12, item 7: at every window
size from 640x360 up, with the inspector open, the names (N), help and an
error status on, the drawn text boxes (blocks and name labels) overlap
nowhere and lie inside the window; each HUD line's laid-out width fits its box."""
import itertools
import os

import pytest

from game.ui.text_layout import PAD, inside, overlaps

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
CMU = os.path.join(ROOT, "assets", "models", "01_01.bvh")
STATUS = "error: /home/user/assimp/models/X/BCN_Epileptic.X: not a model assimp can read"


@pytest.mark.parametrize("size", [(640, 360), (800, 600), (960, 540), (1280, 720), (1920, 1080)])
@pytest.mark.parametrize("help_on", [False, True])
def test_no_drawn_text_box_overlaps_another(size, help_on):
    from game.app import screenshot
    width, height = size
    window = screenshot.offscreen_window(width, height)   # first: pyglet headless
    from game.app.viewer import Viewer
    from systems.render.render import RenderSystem
    viewer = Viewer(CMU, synchronous=True, select="LeftHand")
    try:
        viewer.playback().playing = False
        viewer.overlays.names, viewer.overlays.help = True, help_on
        renderer = RenderSystem(viewer.world.store)
        viewer.step_once(0.0)
        window.switch_to()
        renderer.draw(width, height, viewer.hud_text(), STATUS, viewer.ui)
        boxes = renderer.text.boxes
        kinds = [name for name, _ in boxes]
        assert {"hud", "status"} <= set(kinds)
        shown, hidden = kinds.count("name"), renderer.text.labels.hidden
        assert shown + hidden >= 20 and (shown >= 1 or help_on or height < 600)
        assert f"names: {shown} shown, {hidden} hidden" in renderer.text.hud.text
        assert ("help" in kinds) == help_on or height < 600
        for (a, ra), (b, rb) in itertools.combinations(boxes, 2):
            assert not overlaps(ra, rb), (a, ra, b, rb)
        assert all(inside(box, width, height) for _, box in boxes)
        hud = renderer.text.placed.boxes["hud"]
        assert all(label.content_width <= hud.width - 2 * PAD + 1 for label in renderer.text.hud.labels)
        if renderer.ui_draw.inspector_rect is not None:
            assert renderer.ui_draw.inspector_rect == tuple(renderer.text.placed.boxes["panel"].__dict__.values())
    finally:
        viewer.close()
        window.close()


@pytest.mark.parametrize("size", [(640, 360), (1280, 720)])
def test_an_open_clip_list_of_many_clips_stays_clear_of_the_text(size):
    """A file with 60 clips (the one clip's row, 60 times): the open list
    reaches half way up (or 8 rows) and every text block stays above it."""
    from game.app import screenshot
    width, height = size
    window = screenshot.offscreen_window(width, height)
    from game.app.viewer import Viewer
    from systems.render.render import RenderSystem
    viewer = Viewer(CMU, synchronous=True, select="LeftHand")
    try:
        viewer.ui.data.rows = viewer.ui.data.rows * 60
        viewer.input.press("TAB")
        viewer.step_once(0.0)
        assert viewer.ui.clip_list.is_open
        renderer = RenderSystem(viewer.world.store)
        window.switch_to()
        renderer.draw(width, height, viewer.hud_text(), STATUS, viewer.ui)
        panel = viewer.ui.list_layout.panel
        assert viewer.ui.list_layout.visible == max(8, int((height / 2 - panel.y) // 20))
        assert panel.top <= max(height / 2, panel.y + 8 * 20)
        for name, box in renderer.text.placed.boxes.items():
            assert not overlaps(box, panel), (name, box, panel)
        assert "hud" in renderer.text.placed.boxes
    finally:
        viewer.close()
        window.close()
