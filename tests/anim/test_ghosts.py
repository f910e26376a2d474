"""Ghosts (onion skin) without a window: their times (loop wrap, clamp and
de-duplication, playing backwards, frames or seconds), their fade, the
settings the keys walk, the ghost rows posed like characters (a real model,
in place, crowd off and on), that they are no characters (not picked, not
in the store's groups, the crowd, the HUD's count or F5's working state),
and the lighter mesh they are drawn with."""
import os

import esper
import numpy as np
import pytest

from components.character.playback import Character
from game.anim import ghosts, posing, root_motion, skinning
from game.anim.ghosts import COUNT_LIMIT, OPACITY, GhostSettings, ghost_times
from game.app.world import World
from systems.animation.ghosts import GhostSystem
from systems.animation.root_motion import RootMotionSystem

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BOXING = os.path.join(ROOT, "assets", "models", "Boxing_Toes.bvh")
FBX = os.path.join(ROOT, "assets", "models", "animation_with_skeleton.fbx")


def _by_offset(times):
    """(offsets, times, past, alpha) sorted by offset (the draw order is farthest first)."""
    order = np.argsort(times.offsets)
    return times.offsets[order], times.times[order], times.past[order], times.alpha[order]


# --- times --------------------------------------------------------------------------------------

def test_three_before_and_three_after_inside_the_clip():
    times = ghost_times(1.0, 5.0, True, 1.0, 3, 0.1)
    offsets, at, past, alpha = _by_offset(times)
    assert np.allclose(offsets, [-0.3, -0.2, -0.1, 0.1, 0.2, 0.3])
    assert np.allclose(at, [0.7, 0.8, 0.9, 1.1, 1.2, 1.3])
    assert past.tolist() == [True, True, True, False, False, False]
    assert np.allclose(alpha, OPACITY * np.array([1, 2, 3, 3, 2, 1]) / 3)
    assert np.all(np.diff(np.abs(times.offsets)) <= 0)                  # farthest first (drawn first)


def test_looping_wraps_round_the_ends():
    offsets, at, past, _ = _by_offset(ghost_times(0.05, 1.0, True, 1.0, 2, 0.1))
    assert np.allclose(at, [0.85, 0.95, 0.15, 0.25])
    assert past.tolist() == [True, True, False, False]
    _, at, _, _ = _by_offset(ghost_times(0.98, 1.0, True, 1.0, 1, 0.1))
    assert np.allclose(at, [0.88, 0.08])


def test_clamping_holds_the_ends_and_drops_the_repeats():
    offsets, at, past, alpha = _by_offset(ghost_times(0.05, 1.0, False, 1.0, 3, 0.1))
    # -0.05, -0.15, -0.25 all clamp to 0: the nearest stays, once
    assert np.allclose(at, [0.0, 0.15, 0.25, 0.35]) and np.allclose(offsets, [-0.1, 0.1, 0.2, 0.3])
    assert past.tolist() == [True, False, False, False]
    assert np.isclose(alpha[0], OPACITY)                               # the kept one is the nearest's
    _, at, past, _ = _by_offset(ghost_times(0.0, 1.0, False, 1.0, 3, 0.1))
    assert not past.any() and np.allclose(at, [0.1, 0.2, 0.3])          # now is the start: no past
    _, at, past, _ = _by_offset(ghost_times(1.0, 1.0, False, 1.0, 2, 0.1))
    assert past.all() and np.allclose(at, [0.8, 0.9])                   # now is the end: no future


def test_a_short_loop_does_not_show_one_pose_twice():
    """Loop 1 s, step 0.25, 4 a side: +-1 is now again, +0.5 is -0.5, +0.75 is -0.25, -0.75 is +0.25."""
    offsets, at, past, _ = _by_offset(ghost_times(0.5, 1.0, True, 1.0, 4, 0.25))
    assert np.allclose(offsets, [-0.5, -0.25, 0.25]) and past.tolist() == [True, True, False]
    assert np.allclose(at, [0.0, 0.25, 0.75])
    # 20 frames of 1/24 s looping, 10 frames a side: +10 and -10 are one pose
    assert len(ghost_times(0.3, 20 / 24, True, 1.0, 10, 1 / 24)) == 19


