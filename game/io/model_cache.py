"""On-disk cache of imported models: the second open of a file skips assimp.

An entry holds one :class:`game.core.model.Model` (every field) with its derived
``Model.library`` (the ClipLibrary, stored too so a hit is ready to play; if
it ever holds something the format cannot store it is rebuilt on each hit
instead) and is named by a **key**: the
SHA-256 of the file's bytes, salted with :data:`LOADER_VERSION`, a
fingerprint of the loader's source files and of the installed libassimp,
and the import options.  The key does not depend on the file's path (a
copy hits); any change to the file's content gives a new key (a miss).

Where: ``$VIEWER_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/skelview/models``,
else ``~/.cache/skelview/models``.  ``VIEWER_NO_CACHE=1`` turns it off.
Deleting the folder clears it.  The folder is kept under
:data:`MAX_BYTES` by deleting the least recently used entries.

Entry format (no pickle: reading a tampered file runs no code)::

    prelude  32 bytes: magic, format version (u32), header length (u32),
             payload length (u64), CRC-32 of header + payload (u32), 0 (u32)
    header   JSON: the key, the model's folder, the model as a tree of
             tagged values whose arrays refer to the payload
    payload  the arrays' raw bytes, each at a 64-byte aligned offset

Entries are written to a temporary file and renamed into place, so a crash
never leaves a half entry under a real name; a truncated, corrupt, foreign
or outdated entry fails the checks on reading, counts as a miss, is deleted
and rebuilt.  Nothing here ever raises to the caller of :func:`lookup` or
:func:`store`: a cache that cannot be read or written just does nothing.
"""
from __future__ import annotations

import dataclasses
import functools
import hashlib
import importlib
import json
import math
import os
import struct
import time
import zlib

import numpy as np

LOADER_VERSION = 1          # bump when the loader's output changes in a way its sources don't show
FORMAT_VERSION = 1          # the entry container below
MAX_BYTES = 512 * 2 ** 20   # the whole folder, bytes
APP_NAME = "skelview"

_MAGIC = b"SKVMODL\x00"
_PRELUDE = struct.Struct("<8sIIQII")          # 32 bytes
_ALIGN = 64
_SUFFIX = ".model"
_TEMP_PREFIX = ".tmp-"
_STALE_TEMP_SECONDS = 3600.0
_DERIVED = {"Model": {"library"}}             # stored beside the model, or rebuilt on load
_MODULES = {"model": "game.core.model", "clip_library": "game.anim.clip_library"}   # classes it may hold
_ARRAY_KINDS = "biufc"                        # plain numeric and bool dtypes only
_SOURCES = ("game.io.loader", "game.io.sanitize", "game.core.model", "game.io.assimp_abi",
            "game.core.vqs", "game.anim.clip_library", "game.io.model_cache")   # modules, by name
_ASSIMP_DIRS = ("/usr/lib/", "/usr/lib/x86_64-linux-gnu/", "/usr/lib/aarch64-linux-gnu/",
                "/usr/local/lib/")          # where pyassimp looks for the library


def _note(message: str, *args) -> None:
    """Log at INFO level (silent unless the application configures logging):
    the cache never prints and never fails a load."""
    import logging                                    # only on these rare paths
    logging.getLogger(__name__).info(message, *args)


class CacheError(Exception):
    """An entry that cannot be used (missing pieces, bad checksum, wrong version...)."""


@dataclasses.dataclass(frozen=True)
class Pending:
    """What :func:`store` needs to file a model under the key :func:`lookup` computed."""

    folder: str
    key: str
    path: str          # absolute path of the model file
    signature: tuple   # (size, mtime_ns, inode) of the file when it was hashed


# ---------------------------------------------------------------- public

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
        _note("model cache off for %s: %s", path, exc)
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
        _note("model cache: cannot store %s (%s); caching skipped", pending.path, exc)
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


def file_key(path: str) -> str:
    """The entry key of a model file: 64 hex digits of SHA-256 over the salt
    (:func:`salt`) and the file's bytes (streamed; about 0.7 ms per MB).
    Raises OSError when the file cannot be read."""
    with open(path, "rb") as handle:
        return hashlib.file_digest(handle, lambda: hashlib.sha256(salt())).hexdigest()


@functools.lru_cache(maxsize=None)
def salt() -> bytes:
    """Everything besides the file that decides the loaded Model: versions,
    the loader's sources, the installed libassimp, the import options."""
    from game.io import loader
    options = f"flags={loader.IMPORT_FLAGS};tps={loader.DEFAULT_TICKS_PER_SECOND!r}"
    parts = [f"{APP_NAME} loader {LOADER_VERSION} format {FORMAT_VERSION}", options,
             _sources_fingerprint(), _assimp_fingerprint()]
    return "\n".join(parts).encode() + b"\n\n"


