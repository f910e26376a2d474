"""``--record OUT.mp4|OUT.gif|OUT_%04d.png``: render a clip offscreen (pyglet
headless, EGL, no display needed) frame by frame on a fixed time step and
write it as an H.264 video, an animated GIF or numbered PNGs.

- **Time**: frame ``k`` shows clip time ``from + k / fps`` exactly
  (:func:`frame_times`), never the wall clock: every character is paused and
  set to its time for the frame, then the systems run once with ``dt = 0``
  (as ``--screenshot`` does).  The first character is at the frame's time;
  the others of a ``--crowd`` (and any other character in the world) where
  they would be had they played along at their own phase and speed
  (wrapped in loop mode, held at the ends in clamp mode): :class:`Frames`.
  :func:`record` makes its own window and viewer; :func:`record_viewer`
  records a viewer that exists (the window's record key) and puts its
  characters' times back afterwards.
- **Picture**: one offscreen window and one :class:`~game.app.viewer.Viewer`
  for the whole recording, drawn by the real RenderSystem with every overlay
  the viewer has on (``--select``'s inspector and trail, ``--inspector``,
  a crowd, ...).  The HUD says "offscreen" where the window shows its frame
  rate and, by default, "playing" where a screenshot says "paused"
  (``shown_playing``); nothing of the wall clock reaches the image.
- **Output** by extension: ``.png`` with one printf frame-number pattern
  (``%d``, ``%04d``; frames numbered from 0) through this module's own PNG
  encoder (RGB, no ancillary chunks, zlib at ``PNG_LEVEL``: the same bytes on
  every run with the same zlib); ``.mp4`` (H.264 by libx264, yuv420p, BT.709,
  even width and height) and ``.gif`` (one palette for the whole GIF, made
  from frames spread over the range, ordered dither, looping) through the
  ffmpeg that the ``imageio-ffmpeg`` package ships (no system ffmpeg
  needed).  Frames are encoded in a background thread while the next one is
  drawn.
- **Errors** are one line each: an :class:`~game.core.errors.OutputError`
  naming the output file (unknown extension, no pattern, a folder that does
  not exist or cannot be written, odd MP4 size, no or a failing encoder), a
  ``ValueError`` naming the option for bad ``fps`` / ``start`` / ``end``
  (:func:`check_range`; the command line makes it a usage error).
"""
from __future__ import annotations

import math
import os
import queue
import re
import subprocess
import sys
import tempfile
import threading
import time
import zlib
from fractions import Fraction

import numpy as np

from game.app.record_paths import output_next_to, window_command  # noqa: F401 (the record key's)
from game.core.errors import OutputError

DEFAULT_FPS = 30.0
MAX_FPS = 240.0
GIF_MAX_FPS = 50.0             # GIF delays are hundredths; players slow down those under 0.02 s
EPSILON_FRAMES = 1e-6          # a range this close below a whole number of frames has that frame
PNG_LEVEL = 6                  # zlib level of the PNG frames (fixed: same bytes every run)
GIF_PALETTE_SAMPLES = 16       # frames the GIF's palette is made from
X264_PRESET = "veryfast"       # libx264 speed/size trade-off (see game/bench/record.py)
X264_CRF = 18                  # libx264 quality: visually lossless for this kind of picture
QUEUE_FRAMES = 4               # frames drawn ahead of the encoder at most
VIDEO_KINDS = {".mp4": "MP4 (H.264)", ".gif": "GIF"}
ACCEPTED = "'.mp4' (H.264), '.gif', or '.png' with a frame-number pattern such as OUT_%04d.png"


# --- time --------------------------------------------------------------------------------------

def check_fps(fps: float) -> float:
    """``fps`` as a float, or ValueError naming ``--fps``: more than 0, at most MAX_FPS."""
    try:
        value = float(fps)
    except (TypeError, ValueError):
        raise ValueError(f"--fps: '{fps}' is not a number") from None
    if not (math.isfinite(value) and 0 < value <= MAX_FPS):
        raise ValueError(f"--fps must be more than 0 and at most {MAX_FPS:g} (got {fps})")
    return value