def test_playing_backwards_the_past_is_later_in_the_clip():
    offsets, at, past, _ = _by_offset(ghost_times(1.0, 5.0, True, -1.0, 2, 0.1))
    assert np.allclose(offsets, [-0.2, -0.1, 0.1, 0.2])
    assert np.allclose(at, [1.2, 1.1, 0.9, 0.8])                        # where it was: later times
    assert past.tolist() == [True, True, False, False]
    assert np.array_equal(ghost_times(1.0, 5.0, True, 0.0, 2, 0.1).times,
                          ghost_times(1.0, 5.0, True, 1.0, 2, 0.1).times)   # stopped: as forwards


def test_no_ghosts_without_a_clip_a_count_or_a_step():
    for args in ((0.0, 0.0, True, 1.0, 3, 0.1), (1.0, 5.0, True, 1.0, 0, 0.1), (1.0, 5.0, True, 1.0, 3, 0.0)):
        times = ghost_times(*args)
        assert len(times) == 0 and times.past.dtype == bool


def test_the_step_in_frames_or_seconds():
    assert GhostSettings(step=5, unit="frames").step_seconds(0.01) == pytest.approx(0.05)
    assert GhostSettings(step=2, unit="frames").step_seconds(1 / 24) == pytest.approx(1 / 12)
    assert GhostSettings(step=0.1, unit="seconds").step_seconds(0.01) == 0.1
    assert GhostSettings().text() == "ghosts 3+3 every 5 frames"
    assert GhostSettings(count=2, step=1).text() == "ghosts 2+2 every 1 frame"
    assert GhostSettings(step=0.1, unit="seconds").text() == "ghosts 3+3 every 0.1 s"


def test_the_fade_falls_away_from_now():
    for count in (1, 3, 10):
        alpha = ghosts.fade(np.arange(1, count + 1), count)
        assert alpha[0] == pytest.approx(OPACITY) and alpha[-1] == pytest.approx(OPACITY / count)
        assert np.all(np.diff(alpha) < 0) and np.all(alpha > 0)


# --- settings the keys walk ---------------------------------------------------------------------

def test_the_defaults_are_mayas_three_and_three_off():
    settings = GhostSettings()
    assert (settings.shown, settings.count, settings.step, settings.unit) == (False, 3, 5, "frames")


def test_counts_stay_within_one_and_the_limit_and_show_the_ghosts():
    settings = GhostSettings().counted(1)
    assert settings.shown and settings.count == 4
    low, high = GhostSettings(count=1), GhostSettings(count=COUNT_LIMIT)
    assert low.counted(-1).count == 1 and high.counted(1).count == COUNT_LIMIT
    assert GhostSettings().toggled().shown and not GhostSettings().toggled().toggled().shown


def test_steps_walk_the_ladder_and_stop_at_its_ends():
    frames = ghosts.STEPS["frames"]
    settings = GhostSettings(step=frames[0])
    walked = [settings.step]
    for _ in range(len(frames) + 2):
        settings = settings.stepped(1)
        walked.append(settings.step)
    assert walked[:len(frames)] == list(frames) and walked[-1] == frames[-1]
    assert GhostSettings(step=frames[0]).stepped(-1).step == frames[0]
    assert GhostSettings(step=4).stepped(1).step == 5 and GhostSettings(step=4).stepped(-1).step == 3
    assert GhostSettings(step=0.1, unit="seconds").stepped(-1).step == 0.05


def test_switching_the_unit_keeps_about_the_same_seconds():
    to_seconds = GhostSettings(step=5).switched(0.01)                  # 5 frames at 100 fps
    assert (to_seconds.unit, to_seconds.step, to_seconds.shown) == ("seconds", 0.05, True)
    back = to_seconds.switched(1 / 24)                                 # 0.05 s at 24 fps: 1.2 frames
    assert (back.unit, back.step) == ("frames", 1)
    assert GhostSettings(step=0.5, unit="seconds").switched(1 / 24).step == 10   # 12 frames: nearest 10


# --- posed like the characters ------------------------------------------------------------------

@pytest.fixture(scope="module")
def boxing():
    from game.io.load import load_model
    return load_model(BOXING)