def entry_path(folder: str, key: str) -> str:
    """The file of ``key``'s entry in ``folder``."""
    return os.path.join(folder, key[:40] + _SUFFIX)


# ---------------------------------------------------------------- reading

def _load_ready(pending: Pending):
    """The cached model of ``pending`` with its ClipLibrary, or None (a bad
    entry is deleted; a missing one is just a miss)."""
    entry = entry_path(pending.folder, pending.key)
    try:
        model = read_entry(entry, pending.key, os.path.dirname(pending.path))
    except FileNotFoundError:
        return None
    except Exception as exc:
        _note("model cache: ignoring entry %s (%s)", entry, exc)
        _remove(entry)
        return None
    if model is None:
        return None                       # e.g. a texture it names is gone: rebuilt and replaced
    try:
        from game.anim.clip_library import ClipLibrary
        ClipLibrary.for_model(model)      # when the entry holds none
    except Exception as exc:              # let the import path report it as a ModelError
        _note("model cache: clip library of %s failed (%s)", entry, exc)
        return None
    _touch(entry)
    return model


def read_entry(entry: str, key: str, model_dir: str):
    """The Model stored in ``entry`` for ``key``, its textures relocated to
    ``model_dir``; None if a texture file it names no longer exists.

    Raises OSError (FileNotFoundError: no entry) or CacheError (truncated,
    corrupt, other key or version).  The arrays are writable views of one
    buffer read from the file.
    """
    with open(entry, "rb") as handle:
        size = os.fstat(handle.fileno()).st_size
        buffer = np.empty(size, np.uint8)
        if handle.readinto(memoryview(buffer)) != size:
            raise CacheError("short read")
    header, payload = _check_container(buffer)
    if header.get("key") != key:
        raise CacheError("entry of another key")
    arrays = _arrays(header["arrays"], payload)
    model = _decode(header["model"], arrays)
    model.library = _decode(header["library"], arrays)     # None: rebuilt by the caller
    return model if _relocate_textures(model, header["model_dir"], model_dir) else None


def _check_container(buffer: np.ndarray):
    """Header (dict) and payload (uint8 view) of an entry, or CacheError."""
    if len(buffer) < _PRELUDE.size:
        raise CacheError("truncated prelude")
    magic, version, header_len, payload_len, crc, _ = _PRELUDE.unpack_from(buffer, 0)
    if magic != _MAGIC or version != FORMAT_VERSION:
        raise CacheError(f"not a version {FORMAT_VERSION} entry")
    payload_at = _aligned(_PRELUDE.size + header_len)
    if payload_at + payload_len != len(buffer):
        raise CacheError("length does not match (truncated or padded)")
    if zlib.crc32(buffer[_PRELUDE.size:]) != crc:
        raise CacheError("checksum mismatch")
    header = json.loads(buffer[_PRELUDE.size:_PRELUDE.size + header_len].tobytes())
    if header.get("loader_version") != LOADER_VERSION:
        raise CacheError("other loader version")
    return header, buffer[payload_at:]


def _arrays(table: list, payload: np.ndarray) -> list[np.ndarray]:
    """Views of the payload described by ``[dtype, shape, offset, nbytes]`` rows."""
    out = []
    for dtype_str, shape, offset, nbytes in table:
        dtype = np.dtype(dtype_str)
        if dtype.kind not in _ARRAY_KINDS or dtype.fields is not None or dtype.subdtype is not None:
            raise CacheError(f"array type {dtype_str} not allowed")
        count = math.prod(int(n) for n in shape)
        if count < 0 or count * dtype.itemsize != nbytes or offset < 0 or offset + nbytes > len(payload):
            raise CacheError("array outside the payload")
        out.append(payload[offset:offset + nbytes].view(dtype).reshape(shape))
    return out


def _decode(node, arrays: list[np.ndarray]):
    """Inverse of :func:`_encode`; CacheError on anything unexpected."""
    if node is None or isinstance(node, (bool, int, float, str)):
        return node
    if isinstance(node, list):
        return [_decode(item, arrays) for item in node]
    if not isinstance(node, dict) or len(node) not in (1, 2):
        raise CacheError("malformed value")
    if "@a" in node:
        return arrays[node["@a"]]
    if "@t" in node:
        return tuple(_decode(item, arrays) for item in node["@t"])
    if "@n" in node:
        return np.dtype(node["@n"]).type(node["v"])
    if "@d" in node:
        return {_decode(k, arrays): _decode(v, arrays) for k, v in node["@d"]}
    if "@c" in node:
        return _decode_dataclass(_class(node["@c"]), node["f"], arrays)
    if "@o" in node:
        return _decode_object(_class(node["@o"]), node["d"], arrays)
    raise CacheError("unknown tag")


