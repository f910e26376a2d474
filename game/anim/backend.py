"""Which implementation runs the per-frame work: the compiled kernels
(:mod:`game.anim.kernels`, numba) or their numpy twins.

One switch per process.  Until the compiled kernels are *ready* (imported
and loaded for every signature the viewer calls, by
:func:`game.anim.warm.load` or the background job of
:func:`game.anim.warm.start_background`), callers that leave the choice to
the switch (``reference=None``) run the numpy twins, and numba is not even
imported; once ready they run the kernels.  The results are the same either
way (the kernels read float32 keys: rotations agree to ~1e-7).

``reference`` as the callers take it:

* ``True``  - always the numpy twins;
* ``False`` - always the compiled kernels (imported here when first asked:
  the first call of a kernel may then compile it, tens of seconds with an
  empty numba cache);
* ``None``  - the switch: the kernels when ready, else the numpy twins.
"""
from __future__ import annotations

import threading

IDLE, COMPILING, READY, FAILED = "idle", "compiling", "ready", "failed"
COMPILING_NOTE = "kernels compiling in the background (numpy meanwhile)"
FAILED_NOTE = "compiled kernels unavailable: numpy only (reason on stderr)"

_lock = threading.Lock()
_state = {"status": IDLE, "kernels": None, "reason": ""}


def require():
    """The compiled kernels module, imported now if needed (does not flip the switch)."""
    from game.anim import kernels
    return kernels


def kernels_for(reference: bool | None):
    """The kernels module to run, or None for the numpy twins (see the module doc)."""
    if reference is None:
        return _state["kernels"]
    return None if reference else require()


def status() -> str:
    """IDLE (nothing started), COMPILING, READY or FAILED."""
    return _state["status"]


def ready() -> bool:
    return _state["status"] == READY


def note() -> str | None:
    """The HUD's line about the kernels: while compiling, or after a failure; else None."""
    return {COMPILING: COMPILING_NOTE, FAILED: FAILED_NOTE}.get(_state["status"])


def begin() -> bool:
    """Mark a background compile as started; False when one already ran or runs."""
    with _lock:
        if _state["status"] != IDLE:
            return False
        _state["status"] = COMPILING
        return True


def mark_ready(kernels) -> None:
    """Flip the switch: from now on ``reference=None`` runs ``kernels``
    (call only once every signature in use is loaded: no compile on a frame)."""
    with _lock:
        _state.update(status=READY, kernels=kernels, reason="")


def fail(reason: str) -> None:
    """The compiled kernels could not be made ready: stay on numpy, keep ``reason``."""
    with _lock:
        _state.update(status=FAILED, kernels=None, reason=reason)


def reason() -> str:
    """Why the kernels failed ("" unless FAILED)."""
    return _state["reason"]


def reset() -> None:
    """Back to IDLE on numpy (tests; a background job still running may flip it later)."""
    with _lock:
        _state.update(status=IDLE, kernels=None, reason="")
