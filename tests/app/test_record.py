"""``--record`` (game/app/record.py): the frame times, the output checks, and
real recordings offscreen (pyglet headless through EGL + Mesa, in this
process, as the render tests do) to PNG frames, MP4 and GIF read back with
imageio.  If no OpenGL context can be made the recording tests fail with the
reason (they are not skipped): ./test.sh installs Mesa's EGL and software
driver.  Nothing here sleeps or reads the clock."""
import io
import math
import os
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from game.app import record
from game.core.errors import ModelError, OutputError

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BOXING = os.path.join(ROOT, "assets", "models", "Boxing_Toes.bvh")
SMALL = (160, 90)


def read(path):
    import imageio.v3 as iio
    return iio.imread(path)


def pngs(folder, count, stem="frame"):
    return [os.path.join(folder, f"{stem}_{k:04d}.png") for k in range(count)]


# --- frame times ------------------------------------------------------------------------------

@pytest.mark.parametrize("start, end, fps, count", [
    (0, 22.9249, 30, 688),          # 687.747 frames of range
    (0.1, 0.3, 10, 3),              # (0.3 - 0.1) * 10 = 1.9999999999999996
    (0, 0.7, 10, 8),                # 0.7 * 10 = 7.000000000000001
    (0, 1, 3, 4),
    (0, 1 - 1e-3, 30, 30),          # 29.97 frames: short of the 31st by far more than the slack
    (2.5, 2.5, 30, 1),              # from == to: one frame
    (0, 30.68, 29.97, 920),
    (0, 10, 240, 2401),
])
def test_frame_count_is_floor_of_range_times_fps_plus_one(start, end, fps, count):
    times = record.frame_times(start, end, fps)
    assert len(times) == record.frame_count(start, end, fps) == count
    assert times[0] == start and times[-1] <= end
    expected = start + np.arange(count) / fps
    assert np.array_equal(times[:-1], expected[:-1])
    assert times[-1] == min(expected[-1], end)


def test_the_last_time_never_passes_the_end():
    times = record.frame_times(0.1, 0.3, 10)
    assert times.tolist() == [0.1, 0.2, 0.3]          # 0.1 + 2 / 10 = 0.30000000000000004, capped


def test_defaults_and_clamping_to_the_clip():
    assert record.frame_times(None, None, 10, duration=2.0).tolist() == [k / 10 for k in range(21)]
    assert len(record.frame_times(-5, 100, 10, duration=2.0)) == 21           # clamped to [0, 2]
    assert record.frame_times(5, 6, 10, duration=2.0).tolist() == [2.0]       # past the end: the last frame
    assert record.frame_times(0, None, 30, duration=0.0).tolist() == [0.0]    # a still pose


@given(start=st.floats(0, 100), length=st.floats(0, 100), fps=st.floats(0.5, 240))
@settings(max_examples=300, deadline=None)
def test_frames_fill_the_range_and_no_more(start, length, fps):
    end = start + length
    times = record.frame_times(start, end, fps)
    assert len(times) == math.floor((end - start) * fps + record.EPSILON_FRAMES) + 1
    assert times[0] == start and np.all(times <= end) and np.all(np.diff(times) > 0)
    assert start + len(times) / fps > end - record.EPSILON_FRAMES / fps * 2   # one more would not fit


@pytest.mark.parametrize("fps, start, end, words", [
    (0, 0, 1, "--fps"), (-1, 0, 1, "--fps"), (241, 0, 1, "--fps"), (float("nan"), 0, 1, "--fps"),
    ("x", 0, 1, "--fps"), (30, 2, 1, "--from 2 is after --to 1"), (30, float("inf"), 1, "--from"),
    (30, 0, float("nan"), "--to"),
])
def test_bad_options_are_value_errors_naming_the_option(fps, start, end, words):
    with pytest.raises(ValueError, match=words.replace("-", r"\-")):
        record.frame_times(start, end, fps)


def test_a_bad_range_fails_before_any_window(tmp_path):
    with pytest.raises(ValueError, match="after"):
        record.record(BOXING, str(tmp_path / "f_%04d.png"), start=3, end=1)
    assert not os.listdir(tmp_path)


def test_crowd_times_wrap_like_the_playback_clock():
    assert record._wrap(1.5, 2.0, True) == 1.5
    assert record._wrap(2.0, 2.0, True) == 2.0            # the end itself stays (the last frame)
    assert record._wrap(2.5, 2.0, True) == 0.5
    assert record._wrap(-0.5, 2.0, True) == 1.5
    assert record._wrap(2.5, 2.0, False) == 2.0
    assert record._wrap(1.0, 0.0, True) == 0.0


