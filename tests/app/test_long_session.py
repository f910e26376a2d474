"""Long sessions, bounded: minutes of playback fast-forwarded through the real
systems with literal frame times, and tens of load/unload cycles through the
import worker.  The full versions (an hour, a thousand loads) are
``python scripts/long_session.py``; these tests call the same clock-free
functions with small sizes.  Nothing here reads the clock or sleeps.
"""
import gc
import importlib.util
import math
import os
import sys
import tracemalloc

import pytest

from game.anim.frame_grid import frame_number
from game.app.viewer import STEP, Viewer

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
MODELS = os.path.join(ROOT, "assets", "models")
BOXING = os.path.join(MODELS, "Boxing_Toes.bvh")       # 30.68 s at 100 frames/s
WALK = os.path.join(MODELS, "01_01.bvh")               # 22.92 s at 120 frames/s
FBX = os.path.join(MODELS, "animation_with_skeleton.fbx")   # 0.8333 s = 100 steps, 24 frames/s


def _script():
    spec = importlib.util.spec_from_file_location("long_session", os.path.join(ROOT, "scripts", "long_session.py"))
    module = importlib.util.module_from_spec(spec)
    sys.modules["long_session"] = module            # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


long_session = _script()


@pytest.fixture
def tracing():
    """tracemalloc on for the test (off again afterwards if it was off)."""
    started = not tracemalloc.is_tracing()
    if started:
        tracemalloc.start()
    yield
    if started:
        tracemalloc.stop()


# ---------------------------------------------------------------- playback

@pytest.mark.parametrize("path", [BOXING, WALK, FBX], ids=["boxing", "walk", "fbx-duration-on-step-grid"])
def test_two_minutes_of_playback_show_the_frame_of_the_elapsed_time(path):
    """7,200 ticks of 1/60 s: after every tick the clip time is in [0, duration)
    and its frame index is the one of fmod(steps * STEP, duration) computed
    from the step count (no drift from summing dt).  The FBX clip lasts
    exactly 100 steps, so every wrap lands on the loop point itself."""
    result = long_session.playback_soak(path, minutes=2, pose_every=10)
    assert (result.ticks, result.steps) == (7200, 14400)
    assert result.wraps >= 3
    assert result.out_of_range == 0
    assert result.mismatches == 0, f"first (tick, seconds, expected): {result.first_mismatch}"
    assert result.max_error < 1e-9
    assert result.pose_checks == 720 and result.nan_poses == 0
    assert result.hud_mismatches == 0


def test_frame_index_is_checked_against_a_direct_computation():
    """The same check written out plainly, every tick, for one simulated minute."""
    viewer = Viewer(BOXING, synchronous=True)
    try:
        playback = viewer.playback()
        duration, frame = playback.duration, float(viewer.library.frame_seconds[playback.clip])
        steps = 0
        for tick in range(1, 3601):
            ran = viewer.tick(1 / 60)
            assert ran == 2
            steps += ran
            seconds = playback.seconds
            expected = math.fmod(steps * STEP, duration)
            assert 0.0 <= seconds < duration
            assert frame_number(seconds, frame) == frame_number(expected, frame), (tick, seconds, expected)
        assert frame_number(playback.seconds, frame) == frame_number(math.fmod(60.0, duration), frame)
    finally:
        viewer.close()


def test_reverse_speed_with_clamp_toggles_stays_in_range():
    """Speed -1.25 set with nine DOWN presses, then L / END / HOME on a schedule
    for a simulated minute: loop keeps [0, duration), clamp [0, duration]."""
    result = long_session.reverse_soak(BOXING, minutes=1, pose_every=10)
    assert result.ticks == 3600 and result.speed == -1.25
    assert result.presses == {"L": 8, "END": 3, "HOME": 1}
    assert result.out_of_range == 0, result.first_out_of_range
    assert result.bad_state == 0
    assert result.loop_ticks > 0 and result.clamp_ticks > 0
    assert result.wraps > 0                  # went backwards through 0 to the end
    assert result.held_at_zero > 0           # clamp holds the start when running backwards
    assert result.nan_poses == 0 and result.pose_checks == 360
    assert result.mismatches == 0


def test_playback_memory_is_flat(tracing):
    result = long_session.playback_soak(BOXING, minutes=2, pose_every=60)
    (_, _, first, _, _), (_, _, last, _, _) = result.samples[0], result.samples[-1]
    assert len(result.samples) == 2
    assert last - first < 64 * 1024          # bytes traced, minute 1 -> 2


# ---------------------------------------------------------------- load / unload

FLAT = ("fds", "import maps", "esper worlds", "threads")


def _check_flat(result, keys=FLAT):
    for key in keys:
        assert result.spread(key) == 0, (key, [s[key] for s in result.samples])
    assert result.leftover == []
    assert result.after_close["import maps"] == 0
    assert result.failures == []


def test_forty_loads_into_worlds_leak_nothing(tracing):
    """load_model through the worker -> World.spawn -> step -> despawn -> close,
    40 times: fds, mapped import files, esper worlds and threads stay the same
    after a warm-up of 5 cycles, nothing is left in /dev/shm, and Python's
    traced memory does not grow."""
    result = long_session.load_cycles(BOXING, 40, via="world", every=5)
    assert [s["cycle"] for s in result.samples] == [5, 10, 15, 20, 25, 30, 35, 40]
    assert result.imported == 40
    _check_flat(result)
    assert all(s["import maps"] == 0 for s in result.samples)   # every model unmapped
    assert result.samples[-1]["traced B"] - result.samples[0]["traced B"] < 512 * 1024


def test_a_model_with_meshes_loads_forty_times_without_leaks(tracing):
    result = long_session.load_cycles(FBX, 40, via="world", every=5)
    assert result.imported == 40
    _check_flat(result)
    assert all(s["import maps"] == 0 for s in result.samples)
    assert result.samples[-1]["traced B"] - result.samples[0]["traced B"] < 512 * 1024


@pytest.fixture(scope="module")
def window():
    from game.app import screenshot
    win = screenshot.offscreen_window(*long_session.SIZE)   # DisplayError with the reason -> test error
    yield win
    win.close()


def test_forty_viewer_reloads_with_drawing_leak_nothing(window, tracing):
    """Viewer.open (loading thread + worker) -> install -> tick -> draw, 40 times
    with one RenderSystem: only the shown model stays mapped, and no GL
    buffer, vertex array, texture or program accumulates."""
    result = long_session.load_cycles(BOXING, 40, via="viewer", every=5, window=window)
    assert result.imported == 41                        # the first load + 40 reloads
    _check_flat(result, FLAT + ("buffers", "vertex arrays", "textures", "programs"))
    assert all(s["import maps"] == 1 for s in result.samples)   # the model on screen
    assert result.samples[0]["buffers"] > 0
    assert result.samples[-1]["traced B"] - result.samples[0]["traced B"] < 512 * 1024
    gc.collect()
    assert long_session.import_mappings() == 0


# ---------------------------------------------------------------- the script

def test_the_script_prints_its_figures_and_passes(capsys):
    status = long_session.main(["--minutes", "0.1", "--reverse-minutes", "0.1", "--loads", "4"])
    out = capsys.readouterr().out
    assert status == 0, out
    assert out.startswith("command: ")
    for figure in ("frame-index mismatches 0", "out of range 0", "growth minute",
                   "4 cycles in", "still on disk 0"):
        assert figure in out
    assert out.rstrip().splitlines()[-1].startswith("PASS  thresholds:")
