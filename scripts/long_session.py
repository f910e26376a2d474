#!/usr/bin/env python3
"""Long sessions, fast-forwarded headless through the real systems.

    python scripts/long_session.py [--minutes M] [--loads N] [--model PATH] [--render]
                                   [--reverse-minutes R] [--pose-every K]

1. Playback soak: a synchronous :class:`game.app.viewer.Viewer` on the model,
   ``tick(1/60)`` for M simulated minutes (default 60: 216,000 ticks, each
   running 2 fixed steps of ``STEP = 1/120`` s).  After every tick:

   * 0 <= seconds < duration (loop mode);
   * the frame index ``frame_number(seconds, frame_seconds)`` equals the one
     of the time computed directly from the elapsed time,
     ``expected = fmod(start + steps * STEP * speed, duration)`` in float64
     from the integer step count (never a running sum), and the largest
     ``|seconds - expected|`` (distance on the loop) is reported.  Speed
     stays exactly 1.0 here, so ``expected`` is exact up to one rounding:
     any difference is drift of the summed ``seconds += dt * speed``;
   * every K ticks (``--pose-every``, default 60): no NaN/inf in the
     group's world matrices, and the HUD's "frame N" is the expected frame.

   RSS (/proc/self/status VmRSS) and tracemalloc's current size are sampled
   every simulated minute; growth is measured from minute 1 (after the
   kernels are compiled and the buffers exist) to the end.

2. Reverse/clamp soak (R minutes, default M / 6): speed set to -1.25 with
   the real keys (nine DOWN presses through ``viewer.input``), then L
   (loop/clamp), END and HOME pressed on a fixed schedule.  Range invariants
   after every tick: loop mode 0 <= seconds < duration, clamp mode
   0 <= seconds <= duration, speed and playing unchanged, world finite.
   The frame index is also compared with the one of the time computed from
   the time set by the last press and the step count since then
   (informational: the drift check proper is the speed-1.0 soak).

3. Load/unload, N times each way: (a) ``load_model`` through the import
   worker, spawn in a new World, one step, despawn, close, drop everything;
   (b) one Viewer ``open()`` (the F5 / drag-and-drop path) of the model,
   waiting for its future, installing it and ticking once; with --render a
   RenderSystem on an offscreen EGL window draws each frame (HUD, names,
   axes on; glFinish after each frame).  Every N/10 cycles, after ``gc.collect()``: RSS, tracemalloc,
   open fds, /proc/self/maps lines of ``viewer-import-`` files, import files
   of this run still in /dev/shm, esper worlds, threads and, with --render,
   live GL objects (glIsBuffer/VertexArray/Texture/Program over names
   1..8191).

Prints the command, every figure and a final PASS/FAIL line with the
thresholds; exits 1 on FAIL.  The soak and cycle functions never read the
clock (tests/app/test_long_session.py runs bounded versions of them); only
``main`` times the phases.
"""
from __future__ import annotations

import argparse
import contextlib
import gc
import math
import os
import re
import shlex
import sys
import threading
import time
import tracemalloc
from dataclasses import dataclass, field

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

DEFAULT_MODEL = os.path.join(ROOT, "assets", "models", "Boxing_Toes.bvh")
TICK = 1.0 / 60.0
TICKS_PER_MINUTE = 3600
SIZE = (320, 240)

# PASS thresholds
RSS_GROWTH_MB = 20.0           # after warm-up (minute 1 / the first N/10 cycles)
TRACED_GROWTH_PLAYBACK_MB = 1.0
TRACED_GROWTH_LOADS_MB = 2.0
MAX_DRIFT_SECONDS = 1e-6       # |seconds - expected| at speed 1.0 (a frame is 0.01 s)
GL_NAME_LIMIT = 8192


# ---------------------------------------------------------------- process figures

def rss_kb() -> int:
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


def traced_bytes() -> int:
    return tracemalloc.get_traced_memory()[0] if tracemalloc.is_tracing() else 0


