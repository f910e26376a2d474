"""Encoding the loaded model's objects as a JSON-able tree plus a list of arrays, and back.

Tagged values of the tree::

    None, bool, int, float, str     as they are
    list                            a JSON list
    {"@a": i}                       arrays[i] (a numpy array, shared arrays stored once)
    {"@t": [...]}                   a tuple
    {"@n": dtype, "v": value}       a numpy scalar
    {"@d": [[key, value], ...]}     a dict (any keys)
    {"@c": "module.Class", "f": {}} a dataclass, field by field
    {"@o": "module.Class", "d": {}} a plain object, attribute by attribute

Only classes of :data:`MODULES` are written or read (by short module name),
so a tampered entry can build nothing else.  New fields of those classes are
stored without changes here; decoding insists that a dataclass's stored
fields are exactly its current ones.
"""
from __future__ import annotations

import dataclasses
import importlib

import numpy as np

from game.io.cache.container import ARRAY_KINDS, CacheError

MODULES = {"model": "game.core.model", "clip_library": "game.anim.clip_library"}   # classes it may hold


class Arrays:
    """The arrays of an entry, each once (by identity: a shared array stays shared)."""

    def __init__(self, items=(), seen=None):
        self.items = list(items)
        self.seen = dict(seen or {})

    def add(self, array: np.ndarray) -> int:
        if id(array) not in self.seen:
            self.items.append(array if array.flags.c_contiguous else array.copy(order="C"))
            self.seen[id(array)] = len(self.items) - 1
        return self.seen[id(array)]

    def copy(self) -> "Arrays":
        return Arrays(self.items, self.seen)


# ---------------------------------------------------------------- encoding

def encode(value, arrays: Arrays):
    """A JSON-able tree for ``value``; arrays go to ``arrays`` and are
    referred to by index.  Objects of the classes of :data:`MODULES` are
    walked field by field (dataclasses) or attribute by attribute (plain
    objects), so new fields are stored without changes here.  TypeError for
    any other kind of object."""
    if value is None or isinstance(value, (bool, int, float, str)) and not isinstance(value, np.generic):
        return value
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in ARRAY_KINDS or value.dtype.fields is not None:
            raise TypeError(f"cannot cache an array of {value.dtype}")
        return {"@a": arrays.add(value)}
    if isinstance(value, np.generic) and value.dtype.kind in ARRAY_KINDS:
        return {"@n": value.dtype.str, "v": value.item()}
    if isinstance(value, list):
        return [encode(item, arrays) for item in value]
    if isinstance(value, tuple):
        return {"@t": [encode(item, arrays) for item in value]}
    if isinstance(value, dict):
        return {"@d": [[encode(k, arrays), encode(v, arrays)] for k, v in value.items()]}
    return _encode_object(value, arrays)


def _encode_object(value, arrays: Arrays):
    name = _class_name(type(value))
    if dataclasses.is_dataclass(value):
        return {"@c": name, "f": {f.name: encode(getattr(value, f.name), arrays)
                                  for f in dataclasses.fields(value)}}
    if hasattr(value, "__dict__") and not hasattr(type(value), "__slots__"):
        return {"@o": name, "d": {k: encode(v, arrays) for k, v in vars(value).items()}}
    raise TypeError(f"cannot cache a {type(value).__name__}")


def _class_name(cls: type) -> str:
    """``module.Class`` for a class of :data:`MODULES`; TypeError for others."""
    for short, module in MODULES.items():
        if cls.__module__ == module and getattr(importlib.import_module(module), cls.__name__, None) is cls:
            return f"{short}.{cls.__name__}"
    raise TypeError(f"cannot cache a {cls.__module__}.{cls.__name__}")


# ---------------------------------------------------------------- decoding

def decode(node, arrays: list[np.ndarray]):
    """Inverse of :func:`encode`; CacheError on anything unexpected."""
    if node is None or isinstance(node, (bool, int, float, str)):
        return node
    if isinstance(node, list):
        return [decode(item, arrays) for item in node]
    if not isinstance(node, dict) or len(node) not in (1, 2):
        raise CacheError("malformed value")
    if "@a" in node:
        return arrays[node["@a"]]
    if "@t" in node:
        return tuple(decode(item, arrays) for item in node["@t"])
    if "@n" in node:
        return np.dtype(node["@n"]).type(node["v"])
    if "@d" in node:
        return {decode(k, arrays): decode(v, arrays) for k, v in node["@d"]}
    if "@c" in node:
        return _decode_dataclass(_class(node["@c"]), node["f"], arrays)
    if "@o" in node:
        return _decode_object(_class(node["@o"]), node["d"], arrays)
    raise CacheError("unknown tag")


def _class(name: str) -> type:
    """The class ``module.Class`` of one of :data:`MODULES`, or CacheError."""
    module, _, attr = name.partition(".")
    if module not in MODULES:
        raise CacheError(f"class {name!r} not allowed")
    cls = getattr(importlib.import_module(MODULES[module]), attr, None)
    if not isinstance(cls, type) or cls.__module__ != MODULES[module]:
        raise CacheError(f"unknown class {name!r}")
    return cls


def _decode_dataclass(cls: type, stored: dict, arrays: list[np.ndarray]):
    """An instance of dataclass ``cls``; the stored fields must be exactly
    its current fields."""
    if not dataclasses.is_dataclass(cls):
        raise CacheError(f"{cls.__name__} is not a dataclass")
    fields = dataclasses.fields(cls)
    if sorted(stored) != sorted(f.name for f in fields):
        raise CacheError(f"{cls.__name__} fields differ from this version's")
    values = {f.name: decode(stored[f.name], arrays) for f in fields}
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
    obj.__dict__.update({name: decode(value, arrays) for name, value in stored.items()})
    return obj