def check_range(fps: float, start: float | None = 0.0, end: float | None = None) -> None:
    """The checks that need no model, for the command line to run before
    loading: ``fps`` (:func:`check_fps`), ``start`` and ``end`` finite (None:
    the defaults 0 and the clip's duration) and ``start <= end``.
    ValueError naming the option."""
    check_fps(fps)
    for name, value in (("--from", start), ("--to", end)):
        if value is not None and not math.isfinite(float(value)):
            raise ValueError(f"{name} must be a finite number of seconds (got {value})")
    if start is not None and end is not None and float(start) > float(end):
        raise ValueError(f"--from {start:g} is after --to {end:g}")


def frame_count(start: float, end: float, fps: float) -> int:
    """``floor((end - start) * fps) + 1`` frames, floor taken with
    EPSILON_FRAMES of slack: a range that float arithmetic puts a hair under
    a whole number of frames ((0.3 - 0.1) * 10 = 1.9999999999999996) counts
    that last frame (3 frames here, not 2); a range short of it by more than
    a millionth of a frame does not."""
    return int(math.floor((float(end) - float(start)) * float(fps) + EPSILON_FRAMES)) + 1


def frame_times(start: float | None, end: float | None, fps: float,
                duration: float | None = None) -> np.ndarray:
    """The clip times of the frames, float64 seconds: ``start + k / fps`` for
    ``k = 0 .. frame_count - 1`` (the last one capped at ``end``, so float
    error never takes it past the range's end).

    ``start`` None is 0; ``end`` None is ``duration``.  With ``duration``
    (the clip's) both are clamped to [0, duration] first (a range past the
    end gives the last frame once).  ``start == end`` is one frame.
    ValueError (naming the option) for a bad ``fps``, a non-finite time, or
    ``start`` after ``end`` (as given)."""
    start = 0.0 if start is None else float(start)
    if end is None:
        if duration is None:
            raise ValueError("--to is needed when the clip's duration is not known")
        end = float(duration)
    check_range(fps, start, end)
    fps, end = float(fps), float(end)
    if duration is not None:
        duration = max(float(duration), 0.0)
        start, end = min(max(start, 0.0), duration), min(max(end, 0.0), duration)
    times = start + np.arange(frame_count(start, end, fps), dtype=np.float64) / fps
    return np.minimum(times, end, out=times)


# --- output files ------------------------------------------------------------------------------

_PATTERN = re.compile(r"%0?\d*d")


def output_kind(out: str) -> str:
    """".mp4", ".gif" or ".png" for ``out``, or OutputError listing the accepted ones."""
    kind = os.path.splitext(out)[1].lower()
    if kind not in (".mp4", ".gif", ".png"):
        shown = f"'{kind}'" if kind else "no extension"
        raise OutputError(out, f"cannot record to {shown}: use {ACCEPTED}")
    return kind


def check_pattern(out: str) -> None:
    """A PNG sequence's name has one frame-number pattern (``%d``, ``%04d``;
    ``%%`` is a literal percent sign) in the file name; else OutputError."""
    folder, name = os.path.split(out)
    if "%" in folder.replace("%%", ""):
        raise OutputError(out, "the frame-number pattern belongs in the file name, not in the folder")
    rest = name.replace("%%", "")
    if len(_PATTERN.findall(rest)) != 1 or "%" in _PATTERN.sub("", rest, count=1):
        raise OutputError(out, "a PNG sequence needs one frame-number pattern in its name, such as "
                               "OUT_%04d.png (for one picture use --screenshot)")


