"""Fly camera: camera_math and the camera control system.

Each system test runs on its own uniquely named esper world with synthetic
InputState and literal dt values.  Conventions: yaw 0 looks along -Z,
positive yaw turns left (towards -X), positive pitch looks up; pixels from
the bottom-left.
"""
import itertools
import math
import os
import subprocess
import sys

import esper
import numpy as np
import pytest

from components.view.camera import Camera
from components.view.input_state import InputState
from game.ui import camera_math as cm
from systems import stages
from systems.control import camera_control
from systems.control.camera_control import CameraControlSystem

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
START = [1.0, 2.0, 3.0]
_worlds = itertools.count()


@pytest.fixture
def camera_world():
    """A fresh, uniquely named esper world holding only the camera system."""
    previous = esper.current_world
    name = f"camera-test-{os.getpid()}-{next(_worlds)}"
    esper.switch_world(name)
    esper.add_processor(CameraControlSystem())
    yield name
    esper.switch_world(previous if previous != name else "default")
    esper.delete_world(name)


def make(held=(), pressed=(), dx=0.0, dy=0.0, look=False, **camera):
    """A camera entity (speed 2, at START, level, looking along -Z by default)."""
    camera.setdefault("position", np.array(START))
    camera.setdefault("move_speed", 2.0)
    cam = Camera(**camera)
    state = InputState(held=set(held), pressed=list(pressed), look_dx=dx, look_dy=dy, look_active=look)
    esper.create_entity(cam, state)
    return cam, state


def pose(cam):
    return (*cam.position, cam.yaw, cam.pitch)


def approx(values):
    return pytest.approx(values, abs=1e-12)


# --- directions and matrices ------------------------------------------------

@pytest.mark.parametrize("yaw, pitch, expected", [
    (0.0, 0.0, [0, 0, -1]),
    (90.0, 0.0, [-1, 0, 0]),          # positive yaw turns left
    (-90.0, 0.0, [1, 0, 0]),
    (180.0, 0.0, [0, 0, 1]),
    (0.0, 30.0, [0, 0.5, -math.sqrt(3) / 2]),
    (90.0, 30.0, [-math.sqrt(3) / 2, 0.5, 0]),
])
def test_forward(yaw, pitch, expected):
    cam = Camera(yaw=math.radians(yaw), pitch=math.radians(pitch))
    assert cm.forward(cam) == approx(expected)


@pytest.mark.parametrize("yaw, expected", [(0.0, [1, 0, 0]), (90.0, [0, 0, -1]), (180.0, [-1, 0, 0])])
def test_right_is_horizontal(yaw, expected):
    cam = Camera(yaw=math.radians(yaw), pitch=math.radians(40))
    assert cm.right(cam) == approx(expected)
    assert cm.up(cam) == approx([0, 1, 0])


@pytest.mark.parametrize("yaw, pitch", [(0, 0), (37, -20), (-150, 80), (90, 89)])
def test_view_matrix_puts_camera_at_origin_looking_down_minus_z(yaw, pitch):
    cam = Camera(position=np.array([3.0, -2.0, 7.5]), yaw=math.radians(yaw), pitch=math.radians(pitch))
    view = cm.view_matrix(cam)
    assert view @ np.array([3.0, -2.0, 7.5, 1.0]) == approx([0, 0, 0, 1])
    assert view[:3, :3] @ cm.forward(cam) == approx([0, 0, -1])
    assert view[:3, :3] @ cm.right(cam) == approx([1, 0, 0])
    assert view[:3, :3] @ view[:3, :3].T == approx(np.eye(3))
    assert np.linalg.det(view[:3, :3]) == pytest.approx(1.0)
    assert (view[:3, :3] @ [0, 1, 0])[1] >= 0      # world up stays up on screen


def test_projection_maps_near_far_and_centre():
    cam = Camera(position=np.zeros(3), near=0.5, far=50.0)
    vp = cm.projection_matrix(cam, 2.0) @ cm.view_matrix(cam)
    assert cm.project(vp, [0, 0, -0.5], 800, 400) == approx([400, 200, -1])
    assert cm.project(vp, [0, 0, -50], 800, 400) == pytest.approx([400, 200, 1])
    x, y, depth = cm.project(vp, [1, 1, -5], 800, 400)
    assert x > 400 and y > 200 and -1 < depth < 1    # up-right: origin bottom-left


def test_projection_edges_of_the_fov():
    cam = Camera(position=np.zeros(3), fov_y_degrees=90.0)
    vp = cm.projection_matrix(cam, 2.0) @ cm.view_matrix(cam)
    # tan(45°) = 1: y = z is the top edge; x = 2z is the right edge at aspect 2
    assert cm.project(vp, [0, 3, -3], 640, 320)[:2] == pytest.approx([320, 320])
    assert cm.project(vp, [-6, -3, -3], 640, 320)[:2] == pytest.approx([0, 0])