# --- output checks (no GL) --------------------------------------------------------------------

@pytest.mark.parametrize("name", ["clip.avi", "clip", "clip.webm"])
def test_an_unknown_extension_lists_the_accepted_ones(tmp_path, name):
    out = str(tmp_path / name)
    with pytest.raises(OutputError) as caught:
        record.record(BOXING, out)
    message = str(caught.value)
    assert message.startswith(out + ": ") and "\n" not in message
    assert all(word in message for word in (".mp4", ".gif", ".png", "%04d"))


@pytest.mark.parametrize("name, words", [
    ("frame.png", "one frame-number pattern"), ("f_%d_%d.png", "one frame-number pattern"),
    ("f_%s.png", "one frame-number pattern"), ("run_%02d/f.png", "not in the folder"),
])
def test_a_png_sequence_needs_one_frame_number_pattern(tmp_path, name, words):
    with pytest.raises(OutputError, match=words):
        record.check_output(str(tmp_path / name), SMALL, 30)


def test_patterns_that_are_accepted(tmp_path):
    for name in ("f_%d.png", "f_%04d.png", "100%%_%3d.PNG"):
        assert record.check_output(str(tmp_path / name), SMALL, 30) == ".png"


def test_a_missing_folder_or_a_file_as_folder(tmp_path):
    with pytest.raises(OutputError, match="does not exist"):
        record.check_output(str(tmp_path / "nowhere" / "clip.mp4"), SMALL, 30)
    (tmp_path / "file").write_text("")
    with pytest.raises(OutputError, match="is not a folder"):
        record.check_output(str(tmp_path / "file" / "clip.mp4"), SMALL, 30)


def test_an_unwritable_folder(tmp_path):
    if os.geteuid() == 0:           # root writes through permissions: a filesystem that takes no files
        folder = "/sys"
    else:
        folder = str(tmp_path / "locked")
        os.mkdir(folder, 0o555)
    out = os.path.join(folder, "clip.mp4")
    with pytest.raises(OutputError) as caught:
        record.record(BOXING, out)
    assert str(caught.value).startswith(f"{out}: cannot write into the folder")
    assert "\n" not in str(caught.value)


def test_mp4_needs_an_even_size_and_gif_a_sane_rate(tmp_path):
    with pytest.raises(OutputError, match="even width and height, not 161x90"):
        record.record(BOXING, str(tmp_path / "clip.mp4"), size=(161, 90))
    with pytest.raises(OutputError, match="--fps 50 or less"):
        record.record(BOXING, str(tmp_path / "clip.gif"), fps=60)
    assert not os.listdir(tmp_path)


def test_no_encoder_package_is_one_clear_error(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)       # import fails
    out = str(tmp_path / "clip.mp4")
    with pytest.raises(OutputError) as caught:
        record.record(BOXING, out)
    message = str(caught.value)
    assert message.startswith(out + ": no encoder for MP4") and "imageio-ffmpeg" in message
    assert "\n" not in message


def test_the_encoder_comes_with_its_package():
    import imageio_ffmpeg
    exe = record.ffmpeg_exe("x.mp4")
    assert os.path.dirname(os.path.abspath(imageio_ffmpeg.__file__)) in os.path.abspath(exe)


def test_output_next_to_the_model(tmp_path):
    model = tmp_path / "walk.bvh"
    model.write_text("")
    first = record.output_next_to(str(model), "Take 001")
    assert first == str(tmp_path / "walk_Take_001.mp4")
    open(first, "w").close()
    assert record.output_next_to(str(model), "Take 001") == str(tmp_path / "walk_Take_001_2.mp4")
    assert record.output_next_to(str(model), None, ".gif") == str(tmp_path / "walk.gif")


def test_window_command():
    command = record.window_command("/m/walk.bvh", "/m/walk.mp4", 2, (1280, 720), crowd=3,
                                    select="Hips")
    assert command[0] == sys.executable and command[1].endswith("main.py")
    assert command[2:] == ["/m/walk.bvh", "--record", "/m/walk.mp4", "--clip", "2", "--fps", "30",
                           "--size", "1280x720", "--crowd", "3", "--select", "Hips"]


