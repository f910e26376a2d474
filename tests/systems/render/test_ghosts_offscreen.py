"""The ghosts (onion skin) drawn offscreen through the real pyglet + EGL +
Mesa, read back by pixels: they appear where their skeleton and mesh
project, past ones in the trail's past colour and future ones in its future
colour, fading away from now, translucent over an opaque framebuffer; all
ghosts of a mesh in one instanced draw; nothing when they are off.

If no OpenGL context can be made these tests fail with the reason (they are
not skipped): ./test.sh installs Mesa's EGL and software driver.
"""
import os

import numpy as np
import pytest

from game.anim.ghosts import OPACITY, GhostSettings

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
BOXING = os.path.join(ROOT, "assets", "models", "Boxing_Toes.bvh")
FBX = os.path.join(ROOT, "assets", "models", "animation_with_skeleton.fbx")
SIZE = (400, 300)


def _scene(path, crowd=1, seconds=6.5):
    from game.app.viewer import Viewer
    from systems.render.render import RenderSystem
    viewer = Viewer(path, synchronous=True, crowd=crowd)
    playback = viewer.playback()
    playback.playing = False
    playback.seconds = seconds
    viewer.overlays.grid = False
    return viewer, RenderSystem(viewer.world.store)


@pytest.fixture
def boxing(window):
    viewer, renderer = _scene(BOXING)
    yield viewer, renderer
    viewer.close()


@pytest.fixture
def fbx(window):
    viewer, renderer = _scene(FBX, seconds=0.3)
    yield viewer, renderer
    viewer.close()


def render(window, viewer, renderer, settings=None, rgba=False):
    """The frame (rows bottom-up, RGB ints; RGBA with ``rgba``) with the ghosts set to ``settings``."""
    import pyglet
    viewer.world.store.ghosts.settings = settings or GhostSettings()
    viewer.step_once(0.0)
    window.switch_to()
    renderer.draw(*SIZE, "", "")
    data = pyglet.image.get_buffer_manager().get_color_buffer().get_image_data().get_data("RGBA", SIZE[0] * 4)
    image = np.frombuffer(data, np.uint8).reshape(SIZE[1], SIZE[0], 4).astype(int)
    return image if rgba else image[..., :3]


def view_proj(viewer):
    from game.ui import camera_math
    return camera_math.projection_matrix(viewer.camera, SIZE[0] / SIZE[1]) @ camera_math.view_matrix(viewer.camera)


def ghost_pixels(viewer, ghost, on_screen=True):
    """(x, y) framebuffer pixels of ghost ``ghost``'s visible joints (None:
    the first character's), those on screen (else all, in joint order)."""
    from game.ui import camera_math
    group = viewer.playback().slot.group if ghost is None else viewer.world.store.ghosts.group
    row = viewer.playback().slot.row if ghost is None else ghost
    visible = viewer.model.skeleton.visible_indices()
    pixels = camera_math.project(view_proj(viewer), group.world[row, visible, :3, 3], *SIZE)[:, :2]
    inside = (pixels[:, 0] > 2) & (pixels[:, 0] < SIZE[0] - 3) & (pixels[:, 1] > 2) & (pixels[:, 1] < SIZE[1] - 3)
    return np.round(pixels[inside] if on_screen else pixels).astype(int)


def near(mask, pixels, radius=2):
    """Per pixel (x, y): whether ``mask`` is set within ``radius``."""
    return np.array([mask[y - radius:y + radius + 1, x - radius:x + radius + 1].any() for x, y in pixels])


def blended(color, alpha):
    """A colour (RGB 0..1) drawn with ``alpha`` over the background, in 0..255."""
    from systems.render.render import BACKGROUND
    return 255 * (alpha * np.asarray(color) + (1 - alpha) * np.asarray(BACKGROUND[:3]))


def found(image, rgb, tolerance=3.0):
    """How many pixels of ``image`` are ``rgb`` (0..255) within ``tolerance`` per channel."""
    return int(np.all(np.abs(image - np.asarray(rgb)) <= tolerance, axis=-1).sum())


ONE_EACH_SIDE = GhostSettings(True, 1, 0.5, "seconds")       # far from now: apart from the character


def test_the_ghost_skeletons_appear_where_their_joints_are(window, boxing):
    viewer, renderer = boxing
    viewer.overlays.mesh = False
    off = render(window, viewer, renderer)
    on = render(window, viewer, renderer, ONE_EACH_SIDE)
    shown = viewer.world.store.ghosts
    assert shown.count == 2
    changed = np.abs(on - off).sum(axis=-1) > 6
    for ghost in range(shown.count):
        pixels = ghost_pixels(viewer, ghost)
        assert len(pixels) > 10 and near(changed, pixels).mean() > 0.9
    # and nothing changed far from every ghost joint
    every = np.concatenate([ghost_pixels(viewer, g) for g in range(shown.count)])
    ys, xs = np.nonzero(changed)
    nearest = np.min(np.hypot(xs[:, None] - every[None, :, 0], ys[:, None] - every[None, :, 1]), axis=1)
    assert nearest.max() < 40                                      # the bones between them at most