def open_fds() -> int:
    return len(os.listdir("/proc/self/fd")) - 1        # minus the listing's own fd


def import_mappings() -> int:
    with open("/proc/self/maps") as maps:
        return sum("viewer-import-" in line for line in maps)


def shm_import_files() -> list[str]:
    """Every viewer-import-* file in the import worker's shared directory (any process's)."""
    from game.io.worker import transport
    folder = transport.shared_dir()
    return sorted(os.path.join(folder, n) for n in os.listdir(folder) if n.startswith("viewer-import-"))


class ImportFiles:
    """Import files handed to this process: how many, and any still on disk
    right after the import returned (it should have unlinked them)."""

    def __init__(self):
        self.count = 0
        self.leftover: list[str] = []     # O(1) memory unless something leaks


@contextlib.contextmanager
def recording_import_files():
    """Watch the files the import worker hands to this process (so leftovers
    can be told apart from other processes' imports in /dev/shm)."""
    from game.io.worker import transport
    files = ImportFiles()
    original = transport.import_model

    def recording(data, layout, name):
        try:
            return original(data, layout, name)
        finally:
            files.count += 1
            if os.path.exists(name):
                files.leftover.append(name)

    transport.import_model = recording
    try:
        yield files
    finally:
        transport.import_model = original


def gl_objects(limit: int = GL_NAME_LIMIT) -> dict[str, int]:
    """Live GL objects of the current context by kind (names 1 .. limit - 1)."""
    from pyglet import gl
    counts = {}
    for kind, test in (("buffers", gl.glIsBuffer), ("vertex arrays", gl.glIsVertexArray),
                       ("textures", gl.glIsTexture), ("programs", gl.glIsProgram)):
        counts[kind] = sum(1 for name in range(1, limit) if test(name))
    return counts


def gl_finish() -> None:
    """Wait for GL to finish the frame.  Mesa's llvmpipe runs draws
    asynchronously and keeps each frame's uploads until then: without a
    sync (a window's vsync'd swap does it) 800 back-to-back frames hold
    20-60 MB of RSS that comes and goes, which is not a leak."""
    from pyglet import gl
    gl.glFinish()


# ---------------------------------------------------------------- 1. playback soak

@dataclass
class PlaybackResult:
    ticks: int = 0
    steps: int = 0
    duration: float = 0.0
    frame_seconds: float = 0.0
    out_of_range: int = 0
    mismatches: int = 0
    first_mismatch: tuple | None = None      # (tick, seconds, expected)
    max_error: float = 0.0                   # seconds, distance on the loop
    pose_checks: int = 0
    nan_poses: int = 0
    hud_checks: int = 0
    hud_mismatches: int = 0
    wraps: int = 0
    samples: list = field(default_factory=list)   # (minute, rss kB, traced bytes, max error, mismatches)


