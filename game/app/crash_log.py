"""The log of errors the viewer survived: a window callback that raised
(game/app/window.py catches it) gets its traceback appended here, and the
user sees one line naming this file.

Where: ``$VIEWER_LOG_DIR/viewer.log`` if set (the tests point it at a
temporary folder), else ``$XDG_STATE_HOME/skelview/viewer.log``, else
``~/.local/state/skelview/viewer.log``.  Writing never raises: when the log
cannot be written the line says so instead of naming it.
"""
from __future__ import annotations

import datetime
import os
import traceback

from game.core.errors import printable
from game.io.cache.fingerprint import APP_NAME

LOG_NAME = "viewer.log"


def log_path(env=None) -> str:
    """The log file's absolute path (see the module docstring)."""
    env = os.environ if env is None else env
    if env.get("VIEWER_LOG_DIR"):
        folder = os.path.expanduser(env["VIEWER_LOG_DIR"])
    else:
        state = env.get("XDG_STATE_HOME") or os.path.join(os.path.expanduser("~"), ".local", "state")
        folder = os.path.join(state, APP_NAME)
    return os.path.abspath(os.path.join(folder, LOG_NAME))


def problem(where: str, exc: BaseException) -> str:
    """Append ``exc``'s traceback (raised in ``where``, e.g. "window: on_draw")
    to the log; return the problem for the user:
    ``"internal error: <Type>: <message> (traceback in <log>)"``."""
    path = log_path()
    stamp = datetime.datetime.now().isoformat(timespec="seconds")
    text = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    try:
        os.makedirs(os.path.dirname(path), exist_ok=True)
        with open(path, "a", encoding="utf-8") as log:
            log.write(f"--- {stamp} {where}\n{text}\n")
        where_to = f"traceback in {path}"
    except OSError as failure:
        where_to = f"traceback not logged: cannot write {path}: {failure.strerror or failure}"
    return printable(f"internal error: {type(exc).__name__}: {exc} ({where_to})")


def record(where: str, exc: BaseException) -> str:
    """:func:`problem` as one line naming ``where``: ``"<where>: internal error: ..."``."""
    return printable(f"{where}: {problem(where, exc)}")