def test_project_vectorised_matches_single_points_and_rejects_points_behind():
    cam = Camera(yaw=0.3, pitch=-0.2)
    vp = cm.projection_matrix(cam, 1.5) @ cm.view_matrix(cam)
    points = np.array([[0, 1, 0], [0.5, 0.2, -2], [-1, 2, -10], [0, 1, 10]], dtype=float)
    many = cm.project(vp, points, 1200, 800)
    assert many.shape == (4, 3)
    for p, row in zip(points[:3], many[:3]):
        assert cm.project(vp, p, 1200, 800) == pytest.approx(row)
    assert np.all(np.isnan(many[3]))       # behind the camera


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, -math.inf, None])
def test_zero_size_window_uses_aspect_one(bad):
    cam = Camera()
    assert np.array_equal(cm.projection_matrix(cam, bad), cm.projection_matrix(cam, 1.0))
    assert np.all(np.isfinite(cm.projection_matrix(cam, bad)))


def test_aspect_ratio_of_window_sizes():
    assert cm.aspect_ratio(1920, 1080) == pytest.approx(16 / 9)
    assert cm.aspect_ratio(800, 0) == 1.0
    assert cm.aspect_ratio(0, 0) == 1.0
    assert cm.aspect_ratio(0, 600) == 1.0


# --- framing ----------------------------------------------------------------

ASPECTS = {"16:9": 16 / 9, "4:3": 4 / 3, "1:1": 1.0}
SIZES = [0.01, 1.0, 1.8, 170.0, 10000.0]


def corners(low, high):
    return np.array([[x, y, z] for x in (low[0], high[0]) for y in (low[1], high[1])
                     for z in (low[2], high[2])])


def box(size, shape=(0.3, 1.0, 0.2), centre=(0.0, 0.0, 0.0)):
    """A skeleton-like box (tall, thin) of height ``size`` around ``centre``."""
    half = np.array(shape) * size / 2
    return np.array(centre) * size - half, np.array(centre) * size + half


def assert_in_view(cam, low, high, aspect, width):
    height = width / aspect
    vp = cm.projection_matrix(cam, aspect) @ cm.view_matrix(cam)
    centre = cm.project(vp, (low + high) / 2, width, height)
    assert centre[:2] == pytest.approx([width / 2, height / 2], rel=1e-9, abs=1e-6)
    px = cm.project(vp, corners(low, high), width, height)
    assert np.all(px[:, 0] > 0) and np.all(px[:, 0] < width)
    assert np.all(px[:, 1] > 0) and np.all(px[:, 1] < height)
    assert np.all(px[:, 2] > -1) and np.all(px[:, 2] < 1)


@pytest.mark.parametrize("aspect", ASPECTS.values(), ids=ASPECTS.keys())
@pytest.mark.parametrize("size", SIZES)
@pytest.mark.parametrize("shape", [(0.3, 1.0, 0.2), (1.0, 1.0, 1.0), (4.0, 0.1, 0.5)])
def test_frame_bounds_default_fits_every_landscape_aspect(aspect, size, shape):
    low, high = box(size, shape, centre=(2.0, 0.5, -3.0))
    cam = Camera()
    cm.frame_bounds(cam, low, high)
    assert_in_view(cam, low, high, aspect, width=1280)


@pytest.mark.parametrize("aspect", [16 / 9, 4 / 3, 1.0, 9 / 16, 0.25])
@pytest.mark.parametrize("size", SIZES)
def test_frame_bounds_with_aspect_fits(aspect, size):
    low, high = box(size, (4.0, 0.5, 0.5))      # wide: the horizontal fov matters
    cam = Camera(fov_y_degrees=60.0)
    cm.frame_bounds(cam, low, high, aspect)
    assert_in_view(cam, low, high, aspect, width=900)


def test_frame_bounds_pose_home_and_scale():
    low, high = np.array([-1.0, 0.0, -1.0]), np.array([1.0, 2.0, 1.0])
    cam = Camera(fov_y_degrees=50.0)
    cm.frame_bounds(cam, low, high)
    size = math.sqrt(12)
    distance = cm.FRAME_MARGIN * (size / 2) / math.sin(math.radians(25))
    assert cam.yaw == 0.0 and cam.pitch == pytest.approx(math.radians(-20))
    assert np.linalg.norm(cam.position - [0, 1, 0]) == pytest.approx(distance)
    assert cam.position[1] > 1 and cam.position[2] > 0      # above, on the +Z side
    assert cam.near == pytest.approx(size / 1000)
    assert cam.far == pytest.approx(size * 100 + distance)
    assert cam.move_speed == pytest.approx(size / cm.CROSSING_SECONDS)
    assert list(cam.home_position) == list(cam.position) and cam.home_position is not cam.position
    assert (cam.home_yaw, cam.home_pitch) == (cam.yaw, cam.pitch)
    assert list(cam.bounds_low) == [-1, 0, -1] and list(cam.bounds_high) == [1, 2, 1]


