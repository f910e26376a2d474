"""The key of a cache entry: SHA-256 of a salt and the model file's bytes.

The salt is everything besides the file that decides the loaded Model:
:data:`LOADER_VERSION`, the container's format version, the import options,
a fingerprint of the source modules that shape the model (:data:`SOURCES`,
found by module name) and one of the libassimp the import worker opens
(the file ``VIEWER_ASSIMP`` chooses, :mod:`game.io.assimp.locate`) and of
pyassimp's struct definitions.  The key does not depend on the file's path (a
copy hits); any change to the file's content, to one of those modules, or a
switch to another libassimp gives a new key (a miss).
"""
from __future__ import annotations

import functools
import hashlib
import os

from game.core.errors import ModelError
from game.core.model import DEFAULT_TICKS_PER_SECOND
from game.io.assimp import locate
from game.io.assimp.abi import IMPORT_FLAGS
from game.io.cache import container

LOADER_VERSION = 1          # bump when the loader's output changes in a way its sources don't show
APP_NAME = "skelview"       # in every salt, and the cache folder's name

# Every module whose code decides what a load returns, by module name: the
# scene reading, the sanitising, the model's classes, the packed clips stored
# beside it, the worker that builds them and hands them over, and the cache's
# own encoding.  (tests/io/test_model_cache.py checks the list is closed under
# their imports.)
SOURCES = (
    "game.core.errors", "game.core.model", "game.core.topology", "game.core.vqs",
    "game.anim.clip_library",
    "game.io.aligned_io", "game.io.assimp.abi", "game.io.assimp.library", "game.io.assimp.locate", "game.io.assimp.probe",
    "game.io.scene.read", "game.io.scene.nodes", "game.io.scene.skeleton",
    "game.io.scene.clips", "game.io.scene.meshes", "game.io.scene.materials",
    "game.io.scene.morphs", "game.io.scene.gltf_file", "game.io.scene.gltf_order", "game.io.scene.gltf_samplers", "game.io.sanitize.morphs",
    "game.io.sanitize.model", "game.io.sanitize.notes", "game.io.sanitize.numeric",
    "game.io.sanitize.skeleton", "game.io.sanitize.clips", "game.io.sanitize.tracks",
    "game.io.worker.child", "game.io.worker.transport",
    "game.io.cache.container", "game.io.cache.codec", "game.io.cache.entry",
    "game.io.cache.fingerprint", "game.io.cache.store",
)


def file_key(path: str) -> str:
    """The entry key of a model file: 64 hex digits of SHA-256 over the salt
    (:func:`salt`) and the file's bytes (streamed; about 0.7 ms per MB).
    Raises OSError when the file cannot be read."""
    with open(path, "rb") as handle:
        return hashlib.file_digest(handle, lambda: hashlib.sha256(salt())).hexdigest()


def salt() -> bytes:
    """Everything besides the file that decides the loaded Model: versions,
    the loader's sources, the libassimp ``VIEWER_ASSIMP`` chooses now, the
    import options."""
    return _salt(locate.setting())


@functools.lru_cache(maxsize=None)
def _salt(choice: str) -> bytes:
    options = f"flags={IMPORT_FLAGS};tps={DEFAULT_TICKS_PER_SECOND!r}"
    parts = [f"{APP_NAME} loader {LOADER_VERSION} format {container.FORMAT_VERSION}", options,
             _sources_fingerprint(), _assimp_fingerprint(choice)]
    return "\n".join(parts).encode() + b"\n\n"


def _sources_fingerprint() -> str:
    """SHA-256 of the source files that shape the loaded Model (any edit invalidates)."""
    digest = hashlib.sha256()
    import importlib.util
    for name in SOURCES:
        try:
            with open(importlib.util.find_spec(name).origin, "rb") as handle:
                digest.update(name.encode() + b"\0" + handle.read() + b"\0")
        except (OSError, AttributeError, ImportError):
            digest.update(name.encode() + b"\0missing\0")
    return "sources " + digest.hexdigest()


def _assimp_fingerprint(choice: str) -> str:
    """The libassimp file ``choice`` names (path, size, mtime; found, not
    opened: opening costs ~0.15 s) and pyassimp's modules (its structs).
    A choice that names no library gives its own key (the load fails anyway)."""
    import importlib.util
    try:
        located = locate.locate(choice)
        rows = [located.kind] + _file_rows(os.path.dirname(located.path),
                                          lambda name: name == os.path.basename(located.path))
    except ModelError as exc:
        rows = [f"no library: {exc}"]
    spec = importlib.util.find_spec("pyassimp")
    for folder in (spec.submodule_search_locations or []) if spec else []:
        rows += _file_rows(folder, lambda name: name.endswith(".py"))
    return "assimp " + hashlib.sha256("\n".join(rows).encode()).hexdigest()


def _file_rows(folder: str, wanted) -> list[str]:
    """``path -> real path size mtime_ns`` of the wanted files of ``folder``
    (none if it cannot be listed)."""
    try:
        names = sorted(n for n in os.listdir(folder) if wanted(n))
    except OSError:
        return []
    rows = []
    for name in names:
        path = os.path.join(folder, name)
        try:
            info = os.stat(path)
        except OSError:
            continue
        rows.append(f"{path} -> {os.path.realpath(path)} {info.st_size} {info.st_mtime_ns}")
    return rows
