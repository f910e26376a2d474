"""Pure root-motion helpers (game/anim/root_motion.py): points held in place."""
import numpy as np

from game.anim.root_motion import held_in_place


def test_held_in_place_removes_only_the_roots_horizontal_travel():
    root = np.array([[0.0, 1.0, 0.0], [1.0, 1.5, 2.0], [3.0, 0.5, -1.0]])      # world units, y up
    hand = root + np.array([0.2, 0.8, 0.1])                                     # carried along
    hold = np.array([0.5, 9.0, 0.25])                                           # y of the hold: ignored
    shown = held_in_place(hand, root, hold)
    expected_x_z = np.array([[0.7, 0.35], [0.7, 0.35], [0.7, 0.35]])           # hold + the hand's offset
    assert np.allclose(shown[:, [0, 2]], expected_x_z)
    assert np.array_equal(shown[:, 1], hand[:, 1])                              # jumps and crouches kept


def test_held_in_place_where_the_root_is_held_changes_nothing_and_inputs_are_kept():
    root = np.array([[2.0, 0.0, 3.0], [2.0, 1.0, 3.0]])
    points = np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])
    before = (root.copy(), points.copy())
    shown = held_in_place(points, root, np.array([2.0, 0.0, 3.0]))
    assert np.array_equal(shown, points) and shown is not points
    assert np.array_equal(root, before[0]) and np.array_equal(points, before[1])


def test_held_in_place_accepts_float32_and_float64_together():
    root = np.array([[1.0, 0.0, 0.0]], np.float64)
    points = np.array([[1.0, 1.0, 1.0]], np.float32)
    hold = np.array([0.0, 0.0, 0.0], np.float32)
    assert np.allclose(held_in_place(points, root, hold), [[0.0, 1.0, 1.0]])
