"""``VIEWER_STARTUP_TRACE=1``: the window prints when it got going, for
``python -m game.bench startup``.

One line on stderr per event, ``startup-trace: <event> <unix seconds>``:
``window shown`` (the first frame drawn), ``first animated frame`` (the
first drawn after the first character's clip time moved from 0, where the
viewer spawns it), ``kernels ready``
(the first drawn with the compiled kernels switched on), then once
``startup-trace: longest frame interval <ms> median <ms>`` over the
frames from the first animated one to ``AFTER_SWITCH`` seconds after the
switch (or after the first animated frame, when the kernels were ready
before it): the longest shows a stall, the median what a frame costs here.
"""
from __future__ import annotations

import os
import statistics
import sys
import time

AFTER_SWITCH = 1.0      # seconds of frames after the switch in the interval figure
PREFIX = "startup-trace:"


def enabled(env=None) -> bool:
    """True when ``VIEWER_STARTUP_TRACE`` is set to anything but "" or "0"."""
    env = os.environ if env is None else env
    return env.get("VIEWER_STARTUP_TRACE", "") not in ("", "0")


class StartupTrace:
    """Fed once per drawn frame (:meth:`frame`); prints each event once.
    ``clock``: seconds for the intervals; ``wall``: the unix seconds printed."""

    def __init__(self, out=None, clock=time.perf_counter, wall=time.time):
        self.out = out if out is not None else sys.stderr
        self.clock, self.wall = clock, wall
        self.seen: set[str] = set()
        self.start_seconds = 0.0         # the clip time the viewer spawns its first character at
        self.last_draw = None
        self.intervals: list[float] = []  # seconds between frames drawn, from the first animated one
        self.until = None                # perf_counter time the interval figure ends

    def event(self, name: str) -> None:
        if name not in self.seen:
            self.seen.add(name)
            print(f"{PREFIX} {name} {self.wall():.6f}", file=self.out, flush=True)

    def frame(self, playback, kernels_ready: bool) -> None:
        """A frame was drawn; ``playback``: the first character's (or None)."""
        now = self.clock()
        self.event("window shown")
        animated = "first animated frame" in self.seen
        if animated and self.last_draw is not None:
            self.intervals.append(now - self.last_draw)
        self.last_draw = now
        if not animated and playback is not None and playback.seconds != self.start_seconds:
            self.event("first animated frame")
            animated = True
        if kernels_ready and animated and self.until is None:
            self.event("kernels ready")
            self.until = now + AFTER_SWITCH
        if self.until is not None and now >= self.until and "interval" not in self.seen:
            self.seen.add("interval")
            longest, median = max(self.intervals, default=0.0), statistics.median(self.intervals or [0.0])
            print(f"{PREFIX} longest frame interval {1e3 * longest:.1f} median {1e3 * median:.1f}",
                  file=self.out, flush=True)
