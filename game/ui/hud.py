"""The HUD's text: pure functions of explicit values (no viewer, no esper).

:func:`hud_text` is the block drawn in the window's corner (systems/render/text.py):
the frame rate and the step's system timings, the first character's
playback (:func:`playback_line`), the crowd size, camera mode, crossfade
length and root-motion mode with the keys that change them (from
game/ui/bindings.py), the selected joint while the weights are shown, and
the help key.  ``game.app.viewer.Viewer.hud_text`` gathers the values.
"""
from __future__ import annotations

from components.character.playback import Playback
from game.anim import frame_grid
from game.core.model import Model
from game.ui import bindings


def playback_line(playback: Playback, model: Model, library) -> str:
    """One line of a character's playback: clip (or the rest pose), time and
    duration (seconds), frame number, speed (x real time), loop / clamp,
    playing / paused.  ``library``: the character's clip library (its
    ``frame_seconds`` per clip index)."""
    frame_seconds = library.frame_seconds[playback.clip]
    frame = frame_grid.frame_number(playback.seconds, frame_seconds)
    if playback.rest:
        clip = "bind (rest) pose"
    else:
        clip = f"clip [{playback.clip}] {model.clips[playback.clip].name}"
    state = "playing" if playback.playing else "paused"
    mode = "loop" if playback.loop else "clamp"
    return (f"{clip}   {playback.seconds:7.3f} / {playback.duration:.3f} s   frame {frame}   "
            f"speed {playback.speed:+.2f}x   {mode}   {state}")


def hud_text(*, fps: float, frame_timings: dict[str, float], render_ms: float,
             playback: Playback | None, model: Model | None, library,
             crowd_size: int, camera_mode: str, crossfade: float, in_place: bool,
             selected: str | None, weights: bool) -> str:
    """The HUD's lines, joined by newlines.

    ``fps``: frames per second (0: not measured yet, shown as "-");
    ``frame_timings``: system name -> seconds of the last frame's steps
    (shown in ms); ``render_ms``: the last draw's milliseconds (0: not shown);
    ``playback``: the first character's (None before a model is shown: then
    only the first and last lines), with its ``model`` and ``library``;
    ``crowd_size``: characters (a line of its own when > 1); ``camera_mode``:
    "fly", "orbit" or "follow"; ``crossfade``: seconds; ``in_place``: root
    motion in place; ``selected``: the selected joint's name (None without
    one), shown while ``weights`` (the mesh coloured by its skin weights) is on.
    """
    systems = "  ".join(f"{name} {seconds * 1e3:.2f}" for name, seconds in frame_timings.items())
    lines = [f"FPS {fps:5.1f}   {systems} ms" if fps else "FPS -"]
    if render_ms:
        lines[0] += f"   render {render_ms:.2f} ms"
    if playback is not None:
        lines.append(playback_line(playback, model, library))
        if crowd_size > 1:
            lines.append(f"characters {crowd_size}   "
                         f"( {bindings.label('app.crowd_remove', 'app.crowd_add')} remove / add "
                         f"{bindings.CROWD_STEP})")
        lines.append(f"camera {camera_mode} ({bindings.label('camera.mode')})   "
                     f"crossfade {crossfade:g} s ({bindings.label('clip.crossfade')})   "
                     f"root motion {'in place' if in_place else 'on'} "
                     f"({bindings.label('playback.in_place')})")
        if selected is not None and weights:
            lines.append(f"selected joint: {selected}")
    lines.append(f"{bindings.first_key_label('overlay.help')}: help")
    return "\n".join(lines)