def test_png_encoder_round_trips_and_is_plain():
    rgb = np.random.default_rng(5).integers(0, 256, (7, 11, 3), dtype=np.uint8)
    data = record.encode_png(rgb)
    assert data == record.encode_png(rgb)
    assert np.array_equal(read(io.BytesIO(data)), rgb)
    assert [data[k:k + 4] for k in (12, 37)] == [b"IHDR", b"IDAT"]      # nothing in between


def test_progress_line():
    stream = io.StringIO()
    bar = record.Progress(stream, 3, "recording x.mp4")
    for k in (1, 2, 3):
        bar.update(k)
    bar.finish()
    text = stream.getvalue()
    assert text.count("\r") == 3 and text.endswith("\n") and text.count("\n") == 1
    assert "3/3 frames" in text.split("\r")[-1] and "fps" in text
    silent = record.Progress(None, 3, "x")
    silent.update(1)
    silent.finish()                                   # nothing to write to: no error


def test_terminal_progress_only_on_a_terminal():
    assert record.terminal_progress(io.StringIO()) is None

    class Tty(io.StringIO):
        def isatty(self):
            return True
    tty = Tty()
    assert record.terminal_progress(tty) is tty


# --- recordings (offscreen GL) ----------------------------------------------------------------

@pytest.fixture(scope="module")
def five_frames(tmp_path_factory):
    """Boxing_Toes.bvh 1.0 .. 1.4 s at 10 FPS, 160x90, PNG frames, twice (two folders)."""
    runs = []
    for run in range(2):
        folder = tmp_path_factory.mktemp(f"run{run}")
        stream = io.StringIO()
        count = record.record(BOXING, str(folder / "frame_%04d.png"), fps=10, start=1.0, end=1.4,
                              size=SMALL, progress=stream)
        runs.append((str(folder), count, stream.getvalue()))
    return runs


def test_png_frames_count_size_and_progress(five_frames):
    folder, count, progress = five_frames[0]
    assert count == 5
    assert sorted(os.listdir(folder)) == [os.path.basename(p) for p in pngs(folder, 5)]
    for path in pngs(folder, 5):
        assert read(path).shape == (SMALL[1], SMALL[0], 3)
    assert progress.count("\r") == 5 and progress.endswith("\n") and "5/5 frames" in progress


def test_png_frames_are_the_same_bytes_on_every_run(five_frames):
    (first, _, _), (second, _, _) = five_frames
    for a, b in zip(pngs(first, 5), pngs(second, 5)):
        with open(a, "rb") as fa, open(b, "rb") as fb:
            assert fa.read() == fb.read(), os.path.basename(a)


def test_each_frame_differs_from_the_next(five_frames):
    frames = [read(p) for p in pngs(five_frames[0][0], 5)]
    assert all(not np.array_equal(a, b) for a, b in zip(frames, frames[1:]))


def test_the_skeleton_moves_between_frames(tmp_path):
    """At 480x270 the boxer stands in the middle, clear of the HUD and the
    timeline: that part of the picture changes from frame to frame."""
    count = record.record(BOXING, str(tmp_path / "frame_%04d.png"), fps=10, start=0.0, end=0.2,
                          size=(480, 270))
    middle = [read(p)[60:150, 205:275] for p in pngs(str(tmp_path), count)]
    assert count == 3
    assert all(np.any(a != b) for a, b in zip(middle, middle[1:]))


def test_a_frame_equals_a_screenshot_of_its_time(tmp_path):
    """``shown_playing=False``: the HUD says "paused" as a screenshot's does,
    and the frame is the screenshot pixel for pixel (the screenshot's PNG is
    RGBA, with the framebuffer's alpha; the recording's is RGB)."""
    from game.app import screenshot
    size = (480, 270)
    record.record(BOXING, str(tmp_path / "frame_%04d.png"), fps=10, start=0.0, end=0.3, size=size,
                  shown_playing=False)
    screenshot.screenshot(BOXING, str(tmp_path / "shot.png"), 0.3, size)
    assert np.array_equal(read(tmp_path / "frame_0003.png"), read(tmp_path / "shot.png")[..., :3])


def test_the_hud_says_playing_and_that_is_the_only_difference(tmp_path):
    size = (960, 540)                 # wide enough for the whole playback line
    for name, playing in (("playing_%d.png", True), ("paused_%d.png", False)):
        assert record.record(BOXING, str(tmp_path / name), fps=30, start=2.0, end=2.0, size=size,
                             shown_playing=playing) == 1
    playing, paused = read(tmp_path / "playing_0.png"), read(tmp_path / "paused_0.png")
    rows, columns = np.nonzero(np.any(playing != paused, axis=-1))
    assert len(rows) and rows.max() < 100 and columns.min() > 600    # the end of the HUD's 2nd line


