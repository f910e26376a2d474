"""Entities and components: spawning, despawning, components as live views."""
import esper
import numpy as np
import pytest

import builders
from components.hierarchy import Joint, Parent
from components.keyframes import Keyframes
from components.playback import Character, Playback
from components.transform import Transform, WorldTransform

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
    from game.world import World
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
