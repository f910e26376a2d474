"""On-disk cache of imported models: the second open of a file skips assimp.

:func:`lookup` finds the entry of a model file by its key (the file's
content and the loader, :mod:`game.io.cache.fingerprint`), :func:`store`
files a freshly imported model under it; an entry (one file,
:mod:`game.io.cache.entry`) holds the Model and its ClipLibrary, so a hit is
ready to play.

Where: ``$VIEWER_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/skelview/models``,
else ``~/.cache/skelview/models``.  ``VIEWER_NO_CACHE=1`` turns it off.
Deleting the folder clears it.  The folder is kept under
:data:`MAX_BYTES` by deleting the least recently used entries (a hit
touches its entry).

A truncated, corrupt, foreign or outdated entry fails the checks on
reading, counts as a miss, is deleted and rebuilt.  Nothing here ever
raises to the caller of :func:`lookup` or :func:`store`: a cache that cannot
be read or written just does nothing.
"""
from __future__ import annotations

import dataclasses
import os
import time

from game.anim.clip_library import ClipLibrary
from game.io.cache.entry import TEMP_PREFIX, note, read_entry, write_entry
from game.io.cache.fingerprint import APP_NAME, file_key

MAX_BYTES = 512 * 2 ** 20   # the whole folder, bytes

_SUFFIX = ".model"
_STALE_TEMP_SECONDS = 3600.0


@dataclasses.dataclass(frozen=True)
class Pending:
    """What :func:`store` needs to file a model under the key :func:`lookup` computed."""

    folder: str
    key: str
    path: str          # absolute path of the model file
    signature: tuple   # (size, mtime_ns, inode) of the file when it was hashed


def lookup(path: str):
    """``(model, pending)`` for the model file ``path``.

    ``model`` is the cached Model, ready to play (its ClipLibrary built), or
    None on a miss; ``pending`` is what to pass to :func:`store` after
    importing, or None when caching is off or impossible (no folder, the
    file cannot be read).  Never raises.
    """
    try:
        folder = cache_folder()
        if folder is None:
            return None, None
        absolute = os.path.abspath(path)
        signature = _signature(absolute)
        pending = Pending(folder, file_key(absolute), absolute, signature)
    except Exception as exc:              # unreadable file, odd environment: no cache
        note("model cache off for %s: %s", path, exc)
        return None, None
    return _load_ready(pending), pending


def store(pending: Pending | None, model) -> bool:
    """File ``model`` under ``pending`` (from :func:`lookup`); True if written.

    Does nothing (False) when ``pending`` is None, when the file changed
    since it was hashed, or when the folder cannot be created or written
    (read-only home): never raises.  Keeps the folder under MAX_BYTES.
    """
    if pending is None:
        return False
    try:
        if _signature(pending.path) != pending.signature:
            return False                  # changed while importing: the key is not its content
        os.makedirs(pending.folder, exist_ok=True)
        written = write_entry(entry_path(pending.folder, pending.key), pending.key, model,
                              os.path.dirname(pending.path))
        evict(pending.folder, MAX_BYTES, keep=entry_path(pending.folder, pending.key))
        return written
    except Exception as exc:
        note("model cache: cannot store %s (%s); caching skipped", pending.path, exc)
        return False


def cache_folder(env=None) -> str | None:
    """The cache folder (not created here), or None when ``VIEWER_NO_CACHE``
    is set to anything but "" or "0".  ``env`` defaults to ``os.environ``."""
    env = os.environ if env is None else env
    if env.get("VIEWER_NO_CACHE", "") not in ("", "0"):
        return None
    if env.get("VIEWER_CACHE_DIR"):
        return os.path.abspath(os.path.expanduser(env["VIEWER_CACHE_DIR"]))
    base = env.get("XDG_CACHE_HOME", "")
    if not os.path.isabs(base):           # the XDG spec: relative values are ignored
        base = os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, APP_NAME, "models")


def entry_path(folder: str, key: str) -> str:
    """The file of ``key``'s entry in ``folder``."""
    return os.path.join(folder, key[:40] + _SUFFIX)


def _load_ready(pending: Pending):
    """The cached model of ``pending`` with its ClipLibrary, or None (a bad
    entry is deleted; a missing one is just a miss)."""
    entry = entry_path(pending.folder, pending.key)
    try:
        model = read_entry(entry, pending.key, os.path.dirname(pending.path))
    except FileNotFoundError:
        return None
    except Exception as exc:
        note("model cache: ignoring entry %s (%s)", entry, exc)
        _remove(entry)
        return None
    if model is None:
        return None                       # e.g. a texture it names is gone: rebuilt and replaced
    try:
        ClipLibrary.for_model(model)      # when the entry holds none
    except Exception as exc:              # let the import path report it as a ModelError
        note("model cache: clip library of %s failed (%s)", entry, exc)
        return None
    _touch(entry)
    return model


def evict(folder: str, max_bytes: int, keep: str | None = None) -> int:
    """Delete the least recently used entries (oldest mtime first; a hit
    refreshes it) until the folder's entries total at most ``max_bytes``
    bytes, never ``keep``; also delete temporary files over an hour old
    (a writer that crashed).  Returns the number of files deleted."""
    entries, total, deleted = [], 0, 0
    now = time.time()
    for item in os.scandir(folder):
        info = item.stat(follow_symlinks=False)
        if item.name.startswith(TEMP_PREFIX) and now - info.st_mtime > _STALE_TEMP_SECONDS:
            deleted += _remove(item.path)
        elif item.name.endswith(_SUFFIX) and item.is_file(follow_symlinks=False):
            entries.append((info.st_mtime_ns, info.st_size, item.path))
            total += info.st_size
    for _, size, path in sorted(entries):
        if total <= max_bytes:
            break
        if path != keep and _remove(path):
            total -= size
            deleted += 1
    return deleted


def _touch(path: str) -> None:
    try:
        os.utime(path)                        # recently used: evicted last
    except OSError:
        pass


def _signature(path: str) -> tuple:
    info = os.stat(path)
    return info.st_size, info.st_mtime_ns, info.st_ino


def _remove(path: str) -> bool:
    try:
        os.unlink(path)
        return True
    except OSError:
        return False