def test_frame_bounds_scales_with_units():
    metres, centimetres = Camera(), Camera()
    cm.frame_bounds(metres, [-0.3, 0, -0.2], [0.3, 1.8, 0.2])
    cm.frame_bounds(centimetres, [-30, 0, -20], [30, 180, 20])
    assert centimetres.position == pytest.approx(metres.position * 100)
    for name in ("near", "far", "move_speed"):
        assert getattr(centimetres, name) == pytest.approx(getattr(metres, name) * 100)


@pytest.mark.parametrize("point", [[0, 0, 0], [5, -2, 1], [1e6, 0, 0]])
def test_frame_bounds_of_a_point(point):
    cam = Camera()
    cm.frame_bounds(cam, point, point)
    assert np.all(np.isfinite(cam.position))
    assert 0 < cam.near < cam.far and cam.move_speed > 0
    assert np.linalg.norm(cam.position - point) > cam.near
    assert_in_view(cam, np.array(point, float), np.array(point, float), 16 / 9, 1280)


def test_frame_bounds_accepts_swapped_corners_and_rejects_garbage():
    cam = Camera()
    cm.frame_bounds(cam, [1, 2, 1], [-1, 0, -1])
    assert list(cam.bounds_low) == [-1, 0, -1] and list(cam.bounds_high) == [1, 2, 1]
    with pytest.raises(ValueError):
        cm.frame_bounds(cam, [0, 0, math.nan], [1, 1, 1])


def test_reset_returns_home():
    cam = Camera(position=np.array(START), yaw=1.0, pitch=0.5,
                 home_position=np.array([0.0, 1.0, 5.0]), home_yaw=0.25, home_pitch=-0.1)
    cm.reset(cam)
    assert pose(cam) == approx([0, 1, 5, 0.25, -0.1])
    cam.position[0] = 9.0
    assert cam.home_position[0] == 0.0      # the home pose is not aliased


# --- the system: movement ---------------------------------------------------

S2 = math.sqrt(0.5)


@pytest.mark.parametrize("held, delta", [
    ({"W"}, [0, 0, -1]),
    ({"S"}, [0, 0, 1]),
    ({"A"}, [-1, 0, 0]),
    ({"D"}, [1, 0, 0]),
    ({"Q"}, [0, 1, 0]),
    ({"E"}, [0, -1, 0]),
    ({"W", "D"}, [S2, 0, -S2]),           # diagonal: normalised, still 1 unit
    ({"S", "A", "Q"}, [-1 / math.sqrt(3), 1 / math.sqrt(3), 1 / math.sqrt(3)]),
    ({"W", "S"}, [0, 0, 0]),              # opposite keys cancel
    ({"X", "SPACE"}, [0, 0, 0]),          # other keys do nothing
])
def test_keys_move_one_unit_in_half_a_second_at_speed_two(camera_world, held, delta):
    cam, _ = make(held)
    esper.process(0.5)
    assert pose(cam) == approx([*(np.array(START) + delta), 0, 0])


def test_forward_includes_pitch_and_strafe_stays_horizontal(camera_world):
    flyer, _ = make({"W"}, yaw=math.radians(90), pitch=math.radians(30))
    strafer, _ = make({"D"}, yaw=math.radians(90), pitch=math.radians(30))
    climber, _ = make({"Q"}, yaw=math.radians(90), pitch=math.radians(30))
    esper.process(0.5)
    assert flyer.position == approx([1 - math.sqrt(3) / 2, 2.5, 3])
    assert strafer.position == approx([1, 2, 2])      # right of yaw 90° is -Z
    assert climber.position == approx([1, 3, 3])      # world up, not camera up


def test_shift_multiplies_speed(camera_world):
    cam, _ = make({"W", "SHIFT"}, fast_factor=3.0)
    esper.process(0.5)
    assert cam.position == approx([1, 2, 0])


def test_diagonal_with_shift_and_pitch_is_normalised(camera_world):
    cam, _ = make({"W", "A", "SHIFT"}, pitch=math.radians(45), fast_factor=4.0)
    esper.process(0.25)
    assert np.linalg.norm(cam.position - START) == pytest.approx(2.0)


def test_steps_accumulate(camera_world):
    cam, _ = make({"D"})
    for dt in (0.1, 0.2, 0.2):
        esper.process(dt)
    assert cam.position == approx([2, 2, 3])


@pytest.mark.parametrize("dt", [0.0, -0.5, math.nan, math.inf, -math.inf])
def test_bad_dt_leaves_pose_unchanged(camera_world, dt):
    cam, _ = make({"W", "Q", "SHIFT"}, yaw=0.2, pitch=0.1)
    esper.process(dt)
    assert pose(cam) == approx([*START, 0.2, 0.1])