def _ghost_world(model, seconds=6.5, speed=1.0, loop=True, settings=None, in_place=False, steps=1,
                 placement=None, playing=True):
    """A world with one character of ``model`` and the ghost system (after
    root motion); returns (world, slot, ghosts) after ``steps`` steps of 1/120 s."""
    world = World()
    character = world.spawn(model, 0, seconds=seconds, speed=speed, loop=loop, placement=placement)
    slot = esper.component_for_entity(character, Character).slot
    slot.group.playing[slot.row] = playing
    world.store.in_place = in_place
    world.add_system(RootMotionSystem(world.store))
    system = GhostSystem(world.store, source=lambda: slot)
    world.add_system(system)
    world.store.ghosts.settings = settings or GhostSettings(shown=True)
    for _ in range(steps):
        world.step(1 / 120)
    return world, slot, world.store.ghosts


def test_ghost_poses_are_the_models_poses_at_the_ghost_times(boxing):
    placement = np.eye(4)
    placement[:3, 3] = [3.0, 0.0, -2.0]
    world, slot, shown = _ghost_world(boxing, placement=placement)
    try:
        group = slot.group
        seconds = float(group.seconds[slot.row])
        expected = ghost_times(seconds, float(group.library.durations[0]), True, 1.0, 3,
                               5 * float(group.library.frame_seconds[0]))
        assert shown.count == 6
        assert np.array_equal(shown.times.times, expected.times)
        assert np.array_equal(shown.past, expected.past) and np.array_equal(shown.alpha, expected.alpha)
        reference = posing.pose_at(boxing, 0, expected.times, group.library, placement)
        assert np.array_equal(shown.group.world, reference.world)
        assert shown.group.world.dtype == group.world.dtype
    finally:
        world.close()


def test_ghosts_follow_the_clip_time_and_settings_every_step(boxing):
    world, slot, shown = _ghost_world(boxing, settings=GhostSettings(True, 2, 0.5, "seconds"))
    try:
        first = shown.times.times.copy()
        world.step(0.25)
        assert np.allclose(shown.times.times, first + 0.25)
        shown.settings = GhostSettings(True, 4, 0.5, "seconds")
        world.step(0.0)
        assert shown.count == 8
        shown.settings = GhostSettings(False, 4, 0.5, "seconds")
        world.step(0.0)
        assert shown.count == 0 and len(shown.times) == 0
    finally:
        world.close()


def test_in_place_ghosts_are_held_where_the_character_is_held(boxing):
    world, slot, shown = _ghost_world(boxing, seconds=5.0, in_place=True, steps=30,
                                      settings=GhostSettings(True, 3, 0.3, "seconds"))
    try:
        group = slot.group
        root = int(root_motion.motion_roots(group)[0])
        hold = group.hold[slot.row]
        assert np.isfinite(hold).all()
        ghost_roots = shown.group.world[:, root, :3, 3].astype(np.float64)
        assert np.allclose(ghost_roots[:, [0, 2]], hold[[0, 2]], atol=1e-4)       # on the spot
        free = posing.pose_at(boxing, 0, shown.times.times, group.library)        # as the clip has it
        roots = free.world[:, root, :3, 3]
        assert np.allclose(ghost_roots[:, 1], roots[:, 1], atol=1e-4)             # jumps stay
        assert np.ptp(roots[:, [0, 2]], axis=0).max() > 1.0                       # the clip does travel
        for k in range(shown.count):                        # every joint moved as the trail is held
            points = free.world[k, :, :3, 3]
            held = root_motion.held_in_place(points, np.broadcast_to(roots[k], points.shape), hold)
            assert np.allclose(shown.group.world[k, :, :3, 3], held, atol=1e-3)
        world.store.in_place = False
        world.step(0.0)
        assert np.allclose(shown.group.world[:, root, :3, 3], posing.pose_at(
            boxing, 0, shown.times.times, group.library).world[:, root, :3, 3], atol=1e-4)
    finally:
        world.close()