def check_folder(out: str) -> None:
    """The folder ``out`` goes into exists and takes a new file (tried with a
    temporary file: permissions alone do not tell for root or a read-only
    mount); else OutputError."""
    folder = os.path.dirname(os.path.abspath(out))
    if not os.path.isdir(folder):
        problem = "is not a folder" if os.path.exists(folder) else "does not exist"
        raise OutputError(out, f"the folder {folder} {problem}")
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".record-check-"):
            pass
    except OSError as exc:
        raise OutputError(out, f"cannot write into the folder {folder} ({exc.strerror})") from None


def ffmpeg_exe(out: str) -> str:
    """The ffmpeg executable that imageio-ffmpeg brings (or the one its
    ``IMAGEIO_FFMPEG_EXE`` names); OutputError when there is none."""
    kind = VIDEO_KINDS.get(os.path.splitext(out)[1].lower(), "video")
    try:
        import imageio_ffmpeg
    except ImportError:
        raise OutputError(out, f"no encoder for {kind}: the Python package imageio-ffmpeg is not "
                               "installed (pinned in requirements.txt; ./run.sh installs it)") from None
    try:
        return imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError as exc:
        raise OutputError(out, f"no encoder for {kind}: imageio-ffmpeg has no ffmpeg here "
                               f"({' '.join(str(exc).split())})") from None


def check_output(out: str, size: tuple[int, int], fps: float) -> str:
    """Everything about ``out`` that can be checked before rendering:
    extension, pattern, folder, the format's limits and its encoder.
    Returns the kind (".mp4", ".gif", ".png"); OutputError else."""
    kind = output_kind(out)
    width, height = size
    if kind == ".png":
        check_pattern(out)
    if kind == ".mp4" and (width % 2 or height % 2):
        raise OutputError(out, f"MP4 (H.264, yuv420p) needs an even width and height, not "
                               f"{width}x{height}")
    if kind == ".gif" and fps > GIF_MAX_FPS:
        raise OutputError(out, f"GIF frame delays are hundredths of a second and players slow "
                               f"down delays under 0.02 s: use --fps {GIF_MAX_FPS:g} or less "
                               f"(not {fps:g})")
    check_folder(out)
    if kind != ".png":
        ffmpeg_exe(out)
    return kind


# --- PNG -----------------------------------------------------------------------------------------

def _chunk(kind: bytes, data: bytes) -> bytes:
    return (len(data).to_bytes(4, "big") + kind + data
            + zlib.crc32(data, zlib.crc32(kind)).to_bytes(4, "big"))


def encode_png(rgb: np.ndarray, level: int = PNG_LEVEL) -> bytes:
    """A PNG of ``rgb`` (height, width, 3) uint8, top row first: 8-bit RGB,
    filter 0 on every row, one IDAT, no ancillary chunks (no time, no gamma),
    so the same pixels always make the same bytes."""
    height, width, _ = rgb.shape
    raw = np.empty((height, 1 + 3 * width), np.uint8)
    raw[:, 0] = 0
    raw[:, 1:] = rgb.reshape(height, 3 * width)
    header = width.to_bytes(4, "big") + height.to_bytes(4, "big") + bytes((8, 2, 0, 0, 0))
    return (b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", header)
            + _chunk(b"IDAT", zlib.compress(raw.data, level)) + _chunk(b"IEND", b""))


class PngSequence:
    """Frame ``k`` to ``pattern % k``."""

    def __init__(self, pattern: str):
        self.pattern = pattern

    def write(self, index: int, frame: np.ndarray) -> None:
        path = self.pattern % index
        data = encode_png(frame)
        try:
            with open(path, "wb") as file:
                file.write(data)
        except OSError as exc:
            raise OutputError(path, f"cannot write the frame ({exc.strerror})") from None

    def close(self) -> None:
        pass

    def abort(self) -> None:
        pass                     # the frames written stay: each one is a whole PNG


# --- ffmpeg (MP4, GIF) ---------------------------------------------------------------------------

def _rate(fps: float) -> str:
    return str(Fraction(fps).limit_denominator(1001))


def _raw_input(size: tuple[int, int], fps: float) -> list[str]:
    return ["-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{size[0]}x{size[1]}", "-r", _rate(fps),
            "-i", "-"]


