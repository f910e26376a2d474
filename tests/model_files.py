"""Where the assimp test models live (the package assimp-testmodels), found, never assumed.

    from model_files import model_path, models_dir, require_models

:func:`models_dir` looks, in this order, at

1. the environment variable ``VIEWER_TEST_MODELS`` (when set and not empty:
   the folder itself, nothing else is tried; a value that is no folder means
   "not found");
2. the folder the package manager installed: ``dpkg-query -L
   assimp-testmodels`` on Debian/Ubuntu (the shortest listed directory named
   ``models`` holding a ``BVH`` folder; no dpkg-query, no package, or a slow
   one, and this step is passed over);
3. ``<prefix>/share/assimp/models`` for the prefixes ``sys.prefix``,
   ``/usr/local``, ``/usr`` and ``/opt/homebrew`` (the first that exists).

The tests that need the models skip (:func:`model_path`,
:func:`require_models`, the ``models`` fixture of conftest.py) with
:func:`missing_reason` when none is found.  scripts/make_corpus.py imports
this module too (it puts this folder on ``sys.path``), so pytest is only
imported when a test skips.
"""
from __future__ import annotations

import functools
import os
import subprocess
import sys

ENV = "VIEWER_TEST_MODELS"
PACKAGE = "assimp-testmodels"
PREFIXES = (sys.prefix, "/usr/local", "/usr", "/opt/homebrew")
MARKER = "BVH"                  # a folder every version of the package has
DPKG_TIMEOUT = 5.0              # seconds

MISSING_REASON = (f"assimp test models not found: install the Debian/Ubuntu package {PACKAGE} "
                  f"(./test.sh does) or set {ENV} to the folder holding BVH/, FBX/, ...")


def _from_env() -> str | None:
    """The folder named by VIEWER_TEST_MODELS (None when it is no folder)."""
    path = os.path.expanduser(os.environ[ENV])
    return os.path.abspath(path) if os.path.isdir(path) else None


def _from_dpkg() -> str | None:
    """The ``models`` folder dpkg says the package installed, or None."""
    try:
        listed = subprocess.run(["dpkg-query", "-L", PACKAGE], capture_output=True, text=True,
                                timeout=DPKG_TIMEOUT, check=False)
    except (OSError, subprocess.SubprocessError):
        return None                 # no dpkg-query (not Debian), or it hung
    if listed.returncode != 0:
        return None                 # the package is not installed
    found = [line.strip() for line in listed.stdout.splitlines()]
    found = [p for p in found if os.path.basename(p) == "models"
             and os.path.isdir(os.path.join(p, MARKER))]
    return min(found, key=len) if found else None


def _from_prefixes() -> str | None:
    for prefix in PREFIXES:
        path = os.path.join(prefix, "share", "assimp", "models")
        if os.path.isdir(path):
            return path
    return None


@functools.lru_cache(maxsize=None)
def models_dir() -> str | None:
    """The test models' folder, or None.  Cached: ``models_dir.cache_clear()`` looks again."""
    if os.environ.get(ENV):
        return _from_env()
    return _from_dpkg() or _from_prefixes()


def missing_reason() -> str:
    """Why :func:`models_dir` found nothing, in one line (a skip reason or an error message)."""
    value = os.environ.get(ENV)
    if value:
        return (f"assimp test models not found: {ENV}={value!r} points at no folder "
                f"(set it to the folder holding BVH/, FBX/, ... or unset it)")
    return MISSING_REASON


def require_models() -> str:
    """The test models' folder; skips the calling test when there is none."""
    folder = models_dir()
    if folder is None:
        import pytest
        try:        # reported at the test (as a skip mark is), not at this line; private in pytest 9
            skip = pytest.skip.Exception(missing_reason(), _use_item_location=True)
        except TypeError:
            pytest.skip(missing_reason())
        raise skip
    return folder


def model_path(relative: str) -> str:
    """``relative`` (e.g. ``"BVH/01_01.bvh"``) under the test models' folder; skips when there is none."""
    return os.path.join(require_models(), relative)