def test_a_crowd_keeps_each_phase_and_speed(tmp_path):
    """The first character is at the frame's time; the others where they
    would be after playing that long from the start (phase + speed * t)."""
    import esper

    from components.character.playback import Playback
    from game.app.screenshot import offscreen_window
    window = offscreen_window(*SMALL)
    from game.app.viewer import Viewer
    from systems.render.render import RenderSystem
    viewer = Viewer(BOXING, synchronous=True, crowd=4)
    try:
        start = {e: (p.seconds, p.speed) for e, p in esper.get_component(Playback)}
        frames = record.Frames(viewer, RenderSystem(viewer.world.store, window), window)
        duration = frames.duration
        for t in (0.0, 1.25, duration - 0.01, duration):
            frames.render(t)
            viewer.world.activate()
            assert viewer.playback().seconds == t
            for entity in viewer.crowd:
                playback = esper.component_for_entity(entity, Playback)
                phase, speed = start[entity]
                assert playback.seconds == record._wrap(phase + speed * t, duration, True)
                assert not playback.playing
        assert len({round(esper.component_for_entity(e, Playback).seconds, 6) for e in viewer.crowd}) == 3
    finally:
        viewer.close()
        window.close()


def test_an_unknown_joint_is_a_model_error_and_writes_nothing(tmp_path):
    with pytest.raises(ModelError, match="NoSuchJoint"):
        record.record(BOXING, str(tmp_path / "f_%04d.png"), end=0.1, size=SMALL, select="NoSuchJoint")
    assert not os.listdir(tmp_path)


def test_mp4_reads_back_with_the_frames(five_frames, tmp_path):
    import imageio.v3 as iio
    out = str(tmp_path / "clip.mp4")
    assert record.record(BOXING, out, fps=10, start=1.0, end=1.4, size=SMALL) == 5
    frames = np.stack(list(iio.imiter(out, plugin="FFMPEG")))
    assert frames.shape == (5, SMALL[1], SMALL[0], 3)
    meta = iio.immeta(out, plugin="FFMPEG")
    assert meta["codec"] == "h264" and meta["pix_fmt"].startswith("yuv420p") and meta["fps"] == 10
    pictures = np.stack([read(p) for p in pngs(five_frames[0][0], 5)]).astype(int)
    assert np.abs(frames.astype(int) - pictures).mean() < 6          # lossy, but these pictures


def test_gif_reads_back_with_the_frames_and_loops(five_frames, tmp_path):
    import imageio.v3 as iio
    out = str(tmp_path / "clip.gif")
    assert record.record(BOXING, out, fps=10, start=1.0, end=1.4, size=SMALL) == 5
    frames = iio.imread(out, index=None)
    assert frames.shape == (5, SMALL[1], SMALL[0], 3)
    meta = iio.immeta(out)
    assert meta["loop"] == 0 and meta["duration"] == 100                 # ms: 10 FPS
    pictures = np.stack([read(p) for p in pngs(five_frames[0][0], 5)]).astype(int)
    assert np.abs(frames.astype(int) - pictures).mean() < 6
    assert [name for name in os.listdir(tmp_path)] == ["clip.gif"]       # no palette left behind


def test_a_missing_encoder_binary_is_one_line(tmp_path, monkeypatch):
    monkeypatch.setenv("IMAGEIO_FFMPEG_EXE", str(tmp_path / "no-such-ffmpeg"))
    out = str(tmp_path / "clip.mp4")
    with pytest.raises(OutputError) as caught:
        record.record(BOXING, out, end=0.1, size=SMALL)
    message = str(caught.value)
    assert message.startswith(out + ": cannot start the encoder") and "No such file" in message
    assert "\n" not in message and not os.path.exists(out)


def test_a_failing_encoder_is_one_line_and_leaves_no_file(tmp_path, monkeypatch):
    fake = tmp_path / "ffmpeg"
    fake.write_text("#!/bin/sh\necho 'something first' >&2\n"
                    "echo \"Unknown encoder 'libx264'\" >&2\nexit 1\n")
    fake.chmod(0o755)
    monkeypatch.setenv("IMAGEIO_FFMPEG_EXE", str(fake))
    out = str(tmp_path / "clip.mp4")
    with pytest.raises(OutputError) as caught:
        record.record(BOXING, out, end=2.0, size=SMALL)
    message = str(caught.value)
    assert message.startswith(out + ": the encoder ") and "Unknown encoder 'libx264'" in message
    assert "\n" not in message and not os.path.exists(out)


