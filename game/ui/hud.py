"""The HUD's text: pure functions of explicit values (no viewer, no esper).

:func:`hud_text` is the block drawn in the window's corner (systems/render/text.py):
the open file's name and the frame rate, the first character's playback
(:func:`playback_line`), the crowd size, camera mode, crossfade length and
root-motion mode with the keys that change them (from game/ui/bindings.py),
the selected joint while the weights are shown, a one-line notice (e.g.
"K needs a selected joint") and the help and profiling keys.
:func:`profile_text` is the profiling overlay (F3, off by default): the
milliseconds of each system in the last frame's steps and of the last draw.
``game.app.viewer.Viewer.hud_text`` / ``profile_text`` gather the values.
"""
from __future__ import annotations

from components.character.playback import Playback
from game.anim import frame_grid
from game.core.model import Model
from game.ui import bindings

AT_REST_EPSILON = 1e-9      # seconds: a clamped clip this close to its end stands there


def frame_text(seconds: float, duration: float, frame_seconds: float) -> str:
    """``"frame 15 of 0-3068"``: the frame shown at ``seconds`` and the
    clip's frame range (frames count from 0; the last one is the frame at
    ``duration``), as the HUD and the timeline both write it."""
    frame = frame_grid.frame_number(seconds, frame_seconds)
    last = frame_grid.frame_number(duration, frame_seconds)
    return f"frame {frame} of 0-{last}"


def play_state(playback: Playback) -> str:
    """What the time is doing: "paused"; playing but not moving: "still
    (speed 0)", "still (no animation)" (the rest pose, a zero-length clip),
    "stopped at the end" / "stopped at the start" (clamp mode at the end it
    runs towards); otherwise "playing"."""
    if not playback.playing:
        return "paused"
    if not playback.duration > 0:
        return "still (no animation)"
    if playback.speed == 0:
        return "still (speed 0)"
    if not playback.loop:
        if playback.speed > 0 and playback.seconds >= playback.duration - AT_REST_EPSILON:
            return "stopped at the end"
        if playback.speed < 0 and playback.seconds <= AT_REST_EPSILON:
            return "stopped at the start"
    return "playing"


def playback_line(playback: Playback, model: Model, library) -> str:
    """One line of a character's playback: clip (or the rest pose), time and
    duration (seconds), frame and frame range (:func:`frame_text`), speed
    (x real time), loop / clamp, :func:`play_state`.  ``library``: the
    character's clip library (its ``frame_seconds`` per clip index)."""
    frame = frame_text(playback.seconds, playback.duration, library.frame_seconds[playback.clip])
    if playback.rest:
        clip = "bind (rest) pose"
    else:
        clip = f"clip [{playback.clip}] {model.clips[playback.clip].name}"
    mode = "loop" if playback.loop else "clamp"
    return (f"{clip}   {playback.seconds:7.3f} / {playback.duration:.3f} s   {frame}   "
            f"speed {playback.speed:+.2f}x   {mode}   {play_state(playback)}")


def root_motion_text(in_place: bool) -> str:
    """The root-motion mode and what its key does: "root moves (Y: in
    place)" or "in place (Y: root moves)"."""
    key = bindings.label("playback.in_place")
    return f"in place ({key}: root moves)" if in_place else f"root moves ({key}: in place)"


def hud_text(*, fps: float, file: str | None, playback: Playback | None, model: Model | None,
             library, crowd_size: int, camera_mode: str, crossfade: float, in_place: bool,
             selected: str | None, weights: bool, notice: str = "", kernels: str | None = None) -> str:
    """The HUD's lines, joined by newlines.

    ``fps``: frames per second (0: not measured yet, shown as "-"; None: an
    offscreen screenshot, shown as "offscreen");
    ``file``: the open file's name (None before a model is shown);
    ``playback``: the first character's (None before a model is shown: then
    only the first and last lines), with its ``model`` and ``library``;
    ``crowd_size``: characters (a line of its own when > 1); ``camera_mode``:
    "fly", "orbit" or "follow"; ``crossfade``: seconds; ``in_place``: root
    motion in place; ``selected``: the selected joint's name (None without
    one), shown while ``weights`` (the mesh coloured by its skin weights) is
    on; ``notice``: a line shown above the last one when not empty;
    ``kernels``: the compiled kernels' state (game/anim/backend.py's note,
    e.g. compiling in the background), a line of its own when given.
    """
    rate = "offscreen" if fps is None else (f"FPS {fps:5.1f}" if fps else "FPS -")
    lines = [f"{file}   {rate}" if file else rate]
    if playback is not None:
        lines.append(playback_line(playback, model, library))
        if crowd_size > 1:
            lines.append(f"characters {crowd_size}   "
                         f"( {bindings.label('app.crowd_remove', 'app.crowd_add')} remove / add "
                         f"{bindings.CROWD_STEP})")
        lines.append(f"camera {camera_mode} ({bindings.label('camera.mode')})   "
                     f"crossfade {crossfade:g} s ({bindings.label('clip.crossfade')})   "
                     f"{root_motion_text(in_place)}")
        if selected is not None and weights:
            lines.append(f"selected joint: {selected}")
    if notice:
        lines.append(notice)
    if kernels:
        lines.append(kernels)
    lines.append(f"{bindings.first_key_label('overlay.help')}: help   "
                 f"{bindings.first_key_label('overlay.profile')}: profiling")
    return "\n".join(lines)


def profile_text(frame_timings: dict[str, float], render_ms: float) -> str:
    """The profiling overlay: a title, one line per system of the last
    frame's steps (``frame_timings``: name -> seconds, shown in ms, in
    order), their sum, and the last draw (``render_ms``, milliseconds; not
    shown when 0); "no steps timed yet" before the first frame."""
    lines = [f"profiling ({bindings.first_key_label('overlay.profile')})        ms"]
    for name, seconds in frame_timings.items():
        lines.append(f"{name:<20}{seconds * 1e3:7.2f}")
    if frame_timings:
        lines.append(f"{'steps total':<20}{sum(frame_timings.values()) * 1e3:7.2f}")
    else:
        lines.append("no steps timed yet")
    if render_ms:
        lines.append(f"{'render':<20}{render_ms:7.2f}")
    return "\n".join(lines)