def playback_soak(path: str, minutes: float, pose_every: int = 60, progress=None) -> PlaybackResult:
    """``minutes`` of simulated playback at speed 1.0 in loop mode (see the module doc)."""
    from game.anim.frame_grid import frame_number
    from game.app.viewer import STEP, Viewer
    ticks = int(round(minutes * TICKS_PER_MINUTE))
    viewer = Viewer(path, synchronous=True)
    try:
        playback = viewer.playback()
        group, row = playback.slot.group, playback.slot.row
        assert playback.loop and playback.playing and playback.speed == 1.0
        duration = playback.duration
        frame_seconds = float(viewer.library.frame_seconds[playback.clip])
        start, speed = playback.seconds, playback.speed
        result = PlaybackResult(duration=duration, frame_seconds=frame_seconds)
        hud_frame = re.compile(r"frame (-?\d+)")
        seconds_array = group.seconds        # a view: stays valid while the group does not grow
        previous = start
        for tick in range(1, ticks + 1):
            result.steps += viewer.tick(TICK)
            seconds = float(seconds_array[row])
            expected = math.fmod(start + result.steps * STEP * speed, duration)
            if not 0.0 <= seconds < duration:
                result.out_of_range += 1
            error = abs(seconds - expected)
            error = min(error, duration - error)
            if error > result.max_error:
                result.max_error = error
            if frame_number(seconds, frame_seconds) != frame_number(expected, frame_seconds):
                result.mismatches += 1
                if result.first_mismatch is None:
                    result.first_mismatch = (tick, seconds, expected)
            if seconds < previous:
                result.wraps += 1
            previous = seconds
            if tick % pose_every == 0:
                result.pose_checks += 1
                if not bool(math.isfinite(group.world[row].sum())):
                    result.nan_poses += 1
                result.hud_checks += 1
                found = hud_frame.search(viewer.hud_text())
                if found is None or int(found.group(1)) != frame_number(expected, frame_seconds):
                    result.hud_mismatches += 1
            if tick % TICKS_PER_MINUTE == 0 or tick == ticks:
                gc.collect()
                sample = (tick / TICKS_PER_MINUTE, rss_kb(), traced_bytes(), result.max_error,
                          result.mismatches)
                result.samples.append(sample)
                if progress is not None:
                    progress(sample)
        result.ticks = ticks
        return result
    finally:
        viewer.close()


# ---------------------------------------------------------------- 2. reverse speed and clamp toggles

# tick -> key, on a fixed schedule (periods coprime so the presses meet every phase of the clip)
SCHEDULE = (("L", 438), ("END", 1009), ("HOME", 2203))
REVERSE_SPEED = -1.25


@dataclass
class ReverseResult:
    ticks: int = 0
    speed: float = 0.0
    presses: dict = field(default_factory=dict)
    loop_ticks: int = 0
    clamp_ticks: int = 0
    held_at_zero: int = 0                 # clamp-mode ticks at exactly 0 (the start is held)
    wraps: int = 0                        # loop-mode ticks that went from near 0 to near the end
    out_of_range: int = 0
    first_out_of_range: tuple | None = None
    bad_state: int = 0                    # speed changed or paused
    pose_checks: int = 0
    nan_poses: int = 0
    mismatches: int = 0                   # frame index vs the one from the steps since the last press
    max_error: float = 0.0


def _press_scheduled(viewer, tick: int, presses: dict, start: float, duration: float) -> tuple[bool, float]:
    """Press this tick's keys from SCHEDULE, counting them in ``presses``; whether any was pressed
    and the time right after them (``start`` unless END or HOME moved it)."""
    pressed = False
    for key, period in SCHEDULE:
        if tick % period == 0:
            viewer.input.press(key)
            presses[key] += 1
            pressed = True
            start = {"END": duration, "HOME": 0.0}.get(key, start)
    return pressed, start


def _check_reverse_tick(result: ReverseResult, tick: int, group, row: int, seconds: float, loop: bool,
                        previous: float, duration: float, pose_every: int) -> None:
    """The per-tick invariants: speed and playing kept, time in range, loop/clamp counts, and
    every ``pose_every`` ticks a finite pose."""
    if tick == 1:
        result.speed = float(group.speed[row])
    if float(group.speed[row]) != REVERSE_SPEED or not bool(group.playing[row]):
        result.bad_state += 1
    inside = (0.0 <= seconds < duration) if loop else (0.0 <= seconds <= duration)
    if not inside:
        result.out_of_range += 1
        if result.first_out_of_range is None:
            result.first_out_of_range = (tick, seconds, loop)
    if loop:
        result.loop_ticks += 1
        result.wraps += seconds > previous + 0.5 * duration
    else:
        result.clamp_ticks += 1
        result.held_at_zero += seconds == 0.0
    if tick % pose_every == 0:
        result.pose_checks += 1
        if not bool(math.isfinite(group.world[row].sum())):
            result.nan_poses += 1


