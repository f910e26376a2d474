"""Hierarchy system: local VQS -> world, parents before children.

Skeleton (rest local transforms)::

    j0  root: translate [10, 0, 0], scale 2
    |
    j1  translate [1, 0, 0], rotate +90 deg about z
    |  \\
    j2  j3     j2: translate [1, 0, 0];  j3: translate [0, 0, 1], rotate +90 about x
    |
    j4  translate [0, 2, 0]

World positions on paper:
    j0 = (10, 0, 0)
    j1 = j0 + 2 * (1, 0, 0)                 = (12, 0, 0)
    j2 = j1 + 2 * Rz90 (1, 0, 0)            = (12, 2, 0)
    j3 = j1 + 2 * Rz90 (0, 0, 1)            = (12, 0, 2)
    j4 = j2 + 2 * Rz90 (0, 2, 0)            = (8, 2, 0)
"""
import esper
import numpy as np
import pytest

from components.character.joint import Joint
from components.character.transform import WorldTransform
from game.anim import propagation
from game.core import vqs

import builders

RZ = builders.axis_angle([0, 0, 1], 90)
RX = builders.axis_angle([1, 0, 0], 90)
ID = [1.0, 0, 0, 0]
EXPECTED = [[10, 0, 0], [12, 0, 0], [12, 2, 0], [12, 0, 2], [8, 2, 0]]


def make_model(root_base=None):
    skel = builders.skeleton([-1, 0, 1, 1, 2],
                             [[10, 0, 0], [1, 0, 0], [1, 0, 0], [0, 0, 1], [0, 2, 0]],
                             [ID, RZ, ID, RX, ID], [2, 1, 1, 1, 1], root_base=root_base)
    return builders.model(skel)


def world_positions(world):
    found = {j.index: w.translation for _, (j, w) in esper.get_components(Joint, WorldTransform)}
    return np.array([found[i] for i in range(len(found))])


@pytest.mark.parametrize("reference", [False, True], ids=["kernel", "numpy"])
def test_world_positions_on_paper(reference):
    from game.app.world import World
    w = World(reference=reference)
    try:
        w.spawn(make_model())
        group = next(iter(w.store))
        group.world[:] = np.nan                   # poison: every value must be written
        w.step(0.0)
        assert world_positions(w) == pytest.approx(np.array(EXPECTED, float), abs=1e-12)
        rot = vqs.from_matrix(group.world[0, 3])[1]
        expected = vqs.quat_multiply(RZ, RX)
        assert min(np.abs(rot - expected).max(), np.abs(rot + expected).max()) < 1e-12
        assert vqs.from_matrix(group.world[0, 4])[2] == pytest.approx(2.0)
    finally:
        w.close()


def test_placement_and_scene_transform_above_the_skeleton(world):
    """Roots hang from the scene transform above the skeleton, and the
    character's placement comes first of all."""
    base = vqs.to_matrix((np.array([0, 0, 5.0]), builders.axis_angle([0, 0, 1], 180), 0.5))
    placement = np.eye(4)
    placement[:3, 3] = [100, 0, 0]
    world.spawn(make_model(root_base=base), placement=placement)
    world.step(0.0)
    expected = [[100 - 0.5 * x, -0.5 * y, 5 + 0.5 * z] for x, y, z in EXPECTED]
    assert world_positions(world) == pytest.approx(np.array(expected), abs=1e-12)


def test_matches_recursive_composition_of_vqs():
    """Random deep skeleton: kernel and numpy agree with composing VQS
    recursively from the root (independent of any iteration order)."""
    rng = np.random.default_rng(7)
    count = 60
    parents = [-1] + [int(rng.integers(0, i)) for i in range(1, count)]
    t = rng.normal(size=(count, 3))
    q = vqs.quat_normalize(rng.normal(size=(count, 4)))
    s = rng.uniform(0.5, 1.5, count)
    model = builders.model(builders.skeleton(parents, t, q, s))
    expected = []
    for j in range(count):
        chain = []
        k = j
        while k >= 0:
            chain.append(k)
            k = parents[k]
        acc = (np.zeros(3), np.array(ID), 1.0)
        for k in reversed(chain):
            acc = vqs.compose(acc, (t[k], q[k], s[k]))
        expected.append(acc[0])
    from game.app.world import World
    for reference in (False, True):
        w = World(reference=reference)
        try:
            w.spawn(model)
            w.step(0.0)
            assert world_positions(w) == pytest.approx(np.array(expected), abs=1e-9)
        finally:
            w.close()


def test_unanimated_nonuniform_rest_matrix_is_used_exactly(world):
    model = make_model()
    stretched = np.diag([1.0, 3.0, 1.0, 1.0])
    stretched[:3, 3] = [1, 0, 0]
    model.skeleton.rest_matrix[1] = stretched      # j1: non-uniform scale, no rotation
    model.skeleton.rest_nonuniform[1] = True
    world.spawn(model)
    world.step(0.0)
    group = next(iter(world.store))
    # j4 = j2 + 2 * diag(1,3,1) (0, 2, 0) where j2 = (12,0,0) + 2 * (1, 0, 0)
    assert group.world[0, 4, :3, 3] == pytest.approx([14, 12, 0])
    group.world[:] = 0
    propagation.propagate_numpy(group)
    assert group.world[0, 4, :3, 3] == pytest.approx([14, 12, 0])


def test_world_transform_component_reads_current_values(world):
    character = world.spawn(make_model())
    world.step(0.0)
    group = next(iter(world.store))
    from components.character.playback import Character
    from components.character.transform import Transform
    joints = esper.component_for_entity(character, Character).joints
    esper.component_for_entity(joints[0], Transform).translation = [0, 0, 0]
    propagation.propagate(group)
    assert esper.component_for_entity(joints[1], WorldTransform).translation == pytest.approx([2, 0, 0])
