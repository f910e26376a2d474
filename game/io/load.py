"""Loading a model file: the one entry point of game/io for the rest of the viewer.

:func:`load_model` is the safe way in: the model cache first
(:mod:`game.io.cache.store`), else the import worker process (crash, time
and memory limits; :mod:`game.io.worker.process`), then cached.  Either way
the Model comes back sanitised and ready to play (its ClipLibrary attached,
see :func:`game.anim.clip_library.attached`).  :func:`load_model_in_process`
is the same import without the worker, and :func:`check_readable` the file
checks every load starts with.  (To start the worker early, before this
module's imports: :func:`game.io.worker.process.prestart`.)

This module only puts the pieces together: nothing inside game/io imports it.
"""
from __future__ import annotations

import os

from game.core.model import Model
from game.io.cache import store as model_cache
from game.io.sanitize.model import sanitize_model
from game.io.scene.read import check_readable, read_file
from game.io.worker import process as import_worker

__all__ = ["check_readable", "load_model", "load_model_in_process"]


def load_model(path: str) -> Model:
    """Load ``path`` safely: from the model cache when this content was
    imported before, else in the import worker process, then cached.
    Raises :class:`~game.core.errors.ModelError` naming the file on any
    problem (never cached)."""
    check_readable(path)
    model, pending = model_cache.lookup(path)
    if model is None:
        model = import_worker.load(path)
        model_cache.store(pending, model)
    model.source = os.path.basename(path) or path
    return model


def load_model_in_process(path: str) -> Model:
    """Load ``path`` in this process (a malformed file can crash it: the
    benchmark's in-process figure uses this), sanitised; no cache, no
    ClipLibrary built."""
    return sanitize_model(read_file(path))