def test_past_ghosts_are_the_trails_past_colour_and_future_ones_its_future_colour(window, boxing):
    from systems.render.lines import TRAIL_FUTURE, TRAIL_PAST
    viewer, renderer = boxing
    viewer.overlays.mesh = viewer.overlays.joints = False            # bones: lines, unlit
    off = render(window, viewer, renderer)
    on = render(window, viewer, renderer, ONE_EACH_SIDE)
    shown = viewer.world.store.ghosts
    assert sorted(shown.past.tolist()) == [False, True] and np.allclose(shown.alpha, OPACITY)
    assert found(off, blended(TRAIL_PAST, OPACITY)) == found(off, blended(TRAIL_FUTURE, OPACITY)) == 0
    assert found(on, blended(TRAIL_PAST, OPACITY)) > 20
    assert found(on, blended(TRAIL_FUTURE, OPACITY)) > 20
    # each where its ghost is: the past colour around the past ghost's joints
    for ghost, past in enumerate(shown.past):
        color = blended(TRAIL_PAST if past else TRAIL_FUTURE, OPACITY)
        mask = np.all(np.abs(on - color) <= 3, axis=-1)
        assert near(mask, ghost_pixels(viewer, ghost), radius=6).mean() > 0.5


def test_ghosts_fade_away_from_now(window, boxing):
    from systems.render.lines import TRAIL_PAST
    viewer, renderer = boxing
    viewer.overlays.mesh = viewer.overlays.joints = False
    on = render(window, viewer, renderer, GhostSettings(True, 3, 0.3, "seconds"))
    alpha = viewer.world.store.ghosts.alpha
    assert np.allclose(sorted(set(np.round(alpha, 6))), OPACITY * np.array([1, 2, 3]) / 3)
    counts = [found(on, blended(TRAIL_PAST, a)) for a in OPACITY * np.array([3, 2, 1]) / 3]
    assert all(n > 10 for n in counts), counts                    # each distance its own strength


def test_the_ghost_meshes_are_drawn_tinted_in_one_instanced_draw(window, fbx, monkeypatch):
    from systems.render import gl_draw
    viewer, renderer = fbx
    viewer.overlays.joints = viewer.overlays.bones = False
    off = render(window, viewer, renderer)
    draws = []
    real = gl_draw.MeshBuffer.draw
    monkeypatch.setattr(gl_draw.MeshBuffer, "draw",
                        lambda self, instances=1: (draws.append(instances), real(self, instances)))
    settings = GhostSettings(True, 2, 0.1, "seconds")
    on = render(window, viewer, renderer, settings)
    assert draws == [1, 4]                            # the character's mesh, then its 4 ghosts at once
    changed = np.abs(on - off).sum(axis=-1) > 6
    assert changed.sum() > 300
    reddish = changed & (on[..., 0] > on[..., 2] + 40)             # the past: orange over the background
    bluish = changed & (on[..., 2] > on[..., 0] + 40)              # the future: blue
    assert reddish.sum() > 50 and bluish.sum() > 50
    # only about the ghosts' skeletons (the mesh wraps round them)
    every = np.concatenate([ghost_pixels(viewer, g) for g in range(viewer.world.store.ghosts.count)])
    ys, xs = np.nonzero(changed)
    nearest = np.min(np.hypot(xs[:, None] - every[None, :, 0], ys[:, None] - every[None, :, 1]), axis=1)
    assert nearest.max() < 30


def test_the_framebuffer_stays_opaque_under_the_ghosts(window, fbx):
    viewer, renderer = fbx
    image = render(window, viewer, renderer, GhostSettings(True, 3, 0.1, "seconds"), rgba=True)
    assert np.all(image[..., 3] == 255)


def test_no_ghosts_when_they_are_off_or_there_are_none(window, boxing):
    viewer, renderer = boxing
    base = render(window, viewer, renderer)
    assert np.array_equal(render(window, viewer, renderer, GhostSettings(False, 3, 0.5, "seconds")), base)
    viewer.playback().clip = viewer.library.clip_count              # the rest pose: nothing to show
    rest = render(window, viewer, renderer)
    assert np.array_equal(render(window, viewer, renderer, ONE_EACH_SIDE), rest)
    assert viewer.world.store.ghosts.count == 0


def test_ghosts_are_drawn_with_the_crowd_on(window):
    viewer, renderer = _scene(BOXING, crowd=4)
    try:
        viewer.overlays.mesh = False
        off = render(window, viewer, renderer)
        on = render(window, viewer, renderer, ONE_EACH_SIDE)
        changed = np.abs(on - off).sum(axis=-1) > 6
        first = viewer.playback().slot
        assert np.allclose(viewer.world.store.ghosts.group.placement, first.group.placement[first.row])
        for ghost in range(2):
            assert near(changed, ghost_pixels(viewer, ghost)).mean() > 0.8
    finally:
        viewer.close()
