"""posing: the one "pose this model at these times", against the world's own path."""
import os

import numpy as np
import pytest

from game.anim import posing
from game.anim.clip_library import ClipLibrary
from game.app.world import World

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BVH = os.path.join(ROOT, "assets", "models", "01_01.bvh")


@pytest.fixture(scope="module")
def mocap():
    from game.io.load import load_model
    return load_model(BVH)


def _world_path(model, clip, times):
    """World matrices of paused characters spawned at ``times``, one step of dt = 0."""
    world = World()
    try:
        for seconds in times:
            world.spawn(model, clip, seconds=seconds, loop=False)
        world.step(0.0)
        return world.store.group_for(model).world.copy()
    finally:
        world.close()


def test_pose_at_equals_spawning_and_stepping(mocap):
    frame = 1 / 120
    times = [0.0, frame, 2.5 * frame, 10.0, mocap.clips[0].duration]       # on and between keys
    group = posing.pose_at(mocap, 0, times)
    assert group.world.shape == (5, mocap.skeleton.count, 4, 4)
    assert np.array_equal(group.world, _world_path(mocap, 0, times))


def test_pose_at_the_rest_pose(mocap):
    library = ClipLibrary.for_model(mocap)
    rest = posing.pose_at(mocap, library.clip_count, [0.0, 3.0]).world
    assert np.array_equal(rest[0], rest[1])
    assert np.array_equal(rest, _world_path(mocap, library.clip_count, [0.0, 3.0]))


def test_a_reused_group_is_fully_rewritten(mocap):
    first = posing.pose_at(mocap, 0, [0.1, 0.2, 0.3])
    expected = first.world.copy()
    first.world[:] = np.nan                       # poisoned: a value never written cannot pass
    first.local_q[:] = np.nan
    again = posing.pose_at(mocap, 0, [0.1, 0.2, 0.3], group=first)
    assert again is first and np.array_equal(again.world, expected)
    other = posing.pose_at(mocap, 0, [0.1, 0.2], group=first)           # other row count: new group
    assert other is not first and np.array_equal(other.world, expected[:2])


def test_placement_moves_every_joint(mocap):
    placement = np.eye(4)
    placement[:3, 3] = (5.0, 0.0, -2.0)
    plain = posing.pose_at(mocap, 0, [1.0]).world
    placed = posing.pose_at(mocap, 0, [1.0], placement=placement).world
    assert np.allclose(placed[..., :3, 3] - plain[..., :3, 3], (5.0, 0.0, -2.0), atol=1e-9)


def test_framing_trail_and_export_all_pose_through_pose_at(mocap, monkeypatch):
    from game.analysis import framing, pose_export, trail
    calls = []
    real = posing.pose_at
    monkeypatch.setattr(posing, "pose_at", lambda *a, **k: calls.append(a[2]) or real(*a, **k))
    library = ClipLibrary.for_model(mocap)
    framing.sample_positions(mocap, library, 0, samples=4)
    trail.TrailSampler(mocap, library).points(0, 1.0, 3, span=0.5, samples=5)
    pose_export.sample_world(mocap, 0, [0.5])
    assert len(calls) == 3
