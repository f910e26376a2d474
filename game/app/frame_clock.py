"""Fixed-step timing: wall-clock frame time in, a number of simulation steps out.

The simulation always advances in steps of exactly ``step`` seconds.  A frame
longer than ``max_frame`` (a debugger pause, a stalled machine) is clamped
first, and at most ``max_steps`` steps run per frame; the backlog beyond
that is dropped, so the viewer never tries to catch up for seconds.
"""
from __future__ import annotations

import math


class FixedStepper:
    def __init__(self, step: float = 1.0 / 120.0, max_steps: int = 8, max_frame: float = 0.25):
        self.step = step
        self.max_steps = max_steps
        self.max_frame = max_frame
        self.accumulated = 0.0

    def advance(self, elapsed: float) -> int:
        """Add ``elapsed`` seconds of wall clock; return how many steps to run now.

        Negative or non-finite frame times count as 0.
        """
        if not math.isfinite(elapsed) or elapsed < 0:
            elapsed = 0.0
        self.accumulated += min(elapsed, self.max_frame)
        steps = int(self.accumulated / self.step + 1e-9)
        if steps > self.max_steps:
            steps = self.max_steps
            self.accumulated = 0.0
        else:
            self.accumulated = max(0.0, self.accumulated - steps * self.step)
        return steps