def test_cameras_move_independently(camera_world):
    a, _ = make({"W"}, move_speed=2.0)
    b, _ = make({"E"}, move_speed=4.0, position=np.zeros(3))
    lone = Camera(position=np.zeros(3))
    esper.create_entity(lone)                                  # a camera without input
    esper.create_entity(InputState(held={"W"}))                # input without a camera
    esper.process(0.5)
    assert a.position == approx([1, 2, 2])
    assert b.position == approx([0, -2, 0])
    assert lone.position == approx([0, 0, 0])


# --- the system: mouse look -------------------------------------------------

def test_look_right_turns_right_and_up_looks_up(camera_world):
    cam, _ = make(dx=100.0, dy=50.0, look=True, look_radians_per_pixel=0.004)
    esper.process(1 / 60)
    assert (cam.yaw, cam.pitch) == approx((-0.4, 0.2))
    assert cm.forward(cam)[0] > 0 and cm.forward(cam)[1] > 0      # towards +X and up
    assert cam.position == approx(START)


def test_look_left_and_down(camera_world):
    cam, _ = make(dx=-25.0, dy=-100.0, look=True, look_radians_per_pixel=0.002)
    esper.process(0.0)       # look does not depend on dt
    assert (cam.yaw, cam.pitch) == approx((0.05, -0.2))


def test_look_needs_the_button(camera_world):
    cam, _ = make(dx=100.0, dy=50.0, look=False)
    esper.process(1 / 60)
    assert (cam.yaw, cam.pitch) == (0.0, 0.0)


@pytest.mark.parametrize("dy, limit", [(1e6, 89.0), (-1e6, -89.0)])
def test_pitch_is_clamped(camera_world, dy, limit):
    cam, state = make(dy=dy, look=True)
    esper.process(1 / 60)
    assert cam.pitch == pytest.approx(math.radians(limit))
    state.end_step()
    state.look_dy = -dy / abs(dy) * 10.0          # turning back works at once
    esper.process(1 / 60)
    assert cam.pitch == pytest.approx(math.radians(limit) - math.copysign(0.04, dy))


def test_yaw_stays_within_one_turn(camera_world):
    cam, _ = make(dx=-10 * math.pi / 0.004 - 250.0, look=True)     # five turns left, then 1 rad
    esper.process(1 / 60)
    assert cam.yaw == pytest.approx(1.0)


def test_non_finite_look_is_ignored(camera_world):
    cam, _ = make(dx=math.nan, dy=math.inf, look=True, yaw=0.1)
    esper.process(1 / 60)
    assert (cam.yaw, cam.pitch) == (0.1, 0.0)


def test_system_leaves_input_for_the_frame_loop_to_clear(camera_world):
    _, state = make({"W"}, pressed=["X"], dx=3.0, dy=4.0, look=True)
    esper.process(0.1)
    assert (state.held, state.pressed, state.look_dx, state.look_dy) == ({"W"}, ["X"], 3.0, 4.0)


def test_look_is_applied_once_when_the_loop_clears_after_the_first_step(camera_world):
    cam, state = make(dx=100.0, look=True)
    esper.process(1 / 120)
    state.end_step()
    esper.process(1 / 120)
    assert cam.yaw == pytest.approx(-0.4)


# --- the system: R and F ----------------------------------------------------

def test_r_resets_after_moving_and_turning(camera_world):
    cam, state = make({"W", "D"}, dx=80.0, dy=-40.0, look=True,
                      home_position=np.array([0.0, 1.0, 5.0]), home_yaw=0.3, home_pitch=-0.2)
    esper.process(0.5)
    assert pose(cam) != approx([0, 1, 5, 0.3, -0.2])
    state.end_step()
    state.held.clear()
    state.look_active = False
    state.press("R")
    state.release("R")
    esper.process(0.5)
    assert pose(cam) == approx([0, 1, 5, 0.3, -0.2])


def test_r_then_held_key_moves_from_home(camera_world):
    cam, _ = make({"W"}, pressed=["R"], home_position=np.array([0.0, 1.0, 5.0]))
    esper.process(0.5)
    assert cam.position == approx([0, 1, 4])


def test_f_reframes_the_stored_bounds(camera_world):
    cam, state = make()
    low, high = np.array([-30.0, 0.0, -20.0]), np.array([30.0, 180.0, 20.0])
    cm.frame_bounds(cam, low, high)
    framed = pose(cam)
    cam.home_position, cam.home_yaw = np.array([9.0, 9.0, 9.0]), 2.0      # even a stale home
    cam.position, cam.yaw, cam.pitch, cam.fov_y_degrees = np.array([500.0, 3.0, -2.0]), 2.5, 0.7, 50.0
    state.pressed.append("F")
    esper.process(0.5)
    assert pose(cam) == approx(framed)
    assert list(cam.home_position) == list(cam.position)
    assert_in_view(cam, low, high, 16 / 9, 1280)


