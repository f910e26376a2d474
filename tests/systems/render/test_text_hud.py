"""The HUD pass (systems/render/text.py ``Hud``) through the real renderer
(pyglet + EGL + Mesa, offscreen; fails, not skips, without a GL context).

Issue 12, item 6: the HUD is not throttled any more: every drawn frame's HUD
text is that frame's ``viewer.hud_text()`` (time, pause, camera mode, crowd
changes at once), its frame number agrees with the timeline's frame label,
and only the lines whose text changed are laid out again.
"""
import os
import re

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
BOXING = os.path.join(ROOT, "assets", "models", "Boxing_Toes.bvh")
SIZE = (640, 480)
FRAME = re.compile(r"frame \d+ of 0-\d+")


@pytest.fixture
def scene(window):
    from game.app.viewer import Viewer
    from systems.render.render import RenderSystem
    viewer = Viewer(BOXING, synchronous=True)
    renderer = RenderSystem(viewer.world.store)
    yield viewer, renderer
    viewer.close()


def draw(window, viewer, renderer, dt=1 / 60):
    """One frame: the systems' step of ``dt`` seconds, then the draw (HUD and UI)."""
    viewer.step_once(dt)
    window.switch_to()
    renderer.draw(*SIZE, viewer.hud_text(), "", viewer.ui)


def changes(viewer):
    """A change per frame of what the HUD shows (time, pause, mode, crowd, FPS)."""
    playback = viewer.playback()
    yield lambda: None                                        # time moves on by itself
    yield lambda: setattr(playback, "playing", False)
    yield lambda: setattr(playback, "seconds", 0.5)
    yield lambda: setattr(viewer.camera, "mode", "fly")
    yield lambda: viewer.resize_crowd(4)
    yield lambda: setattr(playback, "playing", True)
    yield lambda: setattr(viewer, "fps", 42.0)
    yield lambda: viewer.resize_crowd(1)
    yield lambda: setattr(viewer.camera, "mode", "orbit")
    yield lambda: None


def test_every_frame_draws_that_frames_hud_text(window, scene):
    viewer, renderer = scene
    for change in changes(viewer):
        change()
        draw(window, viewer, renderer)
        drawn, wanted = renderer.text.hud.text.split("\n"), viewer.hud_text().split("\n")
        assert len(drawn) == len(wanted)                          # lines cut to the window (item 7)
        assert all(d == w or (d.endswith("\u2026") and w.startswith(d[:-1])) for d, w in zip(drawn, wanted))


def test_hud_frame_number_matches_the_timeline_in_each_image(window, scene):
    viewer, renderer = scene
    for _ in range(5):
        draw(window, viewer, renderer, dt=0.1)
        hud_frame = FRAME.search(renderer.text.hud.text).group()
        timeline_frame = FRAME.search(renderer.ui_draw.frame_text.text).group()
        assert hud_frame == timeline_frame


def test_only_changed_lines_are_laid_out_again(window, scene):
    viewer, renderer = scene
    viewer.playback().playing = True
    draw(window, viewer, renderer)
    lines = len(renderer.text.hud.labels)
    assert renderer.text.hud.relaid == lines                  # the first frame lays out all
    draw(window, viewer, renderer)
    assert renderer.text.hud.relaid == 1                      # the playback line only
    viewer.playback().playing = False
    draw(window, viewer, renderer)
    draw(window, viewer, renderer)
    assert renderer.text.hud.relaid == 0                      # paused: nothing changed
