"""Crossfades (a step of the animation system) and root motion in place."""
import os

import esper
import numpy as np
import pytest

from components.character.playback import Character, Playback
from game.anim import crossfade
from game.anim import root_motion as anim_root_motion
from game.app.world import World
from systems.animation import root_motion

import builders

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
STEP = 1 / 120


def two_clips():
    """Root slides along x (walk: 0 -> 10 in 1 s; run: 100 -> 80), the
    child turns about z (walk 0 -> 90 deg, run: 180 -> 90 deg)."""
    skel = builders.skeleton([-1, 0], [[0, 0, 0], [1, 0, 0]], names=["root", "arm"])
    walk = builders.clip(1.0, name="walk", translation={0: ([0, 1], [[0, 0, 0], [10, 0, 0]])},
                         rotation={1: ([0, 1], [builders.axis_angle([0, 0, 1], 0),
                                                builders.axis_angle([0, 0, 1], 90)])})
    run = builders.clip(1.0, name="run", translation={0: ([0, 1], [[100, 0, 0], [80, 0, 0]])},
                        rotation={1: ([0, 1], [builders.axis_angle([0, 0, 1], 180),
                                               builders.axis_angle([0, 0, 1], 90)])})
    return builders.model(skel, [walk, run])


def alone(model, clip, seconds):
    world = World()
    try:
        world.spawn(model, clip, seconds=seconds, speed=0.0)
        world.step(0.0)
        return next(iter(world.store)).world[0].copy()
    finally:
        world.close()


@pytest.fixture(params=[False, True], ids=["kernel", "numpy"])
def fading_world(request):
    world = World(reference=request.param, crossfade=0.25)
    yield world
    world.close()


def test_weight_is_smooth_and_ends_exactly():
    x = np.linspace(0, 0.25, 11)
    w = crossfade.weight(x, 0.25)
    assert w[0] == 0 and w[-1] == 1 and np.all(np.diff(w) > 0)
    assert crossfade.weight(0.3, 0.25) == 1 and crossfade.weight(0.0, 0.0) == 1


def test_switching_clips_never_jumps_and_lands_on_the_new_clip(fading_world):
    model = two_clips()
    entity = fading_world.spawn(model, 0, seconds=0.5)
    playback = esper.component_for_entity(entity, Playback)
    group = next(iter(fading_world.store))
    fading_world.step(STEP)
    before = group.world[0].copy()
    playback.clip, playback.seconds = 1, 0.0            # what the ] key does
    previous, largest = before, 0.0
    for _ in range(int(0.25 / STEP) + 2):
        fading_world.step(STEP)
        largest = max(largest, np.abs(group.world[0] - previous).max())
        previous = group.world[0].copy()
    # a cut moves the root by ~95 at once; the fade spreads it over 30 steps
    # (smoothstep's steepest step is 1.5x the mean: ~4.8)
    assert largest < 2 * 95 / 30
    assert np.allclose(group.world[0], alone(model, 1, playback.seconds), atol=1e-9)


def test_first_step_after_the_switch_is_next_to_the_old_pose(fading_world):
    model = two_clips()
    entity = fading_world.spawn(model, 0, seconds=0.5)
    group = next(iter(fading_world.store))
    fading_world.step(STEP)
    shown = group.world[0, :, :3, 3].copy()
    esper.component_for_entity(entity, Playback).clip = 1
    fading_world.step(STEP)
    w = crossfade.weight(STEP, 0.25)
    assert np.abs(group.world[0, :, :3, 3] - shown).max() < 2 * w * 100


def test_a_switch_mid_fade_continues_from_the_shown_pose(fading_world):
    model = two_clips()
    entity = fading_world.spawn(model, 0, seconds=0.2)
    playback = esper.component_for_entity(entity, Playback)
    group = next(iter(fading_world.store))
    fading_world.step(STEP)
    playback.clip = 1
    for _ in range(10):
        fading_world.step(STEP)
    shown = group.world[0].copy()
    playback.clip = 0                                     # back, mid-fade
    fading_world.step(STEP)
    assert np.abs(group.world[0] - shown).max() < 2 * 95 / 30
    for _ in range(40):
        fading_world.step(STEP)
    assert np.allclose(group.world[0], alone(model, 0, playback.seconds), atol=1e-9)


def test_no_crossfade_cuts():
    model = two_clips()
    world = World(crossfade=0.0)
    try:
        entity = world.spawn(model, 0, seconds=0.5)
        world.step(STEP)
        playback = esper.component_for_entity(entity, Playback)
        playback.clip, playback.seconds = 1, 0.0
        world.step(STEP)
        assert np.allclose(next(iter(world.store)).world[0], alone(model, 1, playback.seconds))
    finally:
        world.close()


def test_fades_move_with_their_rows_when_others_are_removed(fading_world):
    model = two_clips()
    entities = [fading_world.spawn(model, 0, seconds=0.1 * k) for k in range(4)]
    fading_world.step(STEP)
    for entity in entities:
        esper.component_for_entity(entity, Playback).clip = 1
    fading_world.step(STEP)
    reference = World(crossfade=0.25)
    try:
        kept = reference.spawn(model, 0, seconds=0.3)
        reference.step(STEP)
        reference.activate()
        esper.component_for_entity(kept, Playback).clip = 1
        reference.step(STEP)
        fading_world.despawn(entities[0])                 # row 3 moves into row 0
        for _ in range(5):
            fading_world.step(STEP)
            reference.step(STEP)
        fading_world.activate()
        slot = esper.component_for_entity(entities[3], Character).slot
        mine = next(iter(fading_world.store)).world[slot.row]
        assert np.allclose(mine, next(iter(reference.store)).world[0], atol=1e-9)
    finally:
        reference.close()


