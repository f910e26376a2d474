"""Joint picking: game.ui.picking.pick_joint over synthetic cameras and a real model.

The synthetic camera sits at the origin looking along -Z (yaw 0, pitch 0),
fov 90° vertically, near 0.1, far 100, on an 800 x 400 framebuffer at
aspect 2: a point (x, y, -z) lands at pixel (400 + 200 x / z, 200 + 200 y / z).
"""
import os

import numpy as np
import pytest

from components.view.camera import Camera
from game.ui import camera_math as cm
from game.ui.picking import RADIUS_PIXELS, pick_joint

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
W, H = 800, 400


def synthetic():
    cam = Camera(position=np.zeros(3), fov_y_degrees=90.0, near=0.1, far=100.0)
    return cm.projection_matrix(cam, W / H) @ cm.view_matrix(cam)


def pixel(point):
    x, y, z = point
    return 400 + 200 * x / -z, 200 + 200 * y / -z


VP = synthetic()


def test_pixel_helper_matches_project():
    for p in ([0, 0, -1], [1, 0.5, -2], [-3, -1, -10]):
        assert cm.project(VP, p, W, H)[:2] == pytest.approx(pixel(p))


def test_click_on_a_joint_picks_it():
    points = np.array([[0, 0, -2], [1, 0, -2], [-1, 0.5, -4]], float)
    for j, p in enumerate(points):
        assert pick_joint(VP, points, range(3), *pixel(p), W, H) == j


def test_within_the_radius_and_not_beyond():
    points = np.array([[0, 0, -2]], float)          # at pixel (400, 200)
    assert pick_joint(VP, points, [0], 400 + 11.9, 200, W, H) == 0
    assert pick_joint(VP, points, [0], 400 + 8, 200 - 8, W, H) == 0    # 11.3 px diagonally
    assert pick_joint(VP, points, [0], 400 + 12.5, 200, W, H) is None
    assert pick_joint(VP, points, [0], 400 + 20, 200, W, H, radius_px=25) == 0
    assert RADIUS_PIXELS == 12


def test_nearest_to_the_cursor_wins():
    points = np.array([[0, 0, -2], [0.05, 0, -2]], float)     # 0 px and 5 px from (400, 200)
    assert pick_joint(VP, points, [0, 1], 401, 200, W, H) == 0
    assert pick_joint(VP, points, [0, 1], 404, 200, W, H) == 1
    far_but_closer_on_screen = np.array([[0, 0, -2], [0.3, 0, -10]], float)   # 0 px / 6 px
    assert pick_joint(VP, far_but_closer_on_screen, [0, 1], 405, 200, W, H) == 1


def test_ties_within_one_pixel_go_to_the_joint_nearer_the_camera():
    # both within 1 px of each other on screen: the nearer one wins, whatever the order
    points = np.array([[0.05, 0, -10], [0.0, 0, -2]], float)    # 1 px right at depth 10; centre at 2
    assert pick_joint(VP, points, [0, 1], 401, 200, W, H) == 1
    assert pick_joint(VP, points[::-1], [0, 1], 401, 200, W, H) == 0
    coincident = np.array([[0, 0, -3], [0, 0, -3]], float)
    assert pick_joint(VP, coincident, [1, 0], 400, 200, W, H) == 0      # then the lowest index
    apart = np.array([[0.0, 0, -10], [0.03, 0, -2]], float)            # 0 px at 10, 3 px at 2
    assert pick_joint(VP, apart, [0, 1], 400, 200, W, H) == 0


def test_points_behind_the_camera_are_never_picked():
    # (0, 0, +2) is behind: its mirror image would project onto the centre
    points = np.array([[0, 0, 2], [0, 0, 1e-9], [0.1, 0.1, 0.0]], float)
    for x, y in ((400, 200), (410, 210), (300, 100)):
        assert pick_joint(VP, points, range(3), x, y, W, H, radius_px=1e6) is None


def test_points_outside_the_depth_range_are_not_picked():
    points = np.array([[0, 0, -0.05], [0, 0, -200.0], [0, 0, -50.0]], float)   # nearer than near, past far
    assert pick_joint(VP, points, [0, 1], 400, 200, W, H) is None
    assert pick_joint(VP, points, [0, 1, 2], 400, 200, W, H) == 2


def test_no_candidates_picks_nothing():
    points = np.array([[0, 0, -2]], float)
    assert pick_joint(VP, points, [], 400, 200, W, H) is None
    assert pick_joint(VP, np.zeros((0, 3)), None, 400, 200, W, H) is None
    assert pick_joint(VP, points, [5, -1], 400, 200, W, H) is None      # out of range: ignored


def test_only_candidates_are_picked():
    points = np.array([[0, 0, -2], [0.05, 0, -2]], float)
    assert pick_joint(VP, points, [1], 400, 200, W, H) == 1
    assert pick_joint(VP, points, np.array([0]), 404, 200, W, H) == 0
    assert pick_joint(VP, points, None, 404, 200, W, H) == 1           # None: every joint


def test_nan_positions_are_ignored():
    points = np.array([[np.nan, 0, -2], [0, np.nan, -2], [0.05, 0, -2], [np.inf, 0, -2]], float)
    assert pick_joint(VP, points, range(4), 400, 200, W, H) == 2
    assert pick_joint(VP, points[:2], range(2), 400, 200, W, H) is None


def test_float32_positions():
    points = np.array([[0, 0, -2], [1, 0, -2]], np.float32)
    assert pick_joint(VP, points, [0, 1], 500.5, 200, W, H) == 1


def test_rotated_camera():
    cam = Camera(position=np.array([5.0, 1.0, 0.0]), yaw=np.radians(90), pitch=np.radians(-20))
    vp = cm.projection_matrix(cam, W / H) @ cm.view_matrix(cam)
    points = np.array([[0, 0, 0], [10, 0, 0], [2, 1, 1]], float)      # [10, 0, 0] is behind
    for j in (0, 2):
        x, y, _ = cm.project(vp, points[j], W, H)
        assert pick_joint(vp, points, range(3), x, y, W, H) == j
    assert pick_joint(vp, points, [1], *cm.project(vp, points[1] * [-1, 1, 1], W, H)[:2], W, H) is None


def test_clicking_a_joint_of_a_real_model_picks_it():
    from game.app.world import World
    from game.io.load import load_model
    model = load_model(os.path.join(ROOT, "assets", "models", "01_01.bvh"))
    world = World()
    try:
        character = world.spawn(model)
        world.step(0.5)
        group = next(iter(world.store))
        positions = group.world[0, :, :3, 3].copy()
        visible = model.skeleton.visible_indices()
        cam = Camera()
        width, height = 1280, 720
        cm.frame_bounds(cam, positions[visible].min(axis=0), positions[visible].max(axis=0), width / height)
        vp = cm.projection_matrix(cam, width / height) @ cm.view_matrix(cam)
        pixels = cm.project(vp, positions, width, height)
        head = model.skeleton.names.index("Head")
        assert pick_joint(vp, positions, visible, *pixels[head, :2], width, height) == head
        picked = 0
        for j in visible:
            others = [k for k in visible if k != j]
            gap = np.min(np.hypot(*(pixels[others, :2] - pixels[j, :2]).T))
            if gap > 1.0:                      # not sharing its pixel with another joint
                assert pick_joint(vp, positions, visible, *pixels[j, :2], width, height) == j
                picked += 1
        assert picked >= len(visible) // 2
        assert character is not None
    finally:
        world.close()