def test_ghosts_of_the_rest_pose_and_of_a_clamped_start_are_none(boxing):
    world, slot, shown = _ghost_world(boxing, seconds=0.0, loop=False, playing=False)
    try:
        assert not shown.past.any() and shown.count == 3                   # clamped at 0: only after
        slot.group.clip[slot.row] = slot.group.library.clip_count          # the rest pose
        world.step(0.0)
        assert shown.count == 0
    finally:
        world.close()


def test_request_poses_once_when_read(boxing, monkeypatch):
    world, slot, shown = _ghost_world(boxing)
    try:
        calls = []
        real = posing.pose
        monkeypatch.setattr(posing, "pose", lambda *a, **k: (calls.append(1), real(*a, **k)))
        for _ in range(3):
            world.step(1 / 120)
        assert calls == []                                                 # nothing read yet
        assert shown.count == 6 and calls == [1]                           # the last step's, once
        assert np.array_equal(shown.group.world, posing.pose_at(
            boxing, 0, shown.times.times, slot.group.library).world)
    finally:
        world.close()


# --- no characters ------------------------------------------------------------------------------

@pytest.fixture
def viewer():
    from game.app.viewer import Viewer
    v = Viewer(BOXING, synchronous=True, ghosts=True)
    v.playback().playing = False
    v.playback().seconds = 6.5
    v.step_once(0.0)
    yield v
    v.close()


def test_ghosts_are_no_characters(viewer):
    store, shown = viewer.world.store, viewer.world.store.ghosts
    assert shown.count == 6
    assert [group.count for group in store] == [1]                     # the store's groups: characters
    assert shown.group not in list(store)
    assert viewer.ui.group() is viewer.playback().slot.group
    assert "characters" not in viewer.hud_text()
    from game.app.working_state import WorkingState
    kept = WorkingState.capture(viewer)
    assert "ghost" not in repr(kept).lower()


@pytest.mark.parametrize("crowd", [1, 9])
def test_ghosts_are_the_first_characters_with_the_crowd_off_and_on(crowd):
    from game.app.viewer import Viewer
    v = Viewer(BOXING, synchronous=True, crowd=crowd, ghosts=True)
    try:
        v.playback().playing = False
        v.playback().seconds = 6.5
        v.step_once(0.0)
        shown, first = v.world.store.ghosts, v.playback().slot
        assert shown.count == 6 and first.group.count == crowd and v.crowd_size == crowd
        assert np.allclose(shown.group.placement, first.group.placement[first.row])
        reference = posing.pose_at(v.model, first.group.clip[first.row], shown.times.times,
                                   first.group.library, first.group.placement[first.row], np.float32)
        assert np.allclose(shown.group.world, reference.world, atol=1e-5)
    finally:
        v.close()


def test_a_ghost_cannot_be_picked(viewer):
    from game.ui import camera_math, picking
    ui, shown = viewer.ui, viewer.world.store.ghosts
    shown.settings = GhostSettings(True, 1, 0.5, "seconds")             # one far ghost a side
    viewer.step_once(0.0)
    ui.set_size(800, 600)
    cam = viewer.camera
    view_proj = camera_math.projection_matrix(cam, 800 / 600) @ camera_math.view_matrix(cam)
    visible = viewer.model.skeleton.visible_indices()
    mine = camera_math.project(view_proj, ui.group().world[0, visible, :3, 3], 800, 600)[:, :2]
    for ghost in range(shown.count):
        theirs = camera_math.project(view_proj, shown.group.world[ghost, visible, :3, 3], 800, 600)[:, :2]
        far = [k for k, p in enumerate(theirs)
               if np.hypot(*(mine - p).T).min() > 3 * picking.RADIUS_PIXELS and 0 < p[0] < 800 and 0 < p[1] < 600]
        if far:
            break
    assert far, "no ghost joint stands apart from the character's"
    x, y = theirs[far[0]]
    assert picking.pick_joint(view_proj, shown.group.world[ghost, :, :3, 3], visible, x, y, 800, 600) is not None
    viewer.input.mouse_press("LEFT", x, y)
    viewer.input.mouse_release("LEFT", x, y)
    viewer.step_once(0.0)
    assert not ui.user_selected and not ui.inspector_shown                 # empty space: nothing picked