def _class(name: str) -> type:
    """The class ``module.Class`` of one of :data:`_MODULES`, or CacheError."""
    module, _, attr = name.partition(".")
    if module not in _MODULES:
        raise CacheError(f"class {name!r} not allowed")
    cls = getattr(importlib.import_module(_MODULES[module]), attr, None)
    if not isinstance(cls, type) or cls.__module__ != _MODULES[module]:
        raise CacheError(f"unknown class {name!r}")
    return cls


def _decode_dataclass(cls: type, stored: dict, arrays: list[np.ndarray]):
    """An instance of dataclass ``cls``; the stored fields must be exactly
    its current fields (less :data:`_DERIVED`)."""
    if not dataclasses.is_dataclass(cls):
        raise CacheError(f"{cls.__name__} is not a dataclass")
    fields = [f for f in dataclasses.fields(cls) if f.name not in _DERIVED.get(cls.__name__, ())]
    if sorted(stored) != sorted(f.name for f in fields):
        raise CacheError(f"{cls.__name__} fields differ from this version's")
    values = {f.name: _decode(stored[f.name], arrays) for f in fields}
    obj = cls(**{f.name: values[f.name] for f in fields if f.init})
    for f in fields:
        if not f.init:
            object.__setattr__(obj, f.name, values[f.name])
    return obj


def _decode_object(cls: type, stored: dict, arrays: list[np.ndarray]):
    """A plain object of ``cls`` with the stored attributes (its __init__ is
    not run, as with pickle)."""
    if dataclasses.is_dataclass(cls) or not isinstance(stored, dict):
        raise CacheError(f"{cls.__name__} stored as a plain object")
    obj = cls.__new__(cls)
    obj.__dict__.update({name: _decode(value, arrays) for name, value in stored.items()})
    return obj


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


# ---------------------------------------------------------------- writing

def write_entry(entry: str, key: str, model, model_dir: str) -> bool:
    """Write ``model`` as ``entry`` atomically (temporary file in the same
    folder, then rename).  Raises TypeError for a value it cannot store
    (a new kind of field: extend :func:`_encode`) and OSError on I/O errors;
    a failed write leaves no partial file under ``entry``."""
    arrays = _Arrays()
    tree = _encode(model, arrays)
    library, arrays = _encode_library(model.library, arrays)
    table, pieces, offset = _payload(arrays.items)
    header = json.dumps({"key": key, "loader_version": LOADER_VERSION, "model_dir": model_dir,
                         "arrays": table, "model": tree, "library": library}, separators=(",", ":")).encode()
    header_pad = bytes(_aligned(_PRELUDE.size + len(header)) - _PRELUDE.size - len(header))
    body = [header, header_pad] + pieces
    crc = functools.reduce(lambda c, piece: zlib.crc32(piece, c), body, 0)
    prelude = _PRELUDE.pack(_MAGIC, FORMAT_VERSION, len(header), offset, crc, 0)
    _write_atomically(entry, [prelude] + body)
    return True


def _payload(arrays: list[np.ndarray]):
    """``(table, pieces, length)``: the ``[dtype, shape, offset, nbytes]``
    rows, the byte pieces (zero padding to 64-byte offsets, then each array's
    bytes, not copied) and the payload's length in bytes."""
    table, pieces, offset = [], [], 0
    for array in arrays:
        pad = (-offset) % _ALIGN
        if pad:
            pieces.append(bytes(pad))
        offset += pad
        table.append([array.dtype.str, list(array.shape), offset, array.nbytes])
        pieces.append(memoryview(array.reshape(-1).view(np.uint8)))
        offset += array.nbytes
    return table, pieces, offset


class _Arrays:
    """The arrays of an entry, each once (by identity: a shared array stays shared)."""

    def __init__(self, items=(), seen=None):
        self.items = list(items)
        self.seen = dict(seen or {})

    def add(self, array: np.ndarray) -> int:
        if id(array) not in self.seen:
            self.items.append(array if array.flags.c_contiguous else array.copy(order="C"))
            self.seen[id(array)] = len(self.items) - 1
        return self.seen[id(array)]

    def copy(self) -> "_Arrays":
        return _Arrays(self.items, self.seen)


def _encode_library(library, arrays: _Arrays):
    """The ClipLibrary's tree and the arrays with its own; (None, arrays
    unchanged) when it holds something :func:`_encode` cannot store (it is
    then rebuilt on each hit: slower, still correct)."""
    trial = arrays.copy()
    try:
        return _encode(library, trial), trial
    except TypeError as exc:
        _note("model cache: clip library not stored (%s); rebuilt on load", exc)
        return None, arrays


