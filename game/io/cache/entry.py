"""One cache entry file <-> one loaded Model with its packed clips.

An entry holds a :class:`game.core.model.Model` (every field) and, beside
it, the ClipLibrary attached to it (:func:`game.anim.clip_library.attached`),
so a hit is ready to play; a library the codec cannot store (it ever holds
something new) is left out and rebuilt on each hit instead.  The header
holds the key, :data:`~game.io.cache.fingerprint.LOADER_VERSION`, the model
file's folder (textures beside it follow a copy of the model) and the two
encoded trees (:mod:`game.io.cache.codec`) in the container of
:mod:`game.io.cache.container`.

Entries are written to a temporary file and renamed into place, so a crash
never leaves a half entry under a real name.
"""
from __future__ import annotations

import os

import numpy as np

from game.anim.clip_library import attach, attached
from game.io.aligned_io import replace_atomically
from game.io.cache import codec, container, fingerprint
from game.io.cache.container import CacheError

TEMP_PREFIX = ".tmp-"       # temporary files being written, beside the entries


def read_entry(entry: str, key: str, model_dir: str):
    """The Model stored in ``entry`` for ``key``, its textures relocated to
    ``model_dir`` and its stored ClipLibrary attached (if it holds one);
    None if a texture file it names no longer exists.

    Raises OSError (FileNotFoundError: no entry) or CacheError (truncated,
    corrupt, other key or version).  The arrays are writable views of one
    buffer read from the file.
    """
    with open(entry, "rb") as handle:
        size = os.fstat(handle.fileno()).st_size
        buffer = np.empty(size, np.uint8)
        if handle.readinto(memoryview(buffer)) != size:
            raise CacheError("short read")
    header, arrays = container.unpack(buffer)
    if header.get("loader_version") != fingerprint.LOADER_VERSION:
        raise CacheError("other loader version")
    if header.get("key") != key:
        raise CacheError("entry of another key")
    model = codec.decode(header["model"], arrays)
    library = codec.decode(header["library"], arrays)     # None: rebuilt by the caller
    if library is not None:
        attach(model, library)
    return model if _relocate_textures(model, header["model_dir"], model_dir) else None


def _relocate_textures(model, stored_dir: str, model_dir: str) -> bool:
    """Point textures that were inside the stored model's folder (or below)
    at the same place beside ``model_dir`` when that file exists, else keep
    the stored path; False if a texture file exists in neither place."""
    for material in model.materials:
        if not material.texture:
            continue
        relative = os.path.relpath(material.texture, stored_dir)
        moved = os.path.join(model_dir, relative)
        inside = relative != os.pardir and not relative.startswith(os.pardir + os.sep)
        if inside and os.path.isfile(moved):
            material.texture = os.path.abspath(moved)
        elif not os.path.isfile(material.texture):
            return False
    return True


def write_entry(entry: str, key: str, model, model_dir: str) -> bool:
    """Write ``model`` (and its attached ClipLibrary) as ``entry`` atomically
    (temporary file in the same folder, then rename).  Raises TypeError for
    a model value it cannot store (a new kind of field: extend
    :func:`game.io.cache.codec.encode`) and OSError on I/O errors; a failed
    write leaves no partial file under ``entry``."""
    arrays = codec.Arrays()
    tree = codec.encode(model, arrays)
    library, arrays = _encode_library(attached(model), arrays)
    header = {"key": key, "loader_version": fingerprint.LOADER_VERSION, "model_dir": model_dir,
              "model": tree, "library": library}
    _write_atomically(entry, container.pack(header, arrays.items))
    return True


def _encode_library(library, arrays: codec.Arrays):
    """The ClipLibrary's tree and the arrays with its own; (None, arrays
    unchanged) when it holds something the codec cannot store (it is then
    rebuilt on each hit: slower, still correct)."""
    trial = arrays.copy()
    try:
        return codec.encode(library, trial), trial
    except TypeError as exc:
        note("model cache: clip library not stored (%s); rebuilt on load", exc)
        return None, arrays


def _write_atomically(entry: str, pieces: list) -> None:
    """Write ``pieces`` to a temporary file beside ``entry``, then rename it over ``entry``."""
    replace_atomically(entry, pieces, f"{TEMP_PREFIX}{os.getpid()}-")


def note(message: str, *args) -> None:
    """Log at INFO level on "game.io.cache" (silent unless the application
    configures logging): the cache never prints and never fails a load."""
    import logging  # only on these rare paths
    logging.getLogger("game.io.cache").info(message, *args)