def test_the_keys_set_the_ghosts_and_the_hud_says_so(viewer):
    shown = viewer.world.store.ghosts
    hud = viewer.hud_text().split("\n")
    line = next(k for k, text in enumerate(hud) if text.startswith("ghosts "))
    assert hud[line] == ("ghosts 3+3 every 5 frames   (Ctrl+G off; Ctrl+, / . fewer / more; "
                         "Ctrl+[ / ] step; Ctrl+F frames / s)")
    assert hud[line - 1].startswith("camera ") and hud[-1].startswith("H: help")
    for key in ("CTRL+PERIOD", "CTRL+BRACKETRIGHT", "CTRL+F"):
        viewer.input.press(key)
        viewer.step_once(0.0)
    assert (shown.settings.count, shown.settings.unit, shown.settings.step) == (4, "seconds", 0.1)
    assert shown.count == 8 and "ghosts 4+4 every 0.1 s" in viewer.hud_text()
    viewer.input.press("CTRL+G")
    viewer.step_once(0.0)
    assert shown.count == 0 and "ghosts" not in viewer.hud_text()
    assert viewer.overlays.grid                                            # Ctrl+G is not G


def test_ghosts_follow_a_reload_to_the_new_model(viewer):
    old = viewer.model
    viewer.reload()
    viewer._future.result(timeout=60)
    viewer.tick(1 / 60)
    viewer.step_once(0.0)
    shown = viewer.world.store.ghosts
    assert viewer.model is not old and shown.settings.shown
    assert shown.count == 6 and shown.group.model is viewer.model


# --- the ghosts' mesh ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def fbx():
    from game.io.load import load_model
    return load_model(FBX)


def _skinned(vertices, joints, weights, palette):
    """World positions of ``vertices`` skinned by ``palette`` (B, 4, 4)."""
    homogeneous = np.hstack([vertices, np.ones((len(vertices), 1))])
    blend = np.einsum("vk,vkij->vij", weights, palette[joints])
    return np.einsum("vij,vj->vi", blend, homogeneous)[:, :3]


def test_the_ghost_mesh_is_welded_simplified_and_skinned_as_the_characters(fbx):
    mesh = fbx.meshes[0]
    joints, weights, _ = skinning.pack_weights(mesh)
    shown = ghosts.ghost_mesh(mesh, joints, weights)
    assert shown.front == "ccw"
    assert len(shown.faces) <= max(ghosts.GHOST_TRIANGLES, len(mesh.faces) // ghosts.GHOST_SHARE)
    assert len(shown.vertices) < len(np.unique(mesh.vertices, axis=0))
    # every vertex left is one of the file's, with its influences: skinned where the character's is
    match = [np.flatnonzero(np.all(mesh.vertices == v, axis=1)) for v in shown.vertices]
    assert all(len(m) for m in match)
    palette = skinning.joint_palette(posing.pose_at(fbx, 0, [0.4]).world, mesh)[0]
    for k in range(0, len(shown.vertices), 7):
        index = match[k][0]
        assert np.array_equal(shown.joints[k], joints[index]) and np.allclose(shown.weights[k], weights[index])
    ours = _skinned(shown.vertices.astype(np.float64), shown.joints, shown.weights, palette)
    theirs = _skinned(mesh.vertices.astype(np.float64), joints, weights.astype(np.float64), palette)
    nearest = [np.min(np.linalg.norm(theirs - p, axis=1)) for p in ours]
    assert max(nearest) < 1e-4 * np.ptp(theirs, axis=0).max()
    assert ghosts._winding(shown.vertices.astype(np.float64), shown.normals.astype(np.float64),
                           shown.faces.astype(np.int64)) == "ccw"              # still wound outward
    assert np.allclose(np.linalg.norm(shown.normals, axis=1), 1.0, atol=1e-5)


def test_a_small_mesh_is_only_welded_and_its_winding_read(boxing):
    mesh = boxing.meshes[0]
    joints, weights, _ = skinning.pack_weights(mesh)
    shown = ghosts.ghost_mesh(mesh, joints, weights)
    assert shown.front == "cw"                                           # assimp's BVH bones wind so
    assert len(shown.vertices) == len(np.unique(np.hstack([mesh.vertices, joints, weights]), axis=0))
    assert set(map(tuple, np.sort(shown.faces, axis=1))) == \
        set(map(tuple, np.sort(_welded_faces(mesh, joints, weights), axis=1)))


def _welded_faces(mesh, joints, weights):
    """The mesh's faces, numbered by unique (position, influences), collapsed ones dropped."""
    _, label = np.unique(np.hstack([mesh.vertices, joints, weights]), axis=0, return_inverse=True)
    faces = label.reshape(-1)[mesh.faces.astype(np.int64)]
    keep = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    return faces[keep]


def test_winding_is_read_from_the_normals_and_refused_when_mixed():
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], np.float64)
    up = np.tile([0.0, 0.0, 1.0], (4, 1))
    assert ghosts._winding(vertices, up, np.array([[0, 1, 2], [1, 3, 2]])) == "ccw"
    assert ghosts._winding(vertices, -up, np.array([[0, 1, 2], [1, 3, 2]])) == "cw"
    assert ghosts._winding(vertices, up, np.array([[0, 1, 2], [1, 2, 3]])) is None


