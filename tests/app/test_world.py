"""Entities and components: spawning, despawning, components as live views."""
import os

import esper
import numpy as np
import pytest

from components.character.joint import Joint, Parent
from components.character.keyframes import Keyframes
from components.character.playback import Character, Playback
from components.character.transform import Transform, WorldTransform

import builders

Q90 = builders.axis_angle([0, 0, 1], 90)


def make_model():
    skel = builders.skeleton([-1, 0, 1], [[0, 0, 0], [1, 0, 0], [1, 0, 0]], names=["root", "mid", "tip"])
    walk = builders.clip(1.0, name="walk",
                         translation={0: ([0.0, 1.0], [[0, 0, 0], [10, 0, 0]])},
                         rotation={1: ([0.0, 1.0], [[1, 0, 0, 0], Q90])})
    return builders.model(skel, [walk])


def joints_of(character):
    return esper.component_for_entity(character, Character).joints


def test_joint_entities_have_the_components(world):
    character = world.spawn(make_model())
    entities = joints_of(character)
    assert len(entities) == 3
    for index, entity in enumerate(entities):
        joint = esper.component_for_entity(entity, Joint)
        assert joint.index == index and joint.character == character
        for kind in (Transform, WorldTransform, Keyframes, Parent):
            assert esper.has_component(entity, kind)
    assert esper.component_for_entity(entities[0], Parent).entity is None
    assert esper.component_for_entity(entities[2], Parent).entity == entities[1]
    keys = esper.component_for_entity(entities[1], Keyframes)
    assert keys.counts(0) == {"translation": 0, "rotation": 2, "scale": 0}


def test_first_frame_is_posed_at_spawn(world):
    character = world.spawn(make_model(), seconds=0.5)
    tip = joints_of(character)[2]
    assert np.all(np.isfinite(esper.component_for_entity(tip, WorldTransform).matrix))


def test_components_read_current_values(world):
    character = world.spawn(make_model(), seconds=0.0)
    tip = joints_of(character)[2]
    world.step(0.5)
    half = np.sqrt(0.5)
    # root at x=5, mid turned 45 degrees: tip = (5 + 1 + cos45, sin45, 0)
    assert esper.component_for_entity(tip, WorldTransform).translation == pytest.approx([6 + half, half, 0])
    world.step(0.5 - 1e-12)
    assert esper.component_for_entity(joints_of(character)[0], Transform).translation == \
        pytest.approx([10, 0, 0], abs=1e-9)
    assert esper.component_for_entity(character, Playback).seconds == pytest.approx(1.0 - 1e-12)


def test_spawn_and_despawn_keep_characters_apart(world):
    """Characters at different times; removing some never mixes up the rest."""
    model = make_model()
    rng = np.random.default_rng(3)
    alive = {}
    for step in range(60):
        if rng.random() < 0.6 or not alive:
            seconds = float(rng.uniform(0, 1))
            alive[world.spawn(model, seconds=seconds, speed=0.0)] = seconds
        else:
            victim = list(alive)[int(rng.integers(len(alive)))]
            world.despawn(victim)
            del alive[victim]
        world.step(0.1)
        for character, seconds in alive.items():
            root = joints_of(character)[0]
            x = esper.component_for_entity(root, WorldTransform).translation[0]
            assert x == pytest.approx(10 * seconds), (step, character)
            assert esper.component_for_entity(character, Playback).seconds == pytest.approx(seconds)
    group = next(iter(world.store))
    assert group.count == len(alive) == len(esper.get_component(Character))
    assert len(esper.get_component(Joint)) == 3 * len(alive)


def test_each_world_is_separate():
    from game.app.world import World
    a, b = World(), World()
    try:
        a.spawn(make_model())
        b.activate()
        assert esper.get_component(Character) == []
        a.activate()
        assert len(esper.get_component(Character)) == 1
    finally:
        a.close()
        b.close()


def test_model_without_clips_shows_rest_pose(world):
    skel = builders.skeleton([-1, 0], [[0, 0, 0], [0, 3, 0]])
    character = world.spawn(builders.model(skel))
    world.step(1.0)
    playback = esper.component_for_entity(character, Playback)
    assert playback.rest and playback.seconds == 0.0
    tip = joints_of(character)[1]
    assert esper.component_for_entity(tip, WorldTransform).translation == pytest.approx([0, 3, 0])


def _placed(offset):
    placement = np.eye(4)
    placement[:3, 3] = offset
    return placement


def _alone(model, clip, seconds, placement, dtype):
    """World matrices of one character of ``model`` at ``seconds`` in a fresh world."""
    from game.app.world import World
    single = World(dtype=dtype)
    try:
        single.spawn(model, clip, seconds=seconds, speed=0.0, placement=placement)
        single.step(0.0)
        return next(iter(single.store)).world[0].copy()
    finally:
        single.close()


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_a_crowd_spawned_and_removed_at_random_keeps_every_pose(dtype):
    """Real CMU clip, characters at their own times and speeds, spawned and
    removed at random while playing: each has exactly the pose one character
    alone has at its time (float32: within float32 rounding of the model size)."""
    from game.app.world import World
    from game.io.load import load_model
    model = load_model(os.path.join(os.path.dirname(__file__), "..", "..", "assets", "models", "01_01.bvh"))
    duration = model.clips[0].duration
    rng = np.random.default_rng(11)
    world = World(dtype=dtype)
    try:
        slots = {}
        for step in range(40):
            for _ in range(int(rng.integers(0, 12))):
                entity = world.spawn(model, seconds=float(rng.uniform(0, duration)),
                                     speed=float(rng.uniform(-1.5, 2.0)),
                                     placement=_placed(rng.uniform(-300, 300, 3)))
                slots[entity] = esper.component_for_entity(entity, Character).slot
            for entity in list(slots)[: int(rng.integers(0, 6))] if step % 3 else []:
                world.despawn(entity)
                del slots[entity]
            world.step(1 / 120)
        group = next(iter(world.store))
        assert group.count == len(slots) > 20
        size = np.abs(group.world[:, :, :3, 3]).max()
        for entity, slot in list(slots.items())[::3]:
            alone = _alone(model, int(group.clip[slot.row]), float(group.seconds[slot.row]),
                           group.placement[slot.row], np.float64)
            tolerance = 1e-5 * size if dtype == np.float32 else 1e-9
            assert np.abs(group.world[slot.row] - alone).max() < tolerance, entity
    finally:
        world.close()