def test_f_without_bounds_does_nothing(camera_world):
    cam, _ = make(pressed=["F"], yaw=0.4)
    esper.process(0.5)
    assert pose(cam) == approx([*START, 0.4, 0.0])


def test_f_uses_the_systems_aspect(camera_world):
    system = esper.get_processor(CameraControlSystem)
    system.aspect = 9 / 16
    cam, _ = make(pressed=["F"], bounds_low=np.array([-2.0, 0, -0.1]), bounds_high=np.array([2.0, 0.5, 0.1]))
    esper.process(0.5)
    assert_in_view(cam, cam.bounds_low, cam.bounds_high, 9 / 16, 540)


# --- modes: orbit and follow ------------------------------------------------

def orbiter(mode="orbit", target=(0.0, 1.0, 0.0), distance=4.0, yaw=0.0, pitch=0.0, **camera):
    """A camera entity already in ``mode`` around ``target`` (eye kept in sync)."""
    cam, state = make(**camera)
    cam.mode, cam.target, cam.distance, cam.yaw, cam.pitch = mode, np.array(target, float), distance, yaw, pitch
    cm.sync_eye(cam)
    return cam, state


def eye_and_view(cam):
    return cm.eye(cam).copy(), cm.view_matrix(cam)


def assert_looks_at_target(cam):
    assert np.linalg.norm(cm.eye(cam) - cam.target) == pytest.approx(cam.distance)
    assert cam.position == pytest.approx(cm.eye(cam), abs=1e-9)
    assert cm.view_matrix(cam) @ [*cam.target, 1.0] == pytest.approx([0, 0, -cam.distance, 1], abs=1e-9)


def test_c_cycles_fly_orbit_follow_fly(camera_world):
    cam, state = make()
    seen = []
    for _ in range(4):
        state.press("C")
        esper.process(0.0)
        state.end_step()
        seen.append(cam.mode)
    assert seen == ["orbit", "follow", "fly", "orbit"]
    assert [cm.next_mode(m) for m in ("fly", "orbit", "follow", "bad")] == ["orbit", "follow", "fly", "fly"]


def test_set_mode_rejects_unknown_modes():
    with pytest.raises(ValueError, match="fly"):
        cm.set_mode(Camera(), "spin")


@pytest.mark.parametrize("focus", [None, [0.0, 1.0, -6.0], [3.0, 0.0, -2.0], [0.0, 2.0, 10.0], [np.nan, 0, 0]])
@pytest.mark.parametrize("yaw, pitch", [(0.0, 0.0), (0.7, -0.3), (-2.5, 1.2)])
def test_switching_modes_keeps_the_view(camera_world, focus, yaw, pitch):
    cam, state = make(yaw=yaw, pitch=pitch, focus_point=None if focus is None else np.array(focus))
    cam.follow_point = np.array([1.0, 1.0, 1.0])
    for _ in range(3):
        before, view = eye_and_view(cam)
        state.press("C")
        esper.process(0.25)        # the follow point stands still: nothing moves
        state.end_step()
        assert cm.eye(cam) == pytest.approx(before, abs=1e-9)
        assert cm.view_matrix(cam) == pytest.approx(view, abs=1e-9)
        assert (cam.yaw, cam.pitch) == approx((yaw, pitch))
    assert cam.mode == "fly" and cam.position == pytest.approx(START, abs=1e-9)


def test_entering_orbit_puts_the_target_on_the_view_ray_at_the_focus_depth(camera_world):
    cam, state = make(pressed=["C"], focus_point=np.array([2.0, 1.0, -7.0]))    # 10 ahead, off to the side
    esper.process(0.0)
    assert cam.mode == "orbit"
    assert cam.distance == pytest.approx(10.0)
    assert cam.target == approx([1.0, 2.0, -7.0])       # the ray's point nearest the focus
    assert_looks_at_target(cam)


@pytest.mark.parametrize("focus", [None, [1.0, 2.0, 9.0]])     # unknown / behind the camera
def test_entering_orbit_without_a_focus_ahead_uses_the_framing_distance(camera_world, focus):
    cam, _ = make(pressed=["C"], home_distance=3.0, focus_point=None if focus is None else np.array(focus))
    esper.process(0.0)
    assert cam.distance == pytest.approx(3.0)
    assert cam.target == approx([1.0, 2.0, 0.0])


def test_entering_orbit_falls_back_to_the_bounds_centre(camera_world):
    cam, _ = make(pressed=["C"], bounds_low=np.array([0.0, 0.0, -6.0]), bounds_high=np.array([2.0, 4.0, -4.0]))
    esper.process(0.0)
    assert cam.distance == pytest.approx(8.0)