def _encode(value, arrays: _Arrays):
    """A JSON-able tree for ``value``; arrays go to ``arrays`` and are
    referred to by index.  Objects of the classes of :data:`_MODULES` are
    walked field by field (dataclasses, less :data:`_DERIVED`) or attribute
    by attribute (plain objects), so new fields are stored without changes
    here.  TypeError for any other kind of object."""
    if value is None or isinstance(value, (bool, int, float, str)) and not isinstance(value, np.generic):
        return value
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in _ARRAY_KINDS or value.dtype.fields is not None:
            raise TypeError(f"cannot cache an array of {value.dtype}")
        return {"@a": arrays.add(value)}
    if isinstance(value, np.generic) and value.dtype.kind in _ARRAY_KINDS:
        return {"@n": value.dtype.str, "v": value.item()}
    if isinstance(value, list):
        return [_encode(item, arrays) for item in value]
    if isinstance(value, tuple):
        return {"@t": [_encode(item, arrays) for item in value]}
    if isinstance(value, dict):
        return {"@d": [[_encode(k, arrays), _encode(v, arrays)] for k, v in value.items()]}
    name = _class_name(type(value))
    if dataclasses.is_dataclass(value):
        skip = _DERIVED.get(type(value).__name__, ())
        return {"@c": name, "f": {f.name: _encode(getattr(value, f.name), arrays)
                                  for f in dataclasses.fields(value) if f.name not in skip}}
    if hasattr(value, "__dict__") and not hasattr(type(value), "__slots__"):
        return {"@o": name, "d": {k: _encode(v, arrays) for k, v in vars(value).items()}}
    raise TypeError(f"cannot cache a {type(value).__name__}")


def _class_name(cls: type) -> str:
    """``module.Class`` for a class of :data:`_MODULES`; TypeError for others."""
    for short, module in _MODULES.items():
        if cls.__module__ == module and getattr(importlib.import_module(module), cls.__name__, None) is cls:
            return f"{short}.{cls.__name__}"
    raise TypeError(f"cannot cache a {cls.__module__}.{cls.__name__}")


def _write_atomically(entry: str, pieces: list) -> None:
    """Write ``pieces`` to a temporary file beside ``entry``, then rename it over ``entry``."""
    folder = os.path.dirname(entry)
    import tempfile                                   # only when writing
    fd, temp = tempfile.mkstemp(prefix=f"{_TEMP_PREFIX}{os.getpid()}-", dir=folder)
    try:
        expected = sum(memoryview(p).nbytes for p in pieces)
        written = 0
        while pieces:                            # writev takes at most IOV_MAX (1024) pieces
            batch, pieces = pieces[:512], pieces[512:]
            written += os.writev(fd, batch)
        os.close(fd)
        fd = -1
        if written != expected:
            raise OSError("short write")
        os.replace(temp, entry)
    except BaseException:
        if fd >= 0:
            os.close(fd)
        _remove(temp)
        raise


def evict(folder: str, max_bytes: int, keep: str | None = None) -> int:
    """Delete the least recently used entries (oldest mtime first; a hit
    refreshes it) until the folder's entries total at most ``max_bytes``
    bytes, never ``keep``; also delete temporary files over an hour old
    (a writer that crashed).  Returns the number of files deleted."""
    entries, total, deleted = [], 0, 0
    now = time.time()
    for item in os.scandir(folder):
        info = item.stat(follow_symlinks=False)
        if item.name.startswith(_TEMP_PREFIX) and now - info.st_mtime > _STALE_TEMP_SECONDS:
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


# ---------------------------------------------------------------- helpers

def _signature(path: str) -> tuple:
    info = os.stat(path)
    return info.st_size, info.st_mtime_ns, info.st_ino


def _aligned(n: int) -> int:
    return n + (-n) % _ALIGN


def _remove(path: str) -> bool:
    try:
        os.unlink(path)
        return True
    except OSError:
        return False


def _touch(path: str) -> None:
    try:
        os.utime(path)                        # recently used: evicted last
    except OSError:
        pass


def _sources_fingerprint() -> str:
    """SHA-256 of the source files that shape the loaded Model (any edit invalidates)."""
    digest = hashlib.sha256()
    import importlib.util
    for name in _SOURCES:
        try:
            with open(importlib.util.find_spec(name).origin, "rb") as handle:
                digest.update(name.encode() + b"\0" + handle.read() + b"\0")
        except (OSError, AttributeError, ImportError):
            digest.update(name.encode() + b"\0missing\0")
    return "sources " + digest.hexdigest()


def _assimp_fingerprint() -> str:
    """The libassimp files pyassimp can pick and pyassimp's own modules (its
    struct layouts), by path, size and mtime, without loading the library
    (that costs ~0.1 s)."""
    import importlib.util
    spec = importlib.util.find_spec("pyassimp")
    rows = []
    for folder in (spec.submodule_search_locations or []) if spec else []:
        rows += _file_rows(folder, lambda name: name.endswith(".py"))
    for folder in _ASSIMP_DIRS:
        rows += _file_rows(folder, lambda name: "assimp" in name.lower())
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