def test_simplify_stops_at_the_target_keeps_borders_and_never_folds_a_face():
    """A 20 x 20 grid of quads (a flat sheet, two bones left and right)."""
    n = 21
    x, y = np.meshgrid(np.arange(n, dtype=np.float64), np.arange(n, dtype=np.float64))
    vertices = np.column_stack([x.ravel(), y.ravel(), np.zeros(n * n)])
    index = np.arange(n * n).reshape(n, n)
    a, b, c, d = index[:-1, :-1].ravel(), index[:-1, 1:].ravel(), index[1:, :-1].ravel(), index[1:, 1:].ravel()
    faces = np.concatenate([np.column_stack([a, b, d]), np.column_stack([a, d, c])])
    joints = np.zeros((n * n, 4), np.int64)
    joints[:, 0] = (vertices[:, 0] > 10).astype(int)
    weights = np.zeros((n * n, 4))
    weights[:, 0] = 1.0
    kept, simple = ghosts.simplify(vertices, faces, joints, weights, 200)
    assert len(simple) <= 200
    border = (vertices[:, 0] % 20 == 0) | (vertices[:, 1] % 20 == 0)
    assert set(np.flatnonzero(border)) <= set(kept.tolist())             # the outline stays
    points = vertices[kept]
    normals = np.cross(points[simple[:, 1]] - points[simple[:, 0]], points[simple[:, 2]] - points[simple[:, 0]])
    assert np.all(normals[:, 2] > 0)                                     # all still face up (ccw)
    assert np.isclose(np.abs(normals[:, 2]).sum() / 2, 400.0)            # and still cover the sheet
    crossing = [f for f in simple if len(set(joints[kept[f], 0])) > 1]
    assert len(crossing) <= 2 * 20 + 2                                    # one strip joins the bones


def test_collapse_costs_agree_and_count_every_influence():
    """The costs the simplifier starts from (numpy) and updates (Python) are
    one formula; joint 0 in a later slot (where unused slots also say 0) counts."""
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.2]], np.float64)
    faces = np.array([[0, 1, 2], [1, 3, 2]])
    joints = np.array([[2, 0, 0, 0], [2, 0, 0, 0], [1, 0, 0, 0], [0, 3, 0, 0]])
    weights = np.array([[0.5, 0.5, 0, 0], [0.5, 0.5, 0, 0], [1, 0, 0, 0], [0.25, 0.75, 0, 0]])
    mesh = ghosts._Collapsing(vertices, faces, joints, weights)
    mesh.border = set()
    first = {(u, v): cost for cost, u, v, _, _ in mesh._first_heap(vertices, faces, joints, weights)}
    assert len(first) == 10                                             # 5 edges, both ways
    for (u, v), cost in first.items():
        assert mesh._cost(u, v) == pytest.approx(cost, rel=1e-9, abs=1e-12)
    size = 1.0
    assert first[(0, 1)] == pytest.approx(0.0, abs=1e-12)              # same plane, same skin
    assert first[(0, 2)] == pytest.approx(ghosts.SKIN_COST * size * (0.25 + 0.25 + 1.0))