def test_view_matrix_in_orbit_looks_at_the_target():
    cam = Camera(mode="orbit", target=np.array([1.0, 2.0, 3.0]), distance=5.0, yaw=0.4, pitch=-0.5,
                 position=np.array([99.0, 99.0, 99.0]))       # a stale position is not used
    assert cm.eye(cam) == approx(np.array([1.0, 2.0, 3.0]) - 5.0 * cm.forward(cam))
    assert cm.view_matrix(cam) @ [1.0, 2.0, 3.0, 1.0] == approx([0, 0, -5, 1])
    vp = cm.projection_matrix(cam, 16 / 9) @ cm.view_matrix(cam)
    assert cm.project(vp, [1.0, 2.0, 3.0], 1280, 720)[:2] == pytest.approx([640, 360])


def test_left_drag_orbits_like_grabbing_the_model(camera_world):
    cam, state = orbiter(orbit_radians_per_pixel=0.01)
    state.orbit_dx, state.orbit_dy, state.orbit_active = 50.0, 20.0, True
    esper.process(1 / 120)
    assert (cam.yaw, cam.pitch) == approx((-0.5, 0.2))     # drag right: the eye goes left; up: below
    assert cm.eye(cam)[0] < 0 and cm.eye(cam)[1] < 1.0
    assert cam.target == approx([0, 1, 0]) and cam.distance == 4.0
    assert_looks_at_target(cam)


def test_right_drag_orbits_too_and_a_flick_released_before_the_step_counts(camera_world):
    cam, state = orbiter(orbit_radians_per_pixel=0.01)
    state.look_dx, state.orbit_dx = 10.0, 20.0          # buttons already up again
    esper.process(1 / 120)
    assert cam.yaw == pytest.approx(-0.3)


@pytest.mark.parametrize("dy, limit", [(1e6, 89.0), (-1e6, -89.0)])
def test_orbit_pitch_is_clamped(camera_world, dy, limit):
    cam, state = orbiter()
    state.orbit_dy, state.orbit_active = dy, True
    esper.process(1 / 120)
    assert cam.pitch == pytest.approx(math.radians(limit))
    assert_looks_at_target(cam)


def test_wheel_zooms_multiplicatively(camera_world):
    cam, state = orbiter(zoom_per_notch=0.8)
    state.scroll_y = 2.0
    esper.process(1 / 120)
    assert cam.distance == pytest.approx(4.0 * 0.64)
    state.end_step()
    state.scroll_y = -3.0
    esper.process(1 / 120)
    assert cam.distance == pytest.approx(4.0 * 0.64 / 0.512)
    assert_looks_at_target(cam)


@pytest.mark.parametrize("notches, limit", [(1e4, "low"), (-1e4, "high"), (math.inf, None), (math.nan, None)])
def test_wheel_zoom_is_clamped(camera_world, notches, limit):
    cam, state = orbiter(near=0.1, far=100.0)
    state.scroll_y = notches
    esper.process(1 / 120)
    low, high = cm.distance_limits(cam)
    assert (low, high) == approx((0.4, 50.0))
    assert cam.distance == pytest.approx({"low": low, "high": high, None: 4.0}[limit])
    assert np.all(np.isfinite(cam.position))


def test_w_s_zoom_with_dt_and_shift(camera_world):
    cam, _ = orbiter(held={"W"}, zoom_per_second=1.0)
    fast, _ = orbiter(held={"S", "SHIFT"}, zoom_per_second=1.0, fast_factor=4.0)
    esper.process(0.5)
    assert cam.distance == pytest.approx(4.0 * math.exp(-0.5))
    assert fast.distance == pytest.approx(4.0 * math.exp(2.0))
    assert cam.target == approx([0, 1, 0])


@pytest.mark.parametrize("held, yaw, pitch", [
    ({"A"}, -0.75, 0.0), ({"D"}, 0.75, 0.0), ({"Q"}, 0.0, -0.75), ({"E"}, 0.0, 0.75),
    ({"A", "D"}, 0.0, 0.0), ({"D", "E", "SHIFT"}, 3.0, math.radians(89)),
])
def test_keys_orbit(camera_world, held, yaw, pitch):
    cam, _ = orbiter(held=held, orbit_radians_per_second=1.5, fast_factor=4.0)
    esper.process(0.5)
    assert (cam.yaw, cam.pitch) == approx((yaw, pitch))
    assert_looks_at_target(cam)


def test_a_moves_the_eye_left_and_q_moves_it_up(camera_world):
    left, _ = orbiter(held={"A"})
    high, _ = orbiter(held={"Q"})
    esper.process(0.2)
    assert left.position[0] < 0 and high.position[1] > 1.0      # from +Z: left is -X


