"""Motion trails: sample times (wrap / clamp), fade, and positions that match
what a one-character world shows at those times."""
import os

import numpy as np
import pytest

from components.character.playback import Character
from components.character.transform import WorldTransform
from game.analysis import trail
from game.anim.clip_library import ClipLibrary
from game.core import vqs

import builders

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BVH = os.path.join(ROOT, "assets", "models", "01_01.bvh")
PLACEMENT = vqs.to_matrix((np.array([3.0, 0.0, -2.0]), builders.axis_angle((0, 1, 0), 40), 1.5))


def world_position(world, model, clip, seconds, joint, placement=None):
    """The joint's world position in a one-character esper world at ``seconds``."""
    import esper
    character = world.spawn(model, clip, seconds, loop=False, placement=placement)
    world.step(0.0)
    entity = esper.component_for_entity(character, Character).joints[joint]
    position = esper.component_for_entity(entity, WorldTransform).translation
    world.despawn(character)
    return position


def line_model():
    # root slides along x from 0 to 10 over 2 s; child 1 unit up, turning about x
    skel = builders.skeleton([-1, 0], [[0, 0, 0], [0, 1, 0]], names=["root", "tip"])
    walk = builders.clip(2.0, name="walk",
                         translation={0: ([0.0, 2.0], [[0, 0, 0], [10, 0, 0]])},
                         rotation={1: ([0.0, 1.0, 2.0], [builders.axis_angle((1, 0, 0), a) for a in (0, 60, 120)])})
    return builders.model(skel, [walk])


def test_sample_times_inside_the_clip_are_kept():
    times, offsets = trail.sample_times(1.0, 4.0, 0.5, 5, loop=True)
    assert list(offsets) == [-0.5, -0.25, 0.0, 0.25, 0.5] and list(times) == [0.5, 0.75, 1.0, 1.25, 1.5]


def test_sample_times_wrap_in_loop_mode_and_clamp_otherwise():
    times, _ = trail.sample_times(3.75, 4.0, 0.5, 5, loop=True)
    assert list(times) == [3.25, 3.5, 3.75, 4.0, 0.25]        # 4.0 itself is inside the clip
    times, _ = trail.sample_times(0.25, 4.0, 0.5, 5, loop=True)
    assert list(times) == [3.75, 0.0, 0.25, 0.5, 0.75]
    times, _ = trail.sample_times(3.75, 4.0, 0.5, 5, loop=False)
    assert list(times) == [3.25, 3.5, 3.75, 4.0, 4.0]
    times, _ = trail.sample_times(0.25, 4.0, 0.5, 5, loop=False)
    assert list(times) == [0.0, 0.0, 0.25, 0.5, 0.75]
    times, _ = trail.sample_times(9.0, 4.0, 0.5, 3, loop=True)   # now is clamped first
    assert list(times) == [3.5, 4.0, 0.5]


def test_sample_times_edges():
    times, offsets = trail.sample_times(1.0, 0.0, 1.0, 5, loop=True)     # rest pose
    assert list(times) == [0.0] * 5
    times, offsets = trail.sample_times(1.0, 4.0, 1.0, 4, loop=True)     # even: rounded up
    assert len(times) == 5 and offsets[2] == 0.0
    times, offsets = trail.sample_times(1.0, 4.0, 1.0, 0, loop=True)
    assert list(times) == [1.0] and list(offsets) == [0.0]
    times, _ = trail.sample_times(2.0, 4.0, 10.0, 3, loop=True)          # span over the clip length
    assert list(times) == [0.0, 2.0, 0.0]


def test_fade_and_future_flags():
    model = line_model()
    points, alpha, future = trail.trail_points(model, ClipLibrary.for_model(model), 0, 1.0, 1, span=0.5, samples=5)
    assert points.shape == (5, 3)
    assert list(alpha) == [0.0, 0.5, 1.0, 0.5, 0.0]
    assert list(future) == [False, False, False, True, True]
    assert list(trail.fade(np.array([-1.0, 0.0, 2.0]), 0.0)) == [1.0, 1.0, 1.0]


@pytest.mark.parametrize("seconds", [0.0, 0.37, 1.0, 1.999, 2.0])
@pytest.mark.parametrize("placement", [None, PLACEMENT])
def test_point_now_is_the_joint_where_the_world_shows_it(world, seconds, placement):
    model = line_model()
    library = ClipLibrary.for_model(model)
    points, alpha, _ = trail.trail_points(model, library, 0, seconds, 1, placement, span=0.5, samples=11)
    expected = world_position(world, model, 0, seconds, 1, placement)
    assert alpha[5] == 1.0
    assert np.allclose(points[5], expected, rtol=1e-5, atol=1e-4 * 10)


def test_wrapped_samples_are_the_pose_at_the_wrapped_time(world):
    model = line_model()
    library = ClipLibrary.for_model(model)
    points, _, future = trail.trail_points(model, library, 0, 1.8, 1, span=0.4, samples=5)   # 1.4 .. 2.2
    assert future[4]
    assert np.allclose(points[4], world_position(world, model, 0, 0.2, 1), atol=1e-6)   # 2.2 -> 0.2
    assert np.allclose(points[3], world_position(world, model, 0, 2.0, 1), atol=1e-6)   # 2.0 kept
    clamped, _, _ = trail.trail_points(model, library, 0, 1.8, 1, span=0.4, samples=5, loop=False)
    assert np.allclose(clamped[4], world_position(world, model, 0, 2.0, 1), atol=1e-6)
    assert np.allclose(clamped[:4], points[:4])
    # the root slides 5 units per second: the wrapped sample jumps back to the start
    assert points[4][0] < 2.0 and clamped[4][0] == pytest.approx(10.0)


def test_rest_pose_trail_is_one_point_repeated():
    model = line_model()
    library = ClipLibrary.for_model(model)
    points, _, _ = trail.trail_points(model, library, library.clip_count, 0.7, 1, samples=7)
    assert np.allclose(points, [0.0, 1.0, 0.0])


def test_sampler_caches_and_recomputes():
    model = line_model()
    sampler = trail.TrailSampler(model)
    first = sampler.points(0, 1.0, 1, samples=9)
    assert sampler.points(0, 1.0 + 1e-9, 1, samples=9) is first        # rounded time: cached
    moved = sampler.points(0, 1.25, 1, samples=9)
    assert moved is not first and not np.allclose(moved[0], first[0])
    assert np.allclose(sampler.points(0, 1.0, 1, samples=9)[0], first[0])
    assert sampler.points(0, 1.0, 1, samples=5)[0].shape == (5, 3)      # new row count
    assert sampler.points(0, 1.0, 0, PLACEMENT, samples=5)[0] is not sampler.points(0, 1.0, 0, samples=5)[0]


def test_trail_of_a_mocap_joint(world):
    from game.io.load import load_model
    model = load_model(BVH)
    library = ClipLibrary.for_model(model)
    hand = model.skeleton.names.index("LeftHand")
    points, alpha, future = trail.trail_points(model, library, 0, 22.5, hand, span=1.0, samples=61)
    size = 40.0                                                          # the figure is ~40 units tall
    for k, seconds in ((30, 22.5), (0, 21.5), (60, 23.5 - float(library.durations[0]))):
        assert np.allclose(points[k], world_position(world, model, 0, seconds, hand), rtol=1e-5, atol=1e-4 * size)
    assert np.all(np.isfinite(points)) and future.sum() == 30 and alpha.argmax() == 30
