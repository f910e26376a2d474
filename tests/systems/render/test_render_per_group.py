"""What the renderer keeps per character group (systems/render/per_group.py).

A value per CharacterGroup *object*: rebuilt when a new group reuses the id
of a freed one (the mesh cache once drew an old model's GPU meshes for a new
group that way), dropped and released when its group leaves the store, and
nothing hung on the groups.  An id collision is made deterministic by
replacing ``id`` inside the render modules (no waiting for the allocator to
reuse an address).  The first tests need no GL; the last ones draw offscreen
(pyglet + EGL + Mesa, as tests/systems/render/test_render_offscreen.py).
"""
import builtins
import os
import sys
import weakref

import numpy as np

from systems.render.per_group import PerGroup

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
FBX = os.path.join(ROOT, "assets", "models", "animation_with_skeleton.fbx")
SIZE = (320, 240)


class Group:
    """A stand-in for a CharacterGroup (the cache only needs identity)."""


class Built:
    """A cached value that remembers the group it was built for."""

    def __init__(self, group):
        self.group = weakref.ref(group)
        self.released = False

    def release(self):
        self.released = True


def same_id_for(monkeypatch, kind, *modules):
    """``id()`` inside ``modules`` gives every ``kind`` object the same number:
    what happens when a new group is allocated where a freed one was."""
    fake = lambda obj: 4242 if isinstance(obj, kind) else builtins.id(obj)
    for module in modules:
        monkeypatch.setattr(module, "id", fake, raising=False)


# --- the cache itself (no GL) -----------------------------------------------------------------

def test_a_group_keeps_its_value():
    cache = PerGroup(Built, release=Built.release)
    a = Group()
    assert cache.get(a) is cache.get(a) and cache.builds == 1


def test_a_new_group_under_a_reused_id_gets_its_own_value(monkeypatch):
    from systems.render import per_group
    same_id_for(monkeypatch, Group, per_group)
    cache = PerGroup(Built, release=Built.release)
    a, b = Group(), Group()
    old = cache.get(a)
    new = cache.get(b)                               # same key, another group
    assert new is not old and new.group() is b and cache.builds == 2
    assert old.released                              # the stale value was freed
    assert cache.get(b) is new and len(cache) == 1


def test_a_reused_id_in_the_store_drops_the_stale_value_on_prune(monkeypatch):
    from systems.render import per_group
    same_id_for(monkeypatch, Group, per_group)
    cache = PerGroup(Built, release=Built.release)
    a, b = Group(), Group()
    old = cache.get(a)
    cache.prune([b])                                 # b's id is alive, but b is not a
    assert old.released and len(cache) == 0


def test_prune_drops_and_releases_the_groups_that_left():
    cache = PerGroup(Built, release=Built.release)
    a, b = Group(), Group()
    va, vb = cache.get(a), cache.get(b)
    cache.prune([b])
    assert va.released and not vb.released and len(cache) == 1
    assert cache.get(b) is vb
    cache.clear()
    assert vb.released and len(cache) == 0


def test_the_cache_does_not_keep_a_group_alive():
    cache = PerGroup(Built, release=Built.release)
    a = Group()
    value = cache.get(a)
    alive = weakref.ref(a)
    del a
    assert alive() is None                           # only weakly held
    b = Group()                                      # may or may not reuse a's id
    assert cache.get(b).group() is b
    cache.prune([b])
    assert value.released and len(cache) == 1


# --- the renderer, offscreen ------------------------------------------------------------------

def render(window, viewer, renderer, seconds=1.0, ui=None):
    import pyglet
    viewer.playback().playing = False
    viewer.playback().seconds = seconds
    viewer.step_once(0.0)
    window.switch_to()
    renderer.draw(*SIZE, "", "", ui)
    data = pyglet.image.get_buffer_manager().get_color_buffer().get_image_data().get_data("RGBA", SIZE[0] * 4)
    return np.frombuffer(data, np.uint8).reshape(SIZE[1], SIZE[0], 4)[..., :3].astype(int)


def drawn_pixels(image):
    from systems.render.render import BACKGROUND
    return int((~np.all(np.abs(image - np.array(BACKGROUND[:3]) * 255) <= 2, axis=-1)).sum())


def test_a_model_switch_draws_the_new_models_meshes_under_a_reused_id(window, models, monkeypatch):
    """The new model's group gets the id of the old one (made so): the
    renderer still draws the new model's meshes, exactly as a fresh renderer
    does, and frees the old model's GPU meshes."""
    from game.anim.pose_store import CharacterGroup
    from game.app.viewer import Viewer
    from systems.render.render import RenderSystem
    viewer = Viewer(FBX, synchronous=True)
    try:
        overlays = viewer.overlays
        overlays.joints = overlays.bones = overlays.grid = False           # the meshes alone
        same_id_for(monkeypatch, CharacterGroup,
                    *[m for name, m in sys.modules.items() if name.startswith("systems.render")])
        renderer = RenderSystem(viewer.world.store)
        first = render(window, viewer, renderer)
        old_look = renderer.mesh_looks.get(next(iter(viewer.world.store)))
        viewer.open(os.path.join(models, "X", "BCN_Epileptic.X"))
        viewer._future.result(timeout=60)            # the loading thread (no sleep)
        viewer.tick(0.0)
        assert viewer.model.meshes and viewer.status == ""
        switched = render(window, viewer, renderer, 1.3)
        fresh = render(window, viewer, RenderSystem(viewer.world.store), 1.3)
        assert drawn_pixels(fresh) > 1000 and np.abs(fresh - first).sum() > 0
        assert np.array_equal(switched, fresh)
        assert old_look.meshes == [] and len(renderer.mesh_looks) == 1    # the old buffers freed
    finally:
        viewer.close()


def test_drawing_hangs_nothing_on_the_groups(window):
    """Every pass on (mesh weights, names, axes, the UI with a selected
    joint and its trail): a draw leaves each group's attributes as they were."""
    from game.app.viewer import Viewer
    from systems.render.render import RenderSystem
    viewer = Viewer(FBX, synchronous=True, crowd=3)
    try:
        o = viewer.overlays
        o.names = o.axes = o.weights = o.help = True
        viewer.select_joint(viewer.model.skeleton.names[3])
        viewer.playback().playing = False
        viewer.playback().seconds = 0.5
        viewer.step_once(0.0)
        groups = list(viewer.world.store)
        before = [dict(vars(group)) for group in groups]       # before the renderer saw them
        renderer = RenderSystem(viewer.world.store)
        window.switch_to()
        renderer.draw(*SIZE, "hud", "status", viewer.ui)        # the caches are built
        renderer.draw(*SIZE, "hud", "status", viewer.ui)        # and used
        for group, attributes in zip(groups, before):
            assert vars(group).keys() == attributes.keys()
            assert all(vars(group)[name] is value for name, value in attributes.items())
        assert len(renderer.mesh_looks) == len(renderer.skeleton_looks) == len(groups)
    finally:
        viewer.close()