def _expected_reverse(moved: float, loop: bool, seconds: float, duration: float) -> tuple[float, float]:
    """The unbounded time ``moved`` wrapped (loop) or clamped into the clip, and its distance
    from ``seconds`` (around the loop when looping)."""
    if loop:
        expected = moved % duration
        expected = 0.0 if expected >= duration else expected
        error = abs(seconds - expected)
        error = min(error, duration - error)
    else:
        expected = min(max(moved, 0.0), duration)
        error = abs(seconds - expected)
    return expected, error


def reverse_soak(path: str, minutes: float, pose_every: int = 60) -> ReverseResult:
    """Speed -1.25 through the keys, L/END/HOME on a schedule; range invariants every tick."""
    from game.anim.frame_grid import frame_number
    from game.app.viewer import STEP, Viewer
    ticks = int(round(minutes * TICKS_PER_MINUTE))
    viewer = Viewer(path, synchronous=True)
    try:
        playback = viewer.playback()
        group, row = playback.slot.group, playback.slot.row
        duration = playback.duration
        frame_seconds = float(viewer.library.frame_seconds[playback.clip])
        for _ in range(9):                    # 1.0 -> -1.25 in 0.25 steps, as a user would
            viewer.input.press("DOWN")
        result = ReverseResult(presses={key: 0 for key, _ in SCHEDULE})
        anchor_seconds = anchor_steps = None
        steps = 0
        previous = playback.seconds
        for tick in range(1, ticks + 1):
            # the time right after this tick's keys, before its first step
            pressed, start = _press_scheduled(viewer, tick, result.presses, previous, duration)
            if pressed or tick == 1:
                anchor_seconds, anchor_steps = start, steps
            steps += viewer.tick(TICK)
            seconds = float(group.seconds[row])
            loop = bool(group.loop[row])
            _check_reverse_tick(result, tick, group, row, seconds, loop, previous, duration, pose_every)
            previous = seconds
            moved = anchor_seconds + (steps - anchor_steps) * (STEP * REVERSE_SPEED)
            expected, error = _expected_reverse(moved, loop, seconds, duration)
            result.max_error = max(result.max_error, error)
            if frame_number(seconds, frame_seconds) != frame_number(expected, frame_seconds):
                result.mismatches += 1
        result.ticks = ticks
        return result
    finally:
        viewer.close()


# ---------------------------------------------------------------- 3. load / unload

@dataclass
class CycleResult:
    via: str = ""
    cycles: int = 0
    samples: list = field(default_factory=list)     # dicts of figures, the first after warm-up
    imported: int = 0                               # import files handed to this process
    leftover: list = field(default_factory=list)    # of those, still on disk at the end
    after_close: dict = field(default_factory=dict)
    failures: list = field(default_factory=list)

    def spread(self, key: str) -> int:
        values = [s[key] for s in self.samples]
        return max(values) - min(values) if values else 0


def measure(renderer_window=None) -> dict:
    import esper
    if renderer_window is not None:
        renderer_window.switch_to()
        gl_finish()
    gc.collect()
    figures = {"rss kB": rss_kb(), "traced B": traced_bytes(), "fds": open_fds(),
               "import maps": import_mappings(), "esper worlds": len(esper.list_worlds()),
               "threads": threading.active_count()}
    if renderer_window is not None:
        figures.update(gl_objects())
    return figures


def cycle_world(path: str) -> None:
    """Load through the worker, spawn in a new World, one step, despawn, close."""
    from game.app.viewer import STEP
    from game.app.world import World
    from game.io.load import load_model
    model = load_model(path)
    world = World(reference=False)          # the compiled kernels: what the viewer runs once ready
    try:
        character = world.spawn(model)
        world.step(STEP)
        group = world.store.group_for(model)
        if not bool(math.isfinite(group.world.sum())):
            raise AssertionError("NaN in the world matrices after one step")
        world.despawn(character)
        if group.count != 0:
            raise AssertionError("despawn left a row in the group")
    finally:
        world.close()