def test_in_place_holds_the_root_where_it_was_and_keeps_the_body_intact():
    """Turning in place on moves nothing; then the root stays there (also
    across the loop's wrap) at its own height, the body around it intact."""
    from game.io.load import load_model
    model = load_model(os.path.join(ROOT, "assets", "models", "01_01.bvh"))
    duration = model.clips[0].duration
    world, free = World(), World()
    try:
        placement = np.eye(4)
        placement[:3, 3] = [50.0, 0.0, -20.0]
        for w in (world, free):
            w.spawn(model, seconds=duration - 1.0, placement=placement)
            w.step(STEP)
        group, other = next(iter(world.store)), next(iter(free.store))
        world.store.in_place = True
        moved = root_motion.RootMotionSystem(world.store)
        root = int(anim_root_motion.motion_roots(group)[0])
        assert model.skeleton.names[root] == "Hips"
        moved.process(0.0)
        assert np.array_equal(group.world[0], other.world[0])     # switching on: no jump
        held = group.world[0, root, :3, 3].copy()
        for _ in range(40):                                       # 2 s: through the wrap
            world.step(0.05)
            free.step(0.05)
            world.activate()
            moved.process(0.05)
            position = group.world[0, root, :3, 3]
            assert position[[0, 2]] == pytest.approx(held[[0, 2]], abs=1e-9)
            assert position[1] == pytest.approx(other.world[0, root, 1, 3])
            relative = group.world[0, :, :3, 3] - position
            assert np.allclose(relative, other.world[0, :, :3, 3] - other.world[0, root, :3, 3])
        assert np.abs(other.world[0, root, [0, 2], 3] - held[[0, 2]]).max() > 1.0   # it did travel
        world.store.in_place = False
        world.step(0.05)
        free.step(0.05)
        world.activate()
        moved.process(0.05)
        assert np.isnan(group.hold).all() and np.allclose(group.world[0], other.world[0])
    finally:
        world.close()
        free.close()


def test_the_motion_root_is_the_shallowest_joint_that_really_moves():
    """A constant baked translation track (Blender's Armature node) is not it."""
    skel = builders.skeleton([-1, 0, 1], [[0, 0, 0], [0, 1, 0], [0, 1, 0]],
                             names=["Armature", "Hips", "Spine"])
    walk = builders.clip(1.0, name="walk",
                         translation={0: ([0, 1], [[0, 0, 0], [0, 0, 0]]),
                                      1: ([0, 1], [[0, 1, 0], [5, 1, 0]])})
    world = World()
    try:
        world.spawn(builders.model(skel, [walk]))
        group = next(iter(world.store))
        assert anim_root_motion.motion_roots(group).tolist() == [1, 0]     # walk, rest pose
    finally:
        world.close()


def test_a_cut_during_a_fade_ends_it():
    model = two_clips()
    world = World(crossfade=0.25)
    try:
        entity = world.spawn(model, 0, seconds=0.5)
        world.step(STEP)
        playback = esper.component_for_entity(entity, Playback)
        playback.clip = 1
        for _ in range(5):
            world.step(STEP)
        world.store.crossfade = 0.0
        world.activate()
        playback.clip, playback.seconds = 0, 0.9
        world.step(STEP)
        assert np.allclose(next(iter(world.store)).world[0], alone(model, 0, playback.seconds))
    finally:
        world.close()


def test_fading_to_the_rest_pose_of_a_non_uniform_rest_never_jumps(models):
    """MotionCaptureROM.ase has joints whose rest matrix is not a VQS: they
    fade like the others (by their VQS) instead of popping to the exact rest."""
    from game.io.load import load_model
    model = load_model(os.path.join(models, "ASE", "MotionCaptureROM.ase"))
    world = World(crossfade=0.25)
    try:
        entity = world.spawn(model, 0, seconds=5.0)
        group = next(iter(world.store))
        assert group.library.exact_by_clip[group.library.clip_count].any()
        world.step(STEP)
        previous, steps = group.world[0, :, :3, 3].copy(), []
        for k in range(60):
            if k == 10:
                world.activate()
                esper.component_for_entity(entity, Playback).clip = group.library.clip_count
            world.step(STEP)
            now = group.world[0, :, :3, 3].copy()
            steps.append(np.abs(now - previous).max())
            previous = now
        extent = np.ptp(previous, axis=0).max()
        assert max(steps[10:40]) < 0.1 * extent, (max(steps), extent)
    finally:
        world.close()


def test_y_toggles_in_place():
    from components.view.input_state import InputState
    from game.anim.pose_store import PoseStore
    store, keys = PoseStore(), InputState()
    system = root_motion.RootMotionSystem(store, keys)
    keys.press("Y")
    system.process(0.0)
    assert store.in_place
    keys.end_step()
    system.process(0.0)
    assert store.in_place
    keys.press("Y")
    system.process(0.0)
    assert not store.in_place