def test_w_in_orbit_zooms_instead_of_flying(camera_world):
    cam, _ = orbiter(held={"W", "D"})
    esper.process(0.25)
    assert cam.target == approx([0, 1, 0]) and cam.distance < 4.0


def test_middle_drag_pans_with_the_cursor(camera_world):
    system = esper.get_processor(CameraControlSystem)
    system.set_viewport(1000, 500)
    cam, state = orbiter(yaw=0.6, pitch=-0.4, fov_y_degrees=60.0, distance=10.0)
    width, height = 1000, 500
    point = cam.target.copy()                     # the point under the cursor at the centre
    state.pan_dx, state.pan_dy, state.pan_active = 30.0, -20.0, True
    esper.process(1 / 120)
    vp = cm.projection_matrix(cam, width / height) @ cm.view_matrix(cam)
    assert cm.project(vp, point, width, height)[:2] == pytest.approx([530, 230])
    assert np.linalg.norm(cam.target - point) == pytest.approx(
        math.hypot(30, 20) * 2 * 10 * math.tan(math.radians(30)) / 500)
    assert (cam.yaw, cam.pitch, cam.distance) == approx((0.6, -0.4, 10.0))
    assert_looks_at_target(cam)


def test_set_viewport_sets_aspect_and_height():
    system = CameraControlSystem()
    assert system.viewport_height == camera_control.DEFAULT_VIEWPORT_HEIGHT
    system.set_viewport(800, 400)
    assert (system.aspect, system.viewport_height) == (2.0, 400.0)
    system.set_viewport(800, 0)
    assert (system.aspect, system.viewport_height) == (1.0, camera_control.DEFAULT_VIEWPORT_HEIGHT)


def test_fly_ignores_orbit_pan_and_wheel(camera_world):
    cam, state = make()
    state.orbit_dx, state.pan_dx, state.scroll_y = 40.0, 30.0, 3.0
    state.orbit_active = state.pan_active = True
    esper.process(0.5)
    assert pose(cam) == approx([*START, 0, 0])


def follower(**camera):
    camera.setdefault("follow_seconds", 0.0)
    cam, state = orbiter("follow", target=(1.0, 1.0, 0.0), **camera)
    cam.follow_point = np.array([0.0, 1.0, 0.0])
    return cam, state


def test_follow_keeps_the_offset_while_the_point_moves(camera_world):
    cam, state = follower()
    esper.process(1 / 120)                         # anchors: offset (1, 0, 0)
    assert cam.follow_offset == approx([1, 0, 0])
    start = cm.eye(cam) - cam.follow_point
    for k in range(1, 31):
        cam.follow_point = np.array([0.1 * k, 1.0, -0.05 * k])
        esper.process(1 / 120)
        assert cam.target == approx(cam.follow_point + [1, 0, 0])
        assert cm.eye(cam) - cam.follow_point == approx(start)
    assert (cam.yaw, cam.pitch, cam.distance) == (0.0, 0.0, 4.0)


def test_follow_smooths_with_its_time_constant(camera_world):
    cam, _ = follower(follow_seconds=0.15)
    esper.process(1 / 120)
    cam.follow_point = np.array([3.0, 1.0, 0.0])    # a jump (a loop wrapping, another joint)
    esper.process(0.15)
    assert cam.target == approx([1 + 3 * (1 - math.exp(-1)), 1, 0])
    for _ in range(480):                            # 4 s: e^(-26) of the way left
        esper.process(1 / 120)
    assert cam.target == pytest.approx([4, 1, 0], abs=1e-9)


def test_follow_smoothing_never_jumps(camera_world):
    cam, _ = follower(follow_seconds=0.15)
    esper.process(1 / 120)
    cam.follow_point = np.array([-50.0, 1.0, 0.0])   # root motion wrapping back to the start
    previous = cam.position.copy()
    for _ in range(120):
        esper.process(1 / 120)
        assert np.linalg.norm(cam.position - previous) <= 51 * (1 - math.exp(-1 / 18)) + 1e-9
        previous = cam.position.copy()


@pytest.mark.parametrize("lost", [None, np.array([np.nan, 0.0, 0.0]), np.array([1.0, 2.0])])
def test_follow_without_a_point_stays(camera_world, lost):
    cam, _ = follower()
    esper.process(1 / 120)
    cam.follow_point = lost
    esper.process(0.5)
    assert cam.target == approx([1, 1, 0])
    cam.follow_point = np.array([0.0, 2.0, 0.0])    # back: the same offset
    esper.process(1 / 120)
    assert cam.target == approx([1, 2, 0])


def test_follow_anchors_to_the_first_point_seen(camera_world):
    cam, _ = follower()
    cam.follow_point = None
    esper.process(0.1)
    cam.follow_point = np.array([5.0, 0.0, 0.0])
    esper.process(0.1)
    assert cam.target == approx([1, 1, 0]) and cam.follow_offset == approx([-4, 1, 0])