def test_recording_a_running_viewer_puts_its_state_back(tmp_path):
    """The window's way (record_viewer on its own viewer, renderer and
    window): the crowd goes on from where it is now, and afterwards every
    character's time and playing state and the frame rate are as before."""
    import esper

    from components.character.playback import Playback
    from game.app.screenshot import offscreen_window
    window = offscreen_window(*SMALL)
    from game.app.viewer import Viewer
    from systems.render.render import RenderSystem
    viewer = Viewer(BOXING, synchronous=True, crowd=3)
    try:
        renderer = RenderSystem(viewer.world.store, window)
        viewer.tick(0.5)                                  # playing for a while, as in the window
        before = {e: (p.seconds, p.playing) for e, p in esper.get_component(Playback)}
        fps = viewer.fps
        now = viewer.playback().seconds
        frames = record.Frames(viewer, renderer, window)
        frames.render(now + 1.0)
        for entity in viewer.crowd:
            playback = esper.component_for_entity(entity, Playback)
            assert playback.seconds == record._wrap(before[entity][0] + playback.speed * 1.0,
                                                    playback.duration, True)
        frames.restore()
        assert record.record_viewer(viewer, renderer, window, str(tmp_path / "f_%d.png"), fps=10,
                                    start=now, end=now + 0.3) == 4
        assert sorted(os.listdir(tmp_path)) == [f"f_{k}.png" for k in range(4)]
        viewer.world.activate()
        assert {e: (p.seconds, p.playing) for e, p in esper.get_component(Playback)} == before
        assert viewer.fps == fps and all(playing for _, playing in before.values())
    finally:
        viewer.close()
        window.close()


def test_the_record_benchmark_runs(capsys):
    """``python -m game.bench record`` on a tiny size and range (no timing asserted)."""
    from game.bench import __main__ as bench
    assert bench.main(["record", "--size", "160x90", "--to", "0.2", "--formats", "png", "mp4", "gif",
                       "--stage-frames", "3"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("command: python -m game.bench record --size 160x90")
    assert "Boxing_Toes.bvh" in out and "x real time" in out
    assert all(f"   {kind} |      7 |" in out for kind in ("png", "mp4", "gif"))


@pytest.mark.parametrize("name", ["clip.mp4", "clip.gif"])
def test_an_interrupted_recording_leaves_no_video(tmp_path, monkeypatch, name):
    render, started = record.Frames.render, []

    def interrupted(self, seconds):
        if len(started) == 20:                        # past the GIF's palette frames
            raise KeyboardInterrupt
        started.append(seconds)
        return render(self, seconds)
    monkeypatch.setattr(record.Frames, "render", interrupted)
    encoders = []
    popen = record.subprocess.Popen

    def watched(command, *args, **kwargs):
        process = popen(command, *args, **kwargs)
        if command[0] == record.ffmpeg_exe(name):
            encoders.append(process)
        return process
    monkeypatch.setattr(record.subprocess, "Popen", watched)
    with pytest.raises(KeyboardInterrupt):
        record.record(BOXING, str(tmp_path / name), fps=30, start=0, end=2, size=SMALL)
    assert os.listdir(tmp_path) == []
    assert len(encoders) == (1 if name.endswith(".mp4") else 2)        # the GIF's palette, then the GIF
    assert all(p.poll() is not None for p in encoders)                # no encoder left running


def test_a_comparison_is_recorded_too(tmp_path):
    """``--record`` with ``--compare``: B (beside, tinted) in every frame, the
    frame count as without it, and A and B move together."""
    from builders import edited_bvh

    cmu = os.path.join(ROOT, "assets", "models", "01_01.bvh")

    def shift(columns, frames):
        frames[:, columns["Hips"]["Xposition"]] += 15.0
    other = edited_bvh(cmu, tmp_path / "shifted.bvh", shift)
    count = record.record(cmu, str(tmp_path / "frame_%04d.png"), fps=10, start=2.0, end=2.2,
                          size=(480, 270), compare=other, beside=True)
    assert count == 3
    frames = [read(p) for p in pngs(str(tmp_path), count)]
    for image in frames:
        r, g, b = (image[..., k].astype(int) for k in range(3))
        assert ((b > g + 25) & (r > g + 5)).sum() > 50              # B's tint
    assert all(np.any(a != b) for a, b in zip(frames, frames[1:]))
