"""Fixed steps from frame times (no clock is read: frame times are literals)."""
import math

import pytest

from game.app.frame_clock import FixedStepper


def test_steps_accumulate_exactly():
    stepper = FixedStepper(step=0.01, max_steps=8)
    assert [stepper.advance(0.004) for _ in range(5)] == [0, 0, 1, 0, 1]


def test_sixty_hz_frames_give_two_steps_at_120_hz():
    stepper = FixedStepper(step=1 / 120)
    assert [stepper.advance(1 / 60) for _ in range(600)] == [2] * 600


def test_long_frame_is_clamped_and_capped():
    stepper = FixedStepper(step=1 / 120, max_steps=8, max_frame=0.25)
    assert stepper.advance(5.0) == 8          # a 5 s debugger pause: 8 steps, not 600
    assert stepper.advance(1 / 120) == 1      # and no backlog afterwards


@pytest.mark.parametrize("bad", [-1.0, math.nan, math.inf, -math.inf])
def test_bad_frame_times_count_as_zero(bad):
    stepper = FixedStepper(step=0.01)
    assert stepper.advance(bad) == 0
    assert stepper.advance(0.01) == 1