def _last_lines(log) -> str:
    """ffmpeg's last two lines on ``log`` (a file), as one line."""
    log.seek(0)
    lines = [" ".join(line.split()) for line in log.read().decode("utf-8", "replace").splitlines()]
    lines = [line for line in lines if line]
    return "; ".join(lines[-2:])[-400:] or "no message"


class Ffmpeg:
    """Raw RGB frames piped into imageio-ffmpeg's ffmpeg, writing ``out``
    (``args``: what follows the input on its command line, before ``out``).
    ffmpeg's messages go to a temporary file and come back as the problem of
    an OutputError when it fails; the unfinished file is removed then (and
    on ``abort``)."""

    def __init__(self, out: str, size: tuple[int, int], fps: float, args: list[str],
                 extra_inputs: list[str] = ()):
        self.out = out
        self.log = tempfile.TemporaryFile()
        command = ([ffmpeg_exe(out), "-hide_banner", "-nostats", "-loglevel", "error", "-y"]
                   + _raw_input(size, fps) + list(extra_inputs) + args + [out])
        try:
            # its own session: Ctrl-C reaches us only, and we stop it (abort)
            self.process = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                            stderr=self.log, start_new_session=True)
        except OSError as exc:
            self.log.close()
            raise OutputError(out, f"cannot start the encoder {command[0]} ({exc.strerror})") from None

    def write(self, index: int, frame: np.ndarray) -> None:
        try:
            self.process.stdin.write(frame.data)
        except (BrokenPipeError, OSError):
            self._fail("the encoder stopped")

    def close(self) -> None:
        try:
            self.process.stdin.close()
        except (BrokenPipeError, OSError):
            pass
        if self.process.wait() != 0:
            self._fail("the encoder failed")
        self.log.close()

    def _fail(self, what: str) -> None:
        self.process.kill()
        self.process.wait()
        message = _last_lines(self.log)
        self.log.close()
        self._remove()
        raise OutputError(self.out, f"{what} (ffmpeg: {message})")

    def abort(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
        self.process.wait()
        try:
            self.process.stdin.close()
        except (BrokenPipeError, OSError):
            pass
        self.log.close()
        self._remove()

    def _remove(self) -> None:
        try:
            os.remove(self.out)
        except OSError:
            pass


def mp4_writer(out: str, size: tuple[int, int], fps: float) -> Ffmpeg:
    """H.264 (libx264, X264_PRESET, CRF X264_CRF), yuv420p converted and
    tagged BT.709 limited range, the index first (faststart), no metadata."""
    return Ffmpeg(out, size, fps, [
        "-an", "-vf", ("scale=out_color_matrix=bt709:out_range=tv:flags=accurate_rnd,"
               "setparams=colorspace=bt709:color_primaries=bt709:color_trc=bt709:range=tv"),
        "-c:v", "libx264", "-preset", X264_PRESET, "-crf", str(X264_CRF), "-pix_fmt", "yuv420p",
        "-colorspace", "bt709", "-color_primaries", "bt709", "-color_trc", "bt709",
        "-color_range", "tv", "-movflags", "+faststart", "-map_metadata", "-1",
        "-fflags", "+bitexact", "-f", "mp4"])


def gif_palette(out: str, folder: str, size: tuple[int, int], fps: float, frames) -> str:
    """A 256-colour palette (a 16x16 PNG in ``folder``) made by ffmpeg's
    palettegen from ``frames`` (an iterable of RGB frames), for every frame
    of the GIF."""
    palette = os.path.join(folder, "palette.png")
    writer = Ffmpeg(palette, size, fps, ["-vf", "palettegen=max_colors=256:stats_mode=full",
                                         "-frames:v", "1", "-f", "image2"])
    try:
        for k, frame in enumerate(frames):
            writer.write(k, frame)
    except BaseException:
        writer.abort()
        raise
    try:
        writer.close()
    except OutputError as exc:
        raise OutputError(out, f"cannot make the GIF's palette ({exc.problem})") from None
    return palette


def gif_writer(out: str, size: tuple[int, int], fps: float, palette: str) -> Ffmpeg:
    """The GIF: ``palette`` for every frame, Bayer dither (ordered: the same
    pattern every frame, no crawling noise), only changed rectangles after
    the first frame, looping forever."""
    return Ffmpeg(out, size, fps, [
        "-lavfi", "[0:v][1:v]paletteuse=dither=bayer:bayer_scale=3:diff_mode=rectangle",
        "-loop", "0", "-f", "gif"], extra_inputs=["-i", palette])


# --- the encoder thread --------------------------------------------------------------------------

class Background:
    """Runs a writer's ``write(index, frame)`` in a thread (at most
    QUEUE_FRAMES frames waiting), so drawing the next frame overlaps
    encoding this one.  The writer's error comes back from the next ``put``
    or from ``close``; ``abort`` stops the writer at once."""

    def __init__(self, writer):
        self.writer = writer
        self.queue: queue.Queue = queue.Queue(maxsize=QUEUE_FRAMES)
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._run, name="record-encoder", daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while True:
            item = self.queue.get()
            if item is None:
                return
            if self.error is None:
                try:
                    self.writer.write(*item)
                except BaseException as exc:       # noqa: BLE001 (handed to the main thread)
                    self.error = exc

    def put(self, index: int, frame: np.ndarray) -> None:
        if self.error is not None:
            raise self.error
        self.queue.put((index, frame))

    def close(self) -> None:
        self.queue.put(None)
        self.thread.join()
        if self.error is not None:
            raise self.error
        self.writer.close()

    def abort(self) -> None:
        self.error = self.error or RuntimeError("aborted")
        self.writer.abort()                # unblocks a write into a full pipe
        while True:
            try:
                self.queue.get_nowait()
            except queue.Empty:
                break
        self.queue.put(None)
        self.thread.join()


# --- progress ----------------------------------------------------------------------------------

def terminal_progress(stream=None):
    """``stream`` (default stderr) when it is a terminal, else None: the
    ``progress`` argument for a command line that shows the bar only there."""
    stream = sys.stderr if stream is None else stream
    try:
        return stream if stream.isatty() else None
    except (AttributeError, ValueError):
        return None


class Progress:
    """One line on ``stream``, rewritten with ``\\r``: a bar, frames done of
    the total and the frames per second so far (the wall clock is read for
    this line only, never for the picture); ``finish`` ends it with a
    newline.  Nothing at all when ``stream`` is None."""

    WIDTH = 24

    def __init__(self, stream, total: int, label: str):
        self.stream, self.total, self.label = stream, total, label
        self.started = time.perf_counter()
        self.shown = False
        self.width = 0

    def update(self, done: int) -> None:
        if self.stream is None:
            return
        elapsed = time.perf_counter() - self.started
        rate = f"{done / elapsed:6.1f} fps" if elapsed > 0 else "   - fps"
        filled = self.WIDTH * done // max(self.total, 1)
        line = (f"{self.label} [{'#' * filled}{'.' * (self.WIDTH - filled)}] "
                f"{done}/{self.total} frames {rate}")
        self.stream.write("\r" + line.ljust(self.width))      # spaces over a longer last line
        self.stream.flush()
        self.width = len(line)
        self.shown = True

    def finish(self) -> None:
        if self.stream is not None and self.shown:
            self.stream.write("\n")
            self.stream.flush()
            self.shown = False


# --- drawing -----------------------------------------------------------------------------------

def _wrap(seconds: float, duration: float, loop: bool) -> float:
    """A character's clip time: as is inside [0, duration]; outside, wrapped
    (loop mode, as game/anim/clock.py does while playing) or held at the end."""
    if not duration > 0:
        return 0.0
    if 0.0 <= seconds <= duration:
        return seconds
    if loop:
        wrapped = math.fmod(seconds, duration)
        wrapped = wrapped + duration if wrapped < 0 else wrapped
        return 0.0 if wrapped >= duration else wrapped
    return min(max(seconds, 0.0), duration)


class Frames:
    """Draws a viewer at given clip times into numpy RGB frames.

    Every character with a Playback in the viewer's world is paused.  The
    first character is set to each frame's time ``t`` exactly; every other
    one to where it would be had the clip played from now to ``t``: its
    time now plus its speed times the first character's playing time
    (``(t - now) / speed``), wrapped by :func:`_wrap` (a fresh viewer: its phase
    plus speed times ``t``).  :meth:`restore` puts every character's time,
    playing state and the viewer's frame rate back (for a viewer that goes
    on, such as the window's)."""

    def __init__(self, viewer, renderer, window, shown_playing: bool = True):
        import esper

        from components.character.playback import Playback
        self.viewer, self.renderer, self.window = viewer, renderer, window
        self.shown_playing = shown_playing
        viewer.world.activate()
        self.main = viewer.playback()
        self.main_start, self.main_speed = self.main.seconds, self.main.speed
        characters = list(esper.get_component(Playback))
        self.kept = [(playback, playback.seconds, playback.playing) for _, playback in characters]
        self.kept_fps = viewer.fps
        self.others = [(playback, playback.seconds, playback.speed) for entity, playback in characters
                       if entity != viewer.character]
        for playback, _, _ in self.kept:
            playback.playing = False
        self.width, self.height = window.get_framebuffer_size()
        self.buffer = np.empty((self.height, self.width, 3), np.uint8)

    @property
    def duration(self) -> float:
        return self.main.duration

    def render(self, seconds: float) -> np.ndarray:
        """The picture at clip time ``seconds``: (height, width, 3) uint8, top row first (a new array)."""
        viewer = self.viewer
        viewer.world.activate()
        seconds = float(seconds)
        self.main.seconds = min(max(seconds, 0.0), self.main.duration)
        played = (seconds - self.main_start) / self.main_speed if self.main_speed else 0.0
        for playback, start, speed in self.others:
            playback.seconds = _wrap(start + speed * played, playback.duration, playback.loop)
        viewer.step_once(0.0)
        viewer.fps = None                      # the HUD says "offscreen", not a frame rate
        if self.shown_playing:                 # the HUD as the window shows it while it plays
            self.main.playing = True
            text = viewer.hud_text()
            self.main.playing = False
        else:
            text = viewer.hud_text()
        self.window.switch_to()
        self.renderer.draw(self.width, self.height, text, viewer.status, viewer.ui,
                           viewer.profile_text())
        return self.read()

    def read(self) -> np.ndarray:
        """The colour buffer drawn into (the back buffer), top row first."""
        from pyglet import gl
        gl.glBindFramebuffer(gl.GL_READ_FRAMEBUFFER, 0)
        gl.glReadBuffer(gl.GL_BACK)
        gl.glPixelStorei(gl.GL_PACK_ALIGNMENT, 1)
        gl.glReadPixels(0, 0, self.width, self.height, gl.GL_RGB, gl.GL_UNSIGNED_BYTE,
                        self.buffer.ctypes.data)
        return self.buffer[::-1].copy()

    def restore(self) -> None:
        """Every character's time and playing state, and the viewer's frame rate, as before."""
        self.viewer.world.activate()
        for playback, seconds, playing in self.kept:
            playback.seconds, playback.playing = seconds, playing
        self.viewer.fps = self.kept_fps


def _sample(times: np.ndarray, count: int) -> np.ndarray:
    """Up to ``count`` of ``times``, evenly spread, first and last included."""
    if len(times) <= count:
        return times
    return times[np.linspace(0, len(times) - 1, count).round().astype(int)]


def record(path: str, out: str, fps: float = DEFAULT_FPS, start: float | None = 0.0,
           end: float | None = None, size: tuple[int, int] = (1280, 720), clip_key=None,
           crowd: int = 1, select: str | None = None, inspector: bool = False, progress=None,
           shown_playing: bool = True, **viewer_options) -> int:
    """Record clip ``clip_key`` of ``path`` from ``start`` to ``end`` seconds
    (None: 0 and its duration; clamped to it) at ``fps`` into ``out`` at
    ``size`` (width, height), in one offscreen window with one Viewer;
    returns the number of frames, ``floor((end - start) * fps) + 1``
    (:func:`frame_times`).

    ``crowd``, ``select``, ``inspector`` and ``viewer_options`` (e.g.
    ``ghosts=True``) go to the Viewer as for ``--screenshot``.  ``progress``:
    a stream for the progress line (:class:`Progress`;
    :func:`terminal_progress` gives stderr when it is a terminal), None for
    none.  ``shown_playing``: the HUD's play state says "playing" (the
    window's while it plays); False: "paused" (a screenshot's, so a frame
    equals ``--screenshot`` of its time pixel for pixel).

    OutputError / ValueError as in the module docstring, raised before the
    window is made when the arguments alone tell; ModelError for the model.
    A recording that fails or is interrupted leaves no MP4 or GIF behind
    (PNG frames already written stay)."""
    check_range(fps, start, end)
    size = (int(size[0]), int(size[1]))
    if size[0] < 1 or size[1] < 1:
        raise ValueError(f"--size: {size[0]}x{size[1]} is not a picture size")
    check_output(out, size, float(fps))
    from game.app.screenshot import offscreen_window
    window = offscreen_window(*size)
    from game.app.viewer import Viewer
    from systems.render.render import RenderSystem
    viewer = Viewer(path, clip_key, synchronous=True, crowd=crowd, select=select,
                    inspector=inspector, **viewer_options)
    try:
        if viewer.error:
            raise viewer.error
        renderer = RenderSystem(viewer.world.store, window)
        return record_viewer(viewer, renderer, window, out, fps, start, end, progress, shown_playing)
    finally:
        viewer.close()
        window.close()


def record_viewer(viewer, renderer, window, out: str, fps: float = 30.0, start: float | None = 0.0,
                  end: float | None = None, progress=None, shown_playing: bool = True) -> int:
    """Record what ``viewer`` shows through ``renderer`` into ``window``'s
    back buffer (at its framebuffer size, never shown: no buffer flip),
    from ``start`` to ``end`` (None: 0 and the first character's clip
    duration) at ``fps`` into ``out``; then every character's time and
    playing state are put back (:meth:`Frames.restore`).  :func:`record`'s
    loop; for the window's record key, in the window's own process and GL
    context (it blocks while it records).  Returns the number of frames."""
    check_range(fps, start, end)
    fps = float(fps)
    frames = Frames(viewer, renderer, window, shown_playing)
    try:
        frame_size = (frames.width, frames.height)
        kind = check_output(out, frame_size, fps)
        times = frame_times(start, end, fps, frames.duration)
        with tempfile.TemporaryDirectory(prefix="viewer-record-") as scratch:
            if kind == ".png":
                writer = PngSequence(out)
            elif kind == ".mp4":
                writer = mp4_writer(out, frame_size, fps)
            else:
                palette = gif_palette(out, scratch, frame_size, fps,
                                      (frames.render(t) for t in _sample(times, GIF_PALETTE_SAMPLES)))
                writer = gif_writer(out, frame_size, fps, palette)
            label = f"recording {os.path.basename(out)}"
            _run(frames, times, Background(writer), Progress(progress, len(times), label))
        return len(times)
    finally:
        frames.restore()


def _run(frames: Frames, times: np.ndarray, encoder: Background, bar: Progress) -> None:
    try:
        for k, seconds in enumerate(times):
            encoder.put(k, frames.render(seconds))
            bar.update(k + 1)
        encoder.close()
    except BaseException:
        bar.finish()
        if encoder.thread.is_alive():
            encoder.abort()
        else:
            encoder.writer.abort()
        raise
    bar.finish()