def load_cycles(path: str, cycles: int, via: str = "world", every: int | None = None,
                window=None, progress=None) -> CycleResult:
    """``cycles`` load/unload cycles ``via`` "world" or "viewer" (see the module doc),
    measured every ``every`` cycles after the first ``every`` (the warm-up)."""
    from game.app.viewer import Viewer
    every = every or max(1, cycles // 10)
    result = CycleResult(via=via, cycles=cycles)
    viewer = renderer = None
    with recording_import_files() as files:
        try:
            if via == "viewer":
                viewer = Viewer(path)
                viewer._future.result(timeout=120)
                viewer.tick(0.0)
                if window is not None:
                    from systems.render.render import RenderSystem
                    window.switch_to()
                    renderer = RenderSystem(viewer.world.store)
                    viewer.overlays.names = viewer.overlays.axes = True
            for cycle in range(1, cycles + 1):
                if via == "world":
                    cycle_world(path)
                else:
                    viewer.open(path)
                    viewer._future.result(timeout=120)     # the loading thread (no sleep)
                    viewer.tick(TICK)                      # installs the new model, 2 steps
                    if viewer.error or viewer.playback() is None:
                        result.failures.append((cycle, viewer.error))
                    if renderer is not None:
                        window.switch_to()
                        renderer.draw(*SIZE, viewer.hud_text(), viewer.status, viewer.ui)
                        gl_finish()     # see gl_finish: llvmpipe queues frames otherwise
                if cycle % every == 0:
                    figures = measure(window if renderer is not None else None)
                    figures["cycle"] = cycle
                    result.samples.append(figures)
                    if progress is not None:
                        progress(figures)
        finally:
            if viewer is not None:
                viewer.close()
            del viewer, renderer
        result.after_close = measure()
        result.imported = files.count
        result.leftover = [n for n in files.leftover if os.path.exists(n)]
    return result


# ---------------------------------------------------------------- report

def _mb(kb: float) -> str:
    return f"{kb / 1024:8.1f}"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--minutes", type=float, default=60.0, help="simulated minutes of playback")
    parser.add_argument("--loads", type=int, default=1000, help="load/unload cycles (each way)")
    parser.add_argument("--model", default=DEFAULT_MODEL)
    parser.add_argument("--render", action="store_true", help="also draw each viewer reload offscreen")
    parser.add_argument("--reverse-minutes", type=float, default=None,
                        help="simulated minutes of the reverse/clamp soak (default minutes / 6)")
    parser.add_argument("--pose-every", type=int, default=60, help="ticks between pose/HUD checks")
    args = parser.parse_args(argv)
    reverse_minutes = args.minutes / 6 if args.reverse_minutes is None else args.reverse_minutes
    print("command:", shlex.join([sys.executable, *(sys.argv if argv is None else [__file__, *argv])]))
    print(f"model: {args.model}")
    started = time.perf_counter()
    tracing = not tracemalloc.is_tracing()
    if tracing:
        tracemalloc.start()
    failures: list[str] = []
    try:
        _run(args, reverse_minutes, failures)
    finally:
        if tracing:
            tracemalloc.stop()
    print(f"total wall time {time.perf_counter() - started:.1f} s")
    thresholds = (f"thresholds: 0 out-of-range, 0 NaN poses, 0 frame-index mismatches, drift < "
                  f"{MAX_DRIFT_SECONDS:g} s, RSS growth < {RSS_GROWTH_MB:g} MB after warm-up, "
                  f"tracemalloc growth < {TRACED_GROWTH_PLAYBACK_MB:g} MB (playback) / "
                  f"{TRACED_GROWTH_LOADS_MB:g} MB (loads), fds / import maps / esper worlds / threads"
                  f"{' / GL objects' if args.render else ''} flat after warm-up, 0 leftover import files")
    if failures:
        print("FAIL: " + "; ".join(failures))
        print(thresholds)
        return 1
    print("PASS  " + thresholds)
    return 0


def _run(args, reverse_minutes: float, failures: list[str]) -> None:
    if args.minutes > 0:
        _playback(args, failures)
    if reverse_minutes > 0:
        _reverse(args, reverse_minutes, failures)
    if args.loads > 0:
        _loads(args, failures)


def _playback(args, failures: list[str]) -> None:
    from game.app.viewer import STEP
    print(f"\n== playback soak: {args.minutes:g} simulated minutes at speed 1.0, tick({TICK!r}) "
          f"x {int(round(args.minutes * TICKS_PER_MINUTE))}")
    every_row = max(1, int(args.minutes) // 12)
    print(f"{'minute':>7} {'RSS MB':>8} {'traced KB':>10} {'max |err| s':>12} {'mismatches':>10}")

    def row(sample):
        minute, rss, traced, error, mismatches = sample
        if minute <= 1 or int(minute) % every_row == 0 or minute == args.minutes:
            print(f"{minute:7.2f} {_mb(rss)} {traced / 1024:10.1f} {error:12.3g} {mismatches:10d}", flush=True)

    t0 = time.perf_counter()
    play = playback_soak(args.model, args.minutes, args.pose_every, progress=row)
    wall = time.perf_counter() - t0
    print(f"ticks {play.ticks}, fixed steps {play.steps} (STEP = {STEP!r}), simulated "
          f"{play.steps * STEP:.1f} s in {wall:.1f} s wall ({play.steps * STEP / max(wall, 1e-9):.0f}x real time)")
    print(f"clip duration {play.duration!r} s, frame {play.frame_seconds!r} s, wraps {play.wraps}")
    print(f"out of range {play.out_of_range}, frame-index mismatches {play.mismatches}"
          f"{f' (first: tick, seconds, expected = {play.first_mismatch})' if play.first_mismatch else ''}, "
          f"max |seconds - expected| {play.max_error:.3g} s")
    print(f"pose checks {play.pose_checks} (NaN {play.nan_poses}), HUD frame checks {play.hud_checks} "
          f"(wrong {play.hud_mismatches})")
    first, last = play.samples[0], play.samples[-1]
    rss_growth = (last[1] - first[1]) / 1024
    traced_growth = (last[2] - first[2]) / 2 ** 20
    print(f"growth minute {first[0]:g} -> {last[0]:g}: RSS {rss_growth:+.2f} MB, tracemalloc {traced_growth:+.3f} MB")
    if play.out_of_range:
        failures.append(f"playback: {play.out_of_range} out of range")
    if play.mismatches or play.hud_mismatches:
        failures.append(f"playback: {play.mismatches} frame mismatches, {play.hud_mismatches} HUD")
    if play.max_error >= MAX_DRIFT_SECONDS:
        failures.append(f"playback: drift {play.max_error:.3g} s")
    if play.nan_poses:
        failures.append(f"playback: {play.nan_poses} NaN poses")
    if len(play.samples) > 1 and rss_growth >= RSS_GROWTH_MB:
        failures.append(f"playback: RSS grew {rss_growth:.1f} MB")
    if len(play.samples) > 1 and traced_growth >= TRACED_GROWTH_PLAYBACK_MB:
        failures.append(f"playback: tracemalloc grew {traced_growth:.2f} MB")



def _reverse(args, reverse_minutes: float, failures: list[str]) -> None:
    print(f"\n== reverse/clamp soak: {reverse_minutes:g} simulated minutes, speed {REVERSE_SPEED} "
          f"(9 x DOWN), keys every {', '.join(f'{k} {p}' for k, p in SCHEDULE)} ticks")
    t0 = time.perf_counter()
    rev = reverse_soak(args.model, reverse_minutes, args.pose_every)
    print(f"ticks {rev.ticks} in {time.perf_counter() - t0:.1f} s wall; speed after the keys "
          f"{rev.speed:+.2f}; presses {rev.presses}")
    print(f"loop ticks {rev.loop_ticks} (wraps end<-0: {rev.wraps}), clamp ticks {rev.clamp_ticks} "
          f"(held at 0: {rev.held_at_zero})")
    print(f"out of range {rev.out_of_range}"
          f"{f' (first: tick, seconds, loop = {rev.first_out_of_range})' if rev.first_out_of_range else ''}, "
          f"speed/playing changed {rev.bad_state}, NaN poses {rev.nan_poses}/{rev.pose_checks}")
    print(f"between presses (informational): frame-index mismatches {rev.mismatches}, "
          f"max |seconds - expected| {rev.max_error:.3g} s")
    if rev.speed != REVERSE_SPEED or rev.out_of_range or rev.bad_state or rev.nan_poses:
        failures.append(f"reverse: speed {rev.speed}, {rev.out_of_range} out of range, "
                        f"{rev.bad_state} bad state, {rev.nan_poses} NaN poses")


def _loads(args, failures: list[str]) -> None:
    window = None
    if args.render:
        from game.app import screenshot
        window = screenshot.offscreen_window(*SIZE)
    try:
        for via in ("world", "viewer"):
            what = ("load_model (import worker) -> World.spawn -> step -> despawn -> World.close"
                    if via == "world" else
                    "Viewer.open (loading thread + import worker) -> install -> tick"
                    + (" -> RenderSystem.draw (offscreen)" if window is not None else ""))
            print(f"\n== {args.loads} load/unload cycles: {what}")
            keys = ["cycle", "rss kB", "traced B", "fds", "import maps", "esper worlds", "threads"]
            if window is not None and via == "viewer":
                keys += ["buffers", "vertex arrays", "textures", "programs"]
            print("  ".join(f"{k:>9}" for k in keys))

            def line(figures, keys=keys):
                print("  ".join(f"{figures[k]:>9}" for k in keys), flush=True)

            t0 = time.perf_counter()
            cyc = load_cycles(args.model, args.loads, via, window=window if via == "viewer" else None,
                              progress=line)
            wall = time.perf_counter() - t0
            first, last = cyc.samples[0], cyc.samples[-1]
            rss_growth = (last["rss kB"] - first["rss kB"]) / 1024
            traced_growth = (last["traced B"] - first["traced B"]) / 2 ** 20
            print(f"{cyc.cycles} cycles in {wall:.1f} s ({1e3 * wall / cyc.cycles:.1f} ms each); growth "
                  f"cycle {first['cycle']} -> {last['cycle']}: RSS {rss_growth:+.2f} MB, tracemalloc "
                  f"{traced_growth:+.3f} MB")
            flat = keys[3:]
            print("spread after warm-up: " + ", ".join(f"{k} {cyc.spread(k)}" for k in flat))
            print(f"after close: fds {cyc.after_close['fds']}, import maps {cyc.after_close['import maps']}, "
                  f"esper worlds {cyc.after_close['esper worlds']}, threads {cyc.after_close['threads']}")
            everyone = shm_import_files()
            print(f"import files handed to this process {cyc.imported}, still on disk {len(cyc.leftover)}; "
                  f"viewer-import-* in the shared dir now (any process) {len(everyone)}")
            if cyc.failures:
                failures.append(f"{via}: {len(cyc.failures)} failed loads, first {cyc.failures[0]}")
            if rss_growth >= RSS_GROWTH_MB:
                failures.append(f"{via}: RSS grew {rss_growth:.1f} MB")
            if traced_growth >= TRACED_GROWTH_LOADS_MB:
                failures.append(f"{via}: tracemalloc grew {traced_growth:.2f} MB")
            grown = [k for k in flat if cyc.spread(k)]
            if grown:
                failures.append(f"{via}: not flat: {', '.join(grown)}")
            if cyc.after_close["import maps"]:
                failures.append(f"{via}: {cyc.after_close['import maps']} import maps after close")
            if cyc.leftover:
                failures.append(f"{via}: {len(cyc.leftover)} import files left in the shared dir")
    finally:
        if window is not None:
            window.close()


if __name__ == "__main__":
    sys.exit(main())