def test_pan_in_follow_moves_the_offset(camera_world):
    cam, state = follower()
    esper.process(1 / 120)
    state.pan_dx = -100.0
    esper.process(1 / 120)
    state.end_step()
    shifted = cam.target.copy()
    assert shifted[0] > 1.0
    cam.follow_point = cam.follow_point + [0.0, 0.5, 0.0]
    esper.process(1 / 120)
    assert cam.target == approx(shifted + [0, 0.5, 0])


def test_follow_point_moves_nothing_in_orbit(camera_world):
    cam, _ = orbiter()
    cam.follow_point = np.array([9.0, 9.0, 9.0])
    esper.process(0.5)
    assert cam.target == approx([0, 1, 0])


def test_r_in_orbit_centres_the_focus_at_the_framing_distance(camera_world):
    cam, state = orbiter(yaw=1.0, pitch=0.5, distance=9.0, home_yaw=0.2, home_pitch=-0.3, home_distance=2.5)
    cam.focus_point = np.array([4.0, 0.0, -1.0])
    state.press("R")
    esper.process(1 / 120)
    assert cam.mode == "orbit"
    assert (cam.yaw, cam.pitch, cam.distance) == approx((0.2, -0.3, 2.5))
    assert cam.target == approx([4, 0, -1])
    assert_looks_at_target(cam)


def test_r_in_orbit_without_a_focus_uses_the_bounds_then_the_target(camera_world):
    cam, state = orbiter(target=(7.0, 7.0, 7.0), bounds_low=np.zeros(3), bounds_high=np.array([2.0, 2.0, 2.0]))
    state.press("R")
    esper.process(0.0)
    assert cam.target == approx([1, 1, 1])
    cam.bounds_low = cam.bounds_high = None
    cam.target = np.array([7.0, 7.0, 7.0])
    esper.process(0.0)
    assert cam.target == approx([7, 7, 7])


def test_r_in_follow_centres_the_followed_point(camera_world):
    cam, state = follower(home_distance=3.0)
    esper.process(1 / 120)
    state.press("R")
    esper.process(1 / 120)
    state.end_step()
    assert cam.target == approx([0, 1, 0]) and cam.follow_offset == approx([0, 0, 0])
    cam.follow_point = np.array([1.0, 1.0, 1.0])
    esper.process(1 / 120)
    assert cam.target == approx([1, 1, 1]) and cam.distance == 3.0


def test_f_frames_in_orbit_and_follow(camera_world):
    low, high = np.array([-30.0, 0.0, -20.0]), np.array([30.0, 180.0, 20.0])
    fly = Camera()
    cm.frame_bounds(fly, low, high)
    for mode in ("orbit", "follow"):
        cam, state = orbiter(mode, target=(500.0, 0.0, 0.0), yaw=2.0, bounds_low=low, bounds_high=high)
        cam.follow_point = np.array([3.0, 3.0, 3.0])
        state.press("F")
        esper.process(1 / 120)
        assert cam.mode == mode
        assert cam.target == approx([0, 90, 0]) and cam.distance == pytest.approx(cam.home_distance)
        assert cm.eye(cam) == pytest.approx(fly.position, abs=1e-9)
        assert cm.view_matrix(cam) == pytest.approx(cm.view_matrix(fly), abs=1e-9)
        assert_in_view(cam, low, high, 16 / 9, 1280)


def test_frame_bounds_sets_the_orbit_state():
    cam = Camera()
    cm.frame_bounds(cam, [-1, 0, -1], [1, 2, 1])
    assert cam.target == approx([0, 1, 0])
    assert cam.distance == cam.home_distance == pytest.approx(np.linalg.norm(cam.position - [0, 1, 0]))


def test_orbit_then_fly_continues_from_the_orbit_eye(camera_world):
    cam, state = make(pressed=["C"], focus_point=np.array([1.0, 2.0, -3.0]))
    esper.process(0.0)
    state.end_step()
    state.orbit_dx = 100.0
    esper.process(0.0)
    state.end_step()
    orbit_eye = cm.eye(cam).copy()
    state.press("C")
    state.press("C")
    esper.process(0.0)
    assert cam.mode == "fly" and cam.position == pytest.approx(orbit_eye, abs=1e-9)


# --- the module -------------------------------------------------------------

def test_runs_first_in_the_control_stage():
    assert CameraControlSystem.STAGE == stages.CONTROL


def test_no_window_or_gl_import():
    code = ("import sys; import game.ui.camera_math, systems.control.camera_control; "
            "bad = [m for m in sys.modules if m.split('.')[0] in ('pyglet', 'OpenGL', 'moderngl')]; "
            "assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], cwd=ROOT, check=True)
