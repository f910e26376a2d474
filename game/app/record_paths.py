"""Where the window's record and export keys write and what they run (no
GL, no viewer: :mod:`game.app.viewer` imports this; :mod:`game.app.record`
does the recording, :mod:`game.io.export.gltf` the export)."""
from __future__ import annotations

import os
import re
import sys


def output_next_to(model_path: str, clip_name: str | None = None, ext: str = ".mp4") -> str:
    """A new file beside the model for the window's record key:
    ``<model stem>[_<clip>].mp4`` in the model's folder, ``_2``, ``_3``, ...
    added while such a file exists (characters other than letters, digits,
    ``-`` and ``_`` of the clip's name become ``_``)."""
    folder = os.path.dirname(os.path.abspath(model_path))
    stem = os.path.splitext(os.path.basename(model_path))[0]
    if clip_name:
        stem += "_" + re.sub(r"[^A-Za-z0-9_-]+", "_", clip_name).strip("_")
    candidate, k = os.path.join(folder, stem + ext), 1
    while os.path.exists(candidate):
        k += 1
        candidate = os.path.join(folder, f"{stem}_{k}{ext}")
    return candidate


def window_command(model: str, out: str, clip: int | str, size: tuple[int, int], fps: float = 30.0,
                   crowd: int = 1, select: str | None = None, inspector: bool = False) -> list[str]:
    """The command line a window's record key can run in the background
    (its own process: the window's GL context stays its own) to record what
    it shows: ``main.py MODEL --record OUT --clip CLIP --fps FPS --size WxH``
    and the crowd, the selected joint and the inspector when set."""
    command = [sys.executable, _main(), model, "--record", out, "--clip", str(clip), "--fps", f"{fps:g}",
               "--size", f"{size[0]}x{size[1]}"]
    if crowd > 1:
        command += ["--crowd", str(crowd)]
    if select:
        command += ["--select", select]
    if inspector:
        command += ["--inspector"]
    return command


def export_command(model: str, out: str) -> list[str]:
    """``main.py MODEL --export OUT`` (every clip), as the export key runs it."""
    return [sys.executable, _main(), model, "--export", out]


def _main() -> str:
    return os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                        "main.py")
